"""Issue 15: the goal object's route in a hall comes from free grids of its whole component
(coarse first, keeping an agent's room where it can), not from a Bi-RRT inside a reach map's
window that stops short of it."""
import numpy as np
import pytest

from segman_ros.core import geometry
from segman_ros.core.caches import PlannerCaches
from segman_ros.core.context import RunContext
from segman_ros.core.geometry import ClearanceField
from segman_ros.core.motion import rrt
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase1 import object_path
from segman_ros.core.phase2.freegrid import roomy_path
from segman_ros.core.scene import resolve_scene, scene_from_dict

OPTS = PlannerOptions()


def _two_doors(narrow: float = 0.6, wide: float = 1.6):
    """A 20 x 12 m hall split by a wall at x = 10 with a narrow door on the straight line from
    the object to the goal (y = 6) and a wide one 3 m off it (y = 9)."""
    def wall(name, y0, y1):
        return {"id": name, "x": 10.0, "y": (y0 + y1) / 2, "size": [0.3, y1 - y0]}
    return scene_from_dict({
        "name": "two_doors", "bounds": {"x_min": 0, "x_max": 20, "y_min": 0, "y_max": 12},
        "agent": {"x": 2.0, "y": 2.0, "radius": 0.2},
        "goal_object": "obj", "goal": {"x": 17.0, "y": 6.0, "size": [0.4, 0.4]},
        "walls": [wall("low", 0.0, 6 - narrow / 2), wall("mid", 6 + narrow / 2, 9 - wide / 2),
                  wall("high", 9 + wide / 2, 12.0)],
        "objects": [{"id": "obj", "x": 3.0, "y": 6.0, "size": [0.3, 0.3]}],
    })


def _corridors(mask_shape=(60, 40)):
    """A free floor with a wall across at i = 30: a one-node slit at j = 10, an 11-node door at
    j = 25..35 (farther from the straight line at j = 10)."""
    mask = np.ones(mask_shape, dtype=bool)
    mask[29:32, :] = False
    mask[29:32, 10] = True
    mask[29:32, 25:36] = True
    return mask


def test_roomy_paths_take_the_wide_door_and_the_shortest_takes_the_slit():
    mask = _corridors()
    start, goal = (5, 10), (55, 10)
    ii, jj = roomy_path(mask, start, goal, room=6.0, penalty=0.0)
    assert (ii[0], jj[0]) == start and (ii[-1], jj[-1]) == goal
    at_wall = jj[ii == 30]
    assert set(at_wall.tolist()) == {10}                   # shortest: through the slit
    ii, jj = roomy_path(mask, start, goal, room=6.0, penalty=8.0)
    assert (ii[0], jj[0]) == start and (ii[-1], jj[-1]) == goal
    assert all(25 <= j <= 35 for j in jj[ii == 30].tolist())   # with room: the door
    # Every step is between 8-neighbours of the mask.
    assert mask[ii, jj].all() and (np.maximum(abs(np.diff(ii)), abs(np.diff(jj))) == 1).all()


def test_roomy_paths_say_none_between_parts_and_off_the_mask():
    mask = _corridors()
    mask[29:32, :] = False
    assert roomy_path(mask, (5, 10), (55, 10), 6.0, 4.0) is None
    assert roomy_path(mask, (30, 10), (55, 10), 6.0, 4.0) is None


def test_a_reach_map_says_when_it_stopped_short_and_only_a_hall_counts():
    ctx = RunContext(OPTS, 0, None, caches=PlannerCaches())
    hall = _two_doors()
    checker = rrt.scene_checker(hall, "obj", [], OPTS.path_margin, caches=ctx.caches)
    o = object_path.object_position(hall)
    reach = rrt.ReachMap(checker, hall, o, near=[(hall.goal.x, hall.goal.y)])
    assert reach.truncated and object_path.in_hall(ctx, reach)
    room = resolve_scene("wall_hard")
    checker = rrt.scene_checker(room, room.goal_object, [], OPTS.path_margin, caches=ctx.caches)
    reach = rrt.ReachMap(checker, room, object_path.object_position(room), near=[(room.goal.x, room.goal.y)])
    assert not reach.truncated and not object_path.in_hall(ctx, reach)


@pytest.mark.parametrize("penalty, door_y", [(4.0, 9.0), (0.0, 6.0)])
def test_hall_routes_keep_the_clearance_and_prefer_room(penalty, door_y):
    opts = OPTS.replace(phase1=OPTS.phase1.replace(hall_room_penalty=penalty))
    ctx = RunContext(opts, 0, None, caches=PlannerCaches())
    hall = _two_doors()
    fp = rrt.object_footprint(hall, "obj", True)
    o, g = object_path.object_position(hall), (hall.goal.x, hall.goal.y)
    route = object_path.hall_route(ctx, hall, fp, [], o, g)
    assert route is not None and np.allclose(route[0], o) and np.allclose(route[-1], g)
    field = ClearanceField.build(fp, hall.wall_boxes(), hall.bounds)
    assert field.clearance_batch(geometry.densify(route[1:-1], 0.005)).min() >= opts.path_margin - 1e-9
    dense = geometry.densify(route, 0.01)
    crossing = dense[np.argmin(abs(dense[:, 0] - 10.0))]
    assert crossing[1] == pytest.approx(door_y, abs=0.8)
    assert len(ctx.caches.hall_grids) == 1     # the coarse grid found it: no 1 cm grid made


def test_a_hall_object_path_is_the_grid_route_and_the_same_for_the_same_seed():
    def once():
        ctx = RunContext(OPTS, 3, None, caches=PlannerCaches())
        return object_path.auxiliary_path(ctx, _two_doors(), OPTS.rrt_step_sizes[0])
    a, b = once(), once()
    assert a is not None and np.array_equal(a, b)
    assert object_path.in_goal(_two_doors(), a[-1])

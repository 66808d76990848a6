"""Route choice of the goal object's path: the grasp estimate of a path and the candidate routes."""
import math

import numpy as np

from segman_ros.core.caches import PlannerCaches
from segman_ros.core.context import RunContext
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase1.contacts import contact_ring, estimated_grasps
from segman_ros.core.phase1.object_path import auxiliary_path, path_turning
from segman_ros.core.scene import load_builtin_scene


def _estimate(scene, path, options=None):
    ctx = RunContext(options or PlannerOptions(), 0, 30.0)
    ring = contact_ring(scene, scene.goal_object, ctx.options.phase1.contact_spacing)
    return estimated_grasps(scene, ctx, np.asarray(path, dtype=float), ring)


def test_a_straight_push_along_a_corridor_is_one_grasp():
    scene = load_builtin_scene("o_room")
    assert _estimate(scene, [(1.0, -1.6), (-1.0, -1.6)]) == 1.0
    # From the corridor's east end the agent has no room behind the object: a re-grasp more.
    assert _estimate(scene, [(1.5, -1.5), (-1.0, -1.5)]) == 2.0


def test_a_route_that_starts_in_a_corner_needs_more_grasps():
    # O-Room: the object starts at the east end of the south corridor. West along it and north
    # is pushed from behind all the way but for the turn; north first, the agent cannot get
    # below the object in the corner (only a pull moves it there), so that route costs more.
    scene = load_builtin_scene("o_room")
    west_first = [(1.5, -1.5), (-1.68, -1.5), (-1.68, 1.6), (-1.6, 1.6)]
    north_first = [(1.5, -1.5), (1.68, -1.5), (1.68, 1.62), (-1.6, 1.62)]
    assert _estimate(scene, west_first) < _estimate(scene, north_first)


def test_a_path_no_push_can_follow_is_infinite():
    # Out of the dead end of Maze Hard's west corridor: no room behind the object, only a pull.
    scene = load_builtin_scene("maze_hard")
    assert _estimate(scene, [(-1.75, 0.75), (-1.2, 0.75)]) == math.inf


def test_turning_counts_heading_changes_only():
    assert path_turning(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), 0.1) == 0.0
    assert abs(path_turning(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]), 0.1) - math.pi / 2) < 1e-6


def _route(candidates: int, seed: int):
    scene = load_builtin_scene("o_room")
    options = PlannerOptions().with_values({"phase1.route_candidates": candidates})
    ctx = RunContext(options, seed, 30.0)
    return scene, auxiliary_path(ctx, scene, options.rrt_step_sizes[0])


def test_candidates_never_estimate_worse_than_the_first_and_are_deterministic():
    for seed in (1, 4):
        scene, one = _route(1, seed)
        _, five = _route(5, seed)
        _, again = _route(5, seed)
        assert np.array_equal(five, again)
        assert _estimate(scene, five) <= _estimate(scene, one)


def test_one_candidate_is_the_single_bi_rrt_path():
    # With route_candidates = 1 nothing is estimated and the generator is drawn as before.
    _, a = _route(1, 3)
    _, b = _route(1, 3)
    assert np.array_equal(a, b)


ROOM = """
name: block_room
bounds: {x_min: -1.5, x_max: 1.5, y_min: -1.5, y_max: 1.5}
agent: {x: -1.2, y: 1.1, radius: 0.15}
goal_object: obj
goal: {x: 1.0, y: 0.0, size: [0.3, 0.3]}
relocatable: []
walls:
- {id: south, x: 0.0, y: -1.55, size: [3.2, 0.1]}
- {id: north, x: 0.0, y: 1.55, size: [3.2, 0.1]}
- {id: west, x: -1.55, y: 0.0, size: [0.1, 3.2]}
- {id: east, x: 1.55, y: 0.0, size: [0.1, 3.2]}
- {id: block, x: 0.0, y: 0.0, size: [0.8, 1.2]}
objects:
- {id: obj, x: -1.0, y: 0.0, size: [0.2, 0.2]}
"""


def _block_room_parts(candidates: int, seed: int = 0, caches=None):
    from segman_ros.core.motion import rrt
    from segman_ros.core.scene import scene_from_yaml

    scene = scene_from_yaml(ROOM)
    # route_enough 0: the alternatives are looked at whatever the first route's estimate;
    # route_gain 1: one estimated grasp fewer is enough to keep one (the room is symmetric).
    options = PlannerOptions().with_values({"phase1.route_candidates": candidates, "phase1.route_enough": 0,
                                            "phase1.route_gain": 1})
    ctx = RunContext(options, seed, 30.0, caches=caches)
    checker = rrt.scene_checker(scene, "obj", [], options.path_margin, caches=ctx.caches)
    reach = rrt.ReachMap(checker, scene, (-1.0, 0.0), near=[(1.0, 0.0)])
    return scene, ctx, checker, reach


def test_alternatives_pass_the_obstacle_on_its_other_side():
    from segman_ros.core.phase1.object_path import alternative_routes

    scene, ctx, checker, reach = _block_room_parts(4)
    over = np.array([(-1.0, 0.0), (-0.7, 0.95), (0.7, 0.95), (1.0, 0.0)])   # north of the block
    routes = list(alternative_routes(ctx, scene, checker, reach, over, 3))
    assert len(routes) >= 1
    under = routes[0]
    # It goes south of the block, from the first route's start to its end, and keeps clear.
    middle = under[np.abs(under[:, 0]) < 0.3]
    assert len(middle) and (middle[:, 1] < -0.6).all()
    assert np.allclose(under[0], over[0]) and np.allclose(under[-1], over[-1])
    assert checker.all.clearance_batch(under).min() > 0.0
    # Every route passes the block on other sides than the earlier ones: no second way north.
    for r in routes[1:]:
        mid = r[np.abs(r[:, 0]) < 0.3]
        assert not (mid[:, 1] > 0.6).all()


def test_the_kept_route_has_the_fewest_estimated_grasps_and_the_same_seed_the_same_route():
    from segman_ros.core.phase1.object_path import alternative_routes

    for seed in range(3):
        scene, ctx, checker, reach = _block_room_parts(1, seed)
        first = auxiliary_path(ctx, scene, ctx.options.rrt_step_sizes[0])
        scene, ctx4, _, _ = _block_room_parts(4, seed)
        kept = auxiliary_path(ctx4, scene, ctx4.options.rrt_step_sizes[0])
        # Again with caches of its own (the route graph is cached): the same route.
        _, again_ctx, _, _ = _block_room_parts(4, seed, caches=PlannerCaches())
        assert np.array_equal(kept, auxiliary_path(again_ctx, scene, again_ctx.options.rrt_step_sizes[0]))
        alternatives = list(alternative_routes(ctx, scene, checker, reach, first, 3))
        grasps = [_estimate(scene, r) for r in [first] + alternatives]
        assert _estimate(scene, kept) <= grasps[0]
        # Here a route round the other side of the block is a grasp shorter: it is the one kept.
        assert min(grasps[1:], default=math.inf) < grasps[0]
        assert not np.array_equal(kept, first)
        assert (kept[len(kept) // 2][1] > 0) != (first[len(first) // 2][1] > 0)

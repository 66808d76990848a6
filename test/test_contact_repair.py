"""The contact repair of the tight retry: a plan made for a smaller agent, moved onto the real
agent's free space, passes the checker; a plan the real agent cannot follow is refused."""
import numpy as np
import pytest

from segman_ros.core import contact_repair
from segman_ros.core.checker import check_plan
from segman_ros.core.errors import NoSolutionError
from segman_ros.core.plan import Plan, Statistics, TrajectoryBuilder
from segman_ros.core.scene import Pose2D, scene_from_dict


def _corridor(width, bump=0.0):
    """A 2 m corridor along x of the given width (walls above and below), the agent (r = 0.2)
    at its left end touching both walls when the width is 0.4, a 0.3 m object to the right;
    ``bump``: a wall that narrows the corridor by that much at x = 0.6."""
    h = width / 2
    return scene_from_dict({
        "name": "corridor", "bounds": {"x_min": -0.5, "x_max": 2.5, "y_min": -1.0, "y_max": 1.0},
        "agent": {"x": 0.2, "y": 0.0, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 2.0, "y": 0.0, "size": [0.3, 0.3]},
        "walls": [{"id": "top", "x": 1.0, "y": h + 0.25, "size": [3.0, 0.5]},
                  {"id": "bottom", "x": 1.0, "y": -h - 0.25, "size": [3.0, 0.5]},
                  {"id": "end", "x": -0.25, "y": 0.0, "size": [0.5, 2.0]}]
        + ([{"id": "bump", "x": 0.6, "y": h - bump / 2, "size": [0.1, bump]}] if bump else []),
        "objects": [{"id": "obj", "x": 1.2, "y": 0.0, "size": [0.3, 0.3]}]})


def _smaller_agents_plan(shrink, wobble):
    """What a plan for an agent smaller by ``shrink`` may look like: it wanders ``wobble`` off the
    centre line, touches the object with its smaller radius and pushes it to the goal."""
    b = TrajectoryBuilder((0.2, 0.0))
    xs = np.linspace(0.2, 1.2 - 0.15 - (0.2 - shrink), 30)
    b.move(np.column_stack([xs, wobble * np.sin(np.linspace(0.0, 3.0, len(xs)))]))
    end = b.position
    b.move(np.vstack([end, [end[0], 0.0]]))
    grasp = b.position
    offset = np.array([1.2, 0.0]) - grasp
    b.grasp("obj", offset, False, Pose2D(1.2, 0.0))
    b.move(np.vstack([grasp, grasp + [0.4, 0.004], grasp + [0.8, 0.0]]))
    b.release(Pose2D(2.0, 0.0))
    times, agent, carried, offsets = b.arrays()
    return Plan("corridor", 0, times, agent, carried, offsets, list(b.steps), Statistics(), 1, goal_object="obj")


def test_agent_wide_corridor_plan_is_moved_onto_the_centre_line():
    scene = _corridor(0.4)
    small = _smaller_agents_plan(0.01, 0.008)
    assert not check_plan(scene, small).ok   # as made, it penetrates the walls and the object
    plan = contact_repair.repair(scene, small)
    report = check_plan(scene, plan)
    assert report.ok, report.summary()
    assert report.max_penetration < 0.0005
    assert np.abs(plan.agent[:, 1]).max() < 0.0005    # on the centre line
    assert plan.steps[0].pick_pose.x == pytest.approx(1.2)
    held = plan.agent[np.array([c == "obj" for c in plan.carried])]
    d = np.hypot(*(held[0] - [1.2 - 0.15, 0.0]))
    assert 0.2 - 1e-6 <= d <= 0.2 + contact_repair.CONTACT_GAP   # touches the object, not inside it


def test_points_with_room_are_left_alone():
    scene = _corridor(0.8)
    small = _smaller_agents_plan(0.01, 0.008)
    plan = contact_repair.repair(scene, small)
    assert check_plan(scene, plan).ok
    free = np.array([c == "" for c in plan.carried])
    # Away from the object the smaller agent's points already clear the walls: kept as they were,
    # none added between them.
    assert np.array_equal(plan.agent[free][:10], small.agent[:10])


def test_a_corridor_narrower_than_the_agent_is_refused():
    scene = _corridor(0.4, bump=0.01)
    with pytest.raises(NoSolutionError) as info:
        contact_repair.repair(scene, _smaller_agents_plan(0.01, 0.0))
    assert info.value.cause == "contact_repair"


def test_repair_stops_when_the_request_time_is_up():
    # A long plan takes seconds to repair: the request's deadline holds there too (it was
    # overrun by 6 s on a 65-move generated plan).
    from segman_ros.core.context import RunContext
    from segman_ros.core.errors import PlanningTimeout
    from segman_ros.core.options import PlannerOptions
    scene = _corridor(0.4)
    calls = []
    guard = RunContext(PlannerOptions(), 0, time_limit=0.0)   # already past its deadline
    guard.phase = "manipulation"

    def check():
        calls.append(1)
        guard.check()

    with pytest.raises(PlanningTimeout):
        contact_repair.repair(scene, _smaller_agents_plan(0.01, 0.008), check=check)
    assert len(calls) == 1
    assert check_plan(scene, contact_repair.repair(scene, _smaller_agents_plan(0.01, 0.008), check=lambda: None)).ok

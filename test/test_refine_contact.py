"""Refinement of plans made in contact: a walk after the last release (the contact repair's) no
longer keeps a plan from refinement, and a plan of the real agent in a corridor exactly as wide
as itself is refined at the contact margins (``refine_repaired``), where the ordinary margins
turn every carry down."""
import dataclasses

import numpy as np

from segman_ros.core.checker import check_plan
from segman_ros.core.context import RunContext
from segman_ros.core.options import PlannerOptions
from segman_ros.core.plan import Plan, Statistics, TrajectoryBuilder
from segman_ros.core.refine import plan_cycles, refine_plan, refine_repaired
from segman_ros.core.scene import Pose2D, scene_from_dict

# Test room of test_refine.py: the agent pushes obj from the left to the goal on the right.
ROOM = scene_from_dict({
    "name": "room", "bounds": {"x_min": -1, "x_max": 1, "y_min": -1, "y_max": 1},
    "agent": {"x": -0.6, "y": 0.0, "radius": 0.1},
    "goal_object": "obj", "goal": {"x": 0.6, "y": 0.0, "size": [0.2, 0.2]},
    "walls": [{"id": "top", "x": 0.0, "y": 0.7, "size": [2.0, 0.1]}],
    "objects": [{"id": "obj", "x": -0.2, "y": 0.0, "size": [0.2, 0.2]}],
})

# A corridor exactly as wide as the agent (the bounds), the object touching its floor.
CORRIDOR = scene_from_dict({
    "name": "corridor", "bounds": {"x_min": -1, "x_max": 1, "y_min": -0.1, "y_max": 0.1},
    "agent": {"x": -0.6, "y": 0.0, "radius": 0.1},
    "goal_object": "obj", "goal": {"x": 0.6, "y": 0.0, "size": [0.2, 0.2]},
    "walls": [],
    "objects": [{"id": "obj", "x": -0.2, "y": -0.025, "size": [0.15, 0.15]}],
})


def _carry(b: TrajectoryBuilder, offset, to) -> None:
    offset = np.asarray(offset, dtype=float)
    here = b.position
    b.grasp("obj", offset, False, Pose2D(*(here + offset)))
    b.move(np.linspace(here, np.asarray(to, dtype=float) - offset, 25))
    b.release(Pose2D(*map(float, to)))


def _plan(scene, b: TrajectoryBuilder) -> Plan:
    times, agent, carried, offsets = b.arrays()
    return Plan(scene.name, 0, times, agent, carried, offsets, list(b.steps), Statistics(), len(b.steps),
                goal_object="obj")


def test_a_walk_after_the_last_release_is_no_bar():
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.4, 0.0)])
    _carry(b, (0.2, 0.0), (0.1, 0.0))
    _carry(b, (0.2, 0.0), (-0.1, 0.0))      # back again
    _carry(b, (0.2, 0.0), (0.6, 0.0))
    b.move([(0.4, 0.0), (0.35, 0.0)])       # off the contact, as the repair leaves a plan
    plan = _plan(ROOM, b)
    assert check_plan(ROOM, plan).ok and plan_cycles(plan, ROOM) is not None
    refined = refine_plan(RunContext(PlannerOptions(), 0), ROOM, plan)
    assert refined.pick_and_place_count == 1
    report = check_plan(ROOM, refined)
    assert report.ok, report.summary()


def _corridor_plan() -> Plan:
    # A 1 cm move that frees nothing, then the carry to the goal: the agent pushes from the
    # left, touching the object's left face and both walls of the corridor.
    push = (0.175, -0.025)
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.375, 0.0)])
    _carry(b, push, (-0.19, -0.025))
    _carry(b, push, (0.6, -0.025))
    return _plan(CORRIDOR, b)


def test_a_zero_slack_plan_is_refined_at_the_contact_margins():
    plan = _corridor_plan()
    assert check_plan(CORRIDOR, plan).ok and plan.pick_and_place_count == 2
    options = PlannerOptions()
    # The ordinary margins: no carry is clear by them here, the plan comes back as it was
    # (unless the small move is absorbed, which the plan checker alone judges).
    no_absorbing = options.replace(refinement=dataclasses.replace(options.refinement, small_move=0.0))
    assert refine_plan(RunContext(no_absorbing, 0), CORRIDOR, _corridor_plan()).pick_and_place_count == 2
    absorbed = refine_plan(RunContext(options, 0), CORRIDOR, _corridor_plan())
    assert absorbed.pick_and_place_count == 1 and check_plan(CORRIDOR, absorbed, options).ok
    refined = refine_repaired(RunContext(options, 0, 60.0), CORRIDOR, plan)
    assert refined.pick_and_place_count == 1
    report = check_plan(CORRIDOR, refined, options)
    assert report.ok, report.summary()
    step = refined.steps[0]
    assert np.allclose([step.pick_pose.x, step.place_pose.x], [-0.2, 0.6])


def test_refine_repaired_stays_within_the_deadline():
    plan = _corridor_plan()
    guard = RunContext(PlannerOptions(), 0, 1e-9)   # the request's time is up
    refined = refine_repaired(guard, CORRIDOR, plan)
    assert refined is plan and refined.statistics.refine_stopped


def test_refine_repaired_counts_its_time_as_refinement():
    plan = _corridor_plan()
    refined = refine_repaired(RunContext(PlannerOptions(), 0, 60.0), CORRIDOR, plan)
    stats = refined.statistics
    assert stats.refine_merged == 1 and stats.refine_seconds > 0.0
    assert stats.phase_times["refine"] > 0.0

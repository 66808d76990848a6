"""The independent plan checker accepts a good hand-made plan and rejects bad ones."""
import dataclasses

import numpy as np
import pytest

from segman_ros.core.checker import check_plan
from segman_ros.core.plan import Plan, Statistics, TrajectoryBuilder
from segman_ros.core.scene import Pose2D, scene_from_dict

SCENE = scene_from_dict({
    "name": "line", "bounds": {"x_min": -1, "x_max": 1, "y_min": -1, "y_max": 1},
    "agent": {"x": -0.5, "y": 0.0, "radius": 0.1},
    "goal_object": "obj", "goal": {"x": 0.5, "y": 0.0, "size": [0.1, 0.1]},
    "walls": [{"id": "top", "x": 0.0, "y": 0.6, "size": [2.0, 0.1]}],
    "objects": [{"id": "obj", "x": 0.0, "y": 0.0, "size": [0.2, 0.2]},
                {"id": "other", "x": 0.0, "y": -0.6, "size": [0.2, 0.2]}],
})


def _plan(approach, offset=(0.2, 0.0), carry_to=(0.3, 0.0), release=True, extra=None) -> Plan:
    b = TrajectoryBuilder((-0.5, 0.0))
    b.move(approach)
    contact = np.array(approach[-1])
    b.grasp("obj", offset, False, Pose2D(*(contact + offset)))
    b.move(np.linspace(contact, carry_to, 20))
    if release:
        end = np.array(carry_to) + offset
        b.release(Pose2D(float(end[0]), float(end[1])))
    if extra is not None:
        b.move(extra)
    times, agent, carried, offsets = b.arrays()
    return Plan("line", 0, times, agent, carried, offsets, list(b.steps), Statistics(), 2, goal_object="obj")


GOOD_APPROACH = [(-0.5, 0.0), (-0.2, 0.0)]


def test_good_plan_passes():
    plan = _plan(GOOD_APPROACH, extra=[(0.3, 0.0), (0.3, -0.3)])
    report = check_plan(SCENE, plan)
    assert report.ok, report.summary()
    assert report.samples > 100


def test_agent_through_a_wall_is_a_penetration():
    plan = _plan([(-0.5, 0.0), (-0.5, 0.6), (-0.2, 0.0)])
    report = check_plan(SCENE, plan)
    assert not report.ok
    assert any(v.kind == "penetration" and "top" in v.message for v in report.violations)


def test_agent_through_another_object_is_a_penetration():
    plan = _plan([(-0.5, 0.0), (0.0, -0.45), (-0.2, 0.0)])
    assert any(v.kind == "penetration" and "other" in v.message for v in check_plan(SCENE, plan).violations)


def test_teleporting_object_is_rejected():
    # A grasp at an offset that does not match where the object is: it would jump 10 cm.
    plan = _plan(GOOD_APPROACH, offset=(0.3, 0.0), carry_to=(0.2, 0.0))
    kinds = {v.kind for v in check_plan(SCENE, plan).violations}
    assert "jump" in kinds


def test_carrying_without_contact_is_rejected():
    # Agent 0.1 m short of the object's face, offset consistent with the object's position.
    plan = _plan([(-0.5, 0.0), (-0.3, 0.0)], offset=(0.3, 0.0), carry_to=(0.2, 0.0))
    assert any(v.kind == "contact" for v in check_plan(SCENE, plan).violations)


def test_wrong_end_is_rejected():
    plan = _plan(GOOD_APPROACH, carry_to=(0.1, 0.0))
    report = check_plan(SCENE, plan)
    assert [v.kind for v in report.violations] == ["goal"]


def test_ending_while_holding_is_rejected():
    plan = _plan(GOOD_APPROACH, release=False)
    kinds = {v.kind for v in check_plan(SCENE, plan).violations}
    assert "grasp" in kinds


def test_carried_object_through_a_wall():
    from segman_ros.core.scene import scene_to_dict
    data = scene_to_dict(SCENE)
    data["walls"].append({"id": "post", "x": 0.35, "y": 0.25, "size": [0.1, 0.1]})
    scene = scene_from_dict(data)
    # The agent passes below the post; the carried object (offset up) hits it.
    b = TrajectoryBuilder((-0.5, 0.0))
    b.move([(-0.5, 0.0), (-0.2, 0.0)])
    b.grasp("obj", (0.2, 0.0), False, Pose2D(0.0, 0.0))
    b.move([(-0.2, 0.0), (-0.2, 0.25), (0.3, 0.25), (0.3, 0.0)])
    b.release(Pose2D(0.5, 0.0))
    times, agent, carried, offsets = b.arrays()
    plan = Plan("line", 0, times, agent, carried, offsets, list(b.steps), Statistics(), 2, goal_object="obj")
    violations = check_plan(scene, plan).violations
    assert any(v.kind == "penetration" and "'obj' and wall 'post'" in v.message for v in violations)


def test_time_must_increase_and_steps_must_match():
    plan = _plan(GOOD_APPROACH)
    plan.times[5] = plan.times[4]
    assert any(v.kind == "time" for v in check_plan(SCENE, plan).violations)
    plan = _plan(GOOD_APPROACH)
    plan.steps[0] = dataclasses.replace(plan.steps[0], place_pose=Pose2D(0.0, 0.0))
    assert any(v.kind == "steps" for v in check_plan(SCENE, plan).violations)
    plan = _plan(GOOD_APPROACH)
    plan.steps.clear()
    assert any(v.kind == "steps" for v in check_plan(SCENE, plan).violations)


def test_moving_while_grasping_is_rejected():
    plan = _plan(GOOD_APPROACH)
    g = next(i for i, c in enumerate(plan.carried) if c)
    plan.agent[g] = plan.agent[g] + [0.05, 0.0]
    kinds = {v.kind for v in check_plan(SCENE, plan).violations}
    assert "grasp" in kinds


def test_does_not_use_the_planner_geometry():
    import segman_ros.core.checker as checker_module
    source = open(checker_module.__file__).read()
    assert "geometry" not in {name for name in dir(checker_module)}
    assert "from .geometry" not in source and "import geometry" not in source


@pytest.mark.parametrize("bad", ["nan", "short"])
def test_malformed_trajectories(bad):
    plan = _plan(GOOD_APPROACH)
    if bad == "nan":
        plan.agent[3, 0] = float("nan")
    else:
        plan.carried = plan.carried[:-1]
    assert not check_plan(SCENE, plan).ok


def test_exact_touch_is_not_a_penetration():
    # fcl's signed distance reported this touching configuration as 0.51 m deep (found by the
    # planner in Wall, seed 2): the checker must confirm penetrations with exact geometry.
    ox, oy = 1.62646855, -1.49298417
    scene = scene_from_dict({
        "name": "touch", "bounds": {"x_min": -1.95, "x_max": 1.95, "y_min": -1.95, "y_max": 1.95},
        "agent": {"x": 1.67396855, "y": -1.0, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": ox, "y": oy, "size": [0.2, 0.2]},
        "objects": [{"id": "obj", "x": ox, "y": oy, "size": [0.3, 0.3]}]})
    b = TrajectoryBuilder((1.67396855, -1.0))
    b.move([(1.67396855, -1.0), (1.67396855, oy + 0.35)])
    times, agent, carried, offsets = b.arrays()
    plan = Plan("touch", 0, times, agent, carried, offsets, [], Statistics(), 0, goal_object="obj")
    report = check_plan(scene, plan)
    assert report.ok, report.summary()


def test_exactly_touching_sphere_and_box_does_not_abort():
    # This pair made fcl's signed distance throw an uncaught C++ error (the whole process died
    # while checking a PCG 1 Hard plan); the checker must measure it as contact, not abort.
    import subprocess
    import sys
    code = """
import numpy as np
from segman_ros.core import checker
from segman_ros.core.plan import Plan, Statistics
from segman_ros.core.scene import scene_from_dict
ax, ay = -0.55140027929131352202, 1.2809474335583144189
scene = scene_from_dict({"bounds": {"x_min": -2, "x_max": 2, "y_min": -2, "y_max": 2},
    "agent": {"x": ax, "y": ay, "radius": 0.15}, "goal_object": "obj",
    "goal": {"x": 1.5, "y": -1.5, "size": [0.2, 0.2]}, "walls": [],
    "objects": [{"id": "obj", "x": -0.41733883983614949997, "y": 1.527028980451585527, "size": [0.2, 0.2]}]})
plan = Plan("touch", 0, np.array([0.0, 1.0]), np.array([[ax, ay], [ax, ay]]), ["", ""], np.zeros((2, 2)),
            [], Statistics(), 0)
report = checker.check_plan(scene, plan)
print(sorted({v.kind for v in report.violations}))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    kinds = out.stdout.strip()
    assert "penetration" not in kinds and "goal" in kinds  # contact is fine; the goal is not reached

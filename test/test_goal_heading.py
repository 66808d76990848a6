"""A goal may ask for a heading with a tolerance: the scene file and message fields, the errors,
the checker, and a plan that meets it."""
import dataclasses
import math

import pytest

from segman_ros.core import scene as sc
from segman_ros.core.checker import check_plan
from segman_ros.core.errors import ErrorCode, GoalInvalidError, SceneError
from segman_ros.core.options import PlannerOptions
from segman_ros.core.planner import plan as plan_scene


def _corner(goal_extra: dict, object_yaw_deg: float = 0.0) -> dict:
    data = sc.scene_to_dict(sc.load_builtin_scene("corner"))
    data["goal"].update(goal_extra)
    data["objects"][0]["yaw_deg"] = object_yaw_deg
    return data


def test_heading_is_read_written_and_wraps():
    scene = sc.scene_from_dict(_corner({"yaw_deg": 90.0, "yaw_tolerance_deg": 10.0}, object_yaw_deg=82.0))
    assert scene.goal.yaw == pytest.approx(math.pi / 2)
    assert scene.goal.yaw_tolerance == pytest.approx(math.radians(10))
    again = sc.scene_from_dict(sc.scene_to_dict(scene))
    assert again.goal == scene.goal
    # Headings wrap: 358 degrees is 1 degree from -1 degree, not 359.
    wrapped = sc.scene_from_dict(_corner({"yaw_deg": -1.0, "yaw_tolerance_deg": 1.5}, object_yaw_deg=358.0))
    assert wrapped.goal.heading_error(wrapped.object("obj").pose.yaw) == pytest.approx(math.radians(1.0))
    assert sc.scene_from_dict(sc.scene_to_dict(sc.load_builtin_scene("corner"))).goal.yaw is None


def test_a_heading_the_object_lacks_is_goal_invalid():
    with pytest.raises(GoalInvalidError) as info:
        sc.scene_from_dict(_corner({"yaw_deg": 90.0, "yaw_tolerance_deg": 5.0}))
    err = info.value
    assert err.code == ErrorCode.GOAL_INVALID and err.field == "goal.yaw_deg"
    assert "90.0 +- 5.0" in err.message and "without turning" in err.message
    # Half a turn is a different heading, even for a square box.
    with pytest.raises(GoalInvalidError):
        sc.scene_from_dict(_corner({"yaw_deg": 180.0, "yaw_tolerance_deg": 1.0}))


@pytest.mark.parametrize("extra, field", [
    ({"yaw_tolerance_deg": 5.0}, "goal.yaw_tolerance_deg"),                    # a tolerance of nothing
    ({"yaw_deg": 0.0, "yaw_tolerance_deg": 200.0}, "goal.yaw_tolerance_deg"),  # beyond half a turn
    ({"yaw_deg": 0.0, "yaw_tolerance_deg": -1.0}, "goal.yaw_tolerance_deg"),
    ({"yaw_deg": float("nan")}, "goal.yaw_deg"),
])
def test_bad_heading_fields_are_named(extra, field):
    with pytest.raises(SceneError) as info:
        sc.scene_from_dict(_corner(extra))
    assert info.value.field == field and info.value.code == ErrorCode.INVALID_SCENE


def test_plan_meets_the_heading_and_the_checker_holds_it():
    scene = sc.scene_from_dict(_corner({"yaw_deg": 3.0, "yaw_tolerance_deg": 5.0}))
    options = PlannerOptions()
    plan = plan_scene(scene, options, seed=0, time_limit=60)
    assert check_plan(scene, plan, options).ok
    # The same plan against a goal asking for another heading (built unvalidated, as a caller's
    # stale scene could be): the checker reports the heading and nothing else.
    other = dataclasses.replace(scene, goal=dataclasses.replace(scene.goal, yaw=math.radians(45.0)))
    report = check_plan(other, plan, options)
    assert not report.ok
    assert [v.kind for v in report.violations] == ["goal"] and "heading" in report.violations[0].message

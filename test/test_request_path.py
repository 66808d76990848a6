"""The request path (core/request.py, ROS-free) and the error registry (core/errors.py)."""
import math

import pytest

from segman_ros.core import errors
from segman_ros.core.errors import ERRORS, ErrorCode, PlanningError
from segman_ros.core.options import PlannerOptions
from segman_ros.core.request import FAILED_PHASES, BuiltinScenes, GoalSpec, PlanningJob, PlanRequest, make_job
from segman_ros.core.scene import load_builtin_scene


class Scenes(BuiltinScenes):
    """Built-in scenes, plus an inline and a topic scene."""

    def __init__(self, inline=None, latest=None):
        self._inline, self._latest = inline, latest

    def inline(self):
        return self._inline

    def latest(self):
        if self._latest is None:
            return super().latest()
        return self._latest, 2.5


def _job(**fields):
    return make_job(PlanRequest(**fields), PlannerOptions(), Scenes(load_builtin_scene("lock"),
                                                                    load_builtin_scene("wall")))


def _error(**fields) -> PlanningError:
    with pytest.raises(PlanningError) as info:
        _job(**fields)
    return info.value


def test_every_code_has_its_class():
    assert set(ERRORS) == set(ErrorCode) - {ErrorCode.NONE}
    for code, cls in ERRORS.items():
        assert cls.code == code and issubclass(cls, PlanningError)
    assert errors.error_class(999) is errors.InternalError


@pytest.mark.parametrize("error", [
    errors.UnknownObjectError("goal_object", "'x' is not a movable object"),
    errors.PlanningTimeout("late", phase="manipulation", origin="deadline"),
    errors.BusyError("busy", "queue", "queue"),
    errors.InternalError("crash", "planning", "worker"),
    errors.SceneError("walls[0].size[1]", "must be positive"),
], ids=lambda e: type(e).__name__)
def test_errors_cross_a_process_boundary_as_plain_data(error):
    back = errors.error_from_dict(error.to_dict())
    assert type(back) is type(error) and back.code == error.code
    assert (back.message, back.phase, back.origin) == (error.message, error.phase, error.origin)
    assert getattr(back, "field", None) == getattr(error, "field", None)


def test_defaults_come_from_the_parameters():
    params = PlannerOptions(seed=7, time_limit=12.0)
    job = make_job(PlanRequest(scene_name="corner"), params, Scenes())
    assert (job.seed, job.time_limit, job.scene_source, job.scene_age) == (7, 12.0, "builtin", 0.0)
    job = make_job(PlanRequest(scene_name="corner", seed=3, time_limit=math.nan), params, Scenes())
    assert (job.seed, job.time_limit) == (3, 12.0)
    job = make_job(PlanRequest(scene_name="corner", seed=0, time_limit=0.5), params, Scenes())
    assert (job.seed, job.time_limit) == (0, 0.5)


def test_overrides_apply_before_the_defaults_are_read():
    job = _job(scene_name="corner", overrides=(("seed", "5"), ("alpha", "0.5")))
    assert job.seed == 5 and job.options.alpha == 0.5


def test_scene_sources():
    assert _job(use_inline_scene=True).scene.name == "lock"
    job = _job()
    assert job.scene.name == "wall" and job.scene_source == "topic" and job.scene_age == 2.5
    with pytest.raises(errors.NoSceneError) as info:
        make_job(PlanRequest(), PlannerOptions(), Scenes())
    assert info.value.phase == "request" and info.value.origin == "request"


def test_goal_and_relocatable_overrides():
    job = _job(scene_name="two_blocks", relocatable=("obj1",))
    assert job.scene.relocatable == ("obj1",)
    spec = GoalSpec(0.0, 0.0, math.pi / 2, 0.3, 0.3)
    assert _job(scene_name="corner", goal=spec).scene.goal.x == 0.0


@pytest.mark.parametrize("fields,code,phase", [
    (dict(scene_name="corner", use_inline_scene=True), ErrorCode.INVALID_REQUEST, "request"),
    (dict(scene_name="maze_medium"), ErrorCode.INVALID_SCENE, "validation"),
    (dict(scene_name="corner", goal_object="ghost"), ErrorCode.UNKNOWN_OBJECT, "validation"),
    (dict(scene_name="two_blocks", relocatable=("nobody",)), ErrorCode.UNKNOWN_OBJECT, "validation"),
    (dict(scene_name="corner", goal=GoalSpec(0, 0, 0.3, 0.2, 0.2)), ErrorCode.INVALID_SCENE, "validation"),
    (dict(scene_name="corner", overrides=(("alpha", "lots"),)), ErrorCode.INVALID_OVERRIDE, "request"),
    (dict(scene_name="corner", time_limit=math.inf), ErrorCode.INVALID_REQUEST, "request"),
])
def test_request_errors_name_their_phase_and_origin(fields, code, phase):
    error = _error(**fields)
    assert error.code == code and error.phase == phase and error.origin == "request"
    assert phase in FAILED_PHASES


def test_the_checks_run_in_request_order():
    # A conflicting request is refused before its scene name is looked up ...
    assert _error(scene_name="maze_medium", use_inline_scene=True).code == ErrorCode.INVALID_REQUEST
    # ... and the scene before the overrides.
    assert _error(scene_name="maze_medium", overrides=(("alpha", "x"),)).code == ErrorCode.INVALID_SCENE


def test_a_job_survives_plain_data():
    job = _job(scene_name="lock", seed=4, overrides=(("rrt_step_sizes", "[0.1, 0.05]"),))
    back = PlanningJob.from_dict(job.to_dict())
    assert back == job


def test_a_job_runs_with_any_planner_object():
    calls = []

    class Recorder:
        def plan(self, scene, options, **kwargs):
            calls.append((scene.name, kwargs["seed"], kwargs["time_limit"]))
            return "plan"

    assert _job(scene_name="corner", seed=2).run(planner=Recorder()) == "plan"
    assert calls == [("corner", 2, 60.0)]


# ----------------------------------------------------------------------------- strict values, limits

@pytest.mark.parametrize("limit,words", [(0.001, "below the minimum of 0.1 s"), (0.099, "below the minimum"),
                                         (3600.5, "above the maximum of 3600 s"), (1e9, "above the maximum"),
                                         (1e308, "above the maximum")])
def test_a_time_limit_outside_the_parameter_range_is_refused_with_the_limit(limit, words):
    # main raised 0.001 s silently to 0.05 s (in the worker) and planned 1e9 s
    error = _error(scene_name="corner", time_limit=limit)
    assert error.code == ErrorCode.INVALID_REQUEST and error.phase == "request" and words in error.message


def test_time_limits_at_the_ends_of_the_range_are_kept():
    from segman_ros.core.request import MAX_TIME_LIMIT, MIN_TIME_LIMIT
    assert (MIN_TIME_LIMIT, MAX_TIME_LIMIT) == (0.1, 3600.0)
    assert _job(scene_name="corner", time_limit=0.1).time_limit == 0.1
    assert _job(scene_name="corner", time_limit=3600.0).time_limit == 3600.0
    assert _job(scene_name="corner", time_limit=-5.0).time_limit == PlannerOptions().time_limit


def test_a_garbage_boolean_override_is_invalid():
    error = _error(scene_name="corner", overrides=(("reference_node_score", "banana"),))
    assert error.code == ErrorCode.INVALID_OVERRIDE and error.phase == "request"
    assert _job(scene_name="corner", overrides=(("reference_node_score", "off"),)).options.reference_node_score is False


def test_overrides_once_each():
    error = _error(scene_name="corner", overrides=(("alpha", "0.1"), ("alpha", "0.2")))
    assert error.code == ErrorCode.INVALID_OVERRIDE and "twice" in error.message
    error = _error(scene_name="corner", overrides=tuple((f"k{i}", "1") for i in range(1000)))
    assert error.code == ErrorCode.INVALID_OVERRIDE and "at most" in error.message


@pytest.mark.parametrize("fields,field", [
    (dict(scene_name="x" * 100_000), "scene_name"),
    (dict(scene_name="corner\nWARN fake log line"), "scene_name"),
    (dict(scene_name="corner\x00"), "scene_name"),
    (dict(scene_name="corner", goal_object="g" * 256), "goal_object_id"),
    (dict(scene_name="corner", goal_object="obj\r"), "goal_object_id"),
    (dict(scene_name="two_blocks", relocatable=("obj1", "r" * 300)), "relocatable_ids[1]"),
    (dict(scene_name="two_blocks", relocatable=tuple(f"o{i}" for i in range(1000))), "relocatable_ids"),
])
def test_over_long_names_and_control_characters_are_invalid_scenes(fields, field):
    # main: a 100 kB scene_name gave INTERNAL "File name too long" with the scene directory's path
    error = _error(**fields)
    assert error.code == ErrorCode.INVALID_SCENE and error.field == field and error.phase == "validation"
    assert len(error.message) < 300 and "\n" not in error.message and "\r" not in error.message
    assert "\x00" not in error.message


def test_name_limit_is_255_bytes():
    from segman_ros.core.scene import MAX_NAME_BYTES
    assert MAX_NAME_BYTES == 255
    assert _error(scene_name="c" * 255).code == ErrorCode.INVALID_SCENE  # no such scene, but a name
    assert "no built-in scene" in _error(scene_name="c" * 255).message
    assert "bytes" in _error(scene_name="\u00e9" * 128).message  # 256 bytes in UTF-8


def test_errors_never_show_the_scene_directory():
    from segman_ros.core.scene import builtin_scene_dir
    root = str(builtin_scene_dir().parents[1])
    for fields in (dict(scene_name="maze_medium"), dict(scene_name="x" * 5000), dict(scene_name="corner\x00"),
                   dict(scene_name="..")):
        assert root not in _error(**fields).message


@pytest.mark.parametrize("yaw", [math.nan, math.inf, -math.inf, 1e300])
def test_a_non_finite_goal_yaw_is_refused(yaw):
    # main accepted NaN and inf (the multiple-of-90 check skipped non-finite values) and planned
    error = _error(scene_name="corner", goal=GoalSpec(0.0, 0.0, yaw, 0.3, 0.3))
    assert error.code == ErrorCode.INVALID_SCENE and error.field == "goal[0].pose.theta"


def test_the_deadline_runs_from_the_arrival():
    clock = [100.0]
    job = make_job(PlanRequest(scene_name="corner", time_limit=2.0), PlannerOptions(), Scenes(),
                   arrival=99.5, clock=lambda: clock[0])
    assert job.deadline == 101.5 and job.time_limit == 2.0
    # planning ends early enough to answer and record (corner: 5 boxes)
    assert job.planning_deadline == pytest.approx(101.5 - 0.03 - 5 * 0.0003)
    offline = make_job(PlanRequest(scene_name="corner"), PlannerOptions(), Scenes())
    assert offline.deadline is None and offline.planning_deadline is None and offline.reserve == 0.0
    clock[0] = 101.44  # reading the request used up the time
    with pytest.raises(errors.PlanningTimeout) as info:
        make_job(PlanRequest(scene_name="corner", time_limit=2.0), PlannerOptions(), Scenes(),
                 arrival=99.5, clock=lambda: clock[0])
    assert info.value.phase == "validation" and info.value.origin == "deadline"
    assert "time limit of 2 s leaves no time" in info.value.message and info.value.phase in FAILED_PHASES

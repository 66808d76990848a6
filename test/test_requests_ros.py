"""The node's request path over messages (ros/requests.answer) with stand-in runners, no graph:
what the node and `segman replay` both run. Also the plan <-> response round trip."""
import math

import numpy as np
import pytest

pytest.importorskip("segman_msgs.srv")

from diagnostic_msgs.msg import KeyValue  # noqa: E402
from segman_msgs.msg import Box  # noqa: E402
from segman_msgs.srv import PlanManipulation  # noqa: E402

from segman_ros.core import errors  # noqa: E402
from segman_ros.core.errors import ErrorCode  # noqa: E402
from segman_ros.core.options import NodeOptions, PlannerOptions  # noqa: E402
from segman_ros.core.plan import PickPlaceStep, Plan, Statistics  # noqa: E402
from segman_ros.core.quality import plan_quality  # noqa: E402
from segman_ros.core.scene import Pose2D, load_builtin_scene  # noqa: E402
from segman_ros.ros import conversions, requests  # noqa: E402


def _plan(scene) -> Plan:
    """A small plan of the goal object: approach, grasp at point 2, carry, release."""
    agent = np.array([[1.6, -1.6], [1.2, -1.2], [0.8, -0.8], [0.4, -0.4], [0.1, -0.1]])
    obj = scene.object(scene.goal_object)
    carried = ["", "", obj.id, obj.id, obj.id]
    offset = (obj.pose.x - agent[2, 0], obj.pose.y - agent[2, 1])
    offsets = np.array([[0, 0], [0, 0], offset, offset, offset], dtype=float)
    step = PickPlaceStep(obj.id, False, obj.pose, Pose2D(0.1 + offset[0], -0.1 + offset[1]), 0, 4)
    return Plan(scene_name=scene.name, seed=3, times=np.arange(5.0), agent=agent, carried=carried,
                offsets=offsets, steps=[step], statistics=Statistics(rrt_calls=2, optimizer_calls=1),
                reference_pick_and_place_count=1, planning_time=0.1, goal_object=scene.goal_object)


def _answer(request, run, params=PlannerOptions()):
    response = PlanManipulation.Response(seed=int(request.seed))
    outcome = requests.answer(request, response, params, NodeOptions(), requests.MessageScenes(request), run)
    return response, outcome


def test_a_plan_fills_the_response_and_round_trips():
    scene = load_builtin_scene("corner")
    jobs = []

    def run(job):
        jobs.append(job)
        return _plan(job.scene).to_dict()

    request = PlanManipulation.Request(scene_name="corner", seed=3,
                                       overrides=[KeyValue(key="subgoal_threshold", value="4")])
    response, outcome = _answer(request, run)
    assert response.success and response.error_code == 0 and response.seed == 3 and not response.failed_phase
    (job,) = jobs
    assert job.options.subgoal_threshold == 4 and job.time_limit == PlannerOptions().time_limit
    back = conversions.plan_from_response(response, scene)
    original = _plan(scene)
    assert np.allclose(back.agent, original.agent) and back.carried == original.carried
    assert [(s.object_id, s.first_point, s.last_point) for s in back.steps] == \
        [(s.object_id, s.first_point, s.last_point) for s in original.steps]
    assert back.pick_and_place_count == original.pick_and_place_count
    assert outcome.plan is not None and outcome.error is None
    node = NodeOptions()
    quality = plan_quality(original, scene, node.max_velocity, node.max_acceleration)
    st = response.statistics
    assert st.obstacle_relocations == 0 and st.pick_and_place_count == 1
    assert st.agent_path_length == pytest.approx(1.5 * math.sqrt(2))         # (1.6, -1.6) -> (0.1, -0.1)
    assert st.goal_object_path_length == st.object_path_length == pytest.approx(0.7 * math.sqrt(2))  # from point 2
    end = response.trajectory.points[-1].time_from_start
    assert st.trajectory_duration == pytest.approx(end.sec + end.nanosec * 1e-9, abs=1e-9)
    assert st.trajectory_duration > 0 and st.trajectory_duration == pytest.approx(quality.trajectory_duration)
    assert st.min_displacement == st.median_displacement == pytest.approx(0.7 * math.sqrt(2))
    assert st.min_displacement == pytest.approx(quality.min_displacement)


@pytest.mark.parametrize("error", [cls("from the worker", "manipulation", "planner")
                                   for code, cls in errors.ERRORS.items()
                                   if not issubclass(cls, errors.SceneError)] +
                         [errors.UnknownObjectError("objects", "no such object")],
                         ids=lambda e: e.code.name)
def test_every_planning_error_fills_the_error_fields(error):
    def run(job):
        raise error
    response, outcome = _answer(PlanManipulation.Request(scene_name="corner", seed=1), run)
    assert not response.success and response.error_code == error.code
    assert response.error_msg == error.message and response.failed_phase == error.phase
    assert response.seed == 1 and outcome.error is error and not outcome.bug


def test_request_failures_return_the_seed_that_would_have_been_used_and_name_the_phase():
    never = pytest.fail
    params = PlannerOptions(seed=7)
    response, outcome = _answer(PlanManipulation.Request(scene_name="corner", goal_object_id="ghost"), never, params)
    # seed -1 asks for the seed parameter: the failure says which seed that is (main returned -1)
    assert (response.error_code, response.failed_phase, response.seed) == (ErrorCode.UNKNOWN_OBJECT, "validation", 7)
    assert outcome.error.origin == "request"
    bad_override = [KeyValue(key="reference_node_score", value="banana")]
    response, _ = _answer(PlanManipulation.Request(scene_name="corner", overrides=bad_override), never, params)
    assert (response.error_code, response.failed_phase, response.seed) == (ErrorCode.INVALID_OVERRIDE, "request", 7)
    response, _ = _answer(PlanManipulation.Request(scene_name="corner", seed=3, time_limit=math.nan,
                                                   overrides=bad_override), never, params)
    assert response.seed == 3
    goal = Box(size_x=0.2, size_y=0.2)
    goal.pose.theta = 0.3
    response, _ = _answer(PlanManipulation.Request(scene_name="corner", goal=[goal]), never)
    assert response.error_code == ErrorCode.INVALID_SCENE and "theta" in response.error_msg
    response, _ = _answer(PlanManipulation.Request(scene_name="corner", time_limit=math.inf), never)
    assert (response.error_code, response.failed_phase) == (ErrorCode.INVALID_REQUEST, "request")
    response, _ = _answer(PlanManipulation.Request(), never)
    assert response.error_code == ErrorCode.NO_SCENE


def test_a_bug_is_internal_with_its_stage():
    def run(job):
        return {"not": "a plan"}
    response, outcome = _answer(PlanManipulation.Request(scene_name="corner"), run)
    assert response.error_code == ErrorCode.INTERNAL and response.failed_phase == "response"
    assert outcome.bug and outcome.error.origin == "node"


def test_the_scene_message_is_known_only_once_chosen():
    request = PlanManipulation.Request(use_inline_scene=True,
                                       scene=conversions.scene_to_msg(load_builtin_scene("corner")))
    request.scene.walls[0].boxes[0].size_y = 0.0
    scenes = requests.MessageScenes(request)
    response = PlanManipulation.Response()
    requests.answer(request, response, PlannerOptions(), NodeOptions(), scenes, pytest.fail)
    assert response.error_code == ErrorCode.INVALID_SCENE and scenes.message is None  # nothing to record
    request = PlanManipulation.Request(scene_name="corner", goal_object_id="ghost")
    scenes = requests.MessageScenes(request)
    requests.answer(request, response, PlannerOptions(), NodeOptions(), scenes, pytest.fail)
    assert scenes.message is not None and scenes.message.name == "corner"  # recorded with the failure


# ----------------------------------------------------------------------------- limits on the message path

def _inline(scene_name="corner"):
    return PlanManipulation.Request(use_inline_scene=True,
                                    scene=conversions.scene_to_msg(load_builtin_scene(scene_name)))


def test_an_oversized_inline_scene_is_refused_before_it_is_converted():
    import time
    request = _inline()
    request.time_limit = 1.0
    wall = request.scene.walls[0]
    request.scene.walls = [wall] * 100_000  # main converted and validated all of them: 4.95 s
    arrival = time.monotonic()
    scenes = requests.MessageScenes(request)
    response = PlanManipulation.Response()
    outcome = requests.answer(request, response, PlannerOptions(), NodeOptions(), scenes, pytest.fail,
                              arrival=arrival)
    assert time.monotonic() - arrival < 0.5  # microseconds of work; generous for a loaded machine
    assert response.error_code == ErrorCode.INVALID_SCENE and response.failed_phase == "validation"
    assert "'walls'" in response.error_msg and "at most 1000" in response.error_msg
    assert scenes.message is None and outcome.job is None  # nothing converted, nothing to record
    request.scene.walls = [wall]
    request.scene.objects[0].boxes = [request.scene.objects[0].boxes[0]] * 17
    requests.answer(request, response, PlannerOptions(), NodeOptions(), requests.MessageScenes(request),
                    pytest.fail)
    assert "objects[0].parts" in response.error_msg


def test_the_runner_gets_the_deadline_from_the_arrival():
    jobs = []

    def run(job):
        jobs.append(job)
        raise errors.PlanningTimeout("no plan within the time limit of 1.7 s", "manipulation", "planner")

    response = PlanManipulation.Response()
    request = PlanManipulation.Request(scene_name="corner", time_limit=2.0)
    import time
    arrival = time.monotonic()
    requests.answer(request, response, PlannerOptions(), NodeOptions(), requests.MessageScenes(request), run,
                    arrival=arrival)
    assert jobs[0].deadline == pytest.approx(arrival + 2.0)
    assert response.error_code == ErrorCode.TIMEOUT and response.failed_phase == "manipulation"
    assert "time limit of 2 s counts from its arrival" in response.error_msg


def test_yaw_limits_are_the_same_for_node_and_worker():
    from segman_ros.core.request import PlanningJob
    from segman_ros.core.scene import MAX_YAW
    request = _inline("lock")
    request.scene.walls[0].pose.theta = 20_000.0
    response, _ = _answer(request, pytest.fail)
    # main passed this, then the worker refused walls[0].yaw_deg = 1.146e6 (degrees nobody sent)
    assert response.error_code == ErrorCode.INVALID_SCENE
    assert "walls[0].pose.theta" in response.error_msg and "20000" in response.error_msg
    # Whatever the node accepts, the worker (which reads the job as plain data, in degrees) accepts:
    # the limit itself (ten full turns: the wall's geometry is that of yaw 0) survives the round trip.
    for yaw in (MAX_YAW, -MAX_YAW, MAX_YAW * (1 - 1e-12), 2 * math.pi):
        request = _inline("corner")
        wall = request.scene.walls[0]
        wall.pose.theta = yaw
        jobs = []
        response, _ = _answer(request, lambda job: jobs.append(job) or _plan(job.scene).to_dict())
        assert response.success, response.error_msg
        assert PlanningJob.from_dict(jobs[0].to_dict()).scene.walls[0].pose.yaw == pytest.approx(wall.pose.theta)


@pytest.mark.parametrize("theta", [math.nan, math.inf])
def test_a_non_finite_goal_yaw_is_refused_on_both_paths(theta):
    goal = Box(size_x=0.2, size_y=0.2)
    goal.pose.theta = theta
    response, _ = _answer(PlanManipulation.Request(scene_name="corner", goal=[goal]), pytest.fail)
    assert response.error_code == ErrorCode.INVALID_SCENE and "goal[0].pose.theta" in response.error_msg
    request = _inline()
    request.scene.goal.pose.theta = theta
    response, _ = _answer(request, pytest.fail)
    assert response.error_code == ErrorCode.INVALID_SCENE and "goal.pose.theta" in response.error_msg


@pytest.mark.parametrize("fields", [
    dict(scene_name="corner", overrides=[KeyValue(key="reference_node_score", value="banana")]),
    dict(scene_name="corner", overrides=[KeyValue(key="nope", value="1")]),
    dict(scene_name="corner", time_limit=math.inf),
    dict(scene_name="corner", time_limit=0.001),
    dict(scene_name="corner", time_limit=1e9),
    dict(scene_name="x" * 100_000),
    dict(scene_name="corner", use_inline_scene=True),
    dict(scene_name="corner", goal_object_id="ghost"),
    dict(),
], ids=["bool", "key", "inf", "tiny", "huge", "long_name", "both", "ghost", "no_scene"])
def test_every_early_failure_names_a_documented_phase(fields):
    from segman_ros.core.request import FAILED_PHASES
    response, outcome = _answer(PlanManipulation.Request(**fields), pytest.fail)
    assert not response.success and response.failed_phase in FAILED_PHASES
    assert response.error_code not in (ErrorCode.INTERNAL, ErrorCode.NONE) and not outcome.bug
    assert response.seed == PlannerOptions().seed and len(response.error_msg) < 3000


def test_a_tiny_time_limit_is_refused_with_the_minimum():
    response, _ = _answer(PlanManipulation.Request(scene_name="corner", time_limit=0.001), pytest.fail)
    assert response.error_code == ErrorCode.INVALID_REQUEST and "minimum of 0.1 s" in response.error_msg


def test_responses_carry_no_absolute_paths_of_this_machine():
    from pathlib import Path

    import segman_ros
    root = str(Path(segman_ros.__file__).resolve().parents[1])

    def run(job):
        raise errors.InternalError(f"planner raised ValueError: x\n  File \"{root}/segman_ros/core/plan.py\", "
                                   f"line 3\n" + "y" * 10_000, "planning", "planner")
    response, _ = _answer(PlanManipulation.Request(scene_name="corner"), run)
    assert root not in response.error_msg and "segman_ros/core/plan.py" in response.error_msg
    assert len(response.error_msg) < 4100
    response, _ = _answer(PlanManipulation.Request(scene_name="nothing_like_it"), pytest.fail)
    assert root not in response.error_msg and "/" not in response.error_msg

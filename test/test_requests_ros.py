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

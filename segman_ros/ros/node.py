"""The ``segman_planner`` node: a thin ROS 2 shell over the planning core.

Graph interface (names relative to the node; defaults shown for node name ``segman_planner``):

* subscribes ``scene`` (``segman_msgs/Scene``; reliable, transient local, depth 1) and keeps the
  latest one; a response reports how old the scene it planned on was (``scene_age``);
* serves ``~/plan`` (``segman_msgs/srv/PlanManipulation``, i.e. ``/segman_planner/plan``);
* serves the action ``~/plan`` (``segman_msgs/action/PlanManipulation``) with feedback (phase,
  elapsed time, pick-and-places so far, search nodes expanded) and cancel;
* publishes ``trajectory`` (``trajectory_msgs/JointTrajectory``, transient local) and
  ``markers`` (``visualization_msgs/MarkerArray``, transient local) for each successful plan;
* records each plan (parameter ``record``) as a rosbag2 MCAP bag under ``bag_dir``.

Plans run in a worker process (``worker.py``) that is ended at the deadline; the node keeps
answering parameter requests and cancels meanwhile. A request that arrives while a plan runs
gets ``BUSY``, or waits when ``queue_size`` allows.
"""
from __future__ import annotations

import dataclasses
import itertools
import json
import sys
import threading
import time

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from segman_msgs.action import PlanManipulation as PlanAction
from segman_msgs.msg import Scene as SceneMsg
from segman_msgs.srv import PlanManipulation
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from .. import __version__
from ..core import options as opts
from ..core.errors import (BusyError, ErrorCode, InvalidOverrideError, InvalidRequestError,
                           NoSceneError, PlanningError)
from ..core.options import NodeOptions, PlannerOptions
from ..core.scene import load_builtin_scene, scene_to_dict
from . import bag, conversions
from .qos import LATCHED
from .worker import PlanWorker



def _descriptor(field: dataclasses.Field, read_only: bool) -> ParameterDescriptor:
    meta = field.metadata
    d = ParameterDescriptor(description=meta["description"], read_only=read_only or meta["read_only"])
    default = field.default
    if isinstance(default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(default, int):
        d.type = ParameterType.PARAMETER_INTEGER
        if meta["min"] is not None:
            d.integer_range = [IntegerRange(from_value=int(meta["min"]), to_value=int(meta["max"]), step=0)]
    elif isinstance(default, float):
        d.type = ParameterType.PARAMETER_DOUBLE
        if meta["min"] is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(meta["min"]),
                                                         to_value=float(meta["max"]), step=0.0)]
    elif isinstance(default, str):
        d.type = ParameterType.PARAMETER_STRING
    elif isinstance(default, tuple):
        d.type = (ParameterType.PARAMETER_STRING_ARRAY if default and isinstance(default[0], str)
                  else ParameterType.PARAMETER_DOUBLE_ARRAY)
    return d


def _ros_default(value):
    return list(value) if isinstance(value, tuple) else value


class PlannerNode(Node):
    def __init__(self, name: str = "segman_planner"):
        super().__init__(name)
        self._group = ReentrantCallbackGroup()
        # queue_size, joint names and frame shape the node at start: read-only.
        for cls, read_only in ((NodeOptions, {"queue_size", "worker_start_timeout"}), (PlannerOptions, set())):
            for f in dataclasses.fields(cls):
                self.declare_parameter(f.name, _ros_default(f.default), _descriptor(f, f.name in read_only))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        node_opts = self.node_options()
        self._slots = threading.BoundedSemaphore(1 + node_opts.queue_size)
        self._run_lock = threading.Lock()
        self._request_ids = itertools.count(1)
        self._latest_scene: tuple[SceneMsg, float] | None = None
        self._scene_lock = threading.Lock()
        self._worker = PlanWorker(
            start_timeout=node_opts.worker_start_timeout,
            on_start=lambda pid: self.get_logger().info(f"planning worker started (pid {pid})"))

        self.create_subscription(SceneMsg, "scene", self._on_scene, LATCHED, callback_group=self._group)
        self._trajectory_pub = self.create_publisher(JointTrajectory, "trajectory", LATCHED)
        self._marker_pub = self.create_publisher(MarkerArray, "markers", LATCHED)
        self.create_service(PlanManipulation, "~/plan", self._on_service, callback_group=self._group)
        self._action = ActionServer(self, PlanAction, "~/plan", execute_callback=self._on_action,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=lambda _handle: CancelResponse.ACCEPT,
                                    callback_group=self._group)
        # Start the worker now so the first request does not pay for its imports.
        threading.Thread(target=self._warm_worker, daemon=True).start()
        self.get_logger().info(f"segman_planner {__version__} ready: service and action "
                               f"{self.resolve_service_name('~/plan')}")

    # ------------------------------------------------------------------ parameters
    def node_options(self) -> NodeOptions:
        return NodeOptions(**{f.name: self._param(f) for f in dataclasses.fields(NodeOptions)})

    def planner_options(self) -> PlannerOptions:
        return PlannerOptions(**{f.name: self._param(f) for f in dataclasses.fields(PlannerOptions)})

    def _param(self, f: dataclasses.Field):
        value = self.get_parameter(f.name).value
        return tuple(value) if isinstance(f.default, tuple) else value

    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name in opts.FIELDS:
                try:
                    opts.parse_option(p.name, p.value)
                except InvalidOverrideError as exc:
                    return SetParametersResult(successful=False, reason=exc.message)
            elif p.name in opts.NODE_FIELDS:
                field = opts.NODE_FIELDS[p.name]
                lo, hi = field.metadata["min"], field.metadata["max"]
                if lo is not None and not (lo <= p.value <= hi):
                    return SetParametersResult(successful=False,
                                               reason=f"{p.name}: {p.value} is outside [{lo}, {hi}]")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def _on_scene(self, msg: SceneMsg) -> None:
        with self._scene_lock:
            self._latest_scene = (msg, time.monotonic())
        self.get_logger().info(f"scene '{msg.name}' received ({len(msg.objects)} objects)")

    def _warm_worker(self) -> None:
        try:
            self._worker.start()
        except PlanningError as exc:
            self.get_logger().warning(f"planning worker did not warm up: {exc.message}")

    # ------------------------------------------------------------------ service and action
    def _on_service(self, request, response):
        return self._handle(request, response, feedback=None, canceled=None)

    def _on_action(self, goal_handle):
        start = time.monotonic()
        result = PlanAction.Result()

        def feedback(info: dict) -> None:
            goal_handle.publish_feedback(conversions.feedback_msg(info, time.monotonic() - start))

        self._handle(goal_handle.request, result, feedback=feedback,
                     canceled=lambda: goal_handle.is_cancel_requested)
        if result.error_code == ErrorCode.CANCELED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _handle(self, request, response, feedback, canceled):
        request_id = next(self._request_ids)
        started = time.monotonic()
        node_opts = self.node_options()
        response.seed = int(request.seed)
        if not self._slots.acquire(blocking=False):
            error = BusyError("another plan is running and the queue is full (parameter queue_size)", "queue")
            return self._fail(request_id, response, error, started)
        try:
            with self._run_lock:
                scene_msg = scene = options = None
                try:
                    scene_msg, scene, scene_age = self._select_scene(request)
                    scene = conversions.apply_request(scene, request)
                    options = self.planner_options()
                    if request.overrides:
                        options = options.with_overrides({kv.key: kv.value for kv in request.overrides})
                    seed = int(request.seed) if request.seed >= 0 else options.seed
                    time_limit = float(request.time_limit) if request.time_limit > 0 else options.time_limit
                    response.seed = seed
                    response.scene_age = scene_age
                    deadline = started + time_limit
                    job = {"scene": scene_to_dict(scene), "options": options.as_dict(), "seed": seed,
                           "time_limit": time_limit}
                    plan_dict = self._worker.plan(job, deadline, on_progress=feedback, is_canceled=canceled)
                    stamp = self.get_clock().now().to_msg()
                    plan = conversions.fill_response(response, plan_dict, scene, node_opts, stamp)
                    response.planning_time = time.monotonic() - started
                except PlanningError as error:
                    self._fail(request_id, response, error, started)
                except Exception as exc:  # a bug in this layer must not kill the node
                    self._fail(request_id, response,
                               PlanningError(f"{type(exc).__name__}: {exc}", "node"), started)
                    return response
                if response.success:
                    markers = conversions.plan_markers(scene, plan, node_opts.frame_id, stamp)
                    self._trajectory_pub.publish(response.trajectory)
                    self._marker_pub.publish(markers)
                else:
                    markers = None
                if node_opts.record and scene_msg is not None:
                    self._record(request_id, node_opts, scene_msg, request, response, markers, options)
        finally:
            self._slots.release()
        if response.success:
            self.get_logger().info(f"request {request_id}: planned in {response.planning_time:.2f} s, "
                                   f"{len(response.steps)} pick-and-places")
        return response

    def _fail(self, request_id: int, response, error: PlanningError, started: float):
        response.success = False
        response.error_code = int(error.code)
        response.error_msg = error.message
        response.failed_phase = error.phase
        response.planning_time = time.monotonic() - started
        self.get_logger().warning(f"request {request_id}: {error.code.name}: {error.message}")
        return response

    def _select_scene(self, request):
        """(scene message, validated core scene, scene age in s) that a request names."""
        if request.scene_name:
            if request.use_inline_scene:
                raise InvalidRequestError("give either scene_name or use_inline_scene, not both", "request")
            scene = load_builtin_scene(request.scene_name)
            msg, age = conversions.scene_to_msg(scene, self.get_clock().now().to_msg()), 0.0
        elif request.use_inline_scene:
            msg, age = request.scene, 0.0
            scene = conversions.scene_from_msg(msg)
        else:
            with self._scene_lock:
                latest = self._latest_scene
            if latest is None:
                raise NoSceneError("no scene received yet on the scene topic; publish one, or give "
                                   "scene_name or an inline scene", "request")
            msg, received = latest
            age = time.monotonic() - received
            scene = conversions.scene_from_msg(msg)
        return msg, scene, age

    # ------------------------------------------------------------------ recording
    def _record(self, request_id, node_opts, scene_msg, request, response, markers, options) -> None:
        now = self.get_clock().now().nanoseconds
        ns = self.get_fully_qualified_name()
        records = [bag.BagRecord(f"{ns}/scene", scene_msg, now),
                   bag.BagRecord(f"{ns}/plan/request", request_as_service(request), now + 1),
                   bag.BagRecord(f"{ns}/plan/response", response_as_service(response), now + 2)]
        if response.success:
            records.append(bag.BagRecord(f"{ns}/trajectory", response.trajectory, now + 3))
            records.append(bag.BagRecord(f"{ns}/markers", markers, now + 4))
        custom = {"segman_version": __version__, "request_id": str(request_id), "seed": str(response.seed),
                  "parameters": json.dumps(options.as_dict() if options is not None else {}),
                  "node_parameters": json.dumps(dataclasses.asdict(node_opts))}
        try:
            path = bag.write_bag(node_opts.bag_dir, bag.unique_bag_name(f"plan_{request_id:04d}"), records, custom)
            response.bag_path = str(path)
        except Exception as exc:  # recording is a side effect: the plan still goes back
            response.recording_error = f"{type(exc).__name__}: {exc}"
            self.get_logger().warning(f"request {request_id}: recording failed: {response.recording_error}")

    def destroy_node(self):
        self._worker.stop()
        return super().destroy_node()


def request_as_service(request) -> PlanManipulation.Request:
    """The request as the service's type (an action goal carries the same fields)."""
    if isinstance(request, PlanManipulation.Request):
        return request
    return conversions.copy_fields(request, PlanManipulation.Request())


def response_as_service(response) -> PlanManipulation.Response:
    if isinstance(response, PlanManipulation.Response):
        return response
    return conversions.copy_fields(response, PlanManipulation.Response())


def main(argv: list[str] | None = None) -> int:
    rclpy.init(args=sys.argv if argv is None else argv)
    node = PlannerNode()
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

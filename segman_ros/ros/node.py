"""The ``segman_planner`` node: a thin ROS 2 shell over the planning core.

Graph interface (names relative to the node; defaults shown for node name ``segman_planner``):

* subscribes ``scene`` (``segman_msgs/Scene``; reliable, transient local, depth 1) and keeps the
  latest one; a response reports how old the scene it planned on was (``scene_age``);
* serves ``~/plan`` (``segman_msgs/srv/PlanManipulation``, i.e. ``/segman_planner/plan``);
* serves the action ``~/plan`` (``segman_msgs/action/PlanManipulation``) with feedback (phase,
  elapsed time, pick-and-places so far, search nodes expanded) and cancel;
* publishes ``trajectory`` (``trajectory_msgs/JointTrajectory``, transient local) and
  ``markers`` (``visualization_msgs/MarkerArray``, transient local) for each successful plan;
* publishes ``~/worker`` (``diagnostic_msgs/DiagnosticStatus``, transient local): the planning
  worker's state (values ``state``: idle, planning or stopped; ``pid``: its process id, 0 when
  none; ``request``: the request it plans), so tools and tests find the worker without the log;
* records each plan (parameter ``record``) as a rosbag2 MCAP bag under ``bag_dir``.

Parameters: one per leaf option of ``NodeOptions`` and ``PlannerOptions`` (``ros/parameters.py``;
options inside a group are ``<group>.<field>`` and read-only). A request goes through
``ros/requests.answer`` (``core/request.make_job``), the path ``segman replay`` re-runs.

Plans run in a worker process (``worker.py``) that is ended at the deadline; the node keeps
answering parameter requests and cancels meanwhile. A request that arrives while a plan runs
gets ``BUSY``, or waits when ``queue_size`` allows.
"""
from __future__ import annotations

import itertools
import shutil
import sys
import threading
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from segman_msgs.action import PlanManipulation as PlanAction
from segman_msgs.msg import Scene as SceneMsg
from segman_msgs.srv import PlanManipulation
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from .. import version
from ..core.errors import BusyError, ErrorCode, PlanningError
from ..core.options import NODE_FIELDS, NodeOptions, PlannerOptions
from ..core.scene import shown
from . import bag, conversions, parameters, requests
from .qos import LATCHED
from .session import forward_python_logging, ros_session
from .worker import PlanWorker, child_main

# Node parameters that shape the node at start: read-only. ``bag_dir`` too: no peer on the
# domain may point the node's writes somewhere else while it runs.
START_ONLY = ("queue_size", "worker_start_timeout", "bag_dir")
STALE_BAG_AGE = 60.0  # s: a temporary bag folder untouched this long was left by an interrupted write


class PlannerNode(Node):
    def __init__(self, name: str = "segman_planner", *, context=None, worker_target=child_main):
        """``worker_target``: the worker process's main function (tests wrap it: ``ros/faults.py``)."""
        super().__init__(name, context=context)
        self._group = ReentrantCallbackGroup()
        for cls, read_only in ((NodeOptions, START_ONLY), (PlannerOptions, ())):
            for d in parameters.declarations(cls, read_only):
                self.declare_parameter(d.name, d.default, d.descriptor)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        node_opts = self.node_options()
        self.planner_options()  # a bad value from a parameter file stops the node here, by name
        for name in clean_stale_bags(node_opts.bag_dir):
            self.get_logger().info(f"removed the interrupted bag {name} from {node_opts.bag_dir}")
        self._provenance = {"segman_version": version.package_version(), "git_commit": version.git_commit()}
        self._slots = threading.BoundedSemaphore(1 + node_opts.queue_size)
        self._run_lock = threading.Lock()
        self._request_ids = itertools.count(1)
        self._current_request = 0
        self._announced_pid = None
        self._latest_scene: tuple[SceneMsg, float] | None = None
        self._scene_lock = threading.Lock()

        self.create_subscription(SceneMsg, "scene", self._on_scene, LATCHED, callback_group=self._group)
        self._trajectory_pub = self.create_publisher(JointTrajectory, "trajectory", LATCHED)
        self._marker_pub = self.create_publisher(MarkerArray, "markers", LATCHED)
        self._worker_pub = self.create_publisher(DiagnosticStatus, "~/worker", LATCHED)
        self._worker = PlanWorker(start_timeout=node_opts.worker_start_timeout, on_state=self._on_worker_state,
                                  target=worker_target)
        self._on_worker_state("stopped", None)
        self.create_service(PlanManipulation, "~/plan", self._on_service, callback_group=self._group)
        self._action = ActionServer(self, PlanAction, "~/plan", execute_callback=self._on_action,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=lambda _handle: CancelResponse.ACCEPT,
                                    callback_group=self._group)
        # Start the worker now so the first request does not pay for its imports.
        threading.Thread(target=self._warm_worker, daemon=True).start()
        self.get_logger().info(f"segman_planner {self._provenance['segman_version']} ready: service and action "
                               f"{self.resolve_service_name('~/plan')}")

    # ------------------------------------------------------------------ parameters
    def node_options(self) -> NodeOptions:
        return parameters.options_from(NodeOptions, self._value)

    def planner_options(self) -> PlannerOptions:
        return parameters.options_from(PlannerOptions, self._value)

    def _value(self, name: str):
        return self.get_parameter(name).value

    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            cls = NodeOptions if p.name in NODE_FIELDS else PlannerOptions
            reason = parameters.check(cls, p.name, p.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ the worker
    @property
    def worker_pid(self) -> int | None:
        """The planning worker's process id (None while none runs)."""
        return self._worker.pid

    def _on_worker_state(self, state: str, pid: int | None) -> None:
        if state == "idle" and pid is not None and pid != self._announced_pid:
            self._announced_pid = pid
            self.get_logger().info(f"planning worker started (pid {pid})")
        request = str(self._current_request) if state == "planning" else ""
        msg = DiagnosticStatus(level=DiagnosticStatus.OK, name=f"{self.get_fully_qualified_name()}: planning worker",
                               message=state, values=[KeyValue(key="state", value=state),
                                                      KeyValue(key="pid", value=str(pid or 0)),
                                                      KeyValue(key="request", value=request)])
        try:
            self._worker_pub.publish(msg)
        except Exception:  # shutting down: nobody to tell
            pass

    def _warm_worker(self) -> None:
        try:
            self._worker.start()
        except PlanningError as exc:
            self.get_logger().warning(f"planning worker did not warm up: {exc.message}")

    # ------------------------------------------------------------------ inputs
    def _on_scene(self, msg: SceneMsg) -> None:
        with self._scene_lock:
            self._latest_scene = (msg, time.monotonic())
        self.get_logger().info(f"scene '{shown(msg.name)}' received ({len(msg.objects)} objects)")

    def _latest(self):
        with self._scene_lock:
            return self._latest_scene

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
        started, received_ns = time.monotonic(), self.get_clock().now().nanoseconds
        node_opts = self.node_options()
        response.seed = requests.early_seed(request, self.planner_options())
        if not self._slots.acquire(blocking=False):
            error = BusyError("another plan is running and the queue is full (parameter queue_size)",
                              phase="queue", origin="queue")
            conversions.fill_error(response, error)
            response.planning_time = time.monotonic() - started
            self._log_failure(request_id, error)
            return response
        try:
            with self._run_lock:
                now = lambda: self.get_clock().now().to_msg()  # noqa: E731
                scenes = requests.MessageScenes(request, self._latest, now)
                params = self.planner_options()

                def run(job) -> dict:
                    self._current_request = request_id
                    return self._worker.plan(job.to_dict(), job.planning_deadline,
                                             on_progress=feedback, is_canceled=canceled)

                outcome = requests.answer(request, response, params, node_opts, scenes, run, now, arrival=started)
                response.planning_time = time.monotonic() - started
                if outcome.error is not None:
                    self._log_failure(request_id, outcome.error)
                    if outcome.bug:
                        return response
                markers, published_ns = None, 0
                if response.success:
                    markers = conversions.plan_markers(outcome.job.scene, outcome.plan, node_opts.frame_id,
                                                       response.trajectory.header.stamp)
                    published_ns = self.get_clock().now().nanoseconds
                    self._trajectory_pub.publish(response.trajectory)
                    self._marker_pub.publish(markers)
                if node_opts.record and scenes.message is not None:
                    options = outcome.job.options if outcome.job is not None else params
                    latest = self._latest()  # the scene's receive time when it came from the topic
                    scene_ns = (received_ns - int((started - latest[1]) * 1e9)
                                if latest is not None and latest[0] is scenes.message else received_ns)
                    self._record(request_id, node_opts, scenes.message, request, response, markers, options,
                                 (scene_ns, received_ns, published_ns))
        finally:
            self._slots.release()
        if response.success:
            self.get_logger().info(f"request {request_id}: planned in {response.planning_time:.2f} s, "
                                   f"{len(response.steps)} pick-and-places")
        return response

    def _log_failure(self, request_id: int, error: PlanningError) -> None:
        """Every failure: one warning with the request id, the code, the phase and the origin."""
        where = f" in phase {error.phase}" if error.phase else ""
        source = f" (from {error.origin})" if error.origin else ""
        self.get_logger().warning(f"request {request_id}: {error.code.name}{where}{source}: {error.message}")

    # ------------------------------------------------------------------ recording
    def _record(self, request_id, node_opts, scene_msg, request, response, markers, options, stamps) -> None:
        """The plan as a bag, under the live names and with the times messages were received or
        sent: the scene (``/scene``), the call as service events (``<service>/_service_event``:
        request received, response sent; an action goal is recorded as the same call), and the
        published trajectory and markers."""
        scene_ns, received_ns, published_ns = stamps
        sent_ns = max(self.get_clock().now().nanoseconds, published_ns, received_ns)
        events = self.resolve_service_name("~/plan") + "/_service_event"
        records = [
            bag.BagRecord(self.resolve_topic_name("scene"), scene_msg, scene_ns),
            bag.BagRecord(events, bag.service_event(PlanManipulation, bag.REQUEST_RECEIVED, received_ns, request_id,
                                                    request=request_as_service(request)), received_ns),
            bag.BagRecord(events, bag.service_event(PlanManipulation, bag.RESPONSE_SENT, sent_ns, request_id,
                                                    response=response_as_service(response)), sent_ns)]
        if response.success:
            records.append(bag.BagRecord(self._trajectory_pub.topic_name, response.trajectory, published_ns))
            records.append(bag.BagRecord(self._marker_pub.topic_name, markers, published_ns))
        custom = bag.custom_data(request_id=request_id, seed=response.seed, options=options,
                                 node_options=node_opts, provenance=self._provenance)
        try:
            path = bag.write_bag(node_opts.bag_dir, bag.unique_bag_name(f"plan_{request_id:04d}"), records, custom)
            response.bag_path = str(path)
        except Exception as exc:  # recording is a side effect: the plan still goes back
            response.recording_error = f"{type(exc).__name__}: {exc}"
            self.get_logger().warning(f"request {request_id}: recording failed: {response.recording_error}")

    def destroy_node(self):
        self._worker.stop()
        return super().destroy_node()


def clean_stale_bags(bag_dir: str, older_than: float = STALE_BAG_AGE) -> list[str]:
    """Remove the temporary folders (``.plan_*.tmp``) that interrupted writes left in ``bag_dir``
    and that nobody touched for ``older_than`` s (a node sharing the folder may be writing a
    fresh one); return their names. A missing or unreadable folder is left to recording."""
    removed = []
    try:
        candidates = list(Path(bag_dir).glob(".plan_*.tmp"))
    except OSError:
        return removed
    now = time.time()
    for path in candidates:
        try:
            if path.is_dir() and not path.is_symlink() and now - path.stat().st_mtime >= older_than:
                shutil.rmtree(path)
                removed.append(path.name)
        except OSError:
            pass
    return removed


def request_as_service(request) -> PlanManipulation.Request:
    """The request as the service's type (an action goal carries the same fields)."""
    if isinstance(request, PlanManipulation.Request):
        return request
    return conversions.copy_fields(request, PlanManipulation.Request())


def response_as_service(response) -> PlanManipulation.Response:
    if isinstance(response, PlanManipulation.Response):
        return response
    return conversions.copy_fields(response, PlanManipulation.Response())


def main(argv: list[str] | None = None, worker_target=child_main) -> int:
    forward_python_logging()
    with ros_session(lambda context: PlannerNode(context=context, worker_target=worker_target),
                     args=sys.argv if argv is None else argv, quiet_interrupt=True) as node:
        executor = MultiThreadedExecutor(num_threads=4, context=node.context)
        executor.add_node(node)
        executor.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())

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
import os
import shutil
import signal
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
from ..core import errors
from ..core.errors import BusyError, ErrorCode, PlanningError
from ..core.options import NODE_FIELDS, NodeOptions, PlannerOptions
from ..core.request import make_job
from ..core.scene import shown
from . import bag, conversions, parameters, requests
from .qos import LATCHED, REQUESTS
from .session import forward_python_logging, ros_session
from .worker import PlanWorker, child_main

# Node parameters that shape the node at start: read-only. ``bag_dir`` too: no peer on the
# domain may point the node's writes somewhere else while it runs.
START_ONLY = ("queue_size", "worker_start_timeout", "worker_memory_mb", "bag_dir")
STALE_BAG_AGE = 60.0  # s: a temporary bag folder untouched this long was left by an interrupted write
# Executor threads besides those a plan or a waiting request may hold: parameter services,
# cancels, goal responses, BUSY answers, the scene subscription.
SPARE_THREADS = 4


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
        self.capacity = 1 + node_opts.queue_size  # requests that may hold a slot: one plans, the others wait
        self._slots = threading.BoundedSemaphore(self.capacity)
        self._run_lock = threading.Lock()
        self._closing = threading.Event()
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
                                  target=worker_target, memory_mb=node_opts.worker_memory_mb)
        self._on_worker_state("stopped", None)
        self.create_service(PlanManipulation, "~/plan", self._on_service, qos_profile=REQUESTS,
                            callback_group=self._group)
        self._action = ActionServer(self, PlanAction, "~/plan", execute_callback=self._on_action,
                                    goal_callback=self._on_goal,
                                    cancel_callback=lambda _handle: CancelResponse.ACCEPT,
                                    goal_service_qos_profile=REQUESTS, result_service_qos_profile=REQUESTS,
                                    cancel_service_qos_profile=REQUESTS, callback_group=self._group)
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
            if not self._closing.is_set():  # ended by the shutdown: nothing to tell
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
    def executor_threads(self) -> int:
        """Threads the node's executor needs so that parameters and cancels never wait: one for
        each request that may hold a slot (planning or waiting) plus ``SPARE_THREADS``."""
        return self.capacity + SPARE_THREADS

    def _on_service(self, request, response):
        arrival = time.monotonic()
        if not self._slots.acquire(blocking=False):
            return self._busy(request, response, arrival)
        return self._handle(request, response, feedback=None, canceled=None, arrival=arrival)

    def _busy(self, request, response, arrival):
        request_id = next(self._request_ids)
        error = BusyError("another plan is running and the queue is full (parameter queue_size)",
                          phase="queue", origin="queue")
        response.seed = requests.early_seed(request, self.planner_options())
        conversions.fill_error(response, error)
        response.planning_time = time.monotonic() - arrival
        self._log_failure(request_id, error)
        return response

    def _on_goal(self, goal) -> GoalResponse:
        """Goal response: reject a goal that would get BUSY or that fails before planning (scene
        choice, scene, goal and relocatable ids, overrides, time limit: ``make_job``). An accepted
        goal holds a slot until its execution ends."""
        if self._closing.is_set() or not self._slots.acquire(blocking=False):
            self._busy(goal, PlanAction.Result(), time.monotonic())
            return GoalResponse.REJECT
        try:
            now = lambda: self.get_clock().now().to_msg()  # noqa: E731
            make_job(conversions.request_from_msg(goal), self.planner_options(),
                     requests.MessageScenes(goal, self._latest, now))
        except Exception as exc:
            self._slots.release()
            error = exc if isinstance(exc, PlanningError) else None
            if error is None:
                self.get_logger().warning(f"goal rejected: {type(exc).__name__}: {exc}")
            else:
                self._log_failure(next(self._request_ids), error, prefix="goal rejected, ")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_action(self, goal_handle):
        arrival = time.monotonic()
        start = time.monotonic()
        result = PlanAction.Result()

        def feedback(info: dict) -> None:
            goal_handle.publish_feedback(conversions.feedback_msg(info, time.monotonic() - start))

        self._handle(goal_handle.request, result, feedback=feedback,
                     canceled=lambda: goal_handle.is_cancel_requested, arrival=arrival)  # slot: _on_goal
        if result.error_code == ErrorCode.CANCELED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _wait_turn(self, canceled) -> PlanningError | None:
        """Wait (holding a slot) until no other plan runs; an error when the request was
        canceled or the node shuts down meanwhile."""
        while not self._run_lock.acquire(timeout=0.05):
            if canceled is not None and canceled():
                return errors.PlanningCanceled("canceled while waiting in the queue", phase="queue", origin="cancel")
            if self._closing.is_set():
                return errors.InternalError("the node is shutting down", phase="queue", origin="node")
        return None

    def _handle(self, request, response, feedback, canceled, arrival):
        """Answer a request that holds a slot (released here)."""
        request_id = next(self._request_ids)
        started = arrival
        # the wall-clock time of the arrival (bags stamp the request with it)
        received_ns = self.get_clock().now().nanoseconds - int((time.monotonic() - arrival) * 1e9)
        node_opts = self.node_options()
        response.seed = requests.early_seed(request, self.planner_options())
        try:
            error = self._wait_turn(canceled)
            if error is not None:
                conversions.fill_error(response, error)
                response.planning_time = time.monotonic() - started
                self._log_failure(request_id, error)
                return response
            try:
                now = lambda: self.get_clock().now().to_msg()  # noqa: E731
                scenes = requests.MessageScenes(request, self._latest, now)
                params = self.planner_options()

                def run(job) -> dict:
                    if time.monotonic() >= started + job.time_limit:  # it spent its time waiting
                        raise errors.PlanningTimeout("time limit reached while waiting in the queue",
                                                     phase="queue", origin="deadline")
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
                self._run_lock.release()
        finally:
            self._slots.release()
        if response.success:
            self.get_logger().info(f"request {request_id}: planned in {response.planning_time:.2f} s, "
                                   f"{len(response.steps)} pick-and-places")
        return response

    def _log_failure(self, request_id: int, error: PlanningError, prefix: str = "") -> None:
        """Every failure: one warning with the request id, the code, the phase and the origin."""
        where = f" in phase {error.phase}" if error.phase else ""
        source = f" (from {error.origin})" if error.origin else ""
        self.get_logger().warning(f"{prefix}request {request_id}: {error.code.name}{where}{source}: {error.message}")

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

    def begin_shutdown(self) -> None:
        """Refuse new goals, end waiting requests, end the worker (a plan running is answered
        INTERNAL or not at all)."""
        self._closing.set()
        self._worker.close()

    def destroy_node(self):
        self.begin_shutdown()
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


class StopSignals:
    """SIGINT and SIGTERM, once or any number of times, ask the node to stop; never an exception.

    Why a node started from a plain shell script sometimes ignored SIGINT: a background job of a
    non-interactive shell starts with SIGINT *ignored* (POSIX: without job control, asynchronous
    commands ignore SIGINT and SIGQUIT), so Python installs no KeyboardInterrupt handler and only
    rclpy's own C handler reacted, shutting the context down from its signal thread; when that
    raced with the executor waiting in ``rcl_wait`` (no timeout) in the main thread, nothing woke
    the main thread for 10-30 s. And where a Python handler did run, it depended on the main
    thread reaching the interpreter loop, and its KeyboardInterrupt could land anywhere
    (``destroy_node -> worker.stop -> proc.join``, an atexit hook).

    Here the node installs its own handlers for both, whatever disposition was inherited, with a
    wakeup fd: Python's C-level handler writes the signal's number to a pipe from whichever thread
    the signal reached, and a thread of ours blocked on that pipe sees it at once, whatever the
    main thread is doing. The first signal sets ``event`` (the main thread spins in
    ``SPIN_SLICE`` slices and then stops the node in order); if that has not ended the process
    within ``grace`` seconds, the watcher ends the worker (our child, by its pid) and the process
    with exit 0 (bags are renamed to their final name only when complete). Later signals change
    nothing; no KeyboardInterrupt is ever raised.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, grace: float = 1.5):
        self.event = threading.Event()
        self.received: list[int] = []
        self.grace = grace
        self.child_pid = lambda: None  # the worker's pid, for the last resort
        self._read_fd = self._write_fd = -1

    def install(self) -> "StopSignals":
        self._read_fd, self._write_fd = os.pipe()
        os.set_blocking(self._write_fd, False)
        for sig in self.SIGNALS:
            signal.signal(sig, self._handler)
        signal.set_wakeup_fd(self._write_fd, warn_on_full_buffer=False)
        threading.Thread(target=self._watch, name="segman-signals", daemon=True).start()
        return self

    def _handler(self, signum, _frame) -> None:  # the main thread, when it gets to it
        self._stop(signum)

    def _watch(self) -> None:
        while True:
            try:
                data = os.read(self._read_fd, 16)
            except OSError:
                return
            for signum in data:
                if signum in self.SIGNALS:
                    self._stop(signum)

    def _stop(self, signum: int) -> None:
        self.received.append(signum)
        if not self.event.is_set():
            self.event.set()
            threading.Thread(target=self._last_resort, name="segman-stop-grace", daemon=True).start()

    def ignore_from_now_on(self) -> None:
        """Everything is stopped: ignore further signals. Python resets handlers of its own to the
        default while the interpreter finalizes (a signal then would end the process with 130 or
        143), but leaves ignored signals ignored."""
        for sig in self.SIGNALS:
            signal.signal(sig, signal.SIG_IGN)

    def _last_resort(self) -> None:
        time.sleep(self.grace)
        pid = self.child_pid()
        if pid:
            try:
                os.kill(pid, signal.SIGKILL)  # our own worker process
            except OSError:
                pass
        os._exit(0)


SPIN_SLICE = 0.1  # s the main thread waits in rcl_wait before it looks at the stop signals


def main(argv: list[str] | None = None, worker_target=child_main) -> int:
    stop = StopSignals().install()  # before anything slow: a signal during start-up stops it too
    forward_python_logging()
    from rclpy.executors import ExternalShutdownException
    with ros_session(lambda context: PlannerNode(context=context, worker_target=worker_target),
                     args=sys.argv if argv is None else argv, quiet_interrupt=True,
                     signal_handlers=False) as node:
        stop.child_pid = lambda: node.worker_pid
        executor = MultiThreadedExecutor(num_threads=node.executor_threads(), context=node.context)
        executor.add_node(node)
        try:
            while not stop.event.is_set() and node.context.ok():
                executor.spin_once(timeout_sec=SPIN_SLICE)
        except ExternalShutdownException:
            pass
        node.get_logger().info("stopping" + (f" (signal {stop.received[0]})" if stop.received else ""))
        node.begin_shutdown()
        executor.shutdown(timeout_sec=0)
    stop.ignore_from_now_on()
    return 0


if __name__ == "__main__":
    sys.exit(main())

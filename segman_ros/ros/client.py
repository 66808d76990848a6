"""A client of a running segman_planner node, for our tools (stress) and tests."""
from __future__ import annotations

import os
import time


class PlannerClient:
    """Service, action and parameter clients of one planner node, in a context of their own
    (so several can live in one process, each on its own domain)."""

    def __init__(self, domain_id: int, node_name: str = "/segman_planner"):
        import rclpy
        from rcl_interfaces.srv import GetParameters, SetParameters
        from rclpy.action import ActionClient
        from rclpy.context import Context
        from segman_msgs.action import PlanManipulation as PlanAction
        from segman_msgs.srv import PlanManipulation

        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(f"segman_client_{os.getpid()}_{domain_id}", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        from .qos import REQUESTS
        # Deep response queues (qos.REQUESTS): every client of a service receives every response of
        # it and keeps its own; a shallow reader that is not being spun held up a burst's answers.
        self.plan_client = self.node.create_client(PlanManipulation, f"{node_name}/plan", qos_profile=REQUESTS)
        self.action_client = ActionClient(self.node, PlanAction, f"{node_name}/plan",
                                          goal_service_qos_profile=REQUESTS, result_service_qos_profile=REQUESTS,
                                          cancel_service_qos_profile=REQUESTS)
        self.get_params = self.node.create_client(GetParameters, f"{node_name}/get_parameters")
        self.set_params = self.node.create_client(SetParameters, f"{node_name}/set_parameters")
        self.Request = PlanManipulation.Request
        self.Goal = PlanAction.Goal
        # The node's planning worker (``~/worker``): every state received, oldest first.
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        self.worker_states: list[dict[str, str]] = []
        self.node.create_subscription(
            DiagnosticStatus, f"{node_name}/worker",
            lambda msg: self.worker_states.append({kv.key: kv.value for kv in msg.values}),
            QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))

    def wait_worker(self, predicate, since: int = 0, timeout: float = 60.0) -> dict[str, str]:
        """The first worker state received after the first ``since`` ones that satisfies
        ``predicate`` (values ``state``, ``pid``, ``request``); AssertionError after ``timeout``."""
        end = time.monotonic() + timeout
        while True:
            for state in self.worker_states[since:]:
                if predicate(state):
                    return state
            since = max(since, len(self.worker_states))
            if time.monotonic() > end:
                raise AssertionError(f"no such worker state within {timeout} s (last: "
                                     f"{self.worker_states[-1] if self.worker_states else None})")
            self.executor.spin_once(timeout_sec=0.1)

    def worker_pid(self, other_than: int | None = None, timeout: float = 60.0) -> int:
        """The pid of the node's running worker (waiting for one to run, and to differ from
        ``other_than``, e.g. one that was killed)."""
        def running(s):
            return s["state"] in ("idle", "planning") and int(s["pid"]) not in (0, other_than)
        while True:
            latest = self.worker_states[-1] if self.worker_states else None
            if latest is not None and running(latest):
                return int(latest["pid"])
            self.wait_worker(running, since=len(self.worker_states), timeout=timeout)

    def latest_worker_pid(self) -> int:
        """The last pid the node announced (0: none), without waiting."""
        self.executor.spin_once(timeout_sec=0.0)
        return int(self.worker_states[-1]["pid"]) if self.worker_states else 0

    def wait(self, future, timeout: float = 120.0):
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        if not future.done():
            raise AssertionError(f"no answer within {timeout} s")
        return future.result()

    def ready(self, timeout: float = 60.0) -> None:
        assert self.plan_client.wait_for_service(timeout_sec=timeout), "service did not appear"

    def plan(self, timeout: float = 120.0, **fields):
        return self.wait(self.plan_client.call_async(self.Request(**fields)), timeout)

    def plan_async(self, **fields):
        return self.plan_client.call_async(self.Request(**fields))

    def get_param(self, name: str):
        from rcl_interfaces.srv import GetParameters
        assert self.get_params.wait_for_service(timeout_sec=30)
        res = self.wait(self.get_params.call_async(GetParameters.Request(names=[name])), 30)
        return res.values[0]

    def set_param(self, name: str, value):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        assert self.set_params.wait_for_service(timeout_sec=30)
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.wait(self.set_params.call_async(req), 30).results[0]

    def close(self) -> None:
        self.action_client.destroy()
        self.node.destroy_node()
        self.executor.shutdown()
        self.rclpy.shutdown(context=self.context)

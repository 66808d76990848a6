"""Helpers for tests that talk to a live segman_planner process over localhost DDS."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from segman_ros import ros_env
from segman_ros.core.scene import load_builtin_scene, scene_from_dict, scene_to_dict

ROOT = Path(__file__).resolve().parents[1]


def start_node(processes, bag_dir: Path, *extra_args: str, domain_id: int | None = None,
               record: bool = True) -> tuple[subprocess.Popen, int, Path]:
    """Start the node with config/segman.yaml; return (process, domain id, log path)."""
    domain = domain_id if domain_id is not None else ros_env.fresh_domain_id()
    log = bag_dir.parent / f"node_{domain}.log"
    stream = open(log, "w")
    proc = processes.start(
        [sys.executable, "-m", "segman_ros.ros.node", "--ros-args", "--params-file",
         str(ROOT / "config" / "segman.yaml"), "-p", f"bag_dir:={bag_dir}",
         "-p", f"record:={'true' if record else 'false'}", *extra_args],
        domain_id=domain, stdout=stream, stderr=subprocess.STDOUT)
    return proc, domain, log


def wait_for_log(log: Path, text: str, timeout: float = 60.0, proc=None) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        content = log.read_text() if log.exists() else ""
        if text in content:
            return content
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"node exited with {proc.returncode}:\n{content}")
        time.sleep(0.1)
    raise AssertionError(f"'{text}' not in log within {timeout} s:\n{log.read_text()}")


class Client:
    """An rclpy client node in the test process (which conftest confined to localhost)."""

    def __init__(self, domain_id: int, node_name: str = "/segman_planner"):
        import rclpy
        from rclpy.action import ActionClient
        from rclpy.context import Context
        from rcl_interfaces.srv import GetParameters, SetParameters
        from segman_msgs.action import PlanManipulation as PlanAction
        from segman_msgs.srv import PlanManipulation

        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(f"segman_test_client_{domain_id}", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.plan_client = self.node.create_client(PlanManipulation, f"{node_name}/plan")
        self.action_client = ActionClient(self.node, PlanAction, f"{node_name}/plan")
        self.get_params = self.node.create_client(GetParameters, f"{node_name}/get_parameters")
        self.set_params = self.node.create_client(SetParameters, f"{node_name}/set_parameters")
        self.Request = PlanManipulation.Request
        self.Goal = PlanAction.Goal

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
        from rclpy.parameter import Parameter
        from rcl_interfaces.srv import SetParameters
        assert self.set_params.wait_for_service(timeout_sec=30)
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.wait(self.set_params.call_async(req), 30).results[0]

    def close(self) -> None:
        self.action_client.destroy()
        self.node.destroy_node()
        self.executor.shutdown()
        self.rclpy.shutdown(context=self.context)


def walled_in_goal():
    """Corner with its goal boxed in: no object path exists, and every Bi-RRT call runs to its limit."""
    d = scene_to_dict(load_builtin_scene("corner"))
    d["walls"] += [{"id": "box_v", "x": -1.1, "y": 1.55, "size": [0.1, 0.8]},
                   {"id": "box_h", "x": -1.55, "y": 1.1, "size": [0.9, 0.1]}]
    return scene_from_dict(d)


SLOW = [("rrt_time_limit", "5.0")]  # makes each failing Bi-RRT call of walled_in_goal take 5 s


def key_values(pairs):
    from diagnostic_msgs.msg import KeyValue
    return [KeyValue(key=k, value=v) for k, v in pairs]

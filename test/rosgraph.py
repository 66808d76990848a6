"""Helpers for tests that talk to a live segman_planner process over localhost DDS."""
from __future__ import annotations

import subprocess
import time
from pathlib import Path

from segman_ros import ros_env
from segman_ros.ros import launch
from segman_ros.ros.client import PlannerClient as Client  # noqa: F401  (re-exported for tests)
from segman_ros.core.scene import load_builtin_scene, scene_from_dict, scene_to_dict

ROOT = Path(__file__).resolve().parents[1]


def start_node(processes, bag_dir: Path, *extra_args: str, domain_id: int | None = None,
               record: bool = True) -> tuple[subprocess.Popen, int, Path]:
    """Start the node with config/segman.yaml; return (process, domain id, log path)."""
    domain = domain_id if domain_id is not None else ros_env.fresh_domain_id()
    log = bag_dir.parent / f"node_{domain}.log"
    proc = processes.start(launch.node_command(bag_dir, record, extra_args), domain_id=domain,
                           stdout=open(log, "w"), stderr=subprocess.STDOUT)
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

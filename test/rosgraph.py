"""Helpers for tests that talk to a live segman_planner process over localhost DDS."""
from __future__ import annotations

import contextlib
import os
import re
import subprocess
import time
from pathlib import Path

from segman_ros import ros_env
from segman_ros.ros import launch
from segman_ros.ros.worker import FAULT_DELAY_ENV
from segman_ros.ros.client import PlannerClient as Client  # noqa: F401  (re-exported for tests)

ROOT = Path(__file__).resolve().parents[1]


def start_node(processes, bag_dir: Path, *extra_args: str, domain_id: int | None = None,
               record: bool = True, fault_delay: float = 0.0) -> tuple[subprocess.Popen, int, Path]:
    """Start the node with config/segman.yaml; return (process, domain id, log path).

    fault_delay > 0: every plan first stalls that long in the worker, deaf to cancel (worker.py).
    """
    domain = domain_id if domain_id is not None else ros_env.fresh_domain_id()
    log = bag_dir.parent / f"node_{domain}.log"
    env = dict(os.environ, **({FAULT_DELAY_ENV: str(fault_delay)} if fault_delay > 0 else {}))
    proc = processes.start(launch.node_command(bag_dir, record, extra_args), domain_id=domain, env=env,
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


@contextlib.contextmanager
def running_node(bag_dir: Path, *extra_args: str, record: bool = True, fault_delay: float = 0.0):
    """A node (started, ready, worker warm) and a client of it; both stopped however the body ends.

    Yields (client, node process, log path).
    """
    from conftest import Processes
    procs = Processes()
    client = None
    try:
        proc, domain, log = start_node(procs, bag_dir, *extra_args, record=record, fault_delay=fault_delay)
        wait_for_log(log, "planning worker started", proc=proc)
        client = Client(domain)
        client.ready()
        yield client, proc, log
    finally:
        if client is not None:
            client.close()
        procs.stop_all()


def live_worker_pid(log: Path, timeout: float = 30.0) -> int:
    """The pid of the node's current planning worker once it is running (it restarts after a kill)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        pids = re.findall(r"planning worker started \(pid (\d+)\)", log.read_text())
        if pids:
            pid = int(pids[-1])
            try:
                state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
                if state != "Z":
                    return pid
            except OSError:
                pass
        time.sleep(0.1)
    raise AssertionError(f"no live planning worker within {timeout} s")

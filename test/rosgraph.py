"""Helpers for tests that talk to a live segman_planner process over localhost DDS."""
from __future__ import annotations

import contextlib
import subprocess
import time
from pathlib import Path

from segman_ros import ros_env
from segman_ros.ros import launch
from segman_ros.ros.client import PlannerClient as Client  # noqa: F401  (re-exported for tests)

ROOT = Path(__file__).resolve().parents[1]


def start_node(processes, bag_dir: Path, *extra_args: str, domain_id: int | None = None,
               record: bool = True, stall: float = 0.0) -> tuple[subprocess.Popen, int, Path]:
    """Start the node with config/segman.yaml; return (process, domain id, log path).

    stall > 0: the fault-injection node (segman_ros/ros/faults.py): every plan first stalls that
    long in the worker, deaf to cancel.
    """
    domain = domain_id if domain_id is not None else ros_env.fresh_domain_id()
    log = bag_dir.parent / f"node_{domain}.log"
    proc = processes.start(launch.node_command(bag_dir, record, extra_args, stall), domain_id=domain,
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
def running_node(bag_dir: Path, *extra_args: str, record: bool = True, stall: float = 0.0):
    """A node (started, ready, worker warm) and a client of it; both stopped however the body ends.

    Yields (client, node process, log path).
    """
    from conftest import Processes
    procs = Processes()
    client = None
    try:
        proc, domain, log = start_node(procs, bag_dir, *extra_args, record=record, stall=stall)
        client = Client(domain)
        client.ready()
        client.worker_pid()  # the worker is warm
        procs.note_shm()  # the node's participant exists now
        yield client, proc, log
    finally:
        if client is not None:
            client.close()
        procs.stop_all()


def wait_until_planning(client, since: int, timeout: float = 30.0) -> dict:
    """Wait until the node has handed a request to its worker (after the first ``since`` worker
    states the client received: ``since = len(client.worker_states)`` before sending it)."""
    return client.wait_worker(lambda s: s["state"] == "planning", since=since, timeout=timeout)

"""Shared test fixtures. Every ROS participant a test starts stays on localhost DDS."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from segman_ros import ros_env

ROOT = Path(__file__).resolve().parents[1]

# This pytest process and everything it starts: localhost discovery, a domain id of its own.
ros_env.apply_local_env()


class Processes:
    """Starts child processes in a localhost-only ROS environment and always stops them."""

    def __init__(self):
        self.children: list[subprocess.Popen] = []

    def start(self, args: list[str], domain_id: int | None = None, env: dict | None = None,
              **kwargs) -> subprocess.Popen:
        child_env = ros_env.local_env(domain_id, base=env)
        child_env.setdefault("PYTHONUNBUFFERED", "1")
        proc = subprocess.Popen(args, env=child_env, cwd=kwargs.pop("cwd", ROOT),
                                start_new_session=True, **kwargs)
        self.children.append(proc)
        return proc

    def python(self, code_or_args: list[str], **kwargs) -> subprocess.Popen:
        return self.start([sys.executable, *code_or_args], **kwargs)

    def stop_all(self) -> None:
        for proc in self.children:
            if proc.poll() is None:
                # Only our own child, by its PID (its session holds nothing else we did not start).
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    continue
        deadline = time.monotonic() + 5
        for proc in self.children:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait()


@pytest.fixture
def processes():
    procs = Processes()
    try:
        yield procs
    finally:
        procs.stop_all()

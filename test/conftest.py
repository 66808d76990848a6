"""Shared test fixtures. Every ROS participant a test starts stays on localhost DDS.

The suite cannot pass by skipping:
* A test needs ROS (the interface package segman_msgs, rclpy, a ROS graph) when it is marked
  `ros`: a module says `pytestmark = pytest.mark.ros`, a single test `@pytest.mark.ros`. A module
  that imports segman_msgs, rclpy, segman_ros.ros or the rosgraph helper at its top level is
  marked `ros` here even without saying so.
* When the selection can include a `ros` test and segman_msgs does not import, the run stops with
  a failure that says why (tools/setup.sh builds msg_defs/); it never skips them.
* `pytest -m "not ros"` runs the core tests without ROS: the `ros` modules are not even imported,
  and importing segman_msgs or rclpy in that selection is an error.
* A skipped test fails the run.
"""
from __future__ import annotations

import ast
import importlib.abc
import itertools
import os
import re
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

ROS_MARK = "ros"
# Top-level imports that make a whole test module a `ros` module.
_ROS_IMPORTS = ("segman_msgs", "rclpy", "segman_ros.ros", "rosgraph")
# What the `not ros` selection must never import.
_BLOCKED_WITHOUT_ROS = ("segman_msgs", "rclpy")
_MISSING_INTERFACES = """segman_msgs (the interface package in msg_defs/) does not import: {error}
  The ROS tests need it and are never skipped. tools/setup.sh builds and installs it into .venv
  (see build/segman_msgs.*.log when that failed). To run only the core tests without ROS:
  .venv/bin/python -m pytest -m 'not ros'"""


def _is_ros_import(name: str) -> bool:
    return any(name == root or name.startswith(root + ".") for root in _ROS_IMPORTS)


def _module_needs_ros(path: Path) -> bool:
    """Whether a test module is a `ros` module, read from its source without importing it."""
    try:
        tree = ast.parse(path.read_text(), str(path))
    except (OSError, SyntaxError, ValueError):
        return False  # pytest reports the error when it imports the module
    for node in tree.body:
        if isinstance(node, ast.Import) and any(_is_ros_import(a.name) for a in node.names):
            return True
        if isinstance(node, ast.ImportFrom) and node.level == 0 and _is_ros_import(node.module or ""):
            return True
        targets = node.targets if isinstance(node, ast.Assign) else []
        if any(isinstance(t, ast.Name) and t.id == "pytestmark" for t in targets):
            if any(isinstance(n, ast.Attribute) and n.attr == ROS_MARK for n in ast.walk(node.value)):
                return True
        for call in ast.walk(node):  # pytest.importorskip("segman_msgs...") at module level
            if (isinstance(call, ast.Call) and getattr(call.func, "attr", None) == "importorskip"
                    and call.args and isinstance(call.args[0], ast.Constant)
                    and _is_ros_import(str(call.args[0].value))):
                return True
    return False


def _selection_may_include(config, mark: str) -> bool:
    """Whether `-m` can select a test that carries `mark` (and any other marks)."""
    expr = config.getoption("markexpr", "")
    if not expr:
        return True
    from _pytest.mark.expression import Expression  # pytest's own `-m` parser (stable since pytest 6)
    try:
        compiled = Expression.compile(expr)
    except Exception:
        return True  # pytest reports a malformed expression itself
    others = sorted(set(re.findall(r"[A-Za-z_][\w.:+-]*", expr)) - {"and", "or", "not", mark})[:10]
    for values in itertools.product((False, True), repeat=len(others)):
        present = {mark, *(name for name, on in zip(others, values) if on)}
        if compiled.evaluate(lambda name, /, **kwargs: name in present):
            return True
    return False


class _BlockRosImports(importlib.abc.MetaPathFinder):
    """Installed for `-m "not ros"`: the core tests must run without any ROS package."""

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in _BLOCKED_WITHOUT_ROS:
            raise ImportError(f"the 'not ros' selection imported {name}: mark the test that needs it "
                              "'ros' (see test/conftest.py)")
        return None


_interfaces_checked = False
_ROS_SELECTED = pytest.StashKey[bool]()


def _require_interfaces() -> None:
    """Stop the run with a clear failure when segman_msgs does not import (checked once)."""
    global _interfaces_checked
    if _interfaces_checked:
        return
    try:
        import segman_msgs.action  # noqa: F401
        import segman_msgs.msg  # noqa: F401
        import segman_msgs.srv  # noqa: F401
    except ImportError as exc:
        error = exc
    else:
        _interfaces_checked = True
        return
    pytest.fail(_MISSING_INTERFACES.format(error=error), pytrace=False)  # a collection error: the run fails


def pytest_configure(config):
    config.stash[_ROS_SELECTED] = _selection_may_include(config, ROS_MARK)
    if not config.stash[_ROS_SELECTED]:
        sys.meta_path.insert(0, _BlockRosImports())


def pytest_ignore_collect(collection_path: Path, config):
    if collection_path.suffix != ".py" or not collection_path.name.startswith("test_"):
        return None
    if not _module_needs_ros(collection_path):
        return None
    if not config.stash[_ROS_SELECTED]:
        return True  # not even imported
    _require_interfaces()
    return None


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects
def pytest_collection_modifyitems(config, items):
    needs_ros: dict[Path, bool] = {}
    for item in items:
        path = item.path
        if path not in needs_ros:
            needs_ros[path] = _module_needs_ros(path)
        if needs_ros[path] and item.get_closest_marker(ROS_MARK) is None:
            item.add_marker(ROS_MARK)


def pytest_sessionfinish(session, exitstatus):
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    skipped = reporter.stats.get("skipped", []) if reporter is not None else []
    if skipped and session.exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter):
    skipped = terminalreporter.stats.get("skipped", [])
    if skipped:
        terminalreporter.write_sep("=", f"{len(skipped)} skipped: a skipped test fails this suite", red=True)
        for report in skipped:
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
            terminalreporter.write_line(f"SKIPPED {report.nodeid}: {reason}")


class Processes:
    """Starts child processes in a localhost-only ROS environment and always stops them."""

    def __init__(self):
        self.children: list[subprocess.Popen] = []
        self.shm_names: set[str] = set()  # Fast DDS files the children mapped (ros_env docstring)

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

    def note_shm(self) -> None:
        """Remember the Fast DDS shared-memory files the running children have mapped, so that
        ``stop_all`` can remove what a killed child leaves (call it once a child is up)."""
        for proc in self.children:
            if proc.poll() is None:
                self.shm_names |= ros_env.fastdds_shm_names(proc.pid)

    def kill(self, proc: subprocess.Popen) -> None:
        """SIGKILL our own child (by its handle) and wait for it; its files are removed by ``stop_all``."""
        self.note_shm()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)

    def stop_all(self) -> None:
        self.note_shm()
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
        ros_env.remove_unused_fastdds_shm(self.shm_names)


@pytest.fixture
def processes():
    procs = Processes()
    try:
        yield procs
    finally:
        procs.stop_all()

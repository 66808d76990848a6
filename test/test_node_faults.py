"""Faults: the planning worker killed mid-plan, an unwritable bag directory. The node survives each,
says what happened, and serves the next request."""
import os
import re
import signal
import time
from pathlib import Path

import pytest

pytest.importorskip("segman_msgs.srv")

from segman_ros.core.errors import ErrorCode  # noqa: E402
from segman_ros.ros import conversions  # noqa: E402

from conftest import Processes  # noqa: E402
from rosgraph import SLOW, Client, key_values, start_node, wait_for_log, walled_in_goal  # noqa: E402


@pytest.fixture
def live(tmp_path):
    procs = Processes()
    client = None
    try:
        bag_dir = tmp_path / "bags"
        proc, domain, log = start_node(procs, bag_dir)
        wait_for_log(log, "planning worker started", proc=proc)
        client = Client(domain)
        client.ready()
        yield client, proc, log, bag_dir
    finally:
        if client is not None:
            client.close()
        procs.stop_all()


def _worker_pids(log: Path) -> list[int]:
    return [int(p) for p in re.findall(r"planning worker started \(pid (\d+)\)", log.read_text())]


def test_worker_killed_mid_plan_gives_internal_then_serves(live):
    client, proc, log, _ = live
    pid = _worker_pids(log)[-1]
    future = client.plan_async(use_inline_scene=True, scene=conversions.scene_to_msg(walled_in_goal()),
                               time_limit=20.0, overrides=key_values(SLOW))
    time.sleep(1.0)
    os.kill(pid, signal.SIGKILL)  # the worker of the node this test started
    r = client.wait(future, 30)
    assert r.error_code == ErrorCode.INTERNAL and "signal 9" in r.error_msg
    assert proc.poll() is None
    again = client.plan(scene_name="corner", seed=1)
    assert again.success, again.error_msg
    assert len(_worker_pids(log)) == 2 and _worker_pids(log)[-1] != pid


def test_unwritable_bag_directory_still_returns_the_plan(live, tmp_path):
    client, proc, log, bag_dir = live
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("a file where the bag directory should be")
    assert client.set_param("bag_dir", str(blocker / "bags")).successful
    r = client.plan(scene_name="corner", seed=1)
    assert r.success and not r.bag_path
    assert "recording failed" not in r.error_msg and r.recording_error
    assert not (blocker.parent / "bags").exists()
    assert client.set_param("bag_dir", str(bag_dir)).successful
    r = client.plan(scene_name="corner", seed=1)
    assert r.success and r.bag_path and not r.recording_error

"""Deadlines, cancel, BUSY and kills against a node whose worker stalls before every plan
(fault injection, segman_ros/ros/faults.py): the node must answer in time however long the
planner takes, and end the worker when it does not stop by itself."""
import os
import signal
import time

import pytest

pytest.importorskip("segman_msgs.srv")

from rosgraph import running_node, wait_until_planning  # noqa: E402

from segman_ros.core.errors import ErrorCode  # noqa: E402

STALL = 5.0  # s each plan stalls in the worker, deaf to cancel


@pytest.fixture(scope="module")
def stalled(tmp_path_factory):
    bag_dir = tmp_path_factory.mktemp("stalled") / "bags"
    with running_node(bag_dir, stall=STALL) as (client, proc, log):
        yield client, proc, log, bag_dir


def test_timeout_with_a_tiny_time_limit(stalled):
    client = stalled[0]
    started = time.monotonic()
    r = client.plan(scene_name="corner", time_limit=0.5)
    elapsed = time.monotonic() - started
    assert r.error_code == ErrorCode.TIMEOUT and "time limit" in r.error_msg
    assert r.failed_phase == "planning"  # the stalled worker never reported a planner phase
    assert elapsed < 0.5 + 2.0  # the limit, the 0.5 s kill grace, a fresh worker, the round trip


def test_busy_while_planning(stalled):
    client = stalled[0]
    client.worker_pid()  # a worker runs (the previous test's was ended)
    mark = len(client.worker_states)
    first = client.plan_async(scene_name="corner", time_limit=2.0)
    wait_until_planning(client, mark)
    second = client.plan(scene_name="corner")
    assert second.error_code == ErrorCode.BUSY and "queue" in second.error_msg
    assert second.failed_phase == "queue"
    assert client.wait(first, 30).error_code == ErrorCode.TIMEOUT


def test_action_cancel_ends_a_deaf_worker(stalled):
    client = stalled[0]
    client.worker_pid()
    mark = len(client.worker_states)
    handle = client.wait(client.action_client.send_goal_async(client.Goal(scene_name="corner", time_limit=30.0)), 30)
    assert handle.accepted
    wait_until_planning(client, mark)
    started = time.monotonic()
    client.wait(handle.cancel_goal_async(), 10)
    result = client.wait(handle.get_result_async(), 30).result
    assert result.error_code == ErrorCode.CANCELED and result.failed_phase == "planning"
    assert time.monotonic() - started < 3.0  # 1 s grace, then the worker is ended


def test_worker_killed_mid_plan_gives_internal_then_serves(stalled):
    client, proc, log, _ = stalled
    pid = client.worker_pid()
    mark = len(client.worker_states)
    future = client.plan_async(scene_name="corner", time_limit=30.0)
    assert int(wait_until_planning(client, mark)["pid"]) == pid
    os.kill(pid, signal.SIGKILL)  # the worker of the node this test started
    r = client.wait(future, 30)
    assert r.error_code == ErrorCode.INTERNAL and "signal 9" in r.error_msg
    assert proc.poll() is None
    again = client.plan(scene_name="corner", seed=1, time_limit=STALL + 30)
    assert again.success, again.error_msg
    assert client.worker_pid() != pid


def test_killing_the_node_mid_plan_leaves_no_bag_under_a_final_name(tmp_path):
    bag_dir = tmp_path / "bags"
    with running_node(bag_dir, stall=2.0) as (client, proc, log):
        assert client.plan(scene_name="corner", seed=1).success
        mark = len(client.worker_states)
        client.plan_async(scene_name="corner", seed=2, time_limit=20.0)
        wait_until_planning(client, mark)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    from test_bags import read_with_rosbags
    bags = [p for p in bag_dir.iterdir() if not p.name.startswith(".")]
    assert len(bags) == 1 and read_with_rosbags(bags[0])

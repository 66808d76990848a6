"""A live node under a burst of clients, with waiting requests, and action goals it cannot take
(issue 14 items 1 and 3, issue 13 item 2). The node's worker stalls before every plan (fault
injection, segman_ros/ros/faults.py) so that "a plan is running" lasts as long as the test needs."""
import time

import pytest

pytest.importorskip("segman_msgs.srv")

from rosgraph import running_node, wait_until_planning  # noqa: E402

from segman_ros.cli import stress  # noqa: E402
from segman_ros.core.errors import ErrorCode  # noqa: E402
from segman_ros.ros import qos  # noqa: E402

STALL = 3.0  # s each plan stalls in the worker, deaf to cancel
BURST = 32   # clients calling at the same instant
LATENCY = 0.1  # s: parameters and cancel are answered within this while a plan runs and others wait


@pytest.fixture(scope="module")
def busy_node(tmp_path_factory):
    bag_dir = tmp_path_factory.mktemp("burst") / "bags"
    with running_node(bag_dir, record=False, stall=STALL) as (client, proc, log):
        yield client, log


@pytest.fixture(scope="module")
def queued_node(tmp_path_factory):
    bag_dir = tmp_path_factory.mktemp("queued") / "bags"
    with running_node(bag_dir, "-p", "queue_size:=8", record=False, stall=STALL) as (client, proc, log):
        yield client, log


def test_the_request_queues_hold_a_burst_of_64_at_least():
    assert qos.REQUESTS.depth >= 64


def test_a_burst_of_32_clients_is_answered_in_full(busy_node):
    client, _log = busy_node
    client.worker_pid()
    figures = stress.run_burst(client.context.get_domain_id(), BURST, {"scene_name": "corner", "time_limit": 10.0})
    assert figures["answered"] == BURST, f"{BURST - figures['answered']} of {BURST} requests never answered"
    assert figures["by_code"] == {"BUSY": BURST - 1, "NONE": 1}, figures


def test_a_second_goal_while_busy_is_rejected_at_goal_response(busy_node):
    client, _log = busy_node
    assert client.action_client.wait_for_server(timeout_sec=30)
    client.worker_pid()
    mark = len(client.worker_states)
    first = client.wait(client.action_client.send_goal_async(client.Goal(scene_name="corner", time_limit=10.0)), 30)
    assert first.accepted
    wait_until_planning(client, mark)
    second = client.wait(client.action_client.send_goal_async(client.Goal(scene_name="corner")), 30)
    assert not second.accepted
    busy = client.plan(scene_name="corner")  # the service still answers with its code
    assert busy.error_code == ErrorCode.BUSY
    assert client.wait(first.get_result_async(), 30).result.success


@pytest.mark.parametrize("fields, code", [
    ({"scene_name": "no_such_scene"}, ErrorCode.INVALID_SCENE),
    ({"scene_name": "corner", "goal_object_id": "no_such_box"}, ErrorCode.UNKNOWN_OBJECT),
    ({"scene_name": "corner", "overrides": [("no_such_option", "1")]}, ErrorCode.INVALID_OVERRIDE),
])
def test_a_goal_invalid_before_planning_is_rejected(busy_node, fields, code):
    from diagnostic_msgs.msg import KeyValue
    client, log = busy_node
    if "overrides" in fields:
        fields = dict(fields, overrides=[KeyValue(key=k, value=v) for k, v in fields["overrides"]])
    assert client.action_client.wait_for_server(timeout_sec=30)
    handle = client.wait(client.action_client.send_goal_async(client.Goal(**fields)), 30)
    assert not handle.accepted
    answer = client.plan(**fields)  # the service answers it with its code
    assert answer.error_code == code, (answer.error_code, answer.error_msg)
    assert "goal rejected" in log.read_text()


def test_parameters_and_cancel_answer_at_once_while_eight_wait(queued_node):
    client, _log = queued_node
    assert client.action_client.wait_for_server(timeout_sec=30)
    client.worker_pid()
    mark = len(client.worker_states)
    running = client.plan_async(scene_name="corner", time_limit=30.0)
    wait_until_planning(client, mark)
    waiting = [client.plan_async(scene_name="corner", seed=k, time_limit=30.0) for k in range(7)]
    goal = client.wait(client.action_client.send_goal_async(client.Goal(scene_name="corner", time_limit=30.0)), 30)
    assert goal.accepted  # the 8th waiting request
    busy = client.plan(scene_name="corner", timeout=30)  # the 10th: the queue is full
    assert busy.error_code == ErrorCode.BUSY
    latencies = []
    for _ in range(10):
        t0 = time.monotonic()
        client.get_param("queue_size")
        latencies.append(time.monotonic() - t0)
    t0 = time.monotonic()
    client.wait(goal.cancel_goal_async(), 10)
    cancel_latency = time.monotonic() - t0
    result = client.wait(goal.get_result_async(), 10).result
    canceled_after = time.monotonic() - t0
    assert max(latencies) < LATENCY, latencies
    assert cancel_latency < LATENCY, cancel_latency
    assert result.error_code == ErrorCode.CANCELED and result.failed_phase == "queue"
    assert canceled_after < 1.0  # a waiting goal ends at once, it does not wait for its turn
    assert not running.done() and not any(f.done() for f in waiting)  # all still there

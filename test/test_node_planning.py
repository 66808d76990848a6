"""The live node planning for real: latched scene, service round trip checked by the plan checker,
same seed same plan, the action with feedback, bags read by two readers, replay. (Deadlines,
cancel, BUSY and kills: test_node_stalled.py.) Every process a test starts is stopped by the
fixtures, also on failure."""
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from conftest import ROOT, Processes  # noqa: E402
from rosgraph import Client, start_node, wait_for_log  # noqa: E402
from test_bags import read_with_mcap, read_with_rosbags  # noqa: E402

from segman_ros.core import checker  # noqa: E402
from segman_ros.core.options import NodeOptions  # noqa: E402
from segman_ros.core.scene import load_builtin_scene  # noqa: E402
from segman_ros.ros import conversions  # noqa: E402


@pytest.fixture(scope="module")
def scene_first(tmp_path_factory):
    """A scene published (latched) before the node starts, then the node and a client."""
    procs = Processes()
    client = None
    try:
        base = tmp_path_factory.mktemp("planning")
        bag_dir = base / "bags"
        from segman_ros import ros_env
        domain = ros_env.fresh_domain_id()
        publisher = procs.start([sys.executable, "-m", "segman_ros.cli.main", "scene", "publish", "corner",
                                 "--hold", "600"], domain_id=domain, stdout=subprocess.PIPE, text=True)
        assert "published" in publisher.stdout.readline()  # printed after publish(): the order is set
        proc, _, log = start_node(procs, bag_dir, domain_id=domain)
        wait_for_log(log, "ready", proc=proc)
        # Published before the node existed: only a transient-local subscription receives it.
        wait_for_log(log, "scene 'corner' received", timeout=30, proc=proc)
        client = Client(domain)
        client.ready()
        yield client, proc, log, bag_dir, publisher
    finally:
        if client is not None:
            client.close()
        procs.stop_all()


def _check_response(response, scene):
    plan = conversions.plan_from_response(response, scene)
    report = checker.check_plan(scene, plan)
    assert report.ok, report.violations
    return plan


def test_latched_scene_is_planned_on(scene_first):
    client, *_ = scene_first
    r = client.plan(seed=3)
    assert r.success, r.error_msg
    assert r.scene_age > 0.0  # received at start-up, before this request
    _check_response(r, load_builtin_scene("corner"))


def test_scene_publisher_vanishing_keeps_the_scene(scene_first):
    client, proc, log, bag_dir, publisher = scene_first
    before = client.plan(seed=4)
    publisher.send_signal(signal.SIGINT)
    publisher.wait(timeout=10)
    time.sleep(0.5)
    after = client.plan(seed=4)
    assert before.success and after.success
    assert after.scene_age >= before.scene_age + 0.5  # the same scene, older now
    assert list(after.steps) == list(before.steps)


def test_service_round_trip_on_corner(scene_first):
    client, *_ = scene_first
    r = client.plan(scene_name="corner", seed=1)
    assert r.success and r.error_code == 0, r.error_msg
    assert r.seed == 1 and r.planning_time > 0 and len(r.steps) >= 1
    assert not r.steps[-1].obstacle_relocation and r.steps[-1].object_id == "obj"
    assert list(r.trajectory.joint_names) == ["agent_x", "agent_y"]
    times = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in r.trajectory.points])
    assert np.all(np.diff(times) > 0)
    limits = NodeOptions()
    speeds = np.array([np.hypot(*p.velocities) for p in r.trajectory.points])
    assert speeds.max() <= limits.max_velocity + 1e-9
    plan = _check_response(r, load_builtin_scene("corner"))
    assert plan.pick_and_place_count == r.statistics.pick_and_place_count == len(r.steps)
    assert r.statistics.optimizer_calls > 0 and r.statistics.rrt_calls > 0
    # the plan-quality figures: the trajectory's own duration, the corner's carry of 'obj'
    assert r.statistics.trajectory_duration == pytest.approx(times[-1], abs=1e-9)
    assert r.statistics.goal_object_path_length == r.statistics.object_path_length > 1.0
    assert r.statistics.agent_path_length > r.statistics.goal_object_path_length
    assert 0 < r.statistics.min_displacement <= r.statistics.median_displacement


def test_same_seed_same_plan_through_the_service(scene_first):
    client, *_ = scene_first
    a = client.plan(scene_name="corner", seed=11)
    b = client.plan(scene_name="corner", seed=11)
    assert a.success and b.success
    assert list(a.steps) == list(b.steps)
    assert [list(p.positions) for p in a.trajectory.points] == [list(p.positions) for p in b.trajectory.points]


def test_action_feedback_and_result(scene_first):
    client, *_ = scene_first
    feedback = []
    send = client.action_client.send_goal_async(client.Goal(scene_name="corner", seed=5),
                                                feedback_callback=lambda m: feedback.append(m.feedback))
    handle = client.wait(send, 30)
    assert handle.accepted
    result = client.wait(handle.get_result_async(), 120).result
    assert result.success, result.error_msg
    assert feedback and all(f.phase for f in feedback)
    assert [f.elapsed for f in feedback] == sorted(f.elapsed for f in feedback)


def test_every_plan_is_recorded_and_both_readers_agree(scene_first):
    client, proc, log, bag_dir, _ = scene_first
    r = client.plan(scene_name="corner", seed=6)
    assert r.success and r.bag_path and not r.recording_error
    from pathlib import Path
    bag = Path(r.bag_path)
    assert bag.parent == bag_dir and (bag / "metadata.yaml").is_file()
    a, b = read_with_rosbags(bag), read_with_mcap(bag)
    # live names; the call as Jazzy's service events (mcap-ros2-support cannot decode those)
    assert sorted(a) == ["/markers", "/scene", "/segman_planner/plan/_service_event", "/trajectory"]
    assert sorted(b) == ["/markers", "/scene", "/trajectory"]
    received, sent = a["/segman_planner/plan/_service_event"]
    assert received.request[0].seed == 6 and received.request[0].scene_name == "corner"
    resp = sent.response[0]
    assert len(resp.steps) == len(r.steps) and resp.seed == 6


def test_replay_of_a_recorded_bag_matches(scene_first):
    client, *_ = scene_first
    r = client.plan(scene_name="corner", seed=8)
    out = subprocess.run([sys.executable, "-m", "segman_ros.cli.main", "replay", r.bag_path],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "match" in out.stdout

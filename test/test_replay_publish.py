"""`segman replay BAG --publish` republishes a recorded bag into a live graph with its timing."""
import subprocess
import time

import pytest

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from conftest import ROOT  # noqa: E402

from segman_ros import ros_env  # noqa: E402


def test_republished_trajectory_reaches_a_subscriber(processes):
    import rclpy
    from rclpy.context import Context
    from trajectory_msgs.msg import JointTrajectory

    from segman_ros.ros import bag
    from segman_ros.ros.qos import LATCHED

    sample = ROOT / "bags" / "sample_corner_seed0"
    recorded = {m.topic: m for m in bag.read_bag(sample)[0]}
    topic = next(t for t in recorded if t.endswith("/trajectory"))
    domain = ros_env.fresh_domain_id()
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = rclpy.create_node("segman_replay_listener", context=context)
        received = []
        node.create_subscription(JointTrajectory, topic, received.append, LATCHED)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        player = processes.python(["-m", "segman_ros.cli.main", "replay", str(sample), "--publish"],
                                  domain_id=domain, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + 60
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        out, _ = player.communicate(timeout=60)
        assert player.returncode == 0, out
        assert received, "no trajectory received"
        assert [list(p.positions) for p in received[0].points] == \
            [list(p.positions) for p in recorded[topic].to_ros().points]
        assert all(t in out for t in recorded)  # every recorded topic was published
        node.destroy_node()
        executor.shutdown()
    finally:
        rclpy.shutdown(context=context)

"""Faults: an unwritable bag directory. The node returns the plan, says recording failed, and
records again once the directory is usable. (Worker and node kills: test_node_stalled.py.)"""

import pytest

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)


from rosgraph import running_node  # noqa: E402


def test_unwritable_bag_directory_still_returns_the_plan(tmp_path):
    # bag_dir is set at start (read-only while the node runs): start with a file in its place.
    bag_dir = tmp_path / "bags"
    bag_dir.write_text("a file where the bag directory should be")
    with running_node(bag_dir) as (client, proc, log):
        r = client.plan(scene_name="corner", seed=1)
        assert r.success and not r.bag_path
        assert "recording failed" not in r.error_msg and r.recording_error
        bag_dir.unlink()  # the directory can be made now: the next plan records again
        r = client.plan(scene_name="corner", seed=1)
        assert r.success and r.bag_path and not r.recording_error
        assert r.bag_path.startswith(str(bag_dir))

"""Faults: an unwritable bag directory. The node returns the plan, says recording failed, and
records again once the directory is usable. (Worker and node kills: test_node_stalled.py.)"""

import pytest

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)


from rosgraph import running_node  # noqa: E402


@pytest.fixture
def live(tmp_path):
    bag_dir = tmp_path / "bags"
    with running_node(bag_dir) as (client, proc, log):
        yield client, proc, log, bag_dir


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

"""The sample bags in bags/ (recorded by the node, tools/record_sample_bags.py) replay offline to the
same result: same success and error code, the same steps, the same trajectory."""
import pytest

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from conftest import ROOT  # noqa: E402

from segman_ros.cli import replay  # noqa: E402

SAMPLES = sorted((ROOT / "bags").glob("sample_*"))


def test_there_are_samples():
    assert len(SAMPLES) >= 3
    assert any("unknown_object" in p.name for p in SAMPLES)  # a recorded failure too


@pytest.mark.parametrize("bag", SAMPLES, ids=[p.name for p in SAMPLES])
def test_sample_replays_to_the_recorded_result(bag):
    recorded, fresh = replay.replan(str(bag))
    assert replay.compare(recorded, fresh) == []


def test_a_changed_result_is_reported(tmp_path):
    recorded, fresh = replay.replan(str(SAMPLES[0]))
    fresh.steps[0].place_pose.x += 0.01
    fresh.trajectory.points[3].positions[0] += 0.01
    diffs = replay.compare(recorded, fresh)
    assert any(d.startswith("step 0") for d in diffs) and any("trajectory" in d for d in diffs)

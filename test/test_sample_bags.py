"""The sample bags in bags/ (recorded by the node, tools/record_sample_bags.py): every ROS tool
opens them as they are (rosbags' AnyReader with the bag's definitions and with the Jazzy
typestore, rosbags-convert to rosbag1 and to MCAP, mcap-ros2-support), they hold the node's live
topics and Jazzy service events stamped when sent or received, and they replay offline to the
same result: same success and error code, the same steps, the same trajectory."""
import subprocess
import sys

import pytest
import yaml

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from conftest import ROOT  # noqa: E402
from test_bags import EVENT_TOPIC, EVENT_TYPE, read_with_mcap, read_with_rosbags  # noqa: E402

from segman_ros.cli import replay  # noqa: E402
from segman_ros.ros import bag  # noqa: E402

SAMPLES = sorted((ROOT / "bags").glob("sample_*"))
IDS = [p.name for p in SAMPLES]


def test_there_are_samples():
    assert len(SAMPLES) >= 3
    assert any("unknown_object" in p.name for p in SAMPLES)  # a recorded failure too


@pytest.mark.parametrize("sample", SAMPLES, ids=IDS)
def test_sample_replays_to_the_recorded_result(sample):
    recorded, fresh = replay.replan(str(sample))
    assert replay.compare(recorded, fresh) == []


def test_a_changed_result_is_reported(tmp_path):
    recorded, fresh = replay.replan(str(SAMPLES[0]))
    fresh.steps[0].place_pose.x += 0.01
    fresh.trajectory.points[3].positions[0] += 0.01
    diffs = replay.compare(recorded, fresh)
    assert any(d.startswith("step 0") for d in diffs) and any("trajectory" in d for d in diffs)


@pytest.mark.parametrize("sample", SAMPLES, ids=IDS)
def test_sample_layout_live_names_service_events_real_stamps(sample):
    info = yaml.safe_load((sample / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in info["topics_with_message_count"]}
    planned = "unknown_object" not in sample.name
    expected = {"/scene": "segman_msgs/msg/Scene", EVENT_TOPIC: EVENT_TYPE}
    if planned:
        expected.update({"/trajectory": "trajectory_msgs/msg/JointTrajectory",
                         "/markers": "visualization_msgs/msg/MarkerArray"})
    assert types == expected
    messages, _ = bag.read_bag(sample)
    events = [m for m in messages if m.topic == EVENT_TOPIC]
    received, sent = (m.to_ros() for m in events)
    assert received.info.event_type == bag.REQUEST_RECEIVED and len(received.request) == 1
    assert sent.info.event_type == bag.RESPONSE_SENT and len(sent.response) == 1
    for m, e in zip(events, (received, sent)):
        assert e.info.stamp.sec * 1_000_000_000 + e.info.stamp.nanosec == m.time_ns
    if planned:  # the plan took real time between the request and the trajectory's publication
        times = {m.topic: m.time_ns for m in messages}
        planning = sent.response[0].planning_time
        assert times["/trajectory"] - events[0].time_ns > 0.5 * planning * 1e9 > 1000
        assert events[0].time_ns <= times["/trajectory"] <= events[1].time_ns
        assert info["duration"]["nanoseconds"] > 1_000_000  # not now, now + 1 ns, ...


@pytest.mark.parametrize("sample", SAMPLES, ids=IDS)
@pytest.mark.parametrize("store", ["bag definitions", "jazzy typestore"])
def test_sample_opens_with_rosbags_anyreader(sample, store):
    from rosbags.typesys import Stores, get_typestore
    got = read_with_rosbags(sample, None if store == "bag definitions" else get_typestore(Stores.ROS2_JAZZY))
    assert len(got[EVENT_TOPIC]) == 2 and len(got["/scene"]) == 1
    assert got[EVENT_TOPIC][0].request[0].scene_name


@pytest.mark.parametrize("sample", SAMPLES, ids=IDS)
def test_sample_reads_with_mcap_ros2_support(sample):
    got = read_with_mcap(sample)
    assert "/scene" in got and EVENT_TOPIC not in got
    if "/trajectory" in got:
        assert len(got["/trajectory"][0].points) > 1


@pytest.mark.parametrize("sample", SAMPLES, ids=IDS)
def test_sample_converts_with_rosbags_convert(sample, tmp_path):
    from pathlib import Path
    tool = Path(sys.executable).with_name("rosbags-convert")
    for dst, extra in ((tmp_path / "s.bag", ["--exclude-msgtype", EVENT_TYPE]),
                       (tmp_path / "s_mcap", ["--dst-storage", "mcap"])):
        done = subprocess.run([str(tool), "--src", str(sample), "--dst", str(dst), *extra],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr[-2000:]
    from rosbags.highlevel import AnyReader
    with AnyReader([tmp_path / "s.bag"]) as reader:
        assert "/scene" in {c.topic for c in reader.connections}
        assert all(reader.deserialize(raw, c.msgtype) is not None for c, _, raw in reader.messages())

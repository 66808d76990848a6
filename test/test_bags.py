"""Bags: two independent readers decode what the writer wrote; writing is atomic."""
import os
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from segman_ros.core.scene import load_builtin_scene  # noqa: E402
from segman_ros.ros import bag, conversions  # noqa: E402


def read_with_rosbags(path: Path) -> dict:
    """topic -> decoded messages, with the pure-Python rosbags reader and its own CDR decoder."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    out: dict = {}
    with Reader(path) as reader:
        for conn in reader.connections:
            if conn.msgtype not in store.types:
                types = get_types_from_msg(conn.msgdef.data, conn.msgtype)
                # rosbags files service types under pkg/srv/msg/...; keep the bag's own name
                own = next(k for k in types if k.rsplit("/", 1)[-1] == conn.msgtype.rsplit("/", 1)[-1])
                types[conn.msgtype] = types.pop(own)
                store.register(types)
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(store.deserialize_cdr(raw, conn.msgtype))
    return out


def read_with_mcap(path: Path) -> dict:
    """topic -> decoded messages, with mcap-ros2-support's decoder (from the schema text)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    out: dict = {}
    for rel in info["relative_file_paths"]:
        with open(path / rel, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _schema, channel, _message, decoded in reader.iter_decoded_messages():
                out.setdefault(channel.topic, []).append(decoded)
    return out


def _records():
    from diagnostic_msgs.msg import KeyValue
    from segman_msgs.srv import PlanManipulation
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    now = time.time_ns()
    traj = JointTrajectory(joint_names=["agent_x", "agent_y"],
                           points=[JointTrajectoryPoint(positions=[0.01 * i, -0.02 * i]) for i in range(50)])
    request = PlanManipulation.Request(scene_name="lock", seed=4, overrides=[KeyValue(key="alpha", value="0.4")])
    response = PlanManipulation.Response(success=True, seed=4, trajectory=traj, error_msg="é ok")
    scene = conversions.scene_to_msg(load_builtin_scene("lock"))
    return [bag.BagRecord("/segman_planner/scene", scene, now),
            bag.BagRecord("/segman_planner/plan/request", request, now + 1),
            bag.BagRecord("/segman_planner/plan/response", response, now + 2),
            bag.BagRecord("/trajectory", traj, now + 3)]


def test_both_readers_decode_every_message(tmp_path):
    path = bag.write_bag(tmp_path, "b", _records(), {"seed": "4", "parameters": "{}"})
    assert sorted(os.listdir(path)) == ["b_0.mcap", "metadata.yaml"]
    a, b = read_with_rosbags(path), read_with_mcap(path)
    assert sorted(a) == sorted(b) == sorted(r.topic for r in _records())
    assert a["/trajectory"][0].points[49].positions[0] == pytest.approx(0.49)
    assert b["/trajectory"][0].points[49].positions[1] == pytest.approx(-0.98)
    assert a["/segman_planner/plan/request"][0].overrides[0].value == "0.4"
    assert b["/segman_planner/plan/response"][0].error_msg == "é ok"
    assert len(a["/segman_planner/scene"][0].objects[1].boxes) == 3  # Lock's composite


def test_metadata_is_rosbag2_v9_with_custom_data(tmp_path):
    path = bag.write_bag(tmp_path, "b", _records(), {"seed": "4"})
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == 4 and info["custom_data"]["seed"] == "4"
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in info["topics_with_message_count"]}
    assert types["/trajectory"] == "trajectory_msgs/msg/JointTrajectory"
    assert all(t["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
               for t in info["topics_with_message_count"])


def test_schema_text_carries_every_dependency():
    text = bag.message_definition("segman_msgs/srv/PlanManipulation_Response")
    for dep in ("MSG: trajectory_msgs/JointTrajectory", "MSG: segman_msgs/PickPlaceStep",
                "MSG: builtin_interfaces/Duration", "MSG: geometry_msgs/Pose2D", "MSG: std_msgs/Header"):
        assert dep in text
    assert text.count("MSG: std_msgs/Header") == 1


def test_own_reader_round_trip(tmp_path):
    path = bag.write_bag(tmp_path, "b", _records(), {"seed": "4"})
    messages, custom = bag.read_bag(path)
    assert custom == {"seed": "4"}
    assert [m.topic for m in messages] == [r.topic for r in _records()]
    assert messages[2].to_ros().trajectory.joint_names == ["agent_x", "agent_y"]


def test_unwritable_directory_leaves_nothing(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):  # root ignores permission bits: use a path under a file
            target = tmp_path / "a_file"
            target.write_text("x")
            with pytest.raises(OSError):
                bag.write_bag(target / "bags", "b", _records(), {})
        else:
            with pytest.raises(OSError):
                bag.write_bag(locked, "b", _records(), {})
    finally:
        locked.chmod(0o700)
    assert not (locked / "b").exists()


def test_failure_mid_write_leaves_no_final_bag(tmp_path, monkeypatch):
    def broken(*_a, **_k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(bag.yaml, "safe_dump", broken)
    with pytest.raises(OSError):
        bag.write_bag(tmp_path, "b", _records(), {})
    assert os.listdir(tmp_path) == []


def test_existing_bag_is_never_overwritten(tmp_path):
    bag.write_bag(tmp_path, "b", _records(), {})
    with pytest.raises(FileExistsError):
        bag.write_bag(tmp_path, "b", _records(), {})


_WRITER_LOOP = """
import sys, time
from segman_ros.ros import bag
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
traj = JointTrajectory(joint_names=["agent_x", "agent_y"],
                       points=[JointTrajectoryPoint(positions=[0.001 * i, 0.0]) for i in range(20000)])
print("writing", flush=True)
for i in range(100000):
    bag.write_bag(sys.argv[1], f"b{i:05d}", [bag.BagRecord("/trajectory", traj, time.time_ns())], {"i": str(i)})
"""


def test_a_writer_killed_mid_bag_leaves_only_complete_bags(tmp_path, processes):
    import signal
    import subprocess
    import sys
    writer = processes.start([sys.executable, "-c", _WRITER_LOOP, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert writer.stdout.readline().strip() == "writing"
    # Kill once two bags are complete and a third is being written (a temporary exists).
    deadline = time.monotonic() + 60
    while not (len([p for p in tmp_path.iterdir() if not p.name.startswith(".")]) >= 2
               and any(p.name.startswith(".") for p in tmp_path.iterdir())):
        assert writer.poll() is None and time.monotonic() < deadline, "the writer wrote no two bags in 60 s"
        time.sleep(0.01)
    writer.send_signal(signal.SIGKILL)  # the writer this test started, mid-bag
    writer.wait(timeout=10)
    final = sorted(p for p in tmp_path.iterdir() if not p.name.startswith("."))
    assert len(final) >= 2
    for path in final:
        messages, custom = bag.read_bag(path)
        assert len(messages) == 1 and custom["i"] == str(int(path.name[1:]))
        assert len(read_with_mcap(path)["/trajectory"][0].points) == 20000

"""Bags: rosbags' plain API, rosbags-convert and mcap-ros2-support read what the writer wrote;
service calls as Jazzy records them; writing is atomic."""
import os
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from segman_ros.core.scene import load_builtin_scene  # noqa: E402
from segman_ros.ros import bag, conversions  # noqa: E402

EVENT_TOPIC = "/segman_planner/plan/_service_event"
EVENT_TYPE = "segman_msgs/srv/PlanManipulation_Event"


def read_with_rosbags(path: Path, typestore=None) -> dict:
    """topic -> decoded messages, with rosbags' plain high-level API (no registration, no renaming)."""
    from rosbags.highlevel import AnyReader
    out: dict = {}
    kwargs = {} if typestore is None else {"default_typestore": typestore}
    with AnyReader([path], **kwargs) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


def read_with_mcap(path: Path) -> dict:
    """topic -> decoded messages, with mcap-ros2-support's decoder (from the ros2msg schema text).

    Service events are left out: mcap-ros2-support (0.6.0) has no decoder for their ``ros2idl``
    schema and its parser refuses ``..._Event`` type names in ``ros2msg`` too; ``read_bag``
    (rclpy's CDR) and rosbags decode them."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = [t["topic_metadata"]["name"] for t in info["topics_with_message_count"]
              if not bag.is_service_event(t["topic_metadata"]["type"])]
    out: dict = {}
    for rel in info["relative_file_paths"]:
        with open(path / rel, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _schema, channel, _message, decoded in reader.iter_decoded_messages(topics=topics):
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
    received, published, sent = now, now + 250_000_000, now + 260_000_000
    return [bag.BagRecord("/scene", scene, now - 2_000_000_000),
            bag.BagRecord(EVENT_TOPIC, bag.service_event(PlanManipulation, bag.REQUEST_RECEIVED, received, 7,
                                                         request=request), received),
            bag.BagRecord(EVENT_TOPIC, bag.service_event(PlanManipulation, bag.RESPONSE_SENT, sent, 7,
                                                         response=response), sent),
            bag.BagRecord("/trajectory", traj, published)]


@pytest.mark.parametrize("store", ["bag definitions", "jazzy typestore"])
def test_rosbags_anyreader_opens_the_bag_as_is(tmp_path, store):
    from rosbags.typesys import Stores, get_typestore
    path = bag.write_bag(tmp_path, "b", _records(), {"seed": "4", "parameters": "{}"})
    a = read_with_rosbags(path, None if store == "bag definitions" else get_typestore(Stores.ROS2_JAZZY))
    assert sorted(a) == sorted({r.topic for r in _records()})
    assert a["/trajectory"][0].points[49].positions[0] == pytest.approx(0.49)
    received, sent = a[EVENT_TOPIC]
    assert received.info.event_type == bag.REQUEST_RECEIVED and len(received.response) == 0
    assert received.request[0].overrides[0].value == "0.4" and received.request[0].scene_name == "lock"
    assert sent.info.event_type == bag.RESPONSE_SENT and sent.response[0].error_msg == "é ok"
    assert sent.info.sequence_number == 7
    assert len(a["/scene"][0].objects[1].boxes) == 3  # Lock's composite


def test_mcap_ros2_support_decodes_every_message_topic(tmp_path):
    path = bag.write_bag(tmp_path, "b", _records(), {"seed": "4"})
    assert sorted(os.listdir(path)) == ["b_0.mcap", "metadata.yaml"]
    b = read_with_mcap(path)
    assert sorted(b) == ["/scene", "/trajectory"]
    assert b["/trajectory"][0].points[49].positions[1] == pytest.approx(-0.98)
    assert len(b["/scene"][0].objects[1].boxes) == 3


def test_service_events_follow_jazzy(tmp_path):
    """``<service>/_service_event`` with ``<pkg>/srv/<Srv>_Event``, as ``ros2 bag record --services``."""
    from segman_msgs.srv import PlanManipulation
    path = bag.write_bag(tmp_path, "b", _records(), {})
    messages, _ = bag.read_bag(path)
    events = [m for m in messages if m.topic == EVENT_TOPIC]
    assert {m.type_name for m in events} == {EVENT_TYPE}
    decoded = [m.to_ros() for m in events]
    assert all(isinstance(e, PlanManipulation.Event) for e in decoded)
    assert [e.info.event_type for e in decoded] == [bag.REQUEST_RECEIVED, bag.RESPONSE_SENT]
    for m, e in zip(events, decoded):  # stamped with the event's own time
        assert e.info.stamp.sec * 1_000_000_000 + e.info.stamp.nanosec == m.time_ns
    scene, request, response = bag.plan_messages(messages)
    assert request.scene_name == "lock" and response.success and len(scene.objects) > 1


def test_metadata_is_rosbag2_v9_with_custom_data(tmp_path):
    path = bag.write_bag(tmp_path, "b", _records(), {"seed": "4"})
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == 4 and info["custom_data"]["seed"] == "4"
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in info["topics_with_message_count"]}
    assert types == {"/scene": "segman_msgs/msg/Scene", EVENT_TOPIC: EVENT_TYPE,
                     "/trajectory": "trajectory_msgs/msg/JointTrajectory"}
    assert all(t["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
               for t in info["topics_with_message_count"] if t["topic_metadata"]["type"] != EVENT_TYPE)
    assert info["duration"]["nanoseconds"] == 2_260_000_000  # the records' own times, not now + 1 ns


@pytest.mark.parametrize("target", ["rosbag1", "mcap"])
def test_rosbags_convert(tmp_path, target):
    """``rosbags-convert`` (installed with rosbags from requirements.txt) converts the bag.

    To rosbag1 the service events are left out (``--exclude-msgtype``): ROS 1 has no ``srv``
    message types and rosbags' rosbag1 writer asserts ``/msg/`` in every type name."""
    import subprocess
    import sys
    tool = Path(sys.executable).with_name("rosbags-convert")
    assert tool.exists(), "rosbags-convert is not installed in the venv"
    path = bag.write_bag(tmp_path, "b", _records(), {})
    if target == "rosbag1":
        dst, extra = tmp_path / "b.bag", ["--exclude-msgtype", EVENT_TYPE]
    else:
        dst, extra = tmp_path / "b_mcap", ["--dst-storage", "mcap"]
    done = subprocess.run([str(tool), "--src", str(path), "--dst", str(dst), *extra],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    if target == "rosbag1":
        from rosbags.highlevel import AnyReader
        with AnyReader([dst]) as reader:
            got = {c.topic: reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()}
        assert sorted(got) == ["/scene", "/trajectory"]
        assert got["/trajectory"].points[49].positions[0] == pytest.approx(0.49)
        assert len(got["/scene"].objects[1].boxes) == 3
        return
    # rosbags writes its own ros2msg text for the event type, which its reader then files under
    # srv/msg/ again; so the converted MCAP is checked with mcap's reader and rclpy's CDR.
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    (mcap_file,) = dst.glob("*.mcap")
    got: dict = {}
    with open(mcap_file, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            got.setdefault(channel.topic, []).append(
                deserialize_message(message.data, bag.message_class(schema.name)))
    assert sorted(got) == sorted({r.topic for r in _records()})
    assert [e.info.event_type for e in got[EVENT_TOPIC]] == [bag.REQUEST_RECEIVED, bag.RESPONSE_SENT]
    assert got[EVENT_TOPIC][1].response[0].error_msg == "é ok"
    assert got["/trajectory"][0].points[49].positions[0] == pytest.approx(0.49)


def test_schema_text_carries_every_dependency():
    text = bag.message_definition("segman_msgs/srv/PlanManipulation_Response")
    for dep in ("MSG: trajectory_msgs/JointTrajectory", "MSG: segman_msgs/PickPlaceStep",
                "MSG: builtin_interfaces/Duration", "MSG: geometry_msgs/Pose2D", "MSG: std_msgs/Header"):
        assert dep in text
    assert text.count("MSG: std_msgs/Header") == 1


def test_own_reader_round_trip(tmp_path):
    records = _records()
    path = bag.write_bag(tmp_path, "b", records, {"seed": "4"})
    messages, custom = bag.read_bag(path)
    assert custom == {"seed": "4"}
    assert [m.topic for m in messages] == [r.topic for r in sorted(records, key=lambda r: r.time_ns)]
    assert [m.time_ns for m in messages] == sorted(r.time_ns for r in records)
    assert messages[-1].to_ros().response[0].trajectory.joint_names == ["agent_x", "agent_y"]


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


def test_the_layout_before_still_reads(tmp_path):
    """Bags written before the service events (request and response as messages of their own,
    under the node's namespace) still give replay its scene, request and response."""
    records = _records()
    _, received, sent, traj = records
    old = [bag.BagRecord("/segman_planner/scene", records[0].message, 1),
           bag.BagRecord("/segman_planner/plan/request", received.message.request[0], 2),
           bag.BagRecord("/segman_planner/plan/response", sent.message.response[0], 3),
           bag.BagRecord("/segman_planner/trajectory", traj.message, 4)]
    messages, _ = bag.read_bag(bag.write_bag(tmp_path, "old", old, {}))
    scene, request, response = bag.plan_messages(messages)
    assert request.scene_name == "lock" and response.error_msg == "é ok" and len(scene.objects[1].boxes) == 3


def test_every_message_decodes_alike_from_its_recorded_schema(tmp_path):
    """The path for bags of an older definition (rosbags from the recorded schema, copied into
    today's class) gives what rclpy's CDR gives, for every type of a plan bag (events included)."""
    messages, _ = bag.read_bag(bag.write_bag(tmp_path, "b", _records(), {}))
    for m in messages:
        direct = bag.RecordedMessage(m.topic, m.type_name, m.time_ns, m.data).to_ros()
        via_schema = bag._to_current(bag._decode_recorded(m.type_name, m.schema, m.data),
                                     bag.message_class(m.type_name))
        assert via_schema == direct, m.type_name


def test_a_message_of_an_older_definition_reads_with_defaults_for_new_fields():
    """A field added to a type (here the plan-quality figures of PlanStatistics) does not make
    bags recorded before unreadable: they decode with their recorded definition."""
    from mcap_ros2._dynamic import serialize_dynamic
    from segman_msgs.msg import PlanStatistics
    type_name = "segman_msgs/msg/PlanStatistics"
    today = bag.message_definition(type_name)
    own, deps = today.split(bag.SEPARATOR, 1)
    older = "\n".join(ln for ln in own.splitlines() if not ln.startswith(("uint32 obstacle_", "float64 "))) + "\n"
    assert older != own
    older += bag.SEPARATOR + deps
    data = serialize_dynamic(type_name, older)[type_name](
        {"optimizer_calls": 3, "rrt_calls": 5, "pick_and_place_count": 4, "reference_pick_and_place_count": 6,
         "optimizer_iterations": 0, "search_nodes_expanded": 0,
         "phase_times": [{"phase": "pick", "seconds": 0.25}]})
    msg = bag.RecordedMessage("/x", type_name, 0, data, older).to_ros()
    assert isinstance(msg, PlanStatistics)
    assert (msg.optimizer_calls, msg.rrt_calls, msg.pick_and_place_count) == (3, 5, 4)
    assert msg.phase_times[0].phase == "pick" and msg.phase_times[0].seconds == 0.25
    assert msg.trajectory_duration == 0.0 and msg.obstacle_relocations == 0

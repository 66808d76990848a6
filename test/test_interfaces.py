"""segman_msgs builds and imports; the .srv and .action agree; the scene message round trip."""
import math
import re

import pytest
from conftest import ROOT

from segman_ros.core import scene as sc
from segman_ros.core.errors import ErrorCode, SceneError, StartInCollisionError

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from segman_msgs.action import PlanManipulation as PlanAction  # noqa: E402
from segman_msgs.srv import PlanManipulation  # noqa: E402

from segman_ros.ros import conversions as conv  # noqa: E402


def test_classes_import_with_defaults():
    req = PlanManipulation.Request()
    assert req.seed == -1 and req.time_limit == 0.0 and req.scene_name == ""
    assert list(req.goal) == [] and not req.use_inline_scene
    assert PlanAction.Goal().seed == -1
    fb = PlanAction.Feedback(phase="pick", elapsed=1.5, pick_and_places=2, nodes_expanded=3)
    assert fb.nodes_expanded == 3


def test_error_constants_match_the_core():
    for code in ErrorCode:
        assert getattr(PlanManipulation.Response, code.name) == code.value
        assert getattr(PlanAction.Result, code.name) == code.value


def _section(text: str, index: int) -> list[str]:
    parts = text.split("\n---\n")
    return [ln for ln in parts[index].splitlines() if ln.strip() and not ln.startswith("#")]


def test_service_and_action_share_request_and_response():
    srv = (ROOT / "msg_defs" / "srv" / "PlanManipulation.srv").read_text()
    act = (ROOT / "msg_defs" / "action" / "PlanManipulation.action").read_text()
    assert _section(srv, 0) == _section(act, 0)
    assert _section(srv, 1) == _section(act, 1)
    feedback = {f.split()[1] for f in _section(act, 2)}
    assert feedback == {"phase", "elapsed", "pick_and_places", "nodes_expanded"}


def test_one_field_request_is_possible():
    # `ros2 service call ... "{scene_name: maze_easy}"` fills the rest with these defaults.
    req = PlanManipulation.Request(scene_name="maze_easy")
    assert req.seed < 0 and req.time_limit <= 0 and not req.use_inline_scene


@pytest.mark.parametrize("name", ["corner", "lock", "maze_hard", "slot"])
def test_scene_message_round_trip(name):
    scene = sc.load_builtin_scene(name)
    m = conv.scene_to_msg(scene)
    assert len(m.objects) == len(scene.objects)
    back = conv.scene_from_msg(m)
    assert dataclasses_equal(back, scene)


def dataclasses_equal(a: sc.Scene, b: sc.Scene) -> bool:
    # The message has no title field; everything else survives.
    return a == sc.dataclasses.replace(b, title="")


def test_goal_heading_round_trip_and_errors():
    scene = sc.load_builtin_scene("corner")
    headed = sc.dataclasses.replace(scene, goal=sc.dataclasses.replace(scene.goal, yaw=0.05, yaw_tolerance=0.1))
    m = conv.scene_to_msg(headed)
    assert m.goal_yaw == 0.05 and m.goal_yaw_tolerance == 0.1
    assert dataclasses_equal(conv.scene_from_msg(m), headed)
    assert conv.scene_to_msg(scene).goal_yaw_tolerance == -1.0   # no heading asked
    m.goal_yaw_tolerance = math.nan
    with pytest.raises(SceneError) as info:
        conv.scene_from_msg(m)
    assert info.value.field == "goal_yaw_tolerance"
    m.goal_yaw, m.goal_yaw_tolerance = 1.0, 0.2
    with pytest.raises(sc.GoalInvalidError) as info:
        conv.scene_from_msg(m)
    assert info.value.field == "goal_yaw" and info.value.code == ErrorCode.GOAL_INVALID


def test_rotated_composite_round_trip():
    scene = sc.load_builtin_scene("lock")
    obj1 = scene.object("obj1")
    # -0.1 rad keeps it clear of the walls (0.3 would put it into wall2_h: rejected since objects
    # are checked against the walls, see test_scene.py)
    turned = scene.with_object_pose("obj1", sc.Pose2D(obj1.pose.x, obj1.pose.y, -0.1))
    back = conv.scene_from_msg(conv.scene_to_msg(turned))
    assert back.object("obj1").pose.yaw == pytest.approx(-0.1)
    assert back.object("obj1").world_boxes()[1] == pytest.approx(turned.object("obj1").world_boxes()[1])


def test_bad_scene_message_names_the_field():
    m = conv.scene_to_msg(sc.load_builtin_scene("corner"))
    m.objects[0].boxes[0].size_x = -1.0
    with pytest.raises(SceneError) as info:
        conv.scene_from_msg(m)
    assert info.value.field == "objects[0].size[0]"
    m = conv.scene_to_msg(sc.load_builtin_scene("corner"))
    m.agent.pose.x = 1.9
    with pytest.raises(StartInCollisionError):
        conv.scene_from_msg(m)
    m = conv.scene_to_msg(sc.load_builtin_scene("corner"))
    m.agent.pose.y = math.nan
    with pytest.raises(SceneError):
        conv.scene_from_msg(m)
    m = conv.scene_to_msg(sc.load_builtin_scene("corner"))
    m.objects[0].boxes = []
    with pytest.raises(SceneError) as info:
        conv.scene_from_msg(m)
    assert "at least one box" in info.value.reason


def test_interface_files_are_standard_rosidl():
    # Field lines are "type name [default]" or constants "TYPE NAME=value": nothing tool-specific.
    pattern = re.compile(r"^[a-zA-Z0-9_/]+(\[<?=?\d*\])?\s+[a-z_A-Z0-9]+(\s*=\s*\S+|\s+\S+)?\s*(#.*)?$")
    for path in (ROOT / "msg_defs").glob("*/*.*"):
        if path.suffix not in (".msg", ".srv", ".action"):
            continue
        for line in path.read_text().splitlines():
            if line.strip() and not line.lstrip().startswith("#") and line != "---":
                assert pattern.match(line), f"{path.name}: {line}"

"""The live node: every request error returns its code and a message naming the cause, the node
keeps serving, and parameters are validated. One node process for the module, stopped at the end."""
import json
import math
import os
import time

import pytest

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from rosgraph import running_node, wait_for_log  # noqa: E402

from segman_ros.core.errors import ErrorCode  # noqa: E402
from segman_ros.core.scene import load_builtin_scene  # noqa: E402
from segman_ros.ros import conversions  # noqa: E402


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    base = tmp_path_factory.mktemp("node")
    bag_dir = base / "bags"
    # A bag an interrupted write left behind an hour ago: the node removes it at start.
    stale = bag_dir / ".plan_0007_20260101_000000_000000001.tmp"
    stale.mkdir(parents=True)
    (stale / "metadata.yaml").write_text("half a bag")
    os.utime(stale, (time.time() - 3600, time.time() - 3600))
    user_params = base / "user.yaml"  # a user's own file, loaded after config/segman.yaml
    user_params.write_text("segman_planner:\n  ros__parameters:\n    children_kept: 5\n")
    with running_node(bag_dir, "--params-file", str(user_params), "-p", "subgoal_threshold:=4") as (
            client, proc, log):
        yield client, proc, log, bag_dir


def test_no_scene_yet(live):
    client, *_ = live
    r = client.plan()
    assert not r.success and r.error_code == ErrorCode.NO_SCENE and "no scene received" in r.error_msg


def test_unknown_builtin_scene(live):
    r = live[0].plan(scene_name="maze_medium")
    assert r.error_code == ErrorCode.INVALID_SCENE and "maze_medium" in r.error_msg


def test_unknown_goal_object(live):
    r = live[0].plan(scene_name="corner", goal_object_id="ghost")
    assert r.error_code == ErrorCode.UNKNOWN_OBJECT and "ghost" in r.error_msg


def test_unknown_relocatable(live):
    r = live[0].plan(scene_name="two_blocks", relocatable_ids=["obj1", "nobody"])
    assert r.error_code == ErrorCode.UNKNOWN_OBJECT and "nobody" in r.error_msg


def test_invalid_override_key_and_value(live):
    from diagnostic_msgs.msg import KeyValue
    r = live[0].plan(scene_name="corner", overrides=[KeyValue(key="no_such", value="1")])
    assert r.error_code == ErrorCode.INVALID_OVERRIDE and "no_such" in r.error_msg
    r = live[0].plan(scene_name="corner", overrides=[KeyValue(key="alpha", value="lots")])
    assert r.error_code == ErrorCode.INVALID_OVERRIDE and "alpha" in r.error_msg
    assert r.failed_phase == "request"


def test_invalid_inline_scene(live):
    msg = conversions.scene_to_msg(load_builtin_scene("corner"))
    msg.walls[0].boxes[0].size_y = 0.0
    r = live[0].plan(use_inline_scene=True, scene=msg)
    assert r.error_code == ErrorCode.INVALID_SCENE and "walls[0].size[1]" in r.error_msg


def test_start_in_collision(live):
    msg = conversions.scene_to_msg(load_builtin_scene("maze_easy"))
    wall = msg.walls[-1]
    msg.agent.pose.x, msg.agent.pose.y = wall.pose.x, wall.pose.y
    r = live[0].plan(use_inline_scene=True, scene=msg)
    assert r.error_code == ErrorCode.START_IN_COLLISION and "agent" in r.error_msg


def test_goal_outside_bounds(live):
    from segman_msgs.msg import Box
    goal = Box(size_x=0.2, size_y=0.2)
    goal.pose.x = 7.0
    r = live[0].plan(scene_name="corner", goal=[goal])
    assert r.error_code == ErrorCode.GOAL_INVALID and "bounds" in r.error_msg


def test_goal_heading_no_plan_can_reach(live):
    msg = conversions.scene_to_msg(load_builtin_scene("corner"))
    msg.goal_yaw, msg.goal_yaw_tolerance = math.pi / 2, 0.1   # the goal object stands at 0 rad
    r = live[0].plan(use_inline_scene=True, scene=msg)
    assert r.error_code == ErrorCode.GOAL_INVALID and "goal_yaw" in r.error_msg and "turning" in r.error_msg


def test_non_finite_inline_number(live):
    msg = conversions.scene_to_msg(load_builtin_scene("corner"))
    msg.objects[0].pose.x = math.nan
    r = live[0].plan(use_inline_scene=True, scene=msg)
    assert r.error_code == ErrorCode.INVALID_SCENE and "finite" in r.error_msg


def test_contradictory_request(live):
    r = live[0].plan(scene_name="corner", use_inline_scene=True)
    assert r.error_code == ErrorCode.INVALID_REQUEST


def test_failures_are_logged_with_request_id(live):
    client, proc, log, _ = live
    client.plan(scene_name="maze_medium")
    text = wait_for_log(log, "INVALID_SCENE")
    assert "request " in text and "WARN" in text


def test_parameter_file_and_command_line_are_loaded(live):
    client = live[0]
    assert client.get_param("subgoal_threshold").integer_value == 4      # -p on the command line
    assert client.get_param("children_kept").integer_value == 5          # the user's params file
    assert client.get_param("dtw_threshold").double_value == pytest.approx(0.25)  # config/segman.yaml


def test_bad_parameter_is_rejected_with_a_reason(live):
    client = live[0]
    result = client.set_param("gamma", 1.5)
    assert not result.successful and "gamma" in result.reason
    result = client.set_param("rrt_step_sizes", [0.05, -1.0])
    assert not result.successful
    assert client.get_param("gamma").double_value == pytest.approx(0.8)
    ok = client.set_param("alpha", 0.5)
    assert ok.successful and client.get_param("alpha").double_value == pytest.approx(0.5)
    # The accepted value applies to the next plan: the bag records the parameters used.
    r = client.plan(scene_name="corner", seed=1)
    assert r.success and r.bag_path
    from segman_ros.ros import bag
    _, custom = bag.read_bag(r.bag_path)
    used = json.loads(custom["parameters"])
    assert used["alpha"] == 0.5 and used["subgoal_threshold"] == 4 and used["children_kept"] == 5


def test_every_bag_records_all_options_and_the_code(live):
    from segman_ros import __version__, version
    from segman_ros.core.options import FIELDS, NODE_FIELDS, NodeOptions, PlannerOptions
    from segman_ros.ros import bag
    r = live[0].plan(scene_name="corner", seed=2)
    assert r.success and r.bag_path
    _, custom = bag.read_bag(r.bag_path)
    assert custom["segman_version"] == __version__ == version.package_version() != ""
    assert custom["git_commit"] == version.git_commit()  # the test runs from the node's own tree
    params = json.loads(custom["parameters"])
    assert set(PlannerOptions.from_dict(params).flat_dict()) == set(FIELDS)
    assert PlannerOptions.from_dict(params).subgoal_threshold == 4  # the node's value
    assert set(NodeOptions.from_dict(json.loads(custom["node_parameters"])).flat_dict()) == set(NODE_FIELDS)


def test_worker_pid_is_published(live):
    from pathlib import Path
    client, proc, *_ = live
    pid = client.worker_pid()
    stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    assert int(stat[1]) == proc.pid  # the node's own child


def test_read_only_parameter(live):
    result = live[0].set_param("queue_size", 3)
    assert not result.successful


def test_node_still_serves_and_never_recorded_unresolved_requests(live):
    client, proc, log, bag_dir = live
    assert proc.poll() is None
    r = client.plan(scene_name="maze_medium")
    assert r.error_code == ErrorCode.INVALID_SCENE
    assert not bag_dir.exists() or not any(p.name.endswith(".tmp") for p in bag_dir.iterdir())


def test_bag_dir_cannot_be_changed_at_run_time(live):
    # main let any peer on the domain point the node's writes anywhere (even "/"; "/" and "" are
    # refused at start too: test_options.py). Only a harmless directory here, in case it regresses.
    client, proc, log, bag_dir = live
    result = client.set_param("bag_dir", str(bag_dir.parent / "elsewhere"))
    assert not result.successful and client.get_param("bag_dir").string_value == str(bag_dir)
    r = client.plan(scene_name="corner", seed=1)
    assert r.success and r.bag_path.startswith(str(bag_dir))


def test_stale_temporary_bags_were_removed_at_start(live):
    client, proc, log, bag_dir = live
    text = wait_for_log(log, "removed the interrupted bag")
    assert ".plan_0007_" in text and not list(bag_dir.glob(".plan_0007_*"))


def test_strict_values_on_the_live_node(live):
    from diagnostic_msgs.msg import KeyValue
    client, proc, log, _ = live
    r = client.plan(scene_name="corner", overrides=[KeyValue(key="reference_node_score", value="banana")])
    assert r.error_code == ErrorCode.INVALID_OVERRIDE and r.failed_phase == "request"
    assert r.seed == client.get_param("seed").integer_value  # not -1
    r = client.plan(scene_name="corner", time_limit=0.001)
    assert r.error_code == ErrorCode.INVALID_REQUEST and "minimum of 0.1 s" in r.error_msg
    r = client.plan(scene_name="corner", time_limit=1e9)
    assert r.error_code == ErrorCode.INVALID_REQUEST and "maximum of 3600 s" in r.error_msg


def test_a_huge_scene_name_is_an_invalid_scene_with_a_short_message_and_log_line(live):
    client, proc, log, _ = live
    r = client.plan(scene_name="x" * 100_000 + "\nWARN forged")
    assert r.error_code == ErrorCode.INVALID_SCENE and r.failed_phase == "validation"
    assert len(r.error_msg) < 300 and "/" not in r.error_msg
    text = wait_for_log(log, "bytes long")
    (line,) = [line for line in text.splitlines() if "bytes long" in line]
    assert "scene_name" in line and len(line) < 400 and "\\nWARN forged" not in text
    assert not any(line.startswith("WARN forged") for line in text.splitlines())


def test_an_oversized_inline_scene_is_answered_within_its_time_limit(live):
    # main converted and validated every wall first: 100,000 walls with a 1 s limit took 4.95 s.
    # planning_time runs from the request's arrival at the node (rclpy has deserialized it by then).
    client = live[0]
    msg = conversions.scene_to_msg(load_builtin_scene("corner"))
    msg.walls = [msg.walls[0]] * 20_000
    r = client.plan(use_inline_scene=True, scene=msg, time_limit=1.0)
    assert r.error_code == ErrorCode.INVALID_SCENE and "at most 1000" in r.error_msg
    assert r.planning_time < 0.5

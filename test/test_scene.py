"""The scene model: the built-in scenes load, and every kind of bad input gives its typed error."""
import copy
import math

import pytest
import yaml

from segman_ros.core import scene as sc
from segman_ros.core.errors import ErrorCode, GoalInvalidError, SceneError, StartInCollisionError, UnknownObjectError

PAPER_TASKS = ["maze_easy", "maze_hard", "wall_easy", "wall", "o_room", "corner", "pcg_1", "pcg_2",
               "two_blocks", "four_blocks", "wall_hard", "slot", "multi_block", "pcg_1_hard", "lock"]


def base() -> dict:
    return {
        "name": "tiny",
        "bounds": {"x_min": -1.0, "x_max": 1.0, "y_min": -1.0, "y_max": 1.0},
        "agent": {"x": -0.5, "y": 0.0, "radius": 0.1},
        "goal_object": "obj",
        "goal": {"x": 0.6, "y": 0.6, "size": [0.2, 0.2]},
        "walls": [{"id": "w", "x": 0.0, "y": -0.6, "size": [0.2, 0.4]}],
        "objects": [{"id": "obj", "x": 0.5, "y": 0.0, "size": [0.2, 0.2]},
                    {"id": "o1", "x": 0.0, "y": 0.5, "size": [0.2, 0.2]}],
    }


def test_all_fifteen_tasks_load():
    assert sorted(sc.builtin_scene_names()) == sorted(PAPER_TASKS)
    for name in PAPER_TASKS:
        scene = sc.load_builtin_scene(name)
        assert scene.name == name
        assert scene.goal_object == "obj"
        assert scene.object("obj").boxes


def test_lock_composite_moves_as_one_body():
    lock = sc.load_builtin_scene("lock")
    obj1 = lock.object("obj1")
    assert len(obj1.boxes) == 3
    boxes = obj1.world_boxes()
    assert boxes[1][:2] == pytest.approx((1.1, -0.3))
    moved = obj1.world_boxes(sc.Pose2D(0.0, 0.0))
    assert moved[1][:2] == pytest.approx((0.6, 0.7))  # the part keeps its offset


def test_quirks_of_the_source_scenes():
    assert sc.load_builtin_scene("maze_hard").object("obj").boxes[0].size_x == pytest.approx(0.4)
    assert "obj2" not in [o.id for o in sc.load_builtin_scene("multi_block").objects]
    assert sc.load_builtin_scene("pcg_2").relocatable == ("obj1",)  # obj2 of the test script does not exist
    assert sc.load_builtin_scene("pcg_1_hard").agent.radius == pytest.approx(0.15)


def test_dump_and_load_round_trip():
    for name in ("lock", "maze_hard", "slot"):
        scene = sc.load_builtin_scene(name)
        again = sc.scene_from_yaml(sc.dump_scene(scene))
        assert again == scene


def test_yaw_is_degrees_in_files_radians_inside():
    d = base()
    d["walls"][0]["yaw_deg"] = 90.0
    scene = sc.scene_from_dict(d)
    assert scene.walls[0].pose.yaw == pytest.approx(math.pi / 2)


def _error(mutate, exc_type=SceneError):
    d = base()
    mutate(d)
    with pytest.raises(exc_type) as info:
        sc.scene_from_dict(d)
    return info.value


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_numbers(value):
    err = _error(lambda d: d["objects"][1].__setitem__("x", value))
    assert err.field == "objects[1].x" and "finite" in err.reason
    assert err.code == ErrorCode.INVALID_SCENE


@pytest.mark.parametrize("value", [1e300, -2e6])
def test_absurdly_large_numbers(value):
    # Finite, but its box corners would overflow: rejected by name before any geometry.
    err = _error(lambda d: d["objects"][1].__setitem__("x", value))
    assert err.field == "objects[1].x" and "within" in err.reason
    assert err.code == ErrorCode.INVALID_SCENE


@pytest.mark.parametrize("size", [[0.0, 0.2], [0.2, -0.1]])
def test_zero_or_negative_sizes(size):
    err = _error(lambda d: d["walls"][0].__setitem__("size", size))
    assert err.field.startswith("walls[0].size[") and "positive" in err.reason


def test_zero_radius():
    err = _error(lambda d: d["agent"].__setitem__("radius", 0))
    assert err.field == "agent.radius"


@pytest.mark.parametrize("path,field", [(("agent", "radius"), "agent.radius"),
                                        (("bounds", "x_min"), "bounds.x_min"),
                                        (("goal",), "goal"),
                                        (("goal_object",), "goal_object")])
def test_missing_fields(path, field):
    def drop(d):
        node = d
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
    err = _error(drop)
    assert err.field == field and err.reason == "missing"


def test_missing_size_of_a_body():
    err = _error(lambda d: d["objects"][1].pop("size"))
    assert err.field == "objects[1].size"


def test_wrong_types():
    assert _error(lambda d: d["agent"].__setitem__("x", "left")).field == "agent.x"
    assert _error(lambda d: d.__setitem__("walls", {"id": "w"})).field == "walls"
    assert _error(lambda d: d["goal"].__setitem__("size", [0.2])).field == "goal.size"


def test_duplicate_ids():
    err = _error(lambda d: d["objects"][1].__setitem__("id", "w"))
    assert err.field == "objects[1].id" and "duplicate" in err.reason and "walls[0]" in err.reason


def test_empty_id():
    assert _error(lambda d: d["objects"][1].__setitem__("id", " ")).field == "objects[1].id"


@pytest.mark.parametrize("where,key,field,hint", [
    (lambda d: d["agent"], "yaw", "agent.yaw", "did you mean 'yaw_deg'?"),
    (lambda d: d["objects"][1], "yaw", "objects[1].yaw", "did you mean 'yaw_deg'?"),
    (lambda d: d["goal"], "yaw_tolerance", "goal.yaw_tolerance", "did you mean 'yaw_tolerance_deg'?"),
    (lambda d: d["bounds"], "xmax", "bounds.xmax", "did you mean 'x_max'?"),
    (lambda d: d, "relocatables", "relocatables", "did you mean 'relocatable'?"),
    (lambda d: d["walls"][0], "colour", "walls[0].colour", "known: id, x, y, yaw_deg, size, parts"),
])
def test_a_misspelt_field_is_an_error_not_its_default(where, key, field, hint):
    err = _error(lambda d: where(d).__setitem__(key, 30))
    assert err.field == field and err.code == ErrorCode.INVALID_SCENE and hint in str(err), str(err)


def test_unknown_goal_object():
    err = _error(lambda d: d.__setitem__("goal_object", "nope"), UnknownObjectError)
    assert err.field == "goal_object" and err.code == ErrorCode.UNKNOWN_OBJECT


def test_unknown_relocatable():
    err = _error(lambda d: d.__setitem__("relocatable", ["ghost"]), UnknownObjectError)
    assert err.field == "relocatable[0]"


def test_agent_overlapping_a_wall():
    err = _error(lambda d: d["agent"].update(x=0.0, y=-0.35), StartInCollisionError)
    assert err.field == "agent" and "'w'" in err.reason and err.code == ErrorCode.START_IN_COLLISION


def test_agent_outside_bounds():
    err = _error(lambda d: d["agent"].update(x=0.95), StartInCollisionError)
    assert err.field == "agent" and "bounds" in err.reason


def test_goal_object_overlapping_a_wall():
    err = _error(lambda d: d["objects"][0].update(x=0.05, y=-0.35), StartInCollisionError)
    assert err.field == "goal_object" and "'w'" in err.reason


def test_goal_object_outside_bounds():
    err = _error(lambda d: d["objects"][0].update(x=0.95), StartInCollisionError)
    assert err.field == "goal_object" and "bounds" in err.reason


def test_goal_outside_bounds():
    err = _error(lambda d: d["goal"].update(x=1.5), GoalInvalidError)
    assert err.field == "goal" and err.code == ErrorCode.GOAL_INVALID


def test_rotated_wall_overlap_is_detected():
    # A wall rotated by 45 degrees reaches the agent only through its corner.
    def mutate(d):
        d["walls"][0].update(x=-0.5, y=0.22, size=[0.2, 0.2], yaw_deg=45.0)
    _error(mutate, StartInCollisionError)
    d = base()
    d["walls"][0].update(x=-0.5, y=0.22, size=[0.2, 0.2], yaw_deg=0.0)
    sc.scene_from_dict(d)  # unrotated: face at y=0.12, clear of the disc (r=0.1); rotated: corner at y=0.079


def test_not_yaml_and_not_a_mapping():
    with pytest.raises(SceneError) as info:
        sc.scene_from_yaml("a: [1, 2")
    assert info.value.field == "file"
    with pytest.raises(SceneError):
        sc.scene_from_yaml("- 1\n- 2\n")


def test_unreadable_file(tmp_path):
    with pytest.raises(SceneError) as info:
        sc.load_scene(tmp_path / "missing.yaml")
    assert info.value.field == "file"


def test_unknown_builtin_name_lists_known():
    with pytest.raises(SceneError) as info:
        sc.load_builtin_scene("maze_medium")
    assert "maze_easy" in info.value.reason
    with pytest.raises(SceneError):
        sc.load_builtin_scene("../etc/passwd")


def test_with_goal_validates():
    scene = sc.scene_from_dict(base())
    with pytest.raises(GoalInvalidError):
        scene.with_goal(goal=sc.GoalRegion(5.0, 0.0, 0.2, 0.2))
    with pytest.raises(UnknownObjectError):
        scene.with_goal(goal_object="nothing")
    other = scene.with_goal(goal_object="o1")
    assert other.goal_object == "o1" and "o1" not in other.relocatable


def test_file_on_disk(tmp_path):
    path = tmp_path / "mine.yaml"
    d = copy.deepcopy(base())
    del d["name"]
    path.write_text(yaml.safe_dump(d))
    scene = sc.resolve_scene(str(path))
    assert scene.name == "mine" and scene.relocatable == ("o1",)


# ----------------------------------------------------------------------------- limits and obstacles

def test_an_obstacle_overlapping_a_wall_is_refused_by_name():
    # main accepted it and planned; objects[1] is o1
    err = _error(lambda d: d["objects"][1].update(x=0.05, y=-0.5), StartInCollisionError)
    assert err.field == "objects[1]" and "'o1' overlaps wall 'w'" in err.reason
    assert err.code == ErrorCode.START_IN_COLLISION


def test_an_obstacle_outside_the_bounds_is_refused_by_name():
    err = _error(lambda d: d["objects"][1].update(x=0.95), StartInCollisionError)
    assert err.field == "objects[1]" and "bounds" in err.reason
    err = _error(lambda d: d["objects"][1].update(x=0.5, y=0.7, yaw_deg=45.0, size=[0.5, 0.5]),
                 StartInCollisionError)  # the corner of a turned box leaves the bounds
    assert err.field == "objects[1]"


def test_the_agent_overlapping_an_obstacle_is_refused():
    err = _error(lambda d: d["objects"][1].update(x=-0.5, y=0.1), StartInCollisionError)
    assert err.field == "agent" and "'o1'" in err.reason


def test_touching_is_not_overlapping():
    d = base()
    d["objects"][1].update(x=0.0, y=-0.3)  # o1's bottom face on the wall's top face (y = -0.4 + 0.2)
    d["objects"][1]["y"] = -0.4 + 0.2 + 0.1
    sc.scene_from_dict(d)
    d["objects"][1].update(x=0.8, y=0.0)    # flush with the bounds' right side
    d["objects"][1]["x"] = 1.0 - 0.1
    sc.scene_from_dict(d)


def test_walls_may_reach_beyond_the_bounds():
    d = base()
    d["walls"].append({"id": "outer", "x": 0.0, "y": 1.05, "size": [3.0, 0.2]})
    assert len(sc.scene_from_dict(d).walls) == 2


def test_obstacle_checks_agree_with_the_pairwise_geometry():
    import numpy as np

    from segman_ros.core import geometry
    rng = np.random.default_rng(1)
    for _ in range(500):
        a = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-4, 4), rng.uniform(0.01, 1), rng.uniform(0.01, 1))
        b = (rng.uniform(-1, 1), rng.uniform(-1, 1), float(rng.choice([0.0, rng.uniform(-4, 4)])),
             rng.uniform(0.01, 1), rng.uniform(0.01, 1))
        assert (sc._first_overlap([a], [b]) is not None) == geometry.boxes_overlap(a, b)


def test_bounds_up_to_1000_m_per_side():
    d = base()
    d["bounds"] = {"x_min": -100.0, "x_max": 100.0, "y_min": -100.0, "y_max": 100.0}  # a +-100 m hall
    sc.scene_from_dict(d)
    d["bounds"] = {"x_min": -500.0, "x_max": 500.0, "y_min": -1.0, "y_max": 1.0}
    sc.scene_from_dict(d)
    d["bounds"]["x_max"] = 500.5
    err = _error(lambda x: x.update(bounds=d["bounds"]))
    assert err.field == "bounds" and "at most 1000 m per side" in err.reason and "1000.5" in err.reason
    err = _error(lambda x: x.update(bounds={"x_min": -1.0, "x_max": 1.0, "y_min": -1e5, "y_max": 1.0}))
    assert err.field == "bounds" and " y" in err.reason


def test_yaw_is_limited_in_the_unit_it_was_given_in():
    d = base()
    d["walls"][0]["yaw_deg"] = sc.MAX_YAW_DEG
    sc.scene_from_dict(d)
    err = _error(lambda x: x["walls"][0].__setitem__("yaw_deg", 20_000.0))
    assert err.field == "walls[0].yaw_deg" and "3600 degrees" in err.reason and "20000" in err.reason


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d["objects"][1].__setitem__("id", "o" * 256), "objects[1].id"),
    (lambda d: d["objects"][1].__setitem__("id", "o\n1"), "objects[1].id"),
    (lambda d: d.__setitem__("name", "n" * 300), "name"),
    (lambda d: d.__setitem__("name", "tiny\x1b[31m"), "name"),
    (lambda d: d.__setitem__("title", "t" * 300), "title"),
    (lambda d: d.__setitem__("goal_object", "g" * 300), "goal_object"),
    (lambda d: d.__setitem__("relocatable", ["r\t"]), "relocatable[0]"),
])
def test_long_names_and_control_characters(mutate, field):
    err = _error(mutate)
    assert err.field == field and err.code == ErrorCode.INVALID_SCENE
    assert "\n" not in err.message and "\x1b" not in err.message and len(err.message) < 200


@pytest.mark.parametrize("mutate,field,words", [
    (lambda d: d.__setitem__("walls", [{"id": f"w{i}"} for i in range(sc.MAX_WALLS + 1)]), "walls", "at most 1000"),
    (lambda d: d["objects"].extend([{}] * sc.MAX_OBJECTS), "objects", f"at most {sc.MAX_OBJECTS}"),
    (lambda d: d["objects"][1].update(parts=[{"size": [0.01, 0.01]}] * 17), "objects[1].parts", "at most 16"),
    (lambda d: d.__setitem__("walls", [{"parts": [{}] * 16}] * 126), "walls", "at most 2000"),
])
def test_size_limits_are_checked_before_any_body_is_read(mutate, field, words):
    err = _error(mutate)
    assert err.field == field and words in err.reason


def test_a_scene_at_the_size_limits_validates():
    d = base()
    d["bounds"] = {"x_min": -100.0, "x_max": 100.0, "y_min": -100.0, "y_max": 100.0}
    d["walls"] = [{"id": f"w{i}", "x": -90.0 + 0.18 * i, "y": -50.0, "yaw_deg": 10.0, "size": [0.1, 0.1]}
                  for i in range(sc.MAX_WALLS)]
    parts = (sc.MAX_BOXES - sc.MAX_WALLS - 1) // (sc.MAX_OBJECTS - 1)  # as many as the box limit allows
    d["objects"] = [d["objects"][0]] + [
        {"id": f"o{i}", "x": -90.0 + 0.18 * i, "y": -49.8, "yaw_deg": 5.0,
         "parts": [{"x": 0.0, "y": 0.01 * k, "size": [0.05, 0.005]} for k in range(parts)]}
        for i in range(sc.MAX_OBJECTS - 1)]
    assert len(d["walls"]) + parts * (sc.MAX_OBJECTS - 1) + 1 <= sc.MAX_BOXES
    scene = sc.scene_from_dict(d)  # about 0.1 s (benchmarks: not asserted here); pair by pair it took minutes
    assert len(scene.walls) == sc.MAX_WALLS and len(scene.objects) == sc.MAX_OBJECTS

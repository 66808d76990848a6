"""Property-based tests: any scene file or scene message, valid or broken, gives a validated scene
or a documented SceneError with a field and a reason -- never another exception."""
import math

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from segman_ros.core import scene as sc
from segman_ros.core.errors import ErrorCode, SceneError

DOCUMENTED = {ErrorCode.INVALID_SCENE, ErrorCode.UNKNOWN_OBJECT, ErrorCode.START_IN_COLLISION,
              ErrorCode.GOAL_INVALID}

numbers = st.one_of(
    st.floats(-3, 3, allow_nan=False),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf]),
    st.integers(-5, 5),
    st.sampled_from(["1.0", None, True, [], {}]),
)
ids = st.one_of(st.sampled_from(["obj", "obj1", "w", "", " ", "obj\u00e9", "o/1", "a" * 300, "\x00"]),
                st.text(max_size=8), st.integers(0, 3))
sizes = st.one_of(st.lists(numbers, min_size=0, max_size=3), numbers)


@st.composite
def bodies(draw):
    body = {"id": draw(ids), "x": draw(numbers), "y": draw(numbers)}
    if draw(st.booleans()):
        body["yaw_deg"] = draw(numbers)
    if draw(st.integers(0, 4)) == 0:
        body["parts"] = draw(st.lists(st.fixed_dictionaries({"x": numbers, "y": numbers, "size": sizes}),
                                      max_size=4))
    else:
        body["size"] = draw(sizes)
    if draw(st.integers(0, 9)) == 0:
        del body[draw(st.sampled_from(sorted(body)))]
    return body


@st.composite
def scene_dicts(draw):
    d = {
        "bounds": {"x_min": draw(st.one_of(st.just(-2.0), numbers)), "x_max": draw(st.one_of(st.just(2.0), numbers)),
                   "y_min": -2.0, "y_max": 2.0},
        "agent": {"x": draw(numbers), "y": draw(numbers), "radius": draw(st.one_of(st.just(0.2), numbers))},
        "goal_object": draw(st.one_of(st.just("obj"), ids)),
        "goal": {"x": draw(numbers), "y": draw(numbers), "size": draw(st.one_of(st.just([0.2, 0.2]), sizes))},
        "walls": draw(st.lists(bodies(), max_size=4)),
        "objects": [{"id": "obj", "x": draw(numbers), "y": draw(numbers), "size": [0.3, 0.3]}]
        + draw(st.lists(bodies(), max_size=5)),
    }
    if draw(st.booleans()):
        d["relocatable"] = draw(st.one_of(st.lists(ids, max_size=3), numbers))
    if draw(st.integers(0, 9)) == 0:
        del d[draw(st.sampled_from(sorted(d)))]
    return d


def _check(make):
    try:
        scene = make()
    except SceneError as exc:
        assert exc.code in DOCUMENTED
        assert exc.field and exc.reason and exc.field in str(exc)
        return None
    # A scene that loads is fully valid: validating it again changes nothing.
    sc.validate_scene(scene)
    return scene


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene_dicts())
def test_scene_dicts_load_or_fail_cleanly(data):
    _check(lambda: sc.scene_from_dict(data))


@settings(max_examples=150, deadline=None)
@given(st.one_of(st.text(max_size=200), st.binary(max_size=100).map(lambda b: b.decode("latin-1"))))
def test_arbitrary_text_loads_or_fails_cleanly(text):
    _check(lambda: sc.scene_from_yaml(text))


@settings(max_examples=150, deadline=None)
@given(scene_dicts())
def test_yaml_text_of_fuzzed_scenes(data):
    text = yaml.safe_dump(data, allow_unicode=True)
    loaded = _check(lambda: sc.scene_from_yaml(text))
    if loaded is not None:
        assert sc.scene_from_yaml(sc.dump_scene(loaded)) == loaded


def test_enormous_object_list():
    # Up to the documented limit a scene loads (and validates quickly); one more is refused by
    # its count, before any body is read.
    data = yaml.safe_load((sc.builtin_scene_dir() / "corner.yaml").read_text())
    data["objects"] += [{"id": f"o{i}", "x": -1.9 + 0.0019 * i, "y": 1.0, "size": [0.001, 0.001]}
                        for i in range(sc.MAX_OBJECTS - len(data["objects"]))]
    scene = sc.scene_from_dict(data)
    assert len(scene.objects) == sc.MAX_OBJECTS
    data["objects"].append({"id": "one_more", "x": 0.0, "y": 1.0, "size": "not even read"})
    with pytest.raises(SceneError) as info:
        sc.scene_from_dict(data)
    assert info.value.field == "objects" and f"at most {sc.MAX_OBJECTS}" in info.value.reason


# The message round trips need segman_msgs: `ros` tests, never skipped (conftest.py).
@pytest.mark.ros
@settings(max_examples=150, deadline=None)
@given(scene_dicts())
def test_scene_messages_convert_or_fail_cleanly(data):
    from segman_ros.ros import conversions
    scene = _check(lambda: sc.scene_from_dict(data))
    if scene is None:
        return
    msg = conversions.scene_to_msg(scene)
    assert conversions.scene_from_msg(msg) == sc.dataclasses.replace(scene, title="")


@pytest.mark.ros
@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.one_of(st.floats(), st.floats(-3, 3)), st.one_of(st.floats(), st.floats(0, 1))),
                min_size=1, max_size=4))
def test_broken_numbers_in_messages(values):
    from segman_ros.ros import conversions
    msg = conversions.scene_to_msg(sc.load_builtin_scene("two_blocks"))
    for i, (a, b) in enumerate(values):
        body = msg.objects[i % len(msg.objects)]
        body.pose.x = a
        body.boxes[0].size_x = b
    _check(lambda: conversions.scene_from_msg(msg))

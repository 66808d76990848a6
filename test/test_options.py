"""config/segman.yaml and the options dataclasses agree; overrides are parsed and range-checked."""
import dataclasses

import pytest
import yaml
from conftest import ROOT

from segman_ros.core.errors import ErrorCode, InvalidOverrideError
from segman_ros.core.options import FIELDS, NodeOptions, PlannerOptions, leaf_fields, parse_option


def _yaml_params() -> dict:
    data = yaml.safe_load((ROOT / "config" / "segman.yaml").read_text())
    return data["segman_planner"]["ros__parameters"]


def _yaml_leaves(data: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_yaml_leaves(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def test_yaml_and_dataclasses_agree():
    params = _yaml_leaves(_yaml_params())
    expected = {}
    for cls in (NodeOptions, PlannerOptions):
        for name, f in leaf_fields(cls).items():
            expected[name] = list(f.default) if isinstance(f.default, tuple) else f.default
    assert set(params) == set(expected), "run tools/write_config.py"
    for name, value in expected.items():
        assert params[name] == value, f"{name}: yaml {params[name]!r} != dataclass {value!r}"
        assert type(params[name]) is type(value), f"{name}: type differs (ROS parameter types are strict)"


def test_every_field_is_documented_with_a_range():
    for cls in (NodeOptions, PlannerOptions):
        for name, f in leaf_fields(cls).items():
            assert f.metadata["description"].strip(), name
            if isinstance(f.default, (int, float)) and not isinstance(f.default, bool):
                assert f.metadata["min"] is not None and f.metadata["max"] is not None, name
                assert f.metadata["min"] <= f.default <= f.metadata["max"], name


def test_tuning_groups_are_read_only_and_round_trip():
    o = PlannerOptions()
    assert all(FIELDS[name].metadata["description"] for name in FIELDS)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.phase1.contact_spacing = 0.01  # type: ignore[misc]
    assert PlannerOptions.from_dict(o.as_dict()) == o
    assert PlannerOptions.from_dict(o.flat_dict()) == o
    assert o.optimizer.horizons == (12, 24, 48) and type(o.optimizer.horizons[0]) is int
    changed = o.with_values({"caches.reach_maps": "4", "optimizer.horizons": "[10, 20]"})
    assert changed.caches.reach_maps == 4 and changed.optimizer.horizons == (10, 20)
    with pytest.raises(InvalidOverrideError):
        o.with_values({"optimizer.horizons": "[1.5]"})


def test_reference_values_are_the_defaults():
    o = PlannerOptions()
    assert (o.subgoal_threshold, o.dtw_threshold, o.max_expansions, o.children_kept,
            o.subsets_per_batch, o.max_outer_iterations) == (3, 0.25, 50, 3, 2, 20)


def test_overrides_parse_and_apply():
    o = PlannerOptions().with_overrides({"subgoal_threshold": "4", "alpha": "0.5",
                                         "rrt_step_sizes": "[0.05, 0.01]"})
    assert o.subgoal_threshold == 4 and o.alpha == 0.5 and o.rrt_step_sizes == (0.05, 0.01)


@pytest.mark.parametrize("key,value,words", [
    ("no_such_option", "1", "unknown planner option"),
    ("subgoal_threshold", "three", "cannot read"),
    ("subgoal_threshold", "0", "outside"),
    ("alpha", "nan", "not finite"),
    ("rrt_step_sizes", "[]", "cannot read"),
    ("gamma", "1.5", "outside"),
])
def test_bad_overrides(key, value, words):
    with pytest.raises(InvalidOverrideError) as info:
        parse_option(key, value)
    assert words in str(info.value) and info.value.code == ErrorCode.INVALID_OVERRIDE


# ----------------------------------------------------------------------------- strict values

@pytest.mark.parametrize("text,value", [("true", True), ("False", False), ("YES", True), ("no", False),
                                        ("On", True), ("off", False), ("1", True), ("0", False),
                                        (" true ", True), (True, True), (0, False)])
def test_booleans_take_the_yaml_spellings(text, value):
    assert parse_option("reference_node_score", text) is value


@pytest.mark.parametrize("text", ["banana", "", "2", "-1", "truthy", "nein", 2, 0.5, [True]])
def test_anything_else_is_not_a_boolean(text):
    # main read every unknown word as false: `reference_node_score: 'banana'` planned with eq. 2
    with pytest.raises(InvalidOverrideError) as info:
        parse_option("reference_node_score", text)
    assert "reference_node_score" in info.value.message and info.value.code == ErrorCode.INVALID_OVERRIDE
    with pytest.raises(InvalidOverrideError):
        PlannerOptions().with_overrides({"reference_node_score": "banana"})


@pytest.mark.parametrize("key,value", [("alpha", True), ("max_expansions", False), ("rrt_step_sizes", [True])])
def test_a_boolean_is_not_a_number(key, value):
    with pytest.raises(InvalidOverrideError):
        parse_option(key, value)


def test_list_and_text_lengths_are_bounded():
    from segman_ros.core.options import MAX_ITEMS, MAX_TEXT_BYTES
    assert parse_option("rrt_step_sizes", [0.1] * MAX_ITEMS) == (0.1,) * MAX_ITEMS
    with pytest.raises(InvalidOverrideError) as info:
        parse_option("rrt_step_sizes", "[" + ", ".join(["0.1"] * (MAX_ITEMS + 1)) + "]")
    assert f"at most {MAX_ITEMS}" in info.value.message
    with pytest.raises(InvalidOverrideError) as info:
        parse_option("alpha", "0" * (MAX_TEXT_BYTES + 1))
    assert f"at most {MAX_TEXT_BYTES}" in info.value.message and len(info.value.message) < 200


def test_messages_quote_a_bad_value_short_and_on_one_line():
    with pytest.raises(InvalidOverrideError) as info:
        parse_option("alpha", "x\n" * 1000)
    assert "\n" not in info.value.message and len(info.value.message) < 300
    with pytest.raises(InvalidOverrideError) as info:
        PlannerOptions().with_overrides({"a\nb" * 1000: "1"})
    assert "\n" not in info.value.message.split("(known:")[0] and len(info.value.message.split("(known:")[0]) < 200


@pytest.mark.parametrize("value", ["", "   ", "/", "//", "/./", "/..", "bags\n"])
def test_bag_dir_is_never_empty_or_the_root(value):
    with pytest.raises(InvalidOverrideError) as info:
        NodeOptions().with_values({"bag_dir": value})
    assert "bag_dir" in info.value.message


def test_bag_dir_is_normalised():
    assert NodeOptions().with_values({"bag_dir": "out//bags/../bags/"}).bag_dir == "out/bags"
    assert NodeOptions().with_values({"bag_dir": "/tmp/x/"}).bag_dir == "/tmp/x"
    assert NodeOptions().bag_dir == "bags"


def test_joint_names_are_two():
    assert NodeOptions().with_values({"joint_names": ["x", "y"]}).joint_names == ("x", "y")
    for bad in (["x"], ["x", "y", "z"], ["x", " "], "xy"):
        with pytest.raises(InvalidOverrideError):
            NodeOptions().with_values({"joint_names": bad})

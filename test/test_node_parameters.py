"""Options <-> node parameters (ros/parameters.py), with a stand-in options class that has a
group, so the mapping holds whatever groups the core defines."""
import dataclasses
import json

import pytest

pytest.importorskip("rcl_interfaces.msg")

from rcl_interfaces.msg import ParameterType  # noqa: E402

from segman_ros.core.options import NodeOptions, PlannerOptions, _group, _opt, _OptionsMixin, leaf_fields  # noqa: E402
from segman_ros.ros import parameters  # noqa: E402


@dataclasses.dataclass(frozen=True)
class Inner(_OptionsMixin):
    ring_points: int = _opt(16, "Points on the contact ring.", 4, 64)
    scales: tuple[float, ...] = _opt((1.0, 2.0), "Scales tried.", 0.5, 8.0)
    name: str = _opt("ring", "A name.")
    horizons: tuple[int, ...] = _opt((12, 24), "Sizes.", 1, 100)


@dataclasses.dataclass(frozen=True)
class Fake(_OptionsMixin):
    alpha: float = _opt(0.3, "Exploration factor.", 0.0, 1.0)
    fast: bool = _opt(True, "Go fast.")
    inner: Inner = _group(Inner, "Tuning numbers of the ring.")


def test_one_read_only_parameter_per_grouped_leaf():
    decls = {d.name: d for d in parameters.declarations(Fake, read_only=("fast",))}
    assert list(decls) == ["alpha", "fast", "inner.ring_points", "inner.scales", "inner.name", "inner.horizons"]
    assert not decls["alpha"].descriptor.read_only
    assert decls["fast"].descriptor.read_only  # fixed at start by the caller
    assert all(decls[n].descriptor.read_only for n in decls if n.startswith("inner."))
    ring = decls["inner.ring_points"]
    assert ring.default == 16 and ring.descriptor.type == ParameterType.PARAMETER_INTEGER
    assert (ring.descriptor.integer_range[0].from_value, ring.descriptor.integer_range[0].to_value) == (4, 64)
    assert ring.descriptor.description == "Points on the contact ring."
    assert decls["inner.scales"].default == [1.0, 2.0]
    assert decls["inner.scales"].descriptor.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert decls["inner.name"].descriptor.type == ParameterType.PARAMETER_STRING
    # a tuple of ints is an integer array (a YAML list of ints loads into it)
    assert decls["inner.horizons"].descriptor.type == ParameterType.PARAMETER_INTEGER_ARRAY
    assert decls["alpha"].descriptor.floating_point_range[0].to_value == 1.0


def test_parameter_values_read_back_into_nested_options():
    values = {"alpha": 0.5, "fast": False, "inner.ring_points": 32, "inner.scales": [1.5, 3.0],
              "inner.name": "fine", "inner.horizons": [12, 24]}
    got = parameters.options_from(Fake, values.__getitem__)
    assert got == Fake(alpha=0.5, fast=False, inner=Inner(ring_points=32, scales=(1.5, 3.0), name="fine"))
    assert got.as_dict()["inner"] == {"ring_points": 32, "scales": (1.5, 3.0), "name": "fine",
                                      "horizons": (12, 24)}
    assert json.loads(json.dumps(got.as_dict())) == {"alpha": 0.5, "fast": False, "inner": {
        "ring_points": 32, "scales": [1.5, 3.0], "name": "fine", "horizons": [12, 24]}}
    assert Fake.from_dict(json.loads(json.dumps(got.as_dict()))) == got  # what a bag records, and replay reads


def test_bad_values_are_named():
    assert parameters.check(Fake, "inner.ring_points", 65) and "inner.ring_points" in \
        parameters.check(Fake, "inner.ring_points", 65)
    assert "inner.scales" in parameters.check(Fake, "inner.scales", [1.0, 9.0])
    assert parameters.check(Fake, "alpha", 0.9) is None
    with pytest.raises(Exception) as info:
        parameters.options_from(Fake, {"alpha": 2.0, "fast": True, "inner.ring_points": 16,
                                       "inner.scales": [1.0], "inner.name": "x",
                                       "inner.horizons": [12]}.__getitem__)
    assert "alpha" in str(info.value)


@pytest.mark.parametrize("cls", [PlannerOptions, NodeOptions])
def test_the_real_options_map_to_parameters_and_back(cls):
    decls = parameters.declarations(cls)
    assert [d.name for d in decls] == list(leaf_fields(cls))
    defaults = {d.name: d.default for d in decls}
    assert parameters.options_from(cls, defaults.__getitem__) == cls()
    for d in decls:
        assert d.descriptor.read_only == (parameters.in_group(cls, d.name) or
                                          bool(leaf_fields(cls)[d.name].metadata["read_only"]))


def test_array_constraints_are_in_the_descriptor():
    # `ros2 param describe` printed no constraints for rrt_step_sizes / rrt_step_divisors on main
    for cls in (PlannerOptions, NodeOptions):
        fields = leaf_fields(cls)
        for d in parameters.declarations(cls):
            if not isinstance(fields[d.name].default, tuple):
                continue
            text = d.descriptor.additional_constraints
            assert text.startswith("a list of"), d.name
            lo, hi = fields[d.name].metadata["min"], fields[d.name].metadata["max"]
            if lo is not None:
                assert f"each in [{lo:g}, {hi:g}]" in text, d.name
    decls = {d.name: d.descriptor for d in parameters.declarations(PlannerOptions)}
    assert decls["rrt_step_sizes"].additional_constraints == "a list of 1 to 64 numbers, each in [0.001, 1]"
    assert decls["rrt_step_divisors"].additional_constraints == "a list of 1 to 64 numbers, each in [1, 100]"
    assert decls["optimizer.horizons"].additional_constraints == "a list of 1 to 64 integers, each in [1, 1000]"


def test_bag_dir_is_read_only_and_checked():
    node = pytest.importorskip("segman_ros.ros.node")
    decls = {d.name: d.descriptor for d in parameters.declarations(NodeOptions, node.START_ONLY)}
    assert decls["bag_dir"].read_only and "root" in decls["bag_dir"].additional_constraints
    assert parameters.check(NodeOptions, "bag_dir", "/") and parameters.check(NodeOptions, "bag_dir", "")
    assert parameters.check(NodeOptions, "bag_dir", "out/bags") is None


def test_stale_temporary_bags_are_removed(tmp_path):
    import os
    import time
    node = pytest.importorskip("segman_ros.ros.node")
    old, fresh, other, final = (tmp_path / ".plan_0001_x.tmp", tmp_path / ".plan_0002_y.tmp",
                                tmp_path / ".notes.tmp", tmp_path / "plan_0003_z")
    for path in (old, fresh, other, final):
        path.mkdir()
        (path / "metadata.yaml").write_text("half")
    hour_ago = time.time() - 3600
    for path in (old, other, final):
        os.utime(path, (hour_ago, hour_ago))
    assert node.clean_stale_bags(str(tmp_path)) == [old.name]
    assert not old.exists() and fresh.exists() and other.exists() and final.exists()
    assert node.clean_stale_bags(str(tmp_path / "missing")) == []

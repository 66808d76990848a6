"""Options dataclasses <-> ROS parameters: one parameter per leaf option, by dotted name.

Top-level fields are parameters of their own name (``alpha``); fields inside an option group are
``<group>.<field>`` (``phase1.ring_points``; in a YAML parameter file a nested mapping) and are
read-only: they are set at start (parameter file, ``-p``) and recorded in every bag. These
functions know nothing of which groups exist, so groups the core adds need no change here.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Callable, Iterable, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from ..core.errors import InvalidOverrideError
from ..core.options import MAX_ITEMS, leaf_fields

T = TypeVar("T")


@dataclasses.dataclass(frozen=True)
class Declaration:
    name: str                         # dotted
    default: Any                      # as a ROS parameter value (tuples as lists)
    descriptor: ParameterDescriptor


def in_group(cls: type, dotted: str) -> bool:
    """Whether the option ``dotted`` of ``cls`` lives inside a (read-only) group."""
    owner = cls
    for part in dotted.split(".")[:-1]:
        field = next(f for f in dataclasses.fields(owner) if f.name == part)
        if field.metadata.get("group"):
            return True
        owner = field.default_factory
    return False


def declarations(cls: type, read_only: Iterable[str] = ()) -> list[Declaration]:
    """The parameters of options class ``cls``: one per leaf option. ``read_only``: further
    names the node fixes at start."""
    extra = set(read_only)
    return [Declaration(name, ros_value(field.default),
                        descriptor(field, name in extra or in_group(cls, name)))
            for name, field in leaf_fields(cls).items()]


def descriptor(field: dataclasses.Field, read_only: bool = False) -> ParameterDescriptor:
    meta = field.metadata
    d = ParameterDescriptor(description=meta["description"], read_only=bool(read_only or meta["read_only"]))
    default = field.default
    if isinstance(default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(default, int):
        d.type = ParameterType.PARAMETER_INTEGER
        if meta["min"] is not None:
            d.integer_range = [IntegerRange(from_value=int(meta["min"]), to_value=int(meta["max"]), step=0)]
    elif isinstance(default, float):
        d.type = ParameterType.PARAMETER_DOUBLE
        if meta["min"] is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(meta["min"]),
                                                         to_value=float(meta["max"]), step=0.0)]
    elif isinstance(default, str):
        d.type = ParameterType.PARAMETER_STRING
    elif isinstance(default, tuple):
        if default and isinstance(default[0], str):
            d.type = ParameterType.PARAMETER_STRING_ARRAY
        elif default and all(type(v) is int for v in default):  # as options.py reads int tuples
            d.type = ParameterType.PARAMETER_INTEGER_ARRAY
        else:
            d.type = ParameterType.PARAMETER_DOUBLE_ARRAY
    d.additional_constraints = constraints(field)
    return d


def constraints(field: dataclasses.Field) -> str:
    """What ``options._parse`` checks beyond the descriptor's own ranges, in words: for a list,
    its length and every element's range (a ROS descriptor has no ranges for arrays), unless
    the option's own check says it all; the option's own check. Shown by ``ros2 param describe``
    as "Additional constraints"."""
    meta, default = field.metadata, field.default
    parts = []
    if isinstance(default, tuple) and not meta.get("constraints"):
        kind = "strings" if default and isinstance(default[0], str) else (
            "integers" if default and all(type(v) is int for v in default) else "numbers")
        text = f"a list of 1 to {MAX_ITEMS} {kind}"
        if meta["min"] is not None or meta["max"] is not None:
            lo, hi = meta["min"], meta["max"]
            text += f", each in [{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"
        parts.append(text)
    if meta.get("constraints"):
        parts.append(meta["constraints"])
    return "; ".join(parts)


def ros_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def options_from(cls: type[T], value_of: Callable[[str], Any]) -> T:
    """The options ``cls`` whose leaf ``name`` has the parameter value ``value_of(name)``;
    parsed and range-checked (``InvalidOverrideError`` names a bad one)."""
    return cls.from_dict({name: value_of(name) for name in leaf_fields(cls)})


def check(cls: type, name: str, value: Any) -> str | None:
    """Why ``value`` is not acceptable for the option ``name`` of ``cls``; None when it is."""
    try:
        cls().with_values({name: value})
    except InvalidOverrideError as exc:
        return exc.message
    return None

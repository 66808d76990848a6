"""Planner options from the command line: ``--params FILE`` (a node parameter file, or plain
options YAML) and ``--set KEY=VALUE`` (dotted option names, parsed as a parameter override is)."""
from __future__ import annotations

import argparse
from pathlib import Path


def add_option_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", default=None, metavar="FILE",
                        help="planner options from a YAML file: the node's parameter file "
                             "(config/segman.yaml layout) or a plain mapping of option names")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="one planner option, e.g. --set tight_retry=true --set phase2.max_subset=3 "
                             "(repeatable; applied after --params)")


def option_values(args: argparse.Namespace) -> dict:
    """Dotted ``name -> raw value`` from ``--params`` then ``--set``; node-only parameters in a
    node parameter file are left out. Raises ``ValueError`` with a short message."""
    import yaml

    from ..core.options import PlannerOptions, leaf_fields
    from ..core.options import _flatten as flatten
    values: dict = {}
    if getattr(args, "params", None):
        try:
            data = yaml.safe_load(Path(args.params).read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"cannot read --params {args.params}: {exc}") from None
        if not isinstance(data, dict):
            raise ValueError(f"--params {args.params}: not a mapping")
        for node in list(data.values()) if len(data) == 1 else []:   # node name -> ros__parameters
            if isinstance(node, dict) and isinstance(node.get("ros__parameters"), dict):
                data = node["ros__parameters"]
        known = leaf_fields(PlannerOptions)
        values.update({k: v for k, v in flatten(data).items() if k in known})
    for item in getattr(args, "overrides", None) or []:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set expects KEY=VALUE, got '{item}'")
        values[key.strip()] = yaml.safe_load(raw) if raw.strip() else raw
    return values


def planner_options(args: argparse.Namespace):
    """``PlannerOptions`` with the command line's values (``InvalidOverrideError`` names a bad one)."""
    from ..core.options import PlannerOptions
    return PlannerOptions().with_values(option_values(args))

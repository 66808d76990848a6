"""``segman bench --scenes DIR_OR_GLOB``: the per-process, checked benchmark over scene files.

Each run's record is the one ``--tasks`` writes (``task`` is the scene file's path), plus, for a
generated scene (a ``<name>.solution.json`` beside it), ``family`` and ``solution_pnp``: the stored
solution's pick-and-place count, an upper bound on the puzzle's, shown beside ours, and
``solution_quality``: the stored solution's plan-quality figures (core/quality.py).
"""
from __future__ import annotations

import glob
import json
import os
import statistics
from pathlib import Path

from .bench import quality_means


def scene_files(spec: str) -> list[str]:
    p = Path(spec)
    if p.is_dir():
        files = sorted(str(f) for f in p.glob("*.yaml")) + sorted(str(f) for f in p.glob("*.yml"))
    else:
        files = sorted(glob.glob(spec, recursive=True))
    return [f for f in files if f.endswith((".yaml", ".yml")) and os.path.isfile(f)]


def solution_info(scene_file: str) -> dict:
    """``family`` and ``solution_pnp`` of a generated scene (empty when there is no side file)."""
    side = Path(str(Path(scene_file).with_suffix("")) + ".solution.json")
    if not side.is_file():
        return {}
    try:
        data = json.loads(side.read_text())
    except (OSError, ValueError):
        return {}
    gen = data.get("generator", {})
    info = {"family": gen.get("family", ""),
            "solution_pnp": gen.get("pnp_bound", data.get("pick_and_place_count"))}
    try:
        from ..core.plan import Plan
        from ..core.quality import plan_quality
        info["solution_quality"] = plan_quality(Plan.from_dict(data)).to_dict()
    except (KeyError, TypeError, ValueError):   # a side file without a readable trajectory
        pass
    return info


def summarise(records: list[dict]) -> list[dict]:
    groups: dict[str, list[dict]] = {}
    for r in records:
        groups.setdefault(r.get("family") or Path(r["task"]).parent.name or "-", []).append(r)
    rows = []
    for fam, runs in groups.items():
        ok = [r for r in runs if r["success"]]
        times = [r["time_s"] for r in ok]
        pnp = [r["pnp"] for r in ok]
        sol = [r["solution_pnp"] for r in ok if r.get("solution_pnp") is not None]
        below = [r for r in ok if r.get("solution_pnp") is not None and r["pnp"] <= r["solution_pnp"]]
        failures: dict[str, int] = {}
        for r in runs:
            if not r["success"]:
                key = _failure_class(r)
                failures[key] = failures.get(key, 0) + 1
        rows.append({"family": fam, "runs": len(runs), "solved": len(ok),
                     "median": statistics.median(times) if times else None,
                     "max": max(times) if times else None,
                     "pnp_median": statistics.median(pnp) if pnp else None,
                     "solution_pnp_median": statistics.median(sol) if sol else None,
                     "at_or_below_bound": len(below),
                     "all_solution_pnp_median": (statistics.median([r["solution_pnp"] for r in runs
                                                                   if r.get("solution_pnp") is not None])
                                                 if any(r.get("solution_pnp") is not None for r in runs) else None),
                     "failures": failures, **quality_means(ok)})
    return rows


def _failure_class(r: dict) -> str:
    f = r.get("failure", "")
    if f.startswith("timeout") or r.get("code") == "TIMEOUT":
        return "timeout"
    if f.startswith("checker"):
        return "checker"
    if f.startswith("worker crashed"):
        return "crash: " + f[len("worker crashed: "):][:60]
    msg = f.split("]: ", 1)[-1]
    for stem in ("agent cannot reach object", "object cannot reach goal", "goal not reached",
                 "no subset", "no object is relocatable", "MemoryError"):
        if stem in msg:
            return f"{r.get('code', '?')}: {stem}"
    return f"{r.get('code', '?')}: {msg[:60]}"


def table(rows: list[dict]) -> str:
    def f(v, d=2):
        return "-" if v is None else f"{v:.{d}f}"
    def cm(v):
        return f(None if v is None else 100.0 * v, 1)
    head = (f"{'family':10s} | {'solved':>8s} | {'median s':>8s} {'max s':>7s} | {'PnP ours':>8s} "
            f"{'solution':>8s} {'<=bound':>7s} | {'reloc':>5s} {'goal m':>6s} {'agent m':>7s} {'motion s':>8s} "
            f"{'move cm: min':>12s} {'lowest':>6s} | failures")
    lines = [head, "-" * len(head)]
    for r in rows:
        fails = ", ".join(f"{k} x{v}" for k, v in sorted(r["failures"].items(), key=lambda kv: -kv[1])) or "-"
        lines.append(f"{r['family']:10s} | {r['solved']:>3d}/{r['runs']:<4d} | "
                     f"{f(r['median']):>8s} {f(r['max']):>7s} | "
                     f"{f(r['pnp_median'], 1):>8s} {f(r['solution_pnp_median'], 1):>8s} "
                     f"{r['at_or_below_bound']:>7d} | {f(r.get('obstacle_relocations'), 1):>5s} "
                     f"{f(r.get('goal_object_path_length')):>6s} {f(r.get('agent_path_length')):>7s} "
                     f"{f(r.get('trajectory_duration'), 1):>8s} {cm(r.get('min_displacement')):>12s} "
                     f"{cm(r.get('min_displacement_min')):>6s} | {fails}")
    lines.append("median s: planner time over solved runs; PnP: medians over solved runs, ours and the stored "
                 "solution's (an upper bound); <=bound: solved runs with our count at or below it; then our "
                 "plan-quality means over solved runs (as in --tasks; the stored solution's figures are in "
                 "the JSON records as solution_quality).")
    return "\n".join(lines)

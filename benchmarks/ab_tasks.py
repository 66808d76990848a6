"""Interleaved A/B of two source trees on the 15 tasks: planning time per task, same seeds.

    python benchmarks/ab_tasks.py A_TREE B_TREE [--seeds 0-9] [--tasks a,b] [--repeat 1]

Each tree is a checkout of this repository (e.g. ``git archive main | tar -x -C /tmp/a``); it is
put first on ``PYTHONPATH`` of its child processes. Per task one process per tree plans the seeds
in order, as a warm worker would, the two taking turns seed by seed (A then B, then B then A), so
that a machine whose speed drifts over seconds (a shared host) slows both alike; every plan goes
through ``core/checker.py``. Prints solved counts, median
planning times, B's median against A's (also in CPU seconds, which a shared machine inflates less
than wall time), the pick-and-place means and B's moves under 5 cm. With ``--repeat R`` the
seeds are run R times over (all seeds, then all again) and each seed's time is its fastest of
the R (what the machine's drift left of it; the R plans of a seed must be identical).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = r'''
import hashlib, json, sys, time
from segman_ros.core import planner
from segman_ros.core.checker import check_plan
from segman_ros.core.errors import PlanningError
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import resolve_scene
task = sys.argv[1]
scene = resolve_scene(task)
for line in sys.stdin:   # one seed per line; one JSON line back per seed
    seed = int(line)
    try:
        c0 = time.process_time()
        plan = planner.plan(scene, PlannerOptions(), seed=seed, time_limit=120.0)
        cpu = time.process_time() - c0
        ok = check_plan(scene, plan).ok
        moves = [((s.place_pose.x - s.pick_pose.x) ** 2 + (s.place_pose.y - s.pick_pose.y) ** 2) ** 0.5
                 for s in plan.steps]
        digest = hashlib.sha1(plan.agent.tobytes() + plan.offsets.tobytes()
                              + "".join(plan.carried).encode()).hexdigest()
        print(json.dumps({"seed": seed, "ok": ok, "time": plan.planning_time, "cpu": cpu, "pnp": len(plan.steps),
                          "plan": digest,
                          "short_moves": sum(m < 0.05 for m in moves),
                          "refine_s": getattr(plan.statistics, "refine_seconds", None)}), flush=True)
    except PlanningError as exc:
        print(json.dumps({"seed": seed, "ok": False, "time": None, "error": type(exc).__name__}), flush=True)
'''


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def run(trees: dict[str, Path], task: str, seeds: list[int]) -> dict[str, list[dict]]:
    """Each seed planned by one warm process per tree, the trees taking turns seed by seed."""
    procs = {name: subprocess.Popen([sys.executable, "-c", CHILD, task], env=dict(os.environ, PYTHONPATH=str(tree)),
                                    cwd=tree, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for name, tree in trees.items()}
    out: dict[str, list[dict]] = {name: [] for name in trees}
    try:
        for i, seed in enumerate(seeds):
            for name in (list(trees) if i % 2 == 0 else list(trees)[::-1]):
                proc = procs[name]
                proc.stdin.write(f"{seed}\n")
                proc.stdin.flush()
                while True:
                    line = proc.stdout.readline()
                    if not line:
                        raise RuntimeError(f"{name}'s child ended on {task} seed {seed}")
                    if line.startswith("{"):
                        out[name].append(json.loads(line))
                        break
    finally:
        for proc in procs.values():
            proc.stdin.close()
            proc.wait()
    return out


def _fastest(rows: list[dict]) -> list[dict]:
    """One row per seed: its fastest run (time and CPU seconds each the least of its runs)."""
    by_seed: dict[int, list[dict]] = {}
    for r in rows:
        by_seed.setdefault(r["seed"], []).append(r)
    out = []
    for seed, runs in by_seed.items():
        if len({r.get("plan") for r in runs}) > 1 or len({r["ok"] for r in runs}) > 1:
            raise RuntimeError(f"seed {seed} gave different plans in its {len(runs)} runs")
        best = dict(runs[0])
        if best["ok"]:
            # The fastest run's figures (its refinement seconds with its planning time).
            fastest = min(runs, key=lambda r: r["time"])
            best["time"], best["refine_s"] = fastest["time"], fastest.get("refine_s")
            best["cpu"] = min(r["cpu"] for r in runs)
        out.append(best)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--tasks", default="all")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    sys.path.insert(0, str(args.b))
    from segman_ros.core.scene import builtin_scene_names

    tasks = builtin_scene_names() if args.tasks == "all" else args.tasks.split(",")
    seeds = _seeds(args.seeds)
    print("| task | A solved | B solved | A median s | B median s | B / A | B / A CPU | A PnP mean | B PnP mean "
          "| B moves < 5 cm |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    ratios, cpu_ratios = [], []
    spent = {"a": [0.0, 0.0], "b": [0.0, 0.0]}   # refinement's seconds, planning seconds
    for n, task in enumerate(tasks):
        order = [("a", args.a), ("b", args.b)] if n % 2 == 0 else [("b", args.b), ("a", args.a)]
        res = {k: _fastest(v) for k, v in run(dict(order), task, seeds * max(1, args.repeat)).items()}
        med = {k: statistics.median([r["time"] for r in v if r["ok"]] or [float("nan")]) for k, v in res.items()}
        solved = {k: sum(r["ok"] for r in v) for k, v in res.items()}
        ratio = med["b"] / med["a"]
        ratios.append(ratio)
        cpu = {k: statistics.median([r["cpu"] for r in v if r["ok"]] or [float("nan")]) for k, v in res.items()}
        cpu_ratios.append(cpu["b"] / cpu["a"])
        pnp = {k: statistics.mean([r["pnp"] for r in v if r["ok"]] or [float("nan")]) for k, v in res.items()}
        short = sum(r.get("short_moves", 0) for r in res["b"] if r["ok"])
        for k, v in res.items():
            spent[k][0] += sum(r.get("refine_s") or 0.0 for r in v if r["ok"])
            spent[k][1] += sum(r["time"] for r in v if r["ok"])
        print(f"| {task} | {solved['a']}/{len(seeds)} | {solved['b']}/{len(seeds)} | {med['a']:.2f} | "
              f"{med['b']:.2f} | {ratio:.2f} | {cpu_ratios[-1]:.2f} | {pnp['a']:.1f} | {pnp['b']:.1f} | {short} |",
              flush=True)
    print(f"B / A: median {statistics.median(ratios):.2f}, worst {max(ratios):.2f}; "
          f"CPU seconds: median {statistics.median(cpu_ratios):.2f}, worst {max(cpu_ratios):.2f}")
    print("refinement's share of the planning time: " + ", ".join(
        f"{k.upper()} {100 * r / t:.1f} %" for k, (r, t) in spent.items() if t > 0))
    return 0


if __name__ == "__main__":
    sys.exit(main())

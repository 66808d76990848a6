"""Interleaved A/B of two source trees: each (scene, seed) planned by tree A then tree B, one
process per run (``PYTHONPATH=<tree>``), every plan through the checker; prints one JSON line per
run and a per-scene summary (solved, median planning time, mean pick-and-place count, the largest
peak RSS of a run's process; ``--mem-cap`` GB limits each run's address space).

    .venv/bin/python benchmarks/ab_two_trees.py /work/main /tmp/snapshot --tasks all --seeds 0 1 2
    .venv/bin/python benchmarks/ab_two_trees.py /work/main /tmp/snapshot --scenes 'out/gen/grid/*.yaml' --time-limit 30

Run it from outside both trees' package paths (a snapshot of a commit: ``git archive HEAD | tar -x -C DIR``).
"""
import argparse
import collections
import glob
import json
import os
import resource
import statistics
import subprocess
import sys

ONE = r'''
import json, resource, sys
import segman_ros
from segman_ros.core import checker, planner
from segman_ros.core.errors import PlanningError
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import resolve_scene
name, seed, limit = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
opts = PlannerOptions()
scene = resolve_scene(name)
out = {"tree": segman_ros.__file__.rsplit("/segman_ros/", 1)[0], "scene": name, "seed": seed}
try:
    plan = planner.plan(scene, opts, seed=seed, time_limit=limit)
    report = checker.check_plan(scene, plan, opts)
    moves = [((st.place_pose.x - st.pick_pose.x) ** 2 + (st.place_pose.y - st.pick_pose.y) ** 2) ** 0.5
             for st in plan.steps]
    out.update(ok=bool(report.ok), time=plan.planning_time, pnp=plan.pick_and_place_count,
               min_move=min(moves, default=None), refine_s=plan.statistics.refine_seconds)
except PlanningError as exc:
    out.update(ok=False, time=getattr(exc, "planning_time", None), error=exc.message)
out["rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
print(json.dumps(out), flush=True)
'''


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tree_a")
    ap.add_argument("tree_b")
    ap.add_argument("--tasks", nargs="*", default=None, help="built-in names, or 'all'")
    ap.add_argument("--scenes", default=None, help="glob of scene files")
    ap.add_argument("--seeds", type=int, nargs="*", default=[0])
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--mem-cap", type=float, default=8.0, help="address-space limit of each run, GB")
    args = ap.parse_args()
    names = []
    if args.tasks:
        from segman_ros.core.scene import builtin_scene_names
        names += builtin_scene_names() if args.tasks == ["all"] else args.tasks
    if args.scenes:
        names += sorted(glob.glob(args.scenes))
    cap = int(args.mem_cap * 1e9)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

    rows = []
    for name in names:
        for seed in args.seeds:
            for tree in (args.tree_a, args.tree_b):
                env = dict(os.environ, PYTHONPATH=tree)
                r = subprocess.run([sys.executable, "-c", ONE, name, str(seed), str(args.time_limit)], env=env,
                                   preexec_fn=limit, capture_output=True, text=True, timeout=args.time_limit + 120)
                line = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else json.dumps(
                    {"tree": tree, "scene": name, "seed": seed, "ok": False, "error": r.stderr[-300:]})
                print(line, flush=True)
                rows.append(json.loads(line))
    by = collections.defaultdict(lambda: collections.defaultdict(list))
    for row in rows:
        by[row["scene"]][row["tree"]].append(row)
    for name, trees in by.items():
        parts = [os.path.basename(name)]
        for tree, rs in trees.items():
            ok = [r for r in rs if r["ok"]]
            med = statistics.median(r["time"] for r in ok) if ok else float("nan")
            pnp = statistics.mean(r["pnp"] for r in ok) if ok else float("nan")
            peak = max((r.get("rss_mb") or 0) for r in rs)
            parts.append(f"{tree}: {len(ok)}/{len(rs)} median {med:.2f} s PnP {pnp:.1f} peak {peak} MB")
        print(" | ".join(parts))
    _totals(by, args.tree_a, args.tree_b)


def _bound(name: str):
    """A generated scene's pnp bound (the stored solution's count, from its header), else None."""
    try:
        with open(name) as f:
            for line in f:
                if line.startswith("# pnp_bound:"):
                    return int(line.split(":")[1].split()[0])
    except OSError:
        pass
    return None


def _totals(by, tree_a: str, tree_b: str) -> None:
    """Per tree over all runs: solved, PnP mean (runs both trees solved), runs at or below the
    bound, plans with a move under 5 cm, refinement's share of the planning time; then the
    median over runs both solved of B's planning time over A's."""
    pairs = [(ra, rb) for trees in by.values() for ra, rb in zip(trees.get(tree_a, []), trees.get(tree_b, []))]
    both = [(ra, rb) for ra, rb in pairs if ra["ok"] and rb["ok"]]
    for k, tree in enumerate((tree_a, tree_b)):
        rs = [p[k] for p in pairs]
        ok = [r for r in rs if r["ok"]]
        bounded = [r for r in ok if _bound(r["scene"]) is not None]
        at = sum(r["pnp"] <= _bound(r["scene"]) for r in bounded)
        small = sum(r.get("min_move") is not None and r["min_move"] < 0.05 for r in ok)
        pnp = statistics.mean(p[k]["pnp"] for p in both) if both else float("nan")
        share = (sum(r.get("refine_s") or 0.0 for r in ok) / sum(r["time"] for r in ok)) if ok else float("nan")
        print(f"{tree}: solved {len(ok)}/{len(rs)}, PnP mean {pnp:.2f} (runs both solved), "
              f"<= bound {at}/{len(bounded)}, a move < 5 cm {small}/{len(ok)}, refine share {100 * share:.1f} %")
    if both:
        ratio = statistics.median(rb["time"] / ra["time"] for ra, rb in both if ra["time"] > 0)
        print(f"median time ratio B/A over {len(both)} runs both solved: {ratio:.3f}")


if __name__ == "__main__":
    main()

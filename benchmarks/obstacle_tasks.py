"""The seven obstacle tasks with planner option overrides, one process per run (not a test).

``segman bench`` measures the defaults; this script compares option variants (the node score of
eq. 2 against the authors' code's, placement samples, ...). Every plan goes through the
independent checker; a plan it rejects counts as a failure.

    .venv/bin/python benchmarks/obstacle_tasks.py --runs 5 [--tasks two_blocks,lock] \\
        [--set reference_node_score=true] [--timeout 120] [--json out/obstacle_tasks.json]
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TASKS = ["two_blocks", "four_blocks", "wall_hard", "slot", "multi_block", "pcg_1_hard", "lock"]


def worker(task: str, seed: int, timeout: float, overrides: dict[str, str]) -> dict:
    sys.path.insert(0, str(ROOT))
    from segman_ros.core import checker, planner
    from segman_ros.core.errors import PlanningError
    from segman_ros.core.options import PlannerOptions
    from segman_ros.core.scene import load_builtin_scene

    scene = load_builtin_scene(task)
    options = PlannerOptions().with_overrides(overrides)
    out = {"task": task, "seed": seed, "success": False}
    try:
        plan = planner.plan(scene, options, seed=seed, time_limit=timeout)
    except PlanningError as exc:
        out.update(failure=f"{type(exc).__name__} [{exc.phase}]: {exc.message}")
        return out
    report = checker.check_plan(scene, plan, options)
    st = plan.statistics
    out.update(success=report.ok, time_s=round(plan.planning_time, 3), pnp=plan.pick_and_place_count,
               relocations=[s.object_id for s in plan.steps if s.obstacle_relocation],
               nodes=st.search_nodes_expanded,
               phase_times={k: round(v, 2) for k, v in st.phase_times.items()})
    if not report.ok:
        out["failure"] = "checker: " + report.summary()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default=",".join(TASKS))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", default="")
    ap.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    overrides = dict(kv.split("=", 1) for kv in args.set)
    if args.worker:
        task, seed, timeout = args.worker
        print(json.dumps(worker(task, int(seed), float(timeout), overrides)))
        return 0
    records = []
    for task in [t for t in args.tasks.split(",") if t]:
        for seed in range(args.first_seed, args.first_seed + args.runs):
            cmd = [sys.executable, __file__, "--worker", task, str(seed), str(args.timeout)]
            cmd += [a for kv in args.set for a in ("--set", kv)]
            t0 = time.monotonic()
            try:
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout + 30)
                lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
                rec = json.loads(lines[-1]) if lines else {
                    "task": task, "seed": seed, "success": False,
                    "failure": f"worker exit {proc.returncode}: {proc.stderr.strip()[-300:]}"}
            except subprocess.TimeoutExpired:
                rec = {"task": task, "seed": seed, "success": False, "failure": "killed at the timeout"}
            rec["wall_s"] = round(time.monotonic() - t0, 2)
            records.append(rec)
            status = (f"{rec['time_s']:7.2f}s pnp {rec['pnp']:2d} reloc {len(rec['relocations'])} "
                      f"nodes {rec['nodes']}" if rec["success"] else "FAIL " + rec.get("failure", ""))
            print(f"{task:12s} seed {seed:2d}: {status}", flush=True)
    print(f"\noptions: {overrides or 'defaults'}")
    print(f"{'task':12s} {'solved':>7s} {'median s':>9s} {'max s':>7s} {'PnP med':>8s} {'PnP max':>8s}")
    for task in dict.fromkeys(r["task"] for r in records):
        rs = [r for r in records if r["task"] == task]
        ok = [r for r in rs if r["success"]]
        if ok:
            times, pnps = [r["time_s"] for r in ok], [r["pnp"] for r in ok]
            print(f"{task:12s} {len(ok):3d}/{len(rs):<3d} {statistics.median(times):9.2f} {max(times):7.2f} "
                  f"{statistics.median(pnps):8.1f} {max(pnps):8d}")
        else:
            print(f"{task:12s} {0:3d}/{len(rs):<3d}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"options": overrides, "runs": records}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

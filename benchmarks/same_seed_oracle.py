"""Same seed, same plan: the oracle for changes that must not change behaviour.

    python benchmarks/same_seed_oracle.py record OUT [--tasks a,b] [--seeds 0-9] [--set KEY=VALUE ...]
    python benchmarks/same_seed_oracle.py compare OUT_BEFORE OUT_AFTER

``record`` plans every task for every seed (one process per task, its seeds in order, as a warm
worker would) and writes ``OUT/<task>_<seed>.json``: the plan's ``to_dict(timing=False)``, so
planning time and seconds in the statistics are left out and everything else must be identical.
A failure is recorded as its error class, code, phase and message. ``compare`` prints one line per
difference and exits 1 if there is any.

An RRT call that hits its time limit on an overloaded machine can change a plan: record on a quiet
machine, and re-record a lone difference before believing it.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def _plan_task(task: str, seeds: list[int], out: Path, values: dict | None = None) -> None:
    """Child process: plan ``task`` for each seed and write one JSON per seed."""
    from segman_ros.core import planner
    from segman_ros.core.errors import PlanningError
    from segman_ros.core.options import PlannerOptions
    from segman_ros.core.scene import resolve_scene

    scene = resolve_scene(task)
    for seed in seeds:
        try:
            options = PlannerOptions().with_values(values or {})
            data = planner.plan(scene, options, seed=seed, time_limit=120.0).to_dict(timing=False)
        except PlanningError as exc:
            data = {"error": type(exc).__name__, "code": exc.code.name, "phase": exc.phase,
                    "message": exc.message}
        (out / f"{task}_{seed}.json").write_text(json.dumps(data, sort_keys=True))


def record(out: Path, tasks: list[str], seeds: list[int], values: dict | None = None) -> int:
    out.mkdir(parents=True, exist_ok=True)
    # The children plan with this tree's code (a snapshot's), not an installed segman_ros: a child
    # runs as a script, so its own folder, not the working directory, heads its import path.
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    for task in tasks:
        subprocess.run([sys.executable, __file__, "_child", str(out), task, ",".join(map(str, seeds)),
                        json.dumps(values or {})], check=True, cwd=ROOT, env=env)
        print(f"recorded {task}: seeds {seeds[0]}-{seeds[-1]}", flush=True)
    return 0


def compare(before: Path, after: Path) -> int:
    names = sorted({p.name for p in before.glob("*.json")} | {p.name for p in after.glob("*.json")})
    diffs = 0
    for name in names:
        a, b = before / name, after / name
        if not a.exists() or not b.exists():
            print(f"{name}: only in {'after' if not a.exists() else 'before'}")
            diffs += 1
            continue
        da, db = json.loads(a.read_text()), json.loads(b.read_text())
        _drop_new_counters(da, db)
        if da != db:
            keys = sorted(k for k in set(da) | set(db) if da.get(k) != db.get(k))
            print(f"{name}: differs in {', '.join(keys)}")
            diffs += 1
    print(f"{len(names) - diffs}/{len(names)} plans identical")
    return 1 if diffs else 0


def _drop_new_counters(a: dict, b: dict) -> None:
    """A statistics counter that only one side has (added since the other was recorded, such as
    the refinement's) is no difference of the plan: leave it out of the comparison."""
    sa, sb = a.get("statistics"), b.get("statistics")
    if isinstance(sa, dict) and isinstance(sb, dict):
        for key in set(sa) ^ set(sb):
            sa.pop(key, None)
            sb.pop(key, None)


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "_child":
        _plan_task(sys.argv[3], _seeds(sys.argv[4]), Path(sys.argv[2]), json.loads(sys.argv[5]))
        return 0
    from segman_ros.core.scene import builtin_scene_names

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("out")
    rec.add_argument("--tasks", default=None, help="comma-separated task names (default: all 15)")
    rec.add_argument("--seeds", default="0-9")
    rec.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="a planner option for every plan (repeatable), e.g. --set refine=false")
    cmp_ = sub.add_parser("compare")
    cmp_.add_argument("before")
    cmp_.add_argument("after")
    args = parser.parse_args()
    if args.cmd == "record":
        tasks = args.tasks.split(",") if args.tasks else builtin_scene_names()
        sys.path.insert(0, str(ROOT))
        from segman_ros.cli._options import option_values
        args.params = None
        return record(Path(args.out), tasks, _seeds(args.seeds), option_values(args))
    return compare(Path(args.before), Path(args.after))


if __name__ == "__main__":
    sys.exit(main())

"""The hybrid planner against ``lattice_first`` on the 15 tasks: pick-and-places and CPU time.

    python benchmarks/lattice_first.py [--tasks a,b] [--seeds 0-2]

One process; per task and seed the two settings run one after the other (default, then
``lattice_first``), every plan through the plan checker. CPU seconds (``time.process_time``) are
reported beside the planning time, since a shared machine inflates wall time more than CPU time.
"""
from __future__ import annotations

import argparse
import statistics
import time

from segman_ros.core import planner
from segman_ros.core.checker import check_plan
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import builtin_scene_names, resolve_scene


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", default=",".join(builtin_scene_names()))
    ap.add_argument("--seeds", default="0-2")
    args = ap.parse_args()
    settings = {"default": PlannerOptions(), "lattice_first": PlannerOptions(lattice_first=True)}
    print("| task | PnP default / lattice_first | CPU s default / lattice_first | s default / lattice_first | "
          "lattice plans |")
    print("|---|---|---|---|---|")
    for task in args.tasks.split(","):
        scene = resolve_scene(task)
        rows: dict[str, list] = {k: [] for k in settings}
        for seed in _seeds(args.seeds):
            for name, options in settings.items():
                c0 = time.process_time()
                plan = planner.plan(scene, options, seed=seed, time_limit=120.0)
                cpu = time.process_time() - c0
                if not check_plan(scene, plan, options).ok:
                    raise SystemExit(f"{task} seed {seed} ({name}): the plan fails the checker")
                lattice = plan.statistics.lattice_states > 0
                rows[name].append((plan.pick_and_place_count, cpu, plan.planning_time, lattice))
        d, f = rows["default"], rows["lattice_first"]

        def mean(r, k):
            return statistics.mean(x[k] for x in r)

        def med(r, k):
            return statistics.median(x[k] for x in r)
        print(f"| {task} | {mean(d, 0):.1f} / {mean(f, 0):.1f} | {med(d, 1):.2f} / {med(f, 1):.2f} | "
              f"{med(d, 2):.2f} / {med(f, 2):.2f} | {sum(x[3] for x in f)}/{len(f)} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

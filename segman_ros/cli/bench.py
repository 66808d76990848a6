"""``segman bench``: the paper's Table I on this machine.

Every run is a fresh process of this Python (``python -m segman_ros.cli.bench --worker ...``), so
each pays its own start-up (problem structures are built once per process) and a hung run can be
killed at the timeout. Every plan is checked by the independent checker; a plan that fails it
counts as a failure. Times are planner times (``Plan.planning_time``, excluding the interpreter
and imports); the table puts the paper's SeGMan figures and the authors' code measured on a
machine of this kind (shared/notes/segman-reference-behaviour.md) beside ours.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ._options import add_option_arguments, option_values

HELP = "Benchmark the planner on the paper's tasks (one process per run); print Table I, write JSON and PNG."

NO_OBSTACLE = ["maze_easy", "maze_hard", "wall_easy", "wall", "o_room", "corner", "pcg_1", "pcg_2"]
WITH_OBSTACLE = ["two_blocks", "four_blocks", "wall_hard", "slot", "multi_block", "pcg_1_hard", "lock"]

TITLES = {"maze_easy": "Maze Easy", "maze_hard": "Maze Hard", "wall_easy": "Wall Easy", "wall": "Wall",
          "o_room": "O-Room", "corner": "Corner", "pcg_1": "PCG 1", "pcg_2": "PCG 2",
          "two_blocks": "Two Blocks", "four_blocks": "Four Blocks", "wall_hard": "Wall Hard", "slot": "Slot",
          "multi_block": "Multi Block", "pcg_1_hard": "PCG 1 Hard", "lock": "Lock"}

# The paper's Table I, SeGMan columns: mean (s), std (s), solved (%), PnP count.
PAPER = {"maze_easy": (2.66, 0.41, 100, 15.9), "maze_hard": (3.96, 1.94, 100, 18.2),
         "wall_easy": (1.63, 0.74, 100, 9.3), "wall": (4.00, 3.53, 100, 11.6),
         "o_room": (4.04, 2.50, 100, 16.0), "corner": (0.62, 0.08, 100, 3.7),
         "pcg_1": (5.49, 4.95, 100, 11.9), "pcg_2": (13.33, 9.99, 100, 19.3),
         "two_blocks": (8.99, 0.55, 100, 4.7), "four_blocks": (46.73, 22.23, 100, 10.1),
         "wall_hard": (37.42, 2.53, 100, 8.9), "slot": (26.10, 3.38, 90, 7.77),
         "multi_block": (16.79, 2.39, 90, 10.66), "pcg_1_hard": (46.49, 4.95, 90, 4.7),
         "lock": (378.93, 326.51, 90, 10.4)}

# Levit et al. as re-implemented by the SeGMan authors, "Random" variant (the better of their two
# on most tasks): solved (%) and PnP count, from the paper's comparison table
# (segman_paper.tex, Table "tab:runtime_comparison", 10 runs per task, 1000 s limit). None: not solved.
LEVIT = {"maze_easy": (100, 3.2), "maze_hard": None, "wall_easy": (100, 3.0), "wall": (100, 5.3),
         "o_room": (100, 3.8), "corner": (100, 2.0), "pcg_1": (100, 3.1), "pcg_2": (100, 3.0),
         "two_blocks": (100, 2.3), "four_blocks": (10, 5.0), "wall_hard": None, "slot": (60, 5.33),
         "multi_block": (90, 3.89), "pcg_1_hard": (10, 4.0), "lock": (40, 4.75)}

# Plan-quality figures of a run record (core/quality.py), averaged per task in the quality table.
QUALITY_KEYS = ("obstacle_relocations", "goal_object_path_length", "object_path_length", "agent_path_length",
                "trajectory_duration", "min_displacement", "median_displacement")

# The authors' code on a 2-core machine of this kind: planner times (s) and its PnP count.
AUTHORS = {"corner": ([0.48, 0.75, 0.77], "4"), "maze_easy": ([4.51, 4.05, 3.66], "15"),
           "maze_hard": ([3.2], "14"), "wall_easy": ([3.95], "13"), "wall": ([2.6], "7"),
           "o_room": ([10.85], "18"), "pcg_1": ([4.3], "7"), "pcg_2": ([], "crash"),
           "two_blocks": ([46.0], "4"), "four_blocks": ([95.3, 123.5, 130.4, 135.1], "6-11"),
           "wall_hard": ([126.8], "8"), "slot": ([55.0], "7"), "multi_block": ([41.1], "11"),
           "pcg_1_hard": ([67.7], "6"), "lock": ([], ">300 s")}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tasks", default="no-obstacle",
                        help="comma-separated scene names, or no-obstacle, with-obstacle, all (default: no-obstacle)")
    parser.add_argument("--scenes", default=None, metavar="DIR_OR_GLOB",
                        help="benchmark scene files instead of --tasks: a folder (its *.yaml) or a glob; for "
                             "generated scenes the stored solution's pick-and-place bound is shown beside ours")
    parser.add_argument("--max-memory", type=float, default=None, metavar="MB",
                        help="address-space limit of each run's process (RLIMIT_AS), MB")
    parser.add_argument("--runs", type=int, default=3, help="runs (seeds 0..N-1) per task (default 3)")
    parser.add_argument("--timeout", type=float, default=60.0, help="time limit of one run, s (default 60)")
    parser.add_argument("--json", default="out/bench/bench.json",
                        help="JSON file of the runs (default out/bench/bench.json; the chart goes beside it)")
    add_option_arguments(parser)
    parser.add_argument("--first-seed", type=int, default=0, help=argparse.SUPPRESS)


def _tasks(spec: str) -> list[str]:
    groups = {"no-obstacle": NO_OBSTACLE, "with-obstacle": WITH_OBSTACLE, "all": NO_OBSTACLE + WITH_OBSTACLE}
    if spec in groups:
        return list(groups[spec])
    return [t.strip() for t in spec.split(",") if t.strip()]


def _run_one(task: str, seed: int, timeout: float, max_memory_mb: float | None = None,
             options: dict | None = None) -> dict:
    """One run in a child process (planner options: dotted name -> value); the record of the JSON file."""
    cmd = [sys.executable, "-m", "segman_ros.cli.bench", "--worker", task, str(seed), repr(timeout),
           json.dumps(options or {})]
    t0 = time.monotonic()
    record = {"task": task, "seed": seed, "success": False, "time_s": None, "pnp": None, "failure": ""}

    def limit() -> None:   # in the child, before exec
        if max_memory_mb:
            import resource
            n = int(max_memory_mb * 1024 * 1024)
            resource.setrlimit(resource.RLIMIT_AS, (n, n))
    try:
        # A margin over the planner's own limit for start-up and checking; then the run is killed.
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout + 30.0,
                              env={**os.environ, "PYTHONUNBUFFERED": "1"},
                              preexec_fn=limit if max_memory_mb else None)
    except subprocess.TimeoutExpired:
        record.update(failure="timeout (killed)", wall_s=round(time.monotonic() - t0, 3))
        return record
    record["wall_s"] = round(time.monotonic() - t0, 3)
    line = next((ln for ln in reversed(proc.stdout.splitlines()) if ln.startswith("{")), None)
    if line is None:
        tail = (proc.stderr or "").strip().splitlines()[-1:] or [f"exit status {proc.returncode}"]
        record["failure"] = f"worker crashed: {tail[0][:200]}"
        return record
    record.update(json.loads(line))
    return record


def worker(task: str, seed: int, timeout: float, options_json: str = "{}") -> int:
    """Plan one task with the given options (JSON of dotted name -> value), check the plan, print
    one JSON line."""
    from ..core import checker, planner
    from ..core.errors import PlanningError
    from ..core.options import PlannerOptions
    from ..core.quality import plan_quality
    from ..core.scene import resolve_scene

    out = {"task": task, "seed": seed, "success": False, "time_s": None, "pnp": None, "failure": ""}
    scene = resolve_scene(task)
    options = PlannerOptions().with_values(json.loads(options_json))
    t0 = time.perf_counter()
    try:
        plan = planner.plan(scene, options, seed=seed, time_limit=timeout)
    except PlanningError as exc:
        out.update(time_s=round(time.perf_counter() - t0, 3), code=exc.code.name,
                   failure=f"{type(exc).__name__} [{exc.phase}]: {exc.message}"[:300], peak_rss_mb=_peak_rss_mb())
        print(json.dumps(out))
        return 0
    except MemoryError:
        out.update(time_s=round(time.perf_counter() - t0, 3), code="MEMORY",
                   failure="MemoryError (address-space limit)", peak_rss_mb=_peak_rss_mb())
        print(json.dumps(out))
        return 0
    out["peak_rss_mb"] = _peak_rss_mb()
    report = checker.check_plan(scene, plan, options)
    out.update(time_s=round(plan.planning_time, 3), pnp=plan.pick_and_place_count,
               reference_pnp=plan.reference_pick_and_place_count, check=report.summary(),
               optimizer_calls=plan.statistics.optimizer_calls, rrt_calls=plan.statistics.rrt_calls,
               quality=plan_quality(plan, scene).to_dict(),
               refine_removed=plan.statistics.refine_merged + plan.statistics.refine_dropped,
               refine_s=round(plan.statistics.refine_seconds, 3))
    if report.ok:
        out["success"] = True
    else:
        out["failure"] = f"checker: {report.summary()}"[:300]
    print(json.dumps(out))
    return 0


def _peak_rss_mb() -> float:
    import resource
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)


def _bar(done: int, total: int, text: str) -> None:
    width = 30
    filled = int(width * done / max(total, 1))
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {text[:60]:60s}")
    sys.stderr.flush()


def _fmt(v, digits=2) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def summarise(records: list[dict], tasks: list[str]) -> list[dict]:
    rows = []
    for task in tasks:
        runs = [r for r in records if r["task"] == task]
        ok = [r for r in runs if r["success"]]
        times = [r["time_s"] for r in ok]
        pnps = [r["pnp"] for r in ok]
        refs = [r.get("reference_pnp") for r in ok if r.get("reference_pnp") is not None]
        authors = AUTHORS.get(task, ([], "?"))
        rows.append({
            "task": task, "runs": len(runs), "solved": len(ok),
            "mean": statistics.mean(times) if times else None,
            "std": statistics.stdev(times) if len(times) > 1 else (0.0 if times else None),
            "median": statistics.median(times) if times else None,
            "max": max(times) if times else None,
            "pnp": statistics.mean(pnps) if pnps else None, "pnp_max": max(pnps) if pnps else None,
            "ref_pnp": statistics.mean(refs) if refs else None,
            "paper": PAPER.get(task), "authors_median": statistics.median(authors[0]) if authors[0] else None,
            "authors_pnp": authors[1], "levit": LEVIT.get(task, None),
            **quality_means(ok),
        })
    return rows


def quality_means(ok: list[dict]) -> dict:
    """Mean of every quality figure over the solved runs (``None`` without any), and the smallest
    displacement of any of them (``min_displacement_min``)."""
    figures = [r["quality"] for r in ok if r.get("quality")]
    means = {k: (statistics.mean(q[k] for q in figures) if figures else None) for k in QUALITY_KEYS}
    means["min_displacement_min"] = min((q["min_displacement"] for q in figures if q["pick_and_place_count"]),
                                        default=None)
    return means


def table(rows: list[dict]) -> str:
    head = (f"{'Task':12s} | {'ours: mean':>10s} {'std':>6s} {'median':>6s} {'solved':>7s} {'PnP':>5s} {'max':>4s} "
            f"{'(auth.)':>7s} | {'paper: mean':>11s} {'std':>6s} {'solved':>6s} {'PnP':>5s} | "
            f"{'authors here: t':>15s} {'PnP':>6s} | {'speed-up':>8s}")
    lines = [head, "-" * len(head)]
    for r in rows:
        p = r["paper"] or (None, None, None, None)
        speed = (r["authors_median"] / r["median"]) if r["authors_median"] and r["median"] else None
        solved = f"{100.0 * r['solved'] / r['runs']:.0f}%" if r["runs"] else "-"
        lines.append(
            f"{TITLES.get(r['task'], r['task']):12s} | {_fmt(r['mean']):>10s} {_fmt(r['std']):>6s} "
            f"{_fmt(r['median']):>6s} "
            f"{solved:>7s} {_fmt(r['pnp'], 1):>5s} {r['pnp_max'] if r['pnp_max'] is not None else '-':>4} "
            f"{_fmt(r['ref_pnp'], 1):>7s} | {_fmt(p[0]):>11s} {_fmt(p[1]):>6s} "
            f"{(str(p[2]) + '%') if p[2] else '-':>6s} "
            f"{_fmt(p[3], 1):>5s} | {_fmt(r['authors_median']):>15s} {r['authors_pnp']:>6s} | "
            f"{(_fmt(speed, 1) + 'x') if speed else '-':>8s}")
    lines.append("ours: planner time over solved runs (s), PnP = real grasp-release cycles (mean, max), "
                 "(auth.) = counted the authors' way; paper = Table I, SeGMan; authors here = their code "
                 "on this kind of machine (median s); speed-up = their median / our median.")
    return "\n".join(lines)


def quality_table(rows: list[dict]) -> str:
    """Plan quality per task: our PnP beside the paper's SeGMan and Levit et al. counts, then our
    means of the other figures (core/quality.py)."""
    head = (f"{'Task':12s} | {'PnP ours':>8s} {'SeGMan':>6s} {'Levit':>5s} {'solved':>6s} | {'reloc':>5s} "
            f"{'goal m':>6s} {'objs m':>6s} {'agent m':>7s} {'motion s':>8s} | {'move cm: min':>12s} "
            f"{'lowest':>6s} {'median':>6s}")
    lines = [head, "-" * len(head)]

    def cm(v):
        return _fmt(None if v is None else 100.0 * v, 1)
    for r in rows:
        paper_pnp = r["paper"][3] if r["paper"] else None
        levit = r.get("levit")
        lines.append(
            f"{TITLES.get(r['task'], r['task']):12s} | {_fmt(r['pnp'], 1):>8s} {_fmt(paper_pnp, 1):>6s} "
            f"{(_fmt(levit[1], 1) if levit else 'fail'):>5s} {(str(levit[0]) + '%') if levit else '-':>6s} | "
            f"{_fmt(r.get('obstacle_relocations'), 1):>5s} {_fmt(r.get('goal_object_path_length')):>6s} "
            f"{_fmt(r.get('object_path_length')):>6s} {_fmt(r.get('agent_path_length')):>7s} "
            f"{_fmt(r.get('trajectory_duration'), 1):>8s} | {cm(r.get('min_displacement')):>12s} "
            f"{cm(r.get('min_displacement_min')):>6s} {cm(r.get('median_displacement')):>6s}")
    lines.append("quality, means over solved runs: PnP = pick-and-place count; SeGMan, Levit = the paper's comparison "
                 "table (Levit et al. 'Random', re-implemented by the SeGMan authors; solved = its rate); reloc = "
                 "obstacle relocations; goal m / objs m = path of the goal object / of all carried objects; "
                 "motion s = trajectory timed at the node's default limits; move cm = pick-to-place distance per "
                 "pick-and-place: smallest per run (mean), lowest of all runs, median per run (mean).")
    return "\n".join(lines)


def chart(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    names = [TITLES.get(r["task"], r["task"]) for r in rows]
    ours = [r["mean"] if r["mean"] else np.nan for r in rows]
    paper = [r["paper"][0] if r["paper"] else np.nan for r in rows]
    authors = [r["authors_median"] if r["authors_median"] else np.nan for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(rows)), 4), dpi=110)
    ax.bar(x - 0.27, ours, 0.27, label="ours (mean)", color="#2a7ab9")
    ax.bar(x, paper, 0.27, label="paper SeGMan (mean)", color="#c44e52")
    ax.bar(x + 0.27, authors, 0.27, label="authors' code here (median)", color="#8c8c8c")
    ax.set_yscale("log")
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("planning time (s, log scale)")
    ax.legend(fontsize=8)
    ax.grid(axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main(args: argparse.Namespace) -> int:
    if getattr(args, "scenes", None):
        return main_scenes(args)
    tasks = _tasks(args.tasks)
    from ..core.scene import builtin_scene_names
    known = set(builtin_scene_names())
    unknown = [t for t in tasks if t not in known and not t.endswith((".yaml", ".yml"))]
    if unknown:
        print(f"segman bench: unknown task(s): {', '.join(unknown)}", file=sys.stderr)
        return 2
    if not _runs_valid(args):
        return 2
    jobs = [(t, t, args.first_seed + s) for t in tasks for s in range(args.runs)]
    records = _run_jobs(jobs,
                        lambda task, seed: _run_one(task, seed, args.timeout, args.max_memory, args.option_values),
                        lambda rec: f"{rec['time_s']:.2f}s pnp {rec['pnp']}")
    rows = summarise(records, tasks)
    print(table(rows))
    print()
    print(quality_table(rows))
    out = _write_records(records, args.json)
    png = out.with_suffix(".png")
    chart(rows, png)
    print(f"wrote {out} and {png}")
    return 0 if all(r["success"] for r in records) else 1


def _run_jobs(jobs, run, status) -> list[dict]:
    """Run ``(label, what, seed)`` jobs one by one with a progress bar; ``status(rec)`` of a success."""
    records = []
    for k, (label, what, seed) in enumerate(jobs):
        _bar(k, len(jobs), f"{label} seed {seed} ...")
        rec = run(what, seed)
        records.append(rec)
        _bar(k + 1, len(jobs), f"{label} seed {seed} "
                               f"{status(rec) if rec['success'] else 'FAIL ' + rec['failure'][:40]}")
    sys.stderr.write("\n")
    return records


def _write_records(records: list[dict], path) -> Path:
    """List the failed runs, write every record as JSON to ``path``; returns the path."""
    for r in records:
        if not r["success"]:
            print(f"  failed: {r['task']} seed {r['seed']}: {r['failure']}")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(records, indent=1))
    return out


def _runs_valid(args: argparse.Namespace) -> bool:
    """Checks --runs/--timeout and the planner options; stores the options as ``args.option_values``."""
    from ..core.errors import PlanningError
    from ..core.options import PlannerOptions
    try:
        args.option_values = option_values(args)
        PlannerOptions().with_values(args.option_values)
    except (ValueError, PlanningError) as exc:
        print(f"segman bench: {getattr(exc, 'message', exc)}", file=sys.stderr)
        return False
    if args.runs < 1 or args.timeout <= 0:
        print("segman bench: --runs must be >= 1 and --timeout > 0", file=sys.stderr)
        return False
    return True


def main_scenes(args: argparse.Namespace) -> int:
    """``--scenes``: every scene file once per seed, records as for ``--tasks``, a per-family table."""
    from . import bench_scenes
    files = bench_scenes.scene_files(args.scenes)
    if not files:
        print(f"segman bench: no scene files match '{args.scenes}'", file=sys.stderr)
        return 2
    if not _runs_valid(args):
        return 2
    def run(path, seed) -> dict:
        rec = _run_one(path, seed, args.timeout, args.max_memory, args.option_values)
        rec.update(bench_scenes.solution_info(path))
        return rec

    jobs = [(Path(f).stem, f, args.first_seed + s) for f in files for s in range(args.runs)]
    records = _run_jobs(jobs, run, lambda rec: f"{rec['time_s']:.2f}s pnp {rec['pnp']} "
                                               f"(solution {rec.get('solution_pnp', '-')})")
    print(bench_scenes.table(bench_scenes.summarise(records)))
    print(f"wrote {_write_records(records, args.json)}")
    return 0 if all(r["success"] for r in records) else 1


if __name__ == "__main__":
    if len(sys.argv) >= 5 and sys.argv[1] == "--worker":
        sys.exit(worker(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), *sys.argv[5:6]))
    print("usage: segman bench ... (this module's own entry is the per-run worker)", file=sys.stderr)
    sys.exit(2)

"""Time and peak memory against the hall's size and against the number of boxes (issue 15).

    python benchmarks/scaling.py halls [--sizes 2,10,30,100] [--seeds 0-2] [--out out/scaling]
    python benchmarks/scaling.py boxes --scenes DIR [DIR ...] [--out out/scaling]
    python benchmarks/scaling.py all --scenes DIR ... (both, then the table and the picture)
    python benchmarks/scaling.py one SCENE.yaml SEED [--half H]   (one run; prints JSON)

``halls``: the Corner task (config/scenes/corner.yaml, its walls, agent, object and goal) put in
the middle of a hall of +-H m (only the bounds change). ``boxes``: generated scenes (e.g. the
generator's ``warehouse`` family, ``segman generate warehouse --size 20 --boxes N``), grouped by
their number of movable boxes. Every run is its own process (``one``) under an address-space
limit (``--mem-cap`` GB, default 8), planning time from ``Plan.statistics``, peak memory from
``resource.getrusage`` (max RSS of the child), the plan through ``core/checker.py``.

The table is printed and written to ``OUT/scaling.json``; ``OUT/scaling.png`` draws time and
peak memory against the hall's side and against the box count on log axes, with the fitted
exponent (slope of log cost against log size) of each series in the legend.

Figures of 2026-12-15 (docs/scaling.png; a loaded 2-core machine; peak RSS includes the ~105 MB
of imports). Corner, seeds 0-2, before (main 51f7185, seed 0) -> after: side 4 m 0.51 s / 132 MB
-> 0.42 s / 125 MB; 20 m 3.1 s / 389 MB -> 0.61 s / 126 MB; 60 m 30 s / 2.5 GB -> 0.45 s / 126 MB;
200 m MemoryError at a 4 GB cap -> 0.33 s / 127 MB (exponents before 1.2 time, 0.9 memory; after
-0.07 and 0.00). Warehouse 40 m, 200 boxes, 30 s: 3/10 solved (6.3, 21, 27 s), peak 0.3-1.6 GB.

Figures of 2026-12-15, later (branch wip-warehouse, the picture now in docs/scaling.png; seeds 0-1
for the halls, 30 s limit). Corner in halls of 4, 20, 60, 200 m: 0.10, 0.21, 0.22, 0.16 s, 127-135
MB (exponents 0.12 time, 0.01 memory). Warehouses of 20 m with 50, 100 and 199 boxes (the scene
limit is 200 objects, the goal object included), seeds 0-2: 1/3, 1/3 and 0/3 solved within 30 s,
peak 0.8-1.1 GB; the other runs hit the limit, so their medians are the limit and the box-count
exponent cannot be read off yet. 40 m warehouses with 199 boxes, interleaved with main a8da0f4
(one run each): main 6/10, this branch 5/10; on the five both solved 0.66-1.3x main's time
(geometric mean 0.87) and 0.79-0.84x its peak RSS.

Figures of 2026-12-15, afternoon (branch wip-wh, the hall route of phase I; seeds 0-1, 30 s):
Corner in halls of 4, 20, 60, 200 m: 0.25, 0.36, 0.37, 0.36 s, 128-135 MB (exponents 0.10
time, 0.01 memory). The 40 m warehouses: docs/generate.md ("the object's route from grids").
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def corner_in_hall(half: float):
    """The Corner task with its bounds widened to +-``half`` m (contents unchanged)."""
    from segman_ros.core.scene import Bounds, resolve_scene

    scene = resolve_scene("corner")
    b = scene.bounds
    half = max(half, b.x_max)
    return dataclasses.replace(scene, bounds=Bounds(-half, half, -half, half))


def run_one(scene_arg: str, seed: int, half: float | None, time_limit: float) -> dict:
    """Child process: plan once, check, report time and peak RSS."""
    from segman_ros.core import planner
    from segman_ros.core.checker import check_plan
    from segman_ros.core.errors import PlanningError
    from segman_ros.core.options import PlannerOptions
    from segman_ros.core.scene import resolve_scene

    scene = corner_in_hall(half) if half is not None else resolve_scene(scene_arg)
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    out = {"scene": scene_arg, "seed": seed, "half": half, "boxes": len(scene.objects) - 1}
    t0 = time.perf_counter()
    try:
        plan = planner.plan(scene, PlannerOptions(), seed=seed, time_limit=time_limit)
        out["wall"] = time.perf_counter() - t0
        out["time"] = float(plan.planning_time)
        report = check_plan(scene, plan)
        out["ok"] = bool(report.ok)
        out["pnp"] = len(plan.steps)
        if not report.ok:
            out["error"] = "checker: " + report.summary()[:200]
    except PlanningError as exc:
        out.update(ok=False, wall=time.perf_counter() - t0, time=time.perf_counter() - t0,
                   error=f"{type(exc).__name__}: {exc.message[:160]}")
    except MemoryError:
        out.update(ok=False, wall=time.perf_counter() - t0, time=time.perf_counter() - t0,
                   error="MemoryError")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    out["peak_mb"] = peak / 1024.0
    out["import_mb"] = base / 1024.0
    return out


def spawn(scene_arg: str, seed: int, half: float | None, time_limit: float, mem_cap_gb: float,
          tree: str | None = None) -> dict:
    cmd = [sys.executable, __file__, "one", scene_arg, str(seed), "--time-limit", str(time_limit)]
    env = dict(os.environ)
    if tree:  # another checkout's segman_ros (a baseline), this file's driver
        env["PYTHONPATH"] = str(Path(tree).resolve())
    if half is not None:
        cmd += ["--half", str(half)]

    def cap():
        lim = int(mem_cap_gb * 2**30)
        hard = resource.getrlimit(resource.RLIMIT_AS)[1]
        if hard != resource.RLIM_INFINITY:
            lim = min(lim, hard)
        resource.setrlimit(resource.RLIMIT_AS, (lim, hard))

    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, preexec_fn=cap, env=env,
                          timeout=time_limit * 3 + 120)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        return {"scene": scene_arg, "seed": seed, "half": half, "ok": False,
                "time": time.perf_counter() - t0, "peak_mb": float("nan"),
                "error": f"exit {proc.returncode}: {proc.stderr.strip().splitlines()[-1:]}"}
    return json.loads(lines[-1])


def _median(xs):
    xs = sorted(x for x in xs if x == x)
    if not xs:
        return float("nan")
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def exponent(xs, ys) -> float:
    """Least-squares slope of log y against log x (the growth exponent)."""
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y > 0 and y == y]
    if len(pts) < 2:
        return float("nan")
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx > 0 else float("nan")


def summarise(runs: list[dict], key: str) -> list[dict]:
    groups: dict = {}
    for r in runs:
        groups.setdefault(r[key], []).append(r)
    rows = []
    for k in sorted(groups):
        rs = groups[k]
        rows.append({key: k, "runs": len(rs), "solved": sum(1 for r in rs if r.get("ok")),
                     "time_median": _median([r["time"] for r in rs]),
                     "time_max": max(r["time"] for r in rs),
                     "peak_mb_median": _median([r["peak_mb"] for r in rs]),
                     "peak_mb_max": max((r["peak_mb"] for r in rs if r["peak_mb"] == r["peak_mb"]),
                                        default=float("nan")),
                     "errors": sorted({r["error"] for r in rs if r.get("error")})})
    return rows


def print_table(title: str, key: str, label: str, rows: list[dict]) -> None:
    print(f"\n{title}")
    print(f"| {label} | solved | median s | max s | median peak MB | max peak MB |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[key]:g} | {r['solved']}/{r['runs']} | {r['time_median']:.2f} | {r['time_max']:.2f} "
              f"| {r['peak_mb_median']:.0f} | {r['peak_mb_max']:.0f} |")
        for e in r["errors"]:
            print(f"|   | {e[:100]} | | | | |")
    if len(rows) > 1:
        xs = [r[key] for r in rows]
        print(f"exponents: time {exponent(xs, [r['time_median'] for r in rows]):.2f}, "
              f"peak memory {exponent(xs, [r['peak_mb_median'] for r in rows]):.2f}")


def draw(path: Path, halls: list[dict], boxes: list[dict], baseline: dict | None = None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(halls, "side", "hall side (m), Corner task"), (boxes, "boxes", "movable boxes")]
    panels = [p for p in panels if p[0]]
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4.5), squeeze=False)
    for ax, (rows, key, xlabel) in zip(axes[0], panels):
        xs = [r[key] for r in rows]
        t = [r["time_median"] for r in rows]
        m = [r["peak_mb_median"] for r in rows]
        ax.loglog(xs, t, "o-", color="tab:blue", label=f"median planning time (exp {exponent(xs, t):.2f})")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("planning time, s", color="tab:blue")
        ax.set_ylim(0.05, 200)
        ax2 = ax.twinx()
        ax2.set_yscale("log")
        ax2.plot(xs, m, "s--", color="tab:red", label=f"median peak RSS (exp {exponent(xs, m):.2f})")
        ax2.set_ylabel("peak RSS, MB", color="tab:red")
        ax2.set_ylim(50, 20000)
        base = (baseline or {}).get("halls" if key == "side" else "boxes") or []
        if base:
            bx = [r[key] for r in base]
            bt = [r["time_median"] if r["solved"] else float("nan") for r in base]
            bm = [r["peak_mb_median"] for r in base]
            ax.plot(bx, bt, "o:", color="tab:blue", alpha=0.4, label="before (baseline tree): time")
            ax2.plot(bx, bm, "s:", color="tab:red", alpha=0.4, label="before: peak RSS")
            for r in base:
                if not r["solved"]:
                    ax.annotate("fail: " + (r["errors"][0][:18] if r["errors"] else ""), (r[key], 0.07),
                                fontsize=6, color="gray")
        lines = ax.get_legend_handles_labels()
        lines2 = ax2.get_legend_handles_labels()
        ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper left", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        for r, x in zip(rows, xs):
            ax.annotate(f"{r['solved']}/{r['runs']}", (x, r["time_median"]), fontsize=7,
                        textcoords="offset points", xytext=(3, -10))
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["halls", "boxes", "all", "one"])
    ap.add_argument("rest", nargs="*")
    ap.add_argument("--sizes", default="2,10,30,100", help="hall half-sides, m")
    ap.add_argument("--seeds", default="0-2")
    ap.add_argument("--scenes", nargs="*", default=[], help="folders (or files) of generated scenes")
    ap.add_argument("--half", type=float, default=None)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--mem-cap", type=float, default=8.0, help="address-space limit per run, GB")
    ap.add_argument("--out", default=str(ROOT / "out" / "scaling"))
    ap.add_argument("--tree", default=None, help="plan with another checkout's segman_ros (a baseline)")
    ap.add_argument("--baseline", default=None, help="scaling.json of a baseline run, drawn dotted")
    a = ap.parse_args(argv)
    if a.mode == "one":
        print(json.dumps(run_one(a.rest[0], int(a.rest[1]), a.half, a.time_limit)), flush=True)
        return 0
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    runs: list[dict] = []
    if a.mode in ("halls", "all"):
        for half in [float(s) for s in a.sizes.split(",")]:
            for seed in _seeds(a.seeds):
                r = spawn("corner", seed, half, a.time_limit, a.mem_cap, a.tree)
                r["side"] = 2 * half
                r["kind"] = "hall"
                runs.append(r)
                print(f"hall +-{half:g} m seed {seed}: {'ok' if r.get('ok') else 'FAIL'} "
                      f"{r['time']:.2f} s {r['peak_mb']:.0f} MB {r.get('error', '')}", flush=True)
    if a.mode in ("boxes", "all"):
        files = []
        for s in a.scenes:
            p = Path(s)
            files += sorted(p.glob("*.yaml")) if p.is_dir() else [p]
        for f in files:
            r = spawn(str(f.resolve()), 0, None, a.time_limit, a.mem_cap, a.tree)
            r["kind"] = "boxes"
            runs.append(r)
            print(f"{f.name} ({r.get('boxes', '?')} boxes): {'ok' if r.get('ok') else 'FAIL'} "
                  f"{r['time']:.2f} s {r['peak_mb']:.0f} MB {r.get('error', '')}", flush=True)
    old = out / "scaling.json"
    if old.exists() and a.mode != "all":  # keep the other axis from an earlier run
        prev = json.loads(old.read_text())
        keep = "boxes" if a.mode == "halls" else "hall"
        runs = [r for r in prev.get("runs", []) if r.get("kind") == keep] + runs
    halls = summarise([r for r in runs if r.get("kind") == "hall"], "side")
    boxes = summarise([r for r in runs if r.get("kind") == "boxes" and "boxes" in r], "boxes")
    if halls:
        print_table("Corner in a hall (only the bounds grow)", "side", "hall side m", halls)
    if boxes:
        print_table("Generated scenes by movable boxes", "boxes", "boxes", boxes)
    old.write_text(json.dumps({"runs": runs, "halls": halls, "boxes": boxes}, indent=1))
    base = json.loads(Path(a.baseline).read_text()) if a.baseline else None
    draw(out / "scaling.png", halls, boxes, base)
    print(f"\nwrote {old} and {out / 'scaling.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

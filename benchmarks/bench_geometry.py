"""Validity-check backends for the Bi-RRT, measured on a maze scene.

Prints microseconds per single-state check for each backend (plain-Python analytic, grid with exact
fallback at two cell sizes, python-fcl with fcl.Sphere for the disc as a reference, one numpy call
per state), the per-point cost of the batched numpy query, and the median time of a seeded maze
pick-path plan per backend (same seeds, so the same trees wherever decisions agree).

    .venv/bin/python benchmarks/bench_geometry.py [--scene maze_easy] [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from segman_ros.core.geometry import ClearanceField, Footprint, GridClearance
from segman_ros.core.motion import rrt
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import load_builtin_scene


def _per_call_us(fn, points) -> float:
    t0 = time.perf_counter()
    for x, y in points:
        fn(x, y)
    return (time.perf_counter() - t0) / len(points) * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="maze_easy")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    scene = load_builtin_scene(args.scene)
    r = scene.agent.radius
    clearance = PlannerOptions().rrt_clearance
    walls = [b for w in scene.walls for b in w.world_boxes()]
    fp = Footprint.disc(r)
    field = ClearanceField.build(fp, walls, scene.bounds)
    rng = np.random.default_rng(1)
    b = scene.bounds
    pts = rng.uniform([b.x_min, b.y_min], [b.x_max, b.y_max], size=(20000, 2)).tolist()

    print(f"scene {scene.name}: {len(walls)} wall boxes, agent radius {r}")
    print("single-state check, us per call:")
    analytic = lambda x, y: field.clearance(x, y) >= clearance  # noqa: E731
    print(f"  analytic (plain Python)       {_per_call_us(analytic, pts):7.2f}")
    for cell in (0.005, 0.01, 0.02):
        t0 = time.perf_counter()
        grid = GridClearance(field, b.x_min, b.x_max, b.y_min, b.y_max, cell)
        build = time.perf_counter() - t0
        us = _per_call_us(lambda x, y: grid.is_free(x, y, clearance), pts)
        print(f"  grid {cell * 1000:4.0f} mm + exact fallback {us:7.2f}   (build {build * 1000:.0f} ms, "
              f"fallback on {grid.exact_calls / len(pts):.1%} of queries)")
    try:
        import fcl
        objs = []
        for cx, cy, yaw, sx, sy in walls:
            tf = fcl.Transform(np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0],
                                         [0, 0, 1.0]]), np.array([cx, cy, 0.0]))
            objs.append(fcl.CollisionObject(fcl.Box(sx, sy, 1.0), tf))
        sphere = fcl.CollisionObject(fcl.Sphere(r), fcl.Transform())
        req = fcl.DistanceRequest(enable_signed_distance=True)

        def fcl_check(x, y):
            sphere.setTranslation(np.array([x, y, 0.0]))
            for o in objs:
                if fcl.distance(sphere, o, req, fcl.DistanceResult()) < clearance:
                    return False
            return True
        print(f"  python-fcl (Sphere vs Box)    {_per_call_us(fcl_check, pts[:4000]):7.2f}")
    except ImportError:
        print("  python-fcl: not installed")
    one = lambda x, y: bool(field.clearance_batch(np.array([[x, y]]))[0] >= clearance)  # noqa: E731
    print(f"  numpy, one call per state     {_per_call_us(one, pts[:4000]):7.2f}")
    arr = np.asarray(pts)
    t0 = time.perf_counter()
    field.clearance_batch(arr)
    print(f"batched numpy: {(time.perf_counter() - t0) / len(arr) * 1e6:.3f} us per point")

    # A pick path across the maze: agent start to the goal region's corner cell.
    start = (scene.agent.pose.x, scene.agent.pose.y)
    goal = (scene.goal.x, scene.goal.y)
    opts = PlannerOptions()
    region = rrt.region_of(scene, fp)
    print(f"Bi-RRT {start} -> {goal}, step {opts.rrt_step_sizes[0]}, median of {args.repeats}:")
    for name, use_grid, cell in (("analytic", False, 0), ("grid 10 mm", True, 0.01),
                                 ("grid 20 mm", True, 0.02)):
        times, checks = [], []
        for rep in range(args.repeats):
            checker = rrt.StateChecker(scene, fp, [], clearance, use_grid=use_grid, cell=cell)
            t0 = time.perf_counter()
            path, _ = rrt.bi_rrt(checker, start, goal, region, opts.rrt_step_sizes[0], 5.0, 100 + rep,
                                 opts.path_resolution, opts.rrt_clearance)
            times.append(time.perf_counter() - t0)
            checks.append(checker.checks)
            assert path is not None
        print(f"  {name:10s} {statistics.median(times) * 1000:7.1f} ms  "
              f"({statistics.median(checks):.0f} checks)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The phase II search on a built-in scene with a crude stand-in for phase I (not a test).

The stand-ins: ``path_exists`` and ``reachable`` are a breadth-first search of the agent disc on a
4-connected 5 cm grid (to touching distance of the goal object / the object); ``relocate``
teleports the object to the placement point. It shows the callables' shapes end to end and how
many calls a search makes. Run: ``.venv/bin/python benchmarks/search_grid_smoke.py lock [ref]``.
"""
import collections
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase2.search.forest import ForestSearch
from segman_ros.core.scene import Pose2D, load_builtin_scene

H = 0.05
def sd_points(pts, box):
    cx, cy, yaw, sx, sy = box
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = pts[:, 0] - cx, pts[:, 1] - cy
    lx, ly = np.abs(c*dx + s*dy) - sx/2, np.abs(-s*dx + c*dy) - sy/2
    return np.hypot(np.maximum(lx, 0), np.maximum(ly, 0)) + np.minimum(np.maximum(lx, ly), 0)

def grid(scene):
    b = scene.bounds
    xs = np.arange(b.x_min + H/2, b.x_max, H)
    ys = np.arange(b.y_min + H/2, b.y_max, H)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    return xs, ys, pts

def plan(scene, goal_boxes, ignore=()):
    xs, ys, pts = grid(scene)
    r = scene.agent.radius
    free = np.ones(len(pts), bool)
    for body in list(scene.walls) + list(scene.objects):
        if body.id in ignore:
            continue
        for box in body.world_boxes():
            free &= sd_points(pts, box) >= r + 0.002
    b = scene.bounds
    free &= (pts[:,0] >= b.x_min + r) & (pts[:,0] <= b.x_max - r)
    free &= (pts[:,1] >= b.y_min + r) & (pts[:,1] <= b.y_max - r)
    goal = np.zeros(len(pts), bool)
    for box in goal_boxes:
        goal |= sd_points(pts, box) <= r + 0.06
    goal &= free
    nx = len(xs)
    start = int(np.argmin(np.linalg.norm(pts - [scene.agent.pose.x, scene.agent.pose.y], axis=1)))
    if not free[start]:
        return None
    prev = {start: -1}
    q = collections.deque([start])
    while q:
        i = q.popleft()
        if goal[i]:
            path = []
            while i != -1:
                path.append(pts[i])
                i = prev[i]
            return np.array(path[::-1])
        x, y = i % nx, i // nx
        for j, ok in ((i-1, x > 0), (i+1, x < nx-1), (i-nx, y > 0), (i+nx, y < len(ys)-1)):
            if ok and free[j] and j not in prev:
                prev[j] = i
                q.append(j)
    return None

calls = collections.Counter()
def path_exists(scene):
    calls["path"] += 1
    return plan(scene, scene.object(scene.goal_object).world_boxes())
def reachable(scene, oid):
    calls["reach"] += 1
    return plan(scene, scene.object(oid).world_boxes(), ignore=(oid,)) is not None
def relocate(scene, oid, xy, rng):
    calls["reloc"] += 1
    body = scene.object(oid)
    return scene.with_object_pose(oid, Pose2D(xy[0], xy[1], body.pose.yaw)), ("teleport", oid, xy)

if __name__ == "__main__":
    name = sys.argv[1] if len(sys.argv) > 1 else "four_blocks"
    ref = len(sys.argv) > 2 and sys.argv[2] == "ref"
    scene = load_builtin_scene(name)
    print(name, "blocked at start:", path_exists(scene) is None)
    for seed in range(3):
        calls.clear()
        t = time.monotonic()
        s = ForestSearch(scene, path_exists, relocate, reachable,
                         PlannerOptions(reference_node_score=ref), np.random.default_rng(seed))
        try:
            res = s.run()
            print(f"seed {seed}: subset {res.objects}, moves {[r.object_id for r in res.relocations]}, "
                  f"expansions {res.nodes_expanded}, tested {res.subsets_tested}, {time.monotonic()-t:.2f}s, "
                  f"calls {dict(calls)}")
        except Exception as e:
            print(f"seed {seed}: {type(e).__name__}: {e} ({time.monotonic()-t:.2f}s) calls {dict(calls)}")
        print("   trees:", [(t.objects, t.scored.cluster, round(t.scored.score, 3), t.max_depth, len(t.nodes))
                             for t in s.trees])

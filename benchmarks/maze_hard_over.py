"""Maze Hard in five pick-and-places: the agent walks over the object instead of lifting it from
the corridor. A constructed plan, not a planner result, judged by the plan checker.

    PYTHONPATH=. python benchmarks/maze_hard_over.py [--seed 0] [--png docs/maze_hard_over.png]

The planner (and ``turn_geometry.py``) grasp the object only from the corridor the agent comes
from: beside the object the agent's centre has 4 cm of play, so the object rises 3-4 cm per grasp
and the turn takes 11. This plan keeps the planner's first carry (the object into the east end of
the corridor), then:

2. pushes the object west past the gap, far enough (centre at ``--push-to``, low in the corridor)
   that the agent fits between its top corner and wall1_v;
3. the agent walks up into the gap, stands on the object's top and pulls it east: between wall8_h
   and wall1_v the agent's centre has 9 cm, so each such carry moves it 9 cm;
4. again;
5. pulls it the rest of the way east, then north through the gap, then west into the goal region.

Walks are shortest paths on a 5 mm grid of the agent's free positions, shortcut where a straight
line is clear. ``--push-to -1.50`` shows the other side of the argument: the gap is then closed
to the agent (no walk), which is why the planner's own pushes, which stop at the gap, cannot do it.
Prints each pick-and-place and the checker's verdict; exits 1 when the plan is not valid.
"""
from __future__ import annotations

import argparse
import heapq
import math
import sys

import numpy as np

from segman_ros.core import checker
from segman_ros.core.plan import Plan, Statistics, TrajectoryBuilder
from segman_ros.core.planner import plan as plan_scene
from segman_ros.core.scene import Pose2D, load_builtin_scene

GRID = 0.005         # m, the walks' grid
LOW = 0.0025         # m, the object's bottom above the corridor floor while pushed west
PULL_FROM = -1.32    # m, the agent's x on the object's top at each pull's start (wall8_h's edge + radius)
PULL_TO = -1.2295    # m, ... at its end (wall1_v's corner + radius)
GAP_X = -1.285       # m, the object's x while it rises through the gap, at best
GAP_MIN = -1.298     # m, ... at least (wall8_h's edge + the object's half width, 2 mm off)
GOAL = (-1.48, 1.42)  # the object's place: inside the goal region, the agent under the upper wall


class NoWalk(Exception):
    pass


def _clearance(scene, pts: np.ndarray, obj: np.ndarray, size) -> np.ndarray:
    """Signed clearance of the agent at ``pts`` from the walls and the object at ``obj``."""
    boxes = [b for w in scene.walls for b in w.world_boxes()] + [(obj[0], obj[1], 0.0, size[0], size[1])]
    out = np.full(len(pts), math.inf)
    for x, y, _, sx, sy in boxes:
        ex = np.abs(pts[:, 0] - x) - sx / 2
        ey = np.abs(pts[:, 1] - y) - sy / 2
        d = np.hypot(np.maximum(ex, 0), np.maximum(ey, 0)) + np.minimum(np.maximum(ex, ey), 0)
        out = np.minimum(out, d)
    return out - scene.agent.radius


def walk(scene, start, goal, obj, size) -> list[np.ndarray]:
    """The agent's shortest grid walk from ``start`` to ``goal`` (the object at ``obj``), shortcut."""
    r, b = scene.agent.radius, scene.bounds
    xs = np.arange(b.x_min + r, b.x_max - r, GRID)
    ys = np.arange(b.y_min + r, b.y_max - r, GRID)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    free = (_clearance(scene, np.column_stack([gx.ravel(), gy.ravel()]), obj, size) >= 0).reshape(gx.shape)

    def cell(p):
        return int(round((p[0] - xs[0]) / GRID)), int(round((p[1] - ys[0]) / GRID))

    s, g = cell(start), cell(goal)
    dist, prev, heap = {s: 0.0}, {}, [(0.0, s)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == g:
            break
        if d > dist[u]:
            continue
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)):
            v = (u[0] + di, u[1] + dj)
            if not (0 <= v[0] < len(xs) and 0 <= v[1] < len(ys)) or not (free[v] or v == g):
                continue
            nd = d + GRID * math.hypot(di, dj)
            if nd < dist.get(v, math.inf):
                dist[v], prev[v] = nd, u
                heapq.heappush(heap, (nd, v))
    if g not in prev:
        raise NoWalk(f"no walk from {np.round(start, 3)} to {np.round(goal, 3)} with the object at {np.round(obj, 3)}")
    chain = [g]
    while chain[-1] != s:
        chain.append(prev[chain[-1]])
    cells = [np.array([xs[i], ys[j]]) for i, j in reversed(chain[1:-1])]
    pts = [np.asarray(start, float)] + cells + [np.asarray(goal, float)]

    def clear(p, q):
        n = max(2, int(np.hypot(*(q - p)) / 0.002) + 1)
        line = p + np.linspace(0, 1, n)[:, None] * (q - p)
        return bool((_clearance(scene, line, obj, size) >= -0.0005).all())

    out, i = [pts[0]], 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not clear(pts[i], pts[j]):
            j -= 1
        out.append(pts[j])
        i = j
    return out


def over_the_object(scene, seed: int, push_to: float) -> Plan:
    """The five pick-and-places (module docstring)."""
    found = plan_scene(scene, seed=seed)
    first = found.steps[0]
    rel = first.last_point + 1
    body = scene.object(scene.goal_object)
    size = (body.boxes[0].size_x, body.boxes[0].size_y)
    r = scene.agent.radius
    half_w, half_h = size[0] / 2, size[1] / 2
    b = TrajectoryBuilder((scene.agent.pose.x, scene.agent.pose.y))
    # 1. the planner's first carry, as planned
    g = next(i for i in range(rel) if found.carried[i])
    b.move(found.agent[:g])
    b.grasp(first.object_id, found.offsets[g], False, first.pick_pose)
    b.move(found.agent[g:rel])
    obj = found.agent[rel - 1] + found.offsets[rel - 1]
    b.release(Pose2D(*obj))
    # 2. push west from the east face, low in the corridor (the agent on the corridor's floor line)
    floor = 0.55
    low_y = floor + LOW + half_h
    agent_y = floor + r + 0.0005
    delta = np.array([-(half_w + r), low_y - agent_y])
    contact = obj - delta
    b.move(walk(scene, b.position, contact, obj, size))
    b.grasp(scene.goal_object, delta, False, Pose2D(*obj))
    b.move([contact, (contact[0], agent_y), (push_to - delta[0], agent_y)])
    obj = b.position + delta
    b.release(Pose2D(*obj))
    # 3-5. pulls from the object's top
    while True:
        top = obj[1] + half_h
        dx = PULL_FROM - obj[0]
        lift = r if abs(dx) <= half_w else math.sqrt(r * r - (abs(dx) - half_w) ** 2)
        contact = np.array([PULL_FROM, top + lift])
        b.move(walk(scene, b.position, contact, obj, size))
        delta = obj - contact
        b.grasp(scene.goal_object, delta, False, Pose2D(*obj))
        if obj[0] + (PULL_TO - PULL_FROM) < GAP_MIN:
            b.move([contact, (PULL_TO, contact[1])])
            obj = b.position + delta
            b.release(Pose2D(*obj))
            continue
        x_up = min(GAP_X, obj[0] + PULL_TO - PULL_FROM) - delta[0]
        b.move([contact, (x_up, contact[1]), (x_up, 1.22 - delta[1]), (GOAL[0] - delta[0], GOAL[1] - delta[1])])
        obj = b.position + delta
        b.release(Pose2D(*obj))
        break
    times, agent, carried, offsets = b.arrays()
    return Plan(scene.name, seed, times, agent, carried, offsets, list(b.steps), Statistics(),
                found.pick_and_place_count, goal_object=scene.goal_object)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the planner run whose first carry is kept")
    ap.add_argument("--push-to", type=float, default=-1.56, help="the object's x after the push west, m")
    ap.add_argument("--png", default=None, help="draw the plan here")
    args = ap.parse_args(argv)
    scene = load_builtin_scene("maze_hard")
    try:
        plan = over_the_object(scene, args.seed, args.push_to)
    except NoWalk as e:
        print(f"push to x = {args.push_to}: {e}")
        return 1
    for k, s in enumerate(plan.steps, 1):
        move = math.hypot(s.place_pose.x - s.pick_pose.x, s.place_pose.y - s.pick_pose.y)
        print(f"{k}. ({s.pick_pose.x:+.3f}, {s.pick_pose.y:+.3f}) -> ({s.place_pose.x:+.3f}, {s.place_pose.y:+.3f})"
              f"  {move * 100:.1f} cm")
    report = checker.check_plan(scene, plan)
    print(f"pick-and-places: {plan.pick_and_place_count} (the planner's plan of seed {args.seed}: "
          f"{plan.reference_pick_and_place_count}); checker: "
          f"{'valid' if report.ok else 'INVALID'}, deepest overlap {report.max_penetration * 1000:.2f} mm")
    for v in report.violations[:10]:
        print("  ", v.kind, v.index, v.message)
    if args.png:
        from segman_ros.core.render import render_plan
        render_plan(scene, plan, args.png, title="Maze Hard over the object: 5 pick-and-places (checked)")
        print("wrote", args.png)
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())

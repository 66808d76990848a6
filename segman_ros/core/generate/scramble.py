"""Scrambling a solved puzzle with real carries; the reverse of the scramble is a checked plan.

``scramble`` starts from a family's solved state (the goal object inside its goal region) and
makes random valid moves, each a real carry found by ``World``'s exact lattice searches: the agent
walks to a contact on a movable box, grasps it, carries it rigidly, releases it. Every move is run
through the plan checker (``checker.check_plan``) on a local scene made of the bodies near the
move, before it is kept. The goal object is carried away from its goal first; then obstacles are
carried onto its way back and into the family's narrow places (doors, corridor cells).

``solution_plan`` reverses the moves into a ``Plan``: from the scrambled scene, walk back each
walk, grasp each box where it was released, carry it back, release it where it was grasped. Each
reversed motion runs through the very configuration its forward motion was checked in, so the
plan is valid; it ends with the goal object in its goal region. Its pick-and-place count (the
number of moves) bounds the puzzle's.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from .. import checker
from ..lattice.search import add_move
from ..lattice.world import EPS, Move, World, bfs, simplify
from ..options import PlannerOptions
from ..plan import Plan, Statistics, TrajectoryBuilder
from ..scene import Agent, Body, Bounds, Box, GoalRegion, Pose2D, Scene


class GenerationError(RuntimeError):
    pass


@dataclasses.dataclass
class ScrambleSpec:
    goal_moves: int = 2            # carries of the goal object away from its goal
    obstacle_moves: int = 3        # carries of obstacles onto its way back / into hot spots
    reach: float = 2.0             # m: how far one carry may go (the carry window's half size)
    hotspots: list = dataclasses.field(default_factory=list)   # (x, y) narrow places
    check: bool = True             # run every move through the plan checker


# ----------------------------------------------------------------------------- scenes

def to_scene(world: World, name: str, goal: tuple, title: str = "",
             walls: Optional[np.ndarray] = None, objects: Optional[list[str]] = None,
             agent: Optional[tuple] = None, goal_object: Optional[str] = None) -> Scene:
    ws = world.walls if walls is None else walls
    wall_bodies = tuple(Body(f"w{k}", Pose2D(float(w[0]), float(w[1])), (Box(2 * float(w[2]), 2 * float(w[3])),))
                        for k, w in ws_enum(ws))
    ids = world.ids if objects is None else objects
    objs = []
    for oid in ids:
        cx, cy, hx, hy = world.box(oid)
        objs.append(Body(oid, Pose2D(float(cx), float(cy)), (Box(2 * float(hx), 2 * float(hy)),)))
    x_min, x_max, y_min, y_max = world.bounds
    a = world.agent if agent is None else agent
    # keep float noise of lattice sums (1e-16 m) from putting the disc outside the bounds
    a = (min(max(a[0], x_min + world.r), x_max - world.r), min(max(a[1], y_min + world.r), y_max - world.r))
    go = world.goal_object if goal_object is None else goal_object
    return Scene(name=name, title=title, bounds=Bounds(x_min, x_max, y_min, y_max),
                 agent=Agent(Pose2D(float(a[0]), float(a[1])), world.r), walls=wall_bodies,
                 objects=tuple(objs), goal_object=go,
                 goal=GoalRegion(float(goal[0]), float(goal[1]), float(goal[2]), float(goal[3])),
                 relocatable=tuple(i for i in ids if i != go))


def ws_enum(ws):
    # walls keep their index in the world (w<k>) so local scenes name them as the full one does
    if isinstance(ws, list):
        return ws
    return list(enumerate(ws))


def _move_plan(world: World, move: Move) -> Plan:
    b = TrajectoryBuilder(move.walk[0])
    add_move(b, move, world.goal_object)
    return _plan_from(b, "move", world.goal_object)


def _plan_from(b: TrajectoryBuilder, name: str, goal_object: str, seed: int = 0) -> Plan:
    times, agent, carried, offsets = b.arrays()
    return Plan(scene_name=name, seed=seed, times=times, agent=agent, carried=carried, offsets=offsets,
                steps=list(b.steps), statistics=Statistics(),
                reference_pick_and_place_count=len(b.steps), goal_object=goal_object)


def check_move(world: World, move: Move, options: PlannerOptions) -> checker.CheckReport:
    """The plan checker on the move, against the bodies near it (the rest cannot be touched)."""
    pts = np.array(list(move.walk) + list(move.carry), dtype=float)
    _, _, hx, hy = world.box(move.body)
    box_pts = np.array(move.carry, dtype=float) + np.array(move.offset)
    allp = np.vstack([pts, box_pts])
    margin = world.r + max(hx, hy) + 0.05
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    wall_idx = [k for k, w in enumerate(world.walls)
                if w[0] + w[2] >= lo[0] - margin and w[0] - w[2] <= hi[0] + margin
                and w[1] + w[3] >= lo[1] - margin and w[1] - w[3] <= hi[1] + margin]
    walls = [(k, world.walls[k]) for k in wall_idx]
    objs = [oid for oid, m in zip(world.ids, world.mov)
            if oid == move.body or (m[0] + m[2] >= lo[0] - margin and m[0] - m[2] <= hi[0] + margin
                                    and m[1] + m[3] >= lo[1] - margin and m[1] - m[3] <= hi[1] + margin)]
    # the goal "region" of the local check is where the carried box ends
    goal = (move.end[0], move.end[1], 0.01, 0.01)
    scene = to_scene(world, "move", goal, walls=walls, objects=objs, agent=move.walk[0],
                     goal_object=move.body)
    return checker.check_plan(scene, _move_plan(world, move), options)


# ----------------------------------------------------------------------------- moves

def _try_move(world: World, body: str, rng: np.random.Generator, spec: ScrambleSpec, choose) -> Optional[Move]:
    """One carry of ``body``: a reachable contact (random order), then a target chosen by
    ``choose(D, dist, centre) -> index or None`` among the reachable displacements."""
    node, hedge, vedge = world.walk_masks()
    a_conn = world.connect(world.agent, node)
    if a_conn is None:
        return None
    dist, pred = bfs(node, hedge, vedge, a_conn[0])
    contacts = world.contacts(body)
    order = rng.permutation(len(contacts))
    cx, cy, _, _ = world.box(body)
    for k in order[:12]:
        q = contacts[int(k)]
        q_conn = world.connect(q, node)
        if q_conn is None or not np.isfinite(dist[q_conn[0]]):
            continue
        D, cdist, cpred, start = world.carry_window(body, q, spec.reach)
        if cdist is None:
            continue
        for _ in range(4):
            pick = choose(D, cdist, (cx, cy))
            if pick is None or _released_connects(world, body, q, D, pick, (cx, cy)):
                break
            cdist = cdist.copy()
            cdist[pick] = np.inf          # the agent could not join the lattice there: another
            pick = None
        if pick is None:
            continue
        walk = world.walk_to(dist, pred, a_conn, q_conn)
        n = len(D)
        idx = []
        cur = int(pick)
        while cur != start:
            idx.append(cur)
            cur = int(cpred[cur])
            if cur < 0:
                break
        idx.append(start)
        idx.reverse()
        carry = simplify([(q[0] + D[i // n], q[1] + D[i % n]) for i in idx])
        end_d = (D[pick // n], D[pick % n])
        move = Move(body, walk, carry, (cx - q[0], cy - q[1]), (cx, cy), (cx + end_d[0], cy + end_d[1]))
        return move
    return None


def _released_connects(world: World, body: str, q, D, pick: int, centre) -> bool:
    """After releasing ``body`` at displacement ``pick``, can the agent join the walk lattice?"""
    n = len(D)
    i = world.index(body)
    saved = world.mov[i, :2].copy()
    world.mov[i, 0], world.mov[i, 1] = centre[0] + D[pick // n], centre[1] + D[pick % n]
    try:
        node, _, _ = world.walk_masks()
        return world.connect((q[0] + D[pick // n], q[1] + D[pick % n]), node) is not None
    finally:
        world.mov[i, :2] = saved


def _goal_distance(world: World, goal: tuple) -> np.ndarray:
    """Hop distances on the walk lattice (walls only) from the goal centre, shape (nx, ny); a node
    the disc cannot take gets the smallest finite value of its 3 x 3 neighbourhood (a box pushed
    against a wall has its centre there); inf where neither is known."""
    node, he, ve = world._wall_masks
    lat = world.lat
    gi = min(max(int(round((goal[0] - lat.x0) / lat.h)), 0), lat.nx - 1)
    gj = min(max(int(round((goal[1] - lat.y0) / lat.h)), 0), lat.ny - 1)
    best = None
    for di in range(-3, 4):
        for dj in range(-3, 4):
            i, j = gi + di, gj + dj
            if 0 <= i < lat.nx and 0 <= j < lat.ny and node[i, j]:
                d = di * di + dj * dj
                if best is None or d < best[0]:
                    best = (d, i, j)
    if best is None:
        return np.full((lat.nx, lat.ny), np.inf)
    dist, _ = bfs(node, he, ve, best[1] * lat.ny + best[2])
    g = dist.reshape(lat.nx, lat.ny)
    filled = g.copy()
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            sh = np.full_like(g, np.inf)
            sh[max(di, 0):lat.nx + min(di, 0), max(dj, 0):lat.ny + min(dj, 0)] = \
                g[max(-di, 0):lat.nx + min(-di, 0), max(-dj, 0):lat.ny + min(-dj, 0)]
            filled = np.where(np.isfinite(g), g, np.fmin(filled, sh))
    return filled


def _choose_far(rng, goal, min_hops: int, outside_goal: bool, body_half, world: World = None,
                goal_dist: np.ndarray = None):
    """Among the reachable displacements (at least ``min_hops`` away), one of the quarter farthest
    from the goal along the floor (``goal_dist``; without it: farthest from where the box is)."""
    gx, gy, gsx, gsy = goal

    def choose(D, dist, centre):
        n = len(D)
        finite = np.flatnonzero(np.isfinite(dist) & (dist >= min_hops))
        px = centre[0] + D[finite // n]
        py = centre[1] + D[finite % n]
        if outside_goal and len(finite):
            # well outside the goal region: the object's box does not even meet it
            away = (np.abs(px - gx) > gsx / 2 + body_half[0]) | (np.abs(py - gy) > gsy / 2 + body_half[1])
            finite, px, py = finite[away], px[away], py[away]
        if len(finite) == 0:
            return None
        if goal_dist is not None:
            lat = world.lat
            i = np.clip(np.rint((px - lat.x0) / lat.h).astype(int), 0, lat.nx - 1)
            j = np.clip(np.rint((py - lat.y0) / lat.h).astype(int), 0, lat.ny - 1)
            d = goal_dist[i, j]
            d = np.where(np.isfinite(d), d, -1.0)
            # only carries that take the object farther from its goal than it is
            ci = min(max(int(round((centre[0] - lat.x0) / lat.h)), 0), lat.nx - 1)
            cj = min(max(int(round((centre[1] - lat.y0) / lat.h)), 0), lat.ny - 1)
            here = goal_dist[ci, cj]
            if np.isfinite(here):
                farther = d > here
                finite, d = finite[farther], d[farther]
                if len(finite) == 0:
                    return None
        else:
            d = dist[finite]
        cut = np.quantile(d, 0.75)
        top = finite[d >= cut]
        return int(top[rng.integers(len(top))])
    return choose


def _choose_hot(rng, hot: np.ndarray, min_hops: int, best: int = 4):
    def choose(D, dist, centre):
        n = len(D)
        finite = np.flatnonzero(np.isfinite(dist) & (dist >= min_hops))
        if len(finite) == 0:
            return None
        if len(hot) == 0:
            return int(finite[rng.integers(len(finite))])
        px = centre[0] + D[finite // n]
        py = centre[1] + D[finite % n]
        d2 = np.full(len(finite), np.inf)
        for chunk in range(0, len(hot), 256):
            hc = hot[chunk:chunk + 256]
            d2 = np.minimum(d2, ((px[:, None] - hc[None, :, 0]) ** 2 + (py[:, None] - hc[None, :, 1]) ** 2).min(axis=1))
        order = np.argsort(d2, kind="stable")[:best]
        return int(finite[order[rng.integers(len(order))]])
    return choose


def scramble(world: World, goal: tuple, rng: np.random.Generator, spec: ScrambleSpec,
             options: Optional[PlannerOptions] = None) -> list[Move]:
    """Scramble ``world`` in place from its solved state; returns the kept moves."""
    options = options or PlannerOptions()
    go = world.goal_object
    _, _, ghx, ghy = world.box(go)
    min_hops = 2

    def keep(move: Optional[Move]) -> bool:
        if move is None:
            return False
        if spec.check:
            rep = check_move(world, move, options)
            if not rep.ok:
                raise GenerationError(f"a scramble move of '{move.body}' failed the checker: {rep.summary()}")
        world.apply(move)
        return True

    goal_path: list = []
    done = 0
    gdist = _goal_distance(world, goal)
    for attempt in range(spec.goal_moves * 4):
        if done >= spec.goal_moves:
            break
        last = done == spec.goal_moves - 1
        m = _try_move(world, go, rng, spec, _choose_far(rng, goal, min_hops, True, (ghx, ghy), world, gdist))
        if m is None and not last:
            m = _try_move(world, go, rng, spec, _choose_far(rng, goal, min_hops, False, (ghx, ghy), world, gdist))
        if keep(m):
            done += 1
            goal_path.extend((p[0] + m.offset[0], p[1] + m.offset[1]) for p in _dense(m.carry, world.h))
    gx, gy = world.box(go)[:2]
    if done == 0 or (abs(gx - goal[0]) <= goal[2] / 2 + EPS and abs(gy - goal[1]) <= goal[3] / 2 + EPS):
        raise GenerationError("the goal object could not be carried out of its goal region")
    hot = np.array(list(spec.hotspots) + goal_path, dtype=float).reshape(-1, 2)
    obstacles = [i for i in world.ids if i != go]
    done = 0
    for attempt in range(spec.obstacle_moves * 4):
        if done >= spec.obstacle_moves or not obstacles:
            break
        # obstacles nearest the goal object's way first: those are the ones that can block it
        body = (obstacles[int(rng.integers(len(obstacles)))] if len(obstacles) < 8
                else _near_pick(world, obstacles, hot, rng))
        # up to three carries of the same box towards the hot spots (a zero-slack corridor lets
        # one carry go straight only); stop once it sits on them
        for _ in range(3):
            if done >= spec.obstacle_moves:
                break
            if not keep(_try_move(world, body, rng, spec, _choose_hot(rng, hot, min_hops))):
                break
            done += 1
            bx, by = world.box(body)[:2]
            if len(hot) == 0 or np.min(np.hypot(hot[:, 0] - bx, hot[:, 1] - by)) < world.h:
                break
    # the agent walks off somewhere reachable
    node, hedge, vedge = world.walk_masks()
    a_conn = world.connect(world.agent, node)
    reach = []
    if a_conn is not None:
        dist, pred = bfs(node, hedge, vedge, a_conn[0])
        reach = np.flatnonzero(np.isfinite(dist) & (dist >= 1))
    if len(reach):
        t = int(reach[rng.integers(len(reach))])
        walk = world.walk_to(dist, pred, a_conn, (t, [world.lat.point(t)]))
        world.final_walk = walk
        world.agent = tuple(walk[-1])
    else:
        world.final_walk = [world.agent]
    return world.moves


def _near_pick(world, obstacles, hot, rng):
    pos = np.array([world.box(o)[:2] for o in obstacles])
    d = np.full(len(obstacles), np.inf)
    for chunk in range(0, len(hot), 256):
        hc = hot[chunk:chunk + 256]
        d2 = (pos[:, None, 0] - hc[None, :, 0]) ** 2 + (pos[:, None, 1] - hc[None, :, 1]) ** 2
        d = np.minimum(d, d2.min(axis=1))
    order = np.argsort(d, kind="stable")[:8]
    return obstacles[int(order[rng.integers(len(order))])]


def _dense(points, step):
    out = []
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / step)))
        for k in range(n):
            out.append((a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n))
    if points:
        out.append(tuple(points[-1]))
    return out


def solution_plan(world: World, name: str) -> Plan:
    """The reverse of the scramble, from the scrambled state back to the solved one."""
    final = list(getattr(world, "final_walk", [world.agent]))
    b = TrajectoryBuilder(final[-1])
    b.move(final[::-1])
    for move in reversed(world.moves):
        b.grasp(move.body, move.offset, move.body != world.goal_object, Pose2D(*move.end))
        b.move(move.carry[::-1])
        b.release(Pose2D(*move.start))
        b.move(move.walk[::-1])
    return _plan_from(b, name, world.goal_object)

"""The lattice carry search: exact carries of axis-aligned boxes on a lattice, a fallback of the
contact-tight retry.

In a corridor exactly as wide as the agent the agent changes sides of the object only by walking
round a loop of corridors, and it may have to carry a box out of the way first. The search plans
such puzzles in the generator's exact model (``world.World``: boxes, a disc agent, touching
allowed, a lattice of step ``h``): a state is where every movable body stands (an integer lattice
offset from its start) and the connected piece of the walk lattice the agent is in; a move is one
real carry (walk to a contact of a body, carry it rigidly over lattice steps, release it), so a
carry of any length costs one pick-and-place. States are expanded best first by the number of
carries plus ``lattice_goal_weight`` times the goal object's distance to its goal region (its
own lattice, walls and fixed objects only), which steers the search to few, long carries.

The lattice: step ``lattice_step`` times the agent's radius, anchored (``_anchor``) where the
agent touches the most wall edges, the agent's start when it is among those (in an agent-wide
corridor the agent starts on the centre line). Corridors whose walls lie at other offsets are
off the lattice: an agent-wide one is then closed to the search, which may report the goal
unreachable on the lattice although it is not. Every plan goes through the plan checker against
the real scene before it is returned.
"""
from __future__ import annotations

import dataclasses
import heapq
import logging
import math
import time
from typing import Optional

import numpy as np
from scipy.sparse.csgraph import shortest_path

from .. import checker
from ..context import RunContext
from ..errors import NoSolutionError
from ..options import PlannerOptions
from ..plan import Plan, Statistics, TrajectoryBuilder
from ..scene import Pose2D, Scene
from .world import Move, World, _axis_clear_box, _grid_graph, bfs, simplify

log = logging.getLogger(__name__)

ANGLE_TOL = 1e-9   # rad: a yaw this near a multiple of 90 degrees counts as axis-aligned
INSIDE_TOL = 1e-9  # m: the goal object's centre this far inside its goal region's border


def add_move(builder: TrajectoryBuilder, move: Move, goal_object: str) -> None:
    """Append one carry to ``builder``: the walk, the grasp, the carry, the release."""
    builder.move(move.walk)
    builder.grasp(move.body, move.offset, move.body != goal_object, Pose2D(*move.start))
    builder.move(move.carry)
    builder.release(Pose2D(*move.end))


# ----------------------------------------------------------------------------- the scene's world

class _Skip(Exception):
    """The scene is not one the lattice search models (the message says why)."""


def _axis_box(box, what: str) -> tuple:
    """(cx, cy, hx, hy) of a world box (x, y, yaw, sx, sy) turned by a multiple of 90 degrees."""
    x, y, yaw, sx, sy = box
    quarter = round(yaw / (math.pi / 2))
    if abs(yaw - quarter * math.pi / 2) > ANGLE_TOL:
        raise _Skip(f"{what} is turned by {math.degrees(yaw):.1f} degrees (not a multiple of 90)")
    if quarter % 2:
        sx, sy = sy, sx
    return (float(x), float(y), float(sx) / 2, float(sy) / 2)


def scene_world(scene: Scene, options: PlannerOptions) -> World:
    """The exact lattice model of ``scene``; raises ``_Skip`` when it has none."""
    if options.clearance > 0.0:
        raise _Skip(f"it plans in contact, and a clearance of {options.clearance:g} m is asked")
    movable = [scene.goal_object] + [i for i in scene.relocatable if i != scene.goal_object]
    walls = [_axis_box(b, f"wall '{w.id}'") for w in scene.walls for b in w.world_boxes()]
    bodies = {}
    for o in scene.objects:
        boxes = o.world_boxes()
        if o.id not in movable:
            walls.extend(_axis_box(b, f"object '{o.id}'") for b in boxes)
            continue
        if len(boxes) != 1:
            raise _Skip(f"the movable object '{o.id}' is made of {len(boxes)} boxes (one box each is modelled)")
        box = _axis_box(boxes[0], f"object '{o.id}'")
        if math.hypot(box[0] - o.pose.x, box[1] - o.pose.y) > 1e-9:
            raise _Skip(f"the box of the movable object '{o.id}' is off its centre")
        bodies[o.id] = box
    r = scene.agent.radius
    h = options.lattice_step * r
    b = scene.bounds
    start = (scene.agent.pose.x, scene.agent.pose.y)
    anchor = (_anchor(start[0], [b.x_min, b.x_max] + [w[0] + s * w[2] for w in walls for s in (-1, 1)], r, h),
              _anchor(start[1], [b.y_min, b.y_max] + [w[1] + s * w[3] for w in walls for s in (-1, 1)], r, h))
    return World((b.x_min, b.x_max, b.y_min, b.y_max), r, h, anchor, walls,
                 {i: bodies[i] for i in movable}, scene.goal_object, start)


def _anchor(start: float, edges: list, r: float, h: float) -> float:
    """The lattice's offset along one axis: where the agent touches the most wall edges (edge
    +- r modulo h), so that the centre lines of corridors exactly as wide as the agent, and the
    touching positions of wider ones, lie on the lattice; the agent's start when it is among the
    best (in an agent-wide corridor it is on a centre line). Walls at offsets that no one
    lattice step fits (edges at arbitrary positions) leave some corridors off the lattice."""
    def phase(v: float) -> float:
        p = math.fmod(v - start, h)
        p = p + h if p < 0 else p
        return 0.0 if min(p, h - p) < 1e-9 else p

    counts: dict = {}
    for e in edges:
        for v in (e - r, e + r):
            p = phase(v)
            key = next((k for k in counts if abs(k - p) < 1e-9), p)
            counts[key] = counts.get(key, 0) + 1
    best = max(counts.values(), default=0)
    if counts.get(0.0, 0) == best:
        return start
    return start + min(k for k, c in counts.items() if c == best)


# ----------------------------------------------------------------------------- the search

@dataclasses.dataclass(slots=True)
class _Node:
    offsets: tuple          # per movable body: (i, j) lattice steps from its start
    agent: tuple            # where the agent stands (after the last release)
    pnp: int
    parent: int             # index into the node list; -1 for the start
    body: str = ""          # the carry that made it: body, contact, index into the carry window
    contact: tuple = ()
    pick: int = -1


class LatticeSearch:
    def __init__(self, scene: Scene, options: PlannerOptions, ctx: RunContext):
        self.scene, self.options, self.ctx = scene, options, ctx
        self.world = scene_world(scene, options)
        self.starts = self.world.mov[:, :2].copy()
        w = self.world
        x_min, x_max, y_min, y_max = w.bounds
        self.reach = min(options.lattice_reach, max(x_max - x_min, y_max - y_min))
        self.goal_index = w.index(scene.goal_object)
        self.goal_hops = self._goal_hops()
        self.expanded = 0
        self.windows = 0          # carry windows searched (the work of a state: one per reachable contact)
        self.max_windows = 0      # 0: no bound; else the search gives up beyond it (lattice_first)
        self.rejected: Optional[str] = None

    # -- the goal object's distance to its goal region (walls and fixed objects only)
    def _goal_hops(self):
        w, g = self.world, self.scene.goal
        cx, cy, bhx, bhy = w.mov[self.goal_index]
        h = w.h
        x_min, x_max, y_min, y_max = w.bounds
        i_lo = math.ceil((x_min + bhx - cx) / h - 1e-9)
        i_hi = math.floor((x_max - bhx - cx) / h + 1e-9)
        j_lo = math.ceil((y_min + bhy - cy) / h - 1e-9)
        j_hi = math.floor((y_max - bhy - cy) / h + 1e-9)
        xs = cx + h * np.arange(i_lo, i_hi + 1)
        ys = cy + h * np.arange(j_lo, j_hi + 1)
        node = _axis_clear_box(xs, ys, bhx, bhy, w.walls)
        hedge = _axis_clear_box(xs[:-1], ys, bhx, bhy, w.walls, "x", h)
        vedge = _axis_clear_box(xs, ys[:-1], bhx, bhy, w.walls, "y", h)
        inside = ((np.abs(xs - g.x) <= g.size_x / 2 - INSIDE_TOL)[:, None]
                  & (np.abs(ys - g.y) <= g.size_y / 2 - INSIDE_TOL)[None, :] & node)
        self.goal_origin = (i_lo, j_lo)
        self.goal_shape = (len(xs), len(ys))
        targets = np.flatnonzero(inside)
        if len(targets) == 0:
            return None
        graph = _grid_graph(node, hedge, vedge)
        dist = shortest_path(graph, method="D", directed=False, unweighted=True, indices=targets)
        return dist.reshape(len(targets), -1).min(axis=0).reshape(len(xs), len(ys))

    def hops(self, offset) -> float:
        i, j = offset[0] - self.goal_origin[0], offset[1] - self.goal_origin[1]
        if not (0 <= i < self.goal_shape[0] and 0 <= j < self.goal_shape[1]):
            return math.inf
        return float(self.goal_hops[i, j])

    def in_goal(self, offset) -> bool:
        g = self.scene.goal
        x, y = self.starts[self.goal_index] + self.world.h * np.asarray(offset, dtype=float)
        return abs(x - g.x) <= g.size_x / 2 - INSIDE_TOL and abs(y - g.y) <= g.size_y / 2 - INSIDE_TOL

    def _place(self, node: _Node) -> None:
        w = self.world
        w.mov[:, :2] = self.starts + w.h * np.asarray(node.offsets, dtype=float)
        w.agent = node.agent

    # -- search
    def run(self) -> Plan:
        w, opts = self.world, self.options
        if self.goal_hops is None:
            raise NoSolutionError("lattice carry search: no lattice position of the goal object lies inside its goal "
                                  "region", phase="manipulation", cause="lattice")
        zero = tuple((0, 0) for _ in w.ids)
        if not math.isfinite(self.hops(zero[self.goal_index])):
            raise NoSolutionError("lattice carry search: the goal is unreachable on the lattice (the walls cut the "
                                  "goal object off from its goal region)", phase="manipulation", cause="lattice")
        weight = opts.lattice_goal_weight * w.h
        nodes = [_Node(zero, w.agent, 0, -1)]
        h0 = self.hops(zero[self.goal_index])
        heap = [(weight * h0, h0, 0)]
        closed: set = set()
        pushed: set = set()
        order = [self.goal_index] + [k for k in range(len(w.ids)) if k != self.goal_index]
        while heap:
            if self.ctx.deadline is not None and time.monotonic() > self.ctx.deadline:
                raise self._exhausted(f"its time share of {self.ctx.time_limit:.1f} s ran out")
            self.ctx.check()   # the request's cancel
            if self.expanded >= opts.lattice_max_states:
                raise self._exhausted(f"lattice_max_states ({opts.lattice_max_states}) reached")
            _, _, k = heapq.heappop(heap)
            cur = nodes[k]
            self._place(cur)
            node, hedge, vedge = w.walk_masks()
            a_conn = w.connect(cur.agent, node)
            if a_conn is None:
                continue   # the agent released where it cannot join the lattice
            dist, _ = bfs(node, hedge, vedge, a_conn[0])
            piece = int(np.flatnonzero(np.isfinite(dist))[0])
            key = (cur.offsets, piece)
            if key in closed:
                continue
            closed.add(key)
            self.expanded += 1
            for b in order:
                body = w.ids[b]
                for q in w.contacts(body):
                    q_conn = w.connect(q, node)
                    if q_conn is None or not np.isfinite(dist[q_conn[0]]):
                        continue
                    self.windows += 1
                    if self.max_windows and self.windows > self.max_windows:
                        raise self._exhausted(f"{self.max_windows} carry windows searched")
                    D, cdist, _, start = w.carry_window(body, q, self.reach)
                    if cdist is None:
                        continue
                    n, m = len(D), len(D) // 2
                    for pick in np.flatnonzero(np.isfinite(cdist)):
                        pick = int(pick)
                        if pick == start:
                            continue
                        di, dj = pick // n - m, pick % n - m
                        offs = list(cur.offsets)
                        offs[b] = (offs[b][0] + di, offs[b][1] + dj)
                        offs = tuple(offs)
                        agent = (q[0] + D[pick // n], q[1] + D[pick % n])
                        seen = (offs, round(agent[0], 9), round(agent[1], 9))
                        if seen in pushed:
                            continue
                        pushed.add(seen)
                        gh = self.hops(offs[self.goal_index])
                        if not math.isfinite(gh):
                            continue
                        child = _Node(offs, agent, cur.pnp + 1, k, body, q, pick)
                        nodes.append(child)
                        if b == self.goal_index and self.in_goal(offs[b]):
                            plan = self._checked_plan(nodes, len(nodes) - 1)
                            if plan is not None:
                                return plan
                            continue
                        heapq.heappush(heap, (child.pnp + weight * gh, gh, len(nodes) - 1))
        raise NoSolutionError(f"lattice carry search: the goal is unreachable on the lattice (all {self.expanded} "
                              f"states reachable by carries searched)" + self._rejected_note(),
                              phase="manipulation", cause="lattice")

    def _exhausted(self, why: str) -> NoSolutionError:
        return NoSolutionError(f"lattice carry search: budget exhausted after {self.expanded} states ({why})"
                               + self._rejected_note(), phase="manipulation", cause="lattice")

    def _rejected_note(self) -> str:
        return "" if self.rejected is None else f"; a plan it found failed the checker: {self.rejected}"

    # -- the plan
    def moves(self, nodes: list, k: int) -> list[Move]:
        """The carries from the start to node ``k``, found again from each parent's state."""
        chain = []
        while nodes[k].parent >= 0:
            chain.append(k)
            k = nodes[k].parent
        w = self.world
        out = []
        for k in reversed(chain):
            child, parent = nodes[k], nodes[nodes[k].parent]
            self._place(parent)
            node, hedge, vedge = w.walk_masks()
            a_conn = w.connect(parent.agent, node)
            dist, pred = bfs(node, hedge, vedge, a_conn[0])
            q = child.contact
            walk = w.walk_to(dist, pred, a_conn, w.connect(q, node))
            D, _, cpred, start = w.carry_window(child.body, q, self.reach)
            n = len(D)
            idx = [child.pick]
            while idx[-1] != start:
                idx.append(int(cpred[idx[-1]]))
            idx.reverse()
            carry = simplify([(q[0] + D[i // n], q[1] + D[i % n]) for i in idx])
            cx, cy = w.box(child.body)[:2]
            end = (cx + D[child.pick // n], cy + D[child.pick % n])
            out.append(Move(child.body, walk, carry, (cx - q[0], cy - q[1]), (cx, cy), end))
        return out

    def _checked_plan(self, nodes: list, k: int) -> Optional[Plan]:
        moves = self.moves(nodes, k)
        a = self.scene.agent.pose
        builder = TrajectoryBuilder((a.x, a.y))
        for move in moves:
            add_move(builder, move, self.scene.goal_object)
        times, agent, carried, offsets = builder.arrays()
        stats = Statistics(lattice_states=self.expanded)
        plan = Plan(scene_name=self.scene.name, seed=self.ctx.seed, times=times, agent=agent, carried=carried,
                    offsets=offsets, steps=list(builder.steps), statistics=stats,
                    reference_pick_and_place_count=len(builder.steps), goal_object=self.scene.goal_object)
        report = checker.check_plan(self.scene, plan, self.options)
        if not report.ok:
            self.rejected = report.summary()
            log.info("lattice carry search: a plan of %d carries failed the checker: %s", len(moves), self.rejected)
            return None
        return plan


def skip_reason(scene: Scene, options: PlannerOptions) -> Optional[str]:
    """Why the lattice search does not apply to ``scene`` (None: it does)."""
    try:
        scene_world(scene, options)
    except _Skip as exc:
        return str(exc)
    return None


def plan(scene: Scene, options: PlannerOptions, ctx: RunContext, max_windows: int = 0) -> Plan:
    """A checked plan of exact lattice carries for ``scene``; raises ``NoSolutionError`` saying
    why there is none (the scene is not modelled, the budget ran out, the goal is unreachable).
    ``max_windows``: give up after searching that many carry windows (0: no such bound)."""
    t0 = time.monotonic()
    try:
        search = LatticeSearch(scene, options, ctx)
    except _Skip as exc:
        raise NoSolutionError(f"lattice carry search skipped: {exc}", phase="manipulation", cause="lattice") from None
    search.max_windows = max_windows
    try:
        result = search.run()
    finally:
        log.info("lattice carry search: %d states in %.2f s", search.expanded, time.monotonic() - t0)
    result.planning_time = time.monotonic() - t0
    return result


__all__ = ["LatticeSearch", "add_move", "plan", "scene_world", "skip_reason"]

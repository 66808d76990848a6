"""Bi-RRT (OMPL's RRTConnect) for translating footprints: the agent disc, or a goal object
treated as the agent for its auxiliary path.

Determinism: OMPL draws every planner's random numbers from one process-wide seed generator, so
``ou.RNG.setSeed`` is called with a seed derived from the request's numpy Generator right before
each planner is created; the same request seed then gives the same trees and paths. Simplification
is given ample time so it ends by converging, not by the clock.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Optional, Sequence

import numpy as np

from .. import geometry
from ..caches import PlannerCaches, default_caches
from ..geometry import ClearanceField, Footprint, GridClearance
from ..options import PlannerOptions
from ..scene import Scene

try:  # OMPL is a hard dependency of planning, but the geometry helpers here work without it.
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou
    ou.setLogLevel(ou.LOG_NONE)  # its seed warning and progress lines would flood stdout
except ImportError:  # pragma: no cover - depends on the install
    ob = og = ou = None

Validity = Callable[[float, float], bool]

GRID_CELL = 0.01  # m; the trade-off is measured by benchmarks/bench_geometry.py
REACH_WINDOW = 2.0  # m: a reach map's window first reaches this far beyond its start and ``near``
REACH_MAX = 4.0     # m: ... and doubles up to this (then paths leaving the window are missed)


@dataclasses.dataclass
class RRTStats:
    """Bi-RRT calls and their time; anything with ``add_rrt_call`` will do (``plan.Statistics``)."""
    calls: int = 0
    seconds: float = 0.0

    def add_rrt_call(self, seconds: float) -> None:
        self.calls += 1
        self.seconds += seconds


def agent_footprint(scene: Scene) -> Footprint:
    return Footprint.disc(scene.agent.radius)


def object_footprint(scene: Scene, object_id: str, inflate_to_agent: bool) -> Footprint:
    """The object's boxes relative to its origin; when it is smaller than the agent and
    ``inflate_to_agent``, a disc of the agent's radius is added at its origin (the authors' object
    path inflates such an object to the agent's size so the carried pair fits where it goes)."""
    body = scene.object(object_id)
    fp = Footprint.of_boxes(body.world_boxes(), body.pose.x, body.pose.y)
    if inflate_to_agent:
        x0, x1, y0, y1 = fp.extents()
        if min(x1 - x0, y1 - y0) < 2.0 * scene.agent.radius:
            fp = Footprint(fp.boxes, ((0.0, 0.0, scene.agent.radius),))
    return fp


def _walls_grid(scene: Scene, footprint: Footprint, cell: float, caches: PlannerCaches) -> GridClearance:
    """The clearance grid of the walls (cached per walls, footprint, bounds, cell: walls never move)."""
    walls = tuple(tuple(b) for w in scene.walls for b in w.world_boxes())
    b = scene.bounds
    key = (walls, footprint, (b.x_min, b.x_max, b.y_min, b.y_max), cell)

    def make() -> GridClearance:
        field = ClearanceField.build(footprint, walls, b)
        return GridClearance(field, b.x_min, b.x_max, b.y_min, b.y_max, cell)

    return caches.wall_grids.get_or_make(key, make)


class StateChecker:
    """Validity of a footprint's reference point: walls from a cached grid (exact fallback),
    movable boxes analytically. ``__call__`` returns a Python bool, as OMPL requires."""

    def __init__(self, scene: Scene, footprint: Footprint, obstacles: Sequence, clearance: float,
                 use_grid: bool = True, cell: float = GRID_CELL, caches: Optional[PlannerCaches] = None):
        self.clearance = float(clearance)
        self.footprint = footprint
        self.caches = caches if caches is not None else default_caches()
        walls = [b for w in scene.walls for b in w.world_boxes()]
        self.static = ClearanceField.build(footprint, walls, scene.bounds)
        self.grid = _walls_grid(scene, footprint, cell, self.caches) if use_grid else None
        self.dynamic = ClearanceField.build(footprint, list(obstacles))
        self.all = self.static.with_obstacles(footprint, list(obstacles))
        self.checks = 0
        self.reach_slack = 0.0  # ReachMap counts nodes this much below the clearance as free

    def __call__(self, x: float, y: float) -> bool:
        self.checks += 1
        if self.grid is not None:
            if not self.grid.is_free(x, y, self.clearance):
                return False
        elif self.static.clearance(x, y) < self.clearance:
            return False
        return bool(self.dynamic.clearance(x, y) >= self.clearance)

    def exact_clearance(self, x: float, y: float) -> float:
        return self.all.clearance(x, y)

    def clearance_lb(self, x: float, y: float) -> float:
        """A lower bound of the clearance (exact where the grid cannot decide)."""
        if self.grid is not None:
            c = self.grid.lower_bound(x, y)
            if c < self.clearance:
                c = self.static.clearance(x, y)
        else:
            c = self.static.clearance(x, y)
        if c < self.clearance:
            return c
        return min(c, self.dynamic.clearance(x, y))

    def motion_free(self, x0: float, y0: float, x1: float, y1: float, step: float) -> bool:
        """Whether the straight motion keeps the clearance, by conservative advancement: from a
        point with clearance c the next check may be c - clearance further on (clearance is
        1-Lipschitz), and never less than ``step`` (the guaranteed clearance is then at least
        ``clearance - step / 2``)."""
        dx, dy = x1 - x0, y1 - y0
        length = math.hypot(dx, dy)
        s = 0.0
        while True:
            f = s / length if length > 0.0 else 0.0
            c = self.clearance_lb(x0 + f * dx, y0 + f * dy)
            self.checks += 1
            if c < self.clearance:
                return False
            if s >= length:
                return True
            s = min(length, s + max(c - self.clearance, step))


class ReachMap:
    """Which points the agent can reach from a start: 4-connected components of the grid nodes
    whose exact clearance is at least the checker's (walls from the cached grid, movable boxes
    computed here). A cheap filter before asking the Bi-RRT for a path. ``cell`` picks another
    grid than the checker's; ``window`` (x0, x1, y0, y1) keeps only the nodes inside it (paths
    that leave it are missed: a finer look at a neighbourhood).

    Without a window the map covers the start's component, not the bounds: it is labelled on a
    window around the start and the points ``near`` (those that will be asked about), reaching
    ``REACH_WINDOW`` m beyond them at first and doubling until the component touches no side of
    the window that is not a side of the grid. Nodes outside the window are then outside the
    component, so every answer equals the whole grid's. The growth stops at ``REACH_MAX``
    (a component that spreads over a whole hall): paths that leave that window are missed (in a
    room of the 15 tasks' size the window is the whole bounds long before); ``truncated`` then
    says that a "not reachable" may be wrong.
    """

    truncated = False   # the start's component left the window at REACH_MAX

    def __init__(self, checker: StateChecker, scene: Scene, start, cell: Optional[float] = None,
                 window: Optional[tuple[float, float, float, float]] = None, near=None):
        if cell is not None:
            grid = _walls_grid(scene, checker.footprint, cell, checker.caches)
        else:
            grid = checker.grid or _walls_grid(scene, checker.footprint, GRID_CELL, checker.caches)
        self.cell = grid.cell
        self.grid_nx, self.grid_ny = grid.nx, grid.ny
        xs = grid.x0 + np.arange(grid.nx) * grid.cell
        ys = grid.y0 + np.arange(grid.ny) * grid.cell
        if window is not None:
            ia, ib = np.searchsorted(xs, [window[0], window[1]])
            ja, jb = np.searchsorted(ys, [window[2], window[3]])
            ib, jb = max(ib, ia + 1), max(jb, ja + 1)
            self._label(checker, grid, xs, ys, int(ia), int(ib), int(ja), int(jb), start)
            return
        pts = np.asarray(start, dtype=float).reshape(1, 2)
        if near is not None:
            pts = np.vstack([pts, np.asarray(near, dtype=float).reshape(-1, 2)])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        half = REACH_WINDOW
        while True:
            ia, ib = np.searchsorted(xs, [lo[0] - half, hi[0] + half])
            ja, jb = np.searchsorted(ys, [lo[1] - half, hi[1] + half])
            ib, jb = max(ib, ia + 1), max(jb, ja + 1)
            self._label(checker, grid, xs, ys, int(ia), int(ib), int(ja), int(jb), start)
            whole = ia == 0 and ja == 0 and ib == grid.nx and jb == grid.ny
            if whole or self.start_label == 0:
                return
            if half >= REACH_MAX:
                self.truncated = self._touches_inner_side()
                return
            if not self._touches_inner_side():
                return
            half *= 2.0

    def _label(self, checker: StateChecker, grid: GridClearance, xs, ys, ia: int, ib: int,
               ja: int, jb: int, start) -> None:
        from scipy import ndimage

        self.ia, self.ja = ia, ja
        xs, ys = xs[ia:ib], ys[ja:jb]
        self.x0, self.y0, self.nx, self.ny = float(xs[0]), float(ys[0]), len(xs), len(ys)
        values = grid.window(ia, ib, ja, jb)
        dyn = checker.dynamic
        for (cx, cy, yaw, sx, sy), r in zip(dyn.rects.tolist(), dyn.radii.tolist()):
            # Only the window the box can affect matters; elsewhere its distance is large.
            reach = math.hypot(sx, sy) / 2 + r + checker.clearance + grid.cell
            i0, i1 = np.searchsorted(xs, [cx - reach, cx + reach])
            j0, j1 = np.searchsorted(ys, [cy - reach, cy + reach])
            if i1 <= i0 or j1 <= j0:
                continue
            gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1], indexing="ij")
            d = geometry.points_boxes_signed_distance(np.column_stack([gx.ravel(), gy.ravel()]),
                                                      [(cx, cy, yaw, sx, sy)]).reshape(gx.shape) - r
            values[i0:i1, j0:j1] = np.minimum(values[i0:i1, j0:j1], d)
        free = values >= checker.clearance - checker.reach_slack
        self.labels, _ = ndimage.label(free)
        self.start_label = self.label_at(start)

    def _touches_inner_side(self) -> bool:
        """Whether the start's component reaches a side of the window inside the grid."""
        lab, s = self.labels, self.start_label
        return bool((self.ia > 0 and (lab[0] == s).any())
                    or (self.ia + self.nx < self.grid_nx and (lab[-1] == s).any())
                    or (self.ja > 0 and (lab[:, 0] == s).any())
                    or (self.ja + self.ny < self.grid_ny and (lab[:, -1] == s).any()))

    def _cell(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = np.round((pts[:, 0] - self.x0) / self.cell).astype(int)
        j = np.round((pts[:, 1] - self.y0) / self.cell).astype(int)
        return i, j

    def label_at(self, p) -> int:
        """The component of the free node nearest to ``p`` within two cells (0: none)."""
        node = self._node(p)
        return 0 if node is None else int(self.labels[node])

    def _node(self, p, label: Optional[int] = None) -> Optional[tuple[int, int]]:
        """The free node nearest ``p`` within two cells (of component ``label`` if given), or None."""
        i, j = self._cell(np.asarray(p, dtype=float).reshape(1, 2))
        best, best_d = None, math.inf
        for di in range(-2, 3):
            for dj in range(-2, 3):
                a, b = int(i[0]) + di, int(j[0]) + dj
                if 0 <= a < self.nx and 0 <= b < self.ny and self.labels[a, b] \
                        and (label is None or self.labels[a, b] == label):
                    if di * di + dj * dj < best_d:
                        best, best_d = (a, b), di * di + dj * dj
        return best

    def path(self, start, goal) -> Optional[np.ndarray]:
        """A shortest walk over the start's component from the node nearest ``start`` to the one
        nearest ``goal`` (8 neighbours; a diagonal step only between two free side nodes): the
        nodes' positions, or None when ``goal`` is not reachable."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        if not self.start_label:
            return None
        a, b = self._node(start, self.start_label), self._node(goal, self.start_label)
        if a is None or b is None:
            return None
        free = self.labels == self.start_label
        nx, ny = free.shape
        idx = np.arange(nx * ny).reshape(nx, ny)
        d = math.sqrt(2.0)
        pairs = ((free[:-1, :] & free[1:, :], idx[:-1, :], idx[1:, :], 1.0),
                 (free[:, :-1] & free[:, 1:], idx[:, :-1], idx[:, 1:], 1.0),
                 (free[:-1, :-1] & free[1:, 1:] & free[1:, :-1] & free[:-1, 1:], idx[:-1, :-1], idx[1:, 1:], d),
                 (free[:-1, 1:] & free[1:, :-1] & free[:-1, :-1] & free[1:, 1:], idx[:-1, 1:], idx[1:, :-1], d))
        rows = np.concatenate([u[m] for m, u, _, _ in pairs])
        cols = np.concatenate([v[m] for m, _, v, _ in pairs])
        wts = np.concatenate([np.full(int(m.sum()), w) for m, _, _, w in pairs])
        graph = coo_matrix((wts, (rows, cols)), shape=(nx * ny, nx * ny)).tocsr()
        dist, pred = dijkstra(graph, directed=False, indices=idx[a], return_predecessors=True)
        if not np.isfinite(dist[idx[b]]):
            return None
        chain = [int(idx[b])]
        while chain[-1] != idx[a]:
            chain.append(int(pred[chain[-1]]))
        k = np.array(chain[::-1])
        return np.column_stack([self.x0 + (k // ny) * self.cell, self.y0 + (k % ny) * self.cell])

    def reachable(self, points) -> np.ndarray:
        """For each point: is a node within one cell of it free and connected to the start?"""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.zeros(len(pts), dtype=bool)
        if self.start_label == 0:
            return out
        i, j = self._cell(pts)
        inside = (i >= -1) & (i <= self.nx) & (j >= -1) & (j <= self.ny)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a = np.clip(i + di, 0, self.nx - 1)
                b = np.clip(j + dj, 0, self.ny - 1)
                out |= inside & (self.labels[a, b] == self.start_label)
        return out


def scene_checker(scene: Scene, mover: Optional[str], exclude: Sequence[str], clearance: float,
                  inflate_to_agent: bool = True, extra_boxes: Sequence = (),
                  caches: Optional[PlannerCaches] = None) -> StateChecker:
    """A checker for the agent (``mover`` None) or for object ``mover`` treated as the agent.

    Movable objects other than the mover and ``exclude`` are obstacles; ``extra_boxes`` adds
    temporary blockers. The agent is never an obstacle for an object path (it is removed).
    """
    if mover is None:
        fp = agent_footprint(scene)
    else:
        fp = object_footprint(scene, mover, inflate_to_agent)
    skip = set(exclude) | ({mover} if mover else set())
    obstacles = scene.object_boxes(excluding=skip)
    obstacles += list(extra_boxes)
    return StateChecker(scene, fp, obstacles, clearance, caches=caches)


def region_of(scene: Scene, footprint: Footprint) -> tuple[float, float, float, float]:
    x0, x1, y0, y1 = footprint.extents()
    b = scene.bounds
    return b.x_min - x0, b.x_max - x1, b.y_min - y0, b.y_max - y1


class IterationBudget:
    """A termination condition that counts: the same seed then builds the same tree and
    simplifies the same path on a loaded machine as on an idle one. ``wall_limit`` (s) is only
    a safety cap, for a machine far slower than the budget assumes."""

    def __init__(self, iterations: int, wall_limit: float):
        self.iterations, self.used = int(iterations), 0
        self.wall_limit = float(wall_limit)

    def _spend(self) -> bool:
        self.used += 1
        return self.used > self.iterations

    def condition(self):
        self.used = 0
        return ob.plannerOrTerminationCondition(ob.PlannerTerminationCondition(self._spend),
                                                ob.timedPlannerTerminationCondition(self.wall_limit))


def bi_rrt(valid: Validity, start, goal, region, step: float, time_limit: float, seed: int,
           resolution: float, motion_check: float, iteration_rate: float = 0.0,
           wall_factor: float = 1.0) -> tuple[Optional[np.ndarray], bool]:
    """One RRTConnect call; returns (path as (N, 2) with spacing <= resolution, simplified?).

    ``motion_check`` is the largest gap between checked states along a motion (m). With an
    ``iteration_rate`` (iterations per second of ``time_limit``) the call and its simplification
    stop after that many iterations each (deterministic), or at ``wall_factor * time_limit``;
    without one, at ``time_limit`` (OMPL's timed condition).
    """
    if ob is None:  # pragma: no cover
        raise RuntimeError("OMPL (package 'ompl') is not installed")
    x0, x1, y0, y1 = region
    if not (x0 < x1 and y0 < y1):
        return None, False
    sx, sy, gx, gy = float(start[0]), float(start[1]), float(goal[0]), float(goal[1])
    for x, y in ((sx, sy), (gx, gy)):
        if not (x0 <= x <= x1 and y0 <= y <= y1) or not valid(x, y):
            return None, False
    if isinstance(valid, StateChecker) and valid.motion_free(sx, sy, gx, gy, motion_check):
        # What RRTConnect's first connection and the simplifier would return, without them.
        line = geometry.densify(np.array([[sx, sy], [gx, gy]]), resolution)
        line[-1] = (gx, gy)
        return line, True
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, x0)
    bounds.setHigh(0, x1)
    bounds.setLow(1, y0)
    bounds.setHigh(1, y1)
    space.setBounds(bounds)
    ou.RNG.setSeed(int(seed) % (2**31 - 2) + 1)  # OMPL rejects 0
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(lambda s: valid(s[0], s[1]))
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(min(0.5, motion_check / space.getMaximumExtent()))
    if isinstance(valid, StateChecker):
        validator = _MotionValidator(si, valid, motion_check)
        si.setMotionValidator(validator)
    planner = og.RRTConnect(si)
    planner.setRange(float(step))
    ss.setPlanner(planner)
    a, b = space.allocState(), space.allocState()
    a[0], a[1], b[0], b[1] = sx, sy, gx, gy
    ss.setStartAndGoalStates(a, b)
    if iteration_rate > 0:
        budget = IterationBudget(math.ceil(iteration_rate * time_limit), wall_factor * time_limit)
        ss.solve(budget.condition())
    else:
        ss.solve(float(time_limit))
    if not ss.haveExactSolutionPath():
        return None, False
    raw = np.array([(s[0], s[1]) for s in ss.getSolutionPath().getStates()])
    if iteration_rate > 0:
        ss.simplifySolution(IterationBudget(math.ceil(iteration_rate * max(0.2, time_limit)),
                                            wall_factor * max(0.2, time_limit)).condition())
    else:
        ss.simplifySolution(max(0.2, float(time_limit)))
    path = ss.getSolutionPath()
    simplified = bool(path.check())
    pts = np.array([(s[0], s[1]) for s in path.getStates()]) if simplified else raw
    pts[0], pts[-1] = (sx, sy), (gx, gy)
    return geometry.densify(_dedupe(pts), resolution), simplified


if ob is not None:
    class _MotionValidator(ob.MotionValidator):
        """Motions checked by conservative advancement instead of fixed-resolution sampling:
        long motions through open space cost a few checks, not thousands."""

        def __init__(self, si, checker: StateChecker, step: float):
            super().__init__(si)
            self.checker = checker
            self.step = step

        def checkMotion(self, s1, s2, *last_valid):
            if last_valid:  # the variant reporting the last valid state: not used by RRTConnect
                raise NotImplementedError("checkMotion with lastValid")
            return bool(self.checker.motion_free(s1[0], s1[1], s2[0], s2[1], self.step))


def _dedupe(pts: np.ndarray) -> np.ndarray:
    keep = [0] + [i for i in range(1, len(pts)) if np.hypot(*(pts[i] - pts[i - 1])) > 1e-9]
    return pts[keep]


def plan_with_retries(valid: Validity, start, goal, region, step: float, options: PlannerOptions,
                      rng: np.random.Generator, stats: Optional[RRTStats] = None,
                      deadline: Optional[float] = None,
                      check: Optional[Callable[[], None]] = None) -> Optional[np.ndarray]:
    """Bi-RRT with its step divided by each of ``options.rrt_step_divisors`` in turn.

    ``check`` is called between attempts (time limit and cancel); ``deadline`` (monotonic)
    shortens the last attempts.
    """
    for divisor in options.rrt_step_divisors:
        if check is not None:
            check()
        limit = options.rrt_time_limit
        if deadline is not None:
            limit = min(limit, max(0.01, deadline - time.monotonic()))
        seed = int(rng.integers(1, 2**31 - 1))
        t0 = time.perf_counter()
        path, _ = bi_rrt(valid, start, goal, region, step / divisor, limit, seed,
                         options.path_resolution, motion_check=options.motion_step,
                         iteration_rate=options.rrt_iteration_rate, wall_factor=options.rrt_wall_factor)
        if stats is not None:
            stats.add_rrt_call(time.perf_counter() - t0)
        if path is not None:
            return path
    return None


def resample(path: np.ndarray, spacing: float) -> np.ndarray:
    """The path with points evenly spaced by arc length, at most ``spacing`` apart."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return path.copy()
    seg = np.hypot(*(np.diff(path, axis=0).T))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(math.ceil(s[-1] / spacing)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, path[:, 0]), np.interp(t, s, path[:, 1])])


def center_path(path: np.ndarray, field: ClearanceField, min_clearance: float, cap: float,
                spacing: float, iterations: int = 80) -> np.ndarray:
    """Move a path's interior points toward more clearance (up to ``cap``) while keeping it
    smooth: an elastic band on the clearance field. A shortest path hugs corners; a pushed object
    following one turns where the agent has no room. Points that would lose clearance below
    ``min_clearance`` stay put; the result is resampled to ``spacing``. Deterministic."""
    pts = resample(path, spacing)
    if len(pts) < 3:
        return pts
    h = 1e-4
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    for _ in range(iterations):
        inner = pts[1:-1]
        c = field.clearance_batch(inner)
        gx = (field.clearance_batch(inner + ex) - field.clearance_batch(inner - ex)) / (2 * h)
        gy = (field.clearance_batch(inner + ey) - field.clearance_batch(inner - ey)) / (2 * h)
        push = np.clip(cap - c, 0.0, 0.25 * spacing)[:, None] * np.column_stack([gx, gy])
        lap = 0.5 * (pts[:-2] + pts[2:]) - inner
        cand = inner + 0.5 * lap + push
        ok = field.clearance_batch(cand) >= np.minimum(c, min_clearance + 1e-4)
        pts[1:-1][ok] = cand[ok]
    return resample(pts, spacing)

"""Phase I's auxiliary path: a Bi-RRT path of the goal object treated as the agent (the agent
removed, an object smaller than the agent inflated to its size) from where it is to the goal,
pushed away from obstacles where that keeps it clear; and the temporary blocker that makes a
different path when one failed."""
from __future__ import annotations

import logging
import math
import time
from typing import Optional

import numpy as np

from .. import geometry
from ..context import RunContext
from ..motion import rrt
from ..phase2.freegrid import FreeGrid, roomy_path
from ..scene import Scene
from .contacts import ClearanceTable, agent_clearance_table, contact_ring, estimated_grasps

log = logging.getLogger(__name__)


def object_position(scene: Scene) -> np.ndarray:
    b = scene.object(scene.goal_object)
    return np.array([b.pose.x, b.pose.y])


GOAL_INSET = 1e-3    # m: targets and the path's end lie this far inside the goal region
TARGET_GRID = 9      # candidate targets per side of the goal region
FINE_CELL = 0.01     # m: a hall route's finest grid (phase II's and the reach maps' cell)


def in_goal(scene: Scene, point, inset: float = 0.0) -> bool:
    """Whether ``point`` (the goal object's centre) lies in the goal region, ``inset`` inside it."""
    g = scene.goal
    return bool(abs(point[0] - g.x) <= g.size_x / 2 - inset and abs(point[1] - g.y) <= g.size_y / 2 - inset)


def goal_targets(ctx: RunContext, scene: Scene, ring: np.ndarray, quick: bool = False) -> np.ndarray:
    """Candidate final positions of the goal object's centre inside the goal region, best first.

    A grid of the region (``TARGET_GRID`` per side, ``GOAL_INSET`` inside its edges, the centre
    included). A candidate must hold the object clear of walls and other objects and be connected
    to where the object is (the object's own reach map: what the object path allows); it is ranked
    by how many contacts of the ``ring`` (grasp offsets) leave the agent clear there, i.e. from how
    many sides the agent can reach it (up to a quarter of the ring counts the same), then by its
    distance to the region's centre. Candidates no contact can hold are dropped; when none is
    left the region's centre is returned alone (the path planner then says why). ``quick``: the
    centre alone (the first outer iteration aims there; the other candidates are asked for when
    it fails)."""
    opts = ctx.options
    g = scene.goal
    hx, hy = max(0.0, g.size_x / 2 - GOAL_INSET), max(0.0, g.size_y / 2 - GOAL_INSET)
    u = np.linspace(-1.0, 1.0, TARGET_GRID)
    cand = np.array([(g.x, g.y)] + [(g.x + a * hx, g.y + b * hy) for a in u for b in u])
    oid = scene.goal_object
    start = object_position(scene)
    if quick:
        return cand[:1]  # the region's centre first (as a point goal would); the rest on failure
    cap = max(1.0, 0.25 * len(ring))
    agent = rrt.scene_checker(scene, None, [oid], opts.path_margin, caches=ctx.caches)
    obj = rrt.scene_checker(scene, oid, [], opts.path_margin, inflate_to_agent=False, caches=ctx.caches)
    ok = np.array([obj(*c) for c in cand])
    if ok.any():
        # The window must hold the region too (a map grown around the start alone stops short
        # of a goal more than REACH_MAX away).
        reach = rrt.ReachMap(obj, scene, start, near=cand[ok])
        # A hall's truncated map may say "no" wrongly: those are left to the path planner.
        ok[ok] = reach.reachable(cand[ok]) | in_hall(ctx, reach)
    counts = np.zeros(len(cand))
    for k in np.flatnonzero(ok):
        counts[k] = np.count_nonzero(agent.all.clearance_batch(cand[k] - ring) >= opts.path_margin)
    keep = counts > 0
    if not keep.any():
        return cand[:1]
    order = sorted(np.flatnonzero(keep), key=lambda k: (-min(counts[k], cap), float(np.hypot(*(cand[k] - cand[0])))))
    return cand[order]


def in_hall(ctx: RunContext, reach: rrt.ReachMap) -> bool:
    """Whether ``reach`` stopped short of its start's component in bounds of more nodes than
    ``phase2.band_min_nodes`` (a hall, not a room: there the object's route comes from
    ``hall_route``; a room's map that stops a little short keeps the Bi-RRT)."""
    return reach.truncated and reach.grid_nx * reach.grid_ny > ctx.options.phase2.band_min_nodes


def cut_at_goal(scene: Scene, path: np.ndarray) -> np.ndarray:
    """``path`` up to its first waypoint inside the goal region (``GOAL_INSET`` in): the object is
    delivered as soon as its centre is in the region."""
    for i in range(1, len(path)):
        if in_goal(scene, path[i], GOAL_INSET):
            return path[:i + 1]
    return path


def auxiliary_path(ctx: RunContext, scene: Scene, step: float, blocker=None,
                   target=None) -> Optional[np.ndarray]:
    """The goal object's path to ``target`` (default: the goal region's centre) with RRT range
    ``step``; ``blocker`` (a box) is an extra obstacle. None when the target is not connected to
    the object or the Bi-RRT finds no path. A path to another target than the centre ends at its
    first point inside the region."""
    opts = ctx.options
    oid = scene.goal_object
    extra = [] if blocker is None else [blocker]
    start = object_position(scene)
    goal = (scene.goal.x, scene.goal.y) if target is None else (float(target[0]), float(target[1]))
    for inflate in (True, False):
        checker = rrt.scene_checker(scene, oid, [], opts.path_margin, inflate_to_agent=inflate,
                                    extra_boxes=extra, caches=ctx.caches)
        checker.reach_slack = opts.reach_slack
        if checker(*start) and checker(*goal):
            break
    reach = rrt.ReachMap(checker, scene, start, near=[goal])
    if in_hall(ctx, reach):
        # The reach map's window stopped short of the object's component (its "no" may be
        # wrong). The route comes from grids of the whole component, coarse first: a Bi-RRT
        # across a hall of shelves spends its budget in the dead-end aisles.
        route = hall_route(ctx, scene, checker.footprint, extra, start, goal)
        if route is None:
            log.debug("object path: the goal is not connected to the object (hall grids)")
            return None
        out = _centred(ctx, checker, route, max(opts.path_resolution, opts.phase1.hall_route_cell))
        return out if target is None else cut_at_goal(scene, out)
    if not reach.reachable([goal])[0]:
        log.debug("object path: the goal is not connected to the object (grid)")
        return None
    region = rrt.region_of(scene, checker.footprint)
    path = rrt.plan_with_retries(checker, start, goal, region, step, opts, ctx.rng, ctx.stats,
                                 ctx.deadline, ctx.check)
    if path is None:
        return None
    out = _centred(ctx, checker, path)
    # Only the request's first route is chosen among candidates (it decides the plan's shape;
    # later ones follow a failure).
    if blocker is None and step == opts.rrt_step_sizes[0] and ctx.stats.outer_iterations <= 1 \
            and opts.phase1.route_candidates > 1:
        out = _chosen_route(ctx, scene, checker, reach, out)
    return out if target is None or goal == (scene.goal.x, scene.goal.y) else cut_at_goal(scene, out)


def _chosen_route(ctx: RunContext, scene: Scene, checker: rrt.StateChecker, reach: rrt.ReachMap,
                  first: np.ndarray) -> np.ndarray:
    """The Bi-RRT route ``first`` or one of the grid's alternatives to it (``alternative_routes``):
    the fewest estimated grasps (``estimated_grasps`` on a table of the agent's clearance), then
    the least turning; an alternative only when it needs ``route_gain`` fewer than ``first``, or
    one fewer and is ``route_shorter`` shorter. The alternatives are looked at only when
    ``first`` is estimated above ``route_enough`` and finite (a route the estimate cannot
    judge, a turn only pulls or re-grasps pass, keeps the single route), found one at a time
    until one is estimated at ``route_enough`` or fewer, within ``route_time_share`` of the
    time the request has left. They draw nothing from the request's generator: a kept
    ``first`` leaves the plan as with a single candidate."""
    t = ctx.options.phase1
    ring = contact_ring(scene, scene.goal_object, t.contact_spacing)
    # Every route lies in the object's component: one table of the agent's clearance serves all.
    ci, cj = np.nonzero(reach.labels == reach.start_label)
    if len(ci) == 0:
        return first
    span = float(np.hypot(*ring.T).max()) + reach.cell
    lo = np.array([reach.x0 + ci.min() * reach.cell, reach.y0 + cj.min() * reach.cell]) - span
    hi = np.array([reach.x0 + ci.max() * reach.cell, reach.y0 + cj.max() * reach.cell]) + span
    box_lo, box_hi = np.minimum(lo, first.min(axis=0) - span), np.maximum(hi, first.max(axis=0) + span)
    table = agent_clearance_table(scene, ctx, box_lo, box_hi).clearance_batch
    score = (estimated_grasps(scene, ctx, first, ring, table), path_turning(first, t.route_spacing))
    if score[0] <= t.route_enough or score[0] == math.inf:
        return first
    # The alternatives are centred as the Bi-RRT's route was (on a table of the object's
    # clearance: the exact field costs tens of milliseconds a route) before they are estimated.
    field = ClearanceTable(checker, box_lo, box_hi, ctx.options.path_margin)
    best, first_grasps, first_length = first, score[0], _length(first)
    # A bound on the alternatives' time (a large room's grid): they never take the request's.
    now = time.monotonic()
    until = now + t.route_time_share * max(0.0, ctx.deadline - now) if ctx.deadline is not None else math.inf
    for route in alternative_routes(ctx, scene, checker, reach, first, t.route_candidates - 1, until):
        if time.monotonic() > until:
            break
        if estimated_grasps(scene, ctx, route, ring, table) == math.inf:
            continue   # no carry passes it even before centring (centring has not saved one yet)
        route = _centred(ctx, checker, route, field=field, iterations=t.route_centre_iterations)
        s = (estimated_grasps(scene, ctx, route, ring, table), path_turning(route, t.route_spacing))
        # The estimate is coarse (a grasp either way is often noise), and a route straighter
        # than the Bi-RRT's can cost the carries more time: an alternative must need route_gain
        # fewer grasps, or one fewer and be route_shorter shorter.
        fewer = s[0] <= first_grasps - t.route_gain
        shorter = s[0] <= first_grasps - 1 and _length(route) <= (1.0 - t.route_shorter) * first_length
        if (fewer or shorter) and (best is first or s < score):
            best, score = route, s
        if score[0] <= t.route_enough:
            break
    if best is first:
        return first
    # The route kept must keep the object path's clearance (checked exactly).
    dense = geometry.densify(best, ctx.options.motion_step)
    ok = checker.all.clearance_batch(dense).min() >= ctx.options.path_margin - 0.5 * ctx.options.motion_step
    log.debug("object path: a route of %s estimated grasps (the Bi-RRT's %s)%s", score[0], first_grasps,
              "" if ok else ", not clear: the Bi-RRT's kept")
    return best if ok else first


def _length(path: np.ndarray) -> float:
    return float(np.hypot(*np.diff(path, axis=0).T).sum())


class RouteGraph:
    """The reach map's component (``mask``, nodes ``cell`` apart from ``x0``, ``y0``) sampled
    every ``factor`` nodes as a graph whose steps cost their length, up to ``penalty`` times
    more where the object has less than ``room`` of space; its obstacles (blocked components
    clear of the window's edges); and the cheapest paths that pass one of them on a given side,
    kept as they are asked for (a pure function of the graph: cached across requests in one
    configuration, as the walls grids are)."""

    def __init__(self, mask: np.ndarray, x0: float, y0: float, cell: float, factor: int,
                 penalty: float, room: float):
        from scipy import ndimage

        self.grid = grid = np.ascontiguousarray(mask[::factor, ::factor])
        self.cell = cell = cell * factor
        self.x0, self.y0 = x0, y0
        self.nx, self.ny = nx, ny = grid.shape
        self.n = n = int(grid.sum())
        ids = np.full(grid.shape, -1, dtype=np.int64)
        ids[grid] = np.arange(n)
        self.ids = ids
        self.xs, self.ys = np.nonzero(grid)
        self.points = np.column_stack([x0 + self.xs * cell, y0 + self.ys * cell])
        self.labels, self.obstacles = ndimage.label(~grid)
        lab = self.labels
        self.edge = set(np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])).tolist())
        self.room = np.where(grid, ndimage.distance_transform_edt(grid) * cell, -1.0)
        node_cost = (1.0 + penalty * np.maximum(0.0, 1.0 - self.room / room))[grid]
        a_ids, b_ids, weights = [], [], []
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            a = (slice(0, nx - di), slice(max(0, -dj), ny - max(0, dj)))
            b = (slice(di, nx), slice(max(0, dj), ny - max(0, -dj)))
            m = grid[a] & grid[b]
            ia, ib = ids[a][m], ids[b][m]
            a_ids.append(ia)
            b_ids.append(ib)
            weights.append(math.hypot(di, dj) * cell * 0.5 * (node_cost[ia] + node_cost[ib]))
        self.a_ids, self.b_ids = np.concatenate(a_ids), np.concatenate(b_ids)
        self.weights = np.concatenate(weights)
        self._paths: dict = {}

    def node_near(self, p) -> int:
        """The node nearest to ``p`` within 2.5 cells (-1: none)."""
        if self.n == 0:
            return -1
        d = np.hypot(*(self.points - p).T)
        k = int(np.argmin(d))
        return k if d[k] <= 2.5 * self.cell else -1

    def ray(self, k: int) -> tuple:
        """A ray from obstacle ``k`` down to the window's edge, in node units (x, y of its top):
        between columns ri and ri + 1 (or ri - 1 and ri) from below the obstacle's lowest node,
        where its neighbour in that row is the obstacle too."""
        bi, bj = np.nonzero(self.labels == k)
        low = int(np.argmin(bj + 1e-6 * bi))
        ri, rj = int(bi[low]), int(bj[low])
        side = 1 if ri + 1 < self.nx and self.labels[ri + 1, rj] == k else -1
        return ri + (0.5 if side > 0 else -0.5), rj

    def path(self, s: int, g: int, ray: tuple, odd: bool) -> Optional[np.ndarray]:
        """Nodes of the cheapest path from ``s`` to ``g`` crossing ``ray`` an odd number of times
        or an even one: the cheapest path on two copies of the grid whose steps across the ray
        change copy, to ``g`` in the second copy or the first. None when there is none."""
        key = (s, g, ray, odd)
        if key not in self._paths:
            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import dijkstra

            a_ids, b_ids, n, xs, ys = self.a_ids, self.b_ids, self.n, self.xs, self.ys
            cx, cy = ray
            # Steps between neighbouring columns cross the half-integer ray at their middle.
            flip = ((xs[a_ids] - cx) * (xs[b_ids] - cx) < 0) & (0.5 * (ys[a_ids] + ys[b_ids]) < cy)
            keep = ~flip
            rows = np.concatenate([a_ids[keep], a_ids[keep] + n, a_ids[flip], a_ids[flip] + n])
            cols = np.concatenate([b_ids[keep], b_ids[keep] + n, b_ids[flip] + n, b_ids[flip]])
            w = np.concatenate([self.weights[keep], self.weights[keep], self.weights[flip], self.weights[flip]])
            graph = coo_matrix((w, (rows, cols)), shape=(2 * n, 2 * n)).tocsr()
            target = g + n * int(odd)
            _, pred = dijkstra(graph, directed=False, indices=s, return_predecessors=True)
            nodes = None
            if pred[target] >= 0:
                walk = [target]
                while walk[-1] != s:
                    walk.append(int(pred[walk[-1]]))
                nodes = np.array(walk[::-1]) % n
            self._paths[key] = nodes
        return self._paths[key]


def alternative_routes(ctx: RunContext, scene: Scene, checker: rrt.StateChecker, reach: rrt.ReachMap,
                       first: np.ndarray, count: int, until: float = math.inf):
    """Up to ``count`` routes of the object from ``first``'s start to its end, each passing one
    obstacle near ``first`` (within ``phase1.route_reach``, nearest first) on its other side,
    yielded one by one; one is skipped when it passes every such obstacle on the same sides as
    an earlier one, or is over ``route_stretch`` times as long as ``first``.

    On the reach map's component sampled every ``route_cell`` (``RouteGraph``) a step costs its
    length, up to ``route_room_penalty`` times more where the object has less than an agent's
    diameter of room (as a hall's route). The side a path passes an obstacle on is the parity of
    its crossings of a ray from the obstacle down to the map's edge (``RouteGraph.path``).
    Straightened; the caller checks the clearance of the one it keeps. ``until``: no search
    starts after this (``time.monotonic``). No random draws."""
    from scipy import ndimage

    t = ctx.options.phase1
    if count <= 0 or reach.start_label == 0:
        return
    mask = reach.labels == reach.start_label
    # Sample the component every `factor` nodes (at most route_nodes nodes: a hall's map is large).
    factor = max(1, int(round(t.route_cell / reach.cell)), int(math.ceil(math.sqrt(mask.size / t.route_nodes))))
    room = 2.0 * scene.agent.radius
    key = ("routes", mask.tobytes(), mask.shape, reach.x0, reach.y0, reach.cell, factor, t.route_room_penalty, room)
    graph = ctx.caches.hall_grids.get_or_make(key, lambda: RouteGraph(
        mask, reach.x0, reach.y0, reach.cell, factor, t.route_room_penalty, room))
    s, g = graph.node_near(first[0]), graph.node_near(first[-1])
    if s < 0 or g < 0 or s == g:
        return
    cell, nx, ny = graph.cell, graph.nx, graph.ny
    # The obstacles nearest to the first route first.
    dense = geometry.densify(first, 0.5 * cell)
    fi = np.clip(np.round((dense[:, 0] - reach.x0) / cell).astype(int), 0, nx - 1)
    fj = np.clip(np.round((dense[:, 1] - reach.y0) / cell).astype(int), 0, ny - 1)
    on_first = np.zeros((nx, ny), dtype=bool)
    on_first[fi, fj] = True
    off_first = ndimage.distance_transform_edt(~on_first) * cell
    ks = np.array([k for k in range(1, graph.obstacles + 1) if k not in graph.edge])
    if len(ks) == 0:
        return
    dist = np.asarray(ndimage.minimum(off_first, graph.labels, ks), dtype=float)
    rays = [graph.ray(int(k)) for k in ks[np.argsort(dist, kind="stable")] if dist[ks == k][0] <= t.route_reach]
    if not rays:
        return

    def parities(pi, pj) -> tuple:
        """Per ray: the parity of the crossings of the polyline (pi, pj) (node units)."""
        i0, i1, j0, j1 = pi[:-1], pi[1:], pj[:-1], pj[1:]
        out = []
        for cx, cy in rays:
            across = (i0 - cx) * (i1 - cx) < 0
            at = j0 + (j1 - j0) * (cx - i0) / np.where(i1 != i0, i1 - i0, 1)
            out.append(int((across & (at < cy)).sum() % 2))
        return tuple(out)

    own = parities((first[:, 0] - reach.x0) / cell, (first[:, 1] - reach.y0) / cell)
    seen = {own}
    longest = t.route_stretch * _length(first)
    found = 0
    for r, ray in enumerate(rays):
        ctx.check()
        if time.monotonic() > until:
            return
        nodes = graph.path(s, g, ray, odd=not own[r])
        if nodes is None:
            continue
        route = np.vstack([first[0], graph.points[nodes], first[-1]])
        if _length(route) > longest:
            continue
        sides = parities((route[:, 0] - reach.x0) / cell, (route[:, 1] - reach.y0) / cell)
        if sides in seen:
            continue
        seen.add(sides)
        found += 1
        yield _straightened(route, graph.room, reach.x0, reach.y0, cell, t.centre_cap)
        if found >= count:
            return


def _straightened(route: np.ndarray, room: np.ndarray, x0: float, y0: float, cell: float,
                  cap: float) -> np.ndarray:
    """``route`` (a grid path and its two ends) shortened by line of sight (greedy: from each
    kept point the furthest one seen), as a person would draw it down a corridor: the
    8-connected staircase would steer the carries from side to side. ``room``: each node's
    distance to the nearest blocked one (negative: blocked); a shortcut passes no closer to
    obstacles than its ends do or ``cap`` (it does not cut a corner the route kept off)."""
    nx, ny = room.shape

    def node(p):
        i, j = int(round((p[0] - x0) / cell)), int(round((p[1] - y0) / cell))
        return min(nx - 1, max(0, i)), min(ny - 1, max(0, j))

    def seen(p, q) -> bool:
        n = max(2, int(math.ceil(math.hypot(q[0] - p[0], q[1] - p[1]) / (0.5 * cell))) + 1)
        pts = p + (np.arange(n) / (n - 1))[:, None] * (q - p)
        i = np.round((pts[:, 0] - x0) / cell).astype(int)
        j = np.round((pts[:, 1] - y0) / cell).astype(int)
        if not ((i >= 0) & (i < nx) & (j >= 0) & (j < ny)).all():
            return False
        need = min(room[node(p)], room[node(q)], cap) - cell
        return bool((room[i, j] >= max(need, 0.0)).all())

    out, k, last = [route[0]], 0, len(route) - 1
    while k < last:
        step, good = 1, k + 1
        while good + step <= last and seen(route[k], route[good + step]):
            good += step
            step *= 2
        lo, hi = good, min(last, good + step)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if seen(route[k], route[mid]):
                lo = mid
            else:
                hi = mid
        out.append(route[lo])
        k = lo
    return rrt.resample(np.array(out), cell) if len(out) > 1 else route


def _centred(ctx: RunContext, checker: rrt.StateChecker, path: np.ndarray,
             spacing: Optional[float] = None, field=None, iterations: int = 80) -> np.ndarray:
    """``path`` pushed away from obstacles (``rrt.center_path``) when that keeps it clear.
    ``spacing``: the points pushed are this far apart (default ``path_resolution``), then
    resampled to ``path_resolution`` (a hall's route is tens of metres: pushing every centimetre
    of it costs seconds). ``field``: the clearance it is pushed on and checked with (default the
    checker's exact one); ``iterations``: of the elastic band (``rrt.center_path``)."""
    opts = ctx.options
    field = checker.all if field is None else field
    centred = rrt.center_path(path, field, opts.path_margin, opts.phase1.centre_cap,
                              opts.path_resolution if spacing is None else spacing, iterations)
    if spacing is not None:
        centred = rrt.resample(centred, opts.path_resolution)
    dense = geometry.densify(centred, opts.motion_step)
    return centred if field.clearance_batch(dense).min() >= opts.path_margin - 0.5 * opts.motion_step else path


def hall_route(ctx: RunContext, scene: Scene, footprint, extra, start, goal) -> Optional[np.ndarray]:
    """The goal object's route from ``start`` to ``goal`` on free grids of the object's whole
    component (``footprint``: the object as the checker sees it; ``extra``: temporary blockers),
    coarse cell first (``phase1.hall_route_cell``), the 1 cm cell when that finds none; shortened
    by line of sight. None when neither connects them. Every grid path keeps the RRT clearance
    (``FreeGrid.for_clearance``), so the route is as valid as a Bi-RRT's.

    On the coarse grid the route keeps an agent's diameter of room around the object where it
    can (``freegrid.roomy_path``, ``phase1.hall_room_penalty``): the shortest one runs through
    any aisle the object fits, where the agent beside it has no contact to carry it on."""
    opts = ctx.options
    others = scene.object_boxes(excluding=(scene.goal_object,)) + list(extra)
    area = opts.phase2.hall_band_min_area
    coarse = max(opts.phase1.hall_route_cell, FINE_CELL)
    for cell in sorted({coarse, FINE_CELL}, reverse=True):
        ctx.check()
        key = (scene, footprint, tuple(tuple(b) for b in extra), opts.path_margin, cell, area)
        grid = ctx.caches.hall_grids.get_or_make(key, lambda: FreeGrid.for_clearance(
            scene, footprint, others, opts.path_margin, cell=cell, caches=ctx.caches, seed_ids=(),
            band_area=area))
        s, t = grid.free_node_near(start, 2), grid.free_node_near(goal, 2)
        if s is None or t is None or grid.labels[s] != grid.labels[t]:
            continue
        if cell == coarse and coarse > FINE_CELL:
            nodes = roomy_path(grid.labels == grid.labels[s], s, t, 2.0 * scene.agent.radius / cell,
                               opts.phase1.hall_room_penalty)
            found = None if nodes is None else (grid.point(*nodes), 0)
        else:
            found = grid.path(s, [t])
        if found is not None:
            return np.vstack([start, grid.shortcut(found[0]), goal])
    return None


def path_turning(path: np.ndarray, spacing: float) -> float:
    """Total absolute heading change of ``path`` resampled ``spacing`` apart (rad)."""
    pts = rrt.resample(path, spacing)
    d = np.diff(pts, axis=0)
    d = d[np.hypot(*d.T) > 1e-9]
    if len(d) < 2:
        return 0.0
    heading = np.arctan2(d[:, 1], d[:, 0])
    return float(np.abs(np.angle(np.exp(1j * np.diff(heading)))).sum())


def blocker_box(ctx: RunContext, scene: Scene, stuck_point) -> tuple:
    """A small box on the failed route ``stuck_point`` = (path, index where the object got stuck),
    beyond the object's own extent."""
    path, index = stuck_point
    o = object_position(scene)
    body = scene.object(scene.goal_object)
    side = scene.agent.radius
    need = (body.bounding_radius + side * math.sqrt(0.5) + 2 * max(0.0, ctx.options.path_margin)
            + ctx.options.phase1.blocker_extra)
    for p in path[index:]:
        if np.hypot(*(p - o)) >= need:
            return (float(p[0]), float(p[1]), 0.0, side, side)
    p = path[-1]
    return (float(p[0]), float(p[1]), 0.0, side, side)

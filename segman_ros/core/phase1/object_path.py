"""Phase I's auxiliary path: a Bi-RRT path of the goal object treated as the agent (the agent
removed, an object smaller than the agent inflated to its size) from where it is to the goal,
pushed away from obstacles where that keeps it clear; and the temporary blocker that makes a
different path when one failed."""
from __future__ import annotations

import logging
import math
from typing import Optional

import numpy as np

from .. import geometry
from ..context import RunContext
from ..motion import rrt
from ..phase2.freegrid import FreeGrid, roomy_path
from ..scene import Scene
from .contacts import contact_ring, estimated_grasps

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
    best, score = None, (math.inf, math.inf)
    # Only the request's first route is chosen among candidates (it decides the plan's shape;
    # later ones follow a failure, and each candidate costs Bi-RRT calls).
    first = blocker is None and step == opts.rrt_step_sizes[0] and ctx.stats.outer_iterations <= 1
    tries = opts.phase1.route_candidates if first else 1
    ring = contact_ring(scene, oid, opts.phase1.contact_spacing) if tries > 1 else None
    for _ in range(tries):
        path = rrt.plan_with_retries(checker, start, goal, region, step, opts, ctx.rng, ctx.stats,
                                     ctx.deadline, ctx.check)
        if path is None:
            continue
        out = _centred(ctx, checker, path)
        # Several routes: the one with the fewest estimated grasps, then the one turning least.
        s = (0.0, 0.0) if tries == 1 else (estimated_grasps(scene, ctx, out, ring),
                                            path_turning(out, opts.phase1.route_spacing))
        if s < score:
            best, score = out, s
        if score[0] <= opts.phase1.route_enough or s[0] == math.inf:
            # Few enough (the candidates after it cost their Bi-RRT calls and rarely do better),
            # or a route the estimate cannot judge (a turn only pulls or re-grasps pass, a
            # blocked one): the first such is kept as a single candidate would be.
            break
    if best is None:
        return None
    out = best
    return out if target is None or goal == (scene.goal.x, scene.goal.y) else cut_at_goal(scene, out)


def _centred(ctx: RunContext, checker: rrt.StateChecker, path: np.ndarray,
             spacing: Optional[float] = None) -> np.ndarray:
    """``path`` pushed away from obstacles (``rrt.center_path``) when that keeps it clear.
    ``spacing``: the points pushed are this far apart (default ``path_resolution``), then
    resampled to ``path_resolution`` (a hall's route is tens of metres: pushing every centimetre
    of it costs seconds)."""
    opts = ctx.options
    centred = rrt.center_path(path, checker.all, opts.path_margin, opts.phase1.centre_cap,
                              opts.path_resolution if spacing is None else spacing)
    if spacing is not None:
        centred = rrt.resample(centred, opts.path_resolution)
    dense = geometry.densify(centred, opts.motion_step)
    return centred if checker.all.clearance_batch(dense).min() >= opts.path_margin - 0.5 * opts.motion_step else path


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

"""Phase I's contacts: the contact ring around the goal object, its outward normals, backing the
agent off a contact, the agent's reach maps, and the choice of contacts for a carry."""
from __future__ import annotations

import logging
import math
from typing import Optional

import numpy as np

from .. import geometry
from ..caches import BoundedCache
from ..context import RunContext
from ..motion import optimizer, rrt
from ..options import PlannerOptions
from ..scene import Pose2D, Scene
from .paths import path_head, sample_stride

log = logging.getLogger(__name__)


def contact_ring(scene: Scene, object_id: str, spacing: float) -> np.ndarray:
    """Grasp offsets (object minus agent) of every agent position touching the object, spaced
    ``spacing`` apart around it (independent of where the object is)."""
    body = scene.object(object_id)
    o = np.array([body.pose.x, body.pose.y])
    pts = geometry.grown_boundary_points(body.world_boxes(), scene.agent.radius, spacing)
    return o - pts


def object_normals(scene: Scene, object_id: str, points, one_by_one: bool = False) -> np.ndarray:
    """Unit vectors pointing from the object's nearest boundary point to each of ``points``,
    shape (N, 2) (``geometry.outward_normals``; ``one_by_one`` as there)."""
    return geometry.outward_normals(scene.object(object_id).world_boxes(), points, one_by_one)


def normal_at(scene: Scene, object_id: str, point) -> np.ndarray:
    """``object_normals`` of a single point, evaluated point by point (shape (2,))."""
    return object_normals(scene, object_id, np.asarray(point, dtype=float)[None, :], one_by_one=True)[0]


def nearest_object(scene: Scene, point) -> str:
    """The movable object nearest to ``point``: the one a released agent touches (after obstacle
    removal that need not be the goal object)."""
    return min(scene.objects, key=lambda b: geometry.disc_body_signed_distance(
        float(point[0]), float(point[1]), 0.0, b.world_boxes())).id


def back_off_distance(options: PlannerOptions) -> float:
    """How far the agent backs off a contact: twice the RRT clearance plus ``phase1.backoff_extra``."""
    return 2 * max(0.0, options.path_margin) + options.phase1.backoff_extra


def back_off_point(scene: Scene, checker, start: np.ndarray, options: PlannerOptions) -> Optional[np.ndarray]:
    """A free point ``back_off_distance`` from ``start`` (the agent touching an object after a
    release) away from the object: along its normal, else turned from it by the angles of
    ``phase1.backoff_turns`` (the agent may also be close to a wall), else None."""
    n = normal_at(scene, nearest_object(scene, start), start)
    distance = back_off_distance(options)
    for deg in options.phase1.backoff_turns:
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        out = start + distance * np.array([c * n[0] - s * n[1], s * n[0] + c * n[1]])
        if checker(*out):
            return out
    return None


def agent_checker(scene: Scene, ctx: RunContext) -> rrt.StateChecker:
    checker = rrt.scene_checker(scene, None, [], ctx.options.path_margin, caches=ctx.caches)
    checker.reach_slack = ctx.options.reach_slack
    return checker


def scene_with_object_at(scene: Scene, o) -> Scene:
    """``scene`` with its goal object moved to ``o`` (the same scene when it is there)."""
    o = np.asarray(o, dtype=float)
    body = scene.object(scene.goal_object)
    if np.hypot(*(o - np.array([body.pose.x, body.pose.y]))) > 0.0:
        return scene.with_object_pose(scene.goal_object, Pose2D(float(o[0]), float(o[1]), body.pose.yaw))
    return scene


class ReachMapPair:
    """The agent's reach maps for one object position and agent start: the 1 cm map, and a finer
    one around the object, built the first time it is asked for."""

    def __init__(self, checker, scene: Scene, start: np.ndarray, fine_cell: float, window: tuple):
        body = scene.object(scene.goal_object)
        self.coarse = rrt.ReachMap(checker, scene, start, near=[(body.pose.x, body.pose.y)])
        self._fine: Optional[rrt.ReachMap] = None
        self._fine_args = (checker, scene, start, fine_cell, window)

    @property
    def fine(self) -> rrt.ReachMap:
        if self._fine is None:
            self._fine = rrt.ReachMap(*self._fine_args)
        return self._fine


def _position(scene: Scene) -> np.ndarray:
    b = scene.object(scene.goal_object)
    return np.array([b.pose.x, b.pose.y])


class ContactChooser:
    """The contacts of one phase I run (the goal object's ring, its finer ring made on demand, and
    the reach maps by object position and agent start, which Alg. 1's halvings and the re-grasp
    options come back to)."""

    def __init__(self, ctx: RunContext, scene: Scene):
        self.ctx = ctx
        self.opts = ctx.options
        self.tuning = ctx.options.phase1
        self.ring = contact_ring(scene, scene.goal_object, self.tuning.contact_spacing)
        self._fine_ring: Optional[np.ndarray] = None
        self._reach_maps = BoundedCache(ctx.options.caches.reach_maps)

    def fine_ring(self, scene: Scene) -> np.ndarray:
        if self._fine_ring is None:
            self._fine_ring = contact_ring(scene, scene.goal_object, self.tuning.fine_spacing)
        return self._fine_ring

    # -------------------------------------------------------------- reach
    def _reach_maps_for(self, scene_now: Scene, o: np.ndarray, start: np.ndarray) -> ReachMapPair:
        key = (tuple(np.round(o, 9)), tuple(np.round(start, 9)))
        maps = self._reach_maps.get(key)
        if maps is None:
            scene = scene_with_object_at(scene_now, o)
            checker = agent_checker(scene, self.ctx)
            if not checker(*start):
                out = back_off_point(scene, checker, start, self.opts)
                start = out if out is not None else start + back_off_distance(self.opts) * normal_at(
                    scene, nearest_object(scene, start), start)
            # The finer look covers what the agent can do around the object.
            body = scene.object(scene.goal_object)
            span = body.bounding_radius + 2 * scene.agent.radius + self.tuning.reach_margin
            lo, hi = np.minimum(o, start) - span, np.maximum(o, start) + span
            maps = ReachMapPair(checker, scene, start, self.tuning.reach_fine_cell, (lo[0], hi[0], lo[1], hi[1]))
            self._reach_maps.put(key, maps)
        return maps

    def reachable(self, scene_now: Scene, deltas: np.ndarray, o: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Whether the agent can get from ``start`` to each contact ``o - delta`` (``scene_now``:
        the current configuration; the object may be elsewhere, at ``o``): on the 1 cm grid, then
        on the ``reach_fine_cell`` grid for the contacts it rules out (it misses passages a
        centimetre or two wider than the agent, such as the one that opens under an object pushed
        up into a gap)."""
        o = np.asarray(o, dtype=float)
        start = np.asarray(start, dtype=float)
        maps = self._reach_maps_for(scene_now, o, start)
        contacts = o - deltas
        normals = object_normals(scene_now, scene_now.goal_object, contacts - (o - _position(scene_now)))
        backoff = back_off_distance(self.opts)
        coarse = maps.coarse
        ok = coarse.reachable(contacts + (backoff + coarse.cell) * normals)
        if not ok.all():
            fine = maps.fine
            ok[~ok] = fine.reachable(contacts[~ok] + (backoff + fine.cell) * normals[~ok])
        return ok

    def reach_area(self, scene_now: Scene, o, start) -> int:
        """How many nodes of the 1 cm grid the agent can get to from ``start`` with the object at
        ``o`` (0: none; a component that spreads over a whole hall is counted within its window)."""
        coarse = self._reach_maps_for(scene_now, np.asarray(o, dtype=float), np.asarray(start, dtype=float)).coarse
        if coarse.start_label == 0:
            return 0
        return int((coarse.labels == coarse.start_label).sum())

    # -------------------------------------------------------------- choice
    def choose(self, scene_now: Scene, opt: optimizer.SegmentOptimizer, o: np.ndarray, seg: np.ndarray,
               ahead: Optional[np.ndarray], start: np.ndarray) -> tuple:
        """Contacts usable for carrying the object along ``seg`` from ``o``: the agent clear of
        walls and other objects at both ends and able to get there from ``start``. Returns
        (deltas, score), score being the smallest clearance of the agent along ``seg`` when
        carrying rigidly.

        Order: contacts whose rigid carry stays clear furthest along ``ahead`` (the rest of the
        path; fewer re-grasps later), then by score, then by the agent's distance to them.
        """
        t = self.tuning
        spacing = t.contact_spacing
        ring = self.ring
        margin = optimizer.clear_margin(self.opts)
        field = opt.agent_field
        ok = field.clearance_batch(o - ring) >= margin
        n_start = int(ok.sum())
        ok &= field.clearance_batch(seg[-1] - ring) >= margin
        n_end = int(ok.sum())
        if ok.any():
            ok[ok] = self.reachable(scene_now, ring[ok], o, start)
        if log.isEnabledFor(logging.DEBUG):
            log.debug("contacts: %d ring, %d clear at start, %d also at end, %d reachable",
                      len(ring), n_start, n_end, int(ok.sum()))
        cands = ring[ok]
        if len(cands) == 0:
            return cands, np.zeros(0)
        wp = seg[::sample_stride(len(seg), t.score_samples)]
        pts = (wp[None, :, :] - cands[:, None, :]).reshape(-1, 2)
        score = field.clearance_batch(pts).reshape(len(cands), len(wp)).min(axis=1)
        run = np.zeros(len(cands))
        bucket = 1.0
        fine_key = np.zeros(len(cands))
        tight = False
        if ahead is not None and len(ahead) > 1:
            stride = sample_stride(len(ahead), t.ahead_samples)
            wa = ahead[::stride]
            clr = field.clearance_batch((wa[None, :, :] - cands[:, None, :]).reshape(-1, 2))
            blocked = clr.reshape(len(cands), len(wa)) < margin
            run = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(wa)) * stride
            bucket = max(1, int(t.run_share * run.max()))
            # In a tight spot (every carry blocked within run_fine_points points contact_spacing
            # apart, e.g. a turn into a gap) every few millimetres are one re-grasp less: compare
            # the runs finely there, as lengths.
            dense = geometry.densify(path_head(ahead, t.run_fine_points * spacing), spacing)[:t.run_fine_points]
            clr = field.clearance_batch((dense[None, :, :] - cands[:, None, :]).reshape(-1, 2))
            blocked = clr.reshape(len(cands), len(dense)) < margin
            if blocked.any(axis=1).all():
                tight = True
                run = blocked.argmax(axis=1) * spacing
                bucket = max(spacing, t.run_share * run.max())
            else:
                # Runs that end together in the top bucket: the one going a little further wins
                # (before a tight turn that is the height the turn starts from).
                top = run // bucket == (run // bucket).max()
                ends = top & (run < len(ahead) - 1)
                if ends.sum() > 1:
                    further = self._refined_runs(field, cands[ends], ahead, run[ends], stride, margin)
                    fine_key[ends] = np.floor(further / t.refine_step)
        reach = np.hypot(*((o - cands) - start).T)
        # Pushing (agent behind the object) before pulling: an agent ahead of the object in a
        # corridor ends up trapped beyond it.
        heading = (ahead if ahead is not None and len(ahead) > 1 else seg)
        d = heading[min(len(heading) - 1, t.heading_lookahead)] - heading[0]
        d = d / max(np.hypot(*d), 1e-12)
        behind = np.round((cands / np.hypot(*cands.T)[:, None]) @ d * 2) / 2  # push, side, pull
        # Runs within about a quarter of the longest count as equal (in open space a few waypoints
        # more do not matter; in a tight turn every waypoint is one re-grasp less).
        order = np.lexsort((reach, -np.round(score, 3), -fine_key, -(run // bucket), -behind))
        cands, score = cands[order], score[order]
        if tight:
            best = self._sharpen(scene_now, field, o, seg, ahead, cands[0], margin, start)
            if best is not None:
                cands = np.vstack([best[0][None, :], cands])
                score = np.concatenate([[best[1]], score])
        return cands, score

    def _sharpen(self, scene_now: Scene, field, o, seg, ahead, best, margin, start):
        """In a tight spot the contacts around ``best``, ``fine_spacing`` apart: the one whose
        rigid carry goes furthest along ``ahead`` (the ring's spacing alone loses millimetres of
        each re-grasp's reach), with its score; None when none is usable."""
        t = self.tuning
        ring = self.fine_ring(scene_now)
        near = ring[np.hypot(*(ring - best).T) <= t.contact_spacing]
        near = near[(field.clearance_batch(o - near) >= margin) & (field.clearance_batch(seg[-1] - near) >= margin)]
        if len(near):
            # The approach backs off from the contact along the object's normal: that point must be free.
            contacts = o - near
            normals = object_normals(scene_now, scene_now.goal_object, contacts - (o - _position(scene_now)))
            pre = contacts + back_off_distance(self.opts) * normals
            near = near[field.clearance_batch(pre) >= self.opts.path_margin]
        if len(near):
            near = near[self.reachable(scene_now, near, o, start)]
        if len(near) == 0:
            return None
        dense = geometry.densify(path_head(ahead, t.run_fine_points * t.contact_spacing), t.fine_spacing)
        clr = field.clearance_batch((dense[None, :, :] - near[:, None, :]).reshape(-1, 2))
        blocked = clr.reshape(len(near), len(dense)) < margin
        run = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(dense))
        i = int(np.argmax(run))
        wp = seg[::sample_stride(len(seg), t.score_samples)]
        return near[i], float(field.clearance_batch(wp - near[i]).min())

    def _refined_runs(self, field, cands, ahead, run, stride, margin) -> np.ndarray:
        """How far each contact's rigid carry stays clear beyond a common point of ``ahead`` just
        before the earliest coarse ``run`` end (m, every ``refine_step``): for comparing them."""
        step = self.tuning.refine_step
        lo = max(0, int(run.min()) - stride)
        hi = min(len(ahead) - 1, int(run.max()) + stride)
        window = geometry.densify(ahead[lo:hi + 1], step)
        clr = field.clearance_batch((window[None, :, :] - cands[:, None, :]).reshape(-1, 2))
        blocked = clr.reshape(len(cands), len(window)) < margin
        return np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(window)) * step


class ClearanceTable:
    """The clearance of ``checker``'s footprint (walls and its obstacles) at points within the
    rectangle ``lo``-``hi``, interpolated bilinearly on the checker's 1 cm walls grid with its
    obstacles added as a reach map adds them: for the thousands of points of many routes at
    once (``estimated_grasps``, centring route candidates). ``clearance_batch`` as a
    ``ClearanceField``'s; points outside the rectangle count as blocked."""

    def __init__(self, checker: rrt.StateChecker, lo, hi, margin: float):
        grid = checker.grid
        cell = self.cell = grid.cell
        i0 = int(max(0, math.floor((lo[0] - grid.x0) / cell) - 1))
        j0 = int(max(0, math.floor((lo[1] - grid.y0) / cell) - 1))
        i1 = int(min(grid.nx, math.ceil((hi[0] - grid.x0) / cell) + 2))
        j1 = int(min(grid.ny, math.ceil((hi[1] - grid.y0) / cell) + 2))
        values = grid.window(i0, i1, j0, j1)
        xs = grid.x0 + np.arange(i0, i1) * cell
        ys = grid.y0 + np.arange(j0, j1) * cell
        for box, r in zip(checker.dynamic.rects.tolist(), checker.dynamic.radii.tolist()):
            reach = math.hypot(box[3], box[4]) / 2 + r + margin + cell
            a0, a1 = np.searchsorted(xs, [box[0] - reach, box[0] + reach])
            b0, b1 = np.searchsorted(ys, [box[1] - reach, box[1] + reach])
            if a1 <= a0 or b1 <= b0:
                continue
            gx, gy = np.meshgrid(xs[a0:a1], ys[b0:b1], indexing="ij")
            d = geometry.points_boxes_signed_distance(np.column_stack([gx.ravel(), gy.ravel()]), [box])
            values[a0:a1, b0:b1] = np.minimum(values[a0:a1, b0:b1], d.reshape(gx.shape) - r)
        self.values, self.x0, self.y0 = values, float(xs[0]), float(ys[0])

    def clearance_batch(self, points) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        values = self.values
        nx, ny = values.shape
        u = (p[:, 0] - self.x0) / self.cell
        v = (p[:, 1] - self.y0) / self.cell
        inside = (u >= 0) & (v >= 0) & (u <= nx - 1) & (v <= ny - 1)
        a = np.minimum(np.maximum(u.astype(int), 0), max(0, nx - 2))
        b = np.minimum(np.maximum(v.astype(int), 0), max(0, ny - 2))
        fu, fv = u - a, v - b
        a1, b1 = a + 1, b + 1
        out = ((values[a, b] * (1 - fu) + values[a1, b] * fu) * (1 - fv)
               + (values[a, b1] * (1 - fu) + values[a1, b1] * fu) * fv)
        out[~inside] = -math.inf
        return out


def agent_clearance_table(scene: Scene, ctx: RunContext, lo, hi) -> ClearanceTable:
    """A ``ClearanceTable`` of the agent among the walls and the objects but the goal object."""
    agent = rrt.scene_checker(scene, None, [scene.goal_object], ctx.options.path_margin, caches=ctx.caches)
    return ClearanceTable(agent, lo, hi, ctx.options.path_margin)


def estimated_grasps(scene: Scene, ctx: RunContext, path: np.ndarray, ring: np.ndarray,
                     clearance=None) -> float:
    """A quick estimate of the grasps carrying the goal object along ``path`` needs: the fewest
    rigid carries (grasps from ``ring``, every ``phase1.route_ring_stride``-th) that cover the path
    resampled ``phase1.route_step`` apart, the agent clear of walls and other objects by the path
    margin, pushing or from the side only (a pull leaves the agent ahead of the object: in a
    corridor it must go round to get behind it again). Reachability is not asked (the estimate
    ranks routes; it does not plan them). ``inf`` when some stretch has no such carry.
    ``clearance``: the agent's clearance at points (``agent_clearance_table``; default exact)."""
    t = ctx.options.phase1
    pts = rrt.resample(np.asarray(path, dtype=float), t.route_step)
    deltas = ring[::max(1, t.route_ring_stride)]
    if len(pts) < 2 or len(deltas) == 0:
        return 0.0
    if clearance is None:
        clearance = rrt.scene_checker(scene, None, [scene.goal_object], ctx.options.path_margin,
                                      caches=ctx.caches).all.clearance_batch
    clear = clearance((pts[:, None, :] - deltas[None, :, :]).reshape(-1, 2))
    clear = clear.reshape(len(pts), len(deltas)) >= ctx.options.path_margin
    heading = np.diff(pts, axis=0)
    heading = np.vstack([heading, heading[-1:]])
    heading /= np.maximum(np.hypot(*heading.T), 1e-12)[:, None]
    unit = deltas / np.maximum(np.hypot(*deltas.T), 1e-12)[:, None]
    pushing = heading @ unit.T >= 0.0          # (points, deltas): the object ahead of or beside the agent
    n = len(pts)
    # furthest[i]: the last point a grasp taken at i carries to (i itself when none); a grasp's
    # run from i ends before the first point from i on where it is not clear.
    blocked_at = np.where(clear, n, np.arange(n)[:, None])
    run_end = np.minimum.accumulate(blocked_at[::-1], axis=0)[::-1] - 1
    reach = np.where(clear & pushing, run_end, -1).max(axis=1)
    furthest = np.maximum(np.arange(n), reach)
    # Jump game: a grasp ends anywhere up to its furthest point, where the next may start.
    best = np.maximum.accumulate(furthest)
    grasps, at = 0, 0
    while at < n - 1:
        if best[at] <= at:
            return math.inf
        grasps += 1
        at = int(best[at])
    return float(grasps)

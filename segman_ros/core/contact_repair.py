"""Contact repair: turn a plan made for a slightly smaller agent into a plan for the real one.

In a passage exactly as wide as the agent, the agent's centre is free only on the passage's
centre line (a band as wide as twice the tolerated penetration), where random sampling and 1 cm
grids find nothing. The contact-tight retry of the planner therefore plans with the agent's radius
shrunk by ``contact_shrink`` and the movable objects grown by as much (``planner._smaller_agent``:
only walls and bounds come nearer); this module then moves every point of that plan onto the real
agent's free space:

* each grasp moves the agent out along the object's normal until it just touches it, and onto
  the free space of the walls and other objects (the object stays where it is); the whole carry
  moves with it;
* every other point that is closer than ``clearance`` to the walls, the bounds or a resting object
  (the carried pair counts as one rigid footprint) is moved by the smallest displacement that
  clears every nearby obstacle at once (a small quadratic programme over the linearised exact
  distances, solved again until exact): a point in an agent-wide corridor lands on its centre line;
* the repaired path is checked exactly every ``VERIFY_STEP`` against the same obstacles; where a
  straight piece dips below the clearance the piece is split and its middle repaired as well.

A carry's end is repaired like any point, so an object may be placed a little off its planned
place (at most ``MAX_MOVE``); its next carry starts from where it really is and aims back at the
plan's.

A point or piece that cannot be repaired (the smaller agent went where the real one cannot) fails
the whole repair with ``NoSolutionError``; no penetration beyond ``VERIFY_SLACK`` is ever accepted.
"""
from __future__ import annotations

import logging
import math
from typing import Callable, Optional

import numpy as np

from .errors import NoSolutionError
from .geometry import (
    ClearanceField,
    Footprint,
    c_space_rects,
    densify,
    disc_body_signed_distance,
    grown_boundary_points,
)
from .plan import Plan, TrajectoryBuilder
from .scene import Pose2D, Scene

log = logging.getLogger(__name__)

REPAIR_STEP = 0.01     # m: paths are resampled this finely before their points are repaired
VERIFY_STEP = 0.0005   # m: spacing of the exact check of each repaired piece
VERIFY_SLACK = 0.0002  # m: sampled clearance tolerated below the asked one (with VERIFY_STEP / 2
                       # between samples, at most 0.45 mm: under half of the checker's 1 mm)
CONTACT_GAP = 0.0003   # m: the agent is moved to within this of the object it carries
ACTIVE = 0.03          # m: obstacles nearer than this enter a point's projection
PROJECTION_ROUNDS = 30
MAX_MOVE = 0.08         # m: no point is moved further (the shrink is at most 0.05 m; the rest: drift)
GRASP_RING_STEP = 0.005  # m: spacing of the contact points tried when the plan's grasp cannot be kept
GRASP_TRIES = 12         # of those, the nearest tried
MAX_SPLITS = 14          # halvings of a piece whose inside dips below the clearance


class _Constraints:
    """Signed clearances (minus the clearance asked of each obstacle) of a translating footprint
    against fixed boxes and the bounds, with the exact gradient of each one."""

    def __init__(self, footprint: Footprint, obstacles, bounds, clearance: float, touching=()):
        """obstacles: world boxes kept ``clearance`` away; touching: world boxes the footprint may
        touch (the object the agent grasps or has just released)."""
        rects, radii = c_space_rects(footprint, list(obstacles) + list(touching))
        n_touch = len(c_space_rects(footprint, list(touching))[1]) if touching else 0
        asked = np.full(len(radii), clearance)
        if n_touch:
            asked[len(radii) - n_touch:] = 0.0
        # The clearance asked of each box folds into its rounding radius, that of the bounds
        # into the region: one clearance field then gives the margins directly.
        self.rects, self.radii = rects, radii + asked
        x0, x1, y0, y1 = footprint.extents()
        self.region = (bounds.x_min - x0 + clearance, bounds.x_max - x1 - clearance,
                       bounds.y_min - y0 + clearance, bounds.y_max - y1 - clearance)
        self.field = ClearanceField(self.rects, self.radii, self.region)
        self._c, self._s = np.cos(rects[:, 2]), np.sin(rects[:, 2])

    def margin(self, points) -> np.ndarray:
        """Clearance minus the asked clearance at ``(N, 2)`` points."""
        return self.field.clearance_batch(points)

    def linearised(self, p) -> tuple[np.ndarray, np.ndarray]:
        """Values ``(K,)`` and unit gradients ``(K, 2)`` of the constraints within ACTIVE of p."""
        x, y = float(p[0]), float(p[1])
        x0, x1, y0, y1 = self.region
        vals = [x - x0, x1 - x, y - y0, y1 - y]
        grads = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]
        if len(self.rects):
            r = self.rects
            dx, dy = x - r[:, 0], y - r[:, 1]
            lx, ly = self._c * dx + self._s * dy, -self._s * dx + self._c * dy
            sgx, sgy = np.where(lx >= 0, 1.0, -1.0), np.where(ly >= 0, 1.0, -1.0)
            qx, qy = np.abs(lx) - r[:, 3] / 2, np.abs(ly) - r[:, 4] / 2
            ox, oy = np.maximum(qx, 0.0), np.maximum(qy, 0.0)
            out = np.hypot(ox, oy)
            d = out + np.minimum(np.maximum(qx, qy), 0.0) - self.radii
            inside = out <= 0.0
            on_x = qx > qy
            gx = np.where(inside, np.where(on_x, sgx, 0.0), ox * sgx / np.where(inside, 1.0, out))
            gy = np.where(inside, np.where(on_x, 0.0, sgy), oy * sgy / np.where(inside, 1.0, out))
            wx, wy = self._c * gx - self._s * gy, self._s * gx + self._c * gy
            vals.extend(d.tolist())
            grads.extend(zip(wx.tolist(), wy.tolist()))
        vals = np.asarray(vals)
        grads = np.asarray(grads, dtype=float)
        near = vals < ACTIVE
        return vals[near], grads[near]


def _smallest_step(values: np.ndarray, grads: np.ndarray, extra=()) -> Optional[np.ndarray]:
    """The shortest v with ``values + grads @ v >= 0`` (and each ``(g, b)`` of ``extra``:
    ``g @ v >= b``), by enumerating the active sets of a 2-D problem (none, one, two
    constraints); None when no candidate satisfies them all."""
    g = np.vstack([grads] + [np.asarray(e[0], dtype=float).reshape(1, 2) for e in extra]) if extra else grads
    b = np.concatenate([-values, [e[1] for e in extra]]) if extra else -values
    if len(b) == 0 or np.all(b <= 0.0):
        return np.zeros(2)
    candidates = []
    norms = np.einsum("ij,ij->i", g, g)
    for k in range(len(b)):
        if b[k] > 0.0 and norms[k] > 0.0:
            candidates.append(g[k] * (b[k] / norms[k]))
    for k in range(len(b)):
        for m in range(k + 1, len(b)):
            det = g[k, 0] * g[m, 1] - g[k, 1] * g[m, 0]
            if abs(det) < 1e-9:
                continue
            candidates.append(np.array([(b[k] * g[m, 1] - b[m] * g[k, 1]) / det,
                                        (g[k, 0] * b[m] - g[m, 0] * b[k]) / det]))
    best = None
    for v in candidates:
        if np.all(g @ v >= b - 1e-12) and (best is None or v @ v < best @ best):
            best = v
    return best


def _project(cons: _Constraints, p) -> Optional[np.ndarray]:
    """p moved by the least displacement onto the footprint's free space (None: none within
    MAX_MOVE)."""
    p = np.asarray(p, dtype=float)
    q = p.copy()
    for _ in range(PROJECTION_ROUNDS):
        vals, grads = cons.linearised(q)
        if len(vals) == 0 or vals.min() >= -1e-10:
            return q
        v = _smallest_step(vals, grads)
        if v is None:
            # The linearised distance to a convex corner under-estimates it, which can make the
            # step problem infeasible near a corner although the true one is not: step out of
            # the most violated obstacle alone, then linearise again.
            k = int(np.argmin(vals))
            v = -vals[k] * grads[k]
        q = q + v
        if np.hypot(*(q - p)) > MAX_MOVE:
            return None
    vals, _ = cons.linearised(q)
    return q if len(vals) == 0 or vals.min() >= -1e-9 else None


def _repair_path(cons: _Constraints, path, what: str) -> np.ndarray:
    """The points of ``path`` (ends kept: the caller has placed them) moved onto the free space,
    its straight pieces verified exactly and split where they dip into an obstacle."""
    path = np.ascontiguousarray(path, dtype=float).reshape(-1, 2)
    if len(path) < 2:
        return path
    for end in (path[0], path[-1]):
        if cons.margin(end[None, :])[0] < -VERIFY_SLACK:
            raise _Unrepairable(f"{what}: an end at ({end[0]:.3f}, {end[1]:.3f}) is in collision")
    pts = densify(path, REPAIR_STEP)
    # Keep the path's own points and the repaired ones; points added on straight pieces that
    # needed no repair would only lengthen the plan.
    keep = np.zeros(len(pts), dtype=bool)
    keep[[0, -1]] = True
    keep[np.flatnonzero(np.isin(pts.view([("x", float), ("y", float)]).ravel(),
                                path.view([("x", float), ("y", float)]).ravel()))] = True
    bad = np.flatnonzero(cons.margin(pts[1:-1]) < 0.0) + 1 if len(pts) > 2 else np.zeros(0, dtype=int)
    for k in bad:
        q = _project(cons, pts[k])
        if q is None:
            x, y = pts[k]
            raise _Unrepairable(f"{what}: no free place for the real agent near ({x:.3f}, {y:.3f})")
        pts[k] = q
        keep[k] = True
    pts = pts[keep]
    out = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        _verified_piece(cons, a, b, out, what, 0)
    return np.asarray(out)


def _verified_piece(cons: _Constraints, a, b, out: list, what: str, depth: int) -> None:
    n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / VERIFY_STEP)))
    f = np.arange(n + 1)[:, None] / n
    if cons.margin(a + f * (b - a)).min() >= -VERIFY_SLACK:
        out.append(b)
        return
    if depth >= MAX_SPLITS:
        raise _Unrepairable(f"{what}: the piece from ({a[0]:.3f}, {a[1]:.3f}) to ({b[0]:.3f}, {b[1]:.3f}) "
                            f"cannot be kept out of the obstacles")
    m = _project(cons, 0.5 * (a + b))
    if m is None:
        raise _Unrepairable(f"{what}: no free place for the real agent near ({(a[0] + b[0]) / 2:.3f}, "
                            f"{(a[1] + b[1]) / 2:.3f})")
    _verified_piece(cons, a, m, out, what, depth + 1)
    _verified_piece(cons, m, b, out, what, depth + 1)


class _Unrepairable(Exception):
    pass


def _runs(plan: Plan) -> list[tuple[str, int, int]]:
    """(carried id, first, last) of the maximal runs of points with one grasp state."""
    runs, start = [], 0
    for i in range(1, len(plan.carried) + 1):
        if i == len(plan.carried) or plan.carried[i] != plan.carried[start]:
            runs.append((plan.carried[start], start, i - 1))
            start = i
    return runs


def repair(scene: Scene, plan: Plan, clearance: float = 0.0, check: Optional[Callable[[], None]] = None) -> Plan:
    """``plan`` (made for a smaller agent, same walls and objects) repaired for ``scene``'s
    agent, keeping ``clearance`` (less ``VERIFY_SLACK``) from walls, bounds and resting objects;
    raises ``NoSolutionError`` when some part of it cannot be repaired. ``check`` is called
    before each stretch (the request's time limit and cancel: a long plan takes seconds)."""
    try:
        return _repair(scene, plan, clearance, check or (lambda: None))
    except _Unrepairable as exc:
        raise NoSolutionError(f"the plan made with a smaller agent cannot be repaired for the real one: {exc}",
                              phase="manipulation", cause="contact_repair") from None


def _repair(scene: Scene, plan: Plan, clearance: float, check: Callable[[], None]) -> Plan:
    r = scene.agent.radius
    walls = scene.wall_boxes()
    bodies = {o.id: o for o in scene.objects}
    rest = {o.id: np.array([o.pose.x, o.pose.y]) for o in scene.objects}
    # Where each object really rests minus where the plan has it: a carry's end is repaired
    # like any other point, so the object may be placed a little off, and its next carry starts
    # from there.
    drift = {o.id: np.zeros(2) for o in scene.objects}

    def boxes_at(oid: str, xy) -> list:
        body = bodies[oid]
        return body.world_boxes(Pose2D(float(xy[0]), float(xy[1]), body.pose.yaw))

    def resting(state: dict, excluding=()) -> list:
        return [b for oid, xy in state.items() if oid not in excluding for b in boxes_at(oid, xy)]

    agent_fp = Footprint.disc(r)
    runs = _runs(plan)
    builder = TrajectoryBuilder((float(plan.agent[0][0]), float(plan.agent[0][1])))
    steps = iter(plan.steps)
    prev_end, released = np.array(plan.agent[0], dtype=float), ""
    grasp_at: Optional[np.ndarray] = None   # the next carry's first agent point
    for k, (oid, i0, i1) in enumerate(runs):
        check()
        if not oid:
            nxt = runs[k + 1] if k + 1 < len(runs) else None
            touching = tuple(t for t in (released, nxt[0] if nxt else "") if t)
            cons = _Constraints(agent_fp, walls + resting(rest, touching), scene.bounds, clearance,
                                touching=resting({t: rest[t] for t in touching}))
            if nxt is not None:
                n_oid = nxt[0]
                grasp_cons = _Constraints(agent_fp, walls + resting(rest, (n_oid,)), scene.bounds, clearance)
                obj_boxes = boxes_at(n_oid, rest[n_oid])
                for a0 in _grasp_candidates(grasp_cons, plan.agent[nxt[1]], drift[n_oid], obj_boxes, r):
                    grasp_at = _grasp_point(grasp_cons, a0, obj_boxes, r)
                    if grasp_at is not None:
                        break
                else:
                    x, y = plan.agent[nxt[1]]
                    raise _Unrepairable(f"the grasp of '{n_oid}' near ({x:.3f}, {y:.3f}): the real agent cannot "
                                        f"touch it there and clear the walls")
                end = grasp_at
            else:   # the plan's last point: anywhere free near where the smaller agent ended
                end = _project(cons, plan.agent[i1])
                if end is None:
                    raise _Unrepairable("the plan's last point is in collision for the real agent")
            inner = np.array(plan.agent[i0 + 1:i1], dtype=float).reshape(-1, 2)
            path = _repair_path(cons, np.vstack([prev_end, inner, end]), "a motion of the agent")
            builder.move(path)
            prev_end = path[-1]
            continue
        step = next(steps)
        assert grasp_at is not None
        off = rest[oid] - grasp_at
        fp = Footprint(boxes=tuple((b[0] - grasp_at[0], b[1] - grasp_at[1], b[2], b[3], b[4])
                                   for b in boxes_at(oid, rest[oid])), discs=((0.0, 0.0, r),))
        cons = _Constraints(fp, walls + resting(rest, (oid,)), scene.bounds, clearance)
        path = _repair_carry(cons, np.array(plan.agent[i0:i1 + 1], dtype=float), grasp_at,
                             plan.offsets[i0] - off, oid)
        pick = Pose2D(float(rest[oid][0]), float(rest[oid][1]), step.pick_pose.yaw)
        builder.grasp(oid, off, step.obstacle_relocation, pick)
        builder.move(path)
        rest[oid] = path[-1] + off
        drift[oid] = rest[oid] - (plan.agent[i1] + plan.offsets[i1])
        builder.release(Pose2D(float(rest[oid][0]), float(rest[oid][1]), step.place_pose.yaw))
        prev_end, released, grasp_at = path[-1], oid, None
    goal = rest[scene.goal_object]
    if not scene.goal.contains(float(goal[0]), float(goal[1])):
        raise _Unrepairable(f"the goal object would end at ({goal[0]:.3f}, {goal[1]:.3f}), outside its goal region")
    times, agent, carried, offsets = builder.arrays()
    return Plan(scene_name=plan.scene_name, seed=plan.seed, times=times, agent=agent, carried=carried,
                offsets=offsets, steps=list(builder.steps), statistics=plan.statistics,
                reference_pick_and_place_count=plan.reference_pick_and_place_count,
                planning_time=plan.planning_time, goal_object=plan.goal_object)


def _repair_carry(cons: _Constraints, planned: np.ndarray, grasp_at, to_planned_place, oid: str) -> np.ndarray:
    """A carry's agent path: the plan's, translated from where it now starts (``grasp_at``)
    towards one of three ends, then repaired: the translation that puts the object at its planned
    place (``to_planned_place``; drift then never accumulates over many carries), none (the
    agent's planned release point), or the start's all along."""
    t0 = grasp_at - planned[0]
    run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(planned, axis=0).T))])
    f = (run / run[-1] if run[-1] > 0 else np.zeros(len(run)))[:, None]
    failure = None
    for t1 in (to_planned_place, np.zeros(2), t0):
        pts = planned + t0 + f * (t1 - t0)
        pts[0] = grasp_at
        end = _project(cons, pts[-1])
        if end is None:
            failure = _Unrepairable(f"no free place to release '{oid}' near ({pts[-1][0]:.3f}, {pts[-1][1]:.3f}) "
                                    f"(the agent's planned release point)")
            continue
        log.debug("carry of %s from %s: end %s moved by %s", oid, grasp_at, pts[-1], end - pts[-1])
        pts[-1] = end
        try:
            return _repair_path(cons, pts, f"a carry of '{oid}'")
        except _Unrepairable as exc:
            failure = exc
    assert failure is not None
    raise failure


def _grasp_candidates(cons: _Constraints, planned, drift, obj_boxes, r: float):
    """Starting points for ``_grasp_point``: where the plan grasps relative to the object (which
    may have drifted), where it grasps in the world, then the nearest of the points touching the
    object that (nearly) clear the walls, nearest first."""
    yield planned + drift
    yield planned
    ring = grown_boundary_points(obj_boxes, r + CONTACT_GAP / 2, GRASP_RING_STEP)
    ring = ring[cons.margin(ring) >= -ACTIVE]
    order = np.argsort(np.hypot(*(ring - (planned + drift)).T))
    yield from ring[order[:GRASP_TRIES]]


def _grasp_point(cons: _Constraints, a0, obj_boxes, r: float) -> Optional[np.ndarray]:
    """A point near ``a0`` where the agent touches the object (within CONTACT_GAP, not inside)
    and clears the walls and the other objects (``cons``); None when none is found."""
    p = np.asarray(a0, dtype=float).copy()

    def contact(q):
        d = disc_body_signed_distance(float(q[0]), float(q[1]), r, obj_boxes)
        h = 1e-7
        g = np.array([disc_body_signed_distance(float(q[0]) + h, float(q[1]), r, obj_boxes)
                      - disc_body_signed_distance(float(q[0]) - h, float(q[1]), r, obj_boxes),
                      disc_body_signed_distance(float(q[0]), float(q[1]) + h, r, obj_boxes)
                      - disc_body_signed_distance(float(q[0]), float(q[1]) - h, r, obj_boxes)]) / (2 * h)
        n = float(np.hypot(*g))
        return d, (g / n if n > 0 else np.array([1.0, 0.0]))

    for _ in range(PROJECTION_ROUNDS):
        d, g = contact(p)
        vals, grads = cons.linearised(p)
        walls_ok = len(vals) == 0 or vals.min() >= -1e-10
        if walls_ok and 0.0 <= d <= CONTACT_GAP:
            return p
        # Touch: d + g.v >= 0 and d + g.v <= CONTACT_GAP / 2 (aim inside the band).
        v = _smallest_step(vals, grads, extra=[(g, -d), (-g, d - CONTACT_GAP / 2)])
        if v is None:   # as in _project: one constraint at a time
            if not 0.0 <= d <= CONTACT_GAP:
                v = (CONTACT_GAP / 2 - d) * g
            else:
                k = int(np.argmin(vals))
                v = -vals[k] * grads[k]
        p = p + v
    d, _ = contact(p)
    if -1e-9 <= d <= CONTACT_GAP and cons.margin(p[None, :])[0] >= -1e-9:
        return p
    return None

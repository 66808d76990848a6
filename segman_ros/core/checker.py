"""An independent checker of finished plans.

It shares no code with the planner's collision model (``geometry.py`` is not imported): distances
come from python-fcl (the agent as an ``fcl.Sphere``, every box as an ``fcl.Box`` tall in z, all
centred at z = 0, so the 3-D distances equal the planar ones). It walks the trajectory at
``options.check_resolution`` and reports every rule that is broken:

* times strictly increase; the trajectory starts at the agent's start and ends holding nothing;
* no penetration beyond ``options.check_tolerance``: agent vs walls and objects, the carried
  object vs walls and the other objects; agent and objects inside the bounds;
* an object moves only while carried: its offset to the agent stays the same, the agent touches it,
  and a grasp or release happens without the agent moving and without the object jumping;
* the goal object ends in the goal region (with the required heading, if the goal has one); the
  pick-and-place steps match the trajectory.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from .options import PlannerOptions
from .plan import Plan
from .scene import Scene

try:
    import fcl
except ImportError:  # pragma: no cover - depends on the install
    fcl = None

Z_WALL = 2.0    # box heights in z: tall enough that separating along z is never the shortest way
Z_OBJECT = 1.0
MAX_LISTED = 50


@dataclasses.dataclass
class Violation:
    kind: str       # "time", "start", "penetration", "bounds", "grasp", "contact", "jump", "goal", "steps"
    index: int      # trajectory point (the segment starting there for motions); -1: the whole plan
    message: str


@dataclasses.dataclass
class CheckReport:
    violations: list[Violation]
    samples: int = 0
    max_penetration: float = 0.0   # m, over every pair checked (0 when nothing touches)
    truncated: int = 0             # violations beyond the MAX_LISTED that are listed

    @property
    def ok(self) -> bool:
        return not self.violations

    def summary(self) -> str:
        if self.ok:
            return f"plan OK ({self.samples} samples, max penetration {self.max_penetration * 1000:.2f} mm)"
        more = f" (+{self.truncated} more)" if self.truncated else ""
        return (f"{len(self.violations)}{more} violation(s); first: "
                f"[{self.violations[0].kind}] at {self.violations[0].index}: {self.violations[0].message}")


class _Body:
    """One rigid body as fcl boxes, with a bounding circle for cheap pruning."""

    def __init__(self, body_id: str, boxes_local, pose_xy, z: float):
        self.id = body_id
        self.parts = []
        self.shapes = []   # (offset x, offset y, yaw, sx, sy) of each part, for the exact fallback
        self._corner_offsets = []
        for ox, oy, yaw, sx, sy in boxes_local:
            self.shapes.append((ox, oy, yaw, sx, sy))
            c, s = math.cos(yaw), math.sin(yaw)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            obj = fcl.CollisionObject(fcl.Box(sx, sy, z), fcl.Transform(rot, np.zeros(3)))
            self.parts.append((obj, np.array([ox, oy])))
            for kx, ky in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
                self._corner_offsets.append((ox + c * kx * sx / 2 - s * ky * sy / 2,
                                             oy + s * kx * sx / 2 + c * ky * sy / 2))
        self._corner_offsets = np.array(self._corner_offsets)
        self.radius = max(math.hypot(ox, oy) + math.hypot(sx, sy) / 2 for ox, oy, _, sx, sy in boxes_local)
        self.pos = np.array(pose_xy, dtype=float)
        self.place(self.pos)

    def place(self, xy) -> None:
        self.pos = np.asarray(xy, dtype=float)
        for obj, off in self.parts:
            obj.setTranslation(np.array([self.pos[0] + off[0], self.pos[1] + off[1], 0.0]))

    def corners(self) -> np.ndarray:
        return self.pos + self._corner_offsets

    def world_shapes(self):
        return [(self.pos[0] + ox, self.pos[1] + oy, yaw, sx, sy) for ox, oy, yaw, sx, sy in self.shapes]


# Exact planar formulas, used wherever fcl reports contact or overlap: fcl's signed distance is
# unreliable at exact contact (a sphere touching a box face was reported 0.51 m deep) and can
# abort the process there, so the checker asks fcl for unsigned distances only.

def _disc_box(px: float, py: float, r: float, box) -> float:
    cx, cy, yaw, sx, sy = box
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = c * (px - cx) + s * (py - cy), -s * (px - cx) + c * (py - cy)
    ex, ey = abs(u) - sx / 2, abs(v) - sy / 2
    return math.hypot(max(ex, 0.0), max(ey, 0.0)) + min(max(ex, ey), 0.0) - r


def _discs_walls(pts: np.ndarray, r: float, parts: np.ndarray, wall_of_part: np.ndarray, n_walls: int) -> np.ndarray:
    """``_disc_box`` of discs at ``pts`` (M, 2) against every part (K, 5), the least per wall: (M, n_walls)."""
    c, s = np.cos(parts[:, 2]), np.sin(parts[:, 2])
    dx, dy = pts[:, :1] - parts[:, 0], pts[:, 1:] - parts[:, 1]
    ex = np.abs(c * dx + s * dy) - parts[:, 3] / 2
    ey = np.abs(-s * dx + c * dy) - parts[:, 4] / 2
    d = np.hypot(np.maximum(ex, 0.0), np.maximum(ey, 0.0)) + np.minimum(np.maximum(ex, ey), 0.0) - r
    out = np.full((len(pts), n_walls), np.inf)
    np.minimum.at(out, (slice(None), wall_of_part), d)
    return out


def _corners(box) -> np.ndarray:
    cx, cy, yaw, sx, sy = box
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([(cx + c * u - s * v, cy + s * u + c * v)
                     for u, v in ((sx / 2, sy / 2), (-sx / 2, sy / 2), (-sx / 2, -sy / 2), (sx / 2, -sy / 2))])


def _box_box(a, b) -> float:
    """Apart: nearest corner-to-box distance; overlapping: minus the smallest push apart along
    the four edge normals."""
    ca, cb = _corners(a), _corners(b)
    depth = math.inf
    for yaw in (a[2], b[2]):
        for n in ((math.cos(yaw), math.sin(yaw)), (-math.sin(yaw), math.cos(yaw))):
            pa, pb = ca @ n, cb @ n
            depth = min(depth, pa.max() - pb.min(), pb.max() - pa.min())
    if depth > 0.0:
        return -depth
    return min(min(_disc_box(x, y, 0.0, b) for x, y in ca), min(_disc_box(x, y, 0.0, a) for x, y in cb))


def _local_boxes(body):
    """(offset x, offset y, yaw, sx, sy) of each box relative to the body's origin, yaw absolute."""
    c, s = math.cos(body.pose.yaw), math.sin(body.pose.yaw)
    out = []
    for b in body.boxes:
        ox = c * b.offset.x - s * b.offset.y
        oy = s * b.offset.x + c * b.offset.y
        out.append((ox, oy, body.pose.yaw + b.offset.yaw, b.size_x, b.size_y))
    return out


def check_plan(scene: Scene, plan: Plan, options: Optional[PlannerOptions] = None) -> CheckReport:
    """Check ``plan`` against ``scene`` (the configuration it was planned from)."""
    if fcl is None:  # pragma: no cover
        raise RuntimeError("the plan checker needs python-fcl")
    options = options or PlannerOptions()
    res, tol = options.check_resolution, options.check_tolerance
    report = CheckReport([])

    def add(kind: str, index: int, message: str) -> None:
        if len(report.violations) < MAX_LISTED:
            report.violations.append(Violation(kind, int(index), message))
        else:
            report.truncated += 1

    n = len(plan.times)
    agent, times, carried, offsets = plan.agent, plan.times, plan.carried, plan.offsets
    if n == 0 or agent.shape != (n, 2) or offsets.shape != (n, 2) or len(carried) != n:
        add("steps", -1, "trajectory arrays are empty or of different lengths")
        return report
    if not np.all(np.isfinite(agent)) or not np.all(np.isfinite(times)) or not np.all(np.isfinite(offsets)):
        add("time", -1, "non-finite values in the trajectory")
        return report
    bad = np.flatnonzero(np.diff(times) <= 0.0)
    for i in bad[:5]:
        add("time", int(i), f"time does not increase ({times[i]:.6f} -> {times[i + 1]:.6f})")
    start = np.array([scene.agent.pose.x, scene.agent.pose.y])
    if math.hypot(*(agent[0] - start)) > tol:
        add("start", 0, f"trajectory starts at {tuple(np.round(agent[0], 4))}, the agent is at {tuple(start)}")
    if carried[-1]:
        add("grasp", n - 1, f"the plan ends still holding '{carried[-1]}'")

    r = scene.agent.radius
    sphere = fcl.CollisionObject(fcl.Sphere(r), fcl.Transform())
    # Unsigned distances only: fcl's signed distance (libccd's EPA, whatever solver is asked for)
    # aborts the whole process on some exactly touching sphere-box pairs ("The origin is outside
    # of the polytope", an uncaught std::logic_error). Contact and overlap (fcl says 0 or -1) are
    # measured by this module's own exact planar formulas instead.
    req = fcl.DistanceRequest(enable_signed_distance=False)
    walls = [_Body(w.id, _local_boxes(w), (w.pose.x, w.pose.y), Z_WALL) for w in scene.walls]
    objects = {o.id: _Body(o.id, _local_boxes(o), (o.pose.x, o.pose.y), Z_OBJECT) for o in scene.objects}
    b = scene.bounds
    wall_xy = np.array([w.pos for w in walls], dtype=float).reshape(-1, 2)
    wall_parts = np.array([box for w in walls for box in w.world_shapes()], dtype=float).reshape(-1, 5)
    wall_of_part = np.array([k for k, w in enumerate(walls) for _ in w.shapes], dtype=int)
    wall_r = np.array([w.radius for w in walls], dtype=float)
    obj_r = np.array([o.radius for o in objects.values()], dtype=float)
    wall_lo = np.array([np.min([_corners(box) for box in w.world_shapes()], axis=(0, 1)) for w in walls]).reshape(-1, 2)
    wall_hi = np.array([np.max([_corners(box) for box in w.world_shapes()], axis=(0, 1)) for w in walls]).reshape(-1, 2)

    def dist(a_obj, body: _Body) -> float:
        d = min(fcl.distance(a_obj, part, req, fcl.DistanceResult()) for part, _ in body.parts)
        if d <= tol:
            t = a_obj.getTranslation()
            d = min(_disc_box(t[0], t[1], r, box) for box in body.world_shapes())
        return d

    def body_dist(x: _Body, y: _Body) -> float:
        d = min(fcl.distance(p, q, req, fcl.DistanceResult()) for p, _ in x.parts for q, _ in y.parts)
        if d <= tol:
            d = min(_box_box(a, c) for a in x.world_shapes() for c in y.world_shapes())
        return d

    def inside_bounds(pts: np.ndarray) -> bool:
        return bool(pts[:, 0].min() >= b.x_min - tol and pts[:, 0].max() <= b.x_max + tol
                    and pts[:, 1].min() >= b.y_min - tol and pts[:, 1].max() <= b.y_max + tol)

    seg_reported: set[tuple[str, int]] = set()

    def once(kind: str, i: int, message: str) -> None:
        # One report per kind and segment keeps a long bad segment from flooding the list.
        if (kind, i) not in seg_reported:
            seg_reported.add((kind, i))
            add(kind, i, message)

    def overlap(d: float, i: int, what: str) -> None:
        """Record a signed distance ``d`` between ``what`` (a pair): report it past the tolerance."""
        if d < -tol:
            once("penetration", i, f"{what} penetrate by {-d * 1000:.2f} mm")
        if d < 0.0:
            report.max_penetration = max(report.max_penetration, -d)

    # Every segment's samples, and the walls near each of them: the walls stand still, so all at
    # once (the values are those of the same test segment by segment).
    steps = np.hypot(*np.diff(agent, axis=0).T)
    ks = [max(1, int(math.ceil(float(length) / res))) for length in steps]
    starts = np.zeros(n, dtype=int)
    if n > 1:
        starts[1:] = np.cumsum([k + (1 if i == 0 else 0) for i, k in enumerate(ks)])
    all_pts = np.zeros((0, 2))
    if n > 1:
        seg = np.concatenate([np.full(k + (1 if i == 0 else 0), i) for i, k in enumerate(ks)])
        frac = np.concatenate([np.arange(0 if i == 0 else 1, k + 1) / k for i, k in enumerate(ks)])
        all_pts = agent[seg] + frac[:, None] * (agent[seg + 1] - agent[seg])
    all_near = np.hypot(all_pts[:, :1] - wall_xy[:, 0], all_pts[:, 1:] - wall_xy[:, 1]) - wall_r - r <= tol
    rows = np.flatnonzero(all_near.any(axis=1))
    if len(rows):
        # Of those, the walls the disc comes within the tolerance of by the exact planar formula:
        # farther, nothing could be reported (fcl's distance would exceed it too).
        all_near[rows] &= _discs_walls(all_pts[rows], r, wall_parts, wall_of_part, len(walls)) <= tol
    all_walls = [np.flatnonzero(row) if hit else () for row, hit in zip(all_near, all_near.any(axis=1))]

    for i in range(n - 1):
        a0, a1 = agent[i], agent[i + 1]
        c0, c1 = carried[i], carried[i + 1]
        # Grasp-state rules at the transition.
        if c0 != c1:
            if math.hypot(*(a1 - a0)) > tol:
                add("grasp", i, f"the agent moves {math.hypot(*(a1 - a0)) * 1000:.1f} mm while "
                                f"{'grasping' if c1 else 'releasing'}")
            if c0 and c1:
                add("grasp", i, f"switches from '{c0}' to '{c1}' without a release")
            if c1:
                if c1 not in objects:
                    add("grasp", i, f"grasps unknown object '{c1}'")
                    continue
                where = a1 + offsets[i + 1]
                jump = math.hypot(*(where - objects[c1].pos))
                if jump > tol:
                    add("jump", i + 1, f"'{c1}' would jump {jump * 1000:.1f} mm when grasped")
        moving = c0 if (c0 and c0 == c1) else ""
        if moving:
            if moving not in objects:
                add("grasp", i, f"carries unknown object '{moving}'")
                continue
            if math.hypot(*(offsets[i + 1] - offsets[i])) > 1e-9:
                add("jump", i, f"'{moving}' changes its offset to the agent while carried")
        # This segment's samples (its start was the previous segment's end) and their near walls.
        pts = all_pts[starts[i]:starts[i + 1]]
        agent_walls = all_walls[starts[i]:starts[i + 1]]
        if moving:
            held = pts + offsets[i]
            near_held = (np.hypot(held[:, :1] - wall_xy[:, 0], held[:, 1:] - wall_xy[:, 1]) - wall_r
                         - objects[moving].radius <= tol)
            # The carried body inside the bounds at each sample (its corners, all at once).
            corners = held[:, None, :] + objects[moving]._corner_offsets[None, :, :]
            lo, hi = corners.min(axis=1), corners.max(axis=1)
            # Walls whose bounding box is farther than the tolerance from the carried body's are
            # farther from the body itself: nothing could be reported of them.
            gap = tol + 1e-9
            near_held &= ~((wall_lo[:, 0] - hi[:, :1] > gap) | (lo[:, :1] - wall_hi[:, 0] > gap)
                           | (wall_lo[:, 1] - hi[:, 1:] > gap) | (lo[:, 1:] - wall_hi[:, 1] > gap))
            held_walls = [np.flatnonzero(row) if hit else () for row, hit in zip(near_held, near_held.any(axis=1))]
            held_inside = ((lo[:, 0] >= b.x_min - tol) & (hi[:, 0] <= b.x_max + tol)
                           & (lo[:, 1] >= b.y_min - tol) & (hi[:, 1] <= b.y_max + tol))
        # The objects that may be near each sample (the test below, for all samples at once, with
        # a margin: only those it surely leaves out are skipped), and the samples at which nothing
        # can be reported (inside the bounds, nothing near, nothing carried), skipped whole.
        obj_xy = np.array([o.pos for o in objects.values()], dtype=float).reshape(-1, 2)
        near_obj = np.hypot(pts[:, :1] - obj_xy[:, 0], pts[:, 1:] - obj_xy[:, 1]) - obj_r - r <= max(tol, 0.01) + 1e-9
        quiet = None
        if not moving:
            inside = ((b.x_min + r - tol <= pts[:, 0]) & (pts[:, 0] <= b.x_max - r + tol)
                      & (b.y_min + r - tol <= pts[:, 1]) & (pts[:, 1] <= b.y_max - r + tol))
            quiet = inside & ~near_obj.any(axis=1) & np.array([len(w) == 0 for w in agent_walls], dtype=bool)
        held_d = None   # the agent's distance to the carried object: a rigid carry keeps it
        for jj, p in enumerate(pts):
            report.samples += 1
            if quiet is not None and quiet[jj]:
                continue
            sphere.setTranslation(np.array([p[0], p[1], 0.0]))
            if not (b.x_min + r - tol <= p[0] <= b.x_max - r + tol and b.y_min + r - tol <= p[1] <= b.y_max - r + tol):
                once("bounds", i, f"the agent leaves the bounds at {tuple(np.round(p, 4))}")
            for w_index in agent_walls[jj]:
                w = walls[w_index]
                overlap(dist(sphere, w), i, f"agent and wall '{w.id}'")
            if moving:
                objects[moving].place(p + offsets[i])
            for k, (oid, body) in enumerate(objects.items()):
                if oid == moving:
                    if held_d is None:
                        far = math.hypot(*(p - body.pos)) - body.radius - r > max(tol, 0.01)
                        held_d = math.inf if far else dist(sphere, body)
                    if held_d == math.inf:
                        once("contact", i, f"the agent lets go of '{oid}' while carrying it")
                        continue
                    if held_d > tol:
                        once("contact", i, f"the agent is {held_d * 1000:.2f} mm away from '{oid}' while carrying it")
                    overlap(held_d, i, f"agent and carried '{oid}'")
                    continue
                if not near_obj[jj, k] or math.hypot(*(p - body.pos)) - body.radius - r > max(tol, 0.01):
                    continue
                overlap(dist(sphere, body), i, f"agent and '{oid}'")
            if moving:
                mb = objects[moving]
                if not held_inside[jj]:
                    once("bounds", i, f"'{moving}' leaves the bounds")
                for w_index in held_walls[jj]:
                    w = walls[w_index]
                    overlap(body_dist(mb, w), i, f"'{moving}' and wall '{w.id}'")
                for oid, body in objects.items():
                    if oid == moving or math.hypot(*(mb.pos - body.pos)) - body.radius - mb.radius > tol:
                        continue
                    overlap(body_dist(mb, body), i, f"'{moving}' and '{oid}'")
    # Objects where they were left.
    for oid, body in objects.items():
        if not inside_bounds(body.corners()):
            add("bounds", -1, f"'{oid}' ends outside the bounds")
    goal_body = objects.get(scene.goal_object)
    if goal_body is None or not scene.goal.contains(*goal_body.pos, tolerance=tol):
        pos = None if goal_body is None else tuple(np.round(goal_body.pos, 4))
        add("goal", -1, f"goal object '{scene.goal_object}' ends at {pos}, outside the goal region")
    # Carries translate (offsets are 2-D), so the goal object ends with the heading it started with.
    start_yaw = next((o.pose.yaw for o in scene.objects if o.id == scene.goal_object), None)
    if start_yaw is not None and not scene.goal.accepts_yaw(start_yaw):
        add("goal", -1, f"goal object '{scene.goal_object}' ends with heading {math.degrees(start_yaw):.1f} deg, "
                        f"{math.degrees(scene.goal.heading_error(start_yaw)):.1f} deg from the required "
                        f"{math.degrees(scene.goal.yaw):.1f} +- {math.degrees(scene.goal.yaw_tolerance):.1f}")
    _check_steps(plan, add, tol)
    return report


def _check_steps(plan: Plan, add, tol: float) -> None:
    """Each listed pick-and-place matches one grasp-release cycle of the trajectory."""
    cycles = []
    n = len(plan.carried)
    i = 0
    while i < n:
        if plan.carried[i] and (i == 0 or plan.carried[i - 1] != plan.carried[i]):
            j = i
            while j + 1 < n and plan.carried[j + 1] == plan.carried[i]:
                j += 1
            cycles.append((plan.carried[i], i, j))
            i = j + 1
        else:
            i += 1
    if len(cycles) != len(plan.steps):
        add("steps", -1, f"{len(plan.steps)} steps listed, {len(cycles)} grasp-release cycles in the trajectory")
        return
    for k, (step, (oid, g, rel)) in enumerate(zip(plan.steps, cycles)):
        if step.object_id != oid:
            add("steps", g, f"step {k} names '{step.object_id}', the trajectory carries '{oid}'")
        if not (0 <= step.first_point <= g and rel == step.last_point):
            add("steps", g, f"step {k} spans {step.first_point}..{step.last_point}, the cycle {g}..{rel}")
        pick = plan.agent[g] + plan.offsets[g]
        place = plan.agent[rel] + plan.offsets[rel]
        if math.hypot(pick[0] - step.pick_pose.x, pick[1] - step.pick_pose.y) > tol:
            add("steps", g, f"step {k} pick pose differs from the object's position when grasped")
        if math.hypot(place[0] - step.place_pose.x, place[1] - step.place_pose.y) > tol:
            add("steps", rel, f"step {k} place pose differs from the object's position when released")

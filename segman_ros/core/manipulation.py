"""Phase I: hybrid manipulation of the goal object with adaptive subgoal selection.

Each outer iteration (at most ``options.max_outer_iterations`` over the whole plan):

1. the auxiliary path: a Bi-RRT path of the goal object treated as the agent (the agent removed,
   an object smaller than the agent inflated to its size) from where the object is to the goal;
2. the pick plan: a contact configuration from the optimizer (retried from new starts), then a
   Bi-RRT path of the agent to it. No pick path: the result is ``AGENT_BLOCKED``; no auxiliary
   path: ``OBJECT_BLOCKED`` (obstacle removal, phase II, takes over from there);
3. Alg. 1 of the paper (``adaptive_subgoals``) over the path's waypoints: the first subgoal is the
   last waypoint; after ``subgoal_threshold`` consecutive feasible subgoals the step doubles; a
   failure halves it; a failure at step 1 ends the path and reports where the object got stuck.
   A subgoal is feasible when one of ``subgoal_attempts`` optimizer calls succeeds: carrying on
   with the current grasp (no new pick-and-place), a re-grasp from the contact the path direction
   suggests, then re-grasps from random contacts;
4. when the path fails, its remainder is resampled ``resample_factor`` times finer and tried
   again; then a different auxiliary path is planned (the next RRT step size, the last with a
   temporary blocker where the object got stuck); then the next outer iteration begins.

Feasible segments are executed as they are found, so every later attempt starts from where the
object got to.
"""
from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from typing import Callable, Optional

import numpy as np

from . import geometry, optimizer, rrt
from .errors import PlanningCanceled, PlanningTimeout
from .options import PlannerOptions
from .plan import Statistics, TrajectoryBuilder
from .scene import Pose2D, Scene

AGENT_BLOCKED = "agent cannot reach object"
OBJECT_BLOCKED = "object cannot reach goal"
SOLVED = "solved"
EXHAUSTED = "iteration limit"

DEBUG = bool(os.environ.get("SEGMAN_DEBUG"))
CONTACT_SPACING = 0.005   # m between candidate contacts around an object
FINE_SPACING = 0.001      # m between contacts, and between path points, where every millimetre counts
BACKOFF_EXTRA = 0.001     # m beyond twice the RRT clearance when backing off a contact
BACKOFF_TURNS = (0, 30, -30, 60, -60)  # degrees from the object's normal tried when backing off
RUN_SHARE = 0.25          # contacts' clear runs are compared in buckets of this share of the longest
REACH_FINE = 0.005        # m: cell of the finer reachability grid
REACH_CACHE = 8           # reach maps kept (by object and agent position)
REACH_MARGIN = 0.3        # m it reaches beyond the object and the agent
REFINE_STEP = 0.005       # m: runs ending in the same waypoint are compared to this
RUN_FINE = 60             # points of the path ahead (CONTACT_SPACING apart) checked one by one
CENTRE_CAP = 0.15         # m: clearance beyond which the object path is not pushed further
REACH_STEP = 0.12         # m: least RRT range of the agent's approach paths
ESCAPE_TRIES = 4          # targets tried when an outer iteration ends stuck
ESCAPE_MIN, ESCAPE_MAX = 0.05, 0.25  # m from the object's position


@dataclasses.dataclass(frozen=True)
class ProgressInfo:
    phase: str
    elapsed: float
    pick_and_places: int
    nodes_expanded: int


class Context:
    """What every planning call shares: options, the request's random generator, statistics,
    the time limit, cancellation and progress reporting."""

    def __init__(self, options: PlannerOptions, seed: int, time_limit: Optional[float] = None,
                 progress: Optional[Callable[[ProgressInfo], None]] = None,
                 cancel: Optional[Callable[[], bool]] = None):
        self.options = options
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.stats = Statistics()
        self.t0 = time.monotonic()
        self.time_limit = time_limit
        self.deadline = None if time_limit is None else self.t0 + float(time_limit)
        self.progress = progress
        self.cancel = cancel
        self.phase = ""
        self._phase_t0 = self.t0
        self.pick_and_places = 0
        self.reference_count = 0

    def elapsed(self) -> float:
        return time.monotonic() - self.t0

    def check(self) -> None:
        """Raise when the request was canceled or its time is up (called between solver calls)."""
        if self.cancel is not None and self.cancel():
            raise PlanningCanceled("planning was canceled", phase=self.phase)
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise PlanningTimeout(f"no plan within the time limit of {self.time_limit:g} s", phase=self.phase)

    def enter(self, phase: str) -> None:
        now = time.monotonic()
        if self.phase:
            self.stats.add_phase_time(self.phase, now - self._phase_t0)
        changed = phase != self.phase
        self.phase, self._phase_t0 = phase, now
        if changed and self.progress is not None:
            self.progress(ProgressInfo(phase, now - self.t0, self.pick_and_places,
                                       self.stats.search_nodes_expanded))

    def close(self) -> None:
        if self.phase:
            self.stats.add_phase_time(self.phase, time.monotonic() - self._phase_t0)
            self._phase_t0 = time.monotonic()

    def record_opt(self, res: optimizer.OptResult) -> None:
        if res.status == optimizer.STRAIGHT:
            self.stats.straight_carries += 1
            return
        self.stats.optimizer_calls += 1
        self.stats.optimizer_iterations += res.iterations
        self.stats.optimizer_seconds += res.seconds
        self.stats.optimizer_build_seconds += res.build_seconds


def _debug(msg: str) -> None:
    if DEBUG:
        print(f"[segman] {msg}", file=sys.stderr)


# ----------------------------------------------------------------------------- Alg. 1

@dataclasses.dataclass
class SubgoalOutcome:
    success: bool
    reached: list[int]          # waypoint index of every feasible subgoal, in order
    stuck: Optional[int] = None  # waypoint index where the object was when the path failed


def adaptive_subgoals(n_waypoints: int, theta: int,
                      feasible: Callable[[int, int], bool]) -> SubgoalOutcome:
    """The paper's Alg. 1 over waypoints ``0 .. n_waypoints - 1`` (the object starts at 0).

    ``feasible(p_prev, p_i)`` tries to move the object from waypoint ``p_prev`` to ``p_i`` and
    commits the motion when it succeeds.
    """
    step_max = n_waypoints - 1
    reached: list[int] = []
    if step_max <= 0:
        return SubgoalOutcome(True, reached)
    p_i = step_i = step_max
    p_prev = 0
    beta = 0
    while p_prev != step_max:
        if feasible(p_prev, p_i):
            beta += 1
            p_prev = p_i
            reached.append(p_i)
            if beta >= theta:
                step_i = min(step_i * 2, step_max)
            p_i = min(p_i + step_i, step_max)
        else:
            beta = 0
            if step_i == 1:
                return SubgoalOutcome(False, reached, stuck=p_prev)
            step_i = max(1, step_i // 2)
            p_i = min(p_prev + step_i, step_max)
    return SubgoalOutcome(True, reached)


# ----------------------------------------------------------------------------- results

@dataclasses.dataclass
class PhaseOneResult:
    kind: str                    # SOLVED, AGENT_BLOCKED, OBJECT_BLOCKED or EXHAUSTED
    scene: Scene                 # the configuration reached
    reason: str = ""


# ----------------------------------------------------------------------------- helpers

def _walls(scene: Scene) -> list:
    return [b for w in scene.walls for b in w.world_boxes()]


def _others(scene: Scene, object_id: str) -> list:
    return [b for o in scene.objects if o.id != object_id for b in o.world_boxes()]


def segment_optimizer(scene: Scene, object_id: str, options: PlannerOptions) -> optimizer.SegmentOptimizer:
    body = scene.object(object_id)
    obstacles = _walls(scene) + _others(scene, object_id)
    return optimizer.SegmentOptimizer(scene.agent.radius, body.world_boxes(), (body.pose.x, body.pose.y),
                                      obstacles, obstacles, options, scene.bounds)


def contact_ring(scene: Scene, object_id: str, spacing: float = CONTACT_SPACING) -> np.ndarray:
    """Grasp offsets (object minus agent) of every agent position touching the object, spaced
    ``spacing`` apart around it (independent of where the object is)."""
    body = scene.object(object_id)
    o = np.array([body.pose.x, body.pose.y])
    pts = geometry.grown_boundary_points(body.world_boxes(), scene.agent.radius, spacing)
    return o - pts


def _normals_away(scene: Scene, object_id: str, points) -> np.ndarray:
    """``_normal_away`` for many points at once, shape (N, 2)."""
    boxes = scene.object(object_id).world_boxes()
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    h = 1e-6
    f = lambda q: geometry.points_boxes_signed_distance(q, boxes).min(axis=1)  # noqa: E731
    g = np.column_stack([f(p + [h, 0]) - f(p - [h, 0]), f(p + [0, h]) - f(p - [0, h])])
    n = np.hypot(*g.T)[:, None]
    return np.where(n > 0, g / np.where(n > 0, n, 1.0), [1.0, 0.0])


def _straight(points: np.ndarray, tol: float = 1e-7) -> bool:
    """Whether ``points`` run forward along the straight line from the first to the last."""
    p = np.asarray(points, dtype=float)
    d = p[-1] - p[0]
    n = float(np.hypot(*d))
    if len(p) < 2 or n == 0.0:
        return False
    u = d / n
    rel = p - p[0]
    off = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
    along = rel @ u
    return bool(off.max() <= tol and np.all(np.diff(along) >= -tol))


def _densify_marked(path: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """``geometry.densify(path, step)`` and which of its points are ``path``'s own."""
    dense = geometry.densify(path, step)
    n = [max(1, int(math.ceil(float(np.hypot(*(b - a))) / step))) for a, b in zip(path[:-1], path[1:])]
    marks = np.zeros(len(dense), dtype=bool)
    marks[np.concatenate([[0], np.cumsum(n)]).astype(int)] = True
    return dense, marks


def _waypoints_between(dense: np.ndarray, marks: np.ndarray, a: int, b: Optional[int] = None) -> np.ndarray:
    """``dense[a..b]`` (b: the end) through the original waypoints only: the millimetres decide
    where a carry ends; the optimizer and the contact scores need only the waypoints."""
    b = len(dense) - 1 if b is None else b
    keep = marks[a:b + 1].copy()
    keep[0] = keep[-1] = True
    return dense[a:b + 1][keep]


def _head(path: np.ndarray, length: float) -> np.ndarray:
    """The start of the polyline ``path`` up to the first point ``length`` or more along it."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    return path[:int(np.searchsorted(s, length)) + 1]


def _nearest_object(scene: Scene, point) -> str:
    """The movable object nearest to ``point``: the one a released agent touches (after obstacle
    removal that need not be the goal object)."""
    return min(scene.objects, key=lambda b: geometry.disc_body_signed_distance(
        float(point[0]), float(point[1]), 0.0, b.world_boxes())).id


def _normal_away(scene: Scene, object_id: str, point) -> np.ndarray:
    """Unit vector pointing from the object's nearest boundary point to ``point``."""
    boxes = scene.object(object_id).world_boxes()
    p = np.asarray(point, dtype=float)
    h = 1e-6
    f = lambda q: min(geometry.point_box_signed_distance(q[0], q[1], b) for b in boxes)  # noqa: E731
    g = np.array([f(p + [h, 0]) - f(p - [h, 0]), f(p + [0, h]) - f(p - [0, h])])
    n = np.hypot(*g)
    return g / n if n > 0 else np.array([1.0, 0.0])


# ----------------------------------------------------------------------------- phase I

class PhaseOne:
    """Moves the goal object of ``scene`` to its goal; resumable after obstacle removal."""

    def __init__(self, ctx: Context, builder: TrajectoryBuilder):
        self.ctx = ctx
        self.opts = ctx.options
        self.builder = builder
        self.pending: Optional[tuple[np.ndarray, np.ndarray]] = None  # (path to contact, delta)
        self.delta: Optional[np.ndarray] = None   # grasp offset while holding

    # -------------------------------------------------------------- top level
    def run(self, scene: Scene) -> PhaseOneResult:
        ctx, opts = self.ctx, self.opts
        oid = scene.goal_object
        self.scene = scene
        self.pending = None
        self._ring = contact_ring(scene, oid)
        self._ring_fine = None
        self._reach_cache: dict = {}   # (object, agent start) -> [coarse map, fine map or its arguments]
        while ctx.stats.outer_iterations < opts.max_outer_iterations:
            ctx.check()
            ctx.stats.outer_iterations += 1
            ctx.reference_count += 1
            if self._at_goal():
                break
            ctx.enter("object_path")
            path = self._object_path(opts.rrt_step_sizes[0], blocker=None)
            ctx.enter("pick")
            if not self._holding() and not self._plan_pick(path):
                return PhaseOneResult(AGENT_BLOCKED, self._release_all(), f"no path of the agent to '{oid}'")
            if path is None:
                return PhaseOneResult(OBJECT_BLOCKED, self._release_all(), f"no path of '{oid}' to the goal")
            ctx.enter("manipulation")
            stuck = None
            for level, step in enumerate(opts.rrt_step_sizes):
                if level > 0:
                    ctx.enter("object_path")
                    blocker = stuck if level == len(opts.rrt_step_sizes) - 1 and level > 0 else None
                    path = self._object_path(step, blocker=blocker)
                    ctx.enter("manipulation")
                    if path is None:
                        continue
                    if not self._holding() and self.pending is None and not self._plan_pick(path):
                        return PhaseOneResult(AGENT_BLOCKED, self._release_all(),
                                              f"no path of the agent to '{oid}'")
                done, stuck = self._follow(path)
                if done:
                    break
                # Resample what is left of the path finer and try once more.
                rest = self._remaining(path)
                done, stuck2 = self._follow(rrt.resample(rest, opts.path_resolution / opts.resample_factor))
                stuck = stuck2 if stuck2 is not None else stuck
                if done:
                    break
            if self._at_goal():
                break
            # Stuck: move the object a little elsewhere so the next iteration starts afresh
            # (the configuration may be a dead end for every route from here).
            ctx.enter("manipulation")
            self._escape(stuck)
        if not self._at_goal():
            self._release_all()
            return PhaseOneResult(EXHAUSTED, self.scene,
                                  f"goal not reached in {opts.max_outer_iterations} outer iterations")
        return PhaseOneResult(SOLVED, self._release_all())

    # -------------------------------------------------------------- state
    def _object_pos(self) -> np.ndarray:
        b = self.scene.object(self.scene.goal_object)
        return np.array([b.pose.x, b.pose.y])

    def _at_goal(self) -> bool:
        x, y = self._object_pos()
        g = self.scene.goal
        return bool(np.hypot(x - g.x, y - g.y) <= 1e-4)

    def _holding(self) -> bool:
        return bool(self.builder.holding)

    def _release_all(self) -> Scene:
        if self.builder.holding:
            b = self.scene.object(self.builder.holding)
            self.builder.release(b.pose)
            self.ctx.pick_and_places = len(self.builder.steps)
        self.delta = None
        self.pending = None
        return self.scene.with_agent_pose(Pose2D(*self.builder.position))

    def _remaining(self, path: np.ndarray) -> np.ndarray:
        """The part of ``path`` from the waypoint nearest to the object onwards."""
        o = self._object_pos()
        i = int(np.argmin(np.hypot(*(path - o).T)))
        rest = path[i:].copy()
        rest[0] = o
        return rest

    def _escape(self, stuck) -> bool:
        """A short segment to a random nearby free position (not part of the paper's method:
        an outer iteration that ends stuck would otherwise start the next one from the same
        dead end). Tries ``ESCAPE_TRIES`` targets; returns whether one was reached."""
        ctx, opts, scene = self.ctx, self.opts, self.scene
        o = self._object_pos()
        checker = rrt.scene_checker(scene, scene.goal_object, [], opts.rrt_clearance, inflate_to_agent=False)
        tried = 0
        for _ in range(4 * ESCAPE_TRIES):
            if tried >= ESCAPE_TRIES:
                break
            ctx.check()
            angle = float(ctx.rng.uniform(0.0, 2 * math.pi))
            dist = float(ctx.rng.uniform(ESCAPE_MIN, ESCAPE_MAX))
            target = o + dist * np.array([math.cos(angle), math.sin(angle)])
            if not checker(*target) or not checker.motion_free(o[0], o[1], target[0], target[1], opts.rrt_clearance):
                continue
            tried += 1
            seg = geometry.densify(np.array([o, target]), opts.path_resolution)
            if self._segment(seg, 0, len(seg) - 1, {}):
                _debug(f"escaped to {np.round(target, 3)}")
                return True
        return False

    # -------------------------------------------------------------- auxiliary path
    def _object_path(self, step: float, blocker) -> Optional[np.ndarray]:
        ctx, opts, scene = self.ctx, self.opts, self.scene
        oid = scene.goal_object
        extra = []
        if blocker is not None:
            extra = [self._blocker_box(blocker)]
        start = self._object_pos()
        goal = (scene.goal.x, scene.goal.y)
        for inflate in (True, False):
            checker = rrt.scene_checker(scene, oid, [], opts.rrt_clearance, inflate_to_agent=inflate,
                                        extra_boxes=extra)
            if checker(*start) and checker(*goal):
                break
        if not rrt.ReachMap(checker, scene, start).reachable([goal])[0]:
            _debug("object path: the goal is not connected to the object (grid)")
            return None
        region = rrt.region_of(scene, checker.footprint)
        path = rrt.plan_with_retries(checker, start, goal, region, step, opts, ctx.rng, ctx.stats,
                                     ctx.deadline, ctx.check)
        if path is None:
            return None
        centred = rrt.center_path(path, checker.all, opts.rrt_clearance, CENTRE_CAP, opts.path_resolution)
        dense = geometry.densify(centred, 0.5 * opts.rrt_clearance)
        if checker.all.clearance_batch(dense).min() >= 0.5 * opts.rrt_clearance:
            return centred
        return path

    def _blocker_box(self, stuck_point) -> tuple:
        """A small box on the failed route, beyond the object's own extent."""
        path, index = stuck_point
        o = self._object_pos()
        body = self.scene.object(self.scene.goal_object)
        side = self.scene.agent.radius
        need = body.bounding_radius + side * math.sqrt(0.5) + 2 * self.opts.rrt_clearance + 0.01
        for p in path[index:]:
            if np.hypot(*(p - o)) >= need:
                return (float(p[0]), float(p[1]), 0.0, side, side)
        p = path[-1]
        return (float(p[0]), float(p[1]), 0.0, side, side)

    # -------------------------------------------------------------- pick
    def _agent_checker(self, scene: Scene) -> rrt.StateChecker:
        return rrt.scene_checker(scene, None, [], self.opts.rrt_clearance)

    def _state(self, o=None, start=None) -> tuple[Scene, np.ndarray, np.ndarray]:
        """(scene, object position, agent position), by default the current ones."""
        scene = self.scene
        if o is None:
            o = self._object_pos()
        else:
            o = np.asarray(o, dtype=float)
            cur = self._object_pos()
            if np.hypot(*(o - cur)) > 0.0:
                yaw = scene.object(scene.goal_object).pose.yaw
                scene = scene.with_object_pose(scene.goal_object, Pose2D(float(o[0]), float(o[1]), yaw))
        start = self.builder.position if start is None else np.asarray(start, dtype=float)
        return scene, o, start

    def _reach(self, delta: np.ndarray, o=None, start=None) -> Optional[np.ndarray]:
        """An agent path from ``start`` (default: where it is) to the contact ``o - delta`` with
        the object at ``o`` (default: where it is) as an obstacle."""
        ctx, opts = self.ctx, self.opts
        scene, o, start = self._state(o, start)
        oid = scene.goal_object
        contact = o - delta
        backoff = self._backoff()
        pre = contact + backoff * _normal_away(scene, oid, contact)
        checker = self._agent_checker(scene)
        head = [start]
        if not checker(*start):
            # Touching the object (after a release): back off along its normal first.
            out = self._back_off(scene, checker, start)
            if out is None:
                return None
            head.append(out)
        if not checker(*pre):
            return None
        if not self._reachable(delta[None, :], o, start)[0]:
            return None
        region = rrt.region_of(scene, checker.footprint)
        step = max(opts.rrt_step_sizes[0], REACH_STEP)  # the agent's free space is wide
        path = rrt.plan_with_retries(checker, head[-1], pre, region, step, opts, ctx.rng, ctx.stats,
                                     ctx.deadline, ctx.check)
        if path is None:
            return None
        return np.vstack([np.array(head[:-1]).reshape(-1, 2), path, contact[None, :]])

    def _prefer(self, path: Optional[np.ndarray], o: np.ndarray) -> np.ndarray:
        """Direction the object will move first (toward the goal without a path)."""
        if path is not None and len(path) > 1:
            far = path[min(len(path) - 1, 4)]
        else:
            far = np.array([self.scene.goal.x, self.scene.goal.y])
        d = far - o
        n = np.hypot(*d)
        return d / n if n > 0 else np.array([1.0, 0.0])

    def _contacts(self, opt: optimizer.SegmentOptimizer, o: np.ndarray, seg: np.ndarray,
                  ahead: Optional[np.ndarray] = None, start=None) -> tuple:
        """Contacts usable for carrying the object along ``seg`` from ``o``: the agent clear of
        walls and other objects at both ends and able to get there. Returns (deltas, score),
        score being the smallest clearance of the agent along ``seg`` when carrying rigidly.

        Order: contacts whose rigid carry stays clear furthest along ``ahead`` (the rest of the
        path; fewer re-grasps later), then by score, then by the agent's distance to them.
        """
        ring = self._ring
        margin = self.opts.collision_margin + 2 * optimizer.EPS
        field = opt.agent_field
        ok = field.clearance_batch(o - ring) >= margin
        n_start = int(ok.sum())
        ok &= field.clearance_batch(seg[-1] - ring) >= margin
        n_end = int(ok.sum())
        if start is None:
            start = self.builder.position
        if ok.any():
            ok[ok] = self._reachable(ring[ok], o, start)
        if DEBUG:
            _debug(f"contacts: {len(ring)} ring, {n_start} clear at start, {n_end} also at end, "
                   f"{int(ok.sum())} reachable")
        cands = ring[ok]
        if len(cands) == 0:
            return cands, np.zeros(0)
        wp = seg[::max(1, len(seg) // 40)]
        pts = (wp[None, :, :] - cands[:, None, :]).reshape(-1, 2)
        score = field.clearance_batch(pts).reshape(len(cands), len(wp)).min(axis=1)
        run = np.zeros(len(cands))
        bucket = 1.0
        fine_key = np.zeros(len(cands))
        tight = False
        if ahead is not None and len(ahead) > 1:
            stride = max(1, len(ahead) // 60)
            wa = ahead[::stride]
            clr = field.clearance_batch((wa[None, :, :] - cands[:, None, :]).reshape(-1, 2))
            blocked = clr.reshape(len(cands), len(wa)) < margin
            run = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(wa)) * stride
            bucket = max(1, int(RUN_SHARE * run.max()))
            # In a tight spot (every carry blocked within RUN_FINE points CONTACT_SPACING apart,
            # e.g. a turn into a gap) every few millimetres are one re-grasp less: compare the
            # runs finely there, as lengths.
            dense = geometry.densify(_head(ahead, RUN_FINE * CONTACT_SPACING), CONTACT_SPACING)[:RUN_FINE]
            clr = field.clearance_batch((dense[None, :, :] - cands[:, None, :]).reshape(-1, 2))
            blocked = clr.reshape(len(cands), len(dense)) < margin
            if blocked.any(axis=1).all():
                tight = True
                run = blocked.argmax(axis=1) * CONTACT_SPACING
                bucket = max(CONTACT_SPACING, RUN_SHARE * run.max())
            else:
                # Runs that end together in the top bucket: the one going a little further wins
                # (before a tight turn that is the height the turn starts from).
                top = run // bucket == (run // bucket).max()
                ends = top & (run < len(ahead) - 1)
                if ends.sum() > 1:
                    further = self._refined_runs(field, cands[ends], ahead, run[ends], stride, margin)
                    fine_key[ends] = np.floor(further / REFINE_STEP)
        reach = np.hypot(*((o - cands) - start).T)
        # Pushing (agent behind the object) before pulling: an agent ahead of the object in a
        # corridor ends up trapped beyond it.
        heading = (ahead if ahead is not None and len(ahead) > 1 else seg)
        d = heading[min(len(heading) - 1, 4)] - heading[0]
        d = d / max(np.hypot(*d), 1e-12)
        behind = np.round((cands / np.hypot(*cands.T)[:, None]) @ d * 2) / 2  # push, side, pull
        # Runs within about a quarter of the longest count as equal (in open space a few waypoints
        # more do not matter; in a tight turn every waypoint is one re-grasp less).
        order = np.lexsort((reach, -np.round(score, 3), -fine_key, -(run // bucket), -behind))
        cands, score = cands[order], score[order]
        if tight:
            best = self._sharpen(field, o, seg, ahead, cands[0], margin, start)
            if best is not None:
                cands = np.vstack([best[0][None, :], cands])
                score = np.concatenate([[best[1]], score])
        return cands, score

    def _sharpen(self, field, o, seg, ahead, best, margin, start):
        """In a tight spot the contacts around ``best``, FINE_SPACING apart: the one whose rigid
        carry goes furthest along ``ahead`` (the ring's spacing alone loses millimetres of each
        re-grasp's reach), with its score; None when none is usable."""
        if self._ring_fine is None:
            self._ring_fine = contact_ring(self.scene, self.scene.goal_object, FINE_SPACING)
        ring = self._ring_fine
        near = ring[np.hypot(*(ring - best).T) <= CONTACT_SPACING]
        near = near[(field.clearance_batch(o - near) >= margin) & (field.clearance_batch(seg[-1] - near) >= margin)]
        if len(near):
            # _reach backs off from the contact along the object's normal: that point must be free.
            contacts = o - near
            normals = _normals_away(self.scene, self.scene.goal_object, contacts - (o - self._object_pos()))
            pre = contacts + self._backoff() * normals
            near = near[field.clearance_batch(pre) >= self.opts.rrt_clearance]
        if len(near):
            near = near[self._reachable(near, o, start)]
        if len(near) == 0:
            return None
        dense = geometry.densify(_head(ahead, RUN_FINE * CONTACT_SPACING), FINE_SPACING)
        clr = field.clearance_batch((dense[None, :, :] - near[:, None, :]).reshape(-1, 2))
        blocked = clr.reshape(len(near), len(dense)) < margin
        run = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(dense))
        i = int(np.argmax(run))
        wp = seg[::max(1, len(seg) // 40)]
        return near[i], float(field.clearance_batch(wp - near[i]).min())

    @staticmethod
    def _refined_runs(field, cands, ahead, run, stride, margin) -> np.ndarray:
        """How far each contact's rigid carry stays clear beyond a common point of ``ahead`` just
        before the earliest coarse ``run`` end (m, every REFINE_STEP): for comparing them."""
        lo = max(0, int(run.min()) - stride)
        hi = min(len(ahead) - 1, int(run.max()) + stride)
        window = geometry.densify(ahead[lo:hi + 1], REFINE_STEP)
        clr = field.clearance_batch((window[None, :, :] - cands[:, None, :]).reshape(-1, 2))
        blocked = clr.reshape(len(cands), len(window)) < margin
        return np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(window)) * REFINE_STEP

    def _reachable(self, deltas: np.ndarray, o: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Whether the agent can get from ``start`` to each contact ``o - delta``: on the 1 cm
        grid, then on a REACH_FINE grid for the contacts it rules out (it misses passages a
        centimetre or two wider than the agent, such as the one that opens under an object
        pushed up into a gap)."""
        key = (tuple(np.round(o, 9)), tuple(np.round(start, 9)))
        maps = self._reach_cache.get(key)
        if maps is None:
            scene, o, start = self._state(o, start)
            checker = self._agent_checker(scene)
            if not checker(*start):
                out = self._back_off(scene, checker, start)
                start = out if out is not None else start + self._backoff() * _normal_away(
                    scene, _nearest_object(scene, start), start)
            # The finer look covers what the agent can do around the object, built when needed.
            body = scene.object(scene.goal_object)
            span = body.bounding_radius + 2 * scene.agent.radius + REACH_MARGIN
            lo, hi = np.minimum(o, start) - span, np.maximum(o, start) + span
            maps = [rrt.ReachMap(checker, scene, start),
                    (checker, scene, start, REACH_FINE, (lo[0], hi[0], lo[1], hi[1]))]
            # Alg. 1's halvings and the re-grasp options come back to the same configurations.
            if len(self._reach_cache) >= REACH_CACHE:
                self._reach_cache.pop(next(iter(self._reach_cache)))
            self._reach_cache[key] = maps
        contacts = o - deltas
        normals = _normals_away(self.scene, self.scene.goal_object, contacts - (o - self._object_pos()))
        coarse = maps[0]
        ok = coarse.reachable(contacts + (self._backoff() + coarse.cell) * normals)
        if not ok.all():
            if isinstance(maps[1], tuple):
                maps[1] = rrt.ReachMap(*maps[1])
            fine = maps[1]
            ok[~ok] = fine.reachable(contacts[~ok] + (self._backoff() + fine.cell) * normals[~ok])
        return ok

    def _backoff(self) -> float:
        return 2 * self.opts.rrt_clearance + BACKOFF_EXTRA

    def _back_off(self, scene: Scene, checker, start: np.ndarray) -> Optional[np.ndarray]:
        """A free point ``_backoff()`` from ``start`` (the agent touching an object after a
        release) away from the object: along its normal, else turned from it by up to 60 degrees
        (the agent may also be close to a wall), else None."""
        n = _normal_away(scene, _nearest_object(scene, start), start)
        for deg in BACKOFF_TURNS:
            c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
            out = start + self._backoff() * np.array([c * n[0] - s * n[1], s * n[0] + c * n[1]])
            if checker(*out):
                return out
        return None

    def _plan_pick(self, path: Optional[np.ndarray]) -> bool:
        ctx, opts = self.ctx, self.opts
        o = self._object_pos()
        opt = segment_optimizer(self.scene, self.scene.goal_object, opts)
        guide = path if path is not None else np.array([o, [self.scene.goal.x, self.scene.goal.y]])
        seg = guide[:max(2, min(len(guide), int(1.0 / opts.path_resolution)))]  # the first metre
        cands, score = self._contacts(opt, o, seg, guide)
        if len(cands) == 0:
            # Nothing clear at both ends of the first stretch: any contact clear where it is.
            margin = opts.collision_margin + 2 * optimizer.EPS
            cands = self._ring[opt.agent_field.clearance_batch(o - self._ring) >= margin]
            if len(cands) == 0:
                return False
        pref = cands[0]
        for attempt in range(opts.pick_attempts):
            ctx.check()
            start = pref if attempt == 0 else cands[int(ctx.rng.integers(len(cands)))]
            res = optimizer.contact_configuration(opt, o, start, start)
            ctx.record_opt(res)
            delta = res.delta if res.success else start
            reach = self._reach(delta)
            if reach is not None:
                self.pending = (reach, delta)
                return True
        return False

    # -------------------------------------------------------------- following a path
    def _follow(self, path: Optional[np.ndarray]):
        """Alg. 1 over ``path`` from where the object is. Returns (done, stuck)."""
        if path is None:
            return False, None
        path = self._remaining(path)
        if len(path) < 2:
            return True, None
        opt_cache: dict = {}

        def feasible(p_prev: int, p_i: int) -> bool:
            return self._segment(path, p_prev, p_i, opt_cache)

        out = adaptive_subgoals(len(path), self.opts.subgoal_threshold, feasible)
        if out.success:
            return True, None
        return False, (path, out.stuck)

    def _segment(self, path: np.ndarray, p_prev: int, p_i: int, cache: dict) -> bool:
        """Feasibility oracle of Alg. 1: up to ``subgoal_attempts`` optimizer attempts.

        Attempts: carry on with the current grasp; re-grasp at the contact whose rigid carry stays
        clear furthest along the path; re-grasp at random contacts (the optimizer may slide those).
        Before a re-grasp the object is carried on with the current grasp as far as that can go,
        so a re-grasp does not waste what the old grasp could still do (both motions are planned
        before either is executed). A contact whose agent position collides at either end cannot
        work (the ends are fixed), and one whose rigid carry along the path penetrates deeper than
        ``prescreen_depth`` gets no optimizer call.
        """
        ctx, opts = self.ctx, self.opts
        o = self._object_pos()
        seg = path[p_prev:p_i + 1].copy()
        seg[0] = o
        if "opt" not in cache:
            cache["opt"] = segment_optimizer(self.scene, self.scene.goal_object, opts)
        opt = cache["opt"]
        held = self.delta if self._holding() else (self.pending[1] if self.pending is not None else None)
        a0 = None
        if held is not None:
            a0 = self.builder.position if self._holding() else self.pending[0][-1]
        kinds = (["carry"] if held is not None else []) + ["regrasp"]
        kinds += ["random"] * max(0, opts.subgoal_attempts - len(kinds))
        prefix = None       # (result, index along seg) of the carry before a re-grasp
        prefix_done = False
        for kind in kinds[:opts.subgoal_attempts]:
            ctx.check()
            if kind == "carry":
                if not self._carry_possible(opt, seg, held, len(seg) - 1):
                    _debug(f"segment {p_prev}->{p_i}: carry skipped (prescreen)")
                    continue
                res = self._rigid_carry(opt, a0, o, seg, held)
                self._log(p_prev, p_i, path, kind, res)
                if res.success:
                    self._execute_carry(res)
                    return self._feasible()
                continue
            if not prefix_done:
                prefix_done = True
                # Densified, so that the carry before the re-grasp goes as far as the current
                # grasp allows, not only to a waypoint (in a tight turn every millimetre counts).
                fine, marks = _densify_marked(seg, FINE_SPACING)
                prefix, (q, o1, start, cands, score) = self._regrasp_start(opt, fine, marks, path[p_i + 1:],
                                                                           held, a0)
            if kind == "regrasp":
                if len(cands) == 0 or score[0] < -opts.prescreen_depth:
                    _debug(f"segment {p_prev}->{p_i}: regrasp skipped (no usable contact) at "
                           f"{np.round(o1, 3)} -> {np.round(seg[-1], 3)}")
                    continue
                delta = cands[0]
            else:
                usable = np.flatnonzero(score >= -opts.prescreen_depth)
                if len(usable) == 0:
                    continue
                delta = cands[usable[int(ctx.rng.integers(len(usable)))]]
            rest = _waypoints_between(fine, marks, q)
            # The guided contact was chosen for the path ahead: keep it. A random one may slide.
            if kind == "regrasp":
                res = self._rigid_carry(opt, o1 - delta, o1, rest, delta, free_start=True)
            else:
                res = opt.solve(o1 - delta, o1, rest, delta_guess=delta, free_start=True,
                                pull_point=o1 - delta, pull_weight=1.0)
            self._log(p_prev, p_i, path, kind, res)
            if not res.success:
                continue
            reach = self._reach(res.delta, o1, start)
            if reach is None:
                _debug("  no reach path to the new contact")
                continue
            if prefix is not None:
                self._execute_carry(prefix[0])
            self._execute_regrasp(res, reach)
            return self._feasible()
        return False

    def _rigid_carry(self, opt, a0, o, seg: np.ndarray, delta, free_start: bool = False) -> optimizer.OptResult:
        """Carry with the grasp offset fixed along ``seg``: in closed form when ``seg`` is a
        straight line and clear (then that is the optimum), else by the optimizer."""
        if _straight(seg):
            res = opt.straight_carry(o, seg[-1], delta)
            if res is not None:
                return res
        return opt.solve(a0, o, seg, delta_guess=delta, fix_delta=True, free_start=free_start)

    def _feasible(self) -> bool:
        self.ctx.stats.feasible_segments += 1
        self.ctx.reference_count += 1
        return True

    def _log(self, p_prev, p_i, path, kind, res) -> None:
        self.ctx.record_opt(res)
        _debug(f"segment {p_prev}->{p_i}/{len(path) - 1} {kind}: {res.status} it={res.iterations} "
               f"T={None if res.agent is None else len(res.agent) - 1} {res.seconds:.3f}s")

    def _carry_possible(self, opt, seg: np.ndarray, delta: np.ndarray, q: int) -> bool:
        """Prescreen of carrying rigidly with ``delta`` along ``seg[:q + 1]``: both ends clear
        (exact necessary condition), nowhere deeper than ``prescreen_depth``."""
        margin = self.opts.collision_margin + 2 * optimizer.EPS
        ends = np.array([seg[0] - delta, seg[q] - delta])
        if opt.agent_field.clearance_batch(ends).min() < margin:
            return False
        wp = seg[:q + 1:max(1, (q + 1) // 40)]
        return bool(opt.agent_field.clearance_batch(wp - delta).min() >= -self.opts.prescreen_depth)

    def _regrasp_start(self, opt, seg: np.ndarray, marks: np.ndarray, after: np.ndarray, held, a0):
        """Where a re-grasp for ``seg`` starts: after carrying on with the current grasp as far as
        possible while a usable contact for the rest stays reachable (the agent must not end up
        trapped, e.g. between the object and a wall). ``seg`` is densified, ``marks`` its original
        waypoints; ``after`` is the path beyond it.
        Returns (prefix result or None, (index, object position, agent position, contacts, scores))."""
        no_prefix = (0, seg[0], self.builder.position)
        options = []
        if held is not None:
            margin = self.opts.collision_margin + 2 * optimizer.EPS
            clear = opt.agent_field.clearance_batch(seg - held) >= margin
            if clear[0]:
                top = min(int(np.argmin(clear)) - 1 if not clear.all() else len(seg) - 1, len(seg) - 2)
                # As far as the grasp goes (to the millimetre), then halves: a few options only
                # (each costs a reach map).
                for q in sorted({top, top // 2, top // 4}, reverse=True):
                    if q >= 1 and self._carry_possible(opt, seg, held, q):
                        options.append((q, seg[q], seg[q] - held))
        for q, o1, start in options + [no_prefix]:
            rest = _waypoints_between(seg, marks, q)
            ahead = np.vstack([rest, after]) if len(after) else rest
            cands, score = self._contacts(opt, o1, rest, ahead, start=start)
            if len(cands) == 0 or score[0] < -self.opts.prescreen_depth:
                continue
            if q == 0:
                return None, (q, o1, start, cands, score)
            res = self._rigid_carry(opt, a0, seg[0], _waypoints_between(seg, marks, 0, q), held)
            self.ctx.record_opt(res)
            _debug(f"  carry before the re-grasp to {q}/{len(seg) - 1}: {res.status}")
            if res.success:
                return (res, q), (q, o1, res.agent[-1], cands, score)
        q, o1, start = no_prefix
        rest = _waypoints_between(seg, marks, 0)
        ahead = np.vstack([rest, after]) if len(after) else rest
        cands, score = self._contacts(opt, o1, rest, ahead, start=start)
        return None, (q, o1, start, cands, score)

    # -------------------------------------------------------------- executing
    def _grasp(self, delta: np.ndarray) -> None:
        oid = self.scene.goal_object
        body = self.scene.object(oid)
        self.builder.grasp(oid, delta, False, body.pose)
        self.delta = np.asarray(delta, dtype=float)
        self.ctx.pick_and_places = len(self.builder.steps) + 1

    def _carry(self, res: optimizer.OptResult) -> None:
        agent = res.agent.copy()
        # The optimizer meets its start within its tolerance; the trajectory must be continuous.
        agent[0] = self.builder.position
        self.builder.move(agent)
        oid = self.scene.goal_object
        end = res.obj[-1]
        yaw = self.scene.object(oid).pose.yaw
        self.scene = self.scene.with_object_pose(oid, Pose2D(float(end[0]), float(end[1]), yaw))

    def _execute_carry(self, res: optimizer.OptResult) -> None:
        if not self._holding():
            path, delta = self.pending
            self.builder.move(path)
            self._grasp(delta)
            self.pending = None
        self._carry(res)

    def _execute_regrasp(self, res: optimizer.OptResult, reach: np.ndarray) -> None:
        oid = self.scene.goal_object
        if self._holding():
            self.builder.release(self.scene.object(oid).pose)
        self.pending = None
        self.builder.move(reach)
        self._grasp(res.delta)
        self._carry(res)

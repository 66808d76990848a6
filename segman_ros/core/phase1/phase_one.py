"""Phase I: hybrid manipulation of the goal object with adaptive subgoal selection.

Each outer iteration (at most ``options.max_outer_iterations`` over the whole plan):

1. the auxiliary path: a Bi-RRT path of the goal object treated as the agent (the agent removed,
   an object smaller than the agent inflated to its size) from where the object is to the goal;
2. the pick plan: a contact configuration from the optimizer (retried from new starts), then a
   Bi-RRT path of the agent to it. No pick path: the result is ``Outcome.AGENT_BLOCKED``; no auxiliary
   path: ``Outcome.OBJECT_BLOCKED`` (obstacle removal, phase II, takes over from there);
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
import logging
import math
from typing import Callable, Optional

import numpy as np

from .. import geometry
from ..context import RunContext
from ..motion import optimizer, rrt
from ..phases import Outcome
from ..plan import TrajectoryBuilder
from ..scene import Pose2D, Scene
from .approach import approach_path, plan_pick
from .carries import (
    carry_possible,
    end_shifts,
    regrasp_start,
    rigid_carry,
    segment_optimizer,
    shift_offsets,
    shifted_carry,
)
from .contacts import ContactChooser, agent_checker, back_off_distance
from .object_path import GOAL_INSET, auxiliary_path, blocker_box, goal_targets, in_goal, object_position
from .paths import densify_marked, waypoints_between
from .subgoals import adaptive_subgoals

log = logging.getLogger(__name__)

LIFT_TURNS = 16   # directions tried for lifting a touching object off (see PhaseOne._lift_off)
LIFT_TRIES = 4    # ... the clearest of them
SHIFT_LOOKS = 4          # contacts whose least subgoal move is measured, per one tried (_try_shifted)
FREE_TURNS = 8           # directions of the straight carries that free a shut-in agent (_free_agent)
FREE_MEMO_CELL = 0.02    # ... not looked for again within this of an object and agent position where it failed
STEP_BACK_TURNS = 36     # directions of the agent's step off a released object (PhaseOne._step_back)
STEP_BACK_DOUBLINGS = 5  # ... lengths: the back-off distance times 1, 2, 4, ...


@dataclasses.dataclass
class PhaseOneResult:
    kind: Outcome                # how the run ended
    scene: Scene                 # the configuration reached
    reason: str = ""
    stuck_at: Optional[tuple[float, float]] = None   # where the object got stuck last
    object_path: Optional[np.ndarray] = None         # the last auxiliary path tried
    cause: str = ""                                  # why it got stuck (see PhaseOne.cause)


class PhaseOne:
    """Moves the goal object of ``scene`` to its goal; resumable after obstacle removal.

    State between calls: the trajectory ``builder`` (where the agent is, what it holds) and the
    planned pick not yet executed (``pending``); ``scene`` follows the goal object as it moves."""

    def __init__(self, ctx: RunContext, builder: TrajectoryBuilder):
        self.ctx = ctx
        self.opts = ctx.options
        self.tuning = ctx.options.phase1
        self.builder = builder
        self.scene: Optional[Scene] = None         # the current configuration (set by run)
        self.contacts: Optional[ContactChooser] = None  # the run's contacts and reach maps
        self.pending: Optional[tuple[np.ndarray, np.ndarray]] = None  # (path to contact, delta)
        self.delta: Optional[np.ndarray] = None   # grasp offset while holding
        # The goal region: final targets inside it, best first (goal_targets), the one aimed at.
        self.targets: Optional[np.ndarray] = None
        self.target_index = 0
        # What the last failure knew: the last object path, where the object got stuck and why
        # ("no reachable contact", "no object path", "subgoal infeasible").
        self.last_path: Optional[np.ndarray] = None
        self.stuck_at: Optional[tuple[float, float]] = None
        self.cause = ""
        self._no_contact = False
        self._shift_offsets: Optional[np.ndarray] = None   # the offsets of shifted subgoals (made once)
        # Contacts a shifted carry could start from but the agent cannot reach (the last tried).
        self._unreached: Optional[np.ndarray] = None
        # Whether a carry stuck for want of such a contact is handed to phase II (AGENT_BLOCKED,
        # ``ctx.needed_contacts``); the planner turns it off when phase II could not help.
        self.hand_over = True
        # Where freeing the agent found nothing (object and agent position, on a coarse grid).
        self._not_freed: set = set()
        self._shut_in = 0
        self._iterations = 0   # outer iterations of this run
        # Called once when the goal object, after a long move, has been moved by less than
        # ``refinement.small_move`` ``refinement.switch_watch`` times in a row (a turn lifted a
        # few centimetres per grasp from the side the agent came from), with the trajectory so
        # far: the planner tries the side switch there and then (raising, to end the run, when it
        # works) instead of after the whole plan. None: not watched.
        self.on_lifting: Optional[Callable[[TrajectoryBuilder], None]] = None
        self._lifting_seen = False

    # -------------------------------------------------------------- top level
    def run(self, scene: Scene) -> PhaseOneResult:
        ctx, opts = self.ctx, self.opts
        oid = scene.goal_object
        self.scene = scene
        self.pending = None
        self.contacts = ContactChooser(ctx, scene)
        self._not_freed = set()
        self._shut_in = 0   # outer iterations of this run that ended with no reachable contact
        ctx.needed_contacts = None
        self.targets = goal_targets(ctx, scene, self.contacts.ring, quick=True)
        self.target_index = 0
        if not self._at_goal():
            self._lift_off()
        self._iterations = 0
        while ctx.stats.outer_iterations < opts.max_outer_iterations:
            ctx.check()
            ctx.stats.outer_iterations += 1
            self._iterations += 1
            ctx.reference_count += 1
            if self._at_goal():
                break
            ctx.enter("object_path")
            path = self._object_path(opts.rrt_step_sizes[0], blocker=None)
            ctx.enter("pick")
            if not self._holding() and not self._plan_pick(path):
                return self._result(Outcome.AGENT_BLOCKED, f"no path of the agent to '{oid}'", "no reachable contact")
            if path is None:
                return self._result(Outcome.OBJECT_BLOCKED, f"no path of '{oid}' to the goal", "no object path")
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
                        return self._result(Outcome.AGENT_BLOCKED, f"no path of the agent to '{oid}'",
                                            "no reachable contact")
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
            self._note_stuck(stuck)
            if self.cause == "no reachable contact" and self.hand_over and self._unreached is not None \
                    and len(self._unreached) and scene.relocatable:
                # The carry needs a contact the agent cannot get to (e.g. the far side of an object
                # in a dead end): phase II clears the agent's way to one of them.
                ctx.needed_contacts = self._unreached
                log.debug("hand-over: %d contacts, e.g. %s", len(self._unreached), np.round(self._unreached[:4], 3))
                res = self._result(Outcome.AGENT_BLOCKED, f"no path of the agent to a contact of '{oid}' "
                                   "that can carry it on", "no reachable contact")
                res.scene = self._step_back(res.scene)
                return res
            # Another target in the goal region for the next iteration.
            if len(self.targets) == 1:
                self.targets = goal_targets(ctx, self.scene, self.contacts.ring)
                self.target_index = 0 if len(self.targets) == 1 else 1
            else:
                self.target_index = (self.target_index + 1) % len(self.targets)
            # Stuck: move the object a little elsewhere so the next iteration starts afresh
            # (the configuration may be a dead end for every route from here).
            ctx.enter("manipulation")
            # Shut in once more after an escape: carry the object on so that the agent gets out.
            shut_in = self.cause == "no reachable contact"
            self._shut_in += shut_in
            if not (shut_in and self._shut_in > 1 and self._free_agent()):
                self._escape(stuck)
        if not self._at_goal():
            self._release_all()
            where = self.stuck_at if self.stuck_at is not None else tuple(self._object_pos())
            why = self.cause or "subgoal infeasible"
            res = PhaseOneResult(Outcome.EXHAUSTED, self.scene,
                                 f"goal not reached in {opts.max_outer_iterations} outer iterations: "
                                 f"'{oid}' got stuck at ({where[0]:.2f}, {where[1]:.2f}) ({why})")
            res.stuck_at, res.object_path, res.cause = where, self.last_path, why
            return res
        return PhaseOneResult(Outcome.SOLVED, self._release_all())

    def _result(self, kind: Outcome, reason: str, cause: str) -> PhaseOneResult:
        scene = self._release_all()
        o = self._object_pos()
        return PhaseOneResult(kind, scene, reason, (float(o[0]), float(o[1])), self.last_path, cause)

    def _step_back(self, scene: Scene) -> Scene:
        """``scene`` with the agent backed off the object it has just released when it touches
        it (phase II starts its walks from a free position), the step added to the trajectory."""
        start = np.asarray(self.builder.position, dtype=float)
        checker = agent_checker(scene, self.ctx)
        if checker(*start):
            return scene
        here = float(checker.all.clearance_batch(start[None, :])[0])
        # Straight steps in STEP_BACK_TURNS directions, STEP_BACK_DOUBLINGS lengths: the end
        # farthest off the object (phase II's grids want a cell or two of room), then clearest
        # (in an agent-wide corridor there is less), then nearest; the step touches nothing.
        turns = np.linspace(0.0, 2 * math.pi, STEP_BACK_TURNS, endpoint=False)
        dirs = np.column_stack([np.cos(turns), np.sin(turns)])
        dists = back_off_distance(self.opts) * 2.0 ** np.arange(STEP_BACK_DOUBLINGS)
        ends = (start + dists[:, None, None] * dirs[None, :, :]).reshape(-1, 2)
        clr = checker.all.clearance_batch(ends)
        off = geometry.points_boxes_signed_distance(ends, scene.object(scene.goal_object).world_boxes()).min(axis=1) \
            - scene.agent.radius
        want = self.opts.path_margin + 2 * self.tuning.reach_fine_cell
        order = np.lexsort((np.repeat(dists, len(dirs)), -np.minimum(np.round(clr, 4), want),
                            -np.minimum(np.round(off, 4), want)))
        for k in order:
            if clr[k] < self.opts.path_margin:
                break
            out = ends[k]
            line = geometry.densify(np.array([start, out]), 0.1 * self.opts.motion_step)
            if checker.all.clearance_batch(line).min() >= min(here, 0.0) - 1e-6:
                self.builder.move(np.array([start, out]))
                return scene.with_agent_pose(Pose2D(float(out[0]), float(out[1])))
        return scene

    def _note_stuck(self, stuck) -> None:
        """Remember where the object got stuck and why (for the error if phase I gives up)."""
        o = self._object_pos()
        self.stuck_at = (float(o[0]), float(o[1]))
        if stuck is None:
            self.cause = "no object path"
        elif self._no_contact:
            self.cause = "no reachable contact"
        else:
            self.cause = "subgoal infeasible"

    # -------------------------------------------------------------- state
    def _object_pos(self) -> np.ndarray:
        return object_position(self.scene)

    def _at_goal(self) -> bool:
        """The object's centre is anywhere in the goal region."""
        return in_goal(self.scene, self._object_pos())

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
        dead end). Tries ``phase1.escape_tries`` targets; returns whether one was reached."""
        ctx, opts, scene, t = self.ctx, self.opts, self.scene, self.tuning
        o = self._object_pos()
        checker = rrt.scene_checker(scene, scene.goal_object, [], opts.path_margin, inflate_to_agent=False,
                                    caches=ctx.caches)
        tried = 0
        for _ in range(4 * t.escape_tries):
            if tried >= t.escape_tries:
                break
            ctx.check()
            angle = float(ctx.rng.uniform(0.0, 2 * math.pi))
            dist = float(ctx.rng.uniform(t.escape_min, t.escape_max))
            target = o + dist * np.array([math.cos(angle), math.sin(angle)])
            if not checker(*target) or not checker.motion_free(o[0], o[1], target[0], target[1], opts.motion_step):
                continue
            tried += 1
            seg = geometry.densify(np.array([o, target]), opts.path_resolution)
            if self._try_subgoal(seg, 0, len(seg) - 1, {}):
                log.debug("escaped to %s", np.round(target, 3))
                return True
        return False

    def _free_agent(self) -> bool:
        """When no contact the agent can get to carries the object on (the agent shut in behind it:
        in a doorway it pushed the object through, in a dead-end cell it pulled the object into),
        a straight carry that frees the agent, as a person would push the object on through the
        door or back out of the corner to get round it: with the held grasp or one of
        ``phase1.free_grasps`` reachable contacts, in one of ``FREE_TURNS`` directions, as far as
        both stay clear (at most ``phase1.free_max``); the one after which the agent
        can reach the largest area, if that is at least ``phase1.free_gain`` times today's. Tried
        from a run's second such iteration on (an escape often gets through alone, and keeps the plan).
        Deterministic; looked for once per place (``FREE_MEMO_CELL``). Executes the carry; returns
        whether one was made."""
        ctx, opts, t = self.ctx, self.opts, self.tuning
        if t.free_max <= 0.0:
            return False
        o = self._object_pos()
        start = np.asarray(self.builder.position, dtype=float)
        # Outer iterations often end stuck at nearly the same place: look there once.
        where = tuple(np.round(np.concatenate([o, start]) / FREE_MEMO_CELL).astype(int).tolist())
        if where in self._not_freed:
            return False
        self._not_freed.add(where)
        opt = segment_optimizer(self.scene, self.scene.goal_object, ctx)
        margin = optimizer.clear_margin(opts)
        held = self.delta if self._holding() else (self.pending[1] if self.pending is not None else None)
        grasps = [] if held is None else [np.asarray(held, dtype=float)]
        ring = self.contacts.ring
        clear = ring[opt.agent_field.clearance_batch(o - ring) >= margin]
        if len(clear) and t.free_grasps > 0:
            reach = clear[self.contacts.reachable(self.scene, clear, o, start)]
            if len(reach):
                spread = np.unique(np.round(np.linspace(0, len(reach) - 1, t.free_grasps)).astype(int))
                grasps += list(reach[spread])
        if not grasps:
            return False
        now = self.contacts.reach_area(self.scene, o, start)
        step = opts.optimizer.straight_check_step
        along = np.arange(1, int(t.free_max / step) + 1) * step
        turns = np.linspace(0.0, 2 * math.pi, FREE_TURNS, endpoint=False)
        options = []   # (area, distance, order, grasp index, result)
        here_o = float(opt.object_field.clearance_batch(o[None, :])[0])
        for gi, delta in enumerate(grasps):
            # The agent may start in contact (in a doorway exactly as wide as itself): the carry
            # gets no closer to anything than it starts, and ends clear by the optimizer's margin.
            here_a = float(opt.agent_field.clearance_batch((o - delta)[None, :])[0])
            if min(here_a, here_o) < -0.5 * opts.check_tolerance:
                continue
            for u in np.column_stack([np.cos(turns), np.sin(turns)]):
                ctx.check()
                line = o + along[:, None] * u
                ca = opt.agent_field.clearance_batch(line - delta)
                co = opt.object_field.clearance_batch(line)
                low = np.flatnonzero((ca < min(here_a, opts.opt_margin) - 0.5 * step)
                                     | (co < min(here_o, opts.opt_margin) - 0.5 * step))
                n = len(along) if len(low) == 0 else int(low[0])
                ends = np.flatnonzero(np.minimum(ca[:n], co[:n]) >= opts.opt_margin + 0.5 * step)
                if len(ends) == 0:
                    continue
                k = int(ends[-1])
                obj = np.vstack([o, line[:k + 1]])
                res = optimizer.OptResult(True, optimizer.STRAIGHT, agent=obj - delta, obj=obj, grasp_index=0,
                                          delta=np.asarray(delta, dtype=float).copy(),
                                          min_clearance=float(min(ca[:k + 1].min(), co[:k + 1].min(), here_a, here_o)))
                area = self.contacts.reach_area(self.scene, obj[-1], obj[-1] - delta)
                options.append((area, along[k], len(options), gi, res))
        options.sort(key=lambda c: (-c[0], c[1], c[2]))
        log.debug("freeing the agent: %d grasps, %d carries, area now %d, best %s", len(grasps), len(options), now,
                  options[0][0] if options else None)
        for area, _, _, gi, res in options:
            if area < t.free_gain * max(now, 1):
                break
            if gi == 0 and held is not None:
                self._execute_carry(res)
            else:
                path = self._approach_path(res.delta, o, start)
                if path is None:
                    continue
                self._execute_regrasp(res, path)
            log.debug("freed the agent: carried the object to %s (area %d -> %d nodes)",
                      np.round(res.obj[-1], 3), now, area)
            return True
        return False

    def _lift_off(self) -> bool:
        """When the goal object starts touching a wall or another object (closer than the
        optimizer's margin, which every carry keeps, so no carry could start), a short straight
        carry off it: ``phase1.lift_extra`` beyond the margin, in the direction of ``LIFT_TURNS``
        that leaves the object clearest, the agent at a reachable contact clear at both ends.
        The object touches nothing more on the way (its clearance is checked exactly). Returns
        whether it was made; the grasp is kept for the carries that follow."""
        ctx, opts, scene = self.ctx, self.opts, self.scene
        if self._holding() or self.pending is not None:
            return False
        o = self._object_pos()
        opt = segment_optimizer(scene, scene.goal_object, ctx)
        margin = optimizer.clear_margin(opts)
        here = float(opt.object_field.clearance_batch(o[None, :])[0])
        if here >= margin or here < -0.5 * opts.check_tolerance:
            return False
        ctx.enter("pick")
        dist = margin - here + self.tuning.lift_extra
        turns = np.linspace(0.0, 2 * math.pi, LIFT_TURNS, endpoint=False)
        ends = o + dist * np.column_stack([np.cos(turns), np.sin(turns)])
        clear = opt.object_field.clearance_batch(ends)
        step = opts.optimizer.straight_check_step
        for k in np.argsort(-clear, kind="stable")[:LIFT_TRIES]:
            if clear[k] < margin:
                break
            line = geometry.densify(np.array([o, ends[k]]), step)
            if opt.object_field.clearance_batch(line).min() < min(here, 0.0) - 0.5 * step:
                continue
            if not self._plan_pick(line):
                continue
            delta = self.pending[1]
            agent_clr = float(opt.agent_field.clearance_batch(line - delta).min()) - 0.5 * step
            if agent_clr < opts.opt_margin:
                self.pending = None
                continue
            res = optimizer.OptResult(True, optimizer.STRAIGHT, agent=line - delta, obj=line,
                                      grasp_index=0, delta=np.asarray(delta, dtype=float).copy(),
                                      min_clearance=min(agent_clr, here))
            self._execute_carry(res)
            log.debug("lifted the object off by %.4f m to %s", dist, np.round(ends[k], 4))
            return True
        return False

    # -------------------------------------------------------------- path and pick
    def _object_path(self, step: float, blocker) -> Optional[np.ndarray]:
        """The auxiliary path to the target aimed at. When the region's centre has none (the
        object cannot stand there: a goal region against a wall or in a corner), the region's
        other targets are tried, best first (``phase1.region_targets`` of them), and the first
        with a path becomes the one aimed at."""
        box = None if blocker is None else blocker_box(self.ctx, self.scene, blocker)
        target = None if self.targets is None else self.targets[self.target_index]
        path = auxiliary_path(self.ctx, self.scene, step, box, target)
        if path is None and self.targets is not None and len(self.targets) == 1:
            self.targets = goal_targets(self.ctx, self.scene, self.contacts.ring)
            self.target_index = 0
            for k in range(min(len(self.targets), self.tuning.region_targets)):
                self.ctx.check()
                if k == 0 and np.allclose(self.targets[0], target):
                    continue
                path = auxiliary_path(self.ctx, self.scene, step, box, self.targets[k])
                if path is not None:
                    self.target_index = k
                    break
        if path is not None:
            self.last_path = path
        return path

    def _approach_path(self, delta: np.ndarray, o, start) -> Optional[np.ndarray]:
        return approach_path(self.ctx, self.contacts, self.scene, delta, np.asarray(o, dtype=float),
                             np.asarray(start, dtype=float))

    def _plan_pick(self, path: Optional[np.ndarray]) -> bool:
        """Plan a pick for ``path``; it becomes ``pending`` (executed with the first carry)."""
        pick = plan_pick(self.ctx, self.contacts, self.scene, self.builder.position, path)
        if pick is None:
            return False
        self.pending = pick
        return True

    # -------------------------------------------------------------- following a path
    def _follow(self, path: Optional[np.ndarray]):
        """Alg. 1 over ``path`` from where the object is. Returns (done, stuck)."""
        if path is None:
            return False, None
        path = self._remaining(path)
        if len(path) < 2:
            return True, None
        optimizers: dict = {}   # the segment optimizer of this configuration, made on first use

        def feasible(p_prev: int, p_i: int) -> bool:
            return self._try_subgoal(path, p_prev, p_i, optimizers)

        self._no_contact = False
        out = adaptive_subgoals(len(path), self.opts.subgoal_threshold, feasible, done=self._at_goal)
        if out.success:
            return True, None
        return False, (path, out.stuck)

    def _try_subgoal(self, path: np.ndarray, p_prev: int, p_i: int, optimizers: dict) -> bool:
        """Feasibility oracle of Alg. 1: up to ``subgoal_attempts`` optimizer attempts; executes
        the motion when one succeeds and counts the feasible segment.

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
        if "opt" not in optimizers:
            optimizers["opt"] = segment_optimizer(self.scene, self.scene.goal_object, ctx)
        opt = optimizers["opt"]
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
                if not carry_possible(opt, seg, held, len(seg) - 1):
                    log.debug("segment %d->%d: carry skipped (prescreen)", p_prev, p_i)
                    continue
                res = rigid_carry(opt, a0, o, seg, held)
                self._record_attempt(p_prev, p_i, path, kind, res)
                if res.success:
                    self._execute_carry(res)
                    self._count_feasible_segment()
                    return True
                continue
            if not prefix_done:
                prefix_done = True
                # Densified, so that the carry before the re-grasp goes as far as the current
                # grasp allows, not only to a waypoint (in a tight turn every millimetre counts).
                fine, marks = densify_marked(seg, self.tuning.fine_spacing)
                prefix, (q, o1, start, cands, score) = regrasp_start(
                    ctx, self.contacts, self.scene, opt, fine, marks, path[p_i + 1:], held, a0,
                    self.builder.position)
                if prefix is not None and in_goal(self.scene, o1, GOAL_INSET):
                    # The carry before the re-grasp already delivers the object (its centre is in
                    # the goal region, as the path's cut at the goal means): no re-grasp.
                    self._execute_carry(prefix[0])
                    self._count_feasible_segment()
                    return True
            if kind == "regrasp":
                if len(cands) == 0:
                    self._no_contact = True
                if len(cands) == 0 or score[0] < -opts.prescreen_depth:
                    log.debug("segment %d->%d: regrasp skipped (no usable contact) at %s -> %s",
                              p_prev, p_i, np.round(o1, 3), np.round(seg[-1], 3))
                    continue
                delta = cands[0]
            else:
                usable = np.flatnonzero(score >= -opts.prescreen_depth)
                if len(usable) == 0:
                    continue
                delta = cands[usable[int(ctx.rng.integers(len(usable)))]]
            rest = waypoints_between(fine, marks, q)
            # The guided contact was chosen for the path ahead: keep it. A random one may slide.
            if kind == "regrasp":
                res = rigid_carry(opt, o1 - delta, o1, rest, delta, free_start=True)
            else:
                res = opt.solve(o1 - delta, o1, rest, delta_guess=delta, free_start=True,
                                pull_point=o1 - delta, pull_weight=1.0)
            self._record_attempt(p_prev, p_i, path, kind, res)
            if not res.success:
                continue
            reach = self._approach_path(res.delta, o1, start)
            if reach is None:
                log.debug("  no reach path to the new contact")
                continue
            if prefix is not None:
                self._execute_carry(prefix[0])
            self._execute_regrasp(res, reach)
            self._count_feasible_segment()
            return True
        if p_i == p_prev + 1:   # Alg. 1's last try on this path: the subgoal may move a little
            return self._try_shifted(seg, opt, held)
        return False

    def _try_shifted(self, seg: np.ndarray, opt, held) -> bool:
        """A subgoal moved by up to ``phase1.subgoal_shift`` so that a rigid carry reaches it
        (``carries.shifted_carry``): with the current grasp, else after a re-grasp at the contacts
        that need the least move of the subgoal (up to ``phase1.shift_contacts`` of them, each
        reachable). Deterministic (no draw from the request's generator). Executes the motion.
        Not in a run's first ``phase1.shift_from_iteration - 1`` outer iterations: where the paper's
        method gets through by itself (a new path, finer waypoints), its plan is kept."""
        t = self.tuning
        if t.subgoal_shift <= 0.0 or self._iterations < t.shift_from_iteration:
            return False
        if self._shift_offsets is None:
            self._shift_offsets = shift_offsets(t.subgoal_shift, t.subgoal_shift_step)
        offsets = self._shift_offsets
        o = seg[0]
        if held is not None:
            res = shifted_carry(opt, o, seg, held, offsets, t.shift_progress)
            if res is not None:
                self.ctx.record_opt(res)
                log.debug("shifted carry with the held grasp to %s (subgoal %s)", np.round(res.obj[-1], 4),
                          np.round(seg[-1], 4))
                self._execute_carry(res)
                self._count_feasible_segment()
                return True
        if t.shift_contacts == 0:
            return False
        ring = self.contacts.ring
        cands = ring[opt.agent_field.clearance_batch(o - ring) >= optimizer.clear_margin(self.opts)]
        if len(cands) == 0:
            return False
        need = end_shifts(opt, seg[-1], cands, offsets, SHIFT_LOOKS * t.shift_contacts)
        cands, need = cands[np.isfinite(need)], need[np.isfinite(need)]
        if len(cands) == 0:
            return False
        start = np.asarray(self.builder.position, dtype=float)
        ok = self.contacts.reachable(self.scene, cands, o, start)
        self._unreached = cands[~ok]
        cands, need = cands[ok], need[ok]
        tried = 0
        for k in np.argsort(need, kind="stable"):
            if tried >= t.shift_contacts:
                break
            self.ctx.check()
            res = shifted_carry(opt, o, seg, cands[k], offsets, t.shift_progress)
            if res is None:
                continue
            tried += 1
            self.ctx.record_opt(res)
            reach = self._approach_path(cands[k], o, start)
            if reach is None:
                continue
            log.debug("shifted carry after a re-grasp at %s to %s (subgoal %s)", np.round(cands[k], 4),
                      np.round(res.obj[-1], 4), np.round(seg[-1], 4))
            self._execute_regrasp(res, reach)
            self._count_feasible_segment()
            return True
        return False

    def _count_feasible_segment(self) -> None:
        """Statistics: one more feasible segment (and one more step of the reference count)."""
        self.ctx.stats.feasible_segments += 1
        self.ctx.reference_count += 1

    def _record_attempt(self, p_prev, p_i, path, kind, res) -> None:
        """Statistics of one optimizer attempt (and a debug line)."""
        self.ctx.record_opt(res)
        log.debug("segment %d->%d/%d %s: %s it=%d T=%s %.3fs", p_prev, p_i, len(path) - 1, kind, res.status,
                  res.iterations, None if res.agent is None else len(res.agent) - 1, res.seconds)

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
        self._watch_lifting()

    def _watch_lifting(self) -> None:
        """Call ``on_lifting`` the first time the goal object's last released moves are a long one
        (at least ``switch_long``) and then ``switch_watch`` small ones."""
        n, small = self.opts.refinement.switch_watch, self.opts.refinement.small_move
        steps = self.builder.steps
        if self.on_lifting is None or self._lifting_seen or n <= 0 or len(steps) < n + 1:
            return
        tail = steps[-(n + 1):]
        if any(st.object_id != self.scene.goal_object for st in tail):
            return
        moved = [math.hypot(st.place_pose.x - st.pick_pose.x, st.place_pose.y - st.pick_pose.y) for st in tail]
        if moved[0] >= max(small, self.opts.refinement.switch_long) and all(m < small for m in moved[1:]):
            self._lifting_seen = True
            self.on_lifting(self.builder)

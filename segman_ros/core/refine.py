"""The refinement pass: a found plan with fewer and shorter pick-and-places.

A plan is read as a list of cycles (approach, grasp, carry, release). Each change below builds a
candidate list, checks what it adds with the planner's own exact checks (closed-form straight
carries of ``SegmentOptimizer.straight_carry``, the agent's ``StateChecker.motion_free``), and is
kept only when the changed stretch of the trajectory, walked from the configuration before it,
passes the independent plan checker (``checker.check_plan``); the stretches it leaves alone are
the planner's, in the configurations they were planned in. In this order:

* when the goal object's last moves include several small ones (a turn where the agent,
  on the side it came from, lifts the object a few centimetres per grasp): carry it further on
  past the turn until the agent can walk round or over it to where it stood at the end, and plan
  the rest with phase I from there;
* merge consecutive pick-and-places of one object that one grasp can carry: the direct straight
  carry from the first pick to the last place first, then along the object's own path; longest
  spans first, with the first step's grasp offset, then those of the later steps (a new approach);
  a loop (the object coming back near where it was) is such a span, its direct carry short;
* an object moved twice with other steps in between: carry it to its second place the first time
  and drop the second move, when the steps between stay valid with it there;
* drop moves whose removal keeps the plan valid (an object not moved again, left where it was);
* straighten carries (rigid straight legs along the object's path) where that is clearly shorter.

Random numbers come only from the request's generator (the seeds of the Bi-RRT calls of new
approaches) and from the side switch's phase I, seeded with the request's seed, so the same seed
gives the same refinement. Refinement stops
``refinement.deadline_reserve`` before the request's deadline and returns the best plan so far,
which is valid, so a plan found in time is never lost to it.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Optional

import numpy as np

from . import checker, geometry
from .context import RunContext
from .errors import NoSolutionError, PlanningTimeout
from .motion import rrt
from .phase1.carries import segment_optimizer
from .phase1.contacts import agent_checker, back_off_distance, back_off_point, normal_at
from .phase1.phase_one import PhaseOne
from .phases import Outcome
from .plan import Plan, Statistics, TrajectoryBuilder
from .scene import Pose2D, Scene

log = logging.getLogger(__name__)


class _OutOfTime(Exception):
    pass


@dataclasses.dataclass
class Cycle:
    """One pick-and-place: the agent's approach from where it is (the previous release or the
    start) to the contact, then the carry (agent positions from the contact on, the object at
    ``agent + delta``)."""

    approach: np.ndarray
    object_id: str
    relocation: bool
    delta: np.ndarray
    carry: np.ndarray
    yaw: float
    changed: str = ""   # by refinement: "" not, "approach" only its approach, "all"

    @property
    def pick(self) -> np.ndarray:
        return self.carry[0] + self.delta

    @property
    def place(self) -> np.ndarray:
        return self.carry[-1] + self.delta

    @property
    def release(self) -> np.ndarray:
        return self.carry[-1]


def plan_cycles(plan: Plan, scene: Scene) -> Optional[list[Cycle]]:
    """The plan's cycles, or None when the trajectory is not a sequence of approach, grasp,
    carry and release (then it is left alone). A walk after the last release (the contact
    repair's way off the last contact) is left out: a refined plan ends at its last release, as
    the planner's own plans do."""
    cycles = []
    start = 0
    for step in plan.steps:
        g = next((i for i in range(start, step.last_point + 1) if plan.carried[i]), None)
        if g is None or g == start or plan.carried[g] != step.object_id:
            return None
        rel = step.last_point + 1
        if rel >= len(plan) or plan.carried[rel]:
            return None
        cycles.append(Cycle(plan.agent[start:g].copy(), step.object_id, step.obstacle_relocation,
                            plan.offsets[g].copy(), plan.agent[g:rel].copy(), scene.object(step.object_id).pose.yaw))
        start = rel
    return cycles


def build_arrays(cycles: list[Cycle], start, last_approach: Optional[np.ndarray] = None) -> TrajectoryBuilder:
    """The trajectory of ``cycles`` (and an approach without its grasp at the end)."""
    builder = TrajectoryBuilder((float(start[0]), float(start[1])))
    for c in cycles:
        builder.move(c.approach)
        builder.grasp(c.object_id, c.delta, c.relocation, Pose2D(*map(float, c.pick), c.yaw))
        builder.move(c.carry)
        builder.release(Pose2D(*map(float, c.place), c.yaw))
    if last_approach is not None:
        builder.move(last_approach)
    return builder


def refine_plan(ctx: RunContext, scene: Scene, plan: Plan, search: bool = True, bounded: bool = True) -> Plan:
    """The refined plan (``plan`` itself when nothing could be improved). Adds what it did to
    ``plan.statistics`` either way. Without ``search`` new approaches and reconnections are
    made of straight connections only (no Bi-RRT). ``bounded``: at most
    ``refinement.tries_per_move`` candidate carries per pick-and-place."""
    t0 = time.monotonic()
    per_move = ctx.options.refinement.tries_per_move
    max_tries = per_move * len(plan.steps) if bounded and per_move > 0 else None
    stats = plan.statistics
    cycles = plan_cycles(plan, scene)
    best = plan
    if cycles:
        refiner = None
        # First every change checked by the planner's own checks, the plan checker once over
        # all of them; should it turn them down, again with every change checked on its own.
        fruitless: set = set()   # changes that found nothing in the first pass (not tried again)
        for strict in (False, True):
            refiner = _Refiner(ctx, scene, list(cycles), strict, search, max_tries, fruitless)
            try:
                refiner.run()
                stats.refine_bounded = stats.refine_bounded or refiner.bounded
                if not refiner.changed or strict or refiner.changes_ok():
                    break
            except _OutOfTime:
                stats.refine_stopped = True
                if not strict:
                    refiner.changed = False  # not checked yet: keep the plan as found
                break
        if refiner.changed:
            builder = build_arrays(refiner.cycles, (scene.agent.pose.x, scene.agent.pose.y))
            times, agent, carried, offsets = builder.arrays()
            removed = len(plan.steps) - len(builder.steps)
            best = dataclasses.replace(
                plan, times=times, agent=agent, carried=carried, offsets=offsets, steps=list(builder.steps),
                reference_pick_and_place_count=max(len(builder.steps), plan.reference_pick_and_place_count - removed))
            stats.refine_merged += refiner.merged
            stats.refine_dropped += refiner.dropped
            stats.refine_straightened += refiner.straightened
            stats.refine_switched += refiner.switched
            stats.refine_split += refiner.split
        stats.refine_rejected += refiner.rejected
    stats.refine_seconds += time.monotonic() - t0
    return best


def refine_repaired(guard: RunContext, scene: Scene, plan: Plan) -> Plan:
    """``plan``, made for the contact-tight retry's smaller agent and repaired for the real one,
    refined once more in the real scene, with the margins of the retry's contact attempt (a
    little overlap, well within what the checker tolerates). The smaller agent's world grows
    the movable objects, so a goal object that starts against a wall overlaps it there, and the
    refinement of that world must keep the small moves that free it (and any carry leaving a
    wall-side pose): the real scene needs none of them. ``guard`` gives the request's seed,
    deadline and cancellation. Its new approaches are straight connections only: where only the
    contact margins let the real agent through (a corridor exactly as wide as it), a Bi-RRT
    finds no way in its time, and would only spend it."""
    opts = guard.options
    margin = min(opts.contact_margin, opts.rrt_clearance, opts.collision_margin)
    left = None if guard.deadline is None else max(0.0, guard.deadline - time.monotonic())
    ctx = RunContext(opts.replace(rrt_clearance=margin, collision_margin=margin), guard.seed, left,
                     cancel=guard.cancel, caches=guard.caches)
    t0 = time.monotonic()
    refined = refine_plan(ctx, scene, plan, search=False, bounded=False)
    refined.statistics.add_phase_time("refine", time.monotonic() - t0)
    return refined


class Switched(Exception):
    """Raised through phase I by ``switch_early`` when the side switch planned the rest of the
    plan: ``cycles`` are the whole plan."""

    def __init__(self, cycles: list[Cycle]):
        super().__init__("the side switch planned the rest")
        self.cycles = cycles


def switch_early(ctx: RunContext, scene: Scene, builder: TrajectoryBuilder) -> None:
    """Phase I's ``on_lifting``: the side switch on its trajectory so far (``scene`` is the
    request's), the agent to walk to the goal region's centre (past the turn, where the object is
    going); raises ``Switched`` when that plans the rest. Else phase I carries on as it was, and
    the refinement of its whole plan may still switch (from where the agent ends)."""
    t0 = time.monotonic()
    release = builder.steps[-1].last_point + 1
    times, agent, carried, offsets = builder.arrays()
    so_far = Plan(scene_name=scene.name, seed=0, times=times[:release + 1], agent=agent[:release + 1],
                  carried=carried[:release + 1], offsets=offsets[:release + 1], steps=list(builder.steps),
                  statistics=Statistics(), reference_pick_and_place_count=0)
    cycles = plan_cycles(so_far, scene)
    if not cycles:
        return
    refiner = _Refiner(ctx, scene, cycles, strict=True)
    try:
        refiner.switch_sides(spot=np.array([scene.goal.x, scene.goal.y]))
    except _OutOfTime:
        return
    finally:
        ctx.stats.refine_seconds += time.monotonic() - t0
    if refiner.switched:
        ctx.stats.refine_switched += refiner.switched
        raise Switched(refiner.cycles)


class _Refiner:
    def __init__(self, ctx: RunContext, scene: Scene, cycles: list[Cycle], strict: bool, search: bool = True,
                 max_tries: Optional[int] = None, fruitless: Optional[set] = None):
        self.ctx = ctx
        self.fruitless = set() if fruitless is None else fruitless   # changes found to change nothing
        self.max_tries = max_tries     # candidate carries of the corner merges, and of the folds, at most
        self.tries = 0
        self._counting = False         # whether ``_rigid`` calls count as such tries
        self.bounded = False           # the bound was reached
        self.search = search           # Bi-RRT for new approaches and reconnections
        self.strict = strict           # check every change (else all of them once, at the end)
        self.opts = ctx.options
        self.tuning = ctx.options.refinement
        self.scene = scene
        self.cycles = cycles
        self.changed = False
        self.merged = self.dropped = self.straightened = self.rejected = self.switched = self.split = 0
        self.searches = 0              # Bi-RRT runs (a failure without one is the geometry's alone)
        self.stop_at = None if ctx.deadline is None else ctx.deadline - self.tuning.deadline_reserve
        self._configs = self._configurations(cycles)
        self._optimizers: dict = {}
        self._held: dict = {}
        self._tight_ctx: Optional[RunContext] = None
        self._switch_key = "switch"    # the fruitless key of the side switch running (switch_sides)

    # ------------------------------------------------------------------ bookkeeping
    def _time(self) -> None:
        if self.ctx.cancel is not None and self.ctx.cancel():
            self.ctx.check()  # raises PlanningCanceled: a canceled request stays canceled
        if self.stop_at is not None and time.monotonic() > self.stop_at:
            raise _OutOfTime()

    def _spent(self) -> bool:
        """Whether the running search (corner merges or folds) has tried its bound of candidate
        carries (then it starts no further change)."""
        spent = self.max_tries is not None and self.tries >= self.max_tries
        self.bounded = self.bounded or spent
        return spent

    def _configurations(self, cycles: list[Cycle]) -> list[Scene]:
        """The scene before each cycle (and after the last), the agent where the cycle starts."""
        out = []
        cur = self.scene
        for c in cycles:
            out.append(cur.with_agent_pose(Pose2D(*map(float, c.approach[0]))))
            cur = cur.with_object_pose(c.object_id, Pose2D(*map(float, c.place), c.yaw))
        out.append(cur)
        return out

    def _accept(self, candidate: list[Cycle], lo: int, hi: int, full_last: bool = False) -> bool:
        """Keep ``candidate`` (changed from cycle ``lo`` on; ``hi`` and ``full_last`` as for
        ``window_ok``) when the goal object still ends in its goal region and, when strict, the
        changed cycles pass the plan checker; else the checker sees them all at the end."""
        self._time()
        final = self._configurations(candidate)[-1].object(self.scene.goal_object).pose
        ok = self.scene.goal.contains(final.x, final.y, tolerance=self.opts.check_tolerance)
        if ok and self.strict:
            ok = self.window_ok(candidate, lo, hi, full_last)
        if not ok:
            self.rejected += 1
            return False
        self.cycles = candidate
        self._configs = self._configurations(candidate)
        self.changed = True
        return True

    def changes_ok(self) -> bool:
        """Whether every run of changed cycles passes the plan checker (the unchanged ones run
        as planned, in the configurations they were planned in)."""
        k = 0
        while k < len(self.cycles):
            if not self.cycles[k].changed:
                k += 1
                continue
            end = k
            while end + 1 < len(self.cycles) and self.cycles[end + 1].changed:
                end += 1
            if not self.window_ok(self.cycles, k, end, full_last=self.cycles[end].changed == "all"):
                return False
            k = end + 1
        return True

    def window_ok(self, candidate: list[Cycle], lo: int, hi: int, full_last: bool = False) -> bool:
        """Whether cycles ``lo..hi`` of ``candidate``, the last one up to its contact unless
        ``full_last``, pass the plan checker from the configuration before ``lo`` (which the
        candidate leaves as it was)."""
        if lo >= len(candidate):
            return True
        cfg = self._configs[lo]
        if hi >= len(candidate):  # the next cycle asked for does not exist: the last in full
            hi, full_last = len(candidate) - 1, True
        whole, last = candidate[lo:hi + 1], None
        if not full_last:
            whole, last = candidate[lo:hi], candidate[hi].approach
        builder = build_arrays(whole, candidate[lo].approach[0], last)
        times, agent, carried, offsets = builder.arrays()
        if self.stop_at is not None and time.monotonic() + _length(agent) / self.tuning.check_speed > self.stop_at:
            raise _OutOfTime()
        sub = Plan(scene_name=self.scene.name, seed=0, times=times, agent=agent, carried=carried,
                   offsets=offsets, steps=list(builder.steps), statistics=Statistics(),
                   reference_pick_and_place_count=0)
        report = checker.check_plan(self._near(cfg, sub), sub, self.opts)
        bad = [v for v in report.violations if v.kind != "goal"]
        if bad or report.truncated:
            log.debug("refinement: the plan checker turns down a change: %s", bad[0].message if bad else "")
            return False
        return True

    def _near(self, cfg: Scene, sub: Plan) -> Scene:
        """``cfg`` with only the bodies the checker could find touched by ``sub``: those within
        reach of its densified agent path (the agent's radius) or of a carried object's path
        (that object's radius); the rest are farther than any sample it takes could touch."""
        slack = 0.05 + self.opts.check_tolerance
        pts = geometry.densify(sub.agent, slack)
        carried = [i for i in range(len(sub)) if sub.carried[i]]
        held = {sub.carried[i] for i in carried}
        reach = max([self.scene.object(o).bounding_radius for o in held], default=0.0)
        held_pts = geometry.densify(sub.agent[carried] + sub.offsets[carried], slack) if carried else pts[:0]
        r = self.scene.agent.radius

        def near(body) -> bool:
            c = np.array([body.pose.x, body.pose.y])
            if float(np.hypot(*(pts - c).T).min()) - body.bounding_radius - r <= slack:
                return True
            far = float(np.hypot(*(held_pts - c).T).min()) if len(held_pts) else math.inf
            return far - body.bounding_radius - reach <= slack

        walls = tuple(w for w in cfg.walls if near(w))
        objects = tuple(o for o in cfg.objects if o.id in held or near(o))
        return dataclasses.replace(cfg, walls=walls, objects=objects)

    # ------------------------------------------------------------------ motions
    def _optimizer(self, cfg: Scene, oid: str):
        """The segment optimizer of ``oid`` in ``cfg`` (kept while ``cfg`` is one of the configurations)."""
        key = (id(cfg), oid)
        hit = self._optimizers.get(key)
        if hit is None or hit[0] is not cfg:
            hit = (cfg, segment_optimizer(cfg, oid, self.ctx))
            self._optimizers[key] = hit
        return hit[1]

    def _rigid(self, cfg: Scene, oid: str, obj_path: np.ndarray, delta: np.ndarray) -> Optional[np.ndarray]:
        """The agent's carry moving ``oid`` rigidly (offset ``delta``) along straight legs that
        follow ``obj_path``: the farthest point clear by a straight carry first, halving the
        reach; None when a leg between neighbouring points is not clear."""
        self.tries += self._counting
        opt = self._optimizer(cfg, oid)
        pts = _dedupe(obj_path)
        margin = self.opts.opt_margin

        def clear(points: np.ndarray) -> np.ndarray:
            return np.minimum(opt.agent_field.clearance_batch(points - delta), opt.object_field.clearance_batch(points))

        if len(pts) > 2 and float(clear(pts).min()) < margin:
            return None  # a point of the path itself is not clear with this grasp
        spacing = self.tuning.screen_step
        legs = [pts[0] - delta]
        a = 0
        while a < len(pts) - 1:
            b, tries = len(pts) - 1, 0
            while True:
                # Sampled first (a necessary condition, far cheaper), then exactly.
                if float(clear(geometry.densify(pts[[a, b]], spacing)).min()) >= margin:
                    res = opt.straight_carry(pts[a], pts[b], delta)
                    if res is not None:
                        self.ctx.stats.straight_carries += 1
                        break
                tries += 1
                if b == a + 1:
                    return None
                b = a + 1 if tries >= self.tuning.shortcut_tries else a + max(1, (b - a) // 2)
            legs.extend(res.agent[1:])
            a = b
        return np.array(legs)

    def _held_clear(self, cfg: Scene, cycle: Cycle, delta: np.ndarray) -> bool:
        """Whether every point of ``cycle``'s object path is clear in ``cfg`` with the grasp
        ``delta`` (a necessary condition of carrying it along that path; remembered)."""
        key = (id(cfg), id(cycle), delta.tobytes())
        hit = self._held.get(key)
        if hit is None or hit[0] is not cfg or hit[1] is not cycle:
            opt = self._optimizer(cfg, cycle.object_id)
            pts = cycle.carry + cycle.delta
            ok = float(np.minimum(opt.agent_field.clearance_batch(pts - delta),
                                  opt.object_field.clearance_batch(pts)).min()) >= self.opts.opt_margin
            hit = (cfg, cycle, ok)
            self._held[key] = hit
        return hit[2]

    def _out_of_contact(self, cfg: Scene, start: np.ndarray, ctx: Optional[RunContext] = None):
        """The agent's checker in ``cfg`` (with ``ctx``'s margins, else the refinement's) and its
        way out of contact from ``start``: ``[start]``, or ``[start, backed off]`` when it
        touches something; None when it cannot back off."""
        ctx = ctx or self.ctx
        chk = agent_checker(cfg, ctx)
        head = [np.asarray(start, dtype=float)]
        if not chk(*head[0]):
            out = back_off_point(cfg, chk, head[0], ctx.options)
            if out is None:
                return None
            head.append(out)
        return chk, head

    def _free_path(self, cfg: Scene, start: np.ndarray, targets: list[tuple[int, np.ndarray]]):
        """A straight way for the agent in ``cfg`` from ``start`` (backed off the object first when
        it touches one) to the first of ``targets`` (index, point) it reaches: (head, index) or None."""
        out = self._out_of_contact(cfg, start)
        if out is None:
            return None
        chk, head = out
        p = head[-1]
        for k, q in targets:
            self._time()
            if chk(*q) and chk.motion_free(p[0], p[1], q[0], q[1], self.opts.motion_step):
                return np.array(head), k
        return None

    def _spread(self, indices: list[int]) -> list[int]:
        """At most ``connect_tries`` of ``indices``, evenly spread, their order kept."""
        n = self.tuning.connect_tries
        if len(indices) <= n:
            return indices
        pick = np.linspace(0, len(indices) - 1, n).round().astype(int)
        return [indices[i] for i in dict.fromkeys(pick.tolist())]

    def _span_ends(self, object_path: np.ndarray, to_goal: bool) -> tuple[list[np.ndarray], int]:
        """Where a merged span's carry may end: its place; for the plan's last carry of the goal
        object also where its path first is ``goal_inset`` inside the goal region and the
        region's centre. With the index of the path's point where a carry along it may stop."""
        ends = [object_path[-1]]
        cut = len(object_path) - 1
        if to_goal:
            g = self.scene.goal
            inset = self._goal_inset()
            inside = np.flatnonzero((np.abs(object_path[:, 0] - g.x) <= g.size_x / 2 - inset)
                                    & (np.abs(object_path[:, 1] - g.y) <= g.size_y / 2 - inset))
            if len(inside):
                cut = int(inside[0])
                ends.append(object_path[cut])
            ends.append(np.array([g.x, g.y]))
        return ends, cut

    def _reconnect(self, cfg: Scene, start: np.ndarray, approach: np.ndarray,
                   search: bool = True) -> Optional[np.ndarray]:
        """``approach`` (to a contact) made to start at ``start``: backed off, then straight to
        one of its points (the latest first), then along it. Its last leg, to the contact, stays.
        Else (when ``search``) by Bi-RRT to its last point before the contact."""
        idx = self._spread(list(range(len(approach) - 2, 0, -1)))
        found = self._free_path(cfg, start, [(k, approach[k]) for k in idx])
        if found is not None:
            head, k = found
            return np.vstack([head, approach[k:]])
        if not search:
            return None
        out = self._out_of_contact(cfg, start)
        if out is None:
            return None
        chk, head = out
        if len(approach) < 3 or not chk(*approach[-2]):
            return None
        path = self._rrt(cfg, chk, head[-1], approach[-2])
        if path is None:
            return None
        return np.vstack([np.array(head[:-1]).reshape(-1, 2), path, approach[-1:]])

    def _approach_to(self, cfg: Scene, oid: str, contact: np.ndarray, old: np.ndarray,
                     search: bool = True) -> Optional[np.ndarray]:
        """An approach to a new ``contact`` of ``oid`` (at its place in ``cfg``) from where ``old``
        starts, ending as phase I's do (the backed-off point in front of the contact, then the
        contact): along ``old`` as far as needed and straight on, else (when ``search``) by Bi-RRT."""
        pre = contact + back_off_distance(self.opts) * normal_at(cfg, oid, contact)
        chk = agent_checker(cfg, self.ctx)
        if not chk(*pre):
            return None
        for k in self._spread(list(range(len(old) - 2, -1, -1))):
            self._time()
            p = old[k]
            if chk(*p) and chk.motion_free(p[0], p[1], pre[0], pre[1], self.opts.motion_step):
                return np.vstack([old[:k + 1], pre, contact])
        if not search:
            return None
        head = [old[0]]
        if not chk(*old[0]):
            out = back_off_point(cfg, chk, old[0], self.opts)
            if out is None:
                return None
            head.append(out)
        path = self._rrt(cfg, chk, head[-1], pre)
        if path is None:
            return None
        return np.vstack([np.array(head[:-1]).reshape(-1, 2), path, contact[None, :]])

    def _rrt(self, cfg: Scene, chk, start: np.ndarray, goal: np.ndarray) -> Optional[np.ndarray]:
        """The agent's Bi-RRT path in ``cfg``, as phase I plans its approaches (the request's
        generator gives its seeds)."""
        self._time()
        if not self.search:
            return None
        if not rrt.ReachMap(chk, cfg, start, near=[goal]).reachable([goal])[0]:
            return None  # no way there on the grid: the Bi-RRT would search until its time is up
        region = rrt.region_of(cfg, chk.footprint)
        step = max(self.opts.rrt_step_sizes[0], self.opts.phase1.reach_step)
        opts = self.opts.replace(rrt_time_limit=min(self.opts.rrt_time_limit, self.tuning.rrt_time_limit))
        self.searches += 1
        return rrt.plan_with_retries(chk, start, goal, region, step, opts, self.ctx.rng, self.ctx.stats,
                                     self.stop_at, self._time)

    # ------------------------------------------------------------------ changes
    def run(self) -> None:
        # A merge changes the neighbours of what it merged (another grasp, another release) and a
        # dropped or folded move leaves an object elsewhere: either may open merges a round before
        # could not make, so the rounds go on while they change something (at most ``rounds``).
        # A round that only dropped moves is followed by span merges alone (a drop joins the
        # object's moves on either side into one run); the corner merges and moves-once, the
        # costly part, found nothing in it and run again only after a merge.
        # Within a round the changes that pay most come first (span merges, drops), the costly
        # searches after them (corners, folds: bounded by ``max_tries``).
        self.switch_sides()
        spans_only = False
        for _ in range(self.tuning.rounds):
            before = (self.merged, self.dropped)
            self.merge_spans()
            self.drop_moves()
            self.absorb_small_moves()
            self.split_small_moves()
            self.merge_pushed_spans()
            if not spans_only:
                self.merge_corners()
                self.move_once()
            if (self.merged, self.dropped) == before:
                break
            spans_only = self.merged == before[0]
        # A small move the merges left: the side switch once more, from the refined plan.
        if self.switch_sides(late=True):
            self.merge_spans()
            self.drop_moves()
        self.straighten()

    def _with_next(self, cycles: list[Cycle], at: int, new: list[Cycle], resume: int,
                   search: bool = True) -> Optional[list[Cycle]]:
        """``cycles[:at] + new + cycles[resume:]`` with the approach of ``cycles[resume]`` made to
        start where ``new`` ends (None when that fails; ``search`` as for ``_reconnect``)."""
        rest = cycles[resume:]
        if rest:
            start = new[-1].release if new else cycles[at].approach[0]
            cfg = self._configurations(cycles[:at] + new)[-1]
            approach = self._reconnect(cfg, start, rest[0].approach, search)
            if approach is None:
                return None
            rest = [dataclasses.replace(rest[0], approach=approach, changed=rest[0].changed or "approach")] + rest[1:]
        return cycles[:at] + new + rest

    def _sweep(self, change, bounded: bool = False) -> None:
        """``change(i)`` at every cycle, staying at ``i`` while it changes something there
        (``bounded``: until the bound of tries is spent)."""
        i = 0
        while i < len(self.cycles) and not (bounded and self._spent()):
            if not change(i):
                i += 1

    def _run_end(self, i: int) -> int:
        """The last of the consecutive cycles from ``i`` that move the same object."""
        end = i
        while end + 1 < len(self.cycles) and self.cycles[end + 1].object_id == self.cycles[i].object_id:
            end += 1
        return end

    def merge_spans(self) -> None:
        self._sweep(self._merge_at)

    def _merge_at(self, i: int) -> bool:
        cycles = self.cycles
        first = cycles[i]
        end = self._run_end(i)
        cfg = self._configs[i]
        # The spans' candidate carries often end alike (the same place and release, other paths):
        # the next approach that could not be joined to such an end without a Bi-RRT run (no way
        # on the reach map) cannot be joined again.
        unjoined = set()
        for j in range(end, i, -1):
            span = cycles[i:j + 1]
            deltas = [first.delta]
            for c in span[1:]:
                if len(deltas) < self.tuning.offsets_tried and all(np.hypot(*(c.delta - d)) > 1e-6 for d in deltas):
                    deltas.append(c.delta)
            object_path = np.vstack([c.carry + c.delta for c in span])
            to_goal = j == len(cycles) - 1 and first.object_id == self.scene.goal_object
            for d in deltas:
                approach = None
                # A run of one object: the other objects stand in every cycle's configuration as
                # in the first's, so each cycle's own (remembered) answer holds here.
                along = all(self._held_clear(self._configs[k], cycles[k], d) for k in range(i, j + 1))
                for path in self._span_paths(cfg, first.object_id, d, first.pick, object_path, along, to_goal):
                    self._time()
                    carry = self._rigid(cfg, first.object_id, path, d)
                    if carry is None or len(carry) < 2:  # (a span back to its start is no carry)
                        continue
                    if approach is None:
                        approach = first.approach if d is first.delta else self._approach_to(
                            cfg, first.object_id, first.pick - d, first.approach)
                        if approach is None:
                            break
                    new = Cycle(approach, first.object_id, first.relocation, d.copy(), carry, first.yaw, "all")
                    end_key = (j, carry[-1].tobytes(), new.place.tobytes(), approach[0].tobytes())
                    if end_key in unjoined:
                        continue
                    searches = self.searches
                    cand = self._with_next(cycles, i, [new], j + 1)
                    if cand is None and self.searches == searches:
                        unjoined.add(end_key)
                    if cand is not None and self._accept(cand, i, i + 1):
                        self.merged += j - i
                        log.debug("refinement: steps %d..%d merged into one", i, j)
                        return True
        return False

    def merge_pushed_spans(self) -> None:
        """Spans of one object that still have a short move after the merges, absorbs and splits
        of the round (``_merge_pushed``): longest first."""
        def at(i: int) -> bool:
            for j in range(self._run_end(i), i, -1):
                to_goal = j == len(self.cycles) - 1 and self.cycles[i].object_id == self.scene.goal_object
                if any(_moved(c) < self.tuning.small_move for c in self.cycles[i:j + 1]) and \
                        self._merge_pushed(i, j, to_goal):
                    return True
            return False

        self._sweep(at)

    def _merge_pushed(self, i: int, j: int, to_goal: bool) -> bool:
        """Cycles ``i..j`` (a span of one object with a short move) as one straight carry pushed
        or pulled along its line, a grasp none of them held: the agent walks to it over a reach
        map when no straight way does (a short move is often where the plan's grasps could go
        no further, and another side of the object could)."""
        cycles = self.cycles
        first = cycles[i]
        oid = first.object_id
        cfg = self._configs[i]
        object_path = np.vstack([c.carry + c.delta for c in cycles[i:j + 1]])
        for end in self._span_ends(object_path, to_goal)[0]:
            for d in self._leg_grasps(cfg, oid, first, end - first.pick)[1:]:
                self._time()
                carry = self._rigid(cfg, oid, np.array([first.pick, end]), d)
                if carry is None or len(carry) < 2:
                    continue
                contact = first.pick - d
                approach = self._approach_to(cfg, oid, contact, first.approach, search=False)
                if approach is None:
                    pre = contact + back_off_distance(self.opts) * normal_at(cfg, oid, contact)
                    walk = self._grid_walk(cfg, first.approach[0], pre, anywhere=True)
                    if walk is None:
                        continue
                    approach = np.vstack([walk, contact[None, :]])
                new = Cycle(approach, oid, first.relocation, d.copy(), carry, first.yaw, "all")
                cand = self._with_next(cycles, i, [new], j + 1, search=False)
                if cand is not None and self._accept(cand, i, i + 1):
                    self.merged += j - i
                    log.debug("refinement: steps %d..%d merged into one carry with a new grasp", i, j)
                    return True
        return False

    def _span_paths(self, cfg: Scene, oid: str, delta: np.ndarray, pick: np.ndarray, object_path: np.ndarray,
                    along: bool, to_goal: bool) -> list[np.ndarray]:
        """Object paths tried for a merged span: straight from the pick, then along the span's
        own path (when ``along``). The plan's last carry of the goal object may end anywhere in
        the goal region: also where its path first is ``refinement.goal_inset`` inside the
        region, and at the region's centre."""
        ends, cut = self._span_ends(object_path, to_goal)
        # Both ends of a straight carry must be clear for the agent: one point each, first.
        opt = self._optimizer(cfg, oid)
        paths = [np.array([pick, e]) for e in ends
                 if opt.agent_field.clearance(*(e - delta)) >= self.opts.opt_margin]
        if along:
            paths.append(object_path)
            if to_goal:
                paths.append(object_path[:cut + 1])
                paths.append(np.vstack([object_path, ends[-1]]))
        return paths

    def merge_corners(self) -> None:
        """A run of three or more moves of one object that turns once (along a corridor, then into
        another): two straight carries meeting where the first move's line crosses the last's."""
        self._counting, self.tries = True, 0
        try:
            self._sweep(self._corner_at, bounded=True)
        finally:
            self._counting = False

    def _corner_at(self, i: int) -> bool:
        cycles = self.cycles
        first = cycles[i]
        end = self._run_end(i)
        tried = 0
        for b in range(end, i + 1, -1):   # longest runs first; three moves or more become two
            last = cycles[b]
            for corner in _corners(first.pick, first.place, last.pick, last.place, self.tuning.corner_snap):
                # Only corners the object alone fits count against the budget (that screen is
                # cheap): the longest runs' corners mostly lie inside walls, and would use it up
                # before the runs that turn once are reached.
                if not self._legs_fit(i, b, corner):
                    continue
                if tried >= self.tuning.corner_tries or self._spent():
                    return False
                tried += 1
                if self._two_legs(i, b, corner):
                    self.merged += b - i - 1
                    log.debug("refinement: steps %d..%d made two carries meeting at (%.3f, %.3f)", i, b, *corner)
                    return True
        return False

    def _two_legs(self, i: int, b: int, corner: np.ndarray) -> bool:
        """Replace cycles ``i..b`` by a carry from ``i``'s pick to ``corner`` and one from there to
        ``b``'s place, each with its own grasp (as planned, or pushing or pulling along the leg)."""
        cycles = self.cycles
        first, last = cycles[i], cycles[b]
        oid = first.object_id
        cfg = self._configs[i]
        if not self._legs_fit(i, b, corner):
            return False
        # Both legs' rigid carries first (exact, but far cheaper than the approaches): the second
        # leg starts with the object at the corner whatever the first leg's grasp.
        firsts = [(d, leg) for d in self._leg_grasps(cfg, oid, first, corner - first.pick)
                  if (leg := self._rigid(cfg, oid, np.array([first.pick, corner]), d)) is not None and len(leg) > 1]
        if not firsts:
            return False
        cfg2 = cfg.with_object_pose(oid, Pose2D(float(corner[0]), float(corner[1]), first.yaw))
        seconds = [(d, leg) for d in self._leg_grasps(cfg2, oid, last, last.place - corner)
                   if (leg := self._rigid(cfg2, oid, np.array([corner, last.place]), d)) is not None and len(leg) > 1]
        for d1, leg1 in firsts if seconds else ():
            self._time()
            approach1 = first.approach if d1 is first.delta else self._approach_to(
                cfg, oid, first.pick - d1, first.approach, search=False)
            if approach1 is None:
                continue
            c1 = Cycle(approach1, oid, first.relocation, d1.copy(), leg1, first.yaw, "all")
            for d2, leg2 in seconds:
                self._time()
                approach2 = self._second_approach(cfg2, oid, corner - d2, leg1[-1], last.approach)
                if approach2 is None:
                    continue
                c2 = Cycle(approach2, oid, last.relocation, d2.copy(), leg2, last.yaw, "all")
                cand = self._with_next(cycles, i, [c1, c2], b + 1)
                if cand is not None and self._accept(cand, i, i + 2):
                    return True
        return False

    def _legs_fit(self, i: int, b: int, corner: np.ndarray) -> bool:
        """Whether the object of cycles ``i..b`` alone fits the two legs through ``corner``
        (sampled: a necessary condition, and cheap; the run is of one object, so the others
        stand as in the first move throughout)."""
        first, last = self.cycles[i], self.cycles[b]
        legs = geometry.densify(np.array([first.pick, corner, last.place]), self.tuning.screen_step)
        field = self._optimizer(self._configs[i], first.object_id).object_field
        return float(field.clearance_batch(legs).min()) >= self.opts.opt_margin

    def _second_approach(self, cfg: Scene, oid: str, contact: np.ndarray, start: np.ndarray,
                         planned: np.ndarray) -> Optional[np.ndarray]:
        """The way from ``start`` to the second leg's ``contact``: the planned approach of the
        run's last move re-aimed at it and made to start at ``start`` (it knows the way round),
        by straight connections only (no search: a corner that needs one is left alone)."""
        aimed = self._approach_to(cfg, oid, contact, planned, search=False)
        if aimed is None:
            return None
        if np.hypot(*(aimed[0] - start)) <= 1e-9:
            return aimed
        return self._reconnect(cfg, start, aimed, search=False)

    def _leg_grasps(self, cfg: Scene, oid: str, cycle: Cycle, move: np.ndarray) -> list[np.ndarray]:
        """Grasps for a straight leg along ``move``: the cycle's own, then the agent right behind
        the object (pushing) and right in front of it (pulling), touching it."""
        out = [cycle.delta]
        length = float(np.hypot(*move))
        if length < 1e-9:
            return out
        u = move / length
        boxes = cfg.object(oid).world_boxes()
        centre = np.array([cfg.object(oid).pose.x, cfg.object(oid).pose.y])
        for side in (1.0, -1.0):
            t = _touch_distance(boxes, centre, -side * u, cfg.agent.radius)
            if t is not None:
                d = side * t * u
                if all(np.hypot(*(d - o)) > 1e-6 for o in out):
                    out.append(d)
        return out

    def move_once(self) -> None:
        """An object moved at cycles a and b (other objects' cycles between): carry it to its
        second place at a, drop b."""
        self._counting, self.tries = True, 0
        try:
            self._move_once_all()
        finally:
            self._counting = False

    def _move_once_all(self) -> None:
        a = 0
        while a < len(self.cycles) and not self._spent():
            done = False
            oid = self.cycles[a].object_id
            for b in range(a + 2, len(self.cycles)):
                if self.cycles[b].object_id != oid:
                    continue
                if self._move_once(a, b):
                    done = True
                break
            if not done:
                a += 1

    def _move_once(self, a: int, b: int) -> bool:
        cycles = self.cycles
        first, second = cycles[a], cycles[b]
        cfg = self._configs[a]
        target = second.place
        if not self._others_clear(cycles[a + 1:b], first.object_id, target, first.yaw):
            return False
        for path in (np.array([first.pick, target]), np.vstack([first.carry + first.delta, target])):
            self._time()
            carry = self._rigid(cfg, first.object_id, path, first.delta)
            if carry is None:
                continue
            new = Cycle(first.approach, first.object_id, first.relocation, first.delta, carry, first.yaw, "all")
            cand = self._with_next(cycles, a, [new], a + 1)
            if cand is None:
                continue
            cand = self._with_next(_marked(cand, a + 1, b), b, [], b + 1)
            if cand is not None and self._accept(cand, a, len(cand) - 1, full_last=True):
                self.merged += 1
                log.debug("refinement: the second move of %s (step %d) folded into step %d", first.object_id, b, a)
                return True
        return False

    def drop_moves(self) -> None:
        k = len(self.cycles) - 1
        while k >= 0:
            c = self.cycles[k]
            later = any(o.object_id == c.object_id for o in self.cycles[k + 1:])
            if not later and self._drop(k):
                k = min(k, len(self.cycles)) - 1
                continue
            k -= 1

    def _drop(self, k: int) -> bool:
        cycles = self.cycles
        c = cycles[k]
        if c.object_id == self.scene.goal_object and not self.scene.goal.contains(
                *c.pick, tolerance=self.opts.check_tolerance):
            return False
        if not self._others_clear(cycles[k + 1:], c.object_id, c.pick, c.yaw):
            return False
        cand = self._with_next(cycles, k, [], k + 1)
        if cand is not None:
            cand = _marked(cand, k, len(cand))
        if cand is None:
            return False
        if self._accept(cand, k, len(cand) - 1, full_last=True):
            self.dropped += 1
            log.debug("refinement: step %d (%s) dropped", k, c.object_id)
            return True
        return False

    def absorb_small_moves(self) -> None:
        self._sweep(self._absorb_at)

    def _absorb_at(self, k: int) -> bool:
        """Cycle ``k``, when it moves its object by less than ``refinement.small_move`` and
        another cycle moves the same object, made part of that one or of the later ones
        (``_absorbed``).
        The span merges miss these: their direct carry needs a new approach, which straight
        lines rarely give between the blocks of a grid puzzle. Each candidate is checked by the
        plan checker before it is kept."""
        if _moved(self.cycles[k]) >= self.tuning.small_move:
            return False
        for cand, lo, hi, full_last in self._absorbed(k):
            self._time()
            # Checked now even when the others wait for the end: most are turned down, and one
            # bad change would send the whole pass round again, strict.
            if cand is not None and self._near_valid(self._configs[lo], cand[lo]) \
                    and (self.strict or self.window_ok(cand, lo, hi, full_last)) \
                    and self._accept(cand, lo, hi, full_last):
                self.merged += 1
                log.debug("refinement: the small move %d absorbed into its neighbour", k)
                return True
        return False

    def _absorbed(self, k: int):
        """Candidates without cycle ``k`` (its object moved by ``e``), made one at a time, each
        with the window to check (``window_ok``'s lo, hi, full_last):

        * the next cycle's grasp also carries the object over ``e``, reached from cycle ``k``'s
          contact by the old way shifted by ``-e`` (the same path relative to the object), or as
          the agent walked (cycle ``k``'s carry now without the object, the next approach) with
          its last leg ending at the shifted contact, or by the old way and straight on to it;
        * the previous cycle's grasp carries it ``e`` further;
        * the object stays where it was, and every later cycle of it holds it ``e`` nearer to
          the agent's same path (its grasp offset less ``e``; the agent's paths unchanged): for
          a move that only eased the object off a wall, the rest of the plan ``e`` to one side;
        * the object's next grasp after other objects' moves carries it over ``e`` first.
        """
        cycles = self.cycles
        c = cycles[k]
        e = c.place - c.pick
        n = cycles[k + 1] if k + 1 < len(cycles) else None
        if n is not None and n.object_id == c.object_id and self._carry_clear(k, c.object_id, c.pick, n.pick, n.delta):
            carry = np.vstack([self._straight(self._configs[k], c.object_id, c.pick, n.pick, n.delta), n.carry[1:]])

            def ways():
                yield np.vstack([c.approach, (n.approach - e)[1:]])
                yield np.vstack([c.approach, c.carry[1:], n.approach[1:-1], carry[:1]])
                yield self._approach_to(self._configs[k], c.object_id, carry[0],
                                        np.vstack([c.approach, n.approach[1:]]), search=False)

            for approach in ways():
                if approach is not None:
                    new = Cycle(approach, c.object_id, n.relocation, n.delta.copy(), carry, n.yaw, "all")
                    yield cycles[:k] + [new] + cycles[k + 2:], k, k + 1, False
        if k > 0 and cycles[k - 1].object_id == c.object_id:
            p = cycles[k - 1]
            # The plan's last move of the goal object (a nudge into the goal region): the
            # previous grasp may also end at the region's nearest point ``goal_inset`` inside.
            ends = [c.place]
            if k == len(cycles) - 1 and c.object_id == self.scene.goal_object:
                ends.append(self._into_goal(p.place))
            for end in ends:
                if end is not None and self._carry_clear(k - 1, c.object_id, c.pick, end, p.delta):
                    tail = self._straight(self._configs[k - 1], c.object_id, p.place, end, p.delta)
                    new = Cycle(p.approach, c.object_id, p.relocation, p.delta.copy(),
                                np.vstack([p.carry, tail[1:]]), p.yaw, "all")
                    yield self._with_next(cycles, k - 1, [new], k + 1, search=False), k - 1, k, False
        later = [i for i in range(k + 1, len(cycles)) if cycles[i].object_id == c.object_id]
        if later and self._offset_clear(k, later, e):
            # The agent's way to the next contact: as it walked (its carry now without the
            # object, then on: right after a pull), else from in front of cycle k's contact
            # straight to the next approach (after a push), else from cycle k's start.
            n = cycles[k + 1]
            walked = [dataclasses.replace(n, approach=np.vstack([c.approach, c.carry[1:], n.approach[1:]]))]

            def from_front():
                way = self._reconnect(self._configs[k], c.approach[-2], n.approach, search=False) \
                    if len(c.approach) > 2 else None
                return None if way is None else \
                    cycles[:k] + [dataclasses.replace(n, approach=np.vstack([c.approach[:-2], way]))] + cycles[k + 2:]

            for cand in (cycles[:k] + walked + cycles[k + 2:], from_front,
                         lambda: self._with_next(cycles, k, [], k + 1, search=False)):
                cand = cand() if callable(cand) else cand
                if cand is not None:
                    yield cand[:k] + [dataclasses.replace(o, delta=o.delta - e if o.object_id == c.object_id
                                                          else o.delta, changed="all") for o in cand[k:]], \
                        k, len(cand) - 1, True
        if later and later == list(range(k + 1, len(cycles))) and self._touches(cycles[k + 1], -e):
            # The plan's last run of the object, from a lift the next grasp does not need (its
            # agent pinned between a wall and a block, the grasp sliding along the face): the
            # object stays and the next move holds it ``e`` nearer to its agent's same path.
            # Each later move then takes ``e`` up along its carry (evenly by arc length: the plan
            # goes on as it was from its place), else holds the object ``e`` nearer too (where
            # that is still a touch), else is the same move ``e`` to one side. The approaches end
            # at the contacts as moved, along the old ones as far as a straight line allows
            # (moved whole, they would cross the wall the lift was off).
            n = cycles[k + 1]
            cand = cycles[:k] + [dataclasses.replace(n, approach=np.vstack([c.approach, c.carry[1:], n.approach[1:]]),
                                                     delta=n.delta - e, changed="all")]
            for i in range(k + 2, len(cycles)):
                o = cycles[i]
                cfg = self._configurations(cand)[-1]
                old = np.vstack([cand[-1].release, o.approach[1:]])
                unmoved = np.array_equal(cand[-1].release, cycles[i - 1].release)
                run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(o.carry, axis=0).T))])
                left = (1.0 - run / run[-1])[:, None] if run[-1] > 0 else np.ones((len(run), 1))
                ways = [("taken up", o.delta, o.carry - e * left)]
                if self._touches(o, -e):
                    ways.append(("held", o.delta - e, o.carry))
                ways.append(("moved", o.delta, o.carry - e))
                new = None
                for how, delta, carry in ways:
                    approach = o.approach if how == "held" and unmoved else \
                        self._approach_to(cfg, o.object_id, carry[0], old, search=False)
                    if approach is not None:
                        new = dataclasses.replace(o, approach=approach, delta=delta, carry=carry, changed="all")
                        break
                if new is None:
                    break
                cand.append(new)
                if how == "taken up":
                    yield cand + cycles[i + 1:], k, len(cand) - 1, True
                    break
            else:
                yield cand, k, len(cand) - 1, True
        if later and later[0] > k + 1:
            # The object's next grasp, after moves of other objects, carries it over ``e`` first
            # (a lift off a wall before a relocation): its approach ends at the shifted contact.
            m, o = later[0], cycles[later[0]]
            if self._carry_clear(m, c.object_id, c.pick, o.pick, o.delta):
                carry = np.vstack([self._straight(self._configs[m], c.object_id, c.pick, o.pick, o.delta),
                                   o.carry[1:]])
                dropped = self._with_next(cycles, k, [], k + 1, search=False)
                if dropped is None:
                    # Else the agent walks to cycle k's contact as before and on from there.
                    nxt = cycles[k + 1]
                    way = self._reconnect(self._configs[k], c.approach[-1], nxt.approach, search=False)
                    if way is not None:
                        dropped = cycles[:k] + [dataclasses.replace(nxt, approach=np.vstack([c.approach[:-1], way]),
                                                                    changed="all")] + cycles[k + 2:]
                if dropped is not None:
                    cfg = self._configurations(dropped[:m - 1])[-1]
                    approach = self._approach_to(cfg, c.object_id, carry[0], o.approach, search=False)
                    if approach is not None:
                        new = Cycle(approach, o.object_id, o.relocation, o.delta.copy(), carry, o.yaw, "all")
                        yield _marked(dropped[:m - 1], k, m - 1) + [new] + dropped[m:], k, m - 1, True

    def split_small_moves(self) -> None:
        if self.tuning.split_window > 1:
            self._sweep(self._split_at)

    def _split_at(self, k: int) -> bool:
        """Cycle ``k``, when it moves its object by less than ``refinement.small_move``, and
        moves of the same object next to it (windows of up to ``split_window`` moves in a row,
        the smallest windows first) made moves of equal length along the same object path: one
        move fewer (the shortest left out) in any window first, then as many. What absorbing
        misses: a grasp with a few centimetres of room per carry (pulls in a corridor) can take
        neither a small move's share nor its neighbour's, but an even share of theirs."""
        cycles = self.cycles
        c = cycles[k]
        if _moved(c) >= self.tuning.small_move:
            return False
        first, last = k, k
        while first > 0 and cycles[first - 1].object_id == c.object_id:
            first -= 1
        while last + 1 < len(cycles) and cycles[last + 1].object_id == c.object_id:
            last += 1
        windows = [(a, a + w - 1) for w in range(2, self.tuning.split_window + 1)
                   for a in range(max(first, k - w + 1), min(k, last - w + 1) + 1)]
        for fewer in (True, False):
            for a, b in windows:
                # What a window gave nothing for it gives nothing again (later rounds, the
                # checking pass) while its moves, and the ways in and out, are as they were.
                key = ("split", fewer, cycles[a].approach[0].tobytes(),
                       cycles[b + 1].approach[-1].tobytes() if b + 1 < len(cycles) else b"",
                       tuple(np.concatenate([x.pick, x.place, x.delta]).tobytes() for x in cycles[a:b + 1]))
                if key in self.fruitless:
                    continue
                self.fruitless.add(key)
                for held in ("object", "agent"):
                    self._time()
                    made = self._split(a, b, fewer, held)
                    if made is None:
                        continue
                    cand, hi, full_last = made
                    if all(self._near_valid(self._configs[a], cand[i]) for i in range(a, hi + 1)) \
                            and (self.strict or self.window_ok(cand, a, hi, full_last)) \
                            and self._accept(cand, a, hi, full_last):
                        self.fruitless.discard(key)
                        self.merged += fewer
                        self.split += 1
                        log.debug("refinement: moves %d-%d cut evenly into %d (grasps as the %s held them)",
                                  a, b, b - a + 1 - fewer, held)
                        return True
        return False

    def _split(self, a: int, b: int, fewer: bool, held: str):
        """Cycles ``a..b``'s object path cut into pieces of equal length, one per kept cycle (all,
        or all but the shortest move's), each carried from the contact of that cycle:

        * ``held="object"``: the same grasp offset, the approach the old one moved with the
          object (the same path relative to it), after those of the cycles left out just before
          it, moved likewise (each begins where the one before ends): the agent follows the
          object (pushes along a corridor);
        * ``held="agent"``: where the agent stood (moved along the object's normal there to
          touch it; for the shortest move, where it stood for its neighbour), reached from the
          release before: the agent pulls within a pocket of its own, sliding its grasp along
          the object.

        Returns (candidate, hi, full_last) for ``window_ok``, or None when a piece would be
        small or an approach cannot be made."""
        run = self.cycles[a:b + 1]
        oid = run[0].object_id
        keep = list(range(len(run)))
        shortest = int(np.argmin([_moved(c) for c in run]))
        if fewer:
            keep.remove(shortest)
        # Where the agent stood for the shortest move it had no room to carry further: in its
        # place, its neighbour's position.
        stood = [g if g != shortest else (g + 1 if g + 1 < len(run) else g - 1) for g in keep]
        path = _dedupe(np.vstack([run[0].pick[None, :]] + [c.carry[1:] + c.delta for c in run]))
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
        n = len(keep)
        if n == 0 or arc[-1] / n < self.tuning.small_move:
            return None
        cuts = np.linspace(0.0, arc[-1], n + 1)

        def at(t: float) -> np.ndarray:
            return np.array([np.interp(t, arc, path[:, 0]), np.interp(t, arc, path[:, 1])])

        # First each piece's grasp and a screen of its carry (cheap), then the approaches.
        pieces = []
        for i, g in enumerate(keep):
            start = at(cuts[i])
            inner = path[(arc > cuts[i] + 1e-9) & (arc < cuts[i + 1] - 1e-9)]
            piece = np.vstack([start[None, :], inner, at(cuts[i + 1])[None, :]])
            contact = run[g].pick - run[g].delta + (start - run[g].pick) if held == "object" else \
                self._touching(a, run[stood[i]], start)
            if contact is None or not self._carry_screened(a, oid, piece, start - contact):
                return None
            pieces.append((start, piece, contact))
        new: list[Cycle] = []
        for i, g in enumerate(keep):
            c = run[g]
            start, piece, contact = pieces[i]
            if held == "object":
                parts = [run[d].approach + (start - run[d].pick) for d in range(keep[i - 1] + 1 if i else 0, g + 1)]
                approach = np.vstack([parts[0]] + [p[1:] for p in parts[1:]])
            else:
                # The first piece from another position: by the first move's way to its contact.
                lead = run[0].approach[:-1] if not new and stood[0] != 0 else run[0].approach[:0]
                way = self._way_to(a, run[stood[i]], start, contact,
                                   new[-1].release if new else run[0].approach[-1 if len(lead) else 0])
                if way is None:
                    return None
                approach = np.vstack([lead, way])
            new.append(Cycle(approach, oid, c.relocation, start - contact, piece - (start - contact), c.yaw, "all"))
        if float(np.hypot(*(new[-1].release - run[-1].release))) < 1e-9:
            return self.cycles[:a] + new + self.cycles[b + 1:], a + n - 1, True   # the next approach stays
        cand = self._with_next(self.cycles, a, new, b + 1, search=False)
        if cand is None:
            return None
        return (cand, a + n, False) if a + n < len(cand) else (cand, a + n - 1, True)

    def _carry_screened(self, at: int, oid: str, piece: np.ndarray, delta: np.ndarray) -> bool:
        """Cheap necessary test of carrying ``oid`` along ``piece`` with the grasp ``delta`` in the
        configuration before cycle ``at``: agent and object clear of the walls and the other
        objects within the checker's tolerance, at ``refinement.screen_step``."""
        opt = self._optimizer(self._configs[at], oid)
        pts = geometry.densify(piece, self.tuning.screen_step)
        tol = -self.opts.check_tolerance
        return float(opt.object_field.clearance_batch(pts).min()) >= tol and \
            float(opt.agent_field.clearance_batch(pts - delta).min()) >= tol

    def _touching(self, a: int, c: Cycle, start: np.ndarray) -> Optional[np.ndarray]:
        """Where the agent stood at ``c``'s grasp, moved along the object's normal there until
        it touches the object standing at ``start`` (None when it cannot)."""
        moved = start - c.pick
        if float(np.hypot(*moved)) < 1e-9:
            return c.carry[0].copy()
        cfg = self._configs[a].with_object_pose(c.object_id, Pose2D(float(start[0]), float(start[1]), c.yaw))
        n = normal_at(cfg, c.object_id, c.carry[0])
        inside = c.carry[0] - (float(np.hypot(*moved)) + 0.01) * n
        t = _touch_distance(cfg.object(c.object_id).world_boxes(), inside, n, self.scene.agent.radius)
        return None if t is None else inside + t * n

    def _way_to(self, a: int, c: Cycle, start: np.ndarray, contact: np.ndarray, release: np.ndarray):
        """The agent's approach from ``release`` to ``contact`` on ``c``'s object standing at
        ``start``: ``c``'s own when nothing moved, else ``c``'s ending at that contact and joined
        straight from ``release`` (backed off), else a grid walk; None when none is clear."""
        if float(np.hypot(*(start - c.pick))) < 1e-9 and float(np.hypot(*(release - c.approach[0]))) < 1e-9:
            return c.approach
        cfg = self._configs[a].with_object_pose(c.object_id, Pose2D(float(start[0]), float(start[1]), c.yaw))
        pre = contact + back_off_distance(self.opts) * normal_at(cfg, c.object_id, contact)
        approach = self._reconnect(cfg, release, np.vstack([c.approach[:-2], pre, contact]), search=False)
        if approach is None:
            walk = self._grid_walk(cfg, release, pre)
            approach = None if walk is None else np.vstack([walk, contact[None, :]])
        return approach

    def _grid_walk(self, cfg: Scene, start: np.ndarray, goal: np.ndarray,
                   anywhere: bool = False) -> Optional[np.ndarray]:
        """The agent's way in ``cfg`` from ``start`` (backed off first when it touches something)
        to ``goal`` over a ``switch_cell`` reach map round both (``anywhere``: over the start's
        whole component), shortcut; None when there is none. For short walks round a corner that
        no straight line makes, without random numbers."""
        out = self._out_of_contact(cfg, start)
        if out is None:
            return None
        chk, head = out
        if not chk(*goal):
            return None
        t = self.tuning
        if anywhere:
            reach = rrt.ReachMap(chk, cfg, head[-1], cell=t.switch_cell, near=[goal])
        else:
            lo = np.minimum(head[-1], goal) - t.split_walk_margin
            hi = np.maximum(head[-1], goal) + t.split_walk_margin
            reach = rrt.ReachMap(chk, cfg, head[-1], cell=t.switch_cell, window=(lo[0], hi[0], lo[1], hi[1]))
        nodes = reach.path(head[-1], goal)
        if nodes is None:
            return None
        walk = _shortcut(chk, np.vstack([head[-1:], nodes, goal[None, :]]), self.opts.motion_step)
        return np.vstack([np.array(head[:-1]).reshape(-1, 2), walk])

    def _goal_inset(self) -> float:
        """``refinement.goal_inset``, at most a quarter of the goal region."""
        g = self.scene.goal
        return min(self.tuning.goal_inset, g.size_x / 4, g.size_y / 4)

    def _into_goal(self, p: np.ndarray) -> Optional[np.ndarray]:
        """The point of the goal region nearest ``p``, ``refinement.goal_inset`` inside it (at most a
        quarter of the region); None when ``p`` is already in the region (the heading is not
        changed: a region that asks for another one is left to the plan's own move)."""
        g = self.scene.goal
        if g.yaw is not None or g.contains(float(p[0]), float(p[1]), tolerance=0.0):
            return None
        inset = self._goal_inset()
        return np.array([np.clip(p[0], g.x - g.size_x / 2 + inset, g.x + g.size_x / 2 - inset),
                         np.clip(p[1], g.y - g.size_y / 2 + inset, g.y + g.size_y / 2 - inset)])

    def _carry_clear(self, at: int, oid: str, a: np.ndarray, b: np.ndarray, delta: np.ndarray) -> bool:
        """Cheap necessary test of a straight carry of ``oid`` from ``a`` to ``b`` (grasp offset
        ``delta``) in the configuration before cycle ``at``: agent and object clear of the walls
        and the other objects within the checker's tolerance, at ``refinement.screen_step``."""
        return self._carry_screened(at, oid, np.array([a, b]), delta)

    def _near_valid(self, cfg: Scene, cycle: Cycle) -> bool:
        """Cheap necessary test of a changed ``cycle`` starting in ``cfg``: its approach and carry
        clear of the walls and the other objects for the agent, and its carried object clear of
        them, within the checker's tolerance, at samples ``refinement.screen_step`` apart (the
        plan checker costs a hundred times more)."""
        opt = self._optimizer(cfg, cycle.object_id)
        tol = -self.opts.check_tolerance
        step = self.tuning.screen_step
        walk = geometry.densify(np.vstack([cycle.approach, cycle.carry]), step)
        if float(opt.agent_field.clearance_batch(walk).min()) < tol:
            return False
        return float(opt.object_field.clearance_batch(geometry.densify(cycle.carry + cycle.delta, step)).min()) >= tol

    def _touches(self, o: Cycle, shift: np.ndarray) -> bool:
        """Whether cycle ``o``'s agent, where it grasps, still touches its object moved by
        ``shift`` (within the checker's tolerance)."""
        body = self.scene.object(o.object_id)
        at = o.pick + shift
        boxes = body.world_boxes(Pose2D(float(at[0]), float(at[1]), o.yaw))
        gap = geometry.discs_clearance(o.carry[:1], self.scene.agent.radius, boxes)[0]
        return abs(gap) <= self.opts.check_tolerance

    def _offset_clear(self, k: int, later: list[int], e: np.ndarray) -> bool:
        """Cheap necessary test of ``_absorbed``'s last candidate: each grasp of ``later`` with
        its offset less ``e`` still a touch, and each carry with the object ``e`` short of where
        it was clear of the walls and the other objects, within the checker's tolerance (carries
        sampled every ``refinement.screen_step``)."""
        body = self.scene.object(self.cycles[k].object_id)
        tol = self.opts.check_tolerance
        for i in later:
            o = self.cycles[i]
            boxes = body.world_boxes(Pose2D(float(o.pick[0]), float(o.pick[1]), o.yaw))
            gap = geometry.discs_clearance((o.pick - o.delta + e)[None, :], self.scene.agent.radius, boxes)[0]
            if abs(gap) > tol:
                return False
            field = self._optimizer(self._configs[i], o.object_id).object_field
            pts = geometry.densify(o.carry + o.delta - e, self.tuning.screen_step)
            if float(field.clearance_batch(pts).min()) < -self.opts.check_tolerance:
                return False
        return True

    def _straight(self, cfg: Scene, oid: str, a: np.ndarray, b: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """The agent's positions carrying ``oid`` (offset ``delta``) straight from ``a`` to ``b``:
        the optimizer's carry, else (an object that starts against a wall has no clearance to
        screen it with) the straight line sampled every ``motion_step``, for the checker to judge."""
        carry = self._rigid(cfg, oid, np.array([a, b]), delta)
        if carry is None:
            carry = geometry.densify(np.array([a, b]) - delta, self.opts.motion_step)
        return carry

    def _others_clear(self, cycles: list[Cycle], oid: str, where: np.ndarray, yaw: float) -> bool:
        """Cheap necessary test that ``cycles`` keep clear of ``oid`` standing at ``where``: the
        agent by the RRT margin, the carried objects by the optimizer's (sampled every
        ``optimizer.straight_check_step``, less half of it)."""
        body = self.scene.object(oid)
        boxes = body.world_boxes(Pose2D(float(where[0]), float(where[1]), yaw))
        step = self.opts.optimizer.straight_check_step
        disc = geometry.ClearanceField.build(geometry.Footprint.disc(self.scene.agent.radius), boxes)
        for c in cycles:
            if c.object_id == oid:
                return False
            agent = geometry.densify(np.vstack([c.approach[1:], c.carry]), step)
            if float(disc.clearance_batch(agent).min()) - 0.5 * step < min(self.opts.path_margin, self.opts.opt_margin):
                return False
            held = self.scene.object(c.object_id)
            fp = geometry.Footprint.of_boxes(held.world_boxes(), held.pose.x, held.pose.y)
            field = geometry.ClearanceField.build(fp, boxes)
            if float(field.clearance_batch(geometry.densify(c.carry + c.delta, step)).min()) - 0.5 * step \
                    < self.opts.opt_margin:
                return False
        return True

    def switch_sides(self, spot: Optional[np.ndarray] = None, late: bool = False) -> bool:
        """The goal object's last run of moves, when ``switch_small`` of them are small: carry it
        further along the move before them (past where it turns) until the agent can walk to
        where it stands at the plan's end, then plan the rest with phase I from there. Also
        without ``search`` (the contact-tight retry's repaired plans): the walk round is the
        reach map's grid path, and phase I's own Bi-RRT calls are bounded by ``switch_seconds``.
        With a ``spot`` (``switch_early``: the cycles are phase I's trajectory so far) the agent is
        to walk there instead, and the rest is kept when it does not lift the object again.
        ``late`` (after the merges, when ``switch_late`` small moves survived them): the
        run's earlier long moves (``switch_long``) are carried further too, the latest first (the
        object may have to go further on before a turn than the move just before the small ones
        took it: into a room whose one door the agent must get round it from), and each carry
        first tries to go straight on into the goal region, then to stop where one straight carry
        takes it there. Whether it switched."""
        t = self.tuning
        goal = self.scene.goal_object
        cycles = self.cycles
        last = len(cycles) - 1
        if t.switch_small <= 0 or last < 1 or cycles[last].object_id != goal:
            return False
        first = last
        while first > 0 and cycles[first - 1].object_id == goal:
            first -= 1
        small = [k for k in range(first, last + 1) if _moved(cycles[k]) < t.small_move]
        needed = t.switch_watch if spot is not None else t.switch_late if late else t.switch_small
        self._switch_key = "late switch" if late else "switch"
        if needed <= 0 or len(small) < needed or small[0] == first or self._switch_key in self.fruitless:
            return False
        # A switch that finds nothing finds nothing again in the checking pass (it starts from
        # the same cycles): that pass skips it.
        self.fruitless.add(self._switch_key)
        ats = [small[0] - 1]       # the moves carried further
        if late:
            long_move = max(t.small_move, t.switch_long)
            ats += [k for k in range(small[0] - 2, first - 1, -1) if _moved(cycles[k]) >= long_move]
        runs = [0]                 # phase I runs, over all of them
        for at in ats:
            # On the way the move was going: from a point ``switch_reach`` back along its path
            # (its last leg may already turn); late, also the way its last ``switch_step`` went
            # (out of a door it came through on a bend). Along an axis when that is within
            # ``corner_snap``.
            ways = [self._heading(cycles[at], t.switch_reach)]
            if late:
                ways.append(self._heading(cycles[at], t.switch_step))
            tried: list[np.ndarray] = []
            for u in ways:
                if u is None or any(float(np.dot(u, v)) > math.cos(math.radians(1.0)) for v in tried):
                    continue
                tried.append(u)
                if self._switch_from(at, u, spot, runs, late):
                    return True
                if runs[0] >= t.switch_tries:
                    return False
        return False

    def _heading(self, c: Cycle, back: float) -> Optional[np.ndarray]:
        """The unit way cycle ``c``'s object went over the last ``back`` of its path (snapped to
        an axis within ``corner_snap``); None when it did not move."""
        path = c.carry + c.delta
        run = np.cumsum(np.hypot(*np.diff(path[::-1], axis=0).T))
        k = int(np.searchsorted(run, back))
        way = path[-1] - path[::-1][min(k + 1, len(path) - 1)]
        if float(np.hypot(*way)) < 1e-9:
            return None
        return _snap(way / float(np.hypot(*way)), self.tuning.corner_snap)

    def _switch_from(self, at: int, u: np.ndarray, spot: Optional[np.ndarray], runs: list[int],
                     late: bool = False) -> bool:
        """The side switch carrying cycle ``at`` further along ``u`` (``switch_sides``); whether it
        switched. ``runs[0]`` counts the phase I runs."""
        t = self.tuning
        goal = self.scene.goal_object
        cycles = self.cycles
        prev = cycles[at]
        early = spot is not None
        if spot is None:
            spot = cycles[-1].release   # where the agent stood at the end: past the turn
        n = np.array([-u[1], u[0]])
        # Where the straight-on carries start: the place, or a sidestep from it when the agent
        # stands in a passage exactly as wide as it, off its centre line (straight on it would
        # graze a jamb at once).
        origin = prev.place
        if not self._carry_clear(at, goal, origin, origin + min(t.switch_step, t.switch_reach) * u, prev.delta):
            origin = self._sidestep(at, prev, u, n, farthest=late)
        if late and (self._straight_home(at, origin, u) or self._push_further(at, u, origin)):
            return True

        def window(start: np.ndarray) -> tuple:
            # A neighbourhood of the release and the spot: a way round that leaves it is missed.
            lo, hi = np.minimum(start, spot) - t.switch_window, np.maximum(start, spot) + t.switch_window
            return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))

        def placed(further: float, side: float) -> Optional[np.ndarray]:
            ahead = origin + further * u
            return ahead if side == 0.0 else self._aside(at, prev, origin, ahead, side * n)

        def walkable(place: np.ndarray):
            """(configuration, agent checker, way out of contact, reach map) when the agent,
            released with the object there, can walk to the spot; else None."""
            released = self._released(at, place)
            if released is None:
                return None
            cfg, chk, head = released
            reach = rrt.ReachMap(chk, cfg, head[-1], cell=t.switch_cell, window=window(head[-1]))
            if not chk(*spot) or not reach.reachable([spot])[0]:
                return None
            return cfg, chk, head, reach

        sides = [0.0, -1.0, 1.0]   # straight on, then as far to either side as the carry stays clear
        step = t.switch_step
        before = 0.0               # the further carry tried last
        furthers = list(np.arange(step, t.switch_reach + 1e-9, step))
        if not furthers or furthers[-1] < t.switch_reach - 1e-9:
            furthers.append(t.switch_reach)   # the farthest is tried too
        for further in furthers:
            self._time()
            last = not self._carry_clear(at, goal, origin, origin + further * u, prev.delta)
            if last:
                # The farthest clear carry short of that (halved to 1 mm) is the last one tried.
                lo, hi = _halved(before, further, lambda x: self._carry_clear(
                    at, goal, origin, origin + x * u, prev.delta))
                log.debug("side switch: the carry meets something %.3f m further on", hi)
                if lo - before < 0.001:
                    return False   # no further
                further = lo
            for side in list(sides):
                place = placed(further, side)
                way = None if place is None else walkable(place)
                if way is None:
                    continue
                # The agent gets round from here on: the shortest such carry (halved to 1 mm),
                # since the farther the object goes the less of it the agent may reach.
                sides.remove(side)
                lo, hi = before, further
                while hi - lo > 0.001:
                    mid = (lo + hi) / 2
                    p_mid = placed(mid, side)
                    w_mid = None if p_mid is None else walkable(p_mid)
                    if w_mid is not None:
                        hi, place, way = mid, p_mid, w_mid
                    else:
                        lo = mid
                # One straight carry home from there first (cheap), then phase I's plan of the rest.
                for rest in ("push", "phase I") if late else ("phase I",):
                    if rest == "push":
                        candidate = self._push_home(at, place, *way, origin)
                    else:
                        runs[0] += 1
                        candidate = self._switched(at, place, *way, spot, origin)
                    log.debug("side switch: from %s (%.3f m further on, side %+.0f), %s: %s pick-and-places, "
                              "%d before", np.round(place, 3), hi, side, rest,
                              None if candidate is None else len(candidate), len(self.cycles))
                    if candidate is None:
                        better = False
                    elif early:   # the trajectory so far is not a whole plan: the rest must not lift again
                        better = self._small_run(candidate[at + 1:]) < t.switch_small
                    else:
                        better = len(candidate) < len(self.cycles)
                    if better and self._accept(candidate, at, len(candidate) - 1, full_last=True):
                        self.switched += 1
                        self.fruitless.discard(self._switch_key)
                        log.info("refinement: the goal object carried %.3f m further; %d pick-and-places from the "
                                 "other side", hi, len(candidate) - at - 1)
                        return True
                if runs[0] >= t.switch_tries:
                    return False
            if not sides or last:
                return False
            before = further
        return False

    def _straight_home(self, at: int, origin: np.ndarray, u: np.ndarray) -> bool:
        """Cycle ``at`` (the goal object's) carried on through ``origin`` straight along ``u`` into
        the goal region, to the point of that line nearest the region's centre at least
        ``goal_inset`` inside it, the moves after it dropped; whether the plan checker took it."""
        prev, g = self.cycles[at], self.scene.goal
        if g.yaw is not None:
            return False
        inset = self._goal_inset()
        half = np.array([g.size_x / 2 - inset, g.size_y / 2 - inset])
        centre = np.array([g.x, g.y])
        # The stretch [enter, leave] of the line origin + x u inside the inset region (slabs).
        enter, leave = 0.0, math.inf
        for axis in (0, 1):
            if abs(u[axis]) < 1e-12:
                if abs(origin[axis] - centre[axis]) > half[axis]:
                    return False
                continue
            a = (centre[axis] - half[axis] - origin[axis]) / u[axis]
            b = (centre[axis] + half[axis] - origin[axis]) / u[axis]
            enter, leave = max(enter, min(a, b)), min(leave, max(a, b))
        if enter > leave or leave <= 0.0:
            return False
        x = float(np.clip(np.dot(centre - origin, u), enter, leave))
        target = origin + x * u
        oid = prev.object_id
        if not self._carry_clear(at, oid, origin, target, prev.delta):
            return False
        candidate = self.cycles[:at] + [self._carried_on(at, target, origin)]
        if len(candidate) >= len(self.cycles) or not self._accept(candidate, at, at, full_last=True):
            return False
        self.switched += 1
        self.fruitless.discard(self._switch_key)
        log.info("refinement: the goal object carried %.3f m straight on into the goal region", x)
        return True

    def _small_run(self, cycles: list[Cycle]) -> int:
        """The most moves shorter than ``small_move`` in a row in ``cycles``."""
        most = run = 0
        for c in cycles:
            run = run + 1 if _moved(c) < self.tuning.small_move else 0
            most = max(most, run)
        return most

    def _sidestep(self, at: int, prev: Cycle, u: np.ndarray, n: np.ndarray, farthest: bool = False) -> np.ndarray:
        """``prev.place`` moved along ``n`` by the least of up to ``switch_side`` (1 mm apart, either
        side) that the carry there stays clear and from there a carry ``switch_step`` on along
        ``u`` does too; ``prev.place`` when none does. ``farthest``: the least sidestep from which
        straight on stays clear the farthest, up to ``switch_reach`` (a gain under 1 mm is none;
        an agent 3.6 cm off a door's centre line is clear a probe on after 1.4 cm, and meets the
        jamb 10 cm on), ``prev.place`` when none goes further than it does."""
        t = self.tuning
        oid, delta = prev.object_id, prev.delta

        def ahead(p: np.ndarray) -> float:
            if self._carry_clear(at, oid, p, p + t.switch_reach * u, delta):
                return t.switch_reach
            return _halved(0.0, t.switch_reach, lambda x: self._carry_clear(at, oid, p, p + x * u, delta))[0]

        probe = min(t.switch_step, t.switch_reach)
        best, far = prev.place, ahead(prev.place) if farthest else 0.0
        for mm in range(1, int(round(t.switch_side * 1000)) + 1):
            if farthest and far >= t.switch_reach:
                break
            for sign in (1.0, -1.0):
                side = prev.place + sign * mm / 1000.0 * n
                if not self._carry_clear(at, oid, prev.place, side, delta):
                    continue
                if not farthest:
                    if self._carry_clear(at, oid, side, side + probe * u, delta):
                        log.debug("side switch: a sidestep of %+d mm first", sign * mm)
                        return side
                    continue
                d = ahead(side)
                if d > far + 0.001:
                    best, far = side, d
        if best is not prev.place:
            log.debug("side switch: a sidestep of %+.0f mm first (%.3f m clear on)",
                      1000 * float(np.dot(best - prev.place, n)), far)
        return best

    def _aside(self, at: int, prev: Cycle, origin: np.ndarray, ahead: np.ndarray,
               n: np.ndarray) -> Optional[np.ndarray]:
        """``ahead`` moved along ``n`` as far as the carry from ``origin`` to it stays clear, up to
        ``switch_side`` (halving to 1 mm); None when not even that far."""
        def clear(x: float) -> bool:
            return self._carry_clear(at, prev.object_id, origin, ahead + x * n, prev.delta)

        if clear(self.tuning.switch_side):
            return ahead + self.tuning.switch_side * n
        lo, _ = _halved(0.0, self.tuning.switch_side, clear)
        return ahead + lo * n if lo > 0.001 else None

    def _switched(self, at: int, place: np.ndarray, cfg: Scene, chk, head: list, reach, spot: np.ndarray,
                  origin: Optional[np.ndarray] = None):
        """The cycles with cycle ``at`` carried on to ``place`` (through ``origin``, a sidestep
        from where it was placed, when given) and phase I's plan from the agent at ``spot`` after
        it: walked to from the release (``head`` its way out of contact) along ``reach``'s grid,
        shortcut."""
        nodes = reach.path(head[-1], spot)
        if nodes is None:
            return None
        walk = _shortcut(chk, np.vstack([head[-1:], nodes, spot[None, :]]), self.opts.motion_step)
        left = self.tuning.switch_seconds
        if self.stop_at is not None:
            left = min(left, self.stop_at - time.monotonic())
        if left <= 0.0:
            raise _OutOfTime()
        sub_ctx = RunContext(self.opts, self.ctx.seed, left, None, self.ctx.cancel, caches=self.ctx.caches)
        builder = TrajectoryBuilder((float(spot[0]), float(spot[1])))
        start = cfg.with_agent_pose(Pose2D(*map(float, spot)))
        try:
            result = PhaseOne(sub_ctx, builder).run(start)
        except (PlanningTimeout, NoSolutionError):
            return None   # (a canceled request stays canceled)
        finally:
            sub_ctx.close()
            for f in ("rrt_calls", "rrt_seconds", "optimizer_calls", "optimizer_iterations", "optimizer_seconds",
                      "straight_carries"):
                setattr(self.ctx.stats, f, getattr(self.ctx.stats, f) + getattr(sub_ctx.stats, f))
        if result.kind != Outcome.SOLVED or builder.holding:
            return None
        times, agent, carried, offsets = builder.arrays()
        sub = Plan(scene_name=self.scene.name, seed=0, times=times, agent=agent, carried=carried, offsets=offsets,
                   steps=list(builder.steps), statistics=Statistics(), reference_pick_and_place_count=0)
        rest = plan_cycles(sub, start)
        if not rest:
            return None
        # The walk to the spot and phase I's approach back from it, shortcut as one (the spot is
        # only where phase I starts: the agent need not go there).
        way = _shortcut(chk, np.vstack([walk, rest[0].approach[1:-1]]), self.opts.motion_step)
        rest[0] = dataclasses.replace(rest[0], approach=np.vstack([np.array(head[:-1]).reshape(-1, 2), way,
                                                                   rest[0].approach[-1:]]))
        return self.cycles[:at] + [self._carried_on(at, place, origin)] + \
            [dataclasses.replace(c, changed="all") for c in rest]

    def _carried_on(self, at: int, place: np.ndarray, origin: Optional[np.ndarray]) -> Cycle:
        """Cycle ``at`` with its carry extended straight to ``place`` (through ``origin``, a
        sidestep from where it was placed, when given)."""
        prev = self.cycles[at]
        start_cfg = self._configs[at]
        if origin is None or float(np.hypot(*(origin - prev.place))) == 0.0:
            ext = self._straight(start_cfg, prev.object_id, prev.place, place, prev.delta)
        else:
            ext = np.vstack([self._straight(start_cfg, prev.object_id, prev.place, origin, prev.delta),
                             self._straight(start_cfg, prev.object_id, origin, place, prev.delta)[1:]])
        return dataclasses.replace(prev, carry=np.vstack([prev.carry, ext[1:]]), changed="all")

    def _released(self, at: int, place: np.ndarray):
        """(configuration, agent checker, way out of contact) with cycle ``at``'s object carried on
        to ``place`` and released there; None when the agent cannot back off it. The checker has
        the contact-tight retry's margins: the way round the object may be exactly as wide as the
        agent, and the plan checker judges what comes of it."""
        prev = self.cycles[at]
        cfg = self._configs[at].with_object_pose(prev.object_id, Pose2D(*map(float, place), prev.yaw))
        out = self._out_of_contact(cfg, place - prev.delta, self._tight())
        return None if out is None else (cfg, *out)

    def _tight(self) -> RunContext:
        """The refinement's context with the contact-tight retry's margins (made once)."""
        if self._tight_ctx is None:
            m = min(self.opts.contact_margin, self.opts.rrt_clearance, self.opts.collision_margin)
            self._tight_ctx = RunContext(self.opts.replace(rrt_clearance=m, collision_margin=m), self.ctx.seed, None,
                                         None, self.ctx.cancel, caches=self.ctx.caches)
        return self._tight_ctx

    def _push_further(self, at: int, u: np.ndarray, origin: np.ndarray) -> bool:
        """Cycle ``at`` (the goal object's) carried on from ``origin`` along ``u``, ``switch_step``
        at a time up to ``switch_reach``, to the first place from which one straight carry takes
        the object into the goal region with the agent able to walk round to its grasp (a room
        whose one door the agent must get round the object from); whether the plan checker took
        it, the moves after ``at`` dropped."""
        t = self.tuning
        prev = self.cycles[at]
        for further in np.arange(t.switch_step, t.switch_reach + 1e-9, t.switch_step):
            self._time()
            place = origin + further * u
            if not self._carry_clear(at, prev.object_id, origin, place, prev.delta):
                return False
            released = self._released(at, place)
            if released is None:
                continue
            candidate = self._push_home(at, place, *released, None, origin)
            if candidate is not None and len(candidate) < len(self.cycles) and \
                    self._accept(candidate, at, len(candidate) - 1, full_last=True):
                self.switched += 1
                self.fruitless.discard(self._switch_key)
                log.info("refinement: the goal object carried %.3f m further, then straight into the goal region",
                         further)
                return True
        return False

    def _push_home(self, at: int, place: np.ndarray, cfg: Scene, chk, head: list, reach,
                   origin: Optional[np.ndarray]):
        """The cycles with cycle ``at`` carried on to ``place`` and one straight carry from there
        into the goal region (to its centre, else to its nearest point ``goal_inset`` inside),
        pushing or pulling along it, the agent walking round along ``reach``'s grid (``head``
        its way out of contact, as for ``_switched``; without a map, one round the release and
        the grasp); None when no such carry is clear or the agent cannot get to it."""
        prev, g = self.cycles[at], self.scene.goal
        if g.yaw is not None:
            return None
        oid = prev.object_id
        targets = [np.array([g.x, g.y])]
        near = self._into_goal(place)
        if near is not None:
            targets.append(near)
        for target in targets:
            for delta in self._leg_grasps(cfg, oid, prev, target - place)[1:]:
                self._time()
                carry = self._rigid(cfg, oid, np.array([place, target]), delta)
                if carry is None or len(carry) < 2:
                    continue
                contact = place - delta
                pre = contact + back_off_distance(self.opts) * normal_at(cfg, oid, contact)
                if not chk(*pre):
                    continue
                grid = reach
                if grid is None:
                    w = self.tuning.switch_window
                    lo, hi = np.minimum(head[-1], pre) - w, np.maximum(head[-1], pre) + w
                    grid = rrt.ReachMap(chk, cfg, head[-1], cell=self.tuning.switch_cell,
                                        window=(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])))
                nodes = grid.path(head[-1], pre)
                if nodes is None:
                    continue
                walk = _shortcut(chk, np.vstack([head[-1:], nodes, pre[None, :]]), self.opts.motion_step)
                approach = np.vstack([np.array(head[:-1]).reshape(-1, 2), walk, contact[None, :]])
                home = Cycle(approach, oid, prev.relocation, delta.copy(), carry, prev.yaw, "all")
                return self.cycles[:at] + [self._carried_on(at, place, origin), home]
        return None

    def straighten(self) -> None:
        for k in range(len(self.cycles)):   # one try per carry: not bounded
            c = self.cycles[k]
            obj = c.carry + c.delta
            if len(obj) < 3:
                continue
            carry = self._rigid(self._configs[k], c.object_id, obj, c.delta)
            if carry is not None:
                log.debug("straighten %d: %.3f -> %.3f", k, _length(c.carry), _length(carry))
            if carry is None or _length(c.carry) - _length(carry) < self.tuning.min_saving:
                continue
            cand = list(self.cycles)
            cand[k] = dataclasses.replace(c, carry=carry, changed="all")
            if self._accept(cand, k, k, full_last=True):
                self.straightened += 1


def _halved(lo: float, hi: float, ok, tol: float = 0.001) -> tuple[float, float]:
    """``(lo, hi)`` halved to ``tol`` about where ``ok`` turns false (``ok(lo)`` taken as true and
    ``ok(hi)`` as false): ``lo`` the farthest value found true."""
    while hi - lo > tol:
        mid = (lo + hi) / 2
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


def _shortcut(chk, pts: np.ndarray, step: float) -> np.ndarray:
    """``pts`` (a walk of neighbouring grid nodes, its ends exact) with each point joined straight
    to the farthest later one ``chk`` finds the motion to free (doubling, then halving: a guess
    the straight checks make safe). Neighbours are kept joined as they are."""
    out, i, last = [pts[0]], 0, len(pts) - 1

    def free(a: int, b: int) -> bool:
        return chk.motion_free(pts[a][0], pts[a][1], pts[b][0], pts[b][1], step)

    while i < last:
        reach = 1
        while i + 2 * reach <= last and free(i, i + 2 * reach):
            reach *= 2
        j, hi = i + reach, min(last, i + 2 * reach)
        while hi - j > 1:
            mid = (j + hi) // 2
            if free(i, mid):
                j = mid
            else:
                hi = mid
        out.append(pts[j])
        i = j
    return np.array(out)


def _marked(cycles: list[Cycle], lo: int, hi: int) -> list[Cycle]:
    """``cycles`` with ``lo..hi - 1`` marked changed (they run in a changed configuration)."""
    return cycles[:lo] + [dataclasses.replace(c, changed="all") for c in cycles[lo:hi]] + cycles[hi:]


def _moved(c: Cycle) -> float:
    """How far cycle ``c`` moves its object (pick to place)."""
    return float(np.hypot(*(c.place - c.pick)))


def _length(path: np.ndarray) -> float:
    return float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0


def _dedupe(pts: np.ndarray) -> np.ndarray:
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return pts
    keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-9])
    return pts[keep]


def _corners(pick_a: np.ndarray, place_a: np.ndarray, pick_b: np.ndarray, place_b: np.ndarray,
             snap_degrees: float) -> list[np.ndarray]:
    """Where the line of the first move (from its pick, forward) meets the line of the last one
    (back from its place): with both directions snapped to the nearest axis when within
    ``snap_degrees`` of it (corridors of axis-aligned rooms), then as they are."""
    out: list[np.ndarray] = []
    u1, u2 = place_a - pick_a, place_b - pick_b
    if min(np.hypot(*u1), np.hypot(*u2)) < 1e-6:
        return out
    u1, u2 = u1 / np.hypot(*u1), u2 / np.hypot(*u2)
    for snapped in (True, False):
        v1, v2 = (_snap(u1, snap_degrees), _snap(u2, snap_degrees)) if snapped else (u1, u2)
        det = v1[0] * v2[1] - v1[1] * v2[0]
        if abs(det) < math.sin(math.radians(20.0)):
            continue   # nearly parallel: a single straight carry, which merge_spans tries
        rhs = place_b - pick_a
        s = (rhs[0] * v2[1] - rhs[1] * v2[0]) / det
        t = (v1[0] * rhs[1] - v1[1] * rhs[0]) / det
        if s > 1e-3 and t > 1e-3:
            corner = pick_a + s * v1
            if all(np.hypot(*(corner - c)) > 1e-6 for c in out):
                out.append(corner)
    return out


def _snap(u: np.ndarray, degrees: float) -> np.ndarray:
    angle = math.atan2(u[1], u[0])
    axis = round(angle / (math.pi / 2)) * (math.pi / 2)
    if abs(angle - axis) > math.radians(degrees):
        return u
    return np.array([round(math.cos(axis)), round(math.sin(axis))], dtype=float)


def _touch_distance(boxes, centre: np.ndarray, u: np.ndarray, radius: float) -> Optional[float]:
    """How far from ``centre`` along ``u`` a disc of ``radius`` just touches the boxes (the
    nearest such distance from outside; bisection on the signed distance)."""
    def gap(t: float) -> float:
        p = centre + t * u
        return min(geometry.disc_box_signed_distance(p[0], p[1], radius, b) for b in boxes)

    hi = radius + max(math.hypot(b[3], b[4]) / 2 + math.hypot(b[0] - centre[0], b[1] - centre[1]) for b in boxes) + 0.01
    if gap(hi) <= 0:
        return None
    lo = 0.0
    for _ in range(32):   # to ~1e-9 m over a metre
        mid = 0.5 * (lo + hi)
        if gap(mid) > 0:
            hi = mid
        else:
            lo = mid
    return hi

"""The planner's entry point: ``Planner().plan(scene, options, seed, ...) -> Plan`` (and the
module function ``plan`` with the same arguments, on a process-wide planner).

Phase I (``phase1.PhaseOne``) moves the goal object. When it reports that the agent cannot reach
the object or the object cannot reach the goal, obstacle removal (phase II,
``phase2.obstacle_removal.remove_obstacles`` unless the caller gives another
``phases.ObstacleRemoval``, or None for no phase II) is called, and phase I resumes from the
configuration it leaves behind.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Callable, Optional

from . import contact_repair
from .caches import PlannerCaches
from .context import ProgressInfo, RunContext
from .errors import InvalidRequestError, NoSolutionError, PlanningError, PlanningTimeout
from .lattice import search as lattice
from .options import PlannerOptions
from .phase1 import PhaseOne
from .phase2.obstacle_removal import remove_obstacles
from .phases import ObstacleRemoval, Outcome, RelocationSegment
from .plan import Plan, TrajectoryBuilder
from .refine import Switched, build_arrays, refine_plan, refine_repaired, switch_early
from .scene import Agent, Pose2D, Scene

log = logging.getLogger(__name__)

# The contact-tight retry's attempts: (factor of contact_shrink, step of the seed). A smaller
# shrink keeps the plan nearer the real agent's (easier to repair); a larger one opens agent-wide
# passages to phase II's grids (which keep path_margin + a cell at their nodes); another seed gives
# another plan where the repair refused one. A factor of 0: the real agent with the margins at
# ``contact_margin`` (a little overlap tolerated), for pockets of movable objects as wide as the
# agent, which a smaller agent does not open since the objects grow by as much (generated
# clutter: the agent starts wedged between boxes). Same request seed, same sequence, same plan.
RETRY_SCHEDULE = ((1.0, 0), (2.0, 0), (1.0, 1), (0.0, 0))
# Restarts after it while time is left (``tight_restarts`` of them): the smaller agents with
# further seeds. The planner is randomised (routes, contacts), and in generated grid puzzles whose
# corridors are all as wide as the agent another seed often finds the way one did not.
RESTARTS = ((1.0, 2), (2.0, 1), (1.0, 3), (2.0, 2), (1.0, 4), (2.0, 3), (1.0, 5), (2.0, 4))
# The lattice carry search's entry (``lattice_search``), right after the first smaller agent: in
# corridors exactly as wide as the agent the repair of that agent's plan is where most fail.
LATTICE = "lattice"


def retry_schedule(options: PlannerOptions) -> tuple[tuple, ...]:
    """The contact-tight retry's attempts: ``RETRY_SCHEDULE`` (the lattice carry search after its
    first), then ``tight_restarts`` restarts."""
    schedule = RETRY_SCHEDULE + RESTARTS[:options.tight_restarts]
    if options.lattice_search:
        schedule = schedule[:1] + ((LATTICE, 0),) + schedule[1:]
    return schedule


class Planner:
    """A planner and its caches (problem structures, wall grids): keep one for the life of a
    process that plans many requests. Requests share nothing else; same seed, same plan."""

    def __init__(self, caches: Optional[PlannerCaches] = None):
        self.caches = caches if caches is not None else PlannerCaches()

    def plan(self, scene: Scene, options: Optional[PlannerOptions] = None, seed: Optional[int] = None,
             time_limit: Optional[float] = None, progress: Optional[Callable[[ProgressInfo], None]] = None,
             cancel: Optional[Callable[[], bool]] = None,
             obstacle_removal: Optional[ObstacleRemoval] = remove_obstacles) -> Plan:
        """Plan the pick-and-place sequence that brings the goal object of ``scene`` to its goal.

        seed: None or negative: ``options.seed``. time_limit: None: ``options.time_limit``; <= 0:
        none. obstacle_removal: phase II (default), another ``ObstacleRemoval``, or None: no phase
        II (a blocked phase I is a ``NoSolutionError``).
        Raises ``NoSolutionError`` (with ``phase``), ``PlanningTimeout``, ``PlanningCanceled``.
        """
        options = options or PlannerOptions()
        seed = options.resolve_seed(seed)
        if time_limit is None:
            time_limit = options.time_limit
        if time_limit is not None and time_limit <= 0:
            time_limit = None
        if time_limit is not None and not math.isfinite(time_limit):
            raise InvalidRequestError(f"time_limit must be finite (got {time_limit})")
        t0 = time.monotonic()
        # The whole request's deadline, for what runs between the attempts (the repair).
        guard = RunContext(options, seed, time_limit, None, cancel, caches=self.caches)
        guard.phase = "manipulation"
        # The first attempt (the margins) gets a share of the time when the contact-tight retry
        # may follow: a door exactly as wide as the agent can cost it the whole limit.
        avail = time_limit   # what the hybrid planner's attempts share
        if options.lattice_first:
            plan = self._lattice_first(scene, options, seed, time_limit, progress, cancel, guard)
            if plan is not None:
                plan.planning_time = time.monotonic() - t0
                return plan
            avail = None if time_limit is None else time_limit - (time.monotonic() - t0)
        capped = options.tight_retry and time_limit is not None and options.tight_first_share < 1.0
        first_limit = avail * options.tight_first_share if capped else avail
        try:
            return self._plan(scene, options, seed, first_limit, progress, cancel, obstacle_removal)
        except PlanningTimeout as timeout:
            if not capped:
                raise
            # The first attempt used its share: the retry gets the rest; if that fails as well,
            # the timeout is what is reported.
            first, kind = timeout, "timeout"
        except NoSolutionError as failure:
            first = failure
            kind = _retry_kind(scene, options, first) if options.tight_retry else None
        if kind is None:
            raise first
        guess = kind in ("relocation", "timeout", "shut_in")   # the retry was a guess: report the first failure
        left = None if time_limit is None else time_limit - (time.monotonic() - t0)
        if left is not None and left <= 0.05:
            raise _whole(first, time_limit)
        log.info("no plan with the margins (%s); planning again for a smaller agent", first.message)
        shown = None   # the failure to report for kind "tight": the last smaller agent's
        lattice_note = None   # why the lattice carry search found nothing, added to what is reported
        schedule = retry_schedule(options)
        for attempt, (factor, seed_step) in enumerate(schedule):
            # Every attempt but the last gets a share of the time left: the attempts differ in
            # kind, and one that searches in vain (phase I juggling a box for an agent 10 mm
            # smaller) must not take the time of the next (20 mm smaller: solved in seconds).
            share = left
            if left is not None and attempt + 1 < len(schedule):
                share = left * (options.lattice_share if factor == LATTICE else options.tight_attempt_share)
            try:
                if factor == LATTICE:
                    plan = self._lattice(scene, options, seed, share, progress, cancel)
                else:
                    world, tried = _retry_world(scene, options, factor)
                    # No side switch in the smaller agent's world: its plan is repaired for the
                    # real agent and refined again there (refine_repaired), side switch included.
                    tried = tried.replace(refinement=tried.refinement.replace(switch_small=0))
                    plan = self._plan(world, tried, seed + seed_step, share, progress, cancel, obstacle_removal)
                    plan = contact_repair.repair(scene, plan, options.clearance, guard.check)
                if options.refine:
                    plan = refine_repaired(guard, scene, plan)
                break
            except PlanningTimeout as timeout:
                if share is not None and share < left:
                    left = time_limit - (time.monotonic() - t0)
                    if left > 0.05:
                        log.info("contact-tight attempt %d used its share of the time (%.1f s)", attempt, share)
                        continue
                if guess:
                    first.planning_time = time.monotonic() - t0
                    raise _noted(_whole(first, time_limit),
                                 "planned again in contact: no plan in the time left") from None
                if shown is not None:   # an earlier attempt's failure says more than a timeout
                    shown.planning_time = time.monotonic() - t0
                    raise _noted(shown, lattice_note) from first
                timeout.planning_time = time.monotonic() - t0
                raise _whole(timeout, time_limit) from None
            except NoSolutionError as second:
                second.planning_time = time.monotonic() - t0
                left = None if time_limit is None else time_limit - second.planning_time
                if factor == LATTICE:
                    log.info("the lattice carry search found no plan (%s)", second.message)
                    lattice_note = second.message
                    shown = shown or second
                elif factor > 0.0 or shown is None:
                    # Its numbers may be the smaller agent's: say so.
                    mm = 1000 * factor * options.contact_shrink
                    how = (f"for an agent {mm:.0f} mm smaller" if factor > 0 else
                           f"with margins of {1000 * options.contact_margin:.1f} mm")
                    second.message = (f"with contact (planned {how}, then repaired "
                                      f"for the real one): {second.message}")
                    second.args = (second.message,)
                    shown = second
                if attempt + 1 == len(schedule) or (left is not None and left <= 0.05):
                    if guess:
                        first.planning_time = second.planning_time
                        raise _noted(_whole(first, time_limit),
                                     f"planned again in contact: {second.message}") from None
                    shown.planning_time = second.planning_time
                    raise _noted(shown, lattice_note) from first
                log.info("contact-tight attempt %d failed (%s)", attempt, second.message)
        plan.seed = seed
        plan.planning_time = time.monotonic() - t0
        return plan

    def _lattice_first(self, scene: Scene, options: PlannerOptions, seed: int, time_limit: Optional[float],
                       progress, cancel, guard: RunContext) -> Optional[Plan]:
        """The lattice carry search before the hybrid planner (``lattice_first``): its refined
        plan, or None when the scene is not modelled or it finds none within its carry windows
        (``lattice.plan`` says which)."""
        try:
            plan = self._lattice(scene, options, seed, time_limit, progress, cancel, options.lattice_first_windows)
        except NoSolutionError as exc:
            log.info("lattice_first: no plan (%s); the hybrid planner follows", exc.message)
            return None
        if options.refine:
            plan = refine_repaired(guard, scene, plan)
        plan.seed = seed
        return plan

    def _lattice(self, scene: Scene, options: PlannerOptions, seed: int, time_limit: Optional[float],
                 progress, cancel, max_windows: int = 0) -> Plan:
        """The lattice carry search's attempt (its plans are checked against ``scene``)."""
        ctx = RunContext(options, seed, time_limit, progress, cancel, caches=self.caches)
        ctx.enter("manipulation")   # a phase FAILED_PHASES names (a cancel reports it)
        try:
            plan = lattice.plan(scene, options, ctx, max_windows)
        finally:
            ctx.close()
        log.info("the lattice carry search planned %d pick-and-places", plan.pick_and_place_count)
        plan.statistics.phase_times.update(ctx.stats.phase_times)
        return plan

    def _plan(self, scene: Scene, options: PlannerOptions, seed: int, time_limit: Optional[float],
              progress, cancel, obstacle_removal) -> Plan:
        ctx = RunContext(options, seed, time_limit, progress, cancel, caches=self.caches)
        builder = TrajectoryBuilder((scene.agent.pose.x, scene.agent.pose.y))
        phase1 = PhaseOne(ctx, builder)
        if options.refine and options.refinement.switch_early and options.refinement.switch_small > 0:
            phase1.on_lifting = lambda so_far: switch_early(ctx, scene, so_far)
        current = scene
        try:
            while True:
                try:
                    result = phase1.run(current)
                except Switched as switched:   # the rest planned from the object's other side
                    builder = build_arrays(switched.cycles, (scene.agent.pose.x, scene.agent.pose.y))
                    ctx.reference_count = max(ctx.reference_count, len(builder.steps))
                    break
                if result.kind == Outcome.SOLVED:
                    break
                info = _failure_info(result)
                if result.kind == Outcome.EXHAUSTED:
                    raise NoSolutionError(f"phase I: {result.reason}", phase="manipulation",
                                          cause=result.cause.replace(" ", "_"), **info)
                if obstacle_removal is None or not current.relocatable:
                    _walls_block(ctx, result, info)
                    why = ("no obstacle removal (phase II) is configured" if obstacle_removal is None
                           else "no object is relocatable")
                    raise NoSolutionError(f"phase I blocked: {result.kind} ({result.reason}); {why}",
                                          phase="manipulation", cause="obstacles", **info)
                ctx.enter("obstacle_removal")
                try:
                    segments, new_scene = obstacle_removal(ctx, result.scene, result.kind)
                except NoSolutionError as exc:
                    if ctx.needed_contacts is not None and phase1.hand_over:
                        # Phase I's hand-over (a contact its carry needs is out of the agent's
                        # reach) that phase II could not serve: phase I carries on by itself.
                        log.info("phase II could not clear the way to the contacts phase I needs (%s)", exc)
                        phase1.hand_over = False
                        current = result.scene
                        continue
                    _walls_block(ctx, result, info)  # the walls alone: say so, not the obstacles
                    for k, v in info.items():
                        if getattr(exc, k, None) is None:
                            setattr(exc, k, v)
                    exc.cause = exc.cause or "obstacles"
                    raise
                _check_removal_result(result.scene, new_scene, segments)
                for seg in segments:
                    _append_relocation(builder, seg)
                    ctx.stats.relocations += 1
                    ctx.reference_count += 1
                    ctx.pick_and_places = len(builder.steps)
                current = new_scene.with_agent_pose(Pose2D(*builder.position))
            times, agent, carried, offsets = builder.arrays()
            plan = Plan(scene_name=scene.name, seed=seed, times=times, agent=agent, carried=carried,
                        offsets=offsets, steps=list(builder.steps), statistics=ctx.stats,
                        reference_pick_and_place_count=ctx.reference_count, goal_object=scene.goal_object)
            if options.refine:
                ctx.enter("refine")
                plan = refine_plan(ctx, scene, plan)
            ctx.enter("done")
        except NoSolutionError as exc:
            exc.planning_time = ctx.elapsed()
            raise
        finally:
            ctx.close()
        plan.planning_time = ctx.elapsed()
        return plan


_DEFAULT_PLANNER: Optional[Planner] = None


def default_planner() -> Planner:
    """The process-wide planner of ``plan`` (its caches are ``caches.default_caches()``)."""
    global _DEFAULT_PLANNER
    if _DEFAULT_PLANNER is None:
        from .caches import default_caches
        _DEFAULT_PLANNER = Planner(default_caches())
    return _DEFAULT_PLANNER


def plan(scene: Scene, options: Optional[PlannerOptions] = None, seed: Optional[int] = None,
         time_limit: Optional[float] = None, progress: Optional[Callable[[ProgressInfo], None]] = None,
         cancel: Optional[Callable[[], bool]] = None,
         obstacle_removal: Optional[ObstacleRemoval] = remove_obstacles) -> Plan:
    """``Planner.plan`` on the process-wide planner (same arguments)."""
    return default_planner().plan(scene, options, seed, time_limit, progress, cancel, obstacle_removal)


def _append_relocation(builder: TrajectoryBuilder, seg: RelocationSegment) -> None:
    builder.move(seg.approach)
    builder.grasp(seg.object_id, seg.offset, True, seg.pick_pose)
    builder.move(seg.carry)
    builder.release(seg.place_pose)


def _check_removal_result(before: Scene, after: Scene, segments) -> None:
    moved = {o.id for o in before.objects if o.pose != after.object(o.id).pose}
    illegal = sorted(moved - set(before.relocatable))
    if illegal:
        raise PlanningError(f"obstacle removal moved objects that are not relocatable: {', '.join(illegal)}",
                            phase="obstacle_removal")
    if not segments:
        raise NoSolutionError("obstacle removal found no relocation", phase="obstacle_removal")


def _failure_info(result) -> dict:
    """What phase I knew when it stopped, as plain data for ``NoSolutionError``."""
    path = None if result.object_path is None else [[round(float(x), 4), round(float(y), 4)]
                                                     for x, y in result.object_path]
    stuck = None if result.stuck_at is None else [round(float(v), 4) for v in result.stuck_at]
    return {"stuck_at": stuck, "object_path": path}


def _walls_block(ctx: RunContext, result, info: dict) -> None:
    """Raise ``NoSolutionError`` naming the walls (and the narrowest spot) when the walls alone,
    with the clearance asked, cut the agent off from the goal object or the object off from its
    goal region: no relocation can help then."""
    from . import diagnose
    from .motion import rrt
    from .phase1.contacts import contact_ring
    from .phase1.object_path import object_position

    scene, opts = result.scene, ctx.options
    asked = opts.clearance
    oid = scene.goal_object
    o = object_position(scene)
    if result.kind == Outcome.AGENT_BLOCKED:
        fp = rrt.agent_footprint(scene)
        start = (scene.agent.pose.x, scene.agent.pose.y)
        targets = o - contact_ring(scene, oid, 0.02)
        body, goal_text = "the agent", f"the goal object '{oid}'"
    else:
        # The object's own boxes (not inflated to the agent's size as its path is): a claim
        # about the walls must hold for the object itself.
        fp = rrt.object_footprint(scene, oid, inflate_to_agent=False)
        start = tuple(o)
        g = scene.goal
        u = [-0.5, -0.25, 0.0, 0.25, 0.5]
        targets = [(g.x + a * g.size_x, g.y + b * g.size_y) for a in u for b in u]
        body, goal_text = f"'{oid}'", "its goal region"
    spot = diagnose.walls_narrowest(scene, fp, start, targets, asked, body)
    if spot is None:
        keep = max(opts.rrt_clearance, opts.collision_margin)
        if keep <= 0.0:
            return
        tight = diagnose.walls_narrowest(scene, fp, start, targets,
                                         asked + keep + diagnose.CELL / math.sqrt(2.0), body)
        if tight is None:
            return
        tight.needed, tight.asked = tight.width - 2 * tight.clearance + 2 * asked, asked
        raise NoSolutionError(
            f"{body} fits the way to {goal_text} only in contact with the walls: "
            f"{tight.describe()}; the planner keeps margins of {1000 * keep:.1f} mm (rrt_clearance, "
            f"collision_margin) beyond the clearance: set tight_retry: true to plan again for a smaller agent "
            f"and repair its plan for contact",
            phase="manipulation", cause="margin", narrowest=tight.as_dict(), **info)
    if not spot.closed and asked > 0.0 and spot.clearance >= -opts.check_tolerance:
        message = (f"the scene cannot be solved with clearance {asked:.3f} m: the walls leave {body} "
                   f"no way to {goal_text} with that clearance; {spot.describe()}")
        cause = "clearance"
    else:
        message = (f"the walls alone block the way of {body} to {goal_text} (no movable object is in "
                   f"the way); {spot.describe()}")
        cause = "walls"
    raise NoSolutionError(message, phase="manipulation", cause=cause, narrowest=spot.as_dict(), **info)


def _retry_world(scene: Scene, options: PlannerOptions, factor: float) -> tuple[Scene, PlannerOptions]:
    """The scene and options of one attempt of the contact-tight retry (``retry_schedule``)."""
    if factor > 0.0:
        return _smaller_agent(scene, factor * options.contact_shrink), options
    margin = min(options.contact_margin, options.rrt_clearance, options.collision_margin)
    return scene, options.replace(rrt_clearance=margin, collision_margin=margin)


def _noted(failure: PlanningError, note: Optional[str]) -> PlanningError:
    """``failure`` with a note added: the lattice carry search's reason (when it ran and is not
    the one reported), or what the contact-tight retry found after the failure reported."""
    if note and note != failure.message:
        failure.message = f"{failure.message}; {note}"
        failure.args = (failure.message,)
    return failure


def _whole(first: PlanningError, time_limit: Optional[float]) -> PlanningError:
    """``first`` as reported for the whole request: a first attempt's timeout (it had a share of
    the time) names the request's time limit."""
    if isinstance(first, PlanningTimeout) and time_limit is not None:
        whole = PlanningTimeout(f"no plan within the time limit of {time_limit:g} s", phase=first.phase)
        whole.planning_time = getattr(first, "planning_time", None)
        return whole
    return first


def _smaller_agent(scene: Scene, shrink: float) -> Scene:
    """The world of the contact-tight retry: ``scene`` with the agent's radius less ``shrink``
    (at most a quarter of it) and every movable object grown by as much (less where it rests
    nearer than that to a wall, the bounds or another object, so that none overlaps anything).

    Only the walls and the bounds come nearer: the agent's distance to an object is the real one,
    so a motion of the smaller agent that clears the objects clears them for the real agent, and
    its contacts with them are real contacts (up to the grown corners, which the repair fixes)."""
    from . import geometry

    shrink = min(shrink, 0.25 * scene.agent.radius)
    walls = [(b, w.bounding_radius) for w in scene.walls for b in w.world_boxes()]
    bounds = scene.bounds
    grown = []
    for o in scene.objects:
        mine = o.world_boxes()
        room = shrink * math.sqrt(2.0)   # growing a box by g moves its corners by g * sqrt(2)
        for x, y, yaw, sx, sy in mine:
            corners = geometry.box_corners((x, y, yaw, sx, sy))
            room = min(room, corners[:, 0].min() - bounds.x_min, bounds.x_max - corners[:, 0].max(),
                       corners[:, 1].min() - bounds.y_min, bounds.y_max - corners[:, 1].max())
        near = [b for b, rad in walls if math.hypot(b[0] - o.pose.x, b[1] - o.pose.y)
                <= rad + o.bounding_radius + 2.0 * shrink]
        near_objects = [b for p in scene.objects if p.id != o.id
                        and math.hypot(p.pose.x - o.pose.x, p.pose.y - o.pose.y)
                        <= p.bounding_radius + o.bounding_radius + 4.0 * shrink for b in p.world_boxes()]
        if near:
            room = min(room, geometry.body_signed_distance(mine, near))
        if near_objects:
            room = min(room, 0.5 * geometry.body_signed_distance(mine, near_objects))
        g = max(0.0, room / math.sqrt(2.0) - 1e-9)
        boxes = tuple(dataclasses.replace(b, size_x=b.size_x + 2.0 * g, size_y=b.size_y + 2.0 * g) for b in o.boxes)
        grown.append(dataclasses.replace(o, boxes=boxes))
    return dataclasses.replace(scene, agent=Agent(scene.agent.pose, scene.agent.radius - shrink),
                               objects=tuple(grown))


def _contact_tight(scene: Scene, options: PlannerOptions) -> bool:
    """Whether a contact-tight retry may help: the walls leave the agent no way to the goal
    object, or the object none to its goal region, with the planner's margins beyond the
    clearance (the first attempt's failure may then be theirs), but one with contact."""
    from . import diagnose
    from .motion import rrt
    from .phase1.contacts import contact_ring
    from .phase1.object_path import object_position

    if max(options.rrt_clearance, options.collision_margin) <= 0.0:
        return False
    oid = scene.goal_object
    o = object_position(scene)
    g = scene.goal
    slack = diagnose.CELL / math.sqrt(2.0)
    asked = options.clearance + max(options.rrt_clearance, options.collision_margin) + slack
    spots = [diagnose.walls_narrowest(scene, rrt.agent_footprint(scene), (scene.agent.pose.x, scene.agent.pose.y),
                                      o - contact_ring(scene, oid, 0.02), asked, "the agent"),
             diagnose.walls_narrowest(scene, rrt.object_footprint(scene, oid, inflate_to_agent=False), tuple(o),
                                      [(g.x, g.y)], asked, oid)]
    spots = [s for s in spots if s is not None]
    # Some way is too narrow for the margins; the retry helps only if each is wide enough for
    # contact (as precise as the diagnosis grid): walls that block outright stay a wall error.
    return bool(spots) and all(not s.closed and s.clearance >= options.clearance - slack for s in spots)


def _retry_kind(scene: Scene, options: PlannerOptions, failure: NoSolutionError) -> Optional[str]:
    """Why the contact-tight retry runs after ``failure``: "tight" (a way the goal object needs
    is too narrow for the margins, wide enough for contact), "relocation" (phase II failed: its
    carries of other objects may need such passages; the first failure stays the one reported
    if the retry fails too), "shut_in" (phase I found no reachable contact; the first failure
    is reported as for "relocation"), or None: it does not run."""
    if _contact_tight(scene, options):
        return "tight"
    if failure.phase == "obstacle_removal" and max(options.rrt_clearance, options.collision_margin) > 0.0:
        return "relocation"
    if failure.cause == "no_reachable_contact" and max(options.rrt_clearance, options.collision_margin) > 0.0:
        # Phase I's agent shut in behind the object, in a doorway as wide as itself: with the
        # margins no carry can start there (phase I's freeing carry too), with contact one can.
        return "shut_in"
    return None

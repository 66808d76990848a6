"""The planner's entry point: ``Planner().plan(scene, options, seed, ...) -> Plan`` (and the
module function ``plan`` with the same arguments, on a process-wide planner).

Phase I (``phase1.PhaseOne``) moves the goal object. When it reports that the agent cannot reach
the object or the object cannot reach the goal, obstacle removal (phase II,
``phase2.obstacle_removal.remove_obstacles`` unless the caller gives another
``phases.ObstacleRemoval``, or None for no phase II) is called, and phase I resumes from the
configuration it leaves behind.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

from .caches import PlannerCaches
from .context import ProgressInfo, RunContext
from .errors import InvalidRequestError, NoSolutionError, PlanningError
from .options import PlannerOptions
from .phase1 import PhaseOne
from .phase2.obstacle_removal import remove_obstacles
from .phases import ObstacleRemoval, Outcome, RelocationSegment
from .plan import Plan, TrajectoryBuilder
from .scene import Pose2D, Scene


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
        ctx = RunContext(options, seed, time_limit, progress, cancel, caches=self.caches)
        builder = TrajectoryBuilder((scene.agent.pose.x, scene.agent.pose.y))
        phase1 = PhaseOne(ctx, builder)
        current = scene
        try:
            while True:
                result = phase1.run(current)
                if result.kind == Outcome.SOLVED:
                    break
                if result.kind == Outcome.EXHAUSTED:
                    raise NoSolutionError(f"phase I: {result.reason}", phase="manipulation")
                if obstacle_removal is None or not current.relocatable:
                    why = ("no obstacle removal (phase II) is configured" if obstacle_removal is None
                           else "no object is relocatable")
                    raise NoSolutionError(f"phase I blocked: {result.kind} ({result.reason}); {why}",
                                          phase="manipulation")
                ctx.enter("obstacle_removal")
                segments, new_scene = obstacle_removal(ctx, result.scene, result.kind)
                _check_removal_result(result.scene, new_scene, segments)
                for seg in segments:
                    _append_relocation(builder, seg)
                    ctx.stats.relocations += 1
                    ctx.reference_count += 1
                    ctx.pick_and_places = len(builder.steps)
                current = new_scene.with_agent_pose(Pose2D(*builder.position))
            ctx.enter("done")
        finally:
            ctx.close()
        times, agent, carried, offsets = builder.arrays()
        return Plan(scene_name=scene.name, seed=seed, times=times, agent=agent, carried=carried,
                    offsets=offsets, steps=list(builder.steps), statistics=ctx.stats,
                    reference_pick_and_place_count=ctx.reference_count, planning_time=ctx.elapsed(),
                    goal_object=scene.goal_object)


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

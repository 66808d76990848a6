"""The planner's entry point: ``plan(scene, options, seed, ...) -> Plan``.

Phase I (``manipulation.PhaseOne``) moves the goal object. When it reports that the agent cannot
reach the object or the object cannot reach the goal, the obstacle-removal hook (phase II) is
called, and phase I resumes from the configuration the hook leaves behind.

The hook (argument ``obstacle_removal`` or this module's attribute of that name)::

    hook(ctx, scene, blocked_kind) -> (segments, new_scene)

* ``ctx``: the ``manipulation.Context`` (options, ``ctx.rng`` for any randomness, ``ctx.check()``
  to call between expensive steps, ``ctx.stats`` to add ``search_nodes_expanded``);
* ``scene``: the configuration where phase I got stuck (agent and objects where they are; the agent
  holds nothing);
* ``blocked_kind``: ``manipulation.AGENT_BLOCKED`` or ``manipulation.OBJECT_BLOCKED``;
* returns the executed relocations, in order, as ``RelocationSegment``s (each starting where the
  previous one, or the agent, ends) and the scene after them (agent and moved objects at their
  final poses). Only objects in ``scene.relocatable`` may move. It raises ``NoSolutionError`` when
  it finds no relocation.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Optional, Sequence

import numpy as np

from . import manipulation
from .errors import InvalidRequestError, NoSolutionError, PlanningError
from .manipulation import (AGENT_BLOCKED, EXHAUSTED, OBJECT_BLOCKED, SOLVED, Context, PhaseOne,
                           ProgressInfo)
from .options import PlannerOptions
from .plan import Plan, TrajectoryBuilder
from .scene import Pose2D, Scene


@dataclasses.dataclass
class RelocationSegment:
    """One obstacle pick-and-place: agent approach path (from where the agent is to the contact),
    carry path of the agent (from the contact; the object moves with the agent at ``offset`` =
    object minus agent), and the object's pose when grasped and when released."""

    object_id: str
    approach: np.ndarray
    carry: np.ndarray
    offset: tuple[float, float]
    pick_pose: Pose2D
    place_pose: Pose2D


ObstacleRemoval = Callable[[Context, Scene, str], tuple[Sequence[RelocationSegment], Scene]]

from .obstacle_removal import remove_obstacles as obstacle_removal  # noqa: E402  phase II, the default hook


def plan(scene: Scene, options: Optional[PlannerOptions] = None, seed: Optional[int] = None,
         time_limit: Optional[float] = None, progress: Optional[Callable[[ProgressInfo], None]] = None,
         cancel: Optional[Callable[[], bool]] = None,
         obstacle_removal: Optional[ObstacleRemoval] = None) -> Plan:
    """Plan the pick-and-place sequence that brings the goal object of ``scene`` to its goal.

    seed: None or negative: ``options.seed``. time_limit: None: ``options.time_limit``; <= 0: none.
    Raises ``NoSolutionError`` (with ``phase``), ``PlanningTimeout``, ``PlanningCanceled``.
    """
    options = options or PlannerOptions()
    seed = options.seed if seed is None or seed < 0 else int(seed)
    if time_limit is None:
        time_limit = options.time_limit
    if time_limit is not None and time_limit <= 0:
        time_limit = None
    if time_limit is not None and not math.isfinite(time_limit):
        raise InvalidRequestError(f"time_limit must be finite (got {time_limit})")
    hook = obstacle_removal if obstacle_removal is not None else globals()["obstacle_removal"]
    ctx = Context(options, seed, time_limit, progress, cancel)
    builder = TrajectoryBuilder((scene.agent.pose.x, scene.agent.pose.y))
    phase1 = PhaseOne(ctx, builder)
    current = scene
    try:
        while True:
            result = phase1.run(current)
            if result.kind == SOLVED:
                break
            if result.kind == EXHAUSTED:
                raise NoSolutionError(f"phase I: {result.reason}", phase="manipulation")
            if hook is None or not current.relocatable:
                why = "no obstacle-removal planner is installed" if hook is None else "no object is relocatable"
                raise NoSolutionError(f"phase I blocked: {result.kind} ({result.reason}); {why}",
                                      phase="manipulation")
            ctx.enter("obstacle_removal")
            segments, new_scene = hook(ctx, result.scene, result.kind)
            _check_hook_result(result.scene, new_scene, segments)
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


def _append_relocation(builder: TrajectoryBuilder, seg: RelocationSegment) -> None:
    builder.move(seg.approach)
    builder.grasp(seg.object_id, seg.offset, True, seg.pick_pose)
    builder.move(seg.carry)
    builder.release(seg.place_pose)


def _check_hook_result(before: Scene, after: Scene, segments) -> None:
    moved = {o.id for o in before.objects if o.pose != after.object(o.id).pose}
    illegal = sorted(moved - set(before.relocatable))
    if illegal:
        raise PlanningError(f"obstacle removal moved objects that are not relocatable: {', '.join(illegal)}",
                            phase="obstacle_removal")
    if not segments:
        raise NoSolutionError("obstacle removal found no relocation", phase="obstacle_removal")

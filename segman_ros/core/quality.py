"""Plan-quality figures: what a person watching the plan would judge it by.

The figures are computed from the plan alone (the scene only names the goal object when the plan
does not), so a plan read back from ``plan.json``, a bench worker or a ROS response gives the
same numbers. Lengths are in metres, the duration in seconds.

* ``object_path_length`` adds up every carried object's motion (the goal object's and every
  obstacle's); ``goal_object_path_length`` is the goal object's share of it.
* ``trajectory_duration`` is the end time of the trajectory as the node publishes it: timed by
  ``core.timing`` under the node's ``max_velocity`` and ``max_acceleration``, resting at every
  grasp and release (not the planner's nominal stamps).
* A pick-and-place's displacement is the straight distance from the object's pose when grasped to
  its pose when released; a plan without any has 0 for the smallest and the median.
"""
from __future__ import annotations

import dataclasses
import statistics
from typing import Optional

import numpy as np

from .options import NodeOptions
from .plan import Plan
from .scene import Scene
from .timing import grasp_stops, time_parametrize


@dataclasses.dataclass(frozen=True)
class PlanQuality:
    pick_and_place_count: int
    obstacle_relocations: int
    goal_object_path_length: float   # m
    object_path_length: float        # m, all carried objects together
    agent_path_length: float         # m
    trajectory_duration: float       # s, under the node's velocity and acceleration limits
    min_displacement: float          # m, smallest pick-to-place distance of one pick-and-place
    median_displacement: float       # m

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def summary(self) -> str:
        """One line for a person: counts, lengths, duration and the displacements."""
        moves = (f"displacement per pick-and-place: smallest {self.min_displacement:.3f} m, "
                 f"median {self.median_displacement:.3f} m") if self.pick_and_place_count else "no pick-and-place"
        return (f"quality: {self.pick_and_place_count} pick-and-place ({self.obstacle_relocations} relocation"
                f"{'' if self.obstacle_relocations == 1 else 's'}), object paths {self.object_path_length:.2f} m "
                f"(goal object {self.goal_object_path_length:.2f} m), agent path {self.agent_path_length:.2f} m, "
                f"{self.trajectory_duration:.1f} s of motion at the node's limits; {moves}")


def plan_quality(plan: Plan, scene: Optional[Scene] = None, max_velocity: Optional[float] = None,
                 max_acceleration: Optional[float] = None) -> PlanQuality:
    """The figures of ``plan``; the limits default to the node's defaults (``NodeOptions``)."""
    node = NodeOptions()
    v_max = node.max_velocity if max_velocity is None else float(max_velocity)
    a_max = node.max_acceleration if max_acceleration is None else float(max_acceleration)
    goal = plan.goal_object or (scene.goal_object if scene is not None else "")
    per_object = carried_path_lengths(plan)
    displacements = [float(np.hypot(s.place_pose.x - s.pick_pose.x, s.place_pose.y - s.pick_pose.y))
                     for s in plan.steps]
    duration = 0.0
    if len(plan.agent):
        times, _ = time_parametrize(plan.agent, grasp_stops(plan.carried), v_max, a_max)
        duration = float(times[-1])
    return PlanQuality(
        pick_and_place_count=plan.pick_and_place_count,
        obstacle_relocations=sum(1 for s in plan.steps if s.obstacle_relocation),
        goal_object_path_length=per_object.get(goal, 0.0),
        object_path_length=float(sum(per_object.values())),
        agent_path_length=float(np.linalg.norm(np.diff(plan.agent, axis=0), axis=1).sum()) if len(plan.agent) else 0.0,
        trajectory_duration=duration,
        min_displacement=min(displacements, default=0.0),
        median_displacement=float(statistics.median(displacements)) if displacements else 0.0)


def carried_path_lengths(plan: Plan) -> dict[str, float]:
    """Path length of each carried object (m): an object moves from point ``i`` to ``i + 1``
    only when both points carry it (the plan's semantics), at the agent's position plus offset."""
    held = plan.agent + plan.offsets
    lengths: dict[str, float] = {}
    for i in range(len(plan.carried) - 1):
        obj = plan.carried[i]
        if obj and plan.carried[i + 1] == obj:
            lengths[obj] = lengths.get(obj, 0.0) + float(np.hypot(*(held[i + 1] - held[i])))
    return lengths

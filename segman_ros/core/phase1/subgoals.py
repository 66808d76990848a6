"""Alg. 1 of the paper: adaptive subgoal selection over the waypoints of the object's path."""
from __future__ import annotations

import dataclasses
from typing import Callable, Optional


@dataclasses.dataclass
class SubgoalOutcome:
    success: bool
    reached: list[int]          # waypoint index of every feasible subgoal, in order
    stuck: Optional[int] = None  # waypoint index where the object was when the path failed


def adaptive_subgoals(n_waypoints: int, theta: int, feasible: Callable[[int, int], bool],
                      done: Optional[Callable[[], bool]] = None) -> SubgoalOutcome:
    """The paper's Alg. 1 over waypoints ``0 .. n_waypoints - 1`` (the object starts at 0).

    ``feasible(p_prev, p_i)`` tries to move the object from waypoint ``p_prev`` to ``p_i`` and
    commits the motion when it succeeds. The first subgoal is the last waypoint; after ``theta``
    consecutive feasible subgoals the step doubles; a failure halves it; a failure at step 1 ends
    the path and reports where the object got stuck. ``done()``, asked after each feasible
    subgoal, ends the path early (the object is delivered before its last waypoint).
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
            if done is not None and done():
                return SubgoalOutcome(True, reached)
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

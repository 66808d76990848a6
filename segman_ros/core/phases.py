"""What the two phases share: phase I's outcomes, the relocation segments phase II hands back,
and the obstacle-removal interface the planner calls phase II through.

Both phases and the planner import this module; it imports neither phase.
"""
from __future__ import annotations

import dataclasses
import enum
from typing import TYPE_CHECKING, Protocol, Sequence

import numpy as np

from .scene import Pose2D, Scene

if TYPE_CHECKING:
    from .context import RunContext


class Outcome(enum.StrEnum):
    """How one phase I run ended (the values are the words of the error messages)."""

    SOLVED = "solved"
    AGENT_BLOCKED = "agent cannot reach object"
    OBJECT_BLOCKED = "object cannot reach goal"
    EXHAUSTED = "iteration limit"


BLOCKED = (Outcome.AGENT_BLOCKED, Outcome.OBJECT_BLOCKED)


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


class ObstacleRemoval(Protocol):
    """Phase II as the planner calls it when phase I is blocked::

        removal(ctx, scene, blocked) -> (segments, new_scene)

    * ``ctx``: the run context (options, ``ctx.rng`` for any randomness, ``ctx.check()`` between
      expensive steps, ``ctx.stats`` to add ``search_nodes_expanded``, ``ctx.caches``);
    * ``scene``: the configuration where phase I got stuck (the agent holds nothing);
    * ``blocked``: ``Outcome.AGENT_BLOCKED`` or ``Outcome.OBJECT_BLOCKED``;
    * returns the executed relocations, in order (each starting where the previous one, or the
      agent, ends) and the scene after them. Only objects in ``scene.relocatable`` may move.
      Raises ``NoSolutionError`` when it finds no relocation.
    """

    def __call__(self, ctx: "RunContext", scene: Scene,
                 blocked: Outcome) -> tuple[Sequence[RelocationSegment], Scene]: ...

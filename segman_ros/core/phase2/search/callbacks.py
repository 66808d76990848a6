"""The callables the obstacle-removal search is written against.

Phase II never plans motions itself: it asks phase I through these small interfaces, so every
building block can be tested with fakes and wired to the real RRT and optimizer later.
Every callable must be deterministic given its arguments (and the generator it is handed), so
that the same seed gives the same plan.
"""
from __future__ import annotations

from typing import Any, Optional, Protocol

import numpy as np

from ...scene import Scene


class PathExists(Protocol):
    """Plan the blocked path (pick path or goal-object path, fixed by the caller) in ``scene``.

    Returns the path as an ``(N, 2)`` array of x, y waypoints (agent positions for a pick path,
    goal-object positions for an object path), or ``None`` when none was found. The search calls
    it on scenes with objects removed (preliminary elimination) and on search configurations
    (termination test).
    """

    def __call__(self, scene: Scene) -> Optional[np.ndarray]: ...


class Reachable(Protocol):
    """True when the agent can reach (plan a pick of) ``object_id`` in ``scene``."""

    def __call__(self, scene: Scene, object_id: str) -> bool: ...


class Relocate(Protocol):
    """Pick ``object_id`` and place it near ``target_xy`` (soft position cost).

    Returns ``(new_scene, segment)``: the scene after the pick-and-place (object and agent at
    their final poses) and an opaque motion segment that the search hands back in its result;
    or ``None`` when no feasible pick-and-place was found. ``rng`` seeds any random restarts.
    """

    def __call__(self, scene: Scene, object_id: str, target_xy: tuple[float, float],
                 rng: np.random.Generator) -> Optional[tuple[Scene, Any]]: ...


class Progress(Protocol):
    """Feedback after each expansion; keyword arguments only."""

    def __call__(self, *, phase: str, nodes_expanded: int, best_score: float,
                 elapsed: float) -> None: ...


class Cancel(Protocol):
    """True once the caller wants the search to stop (e.g. an action goal was canceled)."""

    def __call__(self) -> bool: ...

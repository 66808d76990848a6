"""The run context: what every planning call of one request shares."""
from __future__ import annotations

import dataclasses
import time
from typing import Callable, Optional

import numpy as np

from .caches import PlannerCaches, default_caches
from .errors import PlanningCanceled, PlanningTimeout
from .motion import optimizer
from .options import PlannerOptions
from .plan import Statistics


@dataclasses.dataclass(frozen=True)
class ProgressInfo:
    phase: str
    elapsed: float
    pick_and_places: int
    nodes_expanded: int


class RunContext:
    """Options, the request's random generator, statistics, the time limit, cancellation,
    progress reporting and the planner's caches."""

    def __init__(self, options: PlannerOptions, seed: int, time_limit: Optional[float] = None,
                 progress: Optional[Callable[[ProgressInfo], None]] = None,
                 cancel: Optional[Callable[[], bool]] = None,
                 caches: Optional[PlannerCaches] = None):
        self.options = options
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.stats = Statistics()
        self.caches = caches if caches is not None else default_caches()
        self.t0 = time.monotonic()
        self.time_limit = time_limit
        self.deadline = None if time_limit is None else self.t0 + float(time_limit)
        self.progress = progress
        self.cancel = cancel
        self.phase = ""
        self._phase_t0 = self.t0
        self.pick_and_places = 0
        self.reference_count = 0
        # Grasp offsets (object minus agent) of the goal object that phase I needs and the agent
        # cannot reach; phase II (AGENT_BLOCKED) then clears the way to one of them. None: any.
        self.needed_contacts: Optional[np.ndarray] = None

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
        """Add one optimizer result to the statistics (a closed-form straight carry counts as one)."""
        if res.status == optimizer.STRAIGHT:
            self.stats.straight_carries += 1
            return
        self.stats.optimizer_calls += 1
        self.stats.optimizer_iterations += res.iterations
        self.stats.optimizer_seconds += res.seconds
        self.stats.optimizer_build_seconds += res.build_seconds



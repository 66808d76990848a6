"""The planner's caches: one bounded design (``BoundedCache``, least recently used out) and the
set a planner instance owns (``PlannerCaches``), reached by the planning code through the run
context (``ctx.caches``). Sizes come from ``PlannerOptions.caches``.

Every cache holds only values that its key decides completely (problem structures, grids of the
walls), so evicting an entry costs time, never changes a plan.
"""
from __future__ import annotations

import collections
from typing import Any, Callable, Hashable, Optional

from .options import CacheSizes


class BoundedCache:
    """A mapping of at most ``size`` entries; the least recently used goes first.

    With ``max_bytes`` and ``sizeof`` (value -> bytes) the entries' bytes are bounded too (the
    newest entry always stays): grids of a hall are thousands of times a room's."""

    def __init__(self, size: int, max_bytes: Optional[int] = None,
                 sizeof: Optional[Callable[[Any], int]] = None):
        if size < 1:
            raise ValueError(f"cache size must be at least 1 (got {size})")
        self.size = int(size)
        self.max_bytes = None if max_bytes is None or sizeof is None else int(max_bytes)
        self._sizeof = sizeof
        self._bytes: dict[Hashable, int] = {}
        self.total_bytes = 0
        self._entries: "collections.OrderedDict[Hashable, Any]" = collections.OrderedDict()

    def get(self, key: Hashable) -> Optional[Any]:
        """The value of ``key`` (now the most recently used), or None."""
        if key not in self._entries:
            return None
        self._entries.move_to_end(key)
        return self._entries[key]

    def put(self, key: Hashable, value: Any) -> None:
        self._entries[key] = value
        self._entries.move_to_end(key)
        if self.max_bytes is not None:
            self.total_bytes -= self._bytes.get(key, 0)
            self._bytes[key] = int(self._sizeof(value))
            self.total_bytes += self._bytes[key]
        while len(self._entries) > self.size or (
                self.max_bytes is not None and self.total_bytes > self.max_bytes and len(self._entries) > 1):
            old, _ = self._entries.popitem(last=False)
            if self.max_bytes is not None:
                self.total_bytes -= self._bytes.pop(old, 0)

    def get_or_make(self, key: Hashable, make: Callable[[], Any]) -> Any:
        """The value of ``key``, made by ``make()`` and kept when missing."""
        if key in self._entries:
            self._entries.move_to_end(key)
            return self._entries[key]
        value = make()
        self.put(key, value)
        return value

    def __contains__(self, key: Hashable) -> bool:
        return key in self._entries

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        self._entries.clear()
        self._bytes.clear()
        self.total_bytes = 0


def array_bytes(value: Any) -> int:
    """Bytes of the numpy arrays a cached value holds: its own, its attributes', and those of
    an attribute ``grid`` (a phase II reach), one level deep."""
    import numpy as np

    total = 0
    for v in (value, getattr(value, "grid", None)):
        if isinstance(v, np.ndarray):
            total += v.nbytes
        elif v is not None and hasattr(v, "__dict__"):
            total += sum(a.nbytes for a in vars(v).values() if isinstance(a, np.ndarray))
    return total


class PlannerCaches:
    """The caches that outlive one request (a worker keeps one planner, hence one of these, for
    its life): the optimizer's problem structures, the grids of the walls and phase I's hall
    route grids."""

    def __init__(self, sizes: Optional[CacheSizes] = None):
        sizes = sizes or CacheSizes()
        self.sizes = sizes
        self.optimizer_structures = BoundedCache(sizes.optimizer_structures)
        self.optimizer_steps = BoundedCache(sizes.optimizer_steps)
        self.contact_solvers = BoundedCache(sizes.contact_solvers)
        self.wall_grids = BoundedCache(sizes.wall_grids)
        self.static_free_grids = BoundedCache(sizes.static_free_grids)
        self.hall_grids = BoundedCache(sizes.hall_grids, sizes.hall_grid_bytes, array_bytes)

    def clear(self) -> None:
        for cache in (self.optimizer_structures, self.optimizer_steps, self.contact_solvers,
                      self.wall_grids, self.static_free_grids, self.hall_grids):
            cache.clear()


_DEFAULT: Optional[PlannerCaches] = None


def default_caches() -> PlannerCaches:
    """The process-wide caches of ``planner.plan`` and of callers that pass none (tests, tools)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = PlannerCaches()
    return _DEFAULT

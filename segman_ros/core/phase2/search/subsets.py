"""Object set generation: candidate obstacle subsets and their preliminary elimination.

Candidates are the non-empty subsets of the relocatable obstacles, smallest first and, within
one size, in the order of the obstacle list (``itertools.combinations`` order), so the order is
deterministic. A subset survives the preliminary elimination when the blocked path exists with
its objects taken out of the scene. Subsets are tested lazily: ``SubsetGenerator.next_batch``
tests candidates only until ``y`` more have survived, so the forest can ask for the next batch
when its trees are deep enough.
"""
from __future__ import annotations

import dataclasses
import itertools
from typing import Callable, Iterator, Optional, Sequence

import numpy as np

from ...errors import SceneError, UnknownObjectError
from ...options import PlannerOptions
from ...scene import Scene
from .callbacks import PathExists


@dataclasses.dataclass(frozen=True)
class SurvivingSubset:
    """A subset that passed the preliminary elimination.

    objects: the obstacle ids, in the order of the obstacle list.
    path: the ``(N, 2)`` path found with these objects removed (used for clustering and for the
        blue cells of the local occupancy grid).
    reused_from: when the path planner missed for this subset, the smaller surviving subset whose
        path was reused (removing more objects cannot block a path); ``None`` otherwise.
    """

    objects: tuple[str, ...]
    path: np.ndarray
    reused_from: Optional[tuple[str, ...]] = None

    @property
    def size(self) -> int:
        return len(self.objects)


def candidate_subsets(obstacles: Sequence[str], max_size: int) -> Iterator[tuple[str, ...]]:
    """Non-empty subsets of ``obstacles`` with at most ``max_size`` members, smallest first."""
    for k in range(1, min(max_size, len(obstacles)) + 1):
        yield from itertools.combinations(tuple(obstacles), k)


def without_objects(scene: Scene, object_ids: Sequence[str]) -> Scene:
    """``scene`` with the given movable objects taken out (not validated: a planning scene)."""
    gone = set(object_ids)
    return dataclasses.replace(
        scene,
        objects=tuple(b for b in scene.objects if b.id not in gone),
        relocatable=tuple(r for r in scene.relocatable if r not in gone))


def resolve_obstacles(scene: Scene, allowed: Optional[Sequence[str]] = None) -> tuple[str, ...]:
    """The obstacle ids the search may relocate: ``allowed`` if given, else ``scene.relocatable``.

    Duplicates are dropped (first occurrence kept); an unknown id or the goal object raises.
    """
    ids = scene.relocatable if allowed is None else tuple(allowed)
    known = {b.id for b in scene.objects}
    out: list[str] = []
    for i, oid in enumerate(ids):
        if oid not in known:
            raise UnknownObjectError(f"relocatable[{i}]", f"'{oid}' is not a movable object")
        if oid == scene.goal_object:
            raise SceneError(f"relocatable[{i}]", "the goal object cannot be an obstacle")
        if oid not in out:
            out.append(oid)
    return tuple(out)


class SubsetGenerator:
    """Lazily tests candidate subsets and hands out the survivors in batches.

    ``path_exists`` is called once per tested subset, on the scene without that subset.
    ``checkpoint`` (optional) is called before each test; it raises to stop (cancel, timeout).
    Iterating the generator yields batches until every candidate has been tested.
    """

    def __init__(self, scene: Scene, path_exists: PathExists, options: PlannerOptions,
                 allowed: Optional[Sequence[str]] = None,
                 checkpoint: Optional[Callable[[], None]] = None):
        self.scene = scene
        self.obstacles = resolve_obstacles(scene, allowed)
        self.batch_size = options.subsets_per_batch
        self._path_exists = path_exists
        self._checkpoint = checkpoint
        self._candidates = candidate_subsets(self.obstacles, options.max_subset_size)
        self.survivors: list[SurvivingSubset] = []
        self.eliminated: list[tuple[str, ...]] = []
        self.exhausted = not self.obstacles

    @property
    def tested(self) -> int:
        return len(self.survivors) + len(self.eliminated)

    def _test(self, subset: tuple[str, ...]) -> Optional[SurvivingSubset]:
        path = self._path_exists(without_objects(self.scene, subset))
        if path is not None:
            return SurvivingSubset(subset, _as_path(path))
        # The planner is incomplete; a superset of a survivor is clear by monotonicity, so a
        # miss there must not eliminate it. The smallest such survivor's path stays valid.
        members = set(subset)
        for s in self.survivors:
            if set(s.objects) < members:
                return SurvivingSubset(subset, s.path, reused_from=s.objects)
        return None

    def next_batch(self, size: Optional[int] = None) -> list[SurvivingSubset]:
        """Test candidates until ``size`` (default ``y``) more survive or none are left."""
        want = self.batch_size if size is None else size
        batch: list[SurvivingSubset] = []
        while len(batch) < want and not self.exhausted:
            subset = next(self._candidates, None)
            if subset is None:
                self.exhausted = True
                break
            if self._checkpoint is not None:
                self._checkpoint()
            found = self._test(subset)
            if found is None:
                self.eliminated.append(subset)
            else:
                self.survivors.append(found)
                batch.append(found)
        return batch

    def __iter__(self) -> Iterator[list[SurvivingSubset]]:
        while True:
            batch = self.next_batch()
            if not batch:
                return
            yield batch


def _as_path(path: np.ndarray) -> np.ndarray:
    arr = np.asarray(path, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 2 or len(arr) == 0:
        raise ValueError(f"path_exists must return an (N, 2) array, got shape {arr.shape}")
    return np.ascontiguousarray(arr[:, :2])

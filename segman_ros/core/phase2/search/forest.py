"""Guided forward search for obstacle removal: a forest with one tree per obstacle subset.

The search starts from the scene in which the blocked path (pick path or goal-object path) was
not found. Subsets of the relocatable obstacles that pass the preliminary elimination are
clustered by their removal paths and each gets a tree whose root is the start configuration.
Each round the best-scoring node of the whole forest is expanded: every reachable object of its
subset is tried at sampled LOG placements near its current position, the best
``children_kept`` results become children, and the search ends when a child's configuration
admits the blocked path.

Node score (``options.reference_node_score`` False, the paper's eq. 2)::

    S(n) = alpha * sqrt(1 / V_n) + gamma^V_n * (|C_i| / max_k |C_k|) * ((1 / |o_set|) * S_r * S_x)^2

with S_r = r + 1, r the number of the subset's objects reachable in the node's configuration.
With ``reference_node_score`` True, the authors' code's variant: the tree's weight starts at its
subset score S_o and is multiplied by gamma each time one of its nodes is expanded, and
``S(n) = (S_x * sqrt(weight) * (1 + r')) ** 2 + alpha * sqrt(1 / V_n)``, r' counting the
reachable objects of the subset other than the one whose relocation made the node.
Equal scores go to the newer node. V_n starts at 1 and grows by one per expansion of the node.

Deliberate choices beyond the paper: the root configuration is not tested for the blocked path
(the caller has just failed to find it); only kept children are tested, best first; a node with
no reachable object, or with no placement for any of them, is never selected again (its
expansion cannot produce anything); new subsets are added when every tree that can still grow
has reached ``depth_threshold``, or when no tree can grow.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Callable, Optional, Sequence

import numpy as np

from ...caches import BoundedCache
from ...errors import NoSolutionError, PlanningCanceled, PlanningTimeout
from ...options import PlannerOptions
from ...scene import Pose2D, Scene
from .callbacks import Cancel, PathExists, Progress, Reachable, Relocate
from .clustering import ScoredSubset, cluster_subsets, obstacle_region
from .occupancy import BlueRegion, ConfigurationScorer, sample_placements
from .subsets import SubsetGenerator, SurvivingSubset

PHASE = "obstacle_removal"  # the planner's phase name (ctx.enter), so feedback shows one name


# ----------------------------------------------------------------------------- scores

def paper_node_score(visits: int, cluster_fraction: float, subset_size: int, s_r: float,
                     s_x: float, alpha: float, gamma: float) -> float:
    """Eq. 2 of the paper for one node."""
    return (alpha * math.sqrt(1.0 / visits)
            + gamma ** visits * cluster_fraction * ((1.0 / subset_size) * s_r * s_x) ** 2)


def reference_node_score(visits: int, weight: float, multiplier: float, s_x: float,
                         alpha: float) -> float:
    """The authors' code's node score: (S_x * sqrt(weight) * multiplier)^2 + alpha * sqrt(1/V)."""
    return (s_x * math.sqrt(weight) * multiplier) ** 2 + alpha * math.sqrt(1.0 / visits)


# ----------------------------------------------------------------------------- data

@dataclasses.dataclass(frozen=True)
class Relocation:
    """One pick-and-place of the search.

    object_id: the object moved.
    target: the LOG placement point it was asked to go near (x, y).
    pose: where it actually ended (the optimizer's position cost is soft).
    segment: phase I's motion for it, as returned by the relocate callable (opaque here).
    """

    object_id: str
    target: tuple[float, float]
    pose: Pose2D
    segment: Any


@dataclasses.dataclass(eq=False)
class Tree:
    """The tree of one obstacle subset.

    index: position in the forest (subset generation order).
    scored: the subset with its cluster data and S_o (replaced when the forest is re-clustered).
    blue: what its LOGs paint blue.
    scorer: its configuration scorer (S_x).
    nodes: its nodes, root first.
    expansions: how many times one of its nodes was expanded (drives the reference weight).
    """

    index: int
    scored: ScoredSubset
    blue: BlueRegion
    scorer: ConfigurationScorer
    nodes: list["Node"] = dataclasses.field(default_factory=list)
    expansions: int = 0

    @property
    def objects(self) -> tuple[str, ...]:
        return self.scored.objects

    @property
    def max_depth(self) -> int:
        return max((n.depth for n in self.nodes), default=0)

    @property
    def can_grow(self) -> bool:
        return any(n.selectable for n in self.nodes)

    def weight(self, gamma: float) -> float:
        return self.scored.score * gamma ** self.expansions


@dataclasses.dataclass(eq=False)
class Node:
    """A search node n = (x, o_set).

    id: creation number across the forest (newer = larger; breaks ties).
    tree: the tree (and so the subset) it belongs to.
    scene: the configuration x.
    parent: the node it was expanded from (None for a root).
    depth: relocations from the root.
    relocation: the relocation that made it from its parent (None for a root).
    reachable: the subset's objects the agent can reach in ``scene``, in subset order.
    s_x: configuration score.
    visits: V_n, 1 at creation, +1 per expansion.
    selectable: False once expanding it can produce nothing.
    """

    id: int
    tree: Tree
    scene: Scene
    parent: Optional["Node"]
    depth: int
    relocation: Optional[Relocation]
    reachable: tuple[str, ...]
    s_x: float
    visits: int = 1
    selectable: bool = True

    @property
    def s_r(self) -> int:
        return len(self.reachable) + 1

    def chain(self) -> list[Relocation]:
        """The relocations from the root to this node, in execution order."""
        out, node = [], self
        while node is not None and node.relocation is not None:
            out.append(node.relocation)
            node = node.parent
        return out[::-1]


@dataclasses.dataclass(frozen=True)
class SearchResult:
    """A configuration that admits the blocked path, and how to get there.

    objects: the winning subset.
    relocations: the pick-and-places, in execution order (one per tree level).
    scene: the final configuration.
    path: the blocked path as found in ``scene``.
    nodes_expanded: expansions performed.
    subsets_tested: candidate subsets that went through the preliminary elimination.
    """

    objects: tuple[str, ...]
    relocations: tuple[Relocation, ...]
    scene: Scene
    path: np.ndarray
    nodes_expanded: int
    subsets_tested: int


# ----------------------------------------------------------------------------- search

class ForestSearch:
    """One obstacle-removal search; call ``run()`` once.

    scene: the start configuration (the blocked path was not found in it).
    path_exists: plans the blocked path in a scene (see ``callbacks.PathExists``).
    relocate: moves one object near a point (``callbacks.Relocate``).
    reachable: can the agent reach an object (``callbacks.Reachable``); cached per configuration.
    options: planner options (phase II fields).
    rng: the only randomness (placement sampling, and handed to ``relocate``).
    allowed: obstacles that may be moved (default ``scene.relocatable``).
    sweep_radius: half-width of the removal path's corridor in the LOG (default agent radius).
    progress: called after every expansion.
    cancel: polled before every callable invocation; True raises ``PlanningCanceled``.
    deadline: ``clock()`` value after which ``PlanningTimeout`` is raised (same polling).
    clock: monotonic time source.
    """

    def __init__(self, scene: Scene, path_exists: PathExists, relocate: Relocate,
                 reachable: Reachable, options: PlannerOptions, rng: np.random.Generator, *,
                 allowed: Optional[Sequence[str]] = None, sweep_radius: Optional[float] = None,
                 progress: Optional[Progress] = None, cancel: Optional[Cancel] = None,
                 deadline: Optional[float] = None, clock: Callable[[], float] = time.monotonic):
        self.scene = scene
        self.options = options
        self.rng = rng
        self.sweep_radius = sweep_radius
        self._path_exists = path_exists
        self._relocate = relocate
        self._reachable = reachable
        self._progress = progress
        self._cancel = cancel
        self._deadline = deadline
        self._clock = clock
        self._start = clock()
        self.generator = SubsetGenerator(scene, path_exists, options, allowed, self.checkpoint)
        self.region = (obstacle_region(scene, self.generator.obstacles, options.cluster_margin)
                       if self.generator.obstacles else None)
        self.trees: list[Tree] = []
        self.nodes: list[Node] = []
        self.expansions = 0
        self._next_id = -1
        # (configuration, object) -> reachable; bounded, and the answer is the key's alone.
        self._reach_cache = BoundedCache(options.caches.search_entries)

    # -- feedback

    def checkpoint(self) -> None:
        """Raise if the caller canceled or the deadline passed."""
        if self._cancel is not None and self._cancel():
            raise PlanningCanceled("obstacle removal canceled", phase=PHASE)
        if self._deadline is not None and self._clock() >= self._deadline:
            raise PlanningTimeout(f"obstacle removal ran out of time after "
                                  f"{self.expansions} expansions", phase=PHASE)

    # -- scoring

    def node_score(self, node: Node) -> float:
        o = self.options
        tree = node.tree
        if o.reference_node_score:
            moved = node.relocation.object_id if node.relocation is not None else None
            others = sum(1 for r in node.reachable if r != moved)
            return reference_node_score(node.visits, tree.weight(o.gamma), 1 + others, node.s_x,
                                        o.alpha)
        return paper_node_score(node.visits, tree.scored.cluster_fraction, len(tree.objects),
                                node.s_r, node.s_x, o.alpha, o.gamma)

    def _best(self, nodes: Sequence[Node], k: int = 1) -> list[Node]:
        """The ``k`` best nodes by score; on equal scores the newer node comes first."""
        return sorted(nodes, key=lambda n: (self.node_score(n), n.id), reverse=True)[:k]

    def select(self) -> Optional[Node]:
        return next(iter(self._best([n for n in self.nodes if n.selectable])), None)

    # -- building

    def _is_reachable(self, scene: Scene, object_id: str) -> bool:
        key = (scene, object_id)
        if key not in self._reach_cache:
            self.checkpoint()
            self._reach_cache.put(key, bool(self._reachable(scene, object_id)))
        return self._reach_cache.get(key)

    def _make_node(self, tree: Tree, scene: Scene, parent: Optional[Node],
                   relocation: Optional[Relocation]) -> Node:
        reachable = tuple(o for o in tree.objects if self._is_reachable(scene, o))
        self._next_id += 1
        node = Node(id=self._next_id, tree=tree, scene=scene, parent=parent,
                    depth=0 if parent is None else parent.depth + 1, relocation=relocation,
                    reachable=reachable, s_x=tree.scorer.score(scene))
        node.selectable = bool(reachable)
        return node

    def _recluster(self, subsets: Sequence[SurvivingSubset]) -> dict[tuple[str, ...], ScoredSubset]:
        return cluster_subsets(subsets, self.region, self.options.dtw_threshold,
                               self.options.phase2.dtw_points).by_objects()

    def add_batch(self) -> int:
        """Test subsets until y more survive; re-cluster; plant their trees. Returns how many."""
        batch = self.generator.next_batch()
        if not batch:
            return 0
        scored = self._recluster(self.generator.survivors)
        for tree in self.trees:  # cluster sizes change as subsets arrive
            tree.scored = scored[tree.objects]
        for s in batch:
            blue = BlueRegion.for_subset(self.scene, s.objects, s.path, self.sweep_radius)
            tree = Tree(len(self.trees), scored[s.objects], blue,
                        ConfigurationScorer(self.scene, s.objects, blue, self.options))
            self.trees.append(tree)
            root = self._make_node(tree, self.scene, None, None)
            tree.nodes.append(root)
            self.nodes.append(root)
        return len(batch)

    def _wants_more_subsets(self) -> bool:
        if self.generator.exhausted:
            return False
        growing = [t for t in self.trees if t.can_grow]
        return not growing or all(t.max_depth >= self.options.depth_threshold for t in growing)

    # -- expansion

    def expand(self, node: Node) -> Optional[SearchResult]:
        """Expand ``node``; return a result if one of its kept children admits the path."""
        tree = node.tree
        node.visits += 1
        tree.expansions += 1
        self.expansions += 1
        children: list[Node] = []
        any_candidate = False
        for oid in node.reachable:
            targets = sample_placements(node.scene, oid, tree.blue, self.options, self.rng)
            any_candidate |= len(targets) > 0
            for xy in targets:
                self.checkpoint()
                target = (float(xy[0]), float(xy[1]))
                moved = self._relocate(node.scene, oid, target, self.rng)
                if moved is None:
                    continue
                new_scene, segment = moved
                reloc = Relocation(oid, target, new_scene.object(oid).pose, segment)
                children.append(self._make_node(tree, new_scene, node, reloc))
        if not any_candidate:
            node.selectable = False
        kept = self._best(children, self.options.children_kept)
        in_order = sorted(kept, key=lambda c: c.id)
        tree.nodes.extend(in_order)
        self.nodes.extend(in_order)
        for child in kept:  # best first
            self.checkpoint()
            path = self._path_exists(child.scene)
            if path is not None:
                return SearchResult(tree.objects, tuple(child.chain()), child.scene,
                                    np.asarray(path, dtype=float), self.expansions,
                                    self.generator.tested)
        return None

    def run(self) -> SearchResult:
        try:
            return self._run()
        finally:
            self._release()

    def _release(self) -> None:
        """Drop the callables once the search is over. They tie the search into reference
        cycles (the generator's checkpoint is this search's method; a subclass's relocate may
        close over it), which only the cyclic collector frees, and late: a hall's search holds
        its problem's grids, hundreds of MB, that then outlived it into the next search."""
        self.generator._checkpoint = None
        self.generator._path_exists = None
        self._path_exists = self._relocate = self._reachable = None
        self._reach_cache.clear()

    def _run(self) -> SearchResult:
        self.checkpoint()
        if not self.generator.obstacles:
            raise NoSolutionError("no relocatable obstacle to move", phase=PHASE)
        self.add_batch()
        if not self.trees:
            raise NoSolutionError(
                f"no subset of at most {self.options.max_subset_size} of the obstacles "
                f"({', '.join(self.generator.obstacles)}) clears the path", phase=PHASE)
        while self.expansions < self.options.max_expansions:
            self.checkpoint()
            while self._wants_more_subsets() and self.add_batch():
                pass
            node = self.select()
            if node is None:
                raise NoSolutionError(
                    f"no subset's obstacles can be relocated (tried {len(self.trees)} subsets, "
                    f"{self.expansions} expansions)", phase=PHASE)
            best = self.node_score(node)
            result = self.expand(node)
            if self._progress is not None:
                self._progress(phase=PHASE, nodes_expanded=self.expansions, best_score=best,
                               elapsed=self._clock() - self._start)
            if result is not None:
                return result
        raise NoSolutionError(f"no configuration admitting the path within "
                              f"{self.options.max_expansions} expansions", phase=PHASE)


def forward_search(scene: Scene, path_exists: PathExists, relocate: Relocate,
                   reachable: Reachable, options: PlannerOptions, rng: np.random.Generator,
                   **kwargs: Any) -> SearchResult:
    """Run one obstacle-removal search (see ``ForestSearch`` for the arguments)."""
    return ForestSearch(scene, path_exists, relocate, reachable, options, rng, **kwargs).run()

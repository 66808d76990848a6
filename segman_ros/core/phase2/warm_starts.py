"""Warm starts of a relocation's carry (phase II): the straight line when the rigid agent+object
pair clears it, else paths of that pair on a grid, to the placement target or to the reachable
point nearest to it and off the task route."""
from __future__ import annotations

from typing import Iterator, Optional, Sequence

import numpy as np

from .. import geometry
from ..caches import BoundedCache, array_bytes
from ..geometry import Footprint
from ..motion import optimizer
from ..options import PlannerOptions
from ..scene import Scene
from .freegrid import FreeGrid


class CarryWarmStarts:
    """The warm starts of one search (its pair grids are kept by configuration and grasp)."""

    def __init__(self, options: PlannerOptions):
        self.tuning = options.phase2
        self.margin = optimizer.clear_margin(options)
        self._pair_grids = BoundedCache(options.caches.search_entries, options.caches.search_grid_bytes,
                                        array_bytes)
        self.grid_args: dict = {}   # FreeGrid window arguments (seeds, growth limit) of the search
        # Whether the pair may be asked on the fine grid too (the search sets it when its own
        # grids needed the fine cell: passages barely wider than the agent; elsewhere the fine
        # pair grid costs much and finds nothing the coarse one misses).
        self.fine_pairs = False
        # The search's own grid cell: without fine_pairs, the pair grid's second cell (a box a
        # few centimetres narrower than an agent-wide corridor has no node on the coarse one;
        # the search pays for grids of that cell anyway).
        self.search_cell: Optional[float] = None

    def for_target(self, scene: Scene, object_id: str, contacts, o: np.ndarray, tgt: np.ndarray,
                   earlier_ends: Sequence[np.ndarray], blue) -> Iterator[tuple[int, np.ndarray]]:
        """(contact index, object path) pairs to try, best first, at most ``phase2.carry_tries``.

        ``contacts``: the object's usable grasps (``opt``, ``deltas``, ``contacts``);
        ``earlier_ends``: where earlier relocations of this object from this configuration (in
        this tree) ended; ``blue``: the tree's LOG blue region (or None).

        First the contact whose rigid straight carry stays clearest, when it clears the margin.
        Then grid paths of the carried pair for up to ``phase2.pair_contacts`` contacts on different
        sides, those in line with the motion first (the pair is narrowest so), preferring contacts
        whose agent is clear at the target.
        """
        t = self.tuning
        c = contacts
        opt = c.opt
        line = geometry.densify(np.array([o, tgt]), t.line_step)
        obj_clr = float(opt.object_field.clearance_batch(line).min())
        K = len(c.deltas)
        pts = (line[None, :, :] - c.deltas[:, None, :]).reshape(-1, 2)
        agent_clr = opt.agent_field.clearance_batch(pts).reshape(K, len(line))
        straight = np.minimum(agent_clr.min(axis=1), obj_clr)
        a = np.array([scene.agent.pose.x, scene.agent.pose.y])
        approach = np.hypot(*(c.contacts - a).T)
        tries = 0
        best = int(np.lexsort((approach, -np.round(straight, 3)))[0])
        if straight[best] >= self.margin:
            yield best, line
            tries += 1
        d = tgt - o
        d = d / max(float(np.hypot(*d)), 1e-9)
        inline = np.abs(c.deltas @ d) / np.maximum(np.hypot(*c.deltas.T), 1e-9)
        end_ok = agent_clr[:, -1] >= self.margin
        pool = np.flatnonzero(end_ok) if end_ok.any() else np.arange(K)
        pool = pool[np.lexsort((approach[pool], -np.round(inline[pool], 2)))]
        chosen: list[np.ndarray] = []
        for k in pool:
            if tries >= t.carry_tries or len(chosen) >= t.pair_contacts:
                return
            k = int(k)
            if any(float(np.hypot(*(c.deltas[k] - q))) < t.pair_spread for q in chosen):
                continue
            chosen.append(c.deltas[k])
            path = self._pair_path(scene, object_id, c.deltas[k], o, tgt, earlier_ends, blue)
            if path is not None:
                tries += 1
                yield k, path

    def _pair_path(self, scene: Scene, object_id: str, delta: np.ndarray, o: np.ndarray,
                   tgt: np.ndarray, earlier_ends: Sequence[np.ndarray], blue) -> Optional[np.ndarray]:
        """A path of the object carried at ``delta``: to ``tgt`` or to the reachable point nearest
        to it; None when that point is less than ``phase2.min_move`` away, or where an earlier
        relocation from this configuration already ended (the optimizer would end there again)."""
        t = self.tuning
        # The coarse grid first; a finer one where the coarse one has no node for the pair's start
        # (in a passage a few centimetres wider than the pair needs, closed at the coarse cell).
        if self.fine_pairs:
            cells: tuple[float, ...] = (t.pair_cell, t.pair_fine_cell)
        elif self.search_cell is not None and self.search_cell < t.pair_cell:
            cells = (t.pair_cell, self.search_cell)
        else:
            cells = (t.pair_cell,)
        for cell in cells:
            path = self._pair_path_on(scene, object_id, delta, o, tgt, earlier_ends, blue, cell)
            if path is not False:
                return path
        return None

    def _pair_path_on(self, scene: Scene, object_id: str, delta: np.ndarray, o: np.ndarray,
                      tgt: np.ndarray, earlier_ends: Sequence[np.ndarray], blue, cell: float):
        """``_pair_path`` on the pair grid of ``cell``; False when the pair has no free node near
        its start there (then a finer grid may have one; asking it only then keeps its cost to
        the passages that need it)."""
        t = self.tuning
        key = (scene, object_id, round(float(delta[0]), 6), round(float(delta[1]), 6), cell)
        grid = self._pair_grids.get_or_make(key, lambda: self._make_pair_grid(scene, object_id, delta, cell))
        s = grid.free_node_near(o, 2)
        if s is None:
            return False
        lab = grid.labels[s]
        target = grid.free_node_near(tgt, 1)
        if target is None or grid.labels[target] != lab:
            # The reachable point nearest to the target, off the task route when one of the
            # nearest few is (the LOG offers only green cells; a soft end must not undo that).
            ii, jj = np.nonzero(grid.labels == lab)
            pts = grid.point(ii, jj)
            near = np.argsort(np.hypot(*(pts - tgt).T), kind="stable")[:t.soft_end_candidates]
            if blue is not None:
                green = near[~blue.mask(pts[near])]
                near = green if len(green) else near
            target = (int(ii[near[0]]), int(jj[near[0]]))
        end = grid.point(*target)[0]
        if float(np.hypot(*(end - o))) < t.min_move:
            return None
        if any(float(np.hypot(*(end - e))) < t.same_place for e in earlier_ends):
            return None
        found = grid.path(s, [target])
        if found is None:  # pragma: no cover - same component
            return None
        return np.vstack([o, grid.shortcut(found[0])])

    def _make_pair_grid(self, scene: Scene, object_id: str, delta: np.ndarray, cell: float) -> FreeGrid:
        body = scene.object(object_id)
        fp = Footprint.of_boxes(body.world_boxes(), body.pose.x, body.pose.y)
        pair = Footprint(fp.boxes, ((-float(delta[0]), -float(delta[1]), scene.agent.radius),))
        others = scene.object_boxes(excluding=(object_id,))
        return FreeGrid.for_clearance(scene, pair, others, self.margin, cell=cell,
                                      cache_static=False, **self.grid_args)

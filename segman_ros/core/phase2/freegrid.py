"""Free-space grids of a translating footprint: connectivity and grid paths, computed from geometry.

Phase II asks "is there a path?" many times per search (preliminary elimination, termination
tests, reachability of every object in every new configuration). A Bi-RRT answers "no" only by
running out of time, so those questions are answered here instead: the footprint's reference
point is sampled on a regular grid, a node is free when the footprint's clearance there is at
least ``threshold``, and paths run between 8-neighbouring free nodes.

Soundness: clearance is 1-Lipschitz in the reference point, and every point of a segment between
8-neighbours lies within ``cell / sqrt(2)`` of one of its two nodes. With ``threshold`` =
``clearance + cell`` (``FreeGrid.for_clearance``) every grid path, and every straight shortcut
accepted by ``segment_free`` (sampled every quarter cell), keeps at least ``clearance``: a grid
"yes" is a real path. A grid "no" may miss passages less than about two cells wider than needed.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix, csgraph

from .. import geometry
from ..caches import PlannerCaches, default_caches
from ..geometry import Footprint
from ..options import PhaseTwoTuning
from ..scene import Scene

CELL = 0.01              # m; as phase I's wall grids (rrt.GRID_CELL)
# Defaults of the window and band settings (the search passes its options' values, phase2.*).
SEED_MARGIN = PhaseTwoTuning.grid_seed_margin
SEED_REACH = PhaseTwoTuning.grid_seed_reach
BAND = (PhaseTwoTuning.band_min_nodes, PhaseTwoTuning.band_block, PhaseTwoTuning.band_width)
_EIGHT = np.ones((3, 3), dtype=bool)
STATIC_TILE = 256        # nodes a side of the cached tiles of the walls' free nodes


@dataclasses.dataclass
class FreeGrid:
    """Free nodes of one footprint in one configuration.

    x0, y0: position of the bounds' node (0, 0); cell: node spacing; ia, ja: the bounds' node of
    this grid's node (0, 0) (the grid is a window of the bounds' nodes); labels: ``(nx, ny)``,
    indexed [i, j] with x = x0 + (ia + i) * cell, the 8-connected components of the free nodes
    (0 = not free; uint16 when they fit, since a hall's grids are millions of nodes and the
    search keeps many); free: ``labels > 0``.

    ``build`` labels a window around the scene's agent, movable objects and goal (``SEED_MARGIN``
    m beyond them at first) that doubles until no component near one of them touches a side of
    the window inside the bounds: the components every question starts from are then closed in
    the window, so each answer equals the whole bounds' grid's (the nodes have the same
    positions, the closed components the same nodes).
    """

    x0: float
    y0: float
    cell: float
    labels: np.ndarray
    ia: int = 0
    ja: int = 0
    band: tuple[int, int, int] = BAND   # (least component nodes, block side, width): ``path``

    # ------------------------------------------------------------------ construction
    @classmethod
    def build(cls, scene: Scene, footprint: Footprint, obstacles: Sequence, threshold: float,
              cell: float = CELL, cache_static: bool = True,
              caches: Optional[PlannerCaches] = None, seed_ids: Optional[Sequence[str]] = None,
              max_margin: Optional[float] = None, seed_margin: float = SEED_MARGIN,
              seed_reach: float = SEED_REACH, band: tuple[int, int, int] = BAND,
              band_area: Optional[float] = None) -> "FreeGrid":
        """Walls and bounds of ``scene`` plus the world boxes ``obstacles`` (movable bodies).
        The walls' part is kept in ``caches.static_free_grids`` (tiles) unless ``cache_static``
        is False.
        ``seed_ids``: the movable objects questions start from besides the goal object (default
        all); ``max_margin``: the window grows no further beyond the seeds (m; then a path that
        leaves it is missed, as a grid "no" may miss a narrow passage; a first window of more
        nodes than the band's threshold goes there at once); ``seed_margin``,
        ``seed_reach``: the first window and the reach of the closed components (module
        docstring of ``build``); ``band``: see ``path``; ``band_area``: components of more
        than this many m2 take the band too (fewer nodes than ``band[0]`` on a coarse cell)."""
        b = scene.bounds
        cache = None
        if cache_static:
            cache = (caches if caches is not None else default_caches()).static_free_grids
        nx = int(math.ceil((b.x_max - b.x_min) / cell)) + 1
        ny = int(math.ceil((b.y_max - b.y_min) / cell)) + 1
        seeds = _seeds(scene, seed_ids)
        lo, hi = seeds.min(axis=0), seeds.max(axis=0)
        margin = seed_margin
        reach = int(math.ceil(seed_reach / cell)) + 2
        if band_area is not None:
            band = (min(int(band[0]), int(math.ceil(band_area / cell ** 2))), *band[1:])
        first = True
        while True:
            ia = max(0, int(math.floor((lo[0] - margin - b.x_min) / cell)))
            ja = max(0, int(math.floor((lo[1] - margin - b.y_min) / cell)))
            ib = min(nx, int(math.ceil((hi[0] + margin - b.x_min) / cell)) + 1)
            jb = min(ny, int(math.ceil((hi[1] + margin - b.y_min) / cell)) + 1)
            if (first and max_margin is not None and margin < max_margin
                    and (ib - ia) * (jb - ja) > band[0]):
                # A first window of more nodes than the band's threshold (seeds spread over a
                # hall) leaves a component open every time: to the limit at once, unlabelled.
                first, margin = False, max_margin
                continue
            first = False
            window = (ia, ib, ja, jb)
            free = _static_free(scene, footprint, threshold, cell, cache, window)
            _carve(free, b.x_min, b.y_min, cell, footprint, obstacles, threshold, (ia, ja))
            labels = _label(free)
            if (window == (0, nx, 0, ny) or (max_margin is not None and margin >= max_margin)
                    or not _open_near(labels, window, nx, ny, seeds, b, cell, reach)):
                return cls(b.x_min, b.y_min, cell, labels, ia, ja, tuple(band))
            margin = 2.0 * margin

    @classmethod
    def for_clearance(cls, scene: Scene, footprint: Footprint, obstacles: Sequence,
                      clearance: float, cell: float = CELL, cache_static: bool = True,
                      caches: Optional[PlannerCaches] = None, **window) -> "FreeGrid":
        """A grid whose paths keep ``clearance`` (see the module docstring); ``window``: the
        window and band arguments of ``build``."""
        return cls.build(scene, footprint, obstacles, clearance + cell, cell, cache_static, caches,
                         **window)

    # ------------------------------------------------------------------ lookups
    @property
    def shape(self) -> tuple[int, int]:
        return self.labels.shape

    @property
    def free(self) -> np.ndarray:
        return self.labels > 0

    def index(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Nearest node of each point (may lie outside the grid)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return (np.floor((p[:, 0] - self.x0) / self.cell + 0.5).astype(int) - self.ia,
                np.floor((p[:, 1] - self.y0) / self.cell + 0.5).astype(int) - self.ja)

    def point(self, i, j) -> np.ndarray:
        return np.column_stack([self.x0 + (self.ia + np.asarray(i)) * self.cell,
                                self.y0 + (self.ja + np.asarray(j)) * self.cell])

    def labels_at(self, points) -> np.ndarray:
        """Component of the nearest node of each point (0: not free or outside)."""
        i, j = self.index(points)
        nx, ny = self.shape
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        out = np.zeros(len(i), dtype=self.labels.dtype)
        out[inside] = self.labels[i[inside], j[inside]]
        return out

    def free_node_near(self, p, max_cells: int = 2) -> Optional[tuple[int, int]]:
        """The free node nearest to ``p`` among those within ``max_cells`` of its nearest node."""
        i, j = (int(v[0]) for v in self.index(p))
        nx, ny = self.shape
        best, best_d = None, math.inf
        for a in range(max(0, i - max_cells), min(nx, i + max_cells + 1)):
            for c in range(max(0, j - max_cells), min(ny, j + max_cells + 1)):
                if self.labels[a, c]:
                    d = ((self.x0 + (self.ia + a) * self.cell - p[0]) ** 2
                         + (self.y0 + (self.ja + c) * self.cell - p[1]) ** 2)
                    if d < best_d:
                        best, best_d = (a, c), d
        return best

    def segment_free(self, a, b) -> bool:
        """Whether every point of the straight segment a-b maps to a free node (quarter-cell samples)."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / (0.25 * self.cell))))
        pts = a + (np.arange(n + 1)[:, None] / n) * (b - a)
        i, j = self.index(pts)
        nx, ny = self.shape
        if i.min() < 0 or j.min() < 0 or i.max() >= nx or j.max() >= ny:
            return False
        return bool(self.labels[i, j].all())

    # ------------------------------------------------------------------ paths
    def path(self, start: tuple[int, int], goals: Sequence[tuple[int, int]]) -> Optional[tuple[np.ndarray, int]]:
        """Shortest 8-connected path from node ``start`` to the nearest of ``goals`` (by path
        length). Returns (node positions ``(N, 2)``, index of the goal reached) or None.

        A component of more than ``band[0]`` nodes (a hall, not a room of the 15 tasks) is
        searched in a band around the shortest walk over its block pieces (``_piece_walk``:
        blocks of ``band[1]`` nodes a side, split into their own connected pieces, so the
        walk's pieces hold a grid path and the band always does), ``band[2]`` blocks each side;
        the whole component only when that finds nothing. The path is then a real grid path, not
        always the shortest."""
        lab = self.labels[start]
        keep = [k for k, g in enumerate(goals) if lab != 0 and self.labels[g] == lab]
        if not keep:
            return None
        comp = self.labels == lab
        found = None
        least, block, width = self.band
        if int(comp.sum()) > least:
            band = _band(comp, start, [goals[k] for k in keep], block, width)
            inside = [k for k in keep if band is not None and band[goals[k]]]
            if inside:
                found = _shortest_cropped(band, start, [goals[k] for k in inside])
                if found is not None:
                    return self.point(*found[0]), inside[found[1]]
        found = _shortest(comp, start, [goals[k] for k in keep])
        if found is None:
            return None
        (ii, jj), best = found
        return self.point(ii, jj), keep[best]

    def shortcut(self, path: np.ndarray) -> np.ndarray:
        """Greedy line-of-sight shortening of a grid path (each kept segment ``segment_free``)."""
        path = np.asarray(path, dtype=float)
        if len(path) <= 2:
            return path.copy()
        out = [path[0]]
        i, last = 0, len(path) - 1
        while i < last:
            # Grow the jump while it stays free, then bisect back to the furthest free one.
            step, good = 1, i + 1
            while good + step <= last and self.segment_free(path[i], path[good + step]):
                good += step
                step *= 2
            lo, hi = good, min(last, good + step)
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if self.segment_free(path[i], path[mid]):
                    lo = mid
                else:
                    hi = mid
            if hi != lo and self.segment_free(path[i], path[hi]):
                lo = hi
            out.append(path[lo])
            i = lo
        return np.array(out)


def roomy_path(mask: np.ndarray, start, goal, room: float,
               penalty: float) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """Cheapest 8-connected path of ``mask``'s nodes from ``start`` to ``goal`` when a step costs
    its length times ``1 + penalty * max(0, 1 - d / room)`` averaged over its two nodes, ``d``
    the node's distance (in nodes) to the nearest node outside ``mask``: a path that keeps
    ``room`` nodes of space around it where it can, the shortest when space is ample everywhere.
    (i, j) of its nodes, or None when they are not connected (or not in ``mask``)."""
    if not (mask[start] and mask[goal]):
        return None
    d = ndimage.distance_transform_edt(mask)
    cost = 1.0 + penalty * np.maximum(0.0, 1.0 - d / max(room, 1e-9))
    found = _shortest(mask, start, [goal], cost)
    return None if found is None else found[0]


def _shortest(mask: np.ndarray, start, goals,
              cost: Optional[np.ndarray] = None) -> Optional[tuple[tuple[np.ndarray, np.ndarray], int]]:
    """Dijkstra on the 8-connected nodes of ``mask`` from ``start`` to the nearest of ``goals``
    (all in ``mask``): ((i, j) of the path's nodes, index of the goal) or None. ``cost``: a
    per-node factor of the step lengths (a step costs its length times its nodes' mean)."""
    nx, ny = mask.shape
    ids = np.full(mask.shape, -1, dtype=np.int32)
    n = int(mask.sum())
    ids[mask] = np.arange(n, dtype=np.int32)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = (slice(0, nx - di), slice(max(0, -dj), ny - max(0, dj)))
        b = (slice(di, nx), slice(max(0, dj), ny - max(0, -dj)))
        m = mask[a] & mask[b]
        rows.append(ids[a][m])
        cols.append(ids[b][m])
        if cost is None:
            w.append(np.full(len(rows[-1]), math.hypot(di, dj)))
        else:
            w.append(math.hypot(di, dj) * 0.5 * (cost[a][m] + cost[b][m]))
    graph = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n, n)).tocsr()
    s = int(ids[start])
    gid = np.array([ids[g] for g in goals])
    if s < 0 or (gid < 0).any():
        return None
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=s, return_predecessors=True)
    best = int(np.argmin(dist[gid]))
    if not math.isfinite(dist[gid[best]]):
        return None
    chain = [int(gid[best])]
    while chain[-1] != s:
        chain.append(int(pred[chain[-1]]))
    flat = np.flatnonzero(mask.ravel())[np.array(chain[::-1])]
    return np.unravel_index(flat, mask.shape), best


def _shortest_cropped(mask: np.ndarray, start, goals):
    """``_shortest`` for a band, a sliver of its grid: the graph is built from the band's own
    nodes (each with its 8 neighbours looked up by index), so the cost follows the band, not
    the grid. Same answer up to ties between paths of equal length."""
    nx, ny = mask.shape
    flat = np.flatnonzero(mask.ravel())
    n = len(flat)
    s, gids = start[0] * ny + start[1], [g[0] * ny + g[1] for g in goals]
    ii, jj = np.divmod(flat, ny)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        ok = (ii + di < nx) & (jj + dj >= 0) & (jj + dj < ny)
        src = np.flatnonzero(ok)
        nb = flat[src] + di * ny + dj
        pos = np.searchsorted(flat, nb)
        pos = np.minimum(pos, n - 1)
        hit = flat[pos] == nb
        rows.append(src[hit])
        cols.append(pos[hit])
        w.append(np.full(int(hit.sum()), math.hypot(di, dj)))
    graph = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n, n)).tocsr()
    at = np.searchsorted(flat, [s] + gids)
    if (at >= n).any() or (flat[at] != np.array([s] + gids)).any():
        return None
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=int(at[0]), return_predecessors=True)
    best = int(np.argmin(dist[at[1:]]))
    if not math.isfinite(dist[at[1 + best]]):
        return None
    chain = [int(at[1 + best])]
    while chain[-1] != at[0]:
        chain.append(int(pred[chain[-1]]))
    return np.divmod(flat[np.array(chain[::-1])], ny), best


def _band(comp: np.ndarray, start, goals, f: int, width: int) -> Optional[np.ndarray]:
    """The nodes of ``comp`` in the blocks (``f`` nodes a side) within ``width`` blocks of
    ``_piece_walk``'s walk, or None when it finds none. The walk's own pieces are in the band and
    connect start to a goal, so the band holds a grid path."""
    nx, ny = comp.shape
    on = _piece_walk(comp, start, goals, f)
    if on is None:
        return None
    on = ndimage.binary_dilation(on, structure=_EIGHT, iterations=width)
    return np.repeat(np.repeat(on, f, axis=0), f, axis=1)[:nx, :ny] & comp


def _piece_walk(comp: np.ndarray, start, goals, f: int) -> Optional[np.ndarray]:
    """Blocks (``(cx, cy)`` bool, ``f`` nodes a side) of the shortest walk from
    ``start``'s block piece to a goal's, or None when there is none.

    A piece is a connected part of ``comp`` inside one block; two pieces are adjacent when two of
    their nodes are 8-neighbours across a block side. Unlike blocks that are passable when any of
    their nodes is, a walk of pieces is a grid path's: each piece is connected, and so is each
    step between two of them (two boxes a hair too close cannot be walked through).
    """
    nx, ny = comp.shape
    cx, cy = -(-nx // f), -(-ny // f)
    padded = np.zeros((cx * f, cy * f), dtype=bool)
    padded[:nx, :ny] = comp
    # Blocks set one empty node apart: 8-connected components cannot cross a gap of one node,
    # so each block is labelled on its own (one 2-D pass, much faster than a 4-D structure).
    spaced = np.zeros((cx, f + 1, cy, f + 1), dtype=bool)
    spaced[:, :f, :, :f] = padded.reshape(cx, f, cy, f)
    labels, count = ndimage.label(spaced.reshape(cx * (f + 1), cy * (f + 1)), structure=_EIGHT)
    blocks = labels.reshape(cx, f + 1, cy, f + 1)   # [bi, i, bj, j]; i, j == f: the gaps
    n = count + 1
    keys, blocks_a, blocks_b = [], [], []
    # Across block rows (the last fine row of block row k and the first of k + 1), then across
    # block columns (transposed): only those fine rows are copied, each contiguous.
    sides = ((blocks[:-1, f - 1, :, :f].reshape(cx - 1, cy * f),
              blocks[1:, 0, :, :f].reshape(cx - 1, cy * f), False),
             (np.ascontiguousarray(blocks[:, :f, :-1, f - 1].reshape(cx * f, cy - 1).T),
              np.ascontiguousarray(blocks[:, :f, 1:, 0].reshape(cx * f, cy - 1).T), True))
    for lo, hi, swap in sides:
        n_cols = lo.shape[1]
        for dj in (-1, 0, 1):
            p = lo[:, max(0, -dj):n_cols - max(0, dj)]
            q = hi[:, max(0, dj):n_cols - max(0, -dj)]
            both = np.flatnonzero(((p > 0) & (q > 0)).ravel())
            pa, qa = p.ravel()[both], q.ravel()[both]
            # Neighbouring nodes of one side mostly repeat a pair: keep the first of each run.
            first = np.r_[True, (pa[1:] != pa[:-1]) | (qa[1:] != qa[:-1])] if len(both) else both > 0
            keep = both[first]
            ki, jj = np.divmod(keep, p.shape[1])
            ja, jb = (jj + max(0, -dj)) // f, (jj + max(0, dj)) // f
            keys.append(pa[first].astype(np.int64) * n + qa[first])
            blocks_a.append(ja * cy + ki if swap else ki * cy + ja)
            blocks_b.append(jb * cy + ki + 1 if swap else (ki + 1) * cy + jb)
    key = np.concatenate(keys)
    a, b = key // n, key % n
    block_of = np.zeros(n, dtype=np.int64)   # each piece lies in one block: bi * cy + bj
    block_of[a] = np.concatenate(blocks_a)
    block_of[b] = np.concatenate(blocks_b)
    # One edge per pair of pieces (a sparse matrix would add up repeated entries).
    pairs = np.sort(np.minimum(a, b) * n + np.maximum(a, b))
    pairs = pairs[np.r_[True, pairs[1:] != pairs[:-1]]]
    a, b = pairs // n, pairs % n
    def piece(node) -> int:
        return int(blocks[node[0] // f, node[0] % f, node[1] // f, node[1] % f])

    s = piece(start)
    targets = np.array([piece(g) for g in goals])
    for g, t in zip(goals, targets):
        block_of[t] = (g[0] // f) * cy + g[1] // f
    block_of[s] = (start[0] // f) * cy + start[1] // f
    da, ma = np.divmod(block_of[a], cy)
    db, mb = np.divmod(block_of[b], cy)
    w = np.hypot(da - db, ma - mb)
    graph = coo_matrix((w, (a, b)), shape=(n, n)).tocsr()
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=s, return_predecessors=True)
    best = int(np.argmin(dist[targets]))
    if not math.isfinite(dist[targets[best]]):
        return None
    chain = [int(targets[best])]
    while chain[-1] != s:
        chain.append(int(pred[chain[-1]]))
    on = np.zeros((cx, cy), dtype=bool)
    on.ravel()[block_of[chain]] = True
    return on


def _label(free: np.ndarray) -> np.ndarray:
    """8-connected components of ``free`` (0: not free), uint16 when they fit (written directly:
    a copy of a hall's int32 labels costs as much as a tenth of the labelling)."""
    try:
        return ndimage.label(free, structure=_EIGHT, output=np.uint16)[0]
    except RuntimeError:   # more components than uint16 holds
        return ndimage.label(free, structure=_EIGHT)[0]


def _seeds(scene: Scene, ids: Optional[Sequence[str]] = None) -> np.ndarray:
    """Where the questions asked of a scene's grids start: the agent, the goal, the movable
    objects (``ids`` and the goal object; default all)."""
    pts = [(scene.agent.pose.x, scene.agent.pose.y), (scene.goal.x, scene.goal.y)]
    keep = None if ids is None else set(ids) | {scene.goal_object}
    pts += [(o.pose.x, o.pose.y) for o in scene.objects if keep is None or o.id in keep]
    return np.array(pts, dtype=float)


def _open_near(labels: np.ndarray, window, nx: int, ny: int, seeds: np.ndarray, b, cell: float,
               reach: int) -> bool:
    """Whether a component with a node within ``reach`` nodes of a seed touches a side of the
    window that is not a side of the bounds' grid (the window must grow)."""
    ia, ib, ja, jb = window
    near = set()
    for x, y in seeds.tolist():
        i = int(math.floor((x - b.x_min) / cell + 0.5)) - ia
        j = int(math.floor((y - b.y_min) / cell + 0.5)) - ja
        block = labels[max(0, i - reach):max(0, i + reach + 1), max(0, j - reach):max(0, j + reach + 1)]
        near.update(np.unique(block).tolist())
    near.discard(0)
    if not near:
        return False
    sides = []
    if ia > 0:
        sides.append(labels[0])
    if ib < nx:
        sides.append(labels[-1])
    if ja > 0:
        sides.append(labels[:, 0])
    if jb < ny:
        sides.append(labels[:, -1])
    if not sides:
        return False
    return bool(np.isin(np.concatenate(sides), list(near)).any())


def _static_free(scene: Scene, footprint: Footprint, threshold: float, cell: float,
                 cache, window) -> np.ndarray:
    """Free nodes against walls and bounds only, on the bounds' nodes ``window`` (ia, ib, ja, jb):
    a new array the caller may change.

    Walls never move, so with ``cache`` the nodes are kept in tiles of ``STATIC_TILE`` nodes a
    side, aligned on the bounds' nodes: a node's value does not depend on the window it is
    computed in, and a window that moves with the objects (a hall's) then recomputes only the
    tiles it has not covered yet."""
    b = scene.bounds
    walls = tuple(tuple(float(v) for v in box) for w in scene.walls for box in w.world_boxes())
    if cache is None:
        return _static_window(b, walls, footprint, threshold, cell, window)
    key = (walls, footprint, (b.x_min, b.x_max, b.y_min, b.y_max), round(threshold, 9), cell)
    ia, ib, ja, jb = window
    t = STATIC_TILE
    # The last tiles end with the bounds' nodes: a room's window is its tiles, node for node.
    nx = int(math.ceil((b.x_max - b.x_min) / cell)) + 1
    ny = int(math.ceil((b.y_max - b.y_min) / cell)) + 1
    tiles = [(ti, tj) for ti in range(ia // t, (ib - 1) // t + 1) for tj in range(ja // t, (jb - 1) // t + 1)]
    found = {ij: cache.get((key, *ij)) for ij in tiles}
    missing = [ij for ij in tiles if found[ij] is None]
    if missing:
        # One pass over the box of the missing tiles (each wall visited once, not per tile).
        ti0, tj0 = min(i for i, _ in missing), min(j for _, j in missing)
        ti1, tj1 = max(i for i, _ in missing) + 1, max(j for _, j in missing) + 1
        block = _static_window(b, walls, footprint, threshold, cell,
                               (ti0 * t, min(nx, ti1 * t), tj0 * t, min(ny, tj1 * t)))
        for ti, tj in missing:
            tile = block[(ti - ti0) * t:(ti - ti0 + 1) * t, (tj - tj0) * t:(tj - tj0 + 1) * t].copy()
            cache.put((key, ti, tj), tile)
            found[ti, tj] = tile
    out = np.empty((ib - ia, jb - ja), dtype=bool)
    for ti, tj in tiles:
        tile = found[ti, tj]
        i0, i1 = max(ia, ti * t), min(ib, (ti + 1) * t)
        j0, j1 = max(ja, tj * t), min(jb, (tj + 1) * t)
        out[i0 - ia:i1 - ia, j0 - ja:j1 - ja] = tile[i0 - ti * t:i1 - ti * t, j0 - tj * t:j1 - tj * t]
    return out


def _static_window(b, walls, footprint: Footprint, threshold: float, cell: float, window) -> np.ndarray:
    """``_static_free`` of one window, computed."""
    ia, ib, ja, jb = window
    xs = b.x_min + np.arange(ia, ib) * cell
    ys = b.y_min + np.arange(ja, jb) * cell
    fx0, fx1, fy0, fy1 = footprint.extents()
    # The reference point's region: the footprint stays inside the bounds by the threshold.
    free = (((xs + fx0 >= b.x_min + threshold) & (xs + fx1 <= b.x_max - threshold))[:, None]
            & ((ys + fy0 >= b.y_min + threshold) & (ys + fy1 <= b.y_max - threshold))[None, :])
    _carve(free, b.x_min, b.y_min, cell, footprint, walls, threshold, (ia, ja))
    return free


def _carve(free: np.ndarray, x0: float, y0: float, cell: float, footprint: Footprint,
           obstacles: Sequence, threshold: float, offset: tuple[int, int] = (0, 0)) -> None:
    """Clear the nodes where the footprint comes closer than ``threshold`` to a box (in place).
    ``free`` holds the nodes from ``offset`` on of the grid whose node (0, 0) is at (x0, y0).

    Only a window around each C-space rectangle can fall below the threshold, so each box costs
    its own neighbourhood, not the whole grid.
    """
    if not len(obstacles):
        return
    rects, radii = geometry.c_space_rects(footprint, obstacles)
    nx, ny = free.shape
    oi, oj = offset
    for (cx, cy, yaw, sx, sy), r in zip(rects.tolist(), radii.tolist()):
        c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
        hx = 0.5 * (c * sx + s * sy) + r + threshold + cell
        hy = 0.5 * (s * sx + c * sy) + r + threshold + cell
        i0 = max(0, int(math.floor((cx - hx - x0) / cell)) - oi)
        i1 = min(nx, int(math.ceil((cx + hx - x0) / cell)) + 1 - oi)
        j0 = max(0, int(math.floor((cy - hy - y0) / cell)) - oj)
        j1 = min(ny, int(math.ceil((cy + hy - y0) / cell)) + 1 - oj)
        if i1 <= i0 or j1 <= j0:
            continue
        xs = x0 + np.arange(oi + i0, oi + i1) * cell
        ys = y0 + np.arange(oj + j0, oj + j1) * cell
        if s < 1e-12 or c < 1e-12:
            # Axis-aligned: per-axis distances are 1-D; only their combination is 2-D.
            ax, ay = (sx / 2, sy / 2) if s < 1e-12 else (sy / 2, sx / 2)
            qx = (np.abs(xs - cx) - ax)[:, None]
            qy = (np.abs(ys - cy) - ay)[None, :]
            d = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0)) + np.minimum(np.maximum(qx, qy), 0.0)
        else:
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            d = geometry.points_boxes_signed_distance(
                np.column_stack([gx.ravel(), gy.ravel()]), [(cx, cy, yaw, sx, sy)]).reshape(gx.shape)
        free[i0:i1, j0:j1] &= (d - r) >= threshold

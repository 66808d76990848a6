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
from ..scene import Scene

CELL = 0.01              # m; as phase I's wall grids (rrt.GRID_CELL)
SEED_MARGIN = 1.0        # m: a grid's first window reaches this far beyond the scene's seeds
BAND_MIN = 1_000_000     # nodes: larger components are searched in a band first (FreeGrid.path)
BAND_FACTOR = 8          # fine nodes per side of a coarse node of that band
BAND_WIDTH = 3           # coarse nodes each side of the coarse path
SEED_REACH = 0.3         # m: components with a node this near a seed must be closed in the window
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclasses.dataclass
class FreeGrid:
    """Free nodes of one footprint in one configuration.

    x0, y0: position of the bounds' node (0, 0); cell: node spacing; ia, ja: the bounds' node of
    this grid's node (0, 0) (the grid is a window of the bounds' nodes); free: ``(nx, ny)`` bool,
    indexed [i, j] with x = x0 + (ia + i) * cell; labels: 8-connected components of ``free``
    (0 = not free).

    ``build`` labels a window around the scene's agent, movable objects and goal (``SEED_MARGIN``
    m beyond them at first) that doubles until no component near one of them touches a side of
    the window inside the bounds: the components every question starts from are then closed in
    the window, so each answer equals the whole bounds' grid's (the nodes have the same
    positions, the closed components the same nodes).
    """

    x0: float
    y0: float
    cell: float
    free: np.ndarray
    labels: np.ndarray
    ia: int = 0
    ja: int = 0

    # ------------------------------------------------------------------ construction
    @classmethod
    def build(cls, scene: Scene, footprint: Footprint, obstacles: Sequence, threshold: float,
              cell: float = CELL, cache_static: bool = True,
              caches: Optional[PlannerCaches] = None, seed_ids: Optional[Sequence[str]] = None,
              max_margin: Optional[float] = None) -> "FreeGrid":
        """Walls and bounds of ``scene`` plus the world boxes ``obstacles`` (movable bodies).
        The walls' part is kept in ``caches.static_free_grids`` unless ``cache_static`` is False.
        ``seed_ids``: the movable objects questions start from besides the goal object (default
        all); ``max_margin``: the window grows no further beyond the seeds (m; then a path that
        leaves it is missed, as a grid "no" may miss a narrow passage)."""
        b = scene.bounds
        cache = None
        if cache_static:
            cache = (caches if caches is not None else default_caches()).static_free_grids
        nx = int(math.ceil((b.x_max - b.x_min) / cell)) + 1
        ny = int(math.ceil((b.y_max - b.y_min) / cell)) + 1
        seeds = _seeds(scene, seed_ids)
        lo, hi = seeds.min(axis=0), seeds.max(axis=0)
        margin = SEED_MARGIN
        reach = int(math.ceil(SEED_REACH / cell)) + 2
        while True:
            ia = max(0, int(math.floor((lo[0] - margin - b.x_min) / cell)))
            ja = max(0, int(math.floor((lo[1] - margin - b.y_min) / cell)))
            ib = min(nx, int(math.ceil((hi[0] + margin - b.x_min) / cell)) + 1)
            jb = min(ny, int(math.ceil((hi[1] + margin - b.y_min) / cell)) + 1)
            window = (ia, ib, ja, jb)
            static = _static_free(scene, footprint, threshold, cell, cache, window)
            free = static.copy()
            _carve(free, b.x_min, b.y_min, cell, footprint, obstacles, threshold, (ia, ja))
            labels, _ = ndimage.label(free, structure=_EIGHT)
            if (window == (0, nx, 0, ny) or (max_margin is not None and margin >= max_margin)
                    or not _open_near(labels, window, nx, ny, seeds, b, cell, reach)):
                return cls(b.x_min, b.y_min, cell, free, labels, ia, ja)
            # With a limit: straight to it (an open component in a hall stays open).
            margin = max_margin if max_margin is not None else 2.0 * margin

    @classmethod
    def for_clearance(cls, scene: Scene, footprint: Footprint, obstacles: Sequence,
                      clearance: float, cell: float = CELL, cache_static: bool = True,
                      caches: Optional[PlannerCaches] = None, seed_ids: Optional[Sequence[str]] = None,
                      max_margin: Optional[float] = None) -> "FreeGrid":
        """A grid whose paths keep ``clearance`` (see the module docstring)."""
        return cls.build(scene, footprint, obstacles, clearance + cell, cell, cache_static, caches,
                         seed_ids, max_margin)

    # ------------------------------------------------------------------ lookups
    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape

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
                if self.free[a, c]:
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
        return bool(self.free[i, j].all())

    # ------------------------------------------------------------------ paths
    def path(self, start: tuple[int, int], goals: Sequence[tuple[int, int]]) -> Optional[tuple[np.ndarray, int]]:
        """Shortest 8-connected path from node ``start`` to the nearest of ``goals`` (by path
        length). Returns (node positions ``(N, 2)``, index of the goal reached) or None.

        A component of more than ``BAND_MIN`` nodes (a hall, not a room of the 15 tasks) is
        searched in a band around the shortest path on nodes ``BAND_FACTOR`` times coarser
        (``BAND_WIDTH`` coarse nodes each side, then four times that), and whole only when
        neither band holds a path. The path is then a real grid path, not always the shortest."""
        lab = self.labels[start]
        keep = [k for k, g in enumerate(goals) if lab != 0 and self.labels[g] == lab]
        if not keep:
            return None
        comp = self.labels == lab
        found = None
        if int(comp.sum()) > BAND_MIN:
            for width in (BAND_WIDTH, 4 * BAND_WIDTH):
                band = _band(comp, start, [goals[k] for k in keep], width)
                inside = [k for k in keep if band is not None and band[goals[k]]]
                if inside:
                    found = _shortest(band, start, [goals[k] for k in inside])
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


def _shortest(mask: np.ndarray, start, goals) -> Optional[tuple[tuple[np.ndarray, np.ndarray], int]]:
    """Dijkstra on the 8-connected nodes of ``mask`` from ``start`` to the nearest of ``goals``
    (all in ``mask``): ((i, j) of the path's nodes, index of the goal) or None."""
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
        w.append(np.full(len(rows[-1]), math.hypot(di, dj)))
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


def _band(comp: np.ndarray, start, goals, width: int = 3) -> Optional[np.ndarray]:
    """The nodes of ``comp`` within ``width`` coarse nodes of the shortest path on the
    coarse nodes (``BAND_FACTOR`` fine ones a side; a coarse node is in when any of its fine
    nodes is), or None when the coarse nodes hold no path."""
    f = BAND_FACTOR
    nx, ny = comp.shape
    cx, cy = -(-nx // f), -(-ny // f)
    padded = np.zeros((cx * f, cy * f), dtype=bool)
    padded[:nx, :ny] = comp
    coarse = padded.reshape(cx, f, cy, f).any(axis=(1, 3))
    found = _shortest(coarse, (start[0] // f, start[1] // f), [(g[0] // f, g[1] // f) for g in goals])
    if found is None:
        return None
    on = np.zeros((cx, cy), dtype=bool)
    on[found[0]] = True
    on = ndimage.binary_dilation(on, structure=_EIGHT, iterations=width)
    band = np.repeat(np.repeat(on, f, axis=0), f, axis=1)[:nx, :ny] & comp
    return band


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
    """Free nodes against walls and bounds only, on the bounds' nodes ``window`` (ia, ib, ja, jb)
    (walls never move: kept in ``cache`` when given; callers copy before changing them)."""
    b = scene.bounds
    walls = tuple(tuple(float(v) for v in box) for w in scene.walls for box in w.world_boxes())
    key = (walls, footprint, (b.x_min, b.x_max, b.y_min, b.y_max), round(threshold, 9), cell, window)
    if cache is not None and key in cache:
        return cache.get(key)
    ia, ib, ja, jb = window
    xs = b.x_min + np.arange(ia, ib) * cell
    ys = b.y_min + np.arange(ja, jb) * cell
    fx0, fx1, fy0, fy1 = footprint.extents()
    # The reference point's region: the footprint stays inside the bounds by the threshold.
    free = (((xs + fx0 >= b.x_min + threshold) & (xs + fx1 <= b.x_max - threshold))[:, None]
            & ((ys + fy0 >= b.y_min + threshold) & (ys + fy1 <= b.y_max - threshold))[None, :])
    _carve(free, b.x_min, b.y_min, cell, footprint, walls, threshold, (ia, ja))
    if cache is not None:
        cache.put(key, free)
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

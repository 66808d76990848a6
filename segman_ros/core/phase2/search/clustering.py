"""Path similarity clustering of the surviving subsets, and the subset score S_o.

Each surviving subset comes with the path found with its objects removed. Subsets whose paths
take the same route are grouped, so that the search can favour the route most subsets agree on.

Pipeline per subset path:
1. Clip: the longest stretch of the path inside the axis-aligned box around all candidate
   obstacles, grown by ``cluster_margin``. Comparing only this stretch keeps the Bi-RRT's random
   wandering far from the obstacles out of the comparison. The path is densified first, so a
   long straight segment that crosses the box still yields points inside it. A path that never
   enters the box is used whole.
2. Resample the clipped stretch to ``n_points`` points evenly spaced by arc length, so DTW
   compares shapes rather than the planner's waypoint spacing.

Distance (one definition throughout): ``D(a, b) = sqrt(min over warpings of sum |a_i - b_j|^2)``,
i.e. DTW with squared Euclidean point cost, square-rooted. That is exactly what dtaidistance's C
``dtw_ndim.distance`` returns; ``dtw_numpy`` computes the same number (tests check they agree).
benchmarks/bench_dtw.py measures both; the C library is used when it loads (21 us a pair against
680 us for the numpy DP on 50-point paths), the numpy DP otherwise.

Normalisation: ``d(a, b) = D(a, b) / sqrt(n_points) / mean(len(a), len(b))``. ``D / sqrt(n)`` is
a root-mean-square separation in metres (two parallel copies of one path offset by ``delta``
give exactly ``delta``); dividing by the mean clipped length makes it scale free. So
``dtw_threshold = 0.25`` reads: two subsets take the same route when their paths through the
obstacle region stay, on average, closer than a quarter of that stretch's length. In the tests,
3 cm jitter on one route gives about 0.01; routes round opposite sides of a 2 m obstacle 0.37.
Normalising by the largest pairwise distance instead (a relative scale) was rejected: it always
splits the farthest pair, however alike, and is undefined when all paths coincide.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np
from scipy.sparse import csgraph, csr_matrix

from ...scene import Scene
from .subsets import SurvivingSubset

DEFAULT_POINTS = 50  # the default of options.phase2.dtw_points (the search passes the option)

try:  # the C extension; dtaidistance falls back to pure Python silently without it
    from dtaidistance import dtw as _dtw
    from dtaidistance import dtw_ndim as _dtw_ndim
    _HAVE_C = bool(_dtw.try_import_c(verbose=False))
except Exception:  # pragma: no cover - depends on the install
    _HAVE_C = False

Region = tuple[float, float, float, float]  # x_min, x_max, y_min, y_max


# ----------------------------------------------------------------------------- DTW

def dtw_numpy(a: np.ndarray, b: np.ndarray) -> float:
    """DTW distance (see module docstring) by a dynamic programme vectorised over anti-diagonals.

    Cells on one anti-diagonal ``i + j = k`` depend only on the two previous anti-diagonals, so
    the DP is stored skewed (``R[k, i] = D[i, k - i]``) and each diagonal is one slice operation.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    n, m = len(a), len(b)
    cost = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1)
    # R[k, i] holds the 1-based DP cell (i, j = k - i); row 0 / column 0 are the inf border.
    R = np.full((n + m + 1, n + 1), np.inf)
    R[0, 0] = 0.0
    for k in range(2, n + m + 1):
        lo, hi = max(1, k - m), min(n, k - 1)
        i = np.arange(lo, hi + 1)
        best = np.minimum(np.minimum(R[k - 1, lo - 1:hi], R[k - 1, lo:hi + 1]), R[k - 2, lo - 1:hi])
        R[k, lo:hi + 1] = cost[i - 1, k - i - 1] + best
    return math.sqrt(R[n + m, n])


def dtw_c(a: np.ndarray, b: np.ndarray) -> float:
    """The same DTW distance from dtaidistance's C library (``use_c`` is off by default there)."""
    return float(_dtw_ndim.distance_fast(np.ascontiguousarray(a, dtype=np.double),
                                         np.ascontiguousarray(b, dtype=np.double)))


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """DTW distance by the fastest available implementation."""
    return dtw_c(a, b) if _HAVE_C else dtw_numpy(a, b)


# ----------------------------------------------------------------------------- paths

def obstacle_region(scene: Scene, object_ids: Sequence[str], margin: float) -> Region:
    """Axis-aligned box around every box of the given bodies, grown by ``margin`` on each side."""
    corners = []
    for oid in object_ids:
        for box in scene.object(oid).world_boxes():
            cx, cy, yaw, sx, sy = box
            c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
            hx, hy = (c * sx + s * sy) / 2, (s * sx + c * sy) / 2
            corners.append((cx - hx, cx + hx, cy - hy, cy + hy))
    if not corners:
        raise ValueError("obstacle_region needs at least one object")
    arr = np.array(corners)
    return (arr[:, 0].min() - margin, arr[:, 1].max() + margin,
            arr[:, 2].min() - margin, arr[:, 3].max() + margin)


def path_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0


def densify(path: np.ndarray, spacing: float) -> np.ndarray:
    """The path with every segment split into pieces no longer than ``spacing`` (vertices kept)."""
    path = np.asarray(path, dtype=float)[:, :2]
    if len(path) < 2:
        return path.copy()
    pieces = [path[:1]]
    for p, q in zip(path[:-1], path[1:]):
        k = max(1, int(math.ceil(np.linalg.norm(q - p) / spacing)))
        t = np.arange(1, k + 1)[:, None] / k
        pieces.append(p + t * (q - p))
    return np.concatenate(pieces)


def resample(path: np.ndarray, n_points: int) -> np.ndarray:
    """``n_points`` points evenly spaced by arc length along the polyline (ends kept)."""
    path = np.asarray(path, dtype=float)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1) if len(path) > 1 else np.zeros(0)
    total = seg.sum()
    if total <= 0.0:
        return np.repeat(path[:1], n_points, axis=0)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, total, n_points)
    return np.column_stack([np.interp(t, s, path[:, 0]), np.interp(t, s, path[:, 1])])


def clip_to_region(path: np.ndarray, region: Region, spacing: Optional[float] = None) -> np.ndarray:
    """The longest (by arc length) run of consecutive points of the densified path in ``region``.

    ``spacing`` defaults to 1/100 of the region's shorter side. Returns the whole (densified)
    path when no point lies inside.
    """
    x0, x1, y0, y1 = region
    if spacing is None:
        spacing = max(min(x1 - x0, y1 - y0) / 100.0, 1e-4)
    dense = densify(path, spacing)
    inside = ((dense[:, 0] >= x0) & (dense[:, 0] <= x1) & (dense[:, 1] >= y0) & (dense[:, 1] <= y1))
    if not inside.any():
        return dense
    # Runs of True: starts where inside turns on, ends (exclusive) where it turns off.
    edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    best, best_len = (starts[0], stops[0]), -1.0
    for a, b in zip(starts, stops):
        length = path_length(dense[a:b])
        if length > best_len:
            best, best_len = (a, b), length
    return dense[best[0]:best[1]]


def normalised_distance(a: np.ndarray, b: np.ndarray, n_points: int = DEFAULT_POINTS) -> float:
    """Scale-free DTW distance of two clipped paths (see module docstring)."""
    ra, rb = resample(a, n_points), resample(b, n_points)
    separation = dtw_distance(ra, rb) / math.sqrt(n_points)
    scale = 0.5 * (path_length(a) + path_length(b))
    if scale <= 1e-9:  # both stretches are single points: compare positions only
        return 0.0 if separation <= 1e-9 else math.inf
    return separation / scale


# ----------------------------------------------------------------------------- clusters

@dataclasses.dataclass(frozen=True)
class ScoredSubset:
    """A surviving subset with its cluster and subset score.

    subset: the surviving subset (objects and removal path).
    clipped: its path clipped to the obstacle region (what was compared).
    cluster: index of its cluster; clusters are numbered by their first member's position.
    cluster_size: |C_i|, the number of subsets in its cluster.
    cluster_fraction: |C_i| / max_k |C_k| (the eq. 2 factor), in (0, 1].
    score: S_o = (1 / |subset|)^2 * sqrt(cluster_fraction).
    """

    subset: SurvivingSubset
    clipped: np.ndarray
    cluster: int
    cluster_size: int
    cluster_fraction: float
    score: float

    @property
    def objects(self) -> tuple[str, ...]:
        return self.subset.objects


@dataclasses.dataclass(frozen=True)
class Clustering:
    """The result of clustering.

    scored: one entry per input subset, in input order.
    distances: the symmetric matrix of normalised DTW distances (zero diagonal).
    region: the clipping region used.
    """

    scored: tuple[ScoredSubset, ...]
    distances: np.ndarray
    region: Region

    def by_objects(self) -> dict[tuple[str, ...], ScoredSubset]:
        return {s.objects: s for s in self.scored}


def subset_score(subset_size: int, cluster_fraction: float) -> float:
    """S_o = (1 / |subset|)^2 * sqrt(|C_i| / max_k |C_k|)."""
    return (1.0 / subset_size) ** 2 * math.sqrt(cluster_fraction)


def cluster_subsets(subsets: Sequence[SurvivingSubset], region: Region, threshold: float,
                    n_points: int = DEFAULT_POINTS) -> Clustering:
    """Link subsets whose normalised distance is below ``threshold``; clusters = components."""
    clipped = [clip_to_region(s.path, region) for s in subsets]
    m = len(subsets)
    dist = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1, m):
            dist[i, j] = dist[j, i] = normalised_distance(clipped[i], clipped[j], n_points)
    if m == 0:
        return Clustering((), dist, region)
    linked = (dist < threshold) & ~np.eye(m, dtype=bool)
    _, raw = csgraph.connected_components(csr_matrix(linked), directed=False)
    # Renumber by first appearance so labels do not depend on scipy's numbering.
    order: dict[int, int] = {}
    labels = [order.setdefault(int(r), len(order)) for r in raw]
    sizes = np.bincount(labels)
    largest = int(sizes.max())
    scored = tuple(
        ScoredSubset(s, c, lab, int(sizes[lab]), sizes[lab] / largest,
                     subset_score(s.size, sizes[lab] / largest))
        for s, c, lab in zip(subsets, clipped, labels))
    return Clustering(scored, dist, region)

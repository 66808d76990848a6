"""Small polyline helpers of phase I (no state)."""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .. import geometry


def is_straight(points: np.ndarray, tol: float = 1e-7) -> bool:
    """Whether ``points`` run forward along the straight line from the first to the last."""
    p = np.asarray(points, dtype=float)
    d = p[-1] - p[0]
    n = float(np.hypot(*d))
    if len(p) < 2 or n == 0.0:
        return False
    u = d / n
    rel = p - p[0]
    off = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
    along = rel @ u
    return bool(off.max() <= tol and np.all(np.diff(along) >= -tol))


def densify_marked(path: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """``geometry.densify(path, step)`` and which of its points are ``path``'s own."""
    dense = geometry.densify(path, step)
    n = [max(1, int(math.ceil(float(np.hypot(*(b - a))) / step))) for a, b in zip(path[:-1], path[1:])]
    marks = np.zeros(len(dense), dtype=bool)
    marks[np.concatenate([[0], np.cumsum(n)]).astype(int)] = True
    return dense, marks


def waypoints_between(dense: np.ndarray, marks: np.ndarray, a: int, b: Optional[int] = None) -> np.ndarray:
    """``dense[a..b]`` (b: the end) through the original waypoints only: the millimetres decide
    where a carry ends; the optimizer and the contact scores need only the waypoints."""
    b = len(dense) - 1 if b is None else b
    keep = marks[a:b + 1].copy()
    keep[0] = keep[-1] = True
    return dense[a:b + 1][keep]


def path_head(path: np.ndarray, length: float) -> np.ndarray:
    """The start of the polyline ``path`` up to the first point ``length`` or more along it."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    return path[:int(np.searchsorted(s, length)) + 1]


def sample_stride(n_points: int, samples: int) -> int:
    """Stride that leaves about ``samples`` of ``n_points`` points (at least 1)."""
    return max(1, n_points // samples)

"""Why a scene cannot be solved: the narrowest spot between two places when only the walls count.

Used on failure paths only (never while planning succeeds): when phase I is blocked, the planner
asks whether the walls alone (movable objects removed) already cut the moving body off from where
it must go, with the clearance the user asked for. If they do, no relocation can help, and the
error names the real cause and the narrowest spot (where, how wide, what clearance was asked)
instead of blaming a movable box.

The question is answered on a clearance grid of the walls of its own (cell ``CELL``, coarser on
large floors so that it stays under ``MAX_NODES`` nodes): the widest way between the two places is
the largest threshold ``c`` at which they are in one 4-connected component of the nodes with
clearance >= c. Node values are within ``cell / sqrt(2)`` of the true clearance, so the answer is
that precise; a spot is reported blocking only when it is narrower than asked by more than that.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from .geometry import ClearanceField, Footprint
from .scene import Scene

CELL = 0.01          # m
MAX_NODES = 400_000  # the grid's cell grows on large floors to stay below this


@dataclasses.dataclass
class Narrowest:
    """The narrowest spot of the widest way between two places (walls only)."""

    x: float
    y: float
    clearance: float     # the body's clearance there (negative: it does not fit), m
    width: float         # the passage's width there (the body's width plus twice the clearance), m
    needed: float        # the body's width plus twice the clearance asked, m
    asked: float         # the clearance asked, m
    body: str            # "agent" or the object's id
    closed: bool = False  # no way at all (not even with the body shrunk by SHRINK)

    def as_dict(self) -> dict:
        return {"x": round(self.x, 3), "y": round(self.y, 3), "width": round(self.width, 3),
                "needed": round(self.needed, 3), "clearance": self.asked,
                "body_clearance": round(self.clearance, 3), "body": self.body, "closed": self.closed}

    def describe(self) -> str:
        if self.closed:
            return (f"the walls close the way of {self.body} entirely (no gap; the thinnest wall "
                    f"is near ({self.x:.2f}, {self.y:.2f}))")
        return (f"the narrowest spot is at ({self.x:.2f}, {self.y:.2f}): {self.width:.3f} m wide, "
                f"{self.body} needs {self.needed:.3f} m (clearance asked {self.asked:.3f} m)")


SHRINK = 0.5  # m: thresholds searched down to -SHRINK (a body this much smaller would fit)


def _grid(scene: Scene, footprint: Footprint):
    b = scene.bounds
    x0, x1, y0, y1 = footprint.extents()
    lo_x, hi_x, lo_y, hi_y = b.x_min - x0, b.x_max - x1, b.y_min - y0, b.y_max - y1
    area = max(hi_x - lo_x, 1e-6) * max(hi_y - lo_y, 1e-6)
    cell = max(CELL, math.sqrt(area / MAX_NODES))
    xs = np.arange(lo_x, hi_x + 0.5 * cell, cell)
    ys = np.arange(lo_y, hi_y + 0.5 * cell, cell)
    field = ClearanceField.build(footprint, [w for wall in scene.walls for w in wall.world_boxes()], b)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    values = field.clearance_batch(np.column_stack([gx.ravel(), gy.ravel()])).reshape(gx.shape)
    return xs, ys, cell, values


def _nodes(xs, ys, cell, points) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    i = np.clip(np.round((pts[:, 0] - xs[0]) / cell).astype(int), 0, len(xs) - 1)
    j = np.clip(np.round((pts[:, 1] - ys[0]) / cell).astype(int), 0, len(ys) - 1)
    return i, j


def walls_narrowest(scene: Scene, footprint: Footprint, start, targets, asked: float,
                    body: str) -> Optional[Narrowest]:
    """The narrowest spot between ``start`` and the nearest of ``targets`` (points) for a body of
    ``footprint`` among the walls, when it is narrower than ``asked`` allows (None: the walls
    leave a way with that clearance, so what blocks is movable, or the question cannot be asked).
    """
    from scipy import ndimage

    xs, ys, cell, values = _grid(scene, footprint)
    slack = cell / math.sqrt(2.0)
    si, sj = _nodes(xs, ys, cell, [start])
    ti, tj = _nodes(xs, ys, cell, targets)
    if len(ti) == 0:
        return None

    def connected(c: float) -> tuple[bool, np.ndarray]:
        free = values >= c
        # The start and the targets count as free (a body exactly touching has clearance 0 there).
        free[si, sj] = True
        free[ti, tj] = True
        labels, _ = ndimage.label(free)
        lab = labels[si[0], sj[0]]
        return bool(lab and np.any(labels[ti, tj] == lab)), labels

    ok, _ = connected(asked - slack)
    if ok:
        return None
    lo, hi = -SHRINK, asked - slack
    ok_lo, _ = connected(lo)
    fp_w = _width(footprint)
    if not ok_lo:
        p = np.array(start, dtype=float)
        return Narrowest(float(p[0]), float(p[1]), lo, fp_w + 2 * lo, fp_w + 2 * asked, asked, body,
                         closed=True)
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        ok_mid, _ = connected(mid)
        if ok_mid:
            lo = mid
        else:
            hi = mid
    # The bottleneck: where the start's and the targets' sides come closest at ``hi`` (where
    # they part), each side the component of the free node nearest to its place.
    free_hi = values >= hi
    labels_hi, _ = ndimage.label(free_hi)
    fi, fj = np.nonzero(free_hi)
    if len(fi) == 0:
        p = np.array(start, dtype=float)
        return Narrowest(float(p[0]), float(p[1]), lo, fp_w + 2 * lo, fp_w + 2 * asked, asked, body)

    def side(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        k = np.argmin((fi[None, :] - i[:, None]) ** 2 + (fj[None, :] - j[:, None]) ** 2, axis=1) \
            if len(i) * len(fi) <= 20_000_000 else np.zeros(len(i), dtype=int)
        return labels_hi == labels_hi[fi[k[0]], fj[k[0]]] if len(i) == 1 else \
            np.isin(labels_hi, np.unique(labels_hi[fi[k], fj[k]]))

    a = side(si, sj)
    b = side(ti[:50], tj[:50]) & ~a
    if not b.any():
        b = ~a & free_hi
    # Nodes of the band [lo, hi) join the two sides at ``lo``; the bottleneck is the band node
    # nearest to both sides (a band node along a wall is next to one side only).
    d_a = ndimage.distance_transform_edt(~a)
    d_b = ndimage.distance_transform_edt(~b)
    band = (values >= lo - 1e-9) & (values < hi)
    if not band.any():
        band = ~a & ~b
    bi, bj = np.nonzero(band)
    score = d_a[bi, bj] + d_b[bi, bj]
    best = score.min()
    pick = score <= best + 1.0
    k = int(np.flatnonzero(pick)[0])
    near = pick & (np.hypot(xs[bi] - xs[bi[k]], ys[bj] - ys[bj[k]]) <= max(fp_w, 2 * cell))
    x, y = float(xs[bi[near]].mean()), float(ys[bj[near]].mean())
    c = float(values[bi[near], bj[near]].min())
    width = fp_w + 2 * c
    # No passage at all (only a body shrunk past nothing would get through a wall).
    return Narrowest(float(x), float(y), c, max(0.0, width), fp_w + 2 * asked, asked, body,
                     closed=width <= 0.005)


def _width(footprint: Footprint) -> float:
    """The body's width across a passage: the disc's diameter, or the smaller side of the boxes."""
    x0, x1, y0, y1 = footprint.extents()
    return float(min(x1 - x0, y1 - y0))

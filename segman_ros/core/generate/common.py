"""What the families share: the design of a solved puzzle, block grids merged into wall runs,
random free placements."""
from __future__ import annotations

import dataclasses
from typing import Any, Optional

import numpy as np

from ..lattice.world import EPS, point_box_dist
from .scramble import ScrambleSpec


@dataclasses.dataclass
class Design:
    """A solved puzzle: the goal object (first of ``movables``) inside the goal region."""

    bounds: tuple
    radius: float
    h: float                       # lattice step
    anchor: tuple                  # a lattice point (corridor centre lines pass through lattice points)
    walls: list                    # (cx, cy, hx, hy)
    movables: dict                 # id -> (cx, cy, hx, hy); the goal object first
    goal_object: str
    goal: tuple                    # (x, y, size_x, size_y)
    agent: tuple
    spec: ScrambleSpec
    title: str = ""
    options: dict = dataclasses.field(default_factory=dict)


def opt(options: dict, name: str, default: Any, kind=float):
    v = options.get(name)
    return kind(default) if v is None else kind(v)


def block_runs(blocked: np.ndarray, cell: float, x0: float = 0.0, y0: float = 0.0) -> list[tuple]:
    """Blocked cells (nx, ny) merged into horizontal runs, each one wall box (cx, cy, hx, hy)."""
    out = []
    nx, ny = blocked.shape
    for j in range(ny):
        i = 0
        while i < nx:
            if not blocked[i, j]:
                i += 1
                continue
            k = i
            while k + 1 < nx and blocked[k + 1, j]:
                k += 1
            out.append((x0 + (i + k + 1) * cell / 2, y0 + (j + 0.5) * cell, (k - i + 1) * cell / 2, cell / 2))
            i = k + 1
    return out


def cells_connected(free: np.ndarray) -> bool:
    from scipy.ndimage import label
    lab, n = label(free)
    return n <= 1


def box_clear(box, walls, boxes, gap: float, bounds) -> bool:
    """``box`` (cx, cy, hx, hy) inside ``bounds`` and ``gap`` away from walls and other boxes."""
    cx, cy, hx, hy = box
    x_min, x_max, y_min, y_max = bounds
    if cx - hx < x_min - EPS or cx + hx > x_max + EPS or cy - hy < y_min - EPS or cy + hy > y_max + EPS:
        return False
    for group, g in ((walls, 0.0), (boxes, gap)):
        if len(group) == 0:
            continue
        a = np.asarray(group, dtype=float).reshape(-1, 4)
        sepx = np.abs(a[:, 0] - cx) - a[:, 2] - hx
        sepy = np.abs(a[:, 1] - cy) - a[:, 3] - hy
        d = np.hypot(np.maximum(sepx, 0.0), np.maximum(sepy, 0.0))
        inside = (sepx < 0) & (sepy < 0)
        if np.any(inside) or np.any(d < g - EPS):
            return False
    return True


def disc_clear(p, r, walls, boxes, bounds) -> bool:
    x_min, x_max, y_min, y_max = bounds
    if not (x_min + r <= p[0] <= x_max - r and y_min + r <= p[1] <= y_max - r):
        return False
    for group in (walls, boxes):
        if len(group) == 0:
            continue
        a = np.asarray(group, dtype=float).reshape(-1, 4)
        if np.any(point_box_dist(p[0], p[1], a) < r - EPS):
            return False
    return True


def snap(v: float, anchor: float, h: float) -> float:
    return anchor + round((v - anchor) / h) * h


def random_free_box(rng, size, walls, boxes, bounds, anchor, h, gap: float = 0.0, tries: int = 400,
                    region: Optional[tuple] = None) -> Optional[tuple]:
    """A lattice-centred box of ``size`` (sx, sy) clear of walls and ``gap`` away from boxes."""
    x_min, x_max, y_min, y_max = region or bounds
    hx, hy = size[0] / 2, size[1] / 2
    for _ in range(tries):
        cx = snap(rng.uniform(x_min + hx, x_max - hx), anchor[0], h)
        cy = snap(rng.uniform(y_min + hy, y_max - hy), anchor[1], h)
        b = (cx, cy, hx, hy)
        if box_clear(b, walls, boxes, gap, bounds):
            return b
    return None


def random_free_agent(rng, r, walls, boxes, bounds, anchor, h, tries: int = 400) -> Optional[tuple]:
    x_min, x_max, y_min, y_max = bounds
    for _ in range(tries):
        p = (snap(rng.uniform(x_min + r, x_max - r), anchor[0], h),
             snap(rng.uniform(y_min + r, y_max - r), anchor[1], h))
        if disc_clear(p, r, walls, boxes, bounds):
            return p
    return None


def against(rng, cx, cy, hx, hy, walls, bounds, reach: float) -> tuple[float, float]:
    """Slide the box from (cx, cy) against the nearest wall or bound in a random axis direction
    (and, half the time, then along the other axis: a corner), as long as it stays clear."""
    x, y = cx, cy
    axes = [0, 1] if rng.random() < 0.5 else [1, 0]
    n_axes = 2 if rng.random() < 0.5 else 1
    for axis in axes[:n_axes]:
        sign = -1.0 if rng.random() < 0.5 else 1.0
        # the free distance along the axis, exactly: the nearest face in that direction
        lim = reach
        x_min, x_max, y_min, y_max = bounds
        if axis == 0:
            lim = min(lim, (x_max - (x + hx)) if sign > 0 else ((x - hx) - x_min))
        else:
            lim = min(lim, (y_max - (y + hy)) if sign > 0 else ((y - hy) - y_min))
        for w in walls:
            wx, wy, whx, why = w
            if axis == 0 and abs(wy - y) < why + hy - EPS:
                gapd = (wx - whx) - (x + hx) if sign > 0 else (x - hx) - (wx + whx)
            elif axis == 1 and abs(wx - x) < whx + hx - EPS:
                gapd = (wy - why) - (y + hy) if sign > 0 else (y - hy) - (wy + why)
            else:
                continue
            if gapd >= -EPS:
                lim = min(lim, gapd)
        if 0 < lim < reach:
            if axis == 0:
                x += sign * lim
            else:
                y += sign * lim
    return x, y

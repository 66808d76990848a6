"""``maze``: a perfect maze of corridors one cell wide (the agent's diameter plus the slack) with
a tight turn at every bend, walls of the same width, and a goal object long in one direction
(0.9 x 0.45 of a cell by default), so every turn costs re-grasps.
"""
from __future__ import annotations

import numpy as np

from .common import Design, block_runs, opt
from .scramble import ScrambleSpec

DEFAULTS = {"cells": 6, "radius": 0.2, "slack": 0.0, "boxes": 1, "length": 0.9, "width": 0.45,
            "goal_size": 0.6, "goal_moves": 4}


def design(rng: np.random.Generator, options: dict) -> Design:
    m = opt(options, "cells", DEFAULTS["cells"], int)       # maze cells per side
    r = opt(options, "radius", DEFAULTS["radius"])
    slack = opt(options, "slack", DEFAULTS["slack"])
    n_boxes = opt(options, "boxes", DEFAULTS["boxes"], int)
    c = 2 * r + slack
    n = 2 * m + 1
    blocked = np.ones((n, n), dtype=bool)
    # recursive backtracker, iterative, on cells (2i+1, 2j+1)
    start = (int(rng.integers(m)), int(rng.integers(m)))
    seen = {start}
    stack = [start]
    blocked[2 * start[0] + 1, 2 * start[1] + 1] = False
    while stack:
        i, j = stack[-1]
        nbrs = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < m and 0 <= j + dj < m and (i + di, j + dj) not in seen]
        if not nbrs:
            stack.pop()
            continue
        a, b = nbrs[int(rng.integers(len(nbrs)))]
        blocked[i + a + 1, j + b + 1] = False
        blocked[2 * a + 1, 2 * b + 1] = False
        seen.add((a, b))
        stack.append((a, b))
    # the outer ring is the bounds' job: drop it
    inner = blocked[1:-1, 1:-1]
    walls = block_runs(inner, c)
    k = n - 2
    bounds = (0.0, k * c, 0.0, k * c)
    free = [(int(i), int(j)) for i, j in np.argwhere(~inner)]
    cells = [free[int(q)] for q in rng.permutation(len(free))]
    L = opt(options, "length", DEFAULTS["length"]) * c
    W = opt(options, "width", DEFAULTS["width"]) * c
    lx, ly = (L, W) if rng.random() < 0.5 else (W, L)
    gs = opt(options, "goal_size", DEFAULTS["goal_size"]) * c
    gi, gj = cells[0]
    gx, gy = (gi + 0.5) * c, (gj + 0.5) * c
    movables = {"obj": (gx, gy, lx / 2, ly / 2)}
    bs = 0.75 * c
    for q in range(n_boxes):
        i, j = cells[1 + q]
        movables[f"box{q + 1}"] = ((i + 0.5) * c, (j + 0.5) * c, bs / 2, bs / 2)
    ai, aj = cells[1 + n_boxes]
    spec = ScrambleSpec(goal_moves=opt(options, "goal_moves", DEFAULTS["goal_moves"], int),
                        obstacle_moves=opt(options, "obstacle_moves", 2 * n_boxes, int), reach=k * c)
    return Design(bounds, r, c / 4, (c / 2, c / 2), walls, movables, "obj", (gx, gy, gs, gs),
                  ((ai + 0.5) * c, (aj + 0.5) * c), spec,
                  title=f"maze {m}x{m}, corridor {c:g} m, object {lx:g} x {ly:g} m")

"""``grid``: square blocks on a grid whose cell is the agent's diameter plus the slack.

Every second cell in both directions is a block (a lattice of pillars), plus random extra blocks
that keep the free cells connected; corridors are exactly one cell wide, so with zero slack exactly
as wide as the agent. Movable boxes sit in free cells; the goal region is a free cell's, its
object pushed against a block or the border half the time.
"""
from __future__ import annotations

import numpy as np

from .common import Design, against, block_runs, cells_connected, opt
from .scramble import ScrambleSpec

DEFAULTS = {"cells": 9, "radius": 0.2, "slack": 0.0, "boxes": 2, "density": 0.15,
            "box_size": 0.75, "goal_size": 0.6, "goal_moves": 3, "obstacle_moves": 4}


def design(rng: np.random.Generator, options: dict) -> Design:
    n = opt(options, "cells", DEFAULTS["cells"], int)
    r = opt(options, "radius", DEFAULTS["radius"])
    slack = opt(options, "slack", DEFAULTS["slack"])
    n_boxes = max(1, opt(options, "boxes", DEFAULTS["boxes"], int))
    density = opt(options, "density", DEFAULTS["density"])
    c = 2 * r + slack
    h = c / 4
    blocked = np.zeros((n, n), dtype=bool)
    blocked[1::2, 1::2] = True
    for i, j in rng.permutation([(i, j) for i in range(n) for j in range(n) if not blocked[i, j]]):
        if rng.random() < density:
            blocked[i, j] = True
            if not cells_connected(~blocked):
                blocked[i, j] = False
    walls = block_runs(blocked, c)
    free = [(int(i), int(j)) for i, j in np.argwhere(~blocked)]
    order = rng.permutation(len(free))
    cells = [free[int(k)] for k in order]
    bs = opt(options, "box_size", DEFAULTS["box_size"]) * c
    gs = opt(options, "goal_size", DEFAULTS["goal_size"]) * c
    bounds = (0.0, n * c, 0.0, n * c)
    gi, gj = cells[0]
    gx, gy = (gi + 0.5) * c, (gj + 0.5) * c
    if rng.random() < 0.5:
        gx, gy = against(rng, gx, gy, bs / 2, bs / 2, walls, bounds, c / 2)
    movables = {"obj": (gx, gy, bs / 2, bs / 2)}
    for k in range(n_boxes):
        i, j = cells[1 + k]
        movables[f"box{k + 1}"] = ((i + 0.5) * c, (j + 0.5) * c, bs / 2, bs / 2)
    ai, aj = cells[1 + n_boxes]
    spec = ScrambleSpec(goal_moves=opt(options, "goal_moves", DEFAULTS["goal_moves"], int),
                        obstacle_moves=opt(options, "obstacle_moves", DEFAULTS["obstacle_moves"], int), reach=n * c / 2)
    return Design(bounds, r, h, (c / 2, c / 2), walls, movables, "obj", (gx, gy, gs, gs),
                  ((ai + 0.5) * c, (aj + 0.5) * c), spec,
                  title=f"grid {n}x{n}, cell {c:g} m, {n_boxes} boxes")

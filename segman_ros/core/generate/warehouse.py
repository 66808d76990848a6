"""``warehouse`` (issue 15): a hall of up to 40 m x 40 m with rows of shelves (fixed walls) and
aisles one to three agent diameters wide (plus the slack), cross aisles at both ends and every
~10 m, and 50-400 movable boxes on the floor.

The searches stay local or coarse (a lattice of half the agent's radius for walks, a window around
the box for carries), so the hall's size costs a few hundred thousand booleans, never a 1 cm grid.
Every aisle's centre line lies on the lattice (shelf depths are adjusted by less than a lattice
step), so a zero-slack aisle is passable.
"""
from __future__ import annotations

import math

import numpy as np

from .common import Design, against, opt, random_free_agent, random_free_box
from .scramble import ScrambleSpec

DEFAULTS = {"size": 20.0, "radius": 0.2, "slack": 0.0, "boxes": 100, "shelf_depth": 0.6,
            "goal_size": 0.35, "goal_moves": 3, "obstacle_moves": 6, "reach": 8.0}


def design(rng: np.random.Generator, options: dict) -> Design:
    W = min(40.0, opt(options, "size", DEFAULTS["size"]))
    r = opt(options, "radius", DEFAULTS["radius"])
    slack = opt(options, "slack", DEFAULTS["slack"])
    n_boxes = opt(options, "boxes", DEFAULTS["boxes"], int)
    depth = opt(options, "shelf_depth", DEFAULTS["shelf_depth"])
    d = 2 * r
    h = r / 2
    cross = 2 * d + slack                       # cross aisles: two diameters
    # shelf segments along x: [cross, W - cross], split by cross aisles every ~10 m
    n_seg = max(1, int(round((W - 2 * cross) / 10.0)))
    seg_len = (W - 2 * cross - (n_seg - 1) * cross) / n_seg
    xs = [(cross + k * (seg_len + cross), cross + k * (seg_len + cross) + seg_len) for k in range(n_seg)]
    walls = []
    hot = []
    widths = []
    # an aisle at the bottom, then shelf rows and aisles until the hall is full
    a = int(rng.integers(1, 4))
    w = a * d + slack
    y_aisle = 0.0
    while True:
        widths.append(w)
        hot.extend((x, y_aisle + w / 2) for x0, x1 in xs for x in (x0 + 0.5, (x0 + x1) / 2, x1 - 0.5))
        y_shelf = y_aisle + w
        a = int(rng.integers(1, 4))
        w_next = a * d + slack
        # shelf depth so that the next aisle's centre line is on the lattice
        centre = y_shelf + depth + w_next / 2
        centre = math.ceil(centre / h - 1e-9) * h
        top = centre - w_next / 2
        if top + w_next + depth + d > W:
            break
        for x0, x1 in xs:
            walls.append(((x0 + x1) / 2, (y_shelf + top) / 2, (x1 - x0) / 2, (top - y_shelf) / 2))
        y_aisle, w = top, w_next
    bounds = (0.0, W, 0.0, W)
    bs = 0.3
    gs = opt(options, "goal_size", DEFAULTS["goal_size"])
    g = random_free_box(rng, (bs, bs), walls, [], bounds, (0.0, 0.0), h)
    gx, gy = g[0], g[1]
    if rng.random() < 0.5:
        gx, gy = against(rng, gx, gy, bs / 2, bs / 2, walls, bounds, 2.0)
    movables = {"obj": (gx, gy, bs / 2, bs / 2)}
    placed = [movables["obj"]]
    for k in range(n_boxes):
        s = float(rng.choice([0.2, 0.3, 0.4]))
        b = random_free_box(rng, (s, s), walls, placed, bounds, (0.0, 0.0), h, gap=0.0)
        if b is None:
            continue
        movables[f"box{k + 1}"] = b
        placed.append(b)
    agent = random_free_agent(rng, r, walls, placed, bounds, (0.0, 0.0), h)
    spec = ScrambleSpec(goal_moves=opt(options, "goal_moves", DEFAULTS["goal_moves"], int),
                        obstacle_moves=opt(options, "obstacle_moves", DEFAULTS["obstacle_moves"], int),
                        reach=opt(options, "reach", DEFAULTS["reach"]), hotspots=[])
    return Design(bounds, r, h, (0.0, 0.0), walls, movables, "obj", (gx, gy, gs, gs), agent, spec,
                  title=f"warehouse {W:g} m, {len(walls)} shelves, {len(movables) - 1} boxes, "
                        f"aisles {min(widths):g}-{max(widths):g} m")

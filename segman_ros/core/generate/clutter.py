"""``clutter``: an open floor with 10-40 movable boxes in a band between the goal object's
scrambled side and its goal. Boxes keep at least the agent's diameter plus the slack apart in the
solved state; the scramble carries the goal object away through the band and then some boxes onto
its way.
"""
from __future__ import annotations

import numpy as np

from .common import Design, opt, random_free_agent, random_free_box
from .scramble import ScrambleSpec

DEFAULTS = {"size": 5.0, "radius": 0.2, "slack": 0.0, "boxes": None, "goal_size": 0.35,
            "goal_moves": 2, "obstacle_moves": 4}


def design(rng: np.random.Generator, options: dict) -> Design:
    W = opt(options, "size", DEFAULTS["size"])
    r = opt(options, "radius", DEFAULTS["radius"])
    slack = opt(options, "slack", DEFAULTS["slack"])
    n_boxes = options.get("boxes")
    n_boxes = int(rng.integers(10, 41)) if n_boxes is None else int(n_boxes)
    h = (2 * r + slack) / 4
    bounds = (0.0, W, 0.0, W)
    gs = opt(options, "goal_size", DEFAULTS["goal_size"])
    og = 0.3
    g = random_free_box(rng, (og, og), [], [], bounds, (0.0, 0.0), h, region=(0.8 * W, W, 0.0, W))
    movables = {"obj": g}
    placed = [g]
    for k in range(n_boxes):
        s = float(rng.choice([0.2, 0.3, 0.4]))
        # most boxes leave the agent's width plus the slack to their neighbours; some touch them
        gap = 2 * r + slack if rng.random() < 0.7 else 0.0
        b = random_free_box(rng, (s, s), [], placed, bounds, (0.0, 0.0), h, gap=gap,
                            region=(0.2 * W, 0.78 * W, 0.0, W))
        if b is None:
            continue
        movables[f"box{k + 1}"] = b
        placed.append(b)
    agent = random_free_agent(rng, r, [], placed, bounds, (0.0, 0.0), h)
    spec = ScrambleSpec(goal_moves=opt(options, "goal_moves", DEFAULTS["goal_moves"], int),
                        obstacle_moves=opt(options, "obstacle_moves", DEFAULTS["obstacle_moves"], int),
                        reach=0.45 * W)
    return Design(bounds, r, h, (0.0, 0.0), [], movables, "obj", (g[0], g[1], gs, gs), agent, spec,
                  title=f"clutter {W:g} m, {len(movables) - 1} boxes")

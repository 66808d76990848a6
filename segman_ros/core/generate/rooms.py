"""``rooms``: R x R rooms joined by doors exactly as wide as the agent's diameter plus the slack.

Walls are one lattice unit thick (a quarter of a door); doors join the rooms along a random
spanning tree plus a few extra ones. The goal region is anywhere in a room, most often with the
goal object against a wall or in a corner; the scramble carries the movable boxes into the doors
and onto the goal object's way.
"""
from __future__ import annotations

import numpy as np

from .common import Design, against, opt, random_free_agent, random_free_box
from .scramble import ScrambleSpec

DEFAULTS = {"rooms": 3, "room_size": 1.6, "radius": 0.2, "slack": 0.0, "boxes": 3,
            "box_size": 0.75, "goal_size": 0.875, "extra_doors": 0.25, "goal_moves": 2}


def design(rng: np.random.Generator, options: dict) -> Design:
    R = opt(options, "rooms", DEFAULTS["rooms"], int)
    r = opt(options, "radius", DEFAULTS["radius"])
    slack = opt(options, "slack", DEFAULTS["slack"])
    door = 2 * r + slack
    u = door / 4
    N = max(6, int(round(opt(options, "room_size", DEFAULTS["room_size"]) / u)))
    total = R * N * u + (R - 1) * u
    # doors: a random spanning tree of the room grid, then extras
    edges = [((a, b), (a + 1, b)) for a in range(R - 1) for b in range(R)] + \
            [((a, b), (a, b + 1)) for a in range(R) for b in range(R - 1)]
    parent = {(a, b): (a, b) for a in range(R) for b in range(R)}

    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x

    doors = set()
    for k in rng.permutation(len(edges)):
        e = edges[int(k)]
        ra, rb = find(e[0]), find(e[1])
        if ra != rb:
            parent[ra] = rb
            doors.add(e)
        elif rng.random() < opt(options, "extra_doors", DEFAULTS["extra_doors"]):
            doors.add(e)
    walls = []
    hot = []
    pitch = (N + 1) * u
    # vertical wall lines (between columns a and a+1): full height, cut by doors
    for a in range(R - 1):
        x_lo = a * pitch + N * u
        cuts = []
        for b in range(R):
            if ((a, b), (a + 1, b)) in doors:
                k = int(rng.integers(0, N - 4 + 1))
                y0 = b * pitch + k * u
                cuts.append((y0, y0 + 4 * u))
                hot.append((x_lo + u / 2, y0 + 2 * u))
        y = 0.0
        for y0, y1 in sorted(cuts) + [(total, total)]:
            if y0 - y > 1e-9:
                walls.append((x_lo + u / 2, (y + y0) / 2, u / 2, (y0 - y) / 2))
            y = y1
    # horizontal wall lines (between rows b and b+1), over each room's width, cut by doors
    for b in range(R - 1):
        y_lo = b * pitch + N * u
        for a in range(R):
            x_a = a * pitch
            cuts = []
            if ((a, b), (a, b + 1)) in doors:
                k = int(rng.integers(0, N - 4 + 1))
                x0 = x_a + k * u
                cuts.append((x0, x0 + 4 * u))
                hot.append((x0 + 2 * u, y_lo + u / 2))
            x = x_a
            for x0, x1 in cuts + [(x_a + N * u, x_a + N * u)]:
                if x0 - x > 1e-9:
                    walls.append(((x + x0) / 2, y_lo + u / 2, (x0 - x) / 2, u / 2))
                x = x1
    bounds = (0.0, total, 0.0, total)
    bs = opt(options, "box_size", DEFAULTS["box_size"]) * door
    gs = opt(options, "goal_size", DEFAULTS["goal_size"]) * door
    g = random_free_box(rng, (bs, bs), walls, [], bounds, (0.0, 0.0), u)
    gx, gy = g[0], g[1]
    if rng.random() < 0.7:
        gx, gy = against(rng, gx, gy, bs / 2, bs / 2, walls, bounds, N * u)
    movables = {"obj": (gx, gy, bs / 2, bs / 2)}
    placed = [movables["obj"]]
    n_boxes = opt(options, "boxes", DEFAULTS["boxes"], int)
    for k in range(n_boxes):
        b = random_free_box(rng, (bs, bs), walls, placed, bounds, (0.0, 0.0), u, gap=2 * r)
        if b is None:
            break
        movables[f"box{k + 1}"] = b
        placed.append(b)
    agent = random_free_agent(rng, r, walls, placed, bounds, (0.0, 0.0), u)
    spec = ScrambleSpec(goal_moves=opt(options, "goal_moves", DEFAULTS["goal_moves"], int),
                        obstacle_moves=opt(options, "obstacle_moves", 2 * (len(movables) - 1), int),
                        reach=total / 2, hotspots=hot)
    return Design(bounds, r, u, (0.0, 0.0), walls, movables, "obj", (gx, gy, gs, gs), agent, spec,
                  title=f"rooms {R}x{R}, doors {door:g} m, {len(movables) - 1} boxes")

"""Phase II's candidate obstacles when there are many: the ones near the blocked path.

The forest search tests subsets of the relocatable obstacles smallest first; with hundreds of
boxes even the pairs are tens of thousands of path questions. A cheap first pass orders them
instead: on a coarse grid (``phase2.coarse_cell``) the disc that must pass (the agent, or the
goal object inflated to the agent's size) walks from the blocked path's start to its goal, walls
and the bounds impassable, every movable obstacle passable at a price: entering the nodes of
another set of obstacles costs the number of obstacles there (staying inside costs nothing), and
each step a small length term. The cheapest walk crosses about the fewest obstacles a path must
cross; its obstacles come first (in the order the walk meets them), then the others by their
distance to the walk, and the search keeps the first ``phase2.candidate_limit``.

Only scenes with more relocatable obstacles than that limit are cut (every task of Table I has
at most seven): their search is unchanged.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
from scipy.sparse import coo_matrix, csgraph

from .. import geometry
from ..geometry import Footprint
from ..options import PhaseTwoTuning
from ..scene import Scene

_LENGTH = 1e-3       # cost of one cell of walk length, next to 1 per obstacle entered


def near_path_obstacles(scene: Scene, start, goal, radius: float, cell: float,
                        obstacles: Optional[Sequence[str]] = None,
                        ignore: Sequence[str] = (), margin: float = PhaseTwoTuning.walk_margin
                        ) -> tuple[list[str], list[str], Optional[np.ndarray]]:
    """(obstacles ordered by the first pass, those the cheapest walk crosses, the walk (N, 2)).

    ``radius``: the passing disc; ``obstacles``: the movable bodies to order (default
    ``scene.relocatable``); ``ignore``: movable bodies that are neither obstacles nor walls (the
    goal object). Bodies not in either list are walls for the walk. The walk is None when walls
    alone separate start and goal (then the order is by distance to the straight line).
    ``margin``: the walk's window reaches at least this far beyond start and goal (m).
    """
    ids = list(scene.relocatable if obstacles is None else obstacles)
    b = scene.bounds
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    # A window around start and goal (a detour of more than this is not looked for).
    m = max(margin, 0.5 * float(np.hypot(*(goal - start))))
    x0, x1 = max(b.x_min, min(start[0], goal[0]) - m), min(b.x_max, max(start[0], goal[0]) + m)
    y0, y1 = max(b.y_min, min(start[1], goal[1]) - m), min(b.y_max, max(start[1], goal[1]) + m)
    nx = int(math.ceil((x1 - x0) / cell)) + 1
    ny = int(math.ceil((y1 - y0) / cell)) + 1
    xs = x0 + np.arange(nx) * cell
    ys = y0 + np.arange(ny) * cell
    disc = Footprint.disc(radius)
    fixed = scene.wall_boxes() + [bx for o in scene.objects if o.id not in ids and o.id not in ignore
                                  for bx in o.world_boxes()]
    field = geometry.ClearanceField.build(disc, fixed, b)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    # Walls: a node is passable when the disc is clear of them by up to half a cell (coarse).
    passable = field.clearance_batch(pts) >= -0.5 * cell
    keys = np.zeros(len(pts), dtype=np.uint64)
    count = np.zeros(len(pts), dtype=np.int32)
    rng = np.random.default_rng(12345)
    tags = rng.integers(1, 2**63 - 1, size=max(1, len(ids)), dtype=np.int64).astype(np.uint64)
    reach = radius + 0.5 * cell
    hits: list[np.ndarray] = []
    for k, oid in enumerate(ids):
        mine = []
        boxes = scene.object(oid).world_boxes()
        for cx, cy, yaw, sx, sy in boxes:
            h = math.hypot(sx, sy) / 2 + reach
            i0, i1 = np.searchsorted(xs, [cx - h, cx + h])
            j0, j1 = np.searchsorted(ys, [cy - h, cy + h])
            if i1 <= i0 or j1 <= j0:
                continue
            ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
            flat = (ii * ny + jj).ravel()
            d = geometry.points_boxes_signed_distance(pts[flat], [(cx, cy, yaw, sx, sy)])[:, 0]
            hit = flat[d < reach]
            hit = hit[(keys[hit] & tags[k]) != tags[k]]   # once per body (composites)
            keys[hit] ^= tags[k]
            count[hit] += 1
            mine.append(hit)
        hits.append(np.concatenate(mine) if mine else np.zeros(0, dtype=np.int64))

    def node(p):
        i = int(np.clip(round((p[0] - x0) / cell), 0, nx - 1))
        j = int(np.clip(round((p[1] - y0) / cell), 0, ny - 1))
        return i * ny + j

    s, t = node(start), node(goal)
    passable[[s, t]] = True
    walk = None
    idx = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = idx[max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj)].ravel()
        c = idx[max(0, di):nx - max(0, -di) or None, max(0, dj):ny - max(0, -dj) or None].ravel()
        ok = passable[a] & passable[c]
        a, c = a[ok], c[ok]
        step = _LENGTH * math.hypot(di, dj)
        # Both directions: entering a node of another obstacle set costs its obstacles.
        enter_c = np.where(keys[c] != keys[a], count[c], 0) + step
        enter_a = np.where(keys[a] != keys[c], count[a], 0) + step
        rows += [a, c]
        cols += [c, a]
        w += [enter_c, enter_a]
    graph = coo_matrix((np.concatenate(w).astype(float), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(nx * ny, nx * ny)).tocsr()
    dist, pred = csgraph.dijkstra(graph, directed=True, indices=s, return_predecessors=True)
    crossed: list[str] = []
    if math.isfinite(dist[t]):
        chain = [t]
        while chain[-1] != s:
            chain.append(int(pred[chain[-1]]))
        chain = chain[::-1]
        walk = pts[chain]
        order = np.full(nx * ny, len(chain), dtype=np.int64)
        order[chain] = np.arange(len(chain))
        first = [(int(order[h].min()) if len(h) else len(chain), k) for k, h in enumerate(hits)]
        crossed = [ids[k] for f, k in sorted(first) if f < len(chain)]
        line = walk
    else:
        line = np.array([start, goal], dtype=float)
    dense = geometry.densify(line, cell)
    rest = [o for o in ids if o not in crossed]
    dist_to = {o: float(geometry.points_boxes_signed_distance(dense, scene.object(o).world_boxes()).min())
               for o in rest}
    rest.sort(key=lambda o: (dist_to[o], ids.index(o)))
    return crossed + rest, crossed, walk

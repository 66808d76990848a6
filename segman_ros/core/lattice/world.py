"""An exact model of a puzzle: axis-aligned boxes, a disc agent and lattice searches; the puzzle
generator's (``core/generate``) and the lattice carry search's (``search.py``).

Nothing here uses the planner's collision model or its whole-bounds grids. Every test is exact
(closed-form distances between a disc or a swept disc and an axis-aligned box, interval overlap
for boxes), and touching is allowed: a position is valid when nothing penetrates by more than
``EPS`` (far below the plan checker's 1 mm tolerance), so a corridor exactly as wide as the agent
is passable.

Searches run on a lattice of step ``h`` anchored where the family puts its corridor centre lines
(so a zero-slack corridor has lattice points on its centre line; the lattice carry search derives
the anchor from the wall edges):

* the agent's walks: one lattice over the bounds (a few hundred thousand booleans even for a 40 m
  hall at 0.1 m: nothing like the planner's 1 cm grids), nodes and the edges between neighbours
  validated exactly, searched by scipy's breadth-first search; an off-lattice point (a contact, a
  release point) joins the lattice by a short exactly checked straight or L-shaped connector;
* a carry: the agent and the grasped box translate rigidly over a window of displacements (a
  multiple of ``h``) around the box, again with exact node and edge tests for both the disc and
  the box swept along each edge, so the window is local whatever the size of the hall.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

EPS = 1e-6   # m: allowed penetration in the generator's own tests (the checker allows 1 mm)


@dataclasses.dataclass
class Lattice:
    """Points ``x0 + i h``, ``y0 + j h`` (i < nx, j < ny)."""

    x0: float
    y0: float
    h: float
    nx: int
    ny: int

    @property
    def xs(self) -> np.ndarray:
        return self.x0 + self.h * np.arange(self.nx)

    @property
    def ys(self) -> np.ndarray:
        return self.y0 + self.h * np.arange(self.ny)

    def point(self, k: int) -> tuple[float, float]:
        i, j = divmod(int(k), self.ny)
        return (self.x0 + self.h * i, self.y0 + self.h * j)


def _grid_graph(node: np.ndarray, hedge: np.ndarray, vedge: np.ndarray):
    """CSR graph of a lattice: node (nx, ny), hedge (nx-1, ny) i->i+1, vedge (nx, ny-1) j->j+1."""
    nx, ny = node.shape
    idx = np.arange(nx * ny).reshape(nx, ny)
    h = hedge & node[:-1, :] & node[1:, :]
    v = vedge & node[:, :-1] & node[:, 1:]
    rows = np.concatenate([idx[:-1, :][h], idx[:, :-1][v]])
    cols = np.concatenate([idx[1:, :][h], idx[:, 1:][v]])
    data = np.ones(len(rows), dtype=np.float64)
    g = coo_matrix((data, (rows, cols)), shape=(nx * ny, nx * ny)).tocsr()
    return g


def bfs(node, hedge, vedge, start: int):
    """Hop distances (inf when unreachable) and predecessors from ``start`` over the lattice."""
    g = _grid_graph(node, hedge, vedge)
    dist, pred = shortest_path(g, method="D", directed=False, unweighted=True, indices=start,
                               return_predecessors=True)
    return dist, pred


def chain(pred: np.ndarray, start: int, goal: int) -> list[int]:
    out = [goal]
    while out[-1] != start:
        p = pred[out[-1]]
        if p < 0:
            raise ValueError("no path")
        out.append(int(p))
    return out[::-1]


def simplify(points) -> list[tuple[float, float]]:
    """Drop repeated and collinear interior points (axis-aligned runs become single segments)."""
    pts = []
    for p in points:
        p = (float(p[0]), float(p[1]))
        if pts and math.hypot(p[0] - pts[-1][0], p[1] - pts[-1][1]) < 1e-12:
            continue
        pts.append(p)
    if len(pts) < 3:
        return pts
    out = [pts[0]]
    for k in range(1, len(pts) - 1):
        a, b, c = out[-1], pts[k], pts[k + 1]
        cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1])
        if abs(cross) < 1e-12 and dot > 0:
            continue
        out.append(b)
    out.append(pts[-1])
    return out


# ----------------------------------------------------------------------------- exact geometry
# A box is (cx, cy, hx, hy): centre and half sizes, axis-aligned.

def point_box_dist(px, py, boxes: np.ndarray) -> np.ndarray:
    dx = np.maximum(np.abs(px - boxes[:, 0]) - boxes[:, 2], 0.0)
    dy = np.maximum(np.abs(py - boxes[:, 1]) - boxes[:, 3], 0.0)
    return np.hypot(dx, dy)


def segment_box_dist(p0, p1, boxes: np.ndarray) -> np.ndarray:
    """Exact distance from the segment p0-p1 to each box (0 when they meet)."""
    if len(boxes) == 0:
        return np.zeros(0)
    x0, y0 = p0
    x1, y1 = p1
    lo_x, hi_x = boxes[:, 0] - boxes[:, 2], boxes[:, 0] + boxes[:, 2]
    lo_y, hi_y = boxes[:, 1] - boxes[:, 3], boxes[:, 1] + boxes[:, 3]
    # Slab test: does the segment meet the closed box?
    t0 = np.zeros(len(boxes))
    t1 = np.ones(len(boxes))
    hit = np.ones(len(boxes), dtype=bool)
    for d, o, lo, hi in ((x1 - x0, x0, lo_x, hi_x), (y1 - y0, y0, lo_y, hi_y)):
        if abs(d) < 1e-15:
            hit &= (o >= lo) & (o <= hi)
        else:
            ta, tb = (lo - o) / d, (hi - o) / d
            t0 = np.maximum(t0, np.minimum(ta, tb))
            t1 = np.minimum(t1, np.maximum(ta, tb))
    hit &= t0 <= t1
    best = np.minimum(point_box_dist(x0, y0, boxes), point_box_dist(x1, y1, boxes))
    vx, vy = x1 - x0, y1 - y0
    vv = vx * vx + vy * vy
    for cx, cy in ((lo_x, lo_y), (lo_x, hi_y), (hi_x, lo_y), (hi_x, hi_y)):
        if vv < 1e-24:
            t = np.zeros(len(boxes))
        else:
            t = np.clip(((cx - x0) * vx + (cy - y0) * vy) / vv, 0.0, 1.0)
        best = np.minimum(best, np.hypot(x0 + t * vx - cx, y0 + t * vy - cy))
    best[hit] = 0.0
    return best


def near(boxes: np.ndarray, x_lo, x_hi, y_lo, y_hi, margin: float) -> np.ndarray:
    """The boxes whose extent meets the rectangle grown by ``margin``."""
    if len(boxes) == 0:
        return boxes
    m = ((boxes[:, 0] + boxes[:, 2] >= x_lo - margin) & (boxes[:, 0] - boxes[:, 2] <= x_hi + margin)
         & (boxes[:, 1] + boxes[:, 3] >= y_lo - margin) & (boxes[:, 1] - boxes[:, 3] <= y_hi + margin))
    return boxes[m]


def _axis_clear_disc(xs, ys, r, boxes, along: Optional[str] = None, h: float = 0.0):
    """Mask over xs x ys: the disc (or, with ``along``, the disc swept by ``h`` along x or y)
    keeps out of every box (penetration at most EPS)."""
    ok = np.ones((len(xs), len(ys)), dtype=bool)
    X = xs[:, None]
    Y = ys[None, :]
    for cx, cy, hx, hy in boxes:
        ex, ey = hx + (h / 2 if along == "x" else 0.0), hy + (h / 2 if along == "y" else 0.0)
        ccx, ccy = cx - (h / 2 if along == "x" else 0.0), cy - (h / 2 if along == "y" else 0.0)
        # a segment from X to X+h is a box of half length h/2 centred at X+h/2: shift the box back
        i0 = np.searchsorted(xs, ccx - ex - r - 1e-9)
        i1 = np.searchsorted(xs, ccx + ex + r + 1e-9, side="right")
        j0 = np.searchsorted(ys, ccy - ey - r - 1e-9)
        j1 = np.searchsorted(ys, ccy + ey + r + 1e-9, side="right")
        if i0 >= i1 or j0 >= j1:
            continue
        dx = np.maximum(np.abs(X[i0:i1] - ccx) - ex, 0.0)
        dy = np.maximum(np.abs(Y[:, j0:j1] - ccy) - ey, 0.0)
        ok[i0:i1, j0:j1] &= np.hypot(dx, dy) >= r - EPS
    return ok


def _axis_clear_box(xs, ys, bhx, bhy, boxes, along: Optional[str] = None, h: float = 0.0):
    """Mask over xs x ys: a box of half sizes (bhx, bhy) centred there (or swept by ``h`` along
    x or y) does not overlap any of ``boxes`` by more than EPS."""
    ok = np.ones((len(xs), len(ys)), dtype=bool)
    ex0 = bhx + (h / 2 if along == "x" else 0.0)
    ey0 = bhy + (h / 2 if along == "y" else 0.0)
    for cx, cy, hx, hy in boxes:
        ccx, ccy = cx - (h / 2 if along == "x" else 0.0), cy - (h / 2 if along == "y" else 0.0)
        ex, ey = ex0 + hx - EPS, ey0 + hy - EPS
        i0 = np.searchsorted(xs, ccx - ex, side="right")
        i1 = np.searchsorted(xs, ccx + ex)
        j0 = np.searchsorted(ys, ccy - ey, side="right")
        j1 = np.searchsorted(ys, ccy + ey)
        if i0 >= i1 or j0 >= j1:
            continue
        ok[i0:i1, j0:j1] = False
    return ok


# ----------------------------------------------------------------------------- the world


@dataclasses.dataclass
class Move:
    """One scramble carry: walk to the contact, grasp, carry rigidly, release."""

    body: str
    walk: list            # agent points, from where it stood to the contact
    carry: list           # agent points while carrying, from the contact to the release
    offset: tuple         # object centre minus agent centre during the carry
    start: tuple          # object centre before
    end: tuple            # object centre after


class World:
    def __init__(self, bounds: tuple[float, float, float, float], radius: float, h: float,
                 anchor: tuple[float, float], walls: list[tuple], movables: dict[str, tuple],
                 goal_object: str, agent: tuple[float, float]):
        self.bounds = tuple(float(v) for v in bounds)
        self.r = float(radius)
        self.h = float(h)
        self.walls = np.array([tuple(map(float, w)) for w in walls], dtype=float).reshape(-1, 4)
        self.ids = list(movables)
        self.mov = np.array([tuple(map(float, movables[i])) for i in self.ids], dtype=float).reshape(-1, 4)
        self.goal_object = goal_object
        self.agent = (float(agent[0]), float(agent[1]))
        x_min, x_max, y_min, y_max = self.bounds
        ax, ay = anchor
        i0 = math.ceil((x_min + self.r - ax) / h - 1e-9)
        i1 = math.floor((x_max - self.r - ax) / h + 1e-9)
        j0 = math.ceil((y_min + self.r - ay) / h - 1e-9)
        j1 = math.floor((y_max - self.r - ay) / h + 1e-9)
        self.lat = Lattice(ax + i0 * h, ay + j0 * h, h, i1 - i0 + 1, j1 - j0 + 1)
        xs, ys = self.lat.xs, self.lat.ys
        self._wall_masks = (_axis_clear_disc(xs, ys, self.r, self.walls),
                            _axis_clear_disc(xs[:-1], ys, self.r, self.walls, "x", h)
                            if len(xs) > 1 else np.zeros((0, len(ys)), bool),
                            _axis_clear_disc(xs, ys[:-1], self.r, self.walls, "y", h)
                            if len(ys) > 1 else np.zeros((len(xs), 0), bool))
        self.moves: list[Move] = []

    # -- state
    def index(self, body: str) -> int:
        return self.ids.index(body)

    def box(self, body: str) -> tuple:
        return tuple(self.mov[self.index(body)])

    def statics(self, exclude: Optional[str] = None) -> np.ndarray:
        """Walls and every movable box but ``exclude``."""
        mov = self.mov if exclude is None else np.delete(self.mov, self.index(exclude), axis=0)
        return np.vstack([self.walls, mov])

    # -- exact tests of single placements and segments
    def agent_ok(self, p, exclude: Optional[str] = None) -> bool:
        x_min, x_max, y_min, y_max = self.bounds
        r = self.r
        if not (x_min + r - EPS <= p[0] <= x_max - r + EPS and y_min + r - EPS <= p[1] <= y_max - r + EPS):
            return False
        b = near(self.statics(exclude), p[0], p[0], p[1], p[1], r)
        return bool(np.all(point_box_dist(p[0], p[1], b) >= r - EPS))

    def segment_ok(self, p0, p1, statics: Optional[np.ndarray] = None) -> bool:
        if not (self.agent_ok(p0) and self.agent_ok(p1)):
            return False
        s = self.statics() if statics is None else statics
        b = near(s, min(p0[0], p1[0]), max(p0[0], p1[0]), min(p0[1], p1[1]), max(p0[1], p1[1]), self.r)
        return bool(np.all(segment_box_dist(p0, p1, b) >= self.r - EPS))

    # -- the walk lattice
    def walk_masks(self):
        xs, ys = self.lat.xs, self.lat.ys
        n, he, ve = self._wall_masks
        mov = self.mov
        return (n & _axis_clear_disc(xs, ys, self.r, mov),
                he & (_axis_clear_disc(xs[:-1], ys, self.r, mov, "x", self.h) if len(xs) > 1 else he),
                ve & (_axis_clear_disc(xs, ys[:-1], self.r, mov, "y", self.h) if len(ys) > 1 else ve))

    def connect(self, q, node_mask) -> Optional[tuple[int, list]]:
        """A lattice node joined to the point ``q`` by an exactly checked connector: (node, points
        from q to the node)."""
        lat = self.lat
        fi = (q[0] - lat.x0) / lat.h
        fj = (q[1] - lat.y0) / lat.h
        cands = []
        for i in range(math.floor(fi) - 1, math.floor(fi) + 3):
            for j in range(math.floor(fj) - 1, math.floor(fj) + 3):
                if 0 <= i < lat.nx and 0 <= j < lat.ny and node_mask[i, j]:
                    x, y = lat.x0 + i * lat.h, lat.y0 + j * lat.h
                    cands.append((math.hypot(x - q[0], y - q[1]), i, j, x, y))
        cands.sort()
        s = self.statics()
        s = near(s, q[0], q[0], q[1], q[1], 3 * lat.h + self.r)
        for d, i, j, x, y in cands:
            k = i * lat.ny + j
            if d < 1e-9:
                return k, [tuple(q)]
            for pts in ([q, (x, y)], [q, (x, q[1]), (x, y)], [q, (q[0], y), (x, y)]):
                if all(self.segment_ok(a, b, s) for a, b in zip(pts[:-1], pts[1:])):
                    return k, [tuple(p) for p in pts]
        return None

    # -- carries
    def carry_window(self, body: str, q, reach: float):
        """Displacements (multiples of h within ``reach``) the agent at ``q`` holding ``body``
        can carry it to: (offsets D, hop distances over the window, predecessors, start index)."""
        cx, cy, bhx, bhy = self.box(body)
        h, r = self.h, self.r
        m = max(1, int(math.ceil(reach / h)))
        D = h * np.arange(-m, m + 1)
        x_min, x_max, y_min, y_max = self.bounds
        ext = reach + max(bhx, bhy) + r + abs(q[0] - cx) + abs(q[1] - cy) + h
        s = near(self.statics(body), cx - ext, cx + ext, cy - ext, cy + ext, 0.0)
        # agent disc at q + D, box at c + D, each with its edges
        ax_, ay_ = q[0] + D, q[1] + D
        bx_, by_ = cx + D, cy + D

        def inside(xs, ys, ex, ey):
            okx = (xs - ex >= x_min - EPS) & (xs + ex <= x_max + EPS)
            oky = (ys - ey >= y_min - EPS) & (ys + ey <= y_max + EPS)
            return okx[:, None] & oky[None, :]

        node = (_axis_clear_disc(ax_, ay_, r, s) & _axis_clear_box(bx_, by_, bhx, bhy, s)
                & inside(ax_, ay_, r, r) & inside(bx_, by_, bhx, bhy))
        hedge = (_axis_clear_disc(ax_[:-1], ay_, r, s, "x", h) & _axis_clear_box(bx_[:-1], by_, bhx, bhy, s, "x", h))
        vedge = (_axis_clear_disc(ax_, ay_[:-1], r, s, "y", h) & _axis_clear_box(bx_, by_[:-1], bhx, bhy, s, "y", h))
        n = len(D)
        start = m * n + m
        if not node[m, m]:
            return D, None, None, start
        dist, pred = bfs(node, hedge, vedge, start)
        return D, dist, pred, start

    def contacts(self, body: str) -> list[tuple[float, float]]:
        """Agent positions touching a face of ``body``: the face centre and every lattice line
        across the face (so the agent keeps to zero-slack corridor centre lines)."""
        cx, cy, hx, hy = self.box(body)
        lat, r = self.lat, self.r
        out = []
        for axis in (0, 1):
            c_t, half_t = (cy, hy) if axis == 0 else (cx, hx)
            t0 = lat.y0 if axis == 0 else lat.x0
            ts = {round(c_t, 12)}
            k0 = math.ceil((c_t - half_t - t0) / lat.h - 1e-9)
            k1 = math.floor((c_t + half_t - t0) / lat.h + 1e-9)
            for k in range(k0, k1 + 1):
                ts.add(round(t0 + k * lat.h, 12))
            for sign in (-1.0, 1.0):
                for t in sorted(ts):
                    t = min(max(t, c_t - half_t), c_t + half_t)
                    if axis == 0:
                        out.append((cx + sign * (hx + r), t))
                    else:
                        out.append((t, cy + sign * (hy + r)))
        return [p for p in out if self.agent_ok(p)]

    def walk_to(self, dist, pred, start_conn, target_conn) -> list:
        s_node, s_pts = start_conn
        t_node, t_pts = target_conn
        lat = chain(pred, s_node, t_node)
        pts = list(s_pts) + [self.lat.point(k) for k in lat] + list(reversed(t_pts))
        return simplify(pts)

    def apply(self, move: Move) -> None:
        i = self.index(move.body)
        self.mov[i, 0], self.mov[i, 1] = move.end
        self.agent = tuple(move.carry[-1]) if move.carry else tuple(move.walk[-1])
        self.moves.append(move)

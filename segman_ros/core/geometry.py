"""Planar geometry of discs and oriented boxes (analytic, numpy only).

Boxes are ``(cx, cy, yaw, sx, sy)``: centre, heading in radians, full side lengths.
Signed distances are negative inside (penetration depth).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

BoxTuple = tuple[float, float, float, float, float]


def point_box_signed_distance(px: float, py: float, box: BoxTuple) -> float:
    """Signed distance from a point to an oriented box."""
    cx, cy, yaw, sx, sy = box
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - cx, py - cy
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    qx, qy = abs(lx) - sx / 2.0, abs(ly) - sy / 2.0
    outside = math.hypot(max(qx, 0.0), max(qy, 0.0))
    inside = min(max(qx, qy), 0.0)
    return outside + inside


def disc_box_signed_distance(px: float, py: float, radius: float, box: BoxTuple) -> float:
    """Signed distance between a disc and an oriented box."""
    return point_box_signed_distance(px, py, box) - radius


def box_corners(box: BoxTuple) -> np.ndarray:
    """The four corners of a box, counter-clockwise, shape (4, 2)."""
    cx, cy, yaw, sx, sy = box
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[sx, sy], [-sx, sy], [-sx, -sy], [sx, -sy]]) / 2.0
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([cx, cy])


def boxes_overlap(a: BoxTuple, b: BoxTuple, tolerance: float = 1e-9) -> bool:
    """True when two oriented boxes share interior area (separating axis test).

    Boxes that only touch (overlap depth below ``tolerance``) do not count.
    """
    ca, cb = box_corners(a), box_corners(b)
    for yaw in (a[2], b[2]):
        for axis in ((math.cos(yaw), math.sin(yaw)), (-math.sin(yaw), math.cos(yaw))):
            pa, pb = ca @ axis, cb @ axis
            if min(pa.max(), pb.max()) - max(pa.min(), pb.min()) <= tolerance:
                return False
    return True


def box_inside_rect(box: BoxTuple, x_min: float, x_max: float, y_min: float, y_max: float,
                    tolerance: float = 1e-9) -> bool:
    """True when every corner of ``box`` lies in the axis-aligned rectangle."""
    corners = box_corners(box)
    return bool(
        corners[:, 0].min() >= x_min - tolerance and corners[:, 0].max() <= x_max + tolerance
        and corners[:, 1].min() >= y_min - tolerance and corners[:, 1].max() <= y_max + tolerance
    )


# ----------------------------------------------------------------------------- box vs box

def box_box_signed_distance(a: BoxTuple, b: BoxTuple) -> float:
    """Signed distance between two oriented boxes.

    Apart: the closest vertex-edge distance (exact for convex polygons). Overlapping: minus the
    smallest overlap over the four face normals, which for 2-D convex polygons is exactly the
    minimum translation that separates them.
    """
    ca, cb = box_corners(a), box_corners(b)
    overlap = math.inf
    for yaw in (a[2], b[2]):
        for axis in ((math.cos(yaw), math.sin(yaw)), (-math.sin(yaw), math.cos(yaw))):
            pa, pb = ca @ axis, cb @ axis
            # The shorter way out along this axis (not the overlap length: one box may hold the other).
            overlap = min(overlap, pa.max() - pb.min(), pb.max() - pa.min())
    if overlap > 0.0:
        return -overlap
    best = math.inf
    for corners, box in ((ca, b), (cb, a)):
        for x, y in corners:
            best = min(best, point_box_signed_distance(float(x), float(y), box))
    return best


def body_signed_distance(boxes_a: list[BoxTuple], boxes_b: list[BoxTuple]) -> float:
    """Signed distance between two composite bodies (unions of boxes): the minimum over part pairs."""
    return min(box_box_signed_distance(a, b) for a in boxes_a for b in boxes_b)


def disc_body_signed_distance(px: float, py: float, radius: float, boxes: list[BoxTuple]) -> float:
    return min(disc_box_signed_distance(px, py, radius, b) for b in boxes)


# ----------------------------------------------------------------------------- batches

def box_array(boxes) -> np.ndarray:
    """Boxes as an ``(M, 5)`` float array (cx, cy, yaw, sx, sy)."""
    return np.asarray(list(boxes), dtype=float).reshape(-1, 5)


def points_boxes_signed_distance(points, boxes) -> np.ndarray:
    """Signed distances of ``(N, 2)`` points to ``(M, 5)`` boxes, shape ``(N, M)``."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    b = box_array(boxes)
    c, s = np.cos(b[:, 2]), np.sin(b[:, 2])
    dx = p[:, 0:1] - b[:, 0]
    dy = p[:, 1:2] - b[:, 1]
    qx = np.abs(c * dx + s * dy) - b[:, 3] / 2.0
    qy = np.abs(-s * dx + c * dy) - b[:, 4] / 2.0
    outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
    return outside + np.minimum(np.maximum(qx, qy), 0.0)


def discs_clearance(points, radius: float, boxes) -> np.ndarray:
    """Smallest signed distance of a disc at each of ``(N, 2)`` points to any box, shape ``(N,)``."""
    b = box_array(boxes)
    if len(b) == 0:
        return np.full(len(np.asarray(points).reshape(-1, 2)), math.inf)
    return points_boxes_signed_distance(points, b).min(axis=1) - radius


def central_difference(f, points, h: float) -> np.ndarray:
    """Central differences ``f(p + h e_i) - f(p - h e_i)`` of ``f`` (points (N, 2) -> values (N,))
    at ``points``, shape (N, 2) (not divided by 2h: callers normalise)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack([f(p + [h, 0.0]) - f(p - [h, 0.0]), f(p + [0.0, h]) - f(p - [0.0, h])])


def unit_gradient(f, points, h: float) -> np.ndarray:
    """Unit gradients of ``f`` by central differences of step ``h``; (1, 0) where the difference
    vanishes. Shape (N, 2)."""
    g = central_difference(f, points, h)
    n = np.hypot(*g.T)[:, None]
    return np.where(n > 0, g / np.where(n > 0, n, 1.0), [1.0, 0.0])


def outward_normals(boxes, points, one_by_one: bool = False) -> np.ndarray:
    """Unit outward normals of a body (union of ``boxes``) at points outside it, shape (N, 2):
    the gradient of its signed distance. ``one_by_one`` evaluates the distance point by point
    (``point_box_signed_distance``), which differs from the batched one in the last bit for some
    points; phase I's single-point uses keep it so that plans stay bit-identical."""
    if one_by_one:
        def f(q):
            return np.array([min(point_box_signed_distance(x, y, b) for b in boxes) for x, y in q])
    else:
        def f(q):
            return points_boxes_signed_distance(q, boxes).min(axis=1)
    return unit_gradient(f, points, 1e-6)


def densify(path, step: float) -> np.ndarray:
    """The polyline ``path`` with points inserted so that no gap exceeds ``step``."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(path) < 2:
        return path.copy()
    # All legs at once: leg i gets n_i points a_i + (k / n_i)(b_i - a_i), k = 1..n_i (the
    # arithmetic of a loop over the legs, element by element, so the points are its points).
    a, d = path[:-1], path[1:] - path[:-1]
    if len(d) == 1:   # one leg (the commonest call): no index arrays
        n = max(1, int(math.ceil(float(np.hypot(d[0, 0], d[0, 1])) / step)))
        out = np.empty((n + 1, 2))
        out[0] = path[0]
        out[1:] = a + (np.arange(1, n + 1)[:, None] / n) * d
        return out
    n = np.maximum(1, np.ceil(np.hypot(d[:, 0], d[:, 1]) / step)).astype(np.int64)
    leg = np.repeat(np.arange(len(n)), n)
    k = np.arange(1, len(leg) + 1) - np.repeat(np.cumsum(n) - n, n)
    f = (k / n[leg])[:, None]
    return np.vstack([path[:1], a[leg] + f * d[leg]])


def grown_boundary_points(boxes: list[BoxTuple], radius: float, spacing: float) -> np.ndarray:
    """Points every ``spacing`` on the boundary of the union of ``boxes`` grown by ``radius``:
    the centres of discs of that radius touching the body from outside."""
    pts = []
    for cx, cy, yaw, sx, sy in boxes:
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s], [s, c]])
        hx, hy = sx / 2.0, sy / 2.0
        local = []
        # Faces (pushed out by the radius), then the corner arcs.
        for (x0, y0), (x1, y1), (nx, ny) in ((((hx, -hy), (hx, hy), (1, 0))), (((hx, hy), (-hx, hy), (0, 1))),
                                             (((-hx, hy), (-hx, -hy), (-1, 0))), (((-hx, -hy), (hx, -hy), (0, -1)))):
            n = max(1, int(math.ceil(math.hypot(x1 - x0, y1 - y0) / spacing)))
            f = (np.arange(n) + 0.5) / n
            local.append(np.column_stack([x0 + f * (x1 - x0) + radius * nx, y0 + f * (y1 - y0) + radius * ny]))
        for (px, py), a0 in (((hx, hy), 0.0), ((-hx, hy), 0.5 * math.pi), ((-hx, -hy), math.pi),
                             ((hx, -hy), 1.5 * math.pi)):
            n = max(1, int(math.ceil(0.5 * math.pi * radius / spacing)))
            a = a0 + (np.arange(n + 1) / n) * 0.5 * math.pi
            local.append(np.column_stack([px + radius * np.cos(a), py + radius * np.sin(a)]))
        pts.append(np.vstack(local) @ rot.T + np.array([cx, cy]))
    out = np.vstack(pts)
    if len(boxes) > 1:  # drop points inside another part's grown region
        d = points_boxes_signed_distance(out, boxes).min(axis=1) - radius
        out = out[d >= -1e-9]
    return out


# ----------------------------------------------------------------------------- configuration space
#
# A translating body (the agent disc, or an object that keeps its yaw) is a Footprint: boxes and
# discs fixed relative to a reference point. Against a fixed box, each part gives one obstacle in
# the reference point's plane, a "C-rectangle" with a rounding radius:
#   disc part (offset d, radius r) vs box B:  B shifted by -d, radius r (exact);
#   box part P (offset d) vs box B:           B shifted by -d and grown by P's extent along B's
#                                             axes, radius 0 (exact when P and B are aligned up to
#                                             90 degrees, a conservative superset otherwise).
# clearance(p) = min_i (signed distance from p to rect_i - radius_i) is then the footprint's signed
# distance to the obstacles (exactly so for every scene in config/scenes, which are axis-aligned).

@dataclasses.dataclass(frozen=True)
class Footprint:
    """A translating body: ``boxes`` (offset x, offset y, yaw, sx, sy) and ``discs`` (x, y, r)."""

    boxes: tuple[BoxTuple, ...] = ()
    discs: tuple[tuple[float, float, float], ...] = ()

    @staticmethod
    def disc(radius: float) -> "Footprint":
        return Footprint(discs=((0.0, 0.0, float(radius)),))

    @staticmethod
    def of_boxes(world_boxes: list[BoxTuple], x: float, y: float) -> "Footprint":
        """The footprint of boxes given in the world, relative to the reference point (x, y)."""
        return Footprint(boxes=tuple((b[0] - x, b[1] - y, b[2], b[3], b[4]) for b in world_boxes))

    def extents(self) -> tuple[float, float, float, float]:
        """(min x, max x, min y, max y) of the footprint relative to its reference point."""
        xs, ys = [], []
        for b in self.boxes:
            corners = box_corners(b)
            xs += [corners[:, 0].min(), corners[:, 0].max()]
            ys += [corners[:, 1].min(), corners[:, 1].max()]
        for x, y, r in self.discs:
            xs += [x - r, x + r]
            ys += [y - r, y + r]
        return float(min(xs)), float(max(xs)), float(min(ys)), float(max(ys))

    def world_boxes(self, x: float, y: float) -> list[BoxTuple]:
        return [(x + b[0], y + b[1], b[2], b[3], b[4]) for b in self.boxes]


def c_space_rects(footprint: Footprint, obstacles) -> tuple[np.ndarray, np.ndarray]:
    """C-rectangles ``(K, 5)`` (cx, cy, yaw, sx, sy) and radii ``(K,)`` of a footprint vs boxes."""
    rects, radii = [], []
    for ob in obstacles:
        cx, cy, yaw, sx, sy = ob
        for x, y, r in footprint.discs:
            rects.append((cx - x, cy - y, yaw, sx, sy))
            radii.append(r)
        for px, py, pyaw, psx, psy in footprint.boxes:
            rel = pyaw - yaw  # the part's heading in the obstacle's frame
            ex = abs(math.cos(rel)) * psx + abs(math.sin(rel)) * psy
            ey = abs(math.sin(rel)) * psx + abs(math.cos(rel)) * psy
            rects.append((cx - px, cy - py, yaw, sx + ex, sy + ey))
            radii.append(0.0)
    return np.asarray(rects, dtype=float).reshape(-1, 5), np.asarray(radii, dtype=float)


INDEX_MIN = 40       # boxes beyond which a field's scalar query uses its bucket index (the 15 tasks' fields stay below)
INDEX_BUCKET = 1.0   # m: bucket side of that index
INDEX_FAR = 1.0      # m: queries are then exact below this clearance (a lower bound beyond)
PAIRED_CHUNK = 1 << 18   # (point, box) pairs per pass of a bucketed batch query


def _rounded_box_distance(qx: np.ndarray, qy: np.ndarray, r: np.ndarray, axis: Optional[int] = 0) -> np.ndarray:
    """Signed distances of points to boxes rounded by ``r``, from the points' (|local x| - half
    width, |local y| - half height), the smallest over ``axis`` (None: all of them; overwrites
    ``qx`` and ``qy``). The scalar query's arithmetic, step for step."""
    inside = np.maximum(qx, qy)
    np.minimum(inside, 0.0, out=inside)
    np.maximum(qx, 0.0, out=qx)
    np.maximum(qy, 0.0, out=qy)
    qx *= qx
    qy *= qy
    qx += qy
    np.sqrt(qx, out=qx)     # (sqrt of the sum, as the scalar query: np.hypot is 3x slower)
    qx += inside
    qx -= r
    return qx if axis is None else qx.min(axis=axis)


class ClearanceField:
    """Signed clearance of a translating footprint at reference points, against fixed boxes.

    ``region`` is the rectangle the reference point must stay in (the bounds shrunk by the
    footprint's extents); leaving it counts as negative clearance.
    """

    def __init__(self, rects: np.ndarray, radii: np.ndarray,
                 region: tuple[float, float, float, float] | None = None):
        self.rects = np.asarray(rects, dtype=float).reshape(-1, 5)
        self.radii = np.asarray(radii, dtype=float).reshape(-1)
        self.region = region
        # Plain-Python tuples for the scalar query: axis-aligned ones skip the rotation.
        shapes, aligned_flags = [], []
        for (cx, cy, yaw, sx, sy), r in zip(self.rects.tolist(), self.radii.tolist()):
            if abs(math.sin(yaw)) < 1e-12 or abs(math.cos(yaw)) < 1e-12:
                hx, hy = (sx / 2, sy / 2) if abs(math.sin(yaw)) < 1e-12 else (sy / 2, sx / 2)
                shapes.append((cx, cy, hx, hy, r))
                aligned_flags.append(True)
            else:
                shapes.append((cx, cy, math.cos(yaw), math.sin(yaw), sx / 2, sy / 2, r))
                aligned_flags.append(False)
        self._aligned = [t for t, a in zip(shapes, aligned_flags) if a]
        self._rotated = [t for t, a in zip(shapes, aligned_flags) if not a]
        # The same shapes as columns for the batch query (boxes along the first axis, so that
        # the minimum over boxes is an element-wise reduction).
        self._aligned_cols = np.array(self._aligned, dtype=float).reshape(-1, 5).T[:, :, None]
        self._rotated_cols = np.array(self._rotated, dtype=float).reshape(-1, 7).T[:, :, None]
        # Every shape as (cx, cy, cos, sin, hx, hy, r), axis-aligned ones turned by exactly 0
        # (cos 1, sin 0: the same arithmetic as without a turn), for the bucketed query.
        self._paired = np.array([t if len(t) == 7 else (t[0], t[1], 1.0, 0.0, t[2], t[3], t[4]) for t in shapes],
                                dtype=float).reshape(-1, 7)
        # Many boxes (a warehouse): each query looks only at the boxes within INDEX_FAR of it,
        # found in buckets of INDEX_BUCKET m; the value is then exact below INDEX_FAR and a lower
        # bound of at least INDEX_FAR beyond (every user compares with thresholds far below it).
        # A bucket's boxes are listed the first time a query falls in it: fields are built per
        # configuration, with hundreds of boxes, and most are asked about a few places only.
        self._buckets: Optional[dict] = None
        self._bucket_rows: dict = {}
        if len(self.rects) > INDEX_MIN:
            self._buckets = {}
            self._shapes, self._shape_aligned = shapes, aligned_flags
            spans = []
            for (cx, cy, yaw, sx, sy), r in zip(self.rects.tolist(), self.radii.tolist()):
                c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
                hx, hy = (c * sx + s * sy) / 2, (s * sx + c * sy) / 2
                g = INDEX_FAR + r
                spans.append((math.floor((cx - hx - g) / INDEX_BUCKET), math.floor((cx + hx + g) / INDEX_BUCKET),
                              math.floor((cy - hy - g) / INDEX_BUCKET), math.floor((cy + hy + g) / INDEX_BUCKET)))
            self._spans = np.array(spans, dtype=np.int64)

    def _bucket(self, key: tuple[int, int]) -> tuple:
        """The (aligned, rotated) shape tuples of bucket ``key`` (listed on first use)."""
        found = self._buckets.get(key)
        if found is None:
            bi, bj = key
            sp = self._spans
            ks = np.flatnonzero((sp[:, 0] <= bi) & (sp[:, 1] >= bi) & (sp[:, 2] <= bj) & (sp[:, 3] >= bj))
            self._bucket_rows[key] = ks
            shapes, aligned = self._shapes, self._shape_aligned
            found = ([shapes[k] for k in ks.tolist() if aligned[k]],
                     [shapes[k] for k in ks.tolist() if not aligned[k]])
            self._buckets[key] = found
        return found

    @classmethod
    def build(cls, footprint: Footprint, obstacles, bounds=None) -> "ClearanceField":
        rects, radii = c_space_rects(footprint, obstacles)
        region = None
        if bounds is not None:
            x0, x1, y0, y1 = footprint.extents()
            region = (bounds.x_min - x0, bounds.x_max - x1, bounds.y_min - y0, bounds.y_max - y1)
        return cls(rects, radii, region)

    def with_obstacles(self, footprint: Footprint, obstacles) -> "ClearanceField":
        """This field plus more fixed boxes."""
        rects, radii = c_space_rects(footprint, obstacles)
        return ClearanceField(np.vstack([self.rects, rects]), np.concatenate([self.radii, radii]),
                              self.region)

    def clearance(self, x: float, y: float) -> float:
        """The clearance at one point (plain Python: the fastest single query)."""
        best = math.inf
        if self.region is not None:
            x0, x1, y0, y1 = self.region
            best = min(x - x0, x1 - x, y - y0, y1 - y)
        aligned, rotated = self._aligned, self._rotated
        if self._buckets is not None:
            best = min(best, INDEX_FAR)
            key = (math.floor(x / INDEX_BUCKET), math.floor(y / INDEX_BUCKET))
            aligned, rotated = self._buckets.get(key) or self._bucket(key)
        for cx, cy, hx, hy, r in aligned:
            qx = abs(x - cx) - hx
            qy = abs(y - cy) - hy
            if qx > 0.0:
                d = math.sqrt(qx * qx + qy * qy) if qy > 0.0 else qx
            else:
                d = qy if qy > 0.0 else max(qx, qy)
            d -= r
            if d < best:
                best = d
        for cx, cy, c, s, hx, hy, r in rotated:
            dx, dy = x - cx, y - cy
            qx = abs(c * dx + s * dy) - hx
            qy = abs(-s * dx + c * dy) - hy
            if qx > 0.0:
                d = math.sqrt(qx * qx + qy * qy) if qy > 0.0 else qx
            else:
                d = qy if qy > 0.0 else max(qx, qy)
            d -= r
            if d < best:
                best = d
        return best

    def clearance_batch(self, points) -> np.ndarray:
        """Clearances at ``(N, 2)`` points, shape ``(N,)`` (one numpy pass)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        best = np.full(len(p), math.inf)
        if self._buckets is not None and len(p):
            # By bucket: each point against the boxes within INDEX_FAR of it (see __init__).
            best[:] = INDEX_FAR
            keys = np.floor(p / INDEX_BUCKET).astype(np.int64)
            # Points grouped by bucket through one flat key (np.unique over rows sorts slowly).
            flat = (keys[:, 0] - keys[:, 0].min()) * (int(keys[:, 1].max() - keys[:, 1].min()) + 1) \
                + (keys[:, 1] - keys[:, 1].min())
            order = np.argsort(flat, kind="stable")
            cuts = np.flatnonzero(np.r_[True, flat[order][1:] != flat[order][:-1], True])
            rows = []
            for u in range(len(cuts) - 1):
                key = tuple(keys[order[cuts[u]]].tolist())
                if key not in self._bucket_rows:
                    self._bucket(key)
                rows.append(self._bucket_rows[key])
            width = max(len(r) for r in rows)
            if width:
                # Each point against its bucket's boxes, padded to the fullest bucket: one pass
                # for all buckets (a route across a hall crosses dozens of them).
                table = np.full((len(rows), width), -1, dtype=np.int64)
                for u, r in enumerate(rows):
                    table[u, :len(r)] = r
                group = np.empty(len(p), dtype=np.int64)
                group[order] = np.repeat(np.arange(len(rows)), np.diff(cuts))
                chunk = max(1, PAIRED_CHUNK // width)   # bounds the (points, boxes) temporaries
                for a in range(0, len(p), chunk):
                    ks = table[group[a:a + chunk]]
                    cx, cy, c, s, hx, hy, r = np.moveaxis(self._paired[np.maximum(ks, 0)], -1, 0)
                    dx, dy = p[a:a + chunk, 0:1] - cx, p[a:a + chunk, 1:2] - cy
                    d = _rounded_box_distance(np.abs(c * dx + s * dy) - hx, np.abs(-s * dx + c * dy) - hy, r, None)
                    d[ks < 0] = math.inf
                    best[a:a + chunk] = np.minimum(best[a:a + chunk], d.min(axis=1))
        elif len(self.rects):
            chunk = max(1, PAIRED_CHUNK // len(self.rects))
            best = np.concatenate([self._dense_clearance(p[a:a + chunk]) for a in range(0, len(p), chunk)]) \
                if len(p) > chunk else self._dense_clearance(p)
        if self.region is not None:
            x0, x1, y0, y1 = self.region
            best = np.minimum(best, np.minimum.reduce(
                [p[:, 0] - x0, x1 - p[:, 0], p[:, 1] - y0, y1 - p[:, 1]]))
        return best

    def _dense_clearance(self, p: np.ndarray) -> np.ndarray:
        """``clearance`` at each of ``(N, 2)`` points against every box, as numpy passes over
        (boxes, points) arrays: the scalar query's arithmetic, so the values are its values."""
        px, py = p[:, 0], p[:, 1]
        best = np.full(len(p), math.inf)
        cols = self._aligned_cols
        if cols.shape[1]:
            cx, cy, hx, hy, r = cols
            best = np.minimum(best, _rounded_box_distance(np.abs(px - cx) - hx, np.abs(py - cy) - hy, r))
        cols = self._rotated_cols
        if cols.shape[1]:
            cx, cy, c, s, hx, hy, r = cols
            dx, dy = px - cx, py - cy
            best = np.minimum(best, _rounded_box_distance(np.abs(c * dx + s * dy) - hx,
                                                          np.abs(-s * dx + c * dy) - hy, r))
        return best

    def path_clearance(self, path, step: float) -> float:
        """Smallest clearance along a polyline sampled every ``step`` (plus ``step / 2`` slack
        would bound the continuous minimum, since clearance changes at most 1:1 with position)."""
        pts = densify(path, step)
        return float(self.clearance_batch(pts).min()) if len(pts) else math.inf


GRID_CAP = 0.5  # m: clearance grids store min(clearance, GRID_CAP)


TILE = 64  # nodes per side of one tile of a GridClearance


class GridClearance:
    """A clearance grid with an exact fallback, for fast validity checks.

    The grid value at the nearest node is within ``cell / sqrt(2)`` of the true clearance
    (1-Lipschitz), so a query decides from the grid alone unless it falls in that band; only then
    is the exact field consulted. Decisions therefore equal the exact ones.

    The nodes span the rectangle given, but the values are made on demand, in tiles of
    ``TILE x TILE`` nodes the first time a query falls in them (``block`` makes any window of
    nodes directly), so the memory and time grow with the area the queries visit, not with the
    rectangle (a +-100 m hall at 1 cm would be 1.6 GB of nodes). Every node's value is
    ``min(GRID_CAP, clearance)`` computed node by node, so a tile, a block and the whole grid
    agree exactly where they overlap.
    """

    def __init__(self, field: ClearanceField, x_min: float, x_max: float, y_min: float,
                 y_max: float, cell: float):
        self.field = field
        self.cell = float(cell)
        self.x0, self.y0 = float(x_min), float(y_min)
        self.nx = int(math.ceil((x_max - x_min) / cell)) + 1
        self.ny = int(math.ceil((y_max - y_min) / cell)) + 1
        # Per C-rectangle: the node window it can affect (a box touches only the nodes within
        # GRID_CAP of it), as arrays for picking the rectangles of a block quickly.
        rows = []
        for (cx, cy, yaw, sx, sy), r in zip(field.rects.tolist(), field.radii.tolist()):
            c, s = math.cos(yaw), math.sin(yaw)
            axis = abs(s) < 1e-12 or abs(c) < 1e-12
            if axis:
                hx, hy = (sx / 2, sy / 2) if abs(s) < 1e-12 else (sy / 2, sx / 2)
            else:
                hx = hy = math.hypot(sx, sy) / 2
            rows.append((cx, cy, yaw, sx, sy, r, hx, hy, axis))
        self._rects = rows
        if rows:
            arr = np.array([(cx - hx - r - GRID_CAP, cx + hx + r + GRID_CAP,
                             cy - hy - r - GRID_CAP, cy + hy + r + GRID_CAP)
                            for cx, cy, _, _, _, r, hx, hy, _ in rows])
        else:
            arr = np.zeros((0, 4))
        self._reach = arr
        self._tiles: dict[int, memoryview] = {}
        self._tile_arrays: dict[int, np.ndarray] = {}
        self._tiles_y = (self.ny + TILE - 1) // TILE
        self.band = self.cell * math.sqrt(0.5) + 1e-12
        self.grid_hits = 0
        self.exact_calls = 0

    # ------------------------------------------------------------------ values
    def block(self, i0: int, i1: int, j0: int, j1: int) -> np.ndarray:
        """The values of nodes ``[i0, i1) x [j0, j1)`` (any window, also beyond the grid's
        nodes), shape ``(i1 - i0, j1 - j0)``: ``min(clearance, GRID_CAP)``."""
        xs = self.x0 + np.arange(i0, i1) * self.cell
        ys = self.y0 + np.arange(j0, j1) * self.cell
        values = np.full((len(xs), len(ys)), GRID_CAP)
        if len(xs) == 0 or len(ys) == 0:
            return values
        lo_x, hi_x, lo_y, hi_y = float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1])
        reach = self._reach
        near = np.flatnonzero((reach[:, 1] >= lo_x) & (reach[:, 0] <= hi_x)
                              & (reach[:, 3] >= lo_y) & (reach[:, 2] <= hi_y)) if len(reach) else ()
        for k in near:
            cx, cy, yaw, sx, sy, r, hx, hy, axis = self._rects[k]
            a0, a1 = np.searchsorted(xs, [cx - hx - r - GRID_CAP, cx + hx + r + GRID_CAP])
            b0, b1 = np.searchsorted(ys, [cy - hy - r - GRID_CAP, cy + hy + r + GRID_CAP])
            if a1 <= a0 or b1 <= b0:
                continue
            bx, by = xs[a0:a1], ys[b0:b1]
            if axis:
                # Axis-aligned: the per-axis terms are 1-D, only their combination is 2-D.
                qx = (np.abs(bx - cx) - hx)[:, None]
                qy = (np.abs(by - cy) - hy)[None, :]
                d = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0)) + np.minimum(np.maximum(qx, qy), 0.0)
            else:
                gx, gy = np.meshgrid(bx, by, indexing="ij")
                d = points_boxes_signed_distance(np.column_stack([gx.ravel(), gy.ravel()]),
                                                 [(cx, cy, yaw, sx, sy)]).reshape(len(bx), len(by))
            sub = values[a0:a1, b0:b1]
            np.minimum(sub, d - r, out=sub)
        if self.field.region is not None:
            x0, x1, y0, y1 = self.field.region
            np.minimum(values, np.minimum(xs - x0, x1 - xs)[:, None], out=values)
            np.minimum(values, np.minimum(ys - y0, y1 - ys)[None, :], out=values)
        return values

    @property
    def array(self) -> np.ndarray:
        """All ``(nx, ny)`` values at once (tests and small grids; large users take ``block``)."""
        return self.block(0, self.nx, 0, self.ny)

    @property
    def tiles_made(self) -> int:
        return len(self._tiles)

    def _tile(self, key: int) -> memoryview:
        ti, tj = divmod(key, self._tiles_y)
        values = np.ascontiguousarray(self.block(ti * TILE, (ti + 1) * TILE, tj * TILE, (tj + 1) * TILE))
        # Scalar lookups through a memoryview: Python floats at list speed.
        view = memoryview(values.reshape(-1))
        self._tiles[key] = view
        self._tile_arrays[key] = values
        return view

    def window(self, i0: int, i1: int, j0: int, j1: int) -> np.ndarray:
        """A new array of the values of nodes ``[i0, i1) x [j0, j1)`` inside the grid, copied
        from its tiles (made when missing and kept: reach maps ask for the same walls again)."""
        out = np.empty((i1 - i0, j1 - j0))
        for ti in range(i0 // TILE, (i1 - 1) // TILE + 1):
            for tj in range(j0 // TILE, (j1 - 1) // TILE + 1):
                key = ti * self._tiles_y + tj
                if key not in self._tile_arrays:
                    self._tile(key)
                tile = self._tile_arrays[key]
                a0, a1 = max(i0, ti * TILE), min(i1, (ti + 1) * TILE)
                b0, b1 = max(j0, tj * TILE), min(j1, (tj + 1) * TILE)
                out[a0 - i0:a1 - i0, b0 - j0:b1 - j0] = tile[a0 - ti * TILE:a1 - ti * TILE,
                                                             b0 - tj * TILE:b1 - tj * TILE]
        return out

    def lower_bound(self, x: float, y: float) -> float:
        """A lower bound of the clearance at (x, y) (exact outside the grid)."""
        i = math.floor((x - self.x0) / self.cell + 0.5)
        j = math.floor((y - self.y0) / self.cell + 0.5)
        if 0 <= i < self.nx and 0 <= j < self.ny:
            key = (i // TILE) * self._tiles_y + j // TILE
            tile = self._tiles.get(key)
            if tile is None:
                tile = self._tile(key)
            return tile[(i % TILE) * TILE + j % TILE] - self.band
        return self.field.clearance(x, y)

    def is_free(self, x: float, y: float, min_clearance: float) -> bool:
        i = math.floor((x - self.x0) / self.cell + 0.5)
        j = math.floor((y - self.y0) / self.cell + 0.5)
        if 0 <= i < self.nx and 0 <= j < self.ny:
            key = (i // TILE) * self._tiles_y + j // TILE
            tile = self._tiles.get(key)
            if tile is None:
                tile = self._tile(key)
            v = tile[(i % TILE) * TILE + j % TILE]
            if v - self.band >= min_clearance:
                return True
            if v + self.band < min_clearance and v < GRID_CAP:  # (a capped value says nothing)
                return False
        self.exact_calls += 1
        return self.field.clearance(x, y) >= min_clearance

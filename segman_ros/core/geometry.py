"""Planar geometry of discs and oriented boxes (analytic, numpy only).

Boxes are ``(cx, cy, yaw, sx, sy)``: centre, heading in radians, full side lengths.
Signed distances are negative inside (penetration depth).
"""
from __future__ import annotations

import math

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

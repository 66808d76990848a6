"""Planar geometry: signed distances against hand-computed values, batch queries against the
scalar ones, C-space clearance fields, the grid checker and python-fcl as a reference."""
import math

import numpy as np
import pytest

from segman_ros.core import geometry as g
from segman_ros.core.geometry import ClearanceField, Footprint, GridClearance
from segman_ros.core.scene import Bounds

SQ2 = math.sqrt(2.0)


@pytest.mark.parametrize("p,box,expected", [
    ((2.0, 0.0), (0, 0, 0, 2, 2), 1.0),                        # off a face
    ((2.0, 2.0), (0, 0, 0, 2, 2), SQ2),                        # off a corner
    ((0.5, 0.0), (0, 0, 0, 2, 2), -0.5),                       # inside, nearest face
    ((0.0, 0.0), (0, 0, 0, 2, 4), -1.0),                       # centre of a 2 x 4 box
    ((1.0 + SQ2, 0.0), (0, 0, math.pi / 4, 2, 2), 1.0),        # 45 deg: corner pointing at x
    ((2.0, 0.0), (0, 0, math.pi / 4, 2, 2), 2.0 - SQ2),        # same box, nearer
    ((0.0, 3.0), (0, 0, math.pi / 2, 4, 2), 1.0),              # 90 deg: 4 x 2 becomes 2 x 4
    ((5.0, 1.0), (3, 1, math.pi / 6, 2, 2), 1.0),              # along the rotated x axis: rotate (2,0)
])
def test_point_box_signed_distance(p, box, expected):
    if box[2] == math.pi / 6:  # the point (2, 0) in the box frame, rotated into the world
        c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
        p = (3 + 2 * c, 1 + 2 * s)
    assert g.point_box_signed_distance(*p, box) == pytest.approx(expected, abs=1e-12)


def test_disc_box_signed_distance_subtracts_radius():
    assert g.disc_box_signed_distance(2.0, 2.0, 0.5, (0, 0, 0, 2, 2)) == pytest.approx(SQ2 - 0.5)
    assert g.disc_box_signed_distance(1.2, 0.0, 0.5, (0, 0, 0, 2, 2)) == pytest.approx(-0.3)


@pytest.mark.parametrize("a,b,expected", [
    ((0, 0, 0, 2, 2), (3, 0, 0, 2, 2), 1.0),                   # gap between faces
    ((0, 0, 0, 2, 2), (3, 3, 0, 2, 2), SQ2),                   # corner to corner
    ((0, 0, 0, 2, 2), (2, 0, 0, 2, 2), 0.0),                   # touching
    ((0, 0, 0, 2, 2), (1.5, 0.2, 0, 2, 2), -0.5),              # overlap 0.5 in x, 1.8 in y
    ((0, 0, 0, 1, 1), (-0.2, -0.2, 0, 0.4, 0.2), -0.4),        # contained: shortest way out is -y
    ((0, 0, 0, 2, 2), (1 + SQ2 / 2 + 0.3, 0, math.pi / 4, 1, 1), 0.3),  # diamond corner to a face
    ((0, 0, 0, 2, 2), (1 + SQ2 / 2 - 0.2, 0, math.pi / 4, 1, 1), -0.2),  # diamond corner 0.2 inside
])
def test_box_box_signed_distance(a, b, expected):
    assert g.box_box_signed_distance(a, b) == pytest.approx(expected, abs=1e-9)
    assert g.box_box_signed_distance(b, a) == pytest.approx(expected, abs=1e-9)


def test_composite_bodies_take_the_nearest_part():
    l_shape = [(0, 0, 0, 0.2, 1.5), (0.6, 0.7, 0, 1.4, 0.2)]
    # A disc right of the horizontal bar's end, below it: nearest is the bar's lower-right corner.
    assert g.disc_body_signed_distance(1.5, 0.4, 0.1, l_shape) == pytest.approx(
        math.hypot(1.5 - 1.3, 0.4 - 0.6) - 0.1)
    other = [(2.0, 0.7, 0, 0.4, 0.2)]
    assert g.body_signed_distance(l_shape, other) == pytest.approx(2.0 - 0.2 - 1.3)


def test_batch_queries_agree_with_scalar_ones():
    rng = np.random.default_rng(3)
    boxes = [(0.3, -0.2, 0.4, 0.5, 0.2), (-1, 1, 0, 0.3, 0.9), (1.2, 0.8, 2.0, 0.1, 0.6)]
    pts = rng.uniform(-2, 2, size=(300, 2))
    batch = g.points_boxes_signed_distance(pts, boxes)
    for (x, y), row in zip(pts, batch):
        assert row == pytest.approx([g.point_box_signed_distance(x, y, b) for b in boxes], abs=1e-12)
    disc = g.discs_clearance(pts, 0.15, boxes)
    assert disc == pytest.approx(batch.min(axis=1) - 0.15)


def test_clearance_field_of_a_disc_is_the_disc_box_distance():
    boxes = [(0, 0, 0.3, 1, 0.5), (1.5, 1, 0, 0.2, 0.2)]
    field = ClearanceField.build(Footprint.disc(0.2), boxes)
    rng = np.random.default_rng(5)
    for x, y in rng.uniform(-2, 2, size=(200, 2)):
        exact = min(g.disc_box_signed_distance(x, y, 0.2, b) for b in boxes)
        assert field.clearance(x, y) == pytest.approx(exact, abs=1e-12)
    pts = rng.uniform(-2, 2, size=(50, 2))
    assert field.clearance_batch(pts) == pytest.approx([field.clearance(*p) for p in pts], abs=1e-12)


@pytest.mark.parametrize("region", [None, (-2.0, 2.0, -1.5, 1.5)])
def test_clearance_field_batch_is_bitwise_its_scalar_query(region):
    # Fields mixing axis-aligned, quarter-turned and rotated boxes with and without rounding:
    # the batch query does the scalar one's arithmetic, so thresholds decide alike in both.
    rng = np.random.default_rng(11)
    for _ in range(20):
        k = int(rng.integers(1, 30))
        yaw = rng.choice([0.0, 0.0, math.pi / 2, float(rng.uniform(0, 3))], k)
        rects = np.column_stack([rng.uniform(-2, 2, (k, 2)), yaw, rng.uniform(0.05, 1, (k, 2))])
        radii = rng.uniform(0, 0.3, k) * (rng.random(k) < 0.7)
        field = ClearanceField(rects, radii, region)
        pts = rng.uniform(-2.5, 2.5, (200, 2))
        assert field.clearance_batch(pts).tolist() == [field.clearance(*p) for p in pts]


def test_clearance_field_of_a_translating_box():
    obstacles = [(0, 0, 0, 1, 1), (2, 2, math.pi / 2, 0.4, 1.0)]
    moving = (0.3, -0.1, 0.0, 0.4, 0.2)  # a box offset from its body's origin
    fp = Footprint(boxes=(moving,))
    field = ClearanceField.build(fp, obstacles)
    rng = np.random.default_rng(7)
    for x, y in rng.uniform(-2.5, 3.5, size=(300, 2)):
        placed = (x + moving[0], y + moving[1], 0.0, moving[3], moving[4])
        exact = min(g.box_box_signed_distance(placed, ob) for ob in obstacles)
        assert field.clearance(x, y) == pytest.approx(exact, abs=1e-9)


def test_rotated_pairs_are_conservative():
    ob = [(0, 0, 0.5, 1, 0.6)]
    fp = Footprint(boxes=((0, 0, 0.0, 0.4, 0.3),))
    field = ClearanceField.build(fp, ob)
    rng = np.random.default_rng(9)
    for x, y in rng.uniform(-2, 2, size=(300, 2)):
        exact = g.box_box_signed_distance((x, y, 0.0, 0.4, 0.3), ob[0])
        assert field.clearance(x, y) <= exact + 1e-9


def test_bounds_region_counts_as_clearance():
    field = ClearanceField.build(Footprint.disc(0.1), [], Bounds(-1, 1, -1, 1))
    assert field.clearance(0.0, 0.0) == pytest.approx(0.9)
    assert field.clearance(0.95, 0.0) == pytest.approx(-0.05)


def test_grid_decisions_equal_exact_ones():
    boxes = [(0, 0, 0, 1, 0.1), (0.7, 0.5, 0.6, 0.3, 0.3)]
    field = ClearanceField.build(Footprint.disc(0.18), boxes, Bounds(-1, 1, -1, 1))
    grid = GridClearance(field, -1, 1, -1, 1, 0.01)
    rng = np.random.default_rng(11)
    pts = rng.uniform(-1.1, 1.1, size=(5000, 2))
    for x, y in pts:
        assert grid.is_free(x, y, 0.002) == (field.clearance(x, y) >= 0.002)
        assert grid.lower_bound(x, y) <= field.clearance(x, y) + 1e-12
    assert 0 < grid.exact_calls < len(pts)  # the band is used, but rarely


def test_grid_values_are_clearance_capped_and_large_thresholds_stay_exact():
    boxes = [(0, 0, 0, 1, 0.1), (0.7, 0.5, 0.6, 0.3, 0.3)]
    bounds = Bounds(-3, 3, -3, 3)
    field = ClearanceField.build(Footprint.disc(0.18), boxes, bounds)
    grid = GridClearance(field, -3, 3, -3, 3, 0.02)
    xs = grid.x0 + np.arange(grid.nx) * grid.cell
    ys = grid.y0 + np.arange(grid.ny) * grid.cell
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    exact = field.clearance_batch(np.column_stack([gx.ravel(), gy.ravel()])).reshape(gx.shape)
    assert np.allclose(grid.array, np.minimum(exact, g.GRID_CAP), atol=1e-9)
    assert (exact > g.GRID_CAP).any()  # the cap is exercised
    # Far from everything the grid cannot say "no" for a threshold beyond its cap.
    assert grid.is_free(-2.0, 2.0, 0.7) == (field.clearance(-2.0, 2.0) >= 0.7)
    assert grid.is_free(-2.0, 2.0, 0.9) == (field.clearance(-2.0, 2.0) >= 0.9)


def test_grown_boundary_points_touch():
    boxes = [(0.2, -0.1, 0.3, 0.4, 0.25)]
    pts = g.grown_boundary_points(boxes, 0.17, 0.01)
    d = g.points_boxes_signed_distance(pts, boxes).min(axis=1)
    assert d == pytest.approx(np.full(len(pts), 0.17), abs=1e-9)
    perimeter = 2 * (0.4 + 0.25) + 2 * math.pi * 0.17
    assert len(pts) >= perimeter / 0.01


def test_densify_bounds_spacing():
    pts = g.densify([(0, 0), (1, 0), (1, 0.3)], 0.07)
    assert np.hypot(*np.diff(pts, axis=0).T).max() <= 0.07 + 1e-12
    assert tuple(pts[0]) == (0, 0) and tuple(pts[-1]) == (1, 0.3)


def test_densify_is_the_leg_by_leg_construction_bit_for_bit():
    """All legs at once give the points of leg-by-leg linear interpolation exactly (the plans of
    a seed depend on every bit), for one leg, many, repeated points and short steps."""
    def leg_by_leg(path, step):
        out = [path[:1]]
        for a, b in zip(path[:-1], path[1:]):
            n = max(1, math.ceil(float(np.hypot(*(b - a))) / step))
            out.append(a + (np.arange(1, n + 1)[:, None] / n) * (b - a))
        return np.vstack(out)

    rng = np.random.default_rng(3)
    for k in range(400):
        path = rng.normal(size=(2 if k % 3 == 0 else int(rng.integers(3, 30)), 2)) * rng.choice([0.01, 1.0, 5.0])
        if k % 4 == 0:
            path[len(path) // 2] = path[0]        # a leg of length zero
        step = float(rng.choice([0.001, 0.01, 0.3]))
        assert np.array_equal(g.densify(path, step), leg_by_leg(path, step))
    assert g.densify([(0.5, 0.5)], 0.1).tolist() == [[0.5, 0.5]]


def test_fcl_reference_agrees():
    import fcl  # a pinned requirement: missing is a failure, not a skip
    req = fcl.DistanceRequest(enable_signed_distance=True)
    box = (0.2, 0.1, 0.7, 0.8, 0.4)
    c, s = math.cos(box[2]), math.sin(box[2])
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    obox = fcl.CollisionObject(fcl.Box(box[3], box[4], 1.0), fcl.Transform(rot, np.array([box[0], box[1], 0.0])))
    rng = np.random.default_rng(13)
    for x, y in rng.uniform(-1.5, 1.5, size=(40, 2)):
        sph = fcl.CollisionObject(fcl.Sphere(0.15), fcl.Transform(np.eye(3), np.array([x, y, 0.0])))
        d = fcl.distance(sph, obox, req, fcl.DistanceResult())
        assert g.disc_box_signed_distance(x, y, 0.15, box) == pytest.approx(d, abs=1e-5)

"""Local occupancy grids: cell labels and counts worked out by hand, S_x, placements."""
import math

import numpy as np
import pytest
from search_fixtures import box_body, make_scene

from segman_ros.core import geometry
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase2.search import occupancy as og
from segman_ros.core.scene import Body, Box, Pose2D

# A 1 m window of 0.1 m cells centred on the origin: cell centres at +-0.05 ... +-0.45.
OPTS = PlannerOptions(log_window=1.0, log_cell=0.1, collision_margin=0.0)
PATH = np.array([[-0.5, -0.3], [0.0, -0.3]])


def log_scene(o_xy=(-0.3, 0.3), m_xy=(-0.4, -0.3)):
    """wall w: x 0.1..0.5, y -0.5..0.5 -> centre columns 0.15..0.45, all rows: 40 cells.
    o (the subset's object): x -0.4..-0.2, y 0.2..0.4 -> 4 cells at its original place.
    m (another movable): x -0.5..-0.3, y -0.4..-0.2 -> 4 cells, all on the removal path.
    Agent start (0, 0.3), radius 0.1 -> cells (+-0.05, 0.25 / 0.35): 4 cells."""
    return make_scene([box_body("g", 1.5, 1.5, 0.2, 0.2),
                       box_body("o", o_xy[0], o_xy[1], 0.2, 0.2),
                       box_body("m", m_xy[0], m_xy[1], 0.2, 0.2)],
                      walls=[box_body("w", 0.3, 0.0, 0.4, 1.0)], agent=(0.0, 0.3, 0.1))


def test_window_layout():
    w = og.GridWindow.around((0.0, 0.0), 1.0, 0.1)
    assert w.n == 10 and w.points.shape == (100, 2)
    assert np.allclose(w.points[0], [-0.45, -0.45])
    assert np.allclose(w.points[1], [-0.35, -0.45])  # along x first
    assert np.allclose(w.points[10], [-0.45, -0.35])  # then the next row up


def test_blue_cells_by_hand():
    root = log_scene()
    blue = og.BlueRegion.for_subset(root, ["o"], PATH)
    w = og.GridWindow.around((0.0, 0.0), 1.0, 0.1)
    mask = blue.mask(w.points).reshape(10, 10)
    # Path y = -0.3 swept by 0.1: rows -0.35 and -0.25 (0.05 away), columns -0.45 .. -0.05 and
    # 0.05 (0.0707 from the end point): 6 x 2 = 12. Agent start: 4. o's original footprint: 4.
    assert mask.sum() == 12 + 4 + 4
    rows = {round(-0.45 + 0.1 * i, 2): i for i in range(10)}
    cols = rows
    assert mask[rows[-0.25], cols[0.05]] and not mask[rows[-0.25], cols[0.15]]
    assert not mask[rows[-0.15], cols[-0.25]]


def test_counts_and_score_by_hand():
    root = log_scene()
    blue = og.BlueRegion.for_subset(root, ["o"], PATH)
    w = og.GridWindow.around((0.0, 0.0), 1.0, 0.1)

    # Root: occupied = wall 40 + o 4 + m 4 = 48; blue = path 12 - 4 under m + agent 4 = 12
    # (o's footprint is under o); free = 100 - 48 - 12 = 40; S_x = (40 + 2 * 12) / 100.
    g = og.build_log(root, w, blue)
    assert g.counts == {"occupied": 48, "blue": 12, "free": 40}
    assert g.score() == pytest.approx(0.64)

    # o moved out of the window: its footprint turns blue (+4): S_x = (40 + 2 * 16) / 100.
    moved = log_scene(o_xy=(1.5, -1.5))
    g = og.build_log(moved, w, blue)
    assert g.counts == {"occupied": 44, "blue": 16, "free": 40}
    assert g.score() == pytest.approx(0.72)

    # m moved off the path too: the 4 path cells under it turn blue: S_x = (40 + 2 * 20) / 100.
    clear = log_scene(o_xy=(1.5, -1.5), m_xy=(-1.5, 1.5))
    assert og.build_log(clear, w, blue).counts == {"occupied": 40, "blue": 20, "free": 40}

    # Excluding a body ignores it (what the placement LOG does for the moving object).
    assert og.build_log(root, w, blue, exclude="m").counts["occupied"] == 44


def test_scorer_is_the_mean_over_windows_at_the_original_places():
    # o1 at the origin, o2 at (1, 1): 1 m windows that do not see each other's object. The
    # removal path and the agent are far away, so blue = the original footprints only.
    def scene(o1=(0.0, 0.0)):
        return make_scene([box_body("g", -1.5, 1.5, 0.2, 0.2), box_body("o1", *o1, 0.2, 0.2),
                           box_body("o2", 1.0, 1.0, 0.2, 0.2)], agent=(-1.5, -1.5, 0.1))
    root = scene()
    blue = og.BlueRegion.for_subset(root, ["o1", "o2"], np.array([[-1.8, -1.0]]), 0.1)
    scorer = og.ConfigurationScorer(root, ["o1", "o2"], blue, OPTS)
    assert [w.centre for w in scorer.windows] == [(0.0, 0.0), (1.0, 1.0)]
    # Each window at the root: 4 occupied, 96 free -> 0.96.
    assert scorer.score(root) == pytest.approx(0.96)
    # o1 away: its window 96 free + 4 blue -> 1.04; o2's unchanged: mean 1.0.
    assert scorer.score(scene(o1=(-1.0, -1.0))) == pytest.approx(1.0)
    # o1 dropped into o2's window: 1.04 and 0.92 -> 0.98 (the move is scored down).
    assert scorer.score(scene(o1=(1.3, 1.3))) == pytest.approx(0.98)


def test_cells_outside_the_bounds_are_occupied():
    scene = make_scene([box_body("g", -1.5, -1.5, 0.2, 0.2)], agent=(0.0, 0.0, 0.1))
    w = og.GridWindow.around((1.8, 0.0), 1.0, 0.1)  # columns 2.05, 2.15, 2.25 lie beyond x = 2
    assert og.build_log(scene, w).counts == {"occupied": 30, "blue": 0, "free": 70}


def placement_scene():
    """Bounds 0..1 square. o (0.2 x 0.2) at the centre; wall x 0.7..0.9; m at x, y 0.1..0.3."""
    return make_scene([box_body("g", 0.95, 0.05, 0.05, 0.05),
                       box_body("o", 0.5, 0.5, 0.2, 0.2),
                       box_body("m", 0.2, 0.2, 0.2, 0.2)],
                      walls=[box_body("w", 0.8, 0.5, 0.2, 1.0)], agent=(0.1, 0.9, 0.05),
                      bounds=(0.0, 1.0, 0.0, 1.0))


def _set(points):
    return {(round(p[0], 2), round(p[1], 2)) for p in points}


def test_placements_check_the_whole_footprint():
    scene = placement_scene()
    got = _set(og.placement_candidates(scene, "o", None, OPTS))
    # Bounds keep centres in 0.1..0.9 -> 0.15..0.85 on both axes; the wall keeps x <= 0.6 ->
    # 0.15..0.55: 5 x 8 = 40; m removes x, y in {0.15, 0.25, 0.35}: 9. The cells at x = 0.65
    # have free centres but the box would reach into the wall.
    xs = [0.15, 0.25, 0.35, 0.45, 0.55]
    ys = [0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85]
    expected = {(x, y) for x in xs for y in ys} - {(x, y) for x in xs[:3] for y in ys[:3]}
    assert got == expected
    assert (0.65, 0.5) not in got and (0.5, 0.5) not in got  # not cell centres either way
    assert (0.45, 0.45) in got  # o's own place counts as free for o


def test_placement_clearance_by_hand():
    # Clearance 0.06 grows the box to 0.32: x in [0.16, 0.54], y in [0.16, 0.84]; m's grown
    # reach (0.1 + 0.16) removes rows and columns 0.25..0.45 -> 3 x 3 left.
    got = _set(og.placement_candidates(placement_scene(), "o", None, OPTS, clearance=0.06))
    assert got == {(x, y) for x in (0.25, 0.35, 0.45) for y in (0.55, 0.65, 0.75)}


def test_placements_avoid_blue_cells():
    scene = placement_scene()
    blue = og.BlueRegion(np.array([[0.0, 0.85], [1.0, 0.85]]), 0.04, (), (5.0, 5.0), 0.01)
    got = _set(og.placement_candidates(scene, "o", blue, OPTS))
    assert len(got) == 31 - 5 and not any(y == 0.85 for _, y in got)


def test_placements_agree_with_the_scene_geometry_for_rotated_and_composite_bodies():
    # Every cell centre is checked against geometry.boxes_overlap / box_inside_rect, an
    # independent separating-axis implementation.
    lock_like = Body("o", Pose2D(0.0, 0.0, 0.3), (Box(0.2, 1.0), Box(0.8, 0.2, Pose2D(0.3, 0.5, 0.0)),
                                                  Box(0.2, 0.3, Pose2D(0.3, 0.3, 0.4))))
    scene = make_scene([box_body("g", 1.7, 1.7, 0.2, 0.2), lock_like,
                        box_body("m", 0.9, -0.2, 0.3, 0.6, yaw=0.7)],
                       walls=[box_body("w", -0.8, 0.4, 0.1, 1.2, yaw=-0.2)], agent=(-1.7, -1.7, 0.1))
    pts = og.GridWindow.around((0.0, 0.0), 3.0, 0.1).points
    mask = og.placement_mask(scene, lock_like, pts, clearance=0.0)
    others = [b for w in scene.walls for b in w.world_boxes()] + scene.object("m").world_boxes() \
        + scene.object("g").world_boxes()
    bnd = scene.bounds
    for p, ok in zip(pts, mask):
        boxes = lock_like.world_boxes(Pose2D(p[0], p[1], lock_like.pose.yaw))
        free = all(geometry.box_inside_rect(b, bnd.x_min, bnd.x_max, bnd.y_min, bnd.y_max) for b in boxes) \
            and not any(geometry.boxes_overlap(b, o) for b in boxes for o in others)
        assert ok == free, p
    assert 0 < mask.sum() < len(pts)


def test_sampling_is_seeded_and_without_replacement():
    scene = placement_scene()
    opts = OPTS.replace(placement_samples=8)
    a = og.sample_placements(scene, "o", None, opts, np.random.default_rng(5))
    b = og.sample_placements(scene, "o", None, opts, np.random.default_rng(5))
    c = og.sample_placements(scene, "o", None, opts, np.random.default_rng(6))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert len(_set(a)) == 8 and _set(a) <= _set(og.placement_candidates(scene, "o", None, opts))
    many = og.sample_placements(scene, "o", None, OPTS.replace(placement_samples=500),
                                np.random.default_rng(0))
    assert len(many) == 31  # all of them, each once


def test_placed_pose_keeps_heading():
    body = box_body("o", 0.0, 0.0, 0.2, 0.4, yaw=math.pi / 3)
    assert og.placed_pose(body, (1.0, 2.0)) == Pose2D(1.0, 2.0, math.pi / 3)

"""Path similarity clustering: DTW, clipping, normalisation, clusters and S_o."""
import math

import numpy as np
import pytest
from search_fixtures import box_body, make_scene

from segman_ros.core.phase2.search import clustering as cl
from segman_ros.core.phase2.search.subsets import SurvivingSubset


def test_dtw_small_cases_by_hand():
    # One extra point at distance 1 from its match: sqrt(0 + 0 + 1).
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert cl.dtw_numpy(a, b) == pytest.approx(1.0)
    assert cl.dtw_numpy(np.array([[0.0, 0.0]]), np.array([[3.0, 4.0]])) == pytest.approx(5.0)
    # Two points each, crossed: the diagonal warping costs 2 * 1^2 -> sqrt 2.
    c = np.array([[0.0, 1.0], [1.0, 1.0]])
    assert cl.dtw_numpy(a, c) == pytest.approx(math.sqrt(2.0))


def test_c_and_numpy_dtw_agree():
    assert cl._HAVE_C, "dtaidistance's C core does not load (phase II's clustering uses it)"
    rng = np.random.default_rng(3)
    for n, m in ((50, 50), (12, 40), (40, 12), (1, 7)):
        a, b = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
        assert cl.dtw_c(a, b) == pytest.approx(cl.dtw_numpy(a, b), rel=1e-12)


def test_clip_keeps_the_longest_run_inside():
    region = (0.0, 1.0, 0.0, 1.0)
    # In at x = 0, out at y = 1 (run length 0.5 + 0.5 = 1.0); in again at (0.9, 1), through
    # (0.9, 0.1) and (0.3, 0.1), out at (0.3, 0) (run length 0.9 + 0.6 + 0.1 = 1.6).
    path = np.array([[-1.0, 0.5], [0.5, 0.5], [0.5, 2.0], [0.9, 2.0], [0.9, 0.1], [0.3, 0.1],
                     [0.3, -1.0]])
    clipped = cl.clip_to_region(path, region, spacing=0.01)
    assert np.allclose(clipped[0], [0.9, 1.0], atol=0.011)
    assert np.allclose(clipped[-1], [0.3, 0.0], atol=0.011)
    assert cl.path_length(clipped) == pytest.approx(1.6, abs=0.03)
    assert ((clipped >= 0.0) & (clipped <= 1.0)).all()


def test_clip_of_a_path_outside_the_region_is_the_whole_path():
    path = np.array([[2.0, 2.0], [3.0, 2.0]])
    assert cl.path_length(cl.clip_to_region(path, (0.0, 1.0, 0.0, 1.0))) == pytest.approx(1.0)


def test_normalised_distance_of_parallel_paths():
    # Offset 0.1 everywhere, both 2 m long: RMS separation 0.1 / mean length 2 = 0.05.
    a = np.array([[0.0, 0.0], [2.0, 0.0]])
    b = a + [0.0, 0.1]
    assert cl.normalised_distance(a, b) == pytest.approx(0.05, rel=1e-9)
    assert cl.normalised_distance(a, a) == 0.0
    # Both stretches single points: equal -> 0, apart -> inf.
    p = np.array([[1.0, 1.0]])
    assert cl.normalised_distance(p, p) == 0.0 and cl.normalised_distance(p, p + 1) == math.inf


def test_obstacle_region_of_rotated_and_composite_bodies():
    scene = make_scene([box_body("g", 1.7, 1.7, 0.2, 0.2),
                        box_body("r", 0.0, 0.0, 1.0, 0.2, yaw=math.pi / 2),
                        box_body("q", 1.0, -0.5, 0.4, 0.4)])
    x0, x1, y0, y1 = cl.obstacle_region(scene, ["r", "q"], 0.5)
    assert (x0, x1, y0, y1) == pytest.approx((-0.6, 1.7, -1.2, 1.0))


def _route(sign, rng, noise):
    """Around an obstacle at the origin, on the north (+1) or south (-1) side, with jitter."""
    pts = np.array([[-2.0, 0.0], [-1.0, 0.0], [-0.6, 0.9], [0.0, 1.0], [0.6, 0.9], [1.0, 0.0],
                    [2.0, 0.0]]) * [1.0, sign]
    pts[1:-1] += rng.normal(scale=noise, size=(len(pts) - 2, 2))
    return pts


def test_clusters_group_same_routes_and_separate_different_ones():
    rng = np.random.default_rng(7)
    subsets = [SurvivingSubset(("a",), _route(1, rng, 0.03)),
               SurvivingSubset(("a", "b"), _route(1, rng, 0.03)),
               SurvivingSubset(("a", "c"), _route(1, rng, 0.03)),
               SurvivingSubset(("d",), _route(-1, rng, 0.03)),
               SurvivingSubset(("b", "c", "d"), _route(-1, rng, 0.03))]
    result = cl.cluster_subsets(subsets, (-1.2, 1.2, -1.2, 1.2), threshold=0.25)
    d = result.distances
    assert d[0, 1] < 0.1 and d[3, 4] < 0.1  # jitter on one route: a few hundredths
    assert d[0, 3] > 0.25 and d[2, 4] > 0.25  # opposite sides of the obstacle
    assert [s.cluster for s in result.scored] == [0, 0, 0, 1, 1]
    assert [s.cluster_size for s in result.scored] == [3, 3, 3, 2, 2]
    # S_o = (1/|subset|)^2 * sqrt(|C_i| / max |C_k|), by hand:
    expected = [1.0, 0.25, 0.25, math.sqrt(2 / 3), math.sqrt(2 / 3) / 9]
    assert [s.score for s in result.scored] == pytest.approx(expected)
    assert result.by_objects()[("d",)].cluster_fraction == pytest.approx(2 / 3)


def test_identical_paths_form_one_cluster():
    path = _route(1, np.random.default_rng(0), 0.0)
    subsets = [SurvivingSubset(("a",), path), SurvivingSubset(("b",), path.copy())]
    result = cl.cluster_subsets(subsets, (-1.2, 1.2, -1.2, 1.2), threshold=0.25)
    assert [s.cluster_fraction for s in result.scored] == [1.0, 1.0]
    assert [s.cluster for s in result.scored] == [0, 0]


def test_threshold_decides_linking():
    a = np.array([[0.0, 0.0], [2.0, 0.0]])
    subsets = [SurvivingSubset(("a",), a), SurvivingSubset(("b",), a + [0.0, 0.1])]
    region = (-1.0, 3.0, -1.0, 1.0)
    assert cl.cluster_subsets(subsets, region, 0.06).scored[1].cluster == 0
    assert cl.cluster_subsets(subsets, region, 0.04).scored[1].cluster == 1

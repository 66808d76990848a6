"""Time-parametrisation: strictly increasing times, limits respected, rest at stops."""
import numpy as np
import pytest

from segman_ros.core.timing import time_parametrize


def _accelerations(times, velocities):
    dv = np.diff(velocities, axis=0)
    dt = np.diff(times)
    return np.linalg.norm(dv, axis=1) / dt


def test_straight_line_limits():
    pts = np.stack([np.linspace(0, 2, 81), np.zeros(81)], axis=1)
    t, v = time_parametrize(pts, set(), max_velocity=0.5, max_acceleration=1.0)
    assert np.all(np.diff(t) > 0)
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() <= 0.5 + 1e-9 and speed[0] == 0 and speed[-1] == 0
    assert speed.max() == pytest.approx(0.5)  # 2 m is long enough to reach full speed
    # Lower bound on duration: cruise 2 m at 0.5 m/s plus ramps: 4 s + 0.5 s.
    assert t[-1] >= 4.5 - 1e-6
    assert np.all(_accelerations(t, v) <= 1.0 * 1.05)


def test_rest_at_stops_and_at_repeated_points():
    pts = np.array([[0, 0], [0.5, 0], [1, 0], [1, 0], [1, 0.5], [1, 1.0]], dtype=float)
    t, v = time_parametrize(pts, {3}, 0.5, 1.0)
    assert np.all(np.diff(t) > 0)
    assert np.linalg.norm(v[2]) == 0 and np.linalg.norm(v[3]) == 0


def test_sharp_corner_slows_down():
    leg = np.linspace(0, 1, 21)
    pts = np.concatenate([np.stack([leg, np.zeros(21)], 1), np.stack([np.ones(20), leg[1:]], 1)])
    t, v = time_parametrize(pts, set(), 0.5, 1.0)
    speed = np.linalg.norm(v, axis=1)
    # At the right-angle corner (index 20): v^2 * (pi/2) <= a * 0.05, so v <= 0.18 m/s.
    assert speed[20] <= np.sqrt(0.05 / (np.pi / 2)) + 1e-9 and speed[10] == pytest.approx(0.5)


def test_empty_and_single_point():
    t, v = time_parametrize(np.zeros((0, 2)), set(), 1, 1)
    assert len(t) == 0
    t, v = time_parametrize(np.zeros((1, 2)), set(), 1, 1)
    assert t.tolist() == [0.0] and v.tolist() == [[0.0, 0.0]]


def _hermite_peaks(pts, t, v, samples=200):
    """Peak speed and acceleration of the cubics a controller runs through the points."""
    peak_v = peak_a = 0.0
    s = np.linspace(0.0, 1.0, samples)[:, None]
    for i in range(len(pts) - 1):
        h = t[i + 1] - t[i]
        p0, p1, m0, m1 = pts[i], pts[i + 1], v[i] * h, v[i + 1] * h
        dp = (6 * s**2 - 6 * s) * p0 + (3 * s**2 - 4 * s + 1) * m0 + (-6 * s**2 + 6 * s) * p1 + (3 * s**2 - 2 * s) * m1
        ddp = (12 * s - 6) * p0 + (6 * s - 4) * m0 + (-12 * s + 6) * p1 + (6 * s - 2) * m1
        peak_v = max(peak_v, float(np.linalg.norm(dp, axis=1).max() / h))
        peak_a = max(peak_a, float(np.linalg.norm(ddp, axis=1).max() / h**2))
    return peak_v, peak_a


@pytest.mark.parametrize("length", [0.01, 0.3, 3.0])
def test_rest_to_rest_segment_keeps_both_limits(length):
    # A straight carry is one segment between a grasp and a release: 3 m at 1 m/s^2 from rest to
    # rest would peak at 1.3 m/s with a pure acceleration ramp, above the 0.5 m/s limit.
    pts = np.array([[0.0, 0.0], [length, 0.0]])
    t, v = time_parametrize(pts, set(), max_velocity=0.5, max_acceleration=1.0)
    peak_v, peak_a = _hermite_peaks(pts, t, v)
    assert peak_v <= 0.5 + 1e-9 and peak_a <= 1.0 + 1e-9
    assert peak_v == pytest.approx(0.5, rel=1e-3) or peak_a == pytest.approx(1.0, rel=1e-3)  # not slower either


def test_straight_line_cubics_keep_the_limits():
    pts = np.stack([np.linspace(0, 2, 81), np.zeros(81)], axis=1)
    t, v = time_parametrize(pts, set(), max_velocity=0.5, max_acceleration=1.0)
    peak_v, peak_a = _hermite_peaks(pts, t, v)
    assert peak_v <= 0.5 + 1e-9 and peak_a <= 1.0 * 1.05

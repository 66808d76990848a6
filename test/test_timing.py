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

"""Time-parametrisation of the agent's path under speed and acceleration limits.

The planner's trajectory is geometric; executing it needs times and velocities. Speed is limited
by ``max_velocity``, slowed at corners (the heading change there must be taken within the
acceleration limit) and brought to rest at stops (grasp and release); a forward and a backward
pass bound the speed by what ``max_acceleration`` allows along the path. Between two points the
published trajectory is the cubic through their positions and velocities (what trajectory
controllers interpolate); with the speeds chosen here it is the constant-acceleration profile,
except from rest to rest, which gets a time of its own.
"""
from __future__ import annotations

import math

import numpy as np

_MIN_DT = 1e-3  # s between points where the agent does not move (grasp, release)


def _rest_to_rest(length: float, max_velocity: float, max_acceleration: float) -> float:
    """The time of a segment that starts and ends at rest, as a controller runs it: the cubic
    between two points with zero velocities peaks at 1.5 * length / T in speed and at
    6 * length / T**2 in acceleration, so T must keep both within their limits."""
    return max(1.5 * length / max_velocity, math.sqrt(6.0 * length / max_acceleration))


def grasp_stops(carried: list[str]) -> set[int]:
    """Indices where the agent rests: both points of every grasp and release (where the carried
    object changes)."""
    changes = {i for i in range(1, len(carried)) if carried[i] != carried[i - 1]}
    return changes | {i - 1 for i in changes}


def time_parametrize(points: np.ndarray, stops: set[int], max_velocity: float,
                     max_acceleration: float) -> tuple[np.ndarray, np.ndarray]:
    """Times (strictly increasing, from 0) and velocity vectors for the (N, 2) ``points``.

    ``stops`` are indices where the agent must be at rest; the first and last point always are.
    """
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if n == 0:
        return np.zeros(0), np.zeros((0, 2))
    seg = np.diff(pts, axis=0)
    ds = np.linalg.norm(seg, axis=1)
    speed = np.full(n, float(max_velocity))
    speed[0] = speed[-1] = 0.0
    for i in stops:
        if 0 <= i < n:
            speed[i] = 0.0
    # Corners: a heading change of angle phi at speed v needs about v * phi / a of time over a
    # neighbourhood of length ~ min(ds); cap v so that v^2 * phi <= a * min(ds_before, ds_after).
    for i in range(1, n - 1):
        if ds[i - 1] <= 1e-12 or ds[i] <= 1e-12:
            speed[i] = 0.0
            continue
        cos_phi = float(np.dot(seg[i - 1], seg[i]) / (ds[i - 1] * ds[i]))
        phi = math.acos(max(-1.0, min(1.0, cos_phi)))
        if phi > 1e-6:
            speed[i] = min(speed[i], math.sqrt(max_acceleration * min(ds[i - 1], ds[i]) / phi))
    for i in range(1, n):  # forward: accelerate at most max_acceleration
        speed[i] = min(speed[i], math.sqrt(speed[i - 1] ** 2 + 2 * max_acceleration * ds[i - 1]))
    for i in range(n - 2, -1, -1):  # backward: decelerate at most max_acceleration
        speed[i] = min(speed[i], math.sqrt(speed[i + 1] ** 2 + 2 * max_acceleration * ds[i]))
    times = np.zeros(n)
    for i in range(1, n):
        if ds[i - 1] <= 1e-12:
            dt = _MIN_DT
        elif speed[i - 1] + speed[i] > 1e-12:
            dt = 2.0 * ds[i - 1] / (speed[i - 1] + speed[i])
        else:  # rest to rest over one segment (a straight carry, a two-point path)
            dt = _rest_to_rest(ds[i - 1], max_velocity, max_acceleration)
        times[i] = times[i - 1] + max(dt, _MIN_DT)
    velocities = np.zeros((n, 2))
    for i in range(n):
        # Direction of travel at a point: the outgoing segment (the incoming one at the end).
        j = i if i < n - 1 else i - 1
        if j >= 0 and ds[j] > 1e-12:
            velocities[i] = seg[j] / ds[j] * speed[i]
    return times, velocities

"""Route choice of the goal object's path: the grasp estimate of a path and the candidate routes."""
import math

import numpy as np

from segman_ros.core.context import RunContext
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase1.contacts import contact_ring, estimated_grasps
from segman_ros.core.phase1.object_path import auxiliary_path, path_turning
from segman_ros.core.scene import load_builtin_scene


def _estimate(scene, path, options=None):
    ctx = RunContext(options or PlannerOptions(), 0, 30.0)
    ring = contact_ring(scene, scene.goal_object, ctx.options.phase1.contact_spacing)
    return estimated_grasps(scene, ctx, np.asarray(path, dtype=float), ring)


def test_a_straight_push_along_a_corridor_is_one_grasp():
    scene = load_builtin_scene("o_room")
    assert _estimate(scene, [(1.0, -1.6), (-1.0, -1.6)]) == 1.0
    # From the corridor's east end the agent has no room behind the object: a re-grasp more.
    assert _estimate(scene, [(1.5, -1.5), (-1.0, -1.5)]) == 2.0


def test_a_route_that_starts_in_a_corner_needs_more_grasps():
    # O-Room: the object starts at the east end of the south corridor. West along it and north
    # is pushed from behind all the way but for the turn; north first, the agent cannot get
    # below the object in the corner (only a pull moves it there), so that route costs more.
    scene = load_builtin_scene("o_room")
    west_first = [(1.5, -1.5), (-1.68, -1.5), (-1.68, 1.6), (-1.6, 1.6)]
    north_first = [(1.5, -1.5), (1.68, -1.5), (1.68, 1.62), (-1.6, 1.62)]
    assert _estimate(scene, west_first) < _estimate(scene, north_first)


def test_a_path_no_push_can_follow_is_infinite():
    # Out of the dead end of Maze Hard's west corridor: no room behind the object, only a pull.
    scene = load_builtin_scene("maze_hard")
    assert _estimate(scene, [(-1.75, 0.75), (-1.2, 0.75)]) == math.inf


def test_turning_counts_heading_changes_only():
    assert path_turning(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), 0.1) == 0.0
    assert abs(path_turning(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]), 0.1) - math.pi / 2) < 1e-6


def _route(candidates: int, seed: int):
    scene = load_builtin_scene("o_room")
    options = PlannerOptions().with_values({"phase1.route_candidates": candidates})
    ctx = RunContext(options, seed, 30.0)
    return scene, auxiliary_path(ctx, scene, options.rrt_step_sizes[0])


def test_candidates_never_estimate_worse_than_the_first_and_are_deterministic():
    for seed in (1, 4):
        scene, one = _route(1, seed)
        _, five = _route(5, seed)
        _, again = _route(5, seed)
        assert np.array_equal(five, again)
        assert _estimate(scene, five) <= _estimate(scene, one)


def test_one_candidate_is_the_single_bi_rrt_path():
    # With route_candidates = 1 nothing is estimated and the generator is drawn as before.
    _, a = _route(1, 3)
    _, b = _route(1, 3)
    assert np.array_equal(a, b)

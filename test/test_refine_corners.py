"""Refinement turns a run of moves round a corner into two straight carries: along the first
corridor, then into the second, pushing or pulling."""
import dataclasses
import math

import numpy as np
import pytest

from segman_ros.core import refine
from segman_ros.core.checker import check_plan
from segman_ros.core.context import RunContext
from segman_ros.core.options import PlannerOptions
from segman_ros.core.plan import Statistics
from segman_ros.core.planner import Planner
from segman_ros.core.quality import plan_quality
from segman_ros.core.scene import resolve_scene, scene_from_dict

# A ring corridor exactly as wide as the agent round a 1.2 m block; the object starts in the
# bottom corridor and must end up the right one. The agent pushes it to the corner, goes round
# the ring and pulls it up: nothing forces a move shorter than the corridors.
RING = {
    "name": "ring", "bounds": {"x_min": 0.0, "x_max": 2.0, "y_min": 0.0, "y_max": 2.0},
    "agent": {"x": 0.25, "y": 0.2, "radius": 0.2},
    "goal_object": "obj", "goal": {"x": 1.8, "y": 1.3, "size": [0.2, 0.2]},
    "walls": [{"id": "core", "x": 1.0, "y": 1.0, "size": [1.2, 1.2]}],
    "objects": [{"id": "obj", "x": 0.7, "y": 0.2, "size": [0.3, 0.3]}],
}


def test_zero_slack_corner_takes_two_carries():
    scene = scene_from_dict(RING)
    options = PlannerOptions()
    plan = Planner().plan(scene, options, seed=0, time_limit=120)
    assert check_plan(scene, plan, options).ok
    quality = plan_quality(plan, scene)
    # Without the corner merge the object is pushed into the corner in 5-6 cm moves (4 in all).
    assert len(plan.steps) == 2 and quality.min_displacement >= 1.0
    assert plan.statistics.refine_merged >= 1


def test_corners_of_two_moves():
    # Right along y = 0.2, then up x = 1.8: the corner is where the lines cross.
    c = refine._corners(np.array([0.7, 0.2]), np.array([1.6, 0.21]), np.array([1.79, 0.25]),
                        np.array([1.8, 1.3]), snap_degrees=3.0)
    assert np.allclose(c[0], [1.8, 0.2])            # snapped to the axes first
    assert len(c) == 2 and not np.allclose(c[1], c[0])
    # Parallel moves have no corner (a single straight carry is merge_spans' job), and a corner
    # behind the first pick or beyond the last place is none either.
    assert refine._corners(np.zeros(2), np.array([1.0, 0.0]), np.array([1.5, 0.0]), np.array([2.0, 0.0]), 3.0) == []
    assert refine._corners(np.zeros(2), np.array([1.0, 0.0]), np.array([-1.0, 0.5]), np.array([-1.0, 1.0]), 3.0) == []


@pytest.mark.parametrize("direction, expected", [((1.0, 0.0), 0.35), ((0.0, -1.0), 0.35),
                                                 ((math.sqrt(0.5), math.sqrt(0.5)), 0.15 * math.sqrt(2) + 0.2)])
def test_touch_distance_of_a_box(direction, expected):
    box = [(0.0, 0.0, 0.0, 0.3, 0.3)]
    t = refine._touch_distance(box, np.zeros(2), np.array(direction), 0.2)
    assert t == pytest.approx(expected, abs=1e-6)


def test_corner_search_stops_at_its_bound_of_tries():
    # Maze Hard's turn, lifted from the corridor, needs every one of its carries: the corner
    # merges all fail, and without a bound they try well over 10 carries per pick-and-place. With
    # one try per pick-and-place they stop early; either way the refined plan is valid and no
    # longer than the plan. (The side switch, which plans the turn from the object's other side,
    # is off here: it would leave the corner merges nothing of the kind to try.)
    scene = resolve_scene("maze_hard")
    plan = Planner().plan(scene, PlannerOptions(refine=False), seed=0, time_limit=120)
    for per_move, bounded in ((1, True), (0, False)):
        base = PlannerOptions()
        options = base.replace(refinement=base.refinement.replace(tries_per_move=per_move, switch_small=0))
        tries = []
        corners = refine._Refiner.merge_corners

        def merge_corners(self, _corners=corners):
            _corners(self)
            tries.append(self.tries)
        try:
            refine._Refiner.merge_corners = merge_corners
            refined = refine.refine_plan(RunContext(options, 0, None), scene, dataclasses.replace(
                plan, statistics=Statistics()))
        finally:
            refine._Refiner.merge_corners = corners
        assert refined.statistics.refine_bounded is bounded
        assert check_plan(scene, refined, options).ok
        assert len(refined.steps) <= len(plan.steps)
        if bounded:   # the bound is checked before every corner tried: one over it at most
            assert max(tries) <= len(plan.steps) + 2 * 3
        else:
            assert max(tries) > 10 * len(plan.steps)

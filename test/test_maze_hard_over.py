"""Maze Hard's turn is not forced to take 11 grasps: a constructed plan in which the agent walks
over the object takes five, and the plan checker accepts it (benchmarks/maze_hard_over.py)."""
import importlib.util
from pathlib import Path

import pytest

from segman_ros.core import checker
from segman_ros.core.scene import load_builtin_scene

ROOT = Path(__file__).resolve().parents[1]


def _probe():
    spec = importlib.util.spec_from_file_location("maze_hard_over", ROOT / "benchmarks" / "maze_hard_over.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_five_pick_and_places_over_the_object_are_valid():
    mod = _probe()
    scene = load_builtin_scene("maze_hard")
    plan = mod.over_the_object(scene, seed=0, push_to=-1.56)
    report = checker.check_plan(scene, plan)
    assert report.ok, report.violations[:3]
    assert plan.pick_and_place_count == 5
    moves = [((s.place_pose.x - s.pick_pose.x) ** 2 + (s.place_pose.y - s.pick_pose.y) ** 2) ** 0.5
             for s in plan.steps]
    assert min(moves) > 0.05   # no move under the 5 cm


def test_a_push_that_stops_at_the_gap_leaves_no_walk_over_the_object():
    mod = _probe()
    with pytest.raises(mod.NoWalk):
        mod.over_the_object(load_builtin_scene("maze_hard"), seed=0, push_to=-1.50)

"""``lattice_first``: the lattice carry search before the hybrid planner, its plan when it finds
one within its carry windows, else the hybrid planner's as without it."""
import numpy as np

from segman_ros.core.checker import check_plan
from segman_ros.core.options import PlannerOptions
from segman_ros.core.planner import Planner
from segman_ros.core.scene import resolve_scene, scene_from_dict


def test_lattice_first_carries_maze_easy_in_one_grasp():
    scene = resolve_scene("maze_easy")
    hybrid = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=120)
    options = PlannerOptions(lattice_first=True)
    first = Planner().plan(scene, options, seed=0, time_limit=120)
    assert check_plan(scene, first, options).ok
    assert first.statistics.lattice_states > 0 and hybrid.statistics.lattice_states == 0
    # one rigid carry through the maze (the hybrid planner takes two or more)
    assert first.pick_and_place_count == 1 < hybrid.pick_and_place_count
    again = Planner().plan(scene, options, seed=0, time_limit=120)
    assert np.array_equal(again.agent, first.agent) and again.steps == first.steps


def test_a_scene_the_lattice_does_not_model_gets_the_hybrid_plan():
    # An object turned by 30 degrees: the lattice search skips the scene, the hybrid planner plans it.
    scene = scene_from_dict({
        "name": "turned", "bounds": {"x_min": -1, "x_max": 1, "y_min": -1, "y_max": 1},
        "agent": {"x": -0.6, "y": 0.0, "radius": 0.1},
        "goal_object": "obj", "goal": {"x": 0.6, "y": 0.0, "size": [0.3, 0.3]},
        "objects": [{"id": "obj", "x": -0.2, "y": 0.0, "yaw_deg": 30, "size": [0.2, 0.2]}],
    })
    options = PlannerOptions(lattice_first=True)
    plan = Planner().plan(scene, options, seed=0, time_limit=60)
    assert check_plan(scene, plan, options).ok and plan.statistics.lattice_states == 0
    assert plan.steps == Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60).steps


def test_the_search_gives_up_after_its_carry_windows():
    # One carry window is not enough for Maze Easy (its first state has several contacts): the
    # hybrid planner's plan follows, the same as without lattice_first.
    scene = resolve_scene("maze_easy")
    options = PlannerOptions(lattice_first=True, lattice_first_windows=1)
    plan = Planner().plan(scene, options, seed=0, time_limit=120)
    assert plan.statistics.lattice_states == 0
    assert plan.steps == Planner().plan(scene, PlannerOptions(), seed=0, time_limit=120).steps

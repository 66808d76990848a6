"""Even splits in the refinement pass: a small move and the moves of its object next to it made
moves of equal length along the same object path (one fewer where the grasps have the room)."""
import math

from segman_ros.core.checker import check_plan
from segman_ros.core.options import PlannerOptions
from segman_ros.core.planner import Planner
from segman_ros.core.scene import load_builtin_scene

OFF = {"refinement.split_window": "0"}


def _moves(plan):
    return [math.hypot(s.place_pose.x - s.pick_pose.x, s.place_pose.y - s.pick_pose.y) for s in plan.steps]


def test_maze_hard_pulls_are_cut_evenly_into_one_fewer():
    # Seed 0: after the side switch the agent pulls the object east from its top, within a pocket
    # about 9 cm long: 1.2, 8.4, 8.5 and 8.7 cm. Three pulls of 8.9 cm cover the same path.
    scene = load_builtin_scene("maze_hard")
    planner = Planner()
    off = planner.plan(scene, PlannerOptions().with_overrides(OFF), seed=0)
    on = planner.plan(scene, PlannerOptions(), seed=0)
    assert off.statistics.refine_split == 0 and min(_moves(off)) < 0.05
    assert on.statistics.refine_split >= 1
    assert check_plan(scene, on).ok
    assert min(_moves(on)) >= 0.05
    assert on.pick_and_place_count == off.pick_and_place_count - 1
    # The object ends where it ended without the split (only the cuts moved).
    assert (on.steps[-1].place_pose.x, on.steps[-1].place_pose.y) == \
        (off.steps[-1].place_pose.x, off.steps[-1].place_pose.y)


def test_a_small_pull_is_cut_evenly_with_its_neighbours():
    # Seed 1: 3.9, 8.6, 8.8, 8.6 cm; three pulls would need 10 cm each, more than the pocket
    # gives, so the short pull and its neighbour are made about 6 cm each, none small.
    scene = load_builtin_scene("maze_hard")
    planner = Planner()
    off = planner.plan(scene, PlannerOptions().with_overrides(OFF), seed=1)
    on = planner.plan(scene, PlannerOptions(), seed=1)
    assert min(_moves(off)) < 0.05
    assert on.statistics.refine_split >= 1
    assert check_plan(scene, on).ok
    assert min(_moves(on)) >= 0.05 and on.pick_and_place_count == off.pick_and_place_count


def test_a_generated_small_move_is_cut_evenly():
    # clutter seed 53 (`segman generate clutter --seed 53`): a 2 cm move next to a longer one of
    # the same box; absorbing fails (neither grasp can take the other's share as it is). Without
    # the split, the side switch after the merges (switch_late) starts from that small move and
    # finds a plan of its own: it is left out too, to show what the split alone does.
    from segman_ros.core.generate import generate

    scene = generate("clutter", 53).scene
    off = Planner().plan(scene, PlannerOptions().with_overrides({**OFF, "refinement.switch_late": "0"}), seed=0,
                         time_limit=60)
    on = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert min(_moves(off)) < 0.05
    assert on.statistics.refine_split == 1
    assert check_plan(scene, on).ok
    assert min(_moves(on)) >= 0.05 and on.pick_and_place_count <= off.pick_and_place_count


def test_the_split_is_the_same_for_the_same_seed():
    scene = load_builtin_scene("maze_hard")
    a = Planner().plan(scene, PlannerOptions(), seed=1)
    b = Planner().plan(scene, PlannerOptions(), seed=1)
    assert a.statistics.refine_split >= 1
    assert [(s.pick_pose, s.place_pose) for s in a.steps] == [(s.pick_pose, s.place_pose) for s in b.steps]
    assert (a.agent == b.agent).all()

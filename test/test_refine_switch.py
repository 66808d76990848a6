"""The side switch of the refinement pass: a turn lifted a few centimetres per grasp from the side
the agent came from is planned again from the object's other side (Maze Hard's corridor turn)."""
import math

import pytest

from segman_ros.core.checker import check_plan
from segman_ros.core.options import PlannerOptions
from segman_ros.core.planner import Planner
from segman_ros.core.scene import load_builtin_scene


def _small_moves(plan, below=0.05):
    return sum(math.hypot(s.place_pose.x - s.pick_pose.x, s.place_pose.y - s.pick_pose.y) < below
               for s in plan.steps)


def test_maze_hard_turn_is_planned_from_the_other_side():
    scene = load_builtin_scene("maze_hard")
    planner = Planner()
    off = planner.plan(scene, PlannerOptions().with_overrides({"refinement.switch_small": "0"}), seed=0)
    on = planner.plan(scene, PlannerOptions(), seed=0)
    assert off.statistics.refine_switched == 0 and on.statistics.refine_switched == 1
    assert check_plan(scene, on).ok
    # The lifts from the corridor are gone: fewer pick-and-places, far fewer small ones.
    assert on.pick_and_place_count <= 9 < off.pick_and_place_count
    assert _small_moves(on) < _small_moves(off) - 5
    # The goal object went past the gap (west of it) before it turned north.
    xs = [s.place_pose.x for s in on.steps]
    assert min(xs) < -1.5


def test_the_switch_is_the_same_for_the_same_seed():
    scene = load_builtin_scene("maze_hard")
    a = Planner().plan(scene, PlannerOptions(), seed=3)
    b = Planner().plan(scene, PlannerOptions(), seed=3)
    assert a.statistics.refine_switched == 1
    assert [(s.pick_pose, s.place_pose) for s in a.steps] == [(s.pick_pose, s.place_pose) for s in b.steps]
    assert (a.agent == b.agent).all()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [84, 95])
def test_generated_turns_are_planned_from_the_other_side(seed):
    # rooms seeds 84 and 95 (`segman generate rooms --seed N`): the contact-tight retry's plans
    # turn the object into the goal's room with moves of 1.5-3.7 cm (95: four in a row, a turn
    # shuffle); the side switch, in the refinement of the repaired plan, carries it on and plans
    # the turn with the agent round it.
    from segman_ros.core.generate import generate

    scene = generate("rooms", seed).scene
    on = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert on.statistics.refine_switched == 1
    assert check_plan(scene, on).ok
    assert _small_moves(on) == 0 and on.pick_and_place_count <= 3
    off = Planner().plan(scene, PlannerOptions().with_overrides({"refinement.switch_small": "0"}), seed=0,
                         time_limit=60)
    assert _small_moves(off) >= 1 and off.pick_and_place_count > on.pick_and_place_count + 3


@pytest.mark.slow
def test_the_switch_sidesteps_onto_a_doors_centre_line(monkeypatch):
    # rooms seed 17: the contact-tight retry pushes the object north out of a door exactly as wide
    # as the agent, which comes out shifting its contact 2-4 cm at a time. The agent stands 1.4 cm
    # off the door's centre line, so carrying straight on grazes a jamb at once; after a sidestep
    # onto it the object goes on 0.37 m and the agent gets round it.
    from segman_ros.core import refine
    from segman_ros.core.generate import generate

    scene = generate("rooms", 17).scene
    on = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert on.statistics.refine_switched == 1
    assert check_plan(scene, on).ok
    assert _small_moves(on) == 0 and on.pick_and_place_count == 3
    monkeypatch.setattr(refine._Refiner, "_sidestep", lambda self, at, prev, u, n: prev.place)
    off = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert off.statistics.refine_switched == 0
    assert _small_moves(off) >= 1 and off.pick_and_place_count == 5


def test_phase_one_switches_as_soon_as_it_lifts():
    # With switch_early (the default) phase I stops lifting after its first small move and the
    # switch plans the rest there and then: the same moves as switching after the whole plan (seeds 0,
    # 3-6 and 8; on the others the switch from the whole plan's end finds other pulls), with far
    # fewer of phase I's segments (the lifts it no longer plans to the end of the turn).
    scene = load_builtin_scene("maze_hard")
    planner = Planner()
    early = planner.plan(scene, PlannerOptions(), seed=3)
    late = planner.plan(scene, PlannerOptions().with_overrides({"refinement.switch_early": "false"}), seed=3)
    assert early.statistics.refine_switched == 1 and late.statistics.refine_switched == 1
    assert check_plan(scene, early).ok
    places = [[(round(s.place_pose.x, 4), round(s.place_pose.y, 4)) for s in p.steps] for p in (early, late)]
    assert places[0] == places[1]
    assert early.statistics.feasible_segments < late.statistics.feasible_segments - 5
    assert early.statistics.optimizer_calls < late.statistics.optimizer_calls


def test_phase_one_switches_after_its_first_small_move():
    # The switch carries on the long move before the small ones and drops them: watching for the
    # first small move instead of the third gives the same plan, without planning the other two.
    scene = load_builtin_scene("maze_hard")
    planner = Planner()
    first = planner.plan(scene, PlannerOptions().with_overrides({"refinement.switch_watch": "1"}), seed=3)
    third = planner.plan(scene, PlannerOptions().with_overrides({"refinement.switch_watch": "3"}), seed=3)
    assert first.statistics.refine_switched == 1 == third.statistics.refine_switched
    assert [(s.pick_pose, s.place_pose) for s in first.steps] == [(s.pick_pose, s.place_pose) for s in third.steps]
    assert (first.agent == third.agent).all()
    assert first.statistics.feasible_segments < third.statistics.feasible_segments
    assert first.statistics.rrt_calls < third.statistics.rrt_calls   # the two lifts' approaches


def test_the_early_switch_leaves_scenes_without_lifts_alone():
    # Corner never lifts its object: watching for lifts changes nothing.
    scene = load_builtin_scene("corner")
    a = Planner().plan(scene, PlannerOptions(), seed=2)
    b = Planner().plan(scene, PlannerOptions().with_overrides({"refinement.switch_early": "false"}), seed=2)
    assert a.statistics.refine_switched == 0
    assert (a.agent == b.agent).all() and [s.place_pose for s in a.steps] == [s.place_pose for s in b.steps]

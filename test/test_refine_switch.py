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
    monkeypatch.setattr(refine._Refiner, "_sidestep", lambda self, at, prev, u, n, farthest=False: prev.place)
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


def test_the_late_switch_tries_the_moves_before_the_small_ones_latest_first():
    # The goal object's last run: two long moves, one of 10 cm, then one of 2 cm. After the merges
    # the refinement carries on the 10 cm move first, then the long ones (switch_long), the latest
    # first; the early switch (a spot to walk to) only the move just before the small one.
    # switch_late counts the small moves that make the late switch try at all.
    import numpy as np

    from segman_ros.core.context import RunContext
    from segman_ros.core.refine import Cycle, _Refiner

    scene = load_builtin_scene("corner")
    goal = scene.goal_object
    ends = [0.0, 0.3, 0.55, 0.65, 0.67]
    cycles = []
    for a, b in zip(ends, ends[1:]):
        carry = np.array([[a, 0.0], [b, 0.0]])
        cycles.append(Cycle(carry[:1], goal, False, np.zeros(2), carry, 0.0))

    def tried(late, spot=None, after_merges=True):
        ctx = RunContext(PlannerOptions().with_overrides({"refinement.switch_late": late}), 0, None)
        refiner = _Refiner(ctx, scene, list(cycles), strict=True)
        seen = []
        refiner._switch_from = lambda at, u, spot, runs, late=False: seen.append((at, tuple(u), late)) or False
        refiner.switch_sides(spot, late=after_merges)
        return seen

    east = (1.0, 0.0)
    assert tried("1") == [(2, east, True), (1, east, True), (0, east, True)]
    assert tried("2") == []
    assert tried("0") == []
    assert tried("1", after_merges=False) == []   # before the merges switch_small (3) small moves are needed
    assert tried("2", spot=np.array([1.0, 1.0]), after_merges=False) == [(2, east, False)]   # switch_watch is 1


@pytest.mark.slow
def test_the_switch_carries_straight_on_into_the_goal(monkeypatch):
    # rooms seed 24: the goal object comes out of a door exactly as wide as the agent, which
    # stands 3.6 cm off the door's centre line, then shifts its contact by 4.7 cm and pushes it
    # on into the goal region. After a sidestep onto the centre line, the carry before the shift
    # goes straight on into the goal region: one carry fewer and no short move.
    from segman_ros.core import refine
    from segman_ros.core.generate import generate

    scene = generate("rooms", 24).scene
    on = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert on.statistics.refine_switched == 1
    assert check_plan(scene, on).ok
    assert _small_moves(on) == 0 and on.pick_and_place_count == 2
    monkeypatch.setattr(refine._Refiner, "_straight_home", lambda self, at, origin, u: False)
    off = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert off.statistics.refine_switched == 0
    assert _small_moves(off) == 1 and off.pick_and_place_count == 4


@pytest.mark.slow
def test_the_switch_carries_the_object_far_enough_into_a_room_to_get_round_it(monkeypatch):
    # rooms seed 41: the goal object is pushed west through the one door of the goal's room, a
    # door exactly as wide as the agent. Box1 stands north of the way in, and the agent cannot
    # get round the object there: it shuffles it into the goal from the door's side, five moves
    # of 3.5-38 cm. Carried 8 cm further into the room, the agent gets round it (south, then
    # west) and one push takes it into the goal region.
    from segman_ros.core import refine
    from segman_ros.core.generate import generate

    scene = generate("rooms", 41).scene
    on = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert on.statistics.refine_switched == 1
    assert check_plan(scene, on).ok
    assert _small_moves(on) == 0 and on.pick_and_place_count == 4
    last = on.steps[-1]
    assert last.place_pose.x > last.pick_pose.x and last.place_pose.y < last.pick_pose.y   # pushed south-east
    monkeypatch.setattr(refine._Refiner, "_push_further", lambda self, at, u, origin: False)
    off = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert off.statistics.refine_switched == 0
    assert _small_moves(off) >= 1 and off.pick_and_place_count == 7

"""The refinement pass: fewer pick-and-places, every refined plan valid, off by an option,
within the deadline, deterministic."""
import numpy as np
import pytest

from segman_ros.core.checker import check_plan
from segman_ros.core.context import RunContext
from segman_ros.core.options import PlannerOptions
from segman_ros.core.plan import Plan, Statistics, TrajectoryBuilder
from segman_ros.core.planner import Planner
from segman_ros.core.refine import plan_cycles, refine_plan
from segman_ros.core.scene import Pose2D, resolve_scene, scene_from_dict

SCENE = scene_from_dict({
    "name": "room", "bounds": {"x_min": -1, "x_max": 1, "y_min": -1, "y_max": 1},
    "agent": {"x": -0.6, "y": 0.0, "radius": 0.1},
    "goal_object": "obj", "goal": {"x": 0.6, "y": 0.0, "size": [0.2, 0.2]},
    "walls": [{"id": "top", "x": 0.0, "y": 0.7, "size": [2.0, 0.1]}],
    "objects": [{"id": "obj", "x": -0.2, "y": 0.0, "size": [0.2, 0.2]},
                {"id": "box", "x": 0.0, "y": -0.6, "size": [0.2, 0.2]}],
    "relocatable": ["box"],
})
PUSH = np.array([0.2, 0.0])   # obj minus agent: the agent pushes it from the left


def _carry(b: TrajectoryBuilder, oid: str, offset, to, relocation: bool = False) -> None:
    """Grasp ``oid`` where the agent is (at ``offset``), carry it straight to ``to``, release."""
    offset = np.asarray(offset, dtype=float)
    here = b.position
    b.grasp(oid, offset, relocation, Pose2D(*(here + offset)))
    b.move(np.linspace(here, np.asarray(to, dtype=float) - offset, 25))
    b.release(Pose2D(*map(float, to)))


def _plan(b: TrajectoryBuilder) -> Plan:
    times, agent, carried, offsets = b.arrays()
    return Plan("room", 0, times, agent, carried, offsets, list(b.steps), Statistics(), len(b.steps),
                goal_object="obj")


def _refined(plan: Plan, time_limit=None, options=None) -> Plan:
    ctx = RunContext(options or PlannerOptions(), 0, time_limit)
    return refine_plan(ctx, SCENE, plan)


def test_back_and_forth_is_cut_to_one_carry():
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.4, 0.0)])
    _carry(b, "obj", PUSH, (0.1, 0.0))     # forward
    _carry(b, "obj", PUSH, (-0.1, 0.0))    # back again
    _carry(b, "obj", PUSH, (0.6, 0.0))     # and on to the goal
    plan = _plan(b)
    assert check_plan(SCENE, plan).ok and plan.pick_and_place_count == 3
    refined = _refined(plan)
    assert refined.pick_and_place_count == 1
    report = check_plan(SCENE, refined)
    assert report.ok, report.summary()
    assert refined.statistics.refine_merged == 2
    step = refined.steps[0]
    assert np.allclose([step.pick_pose.x, step.place_pose.x], [-0.2, 0.6])
    assert refined.reference_pick_and_place_count == 1


def test_consecutive_moves_with_different_grasps_merge():
    # Pushed from the left, then pulled from the right (the agent walks around the object).
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.4, 0.0)])
    _carry(b, "obj", PUSH, (0.2, 0.0))
    b.move([(0.0, 0.0), (-0.05, 0.0), (-0.05, 0.3), (0.4, 0.3), (0.4, 0.0)])
    _carry(b, "obj", (-0.2, 0.0), (0.6, 0.0))
    plan = _plan(b)
    assert check_plan(SCENE, plan).ok
    refined = _refined(plan)
    assert refined.pick_and_place_count == 1
    assert check_plan(SCENE, refined).ok
    # The steps' index ranges match the rebuilt trajectory.
    cycles = plan_cycles(refined, SCENE)
    assert cycles is not None and len(cycles) == 1
    s = refined.steps[0]
    assert s.first_point == 0 and s.last_point == len(refined) - 2
    assert not refined.carried[-1]


def test_a_needless_relocation_is_dropped():
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.6, -0.6), (-0.2, -0.6)])   # to the box's left face
    _carry(b, "box", PUSH, (0.3, -0.6), relocation=True)
    b.move([(0.1, -0.6), (-0.5, -0.6), (-0.5, 0.0), (-0.4, 0.0)])
    _carry(b, "obj", PUSH, (0.6, 0.0))
    plan = _plan(b)
    assert check_plan(SCENE, plan).ok
    refined = _refined(plan)
    assert [s.object_id for s in refined.steps] == ["obj"]
    assert refined.statistics.refine_dropped == 1
    assert check_plan(SCENE, refined).ok


def test_a_move_the_goal_needs_is_kept():
    # One carry straight to the goal: nothing to refine; the plan comes back as it was.
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.4, 0.0)])
    _carry(b, "obj", PUSH, (0.6, 0.0))
    plan = _plan(b)
    assert _refined(plan) is plan


def test_past_the_deadline_the_plan_comes_back_unrefined():
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.4, 0.0)])
    _carry(b, "obj", PUSH, (0.1, 0.0))
    _carry(b, "obj", PUSH, (0.6, 0.0))
    plan = _plan(b)
    refined = _refined(plan, time_limit=1e-9)   # the deadline has passed before refinement starts
    assert refined is plan
    assert refined.statistics.refine_stopped


def test_refinement_off_and_on_in_the_planner():
    scene = resolve_scene("maze_easy")
    planner = Planner()
    off = planner.plan(scene, PlannerOptions().replace(refine=False), seed=0)
    on = planner.plan(scene, PlannerOptions(), seed=0)
    stats = off.statistics
    assert (stats.refine_merged, stats.refine_dropped, stats.refine_seconds) == (0, 0, 0.0)
    assert "refine" not in stats.phase_times
    assert on.pick_and_place_count <= off.pick_and_place_count
    removed = on.statistics.refine_merged + on.statistics.refine_dropped
    assert on.pick_and_place_count == off.pick_and_place_count - removed
    assert check_plan(scene, on).ok and check_plan(scene, off).ok


def test_same_seed_same_refined_plan():
    scene = resolve_scene("maze_easy")
    a = Planner().plan(scene, PlannerOptions(), seed=3)
    b = Planner().plan(scene, PlannerOptions(), seed=3)
    assert a.to_dict(timing=False) == b.to_dict(timing=False)


def _absorbing(plan: Plan):
    from segman_ros.core.refine import _Refiner
    refiner = _Refiner(RunContext(PlannerOptions(), 0, None), SCENE, plan_cycles(plan, SCENE), strict=True)
    refiner.absorb_small_moves()
    return refiner


def _small_move_then_regrasp(first: float) -> Plan:
    """obj pushed ``first`` m from the left, then grasped from above and carried to the goal."""
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.4, 0.0)])
    _carry(b, "obj", PUSH, (-0.2 + first, 0.0))
    b.move([b.position, (-0.45 + first, 0.25), (-0.2 + first, 0.25), (-0.2 + first, 0.2)])
    _carry(b, "obj", (0.0, -0.2), (0.6, 0.0))
    return _plan(b)


def test_a_small_move_is_absorbed_into_the_next_one():
    # (The span merges, not run here, could do this one with a new approach; in a zero-slack
    # grid puzzle none is found, and the small move stays unless absorbed.)
    for first in (0.0, 0.004):
        plan = _small_move_then_regrasp(first)
        assert check_plan(SCENE, plan).ok and plan.pick_and_place_count == 2
        refiner = _absorbing(plan)
        assert len(refiner.cycles) == 1 and refiner.merged == 1
        assert np.allclose(refiner.cycles[0].pick, [-0.2, 0.0]) and np.allclose(refiner.cycles[0].place, [0.6, 0.0])
    plan = _small_move_then_regrasp(0.06)   # not below refinement.small_move: left to the other changes
    assert len(_absorbing(plan).cycles) == 2


def test_a_small_move_before_another_objects_move_goes_into_the_later_grasps():
    # obj eased 3 mm sideways, box relocated, obj pushed on to the goal: without the small move
    # obj stays put, and its later grasp holds it 3 mm off the face's middle (same agent path).
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.4, 0.0)])
    _carry(b, "obj", PUSH, (-0.2, 0.003))
    b.move([b.position, (-0.45, 0.003), (-0.45, -0.6), (-0.2, -0.6)])
    _carry(b, "box", (0.2, 0.0), (0.3, -0.6), relocation=True)
    b.move([b.position, (-0.45, -0.6), (-0.45, 0.003), (-0.4, 0.003)])
    _carry(b, "obj", PUSH, (0.6, 0.003))
    plan = _plan(b)
    assert check_plan(SCENE, plan).ok and plan.pick_and_place_count == 3
    refiner = _absorbing(plan)
    assert [c.object_id for c in refiner.cycles] == ["box", "obj"] and refiner.merged == 1
    assert np.allclose(refiner.cycles[1].pick, [-0.2, 0.0]) and np.allclose(refiner.cycles[1].place, [0.6, 0.0])
    assert np.allclose(refiner.cycles[1].delta, PUSH - [0.0, 0.003])


def _generated_plan(family: str, seed: int):
    """A generated scene and its plan (seed 0), which the checker passes, with three
    pick-and-places and none under 5 cm."""
    from segman_ros.core.generate import generate

    scene = generate(family, seed).scene
    plan = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert check_plan(scene, plan).ok
    moves = [np.hypot(s.place_pose.x - s.pick_pose.x, s.place_pose.y - s.pick_pose.y) for s in plan.steps]
    assert min(moves) >= 0.05 and plan.pick_and_place_count == 3
    return scene, plan


def test_a_lift_off_a_wall_before_a_relocation_goes_into_the_objects_next_grasp():
    # clutter seed 21 (`segman generate clutter --seed 21`): phase I eases the goal object 6 mm
    # off a wall, phase II relocates a box, phase I carries the object on. Holding the later
    # grasp 6 mm off does not clear the wall; the later grasp carrying it those 6 mm first does.
    scene, plan = _generated_plan("clutter", 21)
    assert plan.statistics.refine_merged >= 1
    assert [s.object_id for s in plan.steps][0] != scene.goal_object   # the relocation comes first now


def test_a_nudge_into_the_goal_region_goes_into_the_carry_before_it():
    # clutter seed 29: the third carry stops 7 mm short of the goal region, a fourth grasp nudges
    # the object 4.5 cm into it. The third grasp cannot carry it to that place, but it can carry
    # it to the region's nearest point a little inside.
    scene, plan = _generated_plan("clutter", 29)
    end = plan.steps[-1].place_pose
    assert scene.goal.contains(end.x, end.y)


def test_a_small_last_move_is_looked_at_without_a_later_one():
    # obj carried to the goal region's edge, then nudged 1 cm on: the last cycle is the small
    # one, no later move of obj to absorb it into. Every candidate is made (none fails for lack of
    # a next cycle), and the previous carry takes the nudge.
    b = TrajectoryBuilder((-0.6, 0.0))
    b.move([(-0.6, 0.0), (-0.4, 0.0)])
    _carry(b, "obj", PUSH, (0.55, 0.0))
    b.move([b.position, (0.3, 0.0)])
    b.move([b.position, (0.35, 0.0)])
    _carry(b, "obj", PUSH, (0.56, 0.0))
    plan = _plan(b)
    assert check_plan(SCENE, plan).ok and plan.pick_and_place_count == 2
    from segman_ros.core.refine import _Refiner
    refiner = _Refiner(RunContext(PlannerOptions(), 0, None), SCENE, plan_cycles(plan, SCENE), strict=True)
    assert len(list(refiner._absorbed(1))) >= 1
    refiner.absorb_small_moves()
    assert len(refiner.cycles) == 1 and np.allclose(refiner.cycles[0].place, [0.56, 0.0])


@pytest.mark.slow
def test_a_span_with_a_short_move_is_one_carry_with_a_grasp_of_its_own(monkeypatch):
    # grid seed 44 (`segman generate grid --seed 44`): the goal object starts against the bound at
    # the foot of a corridor exactly as wide as the agent. The plan pulls it 3.6 cm out of the
    # corridor's line from the east, pulls it north from above, then pushes it on from below.
    # Pushed from below along the corridor from where it stands, those moves are one carry (the
    # agent walks round a block to get below it).
    from segman_ros.core import refine
    from segman_ros.core.generate import generate

    scene = generate("grid", 44).scene
    on = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert check_plan(scene, on).ok
    assert min(_moved(on)) >= 0.05 and on.pick_and_place_count == 7
    first = on.steps[0]
    assert (first.pick_pose.x, first.pick_pose.y) == (scene.object("obj").pose.x, scene.object("obj").pose.y)
    assert first.place_pose.y - first.pick_pose.y > 0.7   # up the corridor in one carry
    monkeypatch.setattr(refine._Refiner, "_merge_pushed", lambda self, i, j, to_goal: False)
    off = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert min(_moved(off)) < 0.05 and off.pick_and_place_count == 9


def _moved(plan) -> list[float]:
    return [float(np.hypot(s.place_pose.x - s.pick_pose.x, s.place_pose.y - s.pick_pose.y)) for s in plan.steps]


@pytest.mark.slow
def test_a_lift_the_next_grasp_does_not_need_is_taken_up_by_a_later_carry(monkeypatch):
    # grid seed 56: the goal object starts against the bound, and the contact-tight retry's plan
    # first lifts it 5 mm off the floor from above; the agent then pulls it west from a pocket
    # exactly as wide as itself between the floor and a block, its grasp 5 mm off the face's
    # middle. Without the lift the same pull holds the object at the face's middle, and the
    # next carry (north, up a corridor) takes the 5 mm up on its way: one move fewer, the rest as
    # planned.
    from segman_ros.core import refine
    from segman_ros.core.generate import generate

    scene = generate("grid", 56).scene
    on = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert check_plan(scene, on).ok
    assert min(_moved(on)) >= 0.05 and on.pick_and_place_count == 5
    start = scene.object("obj").pose
    first = on.steps[0]
    assert (first.pick_pose.x, first.pick_pose.y) == (start.x, start.y)
    assert abs(first.place_pose.y - start.y) < 1e-9   # straight west, not lifted first
    monkeypatch.setattr(refine._Refiner, "_touches", lambda self, o, shift: False)
    off = Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    assert min(_moved(off)) < 0.01 and off.pick_and_place_count == 6

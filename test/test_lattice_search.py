"""The lattice carry search (core/lattice/search.py) on small zero-slack scenes written here:
corridors exactly as wide as the agent (radius 0.2 m, corridors 0.4 m), 0.3 m boxes."""
import math

import pytest

from segman_ros.core import checker, planner
from segman_ros.core.context import RunContext
from segman_ros.core.errors import NoSolutionError
from segman_ros.core.lattice import search
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import scene_from_dict

BOX = [0.3, 0.3]


def _scene(name, bounds, walls, objects, agent, goal, relocatable=None):
    d = {"name": name, "bounds": dict(zip(("x_min", "x_max", "y_min", "y_max"), bounds)),
         "agent": {"x": agent[0], "y": agent[1], "radius": 0.2}, "goal_object": "obj",
         "goal": {"x": goal[0], "y": goal[1], "size": [0.24, 0.24]},
         "walls": [{"id": f"w{k}", "x": w[0], "y": w[1], "size": [w[2], w[3]],
                    **({"yaw_deg": w[4]} if len(w) > 4 else {})} for k, w in enumerate(walls)],
         "objects": [{"id": i, "x": x, "y": y, "size": BOX} for i, (x, y) in objects.items()],
         "relocatable": relocatable if relocatable is not None else [i for i in objects if i != "obj"]}
    return scene_from_dict(d)


def loop_scene(yaw=None, agent=(0.2, 0.2)):
    """A ring of agent-wide corridors round one block. The object sits in the bottom corridor
    and must end half way up the right one: pushed into the bottom-right corner, it can go up
    only pulled from above, so the agent must walk round the ring (through the top corridor)."""
    # turned by 90 degrees the block is the same; turned by 30 a thinner bar fits in its place
    block = {None: (1.0, 0.6, 1.2, 0.4), 90.0: (1.0, 0.6, 0.4, 1.2, 90.0)}.get(yaw, (1.0, 0.6, 1.0, 0.2, yaw))
    return _scene("loop", (0.0, 2.0, 0.0, 1.2), [block], {"obj": (1.0, 0.2)}, agent, (1.8, 0.6))


def crossing_scene():
    """Two agent-wide corridors crossing; box1 stands in the crossing, the agent starts in the
    short arm above it, the object in the left arm: the box must be carried down the lower arm
    before the agent can reach the object and pull it to the goal in the right arm."""
    walls = [(0.4, 0.3, 0.8, 0.6), (1.8, 0.3, 1.2, 0.6), (0.4, 1.2, 0.8, 0.4), (1.8, 1.2, 1.2, 0.4)]
    return _scene("crossing", (0.0, 2.4, 0.0, 1.4), walls, {"obj": (0.6, 0.8), "box1": (1.0, 0.8)},
                  (1.0, 1.2), (1.8, 0.8))


def _plan(scene, options=None, seed=0):
    options = options or PlannerOptions()
    return search.plan(scene, options, RunContext(options, seed, None))


def test_the_agent_walks_round_the_loop_to_pull_the_object_up():
    scene = loop_scene()
    plan = _plan(scene)
    assert checker.check_plan(scene, plan, PlannerOptions()).ok
    assert plan.pick_and_place_count == 2
    assert [s.object_id for s in plan.steps] == ["obj", "obj"]
    assert plan.statistics.lattice_states > 0
    # between the two carries the agent goes through the top corridor
    first_grasp = plan.carried.index("obj")
    first_release = first_grasp + plan.carried[first_grasp:].index("")
    second_grasp = first_release + plan.carried[first_release:].index("obj")
    assert max(plan.agent[first_release:second_grasp, 1]) > 0.8
    end = plan.object_path("obj", (1.0, 0.2))[-1]
    assert abs(end[0] - 1.8) <= 0.12 and abs(end[1] - 0.6) <= 0.12


def test_the_lattice_is_anchored_on_the_corridor_centre_lines_not_the_start():
    # the agent starts 0.05 m off the lattice the wall edges give: anchored at the start, the
    # lattice would miss the centre lines of the side corridors
    scene = loop_scene(agent=(0.55, 0.2))
    world = search.scene_world(scene, PlannerOptions())
    assert min(abs(x - 0.2) for x in world.lat.xs) < 1e-9
    plan = _plan(scene)
    assert checker.check_plan(scene, plan, PlannerOptions()).ok and plan.pick_and_place_count == 2


def test_a_box_in_the_crossing_is_carried_away_first():
    scene = crossing_scene()
    plan = _plan(scene)
    assert checker.check_plan(scene, plan, PlannerOptions()).ok
    assert [s.object_id for s in plan.steps] == ["box1", "obj"]
    box_end = plan.object_path("box1", (1.0, 0.8))[-1]
    assert box_end[1] + 0.15 <= 0.6 + 1e-9      # out of the horizontal corridor, down the lower arm


def test_same_seed_same_plan():
    scene = crossing_scene()
    a, b = _plan(scene, seed=4).to_dict(timing=False), _plan(scene, seed=4).to_dict(timing=False)
    assert a == b


def test_a_turned_wall_is_skipped_with_its_reason():
    scene = loop_scene(yaw=30.0)
    reason = search.skip_reason(scene, PlannerOptions())
    assert reason is not None and "w0" in reason and "30.0 degrees" in reason
    with pytest.raises(NoSolutionError, match="lattice carry search skipped: wall 'w0' is turned by 30.0"):
        _plan(scene)
    assert search.skip_reason(loop_scene(yaw=90.0), PlannerOptions()) is None


def test_a_budget_too_small_says_so():
    with pytest.raises(NoSolutionError, match=r"budget exhausted after 1 states \(lattice_max_states \(1\) reached\)"):
        _plan(crossing_scene(), PlannerOptions(lattice_max_states=1))


def test_a_goal_cut_off_by_the_walls_is_unreachable_on_the_lattice():
    # the goal in a chamber of its own, walled off from the ring
    scene = _scene("closed", (0.0, 2.8, 0.0, 1.2), [(1.0, 0.6, 1.2, 0.4), (2.2, 0.6, 0.4, 1.2)],
                   {"obj": (1.0, 0.2)}, (0.2, 0.2), (2.6, 0.6))
    with pytest.raises(NoSolutionError, match="unreachable on the lattice"):
        _plan(scene)


def test_the_planner_takes_the_lattice_attempt_after_the_first_smaller_agent(monkeypatch):
    """Every phase I / phase II attempt scripted to fail: the plan is the lattice search's."""
    def failing(self, scene, options, seed, time_limit, progress, cancel, removal):
        raise NoSolutionError("no subset clears the path", phase="obstacle_removal")

    monkeypatch.setattr(planner.Planner, "_plan", failing)
    schedule = planner.retry_schedule(PlannerOptions())
    assert schedule[1] == (planner.LATTICE, 0) and planner.LATTICE not in [f for f, _ in schedule[2:]]
    scene = loop_scene()
    plan = planner.Planner().plan(scene, PlannerOptions(refine=False), seed=0, time_limit=60.0)
    assert plan.statistics.lattice_states > 0 and plan.pick_and_place_count == 2
    assert checker.check_plan(scene, plan, PlannerOptions()).ok
    off = PlannerOptions(refine=False, lattice_search=False)
    assert planner.LATTICE not in [f for f, _ in planner.retry_schedule(off)]
    with pytest.raises(NoSolutionError):
        planner.Planner().plan(scene, off, seed=0, time_limit=60.0)


def test_a_failed_lattice_attempt_is_named_in_the_reported_failure(monkeypatch):
    def failing(self, scene, options, seed, time_limit, progress, cancel, removal):
        raise NoSolutionError("phase I: goal not reached", phase="manipulation")

    monkeypatch.setattr(planner.Planner, "_plan", failing)
    monkeypatch.setattr(planner, "_retry_kind", lambda scene, options, failure: "tight")
    with pytest.raises(NoSolutionError) as failure:
        planner.Planner().plan(loop_scene(yaw=30.0), PlannerOptions(refine=False), seed=0, time_limit=60.0)
    assert "lattice carry search skipped: wall 'w0' is turned" in failure.value.message
    assert math.isfinite(failure.value.planning_time)


def test_it_honours_the_cancel_and_its_time_share():
    from segman_ros.core.errors import PlanningCanceled
    options = PlannerOptions()
    with pytest.raises(PlanningCanceled):
        search.plan(crossing_scene(), options, RunContext(options, 0, None, cancel=lambda: True))
    with pytest.raises(NoSolutionError, match=r"budget exhausted after 0 states \(its time share"):
        search.plan(crossing_scene(), options, RunContext(options, 0, 1e-9))


@pytest.mark.slow
def test_the_real_planner_hands_a_shut_in_agent_to_the_lattice_search():
    # test_phase1_shut_in's door scene without phase I's freeing carry: phase I stays shut in, and
    # the contact-tight retry's lattice attempt plans it (end to end, no scripted attempts)
    from test_phase1_shut_in import _door_scene
    scene = _door_scene()
    options = PlannerOptions().with_values({"phase1.free_max": 0.0})
    plan = planner.plan(scene, options, seed=0, time_limit=60)
    assert plan.statistics.lattice_states > 0
    assert checker.check_plan(scene, plan, PlannerOptions()).ok

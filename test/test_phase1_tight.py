"""Phase I in corridors exactly as wide as the agent (generated grids, zero slack): the agent has
millimetres of play across a corridor and the object centimetres, so an object path's waypoints
need a small move for a rigid carry to reach them (shifted subgoals); and a carry that needs a
contact the agent cannot get to (the far side of an object in a dead end) is handed to phase II,
which clears the agent's way there."""
import numpy as np

from segman_ros.core import planner
from segman_ros.core.checker import check_plan
from segman_ros.core.context import RunContext
from segman_ros.core.motion import optimizer
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase1.carries import segment_optimizer, shift_offsets, shifted_carry
from segman_ros.core.phase2.search.occupancy import placement_candidates
from segman_ros.core.scene import scene_from_dict

BLOCKS = [(0.6, 0.6), (1.4, 0.6), (0.6, 1.4), (1.4, 1.4), (0.6, 2.2), (1.4, 2.2)]


def _pocket_scene():
    """A 5 x 6 grid of 0.4 m cells, blocks on every second cell: the goal object in the left
    column at the mouth of the row y = 1.6..2.0 that leads to the goal, the agent below it, and
    a box below the agent that shuts it in (grid_0004 of the generated grids, cut down). The
    object can only be pulled into the row (the agent on its far side, which the agent reaches
    once the box is out of the way)."""
    return scene_from_dict({
        "name": "pocket", "bounds": {"x_min": 0.0, "x_max": 2.0, "y_min": 0.0, "y_max": 2.4},
        "agent": {"x": 0.2, "y": 1.4, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 1.0, "y": 1.85, "size": [0.24, 0.24]}, "relocatable": ["box1"],
        "walls": [{"id": f"w{k}", "x": x, "y": y, "size": [0.4, 0.4]} for k, (x, y) in enumerate(BLOCKS)],
        "objects": [{"id": "obj", "x": 0.2, "y": 1.85, "size": [0.3, 0.3]},
                    {"id": "box1", "x": 0.2, "y": 0.8, "size": [0.3, 0.3]}]})


def test_object_pulled_out_of_a_column_by_an_agent_shut_in_behind_it():
    # Before: phase I "goal not reached ... (no reachable contact)" (every contact the carry
    # needs was out of the agent's reach, and phase II was never asked).
    scene = _pocket_scene()
    plan = planner.plan(scene, seed=0, time_limit=60)
    report = check_plan(scene, plan)
    assert report.ok, report.summary()
    end = plan.steps[-1].place_pose
    assert scene.goal.contains(end.x, end.y)
    assert any(s.obstacle_relocation and s.object_id == "box1" for s in plan.steps)


def test_shifted_carry_moves_a_waypoint_onto_the_agents_line():
    # The agent (r 0.19) pulls the object along a corridor 0.4 m wide: 7 mm of play across it
    # with the optimizer's margin. A waypoint 2 cm off the agent's line has no rigid carry; moved
    # onto the line it has.
    scene = scene_from_dict({
        "name": "corridor", "bounds": {"x_min": 0.0, "x_max": 3.0, "y_min": 0.0, "y_max": 0.4},
        "agent": {"x": 1.5, "y": 0.2, "radius": 0.19}, "goal_object": "obj",
        "goal": {"x": 2.5, "y": 0.2, "size": [0.2, 0.2]}, "walls": [],
        "objects": [{"id": "obj", "x": 1.0, "y": 0.2, "size": [0.3, 0.3]}]})
    opts = PlannerOptions()
    ctx = RunContext(opts, 0)
    opt = segment_optimizer(scene, "obj", ctx)
    delta = np.array([-(0.15 + 0.19), 0.0])   # the agent ahead of the object (pulling)
    seg = np.array([[1.0, 0.2], [1.05, 0.22]])
    assert opt.straight_carry(seg[0], seg[1], delta) is None
    t = opts.phase1
    res = shifted_carry(opt, seg[0], seg, delta, shift_offsets(t.subgoal_shift, t.subgoal_shift_step),
                        t.shift_progress)
    assert res is not None and res.success
    assert abs(res.obj[-1, 1] - 0.2) <= 0.008 and res.obj[-1, 0] > 1.04
    assert np.all(res.agent[:, 1] - 0.19 >= optimizer.clear_margin(opts) - 1e-9)
    # A move of the object that the agent can barely follow is not a carry: a contact sliding
    # along a face would creep the object on a centimetre per re-grasp.
    side = np.array([[1.0, 0.2], [1.0, 0.25]])
    assert shifted_carry(opt, side[0], side, delta, shift_offsets(t.subgoal_shift, t.subgoal_shift_step),
                         t.shift_progress) is None


def test_placements_of_a_box_exactly_fitting_its_corridor():
    # The LOG's cell centres lie half a cell off the box's position: in a column 0.4 m wide a
    # 0.32 m box fits at none of them, on the lattice through its own position it does.
    scene = scene_from_dict({
        "name": "column", "bounds": {"x_min": 0.0, "x_max": 0.4, "y_min": 0.0, "y_max": 3.0},
        "agent": {"x": 0.2, "y": 2.5, "radius": 0.19}, "goal_object": "obj",
        "goal": {"x": 0.2, "y": 2.0, "size": [0.2, 0.2]}, "walls": [],
        "objects": [{"id": "obj", "x": 0.2, "y": 2.0, "size": [0.2, 0.2]},
                    {"id": "box1", "x": 0.2, "y": 0.8, "size": [0.32, 0.32]}]})
    cands = placement_candidates(scene, "box1", None, PlannerOptions())
    assert len(cands) > 0
    assert np.allclose(cands[:, 0], 0.2)


def _open_room():
    """A room without walls, one object to carry: any failure in it is one a test scripts."""
    return scene_from_dict({
        "name": "room", "bounds": {"x_min": 0.0, "x_max": 3.0, "y_min": 0.0, "y_max": 2.0},
        "agent": {"x": 0.5, "y": 1.0, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 2.3, "y": 1.0, "size": [0.3, 0.3]}, "walls": [],
        "objects": [{"id": "obj", "x": 1.2, "y": 1.0, "size": [0.3, 0.3]}]})


def test_first_attempt_timing_out_leaves_the_rest_to_the_contact_tight_retry(monkeypatch):
    # rooms_0001 of the generated rooms: the goal object must pass a door exactly as wide as the
    # agent; with the margins every carry through it is infeasible and each optimizer call costs
    # seconds, so the first attempt used the whole minute. It now gets tight_first_share of the
    # time; the retry (a smaller agent, then the repair) plans in the rest. Here the first attempt
    # is made to time out, whatever the machine's speed.
    scene = _open_room()
    limits = []
    original = planner.Planner._plan

    def first_times_out(self, sc, options, seed, time_limit, *args):
        limits.append(time_limit)
        if sc.agent.radius == scene.agent.radius:
            raise planner.PlanningTimeout("no plan within the time limit", phase="manipulation")
        return original(self, sc, options, seed, time_limit, *args)

    monkeypatch.setattr(planner.Planner, "_plan", first_times_out)
    opts = PlannerOptions()
    plan = planner.Planner().plan(scene, opts, seed=0, time_limit=60)
    assert limits[0] == 60 * opts.tight_first_share and len(limits) == 2
    report = check_plan(scene, plan)
    assert report.ok, report.summary()
    # No cap: the first attempt's timeout is the answer.
    limits.clear()
    try:
        planner.Planner().plan(scene, opts.replace(tight_first_share=1.0), seed=0, time_limit=60)
    except planner.PlanningTimeout:
        pass
    else:
        raise AssertionError("expected the timeout")
    assert limits == [60]


def test_a_guessed_retry_that_fails_too_is_said_in_the_reported_failure(monkeypatch):
    # Phase II fails with the margins; the contact-tight retry is a guess then, and the first
    # failure stays the one reported, with what the retry found after it.
    scene = _open_room()

    def fails(self, sc, options, seed, time_limit, *args):
        if sc.agent.radius == scene.agent.radius and options.rrt_clearance > 0.0:
            raise planner.NoSolutionError("phase II found no relocation", phase="obstacle_removal")
        raise planner.NoSolutionError("still none", phase="obstacle_removal")

    monkeypatch.setattr(planner.Planner, "_plan", fails)
    monkeypatch.setattr(planner.Planner, "_lattice", lambda self, *a: (_ for _ in ()).throw(
        planner.NoSolutionError("the lattice: none", phase="lattice")))
    try:
        planner.Planner().plan(scene, PlannerOptions(), seed=0, time_limit=60)
    except planner.NoSolutionError as exc:
        assert exc.message.startswith("phase II found no relocation; planned again in contact: "), exc.message
        assert exc.phase == "obstacle_removal"
    else:
        raise AssertionError("expected the failure")

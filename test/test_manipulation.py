"""Phase I: Alg. 1 with a fake feasibility oracle, blocked kinds and the obstacle-removal hook,
time limit / cancel / progress, and end-to-end plans that pass the independent checker."""
import numpy as np
import pytest

from segman_ros.core import planner
from segman_ros.core.checker import check_plan
from segman_ros.core.errors import NoSolutionError, PlanningCanceled, PlanningError, PlanningTimeout
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase1 import adaptive_subgoals, paths
from segman_ros.core.phase1.object_path import in_goal
from segman_ros.core.phases import Outcome, RelocationSegment
from segman_ros.core.scene import Pose2D, load_builtin_scene, scene_from_dict

# ----------------------------------------------------------------------------- Alg. 1

class Oracle:
    def __init__(self, rule):
        self.rule = rule
        self.calls = []

    def __call__(self, p_prev, p_i):
        self.calls.append((p_prev, p_i))
        return self.rule(p_prev, p_i)


def test_first_subgoal_is_the_last_waypoint():
    o = Oracle(lambda a, b: True)
    out = adaptive_subgoals(10, 3, o)
    assert out.success and out.reached == [9] and o.calls == [(0, 9)]


def test_step_halving_and_doubling():
    # Feasible whenever the subgoal is at most 3 waypoints ahead; theta = 3 (traced by hand).
    o = Oracle(lambda a, b: b - a <= 3)
    out = adaptive_subgoals(17, 3, o)
    assert o.calls == [(0, 16), (0, 8), (0, 4), (0, 2), (2, 4), (4, 6), (6, 10), (6, 8), (8, 10),
                       (10, 12), (12, 16), (12, 14), (14, 16)]
    assert out.success and out.reached == [2, 4, 6, 8, 10, 12, 14, 16]


def test_threshold_counts_consecutive_successes_only():
    # theta = 2: the step doubles after every second success in a row, and only then.
    o = Oracle(lambda a, b: b - a <= 2)
    adaptive_subgoals(9, 2, o)
    assert o.calls == [(0, 8), (0, 4), (0, 2), (2, 4), (4, 8), (4, 6), (6, 8)]


def test_failure_at_step_one_reports_where_the_object_is():
    o = Oracle(lambda a, b: False)
    out = adaptive_subgoals(5, 3, o)
    assert not out.success and out.stuck == 0 and o.calls == [(0, 4), (0, 2), (0, 1)]
    wall = Oracle(lambda a, b: b <= 3)
    out = adaptive_subgoals(9, 3, wall)
    assert wall.calls == [(0, 8), (0, 4), (0, 2), (2, 4), (2, 3), (3, 4)]
    assert not out.success and out.stuck == 3 and out.reached == [2, 3]


def test_done_ends_the_path_after_a_feasible_subgoal():
    o = Oracle(lambda a, b: b - a <= 2)
    out = adaptive_subgoals(9, 3, o, done=lambda: len(o.calls) >= 3 and o.calls[-1] == (0, 2))
    assert out.success and out.reached == [2] and o.calls == [(0, 8), (0, 4), (0, 2)]


def test_trivial_paths():
    assert adaptive_subgoals(1, 3, Oracle(lambda a, b: False)).success
    o = Oracle(lambda a, b: True)
    assert adaptive_subgoals(2, 3, o).reached == [1] and o.calls == [(0, 1)]


# ----------------------------------------------------------------------------- scenes

def _scene(gap_blocker=False, gap=0.6, agent=(-0.5, 0.9), relocatable=None, enclose_agent=False):
    """A room split at x = 0 with a gap of ``gap`` around y = 0; goal object left, goal right."""
    length = 1.5 - gap / 2
    walls = [{"id": "lower", "x": 0.0, "y": -1.5 + length / 2, "size": [0.05, length]},
             {"id": "upper", "x": 0.0, "y": 1.5 - length / 2, "size": [0.05, length]}]
    if enclose_agent:
        ax, ay = agent
        walls += [{"id": "cage_n", "x": ax, "y": ay + 0.2, "size": [0.5, 0.05]},
                  {"id": "cage_s", "x": ax, "y": ay - 0.2, "size": [0.5, 0.05]},
                  {"id": "cage_w", "x": ax - 0.25, "y": ay, "size": [0.05, 0.45]},
                  {"id": "cage_e", "x": ax + 0.25, "y": ay, "size": [0.05, 0.45]}]
    objects = [{"id": "obj", "x": -1.0, "y": 0.0, "size": [0.2, 0.2]}]
    if gap_blocker:
        objects.append({"id": "block", "x": 0.0, "y": 0.0, "size": [0.2, 0.5]})
    data = {"name": "split", "bounds": {"x_min": -1.5, "x_max": 1.5, "y_min": -1.5, "y_max": 1.5},
            "agent": {"x": agent[0], "y": agent[1], "radius": 0.1}, "goal_object": "obj",
            "goal": {"x": 1.0, "y": 0.0, "size": [0.1, 0.1]}, "walls": walls, "objects": objects}
    if relocatable is not None:
        data["relocatable"] = relocatable
    return scene_from_dict(data)


def test_open_gap_is_solved_and_checked():
    scene = _scene()
    plan = planner.plan(scene, seed=1)
    report = check_plan(scene, plan)
    assert report.ok, report.summary()
    assert plan.pick_and_place_count >= 1 and plan.steps[-1].object_id == "obj"
    assert not any(s.obstacle_relocation for s in plan.steps)
    stats = plan.statistics
    assert plan.reference_pick_and_place_count >= stats.outer_iterations + stats.feasible_segments - 1


def test_object_blocked_with_nothing_relocatable():
    scene = _scene(gap=0.16)  # the object (0.2 wide) cannot pass; it and the agent stay left
    with pytest.raises(NoSolutionError) as info:
        planner.plan(scene, seed=0)
    # Walls alone block it: the error says so and where (test_failure_classes.py has more).
    assert "the walls alone block the way of 'obj'" in info.value.message
    assert info.value.phase == "manipulation" and info.value.cause == "walls"
    assert abs(info.value.narrowest["x"]) < 0.1 and abs(info.value.narrowest["y"]) < 0.1


def test_object_blocked_without_obstacle_removal():
    # The block in the gap is relocatable: phase II would move it; None means no phase II at all.
    with pytest.raises(NoSolutionError) as info:
        planner.plan(_scene(gap_blocker=True), seed=0, obstacle_removal=None)
    assert Outcome.OBJECT_BLOCKED in info.value.message and info.value.phase == "manipulation"
    assert "no obstacle removal" in info.value.message
    assert planner.Planner().plan(_scene(gap_blocker=True), seed=0,
                                  obstacle_removal=Hook()).pick_and_place_count >= 2


def test_agent_blocked_with_nothing_relocatable():
    scene = _scene(enclose_agent=True, agent=(-0.8, 0.9))
    with pytest.raises(NoSolutionError) as info:
        planner.plan(scene, seed=0)
    assert "the walls close the way of the agent entirely" in info.value.message
    assert info.value.cause == "walls" and info.value.narrowest["closed"]


class Hook:
    """Relocates 'block' out of the gap along straight lines (hand-made, collision free)."""

    def __init__(self):
        self.calls = []

    def __call__(self, ctx, scene, kind):
        self.calls.append(kind)
        start = np.array([scene.agent.pose.x, scene.agent.pose.y])
        contact = np.array([-0.2, 0.0])
        approach = np.array([start, contact])
        carry = np.array([contact, [-0.6, 0.0], [-0.6, -0.8]])
        offset = (0.2, 0.0)
        place = Pose2D(-0.4, -0.8)
        seg = RelocationSegment("block", approach, carry, offset, Pose2D(0.0, 0.0), place)
        new = scene.with_object_pose("block", place).with_agent_pose(Pose2D(-0.6, -0.8))
        return [seg], new


def test_hook_relocates_and_phase_one_resumes():
    scene = _scene(gap_blocker=True)
    hook = Hook()
    plan = planner.plan(scene, seed=2, obstacle_removal=hook)
    assert hook.calls == [Outcome.OBJECT_BLOCKED]
    report = check_plan(scene, plan)
    assert report.ok, report.summary()
    assert plan.steps[0].object_id == "block" and plan.steps[0].obstacle_relocation
    assert plan.steps[-1].object_id == "obj" and not plan.steps[-1].obstacle_relocation
    assert plan.statistics.relocations == 1


def test_hook_is_not_called_when_nothing_is_relocatable():
    hook = Hook()
    with pytest.raises(NoSolutionError) as info:
        planner.plan(_scene(gap_blocker=True, relocatable=[]), seed=0, obstacle_removal=hook)
    assert hook.calls == [] and "relocatable" in info.value.message


def test_hook_may_not_move_fixed_objects():
    def cheat(ctx, scene, kind):
        return [object()], scene.with_object_pose("obj", Pose2D(0.5, 0.5))
    with pytest.raises(PlanningError) as info:
        planner.plan(_scene(gap_blocker=True), seed=0, obstacle_removal=cheat)
    assert "not relocatable" in info.value.message


def test_hook_failure_propagates():
    def give_up(ctx, scene, kind):
        raise NoSolutionError("no relocation found", phase="obstacle_removal")
    with pytest.raises(NoSolutionError) as info:
        planner.plan(_scene(gap_blocker=True), seed=0, obstacle_removal=give_up)
    assert info.value.phase == "obstacle_removal"


# ----------------------------------------------------------------------------- control

def test_time_limit_and_cancel():
    scene = load_builtin_scene("maze_easy")
    with pytest.raises(PlanningTimeout):
        planner.plan(scene, seed=0, time_limit=0.005)
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 3
    with pytest.raises(PlanningCanceled):
        planner.plan(scene, seed=0, cancel=cancel)


def test_progress_reports_phase_changes():
    seen = []
    planner.plan(load_builtin_scene("corner"), seed=0, progress=seen.append)
    phases = [p.phase for p in seen]
    assert phases[0] == "object_path" and phases[-1] == "done"
    assert {"pick", "manipulation"} <= set(phases)
    assert all(b.elapsed >= a.elapsed for a, b in zip(seen, seen[1:]))
    assert seen[-1].pick_and_places >= 1 and seen[-1].nodes_expanded == 0


# ----------------------------------------------------------------------------- end to end

@pytest.mark.parametrize("name", ["corner", "maze_easy"])
def test_builtin_scenes_plan_and_pass_the_checker(name):
    scene = load_builtin_scene(name)
    plan = planner.plan(scene, seed=0)
    report = check_plan(scene, plan)
    assert report.ok, report.summary()
    assert np.all(np.diff(plan.times) > 0)
    assert plan.pick_and_place_count <= plan.reference_pick_and_place_count


def test_same_seed_same_plan():
    scene = load_builtin_scene("corner")
    a = planner.plan(scene, seed=11).to_dict(timing=False)
    b = planner.plan(scene, seed=11).to_dict(timing=False)
    assert a == b


@pytest.mark.parametrize("seed", [0, 2])
def test_phase_one_stops_once_the_object_is_in_the_goal_region(seed):
    # O-Room seeds 0 and 2 ended with a 0.6-2.5 cm move inside the region: the carry before the
    # re-grasp for the path's last leg already delivered the object. Without refinement (which
    # would drop such a move), no move of the goal object starts with it in the region.
    scene = load_builtin_scene("o_room")
    plan = planner.plan(scene, PlannerOptions(refine=False), seed=seed)
    assert check_plan(scene, plan).ok
    goal_moves = [s for s in plan.steps if s.object_id == scene.goal_object]
    assert goal_moves and in_goal(scene, (goal_moves[-1].place_pose.x, goal_moves[-1].place_pose.y))
    assert not any(in_goal(scene, (s.pick_pose.x, s.pick_pose.y)) for s in goal_moves)


def test_straight_means_forward_along_one_line():
    assert paths.is_straight(np.array([[0.0, 0.0], [0.5, 0.5], [1.0, 1.0]]))
    assert not paths.is_straight(np.array([[0.0, 0.0], [0.5, 0.6], [1.0, 1.0]]))
    assert not paths.is_straight(np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [1.0, 1.0]]))
    assert not paths.is_straight(np.array([[0.3, 0.3], [0.3, 0.3]]))


@pytest.mark.parametrize("seed", [0, 1])
def test_maze_hard_within_the_authors_pick_and_place_count(seed):
    # The turn into the goal room takes a re-grasp every ~3 cm; the authors' code takes 14
    # pick-and-place actions on this task (shared/notes/segman-reference-behaviour.md).
    scene = load_builtin_scene("maze_hard")
    plan = planner.plan(scene, seed=seed)
    report = check_plan(scene, plan)
    assert report.ok, report.summary()
    assert plan.pick_and_place_count <= 14
    assert plan.statistics.straight_carries > 0


def test_densified_segments_keep_their_waypoints():
    path = np.array([[0.0, 0.0], [0.0503, 0.0], [0.0503, 0.1], [0.2, 0.13]])
    dense, marks = paths.densify_marked(path, 0.001)
    assert np.array_equal(dense[marks], path)
    assert np.hypot(*np.diff(dense, axis=0).T).max() <= 0.001 + 1e-12
    # A stretch from inside the first segment: its start, then the waypoints, then its end.
    part = paths.waypoints_between(dense, marks, 10, 60)
    assert np.array_equal(part, np.vstack([dense[10], path[1], dense[60]]))
    assert np.array_equal(paths.waypoints_between(dense, marks, 0), path)

"""Phase II wired into the planner: end-to-end plans the checker accepts, the request's list of
relocatable objects, cancellation, relocations that never end in collision, free-space grids."""
import dataclasses
import math
import threading
import time

import numpy as np
import pytest
from search_fixtures import box_body, make_scene

from segman_ros.core import checker, planner
from segman_ros.core.context import RunContext
from segman_ros.core.errors import NoSolutionError, PlanningCanceled, PlanningTimeout
from segman_ros.core.geometry import ClearanceField, Footprint
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase2 import obstacle_removal
from segman_ros.core.phase2.freegrid import FreeGrid
from segman_ros.core.phase2.search.forest import Relocation
from segman_ros.core.phase2.search.occupancy import sample_placements
from segman_ros.core.phases import Outcome
from segman_ros.core.plan import Plan, Statistics, TrajectoryBuilder
from segman_ros.core.scene import load_builtin_scene


def relocated(plan):
    return [s.object_id for s in plan.steps if s.obstacle_relocation]


# ----------------------------------------------------------------------------- end to end

def test_two_blocks_plan_relocates_an_obstacle_and_passes_the_checker():
    scene = load_builtin_scene("two_blocks")
    seen = []
    plan = planner.plan(scene, seed=0, time_limit=60, progress=seen.append)
    report = checker.check_plan(scene, plan)
    assert report.ok, report.summary()
    moved = relocated(plan)
    assert moved and set(moved) <= set(scene.relocatable)
    assert plan.steps[-1].object_id == "obj" and not plan.steps[-1].obstacle_relocation
    assert plan.pick_and_place_count <= 4  # the authors' code needs 4 here
    assert plan.statistics.relocations == len(moved)
    # The search's feedback went through the plan's progress callback, counted in the statistics.
    search = [p for p in seen if isinstance(p, obstacle_removal.SearchProgress)]
    assert search and {p.phase for p in search} == {"obstacle_removal"}
    assert [p.nodes_expanded for p in search] == sorted(p.nodes_expanded for p in search)
    assert plan.statistics.search_nodes_expanded == search[-1].nodes_expanded >= 1
    assert all(math.isfinite(p.best_score) and p.search_elapsed >= 0.0 for p in search)


def test_same_seed_same_plan():
    scene = load_builtin_scene("two_blocks")
    a, b = (planner.plan(scene, seed=3, time_limit=60) for _ in range(2))
    assert np.array_equal(a.agent, b.agent) and a.carried == b.carried
    assert [(s.object_id, s.place_pose) for s in a.steps] == [(s.object_id, s.place_pose) for s in b.steps]


def test_lock_moves_the_composite_as_one_body():
    scene = load_builtin_scene("lock")
    plan = planner.plan(scene, seed=0, time_limit=90)
    report = checker.check_plan(scene, plan)
    assert report.ok, report.summary()
    # obj1 (three boxes) is carried like any other body: the checker walks all its boxes.
    assert "obj1" in relocated(plan)
    assert set(relocated(plan)) <= set(scene.relocatable)


# ----------------------------------------------------------------------------- relocatable list

def test_hook_with_nothing_relocatable_reports_why():
    scene = load_builtin_scene("two_blocks")
    closed = dataclasses.replace(scene, relocatable=())
    ctx = RunContext(PlannerOptions(), 0, 30.0)
    with pytest.raises(NoSolutionError) as err:
        obstacle_removal.remove_obstacles(ctx, closed, Outcome.OBJECT_BLOCKED)
    assert err.value.phase == "obstacle_removal"
    assert "no relocatable obstacle" in err.value.message
    # Through the planner the request fails before any search, naming phase I's blockage.
    with pytest.raises(NoSolutionError) as err:
        planner.plan(closed, seed=0, time_limit=30)
    assert err.value.phase == "manipulation" and "no object is relocatable" in err.value.message


def test_only_listed_objects_move():
    scene = load_builtin_scene("two_blocks")
    only = dataclasses.replace(scene, relocatable=("obj2",))
    plan = planner.plan(only, seed=0, time_limit=60)
    assert checker.check_plan(only, plan).ok
    assert set(relocated(plan)) == {"obj2"}
    # Nothing else moved: every object but obj2 and the goal object ends where it started.
    for body in only.objects:
        if body.id not in ("obj", "obj2"):
            start = np.array([body.pose.x, body.pose.y])
            assert np.allclose(plan.object_path(body.id, start)[-1], start)


# ----------------------------------------------------------------------------- stopping

def test_cancel_stops_the_search_within_a_second():
    scene = load_builtin_scene("lock")  # its search runs for seconds
    flag = threading.Event()
    asked = []

    def progress(info):
        if isinstance(info, obstacle_removal.SearchProgress) and not flag.is_set():
            asked.append(time.monotonic())
            flag.set()

    with pytest.raises(PlanningCanceled):
        planner.plan(scene, seed=0, time_limit=60, progress=progress, cancel=flag.is_set)
    assert asked, "the search never reported progress"
    assert time.monotonic() - asked[0] < 1.0


def test_deadline_stops_the_search():
    scene = load_builtin_scene("lock")
    with pytest.raises(PlanningTimeout):
        planner.plan(scene, seed=0, time_limit=1.0)


# ----------------------------------------------------------------------------- relocations

def _single_step_plan(scene, segment):
    b = TrajectoryBuilder((scene.agent.pose.x, scene.agent.pose.y))
    b.move(segment.approach)
    b.grasp(segment.object_id, segment.offset, True, segment.pick_pose)
    b.move(segment.carry)
    b.release(segment.place_pose)
    times, agent, carried, offsets = b.arrays()
    return Plan(scene.name, 0, times, agent, carried, offsets, list(b.steps), Statistics(), 1)


@pytest.mark.parametrize("name, object_id, kind", [("lock", "obj3", Outcome.AGENT_BLOCKED),
                                                    ("lock", "obj1", Outcome.AGENT_BLOCKED),
                                                    ("slot", "obj5", Outcome.AGENT_BLOCKED)])
def test_relocated_objects_never_end_in_collision(name, object_id, kind):
    scene = load_builtin_scene(name)
    ctx = RunContext(PlannerOptions(), 0, 60.0)
    rng = np.random.default_rng(7)
    body = scene.object(object_id)
    # LOG placements, plus points where the object cannot go at all (inside the other bodies and
    # walls, beyond the bounds): the soft position cost must still leave it collision free.
    targets = [tuple(t) for t in sample_placements(scene, object_id, None, ctx.options, rng)]
    targets += [(b.pose.x, b.pose.y) for b in scene.objects + scene.walls if b.id != object_id][:4]
    targets += [(body.pose.x + 3.0, body.pose.y), (body.pose.x, body.pose.y - 3.0)]
    moved = 0
    for target in targets:
        # A fresh problem each time: one would drop repeats of an end it has already produced.
        problem = obstacle_removal.RemovalProblem(ctx, scene, kind)
        out = problem.relocate(scene, object_id, target, rng)
        if out is None:
            continue
        new_scene, pending = out
        segment = problem.segments([Relocation(object_id, target, new_scene.object(object_id).pose,
                                               pending)])[0]
        report = checker.check_plan(scene, _single_step_plan(scene, segment))
        assert [v for v in report.violations if v.kind != "goal"] == [], report.summary()
        end = new_scene.object(object_id).pose
        assert math.hypot(end.x - segment.place_pose.x, end.y - segment.place_pose.y) < 1e-9
        moved += 1
    assert moved >= 2  # the case is exercised, not only refused


# ----------------------------------------------------------------------------- free-space grids

def test_grid_paths_keep_the_clearance_and_narrow_gaps_stay_closed():
    # Two walls leave a 0.45 m gap at x = 0; a disc of radius 0.2 passes, one of 0.24 does not.
    walls = [box_body("w1", 0.0, 1.1, 0.2, 1.75), box_body("w2", 0.0, -1.1, 0.2, 1.75)]
    scene = make_scene([box_body("g", 1.5, 1.5, 0.2, 0.2)], walls=walls)
    boxes = [b for w in walls for b in w.world_boxes()]
    for radius, open_ in ((0.2, True), (0.24, False)):
        fp = Footprint.disc(radius)
        grid = FreeGrid.for_clearance(scene, fp, [], 0.002, cache_static=False)
        a, b = grid.free_node_near((-1.0, 0.0)), grid.free_node_near((1.0, 0.0))
        assert (grid.labels[a] == grid.labels[b]) == open_
        found = grid.path(a, [b])
        assert (found is not None) == open_
        if found is not None:
            path = grid.shortcut(found[0])
            assert len(path) < len(found[0])
            field = ClearanceField.build(fp, boxes, scene.bounds)
            assert field.path_clearance(path, 0.001) >= 0.002 - 1e-9

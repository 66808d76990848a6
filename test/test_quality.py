"""Plan-quality figures (core/quality.py) of a hand-made plan, computed exactly; the bench's means."""
import math

import numpy as np
import pytest

from segman_ros.core.options import NodeOptions
from segman_ros.core.plan import Plan, Statistics, TrajectoryBuilder
from segman_ros.core.quality import carried_path_lengths, plan_quality
from segman_ros.core.scene import Pose2D
from segman_ros.core.timing import grasp_stops, time_parametrize


def _plan(goal_object="obj") -> Plan:
    """Three pick-and-places: the goal object 'obj' over a corner (1 m + 1 m, displaced sqrt 2 m),
    an obstacle 'box' relocated by 0.3 m, then 'obj' again by 0.5 m."""
    b = TrajectoryBuilder((0.0, 0.0))
    b.move([(0, 0), (1, 0)])                                   # approach: 1 m
    b.grasp("obj", (0.1, 0.0), False, Pose2D(1.1, 0.0))
    b.move([(1, 0), (1, 1), (2, 1)])                           # carry: 2 m
    b.release(Pose2D(2.1, 1.0))
    b.move([(2, 1), (2, 2)])                                   # 1 m
    b.grasp("box", (0.0, 0.2), True, Pose2D(2.0, 2.2))
    b.move([(2, 2), (2, 2.3)])                                 # relocation: 0.3 m
    b.release(Pose2D(2.0, 2.5))
    b.move([(2, 2.3), (2, 1)])                                 # 1.3 m
    b.grasp("obj", (0.1, 0.0), False, Pose2D(2.1, 1.0))
    b.move([(2, 1), (2, 0.5)])                                 # carry: 0.5 m
    b.release(Pose2D(2.1, 0.5))
    times, agent, carried, offsets = b.arrays()
    return Plan("hand", 0, times, agent, carried, offsets, b.steps, Statistics(), 3, goal_object=goal_object)


def test_figures_of_a_hand_made_plan():
    q = plan_quality(_plan())
    assert (q.pick_and_place_count, q.obstacle_relocations) == (3, 1)
    assert q.goal_object_path_length == pytest.approx(2.5)
    assert q.object_path_length == pytest.approx(2.8)
    assert carried_path_lengths(_plan()) == pytest.approx({"obj": 2.5, "box": 0.3})
    assert q.agent_path_length == pytest.approx(1 + 2 + 1 + 0.3 + 1.3 + 0.5)
    assert q.min_displacement == pytest.approx(0.3)
    assert q.median_displacement == pytest.approx(0.5)   # of sqrt 2, 0.3 and 0.5
    assert sorted(q.to_dict()) == sorted(["pick_and_place_count", "obstacle_relocations",
                                          "goal_object_path_length", "object_path_length", "agent_path_length",
                                          "trajectory_duration", "min_displacement", "median_displacement"])


def test_duration_is_the_node_timing_resting_at_every_grasp_and_release():
    plan = _plan()
    # Points: 0 start, 1 (1,0), 2 grasp, 3 (1,1), 4 (2,1), 5 release, 6 (2,2), 7 grasp, 8 (2,2.3),
    # 9 release, 10 (2,1), 11 grasp, 12 (2,0.5), 13 release.
    assert plan.carried[2] == "obj" and plan.carried[5] == "" and plan.carried[13] == ""
    stops = {1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13}
    assert grasp_stops(plan.carried) == stops
    node = NodeOptions()
    expected = time_parametrize(plan.agent, stops, node.max_velocity, node.max_acceleration)[0][-1]
    assert plan_quality(plan).trajectory_duration == pytest.approx(expected)
    slower = time_parametrize(plan.agent, stops, 0.2, 0.3)[0][-1]
    assert slower > expected
    assert plan_quality(plan, max_velocity=0.2, max_acceleration=0.3).trajectory_duration == pytest.approx(slower)


def test_the_scene_names_the_goal_object_when_the_plan_does_not():
    class SceneStub:
        goal_object = "box"
    plan = _plan(goal_object="")
    assert plan_quality(plan).goal_object_path_length == 0.0
    assert plan_quality(plan, SceneStub()).goal_object_path_length == pytest.approx(0.3)


def test_a_plan_without_pick_and_place():
    b = TrajectoryBuilder((0.0, 0.0))
    b.move([(0, 0), (0.3, 0.4)])
    times, agent, carried, offsets = b.arrays()
    q = plan_quality(Plan("empty", 0, times, agent, carried, offsets, [], Statistics(), 0))
    assert (q.pick_and_place_count, q.min_displacement, q.median_displacement) == (0, 0.0, 0.0)
    assert q.agent_path_length == pytest.approx(0.5) and q.object_path_length == 0.0
    assert "no pick-and-place" in q.summary()


def test_bench_means_per_task_and_the_lowest_displacement():
    from segman_ros.cli import bench
    q1 = plan_quality(_plan()).to_dict()
    q2 = dict(q1, agent_path_length=1.0, min_displacement=0.1, obstacle_relocations=0)
    records = [{"task": "corner", "seed": s, "success": True, "time_s": 1.0, "pnp": 3, "quality": q}
               for s, q in enumerate([q1, q2])]
    records.append({"task": "corner", "seed": 2, "success": False, "time_s": None, "pnp": None, "failure": "x"})
    (row,) = bench.summarise(records, ["corner"])
    assert row["agent_path_length"] == pytest.approx((6.1 + 1.0) / 2)
    assert row["min_displacement"] == pytest.approx((0.3 + 0.1) / 2) and row["min_displacement_min"] == 0.1
    assert row["obstacle_relocations"] == 0.5 and row["levit"] == (100, 2.0)
    text = bench.quality_table([row])
    assert "Corner" in text and " 3.7 " in text and " 2.0 " in text and " 10.0 " in text  # SeGMan, Levit, 10 cm
    assert math.isclose(row["trajectory_duration"], q1["trajectory_duration"])


def test_levit_counts_are_the_papers_random_column():
    from segman_ros.cli import bench
    assert set(bench.LEVIT) == set(bench.PAPER)
    assert bench.LEVIT["maze_hard"] is None and bench.LEVIT["wall_hard"] is None
    assert {t: bench.LEVIT[t][1] for t in ("maze_easy", "o_room", "pcg_1", "pcg_2", "two_blocks", "wall")} == \
        {"maze_easy": 3.2, "o_room": 3.8, "pcg_1": 3.1, "pcg_2": 3.0, "two_blocks": 2.3, "wall": 5.3}


def test_scene_bench_rows_carry_the_quality_means():
    from segman_ros.cli import bench_scenes
    q = plan_quality(_plan()).to_dict()
    rows = bench_scenes.summarise([{"task": "g/grid_0.yaml", "family": "grid", "seed": 0, "success": True,
                                    "time_s": 1.0, "pnp": 3, "solution_pnp": 4, "quality": q}])
    assert rows[0]["goal_object_path_length"] == pytest.approx(2.5) and rows[0]["at_or_below_bound"] == 1
    assert "grid" in bench_scenes.table(rows)
    assert np.isfinite(rows[0]["trajectory_duration"])

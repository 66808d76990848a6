"""One small scene per failure class of issue 11, each planned and checked: a goal region in a
pocket against a wall, a goal region in a corner, a zero-slack passage with a start touching a
wall, a way blocked by walls alone (with its message); and what a failure leaves behind."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from planning import solved as _solved

from segman_ros.core import planner
from segman_ros.core.checker import check_plan
from segman_ros.core.errors import NoSolutionError, error_from_dict
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import scene_from_dict

ROOT = Path(__file__).resolve().parents[1]

OUTER = [{"id": "outwall_right", "x": 0.0, "y": -2.0, "size": [4.1, 0.1]},
         {"id": "outwall_back", "x": 2.0, "y": 0.0, "size": [0.1, 4.1]},
         {"id": "outwall_left", "x": 0.0, "y": 2.0, "size": [4.1, 0.1]},
         {"id": "outwall_front", "x": -2.0, "y": 0.0, "size": [0.1, 4.1]}]


def _room(name, goal, extra_walls=(), agent=(0.6, 0.2), objects=None, relocatable=None):
    """The 3.9 m room of corner.yaml (outer walls only), a 0.2 m goal object at (-0.5, -0.5)."""
    data = {"name": name, "bounds": {"x_min": -1.95, "x_max": 1.95, "y_min": -1.95, "y_max": 1.95},
            "agent": {"x": agent[0], "y": agent[1], "radius": 0.2}, "goal_object": "obj", "goal": goal,
            "walls": OUTER + list(extra_walls),
            "objects": objects or [{"id": "obj", "x": -0.5, "y": -0.5, "size": [0.2, 0.2]}]}
    if relocatable is not None:
        data["relocatable"] = relocatable
    return scene_from_dict(data)


def _split(gap_low, gap_high, agent=(0.8, 0.0), objects=None):
    """The room split by a wall at x = 0.4 (0.1 thick) with one gap from ``gap_low`` to ``gap_high``
    in y; the agent right of it, the goal object left, the goal region right."""
    lower = gap_low + 1.95
    upper = 1.95 - gap_high
    walls = [{"id": "split_a", "x": 0.4, "y": -1.95 + lower / 2, "size": [0.1, lower]},
             {"id": "split_b", "x": 0.4, "y": 1.95 - upper / 2, "size": [0.1, upper]}]
    return _room("split", {"x": 1.5, "y": 1.5, "size": [0.3, 0.3]}, walls, agent,
                 objects or [{"id": "obj", "x": -1.0, "y": 0.0, "size": [0.2, 0.2]}])



@pytest.mark.parametrize("seed", [0, 1])
def test_goal_region_against_a_wall(seed):
    # The region's centre (-0.6, 1.8) lies above a block where the agent cannot touch the object;
    # elsewhere in the region it can (the first scene).
    scene = _room("pocket", {"x": -0.6, "y": 1.8, "size": [0.35, 0.35]},
                  [{"id": "block", "x": -0.6, "y": 1.4, "size": [0.4, 0.4]}])
    plan = _solved(scene, seed)
    end = plan.steps[-1].place_pose
    assert scene.goal.contains(end.x, end.y) and abs(end.x + 0.6) > 0.01


def test_goal_region_in_a_corner():
    scene = _room("corner_goal", {"x": -1.8, "y": 1.8, "size": [0.35, 0.35]},
                  [{"id": "block", "x": -1.4, "y": 1.8, "size": [0.4, 0.4]}])
    plan = _solved(scene)
    end = plan.steps[-1].place_pose
    assert scene.goal.contains(end.x, end.y)


@pytest.mark.parametrize("seed", [0, 1])
def test_zero_slack_passage_and_touching_start_are_planned(seed):
    # The room split by a wall with one 0.4 m gap, agent (radius 0.2) exactly touching the wall on
    # one side, object on the other: contact is not collision, so the scene is valid and, by
    # default, solved. The first attempt (2 mm margins) fails; the contact-tight retry plans for a
    # smaller agent and repairs that plan for the real one: the agent passes the gap on its centre
    # line, touching both sides, and never penetrates beyond the checker's tolerance.
    scene = _split(-0.15, 0.25, agent=(0.65, -0.6))
    assert PlannerOptions().tight_retry
    plan = _solved(scene, seed)
    through = plan.agent[np.abs(plan.agent[:, 0] - 0.4) < 0.04]
    assert len(through) and np.abs(through[:, 1] - 0.05).max() < 0.001   # the gap's centre line
    report = check_plan(scene, plan)
    assert report.max_penetration < 0.5 * PlannerOptions().check_tolerance


@pytest.mark.parametrize("seed", [1, 3])
def test_zero_slack_maze_with_touching_start_is_planned(seed):
    # A generated maze whose corridors are exactly the agent's width (slack 0), the agent starting
    # in one, touching both walls: solved by default and checked; without the retry it is not.
    from segman_ros.core import geometry
    from segman_ros.core.generate import generate

    scene = generate("maze", seed, {"cells": 4, "slack": 0.0}, check=False).scene
    a = scene.agent
    assert abs(geometry.disc_body_signed_distance(a.pose.x, a.pose.y, a.radius, scene.wall_boxes())) < 1e-9
    _solved(scene)
    with pytest.raises(NoSolutionError):
        planner.plan(scene, PlannerOptions(tight_retry=False), seed=0, time_limit=30)


def test_zero_slack_passage_is_named_without_the_retry():
    # With the retry off, the planner keeps its 2 mm margins and does not pass; the error says that
    # the passage is exactly as wide as the agent, where it is, and how to plan with contact.
    scene = _split(-0.15, 0.25, agent=(0.65, -0.6))
    with pytest.raises(NoSolutionError) as info:
        planner.plan(scene, PlannerOptions(tight_retry=False), seed=0, time_limit=30)
    e = info.value
    assert e.cause == "margin" and "only in contact with the walls" in e.message and "tight_retry" in e.message
    assert abs(e.narrowest["width"] - 0.4) < 0.015 and abs(e.narrowest["x"] - 0.4) < 0.25
    assert e.planning_time is not None and e.planning_time < 30


def test_walls_alone_block_the_way():
    # A 0.3 m gap for a 0.4 m agent: the walls block it, not the movable box obj1.
    scene = _split(-0.15, 0.15, objects=[{"id": "obj", "x": -1.0, "y": 0.0, "size": [0.2, 0.2]},
                                         {"id": "obj1", "x": -1.0, "y": -1.2, "size": [0.3, 0.3]}])
    with pytest.raises(NoSolutionError) as info:
        planner.plan(scene, seed=0)
    e = info.value
    assert e.message.startswith("the walls alone block the way of the agent to the goal object 'obj'")
    assert "obj1" not in e.message and e.cause == "walls"
    n = e.narrowest
    assert abs(n["x"] - 0.4) < 0.1 and abs(n["y"]) < 0.1
    assert abs(n["width"] - 0.3) < 0.015 and n["needed"] == pytest.approx(0.4) and n["clearance"] == 0.0
    assert "0.300 m wide, the agent needs 0.400 m (clearance asked 0.000 m)" in e.message
    again = error_from_dict(json.loads(json.dumps(e.to_dict())))
    assert again.narrowest == n and again.cause == "walls" and again.message == e.message


def test_clearance_is_kept_and_named_when_it_cannot_be():
    # A 0.5 m gap: passable with contact, not with a clearance of 0.1 m (it needs 0.6 m).
    scene = _split(-0.15, 0.35)
    options = PlannerOptions(clearance=0.1)
    with pytest.raises(NoSolutionError) as info:
        planner.plan(scene, options, seed=0)
    e = info.value
    assert e.cause == "clearance" and "cannot be solved with clearance 0.100 m" in e.message
    assert abs(e.narrowest["width"] - 0.5) < 0.015 and e.narrowest["needed"] == pytest.approx(0.6)
    # With 0.04 m it can, and the agent keeps that clearance from the walls all along.
    options = PlannerOptions(clearance=0.04)
    plan = _solved(scene, options=options)
    from segman_ros.core import geometry
    walls = scene.wall_boxes()
    d = min(geometry.disc_body_signed_distance(float(x), float(y), 0.2, walls) for x, y in plan.agent[::3])
    assert d >= 0.04 - 0.002


def test_phase_one_says_where_it_got_stuck():
    # A small region at the pocket's centre, where the agent cannot touch the object: phase I runs
    # out of outer iterations and says where the object got stuck and why.
    scene = _room("pocket", {"x": -0.6, "y": 1.8, "size": [0.05, 0.05]},
                  [{"id": "block", "x": -0.6, "y": 1.4, "size": [0.4, 0.4]}])
    with pytest.raises(NoSolutionError) as info:
        planner.plan(scene, PlannerOptions(max_outer_iterations=3), seed=0, time_limit=60)
    e = info.value
    assert "goal not reached in 3 outer iterations: 'obj' got stuck at (" in e.message, e.message
    assert e.cause in ("no_reachable_contact", "subgoal_infeasible", "no_object_path")
    assert e.cause.replace("_", " ") in e.message
    assert len(e.stuck_at) == 2 and e.object_path and len(e.object_path[0]) == 2


def test_segman_plan_failure_writes_json_picture_and_time(tmp_path):
    import subprocess
    scene = _split(-0.15, 0.15)
    from segman_ros.core.scene import dump_scene
    f = tmp_path / "walls.yaml"
    f.write_text(dump_scene(scene))
    out = tmp_path / "new" / "out"
    r = subprocess.run([sys.executable, "-m", "segman_ros.cli.main", "plan", str(f), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "planning time" in r.stdout and "walls alone" in r.stdout
    data = json.loads((out / "plan.json").read_text())
    assert data["success"] is False and data["code"] == "NO_SOLUTION" and data["phase"] == "manipulation"
    assert data["planning_time"] > 0 and data["narrowest"]["width"] == pytest.approx(0.3, abs=0.015)
    assert data["stuck_at"] == [-1.0, 0.0] and "object_path" in data
    assert (out / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_convert_scenes_default_relocatable():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import convert_scenes
    finally:
        sys.path.pop(0)
    assert convert_scenes.relocatable_ids({}, ["obj", "a", "b"], "obj") == ["a", "b"]
    assert convert_scenes.relocatable_ids({"planner_obs_list": []}, ["obj", "a"], "obj") == []
    assert convert_scenes.relocatable_ids({"planner_obs_list": ["a", "zz"]}, ["obj", "a"], "obj") == ["a"]

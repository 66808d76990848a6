"""``segman generate``: puzzles solvable by construction, deterministic per seed; ``segman bench
--scenes`` over generated scenes. Fast, no ROS."""
import json
import subprocess
import sys

import pytest
from conftest import ROOT

from segman_ros.cli import generate as generate_cli
from segman_ros.core import checker
from segman_ros.core.generate import FAMILIES, generate
from segman_ros.core.generate.world import World
from segman_ros.core.options import PlannerOptions
from segman_ros.core.plan import Plan
from segman_ros.core.scene import load_scene

# small versions of each family (the defaults of the big ones take seconds)
SMALL = {"grid": {"cells": 7}, "rooms": {"rooms": 2, "room_size": 1.2}, "maze": {"cells": 4},
         "clutter": {"size": 4.0, "boxes": 12},
         "warehouse": {"size": 6.0, "boxes": 12, "reach": 3.0, "obstacle_moves": 3}}


def _write(family, seed, out, options=None, check=True):
    # check=False skips the per-move checker runs (the output is the same; the test checks the result)
    gen = generate(family, seed, SMALL[family] if options is None else options, check=check)
    scene_path, sol_path = generate_cli.write(gen, out, picture=False)
    return gen, scene_path, sol_path


@pytest.mark.parametrize("family", FAMILIES)
def test_family_is_deterministic_loads_and_its_solution_passes_the_checker(family, tmp_path):
    gen, scene_path, sol_path = _write(family, 3, tmp_path / "a")
    _, scene_again, sol_again = _write(family, 3, tmp_path / "b", check=False)
    assert scene_path.read_bytes() == scene_again.read_bytes()
    assert sol_path.read_bytes() == sol_again.read_bytes()
    scene = load_scene(scene_path)                      # loads and validates
    data = json.loads(sol_path.read_text())
    plan = Plan.from_dict(data)
    report = checker.check_plan(scene, plan, PlannerOptions())
    assert report.ok, report.summary()
    bound = data["generator"]["pnp_bound"]
    assert bound == plan.pick_and_place_count >= 1
    assert f"pnp_bound: {bound}" in scene_path.read_text()
    goal = scene.object(scene.goal_object)
    assert not scene.goal.contains(goal.pose.x, goal.pose.y), "the scramble left the goal object at its goal"
    # a different seed, a different puzzle
    _, other, _ = _write(family, 4, tmp_path / "c", check=False)
    assert other.read_bytes() != scene_path.read_bytes()


@pytest.mark.parametrize("slack", [0.0, 0.07])
def test_grid_corridors_are_agent_wide_plus_the_slack(slack, tmp_path):
    gen, scene_path, sol_path = _write("grid", 1, tmp_path, {"cells": 7, "slack": slack, "radius": 0.15})
    scene = load_scene(scene_path)
    assert scene.agent.radius == 0.15
    walls = [w.boxes[0] for w in scene.walls]
    assert min(min(b.size_x, b.size_y) for b in walls) == pytest.approx(0.3 + slack)
    assert checker.check_plan(scene, Plan.from_dict(json.loads(sol_path.read_text()))).ok


def test_zero_slack_corridor_is_passable_and_contact_is_not_collision():
    # a wall with a gap exactly the agent's diameter: the lattice walk goes through it
    w = World((0, 2, 0, 2), 0.2, 0.1, (0.0, 0.0),
              walls=[(0.4, 1.0, 0.4, 0.05), (1.6, 1.0, 0.4, 0.05)],   # gap x 0.8..1.2
              movables={"obj": (1.0, 1.7, 0.1, 0.1)}, goal_object="obj", agent=(1.0, 0.3))
    node, he, ve = w.walk_masks()
    from segman_ros.core.generate.world import bfs
    start = w.connect(w.agent, node)
    contact = w.connect((1.0, 1.7 - 0.1 - 0.2), node)
    dist, _ = bfs(node, he, ve, start[0])
    assert dist[contact[0]] < float("inf")
    assert w.agent_ok((1.0, 1.0)) and not w.agent_ok((1.0 + 1e-4, 1.0))


def test_bench_scenes_over_two_tiny_generated_scenes(tmp_path):
    scenes = tmp_path / "scenes"
    for seed in (0, 1):
        _write("grid", seed, scenes, {"cells": 5, "slack": 0.05, "boxes": 1, "goal_moves": 1,
                                      "obstacle_moves": 1})
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, "-m", "segman_ros.cli.main", "bench", "--scenes", str(scenes),
                        "--runs", "1", "--timeout", "10", "--json", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode in (0, 1), r.stdout + r.stderr
    records = json.loads(out.read_text())
    assert len(records) == 2
    for rec in records:
        assert rec["family"] == "grid" and rec["solution_pnp"] >= 1 and rec["seed"] == 0
        assert {"task", "success", "time_s", "pnp", "failure"} <= set(rec)
        assert rec["success"] or rec["failure"]
    assert "family" in r.stdout and "grid" in r.stdout

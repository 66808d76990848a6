"""``segman plan`` and ``segman bench`` end to end, and the plan's JSON round trip."""
import json
import subprocess
import sys

import numpy as np
from conftest import ROOT

from segman_ros.core import planner
from segman_ros.core.plan import Plan
from segman_ros.core.scene import load_builtin_scene


def _segman(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "segman_ros.cli.main", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_plan_json_round_trip_is_exact():
    plan = planner.plan(load_builtin_scene("corner"), seed=4)
    data = json.loads(json.dumps(plan.to_dict()))
    again = Plan.from_dict(data)
    assert again.to_dict() == plan.to_dict()
    assert np.array_equal(again.agent, plan.agent) and again.carried == plan.carried


def test_segman_plan_writes_json_and_picture(tmp_path):
    r = _segman("plan", "corner", "--seed", "1", "--out", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "pick-and-place" in r.stdout and "plan OK" in r.stdout
    data = json.loads((tmp_path / "plan.json").read_text())
    assert data["seed"] == 1 and data["check"]["ok"] and data["pick_and_place_count"] == len(data["steps"])
    assert Plan.from_dict(data).pick_and_place_count == data["pick_and_place_count"]
    from segman_ros.core.quality import plan_quality
    assert data["quality"] == plan_quality(Plan.from_dict(data)).to_dict()   # the figures of the plan written
    assert data["quality"]["pick_and_place_count"] == data["pick_and_place_count"]
    assert "quality: " in r.stdout and "s of motion" in r.stdout
    png = (tmp_path / "plan.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_segman_plan_takes_a_scene_file_and_reports_bad_ones(tmp_path):
    scene_file = ROOT / "config" / "scenes" / "wall_easy.yaml"
    r = _segman("plan", str(scene_file), "--out", str(tmp_path), "--no-picture")
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "plan.json").exists() and not (tmp_path / "plan.png").exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\n")
    r = _segman("plan", str(bad), "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "bounds" in r.stderr


def test_segman_bench_runs_each_plan_in_its_own_process(tmp_path):
    out = tmp_path / "bench.json"
    r = _segman("bench", "--tasks", "corner", "--runs", "2", "--json", str(out), "--timeout", "60")
    assert r.returncode == 0, r.stdout + r.stderr
    records = json.loads(out.read_text())
    assert [(x["task"], x["seed"], x["success"]) for x in records] == [("corner", 0, True), ("corner", 1, True)]
    assert all(x["pnp"] >= 1 and x["time_s"] > 0 and x["failure"] == "" for x in records)
    assert "Corner" in r.stdout and "0.62" in r.stdout  # our row beside the paper's mean
    assert all(x["quality"]["pick_and_place_count"] == x["pnp"] and x["quality"]["agent_path_length"] > 0
               for x in records)
    quality_rows = r.stdout.split("Levit", 1)[1]   # the quality table follows the time table
    assert "Corner" in quality_rows and " 3.7 " in quality_rows and " 2.0 " in quality_rows
    assert out.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    assert "2/2" in r.stderr  # the progress bar


def test_segman_bench_rejects_unknown_tasks(tmp_path):
    r = _segman("bench", "--tasks", "no_such_task", "--json", str(tmp_path / "b.json"))
    assert r.returncode == 2 and "unknown task" in r.stderr


def test_option_values_come_from_params_file_then_set(tmp_path):
    import argparse

    from segman_ros.cli._options import option_values, planner_options
    params = tmp_path / "p.yaml"
    params.write_text("segman_planner:\n  ros__parameters:\n    record: false\n    tight_retry: false\n"
                      "    phase2:\n      min_move: 0.03\n")
    args = argparse.Namespace(params=str(params), overrides=["phase2.min_move=0.04", "seed=7"])
    # (the node-only 'record' is left out; tight_retry's default is true)
    assert option_values(args) == {"tight_retry": False, "phase2.min_move": 0.04, "seed": 7}
    options = planner_options(args)
    assert options.tight_retry is False and options.phase2.min_move == 0.04 and options.seed == 7


def test_segman_plan_and_bench_refuse_a_bad_option(tmp_path):
    for verb in (("plan", "corner", "--no-picture", "--out", str(tmp_path)), ("bench", "--tasks", "corner")):
        r = _segman(*verb, "--set", "tight_retry=banana")
        assert r.returncode == 2 and "tight_retry" in r.stderr and "banana" in r.stderr, r.stderr
        r = _segman(*verb, "--set", "nonsense")
        assert r.returncode == 2 and "KEY=VALUE" in r.stderr, r.stderr

"""The fast part of the reliability benchmark runs in CI: `segman stress --quick` must be healthy."""
import json
import subprocess

import pytest

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)


@pytest.mark.slow
@pytest.mark.timeout(660)  # the run's own limit below is 600 s
def test_quick_stress_is_healthy(tmp_path, processes):
    out = tmp_path / "stress.json"
    proc = processes.python(["-m", "segman_ros.cli.main", "stress", "--quick", "--json", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    text, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, text
    f = json.loads(out.read_text())
    assert f["sequential"]["by_code"] == {"NONE": f["sequential"]["requests"]}
    assert f["concurrent"]["answered"] == f["concurrent"]["clients"]
    assert f["worker_kill"]["answer"] == "INTERNAL"
    assert f["bags"]["written"] == f["bags"]["verified"] > 0
    assert f["burst"]["answered"] == f["burst"]["clients"] == 16
    assert f["queued"]["max_parameter_latency_ms"] < 100 and f["queued"]["cancel_latency_ms"] < 100
    assert f["queued"]["goal_accepted"] and f["queued"]["beyond_queue"] == "BUSY"
    # A +-100 m hall around Corner's contents plans within the budget (grids cover what a query
    # needs); the budget itself is tested in test_worker_memory.py.
    widest = f["memory"]["bounds"]["+-100 m"]
    assert widest["code"] == "NONE" and widest["peak_worker_rss_mb"] < f["memory"]["budget_mb"]
    assert f["unwritable_bag_dir"]["plan_returned"] and f["unwritable_bag_dir"]["recording_error"]
    assert f["memory"]["next_request"] == "NONE"
    for part in ("burst:", "max parameter latency", "peak worker RSS"):
        assert part in text

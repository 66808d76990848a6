"""The planning worker's memory budget (issue 14, item 2): a plan that does not fit in the
worker's address-space limit answers INTERNAL with a short message (no traceback), the worker
is replaced so its memory goes back, and the next plan is served."""
import dataclasses
import resource
import time

import pytest

from segman_ros.core.errors import ErrorCode, PlanningError
from segman_ros.core.options import NodeOptions, PlannerOptions
from segman_ros.core.request import BuiltinScenes, PlanRequest, make_job
from segman_ros.core.scene import Bounds, load_builtin_scene
from segman_ros.ros.faults import whole_bounds_target
from segman_ros.ros.worker import PlanWorker

pytestmark = pytest.mark.ros


class WideCorner(BuiltinScenes):
    """Corner's contents inside bounds of +-half m."""

    def __init__(self, half: float):
        self.half = half

    def builtin(self, name):
        scene = load_builtin_scene(name)
        return dataclasses.replace(scene, bounds=Bounds(-self.half, self.half, -self.half, self.half))


def job(half=None):
    scenes = WideCorner(half) if half else BuiltinScenes()
    return make_job(PlanRequest(scene_name="corner", time_limit=10.0), PlannerOptions(), scenes).to_dict()


def test_the_budget_is_a_node_parameter_of_a_few_gb():
    assert 512 <= NodeOptions().worker_memory_mb <= 4096


def test_a_plan_beyond_the_budget_is_internal_short_and_the_worker_is_replaced():
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    # The planner's own grids now cover only what a query needs (a +-100 m hall plans in a few
    # hundred MB), so this worker allocates a 1 cm grid over the whole bounds first, as they did.
    worker = PlanWorker(start_timeout=60, memory_mb=1024, target=whole_bounds_target())
    try:
        worker.start()
        first = worker.pid
        assert worker.plan(job(), time.monotonic() + 10)["steps"] is not None
        with pytest.raises(PlanningError) as caught:
            worker.plan(job(100.0), time.monotonic() + 10)  # +-100 m: 20,000 x 20,000 float64 = 3.2 GB
        error = caught.value
        assert error.code == ErrorCode.INTERNAL
        assert "memory budget (1024 MB" in error.message and "worker_memory_mb" in error.message
        assert "Traceback" not in error.message and "\n" not in error.message and len(error.message) < 200
        # The worker that ran out ended; a fresh one (under the same budget) plans again.
        assert worker.plan(job(), time.monotonic() + 10)["steps"] is not None
        assert worker.pid not in (None, first)
        limit = open(f"/proc/{worker.pid}/limits").read()
        assert str(1024 << 20) in next(line for line in limit.splitlines() if "address space" in line)
    finally:
        worker.stop(kill=True)
    assert resource.getrlimit(resource.RLIMIT_AS) == (soft, hard)  # the node's own limit is untouched

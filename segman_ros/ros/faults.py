"""Fault injection for tests and ``segman stress`` only; the node never imports this module.

``whole_bounds_target()`` is a worker whose plans allocate a grid over the whole bounds (the
memory-budget test). ``python -m segman_ros.ros.faults --stall S [node arguments]`` runs the ordinary planner node
whose worker stalls ``S`` seconds before each plan, deaf to cancel, like a planner stuck in one
long call: the node's own deadline and cancel enforcement, and kills mid-plan, can be tested with
a worker that does not cooperate. The stall is a wrapper of the worker's target
(``worker.child_main``); the production path has no switch for it.
"""
from __future__ import annotations

import argparse
import functools
import sys
import time


class StallingConnection:
    """A worker's end of the pipe that sleeps after receiving each job."""

    def __init__(self, conn, stall: float):
        self._conn, self._stall = conn, stall

    def recv(self):
        job = self._conn.recv()
        if job is not None:
            time.sleep(self._stall)
        return job

    def send(self, message) -> None:
        self._conn.send(message)


def stalled_child_main(conn, cancel_event, stall: float) -> None:
    """``worker.child_main`` with a stall before every plan."""
    from .worker import child_main
    child_main(StallingConnection(conn, stall), cancel_event)


def stalled_target(stall: float):
    """A picklable worker target that stalls ``stall`` s before every plan."""
    return functools.partial(stalled_child_main, stall=stall)


def whole_bounds_child_main(conn, cancel_event, cell: float) -> None:
    """``worker.child_main`` whose plans first allocate one float64 per ``cell`` over the whole
    bounds, as the planner's grids did before they covered only what a query needs: a planner
    that outgrows the worker's memory budget on a large floor."""
    import numpy as np

    from ..core import request
    from .worker import child_main

    run = request.PlanningJob.run

    def hungry_run(self, *args, **kwargs):
        b = self.scene.bounds
        grid = np.ones((int((b.x_max - b.x_min) / cell) + 1, int((b.y_max - b.y_min) / cell) + 1))
        try:
            return run(self, *args, **kwargs)
        finally:
            del grid

    request.PlanningJob.run = hungry_run
    child_main(conn, cancel_event)


def whole_bounds_target(cell: float = 0.01):
    """A picklable worker target whose plans allocate a ``cell`` grid over the whole bounds."""
    return functools.partial(whole_bounds_child_main, cell=cell)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="python -m segman_ros.ros.faults", description=__doc__)
    parser.add_argument("--stall", type=float, required=True, help="s each plan stalls in the worker")
    args, node_args = parser.parse_known_args(argv)
    from . import node
    return node.main([sys.argv[0], *node_args], worker_target=stalled_target(args.stall))


if __name__ == "__main__":
    # Import ourselves by name so the worker target pickles as segman_ros.ros.faults.*, not __main__.
    from segman_ros.ros import faults
    sys.exit(faults.main())

"""Fault injection for tests and ``segman stress`` only; the node never imports this module.

``python -m segman_ros.ros.faults --stall S [node arguments]`` runs the ordinary planner node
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

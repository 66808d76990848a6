"""The planning worker: a separate process that runs the core planner, so the node stays responsive
and a plan can be stopped at its deadline by ending the process.

The process is started once and kept warm (its optimizer structures are cached between plans);
after a kill (deadline, cancel that the planner did not honour in time, crash) the next plan
starts a fresh one. Neither side of this module imports rclpy.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import threading
import time
import traceback
from typing import Any, Callable

from ..core import errors
from ..core.errors import ErrorCode, PlanningError

_CANCEL_GRACE = 1.0   # s the planner gets to stop by itself after a cancel
_DEADLINE_GRACE = 0.5  # s past the deadline before the worker process is ended
# Fault injection for tests and `segman stress`: the worker sleeps this long before each plan,
# deaf to cancel, like a planner stuck in one long call. Unset in normal use.
FAULT_DELAY_ENV = "SEGMAN_FAULT_PLAN_DELAY"


def _child_main(conn, cancel_event) -> None:
    """Worker process: receive jobs, plan, send progress and the result back."""
    from ..core import planner
    from ..core.options import PlannerOptions
    from ..core.scene import scene_from_dict
    fault_delay = float(os.environ.get(FAULT_DELAY_ENV, "0") or 0)
    conn.send(("ready",))
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        cancel_event.clear()
        if fault_delay > 0:
            time.sleep(fault_delay)
        try:
            scene = scene_from_dict(job["scene"])
            options = PlannerOptions(**{k: tuple(v) if isinstance(v, list) else v
                                        for k, v in job["options"].items()})

            def progress(info) -> None:
                conn.send(("progress", dict(vars(info)) if not isinstance(info, dict) else info))

            result = planner.plan(scene, options, seed=job["seed"], time_limit=job["time_limit"],
                                  progress=progress, cancel=cancel_event.is_set)
            conn.send(("result", result.to_dict()))
        except PlanningError as exc:
            conn.send(("error", int(exc.code), exc.message, exc.phase))
        except Exception as exc:  # a planner bug: report it, keep serving
            conn.send(("error", int(ErrorCode.INTERNAL),
                       f"planner raised {type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}",
                       "internal"))


class PlanWorker:
    """Runs plans in a child process; one plan at a time (callers serialise)."""

    def __init__(self, start_timeout: float = 20.0, on_start: Callable[[int], None] | None = None):
        self._ctx = mp.get_context("spawn")
        self._start_timeout = start_timeout
        self._on_start = on_start
        self._proc = None
        self._conn = None
        self._cancel = None
        self._lock = threading.RLock()  # start() is called alone (warm-up) and inside plan()

    # -- process management
    def start(self) -> None:
        with self._lock:
            self._start_locked()

    def _start_locked(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            return
        parent, child = self._ctx.Pipe()
        self._cancel = self._ctx.Event()
        self._proc = self._ctx.Process(target=_child_main, args=(child, self._cancel),
                                       name="segman-plan-worker", daemon=True)
        self._proc.start()
        child.close()
        self._conn = parent
        if not parent.poll(self._start_timeout):
            self.stop(kill=True)
            raise PlanningError(f"planning worker did not start within {self._start_timeout} s", "worker")
        try:
            parent.recv()
        except EOFError:
            code = self._proc.exitcode
            self.stop(kill=True)
            raise PlanningError(f"planning worker died while starting (exit code {code})", "worker") from None
        if self._on_start is not None:
            self._on_start(self._proc.pid)

    def stop(self, kill: bool = False) -> None:
        proc, conn = self._proc, self._conn
        self._proc = self._conn = None
        if proc is None:
            return
        try:
            if not kill and conn is not None:
                conn.send(None)
                proc.join(2.0)
        except (OSError, BrokenPipeError):
            pass
        if proc.is_alive():
            proc.kill()  # our own child, by its handle
            proc.join(5.0)
        if conn is not None:
            conn.close()

    def _replace_killed(self) -> None:
        """End the worker now and start its successor in the background, so the next plan finds
        a warm one (starting costs a second or two of imports)."""
        self.stop(kill=True)

        def restart() -> None:
            try:
                self.start()
            except PlanningError:
                pass  # the next plan tries again and reports why
        threading.Thread(target=restart, name="segman-worker-restart", daemon=True).start()

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None else None

    # -- planning
    def plan(self, job: dict[str, Any], deadline: float, on_progress: Callable[[dict], None] | None = None,
             is_canceled: Callable[[], bool] | None = None) -> dict:
        """Run one job; return the plan's dict or raise the planner's typed error.

        ``deadline`` is a ``time.monotonic()`` instant for the whole job.
        """
        with self._lock:
            self.start()
            conn, proc = self._conn, self._proc
            job = dict(job, time_limit=max(0.05, deadline - time.monotonic()))
            conn.send(job)
            cancel_sent_at = None
            while True:
                now = time.monotonic()
                if is_canceled is not None and is_canceled() and cancel_sent_at is None:
                    self._cancel.set()
                    cancel_sent_at = now
                if cancel_sent_at is not None and now - cancel_sent_at > _CANCEL_GRACE:
                    self._replace_killed()
                    raise errors.PlanningCanceled("canceled; the planning worker was ended", "canceled")
                if now > deadline + _DEADLINE_GRACE:
                    self._replace_killed()
                    raise errors.PlanningTimeout("time limit reached; the planning worker was ended",
                                                 "timeout")
                try:
                    ready = conn.poll(0.05)
                    message = conn.recv() if ready else None
                except (EOFError, OSError):
                    code = proc.exitcode if proc.exitcode is not None else (proc.join(1.0) or proc.exitcode)
                    self._replace_killed()
                    how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                    raise PlanningError(f"planning worker crashed ({how})", "worker") from None
                if message is None:
                    continue
                kind = message[0]
                if kind == "progress" and on_progress is not None:
                    on_progress(message[1])
                elif kind == "result":
                    return message[1]
                elif kind == "error":
                    _, code, text, phase = message
                    raise _error_for(code, text, phase)


def _error_for(code: int, text: str, phase: str) -> PlanningError:
    classes = {ErrorCode.NO_SOLUTION: errors.NoSolutionError, ErrorCode.TIMEOUT: errors.PlanningTimeout,
               ErrorCode.CANCELED: errors.PlanningCanceled, ErrorCode.INVALID_OVERRIDE: errors.InvalidOverrideError,
               ErrorCode.INVALID_REQUEST: errors.InvalidRequestError}
    cls = classes.get(ErrorCode(code))
    if cls is not None:
        return cls(text, phase)
    err = PlanningError(text, phase)
    err.code = ErrorCode(code)
    return err

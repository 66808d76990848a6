"""The planning worker: a separate process that runs the core planner, so the node stays responsive
and a plan can be stopped at its deadline by ending the process.

The process is started once and kept warm (its optimizer structures are cached between plans);
after a kill (deadline, cancel that the planner did not honour in time, crash) the next plan
starts a fresh one. Neither side of this module imports rclpy.
"""
from __future__ import annotations

import logging
import multiprocessing as mp
import threading
import time
import traceback
from typing import Any, Callable

from ..core import errors
from ..core.errors import InternalError, PlanningError

log = logging.getLogger(__name__)

_CANCEL_GRACE = 1.0   # s the planner gets to stop by itself after a cancel
_DEADLINE_GRACE = 0.5  # s past the deadline before the worker process is ended


def child_main(conn, cancel_event) -> None:
    """Worker process: receive jobs (``PlanningJob.to_dict()``), plan, send progress and the
    result back. Tests wrap this target (``ros/faults.py``) to inject faults."""
    from ..core import planner as core_planner  # imported before "ready": the first plan finds it warm
    from ..core.caches import PlannerCaches
    from ..core.request import PlanningJob
    # One planner per worker, so its caches live as long as the worker and no longer.
    planner = core_planner.Planner()
    conn.send(("ready",))
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        cancel_event.clear()
        phase = ""

        def progress(info) -> None:
            nonlocal phase
            data = dict(vars(info)) if not isinstance(info, dict) else info
            phase = str(data.get("phase", "")) or phase
            conn.send(("progress", data))

        try:
            planning_job = PlanningJob.from_dict(job)
            if planner.caches.sizes != planning_job.options.caches:  # sized by the node's parameters
                planner = core_planner.Planner(PlannerCaches(planning_job.options.caches))
            result = planning_job.run(progress=progress, cancel=cancel_event.is_set, planner=planner)
            conn.send(("result", result.to_dict()))
        except PlanningError as exc:
            exc.phase, exc.origin = exc.phase or phase or "planning", exc.origin or "planner"
            conn.send(("error", exc.to_dict()))
        except Exception as exc:  # a planner bug: report it, keep serving
            error = InternalError(f"planner raised {type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}",
                                  phase=phase or "planning", origin="planner")
            conn.send(("error", error.to_dict()))


class PlanWorker:
    """Runs plans in a child process; one plan at a time (callers serialise).

    ``on_state(state, pid)`` is called with "idle" (a worker started, or finished a job),
    "planning" (a job was sent to it) and "stopped" (it ended; pid None). ``target`` is the
    child's main function (tests wrap ``child_main`` to inject faults; it must be picklable).
    """

    def __init__(self, start_timeout: float = 20.0,
                 on_state: Callable[[str, int | None], None] | None = None,
                 target: Callable = child_main):
        self._ctx = mp.get_context("spawn")
        self._start_timeout = start_timeout
        self._on_state = on_state
        self._target = target
        self._proc = None
        self._conn = None
        self._cancel = None
        self._lock = threading.RLock()  # start() is called alone (warm-up) and inside plan()

    def _state(self, state: str, pid: int | None) -> None:
        if self._on_state is not None:
            self._on_state(state, pid)

    # -- process management
    def start(self) -> None:
        with self._lock:
            self._start_locked()

    def _start_locked(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            return
        parent, child = self._ctx.Pipe()
        cancel = self._ctx.Event()
        proc = self._ctx.Process(target=self._target, args=(child, cancel), name="segman-plan-worker",
                                 daemon=True)
        proc.start()
        child.close()
        # Locals from here on: stop() (node shutdown) may clear the attributes meanwhile.
        self._proc, self._conn, self._cancel = proc, parent, cancel
        if not parent.poll(self._start_timeout):
            self.stop(kill=True)
            raise InternalError(f"planning worker did not start within {self._start_timeout} s",
                                phase="worker", origin="worker")
        try:
            parent.recv()
        except (EOFError, OSError):
            self.stop(kill=True)
            raise InternalError(f"planning worker died while starting (exit code {proc.exitcode})",
                                phase="worker", origin="worker") from None
        log.debug("planning worker started (pid %d)", proc.pid)
        self._state("idle", proc.pid)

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
        self._state("stopped", None)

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
        """The pid of the running worker process, None when there is none."""
        proc = self._proc
        return proc.pid if proc is not None and proc.is_alive() else None

    # -- planning
    def plan(self, job: dict[str, Any], deadline: float, on_progress: Callable[[dict], None] | None = None,
             is_canceled: Callable[[], bool] | None = None) -> dict:
        """Run one job (``PlanningJob.to_dict()``); return the plan's dict or raise the planner's
        typed error (of its own class, with the phase that was running and its origin).

        ``deadline`` is a ``time.monotonic()`` instant for the whole job.
        """
        with self._lock:
            self.start()
            conn, proc = self._conn, self._proc
            job = dict(job, time_limit=max(0.05, deadline - time.monotonic()))
            conn.send(job)
            self._state("planning", proc.pid)
            phase = ""
            cancel_sent_at = None
            while True:
                now = time.monotonic()
                if is_canceled is not None and is_canceled() and cancel_sent_at is None:
                    self._cancel.set()
                    cancel_sent_at = now
                if cancel_sent_at is not None and now - cancel_sent_at > _CANCEL_GRACE:
                    self._replace_killed()
                    raise errors.PlanningCanceled("canceled; the planning worker was ended",
                                                  phase=phase or "planning", origin="cancel")
                if now > deadline + _DEADLINE_GRACE:
                    self._replace_killed()
                    raise errors.PlanningTimeout("time limit reached; the planning worker was ended",
                                                 phase=phase or "planning", origin="deadline")
                try:
                    ready = conn.poll(0.05)
                    message = conn.recv() if ready else None
                except (EOFError, OSError):
                    code = proc.exitcode if proc.exitcode is not None else (proc.join(1.0) or proc.exitcode)
                    self._replace_killed()
                    how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                    raise InternalError(f"planning worker crashed ({how})", phase=phase or "planning",
                                        origin="worker") from None
                if message is None:
                    continue
                kind = message[0]
                if kind == "progress":
                    phase = str(message[1].get("phase", "")) or phase
                    if on_progress is not None:
                        on_progress(message[1])
                elif kind == "result":
                    self._state("idle", proc.pid)
                    return message[1]
                elif kind == "error":
                    self._state("idle", proc.pid)
                    raise errors.error_from_dict(message[1])

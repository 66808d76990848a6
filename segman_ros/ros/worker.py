"""The planning worker: a separate process that runs the core planner, so the node stays responsive
and a plan can be stopped at its deadline by ending the process.

The process is started once and kept warm (its optimizer structures are cached between plans);
after a kill (deadline, cancel that the planner did not honour in time, crash) the next plan
starts a fresh one. Neither side of this module imports rclpy.
"""
from __future__ import annotations

import logging
import multiprocessing as mp
import resource
import signal
import threading
import time
import traceback
from typing import Any, Callable

from ..core import errors
from ..core.errors import InternalError, PlanningError

log = logging.getLogger(__name__)

_CANCEL_GRACE = 1.0   # s the planner gets to stop by itself after a cancel
_DEADLINE_GRACE = 0.5  # s past the deadline before the worker process is ended


_SHIELDED = {signal.SIGINT}  # what the worker never takes from its terminal or process group


def memory_budget_message() -> str:
    """The short answer of a plan that ran out of the worker's memory budget."""
    soft, _hard = resource.getrlimit(resource.RLIMIT_AS)
    budget = f"{soft // (1 << 20)} MB" if soft != resource.RLIM_INFINITY else "the machine's memory"
    return (f"out of memory: the plan needs more than the planning worker's memory budget ({budget}, "
            "parameter worker_memory_mb); the worker was replaced")


def child_main(conn, cancel_event) -> None:
    """Worker process: receive jobs (``PlanningJob.to_dict()``), plan, send progress and the
    result back. Tests wrap this target (``ros/faults.py``) to inject faults.

    SIGINT is ignored here (it starts blocked, see ``PlanWorker._start_locked``): a Ctrl-C or a
    signal to the node's process group is the node's to handle, and the node ends its worker.
    A MemoryError (the address-space limit the node set, ``worker_memory_mb``) ends the plan
    with a short INTERNAL error and this process, so that its memory goes back to the system.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # SIGINT was blocked for the start (and the node blocks SIGTERM in all its threads): unblock
    # both, SIGTERM with its default action.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SHIELDED | {signal.SIGTERM})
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

        out_of_memory = False
        try:
            planning_job = PlanningJob.from_dict(job)
            if planner.caches.sizes != planning_job.options.caches:  # sized by the node's parameters
                planner = core_planner.Planner(PlannerCaches(planning_job.options.caches))
            result = planning_job.run(progress=progress, cancel=cancel_event.is_set, planner=planner)
            conn.send(("result", result.to_dict()))
        except MemoryError:
            out_of_memory = True  # answered below, once the frames that hold the memory are gone
        except PlanningError as exc:
            exc.phase, exc.origin = exc.phase or phase or "planning", exc.origin or "planner"
            conn.send(("error", exc.to_dict()))
        except Exception as exc:  # a planner bug: report it, keep serving
            error = InternalError(f"planner raised {type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}",
                                  phase=phase or "planning", origin="planner")
            conn.send(("error", error.to_dict()))
        if out_of_memory:
            planner = None
            error = InternalError(memory_budget_message(), phase=phase or "planning", origin="worker")
            try:
                conn.send(("fatal", error.to_dict()))
            except Exception:
                pass  # the node sees the pipe close: INTERNAL all the same
            return


class PlanWorker:
    """Runs plans in a child process; one plan at a time (callers serialise).

    ``on_state(state, pid)`` is called with "idle" (a worker started, or finished a job),
    "planning" (a job was sent to it) and "stopped" (it ended; pid None). ``target`` is the
    child's main function (tests wrap ``child_main`` to inject faults; it must be picklable).
    """

    def __init__(self, start_timeout: float = 20.0,
                 on_state: Callable[[str, int | None], None] | None = None,
                 target: Callable = child_main, memory_mb: int = 0):
        """``memory_mb`` > 0: the worker's address-space limit (RLIMIT_AS), set on it as it starts."""
        self._ctx = mp.get_context("spawn")
        self._memory_mb = int(memory_mb)
        self.busy = False  # a job has been sent and not yet answered
        self._closed = False
        self._ready_pid = None  # the worker that said "ready"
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
        if self._closed:
            raise InternalError("the planning worker is closed (the node is shutting down)",
                                phase="worker", origin="node")
        parent, child = self._ctx.Pipe()
        cancel = self._ctx.Event()
        proc = self._ctx.Process(target=self._target, args=(child, cancel), name="segman-plan-worker",
                                 daemon=True)
        # The child starts with SIGINT blocked (the mask survives fork and exec) and ignores it
        # once child_main runs: a Ctrl-C while it imports gives no traceback either.
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, _SHIELDED)
        try:
            proc.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        if self._memory_mb > 0:
            limit = self._memory_mb << 20
            try:
                resource.prlimit(proc.pid, resource.RLIMIT_AS, (limit, limit))
            except OSError as exc:
                log.warning("could not set the planning worker's memory budget: %s", exc)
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
        self._ready_pid = proc.pid
        log.debug("planning worker started (pid %d)", proc.pid)
        self._state("idle", proc.pid)

    def stop(self, kill: bool = False) -> None:
        proc, conn = self._proc, self._conn
        self._proc = self._conn = None
        self._cancel = None
        if proc is None:
            return
        kill = kill or proc.pid != self._ready_pid  # still importing: nothing to finish
        try:
            if not kill and conn is not None:
                conn.send(None)
                proc.join(1.0)
        except (OSError, BrokenPipeError):
            pass
        if proc.is_alive():
            proc.kill()  # our own child, by its handle
            proc.join(5.0)
        if conn is not None:
            conn.close()
        self._state("stopped", None)

    def close(self) -> None:
        """End the worker for good (node shutdown): a running plan's worker is killed at once,
        an idle one is asked to exit; no successor is started."""
        self._closed = True
        self.stop(kill=self.busy)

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
            self.busy = True
            try:
                return self._follow(conn, proc, deadline, on_progress, is_canceled)
            finally:
                self.busy = False

    def _follow(self, conn, proc, deadline, on_progress, is_canceled) -> dict:
        """Relay the running job's progress; its result, or its error raised."""
        cancel = self._cancel
        self._state("planning", proc.pid)
        phase = ""
        cancel_sent_at = None
        while True:
            now = time.monotonic()
            if is_canceled is not None and is_canceled() and cancel_sent_at is None:
                cancel.set()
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
            elif kind == "fatal":  # the worker ends itself (out of memory): a fresh one
                self._replace_killed()
                raise errors.error_from_dict(message[1])

"""The planning worker's protocol with stand-in targets (no planner): every error comes back as
its own class with phase and origin, the deadline ends a deaf worker naming the phase that ran,
and the worker's state and pid are reported."""
import time

import pytest

from segman_ros.core import errors
from segman_ros.core.errors import ERRORS, ErrorCode
from segman_ros.ros.worker import PlanWorker


def echo_error(conn, cancel_event):
    """A worker that answers each job with the error the job names, after one progress report."""
    conn.send(("ready",))
    while (job := conn.recv()) is not None:
        conn.send(("progress", {"phase": "pick"}))
        conn.send(("error", job["error"]))


def deaf(conn, cancel_event):
    """A worker that reports one phase, then never answers."""
    conn.send(("ready",))
    try:
        while conn.recv() is not None:
            conn.send(("progress", {"phase": "manipulation"}))
            time.sleep(60)
    except EOFError:  # the test ended this worker's successor before it got a job
        pass


@pytest.fixture
def worker_of():
    made = []

    def make(target):
        states = []
        w = PlanWorker(start_timeout=30, on_state=lambda s, pid: states.append((s, pid)), target=target)
        made.append(w)
        return w, states
    yield make
    for w in made:
        w.stop(kill=True)


def test_every_error_comes_back_as_its_own_class(worker_of):
    worker, states = worker_of(echo_error)
    for code, cls in ERRORS.items():
        sent = cls.__new__(cls)
        errors.PlanningError.__init__(sent, f"{code.name} here", "obstacle_removal", "planner")
        with pytest.raises(errors.PlanningError) as info:
            worker.plan({"error": sent.to_dict()}, time.monotonic() + 10)
        got = info.value
        assert type(got) is cls and got.code == code
        assert (got.message, got.phase, got.origin) == (f"{code.name} here", "obstacle_removal", "planner")
    pid = worker.pid
    assert pid and states[0] == ("idle", pid) and ("planning", pid) in states and states[-1] == ("idle", pid)


def test_the_deadline_ends_a_deaf_worker_and_names_the_phase(worker_of):
    worker, states = worker_of(deaf)
    worker.start()
    pid = worker.pid
    started = time.monotonic()
    with pytest.raises(errors.PlanningTimeout) as info:
        worker.plan({}, time.monotonic() + 0.3)
    assert time.monotonic() - started < 0.3 + 2.0
    assert info.value.code == ErrorCode.TIMEOUT
    assert (info.value.phase, info.value.origin) == ("manipulation", "deadline")
    assert ("stopped", None) in states
    deadline = time.monotonic() + 30  # a successor starts in the background
    while worker.pid in (None, pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert worker.pid not in (None, pid)


def test_a_cancel_the_worker_ignores_ends_it(worker_of):
    worker, _ = worker_of(deaf)
    with pytest.raises(errors.PlanningCanceled) as info:
        worker.plan({}, time.monotonic() + 30, is_canceled=lambda: True)
    assert (info.value.phase, info.value.origin) == ("manipulation", "cancel")

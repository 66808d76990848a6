"""Typed planning errors; each carries the error code that goes on the wire.

The ROS layer maps ``PlanningError.code`` to ``PlanManipulation`` response constants, so the
numeric values here are the interface's (a test checks both lists agree). ``ERRORS`` maps every
code to its class (built from the classes below; a test checks that every code has one).

Every error has two "where"s, kept apart:

* ``phase``: the stage of the request that failed; it goes on the wire as ``failed_phase``
  (the set of values is documented in ``core/request.py``: ``FAILED_PHASES``);
* ``origin``: the component that reported the failure (``ORIGINS``: queue, request, worker,
  planner, deadline, cancel, node); logged, never sent.
"""
from __future__ import annotations

import enum
from typing import Any


class ErrorCode(enum.IntEnum):
    NONE = 0
    INVALID_REQUEST = 1
    NO_SCENE = 2
    UNKNOWN_OBJECT = 3
    START_IN_COLLISION = 4
    GOAL_INVALID = 5
    NO_SOLUTION = 6
    TIMEOUT = 7
    CANCELED = 8
    BUSY = 9
    INVALID_OVERRIDE = 10
    INTERNAL = 11
    INVALID_SCENE = 12


# Where a failure came from (PlanningError.origin); not the planner phase.
ORIGINS = {
    "queue": "the node's admission: another plan runs and the queue is full",
    "request": "reading the request: scene choice, scene validation, overrides, seed, time limit",
    "worker": "the planning worker process: it did not start, or it died",
    "planner": "the planning core, inside the worker",
    "deadline": "the node ended the worker at the request's deadline",
    "cancel": "the node ended the worker after a cancel it did not honour in time",
    "node": "a bug in the node's own request handling",
}


class PlanningError(Exception):
    """Base of every error the planner reports to a caller."""

    code: ErrorCode = ErrorCode.INTERNAL

    def __init__(self, message: str, phase: str = "", origin: str = ""):
        super().__init__(message)
        self.message = message
        self.phase = phase
        self.origin = origin

    def to_dict(self) -> dict[str, Any]:
        """Plain data that ``error_from_dict`` turns back into the same error (across processes)."""
        data = {"code": int(self.code), "message": self.message, "phase": self.phase, "origin": self.origin}
        for name in _EXTRA:
            if getattr(self, name, None) is not None:
                data[name] = getattr(self, name)
        return data


# Attributes beyond code, message, phase and origin that ``to_dict`` carries when an error has them.
_EXTRA = ("field", "reason", "stuck_at", "object_path", "narrowest", "cause", "planning_time")


class InvalidRequestError(PlanningError):
    code = ErrorCode.INVALID_REQUEST


class NoSceneError(PlanningError):
    code = ErrorCode.NO_SCENE


class InvalidOverrideError(PlanningError):
    code = ErrorCode.INVALID_OVERRIDE


class NoSolutionError(PlanningError):
    """No plan exists or none was found. What the planner knew when it stopped, as plain data
    (None when unknown; ``to_dict`` carries them across processes):

    * ``stuck_at``: (x, y) where the goal object was when the planner gave up;
    * ``object_path``: the last auxiliary object path tried, [[x, y], ...];
    * ``narrowest``: the narrowest spot on the way (walls alone), a dict with ``x``, ``y``,
      ``width`` (m), ``needed`` (m: the moving body's width plus twice the clearance),
      ``clearance`` (asked, m), ``body`` ("agent" or the object's id);
    * ``cause``: a short word for the class of failure ("walls", "clearance", "no_contact",
      "no_object_path", "subgoal_infeasible", "obstacles", ...);
    * ``planning_time``: seconds spent until the failure.
    """

    code = ErrorCode.NO_SOLUTION

    def __init__(self, message: str, phase: str = "", origin: str = "", *, stuck_at=None,
                 object_path=None, narrowest=None, cause: str = "", planning_time=None):
        super().__init__(message, phase, origin)
        self.stuck_at = stuck_at
        self.object_path = object_path
        self.narrowest = narrowest
        self.cause = cause
        self.planning_time = planning_time


class PlanningTimeout(PlanningError):
    code = ErrorCode.TIMEOUT


class PlanningCanceled(PlanningError):
    code = ErrorCode.CANCELED


class BusyError(PlanningError):
    code = ErrorCode.BUSY


class InternalError(PlanningError):
    """A failure that is no caller's fault: a worker that died, a bug."""

    code = ErrorCode.INTERNAL


class SceneError(PlanningError):
    """A scene that cannot be planned on; ``field`` names the offending entry."""

    code = ErrorCode.INVALID_SCENE

    def __init__(self, field: str, reason: str, origin: str = ""):
        super().__init__(f"scene field '{field}': {reason}", phase="validation", origin=origin)
        self.field = field
        self.reason = reason


class UnknownObjectError(SceneError):
    code = ErrorCode.UNKNOWN_OBJECT


class StartInCollisionError(SceneError):
    code = ErrorCode.START_IN_COLLISION


class GoalInvalidError(SceneError):
    code = ErrorCode.GOAL_INVALID


def _registry() -> dict[ErrorCode, type[PlanningError]]:
    """Code -> class, from the classes above; each code has exactly one class."""
    found: dict[ErrorCode, type[PlanningError]] = {}
    pending = list(PlanningError.__subclasses__())
    while pending:
        cls = pending.pop(0)
        pending.extend(cls.__subclasses__())
        if cls.__module__ != __name__:
            continue  # only this module's classes define codes
        if cls.code in found:
            raise TypeError(f"error code {cls.code.name}: both {found[cls.code].__name__} and {cls.__name__}")
        found[cls.code] = cls
    return dict(sorted(found.items()))


ERRORS: dict[ErrorCode, type[PlanningError]] = _registry()


def error_class(code: int) -> type[PlanningError]:
    """The class of an error code; an unknown number is an internal error."""
    try:
        return ERRORS[ErrorCode(code)]
    except (ValueError, KeyError):
        return InternalError


def error_from_dict(data: dict[str, Any]) -> PlanningError:
    """The error that ``PlanningError.to_dict`` described, of its own class (every code)."""
    cls = error_class(data.get("code", ErrorCode.INTERNAL))
    error = cls.__new__(cls)  # SceneError and its kind build their message in __init__: restore it as is
    PlanningError.__init__(error, str(data.get("message", "")), str(data.get("phase", "")),
                           str(data.get("origin", "")))
    if isinstance(error, NoSolutionError):
        for name in ("stuck_at", "object_path", "narrowest", "cause", "planning_time"):
            setattr(error, name, data.get(name, "" if name == "cause" else None))
    for name in _EXTRA:
        if name in data:
            setattr(error, name, data[name])
    return error

"""Typed planning errors; each carries the error code that goes on the wire.

The ROS layer maps ``PlanningError.code`` to ``PlanManipulation`` response constants, so the
numeric values here are the interface's (a test checks both lists agree).
"""
from __future__ import annotations

import enum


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


class PlanningError(Exception):
    """Base of every error the planner reports to a caller."""

    code: ErrorCode = ErrorCode.INTERNAL

    def __init__(self, message: str, phase: str = ""):
        super().__init__(message)
        self.message = message
        self.phase = phase


class InvalidRequestError(PlanningError):
    code = ErrorCode.INVALID_REQUEST


class NoSceneError(PlanningError):
    code = ErrorCode.NO_SCENE


class InvalidOverrideError(PlanningError):
    code = ErrorCode.INVALID_OVERRIDE


class NoSolutionError(PlanningError):
    code = ErrorCode.NO_SOLUTION


class PlanningTimeout(PlanningError):
    code = ErrorCode.TIMEOUT


class PlanningCanceled(PlanningError):
    code = ErrorCode.CANCELED


class BusyError(PlanningError):
    code = ErrorCode.BUSY


class SceneError(PlanningError):
    """A scene that cannot be planned on; ``field`` names the offending entry."""

    code = ErrorCode.INVALID_SCENE

    def __init__(self, field: str, reason: str):
        super().__init__(f"scene field '{field}': {reason}", phase="validation")
        self.field = field
        self.reason = reason


class UnknownObjectError(SceneError):
    code = ErrorCode.UNKNOWN_OBJECT


class StartInCollisionError(SceneError):
    code = ErrorCode.START_IN_COLLISION


class GoalInvalidError(SceneError):
    code = ErrorCode.GOAL_INVALID

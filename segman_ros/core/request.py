"""The request path: a plan request (plain data) plus the node's parameters -> a planning job.

One function, ``make_job``, decides everything a request leaves open: which scene (a built-in
one by name, the request's inline scene, or the latest scene from the topic), its goal object,
goal region and relocatable overrides, the options (the parameters with the request's overrides),
the seed and the time limit. The ROS node calls it for every request and ``segman replay`` calls
it on a recorded request, so a replay re-runs the node's own path. Nothing here imports rclpy.

``failed_phase`` (the response field; ``PlanningError.phase``) holds one of ``FAILED_PHASES``:
a stage of the request path before planning, or the planner phase that was running when the plan
failed. Where the failure came from (``PlanningError.origin``, ``errors.ORIGINS``) is kept
apart: a TIMEOUT in phase ``manipulation`` may come from the planner's own clock (origin
``planner``) or from the node ending the worker at the deadline (origin ``deadline``).
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Callable, Optional, Protocol

from .errors import (
    InvalidOverrideError,
    InvalidRequestError,
    NoSceneError,
    PlanningError,
    PlanningTimeout,
    SceneError,
    UnknownObjectError,
)
from .options import FIELDS, PlannerOptions
from .scene import (
    MAX_OBJECTS,
    GoalRegion,
    Scene,
    check_count,
    check_name,
    check_yaw,
    load_builtin_scene,
    scene_from_dict,
    scene_to_dict,
    shown,
)

# Every value ``failed_phase`` can hold on a failure (empty on success), in request order.
FAILED_PHASES = {
    "queue": "admission: another plan runs and the queue is full (BUSY)",
    "request": "reading the request: scene choice, overrides, seed, time limit",
    "validation": "the scene: loading, converting and validating it, the request's goal and relocatable ids",
    "worker": "starting the planning worker, before planning began",
    "planning": "planning had started but the planner had not reported a phase yet",
    "pick": "planner phase I: the pick plan (contact configuration, path to it)",
    "object_path": "planner phase I: the goal object's auxiliary path",
    "manipulation": "planner phase I: subgoal selection and carries (Alg. 1)",
    "obstacle_removal": "planner phase II: the guided search for obstacle relocations",
    "response": "building the response from a plan",
}
"""Planner phases are the names the planner reports in progress feedback (``Context.enter``);
the four listed are today's. A TIMEOUT, CANCELED or worker crash during planning carries the
phase that was running."""

SCENE_SOURCES = ("builtin", "inline", "topic")

# A request's own time limit must lie within the time_limit parameter's range (README,
# "Interfaces"); below or above it is INVALID_REQUEST with the limit in the message.
MIN_TIME_LIMIT = float(FIELDS["time_limit"].metadata["min"])   # s
MAX_TIME_LIMIT = float(FIELDS["time_limit"].metadata["max"])   # s
MAX_OVERRIDES = len(FIELDS)    # one per planner option at most


@dataclasses.dataclass(frozen=True)
class GoalSpec:
    """A goal region as a request gives it (its yaw must be a multiple of 90 degrees)."""

    x: float
    y: float
    yaw: float
    size_x: float
    size_y: float

    def region(self, field: str = "goal.pose.theta") -> GoalRegion:
        yaw = check_yaw(field, self.yaw)  # finite, within +-MAX_YAW
        if yaw and abs(math.remainder(yaw, math.pi / 2)) > 1e-9:
            raise SceneError(field, "the goal region is axis-aligned; theta must be a multiple of 90 degrees")
        return GoalRegion(self.x, self.y, self.size_x, self.size_y)


@dataclasses.dataclass(frozen=True)
class PlanRequest:
    """What a caller asks for, as plain data (the fields of ``PlanManipulation``'s request)."""

    scene_name: str = ""                          # a built-in scene
    use_inline_scene: bool = False                # the request's own scene (``SceneSource.inline``)
    goal_object: str = ""                         # empty: the scene's
    goal: Optional[GoalSpec] = None               # None: the scene's
    relocatable: tuple[str, ...] = ()             # empty: the scene's
    time_limit: float = 0.0                       # s; <= 0 (or NaN): the time_limit parameter
    seed: int = -1                                # < 0: the seed parameter
    overrides: tuple[tuple[str, str], ...] = ()   # (key, text) planner option overrides


class SceneSource(Protocol):
    """Where a request's scene comes from; each returns a validated scene or raises a
    ``PlanningError`` (``SceneError``, ``NoSceneError``)."""

    def builtin(self, name: str) -> Scene: ...

    def inline(self) -> Scene: ...

    def latest(self) -> tuple[Scene, float]:  # (scene, its age in s)
        ...


class BuiltinScenes:
    """A scene source with built-in scenes only (offline tools, tests)."""

    def builtin(self, name: str) -> Scene:
        return load_builtin_scene(name)

    def inline(self) -> Scene:
        raise InvalidRequestError("this request path has no inline scene", "request")

    def latest(self) -> tuple[Scene, float]:
        raise NoSceneError("no scene topic here; give scene_name", "request")


@dataclasses.dataclass(frozen=True)
class PlanningJob:
    """Everything a planner call needs, resolved: what the worker runs."""

    scene: Scene
    options: PlannerOptions
    seed: int
    time_limit: float          # s, > 0 and finite
    scene_source: str = ""     # one of SCENE_SOURCES
    scene_age: float = 0.0     # s since the scene arrived on the topic; 0 otherwise
    # time.monotonic() instant when the request's time is up: its arrival plus its time limit
    # (None offline). Reading, validating, planning and recording all count; it stays in this
    # process (the worker gets what is left as its time limit).
    deadline: Optional[float] = dataclasses.field(default=None, compare=False)
    reserve: float = dataclasses.field(default=0.0, compare=False)  # s kept for answering and recording

    @property
    def planning_deadline(self) -> Optional[float]:
        """When planning must end so that the response and the bag are done by ``deadline``."""
        return None if self.deadline is None else self.deadline - self.reserve

    def to_dict(self) -> dict[str, Any]:
        """Plain data (it crosses into the worker process)."""
        return {"scene": scene_to_dict(self.scene), "options": self.options.as_dict(), "seed": self.seed,
                "time_limit": self.time_limit, "scene_source": self.scene_source, "scene_age": self.scene_age}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "PlanningJob":
        return cls(scene=scene_from_dict(data["scene"]), options=PlannerOptions.from_dict(data["options"]),
                   seed=int(data["seed"]), time_limit=float(data["time_limit"]),
                   scene_source=str(data.get("scene_source", "")), scene_age=float(data.get("scene_age", 0.0)))

    def run(self, progress: Optional[Callable] = None, cancel: Optional[Callable[[], bool]] = None,
            planner: Any = None):
        """Plan this job in this process; ``planner``: an object with ``plan(...)`` (default: the
        ``core.planner`` module). Returns the ``Plan`` or raises a ``PlanningError``."""
        if planner is None:
            from . import planner
        return planner.plan(self.scene, self.options, seed=self.seed, time_limit=self.time_limit,
                            progress=progress, cancel=cancel)


# Less than this left of a request's time when planning would start: TIMEOUT at once, with the
# request's own limit in the message (a planner call this short cannot plan anything).
MIN_PLANNING_TIME = 0.05  # s
# Time kept back from planning for what follows it (the response, markers, the bag), measured on
# the project's 2-core machine: about 0.3 ms per box of the scene (0.6 s at MAX_BOXES) plus a base.
ANSWER_RESERVE = 0.03        # s
ANSWER_RESERVE_PER_BOX = 0.0003  # s


def answer_reserve(scene: Scene) -> float:
    """Seconds kept from planning for answering and recording a plan of ``scene``."""
    boxes = sum(len(b.boxes) for b in scene.walls) + sum(len(b.boxes) for b in scene.objects)
    return ANSWER_RESERVE + ANSWER_RESERVE_PER_BOX * boxes


def make_job(request: PlanRequest, parameters: PlannerOptions, scenes: SceneSource,
             arrival: Optional[float] = None, clock: Callable[[], float] = time.monotonic) -> PlanningJob:
    """The planning job of ``request`` under the node's ``parameters``.

    Raises a ``PlanningError`` with ``phase`` ("request" or "validation") and ``origin``
    "request" for a request that cannot be planned; the checks run in this order: scene choice,
    scene, goal object / goal / relocatable ids, overrides, time limit. ``arrival``: the
    ``clock()`` instant the request arrived; the job's ``deadline`` is its arrival plus its
    time limit, and a request whose time ran out while it was read is a TIMEOUT here (phase
    "validation", origin "deadline").
    """
    try:
        scene, source, age = _select_scene(request, scenes)
        scene = _apply_goal(scene, request)
        options = parameters
        if request.overrides:
            options = options.with_overrides(_overrides(request.overrides))
        limit = resolve_time_limit(request.time_limit, options)
        job = PlanningJob(scene=scene, options=options, seed=resolve_seed(request.seed, options),
                          time_limit=limit, scene_source=source, scene_age=age,
                          deadline=None if arrival is None else arrival + limit,
                          reserve=0.0 if arrival is None else answer_reserve(scene))
    except PlanningError as error:
        raise attribute(error, phase="request", origin="request")
    if job.planning_deadline is not None:
        now = clock()
        if job.planning_deadline - now < MIN_PLANNING_TIME:
            raise PlanningTimeout(f"time limit of {limit:g} s leaves no time to plan (reading and validating "
                                  f"the request took {now - arrival:.3f} s; answering and recording this "
                                  f"scene needs about {job.reserve:.2f} s)", phase="validation", origin="deadline")
    return job


def resolve_seed(seed: Optional[int], options: PlannerOptions) -> int:
    """A request's seed: its own when >= 0, else the seed parameter."""
    return options.resolve_seed(seed)


def resolve_time_limit(time_limit: Optional[float], options: PlannerOptions) -> float:
    """A request's time limit: its own when > 0, else the time_limit parameter (NaN counts as
    not given). One that is infinite, below ``MIN_TIME_LIMIT`` or above ``MAX_TIME_LIMIT`` (the
    parameter's range) is an ``InvalidRequestError`` naming the limit: never silently changed."""
    if time_limit is None or not time_limit > 0:
        return float(options.time_limit)
    if not math.isfinite(time_limit):
        raise InvalidRequestError(f"time_limit must be finite (got {time_limit})", "request")
    if time_limit < MIN_TIME_LIMIT:
        raise InvalidRequestError(f"time_limit {time_limit:g} s is below the minimum of {MIN_TIME_LIMIT:g} s "
                                  f"(0 or less: the node's time_limit parameter)", "request")
    if time_limit > MAX_TIME_LIMIT:
        raise InvalidRequestError(f"time_limit {time_limit:g} s is above the maximum of {MAX_TIME_LIMIT:g} s",
                                  "request")
    return float(time_limit)


def _overrides(pairs: tuple[tuple[str, str], ...]) -> dict[str, str]:
    """A request's ``(key, text)`` overrides as a mapping: at most one per option, each key once."""
    if len(pairs) > MAX_OVERRIDES:
        raise InvalidOverrideError(f"{len(pairs)} overrides; at most {MAX_OVERRIDES} (one per planner option)")
    out: dict[str, str] = {}
    for key, text in pairs:
        if key in out:
            raise InvalidOverrideError(f"option '{shown(key)}' is overridden twice")
        out[key] = text
    return out


def attribute(error: PlanningError, phase: str = "", origin: str = "") -> PlanningError:
    """``error`` with its phase and origin filled where it has none (the raiser knows best)."""
    error.phase = error.phase or phase
    error.origin = error.origin or origin
    return error


def _select_scene(request: PlanRequest, scenes: SceneSource) -> tuple[Scene, str, float]:
    if request.scene_name:
        if request.use_inline_scene:
            raise InvalidRequestError("give either scene_name or use_inline_scene, not both", "request")
        return scenes.builtin(request.scene_name), "builtin", 0.0
    if request.use_inline_scene:
        return scenes.inline(), "inline", 0.0
    scene, age = scenes.latest()
    return scene, "topic", age


def _apply_goal(scene: Scene, request: PlanRequest) -> Scene:
    """The scene a request plans on: its goal object, goal region and relocatable overrides."""
    if request.goal_object:
        check_name("goal_object_id", request.goal_object)
    check_count("relocatable_ids", len(request.relocatable), MAX_OBJECTS, "relocatable ids")
    for i, rid in enumerate(request.relocatable):
        check_name(f"relocatable_ids[{i}]", rid)
    goal = request.goal.region("goal[0].pose.theta") if request.goal is not None else None
    if request.goal_object or goal is not None:
        scene = scene.with_goal(goal_object=request.goal_object or None, goal=goal)
    if request.relocatable:
        ids = {o.id for o in scene.objects}
        for i, rid in enumerate(request.relocatable):
            if rid not in ids:
                raise UnknownObjectError(f"relocatable_ids[{i}]", f"no movable object with id '{rid}'")
        scene = dataclasses.replace(scene, relocatable=tuple(
            r for r in request.relocatable if r != scene.goal_object))
    return scene

"""The node's request path over messages: a ``PlanManipulation`` request (service request or
action goal) -> ``core.request.make_job`` -> a plan (run by the caller's runner) -> the response.

``answer`` is what the node does for every request and what ``segman replay`` does for a
recorded one (with the recorded scene and parameters and an in-process runner), so a replay
re-runs the node's own path. It never raises: a failure fills the error fields.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable, Optional

from ..core.errors import InternalError, NoSceneError, PlanningError, PlanningTimeout
from ..core.options import NodeOptions, PlannerOptions
from ..core.plan import Plan
from ..core.request import PlanningJob, attribute, make_job, resolve_seed
from ..core.scene import Scene, load_builtin_scene
from . import conversions


class MessageScenes:
    """The scene sources of a request message: built-in scenes by name, the request's inline
    scene, the latest scene from the topic. ``message`` is the scene message of the scene chosen
    (what a bag records), None until one was chosen and validated."""

    def __init__(self, request, latest: Callable[[], Optional[tuple[Any, float]]] = lambda: None,
                 stamp: Callable[[], Any] = lambda: None):
        self._request = request
        self._latest = latest  # () -> (scene message, time.monotonic() at receipt) or None
        self._stamp = stamp
        self.message = None

    def builtin(self, name: str) -> Scene:
        scene = load_builtin_scene(name)
        self.message = conversions.scene_to_msg(scene, self._stamp())
        return scene

    def inline(self) -> Scene:
        scene = conversions.scene_from_msg(self._request.scene)
        self.message = self._request.scene
        return scene

    def latest(self) -> tuple[Scene, float]:
        latest = self._latest()
        if latest is None:
            raise NoSceneError("no scene received yet on the scene topic; publish one, or give "
                               "scene_name or an inline scene", "request")
        msg, received = latest
        age = time.monotonic() - received
        scene = conversions.scene_from_msg(msg)
        self.message = msg
        return scene, age


class RecordedScenes(MessageScenes):
    """A recorded request's scene: whichever source the request names, the scene the node
    recorded (so a replay plans on what the node planned on)."""

    def __init__(self, request, scene_msg):
        super().__init__(request)
        self._recorded = scene_msg

    def builtin(self, name: str) -> Scene:
        return self._take()

    def inline(self) -> Scene:
        return self._take()

    def latest(self) -> tuple[Scene, float]:
        return self._take(), 0.0

    def _take(self) -> Scene:
        scene = conversions.scene_from_msg(self._recorded)
        self.message = self._recorded
        return scene


@dataclasses.dataclass
class Outcome:
    """What became of one request; the response is filled either way."""

    job: Optional[PlanningJob] = None
    plan: Optional[Plan] = None
    error: Optional[PlanningError] = None
    bug: bool = False      # the error is a bug of this layer (not a PlanningError raised on purpose)


# A job -> the plan's dict (``Plan.to_dict()``); raises PlanningError. The job's ``deadline``
# (a time.monotonic() instant, None offline) is when the request's time is up, its
# ``planning_deadline`` when planning must end to leave time for the response and the bag.
Runner = Callable[[PlanningJob], dict]


def answer(request, response, parameters: PlannerOptions, node_opts: NodeOptions, scenes: MessageScenes,
           run: Runner, stamp: Callable[[], Any] = lambda: None, arrival: Optional[float] = None) -> Outcome:
    """Fill ``response`` for ``request``: the job (``make_job``), its plan (``run``), the
    response fields (``conversions.fill_response`` / ``fill_error``).

    ``arrival``: the ``time.monotonic()`` instant the request arrived (the node's callback
    entry). The request's time limit runs from then: reading and validating it count, and the
    job's ``deadline`` tells ``run`` when time is up. A failure before planning still returns
    the seed that would have been used."""
    outcome = Outcome()
    stage = "request"
    try:
        response.seed = early_seed(request, parameters)
        job = make_job(conversions.request_from_msg(request), parameters, scenes, arrival=arrival)
        outcome.job = job
        response.seed = job.seed
        response.scene_age = job.scene_age
        stage = "planning"
        plan_dict = run(job)
        stage = "response"
        outcome.plan = conversions.fill_response(response, plan_dict, job.scene, node_opts, stamp())
    except PlanningError as error:
        outcome.error = attribute(error, phase=stage)
        job = outcome.job
        if isinstance(error, PlanningTimeout) and stage == "planning" and job is not None \
                and job.deadline is not None:
            # The planner knew only the time left; say which limit that was.
            error.message += f" (the request's time limit of {job.time_limit:g} s counts from its arrival)"
    except Exception as exc:  # a bug in this layer must not kill the node
        outcome.error = InternalError(f"{type(exc).__name__}: {exc}", phase=stage, origin="node")
        outcome.bug = True
    if outcome.error is not None:
        conversions.fill_error(response, outcome.error)
    return outcome


def early_seed(request, parameters: PlannerOptions) -> int:
    """The seed a request would plan with (its own when >= 0, else the seed parameter): what a
    response carries even when the request fails before planning (BUSY, a bad override)."""
    try:
        return resolve_seed(int(request.seed), parameters)
    except (TypeError, ValueError, OverflowError):
        return int(parameters.seed)

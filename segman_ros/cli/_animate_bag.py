"""``segman replay BAG --animate``: the animation of the plan a bag recorded (no re-planning, no
ROS graph). Reads the bag with ``segman_ros.ros.bag.read_bag`` and turns the recorded scene,
request and response into a core plan with ``segman_ros.ros.conversions``.

Messages are found by type, not by topic (``ros.bag.plan_messages``), so every bag layout reads:
service events (``segman_msgs/srv/PlanManipulation_Event``, the way ``ros2 bag record --services``
writes them), the request and response as messages of their own (the layout before), or an
action goal and result.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

DEFAULT_FOLDER = Path("out") / "replay"


class NothingToAnimate(ValueError):
    """The bag holds no successful plan (no scene, no response, or a failed request)."""


def recorded_plan(bag_path) -> tuple:
    """(scene, plan) of the last successful plan a bag recorded; raises ``NothingToAnimate``."""
    from ..ros import bag, conversions

    messages, _ = bag.read_bag(bag_path)
    scene_msg, request, response = bag.plan_messages(messages)
    name = Path(bag_path).name
    if scene_msg is None or response is None:
        raise NothingToAnimate(f"{name}: no recorded scene and plan response to animate")
    if not response.success:
        raise NothingToAnimate(f"{name}: the recorded request failed (error {response.error_code}: "
                               f"{response.error_msg}); there is no plan to animate")
    if request is not None:  # the scene as the node planned on it: the request path's own choice
        from ..core.options import PlannerOptions
        from ..core.request import make_job
        from ..ros.requests import RecordedScenes
        scene = make_job(conversions.request_from_msg(request), PlannerOptions(),
                         RecordedScenes(request, scene_msg)).scene
    else:
        scene = conversions.scene_from_msg(scene_msg)
    return scene, conversions.plan_from_response(response, scene)


def animate_bag(bag_path, out_path, **options):
    """Write the animation of the plan recorded in ``bag_path`` to ``out_path`` (.gif or .mp4);
    returns ``core.animate.AnimationResult``. ``options`` go to ``animate_plan``."""
    from ..core.animate import animate_plan

    scene, plan = recorded_plan(bag_path)
    return animate_plan(scene, plan, out_path, **options)


def default_path(bag_path) -> Path:
    return DEFAULT_FOLDER / f"{Path(bag_path).resolve().name}.gif"


def main(bag_path, value: Optional[str]) -> int:
    """The ``--animate [FILE]`` mode of ``segman replay``: 0 when written, 1 when nothing to draw."""
    import sys

    out = default_path(bag_path) if value in (None, "", "-") else Path(value)
    try:
        result = animate_bag(bag_path, out)
    except NothingToAnimate as exc:
        print(f"segman replay: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {result.path} ({result.frames} frames, {result.path.stat().st_size / 1e6:.2f} MB)")
    return 0

"""Phase I's auxiliary path: a Bi-RRT path of the goal object treated as the agent (the agent
removed, an object smaller than the agent inflated to its size) from where it is to the goal,
pushed away from obstacles where that keeps it clear; and the temporary blocker that makes a
different path when one failed."""
from __future__ import annotations

import logging
import math
from typing import Optional

import numpy as np

from .. import geometry
from ..context import RunContext
from ..motion import rrt
from ..scene import Scene

log = logging.getLogger(__name__)


def object_position(scene: Scene) -> np.ndarray:
    b = scene.object(scene.goal_object)
    return np.array([b.pose.x, b.pose.y])


def auxiliary_path(ctx: RunContext, scene: Scene, step: float, blocker=None) -> Optional[np.ndarray]:
    """The goal object's path to the goal with RRT range ``step``; ``blocker`` (a box) is an extra
    obstacle. None when the goal is not connected to the object or the Bi-RRT finds no path."""
    opts = ctx.options
    oid = scene.goal_object
    extra = [] if blocker is None else [blocker]
    start = object_position(scene)
    goal = (scene.goal.x, scene.goal.y)
    for inflate in (True, False):
        checker = rrt.scene_checker(scene, oid, [], opts.rrt_clearance, inflate_to_agent=inflate,
                                    extra_boxes=extra, caches=ctx.caches)
        if checker(*start) and checker(*goal):
            break
    if not rrt.ReachMap(checker, scene, start, near=[goal]).reachable([goal])[0]:
        log.debug("object path: the goal is not connected to the object (grid)")
        return None
    region = rrt.region_of(scene, checker.footprint)
    path = rrt.plan_with_retries(checker, start, goal, region, step, opts, ctx.rng, ctx.stats,
                                 ctx.deadline, ctx.check)
    if path is None:
        return None
    centred = rrt.center_path(path, checker.all, opts.rrt_clearance, opts.phase1.centre_cap,
                              opts.path_resolution)
    dense = geometry.densify(centred, 0.5 * opts.rrt_clearance)
    if checker.all.clearance_batch(dense).min() >= 0.5 * opts.rrt_clearance:
        return centred
    return path


def blocker_box(ctx: RunContext, scene: Scene, stuck_point) -> tuple:
    """A small box on the failed route ``stuck_point`` = (path, index where the object got stuck),
    beyond the object's own extent."""
    path, index = stuck_point
    o = object_position(scene)
    body = scene.object(scene.goal_object)
    side = scene.agent.radius
    need = (body.bounding_radius + side * math.sqrt(0.5) + 2 * ctx.options.rrt_clearance
            + ctx.options.phase1.blocker_extra)
    for p in path[index:]:
        if np.hypot(*(p - o)) >= need:
            return (float(p[0]), float(p[1]), 0.0, side, side)
    p = path[-1]
    return (float(p[0]), float(p[1]), 0.0, side, side)

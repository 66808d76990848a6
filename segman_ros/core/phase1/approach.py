"""Phase I's approaches: the agent's path to a contact of the goal object, and the pick (a
contact configuration from the optimizer, then the approach to it)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ..context import RunContext
from ..motion import optimizer, rrt
from ..scene import Scene
from .carries import segment_optimizer
from .contacts import ContactChooser, agent_checker, back_off_distance, back_off_point, normal_at, scene_with_object_at
from .object_path import object_position


def approach_path(ctx: RunContext, contacts: ContactChooser, scene_now: Scene, delta: np.ndarray,
                  o: np.ndarray, start: np.ndarray) -> Optional[np.ndarray]:
    """An agent path from ``start`` to the contact ``o - delta`` with the object at ``o`` as an
    obstacle (``scene_now``: the current configuration): backed off the object first when the
    agent touches it, through the backed-off point ``pre`` in front of the contact."""
    opts = ctx.options
    scene = scene_with_object_at(scene_now, o)
    oid = scene.goal_object
    contact = o - delta
    pre = contact + back_off_distance(opts) * normal_at(scene, oid, contact)
    checker = agent_checker(scene, ctx)
    head = [start]
    if not checker(*start):
        # Touching the object (after a release): back off along its normal first.
        out = back_off_point(scene, checker, start, opts)
        if out is None:
            return None
        head.append(out)
    if not checker(*pre):
        return None
    if not contacts.reachable(scene_now, delta[None, :], o, start)[0]:
        return None
    region = rrt.region_of(scene, checker.footprint)
    step = max(opts.rrt_step_sizes[0], opts.phase1.reach_step)  # the agent's free space is wide
    path = rrt.plan_with_retries(checker, head[-1], pre, region, step, opts, ctx.rng, ctx.stats,
                                 ctx.deadline, ctx.check)
    if path is None:
        return None
    return np.vstack([np.array(head[:-1]).reshape(-1, 2), path, contact[None, :]])


def plan_pick(ctx: RunContext, contacts: ContactChooser, scene: Scene, agent_position,
              path: Optional[np.ndarray]) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """A pick of the goal object for carrying it along ``path`` (None: toward the goal): up to
    ``pick_attempts`` contact configurations (the first from the best contact for the path's first
    stretch, then random ones), each with its approach. Returns (approach path, grasp offset) or
    None. Adds the optimizer calls to ``ctx.stats``."""
    opts = ctx.options
    o = object_position(scene)
    opt = segment_optimizer(scene, scene.goal_object, ctx)
    guide = path if path is not None else np.array([o, [scene.goal.x, scene.goal.y]])
    first = int(opts.phase1.pick_guide_length / opts.path_resolution)
    seg = guide[:max(2, min(len(guide), first))]  # the first stretch (a metre)
    cands, score = contacts.choose(scene, opt, o, seg, guide, agent_position)
    if len(cands) == 0:
        # Nothing clear at both ends of the first stretch: any contact clear where it is.
        ring = contacts.ring
        cands = ring[opt.agent_field.clearance_batch(o - ring) >= optimizer.clear_margin(opts)]
        if len(cands) == 0:
            return None
    pref = cands[0]
    for attempt in range(opts.pick_attempts):
        ctx.check()
        start = pref if attempt == 0 else cands[int(ctx.rng.integers(len(cands)))]
        res = optimizer.contact_configuration(opt, o, start, start)
        ctx.record_opt(res)
        delta = res.delta if res.success else start
        reach = approach_path(ctx, contacts, scene, delta, o, np.asarray(agent_position, dtype=float))
        if reach is not None:
            return reach, delta
    return None

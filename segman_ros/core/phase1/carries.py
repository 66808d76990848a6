"""Phase I's carries: the segment optimizer of a configuration, rigid carries (in closed form
along a straight stretch), the prescreen of a carry, and where a re-grasp starts."""
from __future__ import annotations

import logging

import numpy as np

from ..context import RunContext
from ..motion import optimizer
from ..scene import Scene
from .contacts import ContactChooser
from .paths import is_straight, sample_stride, waypoints_between

log = logging.getLogger(__name__)


def segment_optimizer(scene: Scene, object_id: str, ctx: RunContext) -> optimizer.SegmentOptimizer:
    """The optimizer of ``object_id``'s carries in ``scene`` (walls and the other objects are
    obstacles of both the agent and the object)."""
    body = scene.object(object_id)
    obstacles = scene.wall_boxes() + scene.object_boxes(excluding=(object_id,))
    return optimizer.SegmentOptimizer(scene.agent.radius, body.world_boxes(), (body.pose.x, body.pose.y),
                                      obstacles, obstacles, ctx.options, scene.bounds, caches=ctx.caches)


def rigid_carry(opt: optimizer.SegmentOptimizer, a0, o, seg: np.ndarray, delta,
                free_start: bool = False) -> optimizer.OptResult:
    """Carry with the grasp offset fixed along ``seg``: in closed form when ``seg`` is a
    straight line and clear (then that is the optimum), else by the optimizer."""
    if is_straight(seg):
        res = opt.straight_carry(o, seg[-1], delta)
        if res is not None:
            return res
    return opt.solve(a0, o, seg, delta_guess=delta, fix_delta=True, free_start=free_start)


def carry_possible(opt: optimizer.SegmentOptimizer, seg: np.ndarray, delta: np.ndarray, q: int) -> bool:
    """Prescreen of carrying rigidly with ``delta`` along ``seg[:q + 1]``: both ends clear
    (exact necessary condition), nowhere deeper than ``prescreen_depth``."""
    opts = opt.options
    margin = optimizer.clear_margin(opts)
    ends = np.array([seg[0] - delta, seg[q] - delta])
    if opt.agent_field.clearance_batch(ends).min() < margin:
        return False
    wp = seg[:q + 1:sample_stride(q + 1, opts.phase1.score_samples)]
    return bool(opt.agent_field.clearance_batch(wp - delta).min() >= -opts.prescreen_depth)


def regrasp_start(ctx: RunContext, contacts: ContactChooser, scene: Scene, opt: optimizer.SegmentOptimizer,
                  seg: np.ndarray, marks: np.ndarray, after: np.ndarray, held, a0, agent_position):
    """Where a re-grasp for ``seg`` starts: after carrying on with the current grasp ``held``
    (agent at ``a0``) as far as possible while a usable contact for the rest stays reachable (the
    agent must not end up trapped, e.g. between the object and a wall). ``seg`` is densified,
    ``marks`` its original waypoints; ``after`` is the path beyond it; ``agent_position`` is where
    the agent is now. Adds the optimizer calls of the carries it tries to ``ctx.stats``.
    Returns (prefix result or None, (index, object position, agent position, contacts, scores))."""
    depth = ctx.options.prescreen_depth
    no_prefix = (0, seg[0], agent_position)
    options = []
    if held is not None:
        margin = optimizer.clear_margin(ctx.options)
        clear = opt.agent_field.clearance_batch(seg - held) >= margin
        if clear[0]:
            top = min(int(np.argmin(clear)) - 1 if not clear.all() else len(seg) - 1, len(seg) - 2)
            # As far as the grasp goes (to the millimetre), then halves: a few options only
            # (each costs a reach map).
            for q in sorted({top, top // 2, top // 4}, reverse=True):
                if q >= 1 and carry_possible(opt, seg, held, q):
                    options.append((q, seg[q], seg[q] - held))
    for q, o1, start in options + [no_prefix]:
        rest = waypoints_between(seg, marks, q)
        ahead = np.vstack([rest, after]) if len(after) else rest
        cands, score = contacts.choose(scene, opt, o1, rest, ahead, start)
        if len(cands) == 0 or score[0] < -depth:
            continue
        if q == 0:
            return None, (q, o1, start, cands, score)
        res = rigid_carry(opt, a0, seg[0], waypoints_between(seg, marks, 0, q), held)
        ctx.record_opt(res)
        log.debug("  carry before the re-grasp to %d/%d: %s", q, len(seg) - 1, res.status)
        if res.success:
            return (res, q), (q, o1, res.agent[-1], cands, score)
    q, o1, start = no_prefix
    rest = waypoints_between(seg, marks, 0)
    ahead = np.vstack([rest, after]) if len(after) else rest
    cands, score = contacts.choose(scene, opt, o1, rest, ahead, start)
    return None, (q, o1, start, cands, score)

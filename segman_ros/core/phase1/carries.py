"""Phase I's carries: the segment optimizer of a configuration, rigid carries (in closed form
along a straight stretch), the prescreen of a carry, and where a re-grasp starts."""
from __future__ import annotations

import logging
import math
from typing import Optional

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


def shift_offsets(radius: float, step: float) -> np.ndarray:
    """Offsets on a grid of ``step`` within ``radius`` of zero, nearest first (zero first; ties
    in a fixed order)."""
    n = int(math.floor(radius / step + 1e-9))
    u = np.arange(-n, n + 1) * step
    grid = np.array(np.meshgrid(u, u, indexing="ij")).reshape(2, -1).T
    dist = np.hypot(*grid.T)
    keep = dist <= radius + 1e-12
    grid, dist = grid[keep], dist[keep]
    return grid[np.lexsort((grid[:, 1], grid[:, 0], np.round(dist, 12)))]


def pair_margin(opt: optimizer.SegmentOptimizer) -> float:
    """The clearance a shifted waypoint keeps: what ``straight_carry`` asks of its points."""
    return opt.options.opt_margin + opt.options.optimizer.straight_check_step


def snap_pair(opt: optimizer.SegmentOptimizer, point, delta, offsets: np.ndarray) -> Optional[np.ndarray]:
    """The position nearest to ``point`` (``point`` plus one of ``offsets``, nearest first) where
    the object and the agent at the grasp offset ``delta`` are both clear; None when none is."""
    margin = pair_margin(opt)
    pts = np.asarray(point, dtype=float) + offsets
    ok = opt.object_field.clearance_batch(pts) >= margin
    if not ok.any():
        return None
    idx = np.flatnonzero(ok)
    ok2 = opt.agent_field.clearance_batch(pts[idx] - delta) >= margin
    if not ok2.any():
        return None
    return pts[idx[int(np.argmax(ok2))]]


def end_shifts(opt: optimizer.SegmentOptimizer, end, deltas: np.ndarray, offsets: np.ndarray,
               most: int) -> np.ndarray:
    """For each grasp offset of ``deltas``: how far ``end`` must move (over ``offsets``) for the
    object and the agent to be clear there (inf: not within the offsets, or not among the ``most``
    looked at)."""
    margin = pair_margin(opt)
    radius = float(np.hypot(*offsets[-1]))
    out = np.full(len(deltas), np.inf)
    end = np.asarray(end, dtype=float)
    pts = end + offsets
    obj_ok = opt.object_field.clearance_batch(pts) >= margin
    if not obj_ok.any():
        return out
    pts, dist = pts[obj_ok], np.hypot(*offsets[obj_ok].T)
    # Clearance is 1-Lipschitz: a contact this deep at the end cannot be cleared within the
    # offsets; of the others the ``most`` clearest there (the least moved, as a rule).
    here = opt.agent_field.clearance_batch(end - deltas)
    hopeful = np.flatnonzero(here >= margin - radius)
    hopeful = hopeful[np.argsort(-here[hopeful], kind="stable")[:most]]
    for k in hopeful:
        ok = opt.agent_field.clearance_batch(pts - deltas[k]) >= margin
        if ok.any():
            out[k] = dist[int(np.argmax(ok))]
    return out


def shifted_carry(opt: optimizer.SegmentOptimizer, o, seg: np.ndarray, delta,
                  offsets: np.ndarray, progress: float) -> Optional[optimizer.OptResult]:
    """A rigid carry with the grasp offset ``delta`` from ``o`` through the waypoints
    ``seg[1:]``, each moved by the least of ``offsets`` that leaves both the object and the agent
    clear (in a corridor exactly as wide as the agent, the agent has millimetres of play across
    it and the object centimetres: a waypoint off the agent's line has no contact that carries
    the object there rigidly, one a little aside has). Straight pieces, each checked exactly
    (``straight_carry``). None when a waypoint has no such position, a piece is blocked, or the
    carry advances less than ``progress`` of the segment's length along it."""
    o = np.asarray(o, dtype=float)
    delta = np.asarray(delta, dtype=float)
    pts = [o]
    for p in seg[1:]:
        q = snap_pair(opt, p, delta, offsets)
        if q is None:
            return None
        if np.hypot(*(q - pts[-1])) > 1e-9:
            pts.append(q)
    end = np.asarray(seg[-1], dtype=float)
    # Progress along the segment: at least ``progress`` of its length (a contact sliding along a
    # face would otherwise creep the object forward a centimetre per re-grasp).
    length = float(np.hypot(*(end - o)))
    if len(pts) < 2 or length == 0.0 or float((pts[-1] - o) @ (end - o)) < progress * length * length:
        return None
    agents, objs, clr, seconds = [], [], math.inf, 0.0
    for a, b in zip(pts[:-1], pts[1:]):
        res = opt.straight_carry(a, b, delta)
        if res is None:
            return None
        start = 0 if not objs else 1   # the joint is the previous piece's end
        agents.append(res.agent[start:])
        objs.append(res.obj[start:])
        clr = min(clr, res.min_clearance)
        seconds += res.seconds
    return optimizer.OptResult(True, optimizer.STRAIGHT, seconds=seconds, agent=np.vstack(agents),
                               obj=np.vstack(objs), grasp_index=0, delta=delta.copy(), min_clearance=clr)

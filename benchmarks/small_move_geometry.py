"""Whether a plan's short moves are forced on their object's path.

For every pick-and-place of a plan that moves its object less than ``--below`` (5 cm), take the
object's path over the run of that object's consecutive moves around it, densified to 2 mm. At
each point of the short move's stretch of that path, and for every contact of the object's 1 mm
ring whose agent position and the object are clear of the walls and the other objects as the
plan checker judges it (penetration up to ``check_tolerance``; whether the agent can get there is
not asked: a relaxation of everything the planner may do), measure the
longest stretch of the path through that point the contact stays clear along: the longest rigid
carry through the point. The point where that is shortest is printed. Our plans hold the grasp
fixed during a carry (one offset per pick-and-place), so when no contact carries the object
``--below`` through that point, every such plan along this path has a move under ``--below``
there: the short move is forced on this path. Other paths of the object are not looked at.

When the short move is its object's first, it starts where the object stands: then every path is
looked at. On a grid of object positions round that start, each contact clear there may carry
the object anywhere in its connected set of positions where it stays clear, and no further. The
farthest such position from the start, over all those contacts, bounds the first move of any plan
(of any path) that holds its grasp during a carry. The sets are over-approximated: the clearances
are relaxed by half a grid diagonal and half the ring's spacing, so the bound is safe. When it is
under ``--below`` the first move is forced, whatever the path.

    PYTHONPATH=. python benchmarks/small_move_geometry.py SCENE [SCENE ...] [--seed 0]
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from segman_ros.core import geometry
from segman_ros.core.context import RunContext
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase1.carries import segment_optimizer
from segman_ros.core.phase1.contacts import contact_ring
from segman_ros.core.planner import plan
from segman_ros.core.refine import plan_cycles
from segman_ros.core.scene import Pose2D, resolve_scene

STEP = 0.002   # m between path points


def carry_through(clear: np.ndarray, s: np.ndarray) -> np.ndarray:
    """For each path point (rows of ``clear``, points by contacts): the longest arc-length stretch
    through it along which one contact stays clear (0 where none is clear there)."""
    n, m = clear.shape
    after = np.empty((n, m), dtype=int)    # the last clear index of each point's run
    before = np.empty((n, m), dtype=int)   # its first
    run = np.full(m, n - 1)
    for i in range(n - 1, -1, -1):
        run = np.where(clear[i], run, i - 1)
        after[i] = run
    run = np.zeros(m, dtype=int)
    for i in range(n):
        run = np.where(clear[i], run, i + 1)
        before[i] = run
    length = np.where(clear, s[np.clip(after, 0, n - 1)] - s[np.clip(before, 0, n - 1)], 0.0)
    return length.max(axis=1)


def start_bound(opt, ring: np.ndarray, start: np.ndarray, margin: float, reach: float,
                cell: float = 0.002, spacing: float = 0.001) -> float:
    """The farthest any contact of ``ring`` clear at ``start`` can carry the object from there,
    holding its grasp (along any path within ``reach`` of ``start``), on a grid of ``cell``;
    clearances relaxed by half the grid's diagonal and half the ring's ``spacing`` (an upper
    bound). ``reach`` when some contact's set reaches the edge of the window."""
    from scipy import ndimage

    n = int(math.ceil(reach / cell))
    u = np.arange(-n, n + 1) * cell
    grid = start + np.stack(np.meshgrid(u, u, indexing="ij"), axis=-1).reshape(-1, 2)
    slack = cell * math.sqrt(0.5) + spacing / 2
    obj_ok = opt.object_field.clearance_batch(grid) >= margin - cell * math.sqrt(0.5)
    usable = opt.agent_field.clearance_batch(start - ring) >= margin - slack
    centre = (n, n)
    far = 0.0
    dist = np.hypot(*(grid - start).T).reshape(2 * n + 1, 2 * n + 1)
    for delta in ring[usable]:
        ok = (obj_ok & (opt.agent_field.clearance_batch(grid - delta) >= margin - slack)).reshape(dist.shape)
        labels, _ = ndimage.label(ok)
        if not labels[centre]:
            continue
        mine = labels == labels[centre]
        if mine[0].any() or mine[-1].any() or mine[:, 0].any() or mine[:, -1].any():
            return reach
        far = max(far, float(dist[mine].max()))
    return far


def short_moves(name: str, seed: int, below: float) -> list[str]:
    scene = resolve_scene(name)
    options = PlannerOptions()
    found = plan(scene, options, seed=seed, time_limit=60.0)
    cycles = plan_cycles(found, scene)
    if cycles is None:
        return [f"{name}: the plan is not a sequence of pick-and-places"]
    ctx = RunContext(options, seed, None)
    margin = -options.check_tolerance   # what the plan checker accepts
    lines = []
    for k, c in enumerate(cycles):
        moved = float(np.hypot(*(c.place - c.pick)))
        if moved >= below:
            continue
        lo, hi = k, k
        while lo > 0 and cycles[lo - 1].object_id == c.object_id:
            lo -= 1
        while hi + 1 < len(cycles) and cycles[hi + 1].object_id == c.object_id:
            hi += 1
        cfg = scene   # the other objects where they stand during the run
        for prev in cycles[:lo]:
            cfg = cfg.with_object_pose(prev.object_id, Pose2D(*map(float, prev.place), prev.yaw))
        opt = segment_optimizer(cfg, c.object_id, ctx)
        ring = contact_ring(cfg, c.object_id, options.phase1.fine_spacing)
        pieces = [geometry.densify(cycles[j].carry + cycles[j].delta, STEP) for j in range(lo, hi + 1)]
        path = np.vstack(pieces)
        first = sum(len(p) for p in pieces[:k - lo])
        span = range(first, first + len(pieces[k - lo]))
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
        agent_ok = opt.agent_field.clearance_batch((path[:, None, :] - ring[None, :, :]).reshape(-1, 2))
        clear = (agent_ok.reshape(len(path), len(ring)) >= margin) \
            & (opt.object_field.clearance_batch(path) >= margin)[:, None]
        through = carry_through(clear, s)
        worst = min(span, key=lambda i: through[i])
        longest = float(through[worst])
        verdict = "forced on this path" if longest < below else "not forced: a longer carry fits"
        line = (f"{name} seed {seed}: move {k} of {len(cycles)} ({c.object_id}) {100 * moved:.1f} cm, run "
                f"{lo}-{hi} of {s[-1]:.2f} m; at ({path[worst][0]:.3f}, {path[worst][1]:.3f}) "
                f"the longest rigid carry through it is {100 * longest:.1f} cm: {verdict}")
        if all(prev.object_id != c.object_id for prev in cycles[:k]):
            far = start_bound(opt, ring, c.pick, margin, below + 0.01, spacing=options.phase1.fine_spacing)
            line += (f"; its first move: no grasp carries it more than {100 * far:.1f} cm from its start by any "
                     f"path: {'forced' if far < below else 'not forced'}")
        lines.append(line)
    return lines or [f"{name} seed {seed}: no move under {100 * below:.0f} cm"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--below", type=float, default=0.05)
    args = ap.parse_args()
    for name in args.scenes:
        for line in short_moves(name, args.seed, args.below):
            print(line, flush=True)


if __name__ == "__main__":
    main()

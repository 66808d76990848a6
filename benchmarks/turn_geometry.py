"""What Maze Hard's corridor turn needs: for each object position along a path through the turn and
each contact around the object, the longest collision-free rigid carry from there along the path;
from that the fewest grasps any planner needs on that path (a jump game: a grasp at s can place
anywhere up to s + its longest carry). Done for the path the planner takes and for a family of
other paths through the turn (west along the corridor, a straight diagonal, then north through the
gap), to see whether a gentler path needs fewer.

    PYTHONPATH=. python benchmarks/turn_geometry.py [--seed 0] [--png docs/maze_hard_turn.png]

Contacts are the planner's (``ContactChooser``: clear of the walls by the optimizer's margin and
reachable by the agent from the corridor it comes from); carries use the same clearance field as
the planner's prescreen. Prints the counts; draws the carry lengths by contact angle and object
position, and the paths with their fewest grasps.
"""
from __future__ import annotations

import argparse

import numpy as np

from segman_ros.core import geometry
from segman_ros.core.context import RunContext
from segman_ros.core.motion import optimizer
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase1.carries import segment_optimizer
from segman_ros.core.phase1.contacts import ContactChooser
from segman_ros.core.planner import plan
from segman_ros.core.scene import load_builtin_scene

STEP = 0.002          # m between path points
AGENT_SIDE = (-0.5, 0.75)   # a point of the corridor the agent comes from
GRASP_EVERY = 5       # grasps considered at every 5th point (1 cm; each needs a reach map)
TURN_START_X = -0.95  # the turn: from the object passing this x ...
TURN_END_Y = 1.25     # ... to this height


def turn_of(path: np.ndarray) -> np.ndarray:
    """The part of ``path`` from the corridor's end to above the gap, densified to ``STEP``."""
    dense = geometry.densify(path, STEP)
    i = int(np.argmax(dense[:, 0] < TURN_START_X))
    j = int(np.argmax(dense[:, 1] > TURN_END_Y)) or len(dense) - 1
    return dense[i:j + 1]


def carry_lengths(opt, chooser, scene, path, ring, reach=True):
    """(N, K) arc length of the longest rigid carry from path point i with contact ring[k]
    (NaN where the contact is not usable there), and the arc length of each point. ``reach``:
    also require the agent to be able to get to the contact (without: a relaxation, whose
    fewest grasps are a lower bound)."""
    margin = optimizer.clear_margin(chooser.opts)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    clear = opt.agent_field.clearance_batch((path[:, None, :] - ring[None, :, :]).reshape(-1, 2))
    clear = clear.reshape(len(path), len(ring)) >= margin
    out = np.full((len(path), len(ring)), np.nan)
    start = np.asarray(AGENT_SIDE)
    # Where each contact's clear run ends: first blocked index at or after i.
    n = len(path)
    next_block = np.full(len(ring), n)
    for i in range(n - 1, -1, -1):
        next_block = np.where(clear[i], next_block, i)
        if i % GRASP_EVERY:
            continue
        usable = clear[i].copy()
        if reach and usable.any():
            usable[usable] = chooser.reachable(scene, ring[usable], path[i], start)
        end = np.minimum(next_block, n) - 1
        out[i, usable] = s[end[usable]] - s[i]
    return out, s


def fewest_grasps(reach: np.ndarray, s: np.ndarray):
    """Fewest grasps from point 0 to the last point when a grasp at i carries up to s[i] +
    reach[i] (NaN: no grasp there); returns (count or None, grasp indices)."""
    n = len(s)
    best = np.full(n, np.inf)
    prev = np.full(n, -1)
    best[0] = 0
    for i in range(n):
        if not np.isfinite(best[i]) or not np.isfinite(reach[i]) or reach[i] <= 0:
            continue
        j = int(np.searchsorted(s, s[i] + reach[i] + 1e-9, side="right")) - 1
        sl = slice(i + 1, j + 1)
        better = best[sl] > best[i] + 1
        idx = np.arange(i + 1, j + 1)[better]
        best[idx] = best[i] + 1
        prev[idx] = i
    if not np.isfinite(best[-1]):
        return None, []
    seq, k = [], n - 1
    while prev[k] >= 0:
        k = int(prev[k])
        seq.append(k)
    return int(best[-1]), seq[::-1]


def candidate_paths(opt):
    """Paths through the turn: west along the corridor at height y1 to x = xa, straight to the
    gap's axis at height yb, then north; only those the object can follow."""
    gap_x = -1.275
    out = []
    for y1 in (0.75, 0.79):
        for xa in (-0.95, -1.1, -1.275):
            for yb in (0.8, 0.9, 1.0):
                path = np.array([[-0.6, 0.75], [-0.8, y1], [xa, y1], [gap_x, yb], [gap_x, 1.30]])
                dense = geometry.densify(path, STEP)
                if opt.object_field.clearance_batch(dense).min() >= 0.0:
                    out.append(((round(y1, 3), round(xa, 3), round(yb, 3)), path))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--png", default="docs/maze_hard_turn.png")
    ap.add_argument("--no-sweep", action="store_true", help="only the planned path")
    args = ap.parse_args(argv)

    scene = load_builtin_scene("maze_hard")
    options = PlannerOptions()
    ctx = RunContext(options, 0, None)
    opt = segment_optimizer(scene, scene.goal_object, ctx)
    chooser = ContactChooser(ctx, scene)
    ring = chooser.fine_ring(scene)
    angles = np.degrees(np.arctan2(-ring[:, 1], -ring[:, 0]))   # agent's direction from the object

    result = plan(scene, options, seed=args.seed)
    body = scene.object(scene.goal_object)
    planned_full = result.object_path(scene.goal_object, (body.pose.x, body.pose.y))
    planned = turn_of(planned_full)
    # The carry the object enters the turn with, and those picked in it.
    steps = [st for st in result.steps if st.place_pose.x < TURN_START_X]
    lengths, s = carry_lengths(opt, chooser, scene, planned, ring)
    count, seq = fewest_grasps(np.nanmax(np.where(np.isnan(lengths), -1, lengths), axis=1), s)
    print(f"planned path (seed {args.seed}): {len(steps)} pick-and-places over the turn "
          f"({s[-1]:.3f} m); the geometry needs at least {count} on that path")

    best = (count, "planned", planned, seq, lengths, s)
    sweep = []
    if not args.no_sweep:
        for key, path in candidate_paths(opt):
            p = turn_of(path)
            ln, sp = carry_lengths(opt, chooser, scene, p, ring)
            c, sq = fewest_grasps(np.nanmax(np.where(np.isnan(ln), -1, ln), axis=1), sp)
            sweep.append((key, c, p))
            print(f"  path y1={key[0]} xa={key[1]} yb={key[2]}: at least {c} grasps", flush=True)
            if c is not None and (best[0] is None or c < best[0]):
                best = (c, f"y1={key[0]} xa={key[1]} yb={key[2]}", p, sq, ln, sp)
        solved = [c for _, c, _ in sweep if c is not None]
        print(f"{len(sweep)} other paths through the turn: fewest grasps {min(solved) if solved else '-'}, "
              f"median {np.median(solved) if solved else '-'}, {len(sweep) - len(solved)} impossible")
        print(f"best: {best[1]}: {best[0]} grasps")
    draw(args.png, scene, planned, lengths, s, seq, count, angles, best, steps)
    print(f"wrote {args.png}")
    return 0


def draw(png, scene, planned, lengths, s, seq, count, angles, best, steps):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    order = np.argsort(angles)
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.4))
    for ax, (title, ln, sp, sq) in zip(axes[:2], [("planned path", lengths, s, seq),
                                                   (f"best other path ({best[1]})", best[4], best[5], best[3])]):
        rows = np.arange(0, len(sp), GRASP_EVERY)
        img = np.ma.masked_invalid(ln[rows][:, order].T * 100)
        mesh = ax.pcolormesh(sp[rows] * 100, angles[order], img, shading="nearest", cmap="viridis", vmin=0,
                             vmax=max(5.0, float(np.nanmax(ln)) * 100))
        fig.colorbar(mesh, ax=ax, label="longest rigid carry from here (cm)")
        best_k = np.nanargmax(np.where(np.isnan(ln), -1, ln), axis=1)
        for i in sq:
            ax.plot(sp[i] * 100, angles[best_k[i]], "r^", ms=7)
        ax.set_xlabel("object's arc length through the turn (cm)")
        ax.set_ylabel("contact angle: agent seen from the object (deg)")
        ax.set_title(f"{title}: at least {len(sq)} grasps")
    ax = axes[2]
    for w in scene.walls:
        for cx, cy, _yaw, sx, sy in w.world_boxes():
            ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, color="firebrick"))
    ax.plot(planned[:, 0], planned[:, 1], "b-", label="planned object path")
    ax.plot(best[2][:, 0], best[2][:, 1], "g--", label="best other path")
    for st in steps:
        ax.plot(st.pick_pose.x, st.pick_pose.y, "b.", ms=6)
    for i in best[3]:
        ax.plot(best[2][i, 0], best[2][i, 1], "g^", ms=6)
    ax.set_xlim(-1.7, -0.6)
    ax.set_ylim(0.35, 1.45)
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"planner: {len(steps)} carries (picks: dots); geometry: >= {count}")
    fig.tight_layout()
    fig.savefig(png, dpi=90)


if __name__ == "__main__":
    raise SystemExit(main())

"""A picture of a plan: walls, objects (start and end), goal, agent path, object paths and the
numbered pick-and-place points. Matplotlib with the Agg backend (no display needed)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

from .plan import Plan
from .scene import Scene

WALL = "#b22222"
OBJECT = "#c8c8c8"
GOAL_OBJECT = "#4169e1"
AGENT = "#ffd700"
AGENT_PATH = "#8a6d00"
OBJECT_PATH = "#1f3fbf"
OBSTACLE_PATH = "#555555"


def box_corners(body, pose_xy=None) -> list[list[tuple[float, float]]]:
    """The corners of each box of ``body`` at its own pose or with its centre moved to ``pose_xy``."""
    x, y = (body.pose.x, body.pose.y) if pose_xy is None else pose_xy
    c, s = math.cos(body.pose.yaw), math.sin(body.pose.yaw)
    out = []
    for b in body.boxes:
        bx = x + c * b.offset.x - s * b.offset.y
        by = y + s * b.offset.x + c * b.offset.y
        yaw = body.pose.yaw + b.offset.yaw
        cy_, sy_ = math.cos(yaw), math.sin(yaw)
        out.append([(bx + cy_ * u - sy_ * v, by + sy_ * u + cy_ * v)
                    for u, v in ((b.size_x / 2, b.size_y / 2), (-b.size_x / 2, b.size_y / 2),
                                 (-b.size_x / 2, -b.size_y / 2), (b.size_x / 2, -b.size_y / 2))])
    return out


def _boxes(ax, body, pose_xy=None, **style) -> list:
    """Add ``body``'s boxes to ``ax`` as polygons; returns the patches (to move them later)."""
    from matplotlib.patches import Polygon

    patches = [Polygon(pts, closed=True, **style) for pts in box_corners(body, pose_xy)]
    for patch in patches:
        ax.add_patch(patch)
    return patches


def draw_fixed(ax, scene: Scene, goal_zorder: float = 1) -> None:
    """What never moves: the bounds, the walls and the goal region (drawn at ``goal_zorder``)."""
    from matplotlib.patches import Rectangle

    b = scene.bounds
    ax.add_patch(Rectangle((b.x_min, b.y_min), b.x_max - b.x_min, b.y_max - b.y_min,
                           fill=False, edgecolor="black", linewidth=0.8))
    for w in scene.walls:
        _boxes(ax, w, facecolor=WALL, edgecolor="none")
    g = scene.goal
    ax.add_patch(Rectangle((g.x - g.size_x / 2, g.y - g.size_y / 2), g.size_x, g.size_y,
                           fill=False, edgecolor="red", linewidth=1.5, zorder=goal_zorder))
    if g.yaw is not None:  # the required heading, as an arrow from the region's centre
        reach = 0.4 * max(min(g.size_x, g.size_y), 0.1)
        ax.annotate("", xy=(g.x + reach * math.cos(g.yaw), g.y + reach * math.sin(g.yaw)), xytext=(g.x, g.y),
                    arrowprops=dict(arrowstyle="->", color="red", linewidth=1.2), zorder=goal_zorder)


def set_view(ax, scene: Scene) -> None:
    """The scene's bounds with a margin, equal axes, small tick labels."""
    b = scene.bounds
    ax.set_xlim(b.x_min - 0.1, b.x_max + 0.1)
    ax.set_ylim(b.y_min - 0.1, b.y_max + 0.1)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)


def draw_start(ax, scene: Scene) -> None:
    """Walls, bounds and goal, the objects where they start (the goal object in its own colour)
    and the agent: what both the plan's and a failure's picture begin with."""
    from matplotlib.patches import Circle

    draw_fixed(ax, scene)
    for o in scene.objects:
        color = GOAL_OBJECT if o.id == scene.goal_object else OBJECT
        _boxes(ax, o, facecolor=color, edgecolor="black", linewidth=0.5, alpha=0.35)
    ax.add_patch(Circle((scene.agent.pose.x, scene.agent.pose.y), scene.agent.radius,
                        facecolor=AGENT, edgecolor="black", linewidth=0.5, alpha=0.8))


def render_plan(scene: Scene, plan: Optional[Plan], path, title: Optional[str] = None) -> Path:
    """Draw ``plan`` (or only the scene when None) to ``path`` (PNG); returns the path."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    draw_start(ax, scene)
    if plan is not None and len(plan):
        ax.plot(plan.agent[:, 0], plan.agent[:, 1], color=AGENT_PATH, linewidth=0.9, alpha=0.8,
                label="agent")
        for o in scene.objects:
            if o.id not in plan.carried:
                continue
            pts = plan.object_path(o.id, (o.pose.x, o.pose.y))
            color = OBJECT_PATH if o.id == scene.goal_object else OBSTACLE_PATH
            ax.plot(pts[:, 0], pts[:, 1], color=color, linewidth=1.6,
                    label="goal object" if o.id == scene.goal_object else None)
            end = pts[-1]
            _boxes(ax, o, pose_xy=(end[0], end[1]),
                   facecolor=GOAL_OBJECT if o.id == scene.goal_object else OBJECT, edgecolor="black",
                   linewidth=0.8)
        for k, step in enumerate(plan.steps, start=1):
            ax.plot(step.pick_pose.x, step.pick_pose.y, "o", markersize=4, color="black")
            ax.annotate(str(k), (step.pick_pose.x, step.pick_pose.y), textcoords="offset points",
                        xytext=(3, 3), fontsize=7)
        ax.legend(loc="upper right", fontsize=7, framealpha=0.7)
    set_view(ax, scene)
    if title is None:
        title = scene.title or scene.name
        if plan is not None:
            title += f": {plan.pick_and_place_count} pick-and-place, {plan.planning_time:.2f} s (seed {plan.seed})"
    ax.set_title(title, fontsize=9)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def render_failure(scene: Scene, failure: dict, path) -> Path:
    """Draw the scene of a failed plan with what the planner knew when it stopped: the last object
    path it tried, where the goal object got stuck, the narrowest passage; the message as title.
    ``failure``: the plain data of ``segman plan``'s plan.json on failure (``object_path``,
    ``stuck_at``, ``narrowest``, ``code``, ``message``, ``planning_time``)."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(7, 7.6), dpi=110)
    draw_start(ax, scene)
    path_pts = failure.get("object_path")
    if path_pts:
        import numpy as np
        pts = np.asarray(path_pts, dtype=float)
        ax.plot(pts[:, 0], pts[:, 1], "--", color=OBJECT_PATH, linewidth=1.4, label="last object path tried")
    stuck = failure.get("stuck_at")
    if stuck:
        goal = scene.object(scene.goal_object)
        _boxes(ax, goal, pose_xy=(stuck[0], stuck[1]), facecolor="none", edgecolor="red", linewidth=1.5)
        ax.plot(stuck[0], stuck[1], "x", color="red", markersize=9, label="stuck here")
    spot = failure.get("narrowest")
    if spot:
        ax.add_patch(Circle((spot["x"], spot["y"]), max(0.05, spot.get("width", 0.0) / 2), facecolor="none",
                            edgecolor="magenta", linewidth=1.8))
        ax.plot(spot["x"], spot["y"], "+", color="magenta", markersize=10,
                label=f"narrowest: {spot.get('width', 0):.3f} m (needs {spot.get('needed', 0):.3f} m)")
    if path_pts or stuck or spot:
        ax.legend(loc="upper right", fontsize=7, framealpha=0.7)
    set_view(ax, scene)
    title = (f"{scene.title or scene.name}: {failure.get('code', 'failed')} after "
             f"{failure.get('planning_time', 0.0):.2f} s\n"
             + "\n".join(textwrap.wrap(str(failure.get("message", "")), 95)))
    ax.set_title(title, fontsize=8)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out

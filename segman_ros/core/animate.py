"""An animated picture of a plan: walls, goal region, the boxes moving, the agent, the grasp state
(the carried box outlined in orange, a line from the agent to the carried box's centre), the step
being executed and the plan's time. GIF through matplotlib's PillowWriter (Pillow ships with
matplotlib) or MP4 through ffmpeg when it is installed. Pure: no rclpy.

Frames are sampled by the plan's time (``Plan.times``), not per trajectory point, so a long plan
stays small: at most ``max_frames`` frames at ``fps`` frames per second, faster than real time when
the motion is longer than ``max_frames / fps`` seconds. The GIF frames share one palette, so
Pillow stores only the part of each frame that changed.

``frame_states`` is the data behind the pictures (agent and object positions, grasp state, step per
frame); ``animate_plan`` draws and writes them and returns them with the file's facts.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Optional

import numpy as np

from .plan import Plan
from .render import AGENT, AGENT_PATH, GOAL_OBJECT, OBJECT, OBJECT_PATH, WALL, _boxes, box_corners, draw_fixed, set_view
from .scene import Scene

CARRIED_EDGE = "#ff7f0e"   # outline of the box the agent holds, and the agent-to-box line
DEFAULT_FPS = 10
DEFAULT_MAX_FRAMES = 240   # 24 s of GIF at 10 fps
DEFAULT_HOLD_LAST = 2.0    # s the GIF rests on its last frame before looping
DEFAULT_SIZE_PX = 480      # width of the picture


@dataclasses.dataclass
class FrameStates:
    """What every frame shows (F frames)."""
    times: np.ndarray               # (F,) plan time of each frame, s
    agent: np.ndarray               # (F, 2)
    objects: dict[str, np.ndarray]  # id -> (F, 2) centre of each object
    carried: list[str]              # F ids of the held object ("" for none)
    step: list[int]                 # F step numbers (1-based; 0 before the first pick approach)
    point: list[int]                # F trajectory segment indices

    def __len__(self) -> int:
        return len(self.times)


@dataclasses.dataclass
class AnimationResult:
    path: Path
    frames: int
    fps: float
    width: int                      # picture size in pixels
    height: int
    goal_pixel: tuple[int, int]     # the goal region's centre in the picture (column, row)
    states: FrameStates


def frame_times(plan: Plan, fps: float = DEFAULT_FPS, max_frames: int = DEFAULT_MAX_FRAMES) -> np.ndarray:
    """Evenly spaced plan times from the start to the end of the motion (both included)."""
    if len(plan) == 0:
        raise ValueError("an empty plan has nothing to animate")
    total = float(plan.times[-1] - plan.times[0])
    n = 1 if total <= 0 else int(min(max_frames, max(2, math.ceil(total * fps) + 1)))
    return np.linspace(float(plan.times[0]), float(plan.times[-1]), n)


def frame_states(scene: Scene, plan: Plan, times: np.ndarray) -> FrameStates:
    """Agent, objects, grasp state and step at each of ``times`` (linear between trajectory points).

    Between two points an object moves only when both carry it, and then with the agent, so the
    linear interpolation of its per-point positions is exact. At a grasp or release (a zero-length
    motion) the frame shows the state after it; the last frame shows the last point.
    """
    t_pts = np.asarray(plan.times, dtype=float)
    n = len(t_pts)
    paths = {o.id: plan.object_path(o.id, (o.pose.x, o.pose.y)) for o in scene.objects}
    step_of_point = np.zeros(n, dtype=int)
    for k, s in enumerate(plan.steps, start=1):
        step_of_point[s.first_point:s.last_point + 2] = k   # through the release point
    # After the last release: the last step stays on the caption.
    last = 0
    for i in range(n):
        if step_of_point[i]:
            last = step_of_point[i]
        elif last:
            step_of_point[i] = last
    agent = np.empty((len(times), 2))
    objects = {oid: np.empty((len(times), 2)) for oid in paths}
    carried, step, point = [], [], []
    for f, t in enumerate(times):
        if n == 1 or t >= t_pts[-1]:
            i, a = n - 1, 0.0
        else:
            i = int(np.clip(np.searchsorted(t_pts, t, side="right") - 1, 0, n - 2))
            dt = t_pts[i + 1] - t_pts[i]
            a = float(np.clip((t - t_pts[i]) / dt, 0.0, 1.0)) if dt > 0 else 1.0
        j = min(i + 1, n - 1)
        agent[f] = (1 - a) * plan.agent[i] + a * plan.agent[j]
        for oid, p in paths.items():
            objects[oid][f] = (1 - a) * p[i] + a * p[j]
        held = plan.carried[i] if plan.carried[i] == plan.carried[j] else plan.carried[j]
        carried.append(held)
        step.append(int(step_of_point[j if a > 0 else i]))
        point.append(i)
    return FrameStates(np.asarray(times, dtype=float), agent, objects, carried, step, point)


def _caption(plan: Plan, states: FrameStates, f: int) -> str:
    k = states.step[f]
    t = f"t = {states.times[f]:6.2f} s"
    if k == 0:
        return f"{t}   approaching"
    s = plan.steps[k - 1]
    what = "relocate" if s.obstacle_relocation else "move"
    if states.carried[f]:
        state = "carrying"
    elif f == len(states) - 1:
        state = "done"
    elif states.point[f] < s.last_point:
        state = "to the grasp"
    else:
        state = "released"
    return f"{t}   step {k}/{len(plan.steps)}: {what} {s.object_id} ({state})"


def animate_plan(scene: Scene, plan: Plan, path, fps: float = DEFAULT_FPS,
                 max_frames: int = DEFAULT_MAX_FRAMES, size_px: int = DEFAULT_SIZE_PX,
                 hold_last: float = DEFAULT_HOLD_LAST, title: Optional[str] = None) -> AnimationResult:
    """Write the plan's animation to ``path`` (``.gif``, or ``.mp4`` with ffmpeg) and describe it."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from matplotlib.patches import Circle

    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{out.name}: the animation is written as .gif or .mp4")
    if suffix == ".mp4" and not animation.FFMpegWriter.isAvailable():
        raise RuntimeError("writing .mp4 needs ffmpeg on PATH; write a .gif instead")
    states = frame_states(scene, plan, frame_times(plan, fps, max_frames))

    dpi = 80
    b = scene.bounds
    aspect = (b.y_max - b.y_min + 0.2) / (b.x_max - b.x_min + 0.2)
    width_px = 2 * max(80, int(size_px) // 2)                        # even sizes suit video codecs
    height_px = 2 * int(round((width_px * aspect + 0.55 * dpi) / 2))
    fig = plt.figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    # A fixed layout (no tight bbox in movies): the axes fill the width, the title sits on top.
    top = 1 - 0.55 / fig.get_figheight()
    ax = fig.add_axes((0.0, 0.0, 1.0, top))
    ax.set_axis_off()
    draw_fixed(ax, scene, goal_zorder=3)   # the goal's outline stays visible over a box
    set_view(ax, scene)
    if title is None:
        title = f"{scene.title or scene.name}: {plan.pick_and_place_count} pick-and-place (seed {plan.seed})"
    fig.text(0.5, 1 - 0.12 / fig.get_figheight(), title, ha="center", va="top", fontsize=9)
    caption = fig.text(0.02, 1 - 0.34 / fig.get_figheight(), "", ha="left", va="top", fontsize=8,
                       family="monospace")

    trail, = ax.plot([], [], color=AGENT_PATH, linewidth=0.8, alpha=0.6, zorder=1)
    goal_trail, = ax.plot([], [], color=OBJECT_PATH, linewidth=1.2, alpha=0.7, zorder=1)
    bodies = {}
    for o in scene.objects:
        color = GOAL_OBJECT if o.id == scene.goal_object else OBJECT
        bodies[o.id] = (o, _boxes(ax, o, facecolor=color, edgecolor="black", linewidth=0.6, zorder=2))
    grip, = ax.plot([], [], color=CARRIED_EDGE, linewidth=2.0, marker="o", markersize=3,
                    markevery=[1], zorder=5)
    agent = Circle((scene.agent.pose.x, scene.agent.pose.y), scene.agent.radius, facecolor=AGENT,
                   edgecolor="black", linewidth=0.6, zorder=4)
    ax.add_patch(agent)
    seen = np.searchsorted(plan.times, states.times, side="right")   # trajectory points passed
    goal_path = plan.object_path(scene.goal_object, _start_of(scene, scene.goal_object)) \
        if scene.goal_object in bodies else None

    def draw(f: int):
        x, y = states.agent[f]
        agent.center = (x, y)
        upto = max(1, int(seen[f]))
        trail.set_data(np.append(plan.agent[:upto, 0], x), np.append(plan.agent[:upto, 1], y))
        if goal_path is not None:
            gx, gy = states.objects[scene.goal_object][f]
            goal_trail.set_data(np.append(goal_path[:upto, 0], gx), np.append(goal_path[:upto, 1], gy))
        held = states.carried[f]
        for oid, (body, patches) in bodies.items():
            pos = states.objects[oid][f]
            for patch, pts in zip(patches, box_corners(body, (pos[0], pos[1]))):
                patch.set_xy(pts)
                patch.set_edgecolor(CARRIED_EDGE if oid == held else "black")
                patch.set_linewidth(2.0 if oid == held else 0.6)
        if held:
            pos = states.objects[held][f]
            gx, gy = grasp_point(box_corners(bodies[held][0], (pos[0], pos[1])), (x, y))
            grip.set_data([x, gx], [y, gy])
        else:
            grip.set_data([], [])
        caption.set_text(_caption(plan, states, f))
        return []

    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        writer = _gif_writer(fps, hold_last)
    else:
        writer = animation.FFMpegWriter(fps=fps, bitrate=800)
    try:
        with writer.saving(fig, str(out), dpi=dpi):
            for f in range(len(states)):
                draw(f)
                writer.grab_frame()
        width, height = (int(round(v)) for v in fig.get_size_inches() * dpi)
        gx, gy = ax.transData.transform((scene.goal.x, scene.goal.y))
    finally:
        plt.close(fig)
    return AnimationResult(out, len(states), fps, width, height,
                           (int(round(gx)), int(round(height - gy))), states)


def animation_path(value: str, folder) -> Path:
    """Where ``--animate VALUE`` writes: a bare file name goes into ``folder``, a path as given."""
    p = Path(value)
    return Path(folder) / p if p.parent == Path(".") and not p.is_absolute() else p


def grasp_point(boxes_corners, agent_xy) -> tuple[float, float]:
    """The point of the held body nearest the agent's centre (where the agent touches it)."""
    a = np.asarray(agent_xy, dtype=float)
    best, best_d = None, math.inf
    for pts in boxes_corners:
        c = np.asarray(pts, dtype=float)
        centre = c.mean(axis=0)
        ux, uy = (c[0] - c[1]) / 2, (c[1] - c[2]) / 2          # half extents along the box's axes
        hx, hy = float(np.hypot(*ux)), float(np.hypot(*uy))
        ex, ey = ux / max(hx, 1e-12), uy / max(hy, 1e-12)
        d = a - centre
        q = centre + ex * np.clip(d @ ex, -hx, hx) + ey * np.clip(d @ ey, -hy, hy)
        dist = float(np.hypot(*(a - q)))
        if dist < best_d:
            best, best_d = q, dist
    return float(best[0]), float(best[1])


def _start_of(scene: Scene, object_id: str) -> tuple[float, float]:
    o = next(o for o in scene.objects if o.id == object_id)
    return (o.pose.x, o.pose.y)


def _gif_writer(fps: float, hold_last: float):
    """PillowWriter with one palette for all frames (small files) and a rest on the last frame."""
    from matplotlib.animation import PillowWriter
    from PIL import Image

    class GifWriter(PillowWriter):
        def finish(self):
            frames = [im.convert("RGB") for im in self._frames]
            palette = _shared_palette(frames)
            indexed = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in frames]
            step_ms = int(round(1000 / self.fps))
            durations = [step_ms] * len(indexed)
            durations[-1] += int(round(1000 * hold_last))
            indexed[0].save(self.outfile, save_all=True, append_images=indexed[1:],
                            duration=durations, loop=0, optimize=False)

    return GifWriter(fps=fps)


KEY_COLORS = ("#ffffff", "#000000", WALL, "#ff0000", OBJECT, GOAL_OBJECT, AGENT, AGENT_PATH,
              OBJECT_PATH, CARRIED_EDGE)


def _shared_palette(frames):
    """One palette for every frame: the scene's own colours exactly, then the colours of eight
    frames spread over the movie (anti-aliased edges, text) by median cut."""
    from PIL import Image, ImageColor

    picks = [frames[int(k)] for k in np.linspace(0, len(frames) - 1, min(8, len(frames)))]
    w, h = picks[0].size
    montage = Image.new("RGB", (w * len(picks), h))
    for k, im in enumerate(picks):
        montage.paste(im, (k * w, 0))
    keys = [ImageColor.getrgb(c) for c in KEY_COLORS]
    rest = montage.quantize(colors=256 - len(keys), method=Image.Quantize.MEDIANCUT)
    flat = [v for c in keys for v in c] + rest.getpalette()[: 3 * (256 - len(keys))]
    flat += [0] * (768 - len(flat))
    palette = Image.new("P", (1, 1))
    palette.putpalette(flat)
    return palette

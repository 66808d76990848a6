"""``segman plan SCENE``: plan one scene with the core planner (no ROS), check the plan, and write
plan.json and plan.png."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ._options import add_option_arguments, planner_options

HELP = "Plan a scene (file or built-in name) without ROS; write plan.json and plan.png."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", help="scene file (.yaml) or built-in scene name (e.g. corner)")
    parser.add_argument("--seed", type=int, default=None, help="random seed (default: the options' seed)")
    parser.add_argument("--out", default=None, help="output folder (default: out/plan/<scene>)")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="planning time limit in s (default: the options' time_limit; <= 0: none)")
    parser.add_argument("--no-picture", action="store_true", help="skip plan.png")
    parser.add_argument("--animate", nargs="?", const="plan.gif", default=None, metavar="FILE",
                        help="also write an animation of the plan (default plan.gif in the output "
                             "folder; .mp4 needs ffmpeg)")
    add_option_arguments(parser)


def main(args: argparse.Namespace) -> int:
    from ..core import checker, planner
    from ..core.errors import PlanningError
    from ..core.quality import plan_quality
    from ..core.scene import resolve_scene

    try:
        scene = resolve_scene(args.scene)
        options = planner_options(args)
    except (PlanningError, ValueError) as exc:
        print(f"segman plan: {getattr(exc, 'message', exc)}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path("out") / "plan" / scene.name
    print(f"scene {scene.name} ({scene.title or scene.name}): {len(scene.walls)} walls, "
          f"{len(scene.objects)} objects, goal object '{scene.goal_object}'")
    import time
    t0 = time.monotonic()
    try:
        plan = planner.plan(scene, options, seed=args.seed, time_limit=args.time_limit)
    except PlanningError as exc:
        seconds = getattr(exc, "planning_time", None) or (time.monotonic() - t0)
        print(f"no plan: {type(exc).__name__} [{exc.code.name}] in phase '{exc.phase}': {exc.message}")
        print(f"planning time {seconds:.2f} s")
        _write_failure(scene, exc, seconds, options.resolve_seed(args.seed), out, not args.no_picture)
        return 1
    report = checker.check_plan(scene, plan, options)
    out.mkdir(parents=True, exist_ok=True)
    quality = plan_quality(plan, scene)
    data = plan.to_dict()
    data["quality"] = quality.to_dict()
    data["check"] = {"ok": report.ok, "violations": [v.__dict__ for v in report.violations]}
    (out / "plan.json").write_text(json.dumps(data, indent=1))
    print(_summary(plan, report, quality))
    if not args.no_picture:
        from ..core.render import render_plan
        render_plan(scene, plan, out / "plan.png")
    print(f"wrote {out / 'plan.json'}" + ("" if args.no_picture else f" and {out / 'plan.png'}"))
    if getattr(args, "animate", None):
        from ..core.animate import animate_plan, animation_path
        anim = animate_plan(scene, plan, animation_path(args.animate, out))
        print(f"wrote {anim.path} ({anim.frames} frames, {anim.path.stat().st_size / 1e6:.2f} MB)")
    return 0 if report.ok else 1


def _write_failure(scene, exc, seconds: float, seed: int, out: Path, picture: bool) -> None:
    """plan.json (success false, code, phase, message, planning time, what the planner knew when
    it stopped) and a picture of the scene with it."""
    out.mkdir(parents=True, exist_ok=True)
    data = {"scene": scene.name, "seed": seed, "success": False, "code": exc.code.name,
            "phase": exc.phase, "message": exc.message, "planning_time": round(seconds, 4),
            "cause": getattr(exc, "cause", "") or "",
            "stuck_at": getattr(exc, "stuck_at", None), "object_path": getattr(exc, "object_path", None),
            "narrowest": getattr(exc, "narrowest", None)}
    (out / "plan.json").write_text(json.dumps(data, indent=1))
    written = [out / "plan.json"]
    if picture:
        from ..core.render import render_failure
        written.append(render_failure(scene, data, out / "plan.png"))
    print("wrote " + " and ".join(str(p) for p in written))


def _summary(plan, report, quality) -> str:
    s = plan.statistics
    lines = [
        f"seed {plan.seed}: planned in {plan.planning_time:.2f} s, "
        f"{plan.pick_and_place_count} pick-and-place (authors' count {plan.reference_pick_and_place_count}), "
        f"{len(plan)} trajectory points",
        "  " + quality.summary(),
        f"  optimizer: {s.optimizer_calls} calls, {s.optimizer_iterations} iterations, "
        f"{s.optimizer_seconds:.2f} s (building {s.optimizer_build_seconds:.2f} s), "
        f"{s.straight_carries} straight carries in closed form; "
        f"Bi-RRT: {s.rrt_calls} calls, {s.rrt_seconds:.2f} s; outer iterations {s.outer_iterations}",
        "  time per phase: " + ", ".join(f"{k} {v:.2f} s" for k, v in s.phase_times.items() if v >= 0.005),
    ]
    if "refine" in s.phase_times:
        lines.append(f"  refinement: {s.refine_merged} pick-and-places merged, {s.refine_dropped} dropped, "
                     f"{s.refine_straightened} carries straightened, "
                     + (f"{s.refine_switched} side switch (the goal object carried further, the rest planned again), "
                        if s.refine_switched else "")
                     + (f"{s.refine_split} runs of moves cut evenly, " if s.refine_split else "")
                     + f"{s.refine_rejected} changes turned down, "
                     f"{s.refine_seconds:.2f} s" + (" (stopped before the deadline)" if s.refine_stopped else "")
                     + (" (stopped at its bound of tries)" if s.refine_bounded else ""))
    for k, step in enumerate(plan.steps, start=1):
        what = "relocate" if step.obstacle_relocation else "move"
        lines.append(f"  {k:2d}. {what} {step.object_id}: ({step.pick_pose.x:+.3f}, {step.pick_pose.y:+.3f}) -> "
                     f"({step.place_pose.x:+.3f}, {step.place_pose.y:+.3f})  "
                     f"{math.hypot(step.place_pose.x - step.pick_pose.x, step.place_pose.y - step.pick_pose.y):.3f} m, "
                     f"points {step.first_point}-{step.last_point}")
        if k == 12 and len(plan.steps) > 14:
            lines.append(f"  ... {len(plan.steps) - 13} more")
            step = plan.steps[-1]
            lines.append(f"  {len(plan.steps):2d}. move {step.object_id}: ... -> "
                         f"({step.place_pose.x:+.3f}, {step.place_pose.y:+.3f})")
            break
    lines.append(f"  check: {report.summary()}")
    return "\n".join(lines)

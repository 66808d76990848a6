"""segman call: plan through a running node's service (or action, with live progress)."""
from __future__ import annotations

import argparse
import sys
import time

HELP = "Call a running segman_planner node (what `ros2 service call` would do) and print the result."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", nargs="?", default="",
                        help="built-in scene name; empty: the node's latest scene from the topic")
    parser.add_argument("--seed", type=int, default=-1, help="seed (default: the node's parameter)")
    parser.add_argument("--time-limit", type=float, default=0.0, help="s (default: the node's parameter)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="planner option override for this request (repeatable)")
    parser.add_argument("--action", action="store_true", help="use the action, with a progress line")
    parser.add_argument("--node", default="/segman_planner", help="node name (default: /segman_planner)")
    parser.add_argument("--wait", type=float, default=30.0, help="s to wait for the node to appear")
    parser.add_argument("--out", default="", help="also write plan.png of the result into this folder")


def main(args: argparse.Namespace) -> int:
    import rclpy
    from diagnostic_msgs.msg import KeyValue
    from rclpy.action import ActionClient
    from segman_msgs.action import PlanManipulation as PlanAction
    from segman_msgs.srv import PlanManipulation

    from ..ros.session import ros_session

    overrides = []
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            print(f"--set needs KEY=VALUE, got {item!r}", file=sys.stderr)
            return 2
        overrides.append(KeyValue(key=key.strip(), value=value.strip()))
    fields = dict(scene_name=args.scene, seed=args.seed, time_limit=args.time_limit, overrides=overrides)

    with ros_session("segman_call") as node:
        name = f"{args.node.rstrip('/')}/plan"
        if args.action:
            client = ActionClient(node, PlanAction, name)
            if not client.wait_for_server(timeout_sec=args.wait):
                print(f"no action server {name} within {args.wait} s", file=sys.stderr)
                return 3

            def on_feedback(msg) -> None:
                fb = msg.feedback
                sys.stderr.write(f"\r[{fb.elapsed:6.1f} s] {fb.phase:<28} pick-and-places {fb.pick_and_places:3d}"
                                 f"  nodes {fb.nodes_expanded:4d}")
                sys.stderr.flush()

            send = client.send_goal_async(PlanAction.Goal(**fields), feedback_callback=on_feedback)
            rclpy.spin_until_future_complete(node, send)
            handle = send.result()
            if not handle.accepted:
                print("goal rejected", file=sys.stderr)
                return 4
            result_future = handle.get_result_async()
            try:
                rclpy.spin_until_future_complete(node, result_future)
            except KeyboardInterrupt:
                cancel = handle.cancel_goal_async()
                rclpy.spin_until_future_complete(node, cancel, timeout_sec=5.0)
                rclpy.spin_until_future_complete(node, result_future, timeout_sec=10.0)
            sys.stderr.write("\n")
            response = result_future.result().result
        else:
            client = node.create_client(PlanManipulation, name)
            if not client.wait_for_service(timeout_sec=args.wait):
                print(f"no service {name} within {args.wait} s", file=sys.stderr)
                return 3
            started = time.monotonic()
            future = client.call_async(PlanManipulation.Request(**fields))
            rclpy.spin_until_future_complete(node, future)
            response = future.result()
            print(f"round trip {time.monotonic() - started:.2f} s")
        print(summary(response))
        if args.out and response.success and args.scene:
            from pathlib import Path

            from ..core.render import render_plan
            from ..core.scene import load_builtin_scene
            from ..ros.conversions import plan_from_response
            out = Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
            scene = load_builtin_scene(args.scene)
            render_plan(scene, plan_from_response(response, scene), out / "plan.png")
            print(f"picture: {out / 'plan.png'}")
        return 0 if response.success else 1


def summary(response) -> str:
    from segman_msgs.srv import PlanManipulation
    codes = {getattr(PlanManipulation.Response, n): n for n in dir(PlanManipulation.Response)
             if n.isupper() and isinstance(getattr(PlanManipulation.Response, n), int)}
    lines = [f"success: {response.success}   error: {codes.get(response.error_code, response.error_code)}"
             + (f" ({response.error_msg})" if response.error_msg else "")]
    if response.failed_phase:
        lines.append(f"failed phase: {response.failed_phase}")
    lines.append(f"planning time: {response.planning_time:.2f} s   seed: {response.seed}   "
                 f"scene age: {response.scene_age:.2f} s")
    if response.success:
        pts = response.trajectory.points
        duration = pts[-1].time_from_start.sec + pts[-1].time_from_start.nanosec * 1e-9 if pts else 0.0
        lines.append(f"trajectory: {len(pts)} points, {duration:.1f} s, joints {list(response.trajectory.joint_names)}")
        for i, step in enumerate(response.steps, 1):
            kind = "relocate" if step.obstacle_relocation else "deliver"
            lines.append(f"  {i:2d}. {kind:8s} {step.object_id:8s} ({step.pick_pose.x:+.2f}, {step.pick_pose.y:+.2f})"
                         f" -> ({step.place_pose.x:+.2f}, {step.place_pose.y:+.2f})  points "
                         f"{step.first_point}-{step.last_point}")
        s = response.statistics
        lines.append(f"statistics: optimizer calls {s.optimizer_calls}, RRT calls {s.rrt_calls}, "
                     f"search nodes {s.search_nodes_expanded}, pick-and-places {s.pick_and_place_count}")
    if response.bag_path:
        lines.append(f"bag: {response.bag_path}")
    if response.recording_error:
        lines.append(f"recording failed: {response.recording_error}")
    return "\n".join(lines)

"""segman scene: scene file tools (publish one as the node's latched scene, check one)."""
from __future__ import annotations

import argparse
import sys
import time

HELP = "Publish a scene file as the latched scene topic, or check a scene file."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True)
    pub = sub.add_parser("publish", help="publish FILE (or a built-in name) on the scene topic, latched")
    pub.add_argument("file")
    pub.add_argument("--topic", default="/scene", help="topic (default: /scene)")
    pub.add_argument("--hold", type=float, default=-1.0,
                     help="s to keep publishing (latched: late subscribers get it); <0: until Ctrl-C")
    chk = sub.add_parser("check", help="validate FILE and print a summary")
    chk.add_argument("file")


def main(args: argparse.Namespace) -> int:
    from ..core.errors import SceneError
    from ..core.scene import resolve_scene
    try:
        scene = resolve_scene(args.file)
    except SceneError as exc:
        print(f"invalid scene: {exc.message}", file=sys.stderr)
        return 1
    if args.action == "check":
        print(f"{scene.name}: {len(scene.walls)} walls, {len(scene.objects)} objects, goal object "
              f"'{scene.goal_object}', relocatable {list(scene.relocatable)}")
        return 0
    import rclpy
    from segman_msgs.msg import Scene as SceneMsg

    from ..ros.conversions import scene_to_msg
    from ..ros.qos import LATCHED
    from ..ros.session import ros_session
    with ros_session("segman_scene_publisher", quiet_interrupt=True) as node:
        pub = node.create_publisher(SceneMsg, args.topic, LATCHED)
        pub.publish(scene_to_msg(scene, node.get_clock().now().to_msg()))
        print(f"published '{scene.name}' on {args.topic}", flush=True)
        end = time.monotonic() + args.hold if args.hold >= 0 else float("inf")
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
    return 0

"""segman replay: re-plan a recorded bag offline and compare, or republish it into a live graph."""
from __future__ import annotations

import argparse
import json
import sys
import time

HELP = "Re-plan a recorded bag with its seed and parameters and compare with the recorded result."

TRAJECTORY_TOLERANCE = 1e-6  # m; same seed and parameters give the same plan, up to float noise


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="bag folder written by the node")
    parser.add_argument("--publish", action="store_true",
                        help="republish the recorded messages with their recorded timing instead")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor with --publish")
    parser.add_argument("--animate", nargs="?", const="-", default=None, metavar="FILE",
                        help="instead: write an animation of the recorded plan (.gif, or .mp4 with ffmpeg; "
                             "default out/replay/<bag name>.gif)")


def _find(messages, suffix: str):
    for m in messages:
        if m.topic.endswith(suffix):
            return m
    return None


def replan(bag_path: str):
    """(recorded response, replanned response) of a bag; no ROS graph involved.

    The recorded request goes through the node's own request path (``ros.requests.answer``)
    with the recorded scene, planner parameters and node parameters; the plan runs in this
    process instead of a worker."""
    from segman_msgs.srv import PlanManipulation

    from ..core.options import NodeOptions, PlannerOptions
    from ..ros import bag, requests

    messages, custom = bag.read_bag(bag_path)
    scene_rec, req_rec, resp_rec = (_find(messages, s) for s in ("/scene", "/plan/request", "/plan/response"))
    if not (scene_rec and req_rec and resp_rec):
        raise ValueError(f"{bag_path}: not a plan bag (needs scene, plan/request, plan/response)")
    request, recorded = req_rec.to_ros(), resp_rec.to_ros()
    params = PlannerOptions.from_dict(json.loads(custom.get("parameters", "{}")))
    node_opts = NodeOptions.from_dict(json.loads(custom.get("node_parameters", "{}")))
    fresh = PlanManipulation.Response(seed=int(request.seed))
    requests.answer(request, fresh, params, node_opts, requests.RecordedScenes(request, scene_rec.to_ros()),
                    run=lambda job: job.run().to_dict())
    return recorded, fresh


def compare(recorded, fresh, tolerance: float = TRAJECTORY_TOLERANCE) -> list[str]:
    """Differences between two responses: success, error code, steps exactly, trajectory within tolerance."""
    diffs = []
    if recorded.seed != fresh.seed:
        diffs.append(f"seed: recorded {recorded.seed}, replayed {fresh.seed}")
    if recorded.success != fresh.success:
        diffs.append(f"success: recorded {recorded.success}, replayed {fresh.success}")
    if recorded.error_code != fresh.error_code:
        diffs.append(f"error_code: recorded {recorded.error_code}, replayed {fresh.error_code} ({fresh.error_msg})")
    rs, fs = list(recorded.steps), list(fresh.steps)
    if len(rs) != len(fs):
        diffs.append(f"steps: recorded {len(rs)}, replayed {len(fs)}")
    for i, (a, b) in enumerate(zip(rs, fs)):
        if a != b:
            diffs.append(f"step {i}: recorded {a.object_id} ({a.pick_pose.x:.6f}, {a.pick_pose.y:.6f})->"
                         f"({a.place_pose.x:.6f}, {a.place_pose.y:.6f}) points {a.first_point}-{a.last_point}; "
                         f"replayed {b.object_id} ({b.pick_pose.x:.6f}, {b.pick_pose.y:.6f})->"
                         f"({b.place_pose.x:.6f}, {b.place_pose.y:.6f}) points {b.first_point}-{b.last_point}")
    ra, fa = recorded.trajectory.points, fresh.trajectory.points
    if len(ra) != len(fa):
        diffs.append(f"trajectory: recorded {len(ra)} points, replayed {len(fa)}")
    else:
        worst = max((max(abs(p - q) for p, q in zip(a.positions, b.positions)) for a, b in zip(ra, fa)),
                    default=0.0)
        if worst > tolerance:
            diffs.append(f"trajectory: positions differ by up to {worst:.3g} m (tolerance {tolerance:g})")
    return diffs


def publish(bag_path: str, rate: float) -> int:
    from ..ros import bag
    from ..ros.qos import LATCHED
    from ..ros.session import ros_session
    messages, _ = bag.read_bag(bag_path)
    with ros_session("segman_replay") as node:
        pubs = {}
        for m in messages:
            if m.topic not in pubs:
                pubs[m.topic] = node.create_publisher(bag.message_class(m.type_name), m.topic, LATCHED)
        time.sleep(0.5)  # let subscribers match before the first message
        start_wall, start_bag = time.monotonic(), messages[0].time_ns if messages else 0
        for m in messages:
            due = start_wall + (m.time_ns - start_bag) / 1e9 / rate
            time.sleep(max(0.0, due - time.monotonic()))
            pubs[m.topic].publish(m.to_ros())
            print(f"{(m.time_ns - start_bag) / 1e9:8.3f} s  {m.topic}  [{m.type_name}]", flush=True)
        time.sleep(1.0)  # latched: give late subscribers a moment
    return 0


def main(args: argparse.Namespace) -> int:
    if getattr(args, "animate", None):
        from . import _animate_bag
        return _animate_bag.main(args.bag, args.animate)
    if args.publish:
        return publish(args.bag, args.rate)
    recorded, fresh = replan(args.bag)
    diffs = compare(recorded, fresh)
    print(f"recorded: success {recorded.success}, error {recorded.error_code}, {len(recorded.steps)} steps, "
          f"{len(recorded.trajectory.points)} points")
    print(f"replayed: success {fresh.success}, error {fresh.error_code}, {len(fresh.steps)} steps, "
          f"{len(fresh.trajectory.points)} points")
    if diffs:
        print("MISMATCH:\n  " + "\n  ".join(diffs))
        return 1
    print("match")
    return 0


if __name__ == "__main__":
    sys.exit(main(argparse.Namespace(bag=sys.argv[1], publish=False, rate=1.0)))

"""segman replay: re-plan a recorded bag offline and compare, or republish it into a live graph.

Nothing in a bag is trusted: ``ros.bag.read_bag`` checks the files and CRCs, the recorded
custom data must equal the mcap file's copy of it (its metadata record has no CRC), the recorded
parameters are validated as the node validates them (``PlannerOptions.from_dict``,
``NodeOptions.from_dict``) and the recorded request takes the node's request path. A bag that
fails any of this is reported as one line with exit code ``CORRUPT``."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

HELP = "Re-plan a recorded bag with its seed and parameters and compare with the recorded result."

MATCH, MISMATCH, USAGE, CORRUPT, INTERNAL = 0, 1, 2, 3, 4
EXIT_CODES = f"""exit codes:
  {MATCH}  match (or --publish / --animate done)
  {MISMATCH}  mismatch: the replayed result differs from the recorded one (a diff is printed);
     with --animate: the bag holds no successful plan to draw
  {USAGE}  usage error (bad arguments)
  {CORRUPT}  corrupt or malformed bag: missing path, not a folder, bad metadata.yaml, a file
     outside the bag folder, truncated or corrupt mcap (CRC), invalid recorded parameters
     or seed, metadata.yaml's custom_data and the mcap file's copy differing; one line on
     stderr says what
  {INTERNAL}  internal error of segman replay itself (one line on stderr)"""

TRAJECTORY_TOLERANCE = 1e-6  # m; same seed and parameters give the same plan, up to float noise


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXIT_CODES
    parser.add_argument("bag", help="bag folder written by the node")
    parser.add_argument("--publish", action="store_true",
                        help="republish the recorded messages with their recorded timing instead")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor with --publish")
    parser.add_argument("--wait", type=float, default=10.0, metavar="S",
                        help="with --publish: wait up to S seconds for a subscriber before the first message "
                             "(default 10; 0: do not wait)")
    parser.add_argument("--animate", nargs="?", const="-", default=None, metavar="FILE",
                        help="instead: write an animation of the recorded plan (.gif, or .mp4 with ffmpeg; "
                             "default out/replay/<bag name>.gif)")


class CorruptBag(ValueError):
    """A bag that cannot be replayed as recorded (``ros.bag.BagError`` and invalid recorded values)."""


def _json_mapping(custom: dict, key: str, name: str) -> dict:
    if key not in custom:
        raise CorruptBag(f"{name}: custom_data has no '{key}'")
    try:
        value = json.loads(custom[key])
    except ValueError as exc:
        raise CorruptBag(f"{name}: custom_data '{key}' is not JSON ({exc})") from None
    if not isinstance(value, dict):
        raise CorruptBag(f"{name}: custom_data '{key}' is not a JSON object")
    return value


def _one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    if " (known: " in text:
        text = text.split(" (known: ")[0]
    return text if len(text) <= limit else text[: limit - 3] + "..."


def recorded_options(custom: dict, name: str):
    """(PlannerOptions, NodeOptions, seed) recorded in a bag's custom data, validated as the node
    validates parameters; raises ``CorruptBag``."""
    from ..core.errors import PlanningError
    from ..core.options import NodeOptions, PlannerOptions
    seed = custom.get("seed")
    if seed is None:
        raise CorruptBag(f"{name}: custom_data has no 'seed'")
    try:
        int(seed, 10)
    except (TypeError, ValueError):
        raise CorruptBag(f"{name}: recorded seed {str(seed)[:40]!r} is not an integer") from None
    loaded = []
    for key, cls in (("parameters", PlannerOptions), ("node_parameters", NodeOptions)):
        data = _json_mapping(custom, key, name)
        try:
            loaded.append(cls.from_dict(data))
        except (PlanningError, ValueError, TypeError) as exc:
            message = getattr(exc, "message", None) or str(exc)
            raise CorruptBag(f"{name}: recorded {key} rejected: {_one_line(message)}") from None
    return loaded[0], loaded[1], int(seed)


def replan(bag_path: str):
    """(recorded response, replanned response) of a bag; no ROS graph involved.

    The recorded request goes through the node's own request path (``ros.requests.answer``)
    with the recorded scene, planner parameters and node parameters; the plan runs in this
    process instead of a worker. Raises ``CorruptBag`` or ``ros.bag.BagError`` for a bag that
    cannot be trusted."""
    from segman_msgs.srv import PlanManipulation

    from ..ros import bag, requests

    messages, custom, copy = bag.read_bag_with_copy(bag_path)
    name = os.path.basename(os.path.normpath(str(bag_path)))
    scene, request, recorded = bag.plan_messages(messages)
    if scene is None or request is None or recorded is None:
        raise CorruptBag(f"{name}: not a plan bag (needs the scene, the request and the response)")
    params, node_opts, _seed = recorded_options(custom, name)
    if not copy:   # (MCAP gives metadata records no CRC: the copy is what catches a flipped byte there)
        raise CorruptBag(f"{name}: the mcap file keeps no copy of custom_data")
    for key in sorted(set(copy) | set(custom)):
        if copy.get(key) != custom.get(key):
            raise CorruptBag(f"{name}: custom_data '{key}' differs between metadata.yaml and the mcap file's copy")
    fresh = PlanManipulation.Response(seed=int(request.seed))
    requests.answer(request, fresh, params, node_opts, requests.RecordedScenes(request, scene),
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


def _wait_for_subscribers(pubs: dict, wait: float) -> None:
    """Until a subscriber of any recorded topic has matched (then a moment for the others, which
    discovery finds at about the same time), at most ``wait`` seconds: on a loaded machine
    discovery can take seconds, and a message published before it is lost to a volatile reader."""
    end = time.monotonic() + wait
    while time.monotonic() < end and not any(p.get_subscription_count() for p in pubs.values()):
        time.sleep(0.05)
    time.sleep(min(0.5, max(0.0, end - time.monotonic())))


def publish(bag_path: str, rate: float, wait: float = 10.0) -> int:
    from ..ros import bag
    from ..ros.qos import LATCHED
    from ..ros.session import ros_session
    messages, _ = bag.read_bag(bag_path)
    bag.plan_messages(messages)  # every recorded message decodes as its type
    with ros_session("segman_replay") as node:
        pubs = {}
        for m in messages:
            if m.topic not in pubs:
                pubs[m.topic] = node.create_publisher(bag.message_class(m.type_name), m.topic, LATCHED)
        _wait_for_subscribers(pubs, wait)
        start_wall, start_bag = time.monotonic(), messages[0].time_ns if messages else 0
        for m in messages:
            due = start_wall + (m.time_ns - start_bag) / 1e9 / rate
            time.sleep(max(0.0, due - time.monotonic()))
            pubs[m.topic].publish(m.to_ros())
            print(f"{(m.time_ns - start_bag) / 1e9:8.3f} s  {m.topic}  [{m.type_name}]", flush=True)
        time.sleep(1.0)  # latched: give late subscribers a moment
    return 0


def _run(args: argparse.Namespace) -> int:
    if getattr(args, "animate", None):
        from . import _animate_bag
        return _animate_bag.main(args.bag, args.animate)
    if args.publish:
        return publish(args.bag, args.rate, args.wait)
    recorded, fresh = replan(args.bag)
    diffs = compare(recorded, fresh)
    print(f"recorded: success {recorded.success}, error {recorded.error_code}, {len(recorded.steps)} steps, "
          f"{len(recorded.trajectory.points)} points")
    print(f"replayed: success {fresh.success}, error {fresh.error_code}, {len(fresh.steps)} steps, "
          f"{len(fresh.trajectory.points)} points")
    if diffs:
        print("MISMATCH:\n  " + "\n  ".join(diffs))
        return MISMATCH
    print("match")
    return MATCH


def main(args: argparse.Namespace) -> int:
    """Exit codes: see ``EXIT_CODES``. A corrupt bag is one line on stderr, never a traceback."""
    from ..ros.bag import BagError
    try:
        return _run(args)
    except (BagError, CorruptBag) as exc:
        print(f"segman replay: corrupt bag: {_one_line(exc, 300)}", file=sys.stderr)
        return CORRUPT
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a bug of ours, not of the bag: still one line
        if os.environ.get("SEGMAN_DEBUG"):
            raise
        print(f"segman replay: internal error: {type(exc).__name__}: {_one_line(exc, 300)} "
              f"(SEGMAN_DEBUG=1 shows the traceback)", file=sys.stderr)
        return INTERNAL


if __name__ == "__main__":
    sys.exit(main(argparse.Namespace(bag=sys.argv[1], publish=False, rate=1.0)))

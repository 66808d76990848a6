"""segman stress: reliability figures of a live node that this command starts itself.

Runs, against one node: sequential requests (failures by code, resident memory growth of the node
and its worker), concurrent clients (every call answered: a plan or BUSY), deadline accuracy
(worst overshoot of TIMEOUT answers), determinism under load, a worker killed mid-plan, an
unwritable bag directory, and the node killed mid-plan; then reads back every bag written.
Everything runs on localhost DDS with a domain id of its own.
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import re
import signal
import tempfile
import time
from pathlib import Path

HELP = "Reliability benchmark of a live node (faults, load, deadlines); prints the figures."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--requests", type=int, default=200, help="sequential requests (default 200)")
    parser.add_argument("--clients", type=int, default=8, help="concurrent clients (default 8)")
    parser.add_argument("--deadlines", default="0.3,0.5,1.0,2.0", help="time limits tried, s")
    parser.add_argument("--scene", default="corner", help="scene of the load parts (default corner)")
    parser.add_argument("--quick", action="store_true", help="small counts, for CI")
    parser.add_argument("--json", default="", help="also write the figures to this file")


def _rss_kib(pid: int | None) -> int:
    if not pid:
        return 0
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    m = re.search(r"VmRSS:\s+(\d+)", text)
    return int(m.group(1)) if m else 0


def _worker_pid(log: Path) -> int | None:
    pids = re.findall(r"planning worker started \(pid (\d+)\)", log.read_text())
    return int(pids[-1]) if pids else None


def _wait_log(log: Path, text: str, proc, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if text in log.read_text():
            return
        if proc.poll() is not None:
            raise RuntimeError(f"node exited ({proc.returncode}); log: {log}")
        time.sleep(0.1)
    raise RuntimeError(f"node not ready within {timeout} s; log: {log}")


def _stop(proc) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)  # the session of the node we started
        try:
            proc.wait(10)
        except Exception:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def main(args: argparse.Namespace) -> int:
    from .. import ros_env
    ros_env.apply_local_env()  # this command is a launcher: its graph stays on this machine
    from diagnostic_msgs.msg import KeyValue
    from ..core.errors import ErrorCode
    from ..core.scene import load_builtin_scene, scene_from_dict, scene_to_dict
    from ..ros import bag, conversions, launch
    from ..ros.client import PlannerClient

    n_seq = 20 if args.quick else args.requests
    n_clients = 4 if args.quick else args.clients
    limits = [float(v) for v in args.deadlines.split(",")][: 2 if args.quick else None]
    work = Path(tempfile.mkdtemp(prefix="segman_stress_"))
    bag_dir, log = work / "bags", work / "node.log"
    domain = ros_env.fresh_domain_id()
    figures: dict = {"domain_id": domain, "work_dir": str(work)}

    d = scene_to_dict(load_builtin_scene("corner"))  # the goal walled in: every plan runs to its limit
    d["walls"] += [{"id": "box_v", "x": -1.1, "y": 1.55, "size": [0.1, 0.8]},
                   {"id": "box_h", "x": -1.55, "y": 1.1, "size": [0.9, 0.1]}]
    slow_scene = conversions.scene_to_msg(scene_from_dict(d))
    slow = [KeyValue(key="rrt_time_limit", value="5.0")]

    def codes(responses) -> dict:
        return dict(collections.Counter(ErrorCode(r.error_code).name for r in responses))

    proc = launch.start_node(bag_dir, log, domain)
    client = None
    try:
        _wait_log(log, "planning worker started", proc)
        client = PlannerClient(domain)
        client.ready()

        # 1. sequential load and memory
        rss, responses = [], []
        started = time.monotonic()
        for i in range(n_seq):
            responses.append(client.plan(scene_name=args.scene, seed=i % 10))
            if i % max(1, n_seq // 10) == 0 or i == n_seq - 1:
                rss.append(_rss_kib(proc.pid) + _rss_kib(_worker_pid(log)))
        figures["sequential"] = {"requests": n_seq, "by_code": codes(responses),
                                 "seconds": round(time.monotonic() - started, 1),
                                 "rss_kib_samples": rss, "rss_growth_kib": rss[-1] - rss[0],
                                 "rss_growth_second_half_kib": rss[-1] - rss[len(rss) // 2]}

        # 2. concurrent clients, and determinism while others are refused
        alone = client.plan(scene_name=args.scene, seed=42)
        futures = [client.plan_async(scene_name=args.scene, seed=42)]
        futures += [client.plan_async(scene_name=args.scene, seed=100 + k) for k in range(n_clients - 1)]
        answered = []
        for f in futures:
            answered.append(client.wait(f, 120))
        same = (answered[0].success and list(answered[0].steps) == list(alone.steps)
                and [list(p.positions) for p in answered[0].trajectory.points]
                == [list(p.positions) for p in alone.trajectory.points])
        figures["concurrent"] = {"clients": n_clients, "answered": len(answered), "by_code": codes(answered),
                                 "only_success_or_busy": all(r.success or r.error_code == ErrorCode.BUSY
                                                             for r in answered),
                                 "same_plan_under_load": bool(same)}

        # 3. deadline accuracy
        overshoots = []
        timeout_codes = []
        for limit in limits:
            t0 = time.monotonic()
            r = client.plan(use_inline_scene=True, scene=slow_scene, time_limit=limit, overrides=slow)
            overshoots.append(time.monotonic() - t0 - limit)
            timeout_codes.append(r)
        figures["deadlines"] = {"limits_s": limits, "by_code": codes(timeout_codes),
                                "worst_overshoot_s": round(max(overshoots), 3),
                                "overshoots_s": [round(o, 3) for o in overshoots]}

        # 4. the worker killed mid-plan
        pid = _worker_pid(log)
        f = client.plan_async(use_inline_scene=True, scene=slow_scene, time_limit=20.0, overrides=slow)
        time.sleep(1.0)
        os.kill(pid, signal.SIGKILL)  # the worker of the node we started
        killed = client.wait(f, 30)
        after = client.plan(scene_name=args.scene, seed=1)
        figures["worker_kill"] = {"answer": ErrorCode(killed.error_code).name, "message": killed.error_msg,
                                  "next_request": ErrorCode(after.error_code).name}

        # 5. an unwritable bag directory
        blocker = work / "a_file"
        blocker.write_text("not a directory")
        client.set_param("bag_dir", str(blocker / "bags"))
        r = client.plan(scene_name=args.scene, seed=1)
        client.set_param("bag_dir", str(bag_dir))
        figures["unwritable_bag_dir"] = {"plan_returned": bool(r.success), "recording_error": r.recording_error}

        # 6. the node killed mid-plan
        client.plan_async(use_inline_scene=True, scene=slow_scene, time_limit=20.0, overrides=slow)
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if client is not None:
            client.close()
        _stop(proc)

    # 7. every bag under a final name reads back
    final = [p for p in bag_dir.iterdir() if not p.name.startswith(".")] if bag_dir.exists() else []
    unreadable = []
    for p in final:
        try:
            messages, _ = bag.read_bag(p)
            for m in messages:
                m.to_ros()
        except Exception as exc:  # report, do not stop
            unreadable.append(f"{p.name}: {exc}")
    figures["bags"] = {"written": len(final), "verified": len(final) - len(unreadable),
                       "unreadable": unreadable,
                       "temporary_left": len([p for p in bag_dir.iterdir() if p.name.endswith(".tmp")])
                       if bag_dir.exists() else 0}

    _print(figures)
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    healthy = (figures["concurrent"]["only_success_or_busy"] and figures["concurrent"]["same_plan_under_load"]
               and figures["worker_kill"]["answer"] == "INTERNAL" and figures["worker_kill"]["next_request"] == "NONE"
               and figures["unwritable_bag_dir"]["plan_returned"] and not unreadable
               and set(figures["deadlines"]["by_code"]) == {"TIMEOUT"})
    return 0 if healthy else 1


def _print(f: dict) -> None:
    s, c, d = f["sequential"], f["concurrent"], f["deadlines"]
    print(f"sequential: {s['requests']} requests in {s['seconds']} s, by code {s['by_code']}")
    print(f"  resident memory (node + worker, KiB): {s['rss_kib_samples'][0]} -> {s['rss_kib_samples'][-1]} "
          f"(growth {s['rss_growth_kib']}, second half {s['rss_growth_second_half_kib']})")
    print(f"concurrent: {c['clients']} clients, {c['answered']} answered, by code {c['by_code']}, "
          f"same plan under load: {c['same_plan_under_load']}")
    print(f"deadlines: limits {d['limits_s']} s -> {d['by_code']}, worst overshoot {d['worst_overshoot_s']} s")
    print(f"worker killed mid-plan: {f['worker_kill']['answer']} ({f['worker_kill']['message']}); "
          f"next request {f['worker_kill']['next_request']}")
    print(f"unwritable bag dir: plan returned {f['unwritable_bag_dir']['plan_returned']}, "
          f"recording error '{f['unwritable_bag_dir']['recording_error']}'")
    b = f["bags"]
    print(f"bags: {b['written']} written, {b['verified']} verified, {len(b['unreadable'])} unreadable, "
          f"{b['temporary_left']} temporary left by the killed node")

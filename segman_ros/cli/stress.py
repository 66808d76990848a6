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
import dataclasses
import json
import os
import re
import signal
import tempfile
import time
from pathlib import Path

DEADLINE_MARGIN = 2.0  # s an answer may come after its time limit (kill grace, fresh worker, round trip)

HELP = "Reliability benchmark of a live node (faults, load, deadlines); prints the figures."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--requests", type=int, default=200, help="sequential requests (default 200)")
    parser.add_argument("--clients", type=int, default=8, help="concurrent clients (default 8)")
    parser.add_argument("--deadlines", default="0.3,0.5,1.0,2.0", help="time limits tried, s")
    parser.add_argument("--scene", default="corner", help="scene of the load parts (default corner)")
    parser.add_argument("--deadline-scene", default="four_blocks",
                        help="scene planned under each time limit (default four_blocks)")
    parser.add_argument("--burst", type=int, default=64, help="clients calling at the same instant (default 64)")
    parser.add_argument("--queue-size", type=int, default=8,
                        help="queue_size of the node whose responsiveness is measured while full (default 8)")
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


def _hwm_kib(pid: int | None) -> int:
    """Peak resident memory of a process so far (VmHWM), KiB; 0 when it is gone."""
    if not pid:
        return 0
    try:
        m = re.search(r"VmHWM:\s+(\d+)", Path(f"/proc/{pid}/status").read_text())
    except OSError:
        return 0
    return int(m.group(1)) if m else 0


def _with_peak_rss(client, call):
    """``call()`` while sampling the planning worker's peak resident memory; (answer, peak MB)."""
    import threading
    pid = client.worker_pid()
    peak, done = [0], threading.Event()

    def sample() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], _hwm_kib(pid))
            done.wait(0.05)
    t = threading.Thread(target=sample, daemon=True)
    t.start()
    try:
        answer = call()
    finally:
        done.set()
        t.join()
    return answer, round(max(peak[0], _hwm_kib(pid)) / 1024, 1)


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


def burst(domain_id: int, clients: int, timeout: float = 60.0, settle: float = 3.0, **fields) -> dict:
    """``clients`` service clients (one node, a process of their own: run ``burst_main``) call the
    node at the same instant; how many were answered, by code."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from segman_msgs.srv import PlanManipulation

    from ..core.errors import ErrorCode
    from ..ros.qos import REQUESTS
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node(f"segman_burst_{os.getpid()}", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        callers = [node.create_client(PlanManipulation, "/segman_planner/plan", qos_profile=REQUESTS)
                   for _ in range(clients)]
        for c in callers:
            if not c.wait_for_service(timeout_sec=30):
                raise RuntimeError("the service did not appear")
        end = time.monotonic() + settle  # the node discovers each client's response reader too
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        fields = fields or {"scene_name": "corner"}
        started = time.monotonic()
        futures = [c.call_async(PlanManipulation.Request(**fields)) for c in callers]
        end = started + timeout
        while not all(f.done() for f in futures) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        answered = [f.result() for f in futures if f.done()]
        return {"clients": clients, "answered": len(answered),
                "by_code": dict(collections.Counter(ErrorCode(r.error_code).name for r in answered)),
                "seconds": round(time.monotonic() - started, 2)}
    finally:
        rclpy.try_shutdown(context=context)


def burst_main(argv: list[str]) -> None:
    """``python -m segman_ros.cli.stress --burst DOMAIN CLIENTS [JSON fields]``: print ``burst``'s
    figures as one JSON line."""
    domain, clients = int(argv[0]), int(argv[1])
    fields = json.loads(argv[2]) if len(argv) > 2 else {}
    print(json.dumps(burst(domain, clients, **fields)), flush=True)


def run_burst(domain_id: int, clients: int, fields: dict | None = None, timeout: float = 120.0) -> dict:
    """``burst`` in a process of its own (its clients meet the node as separate participants)."""
    import subprocess
    import sys

    from .. import ros_env
    out = subprocess.run([sys.executable, "-m", "segman_ros.cli.stress", "--burst", str(domain_id), str(clients),
                          json.dumps(fields or {})], env=ros_env.local_env(domain_id), capture_output=True,
                         text=True, timeout=timeout)
    if out.returncode != 0:
        raise RuntimeError(f"burst client failed ({out.returncode}): {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


@dataclasses.dataclass(frozen=True)
class Settings:
    """What one stress run does (``--quick`` makes every count small)."""
    scene: str                   # scene of the load parts
    deadline_scene: str          # scene planned under each time limit
    sequential: int              # sequential requests
    clients: int                 # concurrent clients
    burst: int                   # clients at the same instant
    queue_size: int              # queue_size of the stalled node
    limits: list[float]          # time limits tried, s
    tasks: list[str]             # scenes whose peak worker memory is measured
    bounds: list[float]          # half sides of the halls Corner's contents are placed in, m

    @staticmethod
    def from_args(args: argparse.Namespace) -> "Settings":
        scene_dir = Path(__file__).resolve().parents[2] / "config" / "scenes"
        return Settings(
            scene=args.scene, deadline_scene=args.deadline_scene,
            sequential=20 if args.quick else args.requests, clients=4 if args.quick else args.clients,
            burst=16 if args.quick else args.burst, queue_size=args.queue_size,
            limits=[float(v) for v in args.deadlines.split(",")][: 2 if args.quick else None],
            tasks=["corner", "lock"] if args.quick else sorted(p.stem for p in scene_dir.glob("*.yaml")),
            bounds=[10.0, 100.0] if args.quick else [10.0, 30.0, 100.0])


def _codes(responses) -> dict:
    from ..core.errors import ErrorCode
    return dict(collections.Counter(ErrorCode(r.error_code).name for r in responses))


def _deadlines(c, scene: str, limits: list[float]) -> dict:
    """Plan ``scene`` under each time limit; how late did the answers come?"""
    overshoots, answers = [], []
    for limit in limits:
        t0 = time.monotonic()
        answers.append(c.plan(scene_name=scene, seed=1, time_limit=limit))
        overshoots.append(time.monotonic() - t0 - limit)
    return {"scene": scene, "limits_s": limits, "by_code": _codes(answers),
            "worst_overshoot_s": round(max(overshoots), 3),
            "overshoots_s": [round(o, 3) for o in overshoots]}


def _memory(c, settings: Settings) -> dict:
    """Peak worker memory over the tasks, then Corner's contents inside ever larger bounds."""
    from ..core.errors import ErrorCode
    from ..core.scene import Bounds, load_builtin_scene
    from ..ros import conversions
    peaks, by_code = {}, {}
    for name in settings.tasks:
        r, mb = _with_peak_rss(c, lambda: c.plan(scene_name=name, seed=1, time_limit=10.0))
        peaks[name], by_code[name] = mb, ErrorCode(r.error_code).name
    wide = {}
    corner = load_builtin_scene("corner")
    for half in settings.bounds:
        scene = dataclasses.replace(corner, bounds=Bounds(-half, half, -half, half))
        msg = conversions.scene_to_msg(scene)
        t0 = time.monotonic()
        r, mb = _with_peak_rss(c, lambda: c.plan(scene=msg, use_inline_scene=True, seed=1, time_limit=10.0))
        wide[f"+-{half:g} m"] = {"peak_worker_rss_mb": mb, "code": ErrorCode(r.error_code).name,
                                 "message": r.error_msg, "seconds": round(time.monotonic() - t0, 1)}
    after = c.plan(scene_name=settings.scene, seed=1)
    return {"tasks_peak_worker_rss_mb": max(peaks.values()), "tasks": peaks, "tasks_by_code": by_code,
            "bounds": wide, "next_request": ErrorCode(after.error_code).name,
            "budget_mb": int(c.get_param("worker_memory_mb").integer_value)}


def _queued(c, scene: str, queue_size: int) -> dict:
    """A plan running (stalled), ``queue_size`` requests waiting (the last an action goal): how
    long do parameter reads and a cancel take?"""
    from ..core.errors import ErrorCode
    c.worker_pid()
    mark = len(c.worker_states)
    running = c.plan_async(scene_name=scene, time_limit=2.0)
    c.wait_worker(lambda s: s["state"] == "planning", since=mark, timeout=30)
    waiting = [c.plan_async(scene_name=scene, seed=k, time_limit=2.0) for k in range(queue_size - 1)]
    goal = c.wait(c.action_client.send_goal_async(c.Goal(scene_name=scene, time_limit=2.0)), 30)
    over = c.plan(scene_name=scene, timeout=30)
    latencies = []
    for _ in range(20):
        t0 = time.monotonic()
        c.get_param("queue_size")
        latencies.append(time.monotonic() - t0)
    t0 = time.monotonic()
    c.wait(goal.cancel_goal_async(), 10)
    cancel = time.monotonic() - t0
    result = c.wait(goal.get_result_async(), 10).result
    answers = [c.wait(f, 60) for f in [running, *waiting]]
    return {"queue_size": queue_size, "goal_accepted": bool(goal.accepted),
            "beyond_queue": ErrorCode(over.error_code).name,
            "max_parameter_latency_ms": round(1000 * max(latencies), 1),
            "cancel_latency_ms": round(1000 * cancel, 1), "canceled_goal": ErrorCode(result.error_code).name,
            "waiting_answers": _codes(answers)}


def _sequential(client, proc, settings: Settings) -> dict:
    """Sequential load; resident memory of node and worker sampled along the way."""
    rss, responses = [], []
    started = time.monotonic()
    n = settings.sequential
    for i in range(n):
        responses.append(client.plan(scene_name=settings.scene, seed=i % 10))
        if i % max(1, n // 10) == 0 or i == n - 1:
            rss.append(_rss_kib(proc.pid) + _rss_kib(client.latest_worker_pid()))
    return {"requests": n, "by_code": _codes(responses), "seconds": round(time.monotonic() - started, 1),
            "rss_kib_samples": rss, "rss_growth_kib": rss[-1] - rss[0],
            "rss_growth_second_half_kib": rss[-1] - rss[len(rss) // 2]}


def _concurrent(client, settings: Settings) -> dict:
    """Concurrent clients, and determinism while others are refused."""
    from ..core.errors import ErrorCode
    alone = client.plan(scene_name=settings.scene, seed=42)
    futures = [client.plan_async(scene_name=settings.scene, seed=42)]
    futures += [client.plan_async(scene_name=settings.scene, seed=100 + k) for k in range(settings.clients - 1)]
    answered = [client.wait(f, 120) for f in futures]
    same = (answered[0].success and list(answered[0].steps) == list(alone.steps)
            and [list(p.positions) for p in answered[0].trajectory.points]
            == [list(p.positions) for p in alone.trajectory.points])
    return {"clients": settings.clients, "answered": len(answered), "by_code": _codes(answered),
            "only_success_or_busy": all(r.success or r.error_code == ErrorCode.BUSY for r in answered),
            "same_plan_under_load": bool(same)}


def _unwritable_bag_dir(client, scene: str, bag_dir: Path, work: Path) -> dict:
    """bag_dir is read-only at run time: put a file in its place; the plan must still come back."""
    bag_dir.mkdir(parents=True, exist_ok=True)
    aside = work / "bags.aside"
    bag_dir.rename(aside)
    bag_dir.write_text("not a directory")
    try:
        r = client.plan(scene_name=scene, seed=1)
    finally:
        bag_dir.unlink()
        aside.rename(bag_dir)
    return {"plan_returned": bool(r.success), "recording_error": r.recording_error}


def _healthy_node(settings: Settings, work: Path, bag_dir: Path, domain: int) -> dict:
    """The parts run against a node with a healthy worker."""
    from ..ros import launch
    from ..ros.client import PlannerClient
    log = work / "node.log"
    figures: dict = {}
    proc = launch.start_node(bag_dir, log, domain)
    client = None
    try:
        _wait_log(log, "ready", proc)
        client = PlannerClient(domain)
        client.ready()
        client.worker_pid()  # the worker is warm
        figures["sequential"] = _sequential(client, proc, settings)
        figures["concurrent"] = _concurrent(client, settings)
        # deadline accuracy of the real planner: every answer by its limit plus a margin
        figures["deadlines"] = _deadlines(client, settings.deadline_scene, settings.limits)
        figures["unwritable_bag_dir"] = _unwritable_bag_dir(client, settings.scene, bag_dir, work)
        # a burst of clients at the same instant (separate participants, one process)
        figures["burst"] = run_burst(domain, settings.burst, {"scene_name": settings.scene})
        figures["memory"] = _memory(client, settings)
    finally:
        if client is not None:
            client.close()
        _stop(proc)
    return figures


def _stalled_node(settings: Settings, work: Path, bag_dir: Path) -> dict:
    """A second node whose worker stalls before every plan, deaf to cancel (ros/faults.py): the
    node's own enforcement of deadlines, responsiveness with a full queue, and kills in the
    middle of a plan (the worker, then the node)."""
    from .. import ros_env
    from ..core.errors import ErrorCode
    from ..ros import launch
    from ..ros.client import PlannerClient
    log = work / "stalled_node.log"
    domain = ros_env.fresh_domain_id()
    figures: dict = {}
    proc = launch.start_node(bag_dir, log, domain, stall=30.0,
                             extra_args=("-p", f"queue_size:={settings.queue_size}"))
    client = None
    try:
        _wait_log(log, "ready", proc)
        client = PlannerClient(domain)
        client.ready()
        client.worker_pid()
        figures["deadlines_stalled_worker"] = _deadlines(client, settings.scene, settings.limits)
        figures["queued"] = _queued(client, settings.scene, settings.queue_size)

        # the worker killed mid-plan (once the node has handed it the request)
        pid = client.worker_pid()
        mark = len(client.worker_states)
        f = client.plan_async(scene_name=settings.scene, time_limit=20.0)
        client.wait_worker(lambda s: s["state"] == "planning", since=mark, timeout=30)
        os.kill(pid, signal.SIGKILL)  # the worker of the node we started
        killed = client.wait(f, 30)
        after = client.plan(scene_name=settings.scene, seed=1, time_limit=0.5)
        figures["worker_kill"] = {"answer": ErrorCode(killed.error_code).name, "message": killed.error_msg,
                                  "next_request": ErrorCode(after.error_code).name}

        # the node killed mid-plan; Fast DDS leaves a killed process's shared memory behind
        worker = client.worker_pid()
        mark = len(client.worker_states)
        client.plan_async(scene_name=settings.scene, time_limit=20.0)
        client.wait_worker(lambda s: s["state"] == "planning", since=mark, timeout=30)
        left_behind = ros_env.fastdds_shm_names(proc.pid) | ros_env.fastdds_shm_names(worker)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
        ros_env.remove_unused_fastdds_shm(left_behind)
    finally:
        if client is not None:
            client.close()
        _stop(proc)
    return figures


def _bags(bag_dir: Path) -> dict:
    """Every bag under a final name reads back; no temporary folder is left."""
    from ..ros import bag
    final = [p for p in bag_dir.iterdir() if not p.name.startswith(".")] if bag_dir.exists() else []
    unreadable = []
    for p in final:
        try:
            messages, _ = bag.read_bag(p)
            for m in messages:
                m.to_ros()
        except Exception as exc:  # report, do not stop
            unreadable.append(f"{p.name}: {exc}")
    return {"written": len(final), "verified": len(final) - len(unreadable), "unreadable": unreadable,
            "temporary_left": len([p for p in bag_dir.iterdir() if p.name.endswith(".tmp")])
            if bag_dir.exists() else 0}


def _healthy(figures: dict, settings: Settings) -> bool:
    """Every figure within what the README promises."""
    widest = figures["memory"]["bounds"][f"+-{settings.bounds[-1]:g} m"]
    return (figures["concurrent"]["only_success_or_busy"] and figures["concurrent"]["same_plan_under_load"]
            and figures["worker_kill"]["answer"] == "INTERNAL"
            and figures["worker_kill"]["next_request"] == "TIMEOUT"  # served again, by a fresh worker
            and figures["unwritable_bag_dir"]["plan_returned"]
            and bool(figures["unwritable_bag_dir"]["recording_error"]) and not figures["bags"]["unreadable"]
            and figures["deadlines"]["worst_overshoot_s"] < DEADLINE_MARGIN
            and figures["deadlines_stalled_worker"]["worst_overshoot_s"] < DEADLINE_MARGIN
            and set(figures["deadlines_stalled_worker"]["by_code"]) == {"TIMEOUT"}
            and figures["burst"]["answered"] == figures["burst"]["clients"]
            and figures["queued"]["max_parameter_latency_ms"] < 100
            and figures["queued"]["cancel_latency_ms"] < 100
            # planned since the grids cover only what a query needs; a clean error otherwise
            and widest["code"] in ("NONE", "INTERNAL", "TIMEOUT") and "Traceback" not in widest["message"]
            and figures["memory"]["next_request"] == "NONE")


def main(args: argparse.Namespace) -> int:
    from .. import ros_env
    ros_env.apply_local_env()  # this command is a launcher: its graph stays on this machine
    settings = Settings.from_args(args)
    work = Path(tempfile.mkdtemp(prefix="segman_stress_"))
    bag_dir = work / "bags"
    domain = ros_env.fresh_domain_id()
    figures: dict = {"domain_id": domain, "work_dir": str(work)}
    figures.update(_healthy_node(settings, work, bag_dir, domain))
    figures.update(_stalled_node(settings, work, bag_dir))
    figures["bags"] = _bags(bag_dir)
    _print(figures)
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0 if _healthy(figures, settings) else 1


def _print(f: dict) -> None:
    s, c = f["sequential"], f["concurrent"]
    print(f"sequential: {s['requests']} requests in {s['seconds']} s, by code {s['by_code']}")
    print(f"  resident memory (node + worker, KiB): {s['rss_kib_samples'][0]} -> {s['rss_kib_samples'][-1]} "
          f"(growth {s['rss_growth_kib']}, second half {s['rss_growth_second_half_kib']})")
    print(f"concurrent: {c['clients']} clients, {c['answered']} answered, by code {c['by_code']}, "
          f"same plan under load: {c['same_plan_under_load']}")
    b = f["burst"]
    print(f"burst: {b['clients']} clients at once, {b['answered']}/{b['clients']} answered in {b['seconds']} s, "
          f"by code {b['by_code']}")
    q = f["queued"]
    print(f"queued (queue_size {q['queue_size']}, a plan running, {q['queue_size']} waiting): max parameter latency "
          f"{q['max_parameter_latency_ms']} ms, cancel answered in {q['cancel_latency_ms']} ms "
          f"({q['canceled_goal']}); beyond the queue {q['beyond_queue']}; waiting answers {q['waiting_answers']}")
    m = f["memory"]
    print(f"memory: peak worker RSS over {len(m['tasks'])} tasks {m['tasks_peak_worker_rss_mb']} MB "
          f"(budget {m['budget_mb']} MB; by code {dict(collections.Counter(m['tasks_by_code'].values()))})")
    for key, v in m["bounds"].items():
        print(f"  corner's contents in bounds {key}: {v['code']} in {v['seconds']} s, peak worker RSS "
              f"{v['peak_worker_rss_mb']} MB{': ' + v['message'] if v['message'] else ''}")
    print(f"  next request {m['next_request']}")
    for key, what in (("deadlines", "real planner"), ("deadlines_stalled_worker", "stalled worker")):
        d = f[key]
        print(f"deadlines ({what}, {d['scene']}): limits {d['limits_s']} s -> {d['by_code']}, "
              f"worst overshoot {d['worst_overshoot_s']} s")
    print(f"worker killed mid-plan: {f['worker_kill']['answer']} ({f['worker_kill']['message']}); "
          f"next request {f['worker_kill']['next_request']}")
    print(f"unwritable bag dir: plan returned {f['unwritable_bag_dir']['plan_returned']}, "
          f"recording error '{f['unwritable_bag_dir']['recording_error']}'")
    b = f["bags"]
    print(f"bags: {b['written']} written, {b['verified']} verified, {len(b['unreadable'])} unreadable, "
          f"{b['temporary_left']} temporary left by the killed node")


if __name__ == "__main__":
    import sys
    if sys.argv[1:2] == ["--burst"]:
        burst_main(sys.argv[2:])

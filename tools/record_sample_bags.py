"""Record the sample bags in bags/ (sample_*) through a live node; run by a developer, results committed.

Each sample is a real recording: a node is started on localhost DDS, the request is sent through
the service, and the bag the node wrote is renamed to its sample name.
"""
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from segman_ros import ros_env  # noqa: E402

ros_env.apply_local_env()

from diagnostic_msgs.msg import KeyValue  # noqa: E402

from segman_ros.cli.stress import _stop, _wait_log  # noqa: E402
from segman_ros.ros import launch  # noqa: E402
from segman_ros.ros.client import PlannerClient  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = {
    "sample_corner_seed0": dict(scene_name="corner", seed=0),
    "sample_pcg_1_seed2": dict(scene_name="pcg_1", seed=2),
    "sample_wall_easy_override": dict(scene_name="wall_easy", seed=1,
                                      overrides=[KeyValue(key="subgoal_threshold", value="2")]),
    "sample_two_blocks_seed0": dict(scene_name="two_blocks", seed=0),  # obstacle relocations
    "sample_unknown_object": dict(scene_name="corner", goal_object_id="ghost"),
}


def main() -> None:
    work = Path(tempfile.mkdtemp(prefix="segman_samples_"))
    domain = ros_env.fresh_domain_id()
    proc = launch.start_node(work / "bags", work / "node.log", domain)
    client = None
    try:
        _wait_log(work / "node.log", "planning worker started", proc)
        client = PlannerClient(domain)
        client.ready()
        for name, fields in SAMPLES.items():
            r = client.plan(**fields)
            target = ROOT / "bags" / name
            shutil.rmtree(target, ignore_errors=True)
            shutil.move(r.bag_path, target)
            print(f"{name}: success {r.success}, error {r.error_code}, {len(r.steps)} steps -> {target}")
    finally:
        if client is not None:
            client.close()
        _stop(proc)


if __name__ == "__main__":
    main()

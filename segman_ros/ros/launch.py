"""Starting our own segman_planner process (for tools and tests), confined to localhost DDS."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from .. import ros_env

ROOT = Path(__file__).resolve().parents[2]
PARAMS_FILE = ROOT / "config" / "segman.yaml"


def node_command(bag_dir: Path, record: bool = True, extra_args: tuple[str, ...] = (),
                 stall: float = 0.0) -> list[str]:
    """The node's command line; ``stall`` > 0: the fault-injection node (``ros/faults.py``) whose
    worker stalls that long before every plan, deaf to cancel (tests and ``segman stress`` only)."""
    program = ["-m", "segman_ros.ros.faults", "--stall", repr(float(stall))] if stall > 0 else \
        ["-m", "segman_ros.ros.node"]
    return [sys.executable, *program, "--ros-args", "--params-file", str(PARAMS_FILE),
            "-p", f"bag_dir:={bag_dir}", "-p", f"record:={'true' if record else 'false'}", *extra_args]


def start_node(bag_dir: Path, log_path: Path, domain_id: int, record: bool = True,
               extra_args: tuple[str, ...] = (), stall: float = 0.0) -> subprocess.Popen:
    """The node as a child in a session of its own (so it and its worker end together)."""
    log = open(log_path, "w")
    env = ros_env.local_env(domain_id)
    return subprocess.Popen(node_command(bag_dir, record, extra_args, stall), env=env,
                            stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, start_new_session=True)

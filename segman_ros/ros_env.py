"""The one place that keeps DDS on this machine.

Every ROS process that the project's tests, CI and demo start gets its environment from here:
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (Fast DDS otherwise multicasts discovery on every
interface) and a ``ROS_DOMAIN_ID`` of its own, so our test graphs never meet anybody else's.
A user who starts the node themselves keeps their own environment: nothing here runs on import.

Shell launchers use it through ``tools/env.sh`` (``python3 segman_ros/ros_env.py --shell``);
this file needs nothing but the standard library for that reason.
"""
from __future__ import annotations

import itertools
import os
import sys

DISCOVERY_RANGE = "LOCALHOST"
# Domain ids 1..101 are safe on Linux with Fast DDS's default port mapping; 0 is everybody's default.
_DOMAIN_LO, _DOMAIN_HI = 1, 101
_counter = itertools.count()


def fresh_domain_id() -> int:
    """A domain id that differs between processes and between calls in one process."""
    span = _DOMAIN_HI - _DOMAIN_LO + 1
    return _DOMAIN_LO + (os.getpid() * 7 + next(_counter)) % span


def local_env(domain_id: int | None = None, base: dict | None = None) -> dict:
    """A copy of ``base`` (default: this process's environment) confined to localhost DDS."""
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated; with RANGE set it only adds a warning
    env.pop("ROS_STATIC_PEERS", None)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    elif not env.get("ROS_DOMAIN_ID") or env["ROS_DOMAIN_ID"] == "0":
        env["ROS_DOMAIN_ID"] = str(fresh_domain_id())
    # A bootstrap guard inherited from the parent would keep the child from setting up the
    # wheels' library path itself (see README, "Set-up").
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return env


def apply_local_env(domain_id: int | None = None) -> None:
    """Confine this process (and what it starts) to localhost DDS; call before rclpy.init."""
    env = local_env(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    os.environ.pop("ROS_STATIC_PEERS", None)


def is_local(env: dict) -> bool:
    dom = env.get("ROS_DOMAIN_ID", "")
    return (env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == DISCOVERY_RANGE
            and dom.isdigit() and dom != "0")


if __name__ == "__main__":
    if sys.argv[1:] == ["--shell"]:
        env = local_env()
        print(f"export ROS_AUTOMATIC_DISCOVERY_RANGE={env['ROS_AUTOMATIC_DISCOVERY_RANGE']}")
        print(f"export ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}")
        print("unset ROS_LOCALHOST_ONLY ROS_STATIC_PEERS")
    else:
        print("usage: ros_env.py --shell", file=sys.stderr)
        sys.exit(2)

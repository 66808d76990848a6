"""The one place that keeps DDS on this machine.

Every ROS process that the project's tests, CI and demo start gets its environment from here:
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (Fast DDS otherwise multicasts discovery on every
interface) and a ``ROS_DOMAIN_ID`` of its own, so our test graphs never meet anybody else's.
A user who starts the node themselves keeps their own environment: nothing here runs on import.

Shell launchers use it through ``tools/env.sh`` (``python3 segman_ros/ros_env.py --shell``);
this file needs nothing but the standard library for that reason.

Fast DDS shared memory: under ``LOCALHOST`` rmw_fastrtps (8.4.3) always adds its shared-memory
transport and turns the built-in transports off, after reading the XML profiles, so neither
``FASTDDS_BUILTIN_TRANSPORTS`` nor a UDP-only profile removes it. A participant that is destroyed
removes its files in /dev/shm; one whose process is killed (SIGKILL, ``os._exit``) leaves them.
So the launchers note the files of the processes they start (``fastdds_shm_names``) and remove,
after those processes end, the ones nobody holds any more (``remove_unused_fastdds_shm``): only
their own, never another run's.
"""
from __future__ import annotations

import itertools
import os
import re
import sys
from pathlib import Path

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


SHM_DIR = Path("/dev/shm")
_FASTDDS_FILE = re.compile(r"fastrtps_(port\d{1,5}|[0-9a-z]{16})")


def fastdds_shm_names(pid: int) -> set[str]:
    """The Fast DDS segments and ports (``fastrtps_<id>``, ``fastrtps_port<n>``) that process
    ``pid`` has mapped; empty when it has ended or maps none."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return set()
    names = set()
    for line in maps.splitlines():
        path = line.split(maxsplit=5)[-1].removesuffix(" (deleted)")
        if path.startswith(f"{SHM_DIR}/") and _FASTDDS_FILE.fullmatch(Path(path).name):
            names.add(Path(path).name)
    return names


def _held(lock: Path) -> bool:
    """Whether a live process holds the lock file Fast DDS keeps beside a segment or port."""
    import fcntl
    try:
        with open(lock, "rb") as f:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except FileNotFoundError:
        return False
    except OSError:
        return True
    return False


def remove_unused_fastdds_shm(names) -> list[str]:
    """Remove the files of those segments and ports in ``names`` whose locks no live process holds
    (the test ``fastdds shm clean`` makes, applied to these names only); return what was removed."""
    removed = []
    for name in sorted(names):
        if not _FASTDDS_FILE.fullmatch(name) or any(_held(SHM_DIR / f"{name}{s}") for s in ("_el", "_sl")):
            continue
        for file in (name, f"{name}_el", f"{name}_sl", f"sem.{name}_mutex"):
            try:
                (SHM_DIR / file).unlink()
                removed.append(file)
            except FileNotFoundError:
                pass
    return removed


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
    elif sys.argv[1:2] == ["--shm-of"] and sys.argv[2:] and all(a.isdigit() for a in sys.argv[2:]):
        print(" ".join(sorted(set().union(*(fastdds_shm_names(int(p)) for p in sys.argv[2:])))))
    elif sys.argv[1:2] == ["--remove-unused-shm"]:
        remove_unused_fastdds_shm(sys.argv[2:])
    else:
        print("usage: ros_env.py --shell | --shm-of PID... | --remove-unused-shm NAME...", file=sys.stderr)
        sys.exit(2)

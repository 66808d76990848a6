"""A real two-process round trip over localhost DDS, and the environment every child carries."""
import os
import subprocess
import time
from pathlib import Path

import pytest
from conftest import ROOT

from segman_ros import ros_env

SUPPORT = ROOT / "test" / "support"


def _environ_of(pid: int, timeout: float = 10.0) -> dict:
    """The environment of a child once it has one: right after fork, before exec, /proc shows
    an empty environ, so wait (with a deadline) for the exec."""
    deadline = time.monotonic() + timeout
    while True:
        raw = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
        env = dict(item.decode().split("=", 1) for item in raw if b"=" in item)
        if env or time.monotonic() > deadline:
            return env
        time.sleep(0.01)


@pytest.mark.ros
def test_service_round_trip_between_two_processes(processes):
    domain = ros_env.fresh_domain_id()
    server = processes.python([str(SUPPORT / "smoke_server.py")], domain_id=domain,
                              stdout=subprocess.PIPE, text=True)
    assert server.stdout.readline().strip() == "ready"
    server_env = _environ_of(server.pid)
    assert ros_env.is_local(server_env) and server_env["ROS_DOMAIN_ID"] == str(domain)

    client = processes.python([str(SUPPORT / "smoke_client.py"), "lock", "no_such_scene"],
                              domain_id=domain, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert ros_env.is_local(_environ_of(client.pid))
    out, err = client.communicate(timeout=90)
    assert client.returncode == 0, err
    lines = out.splitlines()
    assert lines[0] == "lock True 0 7 lock: 4 objects"
    assert lines[1].startswith("no_such_scene False 12 7 scene field 'scene_name'")


def test_this_test_process_is_local():
    # conftest applies the localhost environment before anything else runs.
    assert ros_env.is_local(dict(os.environ))


def test_local_env_overrides_an_unsafe_parent():
    unsafe = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_DOMAIN_ID": "0", "ROS_LOCALHOST_ONLY": "0",
              "_ROS_WHEELS_BOOTSTRAP_COMPLETE": "1", "PATH": "/usr/bin"}
    env = ros_env.local_env(base=unsafe)
    assert ros_env.is_local(env) and "ROS_LOCALHOST_ONLY" not in env
    assert "_ROS_WHEELS_BOOTSTRAP_COMPLETE" not in env and env["PATH"] == "/usr/bin"
    assert ros_env.local_env(42, base=unsafe)["ROS_DOMAIN_ID"] == "42"
    assert len({ros_env.fresh_domain_id() for _ in range(5)}) == 5


def test_shell_launchers_source_the_one_place():
    env_sh = ROOT / "tools" / "env.sh"
    out = subprocess.run(["bash", "-c", f". {env_sh}; env"], capture_output=True, text=True,
                         env={"PATH": os.environ["PATH"], "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    shell_env = dict(line.split("=", 1) for line in out.stdout.splitlines() if "=" in line)
    assert ros_env.is_local(shell_env)
    for launcher in (ROOT / ".ci" / "run", ROOT / "tools" / "test.sh", ROOT / "tools" / "demo.sh"):
        text = launcher.read_text()
        # env.sh comes before the first command that could start a ROS process.
        first = min(i for i, ln in enumerate(text.splitlines()) if "env.sh" in ln)
        starts = [i for i, ln in enumerate(text.splitlines())
                  if any(w in ln for w in ("pytest", "segman", "python", "tools/test.sh"))
                  and not ln.lstrip().startswith("#") and "env.sh" not in ln]
        assert starts and first < min(starts), launcher.name


@pytest.mark.ros
def test_user_launch_keeps_user_environment():
    # Importing the node module must not rewrite the environment of a user's own launch.
    code = ("import os; os.environ['ROS_DOMAIN_ID']='5'; os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']='SUBNET';"
            "import segman_ros.ros_env, segman_ros.cli.main, segman_ros.ros.node;"
            "print(os.environ['ROS_DOMAIN_ID'], os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])")
    import sys
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "5 SUBNET", out.stderr

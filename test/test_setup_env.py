"""tools/setup_env.sh, the one thing a ROS user sources: the venv on the ament search paths (so
`ros2 interface show segman_msgs/srv/PlanManipulation` finds the interface), localhost-only DDS,
the same result when sourced twice and from any directory. ros2cli is not installable here; what
`ros2 interface show` and `ros2 run` look up is checked through ament_index_python instead (and
with the real `ros2` when it is on PATH)."""
import json
import os
import shlex
import shutil
import subprocess

import pytest
from conftest import ROOT

VENV = ROOT / ".venv"
SCRIPT = ROOT / "tools" / "setup_env.sh"

# What the sourced shell reports: its environment and the ament index's answers.
_VARS = ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "PATH", "LD_LIBRARY_PATH", "ROS_DOMAIN_ID",
         "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_DISTRO",
         "ROS_VERSION")
# The shell's values come as arguments (the wheels' bootstrapper changes LD_LIBRARY_PATH inside
# Python); an unset variable arrives as "NAME" without "=".
_PROBE = r"""
import json, os, sys
out = {"env": {}, "python": sys.prefix}
for arg in sys.argv[1:]:
    name, eq, value = arg.partition("=")
    out["env"][name] = value if eq else None
try:
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    from ament_index_python.resources import get_resource
    out["msgs_share"] = get_package_share_directory("segman_msgs")
    out["msgs_interfaces"] = get_resource("rosidl_interfaces", "segman_msgs")[0].split()
    out["ros_prefix"] = get_package_prefix("segman_ros")
    out["ros_share"] = get_package_share_directory("segman_ros")
except Exception as exc:
    out["error"] = f"{type(exc).__name__}: {exc}"
print(json.dumps(out))
"""

pytestmark = pytest.mark.skipif(not (VENV / "share" / "segman_msgs").is_dir(),
                                reason="needs the venv made by tools/setup.sh")


def _clean_env(**extra) -> dict:
    """A fresh login's environment: none of the ROS variables this test process carries."""
    env = {"HOME": os.environ.get("HOME", "/tmp"), "PATH": "/usr/local/bin:/usr/bin:/bin",
           "LANG": "C.UTF-8"}
    env.update(extra)
    return env


def _sourced(commands: str, cwd, env=None) -> dict:
    """Run ``commands`` (which source the script) in bash, then the probe; its JSON answer."""
    args = " ".join(f'"{v}${{{v}+=}}${{{v}-}}"' for v in _VARS)
    script = f"{commands}\npython3 -c {shlex.quote(_PROBE)} {args}"
    r = subprocess.run(["bash", "-c", script], cwd=cwd, env=env or _clean_env(), capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_without_the_script_the_index_does_not_know_the_venv(tmp_path):
    out = _sourced(f"cd {tmp_path}; export PATH={VENV}/bin:$PATH", tmp_path)
    assert str(VENV) not in (out["env"]["AMENT_PREFIX_PATH"] or "")
    assert "error" in out   # AMENT_PREFIX_PATH unset: ament_index_python cannot search at all


def test_sourcing_puts_the_venv_on_the_search_paths_and_the_index_finds_both_packages(tmp_path):
    out = _sourced(f"source {SCRIPT}", tmp_path)
    assert "error" not in out, out.get("error")
    env = out["env"]
    assert env["AMENT_PREFIX_PATH"].split(":")[0] == str(VENV)
    assert env["CMAKE_PREFIX_PATH"].split(":")[0] == str(VENV)
    assert env["PATH"].split(":")[0] == str(VENV / "bin")
    assert env["LD_LIBRARY_PATH"].split(":")[0] == str(VENV / "lib")
    assert env["ROS_DISTRO"] == "jazzy" and env["ROS_VERSION"] == "2"
    assert out["python"] == str(VENV)   # python3 is the venv's
    # What `ros2 interface show segman_msgs/srv/PlanManipulation` reads:
    share = out["msgs_share"]
    assert share == str(VENV / "share" / "segman_msgs")
    assert os.path.isfile(os.path.join(share, "srv", "PlanManipulation.srv"))
    assert "srv/PlanManipulation.srv" in out["msgs_interfaces"]
    # segman_ros: its share (parameters, scenes, launch file) and its executable for `ros2 run`.
    assert out["ros_prefix"] == str(VENV)
    ros_share = out["ros_share"]
    for rel in ("package.xml", "config/segman.yaml", "config/scenes/lock.yaml",
                "launch/segman_planner.launch.py"):
        assert os.path.isfile(os.path.join(ros_share, rel)), rel
    exe = VENV / "lib" / "segman_ros" / "segman_planner"
    assert exe.is_file() and os.access(exe, os.X_OK)


def test_dds_stays_on_localhost_with_one_domain_for_every_terminal(tmp_path):
    a = _sourced(f"source {SCRIPT}", tmp_path,
                 env=_clean_env(ROS_LOCALHOST_ONLY="1", ROS_STATIC_PEERS="192.0.2.1"))["env"]
    b = _sourced(f"cd / && source {SCRIPT}", tmp_path)["env"]
    assert a["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert a["ROS_LOCALHOST_ONLY"] is None and a["ROS_STATIC_PEERS"] is None
    assert a["ROS_DOMAIN_ID"].isdigit() and a["ROS_DOMAIN_ID"] != "0"
    assert a["ROS_DOMAIN_ID"] == b["ROS_DOMAIN_ID"]   # two shells meet on the same domain
    own = _sourced(f"source {SCRIPT}", tmp_path, env=_clean_env(ROS_DOMAIN_ID="42"))["env"]
    assert own["ROS_DOMAIN_ID"] == "42"
    zero = _sourced(f"source {SCRIPT}", tmp_path, env=_clean_env(ROS_DOMAIN_ID="0"))["env"]
    assert zero["ROS_DOMAIN_ID"] == a["ROS_DOMAIN_ID"]   # never everybody's default domain


def test_sourcing_twice_and_from_anywhere_changes_nothing_more(tmp_path):
    once = _sourced(f"source {SCRIPT}", tmp_path)
    sub = tmp_path / "deep" / "er"
    sub.mkdir(parents=True)
    rel = os.path.relpath(SCRIPT, sub)
    twice = _sourced(f"source {SCRIPT}\ncd {sub}\n. {rel}\nsource {SCRIPT}", tmp_path)
    assert twice == once
    for var in ("AMENT_PREFIX_PATH", "PATH", "CMAKE_PREFIX_PATH", "LD_LIBRARY_PATH"):
        parts = twice["env"][var].split(":")
        assert len(parts) == len(set(parts)), (var, parts)
    # An existing overlay list keeps its entries, behind the venv.
    over = _sourced(f"export AMENT_PREFIX_PATH=/opt/ros/jazzy\nsource {SCRIPT}\nsource {SCRIPT}", tmp_path)
    assert over["env"]["AMENT_PREFIX_PATH"] == f"{VENV}:/opt/ros/jazzy"


def test_without_a_venv_it_says_what_to_run_and_leaves_the_shell_alive(tmp_path):
    (tmp_path / "tools").mkdir()
    shutil.copy(SCRIPT, tmp_path / "tools" / "setup_env.sh")
    r = subprocess.run(["bash", "-c", f"source {tmp_path}/tools/setup_env.sh || echo returned $?; echo alive"],
                       env=_clean_env(), capture_output=True, text=True, timeout=30)
    assert "tools/setup.sh" in r.stderr and "returned 1" in r.stdout and "alive" in r.stdout

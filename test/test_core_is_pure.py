"""The planning core imports and plans without rclpy (or any ROS package) present."""
import subprocess
import sys

from conftest import ROOT

# A meta-path hook that makes every ROS Python package unimportable in the child.
_BLOCK = """
import sys
class _NoRos:
    BLOCKED = ("rclpy", "segman_msgs", "rosidl_", "rcl_interfaces", "builtin_interfaces",
               "std_msgs", "geometry_msgs", "trajectory_msgs", "visualization_msgs")
    def find_spec(self, name, path=None, target=None):
        if name.startswith(self.BLOCKED):
            raise ModuleNotFoundError(f"blocked for this test: {name}", name=name)
        return None
sys.meta_path.insert(0, _NoRos())
"""


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _BLOCK + code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


def test_block_works():
    r = _run("import rclpy")
    assert r.returncode != 0 and "blocked for this test" in r.stderr


def test_core_modules_import_without_rclpy():
    code = """
import importlib, pkgutil, segman_ros.core as core
names = [m.name for m in pkgutil.walk_packages(core.__path__, 'segman_ros.core.')]
for n in names:
    importlib.import_module(n)
assert 'rclpy' not in sys.modules
print(len(names))
"""
    r = _run(code)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.strip()) >= 4


def test_scene_loads_without_rclpy():
    r = _run("from segman_ros.core.scene import load_builtin_scene; print(load_builtin_scene('lock').name)")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "lock"

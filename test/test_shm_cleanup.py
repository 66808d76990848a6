"""Fast DDS shared-memory files: what a participant under the localhost discovery range leaves in
/dev/shm, and that the launchers remove exactly the files of the processes they killed
(segman_ros/ros_env.py explains why the files cannot be avoided under LOCALHOST)."""
import signal
import subprocess
import sys

import pytest

from segman_ros import ros_env

pytestmark = pytest.mark.ros  # starts rclpy participants; never skipped (conftest.py)

# One participant that prints "up" once it exists and leaves cleanly on SIGINT. It handles SIGINT
# itself: with rclpy's handler the context may be shut down while spin is inside a wait, which
# raises RCLError instead of ending the loop.
PROBE = """
import signal
import rclpy
from rclpy.signals import SignalHandlerOptions
stop = []
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
node = rclpy.create_node("shm_probe")
executor = rclpy.executors.SingleThreadedExecutor()
executor.add_node(node)
print("up", flush=True)
while not stop:
    executor.spin_once(timeout_sec=0.05)
executor.shutdown()
node.destroy_node()
rclpy.try_shutdown()
"""


def _start_probe(processes):
    proc = processes.start([sys.executable, "-c", PROBE], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "up"
    return proc


def _own_segments(names):
    """The participant's own segment (``fastrtps_<16 characters>``); ports may be shared."""
    return {n for n in names if not n.startswith("fastrtps_port")}


def _present(names):
    return {n for n in names if (ros_env.SHM_DIR / n).exists()}


def test_a_localhost_participant_maps_shared_memory(processes):
    """rmw_fastrtps adds its shared-memory transport under LOCALHOST; if this ever fails, the
    transport is gone and the clean-up below has nothing left to do."""
    proc = _start_probe(processes)
    names = ros_env.fastdds_shm_names(proc.pid)
    assert _own_segments(names) and any(n.startswith("fastrtps_port") for n in names), names


def test_files_of_a_live_participant_are_kept(processes):
    proc = _start_probe(processes)
    names = ros_env.fastdds_shm_names(proc.pid)
    removed = ros_env.remove_unused_fastdds_shm(names)
    # its own segment and the ports it listens on are locked; a port it only wrote to may belong
    # to a peer of its domain that has ended, and only such a one may go
    assert _present(_own_segments(names)) == _own_segments(names)
    assert not {r for r in removed if not r.startswith("fastrtps_port")}
    assert ros_env._held(ros_env.SHM_DIR / f"{min(_own_segments(names))}_el")


def test_a_killed_participant_leaves_its_files_and_they_are_removed(processes):
    proc = _start_probe(processes)
    names = ros_env.fastdds_shm_names(proc.pid)
    processes.kill(proc)
    assert _present(_own_segments(names)) == _own_segments(names)  # Fast DDS could not remove them
    removed = ros_env.remove_unused_fastdds_shm(names)
    assert _own_segments(names) <= set(removed)
    assert not _present(_own_segments(names))
    # a port is kept only while another live participant holds it
    assert all(ros_env._held(ros_env.SHM_DIR / f"{n}_el") for n in _present(names))


def test_a_participant_stopped_cleanly_removes_its_own_files(processes):
    proc = _start_probe(processes)
    names = ros_env.fastdds_shm_names(proc.pid)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=20) == 0
    assert not _present(_own_segments(names))


def test_stop_all_removes_what_its_killed_children_left(tmp_path):
    from conftest import Processes
    procs = Processes()
    proc = _start_probe(procs)
    names = ros_env.fastdds_shm_names(proc.pid)
    procs.kill(proc)
    procs.stop_all()
    assert not _present(_own_segments(names))

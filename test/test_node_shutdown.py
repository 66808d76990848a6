"""Shutdown that always works (issue 13 item 5, issue 14 item 6): SIGINT or SIGTERM, once or
twice, ends node and worker with exit 0 and no traceback, also for a node started in the
background of a plain shell script (SIGINT inherited ignored)."""
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("segman_msgs.srv")

from rosgraph import running_node, wait_until_planning  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RUNS = 30
EXIT_WITHIN_MS = 2000


@pytest.mark.slow
def test_thirty_interrupts_from_a_shell_script_each_end_the_node_within_2_s(tmp_path, processes):
    proc = processes.start(["bash", str(ROOT / "test" / "shell_interrupts.sh"), str(RUNS), str(tmp_path)],
                           env=dict(os.environ, PYTHON=sys.executable), stdout=subprocess.PIPE, text=True)
    out, _ = proc.communicate(timeout=RUNS * 15)
    lines = [line for line in out.splitlines() if line.startswith("run ")]
    assert len(lines) == RUNS, out
    bad = [line for line in lines
           if not (m := re.search(r"rc=(\d+) dt=(\d+)ms", line)) or m[1] != "0" or int(m[2]) > EXIT_WITHIN_MS]
    assert not bad, "\n".join(bad)
    for log in tmp_path.glob("node_*.log"):
        text = log.read_text()
        assert "Traceback" not in text and "KeyboardInterrupt" not in text, f"{log.name}:\n{text}"
    bags = tmp_path / "bags"
    assert not bags.exists() or not any(p.name.endswith(".tmp") for p in bags.iterdir())


def test_two_sigints_mid_plan_end_node_and_worker_with_exit_0(tmp_path):
    with running_node(tmp_path / "bags", stall=30.0) as (client, proc, log):
        worker = client.worker_pid()
        mark = len(client.worker_states)
        client.plan_async(scene_name="corner", time_limit=20.0)
        wait_until_planning(client, mark)
        started = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)  # the whole group, as Ctrl-C or `timeout -s INT` does
        time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(5) == 0
        assert time.monotonic() - started < 2.0
        text = log.read_text()
        assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
        assert not Path(f"/proc/{worker}").exists() or "zombie" in Path(f"/proc/{worker}/status").read_text()
        bags = tmp_path / "bags"
        assert not bags.exists() or all(p.name.startswith(".") or p.is_dir() for p in bags.iterdir())

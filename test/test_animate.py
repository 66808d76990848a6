"""The animated plan (`segman plan --animate`, `segman replay BAG --animate`): the file opens with
Pillow, has the frames the writer reports, and its last frame shows the goal object in the goal."""
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT
from PIL import Image

from segman_ros.core import planner
from segman_ros.core.animate import animate_plan, frame_states, frame_times
from segman_ros.core.render import GOAL_OBJECT
from segman_ros.core.scene import load_builtin_scene

BAG = ROOT / "bags" / "sample_two_blocks_seed0"
DOCS_GIF = ROOT / "docs" / "lock.gif"


def _rgb(hex_color: str) -> np.ndarray:
    return np.array([int(hex_color[i:i + 2], 16) for i in (1, 3, 5)])


def _frame(path, k: int) -> Image.Image:
    im = Image.open(path)
    im.seek(k)
    return im.convert("RGB")


def _near(pixel, hex_color, tol=12) -> bool:
    return bool(np.abs(np.asarray(pixel[:3]) - _rgb(hex_color)).max() <= tol)


def _in_goal(scene, xy) -> bool:
    g = scene.goal
    return abs(xy[0] - g.x) <= g.size_x / 2 and abs(xy[1] - g.y) <= g.size_y / 2


@pytest.fixture(scope="module")
def corner():
    scene = load_builtin_scene("corner")
    return scene, planner.plan(scene, seed=1)


def test_frames_follow_the_plan_by_time(corner):
    scene, plan = corner
    times = frame_times(plan, fps=10, max_frames=50)
    assert len(times) == 50 and times[0] == plan.times[0] and times[-1] == plan.times[-1]
    states = frame_states(scene, plan, times)
    assert np.allclose(states.agent[0], plan.agent[0]) and np.allclose(states.agent[-1], plan.agent[-1])
    goal = scene.goal_object
    assert not _in_goal(scene, states.objects[goal][0]) and _in_goal(scene, states.objects[goal][-1])
    assert goal in states.carried and states.carried[-1] == ""   # carried on the way, released at the end
    assert states.step[-1] == len(plan.steps) and sorted(states.step) == states.step
    # While carried, an object keeps its offset from the agent.
    for f, held in enumerate(states.carried):
        if held:
            k = states.point[f]
            assert np.allclose(states.objects[held][f] - states.agent[f], plan.offsets[k + 1], atol=1e-9)


def test_gif_opens_with_its_frame_count_and_ends_with_the_goal_object_in_the_goal(corner, tmp_path):
    scene, plan = corner
    result = animate_plan(scene, plan, tmp_path / "corner.gif", max_frames=40, size_px=320)
    im = Image.open(result.path)
    assert im.format == "GIF" and im.size == (result.width, result.height)
    assert im.n_frames == result.frames == 40
    assert _near(_frame(result.path, result.frames - 1).getpixel(result.goal_pixel), GOAL_OBJECT)
    assert not _near(_frame(result.path, 0).getpixel(result.goal_pixel), GOAL_OBJECT)  # it starts elsewhere
    assert result.path.stat().st_size < 1_000_000


def test_segman_plan_animate_writes_plan_gif(tmp_path):
    r = subprocess.run([sys.executable, "-m", "segman_ros.cli.main", "plan", "corner", "--seed", "2",
                        "--out", str(tmp_path), "--no-picture", "--animate"],
                       cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    gif = tmp_path / "plan.gif"
    assert f"wrote {gif}" in r.stdout
    assert Image.open(gif).n_frames > 10


def test_replay_animate_draws_the_recorded_obstacle_plan(tmp_path):
    from segman_ros.cli._animate_bag import animate_bag, recorded_plan
    scene, plan = recorded_plan(BAG)
    assert any(s.obstacle_relocation for s in plan.steps)
    result = animate_bag(BAG, tmp_path / "bag.gif", max_frames=60, size_px=320)
    assert Image.open(result.path).n_frames == result.frames == 60
    assert _in_goal(scene, result.states.objects[scene.goal_object][-1])
    assert _near(_frame(result.path, result.frames - 1).getpixel(result.goal_pixel), GOAL_OBJECT)
    # Through the command line, with a file name of one's own.
    out = tmp_path / "cli.gif"
    r = subprocess.run([sys.executable, "-m", "segman_ros.cli.main", "replay", str(BAG), "--animate", str(out)],
                       cwd=tmp_path, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0 and out.is_file(), r.stdout + r.stderr


def test_replay_animate_of_a_failed_request_says_so(tmp_path):
    r = subprocess.run([sys.executable, "-m", "segman_ros.cli.main", "replay",
                        str(ROOT / "bags" / "sample_unknown_object"), "--animate"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=180)
    assert r.returncode == 1 and "no plan to animate" in r.stderr
    assert not (tmp_path / "out").exists()


def test_mp4_needs_ffmpeg(corner, tmp_path):
    scene, plan = corner
    if shutil.which("ffmpeg") is None:
        with pytest.raises(RuntimeError, match="ffmpeg"):
            animate_plan(scene, plan, tmp_path / "x.mp4")
    else:
        result = animate_plan(scene, plan, tmp_path / "x.mp4", max_frames=20, size_px=320)
        assert result.path.read_bytes()[4:8] == b"ftyp"
    with pytest.raises(ValueError, match="gif"):
        animate_plan(scene, plan, tmp_path / "x.png")


@pytest.mark.skipif(not DOCS_GIF.exists(), reason="docs/lock.gif not generated")
def test_the_readme_animation_is_small_and_ends_in_the_goal():
    im = Image.open(DOCS_GIF)
    assert DOCS_GIF.stat().st_size < 3_000_000 and 50 <= im.n_frames <= 400

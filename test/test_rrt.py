"""Bi-RRT through OMPL: narrow gaps, seeded repeatability, object paths, the reach map."""
import numpy as np
import pytest

from segman_ros.core import geometry
from segman_ros.core.motion import rrt
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import Scene, scene_from_dict

OPTS = PlannerOptions()


def _gap_scene(gap: float) -> Scene:
    """A 2 x 2 m room split by a wall at x = 0 with one gap of width ``gap`` at y = 0."""
    length = 1.0 - gap / 2
    return scene_from_dict({
        "name": "gap", "bounds": {"x_min": -1, "x_max": 1, "y_min": -1, "y_max": 1},
        "agent": {"x": -0.7, "y": 0.6, "radius": 0.1},
        "goal_object": "obj", "goal": {"x": 0.7, "y": -0.6, "size": [0.1, 0.1]},
        "walls": [{"id": "lower", "x": 0.0, "y": -1 + length / 2, "size": [0.05, length]},
                  {"id": "upper", "x": 0.0, "y": 1 - length / 2, "size": [0.05, length]}],
        "objects": [{"id": "obj", "x": -0.7, "y": -0.6, "size": [0.1, 0.1]}],
    })


def _plan(scene, seed, step=0.03, limit=2.0):
    checker = rrt.scene_checker(scene, None, [], OPTS.rrt_clearance)
    region = rrt.region_of(scene, checker.footprint)
    start = (scene.agent.pose.x, scene.agent.pose.y)
    path, _ = rrt.bi_rrt(checker, start, (0.7, 0.6), region, step, limit, seed, OPTS.path_resolution,
                         OPTS.rrt_clearance)
    return checker, path


def test_finds_a_path_through_a_narrow_gap():
    scene = _gap_scene(0.24)  # agent diameter 0.2: 2 cm of room
    walls = [b for w in scene.walls for b in w.world_boxes()]
    lower_top = max(b[1] + b[4] / 2 for b in walls if b[1] < 0)
    upper_bottom = min(b[1] - b[4] / 2 for b in walls if b[1] > 0)
    assert upper_bottom - lower_top == pytest.approx(0.24)
    checker, path = _plan(scene, seed=1)
    assert path is not None
    assert np.hypot(*np.diff(path, axis=0).T).max() <= OPTS.path_resolution + 1e-9
    # Every point of the densified path keeps the disc clear of the walls (independent check).
    dense = geometry.densify(path, 0.001)
    clr = geometry.discs_clearance(dense, 0.1, walls)
    assert clr.min() >= 0.0
    crossing = dense[np.argmin(np.abs(dense[:, 0]))]
    assert lower_top < crossing[1] < upper_bottom


def test_same_seed_same_path_and_seeds_differ():
    scene = _gap_scene(0.4)
    _, a = _plan(scene, seed=5)
    _, b = _plan(scene, seed=5)
    assert a is not None and np.array_equal(a, b)
    others = [_plan(scene, seed=s)[1] for s in (6, 7, 8)]
    assert any(len(o) != len(a) or not np.allclose(o, a) for o in others)


def test_closed_wall_gives_no_path():
    scene = _gap_scene(0.15)  # narrower than the agent
    checker, path = _plan(scene, seed=1, limit=0.2)
    assert path is None
    reach = rrt.ReachMap(checker, scene, (scene.agent.pose.x, scene.agent.pose.y))
    assert not reach.reachable([(0.7, 0.6)])[0] and reach.reachable([(-0.3, -0.3)])[0]


def test_validity_callback_returns_python_bool():
    scene = _gap_scene(0.4)
    checker = rrt.scene_checker(scene, None, [], OPTS.rrt_clearance)
    assert type(checker(0.5, 0.5)) is bool and type(checker(0.0, 0.9)) is bool
    assert checker(0.5, 0.5) and not checker(0.0, 0.9)


def test_object_path_inflates_small_objects_and_keeps_its_box():
    scene = _gap_scene(0.16)  # the 0.1 box fits, the agent-sized object (0.2) does not
    small = rrt.scene_checker(scene, "obj", [], OPTS.rrt_clearance, inflate_to_agent=False)
    inflated = rrt.scene_checker(scene, "obj", [], OPTS.rrt_clearance, inflate_to_agent=True)
    assert small(0.0, 0.0) and not inflated(0.0, 0.0)
    # In the gap the box keeps 0.08 - 0.05 from the wall ends; the agent-sized disc overlaps them.
    assert small.exact_clearance(0.0, 0.0) == pytest.approx(0.03)
    assert inflated.exact_clearance(0.0, 0.0) == pytest.approx(-0.02)


def test_retries_shrink_the_step_and_use_the_request_generator():
    scene = _gap_scene(0.3)
    checker = rrt.scene_checker(scene, None, [], OPTS.rrt_clearance)
    region = rrt.region_of(scene, checker.footprint)
    stats = rrt.RRTStats()
    a = rrt.plan_with_retries(checker, (-0.7, 0.6), (0.7, 0.6), region, 0.05, OPTS,
                              np.random.default_rng(3), stats)
    b = rrt.plan_with_retries(checker, (-0.7, 0.6), (0.7, 0.6), region, 0.05, OPTS,
                              np.random.default_rng(3), rrt.RRTStats())
    assert a is not None and np.array_equal(a, b) and stats.calls == 1
    blocked = _gap_scene(0.1)
    bc = rrt.scene_checker(blocked, None, [], OPTS.rrt_clearance)
    stats = rrt.RRTStats()
    fast = OPTS.replace(rrt_time_limit=0.05)
    assert rrt.plan_with_retries(bc, (-0.7, 0.6), (0.7, 0.6), region, 0.05, fast,
                                 np.random.default_rng(3), stats) is None
    assert stats.calls == len(OPTS.rrt_step_divisors)


def test_centred_path_gains_clearance_and_stays_valid():
    scene = _gap_scene(0.4)
    checker, path = _plan(scene, seed=2)
    centred = rrt.center_path(path, checker.all, OPTS.rrt_clearance, 0.15, OPTS.path_resolution)
    assert tuple(centred[0]) == pytest.approx(tuple(path[0])) and tuple(centred[-1]) == pytest.approx(tuple(path[-1]))
    before = checker.all.clearance_batch(geometry.densify(path, 0.005))
    after = checker.all.clearance_batch(geometry.densify(centred, 0.005))
    assert after.min() >= OPTS.rrt_clearance * 0.5
    assert np.median(after) > np.median(before)


def test_a_finer_reach_map_finds_a_passage_the_coarse_one_misses():
    # The agent's centre fits the gap within a 6 mm band (x = 0.002 .. 0.008 m beyond the
    # clearance): between two columns of the 1 cm grid, but around one of the 5 mm grid.
    r, clearance = 0.1, OPTS.rrt_clearance
    band = 0.006
    wall_w = 0.05
    half = r + clearance + band / 2
    scene = scene_from_dict({
        "name": "slit", "bounds": {"x_min": -1, "x_max": 1, "y_min": -1, "y_max": 1},
        "agent": {"x": 0.005, "y": -0.6, "radius": r},
        "goal_object": "obj", "goal": {"x": 0.7, "y": -0.6, "size": [0.1, 0.1]},
        "walls": [{"id": "left", "x": 0.005 - half - 0.5, "y": 0.0, "size": [1.0, wall_w]},
                  {"id": "right", "x": 0.005 + half + 0.5, "y": 0.0, "size": [1.0, wall_w]}],
        "objects": [{"id": "obj", "x": 0.7, "y": -0.6, "size": [0.1, 0.1]}],
    })
    checker = rrt.scene_checker(scene, None, [], clearance)
    start, beyond = (0.005, -0.6), (0.005, 0.6)
    assert not rrt.ReachMap(checker, scene, start).reachable([beyond])[0]
    assert rrt.ReachMap(checker, scene, start, cell=0.005).reachable([beyond])[0]
    # A window keeps only its own nodes: what lies outside it is not reached through it.
    local = rrt.ReachMap(checker, scene, start, cell=0.005, window=(-0.3, 0.3, -0.9, 0.3))
    assert local.reachable([(0.005, 0.25)])[0] and not local.reachable([beyond])[0]


def test_a_clear_straight_motion_is_returned_without_a_tree():
    scene = _gap_scene(0.4)
    checker = rrt.scene_checker(scene, None, [], OPTS.rrt_clearance)
    region = rrt.region_of(scene, checker.footprint)
    start, goal = (-0.7, 0.6), (-0.3, -0.3)
    path, simplified = rrt.bi_rrt(checker, start, goal, region, 0.03, 1.0, 5, OPTS.path_resolution,
                                  OPTS.rrt_clearance)
    assert simplified and tuple(path[0]) == start and tuple(path[-1]) == goal
    d = np.subtract(goal, start)
    rel = path - start
    assert np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max() < 1e-12   # on the line
    assert np.hypot(*np.diff(path, axis=0).T).max() <= OPTS.path_resolution + 1e-12
    # Through the wall the tree is still grown (and finds the gap).
    _, through = _plan(scene, seed=3)
    assert through is not None and len(through) > 2


class _Slowed:
    """A validity checker that answers like ``inner`` but takes ``delay`` seconds longer (a
    loaded machine), and is a plain callable so every motion is sampled through it."""

    def __init__(self, inner, delay: float):
        self.inner, self.delay = inner, delay

    def __call__(self, x, y):
        import time
        end = time.perf_counter() + self.delay
        while time.perf_counter() < end:
            pass
        return bool(self.inner(x, y))


def test_counted_budget_gives_the_same_path_on_a_slow_machine():
    # A 3 cm gap for a 0.2 m disc: the tree needs thousands of iterations. On wall time (the old
    # way) a checker 30 us slower per state builds a smaller tree in the same 0.3 s and finds no
    # path or another one; counted, it builds the same tree and returns the same path.
    scene = _gap_scene(0.23)
    checker = rrt.scene_checker(scene, None, [], OPTS.rrt_clearance)
    region = rrt.region_of(scene, checker.footprint)
    start = (scene.agent.pose.x, scene.agent.pose.y)

    def run(valid, **budget):
        path, _ = rrt.bi_rrt(valid, start, (0.7, 0.6), region, 0.03, 0.3, 3, OPTS.path_resolution,
                             OPTS.rrt_clearance, **budget)
        return path

    fast = run(_Slowed(checker, 0.0), iteration_rate=20000.0, wall_factor=1000.0)
    slow = run(_Slowed(checker, 3e-5), iteration_rate=20000.0, wall_factor=1000.0)
    assert fast is not None and slow is not None and np.array_equal(fast, slow)


def test_iteration_budget_counts_and_stops():
    budget = rrt.IterationBudget(40, wall_limit=60.0)
    cond = budget.condition()
    assert not any(budget._spend() for _ in range(40)) and budget._spend()
    budget.condition()   # a new condition starts counting again
    assert budget.used == 0 and cond is not None

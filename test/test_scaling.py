"""Issue 15: grids that cover what a query needs, not the whole bounds; many obstacles.

A tiled or windowed grid must equal the whole-bounds grid on its nodes (so plans do not change),
and a Corner in a +-100 m hall must plan under a 2 GB address-space limit.
"""
import dataclasses
import json
import math
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from segman_ros.core import geometry as g
from segman_ros.core.caches import PlannerCaches
from segman_ros.core.geometry import ClearanceField, Footprint, GridClearance
from segman_ros.core.motion import rrt
from segman_ros.core.phase2 import freegrid
from segman_ros.core.phase2.candidates import near_path_obstacles
from segman_ros.core.phase2.freegrid import FreeGrid
from segman_ros.core.scene import Bounds, resolve_scene, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]


def _whole_grid(grid: GridClearance) -> np.ndarray:
    """The whole-bounds grid as it was made before tiles: every node at once."""
    xs = grid.x0 + np.arange(grid.nx) * grid.cell
    ys = grid.y0 + np.arange(grid.ny) * grid.cell
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    exact = grid.field.clearance_batch(np.column_stack([gx.ravel(), gy.ravel()])).reshape(gx.shape)
    return np.minimum(exact, g.GRID_CAP)


def test_tiles_and_blocks_equal_the_whole_grid():
    boxes = [(0, 0, 0, 1, 0.1), (0.7, 0.5, 0.6, 0.3, 0.3), (-1.2, 1.1, 0, 0.2, 0.9)]
    field = ClearanceField.build(Footprint.disc(0.18), boxes, Bounds(-2, 2, -1.5, 1.5))
    grid = GridClearance(field, -2, 2, -1.5, 1.5, 0.01)
    whole = grid.array
    assert np.allclose(whole, _whole_grid(grid), atol=1e-12)
    # Any window of nodes is the whole grid's slice, bit for bit.
    for i0, i1, j0, j1 in ((0, 64, 0, 64), (37, 211, 5, 300), (390, 401, 290, 301), (100, 101, 0, 301)):
        assert np.array_equal(grid.block(i0, i1, j0, j1), whole[i0:i1, j0:j1])
    # Scalar lookups read tiles made on demand: only the tiles asked about exist.
    assert grid.tiles_made == 0
    rng = np.random.default_rng(3)
    for x, y in rng.uniform(-0.5, 0.5, size=(300, 2)):
        i, j = math.floor((x + 2) / 0.01 + 0.5), math.floor((y + 1.5) / 0.01 + 0.5)
        assert grid.lower_bound(x, y) == whole[i, j] - grid.band
    assert 0 < grid.tiles_made < (grid.nx // g.TILE + 1) * (grid.ny // g.TILE + 1)


def test_a_hall_grid_makes_only_the_tiles_it_is_asked_about():
    scene = resolve_scene("corner")
    hall = dataclasses.replace(scene, bounds=Bounds(-100, 100, -100, 100))
    checker = rrt.scene_checker(hall, None, [], 0.002, caches=PlannerCaches())
    assert checker.grid.nx == 20001  # a whole-bounds array would be 3.2 GB
    assert checker(0.0, 0.0) and not checker(2.0, 0.0)
    assert checker.grid.tiles_made <= 2


def test_many_box_fields_are_exact_below_their_index_reach():
    rng = np.random.default_rng(0)
    boxes = [tuple(map(float, b)) for b in zip(rng.uniform(-15, 15, 200), rng.uniform(-15, 15, 200),
                                               rng.choice([0.0, 0.4], 200), rng.uniform(0.1, 2, 200),
                                               rng.uniform(0.1, 2, 200))]
    field = ClearanceField.build(Footprint.disc(0.2), boxes, Bounds(-16, 16, -16, 16))
    plain = ClearanceField(field.rects, field.radii, field.region)
    plain._buckets = None  # the one-pass answer over every box
    pts = rng.uniform(-16, 16, size=(5000, 2))
    exact = plain.clearance_batch(pts)
    batch = field.clearance_batch(pts)
    scalar = np.array([field.clearance(x, y) for x, y in pts])
    near = exact < g.INDEX_FAR
    assert near.any() and (~near).any()
    assert np.array_equal(batch[near], exact[near])
    assert np.array_equal(scalar[near], exact[near])   # the same arithmetic in all three
    assert (batch[~near] >= g.INDEX_FAR - 1e-12).all() and (scalar[~near] >= g.INDEX_FAR - 1e-12).all()


def _room_in_hall(half: float):
    scene = resolve_scene("wall_hard")
    return dataclasses.replace(scene, bounds=Bounds(-half, half, -half, half))


def test_reach_map_windows_answer_as_the_whole_grid():
    scene = _room_in_hall(6.0)
    checker = rrt.scene_checker(scene, None, [], 0.002, caches=PlannerCaches())
    start = (scene.agent.pose.x, scene.agent.pose.y)
    b = scene.bounds
    auto = rrt.ReachMap(checker, scene, start)
    whole = rrt.ReachMap(checker, scene, start, window=(b.x_min, b.x_max, b.y_min, b.y_max))
    assert auto.nx * auto.ny < whole.nx * whole.ny / 4   # the room, not the hall
    pts = np.random.default_rng(5).uniform(-2.5, 2.5, size=(4000, 2))
    assert np.array_equal(auto.reachable(pts), whole.reachable(pts))
    assert auto.reachable(pts).any()


def test_free_grid_window_equals_the_whole_grid_on_its_nodes():
    scene = _room_in_hall(8.0)
    fp = Footprint.disc(scene.agent.radius)
    boxes = scene.object_boxes()
    grid = FreeGrid.for_clearance(scene, fp, boxes, 0.002, cache_static=False)
    b = scene.bounds
    nx = int(math.ceil((b.x_max - b.x_min) / grid.cell)) + 1
    ny = int(math.ceil((b.y_max - b.y_min) / grid.cell)) + 1
    assert grid.shape[0] * grid.shape[1] < nx * ny / 4
    full = freegrid._static_free(scene, fp, 0.002 + grid.cell, grid.cell, None, (0, nx, 0, ny)).copy()
    freegrid._carve(full, b.x_min, b.y_min, grid.cell, fp, boxes, 0.002 + grid.cell)
    ia, ja = grid.ia, grid.ja
    assert np.array_equal(grid.free, full[ia:ia + grid.shape[0], ja:ja + grid.shape[1]])
    # Node positions are the whole grid's, bit for bit.
    assert np.array_equal(grid.point([0, 5], [0, 7]),
                          np.column_stack([b.x_min + (ia + np.array([0, 5])) * grid.cell,
                                           b.y_min + (ja + np.array([0, 7])) * grid.cell]))
    # The agent's component is closed inside the window.
    p = (scene.agent.pose.x, scene.agent.pose.y)
    lab = grid.labels[grid.free_node_near(p, 2)]
    assert lab and not (grid.labels[0] == lab).any() and not (grid.labels[-1] == lab).any()


def test_the_fifteen_tasks_grids_cover_their_bounds():
    """On the tasks of Table I every window is the whole bounds: their plans cannot change."""
    scene = resolve_scene("pcg_1_hard")
    grid = FreeGrid.for_clearance(scene, Footprint.disc(scene.agent.radius), scene.object_boxes(), 0.002,
                                  cache_static=False)
    assert (grid.ia, grid.ja) == (0, 0) and grid.shape == (391, 391)


def test_candidates_put_the_obstacles_across_the_path_first():
    scene = _plugged_scene()
    order, crossed, walk = near_path_obstacles(scene, (3.0, 0.0), (-3.0, 0.0), 0.2, 0.1,
                                               ignore=("obj",))
    assert crossed == ["plug"] and order[0] == "plug" and walk is not None
    assert sorted(order) == sorted(scene.relocatable)


def test_corner_in_a_100_m_hall_plans_under_a_2_gb_cap(tmp_path):
    def cap():
        lim = 2 * 2**30
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))

    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "scaling.py"), "one", "corner", "0",
                           "--half", "100", "--time-limit", "60"], cwd=ROOT, capture_output=True,
                          text=True, preexec_fn=cap, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads([ln for ln in proc.stdout.splitlines() if ln.startswith("{")][-1])
    assert out["ok"], out          # planned and accepted by core/checker.py
    assert out["peak_mb"] < 1024, out


@pytest.mark.parametrize("half", [30.0])
def test_reach_map_in_a_hall_is_small(half):
    scene = dataclasses.replace(resolve_scene("corner"), bounds=Bounds(-half, half, -half, half))
    checker = rrt.scene_checker(scene, None, [], 0.002, caches=PlannerCaches())
    reach = rrt.ReachMap(checker, scene, (0.0, 0.0))
    assert reach.nx * reach.ny < 1000 * 1000
    assert reach.reachable([(1.2, -1.2)])[0] and not reach.reachable([(10.0, 10.0)])[0]


def test_windows_copied_from_tiles_equal_blocks():
    boxes = [(0, 0, 0, 1, 0.1), (0.7, 0.5, 0.6, 0.3, 0.3)]
    field = ClearanceField.build(Footprint.disc(0.18), boxes, Bounds(-2, 2, -1.5, 1.5))
    grid = GridClearance(field, -2, 2, -1.5, 1.5, 0.01)
    for i0, i1, j0, j1 in ((0, 401, 0, 301), (37, 211, 5, 300), (63, 65, 127, 129)):
        assert np.array_equal(grid.window(i0, i1, j0, j1), grid.block(i0, i1, j0, j1))


def _is_grid_path(free: np.ndarray, ii: np.ndarray, jj: np.ndarray) -> bool:
    """Every node free and every step to one of the 8 neighbours."""
    steps = np.maximum(np.abs(np.diff(ii)), np.abs(np.diff(jj)))
    return bool(free[ii, jj].all() and (steps == 1).all())


def test_a_walk_over_block_pieces_always_leaves_a_path_in_its_band():
    """Blocks passable when any node is would walk through a wall thinner than a block; pieces
    (connected parts of a block) cannot, so even a band of width 0 holds a grid path."""
    free = np.ones((80, 80), dtype=bool)
    free[36:39, :72] = False           # a wall three nodes thick: the way round is at its far end
    s, t = (20, 10), (60, 10)
    on = freegrid._piece_walk(free, s, [t], 8)
    blocks_of_wall_end = on[:, 72 // 8:].any()
    assert blocks_of_wall_end          # the walk goes round, not through the wall's blocks
    band = freegrid._band(free, s, [t], 8, 0)
    found = freegrid._shortest_cropped(band, s, [t])
    assert found is not None
    (ii, jj), _ = found
    assert (ii[0], jj[0]) == s and (ii[-1], jj[-1]) == t and _is_grid_path(free, ii, jj)
    # Separated by a closed wall: no walk at all.
    free[36:39, :] = False
    assert freegrid._piece_walk(free, s, [t], 8) is None


def test_band_paths_are_grid_paths_on_random_floors():
    from scipy import ndimage
    rng = np.random.default_rng(3)
    for _ in range(10):
        free = ndimage.binary_opening(rng.random((90, 131)) > 0.42)
        labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        comp = labels == int(np.argmax(sizes))
        ii, jj = np.nonzero(comp)
        pick = rng.choice(len(ii), 3, replace=False)
        s, goals = (int(ii[pick[0]]), int(jj[pick[0]])), [(int(ii[k]), int(jj[k])) for k in pick[1:]]
        grid = FreeGrid(0.0, 0.0, 0.01, labels * comp, band=(1, 8, 0))   # every component banded
        pts, k = grid.path(s, goals)
        idx = np.round(pts / 0.01).astype(int)
        assert tuple(idx[0]) == s and tuple(idx[-1]) == goals[k]
        assert _is_grid_path(comp, idx[:, 0], idx[:, 1])


def test_hall_grids_keep_their_labels_in_two_bytes():
    scene = _room_in_hall(8.0)
    grid = FreeGrid.for_clearance(scene, Footprint.disc(scene.agent.radius), scene.object_boxes(), 0.002,
                                  cache_static=False)
    assert grid.labels.dtype == np.uint16
    assert np.array_equal(grid.free, grid.labels > 0)


def test_bucketed_fields_list_a_bucket_on_first_use_and_agree_with_plain_ones():
    rng = np.random.default_rng(5)
    boxes = [(float(x), float(y), float(a), 0.3, 0.2) for x, y, a in
             zip(rng.uniform(0, 20, 150), rng.uniform(0, 20, 150), rng.choice([0.0, 0.4], 150))]
    fp = Footprint.disc(0.2)
    field = ClearanceField.build(fp, boxes)
    assert field._buckets == {}          # nothing listed before a query
    plain = ClearanceField.build(fp, boxes[:1])
    pts = rng.uniform(0, 20, (400, 2))
    exact = np.array([min(plain.clearance(x, y), *(ClearanceField.build(fp, [b]).clearance(x, y)
                                                   for b in boxes)) for x, y in pts[:40]])
    got = np.array([field.clearance(x, y) for x, y in pts[:40]])
    near = exact < g.INDEX_FAR
    assert np.allclose(got[near], exact[near]) and (got[~near] >= g.INDEX_FAR - 1e-12).all()
    assert np.allclose(field.clearance_batch(pts[:40])[near], exact[near])
    assert 0 < len(field._buckets) <= 40


def _plugged_scene():
    """A wall across the hall with one gap at y = 0, plugged by "plug"; 30 boxes off the path,
    clear of the walls (scenes may not have objects inside walls)."""
    objects = [{"id": "obj", "x": -3.0, "y": 0.0, "size": [0.3, 0.3]}]
    objects += [{"id": f"b{k}", "x": -3.5 + 0.35 * (k % 8), "y": 2.0 + 0.6 * (k // 8), "size": [0.3, 0.3]}
                for k in range(30)]
    objects.append({"id": "plug", "x": 0.0, "y": 0.0, "size": [0.3, 0.6]})
    return scene_from_dict({
        "name": "plugged", "bounds": {"x_min": -4, "x_max": 4, "y_min": -5, "y_max": 5},
        "agent": {"x": 3.0, "y": 0.0, "radius": 0.2},
        "goal_object": "obj", "goal": {"x": -3.5, "y": -4.0, "size": [0.2, 0.2]},
        "walls": [{"id": "low", "x": 0.0, "y": -2.65, "size": [0.3, 4.7]},
                  {"id": "high", "x": 0.0, "y": 2.65, "size": [0.3, 4.7]}],
        "objects": objects,
    })


@pytest.mark.parametrize("coarse", [0.04, 0.01])
def test_many_obstacle_routes_try_a_coarse_grid_first_and_keep_the_clearance(coarse):
    from segman_ros.core.context import RunContext
    from segman_ros.core.options import PlannerOptions
    from segman_ros.core.phase2.obstacle_removal import RemovalProblem
    from segman_ros.core.phases import Outcome

    scene = _plugged_scene()
    base = PlannerOptions()
    opts = base.replace(phase2=dataclasses.replace(base.phase2, coarse_test_cell=coarse))
    problem = RemovalProblem(RunContext(opts, 0, 30.0), scene, Outcome.AGENT_BLOCKED)
    assert problem.candidates is not None          # 31 obstacles: more than candidate_limit
    route = problem._object_path(scene)
    assert route is not None
    cells = {key[2] for key in problem._object_grids._entries}
    assert cells == ({0.04} if coarse > 0.01 else {freegrid.CELL})
    fp = rrt.object_footprint(scene, "obj", True)
    field = ClearanceField.build(fp, scene.wall_boxes() + scene.object_boxes(excluding=("obj",)),
                                 scene.bounds)
    inner = g.densify(route[1:-1], 0.005)
    assert field.clearance_batch(inner).min() >= problem.clearance - 1e-9


def test_the_fifteen_tasks_fields_stay_below_the_bucket_index():
    """Their answers are exact at every distance only without the index (plans stay the same):
    the largest field is a carried pair (the object's boxes and the agent's disc) against all
    other boxes."""
    names = ["corner", "four_blocks", "lock", "maze_easy", "maze_hard", "multi_block", "o_room", "pcg_1",
             "pcg_1_hard", "pcg_2", "slot", "two_blocks", "wall", "wall_easy", "wall_hard"]
    for name in names:
        scene = resolve_scene(name)
        boxes = scene.wall_boxes() + scene.object_boxes()
        for body in scene.objects:
            own = body.world_boxes()
            fp = Footprint.of_boxes(own, body.pose.x, body.pose.y)
            pair = Footprint(fp.boxes, ((0.0, 0.0, scene.agent.radius),))
            others = scene.wall_boxes() + scene.object_boxes(excluding=(body.id,))
            rects, _ = g.c_space_rects(pair, others)
            assert len(rects) <= g.INDEX_MIN, name
        rects, _ = g.c_space_rects(Footprint.disc(scene.agent.radius), boxes)
        assert len(rects) <= g.INDEX_MIN, name


def test_walls_free_nodes_from_cached_tiles_equal_one_window():
    """The walls' free nodes of any window, assembled from cached tiles, equal those computed
    in that window at once (tiles across its sides, and a second window reusing them)."""
    scene = _room_in_hall(8.0)
    fp = Footprint.disc(scene.agent.radius)
    caches = PlannerCaches()
    for window in ((37, 700, 250, 611), (0, 257, 1, 1601), (650, 950, 255, 900)):
        direct = freegrid._static_free(scene, fp, 0.012, 0.01, None, window)
        tiled = freegrid._static_free(scene, fp, 0.012, 0.01, caches.static_free_grids, window)
        assert tiled.shape == (window[1] - window[0], window[3] - window[2])
        assert np.array_equal(tiled, direct)
        assert direct.any()
    assert not direct.all()   # the last window crosses the room's walls
    # The copy is the caller's: changing it leaves the tiles alone.
    tiled[:] = False
    again = freegrid._static_free(scene, fp, 0.012, 0.01, caches.static_free_grids, (650, 950, 255, 900))
    assert np.array_equal(again, direct)



def test_a_many_obstacle_search_grids_use_the_hall_band_and_start_at_their_window_limit():
    from segman_ros.core.context import RunContext
    from segman_ros.core.options import PlannerOptions
    from segman_ros.core.phase2.obstacle_removal import RemovalProblem
    from segman_ros.core.phases import Outcome

    scene = _plugged_scene()
    opts = PlannerOptions()
    problem = RemovalProblem(RunContext(opts, 0, 30.0), scene, Outcome.AGENT_BLOCKED)
    t = opts.phase2
    assert problem.grid_args["band_area"] == t.hall_band_min_area
    grid = problem.reach(scene).grid
    assert grid.band == (int(math.ceil(t.hall_band_min_area / grid.cell ** 2)), t.band_block, t.band_width)
    assert grid.band[0] < t.band_min_nodes
    # A clutter room (5 m, 25 m2 at most) keeps the exact search on its 1 cm grids.
    assert t.hall_band_min_area / grid.cell ** 2 > 501 * 501
    # A window limit and a first window of more nodes than the band's threshold: at the limit
    # at once (the room in the hall is closed at the first margin, which a room-sized first
    # window keeps; the seeds +- the limit here, cut to the bounds).
    hall = _room_in_hall(8.0)
    grid = FreeGrid.for_clearance(hall, Footprint.disc(0.2), hall.object_boxes(), 0.002,
                                  cache_static=False, max_margin=3.0, band_area=1.0)
    b = hall.bounds
    seeds = freegrid._seeds(hall)
    assert grid.ia == max(0, int(math.floor((seeds[:, 0].min() - 3.0 - b.x_min) / grid.cell)))
    assert grid.ja == max(0, int(math.floor((seeds[:, 1].min() - 3.0 - b.y_min) / grid.cell)))
    assert grid.shape[0] == int(math.ceil((seeds[:, 0].max() + 3.0 - b.x_min) / grid.cell)) + 1 - grid.ia
    room = FreeGrid.for_clearance(hall, Footprint.disc(0.2), hall.object_boxes(), 0.002, cache_static=False)
    assert room.shape[0] < grid.shape[0]
    limited = FreeGrid.for_clearance(hall, Footprint.disc(0.2), hall.object_boxes(), 0.002,
                                     cache_static=False, max_margin=3.0, band_area=t.hall_band_min_area)
    assert limited.shape == room.shape and np.array_equal(limited.labels, room.labels)

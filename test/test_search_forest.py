"""The forest search: node scores by hand, selection, subset batches, search on fake problems,
cancellation and timeout."""
import threading
import time

import numpy as np
import pytest
from search_fixtures import TwoRoutes, box_body, make_scene, move_exactly

from segman_ros.core.errors import NoSolutionError, PlanningCanceled, PlanningTimeout
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase2.search.forest import (
    ForestSearch,
    Relocation,
    forward_search,
    paper_node_score,
    reference_node_score,
)
from segman_ros.core.scene import Pose2D


def test_paper_score_by_hand():
    # 0.3 * sqrt(1/2) + 0.8^2 * 0.5 * ((1/2) * 3 * 0.5)^2 = 0.2121320 + 0.64 * 0.5 * 0.5625
    assert paper_node_score(2, 0.5, 2, 3, 0.5, 0.3, 0.8) == pytest.approx(0.2121320 + 0.18, abs=1e-7)
    # 0.3 * 1 + 0.8 * 1 * (1 * 2 * 1.2)^2 = 0.3 + 4.608
    assert paper_node_score(1, 1.0, 1, 2, 1.2, 0.3, 0.8) == pytest.approx(4.908)


def test_reference_score_by_hand():
    # (0.4 * sqrt(0.25) * 3)^2 + 0.3 * sqrt(1/4) = 0.36 + 0.15
    assert reference_node_score(4, 0.25, 3, 0.4, 0.3) == pytest.approx(0.51)


def blocked_world():
    """North route blocked by A and B together, south route by C alone; D blocks nothing."""
    return make_scene([box_body("g", 1.7, 1.7, 0.2, 0.2),
                       box_body("A", -0.3, 0.8, 0.3, 0.3),
                       box_body("B", 0.3, 0.8, 0.3, 0.3),
                       box_body("C", 0.0, -0.8, 0.3, 0.3),
                       box_body("D", -1.0, -1.6, 0.3, 0.3)])


def not_c(scene, object_id):
    return object_id != "C"  # C is boxed in: the agent can never reach it


def test_search_skips_an_unreachable_subset_and_clears_the_other_route():
    scene = blocked_world()
    planner = TwoRoutes()
    opts = PlannerOptions(subsets_per_batch=1)
    search = ForestSearch(scene, planner, move_exactly, not_c, opts, np.random.default_rng(1))
    result = search.run()
    # (C,) passes elimination first but its tree is dead; the next batch is (A, B).
    assert [t.objects for t in search.trees] == [("C",), ("A", "B")]
    assert not search.trees[0].nodes[0].selectable
    assert result.objects == ("A", "B")
    assert {r.object_id for r in result.relocations} == {"A", "B"}
    assert planner.open_routes(result.scene) == ["north"]
    assert np.allclose(result.path, TwoRoutes.NORTH)
    assert result.subsets_tested == 5  # (A), (B), (C) | (D), (A, B)
    # Replaying the relocations on the start scene gives the final scene.
    replay = scene
    for r in result.relocations:
        assert r.segment == ("move", r.object_id, r.target)
        replay = replay.with_object_pose(r.object_id, r.pose)
    assert replay == result.scene


def test_search_is_deterministic_for_a_seed_and_the_reference_score_also_solves():
    runs = [forward_search(blocked_world(), TwoRoutes(), move_exactly, not_c,
                           PlannerOptions(subsets_per_batch=1), np.random.default_rng(4))
            for _ in range(2)]
    assert [(r.object_id, r.target) for r in runs[0].relocations] == \
        [(r.object_id, r.target) for r in runs[1].relocations]
    ref = forward_search(blocked_world(), TwoRoutes(), move_exactly, not_c,
                         PlannerOptions(subsets_per_batch=1, reference_node_score=True),
                         np.random.default_rng(4))
    assert ref.objects == ("A", "B")


def one_each_world():
    """A alone blocks the north route, B alone the south one."""
    return make_scene([box_body("g", 1.7, 1.7, 0.2, 0.2), box_body("A", 0.0, 0.8, 0.3, 0.3),
                       box_body("B", 0.0, -0.8, 0.3, 0.3)])


def sticky_a(scene, object_id, target_xy, rng):
    """A can only slide along its corridor, so its tree never clears the north route."""
    if object_id == "A":
        target_xy = (float(np.clip(target_xy[0], -0.8, 0.8)), 0.8)
    return move_exactly(scene, object_id, target_xy, rng)


@pytest.mark.parametrize("reference", [False, True])
def test_more_subsets_come_when_the_trees_reach_the_depth_threshold(reference):
    opts = PlannerOptions(subsets_per_batch=1, depth_threshold=3, max_expansions=20,
                          reference_node_score=reference)
    search = ForestSearch(one_each_world(), TwoRoutes(), sticky_a, lambda s, o: True, opts,
                          np.random.default_rng(0))
    try:
        result = search.run()
    except NoSolutionError:
        result = None
    tree_a, tree_b = search.trees
    assert tree_b.objects == ("B",)
    first_deep = min(n.id for n in tree_a.nodes if n.depth >= 3)
    assert first_deep < tree_b.nodes[0].id  # B's tree was planted only after A's got deep
    if reference:
        # The per-subset weight decay moves the search to B's tree, which clears the south
        # route. (Eq. 2 decays per node only: A's fresh children keep outscoring B's root.)
        assert result is not None and result.objects == ("B",)
        assert planner_routes(result.scene) == ["south"]


def planner_routes(scene):
    return TwoRoutes().open_routes(scene)


def test_without_reaching_the_threshold_no_subsets_are_added():
    opts = PlannerOptions(subsets_per_batch=1, depth_threshold=100, max_expansions=6)
    search = ForestSearch(one_each_world(), TwoRoutes(), sticky_a, lambda s, o: True, opts,
                          np.random.default_rng(0))
    with pytest.raises(NoSolutionError, match="6 expansions"):
        search.run()
    assert [t.objects for t in search.trees] == [("A",)]
    assert search.expansions == 6


def test_selection_prefers_the_newer_node_on_equal_scores():
    search = ForestSearch(one_each_world(), TwoRoutes(), move_exactly, lambda s, o: True,
                          PlannerOptions(subsets_per_batch=1), np.random.default_rng(0))
    search.add_batch()
    tree = search.trees[0]
    twin = search._make_node(tree, search.scene, None, None)  # same configuration, newer id
    search.nodes.append(twin)
    assert search.node_score(twin) == search.node_score(search.nodes[0])
    assert search.select() is twin


def test_node_score_plumbing_matches_the_formulas():
    opts = PlannerOptions(subsets_per_batch=1, reference_node_score=False)  # eq. 2 first
    search = ForestSearch(blocked_world(), TwoRoutes(), move_exactly, not_c, opts,
                          np.random.default_rng(0))
    search.add_batch()
    search.add_batch()
    root = search.trees[1].nodes[0]  # (A, B): both reachable -> S_r = 3; alone in its cluster
    assert root.reachable == ("A", "B") and root.s_r == 3
    frac = search.trees[1].scored.cluster_fraction
    expected = 0.3 + 0.8 * frac * ((1 / 2) * 3 * root.s_x) ** 2
    assert search.node_score(root) == pytest.approx(expected)
    # Reference: a node made by moving A counts only B in its multiplier (1 + 1).
    ref = ForestSearch(blocked_world(), TwoRoutes(), move_exactly, not_c,
                       opts.replace(reference_node_score=True), np.random.default_rng(0))
    ref.add_batch()
    ref.add_batch()
    tree = ref.trees[1]
    tree.expansions = 2
    child = ref._make_node(tree, ref.scene, tree.nodes[0],
                           Relocation("A", (0.0, 0.0), Pose2D(0.0, 0.0), None))
    weight = tree.scored.score * 0.8 ** 2
    assert ref.node_score(child) == pytest.approx((child.s_x * weight ** 0.5 * 2) ** 2 + 0.3)


def test_no_surviving_subset_is_no_solution():
    with pytest.raises(NoSolutionError, match="clears the path"):
        forward_search(blocked_world(), lambda s: None, move_exactly, not_c, PlannerOptions(),
                       np.random.default_rng(0))


def test_expansion_limit_is_no_solution_and_progress_is_reported():
    calls = []
    opts = PlannerOptions(max_expansions=5)
    with pytest.raises(NoSolutionError, match="5 expansions"):
        forward_search(blocked_world(), TwoRoutes(), lambda *a: None, not_c, opts,
                       np.random.default_rng(0), progress=lambda **kw: calls.append(kw))
    assert [c["nodes_expanded"] for c in calls] == [1, 2, 3, 4, 5]
    assert {c["phase"] for c in calls} == {"obstacle_removal"}
    assert all(c["best_score"] > 0 for c in calls)
    elapsed = [c["elapsed"] for c in calls]
    assert elapsed == sorted(elapsed)


def slow_move(scene, object_id, target_xy, rng):
    time.sleep(0.25)
    return None  # never succeeds, so only cancel or timeout can end the search


def test_cancel_stops_the_search_within_a_second():
    flag = threading.Event()
    stamp = {}

    def cancel_later():
        stamp["t"] = time.monotonic()
        flag.set()

    timer = threading.Timer(0.6, cancel_later)
    timer.start()
    try:
        with pytest.raises(PlanningCanceled) as info:
            forward_search(blocked_world(), TwoRoutes(), slow_move, not_c,
                           PlannerOptions(max_expansions=10000), np.random.default_rng(0),
                           cancel=flag.is_set)
    finally:
        timer.cancel()
    assert time.monotonic() - stamp["t"] < 1.0
    assert info.value.phase == "obstacle_removal"


def test_deadline_stops_the_search_within_a_second():
    start = time.monotonic()
    with pytest.raises(PlanningTimeout):
        forward_search(blocked_world(), TwoRoutes(), slow_move, not_c,
                       PlannerOptions(max_expansions=10000), np.random.default_rng(0),
                       deadline=start + 0.6)
    assert time.monotonic() - start < 0.6 + 1.0


class _Problem:
    """The three callables as one problem's methods (as phase II's are): the search must let go
    of them when it ends, so that the problem's grids go with the last reference, not with the
    next run of the cyclic collector."""

    def __init__(self):
        self.routes = TwoRoutes()

    def path_exists(self, scene):
        return self.routes(scene)

    def relocate(self, scene, object_id, target_xy, rng):
        return move_exactly(scene, object_id, target_xy, rng)

    def reachable(self, scene, object_id):
        return not_c(scene, object_id)


@pytest.mark.parametrize("solvable", [True, False])
def test_a_finished_search_frees_its_problem_without_the_cyclic_collector(solvable):
    import gc
    import weakref

    problem = _Problem()
    gone = weakref.ref(problem)
    opts = PlannerOptions(subsets_per_batch=1, max_expansions=50 if solvable else 0)
    search = ForestSearch(blocked_world(), problem.path_exists, problem.relocate, problem.reachable,
                          opts, np.random.default_rng(1))
    del problem
    gc.disable()
    try:
        try:
            search.run()
        except NoSolutionError:
            assert not solvable
        del search
        assert gone() is None
    finally:
        gc.enable()

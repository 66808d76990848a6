"""Object set generation: candidate order, preliminary elimination, batches."""
import numpy as np
import pytest
from search_fixtures import TwoRoutes, box_body, make_scene

from segman_ros.core.errors import PlanningCanceled, SceneError, UnknownObjectError
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase2.search.subsets import SubsetGenerator, candidate_subsets, resolve_obstacles, without_objects


def two_route_scene():
    # s blocks the south route; n1 and n2 together block the north route; far blocks nothing.
    return make_scene([box_body("g", 1.7, 1.7, 0.2, 0.2),
                       box_body("s", 0.0, -0.8, 0.3, 0.3),
                       box_body("n1", -0.5, 0.8, 0.3, 0.3),
                       box_body("n2", 0.5, 0.8, 0.3, 0.3),
                       box_body("far", 1.6, -1.6, 0.2, 0.2)])


def test_candidates_smallest_first_in_list_order():
    assert list(candidate_subsets(["a", "b", "c"], 2)) == [
        ("a",), ("b",), ("c",), ("a", "b"), ("a", "c"), ("b", "c")]
    assert list(candidate_subsets(["a", "b", "c"], 9))[-1] == ("a", "b", "c")
    assert len(list(candidate_subsets(["a", "b", "c"], 9))) == 7
    assert list(candidate_subsets([], 3)) == []


def test_without_objects_drops_bodies_and_relocatable_entries():
    scene = two_route_scene()
    out = without_objects(scene, ("n1", "far"))
    assert [o.id for o in out.objects] == ["g", "s", "n2"]
    assert out.relocatable == ("s", "n2")
    assert [o.id for o in scene.objects] == ["g", "s", "n1", "n2", "far"]  # original untouched


def test_elimination_and_batches():
    scene = two_route_scene()
    planner = TwoRoutes()
    gen = SubsetGenerator(scene, planner, PlannerOptions(subsets_per_batch=2, max_subset_size=4))
    # Worked out by hand from the geometry: a subset survives when it holds s (south opens) or
    # both n1 and n2 (north opens).
    batches = [[s.objects for s in b] for b in gen]
    assert batches == [
        [("s",), ("s", "n1")],
        [("s", "n2"), ("s", "far")],
        [("n1", "n2"), ("s", "n1", "n2")],
        [("s", "n1", "far"), ("s", "n2", "far")],
        [("n1", "n2", "far"), ("s", "n1", "n2", "far")],
    ]
    assert gen.exhausted
    assert gen.eliminated == [("n1",), ("n2",), ("far",), ("n1", "far"), ("n2", "far")]
    assert gen.tested == 15
    # Each test planned on the scene without exactly that subset.
    assert planner.calls[0] == ("far", "g", "n1", "n2")
    assert planner.calls[4] == ("far", "g", "n2")  # the fifth candidate, (s, n1)
    # The path of a survivor is the route its removal opened.
    assert np.allclose(gen.survivors[0].path, TwoRoutes.SOUTH)
    assert np.allclose(gen.survivors[4].path, TwoRoutes.NORTH)


def test_batches_are_lazy_and_capped_by_size():
    scene = two_route_scene()
    planner = TwoRoutes()
    gen = SubsetGenerator(scene, planner, PlannerOptions(subsets_per_batch=1, max_subset_size=2))
    assert [s.objects for s in gen.next_batch()] == [("s",)]
    assert len(planner.calls) == 1  # nothing tested beyond the first survivor
    rest = [s.objects for b in gen for s in b]
    assert rest == [("s", "n1"), ("s", "n2"), ("s", "far"), ("n1", "n2")]
    assert gen.exhausted and gen.next_batch() == []
    assert max(len(s.objects) for s in gen.survivors) == 2


def test_planner_miss_on_a_superset_reuses_the_smaller_path():
    scene = two_route_scene()
    planner = TwoRoutes()

    def flaky(sc):  # misses exactly when s and far are both gone
        ids = {o.id for o in sc.objects}
        return None if not ({"s", "far"} & ids) else planner(sc)

    gen = SubsetGenerator(scene, flaky, PlannerOptions(subsets_per_batch=50, max_subset_size=2))
    survivors = {s.objects: s for b in gen for s in b}
    assert survivors[("s", "far")].reused_from == ("s",)
    assert np.allclose(survivors[("s", "far")].path, TwoRoutes.SOUTH)
    assert survivors[("s", "n1")].reused_from is None


def test_allowed_list_order_and_validation():
    scene = two_route_scene()
    assert resolve_obstacles(scene, ["n2", "n1", "n2"]) == ("n2", "n1")
    gen = SubsetGenerator(scene, TwoRoutes(), PlannerOptions(subsets_per_batch=9), allowed=["n2", "n1"])
    assert [s.objects for b in gen for s in b] == [("n2", "n1")]
    assert gen.eliminated == [("n2",), ("n1",)]
    with pytest.raises(UnknownObjectError):
        resolve_obstacles(scene, ["nope"])
    with pytest.raises(SceneError):
        resolve_obstacles(scene, ["g"])


def test_checkpoint_runs_before_each_test_and_can_stop():
    scene = two_route_scene()
    seen = []

    def checkpoint():
        seen.append(1)
        if len(seen) == 3:
            raise PlanningCanceled("stop")

    planner = TwoRoutes()
    gen = SubsetGenerator(scene, planner, PlannerOptions(subsets_per_batch=5), checkpoint=checkpoint)
    with pytest.raises(PlanningCanceled):
        gen.next_batch()
    assert len(planner.calls) == 2


def test_bad_path_shape_is_reported():
    scene = two_route_scene()
    gen = SubsetGenerator(scene, lambda sc: np.zeros(3), PlannerOptions())
    with pytest.raises(ValueError, match="path_exists"):
        gen.next_batch()

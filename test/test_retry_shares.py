"""The contact-tight retry's time shares: every attempt but the last may use only
``tight_attempt_share`` of the time left, and one that uses it up hands over to the next."""
import types

import pytest

from segman_ros.core import planner
from segman_ros.core.errors import NoSolutionError, PlanningTimeout
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import load_builtin_scene


def _scripted(monkeypatch, outcomes):
    """Planner._plan replaced by a script of outcomes (an exception to raise, or "plan");
    returns the time limits the attempts were given. The lattice carry search is off: its
    attempt is not a scripted one (test_lattice_search.py tests it)."""
    limits = []

    def fake_plan(self, scene, options, seed, time_limit, progress, cancel, removal):
        limits.append(time_limit)
        out = outcomes[len(limits) - 1]
        if isinstance(out, Exception):
            raise out
        return types.SimpleNamespace(seed=seed, planning_time=0.0, steps=[])

    monkeypatch.setattr(planner.Planner, "_plan", fake_plan)
    monkeypatch.setattr(planner.contact_repair, "repair", lambda scene, plan, clearance, check: plan)
    return limits


def test_an_attempt_that_uses_its_share_hands_over_to_the_next(monkeypatch):
    # The first attempt (the margins) fails in phase II, so the retry runs as a guess.
    limits = _scripted(monkeypatch, [NoSolutionError("no subset", phase="obstacle_removal"),
                                     PlanningTimeout("share used", phase="manipulation"), "plan"])
    options = PlannerOptions(tight_first_share=1.0, tight_attempt_share=0.5, refine=False, lattice_search=False)
    plan = planner.Planner().plan(load_builtin_scene("corner"), options, seed=3, time_limit=40.0)
    assert plan.seed == 3
    assert len(limits) == 3
    assert limits[0] == pytest.approx(40.0, abs=0.1)
    # Attempt 0 gets half of what is left (the retry's own checks take a little of it); the
    # scripted attempts take no time, so attempt 1 gets half of the same again.
    assert 15.0 < limits[1] <= 20.0
    assert limits[2] == pytest.approx(limits[1], abs=0.05)


def test_the_last_attempt_gets_all_that_is_left_and_a_timeout_names_the_request_limit(monkeypatch):
    timeout = PlanningTimeout("no plan within the time limit of 1.2 s", phase="obstacle_removal")
    n = len(planner.retry_schedule(PlannerOptions(lattice_search=False)))
    limits = _scripted(monkeypatch, [NoSolutionError("walls", phase="obstacle_removal")]
                       + [PlanningTimeout("share used", phase="manipulation")] * (n - 1) + [timeout])
    options = PlannerOptions(tight_first_share=1.0, tight_attempt_share=0.5, refine=False, lattice_search=False)
    with pytest.raises(NoSolutionError) as failure:   # a guess: the first failure is reported, with the retry's end
        planner.Planner().plan(load_builtin_scene("corner"), options, seed=0, time_limit=16.0)
    assert failure.value.message == "walls; planned again in contact: no plan in the time left"
    assert len(limits) == n + 1
    assert 6.0 < limits[1] <= 8.0
    assert all(t == pytest.approx(limits[1], abs=0.05) for t in limits[1:-1])
    assert limits[-1] == pytest.approx(2 * limits[1], abs=0.1)   # the last attempt: all that is left


def test_share_one_gives_each_attempt_all_the_time_left(monkeypatch):
    limits = _scripted(monkeypatch, [NoSolutionError("no subset", phase="obstacle_removal"),
                                     NoSolutionError("stuck", phase="manipulation"), "plan"])
    options = PlannerOptions(tight_first_share=1.0, tight_attempt_share=1.0, refine=False, lattice_search=False)
    planner.Planner().plan(load_builtin_scene("corner"), options, seed=0, time_limit=30.0)
    assert 25.0 < limits[1] <= 30.0
    assert limits[2] == pytest.approx(limits[1], abs=0.05)

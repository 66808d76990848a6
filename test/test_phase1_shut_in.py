"""An agent shut in behind the goal object: it pushed the object through a door exactly as wide as
itself into the next room, where the object's way turns, and no contact it can get to (it is
in the doorway) carries the object on. Phase I first carries the object straight on, so that the
agent gets out of the doorway and round it (``PhaseOne._free_agent``)."""
import pytest
from planning import delivered

from segman_ros.core import planner
from segman_ros.core.errors import NoSolutionError
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import scene_from_dict


def _door_scene():
    """Two rooms joined by a 0.4 m door (the agent's diameter); the goal object and the agent in
    the left room, the goal region in a corner of the right one, a box beside the door there
    (cropped from the generated scene rooms_0084)."""
    return scene_from_dict({
        "name": "door_shut_in", "bounds": {"x_min": 0.0, "x_max": 3.3, "y_min": 0.0, "y_max": 1.6},
        "agent": {"x": 1.1, "y": 0.4, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 2.7, "y": 0.15, "size": [0.35, 0.35]}, "relocatable": ["box"],
        "walls": [{"id": "w0", "x": 1.65, "y": 0.4, "size": [0.1, 0.8]},
                  {"id": "w1", "x": 1.65, "y": 1.4, "size": [0.1, 0.4]}],
        "objects": [{"id": "obj", "x": 0.6, "y": 0.25, "size": [0.3, 0.3]},
                    {"id": "box", "x": 2.6, "y": 0.9, "size": [0.3, 0.3]}]})


@pytest.mark.parametrize("seed", [0, 1])
def test_agent_shut_in_behind_the_object_frees_itself(seed):
    delivered(_door_scene(), seed)


@pytest.mark.slow
def test_without_the_freeing_carry_the_agent_stays_shut_in():
    # The same scene without the straight carry that frees the agent: phase I runs out of outer
    # iterations stuck just past the door (what the planner did before). The lattice carry search
    # of the contact-tight retry plans this scene too: it is off here, the test is of phase I.
    options = PlannerOptions().with_values({"phase1.free_max": 0.0, "lattice_search": False})
    with pytest.raises(NoSolutionError, match="no reachable contact"):
        planner.plan(_door_scene(), options, seed=0, time_limit=60)
    plan = planner.plan(_door_scene(), PlannerOptions().with_values({"phase1.free_max": 0.0}), seed=0, time_limit=60)
    assert plan.statistics.lattice_states > 0

"""Failure classes found on generated puzzles with slack (corridors and doors 2 cm wider than the
agent), each a small scene planned and checked: a goal region whose centre the object cannot
stand on, a goal object that starts touching a wall, a door 1 cm clear on each side whose centre
line falls between phase II's 1 cm grid nodes, and a goal region farther than a reach map's
first window."""
import dataclasses

import numpy as np
from planning import delivered as _solved

from segman_ros.core.context import RunContext
from segman_ros.core.geometry import Footprint
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase1.contacts import ContactChooser
from segman_ros.core.phase1.object_path import goal_targets
from segman_ros.core.phase2.freegrid import FreeGrid
from segman_ros.core.scene import scene_from_dict

OUTER = [{"id": "outwall_right", "x": 0.0, "y": -2.0, "size": [4.1, 0.1]},
         {"id": "outwall_back", "x": 2.0, "y": 0.0, "size": [0.1, 4.1]},
         {"id": "outwall_left", "x": 0.0, "y": 2.0, "size": [4.1, 0.1]},
         {"id": "outwall_front", "x": -2.0, "y": 0.0, "size": [0.1, 4.1]}]


def _room(name, goal, objects, walls=(), agent=(0.6, 0.2), relocatable=None, half=1.95):
    data = {"name": name, "bounds": {"x_min": -half, "x_max": half, "y_min": -half, "y_max": half},
            "agent": {"x": agent[0], "y": agent[1], "radius": 0.2}, "goal_object": "obj", "goal": goal,
            "walls": OUTER + list(walls), "objects": objects}
    if relocatable is not None:
        data["relocatable"] = relocatable
    return scene_from_dict(data)



def test_goal_region_whose_centre_touches_a_wall():
    # The object (0.2 m) at the region's centre would touch the wall's face at x = -1.95: the
    # centre has no object path, the rest of the region has.
    scene = _room("centre_touches", {"x": -1.85, "y": 0.5, "size": [0.35, 0.35]},
                  [{"id": "obj", "x": 0.5, "y": -0.5, "size": [0.2, 0.2]}])
    _solved(scene)


def test_goal_object_starting_against_a_wall_is_lifted_off():
    # The object touches the wall (no carry keeps the optimizer's margin from there): a short
    # straight carry lifts it off first.
    scene = _room("starts_touching", {"x": 0.8, "y": 0.8, "size": [0.3, 0.3]},
                  [{"id": "obj", "x": -1.85, "y": 0.0, "size": [0.2, 0.2]}])
    plan = _solved(scene)
    moved = plan.agent[1:] - plan.agent[:-1]
    assert np.hypot(*moved.T).sum() > 1.0


def _door_scene():
    """A room split at x = 0.4 by a wall with one door 0.42 m wide (1 cm clear on each side of the
    agent) centred at y = 0.005, between the 1 cm grid's nodes; a box in the door, the agent on
    the right, the goal object on the left, the goal region on the right."""
    low, high = -0.205, 0.215
    walls = [{"id": "split_a", "x": 0.4, "y": (-1.95 + low) / 2, "size": [0.1, low + 1.95]},
             {"id": "split_b", "x": 0.4, "y": (1.95 + high) / 2, "size": [0.1, 1.95 - high]}]
    objects = [{"id": "obj", "x": -1.0, "y": 0.0, "size": [0.2, 0.2]},
               {"id": "box", "x": 0.4, "y": 0.005, "size": [0.3, 0.3]}]
    return _room("door", {"x": 1.5, "y": 1.5, "size": [0.3, 0.3]}, objects, walls, (1.2, 0.0), ["box"])


def test_door_a_little_wider_than_the_agent_is_open_to_phase_two():
    scene = _door_scene()
    opts = PlannerOptions()
    # The 1 cm grid keeping the RRT clearance has no free node in the door (its centre line falls
    # between the nodes); the 5 mm one has.
    bare = dataclasses.replace(scene, objects=scene.objects[:1], relocatable=())
    for cell, open_ in ((0.01, False), (opts.phase2.fine_grid_cell, True)):
        grid = FreeGrid.for_clearance(bare, Footprint.disc(0.2), bare.object_boxes(), opts.path_margin, cell=cell)
        a, o = grid.free_node_near((1.2, 0.0), 1), grid.free_node_near((-0.6, 0.0), 1)
        assert (grid.labels[a] == grid.labels[o]) == open_
    plan = _solved(scene)
    assert plan.steps[0].object_id == "box" and plan.steps[-1].object_id == "obj"


def test_goal_targets_reach_a_far_goal_region():
    # A 10 m hall: the region is more than a reach map's grown window (4 m) from the object.
    scene = scene_from_dict({
        "name": "far", "bounds": {"x_min": 0.0, "x_max": 10.0, "y_min": 0.0, "y_max": 2.0},
        "agent": {"x": 1.0, "y": 1.0, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 9.85, "y": 1.0, "size": [0.35, 0.35]},
        "objects": [{"id": "obj", "x": 0.5, "y": 1.0, "size": [0.2, 0.2]}]})
    ctx = RunContext(PlannerOptions(), 0, None, None, None)
    targets = goal_targets(ctx, scene, ContactChooser(ctx, scene).ring)
    assert len(targets) > 1 and all(scene.goal.contains(x, y) for x, y in targets)

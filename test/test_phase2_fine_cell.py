"""Phase II when the obstacle stands in a corridor whose play is below its coarse grids' threshold.

A wall splits the room; its only opening is a 0.4 m corridor, and a movable box stands in it.
The agent (r = 0.19) has 10 mm on each side there: less than the 1 cm grid's node threshold
(path_margin + a cell = 12 mm), more than the 5 mm grid's (7 mm). The agent and the goal object
have room where they stand, so the path the search asks for (the agent's to the object) exists on
the coarse grid: only the agent's reach of the box tells the search to use the fine cell (as in a
generated grid puzzle whose boxes stand in agent-wide corridors, grid_0098 in the retry's world)."""
import numpy as np
from search_fixtures import box_body, make_scene

from segman_ros.core.context import RunContext
from segman_ros.core.geometry import Footprint
from segman_ros.core.options import PlannerOptions
from segman_ros.core.phase2 import obstacle_removal
from segman_ros.core.phase2.freegrid import CELL, FreeGrid
from segman_ros.core.phases import Outcome

AGENT = (-1.2, 0.8, 0.19)
IN_CORRIDOR = np.array([0.0, -1.5])   # where the agent pushes the box from


def corridor_scene():
    # The wall covers 0 < x < 0.8 except the corridor -1.7 < y < -1.3; the goal is beyond it.
    walls = [box_body("wn", 0.4, 0.35, 0.8, 3.3), box_body("ws", 0.4, -1.85, 0.8, 0.3)]
    objects = [box_body("g", -0.8, -0.5, 0.2, 0.2), box_body("b", 0.4, -1.5, 0.3, 0.3)]
    return make_scene(objects, walls=walls, agent=AGENT)


def test_the_coarse_grid_has_no_node_in_the_corridor():
    scene = corridor_scene()
    opts = PlannerOptions()
    boxes = scene.object_boxes()
    coarse = FreeGrid.for_clearance(scene, Footprint.disc(AGENT[2]), boxes, opts.path_margin, cell=CELL,
                                    cache_static=False)
    fine = FreeGrid.for_clearance(scene, Footprint.disc(AGENT[2]), boxes, opts.path_margin,
                                  cell=opts.phase2.fine_grid_cell, cache_static=False)
    for grid, open_ in ((coarse, False), (fine, True)):
        assert (grid.free_node_near(IN_CORRIDOR, 2) is not None) == open_
        assert grid.free_node_near(np.array(AGENT[:2]), 2) is not None


def test_phase2_switches_to_the_fine_cell_and_reaches_the_box():
    scene = corridor_scene()
    ctx = RunContext(PlannerOptions(), 0, 60.0)
    problem = obstacle_removal.RemovalProblem(ctx, scene, Outcome.AGENT_BLOCKED)
    assert problem.clears
    assert problem.cell == ctx.options.phase2.fine_grid_cell
    assert problem.reaches_any(scene)

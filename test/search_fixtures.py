"""Hand-made scenes and fake phase-I callables for the obstacle-removal search tests."""
from __future__ import annotations

import numpy as np

from segman_ros.core import geometry
from segman_ros.core.scene import Agent, Body, Bounds, Box, GoalRegion, Pose2D, Scene


def box_body(body_id: str, x: float, y: float, sx: float, sy: float, yaw: float = 0.0) -> Body:
    return Body(body_id, Pose2D(x, y, yaw), (Box(sx, sy),))


def make_scene(objects, walls=(), agent=(-1.5, 0.0, 0.2), bounds=(-2.0, 2.0, -2.0, 2.0),
               goal_object="g", relocatable=None) -> Scene:
    objects = tuple(objects)
    if relocatable is None:
        relocatable = tuple(o.id for o in objects if o.id != goal_object)
    return Scene(name="hand", bounds=Bounds(*bounds),
                 agent=Agent(Pose2D(agent[0], agent[1]), agent[2]), walls=tuple(walls),
                 objects=objects, goal_object=goal_object, goal=GoalRegion(1.5, -1.5, 0.2, 0.2),
                 relocatable=tuple(relocatable))


class TwoRoutes:
    """A fake blocked-path planner: the agent at (-1.5, 0) reaches (1.5, 0) by a north route
    (y = 0.8) or a south route (y = -0.8). A route is open when no movable body's box overlaps
    its corridor (|y -/+ 0.8| < 0.2 for -1 < x < 1). Returns the north path when open, else the
    south one, else None. Records the object ids of every scene it is asked about."""

    NORTH = np.array([[-1.5, 0.0], [-1.0, 0.8], [1.0, 0.8], [1.5, 0.0]])
    SOUTH = NORTH * np.array([1.0, -1.0])
    CORRIDORS = {"north": (0.0, 0.8, 0.0, 2.0, 0.4), "south": (0.0, -0.8, 0.0, 2.0, 0.4)}

    def __init__(self):
        self.calls: list[tuple[str, ...]] = []

    def open_routes(self, scene: Scene) -> list[str]:
        out = []
        for name, corridor in self.CORRIDORS.items():
            if not any(geometry.boxes_overlap(box, corridor)
                       for body in scene.objects for box in body.world_boxes()):
                out.append(name)
        return out

    def __call__(self, scene: Scene):
        self.calls.append(tuple(sorted(o.id for o in scene.objects)))
        routes = self.open_routes(scene)
        if "north" in routes:
            return self.NORTH.copy()
        if "south" in routes:
            return self.SOUTH.copy()
        return None


def move_exactly(scene: Scene, object_id: str, target_xy, rng):
    """A fake relocate: the object lands exactly on the target, heading kept."""
    body = scene.object(object_id)
    new = scene.with_object_pose(object_id, Pose2D(target_xy[0], target_xy[1], body.pose.yaw))
    return new, ("move", object_id, tuple(target_xy))

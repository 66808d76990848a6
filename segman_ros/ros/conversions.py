"""Every conversion between segman_msgs/ROS messages and core objects, in one place."""
from __future__ import annotations

import math

from geometry_msgs.msg import Pose2D as Pose2DMsg
from segman_msgs.msg import Agent as AgentMsg
from segman_msgs.msg import Body as BodyMsg
from segman_msgs.msg import Bounds as BoundsMsg
from segman_msgs.msg import Box as BoxMsg
from segman_msgs.msg import Scene as SceneMsg

from ..core.errors import SceneError
from ..core.scene import (Agent, Body, Bounds, Box, GoalRegion, Pose2D, Scene,
                          validate_scene)


def pose_to_msg(pose: Pose2D) -> Pose2DMsg:
    return Pose2DMsg(x=float(pose.x), y=float(pose.y), theta=float(pose.yaw))


def pose_from_msg(msg: Pose2DMsg) -> Pose2D:
    return Pose2D(msg.x, msg.y, msg.theta)


def body_to_msg(body: Body) -> BodyMsg:
    return BodyMsg(id=body.id, pose=pose_to_msg(body.pose),
                   boxes=[BoxMsg(pose=pose_to_msg(b.offset), size_x=float(b.size_x), size_y=float(b.size_y))
                          for b in body.boxes])


def body_from_msg(msg: BodyMsg) -> Body:
    return Body(msg.id, pose_from_msg(msg.pose),
                tuple(Box(b.size_x, b.size_y, pose_from_msg(b.pose)) for b in msg.boxes))


def scene_to_msg(scene: Scene, stamp=None, frame_id: str = "map") -> SceneMsg:
    msg = SceneMsg()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.name = scene.name
    msg.bounds = BoundsMsg(x_min=float(scene.bounds.x_min), x_max=float(scene.bounds.x_max),
                           y_min=float(scene.bounds.y_min), y_max=float(scene.bounds.y_max))
    msg.agent = AgentMsg(pose=pose_to_msg(scene.agent.pose), radius=float(scene.agent.radius))
    msg.walls = [body_to_msg(b) for b in scene.walls]
    msg.objects = [body_to_msg(b) for b in scene.objects]
    msg.goal_object_id = scene.goal_object
    msg.goal = goal_to_msg(scene.goal)
    msg.relocatable_ids = list(scene.relocatable)
    return msg


def goal_to_msg(goal: GoalRegion) -> BoxMsg:
    return BoxMsg(pose=Pose2DMsg(x=float(goal.x), y=float(goal.y), theta=0.0),
                  size_x=float(goal.size_x), size_y=float(goal.size_y))


def goal_from_msg(msg: BoxMsg) -> GoalRegion:
    if msg.pose.theta and math.isfinite(msg.pose.theta) and abs(math.remainder(msg.pose.theta, math.pi / 2)) > 1e-9:
        raise SceneError("goal.pose.theta", "the goal region is axis-aligned; theta must be a multiple of 90 degrees")
    return GoalRegion(msg.pose.x, msg.pose.y, msg.size_x, msg.size_y)


def scene_from_msg(msg: SceneMsg) -> Scene:
    """A validated core scene; raises a ``SceneError`` subclass naming the bad field."""
    objects = tuple(body_from_msg(b) for b in msg.objects)
    relocatable = tuple(msg.relocatable_ids)
    scene = Scene(
        name=msg.name or "scene",
        bounds=Bounds(msg.bounds.x_min, msg.bounds.x_max, msg.bounds.y_min, msg.bounds.y_max),
        agent=Agent(pose_from_msg(msg.agent.pose), msg.agent.radius),
        walls=tuple(body_from_msg(b) for b in msg.walls),
        objects=objects,
        goal_object=msg.goal_object_id,
        goal=goal_from_msg(msg.goal),
        relocatable=relocatable,
    )
    validate_scene(scene)
    return scene

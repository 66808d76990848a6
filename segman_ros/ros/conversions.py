"""Every conversion between segman_msgs/ROS messages and core objects, in one place."""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from geometry_msgs.msg import Pose2D as Pose2DMsg
from segman_msgs.action import PlanManipulation as PlanAction
from segman_msgs.msg import Agent as AgentMsg
from segman_msgs.msg import Body as BodyMsg
from segman_msgs.msg import Bounds as BoundsMsg
from segman_msgs.msg import Box as BoxMsg
from segman_msgs.msg import PhaseTime, PlanStatistics
from segman_msgs.msg import PickPlaceStep as PickPlaceStepMsg
from segman_msgs.msg import Scene as SceneMsg
from std_msgs.msg import ColorRGBA
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from ..core import scene as core_scene
from ..core.errors import GoalInvalidError, PlanningError, SceneError
from ..core.options import NodeOptions
from ..core.plan import PickPlaceStep as CorePickPlaceStep
from ..core.plan import Plan, Statistics
from ..core.quality import plan_quality
from ..core.request import GoalSpec, PlanRequest
from ..core.scene import Agent, Body, Bounds, Box, GoalRegion, Pose2D, Scene, validate_scene
from ..core.timing import grasp_stops, time_parametrize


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
    msg.goal_yaw = float(scene.goal.yaw or 0.0)
    msg.goal_yaw_tolerance = -1.0 if scene.goal.yaw is None else float(scene.goal.yaw_tolerance)
    msg.relocatable_ids = list(scene.relocatable)
    return msg


def goal_to_msg(goal: GoalRegion) -> BoxMsg:
    return BoxMsg(pose=Pose2DMsg(x=float(goal.x), y=float(goal.y), theta=0.0),
                  size_x=float(goal.size_x), size_y=float(goal.size_y))


def goal_from_msg(msg: BoxMsg, field: str = "goal.pose.theta") -> GoalRegion:
    return goal_spec_from_msg(msg).region(field)


def goal_spec_from_msg(msg: BoxMsg) -> GoalSpec:
    return GoalSpec(msg.pose.x, msg.pose.y, msg.pose.theta, msg.size_x, msg.size_y)


def request_from_msg(msg) -> PlanRequest:
    """The plain request of a ``PlanManipulation`` request or action goal (the inline scene stays
    with the message: ``MessageScenes.inline`` converts it when the request path asks for it)."""
    return PlanRequest(
        scene_name=msg.scene_name, use_inline_scene=bool(msg.use_inline_scene),
        goal_object=msg.goal_object_id,
        goal=goal_spec_from_msg(msg.goal[0]) if len(msg.goal) else None,
        relocatable=tuple(msg.relocatable_ids), time_limit=float(msg.time_limit), seed=int(msg.seed),
        overrides=tuple((kv.key, kv.value) for kv in msg.overrides))


def fill_error(response, error: PlanningError) -> None:
    """The response fields of a failed request (service response or action result): the one
    place they are filled."""
    response.success = False
    response.error_code = int(error.code)
    response.error_msg = public_text(error.message)
    response.failed_phase = error.phase or "request"  # every failure names one of FAILED_PHASES


MAX_ERROR_CHARS = 4000  # error_msg beyond this is cut (callers get the cause, not a novel)
_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])  # the checkout or site-packages dir


def public_text(text: str) -> str:
    """A message as it may leave the machine: no absolute paths of this machine's install or
    home (``/home/me/segman_ros/core/x.py`` -> ``segman_ros/core/x.py``), at most
    ``MAX_ERROR_CHARS`` characters."""
    for root, shown_as in ((_PACKAGE_ROOT, ""), (os.path.expanduser("~"), "~/")):
        if root and root != "/":
            text = text.replace(root.rstrip("/") + "/", shown_as)
    if len(text) > MAX_ERROR_CHARS:
        text = text[:MAX_ERROR_CHARS] + f"... ({len(text)} characters)"
    return text


def copy_fields(src, dst):
    """Copy the fields two generated message types share (an action goal into a service request)."""
    for name in dst.get_fields_and_field_types():
        if hasattr(src, name):
            setattr(dst, name, getattr(src, name))
    return dst


def feedback_msg(info: dict, elapsed: float) -> PlanAction.Feedback:
    return PlanAction.Feedback(phase=str(info.get("phase", "")), elapsed=float(elapsed),
                               pick_and_places=int(info.get("pick_and_places", 0)),
                               nodes_expanded=int(info.get("nodes_expanded", 0)))


# ----------------------------------------------------------------------------- markers

_RGBA = {"wall": (0.8, 0.2, 0.2, 1.0), "object": (0.6, 0.6, 0.6, 1.0), "goal_object": (0.2, 0.4, 0.9, 1.0),
         "goal": (0.2, 0.8, 0.2, 0.5), "agent": (0.95, 0.8, 0.1, 1.0), "agent_path": (0.95, 0.6, 0.1, 1.0),
         "object_path": (0.1, 0.7, 0.9, 1.0), "relocation_path": (0.3, 0.9, 0.8, 1.0)}
_HEIGHT = {"wall": 0.6, "object": 0.2, "goal_object": 0.2, "goal": 0.01, "agent": 0.2}


def _color(kind: str) -> ColorRGBA:
    r, g, b, a = _RGBA[kind]
    return ColorRGBA(r=r, g=g, b=b, a=a)


def scene_markers(scene: Scene, frame_id: str, stamp) -> list[Marker]:
    """Walls, objects, the goal region and the agent's start as 3-D boxes for RViz / Foxglove."""
    markers: list[Marker] = []

    def box_marker(ns: str, kind: str, box: tuple, z_height: float) -> Marker:
        cx, cy, yaw, sx, sy = box
        m = Marker(ns=ns, id=len(markers), type=Marker.CUBE, action=Marker.ADD)
        m.header.frame_id, m.header.stamp = frame_id, stamp
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(cx), float(cy), z_height / 2
        m.pose.orientation.z, m.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        m.scale.x, m.scale.y, m.scale.z = float(sx), float(sy), z_height
        m.color = _color(kind)
        return m

    for wall in scene.walls:
        for box in wall.world_boxes():
            markers.append(box_marker("walls", "wall", box, _HEIGHT["wall"]))
    for obj in scene.objects:
        kind = "goal_object" if obj.id == scene.goal_object else "object"
        for box in obj.world_boxes():
            markers.append(box_marker(f"objects/{obj.id}", kind, box, _HEIGHT[kind]))
    g = scene.goal
    markers.append(box_marker("goal", "goal", (g.x, g.y, 0.0, g.size_x, g.size_y), _HEIGHT["goal"]))
    a = scene.agent
    agent = box_marker("agent", "agent", (a.pose.x, a.pose.y, 0.0, 2 * a.radius, 2 * a.radius), _HEIGHT["agent"])
    agent.type = Marker.CYLINDER
    markers.append(agent)
    return markers


def path_marker(ns: str, kind: str, points, frame_id: str, stamp, marker_id: int) -> Marker:
    m = Marker(ns=ns, id=marker_id, type=Marker.LINE_STRIP, action=Marker.ADD)
    m.header.frame_id, m.header.stamp = frame_id, stamp
    m.pose.orientation.w = 1.0
    m.scale.x = 0.02
    m.color = _color(kind)
    m.points = [Point(x=float(x), y=float(y), z=0.05) for x, y in points]
    return m


def check_scene_msg(msg: SceneMsg) -> None:
    """What is checked on a scene message before anything is converted: its size (the limits of
    ``core/scene.py``, so an oversized scene is refused in microseconds) and its angles in the
    message's own terms (``walls[0].pose.theta``, radians), so no later stage names a field or a
    value the caller never sent."""
    core_scene.check_sizes(msg.walls, msg.objects, lambda body: len(body.boxes))
    core_scene.check_count("relocatable_ids", len(msg.relocatable_ids), core_scene.MAX_OBJECTS,
                           "relocatable ids")
    core_scene.check_yaw("agent.pose.theta", msg.agent.pose.theta)
    for group, bodies in (("walls", msg.walls), ("objects", msg.objects)):
        for i, body in enumerate(bodies):
            core_scene.check_yaw(f"{group}[{i}].pose.theta", body.pose.theta)
            for j, box in enumerate(body.boxes):
                core_scene.check_yaw(f"{group}[{i}].boxes[{j}].pose.theta", box.pose.theta)
    _check_goal_heading_msg(msg)


def _check_goal_heading_msg(msg: SceneMsg) -> None:
    """The required heading in the message's terms (``goal_yaw``, ``goal_yaw_tolerance``, rad)."""
    tol = msg.goal_yaw_tolerance
    if math.isnan(tol) or tol > math.pi:
        raise SceneError("goal_yaw_tolerance", f"must be within 0-pi rad, or negative for any heading (got {tol})")
    if tol < 0:
        return
    goal = GoalRegion(0.0, 0.0, 1.0, 1.0, core_scene.check_yaw("goal_yaw", msg.goal_yaw), tol)
    body = next((b for b in msg.objects if b.id == msg.goal_object_id), None)
    if body is not None and not goal.accepts_yaw(body.pose.theta):
        raise GoalInvalidError(
            "goal_yaw", f"the goal object '{public_text(msg.goal_object_id)}' has theta {body.pose.theta:.4f} rad, "
                        f"{goal.heading_error(body.pose.theta):.4f} from the required {msg.goal_yaw:.4f} +- {tol:.4f}; "
                        "plans carry objects without turning them")


def scene_from_msg(msg: SceneMsg) -> Scene:
    """A validated core scene; raises a ``SceneError`` subclass naming the bad field."""
    check_scene_msg(msg)
    objects = tuple(body_from_msg(b) for b in msg.objects)
    relocatable = tuple(msg.relocatable_ids)
    scene = Scene(
        name=msg.name or "scene",
        bounds=Bounds(msg.bounds.x_min, msg.bounds.x_max, msg.bounds.y_min, msg.bounds.y_max),
        agent=Agent(pose_from_msg(msg.agent.pose), msg.agent.radius),
        walls=tuple(body_from_msg(b) for b in msg.walls),
        objects=objects,
        goal_object=msg.goal_object_id,
        goal=_with_heading(goal_from_msg(msg.goal), msg),
        relocatable=relocatable,
    )
    validate_scene(scene)
    return scene


def _with_heading(goal: GoalRegion, msg: SceneMsg) -> GoalRegion:
    if msg.goal_yaw_tolerance < 0:
        return goal
    return dataclasses.replace(goal, yaw=float(msg.goal_yaw), yaw_tolerance=float(msg.goal_yaw_tolerance))


# ----------------------------------------------------------------------------- plans

def plan_to_trajectory(plan: Plan, node_opts: NodeOptions, stamp=None) -> JointTrajectory:
    """The agent's trajectory, re-timed under the node's velocity and acceleration limits.

    The agent rests at every grasp and release (where the carried object changes).
    """
    times, velocities = time_parametrize(plan.agent, grasp_stops(plan.carried), node_opts.max_velocity,
                                         node_opts.max_acceleration)
    traj = JointTrajectory(joint_names=list(node_opts.joint_names))
    traj.header.frame_id = node_opts.frame_id
    if stamp is not None:
        traj.header.stamp = stamp
    for (x, y), (vx, vy), t in zip(plan.agent, velocities, times):
        sec = int(t)
        traj.points.append(JointTrajectoryPoint(
            positions=[float(x), float(y)], velocities=[float(vx), float(vy)],
            time_from_start=Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)))
    return traj


def fill_response(response, plan_dict: dict, scene: Scene, node_opts: NodeOptions, stamp=None) -> Plan:
    """Fill a PlanManipulation response (service or action result) from a plan; return the plan."""
    plan = Plan.from_dict(plan_dict)
    response.success = True
    response.error_code = 0
    response.error_msg = ""
    response.failed_phase = ""
    response.trajectory = plan_to_trajectory(plan, node_opts, stamp)
    response.steps = [PickPlaceStepMsg(object_id=s.object_id, obstacle_relocation=s.obstacle_relocation,
                                       pick_pose=pose_to_msg(s.pick_pose), place_pose=pose_to_msg(s.place_pose),
                                       first_point=int(s.first_point), last_point=int(s.last_point),
                                       grasp_point=_grasp_point(plan, s))
                      for s in plan.steps]
    st = plan.statistics
    quality = plan_quality(plan, scene, node_opts.max_velocity, node_opts.max_acceleration)
    response.statistics = PlanStatistics(
        optimizer_calls=int(st.optimizer_calls), optimizer_iterations=int(st.optimizer_iterations),
        rrt_calls=int(st.rrt_calls), search_nodes_expanded=int(st.search_nodes_expanded),
        pick_and_place_count=int(plan.pick_and_place_count),
        reference_pick_and_place_count=int(plan.reference_pick_and_place_count),
        phase_times=[PhaseTime(phase=k, seconds=float(v)) for k, v in sorted(st.phase_times.items())],
        obstacle_relocations=int(quality.obstacle_relocations),
        goal_object_path_length=float(quality.goal_object_path_length),
        object_path_length=float(quality.object_path_length),
        agent_path_length=float(quality.agent_path_length),
        trajectory_duration=float(quality.trajectory_duration),
        min_displacement=float(quality.min_displacement),
        median_displacement=float(quality.median_displacement))
    return plan


def _grasp_point(plan: Plan, step) -> int:
    for i in range(step.first_point, step.last_point + 1):
        if plan.carried[i] == step.object_id:
            return i
    raise ValueError(f"step of {step.object_id} never holds the object")


def plan_from_response(response, scene: Scene) -> Plan:
    """The core plan a response describes (for checking and drawing what a caller received)."""
    pts = response.trajectory.points
    agent = np.array([[p.positions[0], p.positions[1]] for p in pts], dtype=float).reshape(-1, 2)
    times = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in pts])
    carried = [""] * len(pts)
    offsets = np.zeros((len(pts), 2))
    steps = []
    for s in response.steps:
        g = s.grasp_point
        offset = (s.pick_pose.x - agent[g, 0], s.pick_pose.y - agent[g, 1])
        for i in range(g, s.last_point + 1):
            carried[i], offsets[i] = s.object_id, offset
        steps.append(CorePickPlaceStep(s.object_id, s.obstacle_relocation, pose_from_msg(s.pick_pose),
                                       pose_from_msg(s.place_pose), s.first_point, s.last_point))
    st = response.statistics
    return Plan(scene_name=scene.name, seed=int(response.seed), times=times, agent=agent, carried=carried,
                offsets=offsets, steps=steps,
                statistics=Statistics(rrt_calls=st.rrt_calls, optimizer_calls=st.optimizer_calls,
                                      optimizer_iterations=st.optimizer_iterations,
                                      search_nodes_expanded=st.search_nodes_expanded,
                                      phase_times={p.phase: p.seconds for p in st.phase_times}),
                reference_pick_and_place_count=int(st.reference_pick_and_place_count),
                planning_time=float(response.planning_time), goal_object=scene.goal_object)


def plan_markers(scene: Scene, plan: Plan, frame_id: str, stamp) -> MarkerArray:
    """The scene, the agent's path, each object's path and the numbered pick-and-place points."""
    markers = scene_markers(scene, frame_id, stamp)
    markers.append(path_marker("agent_path", "agent_path", plan.agent, frame_id, stamp, len(markers)))
    for obj in scene.objects:
        if obj.id not in plan.carried:
            continue
        kind = "object_path" if obj.id == scene.goal_object else "relocation_path"
        path = plan.object_path(obj.id, (obj.pose.x, obj.pose.y))
        markers.append(path_marker(f"object_path/{obj.id}", kind, path, frame_id, stamp, len(markers)))
    for n, step in enumerate(plan.steps, 1):
        m = Marker(ns="pick_and_place", id=len(markers), type=Marker.TEXT_VIEW_FACING, action=Marker.ADD,
                   text=str(n))
        m.header.frame_id, m.header.stamp = frame_id, stamp
        m.pose.position.x, m.pose.position.y, m.pose.position.z = step.pick_pose.x, step.pick_pose.y, 0.35
        m.pose.orientation.w = 1.0
        m.scale.z = 0.15
        m.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
        markers.append(m)
    return MarkerArray(markers=markers)

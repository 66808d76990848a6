"""The scene model: bounds, a disc agent, fixed walls, movable objects and a goal region.

A scene file is YAML in the project's own schema (documented in README.md, "Scene files"):
yaw angles are in degrees in files and in radians here. ``load_scene`` validates everything and
raises a ``SceneError`` subclass whose message names the offending field and the reason.
Built-in scenes live in ``config/scenes/<name>.yaml``.
"""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from . import geometry
from .errors import GoalInvalidError, SceneError, StartInCollisionError, UnknownObjectError


@dataclasses.dataclass(frozen=True)
class Pose2D:
    x: float
    y: float
    yaw: float = 0.0  # radians

    def compose(self, other: "Pose2D") -> "Pose2D":
        """This pose followed by ``other`` expressed in this pose's frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(self.x + c * other.x - s * other.y,
                      self.y + s * other.x + c * other.y, self.yaw + other.yaw)


@dataclasses.dataclass(frozen=True)
class Box:
    """A rectangle in its body's frame: centre offset, heading, full side lengths."""

    size_x: float
    size_y: float
    offset: Pose2D = Pose2D(0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class Body:
    """A rigid body made of one or more boxes (several for composites such as Lock's obj1)."""

    id: str
    pose: Pose2D
    boxes: tuple[Box, ...]

    def world_boxes(self, pose: Pose2D | None = None) -> list[geometry.BoxTuple]:
        """The body's boxes in world coordinates, at ``pose`` (default: its own pose)."""
        base = self.pose if pose is None else pose
        out = []
        for box in self.boxes:
            p = base.compose(box.offset)
            out.append((p.x, p.y, p.yaw, box.size_x, box.size_y))
        return out

    def moved_to(self, pose: Pose2D) -> "Body":
        return dataclasses.replace(self, pose=pose)

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest disc about the body origin that holds every box."""
        r = 0.0
        for box in self.boxes:
            r = max(r, math.hypot(box.offset.x, box.offset.y) + math.hypot(box.size_x, box.size_y) / 2)
        return r


@dataclasses.dataclass(frozen=True)
class Agent:
    pose: Pose2D
    radius: float


@dataclasses.dataclass(frozen=True)
class Bounds:
    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (self.x_min + margin <= x <= self.x_max - margin
                and self.y_min + margin <= y <= self.y_max - margin)


@dataclasses.dataclass(frozen=True)
class GoalRegion:
    """Where the goal object's centre must end: an axis-aligned rectangle around (x, y)."""

    x: float
    y: float
    size_x: float
    size_y: float

    def contains(self, x: float, y: float, tolerance: float = 1e-6) -> bool:
        return (abs(x - self.x) <= self.size_x / 2 + tolerance
                and abs(y - self.y) <= self.size_y / 2 + tolerance)


@dataclasses.dataclass(frozen=True)
class Scene:
    name: str
    bounds: Bounds
    agent: Agent
    walls: tuple[Body, ...]
    objects: tuple[Body, ...]  # every movable body, the goal object included
    goal_object: str
    goal: GoalRegion
    relocatable: tuple[str, ...]  # objects the planner may move out of the way
    title: str = ""

    def object(self, object_id: str) -> Body:
        for body in self.objects:
            if body.id == object_id:
                return body
        raise UnknownObjectError("objects", f"no movable object with id '{object_id}'")

    def wall_boxes(self) -> list[geometry.BoxTuple]:
        """World boxes of every wall."""
        return [b for w in self.walls for b in w.world_boxes()]

    def object_boxes(self, excluding: Iterable[str] = ()) -> list[geometry.BoxTuple]:
        """World boxes of the movable objects (in scene order) other than those in ``excluding``."""
        skip = set(excluding)
        return [b for o in self.objects if o.id not in skip for b in o.world_boxes()]

    @property
    def obstacles(self) -> tuple[Body, ...]:
        """Movable objects other than the goal object."""
        return tuple(b for b in self.objects if b.id != self.goal_object)

    def with_object_pose(self, object_id: str, pose: Pose2D) -> "Scene":
        self.object(object_id)  # raises on an unknown id
        objects = tuple(b.moved_to(pose) if b.id == object_id else b for b in self.objects)
        return dataclasses.replace(self, objects=objects)

    def with_agent_pose(self, pose: Pose2D) -> "Scene":
        return dataclasses.replace(self, agent=Agent(pose, self.agent.radius))

    def with_goal(self, goal_object: str | None = None, goal: GoalRegion | None = None) -> "Scene":
        """A copy planning another object or to another goal; validated like a loaded scene."""
        scene = dataclasses.replace(
            self,
            goal_object=self.goal_object if goal_object is None else goal_object,
            goal=self.goal if goal is None else goal,
            relocatable=tuple(r for r in self.relocatable
                              if r != (self.goal_object if goal_object is None else goal_object)))
        validate_scene(scene)
        return scene


# ----------------------------------------------------------------------------- validation

def validate_scene(scene: Scene) -> None:
    """Raise a ``SceneError`` subclass naming the first problem found in ``scene``."""
    b = scene.bounds
    for name in ("x_min", "x_max", "y_min", "y_max"):
        _finite(f"bounds.{name}", getattr(b, name))
    if not (b.x_min < b.x_max and b.y_min < b.y_max):
        raise SceneError("bounds", f"min must be below max (got x {b.x_min}..{b.x_max}, "
                                   f"y {b.y_min}..{b.y_max})")
    _pose("agent", scene.agent.pose)
    _positive("agent.radius", scene.agent.radius)

    seen: dict[str, str] = {}
    for group, bodies in (("walls", scene.walls), ("objects", scene.objects)):
        for i, body in enumerate(bodies):
            field = f"{group}[{i}]"
            if not isinstance(body.id, str) or not body.id.strip():
                raise SceneError(f"{field}.id", "must be a non-empty string")
            if body.id in seen:
                raise SceneError(f"{field}.id", f"duplicate id '{body.id}' (also {seen[body.id]})")
            seen[body.id] = field
            _pose(f"{field}.pose", body.pose)
            if not body.boxes:
                raise SceneError(f"{field}.parts", "a body needs at least one box")
            for j, box in enumerate(body.boxes):
                where = field if len(body.boxes) == 1 else f"{field}.parts[{j}]"
                _positive(f"{where}.size[0]", box.size_x)
                _positive(f"{where}.size[1]", box.size_y)
                _pose(f"{where}.offset", box.offset)

    ids = [o.id for o in scene.objects]
    if scene.goal_object not in ids:
        raise UnknownObjectError("goal_object", f"'{scene.goal_object}' is not a movable object "
                                                f"(objects: {', '.join(ids) or 'none'})")
    for i, rid in enumerate(scene.relocatable):
        if rid not in ids:
            raise UnknownObjectError(f"relocatable[{i}]", f"'{rid}' is not a movable object")
        if rid == scene.goal_object:
            raise SceneError(f"relocatable[{i}]", "the goal object cannot be an obstacle")

    for name in ("x", "y", "size_x", "size_y"):
        _finite(f"goal.{name}", getattr(scene.goal, name))
    _positive("goal.size[0]", scene.goal.size_x)
    _positive("goal.size[1]", scene.goal.size_y)
    if not b.contains(scene.goal.x, scene.goal.y):
        raise GoalInvalidError("goal", f"({scene.goal.x}, {scene.goal.y}) lies outside the bounds")

    agent = scene.agent
    if not b.contains(agent.pose.x, agent.pose.y, agent.radius):
        raise StartInCollisionError("agent", f"disc at ({agent.pose.x}, {agent.pose.y}) radius "
                                             f"{agent.radius} is not inside the bounds")
    goal_body = scene.object(scene.goal_object)
    for wall in scene.walls:
        for box in wall.world_boxes():
            if geometry.disc_box_signed_distance(agent.pose.x, agent.pose.y, agent.radius, box) < -1e-9:
                raise StartInCollisionError("agent", f"overlaps wall '{wall.id}'")
            for gbox in goal_body.world_boxes():
                if geometry.boxes_overlap(gbox, box):
                    raise StartInCollisionError(
                        "goal_object", f"'{goal_body.id}' overlaps wall '{wall.id}'")
    for gbox in goal_body.world_boxes():
        if not geometry.box_inside_rect(gbox, b.x_min, b.x_max, b.y_min, b.y_max):
            raise StartInCollisionError("goal_object", f"'{goal_body.id}' is not inside the bounds")
        if geometry.disc_box_signed_distance(agent.pose.x, agent.pose.y, agent.radius, gbox) < -1e-9:
            raise StartInCollisionError("agent", f"overlaps the goal object '{goal_body.id}'")


MAX_MAGNITUDE = 1.0e6  # m (or rad): beyond this a number is a mistake, and its geometry overflows


def _finite(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(field, f"must be a number (got {value!r})")
    if not math.isfinite(value):
        raise SceneError(field, f"must be finite (got {value})")
    if abs(value) > MAX_MAGNITUDE:
        raise SceneError(field, f"must be within +-{MAX_MAGNITUDE:g} (got {value})")
    return float(value)


def _positive(field: str, value: Any) -> float:
    v = _finite(field, value)
    if v <= 0.0:
        raise SceneError(field, f"must be positive (got {v})")
    return v


def _pose(field: str, pose: Pose2D) -> None:
    _finite(f"{field}.x", pose.x)
    _finite(f"{field}.y", pose.y)
    _finite(f"{field}.yaw", pose.yaw)


# ----------------------------------------------------------------------------- files

SCENE_DIR_ENV = "SEGMAN_SCENE_DIR"


def builtin_scene_dir() -> Path:
    """``config/scenes`` of the source tree, or of the installed share directory."""
    if os.environ.get(SCENE_DIR_ENV):
        return Path(os.environ[SCENE_DIR_ENV])
    here = Path(__file__).resolve().parents[2] / "config" / "scenes"
    if here.is_dir():
        return here
    try:  # installed through colcon/ament: share/segman_ros/config/scenes
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("segman_ros")) / "config" / "scenes"
    except Exception:  # pragma: no cover - depends on the install
        return here


def builtin_scene_names() -> list[str]:
    return sorted(p.stem for p in builtin_scene_dir().glob("*.yaml"))


def load_builtin_scene(name: str) -> Scene:
    if not name or "/" in name or name.startswith("."):
        raise SceneError("scene_name", f"'{name}' is not a built-in scene name")
    path = builtin_scene_dir() / f"{name}.yaml"
    if not path.is_file():
        raise SceneError("scene_name", f"no built-in scene '{name}' "
                                       f"(known: {', '.join(builtin_scene_names())})")
    return load_scene(path)


def resolve_scene(name_or_path: str) -> Scene:
    """A scene from a file path, or a built-in scene by name."""
    if name_or_path.endswith((".yaml", ".yml")) or os.sep in name_or_path:
        return load_scene(name_or_path)
    return load_builtin_scene(name_or_path)


def load_scene(path: str | os.PathLike) -> Scene:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SceneError("file", f"cannot read {path}: {exc.strerror}") from None
    default_name = path.stem
    return scene_from_yaml(text, default_name=default_name)


def scene_from_yaml(text: str, default_name: str = "scene") -> Scene:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SceneError("file", f"not valid YAML: {exc}") from None
    return scene_from_dict(data, default_name=default_name)


def scene_from_dict(data: Any, default_name: str = "scene") -> Scene:
    """Build and validate a scene from the file schema's plain data."""
    d = _Reader(data, "")
    bounds = d.sub("bounds")
    agent = d.sub("agent")
    goal = d.sub("goal")
    goal_size = goal.pair("size")
    objects = tuple(_body(r) for r in d.list("objects"))
    goal_object = d.str("goal_object")
    relocatable = d.get("relocatable")
    if relocatable is None:
        relocatable = [o.id for o in objects if o.id != goal_object]
    elif not isinstance(relocatable, list) or not all(isinstance(r, str) for r in relocatable):
        raise SceneError("relocatable", "must be a list of object ids")
    scene = Scene(
        name=str(d.get("name") or default_name),
        title=str(d.get("title") or ""),
        bounds=Bounds(bounds.num("x_min"), bounds.num("x_max"), bounds.num("y_min"), bounds.num("y_max")),
        agent=Agent(Pose2D(agent.num("x"), agent.num("y"), math.radians(agent.num("yaw_deg", 0.0))),
                    agent.num("radius")),
        walls=tuple(_body(r) for r in d.list("walls")),
        objects=objects,
        goal_object=goal_object,
        goal=GoalRegion(goal.num("x"), goal.num("y"), goal_size[0], goal_size[1]),
        relocatable=tuple(relocatable),
    )
    validate_scene(scene)
    return scene


def _body(r: "_Reader") -> Body:
    pose = Pose2D(r.num("x"), r.num("y"), math.radians(r.num("yaw_deg", 0.0)))
    if r.get("parts") is not None:
        if r.get("size") is not None:
            raise SceneError(f"{r.path}.size", "give either size or parts, not both")
        boxes = []
        for p in r.list("parts"):
            sx, sy = p.pair("size")
            boxes.append(Box(sx, sy, Pose2D(p.num("x", 0.0), p.num("y", 0.0),
                                            math.radians(p.num("yaw_deg", 0.0)))))
        boxes = tuple(boxes)
    else:
        sx, sy = r.pair("size")
        boxes = (Box(sx, sy),)
    return Body(r.str("id"), pose, boxes)


class _Reader:
    """Typed access to one mapping of the file, with the field path for error messages."""

    def __init__(self, data: Any, path: str):
        if not isinstance(data, Mapping):
            raise SceneError(path or "file", f"must be a mapping (got {type(data).__name__})")
        self.data, self.path = data, path

    def _field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def get(self, key: str) -> Any:
        return self.data.get(key)

    def require(self, key: str) -> Any:
        if key not in self.data or self.data[key] is None:
            raise SceneError(self._field(key), "missing")
        return self.data[key]

    def sub(self, key: str) -> "_Reader":
        return _Reader(self.require(key), self._field(key))

    def list(self, key: str) -> list["_Reader"]:
        value = self.data.get(key, [])
        if value is None:
            value = []
        if not isinstance(value, list):
            raise SceneError(self._field(key), "must be a list")
        return [_Reader(v, f"{self._field(key)}[{i}]") for i, v in enumerate(value)]

    def num(self, key: str, default: float | None = None) -> float:
        value = self.data.get(key, default) if default is not None else self.require(key)
        if value is None:
            value = default
        return _finite(self._field(key), value)

    def str(self, key: str) -> str:
        value = self.require(key)
        if not isinstance(value, str):
            raise SceneError(self._field(key), f"must be a string (got {value!r})")
        return value

    def pair(self, key: str) -> tuple[float, float]:
        value = self.require(key)
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise SceneError(self._field(key), f"must be a list of two numbers (got {value!r})")
        return (_finite(f"{self._field(key)}[0]", value[0]), _finite(f"{self._field(key)}[1]", value[1]))


def scene_to_dict(scene: Scene) -> dict:
    """The file-schema data of a scene (the inverse of ``scene_from_dict``)."""

    def body(b: Body) -> dict:
        out: dict[str, Any] = {"id": b.id, "x": b.pose.x, "y": b.pose.y}
        if b.pose.yaw:
            out["yaw_deg"] = math.degrees(b.pose.yaw)
        if len(b.boxes) == 1 and b.boxes[0].offset == Pose2D(0.0, 0.0, 0.0):
            out["size"] = [b.boxes[0].size_x, b.boxes[0].size_y]
        else:
            out["parts"] = [{"x": p.offset.x, "y": p.offset.y, "yaw_deg": math.degrees(p.offset.yaw),
                             "size": [p.size_x, p.size_y]} for p in b.boxes]
        return out

    data: dict[str, Any] = {"name": scene.name}
    if scene.title:
        data["title"] = scene.title
    data.update({
        "bounds": dataclasses.asdict(scene.bounds),
        "agent": {"x": scene.agent.pose.x, "y": scene.agent.pose.y, "radius": scene.agent.radius},
        "goal_object": scene.goal_object,
        "goal": {"x": scene.goal.x, "y": scene.goal.y, "size": [scene.goal.size_x, scene.goal.size_y]},
        "relocatable": list(scene.relocatable),
        "walls": [body(w) for w in scene.walls],
        "objects": [body(o) for o in scene.objects],
    })
    return data


class _FlowMap(dict):
    """A mapping written on one line in scene files (one body per line reads well)."""


class _SceneDumper(yaml.SafeDumper):
    pass


_SceneDumper.add_representer(
    _FlowMap, lambda d, m: d.represent_mapping("tag:yaml.org,2002:map", m.items(), flow_style=True))


def dump_scene(scene: Scene) -> str:
    data = scene_to_dict(scene)
    for key in ("walls", "objects"):
        data[key] = [_FlowMap(b) for b in data[key]]
    return yaml.dump(data, Dumper=_SceneDumper, sort_keys=False, default_flow_style=None, width=160)


def iter_bodies(scene: Scene) -> Iterable[Body]:
    yield from scene.walls
    yield from scene.objects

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
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

import numpy as np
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
    """Where the goal object's centre must end: an axis-aligned rectangle around (x, y), and
    optionally the heading it must end with (``yaw`` within ``yaw_tolerance``, radians)."""

    x: float
    y: float
    size_x: float
    size_y: float
    yaw: Optional[float] = None   # None: any heading
    yaw_tolerance: float = 0.0    # how far the final heading may differ from ``yaw``

    def contains(self, x: float, y: float, tolerance: float = 1e-6) -> bool:
        return (abs(x - self.x) <= self.size_x / 2 + tolerance
                and abs(y - self.y) <= self.size_y / 2 + tolerance)

    def heading_error(self, yaw: float) -> float:
        """How far ``yaw`` is from the required heading, in [0, pi] radians (0 without one).
        A heading is a heading: a box turned by half a turn does not count as unturned."""
        return 0.0 if self.yaw is None else abs(math.remainder(yaw - self.yaw, 2 * math.pi))

    def accepts_yaw(self, yaw: float, tolerance: float = 1e-9) -> bool:
        return self.heading_error(yaw) <= self.yaw_tolerance + tolerance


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


# ----------------------------------------------------------------------------- limits
# Documented in README.md ("Scene files"). Counts are checked before anything is built from a
# file or a message, so an oversized scene costs nothing but its rejection.

MAX_MAGNITUDE = 1.0e6    # m (or degrees): beyond this a number is a mistake, and its geometry overflows
MAX_BOUNDS_SIDE = 1000.0  # m: the bounds' extent in x and in y (a +-100 m hall is 200 m per side)
MAX_YAW_DEG = 3600.0     # degrees (ten turns) in files; MAX_YAW in radians in messages
MAX_YAW = math.radians(MAX_YAW_DEG)
MAX_WALLS = 1000         # walls in a scene
MAX_OBJECTS = 401        # movable objects in a scene, the goal object too (a 400-box warehouse); also: relocatable ids
MAX_PARTS = 16           # boxes of one body
MAX_BOXES = 2000         # boxes of all walls and objects together
MAX_NAME_BYTES = 255     # UTF-8 bytes of a scene name, a title, a body id (like a file name)
SHOWN_CHARS = 64         # at most this much of a caller's text is quoted back in a message


def shown(text: Any, limit: int = SHOWN_CHARS) -> str:
    """A caller's text as a message or a log line may quote it: at most ``limit`` characters,
    control and other unprintable characters escaped (no line breaks: one log line stays one)."""
    text = str(text)
    out = "".join(ch if ch.isprintable() else ch.encode("unicode_escape", "backslashreplace").decode("ascii")
                  for ch in text[:limit])
    if len(text) > limit:
        out += f"... ({len(text.encode('utf-8', 'surrogatepass'))} bytes)"
    return out


def check_name(field: str, value: Any, empty_ok: bool = False) -> str:
    """A name or id: a string of at most ``MAX_NAME_BYTES`` UTF-8 bytes, no control characters,
    not blank (unless ``empty_ok``); raises a ``SceneError`` naming ``field``."""
    if not isinstance(value, str):
        raise SceneError(field, f"must be a string (got {shown(repr(value))})")
    if not value.strip() and not (empty_ok and not value):
        raise SceneError(field, "must be a non-empty string")
    size = len(value.encode("utf-8", "surrogatepass"))
    if size > MAX_NAME_BYTES:
        raise SceneError(field, f"is {size} bytes long; at most {MAX_NAME_BYTES} ('{shown(value, 32)}')")
    if not value.isprintable():
        raise SceneError(field, f"contains a control character ('{shown(value)}')")
    return value


def check_count(field: str, count: int, limit: int, what: str) -> None:
    if count > limit:
        raise SceneError(field, f"{count} {what}; a scene has at most {limit}")


def check_sizes(walls: Sequence[Any], objects: Sequence[Any], parts: Callable[[Any], int]) -> None:
    """The counts of a scene about to be built: ``walls`` and ``objects`` (bodies of any form)
    and ``parts(body)``, the number of boxes of one. Raises a ``SceneError`` before any body is
    looked at when there are too many."""
    check_count("walls", len(walls), MAX_WALLS, "walls")
    check_count("objects", len(objects), MAX_OBJECTS, "objects")
    total = 0
    for group, bodies in (("walls", walls), ("objects", objects)):
        for i, body in enumerate(bodies):
            n = parts(body)
            check_count(f"{group}[{i}].parts", n, MAX_PARTS, "boxes in one body")
            total += n
    check_count("walls", total, MAX_BOXES, "boxes in walls and objects")


def check_yaw(field: str, value: Any, limit: float = MAX_YAW, unit: str = "rad") -> float:
    v = _finite(field, value)
    if abs(v) > limit * (1.0 + 1e-9):  # the tolerance covers a round trip through the other unit
        raise SceneError(field, f"must be within +-{limit:g} {unit} (got {v:g})")
    return v


# ----------------------------------------------------------------------------- validation

def validate_scene(scene: Scene) -> None:
    """Raise a ``SceneError`` subclass naming the first problem found in ``scene``."""
    check_sizes(scene.walls, scene.objects, lambda body: len(body.boxes))
    check_name("name", scene.name)
    check_name("title", scene.title, empty_ok=True)
    b = scene.bounds
    for name in ("x_min", "x_max", "y_min", "y_max"):
        _finite(f"bounds.{name}", getattr(b, name))
    if not (b.x_min < b.x_max and b.y_min < b.y_max):
        raise SceneError("bounds", f"min must be below max (got x {b.x_min}..{b.x_max}, "
                                   f"y {b.y_min}..{b.y_max})")
    for axis, side in (("x", b.x_max - b.x_min), ("y", b.y_max - b.y_min)):
        if side > MAX_BOUNDS_SIDE:
            raise SceneError("bounds", f"span {side:g} m in {axis}; at most {MAX_BOUNDS_SIDE:g} m per side")
    _pose("agent", scene.agent.pose)
    _positive("agent.radius", scene.agent.radius)

    seen: dict[str, str] = {}
    for group, bodies in (("walls", scene.walls), ("objects", scene.objects)):
        for i, body in enumerate(bodies):
            field = f"{group}[{i}]"
            check_name(f"{field}.id", body.id)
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
    check_name("goal_object", scene.goal_object)
    if scene.goal_object not in ids:
        raise UnknownObjectError("goal_object", f"'{scene.goal_object}' is not a movable object "
                                                f"(objects: {_listed(ids)})")
    check_count("relocatable", len(scene.relocatable), MAX_OBJECTS, "relocatable ids")
    for i, rid in enumerate(scene.relocatable):
        check_name(f"relocatable[{i}]", rid)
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
    _check_goal_heading(scene)

    agent = scene.agent
    if not b.contains(agent.pose.x, agent.pose.y, agent.radius):
        raise StartInCollisionError("agent", f"disc at ({agent.pose.x}, {agent.pose.y}) radius "
                                             f"{agent.radius} is not inside the bounds")
    wall_boxes = [(wall, box) for wall in scene.walls for box in wall.world_boxes()]
    for wall, box in wall_boxes:
        if geometry.disc_box_signed_distance(agent.pose.x, agent.pose.y, agent.radius, box) < -1e-9:
            raise StartInCollisionError("agent", f"overlaps wall '{wall.id}'")
    # The goal object first (its errors name the field goal_object), then every other object:
    # inside the bounds, clear of the walls, clear of the agent. Objects may touch walls and each
    # other; walls may reach beyond the bounds (they are fixed, the planner never moves them).
    goal_index = ids.index(scene.goal_object)
    order = [goal_index] + [i for i in range(len(scene.objects)) if i != goal_index]
    owners, boxes = [], []
    for i in order:
        for box in scene.objects[i].world_boxes():
            owners.append(i)
            boxes.append(box)

    def where(i: int) -> str:
        return "goal_object" if i == goal_index else f"objects[{i}]"

    hit = _first_overlap(boxes, [box for _, box in wall_boxes])
    if hit is not None:
        body = scene.objects[owners[hit[0]]]
        raise StartInCollisionError(where(owners[hit[0]]),
                                    f"'{body.id}' overlaps wall '{wall_boxes[hit[1]][0].id}'")
    arr = np.asarray(boxes, dtype=float)
    c, s = np.abs(np.cos(arr[:, 2])), np.abs(np.sin(arr[:, 2]))
    ex, ey = (arr[:, 3] * c + arr[:, 4] * s) / 2.0, (arr[:, 3] * s + arr[:, 4] * c) / 2.0
    tol = 1e-9
    outside = ((arr[:, 0] - ex < b.x_min - tol) | (arr[:, 0] + ex > b.x_max + tol)
               | (arr[:, 1] - ey < b.y_min - tol) | (arr[:, 1] + ey > b.y_max + tol))
    if outside.any():
        i = owners[int(np.argmax(outside))]
        raise StartInCollisionError(where(i), f"'{scene.objects[i].id}' is not inside the bounds")
    for i, box in zip(owners, boxes):
        if geometry.disc_box_signed_distance(agent.pose.x, agent.pose.y, agent.radius, box) < -1e-9:
            what = "the goal object" if i == goal_index else "object"
            raise StartInCollisionError("agent", f"overlaps {what} '{scene.objects[i].id}'")


def _listed(names: Sequence[str], most: int = 10) -> str:
    if not names:
        return "none"
    more = f", ... ({len(names)} in all)" if len(names) > most else ""
    return ", ".join(names[:most]) + more


def _first_overlap(boxes_a: Sequence[geometry.BoxTuple], boxes_b: Sequence[geometry.BoxTuple],
                   tolerance: float = 1e-9, chunk: int = 65536) -> tuple[int, int] | None:
    """The first pair (i, j) of boxes that share interior area, as ``geometry.boxes_overlap``
    decides (separating axes, touching does not count); None when no pair does. Vectorised: a
    scene at the size limits is checked in milliseconds, not the minutes of pair-by-pair calls."""
    if not len(boxes_a) or not len(boxes_b):
        return None
    a, b = np.asarray(boxes_a, dtype=float), np.asarray(boxes_b, dtype=float)

    def frame(arr):
        c, s = np.cos(arr[:, 2]), np.sin(arr[:, 2])
        axes = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], 1)  # (n, 2 axes, 2)
        half = arr[:, 3:5] / 2.0
        extent = np.stack([half[:, 0] * np.abs(c) + half[:, 1] * np.abs(s),
                           half[:, 0] * np.abs(s) + half[:, 1] * np.abs(c)], -1)  # bounding box
        return arr[:, :2], axes, half, extent

    ca, axa, ha, ea = frame(a)
    cb, axb, hb, eb = frame(b)
    # Candidates: pairs whose bounding boxes overlap (row by row, so memory stays small).
    rows, cols = [], []
    step = max(1, chunk // len(b))
    for start in range(0, len(a), step):
        sl = slice(start, start + step)
        near = np.all(np.abs(ca[sl, None, :] - cb[None, :, :]) < ea[sl, None, :] + eb[None, :, :] + tolerance, -1)
        r, c = np.nonzero(near)
        rows.append(r + start)
        cols.append(c)
    ii, jj = np.concatenate(rows), np.concatenate(cols)
    for start in range(0, len(ii), chunk):
        i, j = ii[start:start + chunk], jj[start:start + chunk]
        dots = np.abs(np.einsum("nkd,nld->nkl", axa[i], axb[j]))   # |u_k(a) . u_l(b)|
        delta = ca[i] - cb[j]
        # On a's axes: a's radius is its half size, b's the projection of its half sizes.
        da = np.einsum("nd,nkd->nk", delta, axa[i])
        ra, rb = ha[i], np.einsum("nkl,nl->nk", dots, hb[j])
        over_a = np.minimum(da + ra, rb) - np.maximum(da - ra, -rb)
        db = np.einsum("nd,nld->nl", delta, axb[j])
        ra2, rb2 = np.einsum("nkl,nk->nl", dots, ha[i]), hb[j]
        over_b = np.minimum(db + ra2, rb2) - np.maximum(db - ra2, -rb2)
        hit = np.all(over_a > tolerance, -1) & np.all(over_b > tolerance, -1)
        if hit.any():
            k = int(np.argmax(hit))
            return int(i[k]), int(j[k])
    return None


def _finite(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(field, f"must be a number (got {shown(repr(value))})")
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


def _check_goal_heading(scene: Scene) -> None:
    """A required heading must be a number and the goal object must already have it: carries
    translate objects and never turn them, so a turn is a goal no plan can reach."""
    goal = scene.goal
    if goal.yaw is None:
        return
    check_yaw("goal.yaw_deg", goal.yaw)
    tol = _finite("goal.yaw_tolerance_deg", goal.yaw_tolerance)
    if not 0.0 <= tol <= math.pi:
        raise SceneError("goal.yaw_tolerance_deg", f"must be within 0-180 degrees (got {math.degrees(tol):g})")
    body = next((o for o in scene.objects if o.id == scene.goal_object), None)
    if body is not None and not goal.accepts_yaw(body.pose.yaw):
        raise GoalInvalidError(
            "goal.yaw_deg",
            f"the goal object '{scene.goal_object}' has heading {math.degrees(body.pose.yaw):.1f} degrees, "
            f"{math.degrees(goal.heading_error(body.pose.yaw)):.1f} from the required "
            f"{math.degrees(goal.yaw):.1f} +- {math.degrees(tol):.1f}; plans carry objects without turning them")


def _pose(field: str, pose: Pose2D) -> None:
    _finite(f"{field}.x", pose.x)
    _finite(f"{field}.y", pose.y)
    check_yaw(f"{field}.yaw", pose.yaw)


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
    """A scene of ``config/scenes`` by name. Errors name the scene, never the directory (they go
    back to callers on other machines)."""
    check_name("scene_name", name)
    if "/" in name or "\\" in name or name.startswith("."):
        raise SceneError("scene_name", f"'{name}' is not a built-in scene name")
    try:
        text = (builtin_scene_dir() / f"{name}.yaml").read_text()
    except (OSError, ValueError):
        raise SceneError("scene_name", f"no built-in scene '{name}' "
                                       f"(known: {', '.join(builtin_scene_names())})") from None
    return scene_from_yaml(text, default_name=name)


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
    d = _Reader(data, "").only("name", "title", "bounds", "agent", "walls", "objects", "goal_object", "goal",
                               "relocatable")
    walls, objects = d.list("walls"), d.list("objects")
    check_sizes(walls, objects, _Reader.part_count)
    bounds = d.sub("bounds").only("x_min", "x_max", "y_min", "y_max")
    agent = d.sub("agent").only("x", "y", "yaw_deg", "radius")
    goal = d.sub("goal").only("x", "y", "size", "yaw_deg", "yaw_tolerance_deg")
    goal_size = goal.pair("size")
    objects = tuple(_body(r) for r in objects)
    goal_object = d.str("goal_object")
    relocatable = d.get("relocatable")
    if relocatable is None:
        relocatable = [o.id for o in objects if o.id != goal_object]
    elif not isinstance(relocatable, list) or not all(isinstance(r, str) for r in relocatable):
        raise SceneError("relocatable", "must be a list of object ids")
    name, title = d.get("name"), d.get("title")
    scene = Scene(
        name=check_name("name", str(name)) if name else default_name,
        title=check_name("title", str(title), empty_ok=True) if title else "",
        bounds=Bounds(bounds.num("x_min"), bounds.num("x_max"), bounds.num("y_min"), bounds.num("y_max")),
        agent=Agent(Pose2D(agent.num("x"), agent.num("y"), math.radians(agent.yaw("yaw_deg"))),
                    agent.num("radius")),
        walls=tuple(_body(r) for r in walls),
        objects=objects,
        goal_object=goal_object,
        goal=GoalRegion(goal.num("x"), goal.num("y"), goal_size[0], goal_size[1], *_goal_heading(goal)),
        relocatable=tuple(relocatable),
    )
    validate_scene(scene)
    return scene


def _goal_heading(goal: "_Reader") -> tuple[Optional[float], float]:
    """The goal's ``yaw_deg`` and ``yaw_tolerance_deg`` (default 0) in radians; no ``yaw_deg``:
    any heading (then a tolerance alone is an error: it would silently mean nothing)."""
    if goal.get("yaw_deg") is None:
        if goal.get("yaw_tolerance_deg") is not None:
            raise SceneError("goal.yaw_tolerance_deg", "needs goal.yaw_deg (the heading it is a tolerance of)")
        return None, 0.0
    return math.radians(goal.yaw("yaw_deg")), math.radians(goal.num("yaw_tolerance_deg", 0.0))


def _body(r: "_Reader") -> Body:
    r.only("id", "x", "y", "yaw_deg", "size", "parts")
    pose = Pose2D(r.num("x"), r.num("y"), math.radians(r.yaw("yaw_deg")))
    if r.get("parts") is not None:
        if r.get("size") is not None:
            raise SceneError(f"{r.path}.size", "give either size or parts, not both")
        boxes = []
        for p in r.list("parts"):
            sx, sy = p.only("x", "y", "yaw_deg", "size").pair("size")
            boxes.append(Box(sx, sy, Pose2D(p.num("x", 0.0), p.num("y", 0.0),
                                            math.radians(p.yaw("yaw_deg")))))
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

    def only(self, *known: str) -> "_Reader":
        """This reader, after checking that the mapping has no field but ``known`` (a misspelt
        field, say ``yaw`` for ``yaw_deg``, would otherwise be read as absent: its default)."""
        import difflib
        for key in self.data:
            if key not in known:
                near = difflib.get_close_matches(str(key), known, n=1)
                hint = f"; did you mean '{near[0]}'?" if near else f" (known: {', '.join(known)})"
                raise SceneError(self._field(shown(str(key))), f"unknown field{hint}")
        return self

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

    def yaw(self, key: str) -> float:
        """An angle in degrees (default 0), within +-MAX_YAW_DEG."""
        value = self.data.get(key)
        return 0.0 if value is None else check_yaw(self._field(key), value, MAX_YAW_DEG, "degrees")

    def str(self, key: str) -> str:
        return check_name(self._field(key), self.require(key))

    def part_count(self) -> int:
        """How many boxes this body has (for the size limits, before it is read)."""
        parts = self.data.get("parts")
        return len(parts) if isinstance(parts, list) else 1

    def pair(self, key: str) -> tuple[float, float]:
        value = self.require(key)
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise SceneError(self._field(key), f"must be a list of two numbers (got {shown(repr(value))})")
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
        "goal": _goal_dict(scene.goal),
        "relocatable": list(scene.relocatable),
        "walls": [body(w) for w in scene.walls],
        "objects": [body(o) for o in scene.objects],
    })
    return data


def _goal_dict(goal: GoalRegion) -> dict:
    out: dict[str, Any] = {"x": goal.x, "y": goal.y, "size": [goal.size_x, goal.size_y]}
    if goal.yaw is not None:
        out.update(yaw_deg=math.degrees(goal.yaw), yaw_tolerance_deg=math.degrees(goal.yaw_tolerance))
    return out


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

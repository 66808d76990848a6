"""Local occupancy grids (LOG), computed from the scene geometry rather than rendered.

A LOG is a square window of ``n x n`` cells (``n = round(log_window / log_cell)``) centred on a
point. Each cell is labelled by the point at its centre, with this precedence:

* OCCUPIED (the paper's red): outside the scene bounds, or strictly inside a wall box or a movable
  body's box. ``exclude`` names one body to ignore: the object being relocated when proposing
  placements (it will have moved away); nothing when scoring a configuration (an object still on
  its original spot must keep that spot red, or moving it would not raise the score).
* BLUE: free, and within ``sweep_radius`` of the subset's removal path (the path found with the
  subset removed: the corridor the agent, or the goal object, sweeps), or inside the original
  footprint of one of the subset's objects, or within the agent radius of the agent's start.
* FREE (the paper's green): everything else.

No inflation is applied when labelling: a body of area A then marks about A / cell^2 cells, so
counts measure area without a bias against cluttered windows. Placements do not rely on the grid
for safety: every candidate is checked with the object's whole footprint (inflated by the
clearance) against walls, other bodies and the bounds.

Configuration score S_x = (green + 2 * blue) / (n * n): the fraction of the window's cells, blue
counted double; 1 for an all-green window, 2 for all blue. Being a fraction it does not depend on
the cell size, and on the authors' 30 x 30 window it matches their per-cell weights (0.0022 and
0.0044, i.e. about 2/900 and 4/900) up to a constant factor of about 2.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np

from ...geometry import BoxTuple
from ...options import PlannerOptions
from ...scene import Body, Pose2D, Scene

FREE, OCCUPIED, BLUE = 0, 1, 2


# ----------------------------------------------------------------------------- vectorised geometry

def points_in_box(points: np.ndarray, box: BoxTuple) -> np.ndarray:
    """Boolean mask of points strictly inside an oriented box."""
    cx, cy, yaw, sx, sy = box
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return (np.abs(lx) < sx / 2.0) & (np.abs(ly) < sy / 2.0)


def points_near_polyline(points: np.ndarray, path: np.ndarray, radius: float) -> np.ndarray:
    """Boolean mask of points within ``radius`` (inclusive) of a polyline (or a single point)."""
    path = np.asarray(path, dtype=float)[:, :2]
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1) <= radius
    near = np.zeros(len(points), dtype=bool)
    r2 = radius * radius
    for p, q in zip(path[:-1], path[1:]):
        d = q - p
        dd = float(d @ d)
        t = np.zeros(len(points)) if dd == 0.0 else np.clip((points - p) @ d / dd, 0.0, 1.0)
        foot = p + t[:, None] * d
        near |= ((points - foot) ** 2).sum(axis=1) <= r2
    return near


def _half_extent(yaw: float, sx: float, sy: float, axis: np.ndarray) -> float:
    """Half-width of a box's projection onto a unit axis."""
    return (sx / 2.0) * abs(math.cos(yaw) * axis[0] + math.sin(yaw) * axis[1]) + \
           (sy / 2.0) * abs(-math.sin(yaw) * axis[0] + math.cos(yaw) * axis[1])


def translated_box_overlaps(centres: np.ndarray, yaw: float, sx: float, sy: float,
                            other: BoxTuple, tolerance: float = 1e-9) -> np.ndarray:
    """For a box of fixed heading and size at each of ``centres``: does it overlap ``other``?

    Separating-axis test on the four box axes, vectorised over the centres; touching boxes
    (overlap below ``tolerance``) do not count, as in ``geometry.boxes_overlap``.
    """
    ox, oy, oyaw, osx, osy = other
    overlap = np.ones(len(centres), dtype=bool)
    for ang in (yaw, yaw + math.pi / 2, oyaw, oyaw + math.pi / 2):
        axis = np.array([math.cos(ang), math.sin(ang)])
        reach = _half_extent(yaw, sx, sy, axis) + _half_extent(oyaw, osx, osy, axis)
        gap = np.abs(centres @ axis - (ox * axis[0] + oy * axis[1]))
        overlap &= gap < reach - tolerance
    return overlap


# ----------------------------------------------------------------------------- grids

@dataclasses.dataclass(frozen=True)
class GridWindow:
    """The cells of one LOG window.

    centre: the window's centre (x, y).
    cell: cell side, m.
    n: cells per side; the window's side is ``n * cell``.
    points: ``(n * n, 2)`` cell centres, row-major with rows along y (index ``iy * n + ix``).
    """

    centre: tuple[float, float]
    cell: float
    n: int
    points: np.ndarray

    @classmethod
    def around(cls, centre: tuple[float, float], side: float, cell: float) -> "GridWindow":
        n = max(1, int(round(side / cell)))
        offsets = (np.arange(n) + 0.5) * cell - n * cell / 2.0
        gx, gy = np.meshgrid(centre[0] + offsets, centre[1] + offsets)  # rows along y
        return cls((float(centre[0]), float(centre[1])), float(cell), n,
                   np.column_stack([gx.ravel(), gy.ravel()]))


@dataclasses.dataclass(frozen=True)
class BlueRegion:
    """What a subset's LOGs paint blue; fixed for the whole tree (built from the root scene).

    path: the subset's removal path, ``(N, 2)``.
    sweep_radius: half-width of the corridor the path sweeps (the agent radius for a pick path;
        the goal object's radius when the blocked path is the object's).
    footprints: the original world boxes of the subset's objects.
    agent_start: the agent's position in the root scene.
    agent_radius: the agent's radius.
    """

    path: np.ndarray
    sweep_radius: float
    footprints: tuple[BoxTuple, ...]
    agent_start: tuple[float, float]
    agent_radius: float

    @classmethod
    def for_subset(cls, root: Scene, objects: Sequence[str], path: np.ndarray,
                   sweep_radius: Optional[float] = None) -> "BlueRegion":
        boxes = tuple(b for oid in objects for b in root.object(oid).world_boxes())
        radius = root.agent.radius if sweep_radius is None else float(sweep_radius)
        return cls(np.asarray(path, dtype=float)[:, :2], radius, boxes,
                   (root.agent.pose.x, root.agent.pose.y), root.agent.radius)

    def mask(self, points: np.ndarray) -> np.ndarray:
        blue = points_near_polyline(points, self.path, self.sweep_radius)
        blue |= np.linalg.norm(points - np.asarray(self.agent_start), axis=1) <= self.agent_radius
        for box in self.footprints:
            blue |= points_in_box(points, box)
        return blue


@dataclasses.dataclass(frozen=True)
class LocalGrid:
    """A labelled LOG.

    window: its cells.
    labels: ``(n, n)`` array of FREE / OCCUPIED / BLUE, indexed ``[iy, ix]``.
    """

    window: GridWindow
    labels: np.ndarray

    @property
    def counts(self) -> dict[str, int]:
        return {"free": int((self.labels == FREE).sum()),
                "occupied": int((self.labels == OCCUPIED).sum()),
                "blue": int((self.labels == BLUE).sum())}

    def score(self) -> float:
        """S_x of this window: (green + 2 * blue) / cells."""
        c = self.counts
        return (c["free"] + 2.0 * c["blue"]) / self.labels.size


def static_occupancy(scene: Scene, points: np.ndarray) -> np.ndarray:
    """Points outside the bounds or inside a wall (what no relocation can change)."""
    b = scene.bounds
    occ = ~((points[:, 0] >= b.x_min) & (points[:, 0] <= b.x_max)
            & (points[:, 1] >= b.y_min) & (points[:, 1] <= b.y_max))
    for wall in scene.walls:
        for box in wall.world_boxes():
            occ |= points_in_box(points, box)
    return occ


def movable_occupancy(scene: Scene, points: np.ndarray, exclude: Optional[str] = None) -> np.ndarray:
    """Points inside a movable body other than ``exclude``."""
    occ = np.zeros(len(points), dtype=bool)
    for body in scene.objects:
        if body.id != exclude:
            for box in body.world_boxes():
                occ |= points_in_box(points, box)
    return occ


def label_cells(occupied: np.ndarray, blue: np.ndarray, n: int) -> np.ndarray:
    labels = np.full(occupied.shape, FREE, dtype=np.int8)
    labels[blue] = BLUE
    labels[occupied] = OCCUPIED  # occupied wins: an object on the path hides it
    return labels.reshape(n, n)


def build_log(scene: Scene, window: GridWindow, blue: Optional[BlueRegion] = None,
              exclude: Optional[str] = None) -> LocalGrid:
    """Label the cells of ``window`` in ``scene`` (see module docstring)."""
    pts = window.points
    occupied = static_occupancy(scene, pts) | movable_occupancy(scene, pts, exclude)
    bl = blue.mask(pts) if blue is not None else np.zeros(len(pts), dtype=bool)
    return LocalGrid(window, label_cells(occupied, bl, window.n))


class ConfigurationScorer:
    """S_x of search configurations for one subset: the mean of its objects' window scores.

    Each object's window is centred on its ORIGINAL position (in the root scene). The parts that
    never change within a tree (walls, bounds, blue cells) are computed once here; scoring a
    configuration only re-tests the movable bodies.
    """

    def __init__(self, root: Scene, objects: Sequence[str], blue: BlueRegion,
                 options: PlannerOptions):
        self.objects = tuple(objects)
        self.windows: list[GridWindow] = []
        self._static: list[np.ndarray] = []
        self._blue: list[np.ndarray] = []
        for oid in self.objects:
            pose = root.object(oid).pose
            w = GridWindow.around((pose.x, pose.y), options.log_window, options.log_cell)
            self.windows.append(w)
            self._static.append(static_occupancy(root, w.points))
            self._blue.append(blue.mask(w.points))

    def grids(self, scene: Scene) -> list[LocalGrid]:
        return [LocalGrid(w, label_cells(st | movable_occupancy(scene, w.points), bl, w.n))
                for w, st, bl in zip(self.windows, self._static, self._blue)]

    def score(self, scene: Scene) -> float:
        return float(np.mean([g.score() for g in self.grids(scene)]))


# ----------------------------------------------------------------------------- placements

def placement_mask(scene: Scene, body: Body, points: np.ndarray, clearance: float) -> np.ndarray:
    """For each point: would ``body``, moved there with its heading kept, be collision free?

    Collision free = every box of the body, grown by ``clearance`` on each side, overlaps no
    wall and no other movable body, and lies inside the bounds shrunk by ``clearance``.
    """
    ok = np.ones(len(points), dtype=bool)
    b = scene.bounds
    yaw0 = body.pose.yaw
    c, s = math.cos(yaw0), math.sin(yaw0)
    others = [box for wall in scene.walls for box in wall.world_boxes()]
    others += [box for o in scene.objects if o.id != body.id for box in o.world_boxes()]
    for part in body.boxes:
        # The part's centre relative to the body origin, in the world frame.
        off = np.array([c * part.offset.x - s * part.offset.y, s * part.offset.x + c * part.offset.y])
        centres = points + off
        yaw = yaw0 + part.offset.yaw
        sx, sy = part.size_x + 2 * clearance, part.size_y + 2 * clearance
        hx = _half_extent(yaw, sx, sy, np.array([1.0, 0.0]))
        hy = _half_extent(yaw, sx, sy, np.array([0.0, 1.0]))
        ok &= ((centres[:, 0] - hx >= b.x_min - 1e-9) & (centres[:, 0] + hx <= b.x_max + 1e-9)
               & (centres[:, 1] - hy >= b.y_min - 1e-9) & (centres[:, 1] + hy <= b.y_max + 1e-9))
        for other in others:
            ok &= ~translated_box_overlaps(centres, yaw, sx, sy, other)
    return ok


def placement_candidates(scene: Scene, object_id: str, blue: Optional[BlueRegion],
                         options: PlannerOptions, clearance: Optional[float] = None) -> np.ndarray:
    """Every green cell of the LOG around the object's CURRENT position where it fits whole
    (else the cells' edge midpoints and corners, see below).

    Row-major cell order (deterministic); ``clearance`` defaults to ``options.opt_margin``.
    """
    body = scene.object(object_id)
    window = GridWindow.around((body.pose.x, body.pose.y), options.log_window, options.log_cell)
    grid = build_log(scene, window, blue, exclude=object_id)
    green = window.points[grid.labels.ravel() == FREE]
    margin = options.opt_margin if clearance is None else clearance
    fits = placement_mask(scene, body, green, margin)
    if fits.any() or not len(green):
        return green[fits]
    # None fits at the cell centres: in a grid maze whose corridors are a little wider than its
    # boxes, the centres (half a cell off the object's own position) miss every corridor's
    # centre line. Each green cell then offers the first of its edge midpoints and corners
    # where the object fits.
    h = 0.5 * window.cell
    points = green.copy()
    for shift in ((h, 0.0), (-h, 0.0), (0.0, h), (0.0, -h), (h, h), (-h, h), (h, -h), (-h, -h)):
        new = ~fits & placement_mask(scene, body, green + shift, margin)
        points[new] = green[new] + shift
        fits |= new
    return points[fits]


def sample_placements(scene: Scene, object_id: str, blue: Optional[BlueRegion],
                      options: PlannerOptions, rng: np.random.Generator,
                      clearance: Optional[float] = None) -> np.ndarray:
    """``options.placement_samples`` candidates drawn without replacement, ``(k, 2)``."""
    cands = placement_candidates(scene, object_id, blue, options, clearance)
    k = min(options.placement_samples, len(cands))
    if k == 0:
        return cands[:0]
    return cands[rng.choice(len(cands), size=k, replace=False)]


def placed_pose(body: Body, xy: Sequence[float]) -> Pose2D:
    """The pose a placement point stands for: the body origin at ``xy``, heading kept."""
    return Pose2D(float(xy[0]), float(xy[1]), body.pose.yaw)

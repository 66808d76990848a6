"""Phase II wired to the planner: obstacle removal (``remove_obstacles``, a ``phases.ObstacleRemoval``).

When phase I reports that the agent cannot reach the goal object (``Outcome.AGENT_BLOCKED``) or that the
object has no path to the goal (``Outcome.OBJECT_BLOCKED``), the planner calls this function. It runs the
forest search of ``search.forest`` with three callables built here on phase I's machinery, and
returns the winning node's relocations as executed pick-and-places:

* ``path_exists(scene)``: the blocked path. AGENT_BLOCKED: the agent disc from where it is to a
  usable contact of the goal object. OBJECT_BLOCKED: the goal object treated as the agent (the
  agent removed, the object inflated to the agent's size when smaller, as phase I does) from where
  it is to the goal, and the agent still able to reach the object (otherwise the relocations would
  only trade one blockage for the other). The returned path is the whole task route (pick path,
  then the object's path when it exists), so the LOG's blue cells cover both.
* ``reachable(scene, object_id)``: some contact of the object that is clear of everything else is
  connected to the agent.
* ``relocate(scene, object_id, target, rng)``: a real pick-and-place. A contact on the object's
  grown boundary (clear of walls and other bodies, connected to the agent), then one carry solved
  by phase I's segment optimizer with the grasp offset fixed and ``positionDiff`` SOFT
  (``options.position_weight``): the object may end near a LOG placement that cannot be reached
  exactly. Its warm start (``warm_starts``) is the straight line when the rigid agent+object pair clears it, else a
  path of that pair on a grid (to the target, or to the reachable point nearest to it and off the
  task route). The object must end collision free, inside the bounds, at least ``phase2.min_move`` from
  where it was, and not where it alone would cut the goal object's carry route. A composite body
  (Lock's obj1) is one footprint of all its boxes and moves as one rigid body.

The path and reachability questions are answered on free-space grids (``freegrid``) rather than
by a Bi-RRT: a failed Bi-RRT costs its whole time limit, and the search asks hundreds of them. A
grid "yes" is a real path keeping phase I's RRT clearance. The agent's approach to each contact is
planned with the Bi-RRT only for the relocations of the winning node (it never changes where an
object ends, so the search does not need it), with the grid path as the fallback.

Node score: the forest implements the paper's eq. 2 and the authors' code's variant;
``options.reference_node_score`` picks one and defaults to the authors' variant. Eq. 2 scores a
node by its own visit count only, so a tree that keeps producing fresh children (V = 1) outranks
the roots of every other tree forever: on Wall Hard the {obj3, obj4} tree kept moving obj3 about
for all 50 expansions and {obj1, obj2} (the subset that works) was never expanded; on Lock
the {obj1, obj2, obj3} tree, once planted, was never expanded. The authors' per-tree weight, multiplied by gamma
at each expansion of the tree, hands the turn to the other trees. Measured with
``benchmarks/obstacle_tasks.py --runs 5`` (seeds 0-4): eq. 2 solved Wall Hard 0/5 and Lock 0/5,
the reference variant 5/5 and 5/5 (10/10 each with ``segman bench --runs 10``), with the same
times and counts on the other five tasks.

Where this follows the authors' code rather than the paper: the node score (above); the
termination test is only the blocked path of the kind phase I reported (plus the agent's reach
for OBJECT_BLOCKED, a deliberate addition); the object path inflates a small object to the
agent's size; placements are soft. Choices of this module beyond both: relocations ending where
another relocation of the same tree from the same configuration ended (within ``phase2.same_place``),
or returning to a configuration on the way to the current one, are dropped; a node whose
expansion produced no child is not selected again.

Feedback: after every expansion ``ctx.progress`` receives a ``SearchProgress`` (phase
"obstacle_removal", nodes expanded, best score, elapsed) and ``ctx.stats.search_nodes_expanded``
is kept current. Cancellation and the deadline are polled before every callable and inside
every Bi-RRT retry loop (each call capped at ``phase2.approach_rrt_limit``).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Optional, Sequence

import numpy as np

from .. import geometry
from ..caches import BoundedCache, array_bytes
from ..context import ProgressInfo, RunContext
from ..errors import NoSolutionError
from ..geometry import ClearanceField, Footprint
from ..motion import optimizer, rrt
from ..phase1 import contact_ring, segment_optimizer
from ..phase1.phase_one import LIFT_TURNS
from ..phases import BLOCKED, Outcome, RelocationSegment
from ..scene import Pose2D, Scene
from .candidates import near_path_obstacles
from .freegrid import CELL as GRID_CELL
from .freegrid import FreeGrid
from .search import forest
from .search.occupancy import placement_mask
from .search.subsets import without_objects
from .warm_starts import CarryWarmStarts

PHASE = forest.PHASE


@dataclasses.dataclass(frozen=True)
class SearchProgress(ProgressInfo):
    """Phase I's progress record plus the search's own figures (extra fields are ignored by
    consumers that know only ``ProgressInfo``)."""

    best_score: float = 0.0
    search_elapsed: float = 0.0


@dataclasses.dataclass
class _Reach:
    """Where the agent can go in one configuration.

    grid: agent free space (every object an obstacle). head: the agent's own position, then, if it
    is touching something, the backed-off point its grid node is reached from. node: that node
    (None: the agent cannot move at all).
    """

    grid: FreeGrid
    head: np.ndarray
    node: Optional[tuple[int, int]]

    @property
    def label(self) -> int:
        return 0 if self.node is None else int(self.grid.labels[self.node])


@dataclasses.dataclass
class _Contacts:
    """Usable grasps of one object in one configuration (agent clear of everything else, a
    straight approach along the surface normal from ``outside``, ``outside`` connected to the
    agent). deltas: object minus agent; contacts: agent positions; outside: backed-off points."""

    opt: optimizer.SegmentOptimizer
    deltas: np.ndarray
    contacts: np.ndarray
    outside: np.ndarray


@dataclasses.dataclass(frozen=True)
class PendingRelocation:
    """One relocation found by the search; its approach is planned when it is executed.

    before: the configuration it starts from (agent where the previous step left it).
    delta: grasp offset (object minus agent); contact / outside: agent grasp point and the
    backed-off point its approach arrives from; carry: the optimizer's agent path from the contact.
    """

    object_id: str
    before: Scene
    delta: tuple[float, float]
    contact: tuple[float, float]
    outside: tuple[float, float]
    carry: np.ndarray
    pick_pose: Pose2D
    place_pose: Pose2D


class RemovalProblem:
    """The phase I side of one obstacle-removal search: the three callables and the execution of
    the winning relocations. ``scene`` is where phase I got stuck, ``kind`` what it reported."""

    def __init__(self, ctx: RunContext, scene: Scene, kind: Outcome, candidate_limit: Optional[int] = None):
        if kind not in BLOCKED:
            raise ValueError(f"unknown blocked kind {kind!r}")
        self.ctx = ctx
        self.opts = ctx.options
        self.tuning = ctx.options.phase2
        self.scene = scene
        self.kind = kind
        self.goal = scene.goal_object
        r = scene.agent.radius
        self.agent_fp = Footprint.disc(r)
        self.clearance = self.opts.path_margin
        self.margin = optimizer.clear_margin(self.opts)
        # Backing off a contact this far puts the nearest grid node clear of the object too.
        self.backoff = self.clearance + 2.0 * GRID_CELL
        size = self.opts.caches.search_entries   # per-search caches, keyed by configuration
        budget = self.opts.caches.search_grid_bytes
        self._reach = BoundedCache(size, budget, array_bytes)
        self._contacts = BoundedCache(size)
        self._object_grids = BoundedCache(size, budget, array_bytes)
        self._room = BoundedCache(size)
        self._warm_starts = CarryWarmStarts(self.opts)
        self._bare: Optional[Scene] = None   # the scene without the search's movable obstacles
        self._bare_room = False
        self._ends: dict[tuple[int, Scene, str], list[np.ndarray]] = {}
        self._parent: dict[Scene, Scene] = {}   # configuration -> the one it was made from
        # The obstacles the search may move (all, unless there are more than
        # phase2.candidate_limit: then those nearest the blocked path, ``candidates``).
        self.candidates: Optional[tuple[str, ...]] = None
        t = self.tuning
        self.grid_args: dict = {"seed_margin": t.grid_seed_margin, "seed_reach": t.grid_seed_reach,
                                "band": (t.band_min_nodes, t.band_block, t.band_width)}
        self.candidate_limit = t.candidate_limit if candidate_limit is None else candidate_limit
        if len(scene.relocatable) > self.candidate_limit:
            self.candidates = self._near_path_candidates()
            self.grid_args.update(seed_ids=self.candidates, max_margin=t.grid_max_margin,
                                  band_area=t.hall_band_min_area)
        self._warm_starts.grid_args = self.grid_args
        self._warm_starts.search_cell = GRID_CELL
        # The grids' cell: the coarse one, unless the blocked path does not exist on it even with
        # every movable obstacle taken away (a door or corridor a little wider than the agent,
        # whose centre line falls between the coarse nodes): then no subset could clear it there,
        # and the whole search runs on the finer cell.
        # Likewise when the agent reaches none of the obstacles on the coarse cell (it stands in
        # a corridor whose play is less than the coarse grid's threshold, path_margin + a cell).
        self.cell = GRID_CELL
        bare = without_objects(scene, scene.relocatable)
        self.clears = True   # whether taking every movable obstacle away clears the path
        if not self.route_exists(bare):
            self._refine_cell()
            self.clears = self.route_exists(bare)
        elif not self.reaches_any(scene):
            self._refine_cell()

    def _refine_cell(self) -> None:
        """Run the whole search on the fine cell (and forget what the coarse one cached)."""
        size, budget = self.opts.caches.search_entries, self.opts.caches.search_grid_bytes
        self.cell = self.tuning.fine_grid_cell
        self._warm_starts.fine_pairs = True
        self._reach = BoundedCache(size, budget, array_bytes)
        self._contacts = BoundedCache(size)
        self._object_grids = BoundedCache(size, budget, array_bytes)

    @property
    def allowed(self) -> Sequence[str]:
        """The obstacles the search may move."""
        return self.candidates if self.candidates is not None else self.scene.relocatable

    def reaches_any(self, scene: Scene) -> bool:
        """Whether the agent has a contact on any obstacle the search may move."""
        return any(self.reachable(scene, oid) for oid in self.allowed)

    def _near_path_candidates(self) -> tuple[str, ...]:
        scene = self.scene
        body = scene.object(self.goal)
        o = (body.pose.x, body.pose.y)
        if self.kind == Outcome.AGENT_BLOCKED:
            start, goal, radius = (scene.agent.pose.x, scene.agent.pose.y), o, scene.agent.radius
        else:
            x0, x1, y0, y1 = rrt.object_footprint(scene, self.goal, True).extents()
            start, goal = o, (scene.goal.x, scene.goal.y)
            radius = max(scene.agent.radius, min(-x0, x1, -y0, y1))
        ordered, _, _ = near_path_obstacles(scene, start, goal, radius, self.tuning.coarse_cell,
                                            scene.relocatable, ignore=(self.goal,),
                                            margin=self.tuning.walk_margin)
        return tuple(ordered[:self.candidate_limit])


    # ------------------------------------------------------------------ sweep of the blocked path
    @property
    def sweep_radius(self) -> float:
        """Half-width of the corridor the task route sweeps (for the LOG's blue cells): the goal
        object treated as the agent (or the agent, if larger) plus the agent's radius, since the
        object travels with the agent beside it; an obstacle parked closer narrows the carry."""
        x0, x1, y0, y1 = rrt.object_footprint(self.scene, self.goal, True).extents()
        r = self.scene.agent.radius
        return max(r, -x0, x1, -y0, y1) + r

    # ------------------------------------------------------------------ agent reach
    def reach(self, scene: Scene) -> _Reach:
        return self._reach.get_or_make(scene, lambda: self._make_reach(scene))

    def _make_reach(self, scene: Scene) -> _Reach:
        boxes = scene.object_boxes()
        grid = FreeGrid.for_clearance(scene, self.agent_fp, boxes, self.clearance, cell=self.cell,
                                      caches=self.ctx.caches, **self.grid_args)
        p = np.array([scene.agent.pose.x, scene.agent.pose.y])
        field = ClearanceField.build(self.agent_fp, scene.wall_boxes() + boxes, scene.bounds)
        here = field.clearance(*p)
        if here >= self.clearance + grid.cell:
            node = grid.free_node_near(p, 1)
            if node is not None and grid.segment_free(p, grid.point(*node)[0]):
                return _Reach(grid, p[None, :], node)
        # Touching something (after a release): step out along the clearance gradient first.
        g = geometry.central_difference(lambda q: np.array([field.clearance(x, y) for x, y in q]), p, 1e-5)[0]
        n = float(np.hypot(*g))
        if n > 0:
            q = p + self.backoff * g / n
            node = grid.free_node_near(q, 1)
            if node is not None:
                pts = np.vstack([geometry.densify(np.array([p, q]), 0.002), grid.point(*node)])
                if field.clearance_batch(pts).min() >= min(here, self.clearance) - 1e-6:
                    return _Reach(grid, np.array([p, q]), node)
        # In a passage little wider than the agent, clear by less than a cell (and with no
        # clearance gradient across its centre line): the nearest free node, if the straight
        # step to it keeps the clearance exactly.
        node = grid.free_node_near(p, 1)
        if node is not None:
            step = geometry.densify(np.array([p, grid.point(*node)[0]]), 0.002)
            if field.clearance_batch(step).min() >= min(here, self.clearance) - 1e-6:
                return _Reach(grid, p[None, :], node)
        return _Reach(grid, p[None, :], None)

    # ------------------------------------------------------------------ contacts
    def contacts(self, scene: Scene, object_id: str) -> _Contacts:
        return self._contacts.get_or_make((scene, object_id), lambda: self._make_contacts(scene, object_id))

    def _make_contacts(self, scene: Scene, object_id: str) -> _Contacts:
        body = scene.object(object_id)
        o = np.array([body.pose.x, body.pose.y])
        opt = segment_optimizer(scene, object_id, self.ctx)
        ring = contact_ring(scene, object_id, self.opts.phase1.contact_spacing)
        needed = self.ctx.needed_contacts
        if object_id == self.goal and self.kind == Outcome.AGENT_BLOCKED and needed is not None and len(needed):
            # Phase I named the contacts its carry needs: only those end the search.
            near = np.hypot(*(ring[:, None, :] - needed[None, :, :]).transpose(2, 0, 1)).min(axis=1)
            ring = ring[near <= 0.5 * self.opts.phase1.contact_spacing]
        normals = geometry.outward_normals(body.world_boxes(), o - ring)
        # A hair off the surface: fcl's signed distance (the plan checker's) is unreliable for
        # exactly touching shapes and can report deep penetration there.
        ring = ring - self.tuning.contact_gap * normals
        contacts = o - ring
        ok = opt.agent_field.clearance_batch(contacts) >= self.margin
        outside = contacts + self.backoff * normals
        # The last straight piece of the approach, outside -> contact, must touch nothing else.
        f = np.linspace(0.0, 1.0, 5)
        piece = (contacts[:, None, :] + f[None, :, None] * (outside - contacts)[:, None, :]).reshape(-1, 2)
        ok &= opt.agent_field.clearance_batch(piece).reshape(len(contacts), -1).min(axis=1) >= 0.0
        reach = self.reach(scene)
        if reach.label:
            ok &= reach.grid.labels_at(outside) == reach.label
        else:
            ok[:] = False
        return _Contacts(opt, ring[ok], contacts[ok], outside[ok])

    # ------------------------------------------------------------------ the callables
    def reachable(self, scene: Scene, object_id: str) -> bool:
        self.ctx.check()
        return len(self.contacts(scene, object_id).deltas) > 0

    def path_exists(self, scene: Scene) -> Optional[np.ndarray]:
        """The agent's path to the goal object followed by the object's path to the goal.

        The blocked part must exist (and, for OBJECT_BLOCKED, the pick too); the other part is
        appended when it exists, so that the LOG paints the whole task route blue: a relocated
        obstacle is then neither placed on nor scored well over the route the goal object will
        take next (on PCG 1 Hard, obj1 left in the middle corridor forced the goal object round
        the outside in many short segments).
        """
        self.ctx.check()
        if self.kind == Outcome.AGENT_BLOCKED:
            pick = self._pick_path(scene)
            if pick is None:
                return None
            carry = self._object_path(scene)
            return pick if carry is None else np.vstack([pick, carry])
        carry = self._object_path(scene)  # the cheap grid test first: it fails most often
        pick = None if carry is None else self._pick_path(scene)
        return None if pick is None else np.vstack([pick, carry])

    def route_exists(self, scene: Scene) -> bool:
        """Whether ``path_exists`` would find the path, from the grids' components alone (no
        shortest path: the choice of the problem's cell only asks yes or no)."""
        self.ctx.check()
        if self.kind != Outcome.AGENT_BLOCKED and self._object_route(scene)[0] is None:
            return False
        return len(self.contacts(scene, self.goal).deltas) > 0   # contacts keep the agent's component

    def _pick_path(self, scene: Scene) -> Optional[np.ndarray]:
        c = self.contacts(scene, self.goal)
        if not len(c.deltas):
            return None
        reach = self.reach(scene)
        grid = reach.grid
        nodes = [tuple(int(v) for v in ij) for ij in zip(*grid.index(c.outside))]
        found = grid.path(reach.node, nodes)
        if found is None:  # pragma: no cover - contacts are filtered by the same labels
            return None
        pts, k = found
        return np.vstack([reach.head, grid.shortcut(pts), c.outside[k], c.contacts[k]])

    def _object_grid(self, scene: Scene, inflate: bool, cell: Optional[float] = None) -> FreeGrid:
        """The goal object's free grid (``cell``: the problem's own grid cell unless given)."""
        cell = self.cell if cell is None else cell

        def make():
            fp = rrt.object_footprint(scene, self.goal, inflate)
            others = scene.object_boxes(excluding=(self.goal,))
            return FreeGrid.for_clearance(scene, fp, others, self.clearance, cell=cell,
                                          caches=self.ctx.caches, **self.grid_args)
        return self._object_grids.get_or_make((scene, inflate, cell), make)

    def _object_path(self, scene: Scene) -> Optional[np.ndarray]:
        grid, s, t, end = self._object_route(scene)
        if grid is None:
            return None
        o = np.array([scene.object(self.goal).pose.x, scene.object(self.goal).pose.y])
        found = grid.path(s, [t])
        if found is None:  # pragma: no cover - same component
            return None
        return np.vstack([o, grid.shortcut(found[0]), end])

    def _object_route(self, scene: Scene):
        """The goal object's grid, start node, end node and end point of its path to the goal
        (the nodes in one component), or Nones."""
        body = scene.object(self.goal)
        o = np.array([body.pose.x, body.pose.y])
        g = np.array([scene.goal.x, scene.goal.y])
        coarse = self.tuning.coarse_test_cell
        if self.candidates is not None and coarse > self.cell:
            # Many obstacles (a hall): a coarse grid first. Its "yes" is a real path too (its
            # threshold grows with its cell), at a fraction of the nodes; its "no" is checked
            # on the fine grid.
            grid = self._object_grid(scene, True, coarse)
            s, t = grid.free_node_near(o, 1), grid.free_node_near(g, 1)
            if s is not None and t is not None and grid.labels[s] == grid.labels[t]:
                return grid, s, t, g
        for inflate in (True, False):
            grid = self._object_grid(scene, inflate)
            s, t = grid.free_node_near(o, 2), grid.free_node_near(g, 2)
            if s is not None and t is not None:
                break
        if s is None:
            return None, None, None, None
        end = g
        if t is None or grid.labels[s] != grid.labels[t]:
            t = self._goal_node(grid, scene, g, grid.labels[s])
            if t is None:
                return None, None, None, None
            end = grid.point(*t)[0]
        return grid, s, t, end

    @staticmethod
    def _goal_node(grid: FreeGrid, scene: Scene, g: np.ndarray, label: int) -> Optional[tuple[int, int]]:
        """When no node of component ``label`` lies by the goal region's centre: the free node
        of that component inside the region nearest to the centre (a region against a wall,
        whose centre the object cannot stand on: phase I aims at the rest of the region then
        too), or None."""
        r = scene.goal
        lo = grid.index(np.array([[r.x - 0.5 * r.size_x, r.y - 0.5 * r.size_y]]))
        hi = grid.index(np.array([[r.x + 0.5 * r.size_x, r.y + 0.5 * r.size_y]]))
        nx, ny = grid.shape
        i0, j0 = max(0, int(lo[0][0])), max(0, int(lo[1][0]))
        i1, j1 = min(nx - 1, int(hi[0][0])), min(ny - 1, int(hi[1][0]))
        if i0 > i1 or j0 > j1:
            return None
        ii, jj = np.nonzero(grid.labels[i0:i1 + 1, j0:j1 + 1] == label)
        if not len(ii):
            return None
        ii, jj = ii + i0, jj + j0
        pts = grid.point(ii, jj)
        inside = np.array([r.contains(float(x), float(y)) for x, y in pts])
        if not inside.any():
            return None
        d = np.hypot(pts[:, 0] - g[0], pts[:, 1] - g[1])
        d[~inside] = np.inf
        k = int(np.argmin(d))
        return int(ii[k]), int(jj[k])

    def relocate(self, scene: Scene, object_id: str, target, rng: np.random.Generator,
                 tree: int = -1, blue=None):
        """``callbacks.Relocate``, for a node of tree ``tree`` (relocations are de-duplicated per
        tree) whose LOG blue region is ``blue`` (soft ends keep off it when they can)."""
        self.ctx.check()
        c = self.contacts(scene, object_id)
        if not len(c.deltas):
            return None
        body = scene.object(object_id)
        o = np.array([body.pose.x, body.pose.y])
        tgt = np.asarray(target, dtype=float)
        opt = c.opt
        earlier = tuple(self._ends.get((tree, scene, object_id), ()))
        touching = self._touching(opt, o)
        for k, path in self._warm_starts.for_target(scene, object_id, c, o, tgt, earlier, blue):
            self.ctx.check()
            lift = None if touching is None else self._lift(opt, o, c.contacts[k], touching)
            if touching is not None and lift is None:
                continue
            start, grasp = (o, c.contacts[k]) if lift is None else (o + lift[-1], c.contacts[k] + lift[-1])
            if lift is not None:
                path = np.vstack([start, path[1:]]) if len(path) > 1 else np.array([start, start])
            res = opt.solve(grasp, start, path, delta_guess=c.deltas[k], fix_delta=True,
                            soft_weight=self.opts.position_weight)
            self.ctx.record_opt(res)
            if not res.success:
                continue
            if lift is not None:   # the carry starts with the straight lift from the contact
                res = dataclasses.replace(res, agent=np.vstack([c.contacts[k] + lift[:-1], res.agent]),
                                          obj=np.vstack([o + lift[:-1], res.obj]))
            end = res.obj[-1]
            if float(np.hypot(*(end - o))) < self.tuning.min_move:
                continue
            if not placement_mask(scene, body, end[None, :], 0.0)[0]:
                continue  # the optimizer tolerates a hair of penetration; a placement may not
            ends = self._ends.setdefault((tree, scene, object_id), [])
            if any(float(np.hypot(*(end - e))) < self.tuning.same_place for e in ends):
                return None  # another contact would end there too
            ends.append(end)
            place = Pose2D(float(end[0]), float(end[1]), body.pose.yaw)
            new = scene.with_object_pose(object_id, place).with_agent_pose(
                Pose2D(float(res.agent[-1, 0]), float(res.agent[-1, 1])))
            if self._undoes(scene, new) or self._narrows_route(object_id, place):
                return None
            self._parent[new] = scene
            pending = PendingRelocation(object_id, scene, tuple(map(float, c.deltas[k])),
                                        tuple(map(float, c.contacts[k])), tuple(map(float, c.outside[k])),
                                        np.array(res.agent, dtype=float), body.pose, place)
            return new, pending
        return None

    def _touching(self, opt: optimizer.SegmentOptimizer, o: np.ndarray) -> Optional[float]:
        """The object's clearance when it rests closer to something than the optimizer's margin
        (which every carry keeps from its first state on, so none could start), else None."""
        here = float(opt.object_field.clearance_batch(o[None, :])[0])
        if here >= self.margin or here < -0.5 * self.opts.check_tolerance:
            return None
        return here

    def _lift(self, opt: optimizer.SegmentOptimizer, o: np.ndarray, contact: np.ndarray,
              here: float) -> Optional[np.ndarray]:
        """A straight lift of a touching obstacle off what it touches, as phase I lifts the goal
        object: ``phase1.lift_extra`` beyond the margin, in the clearest of ``LIFT_TURNS``
        directions whose line keeps the object no deeper than it starts and the agent (grasping
        at ``contact``) clear by the optimizer's margin. The offsets along the line, ``(n, 2)``
        from zero (None: no direction is clear)."""
        dist = self.margin - here + self.opts.phase1.lift_extra
        turns = np.linspace(0.0, 2 * math.pi, LIFT_TURNS, endpoint=False)
        dirs = np.column_stack([np.cos(turns), np.sin(turns)])
        clear = opt.object_field.clearance_batch(o + dist * dirs)
        step = self.opts.optimizer.straight_check_step
        offsets = np.linspace(0.0, 1.0, max(2, int(math.ceil(dist / step)) + 1))[:, None]
        for j in np.argsort(-clear, kind="stable"):
            if clear[j] < self.margin:
                break
            line = offsets * (dist * dirs[j])
            if opt.object_field.clearance_batch(o + line).min() < min(here, 0.0) - 0.5 * step:
                continue
            if opt.agent_field.clearance_batch(contact + line).min() - 0.5 * step < self.margin:
                continue
            return line
        return None

    def _narrows_route(self, object_id: str, place: Pose2D) -> bool:
        """Whether ``object_id`` at ``place`` would by itself cut the goal object's carry route.

        The route is judged with every movable obstacle of the search taken away except this one:
        the goal object, with the agent beside it, must keep room from where it is now to the
        goal, if it has room with all of them away. Otherwise an obstacle parked beside the route
        leaves a path for the object alone, and phase I carries it through in many short segments
        (Slot: 17 pick-and-places instead of 4 when obj5 was left by the slot). The pair is a disc
        of the object's half-extent plus the agent's radius (the two side by side).
        """
        if self._bare is None:
            gone = set(self.scene.relocatable)
            self._bare = dataclasses.replace(
                self.scene, objects=tuple(b for b in self.scene.objects if b.id not in gone))
            self._bare_room = self._carry_room(self._bare)
        if not self._bare_room:
            return False
        body = self.scene.object(object_id).moved_to(place)
        alone = dataclasses.replace(self._bare, objects=self._bare.objects + (body,))
        return not self._carry_room(alone)

    def _carry_room(self, scene: Scene) -> bool:
        return self._room.get_or_make(scene, lambda: self._make_carry_room(scene))

    def _make_carry_room(self, scene: Scene) -> bool:
        x0, x1, y0, y1 = rrt.object_footprint(scene, self.goal, False).extents()
        disc = Footprint.disc(max(-x0, x1, -y0, y1) + scene.agent.radius)
        others = scene.object_boxes(excluding=(self.goal,))
        grid = FreeGrid.build(scene, disc, others, self.clearance, cell=self.tuning.pair_cell, **self.grid_args,
                              caches=self.ctx.caches)
        body = scene.object(self.goal)
        s = grid.free_node_near((body.pose.x, body.pose.y), self.tuning.room_search)
        t = grid.free_node_near((scene.goal.x, scene.goal.y), self.tuning.room_search)
        return s is not None and t is not None and grid.labels[s] == grid.labels[t]

    def _undoes(self, scene: Scene, new: Scene) -> bool:
        """Whether ``new`` is, up to ``phase2.same_place``, a configuration on the way to ``scene``
        (every object where it was, the agent in the same free region): a step back."""
        node: Optional[Scene] = scene
        while node is not None:
            if all(math.hypot(a.pose.x - b.pose.x, a.pose.y - b.pose.y) < self.tuning.same_place
                   for a, b in zip(node.objects, new.objects)):
                old = self.reach(node)
                if old.label and old.grid.labels_at(self.reach(new).head[-1:])[0] == old.label:
                    return True
            node = self._parent.get(node)
        return False

    # ------------------------------------------------------------------ execution
    def segments(self, relocations: Sequence[Any]) -> list[RelocationSegment]:
        """The winning relocations as executed pick-and-places, each approach planned now."""
        out = []
        for reloc in relocations:
            p: PendingRelocation = reloc.segment
            approach = self._approach(p)
            out.append(RelocationSegment(p.object_id, approach, p.carry, p.delta, p.pick_pose,
                                         p.place_pose))
        return out

    def _approach(self, p: PendingRelocation) -> np.ndarray:
        scene = p.before
        start = np.array([scene.agent.pose.x, scene.agent.pose.y])
        contact, outside = np.array(p.contact), np.array(p.outside)
        if float(np.hypot(*(contact - start))) < 1e-9:
            return start[None, :]
        reach = self.reach(scene)
        checker = rrt.scene_checker(scene, None, [], self.clearance, caches=self.ctx.caches)
        opts = self.opts.replace(rrt_time_limit=min(self.opts.rrt_time_limit, self.tuning.approach_rrt_limit))
        step = opts.rrt_step_sizes[0] * self.tuning.approach_step_factor  # open agent space: long steps
        path = None
        if checker(*reach.head[-1]) and checker(*outside):
            region = rrt.region_of(scene, checker.footprint)
            path = rrt.plan_with_retries(checker, reach.head[-1], outside, region, step, opts,
                                         self.ctx.rng, self.ctx.stats, self.ctx.deadline,
                                         self.ctx.check)
        if path is None:
            grid = reach.grid
            node = tuple(int(v[0]) for v in grid.index(outside))
            found = grid.path(reach.node, [node])
            if found is None:
                raise NoSolutionError(f"no approach to '{p.object_id}' (the grid said reachable)",
                                      phase=PHASE)
            path = np.vstack([reach.head[-1], grid.shortcut(found[0]), outside])
        return np.vstack([reach.head[:-1], path, contact])


# ----------------------------------------------------------------------------- phase II as the planner calls it

class _Search(forest.ForestSearch):
    """The forest search with two choices of this module (see the module docstring): the
    relocations know which tree they grow (for per-tree de-duplication), and a node whose
    expansion produced no child is not selected again."""

    def __init__(self, problem: RemovalProblem, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.problem = problem

    def expand(self, node: forest.Node):
        tree = node.tree

        def relocate(scene: Scene, object_id: str, target, rng: np.random.Generator):
            return self.problem.relocate(scene, object_id, target, rng, tree.index, tree.blue)

        self._relocate = relocate   # the base class's relocate callable, for this node's tree
        before = len(self.nodes)
        result = super().expand(node)
        if len(self.nodes) == before:
            # Placements are sampled afresh each time, but soft placements pile up where the
            # objects stop: re-expanding a fruitless node almost always repeats its failure.
            node.selectable = False
        return result



def remove_obstacles(ctx: RunContext, scene: Scene, blocked_kind: Outcome):
    """Phase II as ``phases.ObstacleRemoval``: ``(segments, new_scene)``.

    With more relocatable obstacles than ``phase2.candidate_limit`` the search moves only the
    candidates nearest the blocked path; when it ends without a solution, it runs again with
    twice as many, up to all of them."""
    limit = ctx.options.phase2.candidate_limit
    while True:
        try:
            return _remove_obstacles(ctx, scene, blocked_kind, limit)
        except NoSolutionError:
            if limit >= len(scene.relocatable):
                raise
            limit *= 2


def _remove_obstacles(ctx: RunContext, scene: Scene, blocked_kind: Outcome, limit: int):
    problem = RemovalProblem(ctx, scene, blocked_kind, limit)
    allowed = problem.allowed
    if allowed and not problem.clears:
        # No subset can clear what the whole set does not: the walls, the bounds or the goal
        # region's shape leave no path with phase II's margins (the contact-tight retry may).
        what = "agent's path to the goal object" if blocked_kind == Outcome.AGENT_BLOCKED else "goal object's path"
        raise NoSolutionError(f"with all {len(scene.relocatable)} movable obstacles taken away, phase II still finds "
                              f"no {what} (path_margin {1000 * problem.clearance:.1f} mm, "
                              f"{1000 * problem.cell:.0f} mm grids): the walls, the bounds or the goal region's "
                              f"shape block it, not the obstacles", phase=PHASE)
    if allowed and not problem.reaches_any(scene):
        # Every tree's root is this configuration: no tree could ever grow, and the search
        # would plant subsets until the deadline. Fail now, so that the contact-tight retry
        # (an agent a little smaller, for obstacles it touches in a passage as wide as itself)
        # has the time.
        raise NoSolutionError(f"the agent reaches none of the {len(allowed)} obstacles with phase II's margins "
                              f"(path_margin {1000 * problem.clearance:.1f} mm)", phase=PHASE)
    base = ctx.stats.search_nodes_expanded

    def progress(*, phase: str, nodes_expanded: int, best_score: float, elapsed: float) -> None:
        ctx.stats.search_nodes_expanded = base + nodes_expanded
        if ctx.progress is not None:
            ctx.progress(SearchProgress(phase, ctx.elapsed(), ctx.pick_and_places,
                                        ctx.stats.search_nodes_expanded, float(best_score),
                                        float(elapsed)))

    search = _Search(problem, scene, problem.path_exists, problem.relocate, problem.reachable,
                     ctx.options, ctx.rng, allowed=problem.candidates,
                     sweep_radius=problem.sweep_radius, progress=progress,
                     cancel=ctx.cancel, deadline=ctx.deadline)
    try:
        result = search.run()
    finally:
        ctx.stats.search_nodes_expanded = base + search.expansions
    segments = problem.segments(result.relocations)
    end = segments[-1].carry[-1] if segments else (scene.agent.pose.x, scene.agent.pose.y)
    return segments, result.scene.with_agent_pose(Pose2D(float(end[0]), float(end[1])))

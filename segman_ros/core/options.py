"""Planner options: the one source of every planner parameter's default, range and description.

``config/segman.yaml`` mirrors these defaults (a test fails if they disagree) and the ROS node
declares one parameter per field from the metadata here. Defaults follow the SeGMan paper and the
authors' code (see README.md, "Parameters"); where the code has a defect we say so in the field's
description.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import os
from typing import Any, Callable

from .errors import InvalidOverrideError
from .scene import shown

MAX_TEXT_BYTES = 4096   # an option value given as text (an override), UTF-8 bytes
MAX_ITEMS = 64          # values in a list option
BOOL_WORDS = {"true": True, "yes": True, "on": True, "1": True,
              "false": False, "no": False, "off": False, "0": False}  # YAML's, any case


def _opt(default: Any, description: str, lo: float | None = None, hi: float | None = None,
         read_only: bool = False, check: Callable[[Any], Any] | None = None, constraints: str = ""):
    """``check``: a further check of a parsed value; returns the value to use (normalised) or
    raises ``ValueError`` with the reason. ``constraints``: what it checks, in words (shown by
    ``ros2 param describe`` as the parameter's additional constraints)."""
    return dataclasses.field(default=default, metadata={
        "description": description, "min": lo, "max": hi, "read_only": read_only, "check": check,
        "constraints": constraints})


def _tune(default: Any, description: str, lo: float | None = None, hi: float | None = None):
    """A field of a tuning group: read-only (a ROS parameter that cannot change while the node
    runs); requests may still override it by its dotted name."""
    return _opt(default, description, lo, hi, read_only=True)


def _group(cls: type, description: str):
    """A nested, read-only group of tuning numbers (a frozen dataclass whose fields use ``_opt``).

    Its fields are named ``<group>.<field>`` everywhere outside Python: ROS parameters, the YAML
    file, overrides, bags."""
    return dataclasses.field(default_factory=cls, metadata={
        "description": description, "group": True, "read_only": True})


def leaf_fields(cls: type, prefix: str = "") -> dict[str, dataclasses.Field]:
    """Every option of ``cls`` by dotted name, groups flattened (``phase1.ring_points``)."""
    out: dict[str, dataclasses.Field] = {}
    for f in dataclasses.fields(cls):
        if f.metadata.get("group"):
            out.update(leaf_fields(f.default_factory, f"{prefix}{f.name}."))
        else:
            out[prefix + f.name] = f
    return out


class _OptionsMixin:
    """``replace``, nested ``as_dict`` / ``flat_dict`` and ``from_dict`` for an options dataclass."""

    def __post_init__(self) -> None:
        # A group given as plain data (``PlannerOptions(**options.as_dict())``, JSON) is read as
        # ``from_dict`` reads it: parsed and range-checked, lists as tuples.
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.metadata.get("group") and isinstance(value, dict):
                object.__setattr__(self, f.name, f.default_factory.from_dict(value))

    def replace(self, **changes: Any):
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Nested plain data (groups as dicts; tuples stay tuples)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.as_dict() if f.metadata.get("group") else value
        return out

    def flat_dict(self) -> dict[str, Any]:
        """``dotted name -> value`` for every leaf option."""
        return {name: self.get(name) for name in leaf_fields(type(self))}

    def get(self, dotted: str) -> Any:
        value: Any = self
        for part in dotted.split("."):
            value = getattr(value, part)
        return value

    def with_values(self, values: dict[str, Any]):
        """A copy with ``dotted name -> value`` changes, each parsed and range-checked;
        raises ``InvalidOverrideError`` naming the option."""
        fields = leaf_fields(type(self))
        nested: dict[str, Any] = {}
        for key, raw in values.items():
            if key not in fields:
                raise InvalidOverrideError(_unknown("option", key, fields))
            parts = key.split(".")
            node = nested
            for part in parts[:-1]:
                node = node.setdefault(part, {})
            node[parts[-1]] = _parse(key, fields[key], raw)
        return _apply_nested(self, nested)

    @classmethod
    def from_dict(cls, data: dict[str, Any]):
        """Options from plain data: nested dicts (as ``as_dict`` gives, or JSON of it) or dotted
        keys; lists become tuples; every value is checked as an override would be. Missing keys
        keep their defaults."""
        return cls().with_values(_flatten(data))


def _flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[prefix + key] = value
    return flat


def _apply_nested(obj: Any, changes: dict[str, Any]) -> Any:
    resolved = {k: (_apply_nested(getattr(obj, k), v) if isinstance(v, dict) else v)
                for k, v in changes.items()}
    return dataclasses.replace(obj, **resolved) if resolved else obj


# ----------------------------------------------------------------------------- tuning groups
# Internals of the algorithms: nested, read-only groups (``phase1.contact_spacing``). Defaults are
# the values the planner was tuned with; changing them changes plans.

@dataclasses.dataclass(frozen=True)
class PhaseOneTuning(_OptionsMixin):
    """Phase I internals (contacts, carries, reach maps, escapes)."""

    contact_spacing: float = _tune(0.005, "Spacing of the candidate contacts around the goal object, m.", 0.0005, 0.1)
    fine_spacing: float = _tune(0.001, "Spacing of contacts and path points where every millimetre counts (re-grasps in a tight turn), m.", 0.0001, 0.05)
    backoff_extra: float = _tune(0.001, "Back-off of the agent from a contact beyond twice the RRT clearance, m.", 0.0, 0.1)
    backoff_turns: tuple[float, ...] = _tune((0.0, 30.0, -30.0, 60.0, -60.0), "Turns from the object's normal tried when backing off a contact, degrees.", -180.0, 180.0)
    run_share: float = _tune(0.25, "Contacts' clear runs along the path are compared in buckets of this share of the longest.", 0.01, 1.0)
    run_fine_points: int = _tune(60, "Points of the path ahead (contact_spacing apart) checked one by one for a tight spot.", 1, 10000)
    refine_step: float = _tune(0.005, "Resolution at which clear runs ending at the same waypoint are compared, m.", 0.0005, 0.1)
    score_samples: int = _tune(40, "About this many points of a segment are sampled for a contact's rigid-carry clearance.", 1, 10000)
    ahead_samples: int = _tune(60, "About this many points of the path ahead are sampled for a contact's clear run.", 1, 10000)
    heading_lookahead: int = _tune(4, "Waypoint (counted from the object) that gives the direction the object moves first.", 1, 100)
    pick_guide_length: float = _tune(1.0, "Length of the object path's first stretch that a pick's contacts are chosen for, m.", 0.01, 100.0)
    reach_fine_cell: float = _tune(0.005, "Cell of the finer reachability grid asked for contacts the coarse one rules out, m.", 0.001, 0.1)
    reach_margin: float = _tune(0.3, "Reach of the finer reachability grid beyond the object and the agent, m.", 0.0, 10.0)
    reach_step: float = _tune(0.12, "Least RRT range of the agent's approach paths, m.", 0.001, 10.0)
    centre_cap: float = _tune(0.15, "Clearance beyond which the object path is not pushed further from obstacles, m.", 0.0, 10.0)
    blocker_extra: float = _tune(0.01, "Distance of the temporary blocker beyond the object's and agent's extent, m.", 0.0, 1.0)
    escape_tries: int = _tune(4, "Targets tried when an outer iteration ends stuck (at most four times as many are drawn).", 0, 1000)
    escape_min: float = _tune(0.05, "Least distance of an escape target from the object, m.", 0.0, 10.0)
    escape_max: float = _tune(0.25, "Largest distance of an escape target from the object, m.", 0.0, 10.0)
    lift_extra: float = _tune(0.003, "A goal object that starts touching something is first carried this far beyond the optimizer's margin off it, m.", 0.0, 0.1)
    region_targets: int = _tune(6, "Targets inside the goal region tried for an object path when the region's centre has none.", 1, 82)
    route_candidates: int = _tune(3, "Object paths planned for the request's first auxiliary path; the one with the fewest estimated grasps is kept, then the one that turns least.", 1, 20)
    route_spacing: float = _tune(0.1, "Spacing the candidate object paths are resampled to before their turning is summed (shorter wiggles do not count), m.", 0.001, 10.0)
    route_step: float = _tune(0.02, "Spacing of the points of a candidate object path where its grasps are estimated, m.", 0.001, 1.0)
    route_ring_stride: int = _tune(4, "Every this many contacts of the ring are the grasps of that estimate.", 1, 1000)
    route_enough: int = _tune(4, "A candidate object path estimated to need at most this many grasps is taken without planning the other candidates.", 0, 1000)
    subgoal_shift: float = _tune(0.05, "When Alg. 1's last step fails, a subgoal may move this far so that the object and the agent at a fixed grasp are both clear there (the agent's play in an agent-wide corridor is smaller than the object's), m.", 0.0, 0.5)
    subgoal_shift_step: float = _tune(0.002, "Grid of those moves, m.", 0.0005, 0.05)
    shift_contacts: int = _tune(6, "Contacts (the least-moved first) tried for such a shifted carry after a re-grasp.", 0, 100)
    shift_progress: float = _tune(0.5, "Such a shifted carry must advance this share of the segment's length along it.", 0.0, 1.0)
    shift_from_iteration: int = _tune(2, "Outer iteration of a phase I run from which shifted carries are tried (and a carry stuck for want of a reachable contact is handed to phase II).", 1, 1000)
    free_max: float = _tune(0.8, "When no contact the agent can get to carries the object on (the agent shut in behind it), the longest straight carry tried to free the agent, m (0: none).", 0.0, 10.0)
    free_gain: float = _tune(1.5, "Such a carry must grow the area the agent can reach at least this many times.", 1.0, 100.0)
    free_grasps: int = _tune(4, "Reachable contacts (spread around the object) whose straight carries are tried for that, besides the held grasp.", 0, 100)
    hall_route_cell: float = _tune(0.04, "Cell of the coarse free grid that gives the goal object's route when its reach map stops short of the goal (a hall; the 1 cm grid when the coarse one finds none), m.", 0.01, 1.0)
    hall_room_penalty: float = _tune(4.0, "On that coarse grid a step of the route costs up to this much more where the object has less than an agent's diameter of room (0: the shortest route).", 0.0, 100.0)
    route_cell: float = _tune(0.03, "The alternatives to the first object path (route_candidates - 1 of them) are searched on the object's reach map sampled this far apart, m.", 0.01, 1.0)
    route_nodes: int = _tune(250000, "... on at most this many nodes of it (sampled more sparsely in a larger component: a hall).", 1000, 100000000)
    route_room_penalty: float = _tune(1.0, "A step of an alternative route costs up to this much more where the object has less than an agent's diameter of room.", 0.0, 100.0)
    route_reach: float = _tune(0.5, "Each obstacle within this of the first object path gives an alternative route passing it on its other side (the nearest first), m.", 0.0, 100.0)
    route_stretch: float = _tune(1.6, "Alternative routes longer than this times the first object path are not looked at.", 1.0, 100.0)
    route_centre_iterations: int = _tune(30, "Iterations of the elastic band that pushes an alternative route off obstacles before it is estimated (a straightened grid route needs fewer than a Bi-RRT's 80).", 1, 1000)
    route_time_share: float = _tune(0.05, "The alternative routes stop when they have taken this share of the time the request had left when they began (a large room's grid; the 15 tasks never reach it).", 0.0, 1.0)
    route_gain: int = _tune(2, "An alternative route is kept only when it is estimated to need at least this many grasps fewer than the first object path.", 1, 1000)
    route_shorter: float = _tune(0.02, "... or when it is estimated to need one fewer and is this share shorter.", 0.0, 1.0)


@dataclasses.dataclass(frozen=True)
class PhaseTwoTuning(_OptionsMixin):
    """Phase II internals (relocations, warm starts, the carried pair's grids)."""

    min_move: float = _tune(0.03, "A relocation that moves its object less than this is dropped, m.", 0.0, 10.0)
    contact_gap: float = _tune(1e-6, "Gap between the agent and an obstacle it grasps (fcl is unreliable for exactly touching shapes), m.", 0.0, 0.001)
    same_place: float = _tune(0.02, "Relocations of one object from one configuration ending this close are one configuration, m.", 0.0, 1.0)
    carry_tries: int = _tune(2, "Contacts (warm starts) tried per placement target.", 1, 100)
    pair_cell: float = _tune(0.02, "Cell of the grid of the carried agent+object pair (warm starts, carry room), m.", 0.001, 1.0)
    fine_grid_cell: float = _tune(0.005, "Cell of the agent's and the goal object's free grids when the blocked path does not exist on the 1 cm ones even without the movable obstacles, or the agent reaches no obstacle on them, m.", 0.001, 0.01)
    pair_fine_cell: float = _tune(0.004, "Cell of the finer pair grid, asked where the pair has no room to move on the coarse one, m.", 0.001, 1.0)
    pair_contacts: int = _tune(3, "Contacts whose pair grid is tried per placement target.", 1, 100)
    pair_spread: float = _tune(0.15, "Least distance between the grasp offsets of those contacts, m.", 0.0, 10.0)
    room_search: int = _tune(8, "Cells (of pair_cell) searched for a free node of the carried pair's disc.", 0, 1000)
    soft_end_candidates: int = _tune(400, "Reachable pair positions nearest to an unreachable target considered for its end.", 1, 100000)
    line_step: float = _tune(0.02, "Spacing of the clearance samples along a straight carry, m.", 0.001, 1.0)
    approach_rrt_limit: float = _tune(0.5, "Time of one Bi-RRT call of a relocation's approach (keeps cancellation prompt), s.", 0.01, 60.0)
    dtw_points: int = _tune(50, "Points each clipped path is resampled to before its DTW distance is taken.", 2, 10000)
    approach_step_factor: float = _tune(4.0, "RRT range of an approach as a multiple of the first object-path range.", 0.1, 100.0)
    candidate_limit: int = _tune(8, "With more relocatable obstacles than this, the search considers only this many, those nearest the blocked path (phase2/candidates.py).", 1, 10000)
    coarse_cell: float = _tune(0.1, "Cell of the coarse grid that orders the candidate obstacles, m.", 0.01, 2.0)
    grid_max_margin: float = _tune(6.0, "A free-space grid's window grows at most this far beyond the agent, the goal, the goal object and the candidates, m.", 0.5, 1000.0)
    grid_seed_margin: float = _tune(1.0, "A free-space grid's first window reaches this far beyond the agent, the goal and the movable objects it starts from (it doubles until their components are closed), m.", 0.05, 1000.0)
    grid_seed_reach: float = _tune(0.3, "Components with a node this near one of those starts must be closed in a free-space grid's window, m.", 0.0, 10.0)
    band_min_nodes: int = _tune(1000000, "A grid path in a component of more nodes than this (a hall, not a room) is searched in a band around a walk over blocks of nodes first.", 1, 2**40)
    band_block: int = _tune(8, "Nodes per side of a block of that walk.", 2, 256)
    band_width: int = _tune(3, "Blocks each side of the walk that the band keeps.", 0, 1000)
    coarse_test_cell: float = _tune(0.04, "With more relocatable obstacles than candidate_limit, the goal object's route is looked for on a grid of this cell first (the 1 cm grid only when it finds none; 0.01: never), m.", 0.01, 1.0)
    walk_margin: float = _tune(3.0, "The candidates' coarse walk's window reaches at least this far beyond the blocked path's start and goal, m.", 0.0, 1000.0)
    hall_band_min_area: float = _tune(30.0, "With more relocatable obstacles than candidate_limit, a grid path is also searched in the band when its component covers more than this (a hall's corridors: the band's path is the shortest or close to it at a third of the time; a 5 m room of the clutter family, 25 m2, keeps the exact search), m2.", 0.01, 1e6)


@dataclasses.dataclass(frozen=True)
class OptimizerTuning(_OptionsMixin):
    """Trajectory optimizer internals (problem structure, time steps, straight carries)."""

    horizons: tuple[int, ...] = _tune((12, 24, 48), "Problem structure sizes (time steps) tried before optimizer_max_steps.", 1, 1000)
    agent_slots: int = _tune(4, "Obstacles per time step in the agent's collision constraints (the nearest to the warm start).", 1, 64)
    object_slots: int = _tune(4, "Obstacles per time step in the carried object's collision constraints.", 1, 64)
    contact_slots: int = _tune(8, "Obstacles in a contact configuration problem.", 1, 64)
    cost_scale: float = _tune(100.0, "Scale of the cost (squared accelerations and path length).", 1e-6, 1e9)
    touch_band: float = _tune(0.2, "The touch equality holds within this fraction of check_tolerance.", 0.0, 1.0)
    timing_spacing: float = _tune(0.01, "Spacing of the path points that decide the time steps of a segment, m.", 0.0005, 0.1)
    step_clearance_factor: float = _tune(1.6, "A time step may be this multiple of the clearance beyond the margin (twice, 80 % of it for room).", 0.01, 100.0)
    min_step_length: float = _tune(0.01, "Shortest agent move per time step, m.", 0.0001, 1.0)
    verify_step: float = _tune(0.005, "Spacing of the exact clearance checks of a solution, m.", 0.0001, 0.1)
    straight_spacing: float = _tune(0.01, "Spacing of the points of a straight carry (re-timed later), m.", 0.0005, 1.0)
    straight_check_step: float = _tune(0.001, "Spacing of the exact clearance checks of a straight carry, m.", 0.0001, 0.1)


@dataclasses.dataclass(frozen=True)
class RefineTuning(_OptionsMixin):
    """Internals of the refinement pass that runs after a plan is found (``refine``; core/refine.py)."""

    deadline_reserve: float = _tune(0.1, "Refinement stops this long before the request's deadline and keeps the best plan so far, s.", 0.0, 60.0)
    connect_tries: int = _tune(16, "Points of the next approach tried as the end of a straight reconnection after a changed release.", 1, 10000)
    offsets_tried: int = _tune(3, "Grasp offsets tried per merged span: the first step's, then those of the span's later steps.", 1, 100)
    shortcut_tries: int = _tune(8, "Farther path points tried per straight shortcut of a carry or an approach (halving the reach each time).", 1, 1000)
    rrt_time_limit: float = _tune(0.25, "Time of one Bi-RRT call of a new approach or reconnection (after a grid says the goal is reachable), s.", 0.01, 60.0)
    goal_inset: float = _tune(0.02, "A merged last carry of the goal object may end where its path is this far inside the goal region (at most a quarter of the region), m.", 0.0, 10.0)
    screen_step: float = _tune(0.03, "Spacing of the samples that screen a straight leg before its exact check (a necessary condition), m.", 0.001, 1.0)
    check_speed: float = _tune(5.0, "Trajectory length the plan checker is taken to walk per second when refinement decides whether a check still fits before its deadline, m/s.", 0.01, 1000.0)
    min_saving: float = _tune(0.1, "A carry is straightened only when that shortens it by at least this (checking it costs more than a small saving is worth), m.", 0.0, 10.0)
    corner_tries: int = _tune(12, "Corners tried per first move when a run of moves of one object that turns once is made two straight carries.", 0, 1000)
    corner_snap: float = _tune(10.0, "Directions of the first and last move within this of an axis are also tried along the axis (corridors of axis-aligned rooms), degrees.", 0.0, 45.0)
    rounds: int = _tune(4, "Rounds of merges, folds and drops, repeated while a round changes something (a merge gives its neighbours another grasp or release, a dropped move leaves an object elsewhere: either can open merges the round before could not make).", 1, 100)
    small_move: float = _tune(0.05, "A pick-and-place moving its object less than this is made part of another move of that object where the plan checker accepts it: the next or the previous move carries it that little further, or the later moves hold it that much off their grasps, m.", 0.0, 10.0)
    split_window: int = _tune(4, "A move shorter than small_move and up to this many moves of its object in a row round it (itself included) are tried as that stretch of the object's path cut evenly: into one piece fewer, then as many, each held with the grasp of one of the old moves. 0 or 1: never.", 0, 100)
    split_walk_margin: float = _tune(0.2, "Such a move's new approach, when no straight line makes it, walks over a switch_cell reach map covering its ends and this much round them, m.", 0.01, 10.0)
    switch_small: int = _tune(3, "When the goal object's last moves include this many shorter than small_move (a turn where the agent, on the side it came from, lifts the object a few centimetres per grasp): carry it further along the carry before them, past the turn, until the agent can walk to where it stands at the end (round or over the object), and plan the rest with phase I from there; kept when it has fewer pick-and-places. 0: never.", 0, 1000)
    switch_late: int = _tune(1, "The refinement of a whole plan tries the switch when the goal object's last run has this many moves shorter than small_move (one is worth the try there: a door's exit or a room's corner; the early switch waits for switch_watch). It then also carries the run's earlier long moves (switch_long) further, the latest first, along the way each went over switch_reach and over its last switch_step, and first tries a carry straight on into the goal region and one straight carry there from the switched place; switch_tries bounds its phase I runs over all of them. 0: only the early switch.", 0, 1000)
    switch_early: bool = _tune(True, "Phase I watches for such a run as it plans (switch_watch small moves after a long one) and tries the switch there and then, the agent to walk to the goal region's centre, instead of lifting on to the end of the plan first; when that finds nothing, phase I carries on and the refinement of its plan tries again.")
    switch_watch: int = _tune(1, "The early switch is tried once phase I has made this many such small moves after a long one (the switch drops them all: the first is enough to see the turn).", 1, 1000)
    switch_long: float = _tune(0.2, "The long move those small ones follow, for the early switch: at least this long (the switch carries it on the way it was going; a move of a few centimetres gives no such way), m.", 0.0, 100.0)
    switch_step: float = _tune(0.08, "Those further carries are tried this far apart, and at the farthest that stays clear and at switch_reach (each try is a 5 mm reach map); between the last try the agent could not get round from and the first it can, the carry is halved to 1 mm, m.", 0.001, 1.0)
    switch_reach: float = _tune(0.6, "Longest further carry tried, m.", 0.0, 10.0)
    switch_side: float = _tune(0.05, "Each further carry is also tried this far to either side (or as far as it stays clear); when straight on meets something within switch_step (an agent in a door as wide as it, off its centre line), the carries start from the sidestep up to this far (1 mm apart) from which straight on stays clear the farthest (up to switch_reach; the least such), m.", 0.0, 1.0)
    switch_window: float = _tune(0.5, "That reach map covers the release and that position and this much round them (a way round the object that leaves it is missed), m.", 0.05, 100.0)
    switch_cell: float = _tune(0.005, "Grid of the reach map that says whether the agent can walk to where it stands at the end, m.", 0.001, 0.1)
    switch_tries: int = _tune(3, "Phase I runs from such further carries, at most (straight on first, then to either side).", 1, 100)
    switch_seconds: float = _tune(1.0, "Time limit of each such phase I run, s.", 0.01, 600.0)
    tries_per_move: int = _tune(1, "Candidate carries the corner merges, and the folds, each try per pick-and-place of the plan (the costly searches, after the span merges and drops of a round), then they stop: their cost grows with the plan, not with its square, and a count keeps same seed, same plan. Not for the contact-tight retry's repaired plans. 0: no bound.", 0, 100000)


@dataclasses.dataclass(frozen=True)
class CacheSizes(_OptionsMixin):
    """Entries each cache keeps (least recently used first out). A cache holds only what its key
    decides, so its size changes time, never a plan."""

    optimizer_structures: int = _tune(32, "Optimizer problem structures (one per horizon; CasADi/IPOPT solvers, built once).", 1, 10000)
    optimizer_steps: int = _tune(8, "Per-step constraint functions of the optimizer (one per obstacle slot count).", 1, 10000)
    contact_solvers: int = _tune(8, "Contact configuration solvers (one per obstacle slot count).", 1, 10000)
    wall_grids: int = _tune(17, "Clearance grids of the walls for the Bi-RRT (by walls, footprint, bounds, cell).", 1, 10000)
    static_free_grids: int = _tune(1024, "Tiles (256 x 256 nodes, 64 KB) of phase II's free-space grids of the walls (by walls, footprint, threshold, cell, tile).", 1, 1000000)
    reach_maps: int = _tune(8, "Phase I's agent reach maps (by object position and agent start) within one phase I run.", 1, 10000)
    search_entries: int = _tune(256, "Entries of each of phase II's per-search caches (reach, contacts, pair grids, object grids, carry room).", 1, 1000000)
    search_grid_bytes: int = _tune(268435456, "Bytes of grids each of phase II's per-search grid caches (reach, object grids, pair grids) keeps.", 1048576, 2**40)
    hall_grids: int = _tune(4, "Phase I's free grids of the goal object's route in a hall (by configuration, footprint, blockers, cell): the targets of one configuration share them.", 1, 10000)
    hall_grid_bytes: int = _tune(67108864, "Bytes of those grids the cache keeps.", 1048576, 2**40)


@dataclasses.dataclass(frozen=True)
class PlannerOptions(_OptionsMixin):
    # --- request defaults
    seed: int = _opt(0, "Seed of a request that gives none (seed < 0); same seed, same plan.", 0, 2**31 - 1)
    time_limit: float = _opt(60.0, "Planning time of a request that gives none (time_limit <= 0), s.", 0.1, 3600.0)

    # --- phase I: hybrid manipulation with adaptive subgoal selection (Alg. 1)
    max_outer_iterations: int = _opt(20, "Outer iterations of phase I (pick, object path, subgoals).", 1, 1000)
    subgoal_threshold: int = _opt(3, "Alg. 1 theta: consecutive feasible subgoals before the step doubles.", 1, 100)
    subgoal_attempts: int = _opt(3, "Optimizer attempts per subgoal (the last from a random start).", 1, 20)
    pick_attempts: int = _opt(10, "Contact configurations tried for one pick before giving up.", 1, 200)
    rrt_step_sizes: tuple[float, ...] = _opt(
        (0.2, 0.05, 0.03),
        "RRT range per object-path level (m); the authors use 0.03, 0.02 and a third 0.0 that never plans. "
        "Motions are checked exactly (conservative advancement), so longer steps are as safe and faster.", 0.001, 1.0)
    rrt_step_divisors: tuple[float, ...] = _opt(
        (1.0, 2.0, 6.0), "A failed Bi-RRT call is retried with its step divided by each of these.", 1.0, 100.0)
    rrt_time_limit: float = _opt(1.0, "Time for one Bi-RRT call, s.", 0.01, 60.0)
    rrt_iteration_rate: float = _opt(
        50000.0, "Iterations one Bi-RRT call (and its path simplification) may take per second of its time limit; "
        "counted, so the same seed gives the same path however loaded the machine is (failing calls did 10-37k per second "
        "on two cores shared by five planners; successful calls of the 15 tasks took at most 5k, of generated scenes 31k). "
        "0: stop on wall time.", 0.0, 1e9)
    rrt_wall_factor: float = _opt(
        4.0, "With rrt_iteration_rate, a call also stops at this multiple of its time limit (a cap for a far slower machine).", 1.0, 1000.0)
    clearance: float = _opt(
        0.0, "Least distance plans keep between the agent or a carried object and walls, the bounds and other objects, m. "
        "0: touching is allowed (a passage exactly as wide as the agent is passable, a start touching a wall is valid); "
        "plans never penetrate beyond check_tolerance.", 0.0, 1.0)
    rrt_clearance: float = _opt(
        0.002, "Margin of Bi-RRT states beyond `clearance`, m; negative: that much overlap is tolerated "
        "(motions are checked to motion_step, which may add half of it; the checker tolerates check_tolerance).", -0.0009, 0.1)
    reach_slack: float = _opt(0.0, "Reach maps count grid nodes this much below the clearance as free (a node lies within "
                              "cell/sqrt(2) of a free point of a passage exactly as wide as the body), m.", 0.0, 0.05)
    tight_retry: bool = _opt(
        True, "When the first attempt fails and the walls leave only contact-tight passages (none with rrt_clearance and "
        "collision_margin beyond `clearance`, one with contact), or phase II fails, plan again for an agent smaller by "
        "contact_shrink, then move every point of that plan onto the real agent's free space (checked exactly; plans "
        "touch, never penetrate beyond check_tolerance).")
    contact_shrink: float = _opt(
        0.01, "Radius reduction of the agent in the contact-tight retry, m (its second attempt takes twice it): more than "
        "the margins plus a grid cell's half diagonal, so that reach maps and sampling see an agent-wide passage as open; "
        "twice it also opens it to phase II's free grids (path_margin + a cell at their nodes).", 0.001, 0.025)
    tight_first_share: float = _opt(
        0.5, "With tight_retry and a time limit, the first attempt (with the margins) may use this share of the time; "
        "when it runs out the contact-tight retry gets the rest (in a door exactly as wide as the agent every carry "
        "of the first attempt is infeasible, and each costs the optimizer seconds). 1: no cap.", 0.05, 1.0)
    tight_attempt_share: float = _opt(
        0.5, "With a time limit, each attempt of the contact-tight retry but the last may use this share of the time "
        "left (when it runs out the next attempt starts): the attempts differ in kind, and one that searches in vain "
        "must not take the time of one that would plan in seconds. 1: no cap.", 0.05, 1.0)
    tight_restarts: int = _opt(
        4, "Restarts of the contact-tight retry after its four attempts, while time is left: the agent 1 cm, then "
        "2 cm smaller again, with further seeds (planner.RESTARTS). 0: none.", 0, 8)
    motion_step: float = _opt(0.002, "Least advance of the exact motion checks (a motion may graze half of it beyond the margin), m.", 0.0001, 0.01)
    path_resolution: float = _opt(0.05, "Spacing of waypoints after interpolating an RRT path, m.", 0.005, 1.0)
    prescreen_depth: float = _opt(
        0.05, "A subgoal whose best rigid carry along the path penetrates deeper than this gets no optimizer call, m.", 0.0, 10.0)
    resample_factor: int = _opt(2, "A path whose subgoals keep failing is resampled this many times finer.", 2, 10)
    contact_margin: float = _opt(
        -0.0009, "rrt_clearance and collision_margin of the contact-tight retry's last attempt, which plans for the real "
        "agent (then repairs for contact): for an agent that starts in, or must grasp from, a pocket of movable objects "
        "exactly as wide as itself, which a smaller agent does not open (the objects grow by as much), m.", -0.0009, 0.0)
    lattice_search: bool = _opt(
        True, "In the contact-tight retry, after its first attempt fails: the lattice carry search (core/lattice), exact "
        "carries in contact on a lattice, for scenes whose walls and objects are all axis-aligned boxes (others are "
        "skipped with the reason); its plans are checked and carry statistics.lattice_states > 0.")
    lattice_share: float = _opt(
        0.5, "With a time limit, the share of the time left the lattice carry search may use.", 0.05, 1.0)
    lattice_step: float = _opt(
        0.5, "Lattice step of the lattice carry search as a fraction of the agent's radius (the lattice is anchored at "
        "the agent's start: corridor centre lines a multiple of it away are on the lattice).", 0.05, 1.0)
    lattice_goal_weight: float = _opt(
        1.0, "Pick-and-places the lattice carry search counts per metre of the goal object's lattice distance to its goal "
        "region when it orders states (0: fewest carries first, breadth-first; larger: greedier).", 0.0, 100.0)
    lattice_max_states: int = _opt(
        20000, "States the lattice carry search expands at most before it gives up.", 1, 10000000)
    lattice_reach: float = _opt(
        4.0, "Longest displacement of one carry of the lattice carry search along either axis, m (its carry window's "
        "half size; smaller for scenes smaller than it).", 0.1, 100.0)
    lattice_first: bool = _opt(
        False, "Before the hybrid planner: the lattice carry search, at most lattice_first_windows carry windows; its plan when "
        "it finds one (often fewer pick-and-places: exact carries in contact, any length), else the hybrid planner as "
        "without it, with the time left. Off by default: where the search fails it only adds its time.")
    lattice_first_windows: int = _opt(
        50, "Carry windows the lattice_first search searches at most (one per contact the agent reaches in a state: "
        "the search's work; a count, so same seed, same plan).", 1, 10000000)

    # --- trajectory optimizer (KOMO-style, CasADi + IPOPT)
    optimizer_step_length: float = _opt(0.1, "Longest move of the agent per optimizer time step (shorter where clearance is small), m.", 0.005, 1.0)
    optimizer_max_steps: int = _opt(60, "Most time steps in one optimizer problem.", 5, 500)
    optimizer_max_iterations: int = _opt(200, "IPOPT iteration limit per solve.", 10, 10000)
    optimizer_tolerance: float = _opt(1e-6, "IPOPT constraint violation tolerance.", 1e-10, 1e-2)
    collision_margin: float = _opt(
        0.002, "Margin the optimizer keeps from walls and other objects beyond `clearance`, m; negative: that much "
        "overlap is tolerated (its solutions are verified to half of check_tolerance).", -0.0009, 0.1)
    position_weight: float = _opt(10.0, "Weight of the soft positionDiff cost (obstacle relocation).", 0.0, 1e6)

    # --- phase II: guided forward search for obstacle removal
    subsets_per_batch: int = _opt(2, "y: subsets that must pass preliminary elimination before the search starts.", 1, 100)
    depth_threshold: int = _opt(3, "Tree depth after which y more subsets are added (the authors' code never adds).", 1, 100)
    max_subset_size: int = _opt(4, "Largest obstacle subset considered.", 1, 20)
    cluster_margin: float = _opt(0.5, "Growth of the obstacles' bounding box that clips paths for clustering, m.", 0.0, 10.0)
    dtw_threshold: float = _opt(0.25, "Normalised DTW distance below which two subsets' paths are linked.", 0.0, 10.0)
    alpha: float = _opt(0.3, "Exploration factor alpha of the node score (eq. 2).", 0.0, 100.0)
    gamma: float = _opt(0.8, "Discount gamma of the node score (eq. 2).", 0.0, 1.0)
    max_expansions: int = _opt(50, "Most node expansions of the forward search.", 1, 10000)
    children_kept: int = _opt(3, "Best children kept per expansion.", 1, 100)
    log_window: float = _opt(3.0, "Side of the local occupancy grid window, m.", 0.2, 20.0)
    log_cell: float = _opt(0.1, "Cell size of the local occupancy grid, m.", 0.01, 1.0)
    placement_samples: int = _opt(8, "Candidate placements tried per object and expansion.", 1, 1000)
    reference_node_score: bool = _opt(
        True, "Node score of the authors' code (per-subset weight x gamma per expansion) instead of eq. 2 (which starves other trees: Wall Hard, Lock).")

    # --- refinement after a plan is found (core/refine.py)
    refine: bool = _opt(
        True, "Refine a found plan: merge consecutive pick-and-places of one object that one grasp can carry, cut "
        "loops, drop moves whose removal keeps the plan valid, straighten paths; every change passes the plan checker.")

    # --- plan checking
    check_resolution: float = _opt(0.005, "Step of the plan checker's walk along the trajectory, m.", 0.0005, 0.1)
    check_tolerance: float = _opt(0.001, "Penetration the plan checker tolerates, m.", 0.0, 0.05)

    # --- tuning groups (read-only internals)
    phase1: PhaseOneTuning = _group(PhaseOneTuning, "Phase I internals.")
    phase2: PhaseTwoTuning = _group(PhaseTwoTuning, "Phase II internals.")
    optimizer: OptimizerTuning = _group(OptimizerTuning, "Trajectory optimizer internals.")
    refinement: RefineTuning = _group(RefineTuning, "Refinement pass internals.")
    caches: CacheSizes = _group(CacheSizes, "Cache sizes (time only, never a plan).")

    @property
    def path_margin(self) -> float:
        """The clearance Bi-RRT states keep: ``clearance + rrt_clearance`` (may be slightly negative)."""
        return self.clearance + self.rrt_clearance

    @property
    def opt_margin(self) -> float:
        """The clearance the optimizer keeps: ``clearance + collision_margin``."""
        return self.clearance + self.collision_margin

    def resolve_seed(self, seed: int | None) -> int:
        """A request's seed: its own when given and >= 0, else this ``seed``."""
        return int(seed) if seed is not None and seed >= 0 else int(self.seed)

    def with_overrides(self, overrides: dict[str, str]) -> "PlannerOptions":
        """Apply ``key: text`` overrides (as in a request); raise ``InvalidOverrideError``."""
        for key in overrides:
            if key not in FIELDS:
                raise InvalidOverrideError(_unknown("planner option", key, FIELDS))
        return self.with_values(dict(overrides))


def _unknown(what: str, key: str, fields) -> str:
    """The message for an unknown option: the known names nearest to it, not all of them (there
    are some two hundred; config/segman.yaml lists every one with its meaning)."""
    near = difflib.get_close_matches(str(key)[:200], sorted(fields), n=5, cutoff=0.5)
    return (f"unknown {what} '{shown(key)}' (known: {', '.join(near) + '; ' if near else ''}"
            f"all {len(fields)} in config/segman.yaml)")


# Every planner option by dotted name (groups flattened); the ROS node declares one parameter each.
FIELDS = leaf_fields(PlannerOptions)


def parse_option(key: str, value: Any) -> Any:
    """Convert and range-check one option value given as text or a native value."""
    if key not in FIELDS:
        raise InvalidOverrideError(_unknown("planner option", key, FIELDS))
    return _parse(key, FIELDS[key], value)


def _parse(key: str, field: dataclasses.Field, value: Any) -> Any:
    """One option value (text from a request, a ROS parameter value, plain data from a bag) as
    its field's type, range-checked; raises ``InvalidOverrideError`` naming the option. Strict:
    a boolean is true/false (or yes/no, on/off, 1/0 in any case), a number is never a boolean,
    a list has 1 to ``MAX_ITEMS`` values, a text at most ``MAX_TEXT_BYTES`` bytes."""
    default = field.default
    if isinstance(value, str) and len(value.encode("utf-8", "surrogatepass")) > MAX_TEXT_BYTES:
        raise InvalidOverrideError(f"option '{shown(key)}': a value of {len(value.encode('utf-8', 'surrogatepass'))} "
                                   f"bytes; at most {MAX_TEXT_BYTES}")
    try:
        if isinstance(default, str):
            if not isinstance(value, str):
                raise ValueError("not a string")
            parsed, numbers = value, ()
        elif isinstance(default, tuple):
            items = _items(value)
            if default and isinstance(default[0], str):
                if not all(isinstance(v, str) for v in items):
                    raise ValueError("not a list of strings")
                parsed, numbers = tuple(v.strip() if isinstance(value, str) else v for v in items), ()
            elif default and all(type(v) is int for v in default):
                parsed = numbers = tuple(_integer(v) for v in items)
            else:
                parsed = numbers = tuple(_number(v) for v in items)
        elif isinstance(default, bool):
            parsed, numbers = _boolean(value), ()
        elif isinstance(default, int):
            parsed = _integer(value)
            numbers = (parsed,)
        else:
            parsed = _number(value)
            numbers = (parsed,)
    except (TypeError, ValueError) as exc:
        raise InvalidOverrideError(f"option '{shown(key)}': cannot read {shown(repr(value))} as "
                                   f"{type(default).__name__} ({shown(exc)})") from None
    lo, hi = field.metadata["min"], field.metadata["max"]
    for n in numbers:
        if not math.isfinite(n):
            raise InvalidOverrideError(f"option '{shown(key)}': {n} is not finite")
        if (lo is not None and n < lo) or (hi is not None and n > hi):
            raise InvalidOverrideError(f"option '{shown(key)}': {n} is outside [{lo}, {hi}]")
    check = field.metadata.get("check")
    if check is not None:
        try:
            parsed = check(parsed)
        except ValueError as exc:
            raise InvalidOverrideError(f"option '{shown(key)}': {shown(repr(value))} {exc}") from None
    return parsed


def _items(value: Any) -> list:
    """The values of a list option: a list (or tuple), or its text ``[a, b]`` / ``a, b``."""
    if isinstance(value, str):
        items: Any = [v for v in value.strip().strip("[]").split(",") if v.strip()]
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        raise ValueError("not a list")
    if not items:
        raise ValueError("empty list")
    if len(items) > MAX_ITEMS:
        raise ValueError(f"{len(items)} values; at most {MAX_ITEMS}")
    return items


def _boolean(value: Any) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in BOOL_WORDS:
        return BOOL_WORDS[value.strip().lower()]
    raise ValueError("not true or false (nor yes/no, on/off, 1/0)")


def _integer(value: Any) -> int:
    if isinstance(value, bool):
        raise ValueError("a boolean is not an integer")
    if isinstance(value, float):
        if not value.is_integer():
            raise ValueError("not an integer")
        return int(value)
    return int(value.strip()) if isinstance(value, str) else int(value)


def _number(value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    return float(value.strip()) if isinstance(value, str) else float(value)


def two_names(value: tuple[str, ...]) -> tuple[str, ...]:
    """The agent's two joint names (``joint_names``): x, then y."""
    if len(value) != 2 or not all(v.strip() and v.isprintable() for v in value):
        raise ValueError("is not two non-empty names")
    return value


def directory(value: str) -> str:
    """A directory to write into (``bag_dir``): normalised (``bags/../out//`` -> ``out``);
    never empty, the file system root, or text with control characters."""
    if not value.strip():
        raise ValueError("is empty")
    if not value.isprintable():
        raise ValueError("contains a control character")
    normal = os.path.normpath(value)
    if not normal.strip("/"):
        raise ValueError("is the file system root")
    return normal


@dataclasses.dataclass(frozen=True)
class NodeOptions(_OptionsMixin):
    """Parameters of the ROS node itself (the planner's are PlannerOptions)."""

    joint_names: tuple[str, ...] = _opt(("agent_x", "agent_y"), "Names of the agent's two prismatic joints in the published trajectory.", read_only=True,
                                        check=two_names, constraints="a list of exactly 2 non-empty names (the x joint, then the y joint)")
    max_velocity: float = _opt(0.5, "Agent speed limit used to time the trajectory, m/s.", 0.01, 10.0)
    max_acceleration: float = _opt(1.0, "Agent acceleration limit used to time the trajectory, m/s^2.", 0.01, 100.0)
    frame_id: str = _opt("map", "Frame of the published trajectory and markers.", read_only=True)
    record: bool = _opt(True, "Record each plan to an MCAP bag under bag_dir.")
    bag_dir: str = _opt("bags", "Directory of the recorded bags (relative: to the working directory); set at start.",
                        check=directory, constraints="not empty, not the file system root; normalised")
    queue_size: int = _opt(0, "Requests that may wait while a plan runs; beyond that BUSY.", 0, 64)
    worker_start_timeout: float = _opt(20.0, "Time allowed for a planning worker process to start, s.", 1.0, 600.0)
    worker_memory_mb: int = _opt(3072, "Memory budget of the planning worker (address space, MB); a plan beyond it is INTERNAL and the worker is replaced.", 512, 65536)


NODE_FIELDS = leaf_fields(NodeOptions)

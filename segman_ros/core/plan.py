"""The planner's result: a time-stamped agent trajectory with the grasp state at every point.

Semantics (shared with the checker and the ROS layer):

* ``agent[i]`` is the agent's position at time ``times[i]`` (strictly increasing).
* ``carried[i]`` names the object attached to the agent at point ``i`` ("" for none) and
  ``offsets[i]`` its position minus the agent's. During the motion from point ``i`` to ``i + 1``
  the object moves with the agent only when both points carry it (with the same offset);
  otherwise every object stays where it is. A grasp is a zero-length motion from a point with
  nothing carried to one carrying the object (at the same agent position), a release the reverse.
* ``steps`` lists the pick-and-place cycles: the object, whether it was an obstacle relocation, the
  object's pose when grasped and when released, and the index range from the start of the pick
  approach through the release point.
* ``pick_and_place_count`` counts real grasp-and-release cycles (``len(steps)``);
  ``reference_pick_and_place_count`` counts the way the authors' code does (one per outer
  iteration, one per relocation, one per feasible subgoal segment), for comparison with the paper;
  the refinement pass (``refine.py``) takes off it the steps it removes (never below the real count).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Optional

import numpy as np

from .scene import Pose2D

NOMINAL_SPEED = 0.2   # m/s of the agent when stamping times (the ROS layer may re-time)
GRASP_TIME = 0.1      # s taken by a grasp or a release (a zero-length motion)
FORMAT_VERSION = 1


@dataclasses.dataclass
class PickPlaceStep:
    object_id: str
    obstacle_relocation: bool
    pick_pose: Pose2D
    place_pose: Pose2D
    first_point: int
    last_point: int

    def to_dict(self) -> dict:
        return {"object_id": self.object_id, "obstacle_relocation": self.obstacle_relocation,
                "pick_pose": _pose_dict(self.pick_pose), "place_pose": _pose_dict(self.place_pose),
                "first_point": self.first_point, "last_point": self.last_point}

    @staticmethod
    def from_dict(d: dict) -> "PickPlaceStep":
        return PickPlaceStep(d["object_id"], bool(d["obstacle_relocation"]), _pose(d["pick_pose"]),
                             _pose(d["place_pose"]), int(d["first_point"]), int(d["last_point"]))


@dataclasses.dataclass
class Statistics:
    rrt_calls: int = 0
    rrt_seconds: float = 0.0
    optimizer_calls: int = 0
    optimizer_iterations: int = 0
    optimizer_seconds: float = 0.0
    optimizer_build_seconds: float = 0.0   # building problem structures (once per process)
    straight_carries: int = 0              # rigid straight carries solved in closed form
    search_nodes_expanded: int = 0
    outer_iterations: int = 0
    feasible_segments: int = 0
    relocations: int = 0
    refine_merged: int = 0        # pick-and-places merged into the one before (refinement)
    refine_dropped: int = 0       # pick-and-places dropped as not needed (refinement)
    refine_straightened: int = 0  # carries replaced by straight rigid legs (refinement)
    refine_switched: int = 0      # side switches: the goal object carried further, the rest planned again (refinement)
    refine_split: int = 0         # runs of moves of one object with a small one cut into even moves (refinement)
    refine_rejected: int = 0      # refinement candidates the plan checker turned down
    refine_stopped: bool = False  # refinement stopped early, at its deadline reserve
    refine_bounded: bool = False  # corner merges and folds stopped at their bound (refinement.tries_per_move)
    refine_seconds: float = 0.0
    lattice_states: int = 0       # states the lattice carry search expanded; > 0: the plan is its
    phase_times: dict[str, float] = dataclasses.field(default_factory=dict)

    def add_rrt_call(self, seconds: float) -> None:
        self.rrt_calls += 1
        self.rrt_seconds += seconds

    def add_phase_time(self, phase: str, seconds: float) -> None:
        self.phase_times[phase] = self.phase_times.get(phase, 0.0) + seconds

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["phase_times"] = dict(self.phase_times)
        if not self.lattice_states:
            del d["lattice_states"]   # written for the lattice search's plans only: others' JSON is as before
        return d

    @staticmethod
    def from_dict(d: dict) -> "Statistics":
        names = {f.name for f in dataclasses.fields(Statistics)}
        return Statistics(**{k: (dict(v) if k == "phase_times" else v) for k, v in d.items() if k in names})


@dataclasses.dataclass
class Plan:
    scene_name: str
    seed: int
    times: np.ndarray        # (N,)
    agent: np.ndarray        # (N, 2)
    carried: list[str]       # N ids, "" for none
    offsets: np.ndarray      # (N, 2)
    steps: list[PickPlaceStep]
    statistics: Statistics
    reference_pick_and_place_count: int
    planning_time: float = 0.0
    goal_object: str = ""

    @property
    def pick_and_place_count(self) -> int:
        return len(self.steps)

    def __len__(self) -> int:
        return len(self.times)

    def object_path(self, object_id: str, start: tuple[float, float]) -> np.ndarray:
        """The object's position at every trajectory point, from its start position."""
        pos = np.empty((len(self.times), 2))
        cur = np.asarray(start, dtype=float)
        for i in range(len(self.times)):
            if self.carried[i] == object_id:
                cur = self.agent[i] + self.offsets[i]
            pos[i] = cur
        return pos

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        """Plain data for JSON. ``timing=False`` leaves out what depends on the machine's speed
        (planning time, seconds in the statistics): what remains is the same for the same seed."""
        stats = self.statistics.to_dict()
        if not timing:
            stats = {k: v for k, v in stats.items() if "seconds" not in k and k != "phase_times"}
        return {
            "format": FORMAT_VERSION,
            "scene": self.scene_name,
            "goal_object": self.goal_object,
            "seed": int(self.seed),
            **({"planning_time": float(self.planning_time)} if timing else {}),
            "pick_and_place_count": self.pick_and_place_count,
            "reference_pick_and_place_count": int(self.reference_pick_and_place_count),
            "trajectory": {
                "t": [float(v) for v in self.times],
                "x": [float(v) for v in self.agent[:, 0]],
                "y": [float(v) for v in self.agent[:, 1]],
                "carried": list(self.carried),
                "offset_x": [float(v) for v in self.offsets[:, 0]],
                "offset_y": [float(v) for v in self.offsets[:, 1]],
            },
            "steps": [s.to_dict() for s in self.steps],
            "statistics": stats,
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "Plan":
        tr = d["trajectory"]
        return Plan(
            scene_name=d["scene"], seed=int(d["seed"]),
            times=np.asarray(tr["t"], dtype=float),
            agent=np.column_stack([tr["x"], tr["y"]]).astype(float).reshape(-1, 2),
            carried=[str(c) for c in tr["carried"]],
            offsets=np.column_stack([tr["offset_x"], tr["offset_y"]]).astype(float).reshape(-1, 2),
            steps=[PickPlaceStep.from_dict(s) for s in d["steps"]],
            statistics=Statistics.from_dict(d.get("statistics", {})),
            reference_pick_and_place_count=int(d.get("reference_pick_and_place_count", 0)),
            planning_time=float(d.get("planning_time", 0.0)),
            goal_object=str(d.get("goal_object", "")),
        )


class TrajectoryBuilder:
    """Accumulates motions into a plan's arrays, stamping times at ``NOMINAL_SPEED``."""

    def __init__(self, start: tuple[float, float]):
        self.points: list[tuple[float, float]] = [(float(start[0]), float(start[1]))]
        self.carried: list[str] = [""]
        self.offsets: list[tuple[float, float]] = [(0.0, 0.0)]
        self.steps: list[PickPlaceStep] = []
        self._open: Optional[dict] = None   # the pick-and-place cycle in progress
        self._approach_start: Optional[int] = None

    @property
    def position(self) -> np.ndarray:
        return np.array(self.points[-1])

    @property
    def holding(self) -> str:
        return self.carried[-1]

    @property
    def last_index(self) -> int:
        return len(self.points) - 1

    def move(self, path) -> None:
        """Agent motion with the current grasp state (the path starts at the current position)."""
        path = np.asarray(path, dtype=float).reshape(-1, 2)
        if len(path) and np.hypot(*(path[0] - self.position)) > 1e-6:
            raise ValueError("a motion must start where the agent is")
        if self._open is None and self.holding == "" and self._approach_start is None:
            self._approach_start = self.last_index
        for x, y in path[1:]:
            if math.hypot(x - self.points[-1][0], y - self.points[-1][1]) <= 1e-9:
                continue
            self.points.append((float(x), float(y)))
            self.carried.append(self.carried[-1])
            self.offsets.append(self.offsets[-1])

    def grasp(self, object_id: str, offset, obstacle_relocation: bool, pick_pose: Pose2D) -> None:
        if self.holding:
            raise ValueError("already holding an object")
        first = self._approach_start if self._approach_start is not None else self.last_index
        self.points.append(self.points[-1])
        self.carried.append(object_id)
        self.offsets.append((float(offset[0]), float(offset[1])))
        self._open = {"object_id": object_id, "obstacle_relocation": obstacle_relocation,
                      "pick_pose": pick_pose, "first_point": first}
        self._approach_start = None

    def release(self, place_pose: Pose2D) -> None:
        if not self.holding or self._open is None:
            raise ValueError("nothing to release")
        last = self.last_index
        self.points.append(self.points[-1])
        self.carried.append("")
        self.offsets.append((0.0, 0.0))
        self.steps.append(PickPlaceStep(self._open["object_id"], self._open["obstacle_relocation"],
                                        self._open["pick_pose"], place_pose,
                                        self._open["first_point"], last))
        self._open = None

    def arrays(self) -> tuple[np.ndarray, np.ndarray, list[str], np.ndarray]:
        agent = np.array(self.points, dtype=float).reshape(-1, 2)
        times = np.zeros(len(agent))
        for i in range(1, len(agent)):
            d = float(np.hypot(*(agent[i] - agent[i - 1])))
            times[i] = times[i - 1] + (d / NOMINAL_SPEED if d > 1e-9 else GRASP_TIME)
        return times, agent, list(self.carried), np.array(self.offsets, dtype=float).reshape(-1, 2)


def _pose_dict(p: Pose2D) -> dict:
    return {"x": float(p.x), "y": float(p.y), "yaw": float(p.yaw)}


def _pose(d: dict) -> Pose2D:
    return Pose2D(float(d["x"]), float(d["y"]), float(d.get("yaw", 0.0)))

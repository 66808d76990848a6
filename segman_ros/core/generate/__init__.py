"""``segman generate``: puzzles solvable by construction (issue 11 item 5, issue 15 item 3).

A family designs a solved state (``common.Design``); ``scramble`` carries boxes out of it with
exactly checked real carries, each also passed through the plan checker; the reverse of the
scramble is the stored solution. See ``scramble.py`` for why that plan is valid.
"""
from __future__ import annotations

import dataclasses
import importlib
from typing import Optional

import numpy as np

from ..lattice.world import World
from ..options import PlannerOptions
from ..plan import Plan
from ..scene import Scene, validate_scene
from .scramble import GenerationError, scramble, solution_plan, to_scene

FAMILIES = ("grid", "rooms", "maze", "clutter", "warehouse")


@dataclasses.dataclass
class Generated:
    scene: Scene
    solution: Plan
    family: str
    seed: int
    options: dict
    attempts: int

    @property
    def pnp_bound(self) -> int:
        return self.solution.pick_and_place_count


def family_defaults(family: str) -> dict:
    return dict(importlib.import_module(f"{__name__}.{family}").DEFAULTS)


def generate(family: str, seed: int, options: Optional[dict] = None, name: Optional[str] = None,
             check: bool = True, max_attempts: int = 20) -> Generated:
    """One puzzle of ``family`` from ``seed`` (its own ``numpy.random.Generator``: same seed,
    same puzzle)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family '{family}' (known: {', '.join(FAMILIES)})")
    module = importlib.import_module(f"{__name__}.{family}")
    options = {k: v for k, v in (options or {}).items() if v is not None}
    rng = np.random.default_rng(seed)
    name = name or f"{family}_{seed:04d}"
    last = None
    for attempt in range(1, max_attempts + 1):
        d = module.design(rng, options)
        world = World(d.bounds, d.radius, d.h, d.anchor, d.walls, d.movables, d.goal_object, d.agent)
        d.spec.check = check
        try:
            scramble(world, d.goal, rng, d.spec, PlannerOptions())
        except GenerationError as exc:
            last = exc
            continue
        scene = to_scene(world, name, d.goal, title=f"{d.title} (seed {seed})")
        validate_scene(scene)
        plan = solution_plan(world, name)
        return Generated(scene, plan, family, seed, options, attempt)
    raise GenerationError(f"{family} seed {seed}: no puzzle in {max_attempts} attempts ({last})")

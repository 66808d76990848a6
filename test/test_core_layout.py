"""The core's layout: no import cycle between its modules; one bounded cache design owned by a planner."""
import ast
from pathlib import Path

import pytest

from segman_ros.core import planner
from segman_ros.core.caches import BoundedCache, PlannerCaches
from segman_ros.core.options import CacheSizes

CORE = Path(__file__).resolve().parents[1] / "segman_ros" / "core"


def _module(path: Path) -> str:
    parts = list(path.relative_to(CORE.parents[1]).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _graph() -> dict[str, set[str]]:
    mods = {_module(p): p for p in CORE.rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        base = m.split(".") if p.name == "__init__.py" else m.split(".")[:-1]
        for node in ast.walk(ast.parse(p.read_text())):  # every import, TYPE_CHECKING ones too
            names = []
            if isinstance(node, ast.ImportFrom):
                mod = (".".join(base[:len(base) - node.level + 1] + ([node.module] if node.module else []))
                       if node.level else (node.module or ""))
                names = [mod] + [f"{mod}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            graph[m] |= {n for n in names if n in mods and n != m}
    return graph


def test_no_import_cycle_in_the_core():
    graph = _graph()
    done: set[str] = set()

    def visit(m: str, trail: list[str]) -> None:
        if m in trail:
            pytest.fail("import cycle: " + " -> ".join(trail[trail.index(m):] + [m]))
        if m in done:
            return
        for n in sorted(graph[m]):
            visit(n, trail + [m])
        done.add(m)

    for m in sorted(graph):
        visit(m, [])


def test_bounded_cache_drops_the_least_recently_used():
    cache = BoundedCache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1          # "b" is now the least recently used
    assert cache.get_or_make("c", lambda: 3) == 3
    assert "b" not in cache and len(cache) == 2
    assert cache.get_or_make("a", lambda: 0) == 1
    with pytest.raises(ValueError):
        BoundedCache(0)


def test_a_planner_owns_its_caches_sized_by_the_options():
    caches = PlannerCaches(CacheSizes(wall_grids=3))
    assert caches.wall_grids.size == 3
    assert planner.Planner(caches).caches is caches
    assert planner.Planner().caches is not planner.default_planner().caches


def test_phase_two_is_the_explicit_default_of_both_entry_points():
    import inspect

    from segman_ros.core.phase2.obstacle_removal import remove_obstacles

    for fn in (planner.plan, planner.Planner.plan):
        assert inspect.signature(fn).parameters["obstacle_removal"].default is remove_obstacles
    assert "globals()" not in inspect.getsource(planner)

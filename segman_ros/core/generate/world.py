"""The generator's world model now lives in ``core.lattice.world`` (the planner's lattice carry
search uses it too); these names stay importable from here."""
from ..lattice.world import EPS, Lattice, Move, World, bfs, chain, near, point_box_dist, segment_box_dist, simplify  # noqa: F401

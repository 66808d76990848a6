"""Exact lattice models of worlds of axis-aligned boxes and a disc agent: the puzzle generator's
(``world``) and the planner's lattice carry search over them (``search``)."""

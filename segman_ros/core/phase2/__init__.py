"""Phase II: guided forward search for obstacle removal.

* ``obstacle_removal``: ``remove_obstacles``, phase II as the planner calls it
  (``phases.ObstacleRemoval``), and ``RemovalProblem``, the search's three callables built on
  phase I's machinery plus the execution of the winning relocations;
* ``warm_starts``: warm starts of a relocation's carry (straight line, or the carried pair's
  grid path);
* ``search/``: the search itself (subsets with preliminary elimination, DTW clustering, local
  occupancy grids, the forest search with node scores);
* ``freegrid``: free-space grids that answer the search's path and reach questions.
"""

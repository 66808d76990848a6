"""Phase II of SeGMan: guided forward search for obstacle removal (pure, never imports rclpy).

subsets    -- candidate obstacle subsets and their preliminary elimination, in batches
clustering -- path clipping, DTW distance, clusters and the subset score S_o
occupancy  -- local occupancy grids from geometry: S_x and placement candidates
forest     -- the forest search with the node score of eq. 2 (or the authors' variant)
callbacks  -- the interfaces to phase I (path planner, reachability, relocation) and feedback
"""
from .forest import ForestSearch, Relocation, SearchResult, forward_search

__all__ = ["ForestSearch", "Relocation", "SearchResult", "forward_search"]

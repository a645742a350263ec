"""Planning on the coarse map (paper IV-D): shortest paths, the heuristic vector, the tree
planner."""

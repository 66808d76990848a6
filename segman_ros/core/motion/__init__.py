"""Motion planning and optimization: the Bi-RRT (``rrt``, OMPL's RRTConnect with analytic
validity) and the KOMO-style trajectory optimizer (``optimizer``, CasADi/IPOPT, eq. 1)."""

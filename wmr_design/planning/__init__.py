"""Path planning on the overhead camera's map (paper 2.2) and the timing law (section 3).

- :mod:`wmr_design.planning.obstacles`   growing, merging and clipping the obstacles
- :mod:`wmr_design.planning.visibility`  visibility graph and its adjacency matrix
- :mod:`wmr_design.planning.astar`       A* over that graph: :func:`plan_path`, :class:`Plan`
- :mod:`wmr_design.planning.trajectory`  poly-line -> timed way-points, v_D, omega_D, eq 4

This package imports numpy, shapely and networkx only (never scipy or matplotlib at
import time).
"""

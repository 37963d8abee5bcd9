"""Planning: the problem model, the disk-geometry core and every planner.

``problem`` (sensors, regions, start/end), ``geometry`` (numba disk-geometry kernels: the one
coverage predicate and tolerance), ``boundaries`` (circle intersections and the boundary arcs
of the paper's cluster regions), ``ordering`` (TSP backends), ``clusters`` (Theorem 2),
``points_dp`` (the paper's K-candidate dynamic program), ``points_exact`` (exact points for a
fixed order, SOCP), ``search`` (the ``best`` route search), ``served`` (who is served where),
``stop`` (stopping criteria), ``solve`` (the single entry point) and ``result``.
"""

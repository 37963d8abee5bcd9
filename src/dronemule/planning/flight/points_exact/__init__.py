"""Exact collection points for a fixed visiting order (the inner problem of the close-enough TSP).

Given the order in which the UAV visits the sensors, the best place to meet each sensor's
communication disk is the solution of the convex problem

.. math::

    \\min_{u_1..u_M} \\|a-u_1\\| + \\sum_{i=1}^{M-1} \\|u_i-u_{i+1}\\| + \\|u_M-b\\|
    \\quad \\text{s.t.} \\quad \\|u_i-c_i\\| \\le r_i ,

a second-order cone program (SOCP). :func:`solve_points` solves it with a primal-dual
interior-point method whose Newton systems are banded, so that one iteration costs O(M) and
10-25 iterations are typical whatever M; a final sweep of exact one-point "reflection" moves
(:func:`reflection_point`) polishes the result without ever lengthening it.

Method
------
The SOCP is  ``min sum_j t_j  s.t.  (t_j, d_j) in Q^3,  (r_i, v_i) in Q^3``  with
``v_i = u_i - c_i`` (offset of waypoint ``i`` from its centre, which keeps precision for tiny
disks far from the origin), ``d_j = c_{j+1} + v_{j+1} - c_j - v_j`` the segments
(``u_0 = a``, ``u_{M+1} = b``) and ``Q^3`` the Lorentz cone. The solver is a Mehrotra
predictor-corrector method with Nesterov-Todd scaling, started from a feasible primal point
(the warm start or the centres, pulled into the disks) and a feasible dual point. Its normal
equations ``A' W^-2 A dx = rhs`` are formed with the ``t`` unknowns eliminated in closed form
(avoiding the cancellation of an explicit Schur complement), which leaves a 2M x 2M block
tridiagonal system in the waypoint offsets; it is solved by a band Cholesky factorisation
(numba) with one step of iterative refinement. The method stops when a bound on the distance to
the optimum (duality gap plus what the dual residual could hide) is below ``tol`` times the
length; on the rare degenerate instances where round-off stalls it above ``max(100 tol, 1e-6)``
a log-barrier path-following method (self-concordant, with ``t`` minimised out analytically)
takes over from its point. Disks of radius 0 (or numerically 0) pin their waypoint at the centre
and split the problem into independent pieces.

The scalar kernels (:func:`reflection_point`, :func:`reflection_points`) and the interior-point
kernels are compiled with numba (``cache=True``: the first call in a fresh checkout compiles
them, which takes some seconds).
"""

from .pieces import solve_points
from .reflection import reflection_point, reflection_points

__all__ = ["solve_points", "reflection_point", "reflection_points"]

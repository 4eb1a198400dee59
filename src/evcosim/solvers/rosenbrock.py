"""Modified Rosenbrock 2(3) of Shampine (``rosenbrock23``), the method of MATLAB's ode23s.

L. F. Shampine and M. W. Reichelt, "The MATLAB ODE suite", SIAM J. Sci. Comput.
18 (1997) 1-22, sec. 3. A linearly implicit one-step method of order 2 with an
embedded third-order error estimate (local error O(h^3), step control with
exponent 1/3), L-stable, one LU factorisation of W = I - h d J per attempt,
d = 1/(2 + sqrt 2). J = df/dy (n columns) and T = df/dt (one evaluation) are
formed by forward differences once per accepted point and counted in the right-
hand side evaluations. The derivative at the new point is the next step's F0
(FSAL), so each attempt costs 2 evaluations plus n + 1 for a new Jacobian. Dense
output is the cubic Hermite interpolant (third order) through both ends of the
step. The whole step loop (Jacobian, LU, solves) is compiled with numba.
"""

from __future__ import annotations

from ._compiled import CompiledSolver


class Rosenbrock23(CompiledSolver):
    name = "rosenbrock23"
    stiff = True
    method_file = "_kernel_ros23.py"

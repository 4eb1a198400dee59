"""Fixed-step classical Runge-Kutta method of order 4 (``rk4``).

The four-stage scheme of Kutta (1901), e.g. Hairer, Norsett & Wanner, *Solving
Ordinary Differential Equations I*, 2nd ed., Springer 1993, sec. II.1. Constant
step ``h`` (option ``h``, required); the last step is shortened to end exactly
at the last output time. The derivative at the new point is evaluated every step
(it is the next step's first stage), which gives a cubic Hermite dense output of
local order 4 for free: 4 right-hand side evaluations per step. No error
control: an unstable step (h beyond the stability limit, |h lambda| > 2.79 on the
real axis) shows up as non-finite values, reported as a failure. The whole step
loop is compiled with numba (see :mod:`evcosim.solvers._compiled`).
"""

from __future__ import annotations

from ._compiled import CompiledSolver


class RK4(CompiledSolver):
    name = "rk4"
    stiff = False
    method_file = "_kernel_rk4.py"
    fixed = True

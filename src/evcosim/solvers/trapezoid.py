"""TR-BDF2 (``trapezoid``): trapezoidal rule followed by BDF2, as in MATLAB's ode23tb.

R. E. Bank, W. M. Coughran, W. Fichtner, E. H. Grosse, D. J. Rose and R. K.
Smith, "Transient simulation of silicon devices and circuits", IEEE Trans. CAD 4
(1985) 436-451; M. E. Hosea and L. F. Shampine, "Analysis and implementation of
TR-BDF2", Appl. Numer. Math. 20 (1996) 21-37. Each step applies the implicit
trapezoidal rule over gamma h (gamma = 2 - sqrt 2) and the second-order backward
differentiation formula over the rest; the scheme is one-step, order 2 and
L-stable (the trapezoidal rule alone is only A-stable and rings on stiff
components). Written as a singly diagonally implicit RK method with an explicit
first stage, c = (0, gamma, 1), b = (w, w, d), d = gamma/2, w = sqrt(2)/4; the
embedded third-order weights ((1 - w)/3, (3w + 1)/3, d/3) give the error
estimate (local error O(h^3), exponent 1/3), filtered through W^-1 for stiff
robustness. Both implicit stages use simplified Newton with the same iteration
matrix W = I - d h J; J (forward differences, counted in the right-hand side
evaluations) is kept over steps and refreshed after a Newton failure, and W is
refactored only when h changes (steps change only by more than 20 %). Dense
output: cubic Hermite on each step. Compiled with numba like the other own
integrators.
"""

from __future__ import annotations

from ._compiled import CompiledSolver


class Trapezoid(CompiledSolver):
    name = "trapezoid"
    stiff = True
    method_file = "_kernel_trbdf2.py"

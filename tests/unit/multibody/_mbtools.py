"""Shared helpers of the multibody tests: integrate a system through the solver registry."""

import numpy as np

from evcosim.solvers.base import SolverOptions
from evcosim.solvers.registry import get_solver


def run(system, t_end, n_out=201, method="dop853", rtol=1e-10, atol=1e-2, project=True, u=None):
    """Integrate ``system`` from its y0 over [0, t_end]; returns the SolveResult.
    ``atol`` multiplies the per-state scales (1e-8 positions, 1e-6 velocities)."""
    if u is not None:
        system.set_inputs(u)
    prob = system.problem(project=project)
    res = get_solver(method).solve(prob, np.linspace(0.0, t_end, n_out),
                                   SolverOptions(rtol=rtol, atol=atol))
    assert res.success, res.message
    return res


def crossings(t, x, direction=-1):
    """Times where x crosses zero in ``direction`` (-1 downward), linear interpolation."""
    out = []
    for i in range(len(t) - 1):
        a, b = x[i], x[i + 1]
        if (direction < 0 and a > 0 >= b) or (direction > 0 and a < 0 <= b):
            out.append(t[i] + (t[i + 1] - t[i]) * a / (a - b))
    return np.array(out)

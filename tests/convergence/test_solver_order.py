"""Observed order of convergence of the suite's own integrators.

On a smooth nonlinear problem (forced Van der Pol-like oscillator, mild
nonlinearity) integrated in fixed-step mode with steps h, h/2, h/4, h/8, the
global error at t = 2 against a tight-tolerance DOP853 reference must decay with
slope log2(e(h)/e(h/2)) within ORDER_TOL of the theoretical order: 4 for rk4, 2
for rosenbrock23 and trapezoid (TR-BDF2). The adaptive methods run in fixed-step
mode by setting first_step = max_step = h and tolerances so loose that no step
is rejected. A second check: for the adaptive methods, the error follows the
tolerance (ten times tighter rtol gives a clearly smaller error).
"""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.dirname(__file__)))
from _odes import smooth  # noqa: E402

from evcosim.solvers.base import OdeProblem, SolverOptions  # noqa: E402
from evcosim.solvers.registry import get_solver  # noqa: E402

ORDER = {"rk4": 4.0, "rosenbrock23": 2.0, "trapezoid": 2.0}
ORDER_TOL = 0.25
T_END = 2.0


def problem():
    return OdeProblem(rhs=smooth, p=np.array([1.0]), y0=np.array([2.0, 0.0]))


@pytest.fixture(scope="module")
def reference():
    r = get_solver("dop853").solve(problem(), np.array([0.0, T_END]),
                                   SolverOptions(rtol=1e-13, atol=1e-13))
    assert r.status == "success"
    return r.y[-1]


def fixed_step_error(name, h, ref):
    if name == "rk4":
        o = SolverOptions(h=h)
    else:
        o = SolverOptions(rtol=1e3, atol=1e3, first_step=h, max_step=h)
    r = get_solver(name).solve(problem(), np.array([0.0, T_END]), o)
    assert r.status == "success"
    assert r.stats.n_rejected == 0
    assert r.stats.n_steps == pytest.approx(T_END / h, abs=1)
    return np.max(np.abs(r.y[-1] - ref))


@pytest.mark.parametrize("name", list(ORDER))
def test_observed_order(name, reference):
    hs = [0.04, 0.02, 0.01, 0.005] if name != "rk4" else [0.1, 0.05, 0.025, 0.0125]
    errs = np.array([fixed_step_error(name, h, reference) for h in hs])
    slopes = np.log2(errs[:-1] / errs[1:])
    assert np.all(np.abs(slopes - ORDER[name]) <= ORDER_TOL), (name, errs, slopes)


@pytest.mark.parametrize("name", ["rosenbrock23", "trapezoid"])
def test_error_follows_tolerance(name, reference):
    errs = []
    for rtol in (1e-4, 1e-5, 1e-6):
        r = get_solver(name).solve(problem(), np.array([0.0, T_END]),
                                   SolverOptions(rtol=rtol, atol=rtol))
        assert r.status == "success"
        errs.append(np.max(np.abs(r.y[-1] - reference)))
    # local error ~ tol, global error ~ tol (up to a modest factor) for these methods
    assert errs[0] > errs[1] > errs[2]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(ratios > 3.0), (errs, ratios)
    assert errs[2] < 100 * 1e-6

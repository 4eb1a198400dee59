"""Every registered integrator solves full-throttle and agrees with a tight reference.

Error measure: the largest deviation over the output times of each physical state
(Ia, If, U0, SOC, V, omega_f, s), relative to that state's largest magnitude;
the worst state counts. Each integrator runs at its default tolerance (rtol 1e-6)
or, for RK4, at a fixed step where it is stable; the stated bound is about 3x
what it was measured to reach, so a regression of the method shows.
"""

import numpy as np
import pytest

from evcosim.simulate import simulate
from evcosim.solvers.registry import SOLVERS

TOLERANCE = {
    "rk4": 2e-7,          # h = 1e-4 s, the step the reference study needed
    "rk45": 6e-5, "rk23": 1e-4, "dop853": 1e-3,
    "radau": 2e-4, "bdf": 3e-3, "lsoda": 1e-3,
    "cvode-bdf": 3e-3, "cvode-adams": 3e-3, "cvode-bdf-py": 3e-3, "cvode-adams-py": 3e-3,
    "rosenbrock23": 3e-3, "trapezoid": 3e-3,
}
STATES = ("Ia", "If", "U0", "SOC", "V", "omega_f", "s")


@pytest.fixture(scope="module")
def reference():
    return simulate("full-throttle", method="cvode-bdf", rtol=1e-12, atol=1e-5)


@pytest.mark.parametrize("method", list(SOLVERS))
def test_integrator_agrees_with_tight_reference(reference, method):
    kw = dict(h=1e-4) if method == "rk4" else {}
    r = simulate("full-throttle", method=method, **kw)
    assert r.status == "success", r.message
    assert np.array_equal(r.t, reference.t)
    names = [n for n in reference.columns if n.split(".")[-1] in STATES]
    err = max(np.max(np.abs(r[n] - reference[n])) / np.max(np.abs(reference[n])) for n in names)
    assert err < TOLERANCE[method], err
    st = r.summary["solver"]
    assert st["n_steps"] > 0 and st["n_rhs"] >= st["n_steps"]
    assert r.summary["energy_audit"]["relative_residual"] < 1e-3

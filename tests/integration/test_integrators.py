"""Every registered integrator solves full-throttle and agrees with a tight reference.

Error measure: the largest deviation over the output times of each physical state
(Ia, If, U0, SOC, V, omega_f, s), relative to that state's largest magnitude;
the worst state counts. Each integrator runs at its default tolerance (rtol 1e-6,
atol 1 x the states' scales) or, for RK4, at a fixed step where it is stable; the
bound is twice the measured figure (in the comments), so a regression of the
method shows. At these defaults the field current's absolute scale (1 mA on
0.4 A) sets the error of the implicit methods near 1e-3.
"""

import numpy as np
import pytest

from _audit import check_audit, integration_limit
from evcosim.simulate import simulate
from evcosim.solvers.registry import SOLVERS

TOLERANCE = {   # measured (worst state) -> bound
    "rk4": 1e-7,                                  # 5.0e-8 (If), h = 1e-4 s, the step the reference study needed
    "rk45": 4e-5, "rk23": 6e-5, "dop853": 7e-4,   # 1.8e-5, 2.8e-5, 3.2e-4 (omega_f)
    "radau": 1.2e-4, "bdf": 1.8e-3, "lsoda": 5e-4,    # 5.5e-5 (If), 8.6e-4 (If), 2.4e-4 (Ia)
    "cvode-bdf": 2e-3, "cvode-adams": 2.1e-3, "cvode-bdf-py": 2e-3, "cvode-adams-py": 2.1e-3,  # 9.8e-4, 1.04e-3 (If)
    "rosenbrock23": 1.9e-3, "trapezoid": 2e-3,    # 9.3e-4, 1.0e-3 (Ia)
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
    check_audit(r, *integration_limit(method, None, None, kw.get("h")))

"""Observed order of weak coupling: the co-simulation result converges to the
tight-coupling result as the macro step H shrinks, with global error O(H^(k+1))
for extrapolation order k, for Jacobi and Gauss-Seidel.

Both runs use tight integrator tolerances (rtol 1e-10, atol scales x 1e-6), so
the integration error (about 1e-7 in the norm below) is far below the coupling
error. Error norm: max over the output times of |V - V_tight| / (1 m/s) and
|Ia - Ia_tight| / (100 A). The observed order is log2(e(2H) / e(H)) on
H = 10, 5, 2.5 ms (full-throttle) and 40, 20, 10 ms (pedal-cycle, whose braking
phase has an error floor of about 3e-6 that finer steps reach); accepted within
ORDER_TOL = 0.35 of k + 1 on the finest pair. The pedal table's knots are
communication points with the extrapolation restarted there (the default), else
the kinks of the pedal ramps limit every order to 2.

Gauss-Seidel in the automatic (feedthrough) order steps the vehicle first; its
error is within 10 % of Jacobi's (the torques, which change fastest, are still
extrapolated). Stepping the powertrain first interpolates them and is several
times more accurate (the scenario default).
"""

import numpy as np
import pytest

from evcosim.simulate import simulate

TIGHT = ["solver.rtol=1e-10", "solver.atol=1e-6", "scenario.output_step_s=0.1"]
SCENARIOS = {"full-throttle": TIGHT, "pedal-cycle": TIGHT + ["scenario.t_end_s=16"]}
# pedal-cycle reaches the integration floor (about 3e-6) sooner: coarser steps
STEPS = {"full-throttle": (0.01, 0.005, 0.0025), "pedal-cycle": (0.04, 0.02, 0.01)}
SCHEMES = {"jacobi": ['coupling.scheme="jacobi"'],
           "gauss-seidel": ['coupling.scheme="gauss-seidel"', 'coupling.gs_order="auto"'],
           "gauss-seidel powertrain first": ['coupling.scheme="gauss-seidel"',
                                             'coupling.gs_order="powertrain-first"']}
ORDER_TOL = 0.35


def error(r, ref) -> float:
    return max(np.max(np.abs(r["vehicle.V"] - ref["vehicle.V"])),
               np.max(np.abs(r["powertrain.Ia"] - ref["powertrain.Ia"])) / 100.0)


@pytest.fixture(scope="module")
def references():
    return {name: simulate(name, base) for name, base in SCENARIOS.items()}


@pytest.fixture(scope="module")
def errors(references):
    out = {}
    for name, base in SCENARIOS.items():
        for scheme, settings in SCHEMES.items():
            for k in (0, 1, 2):
                for H in STEPS[name]:
                    r = simulate(name, base + ['scenario.coupling="weak"', f"coupling.order={k}",
                                               f"coupling.macro_step_s={H}"] + settings)
                    out[name, scheme, k, H] = error(r, references[name])
    return out


@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("k", [0, 1, 2])
def test_observed_order_is_k_plus_one(errors, name, scheme, k):
    e = [errors[name, scheme, k, H] for H in STEPS[name]]
    assert e[0] > e[1] > e[2], e                                  # converges as H shrinks
    order = np.log2(e[1] / e[2])
    assert abs(order - (k + 1)) <= ORDER_TOL, (e, order)


@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.parametrize("k", [0, 1, 2])
def test_gauss_seidel_not_less_accurate_than_jacobi(errors, name, k):
    for H in STEPS[name]:
        jacobi = errors[name, "jacobi", k, H]
        assert errors[name, "gauss-seidel", k, H] <= 1.10 * jacobi
        assert errors[name, "gauss-seidel powertrain first", k, H] < jacobi
        if k:
            assert errors[name, "gauss-seidel powertrain first", k, H] < 0.5 * jacobi

"""Weak coupling (co-simulation): master schemes on problems with known answers and
on the built-in scenarios.

Accuracy is measured against the tight-coupling run of the same scenario with the
same tight integrator tolerances (rtol 1e-10, atol scales x 1e-6), so that the
coupling error dominates; the error norm is max_t |V - V_ref| / (1 m/s) and
max_t |Ia - Ia_ref| / (100 A), whichever is larger.
"""

import functools
import json
import warnings

import numpy as np
import pytest

from evcosim.cli import main
from evcosim.coupling.weak import examples as ex
from evcosim.coupling.weak.master import CouplingWarning, Master, WeakOptions
from evcosim.coupling.weak.native import NativeUnit
from evcosim.errors import ModelError
from _scenarios import vehicle_scenarios
from evcosim.simulate import simulate
from evcosim.solvers.base import SolverOptions

TIGHT = ["solver.rtol=1e-10", "solver.atol=1e-6", "scenario.output_step_s=0.1"]
PEDAL16 = TIGHT + ["scenario.t_end_s=16"]   # launch, brake, cruise: the pedal ramps of the cycle


def weak(*settings):
    return ['scenario.coupling="weak"'] + list(settings)


def error(r, ref) -> float:
    return max(np.max(np.abs(r["vehicle.V"] - ref["vehicle.V"])) / 1.0,
               np.max(np.abs(r["powertrain.Ia"] - ref["powertrain.Ia"])) / 100.0)


@pytest.fixture(scope="module")
def pedal_ref():
    return simulate("pedal-cycle", PEDAL16)


# --- two-mass oscillator: stability limit of Jacobi with constant extrapolation ----

def critical_step() -> float:
    """Largest H with spectral radius of the Jacobi/ZOH one-step map <= 1 (bisection;
    the map is exact linear theory, independent of the master)."""
    rho = lambda H: np.max(np.abs(np.linalg.eigvals(ex.oscillator_jacobi0_map(H))))  # noqa: E731
    lo, hi = 1e-6, 1e-2
    assert rho(lo) < 1 < rho(hi)
    for _ in range(50):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if rho(mid) <= 1 else (lo, mid)
    return lo


@functools.lru_cache(maxsize=None)
def oscillator_run(H, t_end=1.0):
    """(t, d) of the master's Jacobi/ZOH run: d = x1 - x2, the stretch of the stiff
    coupling spring, at the communication points."""
    units, conns = ex.oscillator_units()
    res = Master(units, conns, WeakOptions(scheme="jacobi", order=0, H=H)).run(0.0, t_end)
    return res.t, res.outputs["m1"][:, 0] - res.outputs["m2"][:, 1]


def theory_run(t):
    """d at the times t from the exact one-step map, z_k+1 = Phi(t_k+1 - t_k) z_k
    (the last step of a run is shorter when H does not divide it)."""
    z = np.array([0.0, 0.0, 1e-3, 0.0])     # the example's start: x2 = 1 mm
    d = [z[0] - z[2]]
    for h in np.diff(t):
        z = ex.oscillator_jacobi0_map(h) @ z
        d.append(z[0] - z[2])
    return np.array(d)


def growth_per_second(t, d):
    """exp(slope / H) of a line fitted to log |d| at the local maxima of |d| over the
    second half of the run (where the dominant mode has taken over)."""
    a = np.abs(d[:-1])
    k = np.arange(a.size)
    peaks = [i for i in range(a.size // 2, a.size - 1) if a[i] >= a[i - 1] and a[i] >= a[i + 1]]
    H = t[1] - t[0]
    return np.exp(np.polyfit(k[peaks], np.log(a[peaks]), 1)[0] / H)


def test_oscillator_critical_step_is_the_documented_one():
    """H* = 0.60 ms (the documented figure; bisection gives 6.0005e-4 s)."""
    assert critical_step() == pytest.approx(6.0e-4, rel=1e-3)


@pytest.mark.parametrize("factor", [0.5, 0.95, 1.05, 2.0])
def test_oscillator_jacobi_zoh_follows_the_exact_one_step_map(factor):
    """The master's stretch equals the iterated exact map (measured 5.4e-6 of its
    largest value at H*/2, 1.8e-7 at 2 H*: the units' integration error); it decays
    over the run below H* and grows above it."""
    Hc = critical_step()
    t, d = oscillator_run(factor * Hc)
    th = theory_run(t)
    assert np.max(np.abs(d - th)) < 2e-5 * np.max(np.abs(th))
    n = d.size // 10
    first, last = np.max(np.abs(d[:n])), np.max(np.abs(d[-n:]))
    assert (last < first) if factor < 1 else (last > first)


def test_oscillator_growth_matches_the_spectral_radius():
    """At 2 H* the stretch grows rho(Phi)^(1/H) = 9.38 times per second: measured
    9.380 from the envelope of the second half (2e-4 off). The ratio of the
    largest stretch in the last and in the first tenth of the run is a different
    figure (7.65; the exact map's trajectory gives 7.71 too): the windows are
    0.9 s apart and the start is not in the dominant mode."""
    H = 2.0 * critical_step()
    t, d = oscillator_run(H)
    rho = np.max(np.abs(np.linalg.eigvals(ex.oscillator_jacobi0_map(H))))
    assert growth_per_second(t, d) == pytest.approx(rho ** (1.0 / H), rel=1e-3)
    assert rho ** (1.0 / H) == pytest.approx(9.38, abs=0.005)


# --- algebraic loop ----------------------------------------------------------------

def loop_units():
    a, b, conns = ex.algebraic_loop(ga=0.5, gb=0.8)
    o = SolverOptions(rtol=1e-10, atol=1e-6)
    return [NativeUnit("a", [a], options=o), NativeUnit("b", [b], options=o)], conns


def test_algebraic_loop_is_detected_reported_and_iterated():
    units, conns = loop_units()
    with pytest.warns(CouplingWarning, match=r"algebraic loop .*a\.y -> b\.u -> b\.y -> a\.u -> a\.y"):
        m = Master(units, conns, WeakOptions(scheme="jacobi", order=0, H=0.01, iteration_tol=1e-6))
    assert m.scheme == "iterated" and m.loops == [["a.y", "b.u", "b.y", "a.u", "a.y"]]
    res = m.run(0.0, 1.0)
    assert res.loops and "algebraic loop" in res.warnings[0]
    assert res.stats["nonconverged_steps"] == 0 and res.stats["max_iterations_used"] <= 20
    y_a = res.outputs["a"][:, 0]
    assert np.max(np.abs(y_a - np.exp(-res.t) / (1 - 0.4))) < 1e-5  # y_a = x / (1 - ga gb)


def test_algebraic_loop_can_be_refused():
    units, conns = loop_units()
    with pytest.raises(ModelError, match="algebraic loop"):
        Master(units, conns, WeakOptions(algebraic_loop="error"))


def test_no_loop_in_the_car_partition():
    with warnings.catch_warnings():
        warnings.simplefilter("error", CouplingWarning)
        r = simulate("full-throttle", weak("scenario.t_end_s=1"))
    assert r.summary["coupling"]["algebraic_loops"] == []


def test_iteration_nonconvergence_is_reported():
    units, conns = loop_units()
    with pytest.warns(CouplingWarning):
        m = Master(units, conns, WeakOptions(scheme="iterated", H=0.01, max_iterations=2,
                                             iteration_tol=1e-9))
    with pytest.warns(CouplingWarning, match="did not converge .* after 2 iterations"):
        res = m.run(0.0, 0.05)
    assert res.stats["nonconverged_steps"] == 5


# --- scenarios -----------------------------------------------------------------------

@pytest.mark.parametrize("name", [n for n in vehicle_scenarios() if not n.startswith("car")])
def test_every_built_in_scenario_runs_weakly(name):
    """Every built-in vehicle scenario but the 3D car's (whose weak runs are
    test_car_weak's, from the same partition) runs weakly and within 1 % of tight."""
    extra = ["scenario.t_end_s=20"] if name == "cycle" else ["scenario.t_end_s=3"]
    tight = simulate(name, extra)
    r = simulate(name, extra + weak("coupling.scheme=\"jacobi\"", "coupling.order=1",
                                     "coupling.macro_step_s=0.005"))
    assert r.ok, r.message
    assert list(r.columns) == list(tight.columns) and np.array_equal(r.t, tight.t)
    c = r.summary["coupling"]
    for key in ("scheme", "extrapolation_order", "macro_step_s", "macro_steps", "rejected_steps",
                "iterations", "energy_residual_J", "bond_energy_residual_J"):
        assert key in c
    assert c["scheme"] == "jacobi" and c["extrapolation_order"] == 1 and c["macro_steps"] > 0
    # measured up to 4.8e-4 (cycle, 20 s: most of it the bond mismatch)
    assert r.summary["energy_audit"]["relative_residual"] < 1e-3
    vk = [k for k in r.columns if k.endswith(".V")][0]
    assert np.max(np.abs(r[vk] - tight[vk])) < 0.01 * np.max(np.abs(tight[vk])) + 0.01
    json.dumps(r.summary)


def test_command_line_sets_the_coupling(tmp_path, capsys):
    code = main(["run", "full-throttle", "--set", "scenario.coupling=weak", "--set",
                 "coupling.scheme=iterated", "--set", "coupling.macro_step_s=0.02", "--set",
                 "scenario.t_end_s=2", "--out", str(tmp_path / "r"), "--quiet"])
    assert code == 0, capsys.readouterr().err
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["coupling"]["scheme"] == "iterated" and s["coupling"]["macro_step_s"] == 0.02
    assert s["coupling"]["macro_steps"] == 100 and s["coupling"]["iterations"] > 0


def test_iterated_is_closer_at_a_coarse_step(pedal_ref):
    H = "coupling.macro_step_s=0.04"
    plain = simulate("pedal-cycle", PEDAL16 + weak('coupling.scheme="jacobi"', "coupling.order=1", H))
    it = simulate("pedal-cycle", PEDAL16 + weak('coupling.scheme="iterated"', "coupling.order=1", H,
                                                "coupling.max_iterations=10"))
    c = it.summary["coupling"]
    assert c["nonconverged_steps"] == 0 and c["max_iterations_used"] <= 10
    # measured 4.70e-4 against 1.56e-3 (3.3 times), at most 2 repetitions per step
    assert c["max_iterations_used"] <= 2
    assert error(it, pedal_ref) < 0.35 * error(plain, pedal_ref)


def test_adaptive_meets_tolerance_with_fewer_steps(pedal_ref):
    tol = 1e-3
    scheme = ['coupling.scheme="gauss-seidel"', 'coupling.gs_order="auto"', "coupling.order=1"]
    fixed = {}
    for H in (0.04, 0.02, 0.01):
        r = simulate("pedal-cycle", PEDAL16 + weak(*scheme, f"coupling.macro_step_s={H}"))
        fixed[H] = (error(r, pedal_ref), r.summary["coupling"]["communication_points"])
    meets = [n for e, n in fixed.values() if e <= tol]
    assert meets and fixed[0.04][0] > tol, fixed   # 20 ms (800 points) is the coarsest that meets it
    r = simulate("pedal-cycle", PEDAL16 + weak(*scheme, "coupling.macro_step_s=0.001",
                                               'coupling.adaptive="defect"', "coupling.rtol=1e-4"))
    c = r.summary["coupling"]
    assert error(r, pedal_ref) <= tol
    assert c["communication_points"] < 0.6 * max(meets), (c, fixed)
    assert c["rejected_steps"] > 0 and c["H_min_used_s"] < 0.01 < c["H_max_used_s"]


def test_richardson_step_control_rolls_back_and_tightens(pedal_ref):
    errs = []
    for rtol, atol in (("1e-3", "1.0"), ("1e-5", "0.01")):
        r = simulate("pedal-cycle", PEDAL16 + ["scenario.t_end_s=3"] + weak(
            "coupling.order=1", "coupling.macro_step_s=0.001", 'coupling.adaptive="richardson"',
            f"coupling.rtol={rtol}", f"coupling.atol={atol}", "coupling.H_max_s=0.2"))
        c = r.summary["coupling"]
        assert r.ok and c["H_max_used_s"] <= 0.2 + 1e-12 and c["communication_points"] == 2 * c["macro_steps"]
        ref = pedal_ref
        n = r.t.size
        errs.append(max(np.max(np.abs(r["vehicle.V"] - ref["vehicle.V"][:n])),
                        np.max(np.abs(r["powertrain.Ia"] - ref["powertrain.Ia"][:n])) / 100))
    assert errs[1] < 0.3 * errs[0]


def test_nepce_reduces_the_coupling_energy_residual():
    base = PEDAL16 + weak('coupling.scheme="jacobi"', "coupling.order=0", "coupling.macro_step_s=0.02")
    plain = simulate("pedal-cycle", base).summary["coupling"]
    corr = simulate("pedal-cycle", base + ["coupling.nepce=true"]).summary["coupling"]
    # measured -1006 J -> -10.4 J (96 times less); exchanged-value estimate -993 J -> 2.2 J
    assert abs(corr["bond_energy_residual_J"]) < 0.015 * abs(plain["bond_energy_residual_J"])
    assert abs(corr["energy_residual_J"]) < 0.005 * abs(plain["energy_residual_J"])


def test_multirate_steps_a_unit_at_its_own_rate(pedal_ref):
    # the vehicle unit with RK4 taking one step per communication step: four
    # communication steps per macro step make it more accurate at the same H
    base = PEDAL16 + weak('coupling.scheme="jacobi"', "coupling.order=1", "coupling.macro_step_s=0.02",
                          'coupling.vehicle_method="rk4"')
    single = simulate("pedal-cycle", base)
    multi = simulate("pedal-cycle", base + ["coupling.vehicle_rate=4"])
    c = multi.summary["coupling"]
    assert c["rates"] == {"powertrain": 1, "vehicle": 4}
    assert c["units"]["vehicle"]["n_steps"] > 3.9 * single.summary["coupling"]["units"]["vehicle"]["n_steps"]
    assert error(multi, pedal_ref) < error(single, pedal_ref)


def test_other_integrators_and_parallel_jacobi(pedal_ref):
    short = ["scenario.t_end_s=3"]
    base = PEDAL16 + short + weak('coupling.scheme="jacobi"', "coupling.macro_step_s=0.01")
    ref = simulate("pedal-cycle", base)
    other = simulate("pedal-cycle", base + ['coupling.vehicle_method="rk45"'])
    assert other.summary["coupling"]["units"]["vehicle"]["method"] == "rk45"
    assert np.max(np.abs(other["vehicle.V"] - ref["vehicle.V"])) < 1e-4
    par = simulate("pedal-cycle", base + ["coupling.parallel=true"])
    assert np.array_equal(par["vehicle.V"], ref["vehicle.V"])

"""The 3D car under weak coupling (``scenario.coupling = "weak"``): the partition
(the steering driver inside the car's unit, no steering signal exchanged), the
compiled master loop serving it with the Python loop's numbers, every scheme of the
master running, and weak within its own measured coupling error of tight."""

import numpy as np
import pytest

from evcosim.coupling.weak import compiled
from evcosim.coupling.weak.master import Master, WeakOptions
from evcosim.coupling.weak.scenario import build_units
from evcosim.scenarios.build import build_model
from evcosim.simulate import simulate
from evcosim.solvers.base import SolverOptions

SC = "car-full-throttle"
# Integration error far below the coupling error: at these settings V(10 s) of the
# tight run differs from one at rtol 1e-11 by 1e-8 m/s. At the default tolerances
# every restart of a unit's integrator (one per macro step where an input jumps)
# adds up to its absolute tolerance (30 mA on the armature current), which hides
# the coupling error at small macro steps.
ACCURATE = ["solver.rtol=1e-9", "solver.atol=0.01"]


@pytest.fixture(scope="module")
def tight():
    return simulate(SC, ACCURATE)


def _weak(scheme, order, H, *more, t_end=None):
    over = ACCURATE + ["scenario.coupling=weak", f"coupling.scheme={scheme}", f"coupling.order={order}",
                       f"coupling.macro_step_s={H}", *more]
    return simulate(SC, over + ([f"scenario.t_end_s={t_end}"] if t_end else []))


def test_partition_keeps_the_steering_in_the_car_unit():
    model = build_model(SC, ["scenario.coupling=weak"])
    units, conns, bonds, _ = build_units(model, SolverOptions(), "cvode-bdf")
    pt, veh = units
    assert [s.name for s in veh.subsystems] == ["vehicle", "steering"]
    assert [s.name for s in pt.subsystems] == ["powertrain", "driver"]
    assert veh.inputs == ("vehicle.T_axle", "vehicle.T_brake_front", "vehicle.T_brake_rear")
    assert veh.feedthrough == ()                     # no algebraic loop across the units
    assert not any("steer" in s or "steer" in t for s, t in conns)
    assert bonds[0].effort == "vehicle.vehicle.T_axle"
    # the car's unit projects onto its loop constraints inside CVODE, which the compiled loop drives
    assert veh.assembly.problem().projection is not None
    for u in units:          # the integrators exist once set up
        u.setup(0.0)
    assert compiled.eligible(Master(units, conns, WeakOptions()))
    assert not compiled.eligible(Master(units, conns, WeakOptions(compiled=False)))
    for u in units:
        u.close()


def test_compiled_loop_gives_the_python_loops_numbers():
    runs = [simulate(SC, ["scenario.coupling=weak", "scenario.t_end_s=1", f"coupling.compiled={c}"])
            for c in ("true", "false")]
    for k in ("vehicle.V", "vehicle.pitch", "powertrain.Ia", "vehicle.Fz_fl"):
        assert np.array_equal(runs[0].columns[k], runs[1].columns[k]), k
    assert runs[0].summary["coupling"]["macro_steps"] == runs[1].summary["coupling"]["macro_steps"] == 100


@pytest.mark.parametrize("scheme, order, H", [("gauss-seidel", 2, 0.01), ("gauss-seidel", 1, 0.01)])
def test_weak_is_within_its_coupling_error_of_tight(tight, scheme, order, H):
    """The coupling error estimated from the weak runs alone (Richardson: the runs at
    H and H/2, global order k + 1) bounds the weak run's distance from tight, for
    the speed at 10 s and the armature current over the run (factor 1.5 for the
    part of the error not yet in the asymptotic regime)."""
    big, half = _weak(scheme, order, H), _weak(scheme, order, H / 2)
    q = 2.0 ** (order + 1)
    ref = tight.columns
    for key, pick in (("vehicle.V", lambda c: c[-1]), ("powertrain.Ia", lambda c: c)):
        err = np.max(np.abs(pick(big.columns[key]) - pick(ref[key])))
        est = np.max(np.abs(pick(big.columns[key]) - pick(half.columns[key]))) * q / (q - 1.0)
        assert err <= 1.5 * est, (key, err, est)
    assert abs(big.columns["vehicle.V"][-1] - ref["vehicle.V"][-1]) < 1e-3   # measured 1e-5, 4e-4
    assert big.summary["energy_audit"]["relative_residual"] < 1e-4          # measured 5e-6, 8e-6


@pytest.mark.parametrize("over", [["coupling.scheme=jacobi", "coupling.order=1"],
                                  ["coupling.scheme=iterated"],
                                  ["coupling.adaptive=richardson"], ["coupling.adaptive=defect"],
                                  ["coupling.scheme=jacobi", "coupling.order=1", "coupling.parallel=true"],
                                  ["coupling.powertrain_rate=4"]],
                         ids=lambda o: o[-1].replace("coupling.", ""))
def test_every_scheme_runs_the_car(tight, over):
    """2 s of the launch; the coupling errors of these schemes measured at 10 s with
    H = 0.01 s are at most 4.0e-3 m/s in V (Richardson's adaptive step, which takes
    large steps)."""
    t_end = 2.0
    w = simulate(SC, ACCURATE + ["scenario.coupling=weak", f"scenario.t_end_s={t_end}", *over])
    assert w.status == "success"
    i = int(np.searchsorted(tight.t, t_end))
    assert abs(w.columns["vehicle.V"][-1] - tight.columns["vehicle.V"][i]) < 5e-3
    assert w.summary["coupling"]["macro_steps"] > 0

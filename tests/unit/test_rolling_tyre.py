"""The longitudinal car rolling without slip (``vehicle.tyre = "rolling"``) against
closed-form motions, then its energy balance, and the settings it refuses."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from evcosim.errors import ConfigError
from evcosim.vehicle import longitudinal

J_DRIVELINE = 0.4   # kg m^2 at the axle


def car(**changes):
    v = dict(longitudinal.SCHEMA.defaults(), tyre="rolling", **changes)
    return v, longitudinal.build(v, driveline_inertia=J_DRIVELINE)


def integrate(sub, u, t_end, v0):
    x0 = sub.x0.copy()
    x0[sub.states.index("V")] = v0
    u = np.asarray(u, float)

    def f(t, x):
        dx = np.zeros_like(x)
        sub.derivatives(t, x, u, sub.params, dx)
        return dx

    return solve_ivp(f, (0.0, t_end), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)


def equivalent_mass(v):
    return v["mass_kg"] + (4.0 * v["wheel_inertia_kgm2"] + J_DRIVELINE) / v["wheel_radius_m"] ** 2


def test_coasting_against_drag_alone_follows_the_closed_form():
    """f0 = 0: m_e dV/dt = -k V^2, so V(t) = V0 / (1 + k V0 t / m_e), s(t) = (m_e / k) ln(1 + k V0 t / m_e)."""
    v, sub = car(f0=0.0)
    k = 0.5 * v["air_density_kgm3"] * v["Cx"] * v["frontal_area_m2"]
    me, V0, T = equivalent_mass(v), 30.0, 60.0
    sol = integrate(sub, (0.0, 0.0, 0.0), T, V0)
    V, s = sol.y[sub.states.index("V"), -1], sol.y[sub.states.index("s"), -1]
    assert V == pytest.approx(V0 / (1.0 + k * V0 * T / me), rel=1e-10)
    assert s == pytest.approx(me / k * math.log(1.0 + k * V0 * T / me), rel=1e-10)


def test_constant_torque_against_rolling_resistance_accelerates_uniformly():
    """Cx = 0: m_e dV/dt = T / r - f0 m g (tanh(V / v_eps) = 1 to 1e-300 from 5 m/s)."""
    v, sub = car(Cx=0.0)
    T, V0, t_end = 400.0, 5.0, 10.0
    a = (T / v["wheel_radius_m"] - v["f0"] * v["mass_kg"] * v["g_mps2"]) / equivalent_mass(v)
    sol = integrate(sub, (T, 0.0, 0.0), t_end, V0)
    assert sol.y[sub.states.index("V"), -1] == pytest.approx(V0 + a * t_end, rel=1e-11)
    assert sol.y[sub.states.index("s"), -1] == pytest.approx(V0 * t_end + 0.5 * a * t_end ** 2, rel=1e-11)


def test_braking_torques_stop_the_car_at_the_closed_form_distance():
    """Front torque Tb (by the wheels) and rear Tb: deceleration 2 Tb / (r m_e) plus the road load."""
    v, sub = car(Cx=0.0, f0=0.0)
    Tb, V0 = 600.0, 20.0
    a = 2.0 * Tb / (v["wheel_radius_m"] * equivalent_mass(v))
    t_stop = V0 / a
    sol = integrate(sub, (0.0, Tb, Tb), 0.9 * t_stop, V0)
    assert sol.y[sub.states.index("V"), -1] == pytest.approx(V0 - a * 0.9 * t_stop, rel=1e-9)


def test_the_energy_balance_closes():
    """Axle work = kinetic + potential energy change + aero + rolling + brakes, on a grade."""
    v, sub = car(grade_percent=3.0)
    sol = integrate(sub, (900.0, 100.0, 150.0), 20.0, 10.0)
    x = sol.y[:, -1]
    outs = np.zeros(len(sub.outputs))
    sub.outputs_fn(20.0, x, np.array([900.0, 100.0, 150.0]), sub.params, outs)
    e = dict(zip(sub.states, x))
    kin0 = 0.5 * equivalent_mass(v) * 10.0 ** 2
    booked = (outs[sub.outputs.index("E_kin")] - kin0 + outs[sub.outputs.index("E_pot")]
              + e["E_aero"] + e["E_roll"] + e["E_brake"])
    assert booked == pytest.approx(e["E_drive"], rel=1e-10)
    assert outs[sub.outputs.index("omega_axle")] == pytest.approx(e["V"] / v["wheel_radius_m"], rel=1e-15)


@pytest.mark.parametrize("key, value", [("mu", 0.5), ("tyre_B", 12.0), ("cg_height_m", 0.6)])
def test_a_slip_tyre_setting_with_the_rolling_tyre_is_refused(key, value):
    with pytest.raises(ConfigError, match=f"vehicle.{key}.*only the slip tyre"):
        car(**{key: value})


def test_the_rolling_tyre_on_udds_saves_the_slip_tyres_slip_loss():
    """The two tyres on UDDS follow the same trace (their road-load energies agree to
    1e-4); the battery energy they differ by is the slip tyre's slip loss, carried
    back through the drive's efficiency (within 0.9 to 1.2 times it); the rolling
    tyre closes its audit."""
    from evcosim.simulate import simulate
    slip, rolling = simulate("cycle"), simulate("cycle", "vehicle.tyre=rolling")
    for k in ("E_aero", "E_roll", "s"):
        assert rolling[f"vehicle.{k}"][-1] == pytest.approx(slip[f"vehicle.{k}"][-1], rel=1e-4)
    e_batt = [float(r["powertrain.E_term_out"][-1] - r["powertrain.E_term_in"][-1]) for r in (slip, rolling)]
    saved = (e_batt[0] - e_batt[1]) / slip["vehicle.E_slip"][-1]
    assert 0.9 < saved < 1.2
    assert rolling.summary["energy_audit"]["relative_residual"] < 1e-4
    assert "rolling without slip" in rolling.summary["layout"]

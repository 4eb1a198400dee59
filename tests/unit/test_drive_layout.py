"""Front- and rear-wheel drive with a central motor (``powertrain.driven_axle``) on the
longitudinal car, against the static axle loads and the Magic Formula's peak."""

import math

import numpy as np
import pytest

from evcosim.errors import ConfigError
from evcosim.simulate import simulate
from evcosim.vehicle import longitudinal

VEH = longitudinal.SCHEMA.defaults()


@pytest.mark.parametrize("axle", ["front", "rear"])
def test_the_driven_axle_carries_its_static_load_and_its_own_brake(axle):
    """On a 5 % grade: F_z,f = m g (cos l_r / L - sin h / L), F_z,r = m g (cos l_f / L +
    sin h / L); the driven axle's brake torque acts on its spin, the other's as a force."""
    v = dict(VEH, grade_percent=5.0)
    sub = longitudinal.build(v, driveline_inertia=0.4, driven_axle=axle)
    th = math.atan(0.05)
    m, g, L, lf, h, r = 1500.0, 9.81, 2.6, 1.1, 0.55, v["wheel_radius_m"]
    fz_f = m * g * (math.cos(th) * (L - lf) / L - math.sin(th) * h / L)
    fz_r = m * g * (math.cos(th) * lf / L + math.sin(th) * h / L)
    x = np.zeros(len(sub.states))
    x[1], x[2] = 10.0, 10.0 / r
    u = np.array([0.0, 300.0, 120.0])            # T_axle, T_brake_front, T_brake_rear
    Fx, Fz, kappa, Fa, Fr, Fg, Fbr, Tbs = longitudinal.forces(x, u, sub.params)
    assert Fz == pytest.approx(fz_f if axle == "front" else fz_r, rel=1e-12)
    spin, force = (300.0, 120.0) if axle == "front" else (120.0, 300.0)
    assert Tbs == pytest.approx(spin * math.tanh(10.0 / r / 0.5), rel=1e-12)
    assert Fbr == pytest.approx(force / r * math.tanh(10.0 / 0.01), rel=1e-12)
    out = np.zeros(len(sub.outputs))
    sub.outputs_fn(0.0, x, u, sub.params, out)
    assert out[sub.outputs.index("Fz_front")] == pytest.approx(fz_f, rel=1e-12)


def test_a_low_mu_launch_is_limited_by_the_driven_axles_load():
    """mu = 0.2, full throttle: the wheel spins up through the Magic Formula's peak,
    where the tyre passes mu F_z of the driven axle (D = 1): 1698 N at the front, 1245 N
    at the rear, within 0.5 %."""
    m, g, L, lf = 1500.0, 9.81, 2.6, 1.1
    for axle, share in (("front", (L - lf) / L), ("rear", lf / L)):
        r = simulate("full-throttle", [f"powertrain.driven_axle={axle}", "vehicle.mu=0.2", "scenario.t_end_s=1",
                                       "scenario.output_step_s=0.0005"], rtol=1e-8)
        assert r["vehicle.Fx"].max() == pytest.approx(0.2 * m * g * share, rel=5e-3), axle
        assert r["vehicle.slip"].max() > 0.3                       # it spins past the peak


def test_rear_wheel_drive_regenerates_into_the_rear_axles_share():
    """Series blending on the driven axle: with rear-wheel drive the front brakes take
    their whole share by friction and regeneration serves the rear's smaller share
    (0.3 of the brake torque against 0.7), so it regenerates less; both close the audit."""
    fwd, rwd = simulate("pedal-cycle"), simulate("pedal-cycle", ["powertrain.driven_axle=rear"])
    braking = rwd["driver.brake"] > 0.0
    T_req = rwd["driver.brake"] * 6000.0
    np.testing.assert_allclose(rwd["powertrain.T_brake_front"][braking], 0.7 * T_req[braking], rtol=1e-9)
    assert np.all(rwd["powertrain.T_brake_rear"][braking] <= 0.3 * T_req[braking] + 1e-9)
    assert 0.0 < rwd.summary["figures"]["regenerated_energy_kWh"] < fwd.summary["figures"]["regenerated_energy_kWh"]
    assert "driven (rear) axle" in rwd.summary["layout"]


def test_rear_drive_on_a_model_without_axles_is_refused():
    with pytest.raises(ConfigError, match="not read by the bench") as e:
        simulate("bench", ["powertrain.driven_axle=rear"])
    assert e.value.key == "powertrain.driven_axle"


def test_all_wheel_drive_accelerates_as_the_rigid_car_once_the_slip_settles():
    """driven_axle = "both", 400 N m at the axle on dry road, no drag: once the slips
    settle, dV/dt = (T / r - f0 m g) / (m + (4 J_w + J_dl) / r^2), the rigid car's,
    to 1e-4; each axle takes half the torque: J_a dw/dt + Fx r = T / 2 on both."""
    from scipy.integrate import solve_ivp
    v = dict(VEH, Cx=0.0)
    J_dl = 0.4
    sub = longitudinal.build(v, driveline_inertia=J_dl, driven_axle="both")
    r, m, T = v["wheel_radius_m"], v["mass_kg"], 400.0
    u = np.array([T, 0.0, 0.0])
    x0 = sub.x0.copy()
    x0[1], x0[2], x0[3] = 5.0, 5.0 / r, 5.0 / r

    def f(t, x):
        dx = np.zeros_like(x)
        sub.derivatives(t, x, u, sub.params, dx)
        return dx

    sol = solve_ivp(f, (0.0, 8.0), x0, method="Radau", rtol=1e-10, atol=1e-10)
    x = sol.y[:, -1]
    dx = f(0.0, x)
    a = (T / r - v["f0"] * m * v["g_mps2"]) / (m + (4 * v["wheel_inertia_kgm2"] + J_dl) / r ** 2)
    assert dx[1] == pytest.approx(a, rel=1e-4)
    out = np.zeros(len(sub.outputs))
    sub.outputs_fn(0.0, x, u, sub.params, out)
    Ja = 2 * v["wheel_inertia_kgm2"] + J_dl / 2
    for k, fx in ((2, "Fx_front"), (3, "Fx_rear")):
        assert Ja * dx[k] + out[sub.outputs.index(fx)] * r == pytest.approx(T / 2, rel=1e-12)
    assert out[sub.outputs.index("omega_axle")] == pytest.approx(0.5 * (x[2] + x[3]), rel=1e-15)


def test_all_wheel_drive_on_low_mu_passes_more_than_either_single_axle():
    """mu = 0.2: the open centre differential gives each axle half the torque, so the
    car pulls more than front- or rear-wheel drive but less than mu m g; its audit
    closes."""
    runs = {a: simulate("full-throttle", [f"powertrain.driven_axle={a}", "vehicle.mu=0.2", "scenario.t_end_s=3"])
            for a in ("front", "rear", "both")}
    v3 = {a: r["vehicle.V"][-1] for a, r in runs.items()}
    assert v3["both"] > v3["front"] > v3["rear"]
    assert runs["both"]["vehicle.Fx"].max() < 0.2 * 1500 * 9.81
    assert runs["both"].summary["energy_audit"]["relative_residual"] < 1e-4

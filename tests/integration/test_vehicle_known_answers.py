"""The whole car, through the scenario machinery, against closed-form answers:
coast-down (arctan law), a constant-speed cruise's energy (F v t), the field
current during the coast (the smooth field-weakening law's first-order lag), the
series brake blending and the source pedal law on the pedal cycle.

Expected values are computed here from the scenario's parameters, not from the
model's own outputs.
"""

import math

import numpy as np
import pytest

from evcosim.simulate import simulate

# zero pedals: with the regenerative law the armature voltage equals the back-emf,
# so no armature current flows and the motor gives no torque (the rotor still
# spins with the wheels: its inertia is part of the coasting mass)
COAST = ["pedals.schedule=table", "pedals.points=[[0.0, 0.0, 0.0]]", "scenario.output_step_s=0.5"]
TIGHT = dict(method="cvode-bdf", rtol=1e-10, atol=1e-6)


def road_load_constants(cfg):
    """(F0 [N], c [N s^2/m^2], m_eff [kg]) of m_eff dV/dt = -(F0 + c V^2) for the
    car rolling without slip: every rotating inertia reflected to the road,
    m_eff = m + (4 J_wheel + J_motor ig^2) / r^2."""
    v, mo, tr = cfg["vehicle"], cfg["motor"], cfg["transmission"]
    th = math.atan(v["grade_percent"] / 100.0)
    m, g, r = v["mass_kg"], v["g_mps2"], v["wheel_radius_m"]
    F0 = v["f0"] * m * g * math.cos(th) + m * g * math.sin(th)
    c = 0.5 * v["air_density_kgm3"] * v["Cx"] * v["frontal_area_m2"]
    m_eff = m + (4.0 * v["wheel_inertia_kgm2"] + mo["J_kgm2"] * tr["ratio"] ** 2) / r ** 2
    return F0, c, m_eff


def coast_down(t, V0, F0, c, m_eff):
    """V(t) = a tan(atan(V0 / a) - k t), s(t) = (m_eff / c) ln(cos(atan(V0 / a) - k t) / cos(atan(V0 / a))),
    a = sqrt(F0 / c), k = sqrt(F0 c) / m_eff (until the stop)."""
    a, k = math.sqrt(F0 / c), math.sqrt(F0 * c) / m_eff
    th0 = math.atan(V0 / a)
    return a * np.tan(th0 - k * t), (m_eff / c) * np.log(np.cos(th0 - k * t) / math.cos(th0))


@pytest.mark.parametrize("V0, grade", [(30.0, 0.0), (25.0, 2.0)])
def test_coast_down_follows_the_arctan_law(V0, grade):
    """Measured agreement over 60 s: 1.3e-6 and 1.7e-6 of V0 in speed, 6e-7 and
    1e-6 of the distance (the quasi-static tyre slip that decelerates the driven
    wheels moves m_eff by about 1e-6); asserted at 2e-5. A 1 % error in the drag
    coefficient moves the speed by 1.1e-3 to 1.8e-3 of V0."""
    r = simulate("full-throttle", COAST + [f"vehicle.v0_mps={V0}", f"vehicle.grade_percent={grade}",
                                           "scenario.t_end_s=60"], **TIGHT)
    assert r.status == "success", r.message
    F0, c, m_eff = road_load_constants(r.model.config)
    V, s = coast_down(r.t, V0, F0, c, m_eff)
    assert np.max(np.abs(r["vehicle.V"] - V)) < 2e-5 * V0
    assert np.max(np.abs(r["vehicle.s"] - s)) < 2e-5 * s[-1]
    assert r["vehicle.V"][-1] < 0.8 * V0                     # a real coast, far from the start
    # the model's own road-load outputs obey the law at the speeds it reached
    Vm = r["vehicle.V"]
    np.testing.assert_allclose(r["vehicle.F_aero"], c * Vm * np.abs(Vm), rtol=1e-12)
    th = math.atan(grade / 100)
    np.testing.assert_allclose(r["vehicle.F_roll"] + r["vehicle.F_grade"],
                               0.012 * 1500 * 9.81 * math.cos(th) * np.tanh(Vm / 0.01) + 1500 * 9.81 * math.sin(th),
                               rtol=1e-12)
    # the motor is idle: no armature current, no torque
    assert np.max(np.abs(r["powertrain.Ia"])) < 1e-6 and np.max(np.abs(r["powertrain.Tm"])) < 1e-6


def test_field_current_follows_the_smooth_weakening_law_while_coasting():
    """Above the base speed the smooth law drives If to If_ref = If0 n_base / nm with
    dIf/dt = (If_ref - If) / T, T = 1 / (Rf / Lf + 1 / tau_f) (0.154 s); the speed
    falls slowly, so If = If_ref - T dIf_ref/dt + T^2 d2If_ref/dt2 + O(T^3). Measured
    2.7e-7 A after 3 s (the start is a step from If0 = 0.4 A, decayed by then);
    asserted at 1e-6 A, against |If - If_ref| up to 4.9e-4 A."""
    r = simulate("full-throttle", COAST + ["vehicle.v0_mps=30", "scenario.t_end_s=30",
                                           "scenario.output_step_s=0.05"], **TIGHT)
    assert r.ok, r.message
    cfg = r.model.config
    nm = r["powertrain.nm_rpm"]
    assert nm.min() > cfg["controller"]["fw_base_speed_rpm"]      # weakened throughout
    If_ref = cfg["motor"]["If0_A"] * cfg["controller"]["fw_base_speed_rpm"] / nm
    T = 1.0 / (cfg["motor"]["Rf_ohm"] / cfg["motor"]["Lf_H"] + 1.0 / cfg["controller"]["tau_field_s"])
    d1 = np.gradient(If_ref, r.t)
    lagged = If_ref - T * d1 + T * T * np.gradient(d1, r.t)
    late = r.t > 3.0
    assert np.max(np.abs(r["powertrain.If"][late] - lagged[late])) < 1e-6


def _constant_cycle(tmp_path, v, t_end):
    f = tmp_path / "constant.csv"
    f.write_text(f"time_s,speed_mps\n0,{v}\n{t_end},{v}\n")
    return str(f)


@pytest.mark.parametrize("v", [15.0, 30.0])
def test_cruise_energy_is_road_load_times_distance(tmp_path, v):
    """The cycle driver holding a constant speed from a start at that speed: the
    drag and rolling energies are c v^3 t and F0 v t, the axle work their sum plus
    the tyre slip loss, the distance v t. Measured: after the first 20 s (the
    driver settles from a start with no armature current) the speed stays within
    1.1e-5 v; the drag, rolling and axle energies agree to 7.5e-5 at worst (the
    start transient); asserted at 3e-5 v and 3e-4 (a 1 % coefficient error is 33
    times that). The tyre slip takes 0.2 to 0.4 % of the axle work."""
    T = 200.0
    r = simulate("cycle", [f"driver.cycle={_constant_cycle(tmp_path, v, T)}", f"vehicle.v0_mps={v}",
                           "scenario.output_step_s=0.5"], **TIGHT)
    assert r.status == "success", r.message
    F0, c, _ = road_load_constants(r.model.config)
    assert np.max(np.abs(r["vehicle.V"][r.t > 20.0] - v)) < 3e-5 * v
    terms = r.summary["energy_audit"]["terms_J"]
    assert terms["vehicle: aerodynamic drag"] == pytest.approx(c * v ** 3 * T, rel=3e-4)
    assert terms["vehicle: rolling resistance"] == pytest.approx(F0 * v * T, rel=3e-4)
    axle = r["powertrain.E_axle_out"][-1]
    slip = terms["vehicle: tyre slip loss"]
    assert 0 < slip < 1e-2 * axle
    assert axle == pytest.approx((F0 + c * v ** 2) * v * T + slip, rel=3e-4)
    assert r["vehicle.s"][-1] == pytest.approx(v * T, rel=3e-4)


def test_series_brake_blending_on_the_pedal_cycle():
    """Brake pedal b asks for the wheel torque b T_max: the rear axle takes
    (1 - front_share) b T_max by friction, the front share is served by
    regeneration first and friction makes up the rest (exactly, where friction
    acts at all). Pedal-cycle, default settings."""
    r = simulate("pedal-cycle")
    ct = r.model.config["controller"]
    req = r["driver.brake"] * ct["brake_torque_max_Nm"]
    share = ct["brake_front_share"]
    np.testing.assert_allclose(r["powertrain.T_brake_rear"], (1 - share) * req, rtol=1e-14, atol=1e-12)
    regen = np.maximum(-r["powertrain.T_axle"], 0.0)
    front = r["powertrain.T_brake_front"]
    acts = front > 0
    assert acts.sum() > 100
    np.testing.assert_allclose(front[acts] + regen[acts], share * req[acts], rtol=1e-12)
    assert np.all(front[~acts] == 0.0) and np.all(regen[~acts] >= share * req[~acts] - 1e-9)
    braking = (req > 0) & (r["vehicle.speed_kmh"] > 2 * ct["regen_cutoff_kmh"])
    assert np.mean(regen[braking] > 0) > 0.9               # regeneration works where it may


def test_source_pedal_law_is_gas_minus_brake_on_the_pedal_cycle():
    r = simulate("pedal-cycle", ["controller.pedal_law=source"])
    np.testing.assert_allclose(r["powertrain.alpha"], r["driver.gas"] - r["driver.brake"], rtol=0, atol=1e-15)
    assert np.all(r["powertrain.T_brake_front"] == 0.0) and np.all(r["powertrain.T_brake_rear"] == 0.0)

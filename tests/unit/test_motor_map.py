"""The efficiency-map machine against answers computed here: the shipped map against
FASTSim's published curve, the machine's power against the documented law with an
independent interpolator, the torque command, bad map files, and runs that close
their audit and reach the map's envelope."""

import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from evcosim.components import motor_map
from evcosim.errors import ConfigError

MAP = motor_map.load_map("fastsim-50kw")
RPM = math.pi / 30.0

# FASTSim's motor efficiency over output-power fraction (NREL FASTSim, parameters.py)
FRACTION = [0.0, 0.02, 0.04, 0.06, 0.08, 0.10, 0.20, 0.40, 0.60, 0.80, 1.00]
LARGE = [0.83, 0.85, 0.87, 0.89, 0.90, 0.91, 0.93, 0.94, 0.94, 0.93, 0.92]
SMALL = [0.12, 0.16, 0.21, 0.29, 0.35, 0.42, 0.75, 0.92, 0.93, 0.93, 0.92]


def fastsim_eta(fraction, p_max_kw=50.0):
    f = (p_max_kw - 7.5) / (75.0 - 7.5)
    curve = [f * (a + 0.01) + (1.0 - f) * b for a, b in zip(LARGE, SMALL)]
    return np.interp(fraction, FRACTION, curve)


def test_the_shipped_map_is_fastsims_curve_over_power_fraction():
    """Every node: eta = eta_F(T w / 50 kW) to the file's 9 digits; envelope
    min(260 N m, 50 kW / w)."""
    w = MAP["speed_rpm"] * RPM
    frac = np.outer(w, MAP["torque_Nm"]) / 50e3
    np.testing.assert_allclose(MAP["efficiency"], fastsim_eta(frac), rtol=1e-8)
    env = np.minimum(260.0, np.divide(50e3, w, out=np.full_like(w, np.inf), where=w > 0))
    np.testing.assert_allclose(MAP["torque_max_Nm"], env, rtol=1e-8)
    assert fastsim_eta(0.4) == pytest.approx(0.62963 * 0.95 + 0.37037 * 0.92, rel=1e-4)   # the peak region


def machine_power(wm, T):
    sub = motor_map.build(MAP)
    v = np.zeros(len(sub.outputs))
    sub.outputs_fn(0.0, sub.x0, np.array([T, wm]), sub.params, v)
    return dict(zip(sub.outputs, v))


@pytest.mark.parametrize("n_rpm, T", [(1000.0, 100.0), (3125.0, 47.5), (7777.0, 61.3), (250.0, 260.0),
                                      (4000.0, -80.0), (-2500.0, 120.0), (12000.0, 5.0)])
def test_power_drawn_follows_the_map_law(n_rpm, T):
    """P_dc = T w / eta (motoring), T w eta (generating), eta bilinear in (|n|, |T|):
    against SciPy's linear grid interpolator of the same table."""
    eta = RegularGridInterpolator((MAP["speed_rpm"], MAP["torque_Nm"]), MAP["efficiency"])([abs(n_rpm), abs(T)])[0]
    wm = n_rpm * RPM
    P = T * wm
    out = machine_power(wm, T)
    assert out["P_dc"] == pytest.approx(P / eta if P >= 0 else P * eta, rel=1e-12)
    assert out["P_loss"] == out["P_dc"]                     # all of it through the port's power term
    assert out["P_map_loss"] == pytest.approx(out["P_dc"] - P, rel=1e-12, abs=1e-9)
    assert out["P_map_loss"] >= 0.0 and out["I1"] == 0.0 and out["I2"] == 0.0
    assert out["Tm"] == T


def control(gas, brake, v_mps, ratio=8.25, r=0.437264):
    from evcosim.components.motor_map import SCHEMA
    c = SCHEMA.defaults()
    sub = motor_map.build_control(c, MAP, dict(ratio=ratio, efficiency=0.98), wheel_radius=r)
    w_axle = v_mps / r
    v = np.zeros(3)
    sub.outputs_fn(0.0, sub.x0, np.array([gas, brake, w_axle, w_axle * ratio]), sub.params, v)
    return dict(zip(sub.outputs, v)), w_axle * ratio, c


@pytest.mark.parametrize("v_mps", [0.0, 5.0, 12.0, 30.0])
def test_gas_asks_for_its_share_of_the_envelope(v_mps):
    out, wm, _ = control(0.6, 0.0, v_mps)
    env = np.interp(wm / RPM, MAP["speed_rpm"], MAP["torque_max_Nm"])
    assert out["T_ref"] == pytest.approx(0.6 * env, rel=1e-12)
    assert out["T_brake_front"] == 0.0 and out["T_brake_rear"] == 0.0


def test_braking_regenerates_the_front_share_and_friction_does_the_rest():
    """At 20 m/s (fade 1): T* = -min(b Tb f eta / ig, T_max); rear friction (1 - f) b Tb;
    front friction what regeneration leaves, b Tb f + T* ig / eta."""
    out, wm, c = control(0.0, 0.5, 20.0)
    Tb, f = 0.5 * c["brake_torque_max_Nm"], c["brake_front_share"]
    env = np.interp(wm / RPM, MAP["speed_rpm"], MAP["torque_max_Nm"])
    T_star = -min(Tb * f * 0.98 / 8.25, env)
    assert out["T_ref"] == pytest.approx(T_star, rel=1e-12)
    assert out["T_brake_rear"] == pytest.approx(Tb * (1.0 - f), rel=1e-12)
    assert out["T_brake_front"] == pytest.approx(max(Tb * f + T_star * 8.25 / 0.98, 0.0), rel=1e-9, abs=1e-9)
    slow, _, _ = control(0.0, 0.5, 0.5)          # below the cut-off: friction only
    assert slow["T_ref"] == 0.0 and slow["T_brake_front"] == pytest.approx(Tb * f, rel=1e-12)


GOOD = """[map]
source = "a test map"
speed_rpm = [0, 1000, 2000]
torque_Nm = [0, 50, 100]
torque_max_Nm = [100, 100, 80]
efficiency = [
  [0.8, 0.85, 0.9],
  [0.8, 0.9, 0.92],
  [0.8, 0.9, 0.91],
]
"""


@pytest.mark.parametrize("change, key, line, words", [
    (("[0.8, 0.9, 0.92]", "[0.8, 0.9]"), "map.efficiency", 8, ["row 2", "holes"]),
    (("[0.8, 0.9, 0.92]", "[0.8, nan, 0.92]"), "map.efficiency", 8, ["row 2", "hole"]),
    (("[0.8, 0.9, 0.91]", "[0.8, 0.9, 1.2]"), "map.efficiency", 9, ["row 3", "(0, 1]"]),
    (("speed_rpm = [0, 1000, 2000]", "speed_rpm = [0, 2000, 1000]"), "map.speed_rpm", 3, ["increase"]),
    (("torque_max_Nm = [100, 100, 80]", "torque_max_Nm = [100, 120, 80]"), "map.torque_max_Nm", 5,
     ["item 2", "[0, 100] N m"]),
    (("torque_max_Nm = [100, 100, 80]", "torque_max_Nm = [100, 100]"), "map.torque_max_Nm", 5, ["one value per speed"]),
    (('source = "a test map"\n', ""), "map.source", None, ["where the map comes from"]),
])
def test_a_bad_map_file_is_refused_at_its_line(tmp_path, change, key, line, words):
    path = tmp_path / "m.toml"
    path.write_text(GOOD.replace(*change))
    with pytest.raises(ConfigError) as e:
        motor_map.load_map(str(path))
    assert e.value.key == key and e.value.source == str(path)
    if line is not None:
        assert e.value.line == line
    for w in words:
        assert w in str(e.value)


def test_a_good_map_file_loads(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(GOOD)
    mp = motor_map.load_map(str(path))
    assert mp["efficiency"].shape == (3, 3) and mp["source"] == "a test map"


def test_an_unknown_map_name_lists_the_built_in_ones():
    from evcosim.simulate import simulate
    with pytest.raises(ConfigError, match="fastsim-50kw") as e:
        simulate("full-throttle", ["powertrain.motor=map", "motor_map.file=nosuchmap"])
    assert e.value.key == "motor_map.file"


def test_the_map_drive_on_udds_closes_its_audit_and_books_the_map_loss():
    """The map's loss integral is the integral of P_dc - T w along the run, and the run
    says it ran quasi-static."""
    from evcosim.simulate import simulate
    r = simulate("cycle", ["powertrain.motor=map"])
    assert r.ok, r.message
    assert r.summary["energy_audit"]["relative_residual"] < 1e-4
    assert "quasi-static" in r.summary["layout"]
    loss = r["powertrain.P_conv_loss"]
    assert np.all(loss >= -1e-9)
    booked = np.trapezoid(loss, r.t)
    assert booked == pytest.approx(r.summary["energy_audit"]["terms_J"]["powertrain: machine and converter loss (map)"],
                                   rel=2e-3)


def test_a_dynamic_level_for_the_map_is_refused():
    from evcosim.simulate import simulate
    with pytest.raises(ConfigError, match="'quasi-static' with motor = 'map'") as e:
        simulate("full-throttle", ["powertrain.motor=map", "powertrain.electrical=dynamic"])
    assert e.value.key == "powertrain.electrical"


def test_beyond_the_maps_top_speed_the_run_stops_with_an_error(tmp_path):
    """A map to 2000 rpm on a 30 s full-throttle launch: the stop event ends the run where
    the shaft passes 2000 rpm, as an error that names the map, partial results kept."""
    from evcosim.simulate import simulate
    path = tmp_path / "small.toml"
    path.write_text(GOOD)
    r = simulate("full-throttle", ["powertrain.motor=map", f"motor_map.file={path}", "scenario.t_end_s=30"])
    assert r.status == "error" and "2000 rpm" in r.message and str(path) in r.message, r.message
    assert r["powertrain.nm_rpm"][-1] == pytest.approx(2000.0, rel=1e-3)

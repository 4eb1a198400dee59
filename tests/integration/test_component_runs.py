"""Components on their own (``scenario.component``): the battery pack against a
current profile, checked against the closed form and an independent integration."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from evcosim.components.battery import SCHEMA, pack_values
from evcosim.errors import ConfigError
from evcosim.simulate import simulate

B = pack_values(SCHEMA.defaults())


def test_constant_current_discharge_is_the_closed_form():
    """I = 62 A (2C of the 31 Ah pack's 62 Ah) for 1200 s from SOC 0.9:
    SOC = 0.9 - I t / (3600 Q), U0 = I R1 (1 - exp(-t / tau)), tau = R1 C,
    U = Uoc(SOC) - U0 - R0 I, and the heat R0 I^2 t + I^2 R1 (t - 2 tau (1 - e^-t/tau)
    + tau / 2 (1 - e^-2t/tau))."""
    I, T = 62.0, 1200.0
    r = simulate("battery-profile", [f"profile.current=[[0, {I}], [{T}, {I}]]", "scenario.output_step_s=10"],
                 rtol=1e-9, atol=1e-6)
    assert r.status == "success", r.message
    t = r.t
    tau = B["R1"] * B["C"]
    soc = 0.9 - I * t / (3600.0 * B["Q0_Ah"])
    u0 = I * B["R1"] * (1.0 - np.exp(-t / tau))
    u = np.interp(soc, B["ocv_soc"], B["ocv_V"]) - u0 - B["R0"] * I
    heat = B["R0"] * I * I * t + I * I * B["R1"] * (t - 2 * tau * (1 - np.exp(-t / tau))
                                                    + 0.5 * tau * (1 - np.exp(-2 * t / tau)))
    assert np.max(np.abs(r["battery.SOC"] - soc)) < 1e-9
    assert np.max(np.abs(r["battery.U0"] - u0)) < 1e-6 * I * B["R1"]
    assert np.max(np.abs(r["battery.U_term"] - u)) < 1e-6
    assert np.max(np.abs(r["battery.E_batt_ohmic"] + r["battery.E_batt_rc"] - heat)) < 1e-6 * heat[-1]
    assert r.summary["figures"]["charge_throughput_Ah"] == pytest.approx(I * T / 3600.0, rel=1e-12)


def test_a_current_profile_matches_an_independent_integration():
    """The built-in profile (discharge, charge, rest) against SciPy's Radau on the
    same Randles equations written here: terminal voltage within 1 mV."""
    r = simulate("battery-profile", rtol=1e-9, atol=1e-6)
    assert r.status == "success", r.message
    rows = np.array([[0, 0], [1, 62], [1200, 62], [1201, -31], [1800, -31], [1801, 0], [2400, 0]], float)

    def current(t):
        return np.interp(t, rows[:, 0], rows[:, 1])

    def f(t, y):
        I = current(t)
        return [(I - y[0] / B["R1"]) / B["C"], -I / (3600.0 * B["Q0_Ah"])]

    ref = solve_ivp(f, (0.0, 2400.0), [0.0, 0.9], method="Radau", t_eval=r.t, rtol=1e-10, atol=1e-10,
                    max_step=0.5)
    u = np.interp(ref.y[1], B["ocv_soc"], B["ocv_V"]) - ref.y[0] - B["R0"] * current(r.t)
    assert np.max(np.abs(r["battery.U_term"] - u)) < 1e-3
    assert np.max(np.abs(r["battery.SOC"] - ref.y[1])) < 1e-8
    # the audit books the heat and the energy taken at the terminals against the chemical energy
    assert r.summary["energy_audit"]["relative_residual"] < 1e-6


def test_a_profile_from_a_csv_file(tmp_path):
    (tmp_path / "p.csv").write_text("t_s,I_A\n0,10\n100,10\n100.5,-10\n200,-10\n")
    r = simulate("battery-profile", [f"profile.file={tmp_path / 'p.csv'}", "profile.current=[]"])
    assert r.status == "success" and r.t[-1] == 200.0
    assert r["profile.I"][0] == 10.0 and r["profile.I"][-1] == -10.0


@pytest.mark.parametrize("text, line, what", [
    ("t_s,I_A\n0,10\n5,ten\n", 3, "is not a number"),
    ("t_s,I_A\n0,10\n0,12\n", 3, "does not increase"),
    ("time,I_A\n0,10\n", 1, "lacks the columns"),
])
def test_a_bad_profile_file_names_its_line(tmp_path, text, line, what):
    (tmp_path / "p.csv").write_text(text)
    with pytest.raises(ConfigError, match=what) as e:
        simulate("battery-profile", [f"profile.file={tmp_path / 'p.csv'}", "profile.current=[]"])
    assert e.value.line == line


def test_a_vehicle_key_in_a_component_run_is_refused_on_the_command_line():
    p = subprocess.run([sys.executable, "-m", "evcosim.cli", "run", "battery-profile", "--set",
                        "scenario.driver=cycle"], capture_output=True, text=True)
    assert p.returncode == 2
    assert "scenario.driver" in p.stderr and "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1


# --- the motor map ------------------------------------------------------------------

@pytest.fixture(scope="module")
def dc_map():
    return simulate("motor-map", ["map.n_speeds=9"])


def test_the_dc_map_reaches_the_machines_steady_full_duty_torque(dc_map):
    """At each held speed the largest torque is the machine's steady state at full
    armature duty, Tm = Lm If (Ua - Lm If wm) / Ra, read with the run's own Ua, If
    and wm at that sample (the armature's 39 ms time constant against 1 s ramps:
    within 1 %)."""
    from evcosim.components.dc_motor import SCHEMA as DC
    from evcosim.scenarios.component_runs import envelope
    r = dc_map
    assert r.status == "success", r.message
    m = DC.defaults()
    speeds, hi, lo = envelope(r.columns)
    assert speeds.size == 9 and hi[0] > 200.0
    for s, T in zip(speeds[1:], hi[1:]):
        at = np.flatnonzero(np.isclose(r["powertrain.nm_rpm"], s))
        k = at[np.argmax(r["powertrain.Tm"][at])]
        If, Ua, wm = r["powertrain.If"][k], r["powertrain.Ua"][k], r["powertrain.wm"][k]
        assert T == pytest.approx(m["Lm_H"] * If * (Ua - m["Lm_H"] * If * wm) / m["Ra_ohm"], rel=0.01)


def test_the_map_figure_and_figures(dc_map, tmp_path):
    from evcosim.results.figures import write_figures
    f = dc_map.summary["figures"]
    assert 0.5 < f["peak_drive_efficiency"] < 1.0 and f["map_points"] > 1000
    files = write_figures(dc_map.t, dc_map.columns, dc_map.units, tmp_path, dc_map.summary)
    assert tmp_path / "efficiency_map.png" in files


def test_the_pmsm_map_reaches_its_envelope():
    """The PMSM drive on the dynamometer up to 12000 rpm: at each held speed the
    largest motoring torque is the drive's envelope at the measured DC-link voltage
    (current limit below base speed, voltage limit and power rating above), within
    1 %; generating, the full brake pedal asks for more than it (499 N m at the motor)
    and gets the envelope at the voltage then, which the charging current raises."""
    from evcosim.components import pmsm, pmsm_control
    from evcosim.scenarios.component_runs import envelope
    r = simulate("motor-map", ["powertrain.motor=pmsm", "map.n_max_rpm=12000", "map.n_speeds=9"])
    assert r.status == "success", r.message
    q = pmsm_control.build(pmsm_control.SCHEMA.defaults(), pmsm.SCHEMA.defaults(), dict(ratio=8.25, efficiency=0.98),
                           wheel_radius=0.3, U0=330.0).params
    speeds, hi, lo = envelope(r.columns)
    for s in speeds[1:]:    # at rest the brake does not regenerate
        at = np.flatnonzero(np.isclose(r["powertrain.nm_rpm"], s))
        for k in (at[np.argmax(r["powertrain.Tm"][at])], at[np.argmin(r["powertrain.Tm"][at])]):
            T_env = pmsm_control.envelope(q, r["powertrain.wm"][k], r["powertrain.U_meas"][k])[0]
            assert abs(r["powertrain.Tm"][k]) == pytest.approx(T_env, rel=0.01), s


def test_the_efficiency_map_machine_on_the_dynamometer_gives_back_its_map():
    """motor = "map" on the dynamometer: the efficiency measured at the battery's
    terminals (the bus is lossless) is the file's, bilinear (SciPy's interpolator of the
    same table), to 1e-9 at every sample; the torque at each held speed reaches the
    file's envelope, motoring and generating."""
    from scipy.interpolate import RegularGridInterpolator
    from evcosim.components import motor_map
    from evcosim.scenarios.component_runs import efficiency, envelope
    r = simulate("motor-map", ["powertrain.motor=map", "map.n_max_rpm=11000", "map.n_speeds=6"])
    assert r.status == "success", r.message
    mp = motor_map.load_map("fastsim-50kw")
    n, T, eta = efficiency(r.t, r.columns)
    assert n.size > 1000
    table = RegularGridInterpolator((mp["speed_rpm"], mp["torque_Nm"]), mp["efficiency"])
    np.testing.assert_allclose(eta, table(np.column_stack([np.abs(n), np.abs(T)])), rtol=1e-9)
    speeds, hi, lo = envelope(r.columns)
    env = np.interp(speeds, mp["speed_rpm"], mp["torque_max_Nm"])
    np.testing.assert_allclose(hi, env, rtol=1e-9)
    np.testing.assert_allclose(-lo[1:], env[1:], rtol=1e-9)      # at rest the brake does not regenerate

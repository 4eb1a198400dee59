"""The battery's parameters over SOC and temperature and its lumped thermal model,
against answers computed here: the shipped PyBaMM-derived cell set against the rules
it was made by, cooling against the closed form, a current profile against SciPy on
the same equations with SciPy's own grid interpolator, the thermal balance, and the
settings it refuses."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import RegularGridInterpolator

from evcosim.components import battery
from evcosim.errors import ConfigError
from evcosim.simulate import simulate

CELL = battery.with_cell_set(dict(battery.SCHEMA.defaults(), cell_set="pybamm-ecm-example"))


def test_the_pybamm_cell_set_follows_the_rules_it_states():
    """PyBaMM's example set: DCIR 1 mOhm at 25 degC and SOC 0.5, x (1 + 0.2 ((SOC - 0.5) / 0.5)^2),
    Arrhenius with Ea = 20 kJ/mol; R0 = 0.4 DCIR, R1 = 0.6 DCIR, C1 = 30 s / R1; its OCV
    csv at SOC 0.3 and 0.75; 100 Ah."""
    soc, T = np.asarray(CELL["table_soc"]), np.asarray(CELL["table_T_degC"])
    S, TT = np.meshgrid(soc, T)
    dcir = 1e-3 * (1 + 0.2 * ((S - 0.5) / 0.5) ** 2) * np.exp(20000.0 / 8.314 * (1 / (TT + 273.15) - 1 / 298.15))
    np.testing.assert_allclose(CELL["R0_table_cell_ohm"], 0.4 * dcir, rtol=1e-8)
    np.testing.assert_allclose(CELL["R1_table_cell_ohm"], 0.6 * dcir, rtol=1e-8)
    np.testing.assert_allclose(CELL["C_table_cell_F"], 30.0 / (0.6 * dcir), rtol=1e-8)
    ocv = dict(zip(np.round(CELL["ocv_soc"], 6), CELL["ocv_cell_V"]))
    assert ocv[0.3] == pytest.approx(3.625399887548962, abs=1e-6)
    assert ocv[0.75] == pytest.approx(3.8931673013836945, abs=1e-6)
    assert CELL["Q_cell_Ah"] == 100.0 and "PyBaMM" in CELL["cell_source"]


def _pack_tables(b):
    bp = battery.pack_values(b)
    grid = (bp["table_T"], bp["table_soc"])
    return bp, {q: RegularGridInterpolator(grid, bp[f"{q}_table"]) for q in ("R0", "R1", "C")}


@pytest.mark.parametrize("soc, T_degC", [(0.5, 25.0), (0.13, -3.0), (0.97, 55.0), (0.0, 70.0), (0.42, -20.0)])
def test_the_pack_resistance_is_bilinear_in_soc_and_temperature(soc, T_degC):
    """R0 the battery shows the bus at (SOC, T) against SciPy's grid interpolator of the
    pack-scaled table, held at the ends (88 s x 2 p: R = 44 R_cell)."""
    b = dict(CELL, soc0=soc, T0_degC=T_degC)
    bp, tab = _pack_tables(b)
    sub = battery.build(b)
    v = np.zeros(len(sub.outputs))
    sub.outputs_fn(0.0, sub.x0, np.zeros(1), sub.params, v)
    T = np.clip(T_degC + 273.15, bp["table_T"][0], bp["table_T"][-1])
    assert v[sub.outputs.index("R0")] == pytest.approx(tab["R0"]([T, soc])[0], rel=1e-12)
    assert bp["R0_table"][3, 5] == pytest.approx(88 / 2 * 0.4e-3, rel=1e-8)   # 25 degC, SOC 0.5


def test_a_resting_pack_cools_by_the_closed_form():
    """No current: T(t) = T_amb + (T0 - T_amb) exp(-t hA / C_th), whatever the number of cells."""
    r = simulate("battery-profile", ["profile.current=[[0, 0], [3000, 0]]", "battery.thermal=true",
                                     "battery.T0_degC=45", "battery.T_ambient_degC=20"], rtol=1e-10, atol=1e-8)
    assert r.status == "success", r.message
    tau = 1000.0 / 5.0
    expected = 293.15 + 25.0 * np.exp(-r.t / tau)
    assert np.max(np.abs(r["battery.T_batt"] - expected)) < 1e-7


def test_a_current_profile_with_tables_and_heat_matches_an_independent_integration():
    """The PyBaMM cell (88 s x 1 p) with the thermal model under the built-in profile's
    shape at 1C/0.5C of 100 Ah, from 0 degC: SciPy's Radau on the Randles and thermal
    equations written here with SciPy's grid interpolator. Terminal voltage within 1 mV,
    temperature within 1 mK; the thermal balance int P_heat = C_th dT + E_convected."""
    rows = [[0, 0], [1, 100], [1200, 100], [1201, -50], [1800, -50], [1801, 0], [2400, 0]]
    sets = ["battery.cell_set=pybamm-ecm-example", "battery.n_parallel=1", "battery.thermal=true",
            "battery.T0_degC=0", "battery.T_ambient_degC=0", f"profile.current={rows}"]
    r = simulate("battery-profile", sets, rtol=1e-9, atol=1e-6)
    assert r.status == "success", r.message
    b = dict(CELL, n_parallel=1, thermal=True, T0_degC=0.0, T_ambient_degC=0.0)
    bp, tab = _pack_tables(b)
    rows = np.array(rows, float)
    lo, hi = bp["table_T"][0], bp["table_T"][-1]

    def circuit(y):
        at = [min(max(y[2], lo), hi), min(max(y[1], 0.0), 1.0)]
        return (tab[q](at)[0] for q in ("R0", "R1", "C"))

    def f(t, y):
        I = np.interp(t, rows[:, 0], rows[:, 1])
        R0, R1, C = circuit(y)
        heat = R0 * I * I + y[0] ** 2 / R1
        return [(I - y[0] / R1) / C, -I / (3600.0 * bp["Q0_Ah"]), (heat - bp["hA"] * (y[2] - 273.15)) / bp["C_th"],
                heat]

    ref = solve_ivp(f, (0.0, 2400.0), [0.0, 0.9, 273.15, 0.0], method="Radau", t_eval=r.t, rtol=1e-10,
                    atol=1e-10, max_step=0.5)
    R0 = np.array([next(circuit(y)) for y in ref.y.T])
    I = np.interp(r.t, rows[:, 0], rows[:, 1])
    u = np.interp(ref.y[1], bp["ocv_soc"], bp["ocv_V"]) - ref.y[0] - R0 * I
    assert np.max(np.abs(r["battery.U_term"] - u)) < 1e-3
    assert np.max(np.abs(r["battery.T_batt"] - ref.y[2])) < 1e-3
    assert r["battery.T_batt"].max() > 273.15 + 1.0                 # it does warm up
    heat = r["battery.E_batt_ohmic"][-1] + r["battery.E_batt_rc"][-1]
    stored = bp["C_th"] * (r["battery.T_batt"][-1] - 273.15)
    assert heat == pytest.approx(stored + r["battery.E_convected"][-1], rel=1e-7)
    assert heat == pytest.approx(ref.y[3][-1], rel=1e-5)


@pytest.mark.parametrize("sets, key", [
    (["battery.T_ambient_degC=10"], "battery.T_ambient_degC"),                         # no thermal model
    (["battery.cell_set=pybamm-ecm-example", "battery.R0_cell_ohm=0.002"], "battery.R0_cell_ohm"),  # tables
    (["battery.table_soc=[0, 1]", "battery.table_T_degC=[0, 40]", "battery.R0_table_cell_ohm=[[1e-3, 1e-3]]",
      "battery.R1_table_cell_ohm=[[1e-3, 1e-3], [1e-3, 1e-3]]", "battery.C_table_cell_F=[[1e4, 1e4], [1e4, 1e4]]"],
     "battery.R0_table_cell_ohm"),                                                     # a row missing
    (["battery.R1_table_cell_ohm=[[1e-3]]"], "battery.R1_table_cell_ohm"),             # a table without its grid
])
def test_settings_the_battery_cannot_use_are_refused(sets, key):
    with pytest.raises(ConfigError) as e:
        simulate("battery-profile", sets)
    assert e.value.key == key


def test_temperature_changes_the_range():
    """The range from a cold pack is shorter: at -10 degC the PyBaMM cell's resistances
    are 2.92 times those at 25 degC (Arrhenius), and the run warms the pack."""
    common = ["battery.cell_set=pybamm-ecm-example", "battery.n_parallel=1", "driver.repeat=20",
              "powertrain.motor=map", "vehicle.tyre=rolling"]
    warm = simulate("range", common + ["battery.T0_degC=25"])
    cold = simulate("range", common + ["battery.T0_degC=-10", "battery.thermal=true", "battery.T_ambient_degC=-10"])
    assert warm.status == cold.status == "stopped"
    assert math.exp(20000.0 / 8.314 * (1 / 263.15 - 1 / 298.15)) == pytest.approx(2.92, abs=0.01)
    assert cold.summary["figures"]["range_km"] < warm.summary["figures"]["range_km"]
    assert cold["powertrain.T_batt"][-1] > 263.15


def test_a_second_rc_branch_follows_the_closed_form():
    """R2 = 3 mOhm, C2 = 2e5 F per cell (tau2 = 600 s, against tau1 = 54 s): under a
    constant 62 A, U_k = I R_k (1 - exp(-t / tau_k)) for both branches, the terminal
    voltage Uoc(SOC) - U0 - U1 - R0 I, and the heat of both branches and R0 booked."""
    I, T = 62.0, 1200.0
    r = simulate("battery-profile", [f"profile.current=[[0, {I}], [{T}, {I}]]", "scenario.output_step_s=10",
                                     "battery.R2_cell_ohm=0.003", "battery.C2_cell_F=2e5"], rtol=1e-9, atol=1e-6)
    assert r.status == "success", r.message
    b = dict(battery.SCHEMA.defaults(), R2_cell_ohm=0.003, C2_cell_F=2e5)
    bp = battery.pack_values(b)
    t = r.t
    u0 = I * bp["R1"] * (1.0 - np.exp(-t / (bp["R1"] * bp["C"])))
    tau2 = bp["R2"] * bp["C2"]
    assert tau2 == pytest.approx(600.0, rel=1e-12)
    u1 = I * bp["R2"] * (1.0 - np.exp(-t / tau2))
    soc = 0.9 - I * t / (3600.0 * bp["Q0_Ah"])
    u = np.interp(soc, bp["ocv_soc"], bp["ocv_V"]) - u0 - u1 - bp["R0"] * I
    assert np.max(np.abs(r["battery.U1"] - u1)) < 1e-6 * I * bp["R2"]
    assert np.max(np.abs(r["battery.U_term"] - u)) < 1e-6
    heat2 = I * I * bp["R2"] * (t - 2 * tau2 * (1 - np.exp(-t / tau2)) + 0.5 * tau2 * (1 - np.exp(-2 * t / tau2)))
    assert np.max(np.abs(r["battery.E_batt_rc2"] - heat2)) < 1e-6 * heat2[-1]
    assert r.summary["energy_audit"]["relative_residual"] < 1e-7


def test_half_a_second_branch_is_refused():
    with pytest.raises(ConfigError, match="both R2_cell_ohm and C2_cell_F") as e:
        simulate("battery-profile", ["battery.R2_cell_ohm=0.003"])
    assert e.value.key == "battery.C2_cell_F"

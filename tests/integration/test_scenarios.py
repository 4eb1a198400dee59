"""The coupled model on the built-in scenarios: audit, rest, regeneration, tracking."""

import numpy as np
import pytest

from _audit import check_audit, integration_limit
from _scenarios import general_scenarios
from evcosim.simulate import simulate

# the tests' own audit limit at the default settings (cvode-bdf, rtol 1e-6, atol
# 1): measured up to 2.0e-5 of the throughput, or 230 J on the longest cycles
DEFAULT_AUDIT = integration_limit("cvode-bdf", 1e-6, 1.0, None)


@pytest.fixture(scope="module")
def runs():
    return {}


def _run(runs, name, *overrides):
    key = (name, overrides)
    if key not in runs:
        runs[key] = simulate(name, list(overrides))
    return runs[key]


@pytest.mark.parametrize("name", general_scenarios())
def test_energy_audit_closes_on_every_built_in_scenario(runs, name):
    r = _run(runs, name)
    # a normal end: the whole run, or a stop event the scenario asks for (range: the SOC limit)
    assert r.status == ("stopped" if name == "range" else "success"), r.message
    # the whole car and each subsystem's own balance (with the axle bond)
    au = check_audit(r, *DEFAULT_AUDIT)
    assert au["throughput_J"] > 1e5


@pytest.mark.parametrize("cycle, share", [("hwfet", 0.01), ("nedc", 0.01), ("wltc3b", 0.05), ("us06", 0.25)])
def test_every_shipped_cycle_runs_and_books_energy(runs, cycle, share):
    """US06 and the extra-high WLTC phase ask for more power than this 36 kW motor
    has: the car falls behind with the gas pedal floored, not through the driver."""
    r = _run(runs, "cycle", f"driver.cycle={cycle}")
    assert r.status == "success", r.message
    check_audit(r, *DEFAULT_AUDIT)
    assert r.summary["figures"]["tracking_share_outside_2kmh"] <= share
    slow = r["vehicle.speed_kmh"] - r["driver.v_target"] * 3.6 < -2.0
    if slow.any():
        assert np.mean(r["driver.gas"][slow] > 0.99) > 0.8


def test_zero_pedal_stays_at_rest():
    r = simulate("full-throttle", ["pedals.schedule=table", "pedals.points=[[0.0, 0.0, 0.0]]"])
    assert r.ok
    assert np.max(np.abs(r["vehicle.V"])) < 1e-9
    assert abs(r["vehicle.s"][-1]) < 1e-9
    assert np.max(np.abs(r["powertrain.Ia"])) < 1e-9


def test_full_throttle_figures_are_physical(runs):
    r = _run(runs, "full-throttle")
    f = r.summary["figures"]
    # the source quotes 85 kW maximum pack power (Uoc^2 / 4 R0 at full charge)
    uoc = 88 * 4.1930
    assert f["peak_battery_power_kW"] < uoc ** 2 / (4 * 0.396) / 1e3
    assert f["peak_battery_power_kW"] > 60
    assert f["soc_final"] < f["soc_initial"]
    assert f["t_0_50kmh_s"] is not None and 3 < f["t_0_50kmh_s"] < 10
    assert np.all(np.diff(r["vehicle.s"]) >= -1e-12)


def test_low_mu_launch_spins_the_wheel(runs):
    r = _run(runs, "full-throttle", "vehicle.mu=0.2")
    assert r.ok
    slip = r["vehicle.slip"]
    assert np.max(slip) > 0.3                        # the wheel spins
    fz = r["vehicle.Fz_front"]
    assert np.all(np.abs(r["vehicle.Fx"]) <= 0.2 * fz * (1 + 1e-9))   # never more than the road takes
    assert r.summary["energy_audit"]["terms_J"]["vehicle: tyre slip loss"] > \
        10 * _run(runs, "full-throttle").summary["energy_audit"]["terms_J"]["vehicle: tyre slip loss"]


def _braking_mask(r):
    return (r["driver.brake"] > 0.1) & (r["vehicle.speed_kmh"] > 15.0)


def test_soc_rises_while_braking_with_the_regenerative_law(runs):
    r = _run(runs, "pedal-cycle")
    m = _braking_mask(r)
    assert m.sum() > 100
    dsoc = np.gradient(r["powertrain.SOC"], r.t)
    assert np.all(dsoc[m] > 0)
    assert np.all(r["powertrain.I_batt"][m] < 0)     # the pack charges
    assert r.summary["figures"]["regenerated_energy_kWh"] > 0.005


def test_soc_falls_while_braking_with_the_source_law(runs):
    """The source's alpha < 0 reverses the armature voltage (plugging): the pack
    discharges while the car brakes."""
    r = _run(runs, "pedal-cycle", "controller.pedal_law=source")
    assert r.ok, r.message
    m = _braking_mask(r)
    assert m.sum() > 100
    assert np.all(r["powertrain.alpha"][m] < 0)
    dsoc = np.gradient(r["powertrain.SOC"], r.t)
    assert np.all(dsoc[m] < 0)
    regen = _run(runs, "pedal-cycle").summary["energy_audit"]["terms_J"]
    plug = r.summary["energy_audit"]["terms_J"]
    # the audit shows the difference: plugging burns more in the armature
    assert plug["powertrain: armature copper loss"] > regen["powertrain: armature copper loss"]


def test_cycle_driver_tracks_udds_within_the_band(runs):
    r = _run(runs, "cycle")
    f = r.summary["figures"]
    assert f["tracking_share_outside_2kmh"] <= 0.05
    assert f["distance_km"] == pytest.approx(11.99, rel=0.01)   # UDDS is 7.45 mi
    assert f["energy_use_Wh_per_km"] > 50


def test_soc_limit_stops_or_errors_as_configured():
    r = simulate("full-throttle", ["battery.soc0=0.001", "battery.soc_min=0.0", "battery.on_soc_limit=stop"])
    assert r.status == "stopped"
    assert r["powertrain.SOC"][-1] == pytest.approx(0.0, abs=1e-6)
    assert r.t[-1] < 10.0
    r = simulate("full-throttle", ["battery.soc0=0.001", "battery.soc_min=0.0"])
    assert r.status == "error" and "soc_min" in r.message and "t = " in r.message


def test_power_beyond_the_pack_is_an_error_with_time_and_power():
    """A motor with almost no armature resistance asks for more current than the pack
    can deliver: the run stops with the time and the power, no NaN."""
    r = simulate("full-throttle", ["motor.Ra_ohm=0.001", "motor.La_H=0.0005"])
    assert r.status == "error"
    assert "t = " in r.message and "kW" in r.message and "cannot deliver" in r.message
    assert np.all(np.isfinite(r["powertrain.Ia"]))

"""The PMSM's current-vector laws against published figures and brute-force
optimisation, its envelope's continuity, and the drive on the car (motoring and
generating close the energy audit)."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from evcosim.components import pmsm, pmsm_control
from evcosim.simulate import simulate

M = pmsm.SCHEMA.defaults()
Q = pmsm.machine_params(M)
LAM, LD, LQ, P = M["lambda_pm_Wb"], M["Ld_H"], M["Lq_H"], M["pole_pairs"]


def torque(i_d, i_q):
    return 1.5 * P * (LAM * i_q + (LD - LQ) * i_d * i_q)


def flux(i_d, i_q):
    return math.hypot(LAM + LD * i_d, LQ * i_q)


def test_mtpa_and_mtpv_reproduce_the_published_checks():
    """The generic set's figures checked by brute force in the motor data notes:
    MTPA at 300 A has i_d = -179.2 A, MTPV at 0.03 Wb has i_d = -213.7 A."""
    assert pmsm.mtpa(Q, 300.0)[0] == pytest.approx(-179.2, abs=0.05)
    assert pmsm.mtpv(Q, 0.03)[0] == pytest.approx(-213.7, abs=0.05)


@pytest.mark.parametrize("Is", [20.0, 100.0, 250.0, 400.0])
def test_mtpa_is_the_most_torque_per_ampere(Is):
    """Over the current angle at |i| = Is, the largest torque (bounded scalar search)
    is at the closed form's angle."""
    res = minimize_scalar(lambda g: -torque(-Is * math.sin(g), Is * math.cos(g)), bounds=(0.0, math.pi / 2),
                          method="bounded", options=dict(xatol=1e-12))
    i_d, i_q = pmsm.mtpa(Q, Is)
    assert -res.fun == pytest.approx(torque(i_d, i_q), rel=1e-9)
    assert i_d == pytest.approx(-Is * math.sin(res.x), abs=1e-4 * Is)


@pytest.mark.parametrize("psi", [0.25, 0.15, 0.08, 0.03])
def test_the_envelope_is_the_most_torque_within_both_limits(psi):
    """Brute force over a dense grid of the current plane inside the circle and the
    flux ellipse: no point gives more torque than max_torque, which lies on the
    boundary it names (circle and ellipse, or MTPV)."""
    T, i_d, i_q = pmsm.max_torque(Q, psi)
    Imax = M["I_max_A"]
    d, q = np.meshgrid(np.linspace(-Imax, 0.0, 1601), np.linspace(0.0, Imax, 1601))
    ok = (d * d + q * q <= Imax * Imax) & (np.hypot(LAM + LD * d, LQ * q) <= psi)
    brute = np.max(np.where(ok, torque(d, q), -np.inf))
    assert brute <= T * (1 + 1e-9) and brute > T * (1 - 2e-3)
    assert flux(i_d, i_q) <= psi * (1 + 1e-9) and math.hypot(i_d, i_q) <= Imax * (1 + 1e-9)


@pytest.mark.parametrize("T, psi", [(100.0, 1.0), (100.0, 0.2), (50.0, 0.1), (-80.0, 0.12)])
def test_current_for_torque_gives_the_torque_within_the_limits(T, psi):
    """The references give the torque asked for, inside the flux limit, with the
    least current where MTPA fits (brute force along the constant-torque curve)."""
    i_d, i_q = pmsm.current_for_torque(Q, T, psi)
    assert torque(i_d, i_q) == pytest.approx(T, rel=1e-9)
    assert flux(i_d, i_q) <= psi * (1 + 1e-9)
    # the least current on the constant-torque curve within the flux limit
    ds = np.linspace(-M["I_max_A"], 0.0, 200001)
    qs = T / (1.5 * P * (LAM + (LD - LQ) * ds))
    ok = np.hypot(LAM + LD * ds, LQ * qs) <= psi
    assert math.hypot(i_d, i_q) <= np.min(np.hypot(ds, qs)[ok]) * (1 + 1e-6)


def test_torque_and_power_envelopes_are_continuous_through_base_speed():
    """The drive's envelope over speed at 330 V: no step between neighbouring speeds
    of a 0.5 rpm grid beyond what its slope gives (no jump at base speed, where the
    current limit hands over to the voltage limit, nor where MTPV takes over)."""
    q = pmsm_control.build(pmsm_control.SCHEMA.defaults(), M, dict(ratio=8.25, efficiency=0.98),
                           wheel_radius=0.3, U0=330.0).params
    w = np.arange(1.0, 12000.0, 0.5) * 2 * math.pi / 60
    T = np.array([pmsm_control.envelope(q, x, 330.0)[0] for x in w])
    dT = np.abs(np.diff(T))
    assert np.max(dT) < 0.05, np.max(dT)            # N m per 0.5 rpm (the steepest fall: 0.03)
    # the power never steps by more than the peak torque times the speed step
    assert np.max(np.abs(np.diff(T * w))) < 1.01 * T[0] * (w[1] - w[0])
    assert T[0] == pytest.approx(pmsm.max_torque(q, 1e30)[0]) and T[-1] < 0.5 * T[0]


@pytest.fixture(scope="module")
def pedal_cycle():
    return simulate("pedal-cycle", ["powertrain.motor=pmsm"])


def test_the_pmsm_drives_the_car_and_regenerates(pedal_cycle):
    """The pedal cycle on the PMSM: the torque follows its reference, the brake
    phases regenerate, and the audit (checked for every run by the test fixture)
    closes with its inverter and copper losses booked."""
    r = pedal_cycle
    assert r.status == "success", r.message
    f = r.summary["figures"]
    assert f["regenerated_energy_kWh"] > 0.05 and f["peak_stator_current_A"] <= M["I_max_A"] * 1.01
    terms = r.summary["energy_audit"]["terms_J"]
    assert terms["powertrain: inverter loss"] > 0 and terms["powertrain: stator copper loss"] > 0
    moving = r["vehicle.V"] > 1.0
    err = np.abs(r["powertrain.Tm"] - r["powertrain.T_ref"])[moving]
    assert np.median(err) < 1.0


def test_the_pmsm_launch_beats_the_dc_machine():
    """Full throttle: the PMSM drive (its envelope: 261 N m to base speed, then the
    voltage limit) reaches 50 km/h sooner than the DC machine."""
    pm = simulate("full-throttle", ["powertrain.motor=pmsm"])
    dc = simulate("full-throttle")
    assert pm.status == dc.status == "success"
    assert pm.summary["figures"]["t_0_50kmh_s"] < dc.summary["figures"]["t_0_50kmh_s"]
    assert pm.summary["figures"]["peak_motor_torque_Nm"] == pytest.approx(
        pmsm.max_torque(Q, 1e30)[0], rel=1e-3)


def test_the_quasi_static_drive_uses_the_dynamic_drives_energy_on_udds():
    """powertrain.electrical = "quasi-static" (ideal current tracking, no current
    states) against the dynamic drive on the whole UDDS: energy use within 1 %
    (measured 0.016 %), the same speed tracking."""
    dyn = simulate("cycle", ["powertrain.motor=pmsm"])
    qs = simulate("cycle", ["powertrain.motor=pmsm", "powertrain.electrical=quasi-static"])
    assert dyn.status == qs.status == "success"
    e_d, e_q = (r.summary["figures"]["energy_use_Wh_per_km"] for r in (dyn, qs))
    assert abs(e_q / e_d - 1.0) < 0.01
    assert "quasi-static: 3 electrical states" in qs.summary["layout"]
    assert "id" not in qs.model.assembly.by_name["powertrain"].states


def test_the_dc_machine_has_no_quasi_static_level():
    from evcosim.errors import ConfigError
    with pytest.raises(ConfigError, match="not available for motor = 'dc'") as e:
        simulate("full-throttle", ["powertrain.electrical=quasi-static"])
    assert e.value.key == "powertrain.electrical"

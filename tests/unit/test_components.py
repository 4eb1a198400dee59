"""Each powertrain component against an analytic answer."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from evcosim.components import battery, chopper, dc_motor
from evcosim.components.battery import pack_values, rc_rate, soc_rate
from evcosim.components.bus import solve
from evcosim.components.chopper import conduction_loss
from evcosim.components.dc_motor import armature_rate, back_emf, field_rate, torque
from evcosim.components.transmission import axle_torque

M = dc_motor.SCHEMA.defaults()



def solve_bus(E0, R0, Ia, If, ca, da, lo_a, hi_a, cf, df, lo_f, hi_f, P_loss):
    """The bus with one chopper port: (U, I, alpha, beta, disc)."""
    w = np.array([ca, da, lo_a, hi_a, Ia, cf, df, lo_f, hi_f, If], dtype=float)
    U, I, disc = solve(E0, R0, w, 2, P_loss)
    return U, I, w[0], w[5], disc

def test_dc_motor_steady_state_at_constant_voltage_and_load():
    """Ua, Uf constant and a load torque TL on the shaft: the steady state is
    If = Uf/Rf, Ia = TL/(Lm If), w = (Ua - Ra Ia)/(Lm If)."""
    Ra, La, Rf, Lf, Lm, J = M["Ra_ohm"], M["La_H"], M["Rf_ohm"], M["Lf_H"], M["Lm_H"], 0.05
    Ua, Uf, TL = 300.0, 60.0, 40.0

    def f(t, x):
        Ia, If, w = x
        Ui = back_emf(Lm, If, w)
        return [armature_rate(Ua, Ia, Ui, Ra, La), field_rate(Uf, If, Rf, Lf),
                (torque(Lm, If, Ia) - TL) / J]

    sol = solve_ivp(f, (0, 20.0), [0.0, Uf / Rf, 0.0], method="Radau", rtol=1e-10, atol=1e-10)
    If = Uf / Rf
    Ia = TL / (Lm * If)
    w = (Ua - Ra * Ia) / (Lm * If)
    assert sol.y[0, -1] == pytest.approx(Ia, rel=1e-6)
    assert sol.y[1, -1] == pytest.approx(If, rel=1e-9)
    assert sol.y[2, -1] == pytest.approx(w, rel=1e-6)
    assert torque(Lm, sol.y[1, -1], sol.y[0, -1]) == pytest.approx(TL, rel=1e-6)


def test_field_circuit_step_response():
    """If(t) = Uf/Rf (1 - exp(-t Rf/Lf)) from If(0) = 0."""
    Rf, Lf, Uf = M["Rf_ohm"], M["Lf_H"], 220.0
    t = np.linspace(0, 3.0, 31)
    sol = solve_ivp(lambda t, x: [field_rate(Uf, x[0], Rf, Lf)], (0, 3.0), [0.0], t_eval=t,
                    rtol=1e-11, atol=1e-12)
    exact = Uf / Rf * (1 - np.exp(-t * Rf / Lf))
    np.testing.assert_allclose(sol.y[0], exact, rtol=1e-8, atol=1e-10)
    assert Lf / Rf == pytest.approx(0.6667, rel=1e-3)   # the field time constant of the spec


def test_battery_rc_branch_step_response():
    """Constant I from U0(0) = 0: U0(t) = I R1 (1 - exp(-t/(R1 C)))."""
    bp = pack_values(battery.SCHEMA.defaults())
    R1, C, I = bp["R1"], bp["C"], 100.0
    t = np.linspace(0, 200.0, 41)
    sol = solve_ivp(lambda t, x: [rc_rate(I, x[0], R1, C)], (0, 200.0), [0.0], t_eval=t,
                    rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(sol.y[0], I * R1 * (1 - np.exp(-t / (R1 * C))), rtol=1e-8, atol=1e-10)
    assert R1 * C == pytest.approx(54.0, rel=1e-3)


def test_pack_scaling_from_cell_data():
    bp = pack_values(battery.SCHEMA.defaults())
    assert bp["R0"] == pytest.approx(0.396)
    assert bp["R1"] == pytest.approx(0.066)
    assert bp["C"] == pytest.approx(818.18, rel=1e-4)
    assert bp["Q0_Ah"] == pytest.approx(62.0)
    assert bp["U_nominal"] == pytest.approx(325.6)
    assert bp["ocv_V"][-1] == pytest.approx(88 * 4.1930)
    # a different arrangement scales the same way
    b = dict(battery.SCHEMA.defaults(), n_series=96, n_parallel=3)
    bp = pack_values(b)
    assert bp["R0"] == pytest.approx(96 * 0.009 / 3)
    assert bp["C"] == pytest.approx(3 * 3.6e4 / 96)
    assert bp["Q0_Ah"] == pytest.approx(93.0)


def test_coulomb_counting_over_constant_current():
    bp = pack_values(battery.SCHEMA.defaults())
    I, T = 62.0, 1800.0    # 1 C for half an hour
    dsoc = soc_rate(I, bp["Q0_Ah"]) * T
    assert dsoc == pytest.approx(-0.5, rel=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_converter_power_balance_identity(seed):
    """The bus solution satisfies U I = Ua Ia + Uf If + P_loss and U = E0 - R0 I."""
    rng = np.random.default_rng(seed)
    E0 = rng.uniform(280, 370)
    R0 = 0.396
    Ia = rng.uniform(-150, 350)
    If = rng.uniform(0.1, 0.5)
    alpha = rng.uniform(-1, 1)
    beta = rng.uniform(0.05, 0.4)
    Ploss = conduction_loss(Ia, 1.0, 0.005)
    U, I, a, b, disc = solve_bus(E0, R0, Ia, If, 0.0, alpha, -1.0, 1.0, 0.0, beta, 0.0, 1.0, Ploss)
    assert disc > 0
    assert (a, b) == pytest.approx((alpha, beta), rel=1e-12)
    assert U * I == pytest.approx(a * U * Ia + b * U * If + Ploss, rel=1e-10, abs=1e-8)
    assert U == pytest.approx(E0 - R0 * I, rel=1e-12)


def test_converter_voltage_command_saturates_at_full_duty():
    """A voltage command above the bus voltage saturates at alpha = 1 and the balance still holds."""
    E0, R0, Ia, If = 350.0, 0.396, 100.0, 0.4
    U, I, a, b, disc = solve_bus(E0, R0, Ia, If, 500.0, 0.0, 0.0, 1.0, 0.0, 0.2, 0.0, 1.0, 0.0)
    assert a == 1.0
    assert U * I == pytest.approx(U * Ia + b * U * If, rel=1e-12)


def test_converter_reports_power_beyond_the_pack():
    """Asking more than Uoc^2 / 4 R0 gives a negative discriminant, not a NaN."""
    E0, R0 = 350.0, 0.396
    pmax = E0 ** 2 / (4 * R0)
    # a voltage command of 1 V per ampere: W = Va Ia exceeds pmax
    Ia = 1000.0
    U, I, a, b, disc = solve_bus(E0, R0, Ia, 0.0, 1.2 * pmax / Ia, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    assert disc < 0
    assert math.isfinite(U) and math.isfinite(I)


def test_transmission_direction_aware_efficiency():
    assert axle_torque(100.0, 50.0, 8.25, 0.98) == pytest.approx(100 * 8.25 * 0.98)
    assert axle_torque(-100.0, 50.0, 8.25, 0.98) == pytest.approx(-100 * 8.25 / 0.98)
    # the gear never creates energy
    for Tm, wm in [(100, 50), (-100, 50), (100, -50), (-100, -50)]:
        assert Tm * wm - axle_torque(Tm, wm, 8.25, 0.98) * wm / 8.25 >= 0


def test_ocv_table_interpolation():
    from evcosim.components.battery import open_circuit_voltage
    bp = pack_values(battery.SCHEMA.defaults())
    assert open_circuit_voltage(0.5, bp["ocv_soc"], bp["ocv_V"]) == pytest.approx(88 * 3.7213)
    mid = open_circuit_voltage(0.375, bp["ocv_soc"], bp["ocv_V"])
    assert mid == pytest.approx(88 * (3.6402 + 3.7213) / 2)


def test_schemas_are_complete():
    for schema in (dc_motor.SCHEMA, battery.SCHEMA, chopper.SCHEMA):
        for p in schema.params:
            assert p.unit and p.doc, p.key


@pytest.mark.parametrize("Ui", [5.0, 50.0, 200.0])
def test_regen_current_stays_at_or_below_the_maximum_power_point(Ui):
    """Braking current never exceeds Ui / (2 Ra): the armature then always delivers
    power (Ua Ia <= 0), the most at Ui / (2 Ra)."""
    from evcosim.components.controllers import armature_command, regen_current
    Ra, Lm, If, ig, eta = 0.516, 1.5, 0.4, 8.25, 0.98
    for T in (10.0, 500.0, 5000.0):
        Ia = regen_current(T, Lm, If, ig, eta, Ui, Ra, 300.0, 1.0)
        assert -Ia <= min(Ui / (2 * Ra), 300.0) + 1e-12
        c, d, lo, hi = armature_command(0, 0.0, 0.5, Ui, Ra, Ia)
        Ua = c                                   # a voltage command: Ua = Ui + Ra Ia_ref
        assert Ua * Ia <= 1e-12
    # fade 0 (below the cut-off speed): no regeneration
    assert regen_current(500.0, Lm, If, ig, eta, Ui, Ra, 300.0, 0.0) == 0.0

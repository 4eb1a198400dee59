"""Model laws against answers computed here, independently of the code: the road
load, the Magic Formula against the published sanity values of a reference tyre,
the field-weakening laws, the pedal laws and the cycle driver's control law.

Every expected value is written out from the documented formula and the
parameters, not read back from the model.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from evcosim.components import controllers as ctl
from evcosim.components import dc_motor
from evcosim.drivers import cycle_tracker
from evcosim.vehicle import bench, longitudinal

VEH = longitudinal.SCHEMA.defaults()
MOTOR = dc_motor.SCHEMA.defaults()
CTL = ctl.SCHEMA.defaults()


def vehicle_params(**changes):
    v = dict(VEH, **changes)
    return v, longitudinal.build(v, driveline_inertia=0.4).params


def forces(p, V, w, u=(0.0, 0.0, 0.0)):
    x = np.zeros(len(longitudinal.STATES))
    x[1], x[2] = V, w
    return longitudinal.forces(x, np.asarray(u, float), p)


# --- road load -------------------------------------------------------------------

@pytest.mark.parametrize("V, grade, fv", [(0.5, 0.0, 0.0), (13.9, 0.0, 0.0), (33.3, 4.0, 0.0),
                                          (25.0, -6.0, 2e-5), (-3.0, 0.0, 0.0)])
def test_road_load_forces_follow_the_documented_law(V, grade, fv):
    """F_aero = 0.5 rho Cx Af V|V|, F_roll = (f0 + fv |V|^n) m g cos(theta) tanh(V / v_eps),
    F_grade = m g sin(theta), theta = atan(grade / 100); to 1e-12 relative."""
    v, p = vehicle_params(grade_percent=grade, fv=fv)
    m, g = 1500.0, 9.81
    th = math.atan(grade / 100.0)
    Fx, Fz, kappa, Fa, Fr, Fg, Fbr, Tbf = forces(p, V, V / v["wheel_radius_m"])
    assert Fa == pytest.approx(0.5 * 1.225 * 0.30 * 2.2 * V * abs(V), rel=1e-12)
    assert Fr == pytest.approx((0.012 + fv * abs(V) ** 2.5) * m * g * math.cos(th) * math.tanh(V / 0.01), rel=1e-12)
    assert Fg == pytest.approx(m * g * math.sin(th), rel=1e-12, abs=1e-12)
    assert kappa == 0.0 and Fx == 0.0                 # rolling without slip passes no force
    # the bench uses the same law (with its equivalent inertia force on top)
    b = dict(bench.SCHEMA.defaults(), grade_percent=grade, fv=fv)
    pb = bench.build(b, motor_inertia=0.05, ratio=8.25, efficiency=0.98).params
    assert bench.load_force(V, pb) == pytest.approx(Fa + Fr + Fg + 2800.0 * math.tanh(V / 0.01), rel=1e-12)


def test_equivalent_masses_of_the_car():
    """m_t = m + 2 J_w / r^2 (rear wheels), J_f = 2 J_w + J_m ig^2 (front wheels and rotor)."""
    from evcosim.scenarios.build import build_model
    model = build_model("full-throttle")
    meta = model.assembly.by_name["vehicle"].meta
    r, Jw, Jm, ig = 0.437264, 1.0, 0.05, 8.25
    assert meta["m_translational_kg"] == pytest.approx(1500.0 + 2 * Jw / r ** 2, rel=1e-14)
    assert meta["J_driven_axle_kgm2"] == pytest.approx(2 * Jw + Jm * ig ** 2, rel=1e-14)


# --- Magic Formula -----------------------------------------------------------------
# MF 6.1 pure longitudinal slip of the reference 205/60R15 tyre (Pacejka 2012,
# App. 3; the public sample.tir set), gamma = 0, nominal pressure, all lambda = 1.
PCX1, PDX1, PDX2 = 1.579, 1.0422, -0.08285
PEX1, PEX2, PEX3, PEX4 = 0.11113, 0.3143, 0.0, 0.001719
PKX1, PKX2, PKX3 = 21.687, 13.728, -0.4098
PHX1, PHX2 = 2.1615e-4, 0.0011598
FZ0 = 4000.0
# published sanity values (pure slip, gamma = 0): Fz, mu_x, K_x_kappa [N], kappa at the Fx peak
SANITY = [(2000.0, 1.084, 36390.0, 0.143), (3000.0, 1.063, 60670.0, 0.129),
          (4000.0, 1.042, 86750.0, 0.122), (6000.0, 1.001, 139570.0, 0.116)]


def mf_coefficients(Fz):
    """(B, C, D, E, SHx) of the MF 6.1 longitudinal curve at load Fz, for kappa > 0."""
    dfz = (Fz - FZ0) / FZ0
    C = PCX1
    D = (PDX1 + PDX2 * dfz) * Fz
    E = (PEX1 + PEX2 * dfz + PEX3 * dfz ** 2) * (1.0 - PEX4)
    K = Fz * (PKX1 + PKX2 * dfz) * math.exp(PKX3 * dfz)
    return K / (C * D), C, D, E, PHX1 + PHX2 * dfz


def mf(k, B, C, D, E):
    return D * math.sin(C * math.atan(B * k - E * (B * k - math.atan(B * k))))


@pytest.mark.parametrize("Fz, mu_x, K_x, kappa_peak", SANITY)
def test_magic_formula_reproduces_the_reference_tyre(Fz, mu_x, K_x, kappa_peak):
    """The car's tyre law with the reference tyre's B, C, D = mu Fz, E: the curve
    equals the hand-coded formula (1e-12), its slope at zero slip is the published
    K_x (tabulated to 4 digits: 1e-3), its peak is mu_x Fz at the published slip
    (3 digits; the model has no horizontal shift, so its peak sits SHx further)."""
    B, C, D, E, SHx = mf_coefficients(Fz)
    L, lf = 2.6, 1.1
    mass = Fz / (9.81 * (L - lf) / L)            # static front axle load = Fz
    v, p = vehicle_params(mass_kg=mass, mu=D / Fz, tyre_B=B, tyre_C=C, tyre_E=E)
    V, r, vlo = 20.0, v["wheel_radius_m"], 1.0

    def Fx(k):   # the model's force at slip k = (w r - V) / sqrt(V^2 + v_lo^2)
        f = forces(p, V, (V + k * math.hypot(V, vlo)) / r)
        assert f[2] == pytest.approx(k, rel=1e-12, abs=1e-15)
        assert f[1] == pytest.approx(Fz, rel=1e-12)
        return f[0]

    for k in np.linspace(0.002, 1.0, 40):
        assert Fx(k) == pytest.approx(mf(k, B, C, D, E), rel=1e-12)
    d = 1e-7
    assert (Fx(d) - Fx(-d)) / (2 * d) == pytest.approx(K_x, rel=1e-3)
    peak = minimize_scalar(lambda k: -Fx(k), bounds=(0.02, 0.5), method="bounded", options=dict(xatol=1e-7))
    assert -peak.fun / Fz == pytest.approx(mu_x, abs=6e-4)
    assert peak.x == pytest.approx(kappa_peak + SHx, abs=6e-4)


def test_tyre_force_never_exceeds_the_friction_limit():
    v, p = vehicle_params(mu=0.3)
    Fz = 1500.0 * 9.81 * 1.5 / 2.6
    ks = np.linspace(-3, 3, 601)
    F = np.array([forces(p, 10.0, (10.0 + k * math.hypot(10.0, 1.0)) / v["wheel_radius_m"])[0] for k in ks])
    assert np.max(np.abs(F)) <= 0.3 * Fz * (1 + 1e-12)
    assert np.max(np.abs(F)) > 0.99 * 0.3 * Fz      # and reaches it (D = mu Fz)
    assert np.all(np.sign(F[ks != 0]) == np.sign(ks[ks != 0]))


# --- field weakening -------------------------------------------------------------

RPM = 60.0 / (2.0 * math.pi)
RF, LF, IF0, TAU = MOTOR["Rf_ohm"], MOTOR["Lf_H"], MOTOR["If0_A"], CTL["tau_field_s"]
NB = CTL["fw_base_speed_rpm"]


@pytest.mark.parametrize("nm, If", [(0.0, 0.4), (1500.0, 0.35), (2744.0, 0.4), (2857.0, 0.4), (3500.0, 0.3),
                                    (5600.0, 0.4), (-4200.0, 0.2)])
def test_smooth_field_weakening_law(nm, If):
    """If_ref = If0 min(1, n_base / |nm|) outside the rounded corner (|nm / n_base - 1|
    >= 0.02); field voltage Rf If_ref + Lf (If_ref - If) / tau_f."""
    If_ref = IF0 * min(1.0, NB / abs(nm)) if nm else IF0
    c, d, lo, hi = ctl.field_command(0, If, nm / RPM, RF, LF, IF0, NB, TAU)
    assert c == pytest.approx(RF * If_ref + LF * (If_ref - If) / TAU, rel=1e-12)
    assert (d, lo, hi) == (0.0, 0.0, 1.0)


def test_the_smooth_law_rounds_its_corner_smoothly():
    """Inside the blend the ratio lies between the two branches' values at the blend's
    ends, equals 1 / (1 + (r - 1) / 2) at the base speed (the step is 1/2 at its middle),
    falls monotonically above it, and joins each branch with its value and its first
    three derivatives (finite differences of the ratio against those of min(1, 1/r)
    just outside the blend)."""
    w = ctl.FW_BLEND
    r = np.linspace(1 - w, 1 + w, 401)
    f = np.array([ctl.field_ratio(x) for x in r])
    assert np.all(f <= 1.0015) and np.all(f >= 1 / (1 + w))   # the largest: 1.0013 at r = 0.9947
    assert ctl.field_ratio(1.0) == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(f[200:]) < 0)
    h = 1e-3 * w
    for end, branch in ((1 - w, lambda x: 1.0), (1 + w, lambda x: 1.0 / x)):
        xs = end + h * np.arange(-4, 5)
        a = np.array([ctl.field_ratio(x) for x in xs])
        b = np.array([branch(x) for x in xs])
        for k in range(4):
            assert np.max(np.abs(np.diff(a, k) - np.diff(b, k))) < 1e-9 * h ** k + 1e-13


@pytest.mark.parametrize("nm, If, delta", [
    (1000.0, 0.4, 0.0), (2799.999, 0.4, 0.0), (2801.0, 0.4, -0.01), (3999.999, 0.3, -0.01),
    (4001.0, 0.3, 0.0), (4299.999, 0.3, 0.0), (4301.0, 0.3, -0.005), (6000.0, 0.2, -0.005),
    (3500.0, 0.1, 0.0), (5000.0, 0.05, 0.0), (-3500.0, 0.4, -0.01)])
def test_source_field_weakening_law(nm, If, delta):
    """The published table: beta = Rf If / Ub + delta (delta 0 up to 2800 rpm, -0.01
    to 4000, 0 to 4300, -0.005 above; 0 whenever If <= 0.1 A). Speeds just inside
    each threshold: nm is recomputed from rad/s."""
    c, d, lo, hi = ctl.field_command(1, If, nm / RPM, RF, LF, IF0, NB, TAU)
    assert c == pytest.approx(RF * If, rel=1e-15)
    assert d == delta and (lo, hi) == (0.0, 1.0)


@pytest.mark.parametrize("nm", [2000.0, 4000.0, 7000.0])
def test_smooth_law_tracks_the_reference_with_its_closed_form_response(nm):
    """Lf dIf/dt = Uf - Rf If with the smooth law's voltage gives
    dIf/dt = (If_ref - If)(Rf / Lf + 1 / tau_f): If(t) = If_ref + (If0 - If_ref) exp(-t / T),
    T = 1 / (Rf / Lf + 1 / tau_f) = 0.154 s. Integrated with the motor's own rate."""
    wm = nm / RPM
    If_ref = IF0 * min(1.0, NB / nm)

    def f(t, x):
        c, d, lo, hi = ctl.field_command(0, x[0], wm, RF, LF, IF0, NB, TAU)
        return [dc_motor.field_rate(c, x[0], RF, LF)]

    t = np.linspace(0.0, 1.0, 11)
    sol = solve_ivp(f, (0.0, 1.0), [IF0], t_eval=t, rtol=1e-11, atol=1e-13)
    T = 1.0 / (RF / LF + 1.0 / TAU)
    np.testing.assert_allclose(sol.y[0], If_ref + (IF0 - If_ref) * np.exp(-t / T), rtol=1e-8, atol=1e-12)


# --- pedal laws ---------------------------------------------------------------------

@pytest.mark.parametrize("gas, brake", [(0.0, 0.0), (0.3, 0.0), (1.0, 0.0), (0.0, 0.2), (0.5, 0.5), (0.8, 0.1)])
def test_pedal_laws(gas, brake):
    """Armature voltage c + d U: source alpha = gas - brake in [-1, 1]; regen without
    brake Ua = (1 - g) Ui + g U, with brake (which wins) Ua = Ui + Ra Ia_ref, duty in [0, 1]."""
    Ui, Ra, U, Ia_ref = 180.0, 0.516, 350.0, -120.0
    c, d, lo, hi = ctl.armature_command(1, gas, brake, Ui, Ra, Ia_ref)
    assert (c, d, lo, hi) == (0.0, gas - brake, -1.0, 1.0)
    c, d, lo, hi = ctl.armature_command(0, gas, brake, Ui, Ra, Ia_ref)
    Ua = Ui + Ra * Ia_ref if brake > 0 else (1 - gas) * Ui + gas * U
    assert c + d * U == pytest.approx(Ua, rel=1e-14)
    assert (lo, hi) == (0.0, 1.0)


@pytest.mark.parametrize("T_front, Ui, fade, which", [
    (200.0, 250.0, 1.0, "torque"), (5000.0, 400.0, 1.0, "current limit"),
    (5000.0, 100.0, 1.0, "maximum power"), (200.0, 250.0, 0.5, "torque"), (5000.0, 300.0, 0.0, "faded")])
def test_regenerative_current_reference(T_front, Ui, fade, which):
    """Ia_ref = -min(T_f eta / (ig Lm If), Ia_max, Ui / (2 Ra)) w(v): each branch."""
    Lm, If, ig, eta, Ra, Imax = 1.5, 0.4, 8.25, 0.98, 0.516, 300.0
    branches = {"torque": T_front * eta / (ig * Lm * If), "current limit": Imax, "maximum power": Ui / (2 * Ra)}
    got = ctl.regen_current(T_front, Lm, If, ig, eta, Ui, Ra, Imax, fade)
    expect = -min(branches.values()) * fade
    assert got == pytest.approx(expect, rel=1e-14, abs=0.0)
    if which != "faded":
        assert min(branches, key=branches.get) == which


def test_regeneration_fades_in_between_the_cutoff_and_twice_it():
    """w(v) = 0 below v_cut, 1 above 2 v_cut, 3 s^2 - 2 s^3 with s = v / v_cut - 1 between."""
    for s in (-0.5, 0.0, 0.25, 0.5, 0.9, 1.0, 1.7):
        expect = 0.0 if s <= 0 else 1.0 if s >= 1 else 3 * s * s - 2 * s ** 3
        assert ctl.smoothstep(s) == pytest.approx(expect, abs=1e-15)


# --- cycle driver --------------------------------------------------------------------

def driver(cycle_t, cycle_v, m_eq=1540.0, grade=0.0, fv=0.0, **changes):
    d = dict(cycle_tracker.SCHEMA.defaults(), **changes)
    veh = dict(VEH, grade_percent=grade, fv=fv)
    return d, cycle_tracker.build(d, cycle_t, cycle_v, m_eq=m_eq, vehicle=veh)


@pytest.mark.parametrize("v_ref, grade, fv", [(10.0, 0.0, 0.0), (30.0, 0.0, 0.0), (20.0, 5.0, 0.0), (25.0, 0.0, 2e-5)])
def test_driver_feed_forward_is_the_road_load(v_ref, grade, fv):
    """With Kp = Ki = 0 on a constant cycle the demanded acceleration is the road load
    F(v) / m_eq = (0.5 rho Cx Af v^2 + (f0 + fv v^n) m g cos + m g sin) / m_eq, and the gas pedal
    a_dem / a_gas(V), a_gas = a_gas0 max(1 - V / v_gas0, k_min)."""
    m_eq, th = 1540.0, math.atan(grade / 100)
    d, sub = driver([0.0, 100.0], [v_ref, v_ref], m_eq=m_eq, grade=grade, fv=fv, Kp_per_s=0.0, Ki_per_s2=0.0)
    F = 0.5 * 1.225 * 0.30 * 2.2 * v_ref ** 2 + (0.012 + fv * v_ref ** 2.5) * 1500 * 9.81 * math.cos(th) + \
        1500 * 9.81 * math.sin(th)
    for V in (v_ref, 0.9 * v_ref):
        gas, brake, v_raw, e, a_dem, a_sat = cycle_tracker._control(50.0, np.zeros(1), np.array([V]), sub.params)
        assert a_dem == pytest.approx(F / m_eq, rel=1e-12)
        assert gas == pytest.approx(F / m_eq / (3.0 * max(1 - V / 45.0, 0.15)), rel=1e-12) and brake == 0.0
        assert v_raw == v_ref and e == pytest.approx(v_ref - V, rel=1e-14)


def test_driver_pi_and_preview_on_a_ramp():
    """On a linear ramp (whose monotone cubic interpolant is the line) the preview
    gives the ramp's slope; a_dem = slope + F(v_ref) / m_eq + Kp e + Ki q; braking
    demand maps to brake = -a_dem / a_brake; the anti-windup rate is
    e + (a_sat - a_dem) / (Ki T_aw)."""
    m_eq, slope = 1540.0, 0.8
    t = [0.0, 10.0, 20.0, 30.0, 40.0]
    v = [0.0, 8.0, 16.0, 24.0, 32.0]
    d, sub = driver(t, v, m_eq=m_eq)
    Kp, Ki, Taw = d["Kp_per_s"], d["Ki_per_s2"], d["T_aw_s"]
    for tt, V, q in [(15.0, 11.0, 0.3), (15.0, 12.0, -2.0), (25.0, 19.0, 1.0), (25.0, 20.2, 0.0),
                         (15.0, 20.0, -1.0)]:
        vr = slope * tt
        F = 0.5 * 1.225 * 0.30 * 2.2 * vr ** 2 + 0.012 * 1500 * 9.81
        a = slope + F / m_eq + Kp * (vr - V) + Ki * q
        gas, brake, v_raw, e, a_dem, a_sat = cycle_tracker._control(tt, np.array([q]), np.array([V]), sub.params)
        assert a_dem == pytest.approx(a, rel=1e-12)
        a_gas = 3.0 * max(1 - V / 45.0, 0.15)
        if a >= 0:
            assert gas == pytest.approx(min(a / a_gas, 1.0), rel=1e-12) and brake == 0.0
            sat = min(a / a_gas, 1.0) * a_gas
        else:
            assert brake == pytest.approx(min(-a / 6.0, 1.0), rel=1e-12) and gas == 0.0
            sat = -min(-a / 6.0, 1.0) * 6.0
        dx = np.zeros(1)
        cycle_tracker.derivatives(tt, np.array([q]), np.array([V]), sub.params, dx)
        assert dx[0] == pytest.approx((vr - V) + (sat - a) / (Ki * Taw), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("v_ref, dv", [(20.0, 0.01), (20.0, -0.01), (8.0, 0.005)])
def test_driver_closed_loop_follows_the_linearised_pi_response(v_ref, dv):
    """The driver on a plant that answers the pedals exactly as its pedal scale
    assumes, started dv below a constant cycle speed: unsaturated, the loop is
    e' = -Kp e - Ki q - (a_road(V) - a_road(v_ref)), q' = e, linearised
    e'' + k e' + Ki e = 0 with k = Kp + 2 c2 v_ref, e(0) = dv, e'(0) = -k dv.
    Measured agreement 1e-7 to 4.6e-7 of dv (the drag's second-order term and the
    integration); asserted at 2e-6. Leaving the drag's slope 2 c2 v_ref out of k
    (0.5 % of Kp) would be a 1e-3 error."""
    from _odes import pedal_plant_derivatives, pedal_plant_outputs
    from evcosim.coupling.tight import Assembly
    from evcosim.solvers.base import SolverOptions
    from evcosim.solvers.registry import get_solver
    from evcosim.subsystem import Subsystem

    m_eq = 1540.0
    d, drv = driver([0.0, 100.0], [v_ref, v_ref], m_eq=m_eq)
    c0, c2 = 0.012 * 1500 * 9.81 / m_eq, 0.5 * 1.225 * 0.30 * 2.2 / m_eq
    plant = Subsystem("car", ("V",), ("gas", "brake"), ("V",), dict(V="m/s", gas="-", brake="-"),
                      np.array([3.0, 45.0, 0.15, 6.0, c0, c2]), np.array([v_ref - dv]),
                      pedal_plant_derivatives, pedal_plant_outputs, atol=np.array([1e-6]))
    asm = Assembly([plant, drv], [("car.V", "driver.V"), ("driver.gas", "car.gas"),
                                  ("driver.brake", "car.brake")])
    t = np.linspace(0.0, 10.0, 101)
    sol = get_solver("cvode-bdf").solve(asm.problem(), t, SolverOptions(rtol=1e-11, atol=1e-6))
    assert sol.status == "success", sol.message
    V = sol.y[:, asm.state_names.index("car.V")]
    k, Ki = d["Kp_per_s"] + 2 * c2 * v_ref, d["Ki_per_s2"]
    s1, s2 = np.roots([1.0, k, Ki])              # two real roots for the default gains
    A = dv * (-k - s2) / (s1 - s2)               # e = A exp(s1 t) + B exp(s2 t)
    e = A * np.exp(s1 * t) + (dv - A) * np.exp(s2 * t)
    assert np.max(np.abs((v_ref - V) - e)) < 2e-6 * abs(dv)

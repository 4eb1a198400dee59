"""The compiled Magic Formula against tyre-mf.md's sanity values and hand-coded
equations; mirroring, combined-slip weights, moments and the transient slips."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from evcosim.vehicle.tyre import (coefficient_array, combined_weights, effective_slips, forces, fx_pure,
                                  fy_pure, low_speed_damping, mirrored, mz_pure, offset_fade,
                                  overturning_moment, relaxation_lengths, rolling_moment, shipped_tyre,
                                  slip_rates, slip_stiffnesses)
from evcosim.vehicle.tyre.mf import INDEX


@pytest.fixture(scope="module")
def s1():
    return shipped_tyre("205/60R15")


@pytest.fixture(scope="module")
def s2():
    return shipped_tyre("245/40R18")


@pytest.fixture(scope="module")
def p1(s1):
    return coefficient_array(s1)


@pytest.fixture(scope="module")
def p2(s2):
    return coefficient_array(s2)


# ------------------------------------------------ hand-coded pure slip (gamma = 0)

def hand_fx0(c, kappa, fz):
    """Eqs. 4.E9-4.E18 at gamma = 0, nominal pressure, lambda = 1 (tyre-mf.md sec. 4)."""
    fz0 = c.value("LFZO") * c.value("FNOMIN")
    dfz = (fz - fz0) / fz0
    shx = c.value("PHX1") + c.value("PHX2") * dfz
    kx = kappa + shx
    cx = c.value("PCX1")
    dx = (c.value("PDX1") + c.value("PDX2") * dfz) * fz
    ex = min((c.value("PEX1") + c.value("PEX2") * dfz + c.value("PEX3") * dfz ** 2)
             * (1 - c.value("PEX4") * np.sign(kx)), 1.0)
    kxk = fz * (c.value("PKX1") + c.value("PKX2") * dfz) * math.exp(c.value("PKX3") * dfz)
    bx = kxk / (cx * dx)
    svx = fz * (c.value("PVX1") + c.value("PVX2") * dfz)
    return dx * math.sin(cx * math.atan(bx * kx - ex * (bx * kx - math.atan(bx * kx)))) + svx, shx, kxk


def hand_fy0(c, alpha, fz):
    """Eqs. 4.E19-4.E30 at gamma = 0 (PAC2002: PKY4 = 2)."""
    fz0 = c.value("LFZO") * c.value("FNOMIN")
    dfz = (fz - fz0) / fz0
    pky4 = c.value("PKY4") if c.version == 61 else 2.0
    kya = c.value("PKY1") * fz0 * math.sin(pky4 * math.atan(fz / (c.value("PKY2") * fz0)))
    shy = c.value("PHY1") + c.value("PHY2") * dfz
    svy = fz * (c.value("PVY1") + c.value("PVY2") * dfz)
    ay = alpha + shy
    cy = c.value("PCY1")
    dy = (c.value("PDY1") + c.value("PDY2") * dfz) * fz
    ey = min((c.value("PEY1") + c.value("PEY2") * dfz) * (1 - c.value("PEY3") * np.sign(ay)), 1.0)
    by = kya / (cy * dy)
    return dy * math.sin(cy * math.atan(by * ay - ey * (by * ay - math.atan(by * ay)))) + svy, shy, kya


def hand_weights(c, kappa, alpha, fz):
    fz0 = c.value("LFZO") * c.value("FNOMIN")
    dfz = (fz - fz0) / fz0

    def g(b, cc, e, x, sh):
        f = lambda u: math.cos(cc * math.atan(b * u - e * (b * u - math.atan(b * u))))   # noqa: E731
        return f(x + sh) / f(sh), 1.0 / f(sh)
    bxa = c.value("RBX1") * math.cos(math.atan(c.value("RBX2") * kappa))
    gxa = g(bxa, c.value("RCX1"), min(c.value("REX1") + c.value("REX2") * dfz, 1), alpha, c.value("RHX1"))
    byk = c.value("RBY1") * math.cos(math.atan(c.value("RBY2") * (alpha - c.value("RBY3"))))
    shyk = c.value("RHY1") + c.value("RHY2") * dfz
    gyk = g(byk, c.value("RCY1"), min(c.value("REY1") + c.value("REY2") * dfz, 1), kappa, shyk)
    return gxa, gyk, shyk


@pytest.mark.parametrize("name", ["205/60R15", "245/40R18"])
def test_pure_slip_matches_the_hand_coded_equations(name):
    c = shipped_tyre(name)
    p = coefficient_array(c)
    for fz in (1500.0, 4000.0, 7000.0):
        for s in (-0.6, -0.08, -0.004, 0.0, 0.003, 0.05, 0.3, 0.9):
            assert fx_pure(p, s, fz, 0.0) == pytest.approx(hand_fx0(c, s, fz)[0], rel=1e-12, abs=1e-9)
            a = 0.5 * s
            assert fy_pure(p, a, fz, 0.0) == pytest.approx(hand_fy0(c, a, fz)[0], rel=1e-12, abs=1e-9)
    assert fx_pure(p, 0.1, 0.0, 0.0) == 0.0 == fy_pure(p, 0.1, -5.0, 0.0)


def _peak(f, lo, hi, n=2001):
    """(x, f(x)) at the maximum of f on [lo, hi]: a grid, then Brent around the best point."""
    xs = np.linspace(lo, hi, n)
    i = int(np.argmax([f(x) for x in xs]))
    r = minimize_scalar(lambda x: -f(x), bounds=(xs[max(i - 1, 0)], xs[min(i + 1, n - 1)]), method="bounded",
                        options={"xatol": 1e-10})
    return r.x, -r.fun


# tyre-mf.md section 5, S1: Fz, mu_x, mu_y peak (alpha > 0 branch, incl. SVy), alpha at the peak [deg],
# Kya [N/rad], Kya/Fz [1/rad], Kxk [N], kappa at the Fx peak, sigma_k, sigma_a [m]
S1_TABLE = [(2000, 1.084, 0.935, 8.6, 32950, 16.5, 36390, 0.143, 0.27, 0.29),
            (3000, 1.063, 0.910, 8.9, 45010, 15.0, 60670, 0.129, 0.43, 0.40),
            (4000, 1.042, 0.885, 9.4, 53350, 13.3, 86750, 0.122, 0.62, 0.48),
            (6000, 1.001, 0.835, 11.0, 60750, 10.1, 139570, 0.116, 1.09, 0.56)]


@pytest.mark.parametrize("row", S1_TABLE, ids=[str(r[0]) for r in S1_TABLE])
def test_s1_curves_give_the_sanity_values(s1, p1, row):
    fz, mux, muy_pk, a_pk, kya, kya_fz, kxk, k_pk, sk, sa = row
    # mu_x: half the peak-to-peak span of Fx0 over kappa in [-1, 1] (the SVx offset cancels)
    _, fmax = _peak(lambda k: fx_pure(p1, k, fz, 0.0), 0.0, 1.0)
    _, fmin = _peak(lambda k: -fx_pure(p1, k, fz, 0.0), -1.0, 0.0)
    assert (fmax + fmin) / (2 * fz) == pytest.approx(mux, abs=5e-4)
    kx_pk, _ = _peak(lambda k: fx_pure(p1, k, fz, 0.0), 0.0, 1.0)
    assert kx_pk == pytest.approx(k_pk, abs=5e-4)
    # the lateral peak on the alpha > 0 branch (Fy < 0 there: PKY1 < 0)
    a, fpk = _peak(lambda x: -fy_pure(p1, x, fz, 0.0), 0.0, 0.5)
    assert fpk / fz == pytest.approx(muy_pk, abs=5e-4)
    assert math.degrees(a) == pytest.approx(a_pk, abs=0.05)
    # slopes at the curves' origins (alpha = -SHy, kappa = -SHx, from the hand formulas)
    _, shy, kya_hand = hand_fy0(s1, 0.0, fz)
    _, shx, kxk_hand = hand_fx0(s1, 0.0, fz)
    h = 1e-6
    slope_y = (fy_pure(p1, -shy + h, fz, 0.0) - fy_pure(p1, -shy - h, fz, 0.0)) / (2 * h)
    slope_x = (fx_pure(p1, -shx + h, fz, 0.0) - fx_pure(p1, -shx - h, fz, 0.0)) / (2 * h)
    assert -slope_y == pytest.approx(kya, abs=5.5)          # the table rounds to 10 N/rad
    assert -slope_y / fz == pytest.approx(kya_fz, abs=0.05)
    assert slope_x == pytest.approx(kxk, abs=5.5)
    assert slip_stiffnesses(p1, fz, 0.0) == pytest.approx((slope_x, slope_y), rel=1e-6)
    assert relaxation_lengths(p1, fz, 0.0) == pytest.approx((sk, sa), abs=5e-3)


# S2: Fz, mu_x = PDX1 + PDX2 dfz, mu_y = PDY1 + PDY2 dfz, Kya, Kxk, sigma_k (-PTX3 form), sigma_a
S2_TABLE = [(2000, 1.254, 1.137, 41150, 39750, 0.39, 0.29),
            (4018, 1.170, 1.045, 69790, 90090, 0.83, 0.49),
            (6000, 1.087, 0.954, 83060, 151420, 1.21, 0.58)]


@pytest.mark.parametrize("row", S2_TABLE, ids=[str(r[0]) for r in S2_TABLE])
def test_s2_curves_give_the_sanity_values(s2, p2, row):
    fz, mux, muy, kya, kxk, sk, sa = row
    _, fmax = _peak(lambda k: fx_pure(p2, k, fz, 0.0), 0.0, 1.0)
    _, fmin = _peak(lambda k: -fx_pure(p2, k, fz, 0.0), -1.0, 0.0)
    assert (fmax + fmin) / (2 * fz) == pytest.approx(mux, abs=5e-4)
    _, fmax = _peak(lambda a: fy_pure(p2, a, fz, 0.0), -0.6, 0.0)
    _, fmin = _peak(lambda a: -fy_pure(p2, a, fz, 0.0), 0.0, 0.6)
    assert (fmax + fmin) / (2 * fz) == pytest.approx(muy, abs=5e-4)
    _, shy, _ = hand_fy0(s2, 0.0, fz)
    _, shx, _ = hand_fx0(s2, 0.0, fz)
    h = 1e-6
    slope_y = (fy_pure(p2, -shy + h, fz, 0.0) - fy_pure(p2, -shy - h, fz, 0.0)) / (2 * h)
    slope_x = (fx_pure(p2, -shx + h, fz, 0.0) - fx_pure(p2, -shx - h, fz, 0.0)) / (2 * h)
    assert -slope_y == pytest.approx(kya, abs=5.5)
    assert slope_x == pytest.approx(kxk, abs=5.5)
    assert relaxation_lengths(p2, fz, 0.0) == pytest.approx((sk, sa), abs=5e-3)


def test_camber_stiffness_and_scaling_factors(s1, p1):
    fz = 4000.0
    _, shy, _ = hand_fy0(s1, 0.0, fz)
    h = 1e-6
    # at alpha = -SHy the camber enters only through the shifts: dFy/dgamma = Kyg0 = Fz (PKY6 + PKY7 dfz)
    dfy = (fy_pure(p1, -shy, fz, h) - fy_pure(p1, -shy, fz, -h)) / (2 * h)
    assert dfy == pytest.approx(fz * s1.value("PKY6"), rel=1e-5)
    # camber lowers the cornering stiffness by (1 - PKY3 |gamma|)
    k0, k1 = slip_stiffnesses(p1, fz, 0.0)[1], slip_stiffnesses(p1, fz, 0.1)[1]
    assert k1 / k0 == pytest.approx(1 - 0.1 * s1.value("PKY3"), rel=1e-12)
    # road friction scales the peaks: mu = 0.5 halves the peak-to-peak span of Fy
    span = lambda mu: (_peak(lambda a: forces(p1, 0.0, a, fz, 0.0, mu, 1.0)[1], -0.5, 0.0)[1]   # noqa: E731
                       + _peak(lambda a: -forces(p1, 0.0, a, fz, 0.0, mu, 1.0)[1], 0.0, 0.5)[1])
    assert span(0.5) / span(1.0) == pytest.approx(0.5, rel=1e-4)
    # LKY scales the cornering stiffness
    q = p1.copy()
    q[INDEX["LKY"]] = 2.0
    assert slip_stiffnesses(q, fz, 0.0)[1] == pytest.approx(2 * slip_stiffnesses(p1, fz, 0.0)[1], rel=1e-12)


# -------------------------------------------------------------- mirroring

def test_left_right_pair_has_no_net_pull(s1, p1):
    pr = coefficient_array(s1, side="right")
    assert np.array_equal(pr, mirrored(p1)) and np.array_equal(mirrored(pr), p1)
    for fz in (2000.0, 4000.0, 6000.0):
        fl = forces(p1, 0.0, 0.0, fz, 0.0, 1.0, 1.0)
        fr = forces(pr, 0.0, 0.0, fz, 0.0, 1.0, 1.0)
        assert abs(fl[1]) > 10.0                      # one tyre alone pulls (ply-steer/conicity offsets)
        assert fl[1] + fr[1] == pytest.approx(0.0, abs=1e-9)
        assert fl[2] + fr[2] == pytest.approx(0.0, abs=1e-9)
        assert fl[0] == fr[0]


def test_mirrored_tyre_is_the_reflection(p1, p2):
    rng = np.random.default_rng(7)
    for p in (p1, p2):
        q = mirrored(p)
        for _ in range(200):
            k, a, g = rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.1)
            fz = rng.uniform(500.0, 8000.0)
            fx, fy, mz = forces(p, k, a, fz, g, 1.0, 1.0)
            gx, gy, gz = forces(q, k, -a, fz, -g, 1.0, 1.0)
            assert gx == pytest.approx(fx, rel=1e-12, abs=1e-9)
            assert gy == pytest.approx(-fy, rel=1e-12, abs=1e-9)
            assert gz == pytest.approx(-mz, rel=1e-12, abs=1e-9)
            assert overturning_moment(q, -fy, fz, -g) == pytest.approx(-overturning_moment(p, fy, fz, g),
                                                                        rel=1e-12, abs=1e-9)


# ------------------------------------------------------------ combined slip

def test_combined_weights_in_range_and_one_at_zero_other_slip(s1, p1):
    ks = np.linspace(s1.values["KPUMIN"], s1.values["KPUMAX"], 41)
    als = np.linspace(s1.values["ALPMIN"], s1.values["ALPMAX"], 41)
    for fz in (1000.0, 4000.0, 8000.0):
        for k in ks:
            for a in als:
                gxa, gyk = combined_weights(p1, k, a, fz, 0.0)
                (hx, capx), (hy, capy), shyk = hand_weights(s1, k, a, fz)
                assert gxa == pytest.approx(hx, rel=1e-12) and gyk == pytest.approx(hy, rel=1e-12)
                assert 0.0 <= gxa <= capx and 0.0 <= gyk <= capy
                # above 1 only between zero of the other slip and the MF's own shift
                if abs(a + s1.value("RHX1")) >= abs(s1.value("RHX1")):
                    assert gxa <= 1.0
                if abs(k + shyk) >= abs(shyk):
                    assert gyk <= 1.0
            assert combined_weights(p1, k, 0.0, fz, 0.0)[0] == 1.0
        for a in als:
            assert combined_weights(p1, 0.0, a, fz, 0.0)[1] == 1.0


def test_combined_weights_fall_with_the_other_slip(p1):
    fz = 4000.0
    gxa = [combined_weights(p1, 0.05, a, fz, 0.0)[0] for a in np.linspace(0.001, 0.5, 100)]
    gyk = [combined_weights(p1, k, math.radians(4), fz, 0.0)[1] for k in np.linspace(0.0, 1.0, 100)]
    assert gxa[0] < 1 and gyk[1] < 1
    assert np.all(np.diff(gxa) < 0) and np.all(np.diff(gyk) < 0)
    assert combined_weights(p1, 0.05, math.radians(4), fz, 0.0)[0] < 1.0
    assert combined_weights(p1, 0.1, math.radians(4), fz, 0.0)[1] < 1.0


def test_combined_forces_reduce_to_pure_and_stay_inside_friction(s1, p1):
    fz = 4000.0
    for k in (-0.3, 0.02, 0.2):
        assert forces(p1, k, 0.0, fz, 0.0, 1.0, 1.0)[0] == pytest.approx(fx_pure(p1, k, fz, 0.0), rel=1e-14)
    for a in (-0.2, 0.01, 0.1):
        fx, fy, mz = forces(p1, 0.0, a, fz, 0.0, 1.0, 1.0)
        assert fy == pytest.approx(fy_pure(p1, a, fz, 0.0), rel=1e-14)
        s = s1.value("UNLOADED_RADIUS") * (s1.value("SSZ1") + s1.value("SSZ2") * fy / fz)
        assert mz == pytest.approx(mz_pure(p1, a, fz, 0.0) + s * fx, rel=1e-12)
    # the friction ellipse, exceeded at most by the kappa-induced side force SVyk <= (RVY1 + RVY2 dfz) mu_y Fz
    mux, muy = s1.value("PDX1"), s1.value("PDY1")
    worst = 0.0
    for k in np.linspace(-1, 1, 81):
        for a in np.linspace(-0.5, 0.5, 81):
            fx, fy, _ = forces(p1, k, a, fz, 0.0, 1.0, 1.0)
            worst = max(worst, math.hypot(fx / (mux * fz), fy / (muy * fz)))
    assert worst <= 1.0 + s1.value("RVY1") + 0.01


# ---------------------------------------------------------------- moments

def test_rolling_and_overturning_moments_by_hand(s1, p1):
    r0, fz0 = s1.value("UNLOADED_RADIUS"), s1.value("FNOMIN")
    for fz, v in ((3000.0, 10.0), (5000.0, 30.0)):
        vr = v / s1.value("LONGVL")
        want = -math.tanh(3 * v / s1.value("VXLOW")) * fz * r0 * (
            s1.value("QSY1") + s1.value("QSY3") * vr + s1.value("QSY4") * vr ** 4) * (fz / fz0) ** s1.value("QSY7")
        assert rolling_moment(p1, 0.0, fz, 0.0, v) == pytest.approx(want, rel=1e-12)
        assert rolling_moment(p1, 0.0, fz, 0.0, -v) == pytest.approx(-want, rel=1e-12)
        # rolling-resistance coefficient My/(Fz R0) ~ QSY1 at low speed and nominal load
    assert -rolling_moment(p1, 0.0, fz0, 0.0, 1.0) / (fz0 * r0) == pytest.approx(0.00702, rel=0.01)
    assert rolling_moment(p1, 0.0, fz0, 0.0, 0.0) == 0.0
    fy, fz = -3000.0, 4000.0
    want = r0 * fz * (s1.value("QSX1") + s1.value("QSX3") * fy / fz0 + s1.value("QSX4") * math.cos(
        s1.value("QSX5") * math.atan((s1.value("QSX6") * fz / fz0) ** 2)) * math.sin(
        s1.value("QSX8") * math.atan(s1.value("QSX9") * fy / fz0)))
    assert overturning_moment(p1, fy, fz, 0.0) == pytest.approx(want, rel=1e-12)


# --------------------------------------------------------------- transient

def test_tyre_at_rest_stays_at_rest(p1):
    fz = 4000.0
    out = np.empty(2)
    for state in (np.zeros(2), np.array([0.02, -0.01])):
        y = state.copy()
        for _ in range(10000):              # 10 s at 1 ms, explicit Euler: any drift would add up
            slip_rates(p1, y, 0.0, 0.0, 0.0, fz, 0.0, out)
            y += 1e-3 * out
        assert np.array_equal(y, state)
    # zero state at standstill: the offsets fade out, no force, no moment
    k, a = effective_slips(p1, np.zeros(2), 0.0, 0.0, 0.0, fz, 0.0)
    assert forces(p1, k, a, fz, 0.0, 1.0, offset_fade(p1, 0.0)) == (0.0, 0.0, 0.0)
    # without the fade the same tyre would push (the test can fail)
    assert abs(forces(p1, 0.0, 0.0, fz, 0.0, 1.0, 1.0)[1]) > 10.0


def test_step_response_is_first_order_at_constant_speed(s1, p1):
    fz, vx, vsx, vsy = 4000.0, 10.0, -0.5, 0.3
    sk = fz * s1.value("PTX1") * s1.value("UNLOADED_RADIUS") / fz        # dfz = 0
    sa = s1.value("PTY1") * math.sin(2 * math.atan(1 / s1.value("PTY2"))) * s1.value("UNLOADED_RADIUS")
    out = np.empty(2)

    def rhs(t, y):
        slip_rates(p1, y, vx, vsx, vsy, fz, 0.0, out)
        return out.copy()
    ts = np.array([0.5, 1.0, 2.0, 5.0]) * sk / vx
    sol = solve_ivp(rhs, (0.0, ts[-1]), [0.0, 0.0], t_eval=ts, rtol=1e-11, atol=1e-14, method="DOP853")
    assert sol.y[0] == pytest.approx(-vsx / vx * (1 - np.exp(-vx * ts / sk)), rel=1e-8)
    assert sol.y[1] == pytest.approx(vsy / vx * (1 - np.exp(-vx * ts / sa)), rel=1e-5)
    # above VXLOW the MF sees the states as they are
    assert effective_slips(p1, np.array([0.03, 0.2]), 5.0, 1.0, 1.0, fz, 0.0) == (0.03, math.atan(0.2))


def test_low_speed_damping_stops_the_standstill_oscillation(p1):
    """A 400 kg corner on a locked wheel, released with a deflected carcass: the
    undamped spring rings; the low-speed damping term settles it."""
    fz, m, dt = 4000.0, 400.0, 5e-4
    kxk = slip_stiffnesses(p1, fz, 0.0)[0]
    assert low_speed_damping(p1, 0.5) == pytest.approx(p1[INDEX["KVLOW0"]] * 0.5, rel=1e-12)
    k_eff = effective_slips(p1, np.array([0.0, 0.0]), 0.5, 0.1, 0.0, fz, 0.0)[0]
    assert k_eff == pytest.approx(-low_speed_damping(p1, 0.5) * 0.1 / kxk, rel=1e-12)

    def amplitude_after(p, seconds):
        out = np.empty(2)

        def f(y):
            v = y[2]
            k, a = effective_slips(p, y[:2], v, v, 0.0, fz, 0.0)
            fx = forces(p, k, a, fz, 0.0, 1.0, 0.0)[0]
            slip_rates(p, y[:2], v, v, 0.0, fz, 0.0, out)
            return np.array([out[0], out[1], fx / m])
        y = np.array([0.01, 0.0, 0.0])
        late = 0.0
        for i in range(int(seconds / dt)):
            k1 = f(y)
            k2 = f(y + 0.5 * dt * k1)
            k3 = f(y + 0.5 * dt * k2)
            k4 = f(y + dt * k3)
            y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if i * dt > seconds - 0.5:
                late = max(late, abs(y[0]))
        return late
    undamped = p1.copy()
    undamped[INDEX["KVLOW0"]] = 0.0
    assert amplitude_after(undamped, 2.0) > 0.005
    assert amplitude_after(p1, 2.0) < 0.001

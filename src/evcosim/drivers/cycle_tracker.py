"""Closed-loop driver that tracks a speed-versus-time cycle with gas and brake pedals.

A PI controller on the speed error with feed-forward of the road load and of the
cycle's acceleration, written as a demanded acceleration [m/s^2]:

    e      = v_ref(t) - V
    a_ff   = (v_ref(t + tp) - v_ref(t)) / tp + (F_road(v_ref) / m_eq)      (preview tp)
    a_dem  = a_ff + Kp e + Ki q,                                             q = int e dt
    gas    = clip( a_dem / a_gas(V), 0, 1),     a_gas(V) = a_gas0 max(1 - V / v_gas0, k_min)
    brake  = clip(-a_dem / a_brake, 0, 1)

Anti-windup by back-calculation: dq/dt = e + (a_sat - a_dem) / (Ki T_aw), where
a_sat is the demand the saturated pedals actually ask for. The controller follows
v_ref, the monotone cubic Hermite interpolant of the tabulated cycle (Fritsch &
Carlson, SIAM J. Numer. Anal. 17, 1980), and previews it over tp for the
feed-forward: both are C1 in time, where the piecewise-linear table has a kink
every second that would cost a stiff integrator a step-size collapse each second
(a human driver also looks ahead). The tracking error is reported against the
official piecewise-linear schedule (output v_target). F_road uses the car's own
road-load parameters.

State [q (m)]; input [V (m/s)]; outputs [gas, brake, v_target (m/s)].
Packed parameters: 13 scalars, then the cycle table (n, t..., v..., slopes...).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._numeric import interp1

from ..params import Param, Schema
from ..subsystem import Subsystem

SCHEMA = Schema("driver", [
    Param("cycle", "udds", "-", "built-in cycle (udds, hwfet, us06, wltc3b, nedc) or a CSV file path; "
          "several joined by '+' are driven back to back (udds+hwfet)", kind="str"),
    Param("repeat", 1, "-", "times the cycle (or the '+' sequence) is driven back to back", kind="int", lo=1),
    Param("Kp_per_s", 2.0, "1/s", "proportional gain (demanded acceleration per speed error)", lo=0.0),
    Param("Ki_per_s2", 0.5, "1/s^2", "integral gain", lo=0.0),
    Param("T_aw_s", 1.0, "s", "anti-windup back-calculation time constant", lo=0.0, lo_open=True),
    Param("preview_s", 1.0, "s", "look-ahead of the feed-forward", lo=0.0, lo_open=True),
    Param("a_gas_mps2", 3.0, "m/s^2", "acceleration at full gas from low speed (pedal scale)",
          lo=0.0, lo_open=True),
    Param("v_gas_zero_mps", 45.0, "m/s", "speed at which the gas pedal scale would vanish", lo=0.0, lo_open=True),
    Param("gas_scale_min", 0.15, "-", "lowest fraction of a_gas kept at high speed", lo=0.0, lo_open=True, hi=1.0),
    Param("a_brake_mps2", 6.0, "m/s^2", "deceleration at full brake (pedal scale)", lo=0.0, lo_open=True),
], doc="cycle-tracking PI driver")

STATES = ("q",)
INPUTS = ("V",)
OUTPUTS = ("gas", "brake", "v_target")
UNITS = dict(q="m", V="m/s", gas="-", brake="-", v_target="m/s")

KP, KI, TAW, TP, AGAS, VGAS0, KMIN, ABRAKE, C0, C2, GSIN, CV, FVN = range(13)
N_SCALAR = 13


def pchip_slopes(t, v):
    """Knot slopes of the monotone piecewise-cubic Hermite interpolant (SciPy's
    PCHIP: no overshoot, so a cycle's stops stay at zero speed)."""
    from scipy.interpolate import PchipInterpolator
    return PchipInterpolator(t, v).derivative()(t)


@njit(cache=True, inline="always")
def hermite(t, tt, vv, mm):
    """Cubic Hermite interpolant through (tt, vv) with slopes mm, held at the ends."""
    n = tt.size
    if t <= tt[0]:
        return vv[0]
    if t >= tt[n - 1]:
        return vv[n - 1]
    i = np.searchsorted(tt, t) - 1
    h = tt[i + 1] - tt[i]
    s = (t - tt[i]) / h
    s2 = s * s
    s3 = s2 * s
    return ((2 * s3 - 3 * s2 + 1) * vv[i] + (s3 - 2 * s2 + s) * h * mm[i]
            + (-2 * s3 + 3 * s2) * vv[i + 1] + (s3 - s2) * h * mm[i + 1])


@njit(cache=True, inline="always")
def _ref(p, t):
    """Smooth reference speed and previewed acceleration; raw (linear) target speed."""
    n = int(p[N_SCALAR])
    a0 = N_SCALAR + 1
    tt = p[a0:a0 + n]
    vv = p[a0 + n:a0 + 2 * n]
    mm = p[a0 + 2 * n:a0 + 3 * n]
    v = hermite(t, tt, vv, mm)
    a = (hermite(t + p[TP], tt, vv, mm) - v) / p[TP]
    return v, a, interp1(t, tt, vv)


@njit(cache=True, inline="always")
def _control(t, x, u, p):
    V = u[0]
    v_ref, a_prev, v_raw = _ref(p, t)
    e = v_ref - V
    a_road = (p[C0] + p[CV] * abs(v_ref) ** p[FVN]) * np.tanh(v_ref / 0.01) + p[C2] * v_ref * abs(v_ref) + p[GSIN]
    a_dem = a_prev + a_road + p[KP] * e + p[KI] * x[0]
    a_gas = p[AGAS] * max(1.0 - abs(V) / p[VGAS0], p[KMIN])
    gas = 0.0
    brake = 0.0
    if a_dem >= 0.0:
        gas = min(a_dem / a_gas, 1.0)
        a_sat = gas * a_gas
    else:
        brake = min(-a_dem / p[ABRAKE], 1.0)
        a_sat = -brake * p[ABRAKE]
    return gas, brake, v_raw, e, a_dem, a_sat


@njit(cache=True, inline="always")
def _rate(c, p, dx):
    gas, brake, v_raw, e, a_dem, a_sat = c
    aw = 0.0
    if p[KI] > 0.0:
        aw = (a_sat - a_dem) / (p[KI] * p[TAW])
    dx[0] = e + aw


@njit(cache=True, inline="always")
def _signals(c, v):
    v[0] = c[0]   # gas
    v[1] = c[1]   # brake
    v[2] = c[2]   # raw reference speed


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    c = _control(t, x, u, p)
    _signals(c, v)
    _rate(c, p, dx)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    _rate(_control(t, x, u, p), p, dx)


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    _signals(_control(t, x, u, p), v)


#: the tracking band [km/h] of the summary's share outside it
BAND_KMH = 2.0
#: a run "cannot follow its cycle" above this share of the time outside the band...
OFF_BAND_SHARE = 0.05
#: ... or above this largest tracking error [km/h]
MAX_ERROR_KMH = 10.0
#: a cycle is "coarse" where, over an interval between its points longer than
#: COARSE_INTERVAL_S (the standard cycles are tabulated every second), the smooth
#: curve the driver follows leaves the straight line by more than COARSE_KMH
COARSE_KMH = 0.5 * BAND_KMH
COARSE_INTERVAL_S = 1.0


def smooth_departure_kmh(t, v, t_end: float | None = None, min_interval: float = 0.0) -> float:
    """Largest distance [km/h] between the monotone cubic the driver follows and the
    piecewise-linear schedule the tracking error is taken against, over
    [t[0], t[0] + t_end] and the intervals longer than ``min_interval`` [s]
    (sampled at 1/8 of every interval; t [s], v [m/s])."""
    t = np.asarray(t, float)
    v = np.asarray(v, float)
    if t.size < 3:
        return 0.0
    from scipy.interpolate import PchipInterpolator
    s = np.linspace(0.0, 1.0, 9)[1:-1]
    dt = np.diff(t)
    long = dt > min_interval * (1 + 1e-9)
    tt = (t[:-1, None][long] + s[None, :] * dt[long][:, None]).ravel()
    if t_end is not None:
        tt = tt[tt <= t[0] + t_end]
    if not tt.size:
        return 0.0
    return float(np.max(np.abs(PchipInterpolator(t, v)(tt) - np.interp(tt, t, v))) * 3.6)


def tracking_warnings(t, v, figures: dict, t_end: float | None = None) -> list[str]:
    """The summary's warnings on cycle tracking: a coarse cycle (``COARSE_KMH``), and
    a run that did not follow its cycle (``OFF_BAND_SHARE``, ``MAX_ERROR_KMH``; on a
    coarse cycle only a largest error above ``MAX_ERROR_KMH`` + the departure)."""
    out = []
    d = smooth_departure_kmh(t, v, t_end, COARSE_INTERVAL_S)
    if d > COARSE_KMH:
        out.append(f"the cycle's points are coarse: between points more than {COARSE_INTERVAL_S:g} s apart the "
                   f"smooth curve the driver follows departs by up to {d:.3g} km/h (coarse: more than "
                   f"{COARSE_KMH:g} km/h) from the straight lines against which the tracking error is taken; "
                   f"tabulate the cycle every second, as the standard cycles, for a meaningful tracking error")
    share, peak = figures.get("tracking_share_outside_2kmh"), figures.get("tracking_max_abs_kmh")
    if share is None:
        return out
    if d > COARSE_KMH:   # the share outside the band is the coarse points' doing: only an error they
        failed = peak > MAX_ERROR_KMH + d   # do not explain says the car could not follow
    else:
        failed = share > OFF_BAND_SHARE or peak > MAX_ERROR_KMH
    if failed:
        out.append(f"the car does not follow its cycle: {share:.1%} of the time outside +-{BAND_KMH:g} km/h, "
                   f"largest error {peak:.3g} km/h (limits {OFF_BAND_SHARE:.0%} of the time, "
                   f"{MAX_ERROR_KMH:g} km/h); the cycle asks for more than the car or the driver's gains give")
    return out


def build(d: dict, cycle_t, cycle_v, *, m_eq: float, vehicle: dict, name: str = "driver") -> Subsystem:
    """Driver for the cycle (t [s], v [m/s]) and the car's road load (``vehicle`` section)."""
    import math
    theta = math.atan(vehicle["grade_percent"] / 100.0)
    s = np.zeros(N_SCALAR)
    s[[KP, KI, TAW, TP, AGAS, VGAS0, KMIN, ABRAKE]] = (d["Kp_per_s"], d["Ki_per_s2"], d["T_aw_s"],
                                                        d["preview_s"], d["a_gas_mps2"], d["v_gas_zero_mps"],
                                                        d["gas_scale_min"], d["a_brake_mps2"])
    m, g = vehicle["mass_kg"], vehicle["g_mps2"]
    s[C0] = vehicle["f0"] * m * g * math.cos(theta) / m_eq
    s[CV], s[FVN] = vehicle["fv"] * m * g * math.cos(theta) / m_eq, vehicle["fv_exponent"]
    s[C2] = 0.5 * vehicle["air_density_kgm3"] * vehicle["Cx"] * vehicle["frontal_area_m2"] / m_eq
    s[GSIN] = m * g * math.sin(theta) / m_eq
    t = np.asarray(cycle_t, float)
    v = np.asarray(cycle_v, float)
    p = np.concatenate([s, [t.size], t, v, pchip_slopes(t, v)])
    return Subsystem(name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS, params=p,
                     x0=np.zeros(1), derivatives=derivatives, outputs_fn=outputs,
                     outputs_derivatives_fn=outputs_derivatives, feedthrough=INPUTS,
                     atol=np.array([1e-3]), meta=dict(event_actions={}))

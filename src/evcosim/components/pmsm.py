r"""Permanent-magnet synchronous machine (interior PM): dq model and its current-vector laws.

Rotor-flux (d) axis, amplitude-invariant Park transform (the 3/2 factors), pole
pairs :math:`p`, electrical speed :math:`\omega_e = p\,\omega_m`:

.. math::
   :nowrap:

    \begin{align*}
    L_d \frac{di_d}{dt} &= v_d - R_s i_d + \omega_e L_q i_q \\
    L_q \frac{di_q}{dt} &= v_q - R_s i_q - \omega_e L_d i_d - \omega_e \lambda_{pm} \\
    T_e &= \tfrac32 p \left[\lambda_{pm} i_q + (L_d - L_q) i_d i_q\right]
    \end{align*}

Power: :math:`\tfrac32 (v_d i_d + v_q i_q) = \tfrac32 R_s (i_d^2 + i_q^2) +
\frac{d}{dt}\tfrac34 (L_d i_d^2 + L_q i_q^2) + T_e \omega_m`: copper loss, magnetic
energy and shaft power, booked by the energy audit. As with the DC machine, the rotor
inertia belongs to the driveline that carries it.

Current-vector laws (Morimoto, Takeda, Hirasa, Taniguchi, "Expansion of operating
limits for permanent magnet motor by current vector control considering inverter
capacity", IEEE Trans. Ind. Appl. 26(5), 1990; Krishnan, *Permanent Magnet
Synchronous and Brushless DC Motor Drives*, CRC 2010), with :math:`\Delta L = L_q -
L_d > 0`, current limit :math:`I_{max}` and flux limit :math:`\psi_{max} =
V_{max} / \omega_e` (:math:`V_{max}` the largest phase-voltage amplitude the
inverter makes from the DC link, :math:`R_s` drop neglected):

- **MTPA**, the least current for a torque: :math:`i_d = [\lambda_{pm} -
  \sqrt{\lambda_{pm}^2 + 8 \Delta L^2 I_s^2}] / (4 \Delta L)`, :math:`i_q =
  \sqrt{I_s^2 - i_d^2}` (:func:`mtpa`);
- **field weakening** above base speed: the torque's current on the flux limit
  :math:`(L_q i_q)^2 + (\lambda_{pm} + L_d i_d)^2 = \psi_{max}^2`, found along the
  constant-torque curve (:func:`current_for_torque`);
- **MTPV**, the most torque per flux, where the characteristic current
  :math:`\lambda_{pm} / L_d` lies inside the current limit:
  :math:`\psi_d = \lambda_{pm} + L_d i_d = -\Delta\psi_d`, :math:`\Delta\psi_d =
  [-L_q \lambda_{pm} + \sqrt{(L_q \lambda_{pm})^2 + 8 \Delta L^2 \psi^2}] / (4 \Delta L)`,
  :math:`i_q = \sqrt{\psi^2 - \psi_d^2} / L_q`.

The torque envelope (:func:`max_torque`) is the largest torque inside both limits: the
MTPA torque at :math:`I_{max}` below base speed, then the intersection of the
current circle and the flux ellipse, then MTPV. Torque is odd in :math:`i_q`:
generating mirrors motoring.

Subsystem (:func:`build`): states ``id``, ``iq`` [A] and the copper-loss integral
``E_cu`` [J]; inputs ``vd``, ``vq`` [V] and the shaft speed ``wm`` [rad/s]; outputs
``Tm`` [N m], ``id``, ``iq`` and the magnetic energy ``E_mag`` [J], all functions of
the states.

Defaults: a public interior-PM test machine (:math:`\lambda_{pm}` 0.10642 Wb,
:math:`L_d` 0.52 mH, :math:`L_q` 1.26 mH, :math:`R_s` 0.115 Ohm, 4 pole pairs; the
``dweggg/Inverter`` FOC parameter set, its identity not stated), saliency 2.4 and
characteristic current 205 A; :math:`I_{max}` 250 A (our choice: a peak torque of
about 260 N m, near the reference study's DC machine, for the default car).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import ConfigError
from ..params import Param, Schema
from ..subsystem import Subsystem

SCHEMA = Schema("pmsm", [
    Param("Rs_ohm", 0.115, "Ohm", "stator phase resistance", lo=0.0, lo_open=True),
    Param("Ld_H", 0.52e-3, "H", "d-axis inductance", lo=0.0, lo_open=True),
    Param("Lq_H", 1.26e-3, "H", "q-axis inductance (> Ld: an interior PM machine)", lo=0.0, lo_open=True),
    Param("lambda_pm_Wb", 0.10642, "Wb", "permanent-magnet flux linkage", lo=0.0, lo_open=True),
    Param("pole_pairs", 4, "-", "pole pairs", kind="int", lo=1),
    Param("I_max_A", 250.0, "A", "stator current limit (peak, amplitude-invariant)", lo=0.0, lo_open=True),
    Param("J_kgm2", 0.01, "kg m^2", "rotor inertia", lo=0.0),
], doc="permanent-magnet synchronous machine (dq model)")

STATES = ("id", "iq", "E_cu")
INPUTS = ("vd", "vq", "wm")
OUTPUTS = ("Tm", "id", "iq", "E_mag")
UNITS = dict(id="A", iq="A", E_cu="J", vd="V", vq="V", wm="rad/s", Tm="N m", E_mag="J")
ENERGY = (
    ("stator copper loss", "state", "E_cu", 1),
    ("motor magnetic energy change", "delta", "E_mag", 1),
)
(P_RS, P_LD, P_LQ, P_LAM, P_PP, P_IMAX) = range(6)
N_MACHINE = 6


def machine_params(m: dict) -> np.ndarray:
    """The packed machine constants (Rs, Ld, Lq, lambda_pm, p, I_max) the laws read."""
    if m["Lq_H"] <= m["Ld_H"]:
        raise ConfigError(f"Lq_H = {m['Lq_H']:g} H is not above Ld_H = {m['Ld_H']:g} H", key="pmsm.Lq_H",
                          allowed="Lq_H > Ld_H (an interior PM machine: its MTPA and MTPV laws need saliency)")
    return np.array([m["Rs_ohm"], m["Ld_H"], m["Lq_H"], m["lambda_pm_Wb"], float(m["pole_pairs"]),
                     m["I_max_A"]])


@njit(cache=True, inline="always")
def torque(q, i_d, i_q):
    """Electromagnetic torque [N m] of the machine constants ``q`` at (i_d, i_q)."""
    return 1.5 * q[P_PP] * (q[P_LAM] * i_q + (q[P_LD] - q[P_LQ]) * i_d * i_q)


@njit(cache=True, inline="always")
def flux(q, i_d, i_q):
    """Stator flux linkage magnitude [Wb]."""
    a = q[P_LAM] + q[P_LD] * i_d
    b = q[P_LQ] * i_q
    return math.sqrt(a * a + b * b)


@njit(cache=True, inline="always")
def mtpa(q, Is):
    """(i_d, i_q) of the maximum torque per ampere at the current magnitude Is >= 0."""
    dl = q[P_LQ] - q[P_LD]
    lam = q[P_LAM]
    i_d = (lam - math.sqrt(lam * lam + 8.0 * dl * dl * Is * Is)) / (4.0 * dl)
    return i_d, math.sqrt(max(Is * Is - i_d * i_d, 0.0))


@njit(cache=True)
def mtpv(q, psi):
    """(i_d, i_q) of the maximum torque per flux at the flux magnitude ``psi``."""
    dl = q[P_LQ] - q[P_LD]
    lam, lq = q[P_LAM], q[P_LQ]
    dpsi = (-lq * lam + math.sqrt(lq * lq * lam * lam + 8.0 * dl * dl * psi * psi)) / (4.0 * dl)
    i_d = -(lam + dpsi) / q[P_LD]
    return i_d, math.sqrt(max(psi * psi - dpsi * dpsi, 0.0)) / lq


@njit(cache=True)
def circle_ellipse(q, Is, psi):
    """(i_d, i_q) where the current circle |i| = Is meets the flux ellipse |psi| = psi
    (of the two, the larger i_d in [-Is, 0]: the field-weakening point at full
    current, a positive i_d would weaken the torque's reluctance part); i_q < 0 if
    they do not meet."""
    ld, lq, lam = q[P_LD], q[P_LQ], q[P_LAM]
    # (Ld^2 - Lq^2) i_d^2 + 2 lam Ld i_d + lam^2 + Lq^2 Is^2 - psi^2 = 0
    a = ld * ld - lq * lq
    b = 2.0 * lam * ld
    c = lam * lam + lq * lq * Is * Is - psi * psi
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return 0.0, -1.0
    sq = math.sqrt(disc)
    best = -1e300
    for i_d in ((-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)):
        if -Is <= i_d <= 0.0 and i_d > best:
            best = i_d
    if best == -1e300:
        return 0.0, -1.0
    return best, math.sqrt(max(Is * Is - best * best, 0.0))


@njit(cache=True)
def mtpa_current(q, T):
    """Current magnitude [A] for the torque T >= 0 along MTPA, where the torque rises
    monotonically with the current (:func:`_root` in a doubling bracket)."""
    lo, hi = 0.0, 1.0
    while _mtpa_torque(q, hi) < T and hi < 1e7:
        lo, hi = hi, 2.0 * hi
    return _root(q, MTPA_TORQUE, T, 0.0, lo, hi)


#: the residuals :func:`_root` solves: the MTPA torque less T over the current
#: magnitude, the flux less psi over i_d along the constant-torque curve
MTPA_TORQUE, FLUX_AT_TORQUE = 0, 1


@njit(cache=True, inline="always")
def _residual(q, kind, T, psi, x):
    if kind == MTPA_TORQUE:
        return _mtpa_torque(q, x) - T
    return _flux_at(q, T, x) - psi


@njit(cache=True)
def _root(q, kind, T, psi, lo, hi):
    """The root of the residual ``kind`` in [lo, hi] (negative at lo, positive at hi)
    by Illinois regula falsi: a few iterations to 1e-13; the last iterate."""
    fa, fb = _residual(q, kind, T, psi, lo), _residual(q, kind, T, psi, hi)
    side, c, c_prev = 0, hi, 1e300
    for _ in range(100):
        if fb == fa:
            break
        c = (lo * fb - hi * fa) / (fb - fa)
        fc = _residual(q, kind, T, psi, c)
        if fc == 0.0 or abs(c - c_prev) <= 1e-13 * max(abs(c), 1.0):
            break
        c_prev = c
        if fc > 0.0:
            hi, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            lo, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return c


@njit(cache=True, inline="always")
def _mtpa_torque(q, Is):
    i_d, i_q = mtpa(q, Is)
    return torque(q, i_d, i_q)


@njit(cache=True)
def max_torque(q, psi):
    """The largest torque [N m] within the current limit and the flux limit ``psi``
    [Wb], and its (i_d, i_q)."""
    Imax = q[P_IMAX]
    i_d, i_q = mtpa(q, Imax)
    if flux(q, i_d, i_q) <= psi:
        return torque(q, i_d, i_q), i_d, i_q
    best, bd, bq = 0.0, -q[P_LAM] / q[P_LD], 0.0
    cd, cq = circle_ellipse(q, Imax, psi)
    if cq >= 0.0:
        best, bd, bq = torque(q, cd, cq), cd, cq
    vd, vq = mtpv(q, psi)
    if vd * vd + vq * vq <= Imax * Imax:
        tv = torque(q, vd, vq)
        if tv > best:
            best, bd, bq = tv, vd, vq
    return best, bd, bq


@njit(cache=True)
def current_for_torque(q, T, psi):
    """(i_d, i_q) for the torque |T| <= :func:`max_torque` at the flux limit ``psi``:
    MTPA where its flux fits, else the point of the constant-torque curve on the flux
    limit (regula falsi in i_d between the MTPA point and the envelope's); i_q takes T's
    sign. At T = 0 above the speed where the magnets' flux alone exceeds the limit
    this is the current i_d = (psi - lambda_pm) / L_d that holds the voltage."""
    s = 1.0 if T >= 0.0 else -1.0
    T = abs(T)
    # T = 0 too: above the speed where the magnets' flux alone exceeds the limit,
    # holding no torque still takes a field-weakening current
    i_d, i_q = mtpa(q, mtpa_current(q, T))
    if flux(q, i_d, i_q) <= psi:
        return i_d, s * i_q
    # between the envelope's i_d (flux within the limit) and MTPA's (beyond it)
    i_d = _root(q, FLUX_AT_TORQUE, T, psi, max_torque(q, psi)[1], i_d)
    return i_d, s * _iq_at(q, T, i_d)


@njit(cache=True, inline="always")
def _iq_at(q, T, i_d):
    """i_q giving the torque T at i_d."""
    return T / (1.5 * q[P_PP] * (q[P_LAM] + (q[P_LD] - q[P_LQ]) * i_d))


@njit(cache=True, inline="always")
def _flux_at(q, T, i_d):
    return flux(q, i_d, _iq_at(q, T, i_d))


# -- the subsystem -----------------------------------------------------------------------
@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    i_d, i_q = x[0], x[1]
    we = p[P_PP] * u[2]
    dx[0] = (u[0] - p[P_RS] * i_d + we * p[P_LQ] * i_q) / p[P_LD]
    dx[1] = (u[1] - p[P_RS] * i_q - we * p[P_LD] * i_d - we * p[P_LAM]) / p[P_LQ]
    dx[2] = 1.5 * p[P_RS] * (i_d * i_d + i_q * i_q)


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    i_d, i_q = x[0], x[1]
    v[0] = torque(p, i_d, i_q)
    v[1] = i_d
    v[2] = i_q
    v[3] = 0.75 * (p[P_LD] * i_d * i_d + p[P_LQ] * i_q * i_q)


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    outputs(t, x, u, p, v)
    derivatives(t, x, u, p, dx)


# -- the quasi-static machine: ideal current tracking -------------------------------------
IDEAL_INPUTS = ("id_ref", "iq_ref", "wm")
IDEAL_ENERGY = (("stator copper loss", "state", "E_cu", 1),)


@njit(cache=True, inline="always")
def ideal_derivatives(t, x, u, p, dx):
    dx[0] = 1.5 * p[P_RS] * (u[0] * u[0] + u[1] * u[1])


@njit(cache=True, inline="always")
def ideal_outputs(t, x, u, p, v):
    v[0] = torque(p, u[0], u[1])
    v[1] = u[0]
    v[2] = u[1]
    v[3] = 0.0


def build_ideal(m: dict, *, name: str = "motor") -> Subsystem:
    """The machine at its currents' steady state (``powertrain.electrical =
    "quasi-static"``): the currents are the references (ideal current tracking), the
    inductances' di/dt terms and so the magnetic energy drop out (``E_mag`` is 0),
    and the stator takes the steady-state voltages the controller commands. States
    ``E_cu`` [J] only; inputs ``id_ref``, ``iq_ref`` [A], ``wm`` [rad/s]."""
    return Subsystem(
        name=name, states=("E_cu",), inputs=IDEAL_INPUTS, outputs=OUTPUTS,
        units=dict(UNITS, id_ref="A", iq_ref="A"), params=machine_params(m), x0=np.zeros(1),
        derivatives=ideal_derivatives, outputs_fn=ideal_outputs, feedthrough=("id_ref", "iq_ref"),
        quadrature=("E_cu",), atol=np.ones(1), meta=dict(energy=IDEAL_ENERGY))


def build(m: dict, *, name: str = "motor") -> Subsystem:
    """The machine as a subsystem from the resolved ``[pmsm]`` section."""
    return Subsystem(
        name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS, params=machine_params(m),
        x0=np.zeros(3), derivatives=derivatives, outputs_fn=outputs, outputs_derivatives_fn=outputs_derivatives,
        quadrature=("E_cu",),
        # absolute tolerance scales: 30 mA (as the DC machine's armature), 1 J
        atol=np.array([3e-2, 3e-2, 1.0]), meta=dict(energy=ENERGY))

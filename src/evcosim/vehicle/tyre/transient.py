"""Transient slip: first-order relaxation of the slips, compiled (numba).

The contact point rides on longitudinal and lateral carcass springs (Pacejka 2012,
ch. 7, eqs. 7.7 and 7.9; the MF-Tyre "contact point on springs" model). With the
state per tyre ``(kappa', t')`` (the practical slip ratio and the tangent of the
practical slip angle):

.. math::

   \\sigma_\\kappa \\dot\\kappa' + |V_x| \\kappa' = -V_{sx}, \\qquad
   \\sigma_\\alpha \\dot t' + |V_x| t' = V_{sy}

(``Vsx`` the longitudinal slip velocity Vx - Omega Re, ``Vsy`` the lateral velocity
of the contact point, both [m/s]), so that in steady state kappa' = -Vsx/|Vx| and
t' = Vsy/|Vx|, the slips of :mod:`evcosim.vehicle.tyre.mf`. The states stay well
defined through standstill: at Vx = 0 the equations integrate the slip velocity
(the carcass deflection u = sigma_k kappa' holds a car on a slope).

Relaxation lengths (MF 5.2 form, which both shipped sets support):
sigma_k = Fz (PTX1 + PTX2 dfz) exp(-PTX3 dfz) R0/Fz0' LSGKP and
sigma_a = PTY1 sin(2 atan(Fz/(PTY2 Fz0'))) (1 - PKY3 |gamma|) R0 LFZO LSGAL, each
floored at :data:`~evcosim.vehicle.tyre.mf.SIGMA_MIN` near lift-off.

Low-speed treatment (Pacejka 2012, sec. 8.6.3): without damping the carcass spring
and the wheel mass oscillate at standstill. Below VXLOW the slips fed to the Magic
Formula get a damping term,
kappa_eff = kappa' - k(Vx) Vsx / Kxk and tan(alpha_eff) = t' - k(Vx) Vsy / Kya with
k(Vx) = KVLOW0 (1 + cos(pi |Vx|/VXLOW))/2 [N s/m], 0 at and above VXLOW: a damping
force -k Vs in the linear range of the curves.
"""

from __future__ import annotations

import math

from numba import njit

from . import mf
# the index constants of the coefficient array
from .mf import FNOMIN, KVLOW0, LFZO, LSGAL, LSGKP, PKY3, PTX1, PTX2, PTX3, PTY1, PTY2, R0, VXLOW


@njit(cache=True)
def relaxation_lengths(p, fz, gamma):
    """(sigma_k, sigma_a) [m] at load ``fz`` [N] and camber ``gamma`` [rad]."""
    fz0 = p[LFZO] * p[FNOMIN]
    dfz = (fz - fz0) / fz0
    sk = fz * (p[PTX1] + p[PTX2] * dfz) * math.exp(-p[PTX3] * dfz) * p[R0] / fz0 * p[LSGKP]
    sa = p[PTY1] * math.sin(2.0 * math.atan(fz / (p[PTY2] * fz0))) * (1.0 - p[PKY3] * abs(gamma)) \
        * p[R0] * p[LFZO] * p[LSGAL]
    return max(sk, mf.SIGMA_MIN), max(sa, mf.SIGMA_MIN)


@njit(cache=True)
def slip_rates(p, state, vx, vsx, vsy, fz, gamma, out):
    """The derivatives of the transient slip state ``state = (kappa', t')`` into
    ``out`` (shape (2,), 1/s), at wheel speed ``vx``, slip velocities ``vsx``,
    ``vsy`` [m/s], load ``fz`` [N], camber ``gamma`` [rad]."""
    sk, sa = relaxation_lengths(p, max(fz, 0.0), gamma)
    out[0] = (-vsx - abs(vx) * state[0]) / sk
    out[1] = (vsy - abs(vx) * state[1]) / sa


@njit(cache=True)
def low_speed_damping(p, vx):
    """k(vx) [N s/m]: KVLOW0 (1 + cos(pi |vx|/VXLOW))/2 below VXLOW, else 0."""
    a = abs(vx) / p[VXLOW]
    if a >= 1.0:
        return 0.0
    return p[KVLOW0] * 0.5 * (1.0 + math.cos(math.pi * a))


@njit(cache=True)
def effective_slips(p, state, vx, vsx, vsy, fz, gamma):
    """(kappa_eff, alpha_eff [rad]): the slips to evaluate the Magic Formula at, the
    state plus the low-speed damping term."""
    kappa = state[0]
    t = state[1]
    k = low_speed_damping(p, vx)
    if k > 0.0:   # below VXLOW only: the stiffnesses cost two pure-slip evaluations
        kx, ka = mf.slip_stiffnesses(p, fz, gamma)
        if kx > 0.0 and ka != 0.0:
            kappa = kappa - k * vsx / kx
            t = t - k * vsy / ka
    return kappa, math.atan(t)

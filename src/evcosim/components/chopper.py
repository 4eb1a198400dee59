r"""DC/DC chopper converter between the battery and the motor's two circuits.

.. math::
   :nowrap:

    \begin{align*}
    U_a &= \alpha U, \quad U_f = \beta U
        && \text{(duty cycles } \alpha, \beta) \\
    U I &= U_a I_a + U_f I_f + P_{loss}
        && \text{(converter power balance)} \\
    U &= U_{oc} - U_0 - R_0 I
        && \text{(battery, see battery.py)}
    \end{align*}

Each channel :math:`k` (armature, field) is commanded as an affine function of the
bus voltage, :math:`V_k = c_k + d_k U`: a pure duty command is
:math:`(c, d) = (0, \alpha)`, a voltage command (from a current controller) is
:math:`(c, d) = (V^*, 0)`, the source's field law (:math:`R_f I_f`, :math:`\delta`)
mixes both. Substituting :math:`I = D + W / U` with :math:`D = \sum_k d_k I_k` and
:math:`W = \sum_k c_k I_k + P_{loss}` into the battery law gives the quadratic of the
reference study, generalised:

.. math::

    U^2 - E U + R_0 W = 0, \qquad E = U_{oc} - U_0 - R_0 D, \qquad
    U = \frac{E + \sqrt{E^2 - 4 R_0 W}}{2}

(the larger root is the physical operating point). If a channel's duty
:math:`c/U + d` leaves its range [lo, hi] it saturates there and the balance is
solved again with that channel as a pure duty command (at most once per channel).
A negative discriminant means the pack cannot deliver the power asked for; the
solve then reports ``disc < 0`` and the powertrain stops the run with that time and
power.

Converter loss (the reference study's loss function was not published): conduction
losses :math:`P_{loss} = V_{sw} |I_a| + R_{sw} I_a^2`, both configurable, zero for an
ideal converter.
"""

from __future__ import annotations

import math

from numba import njit

from ..params import Param, Schema

SCHEMA = Schema("converter", [
    Param("Vsw_V", 1.0, "V", "switch conduction voltage drop (loss Vsw |Ia|)", lo=0.0),
    Param("Rsw_ohm", 0.005, "Ohm", "switch conduction resistance (loss Rsw Ia^2)", lo=0.0),
], doc="DC/DC chopper converter")


@njit(cache=True)
def conduction_loss(Ia, Vsw, Rsw):
    """P_loss [W] >= 0."""
    return Vsw * abs(Ia) + Rsw * Ia * Ia


@njit(cache=True)
def _solve_once(E0, R0, Ia, If, ca, da, cf, df, P_loss):
    D = da * Ia + df * If
    W = ca * Ia + cf * If + P_loss
    E = E0 - R0 * D
    disc = E * E - 4.0 * R0 * W
    U = 0.5 * (E + math.sqrt(max(disc, 0.0)))
    return U, disc


@njit(cache=True)
def solve_bus(E0, R0, Ia, If, ca, da, lo_a, hi_a, cf, df, lo_f, hi_f, P_loss):
    """Operating point of battery + chopper.

    Parameters: E0 = Uoc - U0 [V]; R0 [Ohm]; currents Ia, If [A]; channel
    commands (c [V], d [-]) and duty ranges; P_loss [W].

    Returns (U [V], I [A], alpha, beta, disc [V^2]); ``disc < 0`` flags that the
    pack cannot deliver the requested power (U is then the value at disc = 0).
    """
    U, disc = _solve_once(E0, R0, Ia, If, ca, da, cf, df, P_loss)
    for _ in range(2):
        if U <= 0.0:
            break
        alpha = ca / U + da
        beta = cf / U + df
        changed = False
        if alpha < lo_a or alpha > hi_a:
            ca, da = 0.0, min(max(alpha, lo_a), hi_a)
            changed = True
        if beta < lo_f or beta > hi_f:
            cf, df = 0.0, min(max(beta, lo_f), hi_f)
            changed = True
        if not changed:
            break
        U, disc = _solve_once(E0, R0, Ia, If, ca, da, cf, df, P_loss)
    if U > 0.0:
        alpha = min(max(ca / U + da, lo_a), hi_a)
        beta = min(max(cf / U + df, lo_f), hi_f)
        I = alpha * Ia + beta * If + P_loss / U
    else:
        alpha = 0.0
        beta = 0.0
        I = 0.0
    return U, I, alpha, beta, disc

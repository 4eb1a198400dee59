r"""The DC bus: the node between the battery and its converters, solved in closed form.

The battery shows the bus its source voltage :math:`E_0 = U_{oc} - U_0` and its
resistance :math:`R_0` (:mod:`.battery`), so that :math:`U = E_0 - R_0 I`. Every
converter on the bus is a port of two channels :math:`k`, each commanded as an
affine function of the bus voltage, :math:`V_k = c_k + d_k U` (a pure duty command
is :math:`(0, \alpha)`, a voltage command from a current controller :math:`(V^*, 0)`),
its duty :math:`c_k / U + d_k` limited to :math:`[lo_k, hi_k]`, carrying the current
:math:`I_k`, and the port draws a power :math:`P_{loss}` besides its channels (a
converter's loss; all of the power of a constant-power port, such as the
efficiency-map machine of :mod:`.motor_map`). The power balance of the node,

.. math::

    U I = \sum_k V_k I_k + \sum P_{loss},

with :math:`I = D + W / U`, :math:`D = \sum_k d_k I_k` and
:math:`W = \sum_k c_k I_k + \sum P_{loss}` substituted into the battery's law, is the
quadratic of the reference study, generalised to any number of ports:

.. math::

    U^2 - E U + R_0 W = 0, \qquad E = E_0 - R_0 D, \qquad
    U = \frac{E + \sqrt{E^2 - 4 R_0 W}}{2}

(the larger root is the physical operating point). If a channel's duty leaves its
range it saturates there and the balance is solved again with that channel as a
pure duty command (at most once per channel). A negative discriminant means the
pack cannot deliver the power asked for: ``disc < 0``, and the stop event
``power_limit`` ends the run with that time.

The node is algebraic and closed-form: the integrators never iterate on it, and
since neither :math:`E_0` nor :math:`R_0` depends on the current, the battery, the
converters and the bus form no algebraic loop (the battery takes the current
``I_batt`` back as its input).

Subsystem (:func:`build`): inputs ``E0`` [V], ``R0`` [Ohm], ``Uoc`` [V] (the scale
of the power-limit event) and per port ``<port>_c1, _d1, _lo1, _hi1, _I1, _c2, ...,
_I2, _P_loss``; outputs ``U_batt`` [V], ``I_batt`` [A], ``P_batt`` [W], ``disc``
[V^2] and per port the channel voltages ``<port>_V1``, ``_V2`` [V] and duties
``_duty1``, ``_duty2``; states the terminal energy split into discharge
``E_term_out`` and charge ``E_term_in`` [J] (the summary's energy use and
regenerated energy; the node itself is lossless and books nothing).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..subsystem import Subsystem

PORT_IN = ("c1", "d1", "lo1", "hi1", "I1", "c2", "d2", "lo2", "hi2", "I2", "P_loss")
PORT_OUT = ("V1", "V2", "duty1", "duty2")
HEAD_IN = ("E0", "R0", "Uoc")
HEAD_OUT = ("U_batt", "I_batt", "P_batt", "disc")
STATES = ("E_term_out", "E_term_in")
NW = len(PORT_IN)
CH_W = 5   # (c, d, lo, hi, I) per channel


@njit(cache=True, inline="always")
def _balance(E0, R0, w, nch, P_loss):
    D = 0.0
    W = 0.0
    for k in range(nch):
        D += w[CH_W * k + 1] * w[CH_W * k + 4]
        W += w[CH_W * k] * w[CH_W * k + 4]
    W += P_loss
    E = E0 - R0 * D
    disc = E * E - 4.0 * R0 * W
    return 0.5 * (E + math.sqrt(max(disc, 0.0))), disc


@njit(cache=True)
def solve(E0, R0, w, nch, P_loss):
    """Operating point of the bus: ``w`` the channels (flat, ``CH_W`` values each:
    c [V], d [-], lo, hi, I [A]), changed in place where a channel saturates (it
    becomes a pure duty command) and its duty written over ``c``; ``P_loss`` [W]
    the ports' losses. Returns (U [V], I [A], disc [V^2]); ``disc < 0`` flags that
    the pack cannot deliver the requested power (U is then the value at disc = 0)."""
    U, disc = _balance(E0, R0, w, nch, P_loss)
    for _ in range(nch):
        if U <= 0.0:
            break
        changed = False
        for k in range(nch):
            j = CH_W * k
            duty = w[j] / U + w[j + 1]
            if duty < w[j + 2] or duty > w[j + 3]:
                w[j], w[j + 1] = 0.0, min(max(duty, w[j + 2]), w[j + 3])
                changed = True
        if not changed:
            break
        U, disc = _balance(E0, R0, w, nch, P_loss)
    I = 0.0
    for k in range(nch):
        j = CH_W * k
        duty = min(max(w[j] / U + w[j + 1], w[j + 2]), w[j + 3]) if U > 0.0 else 0.0
        w[j] = duty
        I += duty * w[j + 4]
    if U > 0.0:
        I += P_loss / U
    return U, I, disc


@njit(cache=True, inline="always")
def _evaluate(u, p):
    n = int(p[0])
    w = p[1:]
    P_loss = 0.0
    for q in range(n):
        a = 3 + NW * q
        for i in range(2 * CH_W):
            w[2 * CH_W * q + i] = u[a + i]
        P_loss += u[a + 2 * CH_W]
    return solve(u[0], u[1], w, 2 * n, P_loss)


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    U, I, disc = _evaluate(u, p)
    v[0] = U
    v[1] = I
    v[2] = U * I
    v[3] = disc
    w = p[1:]
    for q in range(int(p[0])):
        d1, d2 = w[2 * CH_W * q], w[2 * CH_W * q + CH_W]
        v[4 + 4 * q] = d1 * U
        v[5 + 4 * q] = d2 * U
        v[6 + 4 * q] = d1
        v[7 + 4 * q] = d2


@njit(cache=True, inline="always")
def _terminal(P, dx):
    dx[0] = max(P, 0.0)
    dx[1] = max(-P, 0.0)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    U, I, disc = _evaluate(u, p)
    _terminal(U * I, dx)


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    outputs(t, x, u, p, v)
    _terminal(v[2], dx)


@njit(cache=True, inline="always")
def events(t, x, u, p, g):
    U, I, disc = _evaluate(u, p)
    g[0] = disc / max(u[2] * u[2], 1.0)


def build(ports: tuple[str, ...], *, name: str = "bus") -> Subsystem:
    """The bus node with one port per converter name in ``ports``."""
    inputs = HEAD_IN + tuple(f"{q}_{n}" for q in ports for n in PORT_IN)
    outputs_ = HEAD_OUT + tuple(f"{q}_{n}" for q in ports for n in PORT_OUT)
    units = dict(E0="V", R0="Ohm", Uoc="V", U_batt="V", I_batt="A", P_batt="W", disc="V^2",
                 E_term_out="J", E_term_in="J")
    for q in ports:
        units.update({f"{q}_{n}": u for n, u in zip(PORT_IN, ("V", "-", "-", "-", "A") * 2 + ("W",))})
        units.update({f"{q}_{n}": u for n, u in zip(PORT_OUT, ("V", "V", "-", "-"))})
    return Subsystem(
        name=name, states=STATES, inputs=inputs, outputs=outputs_, units=units,
        params=np.concatenate([[float(len(ports))], np.zeros(2 * CH_W * len(ports))]), x0=np.zeros(2),
        derivatives=derivatives, outputs_fn=outputs, outputs_derivatives_fn=outputs_derivatives,
        feedthrough=inputs, quadrature=STATES, events_fn=events, event_names=("power_limit",),
        event_messages=("the battery pack cannot deliver the power asked for (the bus equation has no "
                        "real root)",),
        atol=np.ones(2), meta=dict(event_actions=dict(power_limit="error")))

r"""Li-ion battery pack: Randles equivalent circuit, scaled from cell data.

.. math::
   :nowrap:

    \begin{align*}
    U &= U_{oc}(\mathrm{SOC}) - R_0 I - U_0
        && \text{terminal voltage [V], } I > 0 \text{ discharges} \\
    \frac{dU_0}{dt} &= \frac{I - U_0 / R_1}{C}
        && \text{RC branch} \\
    \frac{d\,\mathrm{SOC}}{dt} &= -\frac{I}{3600\, Q_0}
        && \text{Coulomb counting, } Q_0 \text{ in Ah}
    \end{align*}

The RC branch stands for charge transfer and diffusion (:math:`R_1`) and the
double-layer capacitance (:math:`C`). Pack of :math:`N_s` cells in series by :math:`N_p` in parallel:
:math:`R_{pack} = N_s R_{cell} / N_p`, :math:`C_{pack} = N_p C_{cell} / N_s`,
:math:`Q_{pack} = N_p Q_{cell}`, :math:`U_{oc,pack} = N_s U_{oc,cell}(\mathrm{SOC})`
(linear interpolation in the OCV table).

Power:

.. math::

    U_{oc} I = U I + R_0 I^2 + \frac{U_0^2}{R_1} + \frac{d}{dt}\left(\frac{C U_0^2}{2}\right)

chemical power out equals terminal power, ohmic and RC losses, and the change of
the capacitor's energy, which the energy audit books.

Defaults: high-power 31 Ah Li-ion pouch cell at 40 degC (R0 9 mOhm, R1 1.5 mOhm,
C 36 kF), OCV curve of this cell type after Huria et al., "High fidelity
electrical model with thermal dependence for characterization and simulation of
high power lithium battery cells", IEEE IEVC 2012; 88 s x 2 p pack (about 20 kWh,
325.6 V nominal). SOC is a state; leaving [soc_min, soc_max] is a stop event or an
error (``on_soc_limit``), never an extrapolation.

As a subsystem (:func:`build`): states ``U0`` [V], ``SOC`` [-] and the energy
integrals ``E_chem`` (:math:`\int U_{oc} I\,dt`), ``E_batt_ohmic``, ``E_batt_rc``
[J], and on its own (``terminal_energy``) the terminal energy split into discharge
``E_term_out`` and charge ``E_term_in`` (the bond to what the pack feeds; in the
powertrain the DC bus books them); input the pack current ``I`` [A]; outputs the
source voltage :math:`E_0 = U_{oc} - U_0` and resistance :math:`R_0` that the DC bus
(:mod:`.bus`) solves against, neither depending on ``I`` (so the bus and the
battery form no algebraic loop), and ``Uoc``, ``SOC``, the capacitor energy
``E_cap``, and the chemical power ``P_chem``, terminal voltage ``U_term`` and heat
``P_heat`` = :math:`R_0 I^2 + U_0^2 / R_1` [W] (which do depend on ``I``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._numeric import interp1
from ..errors import ConfigError
from ..params import Param, Schema
from ..subsystem import Subsystem

SCHEMA = Schema("battery", [
    Param("R0_cell_ohm", 0.009, "Ohm", "cell ohmic resistance", lo=0.0),
    Param("R1_cell_ohm", 0.0015, "Ohm", "cell charge-transfer + diffusion resistance", lo=0.0, lo_open=True),
    Param("C_cell_F", 3.6e4, "F", "cell double-layer capacitance", lo=0.0, lo_open=True),
    Param("Q_cell_Ah", 31.0, "Ah", "cell capacity", lo=0.0, lo_open=True),
    Param("U_nominal_cell_V", 3.7, "V", "cell nominal voltage (information)", lo=0.0),
    Param("n_series", 88, "-", "cells in series", kind="int", lo=1),
    Param("n_parallel", 2, "-", "cells in parallel", kind="int", lo=1),
    Param("ocv_soc", [0.0, 0.10, 0.25, 0.50, 0.75, 0.90, 1.00], "-",
          "SOC breakpoints of the cell OCV table (increasing, 0 and 1 included)", kind="floats", lo=0.0, hi=1.0),
    Param("ocv_cell_V", [3.5148, 3.5653, 3.6402, 3.7213, 3.9376, 4.0821, 4.1930], "V",
          "cell open-circuit voltage at the breakpoints", kind="floats", lo=0.0, lo_open=True),
    Param("soc0", 1.0, "-", "initial state of charge", lo=0.0, hi=1.0),
    Param("U0_0_V", 0.0, "V", "initial RC-branch voltage"),
    Param("soc_min", 0.0, "-", "lowest allowed SOC", lo=0.0, hi=1.0),
    Param("soc_max", 1.0, "-", "highest allowed SOC", lo=0.0, hi=1.0),
    Param("on_soc_limit", "error", "-", "what reaching soc_min/soc_max does", kind="str",
          choices=("error", "stop")),
], doc="Randles battery pack")


def pack_values(b: dict, *, source=None) -> dict:
    """Pack-level R0, R1, C [SI], Q0 [Ah] and the pack OCV table from cell data."""
    soc = np.asarray(b["ocv_soc"], float)
    ocv = np.asarray(b["ocv_cell_V"], float)
    if soc.size != ocv.size or soc.size < 2:
        raise ConfigError(f"ocv_soc has {soc.size} points and ocv_cell_V {ocv.size}; need equal lengths >= 2",
                          key="battery.ocv_cell_V", source=source)
    if np.any(np.diff(soc) <= 0) or soc[0] != 0.0 or soc[-1] != 1.0:
        raise ConfigError("SOC breakpoints must increase strictly from 0 to 1", key="battery.ocv_soc",
                          source=source, allowed="strictly increasing list starting at 0 and ending at 1")
    if b["soc_min"] >= b["soc_max"]:
        raise ConfigError(f"soc_min {b['soc_min']} must be below soc_max {b['soc_max']}",
                          key="battery.soc_min", source=source)
    if not (b["soc_min"] <= b["soc0"] <= b["soc_max"]):
        raise ConfigError(f"soc0 {b['soc0']} outside [soc_min, soc_max] = [{b['soc_min']}, {b['soc_max']}]",
                          key="battery.soc0", source=source)
    ns, npar = b["n_series"], b["n_parallel"]
    return dict(R0=ns * b["R0_cell_ohm"] / npar, R1=ns * b["R1_cell_ohm"] / npar,
                C=npar * b["C_cell_F"] / ns, Q0_Ah=npar * b["Q_cell_Ah"],
                ocv_soc=soc, ocv_V=ns * ocv, U_nominal=ns * b["U_nominal_cell_V"])


@njit(cache=True, inline="always")
def open_circuit_voltage(soc, soc_pts, ocv_pts):
    """Pack Uoc [V] at ``soc`` by linear interpolation (held at the table ends)."""
    return interp1(soc, soc_pts, ocv_pts)


@njit(cache=True)
def rc_rate(I, U0, R1, C):
    """dU0/dt [V/s]."""
    return (I - U0 / R1) / C


@njit(cache=True)
def soc_rate(I, Q0_Ah):
    """dSOC/dt [1/s]."""
    return -I / (3600.0 * Q0_Ah)


# -- the subsystem -----------------------------------------------------------------------
STATES = ("U0", "SOC", "E_chem", "E_batt_ohmic", "E_batt_rc")
TERMINAL = ("E_term_out", "E_term_in")
INPUTS = ("I",)
OUTPUTS = ("E0", "R0", "Uoc", "SOC", "E_cap", "P_chem", "U_term", "P_heat")
UNITS = dict(U0="V", SOC="-", E_chem="J", E_batt_ohmic="J", E_batt_rc="J", E_term_out="J", E_term_in="J",
             I="A", E0="V", R0="Ohm", Uoc="V", E_cap="J", P_chem="W", U_term="V", P_heat="W")
ENERGY = (
    ("chemical energy drawn from the cells", "state", "E_chem", -1),
    ("battery ohmic loss R0 I^2", "state", "E_batt_ohmic", 1),
    ("battery RC-branch loss U0^2/R1", "state", "E_batt_rc", 1),
    ("battery capacitor energy change", "delta", "E_cap", 1),
)
TERMINAL_ENERGY = (
    ("bond: terminal energy delivered (discharge)", "state", "E_term_out", 1),
    ("bond: terminal energy taken back (charge)", "state", "E_term_in", -1),
)
(P_R0, P_R1, P_C, P_Q0, P_SOC_MIN, P_SOC_MAX, P_N) = range(7)
N_HEAD = 7
SOC_MARGIN = 1e-9


@njit(cache=True, inline="always")
def _uoc(x, p):
    n = int(p[P_N])
    return open_circuit_voltage(x[1], p[N_HEAD:N_HEAD + n], p[N_HEAD + n:N_HEAD + 2 * n])


@njit(cache=True, inline="always")
def _rates(x, u, p, uoc, dx):
    I, U0 = u[0], x[0]
    dx[0] = rc_rate(I, U0, p[P_R1], p[P_C])
    dx[1] = soc_rate(I, p[P_Q0])
    dx[2] = uoc * I
    dx[3] = p[P_R0] * I * I
    dx[4] = U0 * U0 / p[P_R1]
    if x.size > 5:   # the terminal energy, discharge and charge
        P = (uoc - U0 - p[P_R0] * I) * I
        dx[5] = max(P, 0.0)
        dx[6] = max(-P, 0.0)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    _rates(x, u, p, _uoc(x, p), dx)


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    uoc = _uoc(x, p)
    v[0] = uoc - x[0]
    v[1] = p[P_R0]
    v[2] = uoc
    v[3] = x[1]
    v[4] = 0.5 * p[P_C] * x[0] * x[0]
    v[5] = uoc * u[0]
    v[6] = uoc - x[0] - p[P_R0] * u[0]
    v[7] = p[P_R0] * u[0] * u[0] + x[0] * x[0] / p[P_R1]


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    outputs(t, x, u, p, v)
    _rates(x, u, p, v[2], dx)


@njit(cache=True, inline="always")
def events(t, x, u, p, g):
    # the margin keeps a run that starts exactly at a limit (SOC 1.0) from
    # starting on a root; it stops at most 1e-9 beyond the limit
    g[0] = x[1] - p[P_SOC_MIN] + SOC_MARGIN
    g[1] = p[P_SOC_MAX] - x[1] + SOC_MARGIN


def build(b: dict, *, name: str = "battery", terminal_energy: bool = False) -> Subsystem:
    """The pack as a subsystem from the resolved ``[battery]`` section ``b``; with
    ``terminal_energy`` it integrates the energy at its terminals too
    (``E_term_out``, ``E_term_in``, the bond of its own energy balance: on its own,
    where no bus books them)."""
    states = STATES + (TERMINAL if terminal_energy else ())
    bp = pack_values(b)
    head = np.zeros(N_HEAD)
    head[[P_R0, P_R1, P_C, P_Q0, P_SOC_MIN, P_SOC_MAX, P_N]] = (bp["R0"], bp["R1"], bp["C"], bp["Q0_Ah"],
                                                              b["soc_min"], b["soc_max"], bp["ocv_soc"].size)
    stop = "stop" if b["on_soc_limit"] == "stop" else "error"
    return Subsystem(
        name=name, states=states, inputs=INPUTS, outputs=OUTPUTS, units=UNITS,
        params=np.concatenate([head, bp["ocv_soc"], bp["ocv_V"]]),
        x0=np.concatenate([[b["U0_0_V"], b["soc0"]], np.zeros(len(states) - 2)]),
        derivatives=derivatives, outputs_fn=outputs, outputs_derivatives_fn=outputs_derivatives,
        feedthrough=INPUTS, depends={o: () for o in OUTPUTS[:5]},
        quadrature=STATES[2:], events_fn=events, event_names=("soc_min", "soc_max"),
        event_messages=(f"SOC reached soc_min = {b['soc_min']}", f"SOC reached soc_max = {b['soc_max']}"),
        # absolute tolerance scales: 10 mV, 1e-8 SOC, 1 J
        atol=np.array([1e-2, 1e-8] + [1.0] * (len(states) - 2)),
        meta=dict(energy=ENERGY + (TERMINAL_ENERGY if terminal_energy else ()),
                  event_actions=dict(soc_min=stop, soc_max=stop), **pack_figures(bp)))


def pack_figures(bp: dict) -> dict:
    """The pack's derived values for reports (from :func:`pack_values`)."""
    return dict(pack_R0_ohm=bp["R0"], pack_R1_ohm=bp["R1"], pack_C_F=bp["C"], pack_Q_Ah=bp["Q0_Ah"],
                pack_U_nominal_V=bp["U_nominal"], pack_energy_kWh=bp["Q0_Ah"] * bp["U_nominal"] / 1000.0)

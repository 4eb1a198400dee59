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

**A second RC branch** (optional, ``R2_cell_ohm`` and ``C2_cell_F`` > 0): a state
:math:`U_1` with :math:`dU_1/dt = (I - U_1/R_2)/C_2` in series with the first, for
the slower diffusion; the terminal voltage loses :math:`U_1` too, the heat gains
:math:`U_1^2/R_2` and the capacitor energy :math:`C_2 U_1^2/2`.

**Parameters over SOC and temperature** (optional): ``table_soc``, ``table_T_degC``
and the cell tables ``R0_table_cell_ohm``, ``R1_table_cell_ohm``, ``C_table_cell_F``
(one row per temperature, one value per SOC) replace the constant R0, R1 and C,
bilinear in (SOC, T) and held at the tables' ends. They depend on the states only,
not on the current, so the bus still solves without a loop.

**Lumped thermal model** (``thermal = true``): one temperature for the pack's cells,

.. math::

    C_{th} \frac{dT}{dt} = R_0 I^2 + \frac{U_0^2}{R_1} - hA\,(T - T_{amb})

(the heat the audit books as the ohmic and RC losses warms the cells and leaves by
convection to the ambient; :math:`C_{th}` and :math:`hA` per cell times the cells).
Without it the temperature stays at ``T0_degC``. The heat convected is integrated
(``E_convected``), so that the thermal balance :math:`\int P_{heat} = C_{th} \Delta
T + E_{convected}` can be checked; it is not part of the electrical audit, whose
losses the heat is. Defaults of the thermal constants: PyBaMM's example equivalent-
circuit set (1000 J/K per cell; its cell-to-jig and jig-to-air conductances, 10 W/K
each, in series as 5 W/K, the jig's own heat capacity left out).

Defaults: high-power 31 Ah Li-ion pouch cell at 40 degC (R0 9 mOhm, R1 1.5 mOhm,
C 36 kF), OCV curve of this cell type after Huria et al., "High fidelity
electrical model with thermal dependence for characterization and simulation of
high power lithium battery cells", IEEE IEVC 2012; 88 s x 2 p pack (about 20 kWh,
325.6 V nominal). SOC is a state; leaving [soc_min, soc_max] is a stop event or an
error (``on_soc_limit``), never an extrapolation.

As a subsystem (:func:`build`): states ``U0`` [V], ``SOC`` [-] and the energy
integrals ``E_chem`` (:math:`\int U_{oc} I\,dt`), ``E_batt_ohmic``, ``E_batt_rc``
[J], with the second RC branch ``U1`` [V] and ``E_batt_rc2`` [J], with tables
``E_batt_dC`` [J], with the thermal model ``T_batt`` [K] and ``E_convected`` [J],
and on its own (``terminal_energy``) the terminal energy split into discharge
``E_term_out`` and charge ``E_term_in`` (the bond to what the pack feeds; in the
powertrain the DC bus books them); input the pack current ``I`` [A]; outputs the
source voltage :math:`E_0 = U_{oc} - U_0` and resistance :math:`R_0` that the DC bus
(:mod:`.bus`) solves against, neither depending on ``I`` (so the bus and the
battery form no algebraic loop), and ``Uoc``, ``SOC``, the capacitor energy
``E_cap``, the cell temperature ``T_cell`` [K], and the chemical power ``P_chem``,
terminal voltage ``U_term`` and heat ``P_heat`` = :math:`R_0 I^2 + U_0^2 / R_1` [W]
(which do depend on ``I``).
"""

from __future__ import annotations

import functools
import tomllib
from pathlib import Path

import numpy as np
from numba import njit

from .._numeric import bracket, interp1
from ..errors import ConfigError
from ..params import Param, Schema
from ..subsystem import Subsystem

SCHEMA = Schema("battery", [
    Param("R0_cell_ohm", 0.009, "Ohm", "cell ohmic resistance", lo=0.0),
    Param("R1_cell_ohm", 0.0015, "Ohm", "cell charge-transfer + diffusion resistance", lo=0.0, lo_open=True),
    Param("C_cell_F", 3.6e4, "F", "cell double-layer capacitance", lo=0.0, lo_open=True),
    Param("R2_cell_ohm", 0.0, "Ohm", "cell resistance of a second RC branch (0: none)", lo=0.0),
    Param("C2_cell_F", 0.0, "F", "cell capacitance of the second RC branch", lo=0.0),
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
    Param("table_soc", [], "-", "SOC breakpoints of the R0, R1, C tables (increasing in [0, 1]; empty: the "
          "constant cell values)", kind="floats", lo=0.0, hi=1.0),
    Param("table_T_degC", [], "degC", "temperature breakpoints of the R0, R1, C tables (increasing)",
          kind="floats", lo=-273.15),
    Param("R0_table_cell_ohm", [], "Ohm", "cell R0, one row per table temperature, one value per table SOC",
          kind="rows"),
    Param("R1_table_cell_ohm", [], "Ohm", "cell R1, rows as R0_table_cell_ohm", kind="rows"),
    Param("C_table_cell_F", [], "F", "cell C, rows as R0_table_cell_ohm", kind="rows"),
    Param("cell_set", "", "-", "a built-in cell set (pybamm-ecm-example) whose values the cell keys left at "
          "their defaults take; empty: the keys' own values", kind="str", choices=lambda: ("", *CELL_SETS)),
    Param("thermal", False, "-", "lumped thermal model: the cells' temperature a state (else held at T0_degC)",
          kind="bool"),
    Param("T0_degC", 40.0, "degC", "initial cell temperature (the constant one without the thermal model)",
          lo=-273.15, lo_open=True),
    Param("T_ambient_degC", 25.0, "degC", "ambient temperature of the convection", lo=-273.15, lo_open=True),
    Param("cell_heat_capacity_J_per_K", 1000.0, "J/K", "heat capacity of one cell", lo=0.0, lo_open=True),
    Param("cell_hA_W_per_K", 5.0, "W/K", "heat transfer conductance of one cell to the ambient", lo=0.0),
], doc="Randles battery pack")

CELLS = Path(__file__).resolve().parent / "cells"
CELL_SETS = {"pybamm-ecm-example": "pybamm-ecm-example.toml"}
"""Built-in cell sets: name -> TOML file in ``cells/`` with a ``[cell]`` table of
``[battery]`` keys and a ``source``."""
TABLES = ("R0_table_cell_ohm", "R1_table_cell_ohm", "C_table_cell_F")
SCALARS = ("R0_cell_ohm", "R1_cell_ohm", "C_cell_F")
THERMAL_KEYS = ("T_ambient_degC", "cell_heat_capacity_J_per_K", "cell_hA_W_per_K")


def with_cell_set(b: dict) -> dict:
    """The section ``b`` with its cell set's values (``cell_set``) in the keys left at
    their defaults, and the set's ``cell_source``."""
    if not b.get("cell_set") or "cell_source" in b:
        return b
    source, values = _cell_set(b["cell_set"])
    out = dict(b, cell_source=source)
    out.update({k: v for k, v in values.items() if b[k] == SCHEMA.by_key[k].default})
    return out


@functools.cache
def _cell_set(name: str) -> tuple:
    """(source, checked values) of a built-in cell set, read once per process."""
    path = CELLS / CELL_SETS[name]
    cell = tomllib.loads(path.read_text())["cell"]
    source = cell.pop("source")
    return source, {k: SCHEMA.by_key[k].check(v, key=f"battery.{k}", source=str(path)) for k, v in cell.items()}


def pack_values(b: dict, *, source=None) -> dict:
    """Pack-level R0, R1, C [SI], Q0 [Ah] and the pack OCV table from cell data."""
    b = with_cell_set(b)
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
    if (b["R2_cell_ohm"] > 0.0) != (b["C2_cell_F"] > 0.0):
        k = "C2_cell_F" if b["R2_cell_ohm"] > 0.0 else "R2_cell_ohm"
        raise ConfigError("the second RC branch needs both R2_cell_ohm and C2_cell_F > 0", key=f"battery.{k}",
                          source=source, allowed="both > 0 (a second branch), or both 0 (none)")
    out = dict(R0=ns * b["R0_cell_ohm"] / npar, R1=ns * b["R1_cell_ohm"] / npar,
               C=npar * b["C_cell_F"] / ns, Q0_Ah=npar * b["Q_cell_Ah"],
               R2=ns * b["R2_cell_ohm"] / npar, C2=npar * b["C2_cell_F"] / ns,
               ocv_soc=soc, ocv_V=ns * ocv, U_nominal=ns * b["U_nominal_cell_V"],
               C_th=ns * npar * b["cell_heat_capacity_J_per_K"], hA=ns * npar * b["cell_hA_W_per_K"])
    out.update(_tables(b, source))
    if out["table_soc"].size:
        scale = dict(R0=ns / npar, R1=ns / npar, C=npar / ns)
        for k, q in zip(TABLES, ("R0", "R1", "C")):
            out[f"{q}_table"] = scale[q] * out.pop(k)
    if not b["thermal"]:
        for k in THERMAL_KEYS:
            if b[k] != SCHEMA.by_key[k].default:
                raise ConfigError(f"{b[k]!r} would be ignored: only the thermal model (battery.thermal = true) "
                                  "reads it", key=f"battery.{k}", source=source,
                                  allowed=f"the default {SCHEMA.by_key[k].default!r}, or thermal = true")
    return out


def _tables(b: dict, source) -> dict:
    """The cell tables over (T, SOC), checked; empty arrays for none."""
    soc, T = np.asarray(b["table_soc"], float), np.asarray(b["table_T_degC"], float)
    if not soc.size:
        for k in ("table_T_degC", *TABLES):
            if len(b[k]):
                raise ConfigError("is only read with table_soc", key=f"battery.{k}", source=source,
                                  allowed="empty, or table_soc and all three tables")
        return dict(table_soc=soc, table_T=T, **{k: np.zeros((0, 0)) for k in TABLES})
    for k, a in (("table_soc", soc), ("table_T_degC", T)):
        if a.size < 2 or np.any(np.diff(a) <= 0.0):
            raise ConfigError(f"{a.size} breakpoints; need at least 2, strictly increasing", key=f"battery.{k}",
                              source=source, allowed="a strictly increasing list of at least 2 values")
    for k in SCALARS:
        if b[k] != SCHEMA.by_key[k].default:
            raise ConfigError(f"{b[k]!r} would be ignored: the tables replace it", key=f"battery.{k}",
                              source=source, allowed=f"the default {SCHEMA.by_key[k].default!r}, or no tables")
    out = dict(table_soc=soc, table_T=T + 273.15)
    for k in TABLES:
        rows = b[k]
        if len(rows) != T.size or any(len(r) != soc.size for r in rows):
            raise ConfigError(f"needs {T.size} rows (one per table temperature) of {soc.size} values (one per "
                              "table SOC)", key=f"battery.{k}", source=source,
                              allowed=f"{T.size} rows of {soc.size} numbers > 0")
        a = np.asarray(rows, float)
        if not np.all(np.isfinite(a) & (a > 0.0)):
            i, j = np.argwhere(~(np.isfinite(a) & (a > 0.0)))[0]
            raise ConfigError(f"row {i + 1}, item {j + 1}: {a[i, j]:g} is not a positive number",
                              key=f"battery.{k}", source=source, allowed="numbers > 0", row=int(i))
        out[k] = a
    return out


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
SECOND_RC = ("U1", "E_batt_rc2")
VARYING_C = ("E_batt_dC",)
THERMAL = ("T_batt", "E_convected")
TERMINAL = ("E_term_out", "E_term_in")
INPUTS = ("I",)
OUTPUTS = ("E0", "R0", "Uoc", "SOC", "E_cap", "T_cell", "P_chem", "U_term", "P_heat")
UNITS = dict(U0="V", SOC="-", E_chem="J", E_batt_ohmic="J", E_batt_rc="J", U1="V", E_batt_rc2="J",
             E_batt_dC="J", T_batt="K",
             E_convected="J", E_term_out="J", E_term_in="J", I="A", E0="V", R0="Ohm", Uoc="V", E_cap="J",
             T_cell="K", P_chem="W", U_term="V", P_heat="W")
ENERGY = (
    ("chemical energy drawn from the cells", "state", "E_chem", -1),
    ("battery ohmic loss R0 I^2", "state", "E_batt_ohmic", 1),
    ("battery RC-branch loss U0^2/R1", "state", "E_batt_rc", 1),
    ("battery capacitor energy change", "delta", "E_cap", 1),
)
SECOND_RC_ENERGY = (("battery second RC-branch loss U1^2/R2", "state", "E_batt_rc2", 1),)
VARYING_C_ENERGY = (("battery capacitance change -int U0^2/2 dC/dt", "state", "E_batt_dC", 1),)
TERMINAL_ENERGY = (
    ("bond: terminal energy delivered (discharge)", "state", "E_term_out", 1),
    ("bond: terminal energy taken back (charge)", "state", "E_term_in", -1),
)
# P_I_U1, P_I_DC, P_I_T, P_I_TERM: the positions of the optional states (-1: absent)
(P_R0, P_R1, P_C, P_Q0, P_SOC_MIN, P_SOC_MAX, P_N, P_I_T, P_I_TERM, P_T0, P_TAMB, P_CTH, P_HA,
 P_NS, P_NT, P_I_DC, P_I_U1, P_R2, P_C2) = range(19)
N_HEAD = 19
SOC_MARGIN = 1e-9


@njit(cache=True, inline="always")
def _uoc(x, p):
    n = int(p[P_N])
    return open_circuit_voltage(x[1], p[N_HEAD:N_HEAD + n], p[N_HEAD + n:N_HEAD + 2 * n])


@njit(cache=True, inline="always")
def _temperature(x, p):
    return x[int(p[P_I_T])] if p[P_I_T] >= 0.0 else p[P_T0]


@njit(cache=True, inline="always")
def _cell(x, p):
    """Where the state lies in the tables: (offset of the R0 table in ``p``, the SOC
    and temperature breakpoints' counts ns and nt, the temperature cell and fraction
    (i, a), the SOC cell and fraction (j, b), the cells' widths in T and SOC, whether
    T and SOC lie inside the grid)."""
    ns, nt = int(p[P_NS]), int(p[P_NT])
    o = N_HEAD + 2 * int(p[P_N])
    soc_pts, T_pts = p[o:o + ns], p[o + ns:o + ns + nt]
    T, soc = _temperature(x, p), x[1]
    i, a = bracket(T, T_pts)
    j, b = bracket(soc, soc_pts)
    inside_T = T_pts[0] < T < T_pts[nt - 1]
    inside_s = soc_pts[0] < soc < soc_pts[ns - 1]
    return o + ns + nt, ns, nt, i, a, j, b, T_pts[i + 1] - T_pts[i], soc_pts[j + 1] - soc_pts[j], inside_T, inside_s


@njit(cache=True, inline="always")
def _bilinear(p, o, ns, i, a, j, b):
    k = o + i * ns + j
    return (1.0 - a) * ((1.0 - b) * p[k] + b * p[k + 1]) + a * ((1.0 - b) * p[k + ns] + b * p[k + ns + 1])


@njit(cache=True, inline="always")
def _circuit(x, p):
    """(R0 [Ohm], R1 [Ohm], C [F]) of the pack at the state's SOC and temperature."""
    if p[P_NS] == 0.0:
        return p[P_R0], p[P_R1], p[P_C]
    return _tabulated(p, _cell(x, p))


@njit(cache=True, inline="always")
def _tabulated(p, cell):
    """(R0, R1, C) from the tables at the place ``cell`` (:func:`_cell`)."""
    o, ns, nt, i, a, j, b = cell[0], cell[1], cell[2], cell[3], cell[4], cell[5], cell[6]
    return (_bilinear(p, o, ns, i, a, j, b), _bilinear(p, o + ns * nt, ns, i, a, j, b),
            _bilinear(p, o + 2 * ns * nt, ns, i, a, j, b))


@njit(cache=True, inline="always")
def _capacitance_rate(p, cell, dsoc, dT):
    """dC/dt [F/s] of the tabulated C at the place ``cell`` along the state's motion
    (0 where the table is held)."""
    o, ns, nt, i, a, j, b, hT, hs, inT, ins = cell
    k = o + 2 * ns * nt + i * ns + j
    c00, c01, c10, c11 = p[k], p[k + 1], p[k + ns], p[k + ns + 1]
    rate = 0.0
    if ins:
        rate += ((1.0 - a) * (c01 - c00) + a * (c11 - c10)) / hs * dsoc
    if inT:
        rate += ((1.0 - b) * (c10 - c00) + b * (c11 - c01)) / hT * dT
    return rate


@njit(cache=True, inline="always")
def _rates(x, u, p, uoc, dx):
    I, U0 = u[0], x[0]
    tables = p[P_NS] != 0.0
    if tables:   # where the state lies in the tables, found once for R0, R1, C and dC/dt
        cell = _cell(x, p)
        R0, R1, C = _tabulated(p, cell)
    else:
        R0, R1, C = p[P_R0], p[P_R1], p[P_C]
    dx[0] = rc_rate(I, U0, R1, C)
    dx[1] = soc_rate(I, p[P_Q0])
    dx[2] = uoc * I
    dx[3] = R0 * I * I
    dx[4] = U0 * U0 / R1
    heat = dx[3] + dx[4]
    U1 = 0.0
    if p[P_I_U1] >= 0.0:
        k = int(p[P_I_U1])
        U1 = x[k]
        dx[k] = rc_rate(I, U1, p[P_R2], p[P_C2])
        dx[k + 1] = U1 * U1 / p[P_R2]
        heat += dx[k + 1]
    dT = 0.0
    if p[P_I_T] >= 0.0:
        k = int(p[P_I_T])
        q = p[P_HA] * (x[k] - p[P_TAMB])
        dT = (heat - q) / p[P_CTH]
        dx[k] = dT
        dx[k + 1] = q
    if tables:   # U0 C dU0/dt = d(C U0^2 / 2)/dt - U0^2 / 2 dC/dt: the second term booked
        dx[int(p[P_I_DC])] = -0.5 * U0 * U0 * _capacitance_rate(p, cell, dx[1], dT)
    if p[P_I_TERM] >= 0.0:   # the terminal energy, discharge and charge
        k = int(p[P_I_TERM])
        P = (uoc - U0 - U1 - R0 * I) * I
        dx[k] = max(P, 0.0)
        dx[k + 1] = max(-P, 0.0)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    _rates(x, u, p, _uoc(x, p), dx)


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    uoc = _uoc(x, p)
    R0, R1, C = _circuit(x, p)
    U = x[0]
    E_cap = 0.5 * C * x[0] * x[0]
    heat = R0 * u[0] * u[0] + x[0] * x[0] / R1
    if p[P_I_U1] >= 0.0:
        U1 = x[int(p[P_I_U1])]
        U += U1
        E_cap += 0.5 * p[P_C2] * U1 * U1
        heat += U1 * U1 / p[P_R2]
    v[0] = uoc - U
    v[1] = R0
    v[2] = uoc
    v[3] = x[1]
    v[4] = E_cap
    v[5] = _temperature(x, p)
    v[6] = uoc * u[0]
    v[7] = uoc - U - R0 * u[0]
    v[8] = heat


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
    b = with_cell_set(b)
    thermal = bool(b["thermal"])
    bp = pack_values(b)
    varying = bp["table_soc"].size > 0
    second = bp["R2"] > 0.0
    states = STATES + (SECOND_RC if second else ()) + (VARYING_C if varying else ()) + \
        (THERMAL if thermal else ()) + (TERMINAL if terminal_energy else ())
    T0 = b["T0_degC"] + 273.15
    head = np.zeros(N_HEAD)
    head[[P_R0, P_R1, P_C, P_Q0, P_SOC_MIN, P_SOC_MAX, P_N]] = (bp["R0"], bp["R1"], bp["C"], bp["Q0_Ah"],
                                                              b["soc_min"], b["soc_max"], bp["ocv_soc"].size)
    where = lambda q: states.index(q) if q in states else -1  # noqa: E731
    head[[P_I_T, P_I_TERM, P_I_DC, P_I_U1, P_T0, P_TAMB, P_CTH, P_HA, P_NS, P_NT, P_R2, P_C2]] = (
        where("T_batt"), where("E_term_out"), where("E_batt_dC"), where("U1"), T0, b["T_ambient_degC"] + 273.15,
        bp["C_th"], bp["hA"], bp["table_soc"].size, bp["table_T"].size, bp["R2"], bp["C2"])
    tables = [bp["table_soc"], bp["table_T"]] + ([bp[f"{q}_table"].ravel() for q in ("R0", "R1", "C")]
                                                 if bp["table_soc"].size else [])
    x0 = np.zeros(len(states))
    x0[:2] = b["U0_0_V"], b["soc0"]
    if thermal:
        x0[states.index("T_batt")] = T0
    stop = "stop" if b["on_soc_limit"] == "stop" else "error"
    return Subsystem(
        name=name, states=states, inputs=INPUTS, outputs=OUTPUTS, units=UNITS,
        params=np.concatenate([head, bp["ocv_soc"], bp["ocv_V"], *tables]), x0=x0,
        derivatives=derivatives, outputs_fn=outputs, outputs_derivatives_fn=outputs_derivatives,
        feedthrough=INPUTS, depends={o: () for o in OUTPUTS[:6]},
        quadrature=tuple(q for q in states if q.startswith("E_")), events_fn=events,
        event_names=("soc_min", "soc_max"),
        event_messages=(f"SOC reached soc_min = {b['soc_min']}", f"SOC reached soc_max = {b['soc_max']}"),
        # absolute tolerance scales: 10 mV, 1e-8 SOC, 1 J, 1 mK
        atol=np.array([1e-2, 1e-8] + [1e-3 if q == "T_batt" else 1e-2 if q == "U1" else 1.0 for q in states[2:]]),
        meta=dict(energy=ENERGY + (SECOND_RC_ENERGY if second else ()) + (VARYING_C_ENERGY if varying else ()) +
                  (TERMINAL_ENERGY if terminal_energy else ()),
                  event_actions=dict(soc_min=stop, soc_max=stop), **pack_figures(bp)))


def pack_figures(bp: dict) -> dict:
    """The pack's derived values for reports (from :func:`pack_values`)."""
    return dict(pack_R0_ohm=bp["R0"], pack_R1_ohm=bp["R1"], pack_C_F=bp["C"], pack_Q_Ah=bp["Q0_Ah"],
                pack_U_nominal_V=bp["U_nominal"], pack_energy_kWh=bp["Q0_Ah"] * bp["U_nominal"] / 1000.0)

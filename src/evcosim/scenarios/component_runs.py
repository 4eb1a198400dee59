"""Components on their own: runs of one powertrain component against an imposed
input history, registered in :data:`COMPONENT_RUNS` (``scenario.component``).

``battery``: the pack (:mod:`evcosim.components.battery`) against a current
profile, from rows ``[t_s, I_A]`` in the ``[profile]`` section or a CSV file with
the columns ``t_s`` and ``I_A`` (discharge > 0; linear between the rows, held after
the last; a step is two rows a short time apart). It reports the terminal voltage,
SOC, the heat generated (``P_heat``, and its integral, the ohmic and RC-branch
losses) and the energy delivered at the terminals (``profile.E_out``), which closes
the pack's energy audit.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from numba import njit

from ..components import battery
from ..coupling.tight import Assembly
from ..errors import ConfigError
from ..params import Param, Schema
from ..signals import pack_table, table_value
from ..subsystem import Subsystem
from ..textfile import read_text

PROFILE = Schema("profile", [
    Param("current", [], "s, A", "rows [t_s, I_A] of the pack current (discharge > 0)", kind="rows"),
    Param("file", "", "-", "a CSV file with the columns t_s and I_A instead of rows (relative to the "
          "scenario file)", kind="str"),
], doc="imposed current profile of the battery alone")


@njit(cache=True)
def _profile_outputs(t, x, u, p, v):
    v[0] = table_value(p, t, 0)


@njit(cache=True)
def _profile_derivatives(t, x, u, p, dx):
    dx[0] = u[0] * table_value(p, t, 0)


def profile_source(t: np.ndarray, current: np.ndarray, name: str = "profile") -> Subsystem:
    """The current profile as a subsystem: output ``I`` [A], input the terminal
    voltage ``U`` [V], state the terminal energy delivered ``E_out`` [J]."""
    return Subsystem(name=name, states=("E_out",), inputs=("U",), outputs=("I",),
                     units=dict(E_out="J", U="V", I="A"), params=pack_table(t, current), x0=np.zeros(1),
                     derivatives=_profile_derivatives, outputs_fn=_profile_outputs, quadrature=("E_out",),
                     atol=np.ones(1), meta=dict(energy=(("bond: energy received at the terminals", "state", "E_out", -1),
                                       ("energy taken by the imposed current", "state", "E_out", 1))))


def _rows(cfg, sc) -> np.ndarray:
    key = "profile.current"
    src, line = sc.locate(key)
    if cfg["file"]:
        if cfg["current"]:
            raise ConfigError("give either rows or a file, not both", key="profile.file", source=src, line=line,
                              allowed="current rows, or file")
        return _read_csv(cfg["file"], sc)
    rows = cfg["current"]
    if len(rows) < 2:
        raise ConfigError(f"{len(rows)} rows; a profile needs at least two", key=key, source=src, line=line,
                          allowed="rows [t_s, I_A], or file = a CSV")
    for i, r in enumerate(rows):
        where = sc.locate(key, row=i)
        if len(r) != 2:
            raise ConfigError(f"row {i + 1} {r!r} has {len(r)} numbers", key=key, source=where[0], line=where[1],
                              allowed="rows [t_s, I_A] of 2 numbers")
        if i and r[0] <= rows[i - 1][0]:
            raise ConfigError(f"row {i + 1} {r!r}: time {r[0]} s does not increase (previous row "
                              f"{rows[i - 1][0]} s)", key=key, source=where[0], line=where[1],
                              allowed="strictly increasing times")
    return np.asarray(rows, float)


def _read_csv(name: str, sc) -> np.ndarray:
    path = Path(name)
    if not path.is_absolute() and Path(sc.source).parent.is_dir():
        path = Path(sc.source).parent / path
    src = str(path)
    if not path.is_file():
        where = sc.locate("profile.file")
        raise ConfigError(f"no file {name!r}", key="profile.file", source=where[0], line=where[1],
                          allowed="a CSV file with the columns t_s and I_A")
    lines = read_text(path).splitlines()
    header = [h.strip() for h in next(csv.reader(lines[:1]), [])]
    if "t_s" not in header or "I_A" not in header:
        raise ConfigError(f"header {header!r} lacks the columns", source=src, line=1, allowed="t_s and I_A")
    it, ii = header.index("t_s"), header.index("I_A")
    rows = []
    for ln, row in enumerate(csv.reader(lines[1:]), start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ConfigError(f"{len(row)} columns, the header has {len(header)}", source=src, line=ln,
                              allowed=", ".join(header))
        vals = []
        for j in (it, ii):
            try:
                x = float(row[j])
            except ValueError:
                raise ConfigError(f"column {j + 1} ({header[j]}): {row[j].strip()!r} is not a number",
                                  source=src, line=ln) from None
            if not np.isfinite(x):
                raise ConfigError(f"column {j + 1} ({header[j]}): {row[j].strip()} is not finite", source=src,
                                  line=ln, allowed="finite numbers")
            vals.append(x)
        if rows and vals[0] <= rows[-1][0]:
            raise ConfigError(f"column {it + 1} (t_s): time {vals[0]} s does not increase (previous row "
                              f"{rows[-1][0]} s)", source=src, line=ln, allowed="strictly increasing time")
        rows.append(vals)
    if len(rows) < 2:
        raise ConfigError(f"{len(rows)} data rows; a profile needs at least two", source=src)
    return np.asarray(rows, float)


def _battery_run(cfg: dict, sc):
    rows = _rows(cfg["profile"], sc)
    bat = battery.build(cfg["battery"], terminal_energy=True)
    prof = profile_source(rows[:, 0] - rows[0, 0], rows[:, 1])
    asm = Assembly([prof, bat], [("profile.I", "battery.I"), ("battery.U_term", "profile.U")])
    return asm, dict(battery=bat.name, profile=prof.name), rows[:, 0] - rows[0, 0], _battery_figures


def _battery_figures(t, cols) -> dict:
    c = lambda n: cols[f"battery.{n}"]  # noqa: E731
    I = cols["profile.I"]
    charge = np.concatenate([[0.0], np.cumsum(0.5 * (np.abs(I[1:]) + np.abs(I[:-1])) * np.diff(t))])
    return dict(soc_initial=float(c("SOC")[0]), soc_final=float(c("SOC")[-1]),
                battery_voltage_min_V=float(np.min(c("U_term"))), battery_voltage_max_V=float(np.max(c("U_term"))),
                peak_battery_current_A=float(np.max(np.abs(I))),
                charge_throughput_Ah=float(charge[-1] / 3600.0),
                battery_energy_net_kWh=float(cols["profile.E_out"][-1] / 3.6e6),
                battery_heat_kJ=float((c("E_batt_ohmic")[-1] + c("E_batt_rc")[-1]) / 1e3),
                peak_battery_heat_kW=float(np.max(c("P_heat")) / 1e3))


@dataclass(frozen=True)
class ComponentRun:
    """A component on its own: the sections it reads and ``build(cfg, scenario) ->
    (assembly, roles, input table times [s], figures(t, columns) -> dict)``."""

    schemas: tuple
    build: Callable
    doc: str


COMPONENT_RUNS = {
    "battery": ComponentRun((battery.SCHEMA, PROFILE), _battery_run, "the battery pack against a current profile"),
}

r"""Components on their own: runs of one powertrain component against an imposed
input history, registered in :data:`COMPONENT_RUNS` (``scenario.component``).

``battery``: the pack (:mod:`evcosim.components.battery`) against a current
profile, from rows ``[t_s, I_A]`` in the ``[profile]`` section or a CSV file with
the columns ``t_s`` and ``I_A`` (discharge > 0; linear between the rows, held after
the last; a step is two rows a short time apart). It reports the terminal voltage,
SOC, the heat generated (``P_heat``, and its integral, the ohmic and RC-branch
losses) and the energy delivered at the terminals (``profile.E_out``), which closes
the pack's energy audit.

``motor``: the powertrain of ``powertrain.motor`` (motor, converter, controllers,
gear, bus and pack) on a dynamometer that holds the axle at a staircase of speeds
(``[map]``: ``n_speeds`` speeds from 0 to ``n_max_rpm`` at the motor); at each
speed the gas pedal ramps from 0 to 1 and back, then the brake pedal does, slowly
against the currents' time constants, so that the run passes through the drive's
steady operating points up to its motoring and generating envelopes. The run
reports the torque-speed envelope and the efficiency of motor and converter
together, motoring :math:`T_m \omega_m / (U I)` and generating :math:`U I / (T_m
\omega_m)` with :math:`U I` the power at the battery terminals (``--plot``: the map
and the envelope). The dynamometer absorbs the axle work, which closes the audit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from numba import njit

from ..components import battery, powertrain
from ..coupling.tight import Assembly
from ..errors import ConfigError
from ..params import Param, Schema
from ..cycles import read_table
from ..signals import pack_table, table_source, table_value, time_rows
from ..subsystem import Subsystem

PROFILE = Schema("profile", [
    Param("current", [], "s, A", "rows [t_s, I_A] of the pack current (discharge > 0)", kind="rows"),
    Param("file", "", "-", "a CSV file with the columns t_s and I_A instead of rows (relative to the "
          "scenario file)", kind="str"),
], doc="imposed current profile of the battery alone")


@njit(cache=True)
def _imposed_outputs(t, x, u, p, v):
    v[0] = table_value(p, t, 0)


@njit(cache=True)
def _imposed_derivatives(t, x, u, p, dx):
    dx[0] = u[0] * table_value(p, t, 0)


def imposed(name: str, t, values, flow: str, effort: str, work: str, units: dict, energy: tuple) -> Subsystem:
    """A source imposing the tabulated ``flow`` (its output) on what it feeds and
    taking back the ``effort`` (its input), with the integral ``work`` of their
    product as its state: a current profile on the pack, a dynamometer on the axle."""
    return Subsystem(name=name, states=(work,), inputs=(effort,), outputs=(flow,), units=units,
                     params=pack_table(t, values), x0=np.zeros(1), derivatives=_imposed_derivatives,
                     outputs_fn=_imposed_outputs, quadrature=(work,), atol=np.ones(1), meta=dict(energy=energy))


def profile_source(t: np.ndarray, current: np.ndarray, name: str = "profile") -> Subsystem:
    """The current profile as a subsystem: output ``I`` [A], input the terminal
    voltage ``U`` [V], state the terminal energy delivered ``E_out`` [J]."""
    return imposed(name, t, current, "I", "U", "E_out", dict(E_out="J", U="V", I="A"),
                   (("bond: energy received at the terminals", "state", "E_out", -1),
                    ("energy taken by the imposed current", "state", "E_out", 1)))


def _rows(cfg, sc) -> np.ndarray:
    """The profile's (n, 2) rows [t_s, I_A], from the section or its CSV file."""
    key = "profile.current"
    if cfg["file"]:
        if cfg["current"]:
            raise ConfigError("give either rows (profile.current) or a file, not both", key="profile.file",
                              allowed="a file with profile.current = [] (--set \"profile.current=[]\"), or rows")
        path = Path(cfg["file"])
        if not path.is_absolute() and Path(sc.source).parent.is_dir():
            path = Path(sc.source).parent / path
        if not path.is_file():
            raise ConfigError(f"no file {cfg['file']!r}", key="profile.file",
                              allowed="a CSV file with the columns t_s and I_A")
        t, current = read_table(path, str(path), time="t_s", columns={"I_A": 1.0}, what="current",
                                nonnegative=False, kind="current profile")
        return np.column_stack([t, current])
    if len(cfg["current"]) < 2:
        raise ConfigError(f"{len(cfg['current'])} rows; a profile needs at least two", key=key,
                          allowed="rows [t_s, I_A], or file = a CSV")
    return time_rows(cfg["current"], key, ("t_s", "I_A"))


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


MAP = Schema("map", [
    Param("n_max_rpm", 6000.0, "rpm", "highest motor speed of the sweep", lo=0.0, lo_open=True),
    Param("n_speeds", 25, "-", "motor speeds of the sweep, from 0 to n_max_rpm", kind="int", lo=2, hi=400),
    Param("ramp_s", 1.0, "s", "duration of each pedal ramp (0 to 1, and as long back)", lo=0.01),
    Param("wheel_radius_m", 0.3, "m", "wheel radius the controllers' regeneration cut-off speed is read with",
          lo=0.0, lo_open=True),
], doc="the motor-map sweep on the dynamometer")

SPEED_RAMP_S = 0.2   # the dynamometer's change from one speed to the next


def dynamometer(t: np.ndarray, omega: np.ndarray, name: str = "dyno") -> Subsystem:
    """A dynamometer holding the axle speed ``omega_axle`` [rad/s] to a table in time,
    absorbing the axle torque ``T_axle`` [N m]; state its work ``E_dyno`` [J]."""
    return imposed(name, t, omega, "omega_axle", "T_axle", "E_dyno",
                   dict(E_dyno="J", T_axle="N m", omega_axle="rad/s"),
                   (("bond: axle work received", "state", "E_dyno", -1),
                    ("work absorbed by the dynamometer", "state", "E_dyno", 1)))


def sweep(n_max_rpm: float, n_speeds: int, ramp_s: float, ratio: float):
    """(t, axle speed [rad/s]) of the dynamometer and (t, gas, brake) of the pedals:
    per speed a speed change, gas 0 -> 1 -> 0, brake 0 -> 1 -> 0."""
    cell = SPEED_RAMP_S + 4.0 * ramp_s
    ts, ws, pt, gas, brake = [], [], [], [], []
    for k, n in enumerate(np.linspace(0.0, n_max_rpm, n_speeds)):
        t0 = k * cell
        w = n * 2.0 * np.pi / 60.0 / ratio
        ts += [t0 + SPEED_RAMP_S, t0 + cell]
        ws += [w, w]
        a = t0 + SPEED_RAMP_S
        pt += [a, a + ramp_s, a + 2 * ramp_s, a + 3 * ramp_s, a + 4 * ramp_s]
        gas += [0.0, 1.0, 0.0, 0.0, 0.0]
        brake += [0.0, 0.0, 0.0, 1.0, 0.0]
    # on a grid of 1 ns, so that the two tables' common times are equal
    return (np.round(ts, 9), np.array(ws)), (np.round(pt, 9), np.column_stack([gas, brake]))


def _motor_run(cfg: dict, sc):
    m = cfg["map"]
    pt = powertrain.build(cfg, wheel_radius=m["wheel_radius_m"])
    (td, wd), (tp, pedals) = sweep(m["n_max_rpm"], m["n_speeds"], m["ramp_s"], cfg["transmission"]["ratio"])
    dyno = dynamometer(td, wd)
    drv = table_source("driver", tp, pedals, ("gas", "brake"), units=dict(gas="-", brake="-"))
    asm = Assembly([dyno, pt, drv], [("dyno.omega_axle", "powertrain.omega_axle"),
                                      ("powertrain.T_axle", "dyno.T_axle"), ("driver.gas", "powertrain.gas"),
                                      ("driver.brake", "powertrain.brake")])
    return asm, dict(powertrain=pt.name, dyno=dyno.name, driver=drv.name), np.union1d(td, tp), _motor_figures


def efficiency(t, cols, pt="powertrain", floor=0.02):
    """(speed [rpm], torque [N m], efficiency [-]) of motor and converter at the
    samples whose shaft power exceeds ``floor`` of the sweep's largest: motoring
    T w / (U I - dE_mag/dt), generating (U I - dE_mag/dt) / (T w), with U I at the
    battery terminals and the change of the machine's magnetic energy (the DC
    machine's field stores it over its 0.7 s time constant) taken out."""
    n, T = cols[f"{pt}.nm_rpm"], cols[f"{pt}.Tm"]
    Pm = cols[f"{pt}.Pm"]
    Pe = cols[f"{pt}.P_batt"] - np.gradient(cols[f"{pt}.E_mag"], t)
    use = (np.abs(Pm) > floor * np.max(np.abs(Pm))) & (Pm * Pe > 0)
    eta = np.where(Pm > 0, Pm / np.where(Pe == 0, 1.0, Pe), Pe / np.where(Pm == 0, 1.0, Pm))
    return n[use], T[use], eta[use]


def envelope(cols, pt="powertrain"):
    """(speed [rpm], largest motoring torque, largest generating torque [N m]) at each
    speed the dynamometer holds (the speeds of at least 10 samples; not those it
    passes between them)."""
    n, T = cols[f"{pt}.nm_rpm"], cols[f"{pt}.Tm"]
    speeds, counts = np.unique(np.round(n, 6), return_counts=True)
    speeds = speeds[counts >= 10]
    at = [np.abs(n - s) <= 1e-6 * max(abs(s), 1.0) for s in speeds]
    return speeds, np.array([np.max(T[a]) for a in at]), np.array([np.min(T[a]) for a in at])


def _motor_figures(t, cols) -> dict:
    n, T, eta = efficiency(t, cols)
    speeds, hi, lo = envelope(cols)
    k = int(np.argmax(eta)) if eta.size else None
    return dict(peak_motor_torque_Nm=float(np.max(hi)), peak_regen_torque_Nm=float(-np.min(lo)),
                peak_motor_power_kW=float(np.max(cols["powertrain.Pm"]) / 1e3),
                peak_drive_efficiency=float(eta[k]) if k is not None else None,
                peak_efficiency_at_rpm=float(n[k]) if k is not None else None,
                peak_efficiency_at_Nm=float(T[k]) if k is not None else None,
                map_points=int(eta.size))


@dataclass(frozen=True)
class ComponentRun:
    """A component on its own: the sections it reads and ``build(cfg, scenario) ->
    (assembly, roles, input table times [s], figures(t, columns) -> dict)``."""

    schemas: tuple
    build: Callable
    doc: str
    powertrain: bool = False   # reads the powertrain's sections too (those of powertrain.motor)


COMPONENT_RUNS = {
    "battery": ComponentRun((battery.SCHEMA, PROFILE), _battery_run, "the battery pack against a current profile"),
    "motor": ComponentRun((MAP,), _motor_run, "the powertrain on a dynamometer swept over speed and pedal: "
                          "its efficiency map and torque-speed envelope", powertrain=True),
}

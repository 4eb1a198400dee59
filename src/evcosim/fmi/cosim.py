"""Co-simulation of FMUs and native subsystems from a small connection file.

:func:`cosimulate` is a plain fixed-step master (Jacobi or Gauss-Seidel, input
extrapolation of order 0..2 limited by each unit's ``max_input_order``) over
units of the co-simulation protocol (:mod:`evcosim.coupling.weak.unit`):
:class:`evcosim.fmi.unit.FmuUnit` for FMUs and
:class:`evcosim.fmi.stepper.SubsystemUnit` for evcosim subsystems.

One macro step [T, T + H]:

* Jacobi: every unit gets its inputs extrapolated from its sources' outputs at
  the last ``k + 1`` communication points (k = 0: held at T) and steps;
* Gauss-Seidel: units step in ``sequence``; a unit whose source has already
  stepped gets that source's new value at T + H (k = 0) or the line between T and
  T + H (k >= 1); the others are extrapolated as in Jacobi;
* then, in feedthrough order, every unit gets its inputs at T + H and its
  outputs are read (the values recorded and exchanged at T + H).

The same pass in feedthrough order sets the consistent initial outputs at t0.
A feedthrough cycle (an algebraic loop) is refused: this master does not iterate.

Connection file (TOML)::

    connections = ["vehicle.omega_axle -> powertrain.omega_axle",
                   "powertrain.T_axle -> vehicle.T_axle", ...]

    [cosim]
    scheme = "gauss-seidel"       # or "jacobi"
    step_s = 0.01                 # macro step H
    t_end_s = 10.0
    t_start_s = 0.0               # optional
    order = 0                     # input extrapolation order (optional)
    sequence = ["vehicle", "powertrain", "driver"]   # optional (default: file order)
    output = "cosim.csv"          # optional; relative to this file
    scenario = "full-throttle"    # for native units (optional, default full-throttle)
    set = ["battery.soc0=0.7"]    # overrides of that scenario (optional)

    [units.powertrain]
    fmu = "powertrain.fmu"        # relative to this file
    start = { "solver.rtol" = 1e-8 }   # optional start values

    [units.vehicle]
    native = "vehicle"            # an evcosim subsystem of the scenario, by role

    [units.driver]
    native = "driver"
"""

from __future__ import annotations

import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, ModelError

SCHEMES = ("jacobi", "gauss-seidel")


@dataclass
class CosimResult:
    """Outputs of every unit at every communication point."""

    t: np.ndarray
    columns: dict            # "unit.output" -> (n_T,)
    units: dict              # "unit.output" -> unit
    scheme: str
    step: float
    wall_time_s: float = 0.0
    n_steps: int = 0
    info: dict = field(default_factory=dict)

    def __getitem__(self, key):
        return self.columns[key]


def _split(sig: str):
    if "." not in sig:
        raise ConfigError(f"signal {sig!r} must be written 'unit.signal'", key="connections")
    return tuple(sig.split(".", 1))


def _extrapolation(times, values, T, k):
    """Coefficients (n, k + 1) in powers of (t - T) of the polynomial through the
    last k + 1 points (times, values rows)."""
    k = min(k, len(times) - 1)
    if k <= 0:
        return values[-1][:, None]
    ts = np.asarray(times[-(k + 1):]) - T
    vs = np.asarray(values[-(k + 1):])
    V = np.vander(ts, k + 1, increasing=True)
    return np.linalg.solve(V, vs).T


def cosimulate(units, connections, *, step: float, t_end: float, t_start: float = 0.0,
               scheme: str = "jacobi", order: int = 0, sequence=None) -> CosimResult:
    """Run ``units`` (a list of protocol units with distinct ``name``) wired by
    ``connections`` ("unit.output", "unit.input") with macro step ``step``."""
    if scheme not in SCHEMES:
        raise ConfigError(f"unknown scheme {scheme!r}", key="cosim.scheme", allowed=", ".join(SCHEMES))
    if not step > 0 or not t_end > t_start:
        raise ConfigError(f"need step > 0 and t_end > t_start (step {step}, [{t_start}, {t_end}])",
                          key="cosim.step_s")
    by = {u.name: u for u in units}
    if len(by) != len(units):
        raise ModelError(f"unit names must be unique: {[u.name for u in units]}")
    src = {}                                    # (unit, input index) -> (unit, output index)
    for a, b in connections:
        (sa, so), (ta, ti) = _split(a), _split(b)
        for n in (sa, ta):
            if n not in by:
                raise ConfigError(f"connection {a} -> {b}: no unit {n!r}", key="connections",
                                  allowed=", ".join(by))
        if so not in by[sa].outputs:
            raise ConfigError(f"connection {a} -> {b}: {sa!r} has no output {so!r}", key="connections",
                              allowed=", ".join(by[sa].outputs))
        if ti not in by[ta].inputs:
            raise ConfigError(f"connection {a} -> {b}: {ta!r} has no input {ti!r}", key="connections",
                              allowed=", ".join(by[ta].inputs))
        if (ta, by[ta].inputs.index(ti)) in src:
            raise ConfigError(f"input {b} is connected twice", key="connections")
        src[(ta, by[ta].inputs.index(ti))] = (sa, by[sa].outputs.index(so))
    for u in units:
        for j, i in enumerate(u.inputs):
            if (u.name, j) not in src:
                raise ConfigError(f"input {u.name}.{i} is not connected", key="connections")
    # feedthrough order (sources of direct inputs first); a cycle is an algebraic loop
    deps = {u.name: {src[(u.name, u.inputs.index(i))][0] for i, _ in u.feedthrough} for u in units}
    order_ft, seen, stack = [], set(), []

    def visit(n):
        if n in seen:
            return
        if n in stack:
            raise ModelError("algebraic loop through direct feedthrough: "
                             + " -> ".join(stack[stack.index(n):] + [n])
                             + "; this master does not iterate")
        stack.append(n)
        for d in sorted(deps[n]):
            visit(d)
        stack.pop()
        seen.add(n)
        order_ft.append(n)

    for u in units:
        visit(u.name)
    seq = list(sequence) if sequence else [u.name for u in units]
    if sorted(seq) != sorted(by):
        raise ConfigError(f"sequence {seq} must name every unit once", key="cosim.sequence",
                          allowed=", ".join(by))
    wires = {u.name: [src[(u.name, j)] for j in range(len(u.inputs))] for u in units}
    k_of = {u.name: max(0, min(int(order), u.max_input_order)) for u in units}

    n = int(round((t_end - t_start) / step))
    if abs(t_start + n * step - t_end) > 1e-9 * max(1.0, abs(t_end)):
        n = int(np.ceil((t_end - t_start) / step))
    times = [t_start + i * step for i in range(n)] + [t_end]
    out = {u.name: np.zeros((n + 1, len(u.outputs))) for u in units}

    def current(name, row):
        return np.array([out[s][row, o] for s, o in wires[name]], dtype=float)

    def refresh(T, row):
        for name in order_ft:
            u = by[name]
            if u.inputs:
                u.set_inputs(T, current(name, row)[:, None])
            out[name][row] = u.get_outputs()

    t0w = time.perf_counter()
    for u in units:
        u.setup(t_start)
    for _ in range(len(units)):     # outputs of feedthrough-free units first, then the others
        refresh(t_start, 0)
    for m in range(n):
        T, H = times[m], times[m + 1] - times[m]
        done = set()
        for name in (seq if scheme == "gauss-seidel" else [u.name for u in units]):
            u = by[name]
            if u.inputs:
                k = k_of[name]
                rows = []
                for s, o in wires[name]:
                    if s in done:
                        a, b = out[s][m, o], out[s][m + 1, o]
                        rows.append([b] if k == 0 else [a, (b - a) / H] + [0.0] * (k - 1))
                    else:
                        hist = out[s][max(0, m - k):m + 1, o]
                        c = _extrapolation(times[max(0, m - k):m + 1], hist[:, None], T, k)[0]
                        rows.append(list(c) + [0.0] * (k + 1 - len(c)))
                u.set_inputs(T, np.array(rows, dtype=float))
            u.do_step(T, H)
            if scheme == "gauss-seidel":
                out[name][m + 1] = u.get_outputs()
                done.add(name)
        if scheme == "jacobi":
            for u in units:
                out[u.name][m + 1] = u.get_outputs()
        refresh(times[m + 1], m + 1)
    wall = time.perf_counter() - t0w
    cols, unit_of = {}, {}
    for u in units:
        for j, o in enumerate(u.outputs):
            cols[f"{u.name}.{o}"] = out[u.name][:, j]
            unit_of[f"{u.name}.{o}"] = u.units.get(o, "")
    return CosimResult(t=np.array(times), columns=cols, units=unit_of, scheme=scheme, step=step,
                       wall_time_s=wall, n_steps=n, info={"order": int(order), "sequence": seq})


def native_unit(role: str, scenario: str = "full-throttle", overrides=None, name=None, **solver):
    """An evcosim subsystem of ``scenario`` by role, as a protocol unit."""
    from .slave import subsystem_for
    from .stepper import SubsystemUnit
    from ..scenarios.loader import load_scenario
    sc = load_scenario(scenario, list(overrides or []))
    sub = subsystem_for(role, sc.raw, source=sc.source)
    return SubsystemUnit(sub, name=name or role, **solver)


def write_csv(res: CosimResult, path) -> Path:
    """Time and every output as CSV, the unit of each column in the header line."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(res.columns)
    header = ",".join(["t [s]"] + [f"{n} [{res.units[n]}]" if res.units[n] else n for n in names])
    data = np.column_stack([res.t] + [res.columns[n] for n in names])
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")
    return path


def load_connection_file(path):
    """Units, connections and settings from a connection file (see the module text)."""
    from ..scenarios.loader import key_lines
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"no connection file {str(path)!r}")
    text = path.read_text()
    src, lines = str(path), key_lines(text)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", source=src) from None

    def fail(msg, key, allowed=None):
        return ConfigError(msg, key=key, source=src, line=lines.get(key, lines.get(key.split(".")[0])),
                           allowed=allowed)

    cs = raw.get("cosim", {})
    known = {"scheme", "step_s", "t_end_s", "t_start_s", "order", "sequence", "output", "scenario", "set",
             "connections"}
    for k in cs:
        if k not in known:
            raise fail(f"unknown key {k!r}", f"cosim.{k}", ", ".join(sorted(known)))
    for k in raw:
        if k not in ("cosim", "units", "connections"):
            raise fail(f"unknown section or key {k!r}", k, "cosim, units, connections")
    for k in ("step_s", "t_end_s"):
        if k not in cs:
            raise fail("missing", f"cosim.{k}")
    conns = raw.get("connections", cs.get("connections", []))
    pairs = []
    for c in conns:
        if isinstance(c, str) and "->" in c:
            a, b = (s.strip() for s in c.split("->", 1))
        elif isinstance(c, (list, tuple)) and len(c) == 2:
            a, b = c
        else:
            raise fail(f"connection {c!r} must be 'unit.output -> unit.input'", "connections")
        pairs.append((a, b))
    scenario, overrides = cs.get("scenario", "full-throttle"), list(cs.get("set", []))
    specs = raw.get("units", {})
    if not specs:
        raise fail("no [units.NAME] tables", "units")
    units = []
    for name, spec in specs.items():
        key = f"units.{name}"
        if not isinstance(spec, dict) or ("fmu" in spec) == ("native" in spec):
            raise fail("give exactly one of fmu = PATH or native = ROLE", key)
        bad = set(spec) - {"fmu", "native", "start"}
        if bad:
            raise fail(f"unknown key(s) {sorted(bad)}", key, "fmu, native, start")
        if "fmu" in spec:
            from .unit import FmuUnit
            fp = Path(spec["fmu"])
            fp = fp if fp.is_absolute() else path.parent / fp
            if not fp.is_file():
                raise fail(f"no FMU file {str(fp)!r}", f"{key}.fmu")
            units.append(FmuUnit(fp, name=name, start_values=spec.get("start")))
        else:
            if spec.get("start"):
                raise fail("start values are for FMUs; set native parameters with cosim.set", key)
            units.append(native_unit(spec["native"], scenario, overrides, name=name))
    settings = dict(step=float(cs["step_s"]), t_end=float(cs["t_end_s"]),
                    t_start=float(cs.get("t_start_s", 0.0)), scheme=cs.get("scheme", "jacobi"),
                    order=int(cs.get("order", 0)), sequence=cs.get("sequence"))
    output = cs.get("output")
    if output is not None:
        output = Path(output) if Path(output).is_absolute() else path.parent / output
    return units, pairs, settings, output


def run_connection_file(path, output=None) -> tuple[CosimResult, Path | None]:
    """Load, run and (if an output is given here or in the file) write the CSV."""
    units, pairs, settings, out_file = load_connection_file(path)
    try:
        res = cosimulate(units, pairs, **settings)
    finally:
        for u in units:
            if hasattr(u, "close"):
                u.close()
    target = Path(output) if output else out_file
    if target is not None:
        write_csv(res, target)
    return res, target

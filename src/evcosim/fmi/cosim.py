"""Co-simulation of FMUs and native subsystems from a small connection file.

:func:`cosimulate` runs units of the co-simulation protocol
(:mod:`evcosim.coupling.weak.unit`) under the project's master
(:class:`evcosim.coupling.weak.master.Master`: Jacobi, Gauss-Seidel or iterated,
input extrapolation of order 0..2 limited by each unit's ``max_input_order``,
optionally an adaptive macro step) and returns every unit's outputs at every
communication point. FMUs enter as :class:`evcosim.fmi.unit.FmuUnit`, evcosim
subsystems as :class:`evcosim.coupling.weak.native.NativeUnit`
(:func:`native_unit`, by role from a scenario).

Connection file (TOML)::

    connections = ["vehicle.omega_axle -> powertrain.omega_axle",
                   "powertrain.T_axle -> vehicle.T_axle", ...]

    [cosim]
    scheme = "gauss-seidel"       # "jacobi", "gauss-seidel" or "iterated"
    step_s = 0.01                 # macro step H (the first one when adaptive)
    t_end_s = 10.0
    t_start_s = 0.0               # optional
    order = 0                     # input extrapolation order 0..2 (optional, default 0)
    sequence = ["driver", "vehicle", "powertrain"]   # Gauss-Seidel order (optional: automatic)
    adaptive = "off"              # optional: "richardson" or "defect" (units must roll back)
    rtol = 1e-4                   # optional: error weights of the adaptive step
    max_iterations = 20           # optional: iterated scheme
    iteration_tol = 1e-8          # optional: iterated scheme
    refresh_feedthrough = true    # optional (default true): after each macro step, set the
                                  # inputs of units with direct feedthrough to their sources'
                                  # new values and re-read their outputs, so the values at a
                                  # communication point are consistent; false keeps the
                                  # outputs of fmi2DoStep as they are (as plain FMI masters do)
    max_steps = 10000000          # optional: most macro steps x rate (a longer fixed-step run is refused)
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

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, ModelError
from ..textfile import parse_toml, read_text

#: keys of [cosim] handed to the master's options as they are
PASSED = {"adaptive": str, "rtol": float, "atol": float, "H_min": float, "H_max": float,
          "max_iterations": int, "iteration_tol": float, "on_nonconvergence": str, "algebraic_loop": str,
          "inner": str, "max_steps": int}


@dataclass
class CosimResult:
    """Outputs of every unit at every communication point."""

    t: np.ndarray
    columns: dict            # "unit.output" -> (n_T,)
    units: dict              # "unit.output" -> unit
    scheme: str
    step: float
    status: str = "success"  # "success" | "event" | "failed" (as the master reports)
    message: str = ""
    wall_time_s: float = 0.0
    n_steps: int = 0
    info: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "success"

    def __getitem__(self, key):
        return self.columns[key]


def cosimulate(units, connections, *, step: float, t_end: float, t_start: float = 0.0,
               scheme: str = "jacobi", order: int = 0, sequence=None, **options) -> CosimResult:
    """Run ``units`` (protocol units with distinct ``name``) wired by ``connections``
    ("unit.output", "unit.input") with macro step ``step`` under the project's
    master; ``options`` are further fields of
    :class:`~evcosim.coupling.weak.master.WeakOptions`."""
    from ..coupling.weak.master import Master, WeakOptions
    if not t_end > t_start:
        raise ConfigError(f"t_end_s = {t_end} must be after t_start_s = {t_start}", key="cosim.t_end_s")
    opts = WeakOptions(scheme=scheme, order=int(order), H=float(step),
                       gs_order=tuple(sequence) if sequence else None, **options)
    master = Master(units, list(connections), opts)
    res = master.run(float(t_start), float(t_end))
    cols, unit_of = {}, {}
    for u in units:
        v = np.asarray(res.outputs[u.name], float).reshape(len(res.t), -1)
        for j, o in enumerate(u.outputs):
            cols[f"{u.name}.{o}"] = v[:, j]
            unit_of[f"{u.name}.{o}"] = u.units.get(o, "")
    return CosimResult(t=np.asarray(res.t, float), columns=cols, units=unit_of, scheme=res.scheme, step=step,
                       status=res.status, message=res.message, wall_time_s=res.wall_time_s,
                       n_steps=int(res.stats["macro_steps"]),
                       info={"order": int(order), "sequence": list(master.order), "stats": res.stats,
                             "warnings": list(res.warnings)})


def native_unit(role: str, scenario="full-throttle", overrides=None, name=None, *,
                origin: str | tuple = "override", **settings):
    """An evcosim subsystem of ``scenario`` (a name, a TOML path or a loaded Scenario)
    by role as a native co-simulation unit, with the integrator settings of an
    exported FMU unless ``settings`` (method, rtol, atol, max_step) say otherwise.
    ``origin`` names the overrides in messages (see ``load_scenario``)."""
    from ..scenarios.loader import Scenario, load_scenario
    from .slave import engine, exported_for
    from . import ROLES
    if role not in ROLES:
        raise ConfigError(f"no native subsystem {role!r}", allowed=", ".join(ROLES))
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, overrides, origin=origin)
    return engine(exported_for(role, sc), name or role, **settings)


def write_csv(res: CosimResult, path) -> Path:
    """Time and every output as CSV, the unit of each column in the header line."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(res.columns)
    header = ",".join(["time_s [s]"] + [f"{n} [{res.units[n]}]" if res.units[n] else n for n in names])
    data = np.column_stack([res.t] + [res.columns[n] for n in names])
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")
    return path


#: master options (WeakOptions fields) under the connection file's own key names
FILE_KEY = {"H": "step_s", "gs_order": "sequence"}
#: numeric [cosim] keys checked against the range of a scenario's [coupling] key
#: (H_max against H_min_s's: any positive step)
SCHEMA_KEY = {"step_s": "macro_step_s", "order": "order", "rtol": "rtol", "atol": "atol", "H_min": "H_min_s",
              "H_max": "H_min_s", "max_iterations": "max_iterations", "iteration_tol": "iteration_tol"}


def _lines(path):
    from ..scenarios.loader import key_lines
    return key_lines(read_text(path))


def _line(lines: dict, key: str):
    """The line of ``key`` in a connection file, else that of its table."""
    return lines.get(key, lines.get(key.split(".")[0]))


def _place(exc: ConfigError, src: str, lines: dict) -> ConfigError:
    """A ConfigError without a place, named by the file's key and placed on its line."""
    key, detail = exc.key, exc.detail
    if key and key.startswith("coupling."):
        k = key.split(".", 1)[1]
        key = f"cosim.{FILE_KEY.get(k, k)}"
        if k in FILE_KEY and len(k) > 1:      # the message's own mention of the internal name
            detail = re.sub(rf"\b{k}\b", FILE_KEY[k], detail)
    line = _line(lines, key) if key else None
    return ConfigError(detail, key=key, source=src, line=line, allowed=exc.allowed)


def load_connection_file(path):
    """Units, connections and settings from a connection file (see the module text)."""
    from ..scenarios.loader import COUPLING, key_lines, load_scenario
    from . import ROLES
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"no connection file {str(path)!r}")
    src = str(path)
    text = read_text(path, src)
    lines = key_lines(text)
    raw = parse_toml(text, src)

    def fail(msg, key, allowed=None):
        return ConfigError(msg, key=key, source=src, line=_line(lines, key), allowed=allowed)

    def typed(value, kind, key, allowed):
        if not isinstance(value, kind) or (kind is list and not all(isinstance(v, str) for v in value)):
            raise fail(f"got {value!r}", key, allowed)
        return value

    cs = raw.get("cosim", {})
    if not isinstance(cs, dict):
        raise fail("must be a [cosim] table", "cosim")
    known = {"scheme", "step_s", "t_end_s", "t_start_s", "order", "sequence", "output", "scenario", "set",
             "connections", "refresh_feedthrough", *PASSED}
    for k in cs:
        if k not in known:
            raise fail(f"unknown key {k!r}", f"cosim.{k}", ", ".join(sorted(known)))
    for k in raw:
        if k not in ("cosim", "units", "connections"):
            raise fail(f"unknown section or key {k!r}", k, "cosim, units, connections")
    for k in ("step_s", "t_end_s"):
        if k not in cs:
            raise fail("missing", f"cosim.{k}")
    ckey = "connections" if "connections" in raw else "cosim.connections"
    conns = raw.get("connections", cs.get("connections", []))
    if not isinstance(conns, list):
        raise fail(f"got {conns!r}", ckey, "a list of 'unit.output -> unit.input' strings")
    pairs = []
    for c in conns:
        if isinstance(c, str) and "->" in c:
            a, b = (s.strip() for s in c.split("->", 1))
        elif isinstance(c, (list, tuple)) and len(c) == 2 and all(isinstance(x, str) for x in c):
            a, b = c
        else:
            raise fail(f"connection {c!r} must be 'unit.output -> unit.input'", ckey)
        pairs.append((a, b))
    scenario = typed(cs.get("scenario", "full-throttle"), str, "cosim.scenario",
                     "a built-in scenario name or a TOML file path")
    overrides = cs.get("set", [])
    overrides = typed([overrides] if isinstance(overrides, str) else overrides, list, "cosim.set",
                      "a list of 'section.key=value' strings")
    for k, kind, allowed in (("scheme", str, "a string"), ("sequence", list, "a list of unit names")):
        if k in cs:
            typed(cs[k], kind, f"cosim.{k}", allowed)
    output = cs.get("output")
    if output is not None:   # checked before any unit is loaded or run
        from ..results.writer import check_output_file
        if not isinstance(output, str) or not output:
            raise fail(f"got {output!r}", "cosim.output", "a CSV file path")
        output = Path(output) if Path(output).is_absolute() else path.parent / output
        check_output_file(output, key="cosim.output", source=src, line=lines.get("cosim.output"))
    specs = raw.get("units", {})
    if not isinstance(specs, dict):
        raise fail("must be [units.NAME] tables", "units")
    if not specs:
        raise fail("no [units.NAME] tables", "units")
    # the scenario of the native units, its overrides placed on this file's `set` line
    sc = None
    if any(isinstance(spec, dict) and "native" in spec for spec in specs.values()):
        try:
            sc = load_scenario(scenario, overrides, origin=(src, lines.get("cosim.set")))
        except ConfigError as exc:
            if exc.source:
                raise
            raise fail(exc.detail, "cosim.scenario", exc.allowed) from None
    units = []
    try:
        for name, spec in specs.items():
            key = f"units.{name}"
            if not isinstance(spec, dict) or ("fmu" in spec) == ("native" in spec):
                raise fail("give exactly one of fmu = PATH or native = ROLE", key)
            bad = set(spec) - {"fmu", "native", "start"}
            if bad:
                raise fail(f"unknown key(s) {sorted(bad)}", key, "fmu, native, start")
            if "fmu" in spec:
                from .unit import FmuUnit
                typed(spec["fmu"], str, f"{key}.fmu", "a path to an FMU file")
                typed(spec.get("start", {}), dict, f"{key}.start", "a table of variable = value")
                fp = Path(spec["fmu"])
                fp = fp if fp.is_absolute() else path.parent / fp
                if not fp.is_file():
                    raise fail(f"no FMU file {str(fp)!r}", f"{key}.fmu")
                try:
                    units.append(FmuUnit(fp, name=name, start_values=spec.get("start")))
                except ModelError as exc:
                    raise fail(f"{fp.name}: {exc}", f"{key}.fmu") from None
            else:
                if spec.get("start"):
                    raise fail("start values are for FMUs; set native parameters with cosim.set", key)
                if spec["native"] not in ROLES:
                    raise fail(f"got {spec['native']!r}", f"{key}.native", ", ".join(ROLES))
                try:
                    units.append(native_unit(spec["native"], sc, name=name))
                except ConfigError as exc:
                    if exc.source:
                        raise
                    raise _place(exc, src, lines) from None
    except BaseException:
        for u in units:
            if hasattr(u, "close"):
                u.close()
        raise

    def number(k, cast, default=None):
        if k not in cs:
            return default
        v = cs[k]
        ok = (isinstance(v, int) if cast is int else isinstance(v, (int, float)) and math.isfinite(v)) \
            and not isinstance(v, bool)
        if not ok:
            raise fail(f"got {v!r}", f"cosim.{k}", "a finite number" if cast is float else "an integer")
        if k in SCHEMA_KEY:     # the range of the scenario's [coupling] key of the same meaning
            COUPLING.by_key[SCHEMA_KEY[k]].check(v, key=f"cosim.{k}", source=src, line=_line(lines, f"cosim.{k}"))
        return cast(v)

    refresh = cs.get("refresh_feedthrough", True)
    if not isinstance(refresh, bool):
        raise fail(f"got {refresh!r}", "cosim.refresh_feedthrough", "true, false")
    settings = dict(step=number("step_s", float), t_end=number("t_end_s", float),
                    t_start=number("t_start_s", float, 0.0), scheme=cs.get("scheme", "jacobi"),
                    order=number("order", int, 0), sequence=cs.get("sequence"),
                    refresh_feedthrough=refresh, **{k: number(k, PASSED[k]) if PASSED[k] is not str else typed(cs[k], str, f"cosim.{k}", "a string")
                       for k in PASSED if k in cs})
    return units, pairs, settings, output


def run_connection_file(path, output=None) -> tuple[CosimResult, Path | None]:
    """Load, run and (if an output is given here or in the file) write the CSV."""
    if output is not None:
        from ..results.writer import check_output_file
        check_output_file(output, key="--out")
    units, pairs, settings, out_file = load_connection_file(path)
    try:
        try:
            res = cosimulate(units, pairs, **settings)
        except ConfigError as exc:
            if exc.source:
                raise
            raise _place(exc, str(path), _lines(path)) from None
        except ModelError as exc:
            raise ModelError(f"{path}: {exc}") from None
    finally:
        for u in units:
            if hasattr(u, "close"):
                u.close()
    target = Path(output) if output else out_file
    if target is not None:
        write_csv(res, target)
    return res, target

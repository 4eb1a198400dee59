"""Scenario files: TOML, one section per component, every key validated.

A scenario names a vehicle model and a driver and overrides any default parameter;
all other values come from the schemas (see ``evcosim.params``). Built-in scenarios
live next to this module as TOML files a user can copy (``evcosim show NAME``).
Command-line overrides ``--set section.key=value`` take TOML values
(``--set battery.soc0=0.7``, ``--set controller.pedal_law='"source"'`` or simply
``--set controller.pedal_law=source``).

Errors name the key, the file and the line (found by scanning the file's
``[section]`` headers and ``key =`` lines; tomllib keeps no positions).
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..coupling.registry import COUPLINGS
from ..errors import ConfigError
from ..params import Param, Schema
from ..textfile import parse_toml, read_text

HERE = Path(__file__).resolve().parent


def solver_names() -> tuple[str, ...]:
    """The integrator registry's names (imported only when a value is checked)."""
    from ..solvers.registry import SOLVERS
    return tuple(SOLVERS)


def _component_runs():
    """The component-run registry (:data:`evcosim.scenarios.component_runs.COMPONENT_RUNS`)."""
    from .component_runs import COMPONENT_RUNS
    return COMPONENT_RUNS


def _drivers():
    """The driver registry (:data:`evcosim.scenarios.build.DRIVERS`), read when checked."""
    from .build import DRIVERS
    return DRIVERS


def _solver_or_empty() -> tuple[str, ...]:
    return ("",) + solver_names()


SCENARIO = Schema("scenario", [
    # the name becomes the output folder's name: a plain file name, never a path
    Param("name", "unnamed", "-", "scenario name (reports, the output folder out/<name>)", kind="str",
          pattern=r"[\w\-][\w.\-]*", pattern_doc="a plain file name: letters, digits, '_', '-' and '.', "
          "not starting with '.' (no '/', no '..')"),
    Param("description", "", "-", "one line on what it shows", kind="str"),
    Param("component", "", "-", "run one powertrain component on its own against an input history "
          "(empty: a vehicle run)", kind="str", choices=lambda: ("",) + tuple(_component_runs())),
    Param("vehicle_model", "longitudinal", "-", "vehicle subsystem", kind="str",
          choices=("longitudinal", "bench", "car3d")),
    Param("driver", "pedals", "-", "driver subsystem", kind="str", choices=lambda: tuple(_drivers())),
    Param("coupling", "tight", "-", "coupling method: one integrator (tight) or co-simulation of "
          "the powertrain and vehicle units (weak, see [coupling])", kind="str", choices=tuple(COUPLINGS)),
    Param("t_end_s", 0.0, "s", "end time; 0 means the cycle's duration (driver = cycle)", lo=0.0),
    Param("output_step_s", 0.01, "s", "spacing of the output time series", lo=0.0, lo_open=True),
], doc="what to simulate")

SOLVER = Schema("solver", [
    Param("method", "cvode-bdf", "-", "integrator (see `evcosim list`)", kind="str", choices=solver_names),
    Param("rtol", 1e-6, "-", "relative tolerance", lo=1e-14, hi=0.1),
    Param("atol", 1.0, "-", "multiplier of the per-state absolute tolerance scales", lo=0.0, lo_open=True),
    Param("h_s", 0.0, "s", "fixed step of fixed-step methods (0: method default)", lo=0.0),
    Param("max_step_s", 0.0, "s", "largest step (0: the shortest interval of the driver's time table)", lo=0.0),
    Param("first_step_s", 0.0, "s", "first step (0: method's choice)", lo=0.0),
    Param("max_steps", 10_000_000, "-", "most steps before the run is declared failed", kind="int", lo=1),
], doc="integrator settings")

COUPLING = Schema("coupling", [
    Param("scheme", "gauss-seidel", "-", "master algorithm", kind="str",
          choices=("jacobi", "gauss-seidel", "iterated")),
    Param("order", 2, "-", "input extrapolation / interpolation order k (error O(H^(k+1)))", kind="int",
          lo=0, hi=2),
    Param("macro_step_s", 0.01, "s", "macro (communication) step H; the first step when adaptive",
          lo=0.0, lo_open=True),
    Param("adaptive", "off", "-", "adaptive macro step: Richardson with rollback, or the extrapolation "
          "defect", kind="str", choices=("off", "richardson", "defect")),
    Param("rtol", 1e-4, "-", "relative tolerance of the adaptive step's error estimate", lo=1e-12, hi=1.0),
    Param("atol", 1.0, "-", "multiplier of the absolute scales of the exchanged signals "
          "(1 N m, 0.01 rad/s, 0.001 m/s)", lo=0.0, lo_open=True),
    Param("H_min_s", 1e-6, "s", "smallest adaptive macro step", lo=0.0, lo_open=True),
    Param("H_max_s", 0.0, "s", "largest adaptive macro step (0: unbounded)", lo=0.0),
    Param("gs_order", "powertrain-first", "-", "Gauss-Seidel sequence (auto: feedthrough order, which "
          "puts the vehicle first; powertrain-first interpolates the fast torques and is more accurate)",
          kind="str", choices=("auto", "powertrain-first", "vehicle-first")),
    Param("inner", "jacobi", "-", "sweep inside an iterated step", kind="str",
          choices=("jacobi", "gauss-seidel")),
    Param("max_iterations", 20, "-", "most repetitions of an iterated macro step", kind="int", lo=1),
    Param("max_steps", 10_000_000, "-", "most communication steps of the fastest unit (macro steps, rejected "
          "ones included, x its rate): a fixed-step run needing more is refused before it starts, an adaptive "
          "one stops there as failed with its partial results", kind="int", lo=1),
    Param("iteration_tol", 1e-6, "-", "relative change of the coupling values that ends the iteration",
          lo=1e-14, hi=1.0),
    Param("nepce", False, "-", "energy-conserving correction of the axle torque (NEPCE)", kind="bool"),
    Param("restart", "jump", "-", "restart a carried-on integrator where its inputs jump, always, or never",
          kind="str", choices=("jump", "always", "never")),
    Param("powertrain_method", "", "-", "integrator of the powertrain unit (empty: [solver] method)",
          kind="str", choices=_solver_or_empty),
    Param("vehicle_method", "", "-", "integrator of the vehicle unit (empty: [solver] method)", kind="str",
          choices=_solver_or_empty),
    Param("powertrain_rate", 1, "-", "communication steps of the powertrain unit per macro step "
          "(multirate)", kind="int", lo=1),
    Param("vehicle_rate", 1, "-", "communication steps of the vehicle unit per macro step", kind="int", lo=1),
    Param("parallel", False, "-", "step the units of a Jacobi step in parallel threads", kind="bool"),
    Param("compiled", True, "-", "run a fixed-step master loop over CVODE units as compiled code "
          "(false: the Python loop, same results)", kind="bool"),
    Param("breakpoints", True, "-", "communication points on the knots of the driver's time table, "
          "extrapolation restarted there", kind="bool"),
], doc="weak coupling (co-simulation) settings, used when scenario.coupling = 'weak'")

OUTPUT = Schema("output", [
    Param("format", "parquet", "-", "time-series file format", kind="str", choices=("parquet", "csv")),
    Param("plots", False, "-", "write the figure set after the run", kind="bool"),
], doc="what a run writes")


@dataclass
class Scenario:
    """A parsed scenario: raw sections (validated later against the schemas), where
    it came from, the line of every key in its file, and where each override came
    from (``override_keys``: dotted key -> (source, line), e.g.
    ``("--set battery.soc0=2", None)`` or the connection file and line of its ``set``)."""

    raw: dict
    source: str
    lines: dict = field(default_factory=dict)
    overrides: list = field(default_factory=list)
    override_keys: dict = field(default_factory=dict)
    text: str = ""

    def locate(self, key: str, row: int | None = None) -> tuple[str, int | None]:
        """(source, line) where ``key`` (or its section) was set; ``row`` (0-based) of a
        table-valued key gives the line of that row when the table spans lines."""
        if key in self.override_keys:
            return self.override_keys[key]
        if key not in self.lines:
            for k, where in self.override_keys.items():   # a section only an override names
                if k.startswith(key + "."):
                    return where
        line = self.lines.get(key)
        if line is not None and row is not None:
            line = row_line(self.text, line, row) or line
        return self.source, line if line is not None else self.lines.get(key.split(".")[0])

    def section(self, name: str) -> dict:
        return dict(self.raw.get(name, {}))

    @property
    def name(self) -> str:
        return self.raw.get("scenario", {}).get("name", Path(self.source).stem)


def built_in_names() -> list[str]:
    return sorted(p.stem for p in HERE.glob("*.toml"))


def built_in_path(name: str) -> Path:
    return HERE / f"{name}.toml"


def key_lines(text: str) -> dict:
    """Map "section.key" (and "section") to 1-based line numbers in a TOML text."""
    out, section = {}, ""
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        m = re.match(r"^\[\s*([A-Za-z0-9_.\-]+)\s*\]", s)
        if m:
            section = m.group(1)
            out.setdefault(section, n)
            continue
        m = re.match(r"^([A-Za-z0-9_\-]+)\s*=", s)
        if m:
            out.setdefault(f"{section}.{m.group(1)}" if section else m.group(1), n)
    return out


def row_line(text: str, key_line: int, row: int) -> int | None:
    """1-based line where row ``row`` (0-based) of the array of arrays assigned on line
    ``key_line`` starts, or None when it cannot be found (strings and comments are
    skipped; the rows are the arrays at nesting depth 2)."""
    lines = text.splitlines()
    if not 0 < key_line <= len(lines):
        return None
    first = lines[key_line - 1]
    depth, n, quote = 0, -1, ""
    for ln in range(key_line - 1, len(lines)):
        s = lines[ln] if ln != key_line - 1 else first[first.index("=") + 1:] if "=" in first else ""
        i = 0
        while i < len(s):
            c = s[i]
            if quote:
                if c == "\\" and quote == '"':
                    i += 1
                elif c == quote:
                    quote = ""
            elif c in "\"'":
                quote = c
            elif c == "#":
                break
            elif c == "[":
                depth += 1
                if depth == 2:
                    n += 1
                    if n == row:
                        return ln + 1
            elif c == "]":
                depth -= 1
                if depth <= 0:
                    return None
            i += 1
    return None


def override_list(overrides) -> list[str]:
    """Overrides as a list of ``section.key=value`` strings (one string is one override)."""
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    out = list(overrides)
    for o in out:
        if not isinstance(o, str):
            raise ConfigError(f"override {o!r} is not a string", allowed="'section.key=value' strings")
    return out


def load_scenario(name_or_path: str, overrides: list[str] | str | None = None, *,
                  origin: str | tuple = "override") -> Scenario:
    """A built-in scenario by name or a TOML file by path, with overrides applied.

    ``origin`` says in messages where the overrides came from: a form (``"--set"``,
    ``"override"``) that is followed by the override itself, or (source, line)."""
    if not isinstance(name_or_path, (str, Path)):
        raise ConfigError(f"a scenario is a built-in name or a TOML file path, got {name_or_path!r}",
                          allowed=", ".join(built_in_names()) + " or a TOML file path")
    name_or_path = str(name_or_path)
    path = built_in_path(name_or_path) if name_or_path in built_in_names() else Path(name_or_path)
    if not path.is_file():
        raise ConfigError(f"no built-in scenario and no file named {name_or_path!r}",
                          allowed=", ".join(built_in_names()) + " or a TOML file path")
    src = str(path) if path.parent != HERE else f"{path.name} (built-in)"
    text = read_text(path, src)
    raw = parse_toml(text, src)
    lines = key_lines(text)
    for k, v in raw.items():
        if not isinstance(v, dict):
            raise ConfigError("top-level keys must be in a [section]", key=k, source=src, line=lines.get(k))
    sc = Scenario(raw=raw, source=src, lines=lines, text=text)
    for item in override_list(overrides):
        apply_override(sc, item, origin)
    return sc


def parse_value(text: str):
    """A TOML value, or the bare text as a string when it is not one."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(sc: Scenario, item: str, origin: str | tuple = "override") -> None:
    """Apply one ``section.key=value`` override (validated with the rest); messages
    about it name ``origin`` (see :func:`load_scenario`)."""
    where = (f"{origin} {item}", None) if isinstance(origin, str) else tuple(origin)
    if not isinstance(item, str) or "=" not in item or "." not in item.split("=", 1)[0]:
        raise ConfigError(f"override {item!r} is not of the form section.key=value", source=where[0],
                          line=where[1], allowed="section.key=value")
    key, value = item.split("=", 1)
    section, k = key.strip().split(".", 1)
    if not section or not k:
        raise ConfigError(f"override {item!r} is not of the form section.key=value", source=where[0],
                          line=where[1], allowed="section.key=value")
    sec = sc.raw.setdefault(section, {})
    if not isinstance(sec, dict):
        raise ConfigError(f"override {item!r}: {section!r} is not a section", source=where[0], line=where[1])
    sec[k] = parse_value(value.strip())
    sc.overrides.append(item)
    sc.override_keys[f"{section}.{k}"] = where

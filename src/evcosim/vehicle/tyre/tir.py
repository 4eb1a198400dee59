"""TYDEX ``.tir`` property files: a Magic Formula tyre read into frozen SI data.

A ``.tir`` file is a list of ``[SECTION]`` headers and ``KEY = VALUE`` lines; a
value is a number (``1.5``, ``-3.7604e-005``, Fortran ``1.0D+03``) or a quoted
string (``'meter'`` or ``"meter"``); ``$`` and ``!`` start a comment that runs to
the end of the line (outside quotes). A section may hold a table instead: a
``{name name ...}`` header line followed by rows of numbers (``[SHAPE]``).

The rule for what is read:

* **Sections the model reads** (:data:`SECTIONS`: units, model, dimensions,
  operating conditions, inertia, vertical, loaded radius, the ranges, scaling and
  the coefficient sections) must contain only keys it knows; a misspelt
  coefficient is refused rather than left at its default. A few TYDEX keys that
  would change the forces but are not modelled (for example ``LMUV``, the speed
  dependence of friction) are accepted only at their neutral value.
* **Other sections** (``[MDI_HEADER]``, ``[SHAPE]``, ``[STRUCTURAL]``,
  ``[TURNSLIP_COEFFICIENTS]``, ...) are kept as their raw lines in
  :attr:`TyreData.unread_sections`, not interpreted.
* A key given twice, a section given twice, a value of the wrong type (a string
  for a coefficient, a number for a unit name, a non-integer ``FITTYP``), NaN or
  infinity, a line that is not ``KEY = VALUE``, text that is not UTF-8 and a missing
  required key are refused with one :class:`~evcosim.errors.ConfigError` naming
  the file, the line and the key.

Units: every dimensioned key (lengths, loads, stiffnesses, pressures, speeds,
masses, inertias, range angles) is converted to SI from the ``[UNITS]`` section
(:data:`UNITS`). Magic Formula coefficients are dimensionless by definition
(angles in radians), as in every MF-Tyre implementation, and are not converted.

Coefficient blocks: the combined-slip (``RBX1 .. RVY6``), rolling-resistance
(``QSY*``) and overturning (``QSX*``) blocks may be absent as a whole; the block is
then listed in :attr:`TyreData.missing_blocks` and :func:`borrow_blocks` copies it
from another, complete set (they are dimensionless, so a similar passenger tyre's
coefficients are a reasonable stand-in). The model refuses a tyre with a missing
block rather than running without it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from ...errors import ConfigError
from ...textfile import read_text

# ---------------------------------------------------------------- units (to SI)
_DEG = math.pi / 180.0
UNITS: dict[str, dict[str, float]] = {
    "LENGTH": {"meter": 1.0, "metre": 1.0, "m": 1.0, "millimeter": 1e-3, "millimetre": 1e-3, "mm": 1e-3,
               "centimeter": 1e-2, "centimetre": 1e-2, "cm": 1e-2, "kilometer": 1e3, "km": 1e3,
               "inch": 0.0254, "in": 0.0254, "foot": 0.3048, "feet": 0.3048, "ft": 0.3048},
    "FORCE": {"newton": 1.0, "n": 1.0, "kilonewton": 1e3, "kn": 1e3, "pound_force": 4.4482216152605,
              "lbf": 4.4482216152605, "kilogram_force": 9.80665, "kgf": 9.80665},
    "ANGLE": {"radian": 1.0, "rad": 1.0, "degree": _DEG, "deg": _DEG},
    "MASS": {"kg": 1.0, "kilogram": 1.0, "gram": 1e-3, "g": 1e-3, "tonne": 1e3,
             "pound_mass": 0.45359237, "lbm": 0.45359237},
    "TIME": {"second": 1.0, "sec": 1.0, "s": 1.0, "millisecond": 1e-3, "ms": 1e-3,
             "minute": 60.0, "min": 60.0, "hour": 3600.0, "h": 3600.0},
    "PRESSURE": {"pascal": 1.0, "pa": 1.0, "kilopascal": 1e3, "kpa": 1e3, "megapascal": 1e6, "mpa": 1e6,
                 "bar": 1e5, "psi": 6894.757293168361},
}
"""[UNITS] key -> unit name (lower case; a plural ``s`` is allowed) -> SI factor.
Without a PRESSURE entry, pressures are in FORCE per LENGTH squared."""

# dimension of a key: exponents of (LENGTH, FORCE, ANGLE, MASS, TIME, PRESSURE)
_L, _F, _A, _M, _T, _P = "LENGTH", "FORCE", "ANGLE", "MASS", "TIME", "PRESSURE"
DIMENSIONS = {
    "": {}, "m": {_L: 1}, "N": {_F: 1}, "rad": {_A: 1}, "kg": {_M: 1}, "Pa": {_P: 1},
    "N/m": {_F: 1, _L: -1}, "N s/m": {_F: 1, _T: 1, _L: -1}, "m/s": {_L: 1, _T: -1},
    "m/s2": {_L: 1, _T: -2}, "kg m2": {_M: 1, _L: 2}, "N m/rad": {_F: 1, _L: 1, _A: -1},
}


@dataclass(frozen=True)
class Key:
    """A known key: ``unit`` its SI unit (a :data:`DIMENSIONS` name; ``""`` for a
    dimensionless coefficient), ``kind`` ``"num"``, ``"int"`` or ``"str"``,
    ``required`` whether the file must give it, ``neutral`` the only value accepted
    for a key that is read but not modelled (None: any value)."""

    unit: str = ""
    kind: str = "num"
    required: bool = False
    neutral: float | None = None


def _keys(names: str, **kw) -> dict[str, Key]:
    return {n: Key(**kw) for n in names.split()}


def _series(prefix: str, numbers) -> str:
    return " ".join(f"{prefix}{i}" for i in numbers)


SCALING_USED = ("LFZO LCX LMUX LEX LKX LHX LVX LCY LMUY LEY LKY LKYC LKZC LHY LVY LTR LRES LXAL "
                "LYKA LVYKA LS LSGKP LSGAL LMX LVMX LMY LGAX LGAY LGAZ")

SECTIONS: dict[str, dict[str, Key]] = {
    "UNITS": _keys("LENGTH FORCE ANGLE MASS TIME PRESSURE", kind="str"),
    "MODEL": {**_keys("PROPERTY_FILE_FORMAT TYRESIDE MESSAGES CONTACT_MODEL", kind="str"),
              **_keys("FITTYP USE_MODE N_TIRE_STATES USER_SUB_ID", kind="int"),
              **_keys("VXLOW LONGVL", unit="m/s"),
              **_keys("HMAX_LOCAL TIME_SWITCH_INTEG MFSAFE1 MFSAFE2 MFSAFE3", unit="")},
    "DIMENSION": {"UNLOADED_RADIUS": Key("m", required=True), **_keys("WIDTH RIM_RADIUS RIM_WIDTH", unit="m"),
                  **_keys("ASPECT_RATIO")},
    "OPERATING_CONDITIONS": _keys("INFLPRES NOMPRES", unit="Pa"),
    "INERTIA": {**_keys("MASS BELT_MASS", unit="kg"), **_keys("IXX IYY BELT_IXX BELT_IYY", unit="kg m2"),
                "GRAVITY": Key("m/s2")},
    "VERTICAL": {"FNOMIN": Key("N", required=True), "VERTICAL_STIFFNESS": Key("N/m"),
                 "VERTICAL_DAMPING": Key("N s/m"), "BOTTOM_OFFST": Key("m"), "BOTTOM_STIFF": Key("N/m"),
                 **_keys("MC_CONTOUR_A MC_CONTOUR_B BREFF DREFF FREFF Q_RE0 Q_V1 Q_V2 Q_FZ1 Q_FZ2 Q_FZ3 "
                         "Q_FCX Q_FCY Q_FCY2 Q_CAM Q_CAM1 Q_CAM2 Q_CAM3 Q_FYS1 Q_FYS2 Q_FYS3 PFZ1")},
    "LOADED_RADIUS_COEFFICIENTS": _keys("Q_RE0 QV1 QV2 QFCX QFCY QFCG QFZ1 QFZ2 QFZ3 PFZ1"),
    "INFLATION_PRESSURE_RANGE": _keys("PRESMIN PRESMAX", unit="Pa"),
    "VERTICAL_FORCE_RANGE": _keys("FZMIN FZMAX", unit="N"),
    "LONG_SLIP_RANGE": _keys("KPUMIN KPUMAX"),
    "SLIP_ANGLE_RANGE": _keys("ALPMIN ALPMAX", unit="rad"),
    "INCLINATION_ANGLE_RANGE": _keys("CAMMIN CAMMAX", unit="rad"),
    "SCALING_COEFFICIENTS": {**_keys(SCALING_USED), "LCZ": Key(),
                             # speed dependence of friction, gyroscopic and parking torque,
                             # camber in Fx: not modelled
                             "LMUV": Key(neutral=0.0), **_keys("LGYR LMP LKXC", neutral=1.0)},
    "LONGITUDINAL_COEFFICIENTS": _keys(
        "PCX1 PDX1 PKX1", required=True) | _keys(
        "PDX2 PDX3 PEX1 PEX2 PEX3 PEX4 PKX2 PKX3 PHX1 PHX2 PVX1 PVX2 PPX1 PPX2 PPX3 PPX4 "
        "RBX1 RBX2 RBX3 RCX1 REX1 REX2 RHX1 PTX1 PTX2 PTX3"),
    "LATERAL_COEFFICIENTS": _keys(
        "PCY1 PDY1 PKY1 PKY2", required=True) | _keys(
        "PDY2 PDY3 PEY1 PEY2 PEY3 PEY4 PEY5 PKY3 PKY4 PKY5 PKY6 PKY7 PHY1 PHY2 PHY3 "
        "PVY1 PVY2 PVY3 PVY4 PPY1 PPY2 PPY3 PPY4 PPY5 RBY1 RBY2 RBY3 RBY4 RCY1 REY1 REY2 RHY1 RHY2 "
        "RVY1 RVY2 RVY3 RVY4 RVY5 RVY6 PTY1 PTY2"),
    "ALIGNING_COEFFICIENTS": _keys(
        "QBZ1 QCZ1 QDZ1", required=True) | _keys(
        "QBZ2 QBZ3 QBZ4 QBZ5 QBZ6 QBZ9 QBZ10 QDZ2 QDZ3 QDZ4 QDZ6 QDZ7 QDZ8 QDZ9 QDZ10 QDZ11 "
        "QEZ1 QEZ2 QEZ3 QEZ4 QEZ5 QHZ1 QHZ2 QHZ3 QHZ4 SSZ1 SSZ2 SSZ3 SSZ4 PPZ1 PPZ2 QTZ1 MBELT"),
    "OVERTURNING_COEFFICIENTS": _keys(_series("QSX", range(1, 15)) + " PPMX1"),
    "ROLLING_COEFFICIENTS": _keys(_series("QSY", range(1, 9))),
}
"""Section -> key -> :class:`Key`: every section the model reads and every key it
accepts there."""

# defaults of the coefficients a file may leave out (anything not listed: 0)
DEFAULTS = {**{n: 1.0 for n in SCALING_USED.split()}, "PKY4": 2.0, "VXLOW": 1.0, "LONGVL": 16.7,
            "RCX1": 1.0, "RCY1": 1.0, "QSY7": 1.0}

BLOCKS: dict[str, tuple[str, ...]] = {
    "combined_slip": tuple(("RBX1 RBX2 RBX3 RCX1 REX1 REX2 RHX1 RBY1 RBY2 RBY3 RBY4 RCY1 REY1 REY2 "
                            "RHY1 RHY2 RVY1 RVY2 RVY3 RVY4 RVY5 RVY6").split()),
    "rolling_resistance": tuple(_series("QSY", range(1, 9)).split()),
    "overturning": tuple((_series("QSX", range(1, 15)) + " PPMX1").split()),
}
"""Coefficient blocks a file may omit as a whole (then see :func:`borrow_blocks`)."""
BLOCK_REQUIRED = {"combined_slip": ("RBX1", "RBX2", "RBY1", "RBY2"), "rolling_resistance": ("QSY1",),
                  "overturning": ()}

VERSIONS = {"FITTYP": {6: 52, 21: 52, 52: 52, 61: 61},
            "PROPERTY_FILE_FORMAT": {"PAC2002": 52, "MF_05": 52, "MF_52": 52, "MF_61": 61}}
"""How a file names its Magic Formula version: [MODEL] key -> value -> version
(52: MF 5.2 / PAC2002 equations, 61: MF 6.1)."""

SIDES = {"LEFT": "left", "RIGHT": "right", "SYMMETRIC": "left", "UNKNOWN": "left"}
"""[MODEL] TYRESIDE -> the side the coefficients describe (TYDEX: a symmetric or
unknown side is taken as measured on the left)."""


@dataclass(frozen=True)
class TyreData:
    """A tyre property file as read: SI values, frozen.

    Attributes
    ----------
    source : the file (or name) the data came from
    version : 52 (MF 5.2 / PAC2002) or 61 (MF 6.1)
    side : ``"left"`` or ``"right"``: the side the coefficients describe
    values : key -> value [SI] of every numeric key read (units converted)
    units : [UNITS] key -> unit name as given
    strings : key -> text of the other string-valued keys
    lines : key -> line number in ``source``
    missing_blocks : coefficient blocks (:data:`BLOCKS`) the file does not give
    borrowed : block -> source of the data set it was copied from
    unread_sections : section -> raw lines of the sections not interpreted
    comments : the text of the comment lines (``!`` and ``$``), in order
    """

    source: str
    version: int
    side: str
    values: Mapping[str, float]
    units: Mapping[str, str] = field(default_factory=dict)
    strings: Mapping[str, str] = field(default_factory=dict)
    lines: Mapping[str, int] = field(default_factory=dict)
    missing_blocks: frozenset = frozenset()
    borrowed: Mapping[str, str] = field(default_factory=dict)
    unread_sections: Mapping[str, tuple] = field(default_factory=dict)
    comments: tuple = ()

    def value(self, key: str) -> float:
        """The value of ``key`` [SI], or its Magic Formula default (0 unless
        :data:`DEFAULTS` says otherwise)."""
        return float(self.values.get(key, DEFAULTS.get(key, 0.0)))

    @property
    def unloaded_radius_m(self) -> float:
        """UNLOADED_RADIUS R0 [m]."""
        return self.values["UNLOADED_RADIUS"]

    @property
    def nominal_load_N(self) -> float:
        """FNOMIN [N] (before the LFZO scaling)."""
        return self.values["FNOMIN"]

    @property
    def scaled_nominal_load_N(self) -> float:
        """Fz0' = LFZO FNOMIN [N], the load the MF's dfz is taken from."""
        return self.value("LFZO") * self.values["FNOMIN"]


_SECTION = re.compile(r"^\[([A-Za-z0-9_]+)\]$")
_ASSIGN = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)\s*=\s*(.*)$")
_FORTRAN_EXP = re.compile(r"(?<=[0-9.])[dD](?=[+-]?[0-9])")


def _strip_comment(line: str) -> tuple[str, str | None]:
    """(text before a ``$`` or ``!`` outside quotes, the comment or None)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch in "$!":
            return line[:i].strip(), line[i + 1:].strip()
    return line.strip(), None


def _value(text: str, key: str, source: str, line: int):
    """A quoted string or a finite number (int when written without a point or
    exponent)."""
    if not text:
        raise ConfigError("no value after '='", key=key, source=source, line=line,
                          allowed="a number or a quoted string")
    if text[0] in "'\"":
        q = text[0]
        if len(text) < 2 or not text.endswith(q) or q in text[1:-1]:
            raise ConfigError(f"unterminated or malformed string {text!r}", key=key, source=source, line=line,
                              allowed="a number or one quoted string")
        return text[1:-1]
    t = _FORTRAN_EXP.sub("e", text)
    try:
        number = int(t) if re.fullmatch(r"[+-]?\d+", t) else float(t)
    except ValueError:
        raise ConfigError(f"got {text!r}", key=key, source=source, line=line,
                          allowed="a number or a quoted string") from None
    if not math.isfinite(number):
        raise ConfigError(f"{text!r} is not a finite number", key=key, source=source, line=line,
                          allowed="a finite number")
    return number


def parse_tir(text: str, source: str) -> tuple[dict, dict, list[str]]:
    """The syntax of a ``.tir`` text: (section -> {key: (value, line)}, section ->
    [(line, raw text)] of every line of the section, comment texts). Sections with a
    ``{...}`` table header keep their rows as raw lines."""
    sections: dict[str, dict] = {}
    raw: dict[str, list] = {}
    header_line: dict[str, int] = {}
    table_rows: dict[str, int] = {}
    comments: list[str] = []
    current = None
    table = False
    for n, line in enumerate(text.splitlines(), start=1):
        body, comment = _strip_comment(line)
        if comment is not None and comment:
            comments.append(comment)
        if not body:
            continue
        m = _SECTION.match(body)
        if m:
            name = m.group(1).upper()
            if name in sections:
                raise ConfigError(f"section [{name}] given twice (first on line {header_line[name]})",
                                  key=f"[{name}]", source=source, line=n, allowed="each section once")
            sections[name], raw[name], header_line[name] = {}, [], n
            current, table = name, False
            continue
        if current is None:
            raise ConfigError(f"{body!r} before the first [SECTION] header", source=source, line=n,
                              allowed="[SECTION] headers, KEY = VALUE lines, $ or ! comments")
        raw[current].append((n, body))
        if body.startswith("{") and body.endswith("}"):
            table = True
            continue
        m = _ASSIGN.match(body)
        if m:
            key = m.group(1).upper()
            if key in sections[current]:
                raise ConfigError(f"given twice in [{current}] (first on line {sections[current][key][1]})",
                                  key=key, source=source, line=n, allowed="each key once")
            sections[current][key] = (_value(m.group(2).strip(), key, source, n), n)
        elif table:
            table_rows.setdefault(current, n)
        else:
            raise ConfigError(f"not a KEY = VALUE line: {body!r}", key=f"[{current}]", source=source, line=n,
                              allowed="KEY = VALUE, a [SECTION] header, a {table} header and its rows")
    sections["__header_lines__"] = header_line
    sections["__table_rows__"] = table_rows
    return sections, raw, comments


def _factor(unit: str, units: Mapping[str, float]) -> float:
    f = 1.0
    for quantity, exponent in DIMENSIONS[unit].items():
        if quantity == _P and _P not in units:
            f *= (units[_F] / units[_L] ** 2) ** exponent
        else:
            f *= units[quantity] ** exponent
    return f


def _unit_factors(given: dict, source: str, lines: dict) -> dict[str, float]:
    out = {}
    for quantity in ("LENGTH", "FORCE", "ANGLE", "MASS", "TIME", "PRESSURE"):
        if quantity not in given:
            if quantity != "PRESSURE":
                out[quantity] = 1.0    # TYDEX default: SI
            continue
        name = given[quantity].strip().lower()
        table = UNITS[quantity]
        f = table.get(name, table.get(name[:-1]) if name.endswith("s") else None)
        if f is None:
            raise ConfigError(f"unknown unit {given[quantity]!r}", key=f"UNITS.{quantity}", source=source,
                              line=lines.get(quantity), allowed=", ".join(table))
        out[quantity] = f
    return out


def _version(model: dict, source: str) -> int:
    for key, table in VERSIONS.items():
        if key in model:
            value, line = model[key]
            v = table.get(value.upper() if isinstance(value, str) else value)
            if v is None:
                raise ConfigError(f"got {value!r}: no Magic Formula equations for it", key=f"MODEL.{key}",
                                  source=source, line=line, allowed=", ".join(map(str, table)))
            return v
    raise ConfigError("the file does not say which Magic Formula it is", key="MODEL.FITTYP", source=source,
                      line=None, allowed="FITTYP = 61 (MF 6.1) or 52, or PROPERTY_FILE_FORMAT = 'PAC2002'")


def read_tir(path, source: str | None = None) -> TyreData:
    """Read the ``.tir`` file ``path`` (``source`` names it in messages; default the
    path). Raises :class:`~evcosim.errors.ConfigError` (file, line, key) on bad
    input; see the module docstring for the rules."""
    src = source or str(path)
    return tir_from_text(read_text(path, src), src)


def tir_from_text(text: str, source: str) -> TyreData:
    """:func:`read_tir` on the text of a file."""
    sections, raw, comments = parse_tir(text, source)
    header_lines = sections.pop("__header_lines__")
    table_rows = sections.pop("__table_rows__")
    for name, line in table_rows.items():
        if name in SECTIONS:
            raise ConfigError(f"a table in [{name}], which holds KEY = VALUE lines only", key=f"[{name}]",
                              source=source, line=line, allowed="KEY = VALUE lines")
    values: dict[str, float] = {}
    strings: dict[str, str] = {}
    lines: dict[str, int] = {}
    units_given: dict[str, str] = {}
    unit_lines: dict[str, int] = {}
    for key, (value, line) in sections.get("UNITS", {}).items():
        if key not in SECTIONS["UNITS"]:
            raise ConfigError("unknown key in [UNITS]", key=f"UNITS.{key}", source=source, line=line,
                              allowed=", ".join(SECTIONS["UNITS"]))
        if not isinstance(value, str):
            raise ConfigError(f"expected a quoted unit name, got {value!r}", key=f"UNITS.{key}", source=source,
                              line=line, allowed=", ".join(UNITS[key]))
        units_given[key], unit_lines[key] = value, line
    factors = _unit_factors(units_given, source, unit_lines)
    unread = {}
    for name, entries in sections.items():
        if name == "UNITS":
            continue
        known = SECTIONS.get(name)
        if known is None:
            unread[name] = tuple(t for _, t in raw[name])
            continue
        for key, (value, line) in entries.items():
            spec = known.get(key)
            if spec is None:
                raise ConfigError(f"unknown key in [{name}]", key=key, source=source, line=line,
                                  allowed=f"the keys of [{name}]: " + " ".join(known))
            if key in lines:
                raise ConfigError(f"given twice (first on line {lines[key]})", key=key, source=source, line=line,
                                  allowed="each key once")
            lines[key] = line
            if spec.kind == "str":
                if not isinstance(value, str):
                    raise ConfigError(f"expected a quoted string, got {value!r}", key=key, source=source,
                                      line=line, allowed="a quoted string")
                strings[key] = value
                continue
            if isinstance(value, str):
                raise ConfigError(f"expected a number, got the string {value!r}", key=key, source=source,
                                  line=line, allowed="a finite number")
            if spec.kind == "int" and not isinstance(value, int):
                raise ConfigError(f"expected an integer, got {value!r}", key=key, source=source, line=line,
                                  allowed="an integer")
            if spec.neutral is not None and value != spec.neutral:
                raise ConfigError(f"got {value!r}: this effect is not modelled", key=key, source=source,
                                  line=line, allowed=f"{spec.neutral!r} (its neutral value) or leave it out")
            values[key] = float(value) * _factor(spec.unit, factors)
    # required keys: placed at the section header (or the file's end)
    for name, known in SECTIONS.items():
        for key, spec in known.items():
            if spec.required and key not in values:
                raise ConfigError(f"missing in [{name}]", key=key, source=source, line=header_lines.get(name),
                                  allowed="a finite number")
    model = sections.get("MODEL", {})
    version = _version(model, source)
    side_text = strings.get("TYRESIDE", "LEFT").strip().upper()
    if side_text not in SIDES:
        raise ConfigError(f"got {strings['TYRESIDE']!r}", key="TYRESIDE", source=source, line=lines["TYRESIDE"],
                          allowed="'LEFT', 'RIGHT', 'SYMMETRIC', 'UNKNOWN'")
    missing = set()
    for block, keys in BLOCKS.items():
        present = [k for k in keys if k in values]
        if not present:
            missing.add(block)
            continue
        for k in BLOCK_REQUIRED[block]:
            if k not in values:
                raise ConfigError(f"the {block.replace('_', ' ')} block is given (from line "
                                  f"{min(lines[p] for p in present)}) without it", key=k, source=source,
                                  line=min(lines[p] for p in present),
                                  allowed="the whole block, or none of it")
    _check_physical(values, lines, source)
    return TyreData(source=source, version=version, side=SIDES[side_text],
                    values=MappingProxyType(values), units=MappingProxyType(units_given),
                    strings=MappingProxyType(strings), lines=MappingProxyType(lines),
                    missing_blocks=frozenset(missing), unread_sections=MappingProxyType(unread),
                    comments=tuple(comments))


_POSITIVE = ("UNLOADED_RADIUS", "FNOMIN", "LFZO", "PCX1", "PCY1", "QCZ1", "NOMPRES", "INFLPRES", "LONGVL", "VXLOW")


def _check_physical(values, lines, source) -> None:
    """Values the equations divide by or take as a scale must be positive."""
    for k in _POSITIVE:
        if k in values and not values[k] > 0.0:
            raise ConfigError(f"got {values[k]!r}", key=k, source=source, line=lines[k], allowed="> 0")


def borrow_blocks(tyre: TyreData, donor: TyreData, blocks=None) -> TyreData:
    """``tyre`` with its missing coefficient blocks copied from ``donor``.

    ``blocks`` (default: every block ``tyre`` lacks) names the blocks of
    :data:`BLOCKS` to copy; a block ``tyre`` already has, or one ``donor`` lacks,
    is refused (ConfigError). The copy is recorded in :attr:`TyreData.borrowed`
    (block -> donor source). The coefficients are dimensionless, so no unit
    conversion is involved."""
    wanted = sorted(tyre.missing_blocks) if blocks is None else list(blocks)
    values = dict(tyre.values)
    borrowed = dict(tyre.borrowed)
    for block in wanted:
        if block not in BLOCKS:
            raise ConfigError(f"no coefficient block {block!r}", source=tyre.source, allowed=", ".join(BLOCKS))
        if block not in tyre.missing_blocks:
            raise ConfigError(f"{tyre.source} has its own {block.replace('_', ' ')} coefficients",
                              source=tyre.source, allowed="borrow only a missing block")
        if block in donor.missing_blocks:
            raise ConfigError(f"{donor.source} has no {block.replace('_', ' ')} coefficients to lend",
                              source=donor.source, allowed="a donor with the block")
        for k in BLOCKS[block]:
            values[k] = donor.value(k)
        borrowed[block] = donor.source
    return replace(tyre, values=MappingProxyType(values), borrowed=MappingProxyType(borrowed),
                   missing_blocks=frozenset(tyre.missing_blocks - set(wanted)))


DATA = Path(__file__).resolve().parent / "data"

SHIPPED: dict[str, tuple[str, str | None]] = {
    "205/60R15": ("mf61-205-60R15.tir", None),
    "245/40R18": ("pac2002-245-40R18.tir", "205/60R15"),
}
"""The shipped sets: name -> (file in ``data/``, the set its missing blocks are
borrowed from by :func:`shipped_tyre`). 205/60R15 is the complete MF 6.1 book tyre
(the default); 245/40R18 is the sedan's own PAC2002 set, without combined-slip,
rolling-resistance and overturning coefficients."""

DEFAULT_TYRE = "205/60R15"


def shipped_tyre(name: str = DEFAULT_TYRE, borrow: bool = True) -> TyreData:
    """A shipped tyre set (:data:`SHIPPED`) read from its ``.tir`` file.

    With ``borrow`` (the default) the sedan's 245/40R18 set gets the combined-slip,
    rolling-resistance and overturning blocks of the 205/60R15 set (see
    :func:`borrow_blocks`); ``borrow=False`` gives the file as it is."""
    if name not in SHIPPED:
        raise ConfigError(f"no shipped tyre {name!r}", key="tyre", allowed=", ".join(SHIPPED))
    fname, donor = SHIPPED[name]
    tyre = read_tir(DATA / fname, source=f"tyre:{name} ({fname})")
    if borrow and donor is not None:
        tyre = borrow_blocks(tyre, shipped_tyre(donor))
    return tyre


def load_tyre(spec: str, borrow_from: str | None = None) -> TyreData:
    """A shipped set by name, or a ``.tir`` file by path; ``borrow_from`` (a name or
    path) lends the blocks the file lacks."""
    if spec not in SHIPPED and not Path(spec).is_file():
        raise ConfigError(f"no shipped tyre and no file named {spec!r}", key="tyre",
                          allowed=f"{', '.join(SHIPPED)} or a .tir file path")
    tyre = shipped_tyre(spec) if spec in SHIPPED else read_tir(spec)
    if borrow_from is not None:
        tyre = borrow_blocks(tyre, load_tyre(borrow_from))
    return tyre

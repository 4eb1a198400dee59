"""SI definitions of the unit strings evcosim uses, for FMI ``UnitDefinitions``.

FMI 2.0 (section 2.2.2) describes a unit by the exponents of the SI base units
(kg, m, s, A, K, mol, cd, rad) with ``factor`` and ``offset``: a value v in the
unit is ``factor * v + offset`` in the base units. :func:`base_unit` parses a
unit string of the project (``"N m"``, ``"rad/s"``, ``"V^2"``, ``"km/h"``) into
that form, so importers can convert or check connections.
"""

from __future__ import annotations

import math
import re

from ..errors import ModelError

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

#: named units: (exponents, factor); "-" and "1" are dimensionless
NAMED = {
    "-": ({}, 1.0), "1": ({}, 1.0), "%": ({}, 0.01),
    "kg": ({"kg": 1}, 1.0), "g": ({"kg": 1}, 1e-3), "m": ({"m": 1}, 1.0), "km": ({"m": 1}, 1e3),
    "s": ({"s": 1}, 1.0), "ms": ({"s": 1}, 1e-3), "min": ({"s": 1}, 60.0), "h": ({"s": 1}, 3600.0),
    "A": ({"A": 1}, 1.0), "K": ({"K": 1}, 1.0), "mol": ({"mol": 1}, 1.0), "cd": ({"cd": 1}, 1.0),
    "rad": ({"rad": 1}, 1.0), "deg": ({"rad": 1}, math.pi / 180.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0), "J": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "kJ": ({"kg": 1, "m": 2, "s": -2}, 1e3), "Wh": ({"kg": 1, "m": 2, "s": -2}, 3600.0),
    "kWh": ({"kg": 1, "m": 2, "s": -2}, 3.6e6), "W": ({"kg": 1, "m": 2, "s": -3}, 1.0),
    "kW": ({"kg": 1, "m": 2, "s": -3}, 1e3), "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, 1.0), "H": ({"kg": 1, "m": 2, "s": -2, "A": -2}, 1.0),
    "Wb": ({"kg": 1, "m": 2, "s": -2, "A": -1}, 1.0), "F": ({"kg": -1, "m": -2, "s": 4, "A": 2}, 1.0),
    "C": ({"s": 1, "A": 1}, 1.0), "Ah": ({"s": 1, "A": 1}, 3600.0), "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
    "km/h": ({"m": 1, "s": -1}, 1.0 / 3.6), "rpm": ({"rad": 1, "s": -1}, 2.0 * math.pi / 60.0),
}

_FACTOR = re.compile(r"^([A-Za-z%]+)(?:\^(-?\d+))?$")


def base_unit(unit: str) -> tuple[dict, float]:
    """Exponents of the SI base units and the factor of ``unit``.

    Grammar: factors separated by spaces (a product), ``/`` divides by
    everything after it, ``^n`` raises a factor to an integer power.
    Raises :class:`~evcosim.errors.ModelError` for a unit it cannot read.
    """
    u = unit.strip()
    if u in NAMED:
        exps, factor = NAMED[u]
        return dict(exps), factor
    exps: dict = {}
    factor = 1.0
    for k, part in enumerate(u.split("/")):
        sign = 1 if k == 0 else -1
        tokens = part.split()
        if not tokens:
            raise ModelError(f"unit {unit!r}: empty factor")
        for tok in tokens:
            if tok == "1" and k == 0:
                continue
            m = _FACTOR.match(tok)
            if m is None or m.group(1) not in NAMED:
                raise ModelError(f"unit {unit!r}: no SI definition for {tok!r}")
            e, f = NAMED[m.group(1)]
            p = sign * int(m.group(2) or 1)
            factor *= f ** p
            for b, n in e.items():
                exps[b] = exps.get(b, 0) + n * p
    return {b: n for b, n in exps.items() if n}, factor


def base_unit_attributes(unit: str) -> dict:
    """The attributes of the ``BaseUnit`` element of ``unit`` (strings)."""
    exps, factor = base_unit(unit)
    attrs = {b: str(exps[b]) for b in BASE if exps.get(b)}
    if factor != 1.0:
        attrs["factor"] = repr(factor)
    return attrs

"""Parameter schemas: every configurable value with its unit, default, range and meaning.

A component declares a :class:`Schema` (an ordered tuple of :class:`Param`); a
scenario section is validated against it (unknown key, wrong type, out of range:
:class:`evcosim.errors.ConfigError` naming the key, file and line) and resolved to a
plain ``dict`` of SI values. Keys carry their unit as a suffix (``Ra_ohm``,
``La_H``); the manual's parameter reference is generated from these schemas.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError


@dataclass(frozen=True)
class Param:
    """One parameter.

    kind : "float" | "int" | "bool" | "str" | "floats" (list of numbers) | "rows" (list of lists)
    lo, hi : inclusive bounds (None: unbounded); ``lo_open`` makes lo exclusive.
    choices : allowed strings for kind "str".
    """

    key: str
    default: Any
    unit: str
    doc: str
    kind: str = "float"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()

    def allowed(self) -> str:
        if self.kind == "str":
            return " | ".join(repr(c) for c in self.choices)
        if self.kind == "bool":
            return "true | false"
        if self.kind == "rows":
            return f"list of rows [{self.unit}]"
        lo = "-inf" if self.lo is None else repr(self.lo)
        hi = "inf" if self.hi is None else repr(self.hi)
        br = "(" if self.lo_open or self.lo is None else "["
        what = "list of numbers each in" if self.kind == "floats" else f"{self.kind} in"
        return f"{what} {br}{lo}, {hi}]" + (f" {self.unit}" if self.unit and self.unit != "-" else "")

    def check(self, value, *, key: str, source=None, line=None):
        """Return ``value`` converted to the parameter's type, or raise ConfigError."""
        def bad(msg):
            raise ConfigError(msg, key=key, source=source, line=line, allowed=self.allowed())

        if self.kind == "bool":
            if not isinstance(value, bool):
                bad(f"expected true or false, got {value!r}")
            return value
        if self.kind == "str":
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                bad(f"got {value!r}")
            return value
        if self.kind == "rows":
            if not isinstance(value, (list, tuple)) or not all(isinstance(r, (list, tuple)) for r in value):
                bad(f"expected a list of rows (lists of numbers), got {value!r}")
            return [[self._number(v, bad) for v in r] for r in value]
        if self.kind == "floats":
            if not isinstance(value, (list, tuple)) or not value:
                bad(f"expected a non-empty list of numbers, got {value!r}")
            return [self._number(v, bad) for v in value]
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                bad(f"expected an integer, got {value!r}")
            self._range(value, bad)
            return int(value)
        return self._number(value, bad)

    def _number(self, v, bad):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            bad(f"expected a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            bad(f"got {v!r}")
        self._range(v, bad)
        return v

    def _range(self, v, bad):
        if self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo)):
            bad(f"{v!r} is out of range")
        if self.hi is not None and v > self.hi:
            bad(f"{v!r} is out of range")


class Schema:
    """An ordered set of parameters for one scenario section."""

    def __init__(self, section: str, params: list[Param], doc: str = ""):
        self.section = section
        self.params = tuple(params)
        self.by_key = {p.key: p for p in params}
        self.doc = doc

    def defaults(self) -> dict:
        return {p.key: (list(p.default) if isinstance(p.default, (list, tuple)) else p.default)
                for p in self.params}

    def resolve(self, values: dict | None, *, locate=None, prefix=None) -> dict:
        """Defaults overridden by ``values``; every key checked.

        ``locate(dotted_key) -> (source, line)`` tells messages where a key was set.
        """
        prefix = prefix or self.section
        out = self.defaults()
        locate = locate or (lambda key: (None, None))
        for k, v in (values or {}).items():
            key = f"{prefix}.{k}"
            src, line = locate(key)
            if k not in self.by_key:
                raise ConfigError("unknown key", key=key, source=src, line=line,
                                  allowed=", ".join(self.by_key))
            out[k] = self.by_key[k].check(v, key=key, source=src, line=line)
        return out

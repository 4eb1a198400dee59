"""Parameter schemas: every configurable value with its unit, default, range and meaning.

A component declares a :class:`Schema` (an ordered tuple of :class:`Param`); a
scenario section is validated against it (unknown key, wrong type, out of range:
:class:`evcosim.errors.ConfigError` naming the key, file and line) and resolved to a
plain ``dict`` of SI values. Keys carry their unit as a suffix (``Ra_ohm``,
``La_H``); the manual's parameter reference is generated from these schemas.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Callable

from .errors import ConfigError


@dataclass(frozen=True)
class Param:
    """One parameter.

    kind : "float" | "int" | "bool" | "str" | "floats" (list of numbers) | "rows" (list of lists)
    lo, hi : inclusive bounds (None: unbounded); ``lo_open`` makes lo exclusive.
    choices : allowed strings for kind "str", or a function returning them (a registry
        read when a value is checked, so that defining the schema imports nothing).
    pattern, pattern_doc : a regular expression a "str" value must match in full, and
        what it allows in words.
    """

    key: str
    default: Any
    unit: str
    doc: str
    kind: str = "float"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] | Callable[[], tuple[str, ...]] = ()
    pattern: str = ""
    pattern_doc: str = ""

    def options(self) -> tuple[str, ...]:
        """The allowed strings of a "str" parameter (empty: any string)."""
        return tuple(self.choices() if callable(self.choices) else self.choices)

    def allowed(self) -> str:
        if self.kind == "str":
            if self.pattern:
                return self.pattern_doc or f"a string matching {self.pattern}"
            return " | ".join(repr(c) for c in self.options()) or "any string"
        if self.kind == "bool":
            return "true | false"
        if self.kind == "rows":
            return f"list of rows [{self.unit}]"
        lo = "-inf" if self.lo is None else repr(self.lo)
        hi = "inf" if self.hi is None else repr(self.hi)
        br = "(" if self.lo_open or self.lo is None else "["
        cl = ")" if self.hi is None else "]"     # values are finite: an open end at infinity
        what = "list of numbers each in" if self.kind == "floats" else f"{self.kind} in"
        return f"{what} {br}{lo}, {hi}{cl}" + (f" {self.unit}" if self.unit and self.unit != "-" else "")

    def check(self, value, *, key: str, source=None, line=None):
        """Return ``value`` converted to the parameter's type, or raise ConfigError."""
        def bad(msg):
            raise ConfigError(msg, key=key, source=source, line=line, allowed=self.allowed())

        if self.kind == "bool":
            if not isinstance(value, bool):
                bad(f"expected true or false, got {value!r}")
            return value
        if self.kind == "str":
            choices = self.options()
            if not isinstance(value, str) or (choices and value not in choices) \
                    or (self.pattern and not re.fullmatch(self.pattern, value)):
                bad(f"got {value!r}")
            return value
        if self.kind == "rows":
            if not isinstance(value, (list, tuple)):
                bad(f"expected a list of rows (lists of numbers), got {value!r}")
            rows = []
            for i, r in enumerate(value):
                def bad_row(msg, i=i, r=r):
                    raise ConfigError(f"row {i + 1} {r!r}: {msg}", key=key, source=source, line=line,
                                      allowed=self.allowed(), row=i)
                if not isinstance(r, (list, tuple)):
                    bad_row("expected a list of numbers")
                rows.append([self._number(v, bad_row) for v in r])
            return rows
        if self.kind == "floats":
            if not isinstance(value, (list, tuple)) or not value:
                bad(f"expected a non-empty list of numbers, got {value!r}")
            return [self._number(v, lambda msg, i=i: bad(f"item {i + 1}: {msg}")) for i, v in enumerate(value)]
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
            bad(f"got {v!r}, a number must be finite")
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

        ``locate(dotted_key, row=None) -> (source, line)`` tells messages where a key
        (or a row of a table-valued key) was set.
        """
        prefix = prefix or self.section
        out = self.defaults()
        locate = locate or (lambda key, row=None: (None, None))
        for k, v in (values or {}).items():
            key = f"{prefix}.{k}"
            src, line = locate(key)
            if k not in self.by_key:
                raise ConfigError("unknown key", key=key, source=src, line=line,
                                  allowed=", ".join(self.by_key))
            try:
                out[k] = self.by_key[k].check(v, key=key, source=src, line=line)
            except ConfigError as exc:
                if exc.row is None:
                    raise
                raise exc.located(*locate(key, row=exc.row)) from None
        return out

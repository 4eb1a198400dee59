"""Exceptions of evcosim; each names the offending item.

The command line turns :class:`EvcosimError` into one message and a non-zero exit
code (2 for bad input, 1 for a run that failed), never a traceback.
"""

from __future__ import annotations


class EvcosimError(Exception):
    """Base of every error the package raises on purpose."""

    exit_code = 1


class ConfigError(EvcosimError):
    """Bad user input: a scenario key, a value, a data file.

    ``key`` is the dotted key (``"battery.R0_cell_ohm"``), ``source`` the file and
    ``line`` its line number where known, ``allowed`` what would be accepted; ``row``
    (0-based) the offending row of a table-valued key, so that the error can be
    placed on that row's line.
    """

    exit_code = 2

    def __init__(self, message: str, *, key: str | None = None, source: str | None = None,
                 line: int | None = None, allowed: str | None = None, row: int | None = None):
        self.key, self.source, self.line, self.allowed, self.row = key, source, line, allowed, row
        self.detail = message
        where = ""
        if source:
            where = f"{source}:{line}: " if line else f"{source}: "
        what = f"{key}: " if key else ""
        tail = f" (allowed: {allowed})" if allowed else ""
        super().__init__(f"{where}{what}{message}{tail}")

    def located(self, source: str | None, line: int | None) -> "ConfigError":
        """The same error, placed in ``source`` at ``line``."""
        return ConfigError(self.detail, key=self.key, source=source, line=line, allowed=self.allowed,
                           row=self.row)


class ModelError(EvcosimError):
    """A model description that cannot be built (wrong wiring, sizes, names)."""

    exit_code = 2


class SolverError(EvcosimError):
    """An integration that did not reach its end time.

    ``t`` is the time reached, ``h`` the last step size tried, ``partial`` the
    :class:`evcosim.solvers.base.SolveResult` up to ``t`` (kept, never discarded).
    """

    def __init__(self, message: str, *, t: float | None = None, h: float | None = None,
                 partial=None):
        self.t, self.h, self.partial = t, h, partial
        super().__init__(message)


class PhysicalLimitError(EvcosimError):
    """The model left its physical domain (a pack asked for more power than it can
    deliver, SOC outside [0, 1]); the message names the time and the quantity."""

"""Signal sources: subsystems without states whose outputs are tabulated in time.

A table source outputs ``n_c`` signals interpolated linearly in ``t`` from a table
(t_j, v_jc); before the first and after the last time it holds the end values.
It drives a subsystem on its own with a recorded input history, and open-loop
pedal schedules are table sources too.

Packed parameters: ``p = [n_t, n_c, t_0..t_{n_t-1}, v_{:,0}, ..., v_{:,n_c-1}]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._numeric import interp1

from .errors import ConfigError, ModelError
from .subsystem import Subsystem


@njit(cache=True, inline="always")
def table_value(p, t, c):
    """Column ``c`` of the packed table ``p`` at time ``t`` (linear, held at the ends)."""
    n = int(p[0])
    tt = p[2:2 + n]
    a = 2 + n + c * n
    return interp1(t, tt, p[a:a + n])


@njit(cache=True, inline="always")
def table_outputs(t, x, u, p, v):
    nc = int(p[1])
    for c in range(nc):
        v[c] = table_value(p, t, c)


@njit(cache=True, inline="always")
def no_derivatives(t, x, u, p, dx):
    return


def pack_table(t, values) -> np.ndarray:
    """Pack times (n_t,) and values (n_t, n_c) into the table parameter layout."""
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    if t.ndim != 1 or values.shape[0] != t.size or t.size < 1:
        raise ModelError(f"table: times {t.shape} and values {values.shape} do not match")
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise ModelError("table: times must be non-decreasing")
    return np.concatenate([[t.size, values.shape[1]], t, values.T.ravel()])


def table_source(name: str, t, values, names, units=None) -> Subsystem:
    """A stateless subsystem whose outputs ``names`` follow the table."""
    names = tuple(names)
    p = pack_table(t, values)
    if int(p[1]) != len(names):
        raise ModelError(f"table source {name!r}: {int(p[1])} columns but {len(names)} names")
    return Subsystem(name=name, states=(), inputs=(), outputs=names,
                     units=dict(units or {}), params=p, x0=np.zeros(0),
                     derivatives=no_derivatives, outputs_fn=table_outputs)


def time_rows(rows, key: str, columns: tuple[str, ...]) -> np.ndarray:
    """The table of a scenario's rows ``[t_s, ...]`` of ``columns`` (names for
    messages, time first) as an (n, len(columns)) array, each row checked for its
    width and a strictly increasing time; a bad row raises ConfigError naming ``key``
    and the row (``ConfigError.row``, 0-based, which the scenario turns into a line)."""
    shape = "[" + ", ".join(columns) + "]"
    for i, r in enumerate(rows):
        def bad(msg, allowed):
            raise ConfigError(f"row {i + 1} {r!r}: {msg}", key=key, allowed=allowed, row=i)
        if len(r) != len(columns):
            bad(f"has {len(r)} numbers", f"rows {shape} of {len(columns)} numbers")
        if i and r[0] <= rows[i - 1][0]:
            bad(f"time {r[0]} s does not increase (previous row {rows[i - 1][0]} s)", "strictly increasing times")
    return np.asarray(rows, float).reshape(len(rows), len(columns))

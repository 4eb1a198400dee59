"""Open-loop driver: gas and brake pedal positions tabulated in time.

A schedule is a list of rows ``[t_s, gas, brake]`` (pedals in [0, 1]) interpolated
linearly and held after the last row; it becomes a stateless table source
(signals.py) with outputs ``gas`` and ``brake``. Built-in schedules:

* ``full-throttle`` -- gas 100 % from t = 0 (the reference study's launch);
* ``pedal-cycle`` -- 60 s of short successive accelerations and decelerations, the
  combined command gas - brake between -0.2 and 0.8 as the reference study
  described (its exact schedule was not published). From rest: 0.8 gas for 8 s,
  brake 0.2, a 0.5 gas cruise, brake, 0.8 gas, coast, brake, 0.6 gas, brake to
  rest; pedal changes take 1 s ramps. See ``PEDAL_CYCLE``.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..params import Param, Schema
from ..signals import table_source, time_rows

SCHEMA = Schema("pedals", [
    Param("schedule", "full-throttle", "-", "built-in schedule, or 'table' to use points",
          kind="str", choices=("full-throttle", "pedal-cycle", "table")),
    Param("points", [], "s, -, -", "rows [t_s, gas, brake] when schedule = 'table'", kind="rows"),
], doc="open-loop pedal schedule")

# combined command c = gas - brake at knots (t [s], c); pedal changes ramp over 1 s
PEDAL_CYCLE = [
    (0, 0.0), (1, 0.0), (2, 0.8), (10, 0.8), (11, -0.2), (14, -0.2), (15, 0.0), (16, 0.5),
    (22, 0.5), (23, -0.2), (27, -0.2), (28, 0.8), (34, 0.8), (35, 0.0), (37, 0.0), (38, -0.2),
    (42, -0.2), (43, 0.6), (48, 0.6), (49, -0.2), (59, -0.2), (60, 0.0),
]

def split_command(knots) -> list:
    """Rows [t, gas, brake] from knots (t, c) of the combined command c = gas - brake,
    with a knot added where c changes sign so that gas and brake never overlap."""
    rows = []
    for (t0, c0), (t1, c1) in zip(knots[:-1], knots[1:]):
        rows.append([t0, max(c0, 0.0), max(-c0, 0.0)])
        if c0 * c1 < 0:
            tz = t0 + (t1 - t0) * c0 / (c0 - c1)
            rows.append([tz, 0.0, 0.0])
    t, c = knots[-1]
    rows.append([t, max(c, 0.0), max(-c, 0.0)])
    return rows


BUILT_IN = {
    "full-throttle": [[0.0, 1.0, 0.0]],
    "pedal-cycle": split_command(PEDAL_CYCLE),
}


def schedule_rows(cfg: dict, source=None) -> np.ndarray:
    """The (n, 3) table [t, gas, brake] the ``pedals`` section asks for, checked; an
    error names the offending row (``ConfigError.row``, 0-based)."""
    key = "pedals.points"
    if cfg["schedule"] != "table":
        if cfg["points"]:
            raise ConfigError("points are only read when schedule = 'table'", key=key, source=source,
                              allowed="no points, or schedule = 'table'")
        return np.asarray(BUILT_IN[cfg["schedule"]], float)
    rows = cfg["points"]
    if not rows:
        raise ConfigError("schedule = 'table' needs points", key=key, source=source,
                          allowed="list of [t_s, gas, brake] rows")
    table = time_rows(rows, key, ("t_s", "gas", "brake"))
    for i, r in enumerate(rows):
        if not (0.0 <= r[1] <= 1.0 and 0.0 <= r[2] <= 1.0):
            raise ConfigError(f"row {i + 1} {r!r}: pedal positions must lie in [0, 1]", key=key, source=source,
                              allowed="gas and brake in [0, 1]", row=i)
    return table


def build(rows: np.ndarray, name: str = "driver"):
    """The table source of checked rows [t, gas, brake] (see :func:`schedule_rows`)."""
    return table_source(name, rows[:, 0], rows[:, 1:], ("gas", "brake"), units=dict(gas="-", brake="-"))

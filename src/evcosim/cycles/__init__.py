"""Standard driving cycles, shipped as data (see README.md in this folder for the
provenance of each schedule), and user cycle files.

A cycle file is CSV with a header naming a time column (``time_s``) and a speed
column (``speed_mps``, or ``speed_kmh`` / ``speed_mph``, converted to m/s), time
strictly increasing from any start, speeds finite and >= 0.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError

HERE = Path(__file__).resolve().parent
BUILT_IN = {"udds": "udds.csv", "hwfet": "hwfet.csv", "us06": "us06.csv", "wltc3b": "wltc3b.csv",
            "nedc": "nedc.csv"}
_PARSED: dict = {}   # (path, mtime, size) -> (t, v) of files already read
SPEED_COLUMNS = {"speed_mps": 1.0, "speed_kmh": 1.0 / 3.6, "speed_mph": 0.44704}


@dataclass(frozen=True)
class Cycle:
    name: str
    t: np.ndarray      # (n,) s
    v: np.ndarray      # (n,) m/s
    source: str

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def load_cycle(name_or_path: str, *, key: str = "driver.cycle", origin: str | None = None) -> Cycle:
    """A built-in cycle by name, or a CSV file by path; bad files raise ConfigError
    naming the file and line."""
    if name_or_path in BUILT_IN:
        path = HERE / BUILT_IN[name_or_path]
        name = name_or_path
    else:
        path = Path(name_or_path)
        name = path.stem
        if not path.is_file():
            raise ConfigError(f"no built-in cycle and no file named {name_or_path!r}", key=key, source=origin,
                              allowed=", ".join(BUILT_IN) + " or a CSV file path")
    src = str(path)
    st = path.stat()
    cache_key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if cache_key in _PARSED:          # parsed and checked before, file unchanged
        t, v = _PARSED[cache_key]
        return Cycle(name=name, t=t.copy(), v=v.copy(), source=src)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ConfigError("empty file", source=src, line=1)
    header = [h.strip() for h in rows[0]]
    speed_cols = [c for c in header if c in SPEED_COLUMNS]
    if "time_s" not in header or not speed_cols:
        raise ConfigError(f"header {header} lacks the columns", source=src, line=1,
                          allowed="time_s and one of " + ", ".join(SPEED_COLUMNS))
    it, iv = header.index("time_s"), header.index(speed_cols[0])
    scale = SPEED_COLUMNS[speed_cols[0]]
    t, v = [], []
    for ln, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            ti, vi = float(row[it]), float(row[iv]) * scale
        except (ValueError, IndexError):
            raise ConfigError(f"row {row} is not two numbers in columns time_s, {speed_cols[0]}",
                              source=src, line=ln) from None
        if not (np.isfinite(ti) and np.isfinite(vi)) or vi < 0:
            raise ConfigError(f"speed {row[iv]} must be finite and >= 0", source=src, line=ln)
        if t and ti <= t[-1]:
            raise ConfigError(f"time {ti} s does not increase (previous row {t[-1]} s)", source=src, line=ln,
                              allowed="strictly increasing time")
        t.append(ti)
        v.append(vi)
    if len(t) < 2:
        raise ConfigError("a cycle needs at least two rows", source=src)
    _PARSED[cache_key] = (np.asarray(t), np.asarray(v))
    return Cycle(name=name, t=np.asarray(t), v=np.asarray(v), source=src)

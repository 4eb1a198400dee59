"""Writing a run to an output folder and reading it back.

    OUTDIR/timeseries.parquet   (or timeseries.csv)  time_s and every column
    OUTDIR/summary.json         metadata, key figures, energy audit, solver statistics

Parquet keeps each column's unit in its field metadata; the CSV header carries
``name [unit]``.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..errors import ConfigError


def _clean(obj):
    """JSON-ready copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_result(result, outdir: str | Path, fmt: str = "parquet") -> Path:
    """Write the time series and summary.json; returns the folder."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if fmt == "parquet":
        import pyarrow.parquet as pq
        pq.write_table(result.to_arrow(), out / "timeseries.parquet")
    elif fmt == "csv":
        names = list(result.columns)
        with open(out / "timeseries.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["time_s [s]"] + [f"{n} [{result.units.get(n, '')}]" for n in names])
            data = np.column_stack([result.t] + [result.columns[n] for n in names])
            w.writerows(data.tolist())
    else:
        raise ConfigError(f"unknown format {fmt!r}", key="output.format", allowed="parquet, csv")
    summary = dict(result.summary, units={k: v for k, v in result.units.items()})
    (out / "summary.json").write_text(json.dumps(_clean(summary), indent=2))
    return out


def read_result(outdir: str | Path) -> tuple[np.ndarray, dict, dict, dict]:
    """(t, columns, units, summary) from a folder written by :func:`write_result`."""
    out = Path(outdir)
    sfile = out / "summary.json"
    if not sfile.is_file():
        raise ConfigError("no summary.json: not a run folder", source=str(out))
    summary = json.loads(sfile.read_text())
    if (out / "timeseries.parquet").is_file():
        import pyarrow.parquet as pq
        table = pq.read_table(out / "timeseries.parquet")
        cols = {n: table.column(n).to_numpy() for n in table.column_names}
        units = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema}
    elif (out / "timeseries.csv").is_file():
        with open(out / "timeseries.csv", newline="") as fh:
            header = next(csv.reader(fh))
        data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, ndmin=2)
        names = [h.rsplit(" [", 1)[0] for h in header]
        units = {n: h.rsplit(" [", 1)[1].rstrip("]") if " [" in h else "" for n, h in zip(names, header)}
        cols = {n: data[:, i] for i, n in enumerate(names)}
    else:
        raise ConfigError("no timeseries.parquet or timeseries.csv", source=str(out))
    t = cols.pop("time_s")
    return t, cols, units, summary

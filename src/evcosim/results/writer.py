"""Writing a run to an output folder and reading it back.

    OUTDIR/timeseries.parquet   (or timeseries.csv)  time_s and every column
    OUTDIR/summary.json         metadata, key figures, energy audit, solver statistics

Parquet keeps each column's unit in its field metadata; the CSV header carries
``name [unit]``. Writing a folder removes what an earlier run left there of the
files this module and :mod:`evcosim.results.figures` write (the other format's
time series, the figures), so a folder never mixes two runs.

:func:`check_output_dir` and :func:`check_output_file` refuse an output place that
cannot be written *before* a run, so no finished run is lost to a bad path.
"""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ..errors import ConfigError

SERIES_FILES = {"parquet": "timeseries.parquet", "csv": "timeseries.csv"}


PLACES = {"folder": "a writable folder, or a path where one can be created",
          "file": "a file path in a writable folder"}


def _place_error(path, why, key, source, line, kind="folder") -> ConfigError:
    return ConfigError(f"cannot write to {str(path)!r}: {why}", key=key, source=source, line=line,
                       allowed=PLACES[kind])


def _check_writable_dir(path: Path, target, key, source, line, kind="folder") -> None:
    """``path`` is or can become a folder in which files can be created."""
    base = path
    try:
        while not base.exists() and base != base.parent:   # nearest existing ancestor
            if base.is_symlink():
                raise _place_error(target, f"{str(base)!r} is a broken link", key, source, line, kind)
            base = base.parent
        if not base.is_dir():
            raise _place_error(target, f"{str(base)!r} is a file, not a folder", key, source, line, kind)
        # a probe file, not os.access: permission bits do not bind root, a read-only or
        # virtual file system (/proc) binds everyone
        fd, probe = tempfile.mkstemp(dir=base, prefix=".evcosim-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise _place_error(target, f"no file can be created in {str(base)!r} ({exc.strerror})",
                           key, source, line, kind) from None


def check_output_dir(path, *, key: str | None = None, source: str | None = None,
                     line: int | None = None) -> Path:
    """``path`` as a Path if it is, or can be created as, a writable folder; else a
    ConfigError naming ``key`` (an option or configuration key), ``source`` and
    ``line`` and why. Leaves nothing behind (the folder is not created)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise _place_error(p, "it is a file, not a folder", key, source, line)
    _check_writable_dir(p, p, key, source, line)
    return p


def check_output_file(path, *, key: str | None = None, source: str | None = None,
                      line: int | None = None) -> Path:
    """``path`` as a Path if a file can be written there (replacing a file that is
    there); else a ConfigError as :func:`check_output_dir`."""
    p = Path(path)
    if p.is_dir():
        raise _place_error(p, "it is a folder, not a file", key, source, line, "file")
    if p.exists() and not os.access(p, os.W_OK):
        raise _place_error(p, "the file is not writable", key, source, line, "file")
    _check_writable_dir(p.parent, p, key, source, line, "file")
    return p


def clear_stale(outdir: Path, fmt: str) -> list[Path]:
    """Remove the files of an earlier run that this run does not rewrite: the other
    format's time series and every figure (only names this package writes)."""
    from .figures import FIGURES
    stale = [outdir / f for k, f in SERIES_FILES.items() if k != fmt]
    stale += [outdir / f"{name}.png" for name in FIGURES]
    removed = []
    for f in stale:
        if f.is_file():
            f.unlink()
            removed.append(f)
    return removed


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
    """Write the time series and summary.json, removing what an earlier run left
    (:func:`clear_stale`); returns the folder."""
    if fmt not in SERIES_FILES:
        raise ConfigError(f"unknown format {fmt!r}", key="output.format", allowed=", ".join(SERIES_FILES))
    out = check_output_dir(outdir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        clear_stale(out, fmt)
        if fmt == "parquet":
            import pyarrow.parquet as pq
            pq.write_table(result.to_arrow(), out / SERIES_FILES[fmt])
        else:
            names = list(result.columns)
            with open(out / SERIES_FILES[fmt], "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["time_s [s]"] + [f"{n} [{result.units.get(n, '')}]" for n in names])
                data = np.column_stack([result.t] + [result.columns[n] for n in names])
                w.writerows(data.tolist())
        summary = dict(result.summary, units={k: v for k, v in result.units.items()})
        (out / "summary.json").write_text(json.dumps(_clean(summary), indent=2))
    except OSError as exc:    # the place was writable when checked: a full disk, a file put there since
        raise ConfigError(f"cannot write: {exc.strerror or exc}",
                          source=str(exc.filename or out)) from None
    return out


def _read_summary(sfile: Path) -> dict:
    try:
        summary = json.loads(sfile.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ConfigError("damaged: not UTF-8 text", source=str(sfile),
                          allowed="the summary.json an evcosim run wrote") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"damaged: {exc.msg} (column {exc.colno})", source=str(sfile), line=exc.lineno,
                          allowed="the summary.json an evcosim run wrote") from None
    if not isinstance(summary, dict):
        raise ConfigError(f"damaged: a JSON {type(summary).__name__}, not an object", source=str(sfile),
                          allowed="the summary.json an evcosim run wrote")
    return summary


def _read_parquet(path: Path) -> tuple[dict, dict]:
    import pyarrow as pa
    import pyarrow.parquet as pq
    try:
        table = pq.read_table(path)
        cols = {n: table.column(n).to_numpy() for n in table.column_names}
    except (pa.ArrowException, ValueError, OSError) as exc:
        raise ConfigError(f"not a readable Parquet file ({str(exc).splitlines()[0] if str(exc) else exc})",
                          source=str(path), allowed="the timeseries.parquet an evcosim run wrote") from None
    units = {f.name: (f.metadata or {}).get(b"unit", b"").decode("utf-8", "replace") for f in table.schema}
    return cols, units


def _bad_csv_line(path: Path, width: int) -> tuple[int, str]:
    """(line, what) of the first data row that is not ``width`` numbers."""
    with open(path, newline="", encoding="utf-8", errors="replace") as fh:
        for n, row in enumerate(csv.reader(fh), start=1):
            if n == 1:
                continue
            if len(row) != width:
                return n, f"{len(row)} field{'s' if len(row) != 1 else ''}, the header names {width}"
            for c in row:
                try:
                    float(c)
                except ValueError:
                    return n, f"{c[:40]!r} is not a number"
    return 0, "no data rows"


def _read_csv(path: Path) -> tuple[dict, dict]:
    allowed = "the timeseries.csv an evcosim run wrote (header 'name [unit]', then rows of numbers)"
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh), None)
        if not header:
            raise ConfigError("empty file", source=str(path), line=1, allowed=allowed)
        with warnings.catch_warnings():    # no data rows: refused below, with the file named
            warnings.simplefilter("ignore", UserWarning)
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError("not UTF-8 text", source=str(path), allowed=allowed) from None
    except ValueError:
        line, what = _bad_csv_line(path, len(header))
        raise ConfigError(what, source=str(path), line=line or None, allowed=allowed) from None
    if data.shape[0] == 0 or data.shape[1] != len(header):
        line, what = _bad_csv_line(path, len(header))
        raise ConfigError(what, source=str(path), line=line or None, allowed=allowed)
    names = [h.rsplit(" [", 1)[0].strip() for h in header]
    units = {n: h.rsplit(" [", 1)[1].rstrip("]") if " [" in h else "" for n, h in zip(names, header)}
    return {n: data[:, i] for i, n in enumerate(names)}, units


def read_result(outdir: str | Path) -> tuple[np.ndarray, dict, dict, dict]:
    """(t, columns, units, summary) from a folder written by :func:`write_result`;
    a damaged or foreign file is a ConfigError naming it."""
    out = Path(outdir)
    sfile = out / "summary.json"
    if not sfile.is_file():
        raise ConfigError("no summary.json: not a run folder", source=str(out))
    summary = _read_summary(sfile)
    for fmt, reader in (("parquet", _read_parquet), ("csv", _read_csv)):
        path = out / SERIES_FILES[fmt]
        if path.is_file():
            cols, units = reader(path)
            break
    else:
        raise ConfigError("no timeseries.parquet or timeseries.csv", source=str(out))
    if "time_s" not in cols:
        raise ConfigError("no time_s column", source=str(path), allowed="a time_s column and signal columns")
    n = len(cols["time_s"])
    for name, c in cols.items():
        if c.ndim != 1 or len(c) != n or not np.issubdtype(c.dtype, np.number):
            raise ConfigError(f"column {name!r} is not a series of numbers as long as time_s",
                              source=str(path))
    cols = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    t = cols.pop("time_s")
    return t, cols, units, summary

"""Standard driving cycles, shipped as data (see README.md in this folder for the
provenance of each schedule), and user cycle files.

A cycle file is CSV with a header naming a time column (``time_s``) and a speed
column (``speed_mps``, or ``speed_kmh`` / ``speed_mph``, converted to m/s), time
strictly increasing from any start, speeds finite and >= 0, UTF-8 text, every row
with as many columns as the header (blank rows are skipped).
"""

from __future__ import annotations

import csv
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError

HERE = Path(__file__).resolve().parent
BUILT_IN = {"udds": "udds.csv", "hwfet": "hwfet.csv", "us06": "us06.csv", "wltc3b": "wltc3b.csv",
            "nedc": "nedc.csv"}
_PARSED: dict = {}   # (path, mtime, size, span) -> (t, v) of files already read
SPEED_COLUMNS = {"speed_mps": 1.0, "speed_kmh": 1.0 / 3.6, "speed_mph": 0.44704}


@dataclass(frozen=True)
class Cycle:
    name: str
    t: np.ndarray      # (n,) s
    v: np.ndarray      # (n,) m/s
    source: str
    #: the cycles a sequence drives, in order: (name, t_start [s], t_end [s]); empty for one cycle
    segments: tuple = ()

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


#: rows kept beyond the span a run needs: the monotone cubic's slope at a knot
#: depends on its neighbours and the end formula on three knots, so with three rows
#: past the span the interpolant over the span is the one of the whole file
ROWS_BEYOND = 3
_FIRST_CHUNK_B, _CHUNK_B = 1 << 16, 1 << 20   # bytes of lines parsed per numpy call


def load_cycle(name_or_path: str, *, key: str = "driver.cycle", origin: str | None = None,
               span: float | None = None) -> Cycle:
    """A built-in cycle by name, or a CSV file by path; bad files raise ConfigError
    naming the file, line and column.

    ``span`` [s]: the run needs the cycle only up to its first time + ``span``; the
    file is read in blocks and reading stops ``ROWS_BEYOND`` rows after that (None:
    the whole file)."""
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
    cache_key = (str(path.resolve()), st.st_mtime_ns, st.st_size, span)
    if cache_key not in _PARSED:          # parsed and checked before, file unchanged
        _PARSED[cache_key] = read_table(path, src, span=span)
    t, v = _PARSED[cache_key]
    return Cycle(name=name, t=t.copy(), v=v.copy(), source=src)


def load_sequence(spec: str, repeat: int = 1, *, key: str = "driver.cycle", origin: str | None = None,
                  span: float | None = None) -> Cycle:
    """The cycles of ``spec`` (names or paths joined by ``+``, as "udds+hwfet") driven
    back to back, the whole sequence ``repeat`` times: each cycle starts one of its own
    time steps after the previous one ends (the car at rest between two cycles that
    end and start at rest). One cycle once is :func:`load_cycle`. The result's
    ``segments`` list each cycle driven with its times."""
    names = [n.strip() for n in spec.split("+")]
    if len(names) == 1 and repeat == 1:
        return load_cycle(spec, key=key, origin=origin, span=span)
    if any(not n for n in names):
        raise ConfigError(f"{spec!r} has an empty name between '+'", key=key, source=origin,
                          allowed="cycle names or CSV paths joined by '+', as 'udds+hwfet'")
    parts = [load_cycle(n, key=key, origin=origin) for n in names]
    ts, vs, segments, t_next = [], [], [], 0.0
    for c in parts * repeat:
        t = c.t - c.t[0] + t_next
        ts.append(t)
        vs.append(c.v)
        segments.append((c.name, float(t[0]), float(t[-1])))
        t_next = float(t[-1] + (c.t[1] - c.t[0]))
        if span is not None and t[-1] >= span:   # the run ends within this cycle
            break
    name = "+".join(c.name for c in parts) + (f"x{repeat}" if repeat > 1 else "")
    return Cycle(name=name, t=np.concatenate(ts), v=np.concatenate(vs), source=" + ".join(c.source for c in parts),
                 segments=tuple(segments))


def _decode(raw: bytes, src: str, line: int, encoding: str = "utf-8") -> str:
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        raise ConfigError(f"byte {exc.start + 1} of the line (0x{raw[exc.start]:02x}) is not UTF-8 text",
                          source=src, line=line, allowed="a CSV text file in UTF-8") from None


def read_table(path: Path, src: str, *, time: str = "time_s", columns: dict = SPEED_COLUMNS,
               what: str = "speed", nonnegative: bool = True, kind: str = "cycle", span: float | None = None):
    """(t, v) of a CSV time table: a header naming the ``time`` column and one of
    ``columns`` (name -> factor to SI), the times strictly increasing, the values
    finite (and >= 0 with ``nonnegative``), checked row by row; a bad row raises
    ConfigError naming the file, line and column (``what`` names the values, ``kind``
    the table in messages). ``span`` as in :func:`load_cycle`."""
    allowed = f"{time} and one of " + ", ".join(columns)
    with open(path, "rb") as fh:
        first = fh.readline()
        if not first.strip():
            raise ConfigError("empty file or empty header line", source=src, line=1,
                              allowed="a header naming " + allowed)
        header = [h.strip() for h in next(csv.reader([_decode(first, src, 1, "utf-8-sig")]))]
        value_cols = [c for c in header if c in columns]
        if time not in header or not value_cols:
            shown = repr(header) if len(repr(header)) <= 80 else repr(header)[:77] + "..."
            raise ConfigError(f"header {shown} lacks the columns", source=src, line=1, allowed=allowed)
        cols = _Columns(src, header, header.index(time), header.index(value_cols[0]), columns[value_cols[0]],
                        what, nonnegative)
        ts, vs = [], []
        line, hint, t_last, t_stop, n_beyond = 1, _FIRST_CHUNK_B, None, None, 0
        while True:
            block = fh.readlines(hint)
            if not block:
                break
            hint = _CHUNK_B
            t, v = cols.parse(block, line + 1, t_last)
            line += len(block)
            if t.size:
                if t_stop is None and span is not None:
                    t_stop = (ts[0][0] if ts else t[0]) + span
                if t_stop is not None:
                    beyond = np.flatnonzero(t > t_stop)
                    if n_beyond + beyond.size >= ROWS_BEYOND:
                        keep = beyond[ROWS_BEYOND - n_beyond - 1] + 1
                        ts.append(t[:keep])
                        vs.append(v[:keep])
                        break
                    n_beyond += beyond.size
                ts.append(t)
                vs.append(v)
                t_last = float(t[-1])
    t = np.concatenate(ts) if ts else np.zeros(0)
    if t.size < 2:
        raise ConfigError(f"a {kind} needs at least two rows", source=src)
    return t, np.concatenate(vs)


class _Columns:
    """The parser of a cycle file's data rows: blocks of lines at a time through
    numpy, and line by line (to name the line and column) when a block fails."""

    def __init__(self, src, header, it, iv, scale, what="speed", nonnegative=True):
        self.src, self.header, self.it, self.iv, self.scale = src, header, it, iv, scale
        self.what, self.nonnegative = what, nonnegative
        self.n = len(header)

    def parse(self, block: list[bytes], line0: int, t_last) -> tuple[np.ndarray, np.ndarray]:
        """(t, v) of the lines ``block`` (``line0``: the first one's line number);
        ``t_last`` the previous block's last time."""
        try:
            text = b"".join(block).decode("utf-8")
        except UnicodeDecodeError:
            text = None
        if text is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")   # an empty block
                try:
                    a = np.loadtxt(text.splitlines(), delimiter=",", usecols=(self.it, self.iv), ndmin=2,
                                   dtype=float, comments=None)
                except ValueError:
                    a = None
            if a is not None and text.count(",") == (self.n - 1) * a.shape[0]:
                t, v = a[:, 0], a[:, 1] * self.scale
                prev = np.concatenate([[-np.inf if t_last is None else t_last], t[:-1]])
                if (np.all(np.isfinite(t)) and np.all(np.isfinite(v)) and np.all(t > prev)
                        and not (self.nonnegative and np.any(v < 0))):
                    return t, v
        return self._slow(block, line0, t_last)

    def _name(self, j):
        return f"column {j + 1} ({self.header[j]})"

    def _slow(self, block, line0, t_last):
        t, v = [], []
        for ln, raw in enumerate(block, start=line0):
            row = next(csv.reader([_decode(raw, self.src, ln)]), [])
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != self.n:
                raise ConfigError(f"{len(row)} columns, the header has {self.n}", source=self.src, line=ln,
                                  allowed=", ".join(self.header))
            vals = []
            for j in (self.it, self.iv):
                try:
                    x = float(row[j])
                except ValueError:
                    raise ConfigError(f"{self._name(j)}: {row[j].strip()!r} is not a number", source=self.src,
                                      line=ln) from None
                if not np.isfinite(x):
                    raise ConfigError(f"{self._name(j)}: {row[j].strip()} is not finite", source=self.src,
                                      line=ln, allowed="finite numbers")
                vals.append(x)
            ti, vi = vals[0], vals[1] * self.scale
            if self.nonnegative and vi < 0:
                raise ConfigError(f"{self._name(self.iv)}: {self.what} {row[self.iv].strip()} is negative",
                                  source=self.src, line=ln, allowed=">= 0")
            prev = t[-1] if t else t_last
            if prev is not None and ti <= prev:
                raise ConfigError(f"{self._name(self.it)}: time {ti} s does not increase (previous row "
                                  f"{prev} s)", source=self.src, line=ln, allowed="strictly increasing time")
            t.append(ti)
            v.append(vi)
        return np.asarray(t, float), np.asarray(v, float)

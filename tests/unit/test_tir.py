"""The TYDEX .tir reader: the shipped sets, units, comments, the S2/S1 borrowing,
and the bad-input corpus (one line naming file, line and key)."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import pytest

from evcosim.errors import ConfigError
from evcosim.vehicle.tyre import borrow_blocks, coefficient_array, read_tir, shipped_tyre
from evcosim.vehicle.tyre.tir import DATA, SHIPPED, tir_from_text

S1_FILE = DATA / SHIPPED["205/60R15"][0]
S2_FILE = DATA / SHIPPED["245/40R18"][0]

# A small but complete MF 6.1 file (numbers of the 205/60R15 set); the tests edit it.
MINI = """[MDI_HEADER]
FILE_TYPE = 'tir'
[UNITS]
LENGTH = 'meter'
FORCE = 'newton'
ANGLE = 'radian'
[MODEL]
FITTYP = 61
TYRESIDE = 'LEFT'
LONGVL = 16.7
[DIMENSION]
UNLOADED_RADIUS = 0.3135
[OPERATING_CONDITIONS]
NOMPRES = 200000
INFLPRES = 200000
[VERTICAL]
FNOMIN = 4000
VERTICAL_STIFFNESS = 209651
[SLIP_ANGLE_RANGE]
ALPMIN = -0.5
[LONGITUDINAL_COEFFICIENTS]
PCX1 = 1.579
PDX1 = 1.0422
PKX1 = 21.687
RBX1 = 13.046
RBX2 = 9.718
[LATERAL_COEFFICIENTS]
PCY1 = 1.337
PDY1 = 0.8785
PKY1 = -15.324
PKY2 = 1.715
RBY1 = 10.622
RBY2 = 7.82
[ALIGNING_COEFFICIENTS]
QBZ1 = 12.035
QCZ1 = 1.2923
QDZ1 = 0.09068
[ROLLING_COEFFICIENTS]
QSY1 = 0.00702
[OVERTURNING_COEFFICIENTS]
QSX1 = -0.007764
"""


def _line_of(text: str, start: str) -> int:
    for n, line in enumerate(text.splitlines(), start=1):
        if line.startswith(start):
            return n
    raise AssertionError(start)


def test_shipped_complete_set_reads_the_reference_numbers():
    t = shipped_tyre("205/60R15")
    assert (t.version, t.side) == (61, "left")
    assert t.missing_blocks == frozenset() and dict(t.borrowed) == {}
    # a sample of tyre-mf.md section 2, one per block
    for key, want in [("UNLOADED_RADIUS", 0.3135), ("FNOMIN", 4000.0), ("VERTICAL_STIFFNESS", 209651.0),
                      ("NOMPRES", 200000.0), ("PDX1", 1.0422), ("PKX3", -0.4098), ("RHX1", -9.968e-5),
                      ("PKY1", -15.324), ("RVY4", 94.63), ("QDZ6", 0.0017015), ("QSX6", 22.83),
                      ("QSY8", -0.4089), ("PTY2", 1.8), ("LMUY", 1.0)]:
        assert t.values[key] == want, key
    assert t.lines["PDX1"] == _line_of(S1_FILE.read_text(), "PDX1")
    assert list(t.unread_sections) == ["MDI_HEADER"]
    assert any("205/60R15" in c for c in t.comments)


def test_sedan_set_lacks_blocks_and_borrows_them_from_the_complete_set():
    bare = shipped_tyre("245/40R18", borrow=False)
    assert bare.version == 52 and bare.value("LFZO") == 0.81
    assert bare.scaled_nominal_load_N == pytest.approx(3928.5, abs=1e-9)
    assert bare.missing_blocks == {"combined_slip", "rolling_resistance", "overturning"}
    assert "RBX1" not in bare.values and "QSY1" not in bare.values
    with pytest.raises(ConfigError, match="combined slip"):
        coefficient_array(bare)
    full = shipped_tyre("245/40R18")
    s1 = shipped_tyre("205/60R15")
    assert full.missing_blocks == frozenset()
    assert set(full.borrowed) == {"combined_slip", "rolling_resistance", "overturning"}
    assert all("205/60R15" in src for src in full.borrowed.values())
    for k in ("RBX1", "RVY6", "QSY1", "QSY7", "QSX4"):
        assert full.values[k] == s1.values[k]
    for k in ("PDY1", "PKY1", "QBZ1", "LFZO", "FNOMIN"):     # its own pure-slip data stay
        assert full.values[k] == bare.values[k] != s1.value(k)
    # the file itself says so
    assert any("borrows" in c for c in bare.comments)
    with pytest.raises(ConfigError, match="has its own"):
        borrow_blocks(s1, full, blocks=["combined_slip"])
    with pytest.raises(ConfigError, match="no combined slip coefficients to lend"):
        borrow_blocks(bare, shipped_tyre("245/40R18", borrow=False), blocks=["combined_slip"])


def test_units_are_converted_to_si_but_coefficients_are_not():
    text = (MINI.replace("LENGTH = 'meter'", "LENGTH = 'mm'").replace("FORCE = 'newton'", "FORCE = 'kN'")
            .replace("ANGLE = 'radian'", "ANGLE = 'degrees'")
            .replace("UNLOADED_RADIUS = 0.3135", "UNLOADED_RADIUS = 313.5")
            .replace("FNOMIN = 4000", "FNOMIN = 4").replace("VERTICAL_STIFFNESS = 209651", "VERTICAL_STIFFNESS = 0.209651")
            .replace("NOMPRES = 200000", "NOMPRES = 2e-4").replace("INFLPRES = 200000", "INFLPRES = 2e-4")
            .replace("LONGVL = 16.7", "LONGVL = 16700").replace("ALPMIN = -0.5", f"ALPMIN = {-0.5 * 180 / math.pi!r}"))
    t = tir_from_text(text, "mm.tir")
    assert t.values["UNLOADED_RADIUS"] == pytest.approx(0.3135, rel=1e-15)
    assert t.values["FNOMIN"] == pytest.approx(4000.0, rel=1e-15)
    assert t.values["VERTICAL_STIFFNESS"] == pytest.approx(209651.0, rel=1e-12)   # kN/mm -> N/m
    assert t.values["NOMPRES"] == pytest.approx(200000.0, rel=1e-12)              # kN/mm^2 -> Pa
    assert t.values["LONGVL"] == pytest.approx(16.7, rel=1e-15)
    assert t.values["ALPMIN"] == pytest.approx(-0.5, rel=1e-15)
    assert t.values["PKY1"] == -15.324 and t.values["PCX1"] == 1.579
    t2 = tir_from_text(MINI.replace("[UNITS]\n", "[UNITS]\nPRESSURE = 'bar'\n").replace(
        "NOMPRES = 200000", "NOMPRES = 2"), "bar.tir")
    assert t2.values["NOMPRES"] == pytest.approx(200000.0)


def test_comments_quotes_fortran_exponents_and_tables():
    text = ("! leading comment\n$ another\n" + MINI.replace("PDX1 = 1.0422", "PDX1 = 1.0422D+00  $ trailing ! both")
            .replace("TYRESIDE = 'LEFT'", "TYRESIDE = 'LEFT'   ! mounted side")
            .replace("FILE_TYPE = 'tir'", "FILE_TYPE = 'a$b!c'")
            + "[SHAPE]\n{radial width}\n 1.0 0.0\n 1.0 0.4\n")
    t = tir_from_text(text, "c.tir")
    assert t.values["PDX1"] == 1.0422
    assert t.side == "left"
    assert "leading comment" in t.comments and "trailing ! both" in t.comments
    assert t.unread_sections["MDI_HEADER"] == ("FILE_TYPE = 'a$b!c'",)
    assert t.unread_sections["SHAPE"] == ("{radial width}", "1.0 0.0", "1.0 0.4")
    # the Chrono-style file of the sedan (a [SHAPE] table, PROPERTY_FILE_FORMAT) reads too
    assert read_tir(S2_FILE).version == 52


def _edit(old: str, new: str):
    def f(text):
        assert old in text, old
        return text.replace(old, new, 1)
    return f


# (name, edit of MINI, key in the message, line (text of the line it must name or None), fragment)
BAD = [
    ("missing required key", _edit("PDX1 = 1.0422\n", ""), "PDX1", "[LONGITUDINAL_COEFFICIENTS]", "missing"),
    ("missing radius", _edit("UNLOADED_RADIUS = 0.3135\n", ""), "UNLOADED_RADIUS", "[DIMENSION]", "missing"),
    ("string for a number", _edit("PCX1 = 1.579", "PCX1 = 'abc'"), "PCX1", "PCX1", "expected a number"),
    ("bare word", _edit("PCX1 = 1.579", "PCX1 = abc"), "PCX1", "PCX1", "got 'abc'"),
    ("number for a unit", _edit("LENGTH = 'meter'", "LENGTH = 1"), "UNITS.LENGTH", "LENGTH", "quoted unit"),
    ("unknown unit", _edit("FORCE = 'newton'", "FORCE = 'poundal'"), "UNITS.FORCE", "FORCE", "unknown unit"),
    ("nan", _edit("PDY1 = 0.8785", "PDY1 = nan"), "PDY1", "PDY1", "not a finite number"),
    ("infinity", _edit("PKY2 = 1.715", "PKY2 = -inf"), "PKY2", "PKY2", "not a finite number"),
    ("unknown key", _edit("PKX1 = 21.687", "PKX1 = 21.687\nPKX9 = 1"), "PKX9", "PKX9", "unknown key"),
    ("misspelt key", _edit("QDZ1 = 0.09068", "QDZ01 = 0.09068"), "QDZ01", "QDZ01", "unknown key"),
    ("duplicate key", _edit("PCY1 = 1.337", "PCY1 = 1.337\nPCY1 = 1.4"), "PCY1", "PCY1 = 1.4", "given twice"),
    ("duplicate section", _edit("[ROLLING_COEFFICIENTS]", "[VERTICAL]\n[ROLLING_COEFFICIENTS]"), "[VERTICAL]",
     None, "given twice"),
    ("not modelled", _edit("[ROLLING_COEFFICIENTS]", "[SCALING_COEFFICIENTS]\nLMUV = 0.5\n[ROLLING_COEFFICIENTS]"),
     "LMUV", "LMUV", "not modelled"),
    ("not key = value", _edit("PKX1 = 21.687", "PKX1 21.687"), "[LONGITUDINAL_COEFFICIENTS]", "PKX1", "not a KEY"),
    ("before a section", lambda t: "PCX1 = 1\n" + t, None, "PCX1", "before the first"),
    ("unterminated string", _edit("TYRESIDE = 'LEFT'", "TYRESIDE = 'LEFT"), "TYRESIDE", "TYRESIDE", "string"),
    ("empty value", _edit("QCZ1 = 1.2923", "QCZ1 ="), "QCZ1", "QCZ1", "no value"),
    ("float fit type", _edit("FITTYP = 61", "FITTYP = 61.5"), "FITTYP", "FITTYP", "integer"),
    ("unknown fit type", _edit("FITTYP = 61", "FITTYP = 62"), "MODEL.FITTYP", "FITTYP", "62"),
    ("no version", _edit("FITTYP = 61\n", ""), "MODEL.FITTYP", None, "which Magic Formula"),
    ("bad side", _edit("TYRESIDE = 'LEFT'", "TYRESIDE = 'MIDDLE'"), "TYRESIDE", "TYRESIDE", "MIDDLE"),
    ("partial block", _edit("RBY2 = 7.82\n", ""), "RBY2", "RBX1", "without it"),
    ("zero load", _edit("FNOMIN = 4000", "FNOMIN = 0"), "FNOMIN", "FNOMIN", "> 0"),
    ("table in a known section", _edit("FNOMIN = 4000", "FNOMIN = 4000\n{a b}\n1 2"), "[VERTICAL]", "1 2",
     "a table"),
]


@pytest.mark.parametrize("name, edit, key, line_start, fragment", BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_file_line_and_key(tmp_path, name, edit, key, line_start, fragment):
    text = edit(MINI)
    path = tmp_path / "bad.tir"
    path.write_text(text)
    tir_from_text(MINI, "good.tir")      # the unedited file is fine: the edit is the fault
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(str(path))
    assert fragment in msg
    if key is not None:
        assert exc.value.key == key and f" {key}: " in msg
    if line_start is not None:
        assert exc.value.line == _line_of(text, line_start)
        assert f"{path}:{exc.value.line}: " in msg
    assert exc.value.allowed


def test_not_utf8_is_placed_on_its_line(tmp_path):
    path = tmp_path / "latin1.tir"
    text = MINI.replace("[MDI_HEADER]", "[MDI_HEADER]\n! pneu d'\u00e9t\u00e9")
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(ConfigError) as exc:
        read_tir(path)
    assert exc.value.line == 2 and str(path) in str(exc.value) and "UTF-8" in str(exc.value)


def test_cli_reports_bad_tir_in_one_line_exit_2(tmp_path):
    path = tmp_path / "bad.tir"
    path.write_text(MINI.replace("PDY1 = 0.8785", "PDY1 = nan"))
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-m", "evcosim.cli", "tyre", str(path)], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert f"{path}:{_line_of(MINI, 'PDY1')}: PDY1:" in lines[0]
    # a set without the combined-slip block is refused until a donor lends it
    r = subprocess.run([sys.executable, "-m", "evcosim.cli", "tyre", str(S2_FILE)], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 2 and "combined slip" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "evcosim.cli", "tyre", str(S2_FILE), "--borrow-from", "205/60R15"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "combined slip coefficients borrowed from tyre:205/60R15" in r.stdout


def test_a_name_that_is_neither_shipped_nor_a_file_lists_the_sets(tmp_path):
    from evcosim.vehicle.tyre.tir import load_tyre
    for spec, borrow in ((str(tmp_path / "nope.tir"), None), ("205/60R15", "nope")):
        with pytest.raises(ConfigError) as exc:
            load_tyre(spec, borrow)
        assert "no shipped tyre and no file named" in str(exc.value) and "205/60R15, 245/40R18" in str(exc.value)

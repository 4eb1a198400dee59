"""Inputs refused before a run starts: cycle files (encoding, numbers, columns),
tables that would not fit in memory, settings the run would ignore or cut, step
counts above ``coupling.max_steps``; cycle files read only as far as a run needs;
table lengths that are data, not compiled code; the tracking warnings."""

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from evcosim.cli import main
from evcosim.cycles import BUILT_IN, ROWS_BEYOND, load_cycle
from evcosim.drivers import cycle_tracker
from evcosim.errors import ConfigError
from evcosim.scenarios.build import build_model
from _connection import native_connection_file


def _run(args, capsys):
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _file(tmp_path, name, data: bytes):
    f = tmp_path / name
    f.write_bytes(data)
    return f


# --- cycle files -------------------------------------------------------------------
HEAD = b"time_s,speed_kmh\n0,0\n"


@pytest.mark.parametrize("body, line, words", [
    (HEAD + b"inf,0\n", 3, ["column 1 (time_s)", "inf is not finite"]),       # the time, not the speed
    (HEAD + b"1,nan\n", 3, ["column 2 (speed_kmh)", "nan is not finite"]),
    (HEAD + b"\n1,-5\n", 4, ["column 2 (speed_kmh)", "negative"]),            # the blank line counts
    (HEAD + b"1,2,3\n", 3, ["3 columns, the header has 2"]),
    (HEAD + b"1\n", 3, ["1 columns, the header has 2"]),
    (HEAD + b"1,abc\n", 3, ["column 2 (speed_kmh)", "'abc' is not a number"]),
    (HEAD + b"1,2\n1,3\n", 4, ["column 1 (time_s)", "does not increase"]),
    (HEAD + b"1,caf\xe9\n", 3, ["byte 6 of the line (0xe9) is not UTF-8 text"]),   # latin-1
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\xff\xfe", 1, ["not UTF-8 text"]),  # binary
    (b"", 1, ["empty"]),
    (b"t,v\n0,0\n", 1, ["lacks the columns"]),
])
def test_a_bad_cycle_file_is_one_line_naming_file_line_and_column(tmp_path, capsys, body, line, words):
    f = _file(tmp_path, "c.csv", body)
    code, out, err = _run(["run", "cycle", "--set", f"driver.cycle={f}", "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{f}:{line}:" in err
    for w in words:
        assert w in err


def test_an_error_far_into_a_long_file_names_its_line(tmp_path):
    t = np.arange(100_000.0)
    lines = [f"{a:g},{b:g}" for a, b in zip(t, 10 + 5 * np.sin(t / 50))]
    lines[70_000] = "70000,-1"
    f = _file(tmp_path, "c.csv", ("time_s,speed_kmh\n" + "\n".join(lines) + "\n").encode())
    with pytest.raises(ConfigError) as e:
        load_cycle(str(f))
    assert e.value.line == 70_002 and "negative" in str(e.value)
    # a run that ends before the bad row does not read it
    assert load_cycle(str(f), span=100.0).t[-1] < 200


def test_a_run_reads_the_cycle_only_as_far_as_it_needs_with_the_same_interpolant(tmp_path):
    t = np.arange(0.0, 20_000.0, 0.5)
    v = 10 + 8 * np.sin(t / 7) ** 2
    f = _file(tmp_path, "c.csv", ("time_s,speed_mps\n" + "\n".join(f"{a:.17g},{b:.17g}" for a, b in zip(t, v))
                                  + "\n").encode())
    whole, part = load_cycle(str(f)), load_cycle(str(f), span=30.0)
    assert whole.t.size == t.size
    assert part.t.size == 61 + ROWS_BEYOND
    np.testing.assert_array_equal(part.v, whole.v[:part.t.size])
    s = np.linspace(0.0, 30.0, 3001)
    # the driver follows the monotone cubic: over the span it is the whole file's
    assert np.max(np.abs(PchipInterpolator(part.t, part.v)(s) - PchipInterpolator(whole.t, whole.v)(s))) \
        < 1e-12


def test_blank_rows_are_skipped_and_the_speed_unit_converted(tmp_path):
    f = _file(tmp_path, "c.csv", b"time_s,speed_kmh\n0,0\n,\n\n1,36\n 2 , 72\n")
    c = load_cycle(str(f))
    np.testing.assert_array_equal(c.t, [0, 1, 2])
    np.testing.assert_allclose(c.v, [0, 10, 20], rtol=1e-15)


def test_the_table_length_is_data_not_compiled_code(tmp_path):
    """Two cycles of different lengths give the same generated module source, so the
    second one is not compiled again."""
    a = _file(tmp_path, "a.csv", b"time_s,speed_kmh\n0,0\n5,20\n10,0\n")
    b = _file(tmp_path, "b.csv", b"time_s,speed_kmh\n0,0\n1,3\n2,6\n3,9\n4,12\n8,20\n12,0\n")
    ma, mb = (build_model("cycle", [f"driver.cycle={x}"]) for x in (a, b))
    assert ma.assembly.n_p != mb.assembly.n_p
    assert ma.assembly.source() == mb.assembly.source()
    # and each block is found where the generated code looks for it
    for m in (ma, mb):
        p = m.assembly.params
        at = m.assembly.bounds_at
        for k, s in enumerate(m.assembly.subsystems):
            np.testing.assert_array_equal(p[int(p[at + k]):int(p[at + k + 1])], s.params)


# --- sizes -------------------------------------------------------------------------
def test_a_span_that_cannot_fit_in_memory_is_refused_with_figure_and_limit(tmp_path, capsys):
    code, out, err = _run(["run", "cycle", "--set", "scenario.t_end_s=1e12", "--out", str(tmp_path / "o")],
                          capsys)
    assert code == 2 and "Traceback" not in err
    assert "scenario.t_end_s" in err and "memory budget of 2.15e+09 B" in err and "1e+13 rows" in err
    f = _file(tmp_path, "long.csv", b"time_s,speed_mps\n0,0\n1e9,1\n")
    code, out, err = _run(["run", "cycle", "--set", f"driver.cycle={f}", "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "driver.cycle" in err and "the cycle's 1e+09 s" in err and "memory budget" in err


def test_the_memory_budget_comes_from_the_environment(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("EVCOSIM_MEMORY_BUDGET_BYTES", "1e5")
    code, out, err = _run(["run", "full-throttle", "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "memory budget of 1e+05 B" in err
    monkeypatch.setenv("EVCOSIM_MEMORY_BUDGET_BYTES", "lots")
    code, out, err = _run(["run", "full-throttle", "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "EVCOSIM_MEMORY_BUDGET_BYTES" in err


WEAK = ['scenario.coupling="weak"', "scenario.t_end_s=10"]


@pytest.mark.parametrize("settings, words", [
    # the step count is known before the run: refused up front, no hang
    (["coupling.vehicle_rate=10000000"], ["coupling.max_steps", "1e+10 communication steps", "max_steps = 10000000"]),
    (["coupling.macro_step_s=1e-7"], ["coupling.max_steps", "1e+08 communication steps"]),
    # within max_steps, but its history would not fit in memory
    (["coupling.macro_step_s=1e-7", "coupling.max_steps=1000000000"],
     ["coupling.macro_step_s", "coupling history", "memory budget"]),
])
def test_a_weak_run_too_long_for_its_limits_is_refused_before_it_starts(tmp_path, capsys, settings, words):
    args = ["run", "full-throttle", "--out", str(tmp_path / "o")]
    for s in WEAK + settings:
        args += ["--set", s]
    code, out, err = _run(args, capsys)
    assert code == 2 and "Traceback" not in err and err.count("\n") == 1
    for w in words:
        assert w in err


def test_a_connection_file_with_a_tiny_step_is_refused_before_it_starts(tmp_path, capsys):
    conn = tmp_path / "c.toml"
    conn.write_text('\n' + native_connection_file('step_s = 1e-9\nt_end_s = 0.5', vehicle='car'))
    code, out, err = _run(["cosim", str(conn)], capsys)
    assert code == 2 and "Traceback" not in err
    assert str(conn) in err and "cosim.max_steps" in err and "5e+08 communication steps" in err


# --- settings the run would ignore or cut ------------------------------------------
def _scenario(tmp_path, body):
    f = tmp_path / "s.toml"
    f.write_text('[scenario]\nname = "t"\nt_end_s = 2.0\n' + body)
    return str(f)


@pytest.mark.parametrize("body, key, line, allowed", [
    ('[coupling]\nscheme = "jacobi"\n', "coupling", 4, "scenario, solver, output"),   # a tight run
    ('[solver]\nmethod = "rk4"\nh_s = 5.0\n', "solver.h_s", 6, "(0, 2] s, or 0"),
    ('[solver]\nfirst_step_s = 3.0\n', "solver.first_step_s", 5, "(0, 2] s"),
    ('output_step_s = 2.5\n', "scenario.output_step_s", 4, "(0, 2] s"),
    ('coupling = "weak"\n[coupling]\nmacro_step_s = 2.5\n', "coupling.macro_step_s", 6, "(0, 2] s"),
    ('coupling = "weak"\n[coupling]\nadaptive = "defect"\nH_min_s = 0.5\nH_max_s = 0.1\n',
     "coupling.H_min_s", 7, "(0, 0.1] s"),
])
def test_a_setting_the_run_would_ignore_or_cut_is_refused_with_its_place(tmp_path, capsys, body, key, line,
                                                                          allowed):
    f = _scenario(tmp_path, body)
    code, out, err = _run(["run", f, "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "Traceback" not in err
    assert f"{f}:{line}: {key}" in err and allowed in err


def test_an_override_of_an_unused_section_is_blamed_on_the_override(tmp_path, capsys):
    code, out, err = _run(["run", "full-throttle", "--set", "coupling.scheme=jacobi", "--out",
                           str(tmp_path / "o")], capsys)
    assert code == 2
    assert err.startswith("evcosim: error: --set coupling.scheme=jacobi: coupling.scheme: section [coupling] is not used by")
    assert "coupling = 'tight'" in err


def test_a_weak_run_takes_its_coupling_section():
    m = build_model("full-throttle", ['scenario.coupling="weak"', 'coupling.scheme="jacobi"'])
    assert m.config["coupling"]["scheme"] == "jacobi" and m.config["coupling"]["max_steps"] == 10_000_000
    assert "coupling" not in build_model("full-throttle").config


# --- tracking warnings -------------------------------------------------------------
def test_standard_cycles_are_not_coarse_and_a_six_point_cycle_is():
    for name in BUILT_IN:
        c = load_cycle(name)
        assert cycle_tracker.smooth_departure_kmh(c.t, c.v, None, cycle_tracker.COARSE_INTERVAL_S) == 0.0
    t = np.array([0.0, 10, 20, 40, 50, 60])
    v = np.array([0.0, 30, 50, 50, 20, 0]) / 3.6
    d = cycle_tracker.smooth_departure_kmh(t, v)
    # independently: the monotone cubic against the straight lines on a fine grid
    s = np.linspace(0, 60, 60001)
    ref = np.max(np.abs(PchipInterpolator(t, v)(s) - np.interp(s, t, v))) * 3.6
    assert ref * 0.95 <= d <= ref
    w = cycle_tracker.tracking_warnings(t, v, {"tracking_share_outside_2kmh": 0.0, "tracking_max_abs_kmh": 0.5})
    assert len(w) == 1 and "coarse" in w[0] and f"{d:.3g} km/h" in w[0]
    # only the part the run covers counts
    assert cycle_tracker.smooth_departure_kmh(t, v, 10.0) < d
    # on a coarse cycle the share outside the band is the points' doing; an error they
    # do not explain still says the car could not follow
    w = cycle_tracker.tracking_warnings(t, v, {"tracking_share_outside_2kmh": 0.17, "tracking_max_abs_kmh": 3.7})
    assert len(w) == 1
    w = cycle_tracker.tracking_warnings(t, v, {"tracking_share_outside_2kmh": 0.3, "tracking_max_abs_kmh": 30.0})
    assert len(w) == 2 and "does not follow its cycle" in w[1]


@pytest.mark.parametrize("share, peak, warned", [
    (0.156, 20.0, True),     # us06 as it was reported: success without a word
    (0.06, 3.0, True),       # more than 5 % of the time outside the band
    (0.01, 11.0, True),      # a largest error above 10 km/h
    (0.05, 10.0, False),     # at the limits
    (0.0, 0.8, False),
])
def test_a_run_that_does_not_follow_its_cycle_says_so(share, peak, warned):
    c = load_cycle("udds")
    w = cycle_tracker.tracking_warnings(c.t, c.v, {"tracking_share_outside_2kmh": share,
                                                  "tracking_max_abs_kmh": peak})
    assert bool(w) == warned
    if warned:
        assert "does not follow its cycle" in w[0] and f"{share:.1%}" in w[0]


def test_a_fixed_step_run_longer_than_max_steps_is_refused_before_it_starts(tmp_path, capsys):
    code, out, err = _run(["run", "full-throttle", "--method", "rk4", "--set", "solver.h_s=1e-9",
                           "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "Traceback" not in err
    assert "--set solver.h_s=1e-9: solver.h_s:" in err and "1e+10 steps exceed max_steps = 10000000" in err


@pytest.mark.parametrize("settings, key", [
    (["solver.h_s=0.01"], "solver.h_s"),                                        # cvode-bdf takes no fixed step
    (WEAK + ["coupling.rtol=1e-3"], "coupling.rtol"),                           # not adaptive
    (WEAK + ["coupling.H_max_s=0.5"], "coupling.H_max_s"),
])
def test_a_key_the_run_would_ignore_is_refused(tmp_path, capsys, settings, key):
    args = ["run", "full-throttle", "--out", str(tmp_path / "o")]
    for s in settings:
        args += ["--set", s]
    code, out, err = _run(args, capsys)
    assert code == 2 and "Traceback" not in err
    given = next(s for s in settings if s.startswith(key + "="))
    assert f"--set {given}: {key}:" in err and "would be ignored" in err


def test_a_key_is_taken_where_the_run_uses_it():
    from evcosim.scenarios.build import refuse_unused
    m = build_model("full-throttle", ["solver.h_s=0.01"])
    refuse_unused(m, "rk4")
    with pytest.raises(ConfigError, match="solver.h_s"):
        refuse_unused(m)                        # cvode-bdf
    m = build_model("full-throttle", WEAK + ["solver.h_s=0.01", 'coupling.adaptive="defect"', "coupling.rtol=1e-3",
                                             'coupling.vehicle_method="rk4"'])
    refuse_unused(m)                            # a weak unit on rk4

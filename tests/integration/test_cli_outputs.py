"""What the commands write and where: output places checked before a run, a closed
standard output, damaged run folders given to ``plot``, the study's and
fmu-export's numeric options, run folder names and stale files, and the study's
diagram, tolerances and timing."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

import evcosim.simulate
import evcosim.study
from evcosim.cli import default_outdir, main, print_summary
from evcosim.fmi.cosim import CosimResult, write_csv
from evcosim.results.figures import FIGURES
from evcosim.results.writer import check_output_dir, check_output_file
from evcosim.scenarios.build import build_model
from evcosim.scenarios.loader import SOLVER
from evcosim.study import StudyRow, run_study, work_precision_figure

SHORT = ["--set", "scenario.t_end_s=0.5"]


def _run(args, capsys):
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _one_line(err):
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err


@pytest.fixture
def no_run(monkeypatch):
    """Any integration is a test failure: the place must be refused before it."""
    def fail(*a, **k):
        raise AssertionError("the run started although its output place is bad")
    monkeypatch.setattr(evcosim.simulate, "run_model", fail)


@pytest.fixture
def a_file(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("not a folder\n")
    return f


# -- output places ---------------------------------------------------------------------

@pytest.mark.parametrize("where, why", [
    ("file", "it is a file, not a folder"),
    ("under_file", "is a file, not a folder"),
    ("proc", "no file can be created in '/proc'"),      # unwritable for root too
])
def test_run_refuses_a_bad_output_folder_before_running(a_file, where, why, no_run, capsys):
    out = {"file": a_file, "under_file": a_file / "sub" / "run",
           "proc": "/proc/evcosim-no-such-place/run"}[where]
    code, _, err = _run(["run", "full-throttle", *SHORT, "--out", str(out)], capsys)
    assert code == 2
    _one_line(err)
    assert "--out" in err and str(out) in err and why in err


def test_default_output_folder_is_checked_too(tmp_path, monkeypatch, no_run, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").write_text("a file where the output folders go\n")
    code, _, err = _run(["run", "full-throttle", *SHORT], capsys)
    assert code == 2
    _one_line(err)
    assert "out/full-throttle" in err and "'out' is a file" in err


@pytest.mark.parametrize("where, why", [
    ("dir.fmu", "it is a folder, not a file"),          # an existing folder named like the FMU
    ("file", "it is a file, not a folder"),             # no .fmu suffix: a folder is meant
    ("under_file", "is a file, not a folder"),
    ("proc", "no file can be created in '/proc'"),
])
def test_fmu_export_refuses_a_bad_out_before_building(tmp_path, a_file, where, why, monkeypatch, capsys):
    import evcosim.fmi.export
    monkeypatch.setattr(evcosim.fmi.export, "build_fmu",
                        lambda *a, **k: pytest.fail("built although --out is bad"))
    (tmp_path / "dir.fmu").mkdir()
    out = {"dir.fmu": tmp_path / "dir.fmu", "file": a_file, "under_file": a_file / "p.fmu",
           "proc": "/proc/p.fmu"}[where]
    code, _, err = _run(["fmu-export", "powertrain", "--out", str(out)], capsys)
    assert code == 2
    _one_line(err)
    assert "--out" in err and str(out) in err and why in err


def _connection_file(tmp_path, output):
    f = tmp_path / "c.toml"
    f.write_text('connections = ["vehicle.omega_axle -> powertrain.omega_axle"]\n'
                 f'[cosim]\nstep_s = 0.01\nt_end_s = 0.1\noutput = "{output}"\n'
                 '[units.powertrain]\nnative = "powertrain"\n[units.vehicle]\nnative = "vehicle"\n')
    return f


def test_cosim_refuses_the_connection_files_output_before_loading_units(tmp_path, a_file, monkeypatch,
                                                                         capsys):
    import evcosim.fmi.cosim
    monkeypatch.setattr(evcosim.fmi.cosim, "native_unit", lambda *a, **k: pytest.fail("units loaded"))
    f = _connection_file(tmp_path, f"{a_file.name}/result.csv")
    code, _, err = _run(["cosim", str(f)], capsys)
    assert code == 2
    _one_line(err)
    assert f"{f}:5" in err and "cosim.output" in err and "a_file' is a file" in err


def test_cosim_refuses_a_folder_as_out(tmp_path, monkeypatch, capsys):
    import evcosim.fmi.cosim
    monkeypatch.setattr(evcosim.fmi.cosim, "native_unit", lambda *a, **k: pytest.fail("units loaded"))
    f = _connection_file(tmp_path, "r.csv")
    code, _, err = _run(["cosim", str(f), "--out", str(tmp_path)], capsys)
    assert code == 2
    _one_line(err)
    assert "--out" in err and "it is a folder, not a file" in err


def test_study_and_plot_refuse_bad_places(a_file, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(evcosim.study, "build_model", lambda *a, **k: pytest.fail("study started"))
    code, _, err = _run(["study", "--out", str(a_file)], capsys)
    assert code == 2 and "--out" in err and "it is a file" in err
    _one_line(err)
    run = tmp_path / "r"
    assert _run(["run", "full-throttle", *SHORT, "--out", str(run), "--quiet"], capsys)[0] == 0
    code, _, err = _run(["plot", str(run), "--to", str(a_file / "figs")], capsys)
    assert code == 2 and "--to" in err
    _one_line(err)


def test_write_result_from_python_refuses_a_bad_folder(a_file):
    from evcosim.errors import ConfigError
    from evcosim.results.writer import write_result
    r = evcosim.simulate.simulate("full-throttle", ["scenario.t_end_s=0.2"])
    with pytest.raises(ConfigError, match="a_file' is a file, not a folder"):
        write_result(r, a_file / "run")


def test_place_checks_leave_nothing_behind(tmp_path):
    target = tmp_path / "new" / "deeper"
    assert check_output_dir(target) == target
    assert check_output_file(tmp_path / "x.csv") == tmp_path / "x.csv"
    assert not (tmp_path / "new").exists()
    assert list(tmp_path.iterdir()) == []


# -- a closed standard output ------------------------------------------------------------

def test_closed_stdout_ends_quietly_after_the_files_are_written(tmp_path):
    out = tmp_path / "r"
    p = subprocess.Popen([sys.executable, "-m", "evcosim.cli", "run", "full-throttle", *SHORT, "--plot",
                          "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()                        # the reader has gone before the first line
    err = p.stderr.read().decode()
    code = p.wait(timeout=600)
    assert code == 1                        # as Python does on EPIPE, but without a word
    assert "Traceback" not in err and "BrokenPipe" not in err and "Exception ignored" not in err
    assert json.loads((out / "summary.json").read_text())["status"] == "success"
    assert (out / "timeseries.parquet").is_file() and (out / "currents.png").is_file()


# -- plot on damaged run folders ----------------------------------------------------------

@pytest.fixture(scope="module")
def run_folders(tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    for fmt in ("parquet", "csv"):
        assert main(["run", "full-throttle", *SHORT, "--format", fmt, "--out", str(base / fmt), "--quiet"]) == 0
    return base


def _copy(src, dst):
    import shutil
    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize("fmt, name, content, says", [
    ("csv", "summary.json", '{"scenario": {"name": ', "summary.json:1: damaged"),
    ("csv", "summary.json", "[1, 2]", "a JSON list, not an object"),
    ("csv", "summary.json", b"\xff\xfe\x00binary", "not UTF-8"),
    ("parquet", "timeseries.parquet", "time_s,a\n0,1\n", "not a readable Parquet file"),
    ("parquet", "timeseries.parquet", b"PAR1\x00\x00PAR1", "not a readable Parquet file"),
    ("csv", "timeseries.csv", "time_s [s],a [m]\n0,1\n1\n", "timeseries.csv:3: 1 field, the header names 2"),
    ("csv", "timeseries.csv", "time_s [s],a [m]\n0,1\n1,x\n", "timeseries.csv:3: 'x' is not a number"),
    ("csv", "timeseries.csv", "t [s],a [m]\n0,1\n1,2\n", "no time_s column"),
    ("csv", "timeseries.csv", "time_s [s],a [m]\n", "no data rows"),
    ("csv", "timeseries.csv", "", "empty file"),
])
def test_plot_refuses_a_damaged_run_folder_in_one_line(run_folders, tmp_path, capsys, fmt, name, content,
                                                       says):
    d = _copy(run_folders / fmt, tmp_path / "r")
    f = d / name
    f.write_bytes(content) if isinstance(content, bytes) else f.write_text(content)
    code, out, err = _run(["plot", str(d)], capsys)
    assert code == 2
    _one_line(err)
    assert name in err and says in err
    assert not list(d.glob("*.png"))


def test_plot_refuses_a_parquet_column_that_is_not_numbers(run_folders, tmp_path, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq
    d = _copy(run_folders / "parquet", tmp_path / "r")
    pq.write_table(pa.table({"time_s": [0.0, 1.0], "powertrain.Ia": ["a", "b"]}), d / "timeseries.parquet")
    code, _, err = _run(["plot", str(d)], capsys)
    assert code == 2 and "'powertrain.Ia'" in err
    _one_line(err)


# -- study and fmu-export options ---------------------------------------------------------

@pytest.mark.parametrize("args, option, says", [
    (["--rtols", "abc"], "--rtols", "expected a number, got 'abc'"),
    (["--rtols", "0"], "--rtols", "0.0 is out of range"),
    (["--rtols", "1e-3,nan"], "--rtols", "got nan"),
    (["--rtols", "1e-3,"], "--rtols", "expected a number, got ''"),
    (["--rtols", "0.5"], "--rtols", "0.5 is out of range"),
    (["--repeats", "0"], "--repeats", "got 0"),
    (["--methods", "cvode-bdf,euler"], "--methods", "unknown integrator 'euler'"),
])
def test_study_refuses_what_a_run_refuses_before_it_starts(args, option, says, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(evcosim.study, "build_model", lambda *a, **k: pytest.fail("study started"))
    code, _, err = _run(["study", *args, "--out", str(tmp_path)], capsys)
    assert code == 2
    _one_line(err)
    assert f"{option}: {says}" in err
    if option == "--rtols":     # the very range of the scenario schema's [solver] rtol
        assert SOLVER.by_key["rtol"].allowed() in err


def test_study_from_python_refuses_a_zero_tolerance():
    from evcosim.errors import ConfigError
    with pytest.raises(ConfigError, match=r"^rtols: 0\.0 is out of range"):
        run_study("full-throttle", methods=["cvode-bdf"], rtols=(0.0,))


@pytest.mark.parametrize("option, value, key", [
    ("--rtol", "nan", "solver.rtol"), ("--rtol", "0.5", "solver.rtol"), ("--atol", "-1", "solver.atol"),
    ("--atol", "inf", "solver.atol"), ("--max-step", "-5", "solver.max_step_s"),
])
def test_fmu_export_checks_numbers_against_the_solver_schema(option, value, key, tmp_path, monkeypatch,
                                                             capsys):
    import evcosim.fmi.export
    monkeypatch.setattr(evcosim.fmi.export, "build_fmu", lambda *a, **k: pytest.fail("built"))
    code, _, err = _run(["fmu-export", "powertrain", option, value, "--out", str(tmp_path / "p.fmu")], capsys)
    assert code == 2
    _one_line(err)
    assert f"{option}: " in err and SOLVER.by_key[key.split(".")[1]].allowed() in err


def test_params_refuses_an_unknown_section(capsys):
    code, out, err = _run(["params", "bogus"], capsys)
    assert code == 2 and out == ""
    _one_line(err)
    assert "no section 'bogus'" in err and "battery" in err and "solver" in err


# -- run folders ---------------------------------------------------------------------------

def test_default_folder_names_the_scenario_and_its_cycle(tmp_path):
    cyc = tmp_path / "commute.csv"
    cyc.write_text("time_s,speed_mps\n0,0\n1,1\n2,0\n")
    assert default_outdir(build_model("cycle")) .as_posix() == "out/cycle-udds"
    assert default_outdir(build_model("cycle", ["driver.cycle=hwfet"])).as_posix() == "out/cycle-hwfet"
    assert default_outdir(build_model("cycle", [f"driver.cycle={cyc}"])).as_posix() == "out/cycle-commute"
    assert default_outdir(build_model("full-throttle")).as_posix() == "out/full-throttle"


def test_run_prints_its_folder_last(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(["run", "cycle", "--set", "scenario.t_end_s=1.0"], capsys)
    assert code == 0, err
    assert out.strip().splitlines()[-1].strip() == "results in out/cycle-udds/"
    assert (tmp_path / "out" / "cycle-udds" / "summary.json").is_file()


def test_a_run_removes_what_an_earlier_run_left(tmp_path, capsys):
    d = tmp_path / "r"
    assert _run(["run", "full-throttle", *SHORT, "--plot", "--out", str(d), "--quiet"], capsys)[0] == 0
    assert (d / "currents.png").is_file()
    (d / "my_notes.png").write_text("a file of the user's")
    assert _run(["run", "full-throttle", "--set", "scenario.t_end_s=0.3", "--format", "csv", "--out", str(d),
                 "--quiet"], capsys)[0] == 0
    assert sorted(p.name for p in d.iterdir()) == ["my_notes.png", "summary.json", "timeseries.csv"]
    code, out, err = _run(["plot", str(d)], capsys)
    assert code == 0, err
    from evcosim.results.writer import read_result
    t, *_ = read_result(d)
    assert t[-1] == pytest.approx(0.3)          # the later run's series, not the earlier one's


def test_plot_removes_figures_that_do_not_apply(run_folders, tmp_path, capsys):
    d = _copy(run_folders / "parquet", tmp_path / "r")
    (d / "cycle_tracking.png").write_bytes(b"left by a cycle run")
    assert _run(["plot", str(d)], capsys)[0] == 0
    assert not (d / "cycle_tracking.png").exists() and (d / "currents.png").is_file()


# -- cosmetics ------------------------------------------------------------------------------

def test_cosim_csv_names_its_time_column_as_a_run_does(tmp_path):
    res = CosimResult(t=np.array([0.0, 0.5]), columns={"vehicle.V": np.array([0.0, 1.0])},
                      units={"vehicle.V": "m/s"}, scheme="jacobi", step=0.5)
    header = write_csv(res, tmp_path / "c.csv").read_text().splitlines()[0]
    assert header == "time_s [s],vehicle.V [m/s]"


def test_summary_lines_have_no_trailing_space(capsys):
    s = {"scenario": {"name": "x"}, "status": "success", "figures": {"t_0_100kmh_s": None, "top_speed_kmh": 50.0},
         "solver": dict(method="rk4", n_steps=1, n_rejected=0, n_rhs=4, n_jac=0, wall_time_s=0.0)}
    print_summary(s)
    lines = capsys.readouterr().out.splitlines()
    assert any(ln.endswith("not reached") for ln in lines)
    assert all(ln == ln.rstrip() for ln in lines)


def test_tracking_figure_is_titled_with_the_cycle():
    import matplotlib.pyplot as plt
    t = np.linspace(0.0, 10.0, 11)
    cols = {"driver.v_target": t * 0.5, "vehicle.speed_kmh": t * 1.7}
    fig, ax = plt.subplots()
    try:
        assert FIGURES["cycle_tracking"](t, cols, {}, ax, {"scenario": {"cycle": "hwfet"}})
        assert ax.get_title().startswith("hwfet")
    finally:
        plt.close(fig)


# -- the study: diagram, tolerances, timing -------------------------------------------------

def test_work_precision_diagram_tells_13_series_apart_and_keeps_the_legend_off_the_points():
    methods = [f"m{k}" for k in range(13)]
    rows = [StudyRow(m, f"rtol={r:g}", "success", (k + 1) * r ** -0.2, 10, 0, 40, r * (k + 1), 0.0, 1.0)
            for k, m in enumerate(methods) for r in (1e-3, 1e-5)]
    fig = work_precision_figure(rows)
    try:
        ax = fig.axes[0]
        styles = {(ln.get_color(), ln.get_marker()) for ln in ax.get_lines()}
        assert len(ax.get_lines()) == 13 and len(styles) == 13
        fig.canvas.draw()
        leg, box = ax.get_legend().get_window_extent(), ax.get_window_extent()
        assert leg.x0 >= box.x1                    # entirely right of the axes
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)


def test_study_error_falls_as_the_tolerance_tightens():
    """With atol held at the scenario's scales the error stalled (cvode-bdf 6.1e-4 at
    rtol 1e-7 and 5.8e-4 at 1e-9); atol now tightens with rtol. The reference's own
    estimated error stays well below every error it measures."""
    rows, ref = run_study("full-throttle", methods=["cvode-bdf", "radau"], rtols=(1e-5, 1e-7, 1e-9), repeats=1)
    for m in ("cvode-bdf", "radau"):
        err = [r.error for r in rows if r.method == m]
        assert all(r.status == "success" for r in rows)
        assert err[1] < err[0] / 2 and err[2] < err[1] / 10, (m, err)
    est = ref.summary["study_reference"]["error_estimate"]
    assert 0 < est < min(r.error for r in rows) / 10
    assert "atol=0.001" in rows[-1].setting       # rtol 1e-9 below the scenario's 1e-6


def test_study_times_no_warm_up(monkeypatch):
    """A first call per integrator that costs 0.3 s (as a compilation would) does not
    reach the timed figures."""
    real, seen, calls = evcosim.study.run_model, set(), []

    def slow_first(model, method=None, options=None, **kw):
        calls.append(method)
        if (method, options.rtol) not in seen:
            seen.add((method, options.rtol))
            time.sleep(0.3)
        return real(model, method=method, options=options, **kw)

    monkeypatch.setattr(evcosim.study, "run_model", slow_first)
    rows, _ = run_study("full-throttle", ["scenario.t_end_s=0.5"], methods=["cvode-bdf"], rtols=(1e-4, 1e-6),
                        repeats=2)
    assert len(calls) == 2 + 2 * (1 + 2)      # two references, then warm-up + 2 timed per setting
    assert all(r.wall_ms < 300.0 for r in rows), [r.wall_ms for r in rows]

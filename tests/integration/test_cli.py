"""The command line: default run, overrides, plots, and every bad-input case."""

import json
import subprocess
import sys

import pytest

from evcosim.cli import main


def _run(args, capsys):
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_default_run_writes_results_and_summary(tmp_path, capsys):
    code, out, err = _run(["run", "--out", str(tmp_path / "r"), "--quiet"], capsys)
    assert code == 0, err
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["scenario"]["name"] == "cycle" and s["scenario"]["cycle"] == "udds"
    assert (tmp_path / "r" / "timeseries.parquet").is_file()
    for key in ("peak_motor_torque_Nm", "energy_use_Wh_per_km", "tracking_rms_kmh", "soc_final"):
        assert key in s["figures"]
    assert s["solver"]["n_steps"] > 0 and s["evcosim_version"]


def test_override_reaches_the_model(tmp_path, capsys):
    code, out, err = _run(["run", "full-throttle", "--set", "battery.soc0=0.4", "--format", "csv",
                           "--out", str(tmp_path / "r")], capsys)
    assert code == 0, err
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["figures"]["soc_initial"] == pytest.approx(0.4)
    assert s["parameters"]["battery"]["soc0"] == 0.4
    assert (tmp_path / "r" / "timeseries.csv").is_file()
    assert "peak motor torque" in out


def test_plot_command_writes_the_figure_set(tmp_path, capsys):
    assert _run(["run", "full-throttle", "--out", str(tmp_path / "r"), "--quiet"], capsys)[0] == 0
    code, out, err = _run(["plot", str(tmp_path / "r")], capsys)
    assert code == 0, err
    names = {p.stem for p in (tmp_path / "r").glob("*.png")}
    for n in ("torque_power_vs_speed", "currents", "battery_current_voltage", "battery_power", "soc",
              "speeds", "pedals", "duty_cycles", "u0"):
        assert n in names


def _scenario(tmp_path, body):
    f = tmp_path / "s.toml"
    f.write_text('[scenario]\nname = "t"\nt_end_s = 1.0\n' + body)
    return str(f)


@pytest.mark.parametrize("body, key, line", [
    ("[battery]\nfoo = 1\n", "battery.foo", 5),                       # unknown key
    ("[battery]\nR0_cell_ohm = \"abc\"\n", "battery.R0_cell_ohm", 5),  # wrong type
    ("[motor]\nRa_ohm = -0.5\n", "motor.Ra_ohm", 5),                   # negative resistance
    ("[battery]\nsoc0 = 1.5\n", "battery.soc0", 5),                    # SOC outside [0, 1]
    ("[wheels]\nx = 1\n", "wheels", 4),                                # unknown section
])
def test_bad_scenario_values_name_key_file_and_line(tmp_path, capsys, body, key, line):
    path = _scenario(tmp_path, body)
    code, out, err = _run(["run", path, "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert key in err and f"s.toml:{line}" in err and "allowed" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_bad_override_names_the_option(tmp_path, capsys):
    code, out, err = _run(["run", "full-throttle", "--set", "motor.Ra_ohm=-1", "--out", str(tmp_path)], capsys)
    assert code == 2 and "--set" in err and "motor.Ra_ohm" in err


@pytest.mark.parametrize("content, line", [
    ("time_s,speed_mps\n0,0\n1,1\n1,2\n", 4),        # non-monotonic time
    ("t,v\n0,0\n1,1\n", 1),                          # missing columns
    ("time_s,speed_mps\n0,0\n1,abc\n", 3),           # not a number
])
def test_bad_cycle_file_names_file_and_line(tmp_path, capsys, content, line):
    cyc = tmp_path / "c.csv"
    cyc.write_text(content)
    code, out, err = _run(["run", "cycle", "--set", f"driver.cycle={cyc}", "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert f"c.csv:{line}" in err and "Traceback" not in err


def test_solver_failure_keeps_partial_results(tmp_path, capsys):
    code, out, err = _run(["run", "full-throttle", "--method", "rosenbrock23", "--set", "solver.max_steps=20",
                           "--out", str(tmp_path / "r"), "--quiet"], capsys)
    assert code == 1
    assert "failed at t =" in err and "partial results" in err
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["status"] == "failed" and 0 < s["t_reached_s"] < 10


def test_inaccurate_run_is_flagged_by_the_energy_audit(tmp_path, capsys):
    """RK4 far above its stability limit stays bounded (the tyre force saturates) but
    the audit sees that the energy does not add up."""
    code, out, err = _run(["run", "full-throttle", "--method", "rk4", "--set", "solver.h_s=0.02",
                           "--out", str(tmp_path / "r")], capsys)
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["energy_audit"]["relative_residual"] > 1e-2
    assert any("energy audit" in w for w in s["warnings"])
    assert "warning" in out


def test_real_process_exit_code_and_no_traceback(tmp_path):
    p = subprocess.run([sys.executable, "-m", "evcosim.cli", "run", "full-throttle", "--set", "battery.soc0=2",
                        "--out", str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 2
    assert "battery.soc0" in p.stderr and "Traceback" not in p.stderr

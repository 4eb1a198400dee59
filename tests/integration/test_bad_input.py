"""A corpus of hostile inputs run through the command line's ``main``: each ends in
exit code 2 and one line on standard error (no traceback) that names the file (or
the override), the line and the full key, and says what is allowed."""

import re

import numpy as np
import pytest

from evcosim.cli import main
from evcosim.errors import ConfigError
from evcosim.results.writer import read_result
from evcosim.simulate import simulate
from _connection import native_connection_file


def _refused(args, capsys, *names, absent=()):
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for n in names:
        assert n in err, err
    for n in absent:
        assert n not in err, err
    return err


HEAD = '[scenario]\nname = "t"\nt_end_s = 1.0\n'


# (file text, what the message must name, line); every scenario starts with HEAD (lines 1-3)
SCENARIO_FILES = [
    (HEAD + "# caf\xe9\n", ["not UTF-8", "byte 0xe9"], 4),                   # a latin-1 comment
    (HEAD + "[solver]\nmethod = \"euler\"\n", ["solver.method", "'euler'", "'rk4'", "'cvode-bdf'"], 5),
    (HEAD + "[vehicle]\ncg_to_front_m = 5.0\n", ["vehicle.cg_to_front_m", "wheelbase_m", "allowed"], 5),
    (HEAD + "[vehicle]\nwheelbase_m = 1.0\n", ["vehicle.cg_to_front_m", "1.0 m"], 4),  # the default is now behind
    ('[scenario]\nname = "../up"\nt_end_s = 1.0\n', ["scenario.name", "'../up'", "plain file name"], 2),
    ('[scenario]\nname = "/tmp/abs"\nt_end_s = 1.0\n', ["scenario.name", "plain file name"], 2),
    ('[scenario]\nname = "a/b"\nt_end_s = 1.0\n', ["scenario.name"], 2),
    (HEAD + "[battery]\nsoc_min = 0.9\nsoc_max = 0.5\n", ["battery.soc_min", "soc_max"], 5),
    (HEAD + "[battery]\nsoc0 = 0.5\nsoc_min = 0.6\n", ["battery.soc0", "soc_min"], 5),
    (HEAD + "[battery]\nocv_soc = [0.0, 0.1, 0.25, 0.2, 0.75, 0.9, 1.0]\n", ["battery.ocv_soc", "increase"], 5),
    (HEAD + "[battery]\nocv_soc = [0.0, 1.0]\n", ["battery.ocv_cell_V", "equal lengths"], 4),
    (HEAD + "[pedals]\nschedule = \"table\"\npoints = [\n  [0.0, 0.5, 0.0],\n  [1.0, 0.5, 0.0],\n"
     "  [0.5, 0.5, 0.0],\n]\n", ["pedals.points", "row 3", "does not increase"], 9),
    (HEAD + "[pedals]\nschedule = \"table\"\npoints = [[0.0, 0.5, 0.0],\n  [1.0, 1.5, 0.0]]\n",
     ["pedals.points", "row 2", "[0, 1]"], 7),
    (HEAD + "[pedals]\nschedule = \"table\"\npoints = [[0.0, 0.5, 0.0],\n  [1.0, \"x\", 0.0]]\n",
     ["pedals.points", "row 2", "expected a number"], 7),
    (HEAD + "[pedals]\npoints = [[0.0, 0.5, 0.0]]\n", ["pedals.points", "schedule = 'table'"], 5),
    ('[scenario]\nname = "t"\n', ["scenario.t_end_s", "pedal schedule"], 1),
    (HEAD + "[battery]\nocv_cell_V = [3.5, 3.6, 3.7, 3.8, 3.9, 4.0, nan]\n", ["battery.ocv_cell_V", "item 7"], 5),
    (HEAD + "coupling = \"weak\"\n[coupling]\nvehicle_method = \"euler\"\n", ["coupling.vehicle_method", "'rk4'"], 6),
]


@pytest.mark.parametrize("text, names, line", SCENARIO_FILES)
def test_bad_scenario_file(tmp_path, capsys, text, names, line):
    path = tmp_path / "s.toml"
    path.write_bytes(text.encode("latin-1"))
    _refused(["run", str(path), "--out", str(tmp_path / "o")], capsys, f"s.toml:{line}:", *names)
    assert not (tmp_path / "o").exists()


def test_binary_scenario_file(tmp_path, capsys):
    path = tmp_path / "b.toml"
    path.write_bytes(b"[scenario]\n\x00\x01\xff\xfe binary")
    _refused(["run", str(path), "--out", str(tmp_path / "o")], capsys, "b.toml:2:", "binary", "not UTF-8")


@pytest.mark.parametrize("sets, names", [
    (["battery.soc0=2"], ["--set battery.soc0=2: battery.soc0", "[0.0, 1.0]"]),
    (["vehicle.cg_to_front_m=3"], ["--set vehicle.cg_to_front_m=3: vehicle.cg_to_front_m", "wheelbase"]),
    (["pedals.schedule=table", "pedals.points=[[0, 0, 0], [1, 2, 0]]"],
     ["--set pedals.points=[[0, 0, 0], [1, 2, 0]]: pedals.points", "row 2 [1.0, 2.0, 0.0]"]),
    (["pedals.schedule=table", "pedals.points=[[0, 0, 0], [1, 'x', 0]]"], ["--set pedals.points", "row 2"]),
    (["solver.method=euler"], ["--set solver.method=euler: solver.method", "'rk4'"]),
    (["wheels.x=1"], ["--set wheels.x=1: wheels", "allowed"]),
    (["battery=1"], ["--set battery=1", "section.key=value"]),
    (["scenario.name=../../etc"], ["--set scenario.name=../../etc: scenario.name", "plain file name"]),
    (["scenario.t_end_s=0"], ["--set scenario.t_end_s=0: scenario.t_end_s"]),
])
def test_bad_override_names_the_override_not_the_built_in_file(tmp_path, capsys, sets, names):
    args = ["run", "full-throttle", "--out", str(tmp_path / "o")]
    for s in sets:
        args += ["--set", s]
    _refused(args, capsys, *names, absent=["full-throttle.toml"])


def test_unknown_method_option(tmp_path, capsys):
    _refused(["run", "full-throttle", "--method", "euler", "--out", str(tmp_path)], capsys,
             "--method", "'euler'", "rk4")


def test_params_unknown_section_and_allowed_values(capsys):
    _refused(["params", "bogus"], capsys, "'bogus'", "battery", "solver", "pedals")
    assert main(["params", "battery"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"soc0 .*\n\s+allowed: float in \[0\.0, 1\.0\]", out)
    assert "allowed: 'error' | 'stop'" in out
    assert main(["params", "solver"]) == 0
    out = capsys.readouterr().out
    assert "allowed: float in [1e-14, 0.1]" in out and "'cvode-bdf'" in out and "int in [1, inf)" in out


CONNECTION = native_connection_file('scheme = "jacobi"\nstep_s = 0.01\nt_end_s = 0.05')


# (edit of the connection file, what the message must name, line, what it must not name)
CONNECTION_CASES = [
    (("step_s = 0.01", "step_s = 0"), ["cosim.step_s", "(0.0, inf) s"], 7, ["cosim.H", "coupling"]),
    (("step_s = 0.01", "step_s = \"fast\""), ["cosim.step_s", "'fast'", "number"], 7, []),
    (("step_s = 0.01", "step_s = true"), ["cosim.step_s"], 7, []),
    (("t_end_s = 0.05", "t_end_s = nan"), ["cosim.t_end_s"], 8, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\norder = 1.5"), ["cosim.order", "integer"], 9, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\norder = 5"), ["cosim.order", "[0, 2]"], 9, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\nrtol = -1"), ["cosim.rtol", "out of range"], 9, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\nH_max = 0"), ["cosim.H_max", "(0.0, inf) s"], 9, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\nmax_iterations = 0"), ["cosim.max_iterations"], 9, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\nsequence = [\"driver\"]"), ["cosim.sequence", "every unit"], 9,
     ["gs_order"]),
    (('native = "vehicle"', 'native = "motor"'), ["units.vehicle.native", "'motor'", "powertrain", "car"], 14, []),
    (('native = "vehicle"', 'native = 3'), ["units.vehicle.native"], 14, []),
    (('native = "vehicle"', 'fmu = 3'), ["units.vehicle.fmu"], 14, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\nset = [\"battery.soc0=2\"]"), ["battery.soc0", "[0.0, 1.0]"], 9,
     ["full-throttle.toml", "--set"]),
    (("t_end_s = 0.05", "t_end_s = 0.05\nset = [\"vehicle.cg_to_front_m=9\"]"), ["vehicle.cg_to_front_m"], 9,
     ["full-throttle.toml"]),
    (("t_end_s = 0.05", "t_end_s = 0.05\nset = [\"battery\"]"), ["section.key=value"], 9, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\nset = [1]"), ["cosim.set"], 9, []),
    (("t_end_s = 0.05", "t_end_s = 0.05\nscenario = \"nowhere\""), ["cosim.scenario", "'nowhere'"], 9, []),
    (('scheme = "jacobi"', "scheme = 3"), ["cosim.scheme"], 6, []),
    ((CONNECTION[:CONNECTION.index("\n\n")], "connections = 5"), ["connections", "a list"], 1, []),
]


@pytest.mark.parametrize("edit, names, line, absent", CONNECTION_CASES)
def test_bad_connection_file(tmp_path, capsys, edit, names, line, absent):
    old, new = edit
    assert old in CONNECTION
    path = tmp_path / "c.toml"
    path.write_text(CONNECTION.replace(old, new, 1))
    _refused(["cosim", str(path)], capsys, f"c.toml:{line}:", *names, absent=absent)


def test_binary_connection_file(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_bytes(CONNECTION.encode() + b"# \xff\xfe\n")
    _refused(["cosim", str(path)], capsys, "c.toml:18:", "not UTF-8", "byte 0xff")


def test_python_api_names_the_override_as_given():
    with pytest.raises(ConfigError) as exc:
        simulate("full-throttle", "battery.soc0=2")
    msg = str(exc.value)
    assert msg.startswith("override battery.soc0=2: battery.soc0:") and "--set" not in msg
    with pytest.raises(ConfigError, match="override 5 is not a string"):
        simulate("full-throttle", [5])
    with pytest.raises(ConfigError, match="method: unknown integrator 'euler'.*rk4"):
        simulate("full-throttle", method="euler")
    with pytest.raises(ConfigError, match=r"rtol=-1: solver.rtol: -1.0 is out of range .*1e-14"):
        simulate("full-throttle", rtol=-1)
    with pytest.raises(ConfigError, match=r"h='big': solver.h_s: expected a number"):
        simulate("full-throttle", h="big")
    with pytest.raises(ConfigError, match="unknown solver option 'tol'.*rtol"):
        simulate("full-throttle", tol=1e-3)


def test_python_api_single_override_time_column_and_write(tmp_path):
    r = simulate("full-throttle", "scenario.t_end_s=0.5", method="rk4", h=1e-3)
    assert r.ok and r.summary["scenario"]["overrides"] == ["scenario.t_end_s=0.5"]
    assert r.t[-1] == pytest.approx(0.5)
    assert r["time_s"] is r.t and "time_s" in r and r.keys()[0] == "time_s"
    with pytest.raises(KeyError, match="no column 'nope'; the columns are time_s, "):
        r["nope"]
    for fmt in ("csv", "parquet"):
        out = r.write(tmp_path / fmt, format=fmt)
        t, cols, units, summary = read_result(out)
        np.testing.assert_array_equal(t, r["time_s"])
        np.testing.assert_array_equal(cols["vehicle.V"], r["vehicle.V"])
        assert units["vehicle.V"] == "m/s" and summary["status"] == "success"

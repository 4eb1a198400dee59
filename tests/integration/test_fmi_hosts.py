"""The exported FMUs outside the project: FMPy's validation of the model
descriptions, a C host that loads, steps and frees them (no Python of its own,
evcosim taken from the FMU's resources), libcosim as an external FMI master
(with and without the master's re-read of feedthrough outputs), and the refusal
of files that are not FMUs and of unusable export places."""

import math
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from evcosim.cli import main
from evcosim.fmi.cosim import cosimulate, native_unit, run_connection_file
from evcosim.fmi.export import build_fmu
from _connection import PAIRS as CONNECTIONS, native_connection_file

HERE = Path(__file__).resolve().parent
#: a binary-exact macro step: an external master's communication times (libcosim counts
#: integer nanoseconds) are then the project master's to the bit, also at the pedal
#: schedule's kinks (with H = 0.01 they differ by an ulp there, and the runs by 3e-7)
H_EXACT = 2.0 ** -7


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmus")
    return {("full-throttle", r): build_fmu(r, "full-throttle", dest=d / f"ft_{r}.fmu")
            for r in ("car", "powertrain")} | \
           {("pedal-cycle", r): build_fmu(r, "pedal-cycle", dest=d / f"pc_{r}.fmu")
            for r in ("driver", "powertrain", "car")}


def _vr(path):
    from fmpy import read_model_description
    return {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


# --- model descriptions -------------------------------------------------------------
def test_fmpy_validates_every_exported_fmu(fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu
    from evcosim.scenarios.build import build_model
    from evcosim.scenarios.loader import COUPLING
    for (scenario, role), path in fmus.items():
        assert validate_fmu(str(path)) == [], (scenario, role)
        md = read_model_description(str(path))
        model = build_model(scenario)
        de = md.defaultExperiment
        assert float(de.startTime) == 0.0
        assert float(de.stopTime) == model.t_end > 0
        # a tight scenario has no [coupling] section: the key's default is the step
        assert float(de.stepSize) == model.config.get("coupling", {}).get(
            "macro_step_s", COUPLING.by_key["macro_step_s"].default)
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs}
        units = {u.name: u.baseUnit for u in md.unitDefinitions}
        # every unit used has its SI definition
        assert {v.unit for v in md.modelVariables if v.unit} <= set(units)
    units = {u.name: u.baseUnit for u in read_model_description(
        str(fmus[("full-throttle", "powertrain")])).unitDefinitions}
    assert (units["N m"].kg, units["N m"].m, units["N m"].s) == (1, 2, -2)
    assert (units["V"].kg, units["V"].m, units["V"].s, units["V"].A) == (1, 2, -3, -1)
    assert units["rpm"].rad == 1 and units["rpm"].s == -1
    assert float(units["rpm"].factor) == pytest.approx(2 * math.pi / 60, rel=1e-15)
    car = {u.name: u.baseUnit for u in read_model_description(
        str(fmus[("full-throttle", "car")])).unitDefinitions}
    assert float(car["km/h"].factor) == pytest.approx(1 / 3.6, rel=1e-15)
    assert car["km/h"].m == 1 and car["km/h"].s == -1


# --- a C host ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (gcc or cc) to build the C test host")
    import fmpy
    exe = tmp_path_factory.mktemp("host") / "fmi_c_host"
    subprocess.run([cc, "-O1", "-I", str(Path(fmpy.__file__).parent / "c-code"), "-o", str(exe),
                    str(HERE / "fmi_c_host.c"), "-ldl"], check=True)
    return exe


def _run_c_host(exe, fmu, where, inputs, outputs, H, n, runs=1, env=None):
    from fmpy import read_model_description
    md = read_model_description(str(fmu))
    d = where / Path(fmu).stem
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    vr = _vr(fmu)
    cmd = [str(exe), str(d), md.coSimulation.modelIdentifier, md.guid, repr(H), str(n),
           ",".join(f"{vr[k]}={v!r}" for k, v in inputs.items()), ",".join(str(vr[o]) for o in outputs),
           str(runs)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "freed" in run.stderr and "corrupted" not in run.stderr
    data = np.loadtxt(run.stdout.splitlines()).reshape(runs, n + 1, 1 + len(outputs))
    return data


def _native_held(role, scenario, inputs, outputs, H, n):
    """The native unit stepped with the same held inputs and communication times."""
    u = native_unit(role, scenario)
    u.setup(0.0)
    u_vec = np.array([[inputs.get(i, 0.0)] for i in u.inputs])
    u.set_inputs(0.0, u_vec)            # as the host sets them in initialisation mode
    rows = [u.get_outputs()]
    for k in range(1, n + 1):
        u.set_inputs((k - 1) * H, u_vec)
        u.do_step((k - 1) * H, H)
        rows.append(u.get_outputs())
    rows = np.array(rows)
    return np.column_stack([rows[:, u.outputs.index(o)] for o in outputs])


def test_c_host_runs_the_car_fmu_without_evcosim_installed(fmus, c_host, tmp_path):
    """No libpython preloaded, no PYTHONPATH, evcosim from the FMU's own resources
    (its copy lands in the cache folder given); two instances one after the other
    in one process; the process exits cleanly after fmi2FreeInstance."""
    from evcosim._cache import FINGERPRINT
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD")}
    env.update(EVCOSIM_FMU_SOURCE="bundled", EVCOSIM_CACHE_DIR=str(tmp_path / "cache"))
    inputs, outputs, H, n = {"T_axle": 500.0}, ["V", "s", "omega_axle"], 0.01, 50
    data = _run_c_host(c_host, fmus[("full-throttle", "car")], tmp_path, inputs, outputs, H, n, runs=2,
                       env=env)
    assert (tmp_path / "cache" / FINGERPRINT / "fmu-source" / "evcosim" / "fmi" / "slave.py").is_file()
    assert np.array_equal(data[0], data[1])                      # a second instance repeats the first
    ref = _native_held("vehicle", "full-throttle", inputs, outputs, H, n)
    assert np.allclose(data[0][:, 0], np.arange(n + 1) * H, rtol=0, atol=1e-12)
    assert ref[-1, 0] > 0.2                                      # the car has moved
    for j, o in enumerate(outputs):
        assert _rel(data[0][:, 1 + j], ref[:, j]) <= 1e-12, o


def test_c_host_runs_the_powertrain_fmu(fmus, c_host, tmp_path):
    """A unit with direct feedthrough: inputs set before every step."""
    inputs, outputs, H, n = {"gas": 1.0, "brake": 0.0, "omega_axle": 20.0}, ["T_axle", "I_batt", "wm"], 0.01, 20
    data = _run_c_host(c_host, fmus[("full-throttle", "powertrain")], tmp_path, inputs, outputs, H, n)
    ref = _native_held("powertrain", "full-throttle", inputs, outputs, H, n)
    assert ref[-1, 0] > 100.0
    for j, o in enumerate(outputs):
        assert _rel(data[0][:, 1 + j], ref[:, j]) <= 1e-12, o


# --- an external master: libcosim ----------------------------------------------------
def _libcosim_run(fmus, scenario, H, T, observed):
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(int(round(H * 1e9)))
    idx, vr = {}, {}
    for name, role in (("driver", "driver"), ("powertrain", "powertrain"), ("vehicle", "car")):
        path = fmus[(scenario, role)]
        idx[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
        vr[name] = _vr(path)
    for a, b in CONNECTIONS:
        (ua, oa), (ub, ib) = a.split("."), b.split(".")
        assert ex.connect_real_variables(idx[ua], vr[ua][oa], idx[ub], vr[ub][ib]) == 0
    obs = CosimObserver.create_time_series()
    ex.add_observer(obs)
    for k in observed:
        u, o = k.split(".")
        obs.start_time_series(idx[u], vr[u][o], CosimVariableType.REAL)
    assert ex.simulate_until(int(round(T * 1e9)))
    n = int(round(T / H))
    out = {}
    for k in observed:
        u, o = k.split(".")
        times, _, values = obs.time_series_real_samples(idx[u], vr[u][o], 0, n + 1)
        out[k] = (np.array(times) * 1e-9, np.array(values))
    return out


def test_libcosim_runs_the_fmus_as_the_project_master_does(fmus):
    """libcosim's fixed-step master (Jacobi, inputs held) on the three FMUs of the
    pedal cycle agrees with the native units under the project's master with
    refresh_feedthrough off to the last bit (measured: 0.0). With the re-read on,
    the states are the same but the feedthrough outputs at the communication
    points differ (by about 1 %: the master re-reads them with the new inputs)."""
    pytest.importorskip("libcosimpy")
    T = 2.0
    states = ["vehicle.V", "vehicle.s", "powertrain.T_axle"]
    feedthrough = ["powertrain.I_batt", "powertrain.Pm"]
    ext = _libcosim_run(fmus, "pedal-cycle", H_EXACT, T, states + feedthrough)
    runs = {refresh: cosimulate([native_unit(r, "pedal-cycle") for r in ("driver", "powertrain", "vehicle")],
                                CONNECTIONS, step=H_EXACT, t_end=T, scheme="jacobi", order=0,
                                refresh_feedthrough=refresh) for refresh in (False, True)}
    assert runs[False]["vehicle.V"][-1] > 0.1                 # the pedal has moved the car
    for k in states + feedthrough:
        t, v = ext[k]
        j = np.searchsorted(runs[False].t, t - 1e-12)
        assert np.allclose(runs[False].t[j], t, rtol=0, atol=1e-12) and t.size >= 255
        assert _rel(v, runs[False][k][j]) <= 1e-14, k
        if k in states:
            assert _rel(v, runs[True][k][j]) <= 1e-14, k
        else:
            assert _rel(v, runs[True][k][j]) > 1e-3, k


# --- connection-file key -------------------------------------------------------------
CONN_TEXT = native_connection_file('scheme = "jacobi"\norder = 0\nstep_s = 0.0078125\nt_end_s = 1.5\nscenario = "pedal-cycle"')


def test_connection_file_refresh_feedthrough(tmp_path, capsys):
    runs = {}
    for value in ("true", "false", None):
        f = tmp_path / f"c_{value}.toml"
        f.write_text(CONN_TEXT.replace("order = 0", f"order = 0\nrefresh_feedthrough = {value}")
                     if value else CONN_TEXT)
        runs[value], _ = run_connection_file(f)
    assert np.array_equal(runs[None]["powertrain.Pm"], runs["true"]["powertrain.Pm"])   # the default
    direct = cosimulate([native_unit(r, "pedal-cycle") for r in ("driver", "powertrain", "vehicle")],
                        CONNECTIONS, step=H_EXACT, t_end=1.5, scheme="jacobi", order=0,
                        refresh_feedthrough=False)
    assert np.array_equal(runs["false"]["powertrain.Pm"], direct["powertrain.Pm"])
    assert _rel(runs["false"]["powertrain.Pm"], runs["true"]["powertrain.Pm"]) > 1e-3
    bad = tmp_path / "bad.toml"
    bad.write_text(CONN_TEXT.replace("order = 0", "order = 0\nrefresh_feedthrough = 1"))
    assert main(["cosim", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"{bad}:8: cosim.refresh_feedthrough: got 1 (allowed: true, false)" in err


# --- bad FMU files and export places -------------------------------------------------
def _broken_fmus(fmus, d):
    (d / "text.fmu").write_text("not a zip archive\n")
    zipfile.ZipFile(d / "empty.fmu", "w").close()
    with zipfile.ZipFile(fmus[("full-throttle", "car")]) as src, \
            zipfile.ZipFile(d / "invalid.fmu", "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":       # the initial unknowns dropped
                text = data.decode()
                a, b = text.index("<InitialUnknowns>"), text.index("</InitialUnknowns>")
                data = (text[:a] + text[b + len("</InitialUnknowns>"):]).encode()
            dst.writestr(item, data)
    return {"text.fmu": "not an FMU: the file is not a zip archive",
            "empty.fmu": "not an FMU: the zip archive is empty",
            "invalid.fmu": "modelDescription.xml does not validate: ModelStructure/InitialUnknowns"}


def test_connection_file_naming_a_broken_fmu(fmus, tmp_path, capsys):
    for name, problem in _broken_fmus(fmus, tmp_path).items():
        f = tmp_path / f"uses_{name}.toml"
        f.write_text(CONN_TEXT.replace('native = "powertrain"', f'fmu = "{name}"'))
        assert main(["cosim", str(f)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        assert f"{f}:13: units.powertrain.fmu: {name}: {problem}" in err


def test_export_without_a_c_compiler_keeps_pythonfmus_library_and_says_so(tmp_path, monkeypatch, capsys):
    from evcosim.fmi.export import wrapper_library
    monkeypatch.setenv("EVCOSIM_CACHE_DIR", str(tmp_path / "cache"))     # nothing compiled yet
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    lib, why = wrapper_library()
    assert lib is None and "no-such-compiler" in why
    out = tmp_path / "car.fmu"
    assert main(["fmu-export", "car", "--out", str(out)]) == 0
    assert "loads only inside a Python process" in capsys.readouterr().out
    import pythonfmu
    prebuilt = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    with zipfile.ZipFile(out) as z:
        assert z.read("binaries/linux64/EvcosimCar.so") == prebuilt.read_bytes()

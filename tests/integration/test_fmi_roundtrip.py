"""FMI 2.0 co-simulation: the exported powertrain and car FMUs, loaded back through
FMPy, give the native subsystems' answer under the same master, scheme and steps;
FMPy's own master on the car FMU with a recorded input gives the native car's
trajectory; state get/set supports rollback; the two commands work."""

import json
import zipfile

import numpy as np
import pytest

pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from evcosim.cli import main
from evcosim.errors import ModelError
from evcosim.fmi.cosim import cosimulate, native_unit, run_connection_file
from evcosim.fmi.export import build_fmu
from evcosim.fmi.unit import FmuUnit
from _connection import PAIRS as CONNECTIONS

H, T_END = 0.01, 4.0
SEQUENCE = ["driver", "vehicle", "powertrain"]


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmu")
    return {"powertrain": build_fmu("powertrain", "full-throttle", dest=d / "powertrain.fmu"),
            "car": build_fmu("car", "full-throttle", dest=d / "car.fmu")}


def _native():
    return [native_unit("driver"), native_unit("powertrain"), native_unit("vehicle")]


def _with_fmus(fmus):
    return [native_unit("driver"), FmuUnit(fmus["powertrain"], name="powertrain"),
            FmuUnit(fmus["car"], name="vehicle")]


def _rel(a, b):
    scale = max(np.max(np.abs(a)), 1e-300)
    return np.max(np.abs(a - b)) / scale


def test_model_description(fmus):
    from fmpy import read_model_description
    car = read_model_description(str(fmus["car"]), validate=True)
    pt = read_model_description(str(fmus["powertrain"]), validate=True)
    assert car.coSimulation.canGetAndSetFMUstate and pt.coSimulation.canGetAndSetFMUstate
    assert not car.coSimulation.canInterpolateInputs
    v = {x.name: x for x in car.modelVariables}
    assert [x.name for x in car.modelVariables if x.causality == "input"] == \
        ["T_axle", "T_brake_front", "T_brake_rear"]
    assert v["V"].causality == "output" and v["V"].unit == "m/s" and "[m/s]" in v["V"].description
    assert v["state.V"].causality == "local"
    assert v["solver.rtol"].causality == "parameter"
    assert all(u.dependencies == [] for u in car.outputs)            # no feedthrough
    assert {d.name for d in pt.outputs[0].dependencies} == {"gas", "brake", "omega_axle"}
    assert FmuUnit(fmus["car"]).feedthrough == ()
    assert FmuUnit(fmus["powertrain"]).max_input_order == 0
    with zipfile.ZipFile(fmus["powertrain"]) as z:
        cfg = json.loads(z.read("resources/evcosim_fmu.json"))
    assert cfg["role"] == "powertrain" and cfg["scenario"]["battery"]["soc0"] == 1.0
    assert cfg["solver"]["method"] == "cvode-bdf"


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel", "iterated"])
def test_fmus_in_the_master_give_the_native_answer(fmus, scheme):
    nat = cosimulate(_native(), CONNECTIONS, step=H, t_end=T_END, scheme=scheme, sequence=SEQUENCE)
    units = _with_fmus(fmus)
    try:
        fmu = cosimulate(units, CONNECTIONS, step=H, t_end=T_END, scheme=scheme, sequence=SEQUENCE)
    finally:
        for u in units[1:]:
            u.close()
    assert nat["vehicle.V"][-1] > 5.0                       # the car has driven off
    assert nat.columns.keys() == fmu.columns.keys()
    for k in nat.columns:
        assert _rel(nat[k], fmu[k]) <= 1e-9, k


def test_fmpy_simulate_fmu_of_the_car_with_a_recorded_input(fmus):
    """FMPy's own co-simulation loop holds each input at its value at the step's
    start, as the native unit does; tolerance 1e-9 relative (the same arithmetic
    in both, so in practice the results agree to the last bit)."""
    from fmpy import simulate_fmu
    nat = cosimulate(_native(), CONNECTIONS, step=H, t_end=T_END, scheme="gauss-seidel", sequence=SEQUENCE)
    names = ("T_axle", "T_brake_front", "T_brake_rear")
    rec = np.zeros(nat.t.size, dtype=[("time", float)] + [(n, float) for n in names])
    rec["time"] = nat.t
    for n in names:
        rec[n] = nat[f"powertrain.{n}"]
    res = simulate_fmu(str(fmus["car"]), start_time=0.0, stop_time=T_END, step_size=H, output_interval=H,
                       input=rec, output=["V", "s", "omega_axle", "state.omega_f"])
    car = native_unit("vehicle")
    car.setup(0.0)
    ref = [car.get_outputs()]
    for m in range(nat.t.size - 1):
        car.set_inputs(nat.t[m], np.array([[rec[n][m]] for n in names]))
        car.do_step(nat.t[m], nat.t[m + 1] - nat.t[m])
        ref.append(car.get_outputs())
    ref = np.array(ref)
    assert res["time"].size == nat.t.size and np.allclose(res["time"], nat.t, rtol=0, atol=1e-12)
    for n in ("V", "s", "omega_axle"):
        assert _rel(ref[:, car.outputs.index(n)], res[n]) <= 1e-9, n
    assert res["V"][-1] > 5.0


def test_rollback_and_serialised_state(fmus):
    u = FmuUnit(fmus["powertrain"], name="powertrain")
    try:
        u.setup(0.0)
        drive = np.array([[1.0], [0.0], [20.0]])
        for k in range(5):
            u.set_inputs(k * H, drive)
            u.do_step(k * H, H)
        saved = u.get_state()
        first = None
        for _ in range(2):                      # a restored state repeats the step exactly
            u.set_state(saved)
            assert u.t == pytest.approx(5 * H)
            u.set_inputs(5 * H, drive)
            u.do_step(5 * H, H)
            assert not u.failed
            first = u.get_outputs() if first is None else first
            assert np.array_equal(u.get_outputs(), first)
        assert u.get(["state.Ia"])[0] > 0.0
        # the serialised state restores a fresh instance
        raw = u._fmu.serializeFMUstate(saved[1])
        v = FmuUnit(fmus["powertrain"], name="other")
        v.setup(0.0)
        v._fmu.setFMUstate(v._fmu.deSerializeFMUstate(raw))
        v.t = saved[0]
        v.set_inputs(5 * H, drive)
        v.do_step(5 * H, H)
        assert np.array_equal(v.get_outputs(), first)
        v.close()
    finally:
        u.close()


def test_fmu_refuses_a_different_model(fmus, tmp_path):
    bad = tmp_path / "tampered.fmu"
    with zipfile.ZipFile(fmus["car"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "resources/evcosim_fmu.json":
                cfg = json.loads(data)
                cfg["scenario"].setdefault("vehicle", {})["mass_kg"] = 999.0
                data = json.dumps(cfg).encode()
            dst.writestr(item, data)
    with pytest.raises(ModelError, match="different"):
        FmuUnit(bad).setup(0.0)


def test_commands_export_and_cosim(fmus, tmp_path, capsys):
    out = tmp_path / "pt.fmu"
    assert main(["fmu-export", "powertrain", "--set", "battery.soc0=0.9", "--out", str(out)]) == 0
    with zipfile.ZipFile(out) as z:
        assert json.loads(z.read("resources/evcosim_fmu.json"))["overrides"] == ["battery.soc0=0.9"]
    conn = tmp_path / "cosim.toml"
    conn.write_text(f'''
connections = ["vehicle.omega_axle -> powertrain.omega_axle", "powertrain.T_axle -> vehicle.T_axle",
  "powertrain.T_brake_front -> vehicle.T_brake_front", "powertrain.T_brake_rear -> vehicle.T_brake_rear",
  "driver.gas -> powertrain.gas", "driver.brake -> powertrain.brake"]

[cosim]
scheme = "gauss-seidel"
step_s = {H}
t_end_s = 1.0
sequence = ["driver", "vehicle", "powertrain"]
output = "cosim.csv"
set = ["battery.soc0=0.9"]

[units.powertrain]
fmu = "pt.fmu"

[units.vehicle]
fmu = "{fmus['car']}"

[units.driver]
native = "driver"
''')
    assert main(["cosim", str(conn)]) == 0
    text = (tmp_path / "cosim.csv").read_text().splitlines()
    assert text[0].startswith("time_s [s],") and "driver.gas [-]" in text[0] and "vehicle.V [m/s]" in text[0]
    assert len(text) == 1 + 101
    # the same as native units of the same scenario
    conn2 = tmp_path / "native.toml"
    conn2.write_text(conn.read_text().replace('fmu = "pt.fmu"', 'native = "powertrain"')
                     .replace(f'fmu = "{fmus["car"]}"', 'native = "vehicle"')
                     .replace('"cosim.csv"', '"native.csv"'))
    res, _ = run_connection_file(conn2)
    data = np.loadtxt(tmp_path / "cosim.csv", delimiter=",", skiprows=1)
    header = text[0].split(",")
    j = header.index("vehicle.V [m/s]")
    assert _rel(res["vehicle.V"], data[:, j]) <= 1e-9
    # bad input: one line, exit 2
    conn.write_text(conn.read_text().replace('step_s', 'stepsize'))
    assert main(["cosim", str(conn)]) == 2
    assert "stepsize" in capsys.readouterr().err


def test_fmus_load_in_a_fresh_process(fmus, tmp_path):
    """The slave comes from the FMU's own resources (not from the exporting process)."""
    import subprocess
    import sys
    conn = tmp_path / "fresh.toml"
    conn.write_text(f'''
connections = ["vehicle.omega_axle -> powertrain.omega_axle", "powertrain.T_axle -> vehicle.T_axle",
  "powertrain.T_brake_front -> vehicle.T_brake_front", "powertrain.T_brake_rear -> vehicle.T_brake_rear",
  "driver.gas -> powertrain.gas", "driver.brake -> powertrain.brake"]

[cosim]
scheme = "iterated"
step_s = {H}
t_end_s = 0.5
output = "fresh.csv"

[units.powertrain]
fmu = "{fmus['powertrain']}"

[units.vehicle]
fmu = "{fmus['car']}"

[units.driver]
native = "driver"
''')
    run = subprocess.run([sys.executable, "-m", "evcosim.cli", "cosim", str(conn)], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "co-simulation iterated" in run.stdout
    data = np.loadtxt(tmp_path / "fresh.csv", delimiter=",", skiprows=1)
    assert data.shape[0] == 51 and np.all(np.isfinite(data))

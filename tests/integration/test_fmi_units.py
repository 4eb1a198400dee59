"""The pieces behind the FMI support that need no FMU: native units by role (the
engine inside the exported FMUs), co-simulation through the project's master as
``evcosim cosim`` runs it, and the connection file."""

import numpy as np
import pytest

from evcosim.cli import main
from evcosim.errors import ConfigError
from evcosim.fmi.cosim import cosimulate, native_unit
from _connection import native_connection_file

CONNECTIONS = [("vehicle.omega_axle", "powertrain.omega_axle"), ("powertrain.T_axle", "vehicle.T_axle"),
               ("powertrain.T_brake_front", "vehicle.T_brake_front"),
               ("powertrain.T_brake_rear", "vehicle.T_brake_rear"),
               ("driver.gas", "powertrain.gas"), ("driver.brake", "powertrain.brake")]


def test_native_unit_by_role_repeats_a_step_after_rollback():
    u = native_unit("powertrain", "full-throttle", ["battery.soc0=0.8"])
    assert u.inputs == ("gas", "brake", "omega_axle") and u.can_rollback
    u.setup(0.0)
    drive = np.array([[1.0], [0.0], [30.0]])
    u.set_inputs(0.0, drive)
    u.do_step(0.0, 0.01)
    s = u.get_state()
    results = []
    for _ in range(2):
        u.set_state(s)
        u.set_inputs(0.01, drive)
        u.do_step(0.01, 0.01)
        results.append(u.get_outputs())
    assert np.array_equal(results[0], results[1])
    assert np.all(np.isfinite(results[0]))


def test_master_approaches_the_tight_run():
    from evcosim.simulate import simulate
    tight = simulate("full-throttle", ["scenario.t_end_s=3.0"], rtol=1e-9, atol=0.01)
    errs = []
    for H in (4e-3, 2e-3):
        res = cosimulate([native_unit("driver"), native_unit("powertrain"), native_unit("vehicle")],
                         CONNECTIONS, step=H, t_end=3.0, scheme="gauss-seidel",
                         sequence=["driver", "vehicle", "powertrain"])
        V = np.interp(tight.t, res.t, res["vehicle.V"])
        errs.append(np.max(np.abs(V - tight["vehicle.V"])) / np.max(tight["vehicle.V"]))
    assert errs[1] < 5e-3
    assert errs[1] < 0.7 * errs[0]          # first order in H with held inputs


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace("step_s = 0.01\n", ""), "cosim.step_s: missing"),
    (lambda s: s.replace("driver.brake -> powertrain.brake", "driver.brake -> powertrain.brakes"),
     "has no input 'brakes'"),
    (lambda s: s.replace('native = "vehicle"', 'native = "vehicle"\nfmu = "x.fmu"'), "exactly one of"),
    (lambda s: s.replace('"driver.gas -> powertrain.gas", ', ""), "powertrain.gas is not connected"),
    (lambda s: s.replace('scheme = "jacobi"', 'scheme = "newton"'), "cosim.scheme: got 'newton'"),
    (lambda s: s.replace('t_end_s = 0.05', 't_end_s = 0.05\nmax_iteration = 3'), "unknown key"),
    (lambda s: s.replace('t_end_s = 0.05', 't_end_s = 0.05\nrtol = "tight"'), "cosim.rtol: got 'tight'"),
])
def test_connection_file_errors_name_the_key(tmp_path, capsys, edit, message):
    text = native_connection_file('scheme = "jacobi"\nstep_s = 0.01\nt_end_s = 0.05')
    good = tmp_path / "good.toml"
    good.write_text(text)
    assert main(["cosim", str(good), "--out", str(tmp_path / "r.csv"), "--quiet"]) == 0
    assert (tmp_path / "r.csv").read_text().count("\n") == 1 + 6
    bad = tmp_path / "bad.toml"
    bad.write_text(edit(text))
    assert main(["cosim", str(bad)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_export_refuses_unknown_role_and_solver(tmp_path):
    from evcosim.fmi.export import fmu_config
    with pytest.raises(ConfigError, match="role"):
        fmu_config("battery")
    with pytest.raises(ConfigError, match="solver"):
        fmu_config("car", method="euler")
    with pytest.raises(ConfigError, match="longitudinal"):
        fmu_config("car", "bench")

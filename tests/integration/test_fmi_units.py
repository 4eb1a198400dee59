"""The pieces behind the FMI support that need no FMU: the subsystem unit that runs
inside the exported FMUs, the fixed-step master of ``evcosim cosim`` and its
connection file."""

import numpy as np
import pytest

from evcosim.cli import main
from evcosim.errors import ConfigError, ModelError
from evcosim.fmi._held import held_outputs, held_source, pack_coeffs
from evcosim.fmi.cosim import cosimulate, load_connection_file, native_unit

CONNECTIONS = [("vehicle.omega_axle", "powertrain.omega_axle"), ("powertrain.T_axle", "vehicle.T_axle"),
               ("powertrain.T_brake_front", "vehicle.T_brake_front"),
               ("powertrain.T_brake_rear", "vehicle.T_brake_rear"),
               ("driver.gas", "powertrain.gas"), ("driver.brake", "powertrain.brake")]


def test_held_source_evaluates_the_pieces():
    src = held_source("h", ("a", "b"))
    p = src.params.copy()
    pack_coeffs(p, 2.0, np.array([[1.0, 2.0, 3.0], [-1.0, 0.0, 0.0]]))
    v = np.zeros(2)
    held_outputs(2.5, np.zeros(0), np.zeros(0), p, v)
    assert v == pytest.approx([1.0 + 2.0 * 0.5 + 3.0 * 0.25, -1.0])


def test_subsystem_unit_rolls_back_exactly():
    u = native_unit("powertrain")
    u.setup(0.0)
    drive = np.array([[1.0], [0.0], [30.0]])
    u.set_inputs(0.0, drive)
    u.do_step(0.0, 0.01)
    s = u.get_state()
    u.set_inputs(0.01, drive)
    u.do_step(0.01, 0.01)
    first = u.get_outputs()
    u.set_state(s)
    u.set_inputs(0.01, drive)
    u.do_step(0.01, 0.01)
    assert np.array_equal(first, u.get_outputs())
    with pytest.raises(ModelError, match="unit is at"):
        u.do_step(0.5, 0.01)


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


class _Echo:
    """A stateless unit whose output is its input (direct feedthrough)."""

    def __init__(self, name):
        self.name, self.inputs, self.outputs = name, ("u",), ("y",)
        self.units, self.feedthrough = {}, (("u", "y"),)
        self.can_rollback, self.max_input_order = False, 0
        self._u = 0.0

    def setup(self, t0):
        pass

    def set_inputs(self, T, c):
        self._u = float(np.asarray(c)[0, 0])

    def do_step(self, T, H):
        pass

    def get_outputs(self):
        return np.array([self._u])


def test_master_refuses_an_algebraic_loop():
    with pytest.raises(ModelError, match="algebraic loop"):
        cosimulate([_Echo("a"), _Echo("b")], [("a.y", "b.u"), ("b.y", "a.u")], step=0.1, t_end=1.0)


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace("step_s = 0.01\n", ""), "cosim.step_s: missing"),
    (lambda s: s.replace("driver.brake -> powertrain.brake", "driver.brake -> powertrain.brakes"),
     "has no input 'brakes'"),
    (lambda s: s.replace('native = "vehicle"', 'native = "vehicle"\nfmu = "x.fmu"'), "exactly one of"),
    (lambda s: s.replace('"driver.gas -> powertrain.gas", ', ""), "powertrain.gas is not connected"),
    (lambda s: s.replace('scheme = "jacobi"', 'scheme = "newton"'), "unknown scheme"),
])
def test_connection_file_errors_name_the_key(tmp_path, capsys, edit, message):
    text = '''connections = ["vehicle.omega_axle -> powertrain.omega_axle", "powertrain.T_axle -> vehicle.T_axle",
  "powertrain.T_brake_front -> vehicle.T_brake_front", "powertrain.T_brake_rear -> vehicle.T_brake_rear",
  "driver.gas -> powertrain.gas", "driver.brake -> powertrain.brake"]

[cosim]
scheme = "jacobi"
step_s = 0.01
t_end_s = 0.05

[units.powertrain]
native = "powertrain"

[units.vehicle]
native = "vehicle"

[units.driver]
native = "driver"
'''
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

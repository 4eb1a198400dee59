"""Composing subsystems: per-output dependencies break a loop that only the
subsystems' feedthrough shows, an assembly becomes one subsystem (the powertrain
layout), and the composed powertrain agrees with its components' equations."""

import numpy as np
import pytest
from scipy.linalg import expm

from _odes import flywheel_derivatives, flywheel_outputs
from evcosim.components import battery, dc_motor, transmission
from evcosim.components.powertrain import build as build_powertrain
from evcosim.coupling.tight import Assembly
from evcosim.errors import ModelError
from evcosim.scenarios.build import build_model
from evcosim.signals import table_source
from evcosim.solvers.base import SolverOptions
from evcosim.solvers.registry import get_solver
from evcosim.subsystem import Subsystem

M = dc_motor.SCHEMA.defaults()
TR = dict(ratio=8.25, efficiency=1.0)
UA, J = 200.0, 2.0


def flywheel():
    return Subsystem(name="wheel", states=("w",), inputs=("T",), outputs=("w",), units={},
                     params=np.array([J]), x0=np.zeros(1), derivatives=flywheel_derivatives,
                     outputs_fn=flywheel_outputs)


def motor_on_a_flywheel(**names):
    """The DC motor at constant armature and field voltage driving a flywheel through
    the gear: the gear gives the motor its speed and takes its torque, a cycle of the
    subsystems that their outputs' dependencies break."""
    If = M["If0_A"]
    supply = table_source("supply", [0.0], [[UA, M["Rf_ohm"] * If]], ("Ua", "Uf"))
    parts = [supply, dc_motor.build(M), transmission.build(TR), flywheel()]
    conns = [("supply.Ua", "motor.Ua"), ("supply.Uf", "motor.Uf"), ("gear.wm", "motor.wm"),
             ("motor.Tm", "gear.Tm"), ("wheel.w", "gear.omega_axle"), ("gear.T_axle", "wheel.T")]
    return Assembly(parts, conns, **names)


def test_a_loop_of_subsystems_without_a_loop_of_signals_integrates_to_the_closed_form():
    """La dIa/dt = Ua - Ra Ia - k w, J dw/dt = k Ia with k = Lm If ig (the field held
    at If0 by Uf = Rf If0): an affine system, solved by the matrix exponential."""
    asm = motor_on_a_flywheel()
    assert [n for n, _ in asm._calls].count("motor") == 2     # torque first, back-emf after the speed
    k = M["Lm_H"] * M["If0_A"] * TR["ratio"]
    A = np.array([[-M["Ra_ohm"] / M["La_H"], -k / M["La_H"], UA / M["La_H"]],
                  [k / J, 0.0, 0.0], [0.0, 0.0, 0.0]])
    t = np.linspace(0.0, 2.0, 21)
    sol = get_solver("cvode-bdf").solve(asm.problem(), t, SolverOptions(rtol=1e-10, atol=1e-6))
    assert sol.status == "success"
    ref = np.array([expm(A * ti) @ np.array([0.0, 0.0, 1.0]) for ti in t])
    ia, w = asm.state_names.index("motor.Ia"), asm.state_names.index("wheel.w")
    assert np.max(np.abs(sol.y[:, ia] - ref[:, 0])) < 1e-6 * np.max(np.abs(ref[:, 0]))
    assert np.max(np.abs(sol.y[:, w] - ref[:, 1])) < 1e-6 * np.max(np.abs(ref[:, 1]))


def test_a_loop_of_signals_is_still_refused():
    """The motor's back-emf depends on its speed; a gear whose speed output depended
    on its torque input would close a loop through the signals themselves."""
    parts = motor_on_a_flywheel().subsystems
    gear = parts[2]
    bad = Subsystem(**{**{f: getattr(gear, f) for f in gear.__dataclass_fields__},
                       "depends": dict(wm=("omega_axle", "Tm"), nm_rpm=("omega_axle",))})
    conns = motor_on_a_flywheel().connections
    parts[2] = bad
    parts[1] = Subsystem(**{**{f: getattr(parts[1], f) for f in parts[1].__dataclass_fields__},
                            "depends": {}})   # every output on wm: Tm too
    with pytest.raises(ModelError, match="algebraic loop"):
        Assembly(parts, conns)


def test_an_assembly_as_a_subsystem_runs_as_its_members_do():
    """The motor, gear and flywheel composed into one subsystem (its input the
    armature voltage) under an outer assembly give the flat assembly's run."""
    inner = Assembly([dc_motor.build(M), transmission.build(TR), flywheel()],
                     [("drive.Ua", "motor.Ua"), ("drive.Uf", "motor.Uf"), ("gear.wm", "motor.wm"),
                      ("motor.Tm", "gear.Tm"), ("wheel.w", "gear.omega_axle"), ("gear.T_axle", "wheel.T")],
                     name="drive", inputs=("Ua", "Uf"))
    sub = inner.as_subsystem(dict(w="wheel.w", Tm="motor.Tm", Ui="motor.Ui", E_mag="motor.E_mag"))
    assert sub.feedthrough == () and sub.states == ("Ia", "If", "E_arm_cu", "E_field_cu", "E_trans",
                                                   "E_axle_out", "w")
    supply = table_source("supply", [0.0, 1.0], [[0.0, 60.0], [UA, 60.0]], ("Ua", "Uf"))
    outer = Assembly([supply, sub], [("supply.Ua", "drive.Ua"), ("supply.Uf", "drive.Uf")])
    flat = motor_on_a_flywheel()
    flat_supply = table_source("supply", [0.0, 1.0], [[0.0, 60.0], [UA, 60.0]], ("Ua", "Uf"))
    flat = Assembly([flat_supply, *flat.subsystems[1:]], flat.connections)
    t = np.linspace(0.0, 2.0, 11)
    opts = SolverOptions(rtol=1e-10, atol=1e-6)
    a = get_solver("cvode-bdf").solve(outer.problem(), t, opts)
    b = get_solver("cvode-bdf").solve(flat.problem(), t, opts)
    for s in ("Ia", "If", "w"):
        ya = a.y[:, outer.state_names.index(f"drive.{s}")]
        yb = b.y[:, flat.state_names.index(f"{'wheel' if s == 'w' else 'motor'}.{s}")]
        assert np.max(np.abs(ya - yb)) <= 1e-9 * np.max(np.abs(yb))


def test_the_composed_powertrain_is_its_components_equations():
    """At a state of a run, the powertrain's outputs and rates against the components'
    equations evaluated by hand: the bus quadratic's larger root, the pack current it
    gives, the armature and field rates from the duties (no saturation here)."""
    model = build_model("full-throttle")
    pt = model.assembly.by_name["powertrain"]
    cfg = model.config
    x = pt.x0.copy()
    st = {s: i for i, s in enumerate(pt.states)}
    x[st["Ia"]], x[st["If"]], x[st["U0"]], x[st["SOC"]] = 150.0, 0.4, 2.0, 0.8
    u = np.array([0.5, 0.0, 20.0])      # half gas at 20 rad/s on the axle (below base speed)
    dx, v = pt.evaluate(0.0, x, u)
    out = dict(zip(pt.outputs, v))
    m, b, tr, c = cfg["motor"], cfg["battery"], cfg["transmission"], cfg["converter"]
    bp = battery.pack_values(b)
    uoc = np.interp(0.8, bp["ocv_soc"], bp["ocv_V"])
    wm = tr["ratio"] * 20.0
    ui = m["Lm_H"] * 0.4 * wm
    # regen law, gas 0.5: armature (c, d) = ((1 - g) Ui, g); smooth field law below base speed:
    # c = Rf If0 + Lf (If0 - If) / tau = Rf If0 at If = If0
    ca, da, cf = 0.5 * ui, 0.5, m["Rf_ohm"] * 0.4
    p_loss = c["Vsw_V"] * 150.0 + c["Rsw_ohm"] * 150.0 ** 2
    D, W = da * 150.0, ca * 150.0 + cf * 0.4 + p_loss
    E = uoc - 2.0 - bp["R0"] * D
    U = 0.5 * (E + np.sqrt(E * E - 4.0 * bp["R0"] * W))
    I = (uoc - 2.0 - U) / bp["R0"]
    assert out["U_batt"] == pytest.approx(U, rel=1e-12)
    assert out["I_batt"] == pytest.approx(I, rel=1e-9)
    assert out["Ua"] == pytest.approx(ca + da * U, rel=1e-12)
    assert dx[st["Ia"]] == pytest.approx((ca + da * U - m["Ra_ohm"] * 150.0 - ui) / m["La_H"], rel=1e-12)
    assert dx[st["If"]] == pytest.approx((cf - m["Rf_ohm"] * 0.4) / m["Lf_H"], abs=1e-12)
    assert dx[st["SOC"]] == pytest.approx(-I / (3600.0 * bp["Q0_Ah"]), rel=1e-9)
    # the power balance of the bus node: U I = Ua Ia + Uf If + P_loss
    assert out["U_batt"] * out["I_batt"] == pytest.approx(out["Ua"] * 150.0 + out["Uf"] * 0.4 + p_loss, rel=1e-12)


def test_the_composed_powertrain_names_its_parts():
    sub = build_powertrain(build_model("full-throttle").config, wheel_radius=0.3)
    assert sub.meta["members"] == ("battery", "chopper", "motor", "controller", "gear", "bus")
    assert sub.event_names == ("soc_min", "soc_max", "power_limit")
    assert sub.feedthrough == ("gas", "brake", "omega_axle")
    assert sub.depends["Tm"] == () and sub.depends["wm"] == ("omega_axle",)
    labels = [e[0] for e in sub.meta["energy"]]
    assert labels[0] == "chemical energy drawn from the cells" and "bond: axle work delivered" in labels
    # inside the powertrain the bus books the terminal energy, the battery no bond
    assert not any("terminal" in label for label in labels) and "E_term_out" in sub.states

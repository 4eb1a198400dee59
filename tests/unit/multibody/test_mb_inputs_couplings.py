"""Input-driven coordinates (value, rate, acceleration from the subsystem's inputs; the
drive force as an output) and linear couplings of coordinates (gears, an open
differential), against closed forms and the time-driven engine."""

from dataclasses import replace

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from evcosim.coupling.tight import Assembly
from evcosim.multibody import Coupling, Driven, MultibodyError, MultibodySystem, load, save
from evcosim.multibody import examples as ex
from evcosim.solvers.base import SolverOptions
from evcosim.solvers.registry import get_solver
from _mbtools import run

G = 9.81
A, W = 0.3, 4.0                                  # q(t) = A sin(W t) [rad, rad/s]
F_HZ = W / (2 * np.pi)


def _driven_assembly(model, signal, offset=0.0, amplitude=A, t_end=1.0, n_out=21, rtol=1e-10):
    """``model`` (input-driven by ``signal``) tightly coupled to a harmonic source of the
    signal and its derivatives; run with the projection onto the inputs."""
    src = ex.harmonic_source("src", signal, offset=offset, amplitude=amplitude, frequency_hz=F_HZ)
    u0 = src.evaluate(0.0, np.zeros(0), np.zeros(0))[1]
    s = MultibodySystem(model, u0=u0)
    sub = s.subsystem("mb")
    asm = Assembly([src, sub], [(f"src.{n}", f"mb.{n}") for n in src.outputs])
    prob = asm.problem()
    prob.project = s.projector(prob.p, x_offset=asm.x_slices["mb"][0], p_offset=asm.p_slices["mb"][0],
                               inputs=MultibodySystem.assembly_inputs(asm, "mb", prob.p))
    res = get_solver("dop853").solve(prob, np.linspace(0, t_end, n_out), SolverOptions(rtol=rtol, atol=1e-3))
    assert res.success, res.message
    return s, sub, asm, res


@pytest.fixture(scope="module")
def pendulum_run():
    L, m_ = 0.8, 1.3
    model = replace(ex.pendulum(length=L, mass=m_, point_mass=False),
                    driven=(Driven("hinge", "input", input="swing", output_force=True),))
    return (L, m_) + _driven_assembly(model, "swing")


def test_input_driven_pendulum_follows_and_reports_drive_torque(pendulum_run):
    # the hinge follows q(t) = A sin(W t) fed through the inputs (1e-12 rad after the
    # projection, 1e-9 rad in the solver's output); the compiled output drive[hinge]
    # equals (m L^2 + J) q'' + m g L sin q to 1e-9 N m
    L, m_, s, sub, asm, res = pendulum_run
    assert sub.inputs == ("swing", "swing_rate", "swing_acc")
    assert [sub.units[n] for n in sub.inputs] == ["rad", "rad/s", "rad/s^2"]
    assert sub.units["drive[hinge]"] == "N m" and set(sub.feedthrough) == set(sub.inputs)
    assert s.ni == 0 and s.dependent == ("hinge",)
    q = res.y[:, 0]
    exact = A * np.sin(W * res.t)
    assert np.abs(q - exact).max() < 1e-9
    proj = s.projector(asm.params, x_offset=asm.x_slices["mb"][0], p_offset=asm.p_slices["mb"][0],
                       inputs=MultibodySystem.assembly_inputs(asm, "mb", asm.params))
    assert max(abs(proj(t, y)[0] - A * np.sin(W * t)) for t, y in zip(res.t, res.y)) < 1e-12
    out, _ = asm.series(res.t, res.y)
    tau = out[:, asm.output_names.index("mb.drive[hinge]")]
    J = m_ * L * L / 12.0                          # the rod's inertia about its centre (x axis)
    qdd = -A * W * W * np.sin(W * res.t)
    closed = (m_ * L * L + J) * qdd + m_ * G * L * np.sin(q)
    assert np.abs(closed).max() > 1.0
    assert np.abs(tau - closed).max() < 1e-9
    # the same through the Python reactions
    r = s.reactions(res.t[7], res.y[7], out[7, :3])["driven"]["hinge"]
    assert abs(r - tau[7]) < 1e-12


def test_drive_outputs_are_compiled(pendulum_run):
    # outputs, derivatives and the combined function are numba dispatchers; the assembled
    # outputs run inside one compiled function (no Python between the sub-models)
    *_, s, sub, asm, res = pendulum_run
    for fn in (sub.outputs_fn, sub.derivatives, sub.outputs_derivatives_fn):
        assert isinstance(fn, CPUDispatcher)
    m = asm.module()
    out = np.zeros(asm.n_v)
    m.outputs(res.t[3], res.y[3], asm.params, out)
    assert isinstance(m.outputs, CPUDispatcher) and m.outputs.signatures
    np.testing.assert_array_equal(out, asm.series(res.t[3:4], res.y[3:4])[0][0])
    v = np.zeros(sub.n_v)
    dx = np.zeros(sub.n_x)
    u = np.array([0.1, 0.2, -0.5])
    sub.outputs_derivatives_fn(0.3, np.array([0.1]), u, sub.params, v, dx)
    v2 = sub.evaluate(0.3, np.array([0.1]), u)[1]
    np.testing.assert_array_equal(v, v2)
    assert dx[0] == 0.2   # the rate input


def test_input_driven_pendulum_weak_coupling(pendulum_run):
    # the same subsystem as a co-simulation unit fed by a source unit (Gauss-Seidel,
    # quadratic input polynomials, H = 1 ms): the hinge follows A sin(W t) and the drive
    # torque its closed form to 1e-8 (the coupling's interpolation error bound)
    from evcosim.coupling.weak import Master, NativeUnit, WeakOptions
    L, m_, s0, *_ = pendulum_run
    src = ex.harmonic_source("src", "swing", amplitude=A, frequency_hz=F_HZ)
    s = MultibodySystem(s0.model, u0=src.evaluate(0.0, np.zeros(0), np.zeros(0))[1])
    o = SolverOptions(rtol=1e-10, atol=1e-3)
    units = [NativeUnit("src", [src], method="dop853", options=o),
             NativeUnit("mb", [s.subsystem("mb")], method="dop853", options=o)]
    res = Master(units, [(f"src.{n}", f"mb.{n}") for n in src.outputs],
                 WeakOptions(scheme="gauss-seidel", order=2, H=1e-3)).run(0.0, 0.3)
    names = units[1].outputs
    q = res.outputs["mb"][:, names.index("q[hinge]")]
    tau = res.outputs["mb"][:, names.index("drive[hinge]")]
    closed = (m_ * L * L * 13 / 12) * (-A * W * W * np.sin(W * res.t)) + m_ * G * L * np.sin(q)
    assert np.abs(q - A * np.sin(W * res.t)).max() < 1e-8
    assert np.abs(tau - closed).max() < 1e-8 * np.abs(closed).max()


def test_input_driven_slider_crank_reproduces_time_driven():
    # the crank driven by 0.4 + 0.3 sin(W t): through the inputs and as a harmonic
    # driven coordinate, the runs agree to 1e-12 and so do the drive torques
    base = replace(ex.slider_crank(omega0=0.0), independent=())
    timed = replace(base, driven=(Driven("crank", "harmonic", offset=0.4, amplitude=A, frequency_hz=F_HZ),))
    s1 = MultibodySystem(timed)
    ref = run(s1, 0.6, n_out=13, rtol=1e-10, atol=1e-3)
    by_input = replace(base, driven=(Driven("crank", "input", output_force=True),))
    s2, sub, asm, res = _driven_assembly(by_input, "crank", offset=0.4, t_end=0.6, n_out=13)
    a, b = asm.x_slices["mb"]
    assert np.abs(res.y[:, a:b] - ref.y).max() < 1e-12
    assert max(r for _, _, r in s2.residual_log) < 1e-10
    out, _ = asm.series(res.t, res.y)
    tau = out[:, asm.output_names.index("mb.drive[crank]")]
    tau_ref = np.array([s1.reactions(t, y)["driven"]["crank"] for t, y in zip(ref.t, ref.y)])
    assert np.abs(tau_ref).max() > 1e-2
    assert np.abs(tau - tau_ref).max() < 1e-9 * np.abs(tau_ref).max()


@pytest.fixture(scope="module")
def flywheels():
    J1, J2, n, T = 0.2, 0.05, 3.0, 2.0
    s = MultibodySystem(ex.geared_flywheels(J1, J2, n, w0=1.0), work_state=True)
    res = run(s, 2.0, n_out=21, rtol=1e-12, atol=1e-4, u=[T])
    return J1, J2, n, T, s, res


def test_geared_flywheels_closed_form(flywheels):
    # q1'' = T / (J1 + n^2 J2) to 1e-10; q2 = n q1 and qd2 = n qd1 to 1e-10 over the run
    J1, J2, n, T, s, res = flywheels
    a = T / (J1 + n * n * J2)
    for t, y in zip(res.t[::5], res.y[::5]):
        zdd = s.accelerations(t, y, [T])
        assert abs(zdd[s.cindex["spin1"]] - a) < 1e-10
        assert abs(zdd[s.cindex["spin2"]] - n * a) < 1e-10 * n
    q1, q2 = res.y[:, s.cindex["spin1"]], res.y[:, s.cindex["spin2"]]
    np.testing.assert_allclose(q1, res.t + 0.5 * a * res.t ** 2, atol=1e-9)
    assert np.abs(q2 - n * q1).max() < 1e-10
    assert max(r for _, _, r in s.residual_log) < 1e-10
    zd = np.array([s.velocities(t, y) for t, y in zip(res.t, res.y)])
    assert np.abs(zd[:, s.cindex["spin2"]] - n * zd[:, s.cindex["spin1"]]).max() < 1e-10


def test_geared_flywheels_energy_balance(flywheels):
    # kinetic energy gained equals the work T (q1 - q1(0)) (1e-9 relative), and the gear
    # does no work: T + V - W_nc constant
    J1, J2, n, T, s, res = flywheels
    KE = np.array([s.kinetic_energy(t, y) for t, y in zip(res.t, res.y)])
    q1 = res.y[:, s.cindex["spin1"]]
    work = T * (q1 - q1[0])
    assert work[-1] > 1.0
    assert np.abs(KE - KE[0] - work).max() < 1e-9 * work[-1]
    np.testing.assert_allclose(KE, 0.5 * (J1 + n * n * J2) * (1.0 + T / (J1 + n * n * J2) * res.t) ** 2,
                               rtol=1e-9)
    E = np.array([s.energy(t, y) for t, y in zip(res.t, res.y)])
    assert np.ptp(E) < 1e-9 * work[-1]


def test_open_differential_unequal_loads():
    # motor torque T through the final drive (ratio i) and an open differential to two
    # wheels of unequal inertia and load: closed form of the three accelerations (1e-10),
    # equal torques on the two half-shafts, wheel speeds summing to 2 w_motor / i
    Jm, Jc, Jl, Jr, i = 0.05, 0.02, 1.0, 1.5, 4.0
    T, Tl, Tr = 30.0, -20.0, -50.0
    s = MultibodySystem(ex.open_differential(Jm, Jc, Jl, Jr, i))
    assert s.ni == 2
    u = [T, Tl, Tr]
    # closed form: both half-shafts carry the same torque tau (open differential), the
    # carrier sees the motor through the final drive: (Jc + i^2 Jm) ac = i T - 2 tau with
    # ac = (al + ar) / 2, Jl al = Tl + tau, Jr ar = Tr + tau
    Je = Jc + i * i * Jm
    tau = (i * T - 0.5 * Je * (Tl / Jl + Tr / Jr)) / (2.0 + 0.5 * Je * (1 / Jl + 1 / Jr))
    al, ar = (Tl + tau) / Jl, (Tr + tau) / Jr
    am = i * 0.5 * (al + ar)
    assert s.independent == ("motor", "left")
    y = s.y0.copy()
    y[s.nz:] = [3.0, 1.0]
    zdd = s.accelerations(0.0, y, u)
    c = s.cindex
    np.testing.assert_allclose([zdd[c["motor"]], zdd[c["left"]], zdd[c["right"]]], [am, al, ar],
                               rtol=0, atol=1e-10)
    assert abs((Jl * zdd[c["left"]] - Tl) - (Jr * zdd[c["right"]] - Tr)) < 1e-10  # equal split
    lam = s.reactions(0.0, y, u)["couplings"]["differential"]
    assert abs(-lam - tau) < 1e-10 * abs(tau)     # the coupling's force -c_i lambda on a wheel
    assert abs(al - ar) > 1.0                                                      # unequal loads
    s.set_inputs(u)
    res = run(s, 1.0, n_out=11, rtol=1e-11, atol=1e-3)
    zd = np.array([s.velocities(t, yy) for t, yy in zip(res.t, res.y)])
    assert np.abs(zd[:, c["left"]] + zd[:, c["right"]] - 2 * zd[:, c["motor"]] / i).max() < 1e-10
    assert np.abs(zd[:, c["motor"]] - zd[0, c["motor"]] - am * res.t).max() < 1e-8
    z = res.y[:, :s.nz]
    assert np.abs(z[:, c["left"]] + z[:, c["right"]] - 2 * z[:, c["carrier"]]).max() < 1e-10


def test_files_round_trip_and_validation(tmp_path):
    # couplings and input-driven coordinates are saved and loaded; bad entries are one
    # line naming the file, the line, the item and the key
    m = replace(ex.geared_flywheels(w0=0.0), driven=(Driven("spin2", "input", input="w", output_force=True),),
                couplings=(Coupling("diff", ("spin1", "spin2"), (1.0, -3.0)),), independent=())
    path = tmp_path / "m.yaml"
    save(m, path)
    m2 = load(path)
    assert m2.couplings == m.couplings and m2.to_dict() == m.to_dict()
    assert MultibodySystem(m2).cm.inputs == ("torque", "w", "w_rate", "w_acc")
    text = path.read_text()
    bad = {"coordinates: [spin1, spin2]": "coordinates: [spin1, nope]",
           "coefficients: [1.0, -3.0]": "coefficients: [1.0]"}
    for old, new in bad.items():
        assert old in text
        p = tmp_path / "bad.yaml"
        p.write_text(text.replace(old, new))
        with pytest.raises(MultibodyError) as e:
            load(p)
        msg = str(e.value)
        line = text.splitlines().index(next(ln for ln in text.splitlines() if old in ln)) + 1
        assert msg.startswith(f"{p}:{line}: ") and "coupling 'diff'" in msg and old.split(":")[0] in msg, msg
        assert "\n" not in msg
    p.write_text(text.replace("kind: input", "kind: inputs"))
    with pytest.raises(MultibodyError, match=r"bad.yaml:\d+: driven coordinate 'spin2'.*'inputs'; allowed"):
        load(p)
    with pytest.raises(MultibodyError, match="input name 'torque' is already used"):
        replace(m, driven=(Driven("spin2", "input", input="torque"),))
    assert Driven("rack", "input").inputs == ("rack", "rack_rate", "rack_acc")
    assert Driven("rack", "harmonic").inputs == ()
    plain = MultibodySystem(ex.geared_flywheels()).subsystem()    # no drive outputs: as before
    assert plain.feedthrough == () and plain.outputs_derivatives_fn is None
    assert not any(o.startswith("drive[") for o in plain.outputs)
    with pytest.raises(MultibodyError, match="input: only for kind 'input'"):
        Driven("spin2", "constant", input="w")
    with pytest.raises(MultibodyError, match="zero coefficient"):
        Coupling("c", ("a", "b"), (1.0, 0.0))
    with pytest.raises(MultibodyError, match="all of .* are driven"):
        replace(m, driven=(Driven("spin1"), Driven("spin2")), forces=())

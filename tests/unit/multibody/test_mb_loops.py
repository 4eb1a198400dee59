"""Closed loops: four-bar and slider-crank (residuals after projection, closed-form
position analysis, independence of the choice of independent coordinate), and a
closed-loop model agreeing with the same mechanism built as an open chain."""

import numpy as np
import pytest

from evcosim.multibody import Cut, Joint, Model, MultibodySystem
from evcosim.multibody import examples as ex
from _mbtools import run

A, B, C, D = 1.0, 3.0, 2.5, 3.0


def _fourbar(independent, **kw):
    return MultibodySystem(ex.four_bar(A, B, C, D, independent=independent, **kw), fixed=("crank",))


def test_four_bar_residual_and_position_analysis():
    s = _fourbar(("crank",))
    assert s.independent == ("crank",)
    res = run(s, 3.0, n_out=61, rtol=1e-10)
    after = np.array([r[2] for r in s.residual_log])
    assert len(after) > 20 and after.max() < 1e-10          # after projection, every step
    ic, ir = s.cindex["crank"], s.cindex["rocker"]
    for y in res.y:
        z = s.assemble(y[:3], fixed=("crank",))           # project the interpolated output
        th3, th4 = ex.four_bar_angles(A, B, C, D, z[ic])
        assert abs(np.angle(np.exp(1j * (z[ir] - th4)))) < 1e-9
    assert res.y[-1, ic] - res.y[0, ic] > 2.0               # the crank turns


def test_four_bar_same_motion_for_any_independent_coordinate():
    # crank, coupler and rocker as independent coordinate: the rocker choice is singular at
    # the rocker's dead points, so the partition is re-chosen on the way; crank angles agree
    # to 1e-6 rad over 3 s
    out = {}
    for ind in ("crank", "coupler", "rocker"):
        s = _fourbar((ind,))
        assert s.independent == (ind,)
        res = run(s, 3.0, n_out=31, rtol=1e-11, atol=1e-3)
        out[ind] = res.y[:, s.cindex["crank"]]
        if ind == "rocker":
            assert s.repartitions, "the rocker choice must be re-chosen near its dead point"
    assert np.abs(out["coupler"] - out["crank"]).max() < 1e-6
    assert np.abs(out["rocker"] - out["crank"]).max() < 1e-6


def test_four_bar_energy_with_gravity():
    s = _fourbar(("crank",), gravity=True)
    res = run(s, 2.0, n_out=21, rtol=1e-11, atol=1e-3)
    E = np.array([s.energy(t, s.projector()(t, y)) for t, y in zip(res.t, res.y)])
    assert np.ptp(E) / (abs(E).max() + s.kinetic_energy(0, s.y0)) < 1e-7


def test_slider_crank():
    r, l = 0.1, 0.35
    s = MultibodySystem(ex.slider_crank(r, l))
    res = run(s, 0.5, n_out=26, rtol=1e-10)
    assert max(a for _, _, a in s.residual_log) < 1e-10
    ic, isl = s.cindex["crank"], s.cindex["slider"]
    proj = s.projector()
    s.residual_log.clear()
    for t, y in zip(res.t, res.y):
        y = proj(t, y)
        assert abs(y[isl] - ex.slider_position(r, l, y[ic])) < 1e-10
        # velocity problem: slider speed from the crank speed (closed form derivative)
        zd = s.velocities(t, y)
        th, w = y[ic], zd[ic]
        xd = -r * np.sin(th) * w - r * r * np.sin(th) * np.cos(th) * w / np.sqrt(l * l - (r * np.sin(th)) ** 2)
        assert abs(zd[isl] - xd) < 1e-9


def test_closed_loop_agrees_with_open_chain():
    # the double pendulum with its second hinge replaced by a floating joint from the ground
    # closed by a revolute cut: same motion as the open chain (tolerance 1e-7 rad over 1 s)
    open_m = ex.double_pendulum(q0=(0.8, 0.5))
    l1 = 1.0
    b2 = open_m.body("link2")
    closed = Model("closed", bodies=open_m.bodies,
                   joints=[open_m.joints[0],
                           Joint("free2", "floating", "ground", "link2", sequence="xyz",
                                 q0=(0, np.sin(0.8) * l1 + 0.01, -np.cos(0.8) * l1, 1.3, 0.01, 0.0))],
                   cuts=[Cut("hinge2", "revolute", "link1", (0, 0, -l1), "link2", (0, 0, 0),
                             axis_a=(1, 0, 0), axis_b=(1, 0, 0))],
                   independent=("free2.rot1", "j1"))
    so = MultibodySystem(open_m)
    sc = MultibodySystem(closed, fixed=("j1", "free2.rot1"))
    assert sc.ni == 2 and not sc.redundant_rows
    ro = run(so, 1.0, n_out=11, rtol=1e-11, atol=1e-3)
    rc = run(sc, 1.0, n_out=11, rtol=1e-11, atol=1e-3)
    pc = sc.projector()
    for yo, t, yc in zip(ro.y, rc.t, rc.y):
        yc = pc(t, yc)
        a = sc.coordinates.index("j1")
        b = sc.coordinates.index("free2.rot1")
        assert abs(yc[a] - yo[0]) < 1e-7
        assert abs(yc[b] - (yo[0] + yo[1])) < 1e-7
    assert b2.mass == 1.0


@pytest.mark.parametrize("alpha", [10.0])
def test_baumgarte_stabilisation_decays_violation(alpha):
    # without projection, a position violation Phi0 decays as Phi0 exp(-alpha t) under the
    # Baumgarte option (tolerance 1e-4 relative) and stays without it (1e-6 relative)
    for a in (0.0, alpha):
        s = MultibodySystem(ex.four_bar(A, B, C, D), fixed=("crank",), baumgarte_alpha=a)
        y0 = s.y0.copy()
        y0[s.cindex["rocker"]] += 1e-3
        prob = s.problem(project=False, y0=y0)
        from evcosim.solvers.base import SolverOptions
        from evcosim.solvers.registry import get_solver
        res = get_solver("dop853").solve(prob, np.linspace(0, 1.0, 6), SolverOptions(rtol=1e-11, atol=1e-3))
        phi0 = np.linalg.norm(s.residual(y0[:3]))
        ratio = np.array([np.linalg.norm(s.residual(y[:3])) / phi0 for y in res.y])
        expect = np.exp(-a * res.t)
        assert np.abs(ratio / expect - 1).max() < (1e-4 if a else 1e-6)


def test_slider_crank_acceleration_problem():
    # z'' = R_z zi'' + S_c against central differences of the velocity problem along the
    # motion with constant crank acceleration; tolerance 1e-6 relative
    s = MultibodySystem(ex.slider_crank(0.1, 0.35))
    y = s.y0
    alpha = 3.0
    zdd = s.kinematic_accelerations(0.0, y, [alpha])
    zd = s.velocities(0.0, y)
    h = 1e-5

    def zd_at(dt):
        z = y[:3] + zd * dt + 0.5 * zdd * dt * dt
        yy = np.concatenate([z, [y[3] + alpha * dt]])
        yy = s.projector()(0.0, yy)
        return s.velocities(0.0, yy)
    fd = (zd_at(h) - zd_at(-h)) / (2 * h)
    assert np.abs(fd - zdd).max() < 1e-6 * np.abs(zdd).max()

"""Drift control under CVODE: the compiled projection registered with CVodeSetProjFn.

The four-bar under gravity (conservative) integrated by the default integrator
(``cvode-bdf``): the loop-closure residual at every output time with the projection
against without it, the motion against a tight reference and the closed-form
position analysis, and the energy."""

import numpy as np
import pytest

from evcosim.multibody import MultibodySystem
from evcosim.multibody import examples as ex
from evcosim.solvers import cvode_native
from evcosim.solvers.base import SolverOptions
from evcosim.solvers.registry import get_solver
from evcosim.solvers.stepping import OK, CvodeStepper

A, B, C, D = 1.0, 3.0, 2.5, 3.0
T = np.linspace(0.0, 3.0, 301)

pytestmark = pytest.mark.skipif(not cvode_native.available(),
                                reason="SUNDIALS libraries of scikit-sundae not found")


def _system():
    return MultibodySystem(ex.four_bar(A, B, C, D, gravity=True), fixed=("crank",))


def _run(method="cvode-bdf", project=True, options=None):
    s = _system()
    solver = get_solver(method)
    res = solver.solve(s.problem(project=project), T, options or SolverOptions())
    assert res.success, res.message
    return s, res, solver


def _max_phi(s, res):
    return max(np.abs(s.residual(y[:s.nz], t)).max() for t, y in zip(res.t, res.y))


def test_loop_residual_below_1e8_with_projection_and_above_without():
    # default settings (rtol 1e-6); measured: 1.9e-13 with, 2.6e-5 without
    s, res, solver = _run()
    n_proj, n_fail = solver.projections
    assert n_proj >= res.stats.n_steps > 0 and n_fail == 0   # CVODE projected every step
    assert _max_phi(s, res) < 1e-8
    # the velocity constraints Φ_z ż + Φ_t = 0 (no Φ_t here) hold by the velocity transform
    vel = max(np.abs(s.jacobian(y[:s.nz], t) @ s.velocities(t, y)).max() for t, y in zip(res.t, res.y))
    assert vel < 1e-10
    s0, res0, solver0 = _run(project=False)
    assert solver0.projections == (0, 0)
    assert _max_phi(s0, res0) > 1e-6


def test_motion_against_reference_and_position_analysis():
    # rtol 1e-10 (velocity scale 1e-8): crank angle within 1e-5 rad of DOP853 at rtol 1e-12
    # (measured 1.7e-6: BDF's global error over 3 s of oscillation), rocker angle on the
    # closed-form position analysis to 1e-8 rad at every output time, energy constant to
    # 1e-6 of the largest kinetic energy (measured 2.1e-7)
    opts = SolverOptions(rtol=1e-10, atol=1e-2)
    s, res, _ = _run(options=opts)
    ref = get_solver("dop853").solve(_system().problem(), T, SolverOptions(rtol=1e-12, atol=1e-4))
    assert ref.success, ref.message
    ic, ir = s.cindex["crank"], s.cindex["rocker"]
    assert np.abs(res.y[:, ic] - ref.y[:, ic]).max() < 1e-5
    assert np.ptp(res.y[:, ic]) > 0.5                                       # it moves
    th4 = np.array([ex.four_bar_angles(A, B, C, D, q)[1] for q in res.y[:, ic]])
    assert np.abs(np.angle(np.exp(1j * (res.y[:, ir] - th4)))).max() < 1e-8
    E = np.array([s.energy(t, y) for t, y in zip(res.t, res.y)])
    K = max(s.kinetic_energy(t, y) for t, y in zip(res.t, res.y))
    assert np.ptp(E) / K < 1e-6


def test_adams_projects_its_output_rows():
    # CVODE projects under BDF only: under Adams the output rows are projected
    s, res, solver = _run("cvode-adams")
    assert solver.projections == (0, 0)
    assert _max_phi(s, res) < 1e-8


def test_stepper_of_cosimulation_projects_too():
    s = _system()
    st = CvodeStepper(s.problem(), SolverOptions())
    Y = np.zeros((T.size, s.n_state))
    Y[0] = s.y0
    try:
        flag, i = st.advance_to_each(T, 1, T.size, Y, float(T[-1]))
    finally:
        st.close()
    assert flag == OK and i == T.size
    assert max(np.abs(s.residual(y[:s.nz], t)).max() for t, y in zip(T, Y)) < 1e-8


def test_compiled_projection_correction_and_error_projection():
    # the correction closes the loop, moves only the dependent coordinates, and the
    # projected error lies in the tangent space Φ_z e = 0 with e_i unchanged
    from evcosim.multibody.projection import project_state
    s = _system()
    y = s.y0.copy()
    rng = np.random.default_rng(1)
    y[:s.nz] += 1e-6 * rng.standard_normal(s.nz)
    corr, err = np.zeros_like(y), rng.standard_normal(y.size)
    err0 = err.copy()
    assert project_state(0.0, y, s.p, 1e-12, corr, err, True) == 0
    assert np.abs(s.residual((y + corr)[:s.nz], 0.0)).max() < 1e-12
    ind = s.partition[s.nd:].astype(int)
    dep = s.partition[:s.nd].astype(int)
    assert np.all(corr[ind] == 0.0) and np.all(corr[s.nz:] == 0.0) and np.abs(corr[dep]).max() > 1e-8
    assert np.all(err[ind] == err0[ind]) and np.all(err[s.nz:] == err0[s.nz:])
    J = s.jacobian((y + corr)[:s.nz], 0.0)
    assert np.abs(J @ err[:s.nz]).max() < 1e-12 * np.abs(err).max()
    assert np.abs(J @ err0[:s.nz]).max() > 1e-3                  # it was not tangent before


def test_projection_that_cannot_succeed_fails_with_partial_results():
    # a tolerance no residual meets: every projection fails, CVODE cuts the step and
    # gives up with its flag; the result keeps the rows before and says why
    s = _system()
    prob = s.problem()
    prob.projection_tol = -1.0
    res = get_solver("cvode-bdf").solve(prob, T, SolverOptions())
    assert res.status == "failed"
    assert "CV_REPTD_PROJFUNC_ERR" in res.message and "at t = " in res.message
    assert res.y.shape[0] >= 1 and np.all(res.y[0] == s.y0)


def test_block_projection_at_offsets_matches():
    # the multibody state and parameters embedded in a larger problem (as in tight coupling)
    from evcosim.multibody.projection import project_block, project_state
    s = _system()
    y = s.y0.copy()
    y[:s.nz] += 1e-6
    c1, e1 = np.zeros_like(y), np.linspace(-1.0, 1.0, y.size)
    assert project_state(0.0, y, s.p, 1e-12, c1, e1, True) == 0
    Y = np.concatenate([[7.0, 8.0], y, [9.0]])
    P = np.concatenate([[1.0, 2.0, 3.0], s.p, [4.0]])
    c2 = np.full(Y.size, np.nan)
    e2 = np.concatenate([[5.0, 6.0], np.linspace(-1.0, 1.0, y.size), [7.0]])
    assert project_block(0.0, Y, P, 1e-12, c2, e2, True, 2, y.size, 3, s.p.size) == 0
    assert np.array_equal(c2[2:-1], c1) and np.all(c2[[0, 1, -1]] == 0.0)
    assert np.array_equal(e2[2:-1], e1) and list(e2[[0, 1, -1]]) == [5.0, 6.0, 7.0]

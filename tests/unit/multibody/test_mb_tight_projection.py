"""CVODE's projection on a tightly coupled assembly holding a multibody loop.

The four-bar under gravity with a crank torque from a harmonic source, behind a
pendulum (states and parameters first in the assembled vectors, so the block
offsets are not zero), integrated by ``cvode-bdf``: the loop-closure residual at
every output time with the assembled projection against the same problem without
it, and the motion against the standalone four-bar (constant inputs) with its own
projection."""

from dataclasses import replace

import numpy as np
import pytest

from evcosim.coupling.tight import Assembly
from evcosim.multibody import Driven, MultibodySystem
from evcosim.multibody import examples as ex
from evcosim.multibody.model import JointForce
from evcosim.solvers import cvode_native
from evcosim.solvers.base import SolverOptions
from evcosim.solvers.registry import get_solver

A, B, C, D = 1.0, 3.0, 2.5, 3.0
T = np.linspace(0.0, 3.0, 301)

pytestmark = pytest.mark.skipif(not cvode_native.available(),
                                reason="SUNDIALS libraries of scikit-sundae not found")


def _four_bar():
    m = replace(ex.four_bar(A, B, C, D, gravity=True), forces=(JointForce("tau", "crank"),))
    return MultibodySystem(m, fixed=("crank",))


def _assembly(offset, amplitude, pendulum=True):
    s = _four_bar()
    src = ex.harmonic_source("src", "tau", offset=offset, amplitude=amplitude, frequency_hz=0.5,
                             unit="N m")
    subs = [src, s.subsystem("mb")]
    if pendulum:
        subs.insert(0, MultibodySystem(ex.pendulum(theta0=0.3)).subsystem("pend"))
    return s, Assembly(subs, [("src.tau", "mb.tau")])


def _max_phi(s, asm, res):
    a, b = asm.x_slices["mb"]
    return max(np.abs(s.residual(y[:s.nz], t)).max() for t, y in zip(res.t, res.y[:, a:b]))


def test_assembly_offers_the_projection_of_its_loop_member_only():
    s, asm = _assembly(0.5, 1.0)
    assert [m.name for m in asm.projecting] == ["mb"]
    assert asm.x_slices["mb"][0] == asm.x_slices["pend"][1] > 0
    assert asm.p_slices["mb"][0] > asm.p_slices["pend"][1]
    prob = asm.problem()
    assert prob.projection is asm.module().projection and prob.projection_tol == s.project_tol
    # an assembly without a constrained member: no projection, source without one
    open_only = Assembly([MultibodySystem(ex.pendulum()).subsystem("pend")], [])
    assert open_only.problem().projection is None and "def projection" not in open_only.source()
    # a coordinate driven by an input would be projected onto the constant inputs: none
    base = replace(ex.slider_crank(omega0=0.0), independent=())
    timed = replace(base, driven=(Driven("crank", "harmonic", offset=0.4, amplitude=0.3),))
    by_input = replace(base, driven=(Driven("crank", "input"),))
    assert MultibodySystem(timed).subsystem().block_projection is not None
    assert MultibodySystem(by_input).subsystem().block_projection is None


def test_loop_residual_with_the_assembled_projection_and_drift_without():
    # default settings (rtol 1e-6); measured: 2.7e-13 with, 5.2e-5 without
    s, asm = _assembly(0.5, 1.0)
    solver = get_solver("cvode-bdf")
    res = solver.solve(asm.problem(), T, SolverOptions())
    assert res.success, res.message
    n_proj, n_fail = solver.projections
    assert n_proj >= res.stats.n_steps > 0 and n_fail == 0
    with_proj = _max_phi(s, asm, res)
    prob = asm.problem()
    prob.projection = None                      # the problem as built before
    res0 = solver.solve(prob, T, SolverOptions())
    assert res0.success, res0.message
    assert solver.projections == (0, 0)
    without = _max_phi(s, asm, res0)
    print(f"max |Phi|: {with_proj:.2e} with, {without:.2e} without")
    assert with_proj < 1e-8
    assert without > 1e-6
    pa, pb = asm.x_slices["pend"]
    assert np.ptp(res.y[:, pa]) > 0.5                    # the unconstrained member swings


def test_motion_equals_the_standalone_run_with_projection():
    # a constant torque (amplitude 0): the standalone four-bar holds it as a constant input.
    # Without the pendulum the state vector, its error weights and so CVODE's steps are
    # those of the standalone run; only the route of the input differs (measured: 0.0)
    tau = 0.5
    opts = SolverOptions(rtol=1e-10, atol=1e-2)
    s, asm = _assembly(tau, 0.0, pendulum=False)
    res = get_solver("cvode-bdf").solve(asm.problem(), T, opts)
    assert res.success, res.message
    s1 = _four_bar()
    s1.set_inputs([tau])
    ref = get_solver("cvode-bdf").solve(s1.problem(), T, opts)
    assert ref.success, ref.message
    a, b = asm.x_slices["mb"]
    diff = np.abs(res.y[:, a:b] - ref.y).max()
    print(f"assembly vs standalone: {diff:.2e}")
    assert np.ptp(ref.y[:, s1.cindex["crank"]]) > 0.5          # it moves
    assert diff < 1e-8

"""The subsystems of a tight run, stepped on their own with the recorded inputs,
reproduce that run: the same objects serve both coupling methods."""

import numpy as np
import pytest

from evcosim.coupling.tight import standalone
from evcosim.solvers.base import SolverOptions
from evcosim.solvers.registry import get_solver
from evcosim.simulate import simulate


@pytest.fixture(scope="module")
def tight():
    # a fine output grid: the recorded inputs are interpolated linearly between samples
    return simulate("pedal-cycle", ["scenario.output_step_s=0.002"], rtol=1e-9, atol=0.01)


@pytest.mark.parametrize("role, states", [("powertrain", ("Ia", "If", "U0", "SOC")),
                                          ("vehicle", ("V", "omega_f", "s"))])
def test_subsystem_alone_reproduces_the_tight_run(tight, role, states):
    asm = tight.model.assembly
    sub = asm.by_name[role]
    u = np.column_stack([tight[asm_src(asm, role, i)] for i in sub.inputs])
    alone = standalone(sub, tight.t, u)
    sol = get_solver("cvode-bdf").solve(alone.problem(), tight.t, SolverOptions(rtol=1e-9, atol=0.01))
    assert sol.status == "success"
    for s in states:
        j = alone.state_names.index(f"{role}.{s}")
        ref = tight[f"{role}.{s}"]
        err = np.max(np.abs(sol.y[:, j] - ref)) / np.max(np.abs(ref))
        # limited by the linear interpolation of inputs sampled every 2 ms
        assert err < 2e-3, (s, err)


def asm_src(asm, role, inp):
    src, pos = asm.source_of[(role, inp)]
    return f"{src}.{asm.by_name[src].outputs[pos]}"

"""Coupling methods by name: how a built scenario model is integrated.

Each entry is ``run(model, method, options) -> (SolveResult, coupling summary or None)``:
``tight`` integrates the assembled model (one compiled right-hand side) with one
integrator; ``weak`` co-simulates its powertrain and vehicle units under the master
(:mod:`evcosim.coupling.weak`). ``scenario.coupling`` picks the entry; a new coupling
method is one more entry here.
"""

from __future__ import annotations


def run_tight(model, method: str, options):
    """One integrator ``method`` over the assembled state of ``model``."""
    from ..solvers.registry import get_solver
    return get_solver(method).solve(model.assembly.problem(), model.t_eval, options), None


def run_weak(model, method: str, options):
    """The powertrain and vehicle units co-simulated (the ``[coupling]`` settings)."""
    from .weak.scenario import run_weak as co_simulate
    sol, summary, _ = co_simulate(model, method, options)
    return sol, summary


#: name -> runner; the choices of ``scenario.coupling``
COUPLINGS = {"tight": run_tight, "weak": run_weak}

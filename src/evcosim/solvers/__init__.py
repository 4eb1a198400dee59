"""The integrator suite behind one protocol (:mod:`evcosim.solvers.base`).

>>> from evcosim.solvers import solve
>>> res = solve(problem, t_eval, method="cvode-bdf", rtol=1e-6)

See :data:`evcosim.solvers.registry.SOLVERS` for the names.
"""

from __future__ import annotations

from .base import OdeProblem, SolveResult, SolverOptions, SolverStats

__all__ = ["OdeProblem", "SolveResult", "SolverOptions", "SolverStats", "SOLVERS", "get_solver",
           "solve"]


def __getattr__(name):  # the registry imports SciPy and the kernels: load it on first use
    if name in ("SOLVERS", "get_solver"):
        from . import registry
        return getattr(registry, name)
    raise AttributeError(name)


def solve(problem: OdeProblem, t_eval, method: str = "cvode-bdf", **options) -> SolveResult:
    """Integrate ``problem`` with the integrator ``method``, output at ``t_eval``.

    ``options`` are the fields of :class:`SolverOptions` (rtol, atol, h,
    first_step, max_step, max_steps); an unknown one is a ConfigError."""
    from ..errors import ConfigError
    from .registry import get_solver

    solver = get_solver(method)
    try:
        opts = SolverOptions(**options)
    except TypeError:
        allowed = ", ".join(SolverOptions.__dataclass_fields__)
        raise ConfigError(f"unknown solver option(s) {sorted(options)}", key="solver",
                          allowed=allowed) from None
    return solver.solve(problem, t_eval, opts)

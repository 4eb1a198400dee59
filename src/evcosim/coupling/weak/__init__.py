"""Weak coupling (co-simulation): units advanced by their own integrators, a master
exchanging values at communication points.

* :mod:`.unit` — the unit protocol (FMI-shaped: set_inputs / do_step / get_outputs,
  get_state / set_state for rollback);
* :mod:`.native` — :class:`NativeUnit`, the project's subsystems as a unit;
* :mod:`.master` — :class:`Master` with Jacobi, Gauss-Seidel and iterated schemes,
  extrapolation orders 0-2, multirate, adaptive macro step, power-bond energy
  residual and NEPCE correction;
* :mod:`.graph` — feedthrough, algebraic loops, Gauss-Seidel order;
* :mod:`.scenario` — scenarios with ``coupling = "weak"``;
* :mod:`.examples` — the split two-mass oscillator and an algebraic loop.
"""

from __future__ import annotations

__all__ = ["Master", "WeakOptions", "WeakResult", "PowerBond", "CouplingWarning", "CouplingError",
           "NativeUnit"]


def __getattr__(name):  # keep ``import evcosim.coupling.weak.unit`` light
    if name in ("Master", "WeakOptions", "WeakResult", "PowerBond", "CouplingWarning", "CouplingError"):
        from . import master
        return getattr(master, name)
    if name == "NativeUnit":
        from .native import NativeUnit
        return NativeUnit
    raise AttributeError(name)

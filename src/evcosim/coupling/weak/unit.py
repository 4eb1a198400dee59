"""The co-simulation unit: what the weak-coupling master drives.

A unit is one subsystem advanced by its own integrator between communication
points, in the two-phase shape of FMI 2.0 co-simulation (and Chrono's
``Synchronize(time, inputs)`` then ``Advance(step)``):

    unit.setup(t0)                        initial state, time t0
    unit.set_inputs(T, coeffs)            inputs over the coming step as polynomials:
                                          u_i(t) = sum_j coeffs[i, j] (t - T)^j,
                                          coeffs shape (n_u, k + 1), k <= unit.max_input_order
    unit.do_step(T, H)                    advance from T to T + H
    unit.get_outputs() -> (n_v,)          outputs at the unit's current time
    unit.get_state() / set_state(s)       rollback (only when unit.can_rollback)

Optional: ``unit.sample_step(T, H, n) -> (times, outputs)`` advances over the
whole step once and returns the outputs at T + j H / n (j = 1 .. n) without
stopping its integrator in between; the master uses it for the samples it
interpolates (else it takes n ``do_step`` calls).

A unit whose ``max_input_order`` is 0 (a plain FMU without input derivatives) is
fed constant inputs; the master then uses zero-order extrapolation for it.
``feedthrough`` lists the (input, output) name pairs with a direct algebraic path,
from which the master detects algebraic loops.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class CoSimUnit(Protocol):
    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    units: dict                               # signal name -> unit
    feedthrough: tuple[tuple[str, str], ...]  # (input, output) pairs
    can_rollback: bool
    max_input_order: int

    def setup(self, t0: float) -> None: ...

    def set_inputs(self, T: float, coeffs: np.ndarray) -> None: ...

    def do_step(self, T: float, H: float) -> None: ...

    def get_outputs(self) -> np.ndarray: ...

    def get_state(self) -> Any: ...

    def set_state(self, state: Any) -> None: ...

"""Stepping one evaluation subsystem between communication points (a co-simulation unit).

:class:`SubsystemUnit` implements the co-simulation unit protocol
(:mod:`evcosim.coupling.weak.unit`) for a :class:`~evcosim.subsystem.Subsystem`:
the inputs over a step are the polynomial pieces the master hands to
``set_inputs`` (up to cubic), fed to the subsystem by a stateless source in a
two-block tight assembly; ``do_step(T, H)`` integrates that assembly from the
unit's state at ``T`` to ``T + H`` with one of the project's integrators
(default ``cvode-bdf``), restarted at every communication point, so the state of
the unit is only ``(t, x, input pieces)`` and rollback is a copy.

It is the engine inside the exported FMUs (:mod:`evcosim.fmi.slave`), and the
native counterpart the FMU round trip is compared against. A stop event of the
subsystem (a physical limit) inside a step is an error of that step.
"""

from __future__ import annotations

import numpy as np

from ..coupling.tight import Assembly
from ..errors import ModelError
from ..solvers.base import SolverOptions
from ..solvers.registry import get_solver
from ..subsystem import Subsystem
from ._held import MAX_ORDER, held_source, pack_coeffs

#: integrator settings of a unit unless told otherwise (also the FMU defaults)
DEFAULT_METHOD = "cvode-bdf"
DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = 0.01   # multiplier of the subsystem's per-state absolute tolerance scales

SOURCE = "held_inputs"


class SubsystemUnit:
    """A subsystem advanced by its own integrator, inputs held as polynomials."""

    def __init__(self, sub: Subsystem, *, method: str = DEFAULT_METHOD, rtol: float = DEFAULT_RTOL,
                 atol: float = DEFAULT_ATOL, max_step: float | None = None, name: str | None = None):
        self.sub = sub
        self.name = name or sub.name
        self.inputs = tuple(sub.inputs)
        self.outputs = tuple(sub.outputs)
        self.states = tuple(sub.states)
        self.units = {n: sub.units.get(n, "") for n in (*sub.states, *sub.inputs, *sub.outputs)}
        self.feedthrough = tuple((i, o) for i in sub.feedthrough for o in sub.outputs)
        self.can_rollback = True
        self.max_input_order = MAX_ORDER
        self.method = method
        self.options = SolverOptions(rtol=rtol, atol=atol, max_step=max_step)
        self._solver = get_solver(method)
        if sub.n_u:
            src = held_source(SOURCE, sub.inputs, sub.units)
            self.assembly = Assembly([src, sub], [(f"{SOURCE}.{i}", f"{sub.name}.{i}") for i in sub.inputs])
            self._src = self.assembly.p_slices[SOURCE]
        else:
            self.assembly = Assembly([sub], [])
            self._src = None
        self._p = self.assembly.params
        self._coeffs = np.zeros((sub.n_u, 1))
        self._T_in = 0.0
        self.t = 0.0
        self.x = sub.x0.copy()
        self.n_steps = 0

    # --- protocol --------------------------------------------------------------
    def setup(self, t0: float) -> None:
        self.t = float(t0)
        self.x = self.sub.x0.copy()
        self.set_inputs(t0, np.zeros((self.sub.n_u, 1)))

    def set_inputs(self, T: float, coeffs) -> None:
        coeffs = np.asarray(coeffs, dtype=float)
        coeffs = coeffs.reshape(self.sub.n_u, -1) if coeffs.size else np.zeros((self.sub.n_u, 1))
        if coeffs.shape[1] - 1 > self.max_input_order:
            raise ModelError(f"unit {self.name!r}: inputs of order {coeffs.shape[1] - 1} given, "
                             f"at most {self.max_input_order} accepted")
        self._coeffs = coeffs.copy()
        self._T_in = float(T)
        if self._src is not None:
            a, b = self._src
            pack_coeffs(self._p[a:b], float(T), coeffs)

    def do_step(self, T: float, H: float) -> None:
        T, H = float(T), float(H)
        if abs(T - self.t) > 1e-9 * max(1.0, abs(T)):
            raise ModelError(f"unit {self.name!r}: step requested from t = {T:.12g} s but the unit "
                             f"is at t = {self.t:.12g} s")
        if H <= 0.0:
            raise ModelError(f"unit {self.name!r}: step size {H!r} s must be > 0")
        if self.sub.n_x:
            prob = self.assembly.problem(t0=T, y0=self.x, p=self._p)
            sol = self._solver.solve(prob, np.array([T, T + H]), self.options)
            if sol.status != "success":
                raise ModelError(f"unit {self.name!r}, step [{T:.6g}, {T + H:.6g}] s: "
                                 f"{sol.message or sol.status} (t = {sol.t_reached:.6g} s)")
            self.x = np.array(sol.y[-1], dtype=float)
        self.t = T + H
        self.n_steps += 1

    def input_values(self, t: float | None = None) -> np.ndarray:
        """The inputs the unit sees at ``t`` (default: its current time)."""
        dt = (self.t if t is None else t) - self._T_in
        return np.polynomial.polynomial.polyval(dt, self._coeffs.T) if self._coeffs.size else \
            np.zeros(self.sub.n_u)

    def get_outputs(self) -> np.ndarray:
        v = np.zeros(self.sub.n_v)
        self.sub.outputs_fn(self.t, self.x, np.ascontiguousarray(self.input_values(), float),
                            self.sub.params, v)
        return v

    def get_state(self):
        return (self.t, self.x.copy(), self._T_in, self._coeffs.copy())

    def set_state(self, state) -> None:
        t, x, T_in, coeffs = state
        self.t = float(t)
        self.x = np.array(x, dtype=float)
        self.set_inputs(T_in, coeffs)

"""The subsystem: the one shape every model part of evcosim has.

A subsystem is a causal block with continuous states ``x``, inputs ``u`` and
outputs ``v``:

    dx/dt = f(t, x, u; p)          ``derivatives(t, x, u, p, dx)``
    v     = g(t, x, u; p)          ``outputs(t, x, u, p, v)``

``f`` and ``g`` are free numba-compiled functions over plain float64 arrays, which
write into their last argument and return nothing. ``p`` is the subsystem's packed
parameter vector (SI units; the packing is the owning module's business and is
documented there). The same object serves both coupling methods unchanged:

* tight coupling (:mod:`evcosim.coupling.tight`) generates one compiled right-hand
  side that calls the ``outputs`` and ``derivatives`` of every subsystem in a
  feedthrough-respecting order;
* standalone / weak coupling feeds the inputs from a tabulated history
  (:func:`evcosim.coupling.tight.standalone`).

Optional stop events ``events(t, x, u, p, g)`` write one value per event into ``g``;
a sign change of ``g[k]`` stops the run with ``event_messages[k]``.

States flagged in ``quadrature`` are energy integrals (J) that nothing else depends
on; they exist so that every run books its energy (see :mod:`evcosim.results.audit`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .errors import ModelError


@dataclass(frozen=True)
class Subsystem:
    """Frozen description of one subsystem instance.

    Attributes
    ----------
    name : str
        Instance name, used to prefix signals (``"powertrain.Ia"``).
    states, inputs, outputs : tuple of str
        Signal names, in vector order.
    units : dict
        Unit of every state, input and output name (SI).
    params : ndarray, shape (n_p,)
        Packed parameters handed to the compiled functions.
    x0 : ndarray, shape (n_x,)
        Initial state.
    derivatives, outputs_fn : numba dispatchers
        Module-level ``@njit(cache=True)`` functions (tight coupling imports them
        by module and name, so they must not be closures).
    feedthrough : tuple of str
        Inputs on which the outputs depend directly (algebraic path u -> v).
    depends : dict
        Output name -> the feedthrough inputs that output depends on, for outputs
        that depend on fewer than all of them (the others depend on every
        feedthrough input). Tight coupling uses it to call ``outputs`` in more than
        one pass where one subsystem's outputs feed another's that feed back (a gear
        gives the motor its speed and takes its torque), as FMI's model structure
        declares output dependencies.
    quadrature : tuple of str
        State names that are pure energy integrals: no derivative and no output
        reads them (their Jacobian columns are zero).
    events_fn : numba dispatcher or None
        Stop events; ``event_names`` and ``event_messages`` describe them.
    outputs_derivatives_fn : numba dispatcher or None
        Optional ``(t, x, u, p, v, dx)`` computing both at once, for models whose
        outputs and rates share costly algebra; tight coupling calls it when all
        inputs are known at the time the outputs are needed.
    atol : ndarray, shape (n_x,)
        Absolute tolerance scale of each state, in its unit.
    report_flag : int
        Index in ``params`` of a flag (>= 0; -1: none) that is 1 in the subsystem's
        own parameters, so every output is computed, and that a tightly coupled
        problem sets to 0 while it integrates: the subsystem may then skip outputs
        that only reports read (energies, geometry), as long as those other
        subsystems read stay exact; :meth:`~evcosim.coupling.tight.Assembly.series`
        evaluates with the flag at 1.
    dq_scale : ndarray (n_x,) or None
        Typical magnitude of each state for the difference-quotient Jacobian of the
        compiled CVODE drivers (see ``OdeProblem.dq_scale``); None: CVODE's own
        increments, unless another member of a tightly coupled problem asks.
    lightly_damped : bool
        The subsystem has lightly damped oscillatory modes (see
        ``OdeProblem.lightly_damped``); a problem with such a member is so.
    block_projection : numba dispatcher or None
        Optional ``(t, y, p, tol, corr, err, with_err, x_offset, n_x, p_offset, n_p)
        -> int``: the projection of this subsystem's states onto its constraints
        inside a larger problem (see ``OdeProblem.projection``); tight coupling binds
        the offsets. ``projection_tol`` is its tolerance.
    meta : dict
        Human-readable parameters (name -> value with unit) for reports.
    """

    name: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    units: dict
    params: np.ndarray
    x0: np.ndarray
    derivatives: Callable
    outputs_fn: Callable
    feedthrough: tuple[str, ...] = ()
    depends: dict = field(default_factory=dict)
    quadrature: tuple[str, ...] = ()
    events_fn: Callable | None = None
    outputs_derivatives_fn: Callable | None = None
    event_names: tuple[str, ...] = ()
    event_messages: tuple[str, ...] = ()
    atol: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    block_projection: Callable | None = None
    projection_tol: float = 1e-12
    report_flag: int = -1
    dq_scale: np.ndarray | None = None
    lightly_damped: bool = False

    def __post_init__(self):
        object.__setattr__(self, "params", np.ascontiguousarray(self.params, dtype=np.float64))
        object.__setattr__(self, "x0", np.ascontiguousarray(self.x0, dtype=np.float64))
        if self.x0.shape != (len(self.states),):
            raise ModelError(f"subsystem {self.name!r}: x0 has shape {self.x0.shape}, "
                             f"expected ({len(self.states)},) for states {self.states}")
        atol = np.full(len(self.states), 1e-6) if self.atol is None else np.asarray(self.atol, float)
        object.__setattr__(self, "atol", atol)
        for group, names in (("feedthrough", self.feedthrough), ("quadrature", self.quadrature)):
            pool = self.inputs if group == "feedthrough" else self.states
            for n in names:
                if n not in pool:
                    raise ModelError(f"subsystem {self.name!r}: {group} name {n!r} is not one of {pool}")
        for o, names in self.depends.items():
            if o not in self.outputs:
                raise ModelError(f"subsystem {self.name!r}: depends names output {o!r}, not one of {self.outputs}")
            for n in names:
                if n not in self.feedthrough:
                    raise ModelError(f"subsystem {self.name!r}: output {o!r} depends on {n!r}, "
                                     f"which is not a feedthrough input {self.feedthrough}")
        if self.events_fn is not None and len(self.event_names) != len(self.event_messages):
            raise ModelError(f"subsystem {self.name!r}: event_names and event_messages differ in length")

    @property
    def n_x(self) -> int:
        return len(self.states)

    @property
    def n_u(self) -> int:
        return len(self.inputs)

    @property
    def n_v(self) -> int:
        return len(self.outputs)

    def with_params(self, params=None, x0=None) -> "Subsystem":
        """A copy with other parameter values or initial state (same equations)."""
        from dataclasses import replace
        return replace(self, params=self.params if params is None else params,
                       x0=self.x0 if x0 is None else x0)

    def evaluate(self, t: float, x, u):
        """Evaluate (dx/dt, v) once from Python; for tests and inspection."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        u = np.ascontiguousarray(u, dtype=np.float64)
        dx = np.zeros(self.n_x)
        v = np.zeros(self.n_v)
        self.outputs_fn(float(t), x, u, self.params, v)
        self.derivatives(float(t), x, u, self.params, dx)
        return dx, v

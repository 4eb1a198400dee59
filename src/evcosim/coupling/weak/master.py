"""The co-simulation master: Jacobi, Gauss-Seidel and iterated coupling of units.

Units (:mod:`.unit`) exchange values only at communication points T_n; in between
each sees its inputs as polynomials (:mod:`.polynomial`). One macro step
[T, T + H]:

* **Jacobi** — every unit steps with inputs *extrapolated* (order k, through the
  last k + 1 communication points) from its sources; all units are independent
  during the step (``parallel=True`` runs them in threads: the integrators'
  library calls release the interpreter lock). Global error O(H^(k+1)).
* **Gauss-Seidel** — units step one after the other in ``gs_order`` (default: a
  unit whose outputs feed through from another unit comes after it); a unit's
  inputs from units already stepped are *interpolated* (order k) through their
  outputs sampled inside the step, the others extrapolated. Same order, smaller
  error constant; the order of the sequence matters.
* **Iterated** — waveform relaxation per macro step: the states of all units are
  saved, the step is taken, the inputs are rebuilt by interpolation of the new
  outputs, the states restored and the step repeated until the sampled coupling
  values change by less than ``iteration_tol`` (weighted), at most
  ``max_iterations`` repetitions; a step that does not converge is reported (time,
  change reached) and, with ``on_nonconvergence="error"``, ends the run.

Multirate: ``rates[unit] = m`` makes the unit communicate m times per macro step
(step H/m; the master's H is the slowest unit's step); its outputs are sampled at
its own points, its inputs follow the polynomials built at T. A unit with
``sample_step`` (native units) integrates the whole step at once and gives those
samples from its integrator's interpolation; any other unit takes m steps.

With native CVODE units the loop runs compiled (:mod:`.compiled`,
``WeakOptions.compiled``), with the same results.

Adaptive macro step (``adaptive``):

* ``"richardson"`` — from the saved state, one step H against two of H/2;
  err = ||y_H/2 - y_H|| / (2^(k+1) - 1) on the coupled outputs, weighted with
  ``atol + rtol |y|``; the two half steps are kept when err <= 1, else the step is
  rolled back and retried; H_new = H clamp(safety err^(-1/(k+2)), fac_min, fac_max)
  within [H_min, H_max].
* ``"defect"`` — no second integration: the difference at T + H between every
  extrapolated input and the value its source then delivers (the extrapolation
  defect, O(H^(k+1))), weighted the same way; rejected steps are rolled back;
  H_new = H clamp(safety err^(-1/(k+1)), ...).

Power bonds (:class:`PowerBond`, an effort and a flow exchanged in opposite
directions, torque x speed): per step the master books the energy the effort
source delivers with the flow it sees against the energy the flow source receives
with the effort it sees (trapezoid over the samples); the difference is energy
created or lost by the coupling. With ``nepce=True`` (nearly energy-preserving
coupling element, Benedikt, Watzenig & Hofer 2013) the residual not yet returned
is fed back into the next step's effort input, delta_e = E_res / (H f(T)).

Direct feedthrough closing a cycle of connections is an algebraic loop
(:mod:`.graph`): reported as a ``CouplingWarning``; ``algebraic_loop="iterate"``
(default) then switches a non-iterative scheme to the iterated one.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ...errors import ConfigError, EvcosimError, ModelError
from ...solvers.base import fixed_step_count
from . import compiled
from .graph import algebraic_loops, gauss_seidel_order
from .polynomial import fit, power_integral, value

SCHEMES = ("jacobi", "gauss-seidel", "iterated")
ADAPTIVE = ("off", "richardson", "defect")


class CouplingWarning(UserWarning):
    """A property of the coupling a user should know about (algebraic loop,
    iteration not converged, step at its lower limit)."""


class CouplingError(EvcosimError):
    """The coupling could not proceed (iteration not converged when asked to stop)."""


def nonconvergence_text(T, H, change, iterations) -> str:
    return (f"iterated coupling did not converge in the step at t = {T:.6g} s (H = {H:.3g} s): "
            f"weighted change {change:.3g} > 1 after {int(iterations)} iterations")


def at_limit_text(H_min, T, what, err) -> str:
    return (f"adaptive macro step at its lower limit H_min = {H_min:.3g} s at t = {T:.6g} s "
            f"with {what} {err:.3g} > 1")


def steps_text(max_steps, rate, n_macro, n_rejected, T, reason="") -> str:
    what = reason or f"max_steps = {max_steps} communication steps"
    return (f"{what} reached at t = {T:.6g} s ({n_macro} macro steps and {n_rejected} rejected, x rate "
            f"{rate}): the adaptive macro step became too small (raise H_min) or the run is too long for "
            f"max_steps")


@dataclass(frozen=True)
class PowerBond:
    """A power bond across the coupling: ``effort`` and ``flow`` name the two
    connection targets ("unit.input"); the effort (torque) goes one way, the flow
    (speed) the other."""

    effort: str
    flow: str
    name: str = ""


@dataclass
class WeakOptions:
    """Settings of a co-simulation run.

    scheme : "jacobi" | "gauss-seidel" | "iterated".
    order : extrapolation / interpolation order k (0, 1, 2) of every connection;
        ``orders`` overrides it per connection target ("unit.input").
    H : macro step [s] (the first one when adaptive).
    rates : unit -> integer number of communication steps per macro step.
    adaptive : "off" | "richardson" | "defect"; ``rtol``, ``atol`` (scalar or
        output name "unit.output" -> value, in its unit) weight the error;
        ``H_min``, ``H_max`` [s], ``fac_min``, ``fac_max``, ``safety`` the control.
    gs_order : unit names in Gauss-Seidel order (None: automatic).
    inner : "jacobi" | "gauss-seidel" sweep inside the iterated scheme.
    max_iterations, iteration_tol : repetitions of an iterated step at most and
        the weighted change (relative to ``atol + iteration_tol |y|``... see
        :meth:`Master._weights`) below which it has converged.
    on_nonconvergence : "warn" | "error".
    algebraic_loop : "iterate" | "warn" | "error" when the graph has one.
    bonds : power bonds to book; ``nepce`` corrects their effort inputs;
        ``nepce_min_flow`` is the smallest |flow| the correction divides by.
    samples : sub-steps of each unit per macro step whose outputs are sampled for
        interpolation (None: the largest interpolation order, at least 1).
    parallel : Jacobi units stepped in threads.
    refresh_feedthrough : after each step, re-read the outputs of units with direct
        feedthrough with their inputs set to the sources' new values (consistent
        exchanged values; FMI allows setting inputs after doStep).
    compiled : with native CVODE units, run the loop as one compiled function
        (:mod:`.compiled`, the same arithmetic); False keeps it in Python.
    breakpoints : times [s] where exchanged signals are known to be non-smooth
        (kinks of a driver's input table): a communication point is placed on
        each, and the extrapolation history restarts there (as at t0), so that
        polynomials never reach across a kink.
    max_steps : most communication steps of the fastest unit, i.e. macro steps
        (rejected ones included) x the highest rate. With a fixed step the count is
        known and a run above it is refused before it starts (ConfigError); an
        adaptive run that reaches it (or the memory budget of its history, see
        :mod:`evcosim.limits`) stops with status "failed" and its partial results.
    startup : "iterate" (default, with units that can roll back) takes the first k
        macro steps, while fewer than k + 1 communication points exist, with the
        iterated scheme, so that the start-up does not lower the order to 1;
        "plain" extrapolates through the points there are.
    """

    scheme: str = "jacobi"
    order: int = 1
    orders: dict = field(default_factory=dict)
    H: float = 1e-3
    rates: dict = field(default_factory=dict)
    adaptive: str = "off"
    rtol: float = 1e-4
    atol: object = 1e-8
    H_min: float = 1e-7
    H_max: float = math.inf
    fac_min: float = 0.2
    fac_max: float = 4.0
    safety: float = 0.9
    gs_order: tuple | None = None
    inner: str = "jacobi"
    max_iterations: int = 20
    iteration_tol: float = 1e-8
    on_nonconvergence: str = "warn"
    algebraic_loop: str = "iterate"
    bonds: tuple = ()
    nepce: bool = False
    nepce_min_flow: float = 1.0
    samples: int | None = None
    parallel: bool = False
    startup: str = "iterate"
    refresh_feedthrough: bool = True
    breakpoints: tuple = ()
    compiled: bool = True
    max_steps: int = 10_000_000

    def check(self):
        def bad(key, value, allowed):
            raise ConfigError(f"got {value!r}", key=f"coupling.{key}", allowed=allowed)

        if self.scheme not in SCHEMES:
            bad("scheme", self.scheme, ", ".join(SCHEMES))
        if self.adaptive not in ADAPTIVE:
            bad("adaptive", self.adaptive, ", ".join(ADAPTIVE))
        for k in [self.order, *self.orders.values()]:
            if k not in (0, 1, 2):
                bad("order", k, "0, 1, 2")
        if not self.H > 0:
            bad("H", self.H, "(0, inf) s")
        for u, m in self.rates.items():
            if not isinstance(m, (int, np.integer)) or m < 1:
                bad("rates", f"{u}={m}", "integers >= 1")
        if self.inner not in ("jacobi", "gauss-seidel"):
            bad("inner", self.inner, "jacobi, gauss-seidel")
        if self.on_nonconvergence not in ("warn", "error"):
            bad("on_nonconvergence", self.on_nonconvergence, "warn, error")
        if self.algebraic_loop not in ("iterate", "warn", "error"):
            bad("algebraic_loop", self.algebraic_loop, "iterate, warn, error")
        if self.max_iterations < 1:
            bad("max_iterations", self.max_iterations, "integers >= 1")
        if not isinstance(self.max_steps, (int, np.integer)) or self.max_steps < 1:
            bad("max_steps", self.max_steps, "integers >= 1")


@dataclass
class WeakResult:
    """Record of a co-simulation run.

    t : (n,) communication points [s] (accepted), outputs : unit -> (n, n_v).
    status : "success" | "event" | "failed"; event : (unit, event name, message, t).
    stats : macro_steps, communication_points, rejected_steps, iterations,
        max_iterations_used, nonconverged_steps, H_min_used, H_max_used.
    energy : bond name -> dict(per_step_J (n - 1,), total_J, abs_total_J).
    """

    t: np.ndarray
    outputs: dict
    status: str
    message: str
    event: tuple | None
    stats: dict
    energy: dict
    warnings: list
    scheme: str
    wall_time_s: float
    loops: list


class _Link:
    __slots__ = ("su", "so", "tu", "ti", "order", "name")

    def __init__(self, su, so, tu, ti, order, name):
        self.su, self.so, self.tu, self.ti, self.order, self.name = su, so, tu, ti, order, name


class Master:
    """Drives ``units`` coupled by ``connections`` ("unit.output" -> "unit.input")."""

    def __init__(self, units, connections, options: WeakOptions | None = None):
        self.options = opts = options or WeakOptions()
        opts.check()
        self.units = list(units)
        self.by_name = {u.name: u for u in self.units}
        if len(self.by_name) != len(self.units):
            raise ModelError(f"unit names must be unique, got {[u.name for u in self.units]}")
        self.links: list[_Link] = []
        seen = set()
        for c in connections:
            src, tgt = (c.source, c.target) if hasattr(c, "source") else c
            su, so = self._signal(src, "outputs")
            tu, ti = self._signal(tgt, "inputs")
            if (tu, ti) in seen:
                raise ModelError(f"input {tgt} is connected twice")
            seen.add((tu, ti))
            k = opts.orders.get(tgt, opts.order)
            k = min(k, self.by_name[tu].max_input_order)
            self.links.append(_Link(su, self.by_name[su].outputs.index(so), tu,
                                    self.by_name[tu].inputs.index(ti), k, tgt))
        for u in self.units:
            for i in u.inputs:
                if (u.name, i) not in seen:
                    raise ModelError(f"input {u.name}.{i} is not connected")
        for n in opts.rates:
            if n not in self.by_name:
                raise ConfigError(f"no unit {n!r}", key="coupling.rates", allowed=", ".join(self.by_name))
        tuples = [(l.su, self.by_name[l.su].outputs[l.so], l.tu, self.by_name[l.tu].inputs[l.ti]) for l in self.links]
        self.loops = algebraic_loops(self.units, tuples)
        self.warnings: list[str] = []
        self.scheme = opts.scheme
        if self.loops:
            text = "; ".join(" -> ".join(c) for c in self.loops)
            if opts.algebraic_loop == "error":
                raise ModelError(f"algebraic loop through direct feedthrough: {text}")
            msg = (f"algebraic loop through direct feedthrough: {text}; a non-iterative scheme is "
                   "stable only for a loop gain below 1")
            if opts.algebraic_loop == "iterate" and self.scheme != "iterated":
                self.scheme = "iterated"
                msg += "; the iterated scheme is used"
            else:
                msg += "; use scheme = 'iterated'"
            self.warnings.append(msg)
            warnings.warn(msg, CouplingWarning, stacklevel=2)
        if opts.gs_order is not None:
            order = list(opts.gs_order)
            if sorted(order) != sorted(self.by_name):
                raise ConfigError(f"gs_order {order} must name every unit once", key="coupling.gs_order",
                                  allowed=", ".join(self.by_name))
        else:
            order = gauss_seidel_order(self.units, tuples)
        self.order = order
        self.inputs_of = {u.name: [l for l in self.links if l.tu == u.name] for u in self.units}
        self._K = {u.name: max([l.order for l in self.inputs_of[u.name]] + [0]) + 1 for u in self.units}
        self._k = max([l.order for l in self.links] + [0])   # the scheme's order
        self.rate = {u.name: int(opts.rates.get(u.name, 1)) for u in self.units}
        # samples inside the step are needed of a source only where its target
        # interpolates: Gauss-Seidel targets stepped after it, every target when iterated
        pos = {n: i for i, n in enumerate(order)}
        need = {u.name: 0 for u in self.units}
        for l in self.links:
            if self.scheme == "iterated" or (self.scheme == "gauss-seidel" and pos[l.su] < pos[l.tu]):
                need[l.su] = max(need[l.su], max(l.order, 1))
        if opts.samples:
            need = {n: max(v, opts.samples) if v else 0 for n, v in need.items()}
        self.n_sub = {n: self.rate[n] * max(1, math.ceil(need[n] / self.rate[n])) for n in need}
        kmax = {u.name: max([l.order for l in self.links if l.su == u.name] + [1]) for u in self.units}
        self.n_sub_iter = {n: self.rate[n] * max(1, math.ceil(max(need[n], kmax[n]) / self.rate[n]))
                           for n in need}
        self.coupled = {u.name: sorted({l.so for l in self.links if l.su == u.name}) for u in self.units}
        self.bonds = []
        for b in opts.bonds:
            le = next((l for l in self.links if l.name == b.effort), None)
            lf = next((l for l in self.links if l.name == b.flow), None)
            if le is None or lf is None:
                raise ConfigError(f"power bond {b}: {b.effort if le is None else b.flow} is not a "
                                  "connected input", key="coupling.bonds")
            if le.su != lf.tu or lf.su != le.tu:
                raise ConfigError(f"power bond {b}: effort and flow must join the same two units in "
                                  "opposite directions", key="coupling.bonds")
            self.bonds.append((b.name or f"{b.effort}*{b.flow}", le, lf))

    def _signal(self, sig: str, kind: str):
        if "." not in sig:
            raise ModelError(f"signal {sig!r} must be written 'unit.signal'")
        u, s = sig.split(".", 1)
        if u not in self.by_name:
            raise ModelError(f"{sig}: no unit {u!r}; units are {list(self.by_name)}")
        names = getattr(self.by_name[u], kind)
        if s not in names:
            raise ModelError(f"{sig}: unit {u!r} has no {kind[:-1]} {s!r}; {kind} are {names}")
        return u, s

    # --- one macro step -----------------------------------------------------------
    def _coeffs(self, unit, T, H, fresh, hist):
        """Input polynomial coefficients (n_u, K) of ``unit`` for the step [T, T+H]:
        interpolated where ``fresh`` holds the source's samples of this step,
        extrapolated from ``hist`` otherwise."""
        links = self.inputs_of[unit.name]
        C = np.zeros((len(unit.inputs), self._K[unit.name]))
        for l in links:
            C[l.ti, :l.order + 1] = _fit(l, T, *(fresh[l.su] if l.su in fresh else _latest(l, hist)))
        if self.options.nepce:
            for name, le, lf in self.bonds:   # NEPCE: return the residual through the effort
                if le.tu != unit.name:
                    continue
                f = float(self._last[lf.su][lf.so])
                pend = self._pending[name]
                if abs(f) >= self.options.nepce_min_flow and H > 0:
                    d = pend / (H * f)
                    cap = 0.5 * max(self._scale.get((le.su, le.so), 0.0), abs(C[le.ti, 0]))
                    C[le.ti, 0] += max(-cap, min(cap, d))
        return C

    def _step_unit(self, name, T, H, C):
        """Advance one unit over [T, T+H] with inputs C; its samples (times, values)."""
        u = self.by_name[name]
        u.set_inputs(T, C)
        n = self.n_sub[name]
        if hasattr(u, "sample_step"):  # one integration, interior samples interpolated
            ts, vs = u.sample_step(T, H, n)
            if getattr(u, "event", None) or getattr(u, "failed", ""):
                self._stop = name
            return np.array([T] + ts), np.array([self._last[name]] + vs)
        h = H / n
        ts = [T]
        vs = [self._last[name]]
        for j in range(n):
            t0 = T + j * h
            u.do_step(t0, (T + H) - t0 if j == n - 1 else h)
            if getattr(u, "event", None) or getattr(u, "failed", ""):
                self._stop = name
                t_now = getattr(u, "time", t0 + h)
                ts.append(t_now)
                vs.append(u.get_outputs())
                break
            ts.append(T + H if j == n - 1 else t0 + h)
            vs.append(u.get_outputs())
        return np.array(ts), np.array(vs)

    def _sweep(self, T, H, mode, prev=None):
        """One pass over the units: mode "jacobi" or "gauss-seidel"; ``prev`` holds
        the samples of the previous iterate (iterated scheme)."""
        hist = self._hist_view()
        fresh = dict(prev or {})
        out, coeffs = {}, {}
        if mode == "jacobi":
            jobs = [(n, self._coeffs(self.by_name[n], T, H, fresh, hist)) for n in self.order]
            if self.options.parallel and len(jobs) > 1:
                res = list(self._pool().map(lambda job: self._step_unit(job[0], T, H, job[1]), jobs))
            else:
                res = [self._step_unit(n, T, H, C) for n, C in jobs]
            for (n, C), r in zip(jobs, res):
                out[n], coeffs[n] = r, C
        else:
            for n in self.order:
                C = self._coeffs(self.by_name[n], T, H, fresh, hist)
                out[n] = self._step_unit(n, T, H, C)
                coeffs[n] = C
                fresh[n] = out[n]
                if self._stop:
                    break
        return out, coeffs

    def _pool(self):
        if self._executor is None:
            from concurrent.futures import ThreadPoolExecutor
            self._executor = ThreadPoolExecutor(max_workers=len(self.units))
        return self._executor

    def _weights(self, name, idx, values, rtol):
        scale = np.array([self._scale.get((name, i), 0.0) for i in idx])
        atol = np.array([self._atol(name, i) for i in idx])
        return atol + rtol * np.maximum(scale, np.abs(values))

    def _atol(self, name, i):
        a = self.options.atol
        if isinstance(a, dict):
            return float(a.get(f"{name}.{self.by_name[name].outputs[i]}", a.get("*", 1e-8)))
        return float(a)

    def _macro(self, T, H):
        """One macro step of the scheme; returns (samples, coeffs, iterations)."""
        startup = self._startup and len(self._ht[self.order[0]]) - self._h0 <= self._k
        if self.scheme != "iterated" and not startup:
            out, coeffs = self._sweep(T, H, "jacobi" if self.scheme == "jacobi" else "gauss-seidel")
            res = out, coeffs, 0
        elif startup:
            keep = self.n_sub
            self.n_sub = self.n_sub_iter
            try:
                res = self._iterate(T, H)
            finally:
                self.n_sub = keep
        else:
            res = self._iterate(T, H)
        if self._refresh and not self._stop:
            self._refresh_outputs(T + H, res[0])
        return res

    def _refresh_outputs(self, t, out):
        """Outputs with direct feedthrough re-read at ``t`` with the inputs the
        sources give there (held constant), in Gauss-Seidel order: the exchanged
        values at a communication point are then consistent."""
        for n in self._refresh:
            u = self.by_name[n]
            C = np.zeros((len(u.inputs), 1))
            for l in self.inputs_of[n]:
                C[l.ti, 0] = out[l.su][1][-1][l.so]
            u.set_inputs(t, C)
            out[n][1][-1] = u.get_outputs()

    def _iterate(self, T, H):
        opts = self.options
        saved = {n: u.get_state() for n, u in self.by_name.items()}
        out, coeffs = self._sweep(T, H, opts.inner)
        it = 0
        change = np.inf
        while not self._stop:
            if it >= opts.max_iterations:
                self._nonconverged.append((T, change))
                msg = nonconvergence_text(T, H, change, it)
                if opts.on_nonconvergence == "error":
                    raise CouplingError(msg)
                if len(self._nonconverged) <= 5:
                    self.warnings.append(msg)
                    warnings.warn(msg, CouplingWarning, stacklevel=3)
                break
            for n, u in self.by_name.items():
                u.set_state(saved[n])
            new, coeffs = self._sweep(T, H, opts.inner, prev=out)
            it += 1
            change = 0.0
            for n, idx in self.coupled.items():
                if not idx:
                    continue
                a, b = new[n][1][:, idx], out[n][1][:, idx]
                if a.shape != b.shape:
                    change = np.inf
                    break
                w = self._weights(n, idx, a[-1], opts.iteration_tol)
                change = max(change, float(np.max(np.abs(a - b) / w)))
            out = new
            if change <= 1.0:
                break
        return out, coeffs, it

    # --- bookkeeping --------------------------------------------------------------
    def _hist_view(self):
        a = max(len(self._ht[self.order[0]]) - 3, self._h0)
        return {n: (self._ht[n][a:], self._hv[n][a:]) for n in self._ht}

    def _commit(self, T, H, out, coeffs):
        for n, (ts, vs) in out.items():
            self._ht[n].append(ts[-1])
            self._hv[n].append(vs[-1])
            self._last[n] = vs[-1]
            idx = self.coupled[n]
            if idx:
                for i, m in zip(idx, np.max(np.abs(vs[:, idx]), axis=0).tolist()):
                    if m > self._scale.get((n, i), 0.0):
                        self._scale[(n, i)] = m
        for name, le, lf in self.bonds:   # effort x the flow it saw - the flow x the effort it saw
            ta, va = out[le.su]
            tb, vb = out[lf.su]
            d = (power_integral(ta, va[:, le.so], coeffs[lf.tu][lf.ti], T)
                 - power_integral(tb, vb[:, lf.so], coeffs[le.tu][le.ti], T))
            self._energy[name].append(d)
            self._pending[name] += d

    def _checkpoint(self):
        return (self._h0, {n: u.get_state() for n, u in self.by_name.items()},
                {n: len(v) for n, v in self._ht.items()}, dict(self._last), dict(self._scale),
                {k: len(v) for k, v in self._energy.items()}, dict(self._pending))

    def _restore(self, cp):
        self._h0, states, lens, last, scale, elens, pend = cp
        for n, u in self.by_name.items():
            u.set_state(states[n])
        for n, k in lens.items():
            del self._ht[n][k:]
            del self._hv[n][k:]
        self._last, self._scale, self._pending = dict(last), dict(scale), dict(pend)
        for k, m in elens.items():
            del self._energy[k][m:]
        self._stop = None

    def _defect(self, T, H, out, hist):
        """Weighted extrapolation defect at T + H of every connection."""
        err = 0.0
        for l in self.links:
            c = _fit(l, T, *_latest(l, hist))
            actual = float(out[l.su][1][-1, l.so])
            w = self._atol(l.su, l.so) + self.options.rtol * max(self._scale.get((l.su, l.so), 0.0),
                                                                   abs(actual))
            err = max(err, abs(value(c, H) - actual) / w)
        return err

    def _richardson_error(self, big, small):
        opts = self.options
        err = 0.0
        for n, idx in self.coupled.items():
            if not idx:
                continue
            a, b = small[n][1][-1, idx], big[n][1][-1, idx]
            w = self._weights(n, idx, a, opts.rtol)
            err = max(err, float(np.max(np.abs(a - b) / w)))
        return err / (2 ** (self._k + 1) - 1)

    # --- the run ------------------------------------------------------------------
    def run(self, t0: float, t_end: float, record_times=None, progress=None) -> WeakResult:
        """Co-simulate from ``t0`` to ``t_end``. ``record_times`` are handed to units
        that record their state (native units) at those times; ``progress(t)``, when
        given, is told the time reached about every 2 % of the run."""
        opts = self.options
        wall0 = time.perf_counter()
        if opts.adaptive != "off" and not all(u.can_rollback for u in self.units):
            raise ConfigError("the adaptive macro step needs units that can roll back",
                              key="coupling.adaptive")
        if self.scheme == "iterated" and not all(u.can_rollback for u in self.units):
            raise ConfigError("iterated coupling needs units that can roll back", key="coupling.scheme")
        self._executor = None
        self._stop = None
        self._ht = {n: [] for n in self.by_name}
        self._hv = {n: [] for n in self.by_name}
        self._last, self._scale = {}, {}
        self._energy = {b[0]: [] for b in self.bonds}
        self._pending = {b[0]: 0.0 for b in self.bonds}
        self._nonconverged = []
        self._h0 = 0
        bps = sorted(float(b) for b in opts.breakpoints if t0 < b < t_end)
        self._limit, self._limit_reason = None, ""
        self._max_macro = self._check_steps(t0, t_end, len(bps))
        ib = 0
        self._refresh = [n for n in self.order if self.by_name[n].feedthrough] if opts.refresh_feedthrough else []
        self._startup = opts.startup == "iterate" and self._k > 0 and all(u.can_rollback for u in self.units)
        rt = np.zeros(0) if record_times is None else np.asarray(record_times, float)
        for u in self.units:
            if hasattr(u, "record_times"):
                u.record_times = rt
            u.setup(t0)
            v = np.asarray(u.get_outputs(), float)
            self._ht[u.name].append(t0)
            self._hv[u.name].append(v)
            self._last[u.name] = v
            for i in self.coupled[u.name]:
                self._scale[(u.name, i)] = abs(float(v[i]))
        # consistent initial inputs for outputs with feedthrough: a few fixed-point passes
        self._initial_inputs(t0)
        k = self._k
        T, H = t0, min(opts.H, t_end - t0)
        n_macro = n_comm = n_rej = n_iter = max_it = 0
        h_used = []
        status, message, event = "success", "", None
        eps = 1e-12 * max(1.0, abs(t_end))
        at_min_warned = False
        H_want = H
        every = (t_end - t0) / 50
        t_note = t0 + every if progress is not None else math.inf
        if compiled.eligible(self):
            n_macro, n_comm, n_rej, n_iter, max_it, h_used = compiled.run(self, t0, t_end, bps, progress)
            T = t_end  # nothing left for the Python loop
        while T < t_end - eps:
            if T >= t_note:
                progress(T)
                t_note = T + every
            if n_macro + n_rej >= self._max_macro:   # coupling.max_steps (adaptive; fixed: refused before)
                self._limit = T
                break
            while ib < len(bps) and bps[ib] <= T + eps:
                if abs(bps[ib] - T) <= eps:  # on a breakpoint: the history restarts here
                    self._h0 = len(self._ht[self.order[0]]) - 1
                    if opts.adaptive != "off":  # and so does the step control
                        H = min(H, H_want)
                ib += 1
            t_next = bps[ib] if ib < len(bps) else t_end
            H = min(max(H, H_want) if opts.adaptive == "off" else H, t_next - T)
            if t_next - (T + H) < 1e-9 * H:  # do not leave a sliver before the next stop
                H = t_next - T
            t_goal = T + H if T + H < t_next - eps else t_next
            if opts.adaptive == "off":
                out, coeffs, it = self._macro(T, H)
                n_iter += it
                max_it = max(max_it, it)
                if self._stop:
                    break
                self._commit(T, H, out, coeffs)
                T = t_goal
                n_macro += 1
                n_comm += 1
                h_used.append(H)
                continue
            cp = self._checkpoint()
            if opts.adaptive == "richardson":
                big, _, it0 = self._macro(T, H)
                self._restore(cp)  # (an event in the big step is found again by the halves)
                o1, c1, it1 = self._macro(T, H / 2)
                self._commit(T, H / 2, o1, c1)   # kept up to an event inside it too
                if self._stop:
                    break
                o2, c2, it2 = self._macro(T + H / 2, H / 2)
                if self._stop:
                    break
                err = self._richardson_error(big, o2) if big is not None else 0.0
                n_iter += it0 + it1 + it2
                max_it = max(max_it, it0, it1, it2)
                fac = opts.safety * err ** (-1.0 / (k + 2)) if err > 0 else opts.fac_max
                what, kept, points = "error", (T + H / 2, H / 2, o2, c2), 2
            else:  # extrapolation defect
                hist = self._hist_view()
                out, coeffs, it = self._macro(T, H)
                n_iter += it
                max_it = max(max_it, it)
                if self._stop:
                    break
                known = len(self._ht[self.order[0]]) - self._h0 > k
                err = self._defect(T, H, out, hist) if known else 0.0
                if not known:      # no estimate yet (start, breakpoint): keep the step
                    fac = 1.0
                else:
                    fac = opts.safety * err ** (-1.0 / (k + 1)) if err > 0 else opts.fac_max
                what, kept, points = "defect", (T, H, out, coeffs), 1
            if err <= 1.0 or H <= opts.H_min * (1 + 1e-9):
                if err > 1.0 and not at_min_warned:
                    at_min_warned = True
                    self._warn(at_limit_text(opts.H_min, T, what, err))
                self._commit(*kept)
                T = t_goal
                n_macro += 1
                n_comm += points
                h_used.append(H)
                H = min(opts.H_max, max(opts.H_min, H * min(opts.fac_max, max(opts.fac_min, fac))))
            else:
                self._restore(cp)
                n_rej += 1
                H = max(opts.H_min, H * min(1.0, max(opts.fac_min, fac)))
        if self._stop:
            u = self.by_name[self._stop]
            if getattr(u, "event", None):
                ev_name, msg, t_ev = u.event
                status, message, event = "event", msg, (u.name, ev_name, msg, t_ev)
            else:
                status, message = "failed", f"unit {u.name!r}: {u.failed}"
            # the other units are left at the last communication point
        elif self._limit is not None:
            status, message = "failed", steps_text(opts.max_steps, max(self.rate.values()), n_macro, n_rej,
                                                   self._limit, self._limit_reason)
        if self._executor is not None:
            self._executor.shutdown()
        energy = {}
        for name, per in self._energy.items():
            a = np.array(per)
            energy[name] = dict(per_step_J=a, total_J=float(a.sum()), abs_total_J=float(np.abs(a).sum()),
                                pending_J=float(self._pending[name]))
        stats = dict(macro_steps=n_macro, communication_points=n_comm, rejected_steps=n_rej,
                     iterations=n_iter, max_iterations_used=max_it,
                     nonconverged_steps=len(self._nonconverged),
                     H_min_used_s=float(min(h_used)) if h_used else None,   # None: no step completed
                     H_max_used_s=float(max(h_used)) if h_used else None)
        return WeakResult(t=np.array(self._ht[self.order[0]]),
                          outputs={n: np.array(v) for n, v in self._hv.items()},
                          status=status, message=message, event=event, stats=stats, energy=energy,
                          warnings=list(self.warnings), scheme=self.scheme,
                          wall_time_s=time.perf_counter() - wall0, loops=self.loops)

    def _check_steps(self, t0, t_end, n_breakpoints) -> int:
        """Macro steps allowed by ``max_steps`` (and, adaptive, by the memory budget
        of the history, :mod:`evcosim.limits`); a fixed-step run that needs more, or
        whose history would not fit in memory, is refused here."""
        opts = self.options
        rate = max(self.rate.values())
        if opts.adaptive == "off":
            n = int(fixed_step_count(t_end - t0, opts.H)) + n_breakpoints
            if n * rate > opts.max_steps:
                raise ConfigError(f"(t_end - t0) / H x rate = {t_end - t0:g} s / {opts.H:g} s x {rate} = "
                                  f"{n * rate:.3g} communication steps exceed max_steps = {opts.max_steps}",
                                  key="coupling.max_steps",
                                  allowed=f"at most max_steps: a macro step of at least "
                                  f"{(t_end - t0) * rate / opts.max_steps:.3g} s at rate {rate}, a lower rate, "
                                  "or a larger max_steps")
        from ...limits import check_table, memory_budget
        cols = 1 + len(self.units) * max(len(u.outputs) for u in self.units) + len(self.bonds)
        if opts.adaptive == "off":
            check_table(f"the coupling history ({n} macro steps)", n + 1, cols, key="coupling.H",
                        remedy="a longer macro step or a shorter run")
            return max(1, opts.max_steps // rate)
        # adaptive: the history grows with the steps taken; it stops at the budget too
        rows = 2 if opts.adaptive == "richardson" else 1   # history rows per accepted step
        by_memory = memory_budget() // (8 * cols * rows) - 1
        self._limit_reason = (f"the coupling history's memory budget ({memory_budget():.3g} B, "
                              f"{by_memory} macro steps)") if by_memory < opts.max_steps // rate else ""
        return max(1, min(opts.max_steps // rate, by_memory))

    def _warn(self, msg):
        self.warnings.append(msg)
        warnings.warn(msg, CouplingWarning, stacklevel=3)

    def _initial_inputs(self, t0):
        """Initial outputs of units with feedthrough depend on their inputs at t0:
        set constant inputs from the sources and re-read, a few passes."""
        if not any(getattr(u, "feedthrough", ()) for u in self.units):
            return
        for _ in range(3 if not self.loops else 20):
            for u in self.units:
                C = np.zeros((len(u.inputs), 1))
                for l in self.inputs_of[u.name]:
                    C[l.ti, 0] = self._last[l.su][l.so]
                u.set_inputs(t0, C)
                v = np.asarray(u.get_outputs(), float)
                self._hv[u.name][-1] = v
                self._last[u.name] = v


def _latest(link, hist):
    """The source's history samples an extrapolation goes through: the latest
    order + 1 communication points."""
    ts, vs = hist[link.su]
    return ts[-(link.order + 1):], vs[-(link.order + 1):]


def _fit(link, T, ts, vs) -> np.ndarray:
    """Coefficients (order + 1,) in t - T of the link's polynomial through its
    source's samples (times ts, output rows vs)."""
    c = np.zeros(link.order + 1)
    s = np.asarray(ts, float) - T
    fit(s, np.array([v[link.so] for v in vs], float), s.size, link.order, c)
    return c

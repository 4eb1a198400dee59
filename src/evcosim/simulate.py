"""The facade: ``simulate(scenario) -> Result``.

It only wires the stages: build the model from the scenario, take the integrator
from the registry, solve, evaluate outputs and the energy audit, summarise.
Physical stop events end the run as the scenario says ("stop": a normal end;
"error": a physical limit, reported with its time and the quantity); a solver
failure keeps the partial results and says where and why.
"""

from __future__ import annotations

import time

import numpy as np

from .errors import ConfigError
from .results.record import Result, build_columns, summarise
from .scenarios.build import Model, build_model, refuse_unused
from .scenarios.loader import SOLVER, Scenario
from .solvers.base import SolverOptions
from .coupling.registry import COUPLINGS
from .solvers.registry import check_name

AUDIT_WARNING = 1e-3   # relative energy-audit residual above which a run is flagged
#: keyword solver options of :func:`simulate` -> their [solver] keys (checked by the same schema)
SOLVER_KEYS = {"rtol": "rtol", "atol": "atol", "h": "h_s", "first_step": "first_step_s",
               "max_step": "max_step_s", "max_steps": "max_steps"}


def solver_options(cfg: dict, input_spacing: float = float("inf")) -> SolverOptions:
    """Options from the [solver] section; the largest step defaults to the shortest
    interval of the driver's input table (``Model.input_spacing``): an adaptive step
    must not stride over a pedal change or a cycle's short hill while everything is
    at rest, where it would see zero rates at both ends."""
    s = cfg["solver"]
    max_step = s["max_step_s"] or (input_spacing if np.isfinite(input_spacing) else None)
    return SolverOptions(rtol=s["rtol"], atol=s["atol"], h=s["h_s"] or None,
                         max_step=max_step, first_step=s["first_step_s"] or None,
                         max_steps=s["max_steps"])


class CompileWatch:
    """Listens to numba's compilations (``numba:compile`` events, which fire only
    on a cache miss, so a warm cache costs nothing): ``notify(text)`` is told once,
    before the first compilation, what is compiled; ``seconds`` is the time spent
    compiling, ``count`` the compilations (nested ones included), ``on_done`` is
    called after each outermost compilation (the progress bar then starts anew)."""

    def __init__(self, what: str, notify=None, on_done=None):
        self.what, self.notify, self.on_done = what, notify, on_done
        self.seconds, self.count, self._depth, self._t0 = 0.0, 0, 0, 0.0

    def listener(self):
        from numba.core import event

        watch = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                if watch._depth == 0:
                    if watch.count == 0 and watch.notify is not None:
                        from ._cache import cache_root
                        watch.notify(f"compiling {watch.what} (first run only: once per machine and evcosim "
                                     f"version, 10 s to a few minutes; cached in {cache_root()})")
                    watch._t0 = time.perf_counter()
                watch._depth += 1
                watch.count += 1

            def on_end(self, ev):
                watch._depth -= 1
                if watch._depth == 0:
                    watch.seconds += time.perf_counter() - watch._t0
                    if watch.on_done is not None:
                        watch.on_done()

        return event.install_listener("numba:compile", _Listener())


class _ProgressBar:
    """A tqdm bar in simulated seconds, shown only once a run has taken 2 s."""

    def __init__(self, t_end: float):
        from tqdm import tqdm
        self.bar = tqdm(total=round(t_end, 3), unit="s", unit_scale=False, delay=2.0, leave=False,
                        desc="simulating", bar_format="{desc} {bar} {n:.1f}/{total:.1f} s [{elapsed}<{remaining}]")

    def __call__(self, t: float):
        self.bar.update(max(0.0, min(t, self.bar.total) - self.bar.n))

    def restart(self):
        """After a compilation: shown from now on, its clock started anew."""
        self.bar.delay = 0.0
        self.bar.reset(total=self.bar.total)

    def close(self):
        self.bar.close()


def run_model(model: Model, *, method: str | None = None, options: SolverOptions | None = None,
              progress: bool = False, notify=None) -> Result:
    """Integrate a built model and assemble its Result.

    ``progress`` shows a progress bar on standard error for runs longer than 2 s
    (with the integrators that report progress: SciPy's and CVODE);
    ``notify(text)``, when given, is told before code is compiled (first run of a
    model or an integrator). The summary's ``timing_s`` gives the compile,
    integration and output times apart."""
    if method is not None:
        check_name(method, key="method")
    method = method or model.config["solver"]["method"]
    options = options or solver_options(model.config, model.input_spacing)
    bar = _ProgressBar(model.t_end) if progress else None
    options.progress = bar
    weak = model.config["scenario"]["coupling"] == "weak"
    watch = CompileWatch(f"the model and the {'weak-coupling master and ' if weak else ''}integrator {method}",
                         notify, bar.restart if bar is not None else None)
    t0 = time.perf_counter()
    with watch.listener():
        try:
            sol, coupling = COUPLINGS[model.config["scenario"]["coupling"]](model, method, options)
        except ConfigError as exc:
            # a setting refused while running (the integrator's, the master's cross-checks)
            # is placed where it was set
            if exc.key and "." in exc.key and not exc.source:
                raise exc.located(*model.scenario.locate(exc.key, row=exc.row)) from None
            raise
        finally:
            if bar is not None:
                bar.close()
            options.progress = None
        t_solved, compile_solve = time.perf_counter(), watch.seconds
        result = _assemble(model, sol, method, coupling, t0)
    t_done = time.perf_counter()
    timing = dict(compile=watch.seconds, integration=max(t_solved - t0 - compile_solve, 0.0),
                  output=max(t_done - t_solved - (watch.seconds - compile_solve), 0.0))
    result.summary["timing_s"] = timing
    result.summary["wall_time_s"] = t_done - t0   # the three together
    result.summary["solver"].update(compile_time_s=compile_solve, integration_time_s=timing["integration"],
                                    compilations=watch.count)
    return result


def _assemble(model, sol, method, coupling, t0) -> Result:
    """Status, columns, summary and warnings of a finished integration."""
    status, message = "success", ""
    if sol.status == "event":
        action = model.event_actions.get(sol.event, "error")
        status = "stopped" if action == "stop" else "error"
        message = f"t = {sol.t_reached:.6g} s: {sol.message}"
    elif sol.status == "failed":
        status = "failed"
        message = (f"the integrator {method} failed at t = {sol.t_reached:.6g} s "
                   f"(last step {sol.h_last:.3g} s): {sol.message}")
    cols, units, v = build_columns(model, sol)
    if sol.event and sol.event.endswith("power_limit") and sol.t.size:
        pt = model.roles["powertrain"]
        U, I = cols[f"{pt}.U_batt"][-1], cols[f"{pt}.I_batt"][-1]
        motor = (f", armature current {cols[f'{pt}.Ia'][-1]:.0f} A" if f"{pt}.Ia" in cols else "")
        message += (f"; the converter draws {I:.0f} A ({U * I / 1e3:.1f} kW{motor}) and the terminal "
                    f"voltage has collapsed to {U:.0f} V "
                    f"(open circuit {cols[f'{pt}.Uoc'][-1]:.0f} V)")
    wall = time.perf_counter() - t0
    summary = summarise(model, sol, cols, v, wall, status, message)
    if coupling is not None:
        summary["coupling"] = coupling
        summary["warnings"] += coupling["warnings"]
    if model.cycle is not None and summary["figures"]:
        from .drivers.cycle_tracker import tracking_warnings
        summary["warnings"] += tracking_warnings(model.cycle.t, model.cycle.v, summary["figures"], model.t_end)
    if "powertrain" in model.roles:
        from .components.bms import derating_warnings
        summary["warnings"] += derating_warnings(sol.t, cols, model.roles["powertrain"])
    res = summary["energy_audit"].get("relative_residual", 0.0)
    if res > AUDIT_WARNING:
        summary["warnings"].append(
            f"energy audit residual {res:.2e} exceeds {AUDIT_WARNING:.0e} of the throughput: the "
            f"integration is inaccurate (tighten rtol or the step) or the model books energy wrongly")
    return Result(t=sol.t, columns=cols, units=units, summary=summary, solve=sol, status=status,
                  message=message, model=model)


def simulate(scenario: Scenario | str = "cycle", overrides: list[str] | str | None = None, *,
             method: str | None = None, **solver_kwargs) -> Result:
    """Run a scenario (a built-in name, a TOML path or a loaded Scenario).

    ``overrides`` are ``section.key=value`` strings (a single string is one
    override); ``method`` and keyword solver options (rtol, atol, h, max_step,
    first_step) override the scenario's [solver]. Write the result with
    :meth:`Result.write`.
    """
    model = build_model(scenario, overrides, origin="override")
    refuse_unused(model, method)
    options = solver_options(model.config, model.input_spacing)
    for k, v in solver_kwargs.items():
        if k not in SOLVER_KEYS:
            raise ConfigError(f"unknown solver option {k!r}", allowed=", ".join(SOLVER_KEYS))
        if v is not None:   # None: the method's choice
            key = SOLVER_KEYS[k]
            v = SOLVER.by_key[key].check(v, key=f"solver.{key}", source=f"{k}={v!r}")
        if k in ("h", "first_step", "max_step") and v == 0:
            v = None        # 0 means the method's choice, as in the [solver] section
        setattr(options, k, v)
    return run_model(model, method=method, options=options)


__all__ = ["simulate", "run_model", "Result"]

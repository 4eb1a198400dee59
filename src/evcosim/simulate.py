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

from .results.record import Result, build_columns, summarise
from .scenarios.build import Model, build_model
from .scenarios.loader import SOLVER, Scenario
from .errors import ConfigError
from .solvers.base import SolverOptions
from .solvers.registry import check_name, get_solver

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


class _ProgressBar:
    """A tqdm bar in simulated seconds, shown only once a run has taken 2 s."""

    def __init__(self, t_end: float):
        from tqdm import tqdm
        self.bar = tqdm(total=round(t_end, 3), unit="s", unit_scale=False, delay=2.0, leave=False,
                        desc="simulating", bar_format="{desc} {bar} {n:.1f}/{total:.1f} s [{elapsed}<{remaining}]")

    def __call__(self, t: float):
        self.bar.update(max(0.0, min(t, self.bar.total) - self.bar.n))

    def close(self):
        self.bar.close()


def run_model(model: Model, *, method: str | None = None, options: SolverOptions | None = None,
              progress: bool = False) -> Result:
    """Integrate a built model and assemble its Result.

    ``progress`` shows a progress bar on standard error for runs longer than 2 s
    (with the integrators that report progress: SciPy's and CVODE)."""
    if method is not None:
        check_name(method, key="method")
    method = method or model.config["solver"]["method"]
    options = options or solver_options(model.config, model.input_spacing)
    bar = _ProgressBar(model.t_end) if progress else None
    options.progress = bar
    t0 = time.perf_counter()
    coupling = None
    try:
        if model.config["scenario"]["coupling"] == "weak":
            from .coupling.weak.scenario import run_weak
            sol, coupling, _ = run_weak(model, method, options)
        else:
            sol = get_solver(method).solve(model.assembly.problem(), model.t_eval, options)
    except ConfigError as exc:
        # a setting refused while running (the master's cross-checks) is placed where it was set
        if exc.key and not exc.source:
            raise exc.located(*model.scenario.locate(exc.key, row=exc.row)) from None
        raise
    finally:
        if bar is not None:
            bar.close()
        options.progress = None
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
        message += (f"; the converter draws {I:.0f} A ({U * I / 1e3:.1f} kW, armature current "
                    f"{cols[f'{pt}.Ia'][-1]:.0f} A) and the terminal voltage has collapsed to {U:.0f} V "
                    f"(open circuit {cols[f'{pt}.Uoc'][-1]:.0f} V)")
    wall = time.perf_counter() - t0
    summary = summarise(model, sol, cols, v, wall, status, message)
    if coupling is not None:
        summary["coupling"] = coupling
        summary["warnings"] += coupling["warnings"]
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
    options = solver_options(model.config, model.input_spacing)
    for k, v in solver_kwargs.items():
        if k not in SOLVER_KEYS:
            raise ConfigError(f"unknown solver option {k!r}", allowed=", ".join(SOLVER_KEYS))
        if v is not None or k in ("h", "first_step", "max_step"):   # None: the method's choice
            key = SOLVER_KEYS[k]
            v = v if v is None else SOLVER.by_key[key].check(v, key=f"solver.{key}", source=f"{k}={v!r}")
        if k in ("h", "first_step", "max_step") and v == 0:
            v = None        # 0 means the method's choice, as in the [solver] section
        setattr(options, k, v)
    return run_model(model, method=method, options=options)


__all__ = ["simulate", "run_model", "Result"]

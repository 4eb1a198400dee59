"""The integrator study: every integrator and setting on one scenario, against a
tight-tolerance reference.

For each (integrator, rtol) or (rk4, h) it records the median wall time of
``repeats`` runs after a warm-up, steps, rejected steps, right-hand side
evaluations, the status, the error against the reference (largest deviation over
the output times of each physical state and of key outputs, relative to that
signal's largest magnitude; the worst signal counts), the energy audit residual,
and an oscillation indicator: the total variation of If and of the driven wheel
speed divided by the reference's (1 for a clean run, large when a law chatters or
a fixed step is near its stability limit). Results go to a table and a
work-precision diagram (error against wall time, one line per integrator).
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np

from .scenarios.build import build_model
from .simulate import run_model, solver_options

KEY_SIGNALS = ("powertrain.Ia", "powertrain.If", "powertrain.U0", "powertrain.SOC", "powertrain.Tm",
               "powertrain.P_batt")
SPEED_SIGNALS = ("vehicle.omega_f", "bench.wm")
DEFAULT_RTOLS = (1e-3, 1e-5, 1e-7)
DEFAULT_STEPS = (1e-3, 1e-4)


@dataclass
class StudyRow:
    method: str
    setting: str
    status: str
    wall_ms: float
    steps: int
    rejected: int
    rhs: int
    error: float
    audit: float
    oscillation: float


def _tv(x):
    return float(np.sum(np.abs(np.diff(x))))


def _compare(r, ref):
    names = [n for n in (*KEY_SIGNALS, *SPEED_SIGNALS, "vehicle.V") if n in ref.columns]
    m = min(r.t.size, ref.t.size)
    err = 0.0
    for n in names:
        scale = np.max(np.abs(ref[n])) or 1.0
        err = max(err, float(np.max(np.abs(r[n][:m] - ref[n][:m])) / scale))
    osc = 0.0
    for n in ("powertrain.If", *SPEED_SIGNALS):
        if n in ref.columns:
            # the floor keeps round-off on a constant signal from reading as chatter
            floor = 1e-3 * (np.max(np.abs(ref[n])) or 1.0)
            osc = max(osc, (_tv(r[n][:m]) + floor) / (_tv(ref[n][:m]) + floor))
    return err, osc


def run_study(scenario: str, overrides=None, methods=None, rtols=DEFAULT_RTOLS, steps=DEFAULT_STEPS,
              repeats: int = 3, progress=None) -> tuple[list[StudyRow], object]:
    """Rows of the study and the reference Result."""
    from .solvers.registry import SOLVERS
    model = build_model(scenario, overrides)
    opts = solver_options(model.config, model.input_spacing)
    opts.rtol, opts.atol = 1e-11, 1e-3
    ref = run_model(model, method="cvode-bdf", options=opts)
    rows = []
    for m in methods or list(SOLVERS):
        settings = [("h", h) for h in steps] if m == "rk4" else [("rtol", r) for r in rtols]
        for kind, val in settings:
            o = solver_options(model.config, model.input_spacing)
            setattr(o, kind, val)
            times, r = [], None
            for k in range(repeats + 1):
                t0 = time.perf_counter()
                r = run_model(model, method=m, options=o)
                if k:
                    times.append(time.perf_counter() - t0)
            err, osc = _compare(r, ref)
            st = r.summary["solver"]
            rows.append(StudyRow(m, f"{kind}={val:g}", r.status, statistics.median(times) * 1e3, st["n_steps"],
                                 st["n_rejected"], st["n_rhs"], err,
                                 r.summary["energy_audit"].get("relative_residual", float("nan")), osc))
            if progress:
                progress(rows[-1])
    return rows, ref


def format_table(rows: list[StudyRow]) -> str:
    out = ["| integrator | setting | status | wall [ms] | steps | rejected | rhs | max rel. error | audit | TV ratio |",
           "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        out.append(f"| {r.method} | {r.setting} | {r.status} | {r.wall_ms:.1f} | {r.steps} | {r.rejected} | "
                   f"{r.rhs} | {r.error:.1e} | {r.audit:.1e} | {r.oscillation:.2f} |")
    return "\n".join(out)


def work_precision_plot(rows: list[StudyRow], path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5), dpi=100)
    for m in dict.fromkeys(r.method for r in rows):
        pts = [(r.wall_ms, max(r.error, 1e-16)) for r in rows if r.method == m and r.status == "success"]
        if pts:
            x, y = zip(*sorted(pts))
            ax.loglog(x, y, "o-", label=m)
    ax.set_xlabel("wall time [ms]")
    ax.set_ylabel("max relative error against the reference [-]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("work-precision")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)

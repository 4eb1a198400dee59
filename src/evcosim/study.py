"""The integrator study: every integrator and setting on one scenario, against a
tight-tolerance reference.

For each (integrator, rtol) or (rk4, h) it records the shortest wall time of
``repeats`` runs after an untimed warm-up run (compilation, first-call costs),
steps, rejected steps, right-hand side evaluations, the status, the error against
the reference (largest deviation over the output times of each physical state and
of key outputs, relative to that signal's largest magnitude; the worst signal
counts), the energy audit residual, and an oscillation indicator: the total
variation of If and of the driven wheel speed divided by the reference's (1 for a
clean run, large when a law chatters or a fixed step is near its stability limit).
Results go to a table and a work-precision diagram (error against wall time, one
line per integrator).

Tolerances: a setting ``rtol`` tightens the absolute tolerance with it, below the
scenario's own rtol: atol = scenario atol * min(1, rtol / scenario rtol)
(:func:`atol_for`). With the absolute scales held, the error stops falling once
they dominate: where a signal is small (currents at the start, the field current
where field weakening begins). Measured on full-throttle, cvode-bdf with atol held
at 1: 1.1e-2, 1.8e-3, 6.1e-4, 5.8e-4 at rtol 1e-3, 1e-5, 1e-7, 1e-9; with the rule:
1.1e-2, 1.8e-3, 1.3e-4, 3.1e-6.

The reference is cvode-bdf at rtol 1e-13 with the absolute scales times 1e-7; its
accuracy is estimated by its distance to a run ten times looser (``REF_CHECK``)
and reported (:func:`notes`). A looser reference (rtol 1e-11, scales times 1e-3)
was 1.0e-5 off (the field current where field weakening begins, a kink of the
field law that the integrator steps over without stopping), which hid the tightest
settings' errors.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .scenarios.build import build_model
from .simulate import run_model, solver_options

KEY_SIGNALS = ("powertrain.Ia", "powertrain.If", "powertrain.U0", "powertrain.SOC", "powertrain.Tm",
               "powertrain.P_batt")
SPEED_SIGNALS = ("vehicle.omega_f", "bench.wm")
DEFAULT_RTOLS = (1e-3, 1e-5, 1e-7)
DEFAULT_STEPS = (1e-3, 1e-4)
REFERENCE = ("cvode-bdf", 1e-13, 1e-7)   # method, rtol, multiplier of the absolute scales
REF_CHECK = ("cvode-bdf", 1e-12, 1e-6)   # ten times looser: its distance estimates the reference's error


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


def check_settings(methods, rtols, steps, repeats, *, prefix: str = "") -> None:
    """Refuse what a run would refuse, before the reference is computed: unknown
    integrators, tolerances outside the ``[solver] rtol`` range, steps outside
    ``[solver] h_s`` or zero, fewer than one repeat. ``prefix`` is "--" for the
    command line's option names."""
    from .scenarios.loader import SOLVER
    from .solvers.registry import SOLVERS
    for m in methods or ():
        if m not in SOLVERS:
            raise ConfigError(f"unknown integrator {m!r}", key=f"{prefix}methods", allowed=", ".join(SOLVERS))
    rtol, h = SOLVER.by_key["rtol"], SOLVER.by_key["h_s"]
    if not rtols:
        raise ConfigError("no tolerance given", key=f"{prefix}rtols", allowed=rtol.allowed())
    for r in rtols:
        rtol.check(r, key=f"{prefix}rtols")
    for x in steps:
        if h.check(x, key=f"{prefix}steps") == 0.0:
            raise ConfigError("0.0 is out of range", key=f"{prefix}steps", allowed="a step > 0 s")
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ConfigError(f"got {repeats!r}", key=f"{prefix}repeats", allowed="an integer >= 1")


def atol_for(rtol: float, config: dict) -> float:
    """The atol multiplier of a study setting: the scenario's, tightened in
    proportion below the scenario's rtol (so the absolute part of the tolerance
    never dominates more than in the scenario's own run)."""
    s = config["solver"]
    return s["atol"] * min(1.0, rtol / s["rtol"])


def _reference(model, method, rtol, atol):
    opts = solver_options(model.config, model.input_spacing)
    opts.rtol, opts.atol = rtol, atol
    return run_model(model, method=method, options=opts)


def _timed(model, method, options, repeats):
    """Shortest wall time [s] of ``repeats`` runs after one untimed warm-up run (numba
    compilation or a cache load, a solver's first-call set-up), and the last Result.
    The shortest, as the timeit module advises: other processes taking the CPU only
    add time (measured on a shared machine: runs of 2 ms took 10 ms one time in two)."""
    r = run_model(model, method=method, options=options)      # warm-up, not timed
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = run_model(model, method=method, options=options)
        times.append(time.perf_counter() - t0)
    return min(times), r


def run_study(scenario: str, overrides=None, methods=None, rtols=DEFAULT_RTOLS, steps=DEFAULT_STEPS,
              repeats: int = 3, progress=None) -> tuple[list[StudyRow], object]:
    """Rows of the study and the reference Result (its ``summary["study_reference"]``
    holds its settings and estimated error)."""
    from .solvers.registry import SOLVERS
    check_settings(methods, rtols, steps, repeats)
    model = build_model(scenario, overrides)
    ref = _reference(model, *REFERENCE)
    check = _reference(model, *REF_CHECK)
    ref.summary["study_reference"] = dict(
        method=REFERENCE[0], rtol=REFERENCE[1], atol=REFERENCE[2], status=ref.status,
        error_estimate=_compare(check, ref)[0] if ref.ok and check.ok else float("nan"))
    rows = []
    for m in methods or list(SOLVERS):
        if m == "rk4":
            settings = [(f"h={h:g}", dict(h=h)) for h in steps]
        else:
            settings = [(f"rtol={r:g}, atol={atol_for(r, model.config):g}",
                         dict(rtol=r, atol=atol_for(r, model.config))) for r in rtols]
        for label, values in settings:
            o = solver_options(model.config, model.input_spacing)
            for k, v in values.items():
                setattr(o, k, v)
            wall, r = _timed(model, m, o, repeats)
            err, osc = _compare(r, ref)
            st = r.summary["solver"]
            rows.append(StudyRow(m, label, r.status, wall * 1e3, st["n_steps"],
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


def notes(ref) -> str:
    """What the table's settings and errors mean (Markdown), with the reference's
    settings and its estimated error."""
    info = ref.summary.get("study_reference", {})
    cfg = ref.summary["parameters"]["solver"]
    return "\n".join([
        f"Reference: {info.get('method')} at rtol {info.get('rtol', float('nan')):g}, absolute scales times "
        f"{info.get('atol', float('nan')):g} ({info.get('status')}); its estimated error (distance to a run "
        f"ten times looser) is {info.get('error_estimate', float('nan')):.1e}: smaller errors in the table are "
        "not resolved.",
        f"Each rtol setting tightens atol with it below the scenario's rtol {cfg['rtol']:g}: "
        f"atol = {cfg['atol']:g} * min(1, rtol / {cfg['rtol']:g}). With atol held, the error stops falling "
        "where a signal is small (the currents at the start, the field current where field weakening "
        "begins) and the absolute tolerance rules.",
        "Wall times are the shortest of the timed runs after one untimed warm-up run per setting.",
    ])


#: marker per series: with the 10 colours of the cycle no two of 13+ series look alike
MARKERS = ("o", "s", "^", "v", "D", "P", "X", "*", "h", "<", ">", "p", "d", "H", "8")


def work_precision_figure(rows: list[StudyRow]):
    """The work-precision diagram as a matplotlib Figure: one line per integrator
    (colour and marker) through its settings in the order given, the legend outside
    the axes."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 5), dpi=100)
    for k, m in enumerate(dict.fromkeys(r.method for r in rows)):
        pts = [(r.wall_ms, max(r.error, 1e-16)) for r in rows if r.method == m and r.status == "success"]
        if pts:    # joined in the order of the settings (loose to tight), not of the noisy times
            x, y = zip(*pts)
            ax.loglog(x, y, "-", marker=MARKERS[k % len(MARKERS)], color=f"C{k % 10}", label=m)
    ax.set_xlabel("wall time [ms]")
    ax.set_ylabel("max relative error against the reference [-]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_title("work-precision")
    fig.tight_layout()
    return fig


def work_precision_plot(rows: list[StudyRow], path) -> None:
    """Write :func:`work_precision_figure` to ``path`` (PNG)."""
    import matplotlib.pyplot as plt
    fig = work_precision_figure(rows)
    try:
        fig.savefig(path, bbox_inches="tight")
    finally:
        plt.close(fig)

"""Integrator comparison: work against precision on the full-throttle launch.

Runs six registered integrators at rtol 1e-3, 1e-5 and 1e-7 against a CVODE BDF
reference at rtol 1e-11 (the study behind ``evcosim study``), prints the table and
draws the work-precision diagram: the error against the reference over the wall
time, one line per integrator.

    python examples/integrator_comparison.py [OUTDIR]
"""

import sys
from pathlib import Path

from evcosim.study import format_table, run_study, work_precision_plot

METHODS = ("cvode-bdf", "cvode-adams", "rosenbrock23", "trapezoid", "radau", "lsoda")
RTOLS = (1e-3, 1e-5, 1e-7)


def main(outdir=None):
    out = Path(outdir or "out")
    out.mkdir(parents=True, exist_ok=True)
    rows, _ = run_study("full-throttle", methods=METHODS, rtols=RTOLS, repeats=1)
    print(format_table(rows))
    work_precision_plot(rows, out / "integrator_comparison.png")
    print("claim: every integrator succeeds, closes the energy audit below 1e-3 at rtol 1e-5 "
          "and tighter, and has a smaller error at rtol 1e-7 than at 1e-3")
    for m in METHODS:
        mine = [r for r in rows if r.method == m]
        assert all(r.status == "success" for r in mine), m
        assert all(r.audit < 1e-3 for r in mine[1:]), m
        err = [r.error for r in mine]
        print(f"  {m:<13} error {err[0]:.1e} at rtol {RTOLS[0]:g} -> {err[-1]:.1e} at rtol {RTOLS[-1]:g}")
        assert err[-1] < err[0], (m, err)
    return rows


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

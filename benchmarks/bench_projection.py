"""Drift control under the default integrator: CVODE BDF with and without projection.

Run ``python benchmarks/bench_projection.py [--repeats 7] [--plot FIG.png]``. For the
four-bar under gravity (3 s) and the car-like rig falling freely on its suspension
(2 s; 8 loops, 16 constraint rows), both integrated by ``cvode-bdf`` at the default
settings (rtol 1e-6, the engine's absolute scales) with 301 output rows, it reports
the largest loop-closure residual max |Φ| over the output rows, the steps, the
projections CVODE made and the integrator's wall time, median of ``--repeats`` runs
after one warm-up run (compilation excluded). ``--plot`` draws max |Φ| against time
with and without projection. Not a test: the times depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _machine import machine  # noqa: E402

from evcosim.multibody import MultibodySystem  # noqa: E402
from evcosim.multibody import examples as ex  # noqa: E402
from evcosim.solvers.base import SolverOptions  # noqa: E402
from evcosim.solvers.registry import get_solver  # noqa: E402


def _cases():
    return [("four-bar, gravity", lambda: MultibodySystem(ex.four_bar(gravity=True), fixed=("crank",)),
             3.0),
            ("car-like rig, free fall", lambda: MultibodySystem(ex.car_rig()), 2.0)]


def _phi(s, res):
    """max |Φ| (over the rows of Φ) at each output row."""
    return np.array([np.abs(s.residual(y[:s.nz], t)).max() for t, y in zip(res.t, res.y)])


def measure(build, t_end, project, repeats):
    t = np.linspace(0.0, t_end, 301)
    walls = []
    s = build()
    solver = get_solver("cvode-bdf")
    prob = s.problem(project=project)
    for k in range(repeats + 1):   # run 0 is the warm-up
        res = solver.solve(prob, t, SolverOptions())
        if res.status != "success":
            raise RuntimeError(res.message)
        if k:
            walls.append(res.stats.wall_time_s)
    return dict(t=res.t, phi=_phi(s, res), steps=res.stats.n_steps, rhs=res.stats.n_rhs,
                proj=solver.projections[0], wall=float(np.median(walls)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--plot", default=None, help="write the drift figure to this PNG")
    a = ap.parse_args(argv)
    print(f"Machine: {machine()}\n")
    print("| mechanism | projection | max abs(Phi) | steps | rhs evals | projections | "
          "solver wall [ms] | time ratio |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    curves = []
    for name, build, t_end in _cases():
        off = measure(build, t_end, False, a.repeats)
        on = measure(build, t_end, True, a.repeats)
        for label, r in (("off", off), ("on", on)):
            print(f"| {name} | {label} | {r['phi'].max():.1e} | {r['steps']} | {r['rhs']} | "
                  f"{r['proj']} | {1e3 * r['wall']:.2f} | {r['wall'] / off['wall']:.2f} |")
        curves.append((name, off, on))
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, len(curves), figsize=(10, 3.6))
        for ax, (name, off, on) in zip(np.atleast_1d(axes), curves):
            floor = 1e-17   # an exact zero (the initial row) shown at the floor of the axis
            ax.semilogy(off["t"], np.maximum(off["phi"], floor), label="without projection")
            ax.semilogy(on["t"], np.maximum(on["phi"], floor), label="CVODE projection")
            ax.axhline(1e-8, color="k", lw=0.8, ls="--", label="1e-8")
            ax.set_title(f"{name} (cvode-bdf, rtol 1e-6)", fontsize=9)
            ax.set_xlabel("t [s]")
            ax.set_ylabel("max |Φ| at the output rows")
            ax.set_ylim(1e-17, 1e-2)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(a.plot, dpi=110)
        print(f"\nfigure: {a.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

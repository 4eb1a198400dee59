"""Wall time of every registered integrator on stiff test problems.

    python benchmarks/bench_solvers.py [--repeat 5] [--solvers rk4,radau,...] [--no-cache-check]

Problems: Robertson's kinetics (3 states, t in [0, 40], rtol 1e-6, per-state
atol 1e-8/1e-14/1e-8) and a 10-node diffusion chain with cubic loss
(eigenvalues down to about -4.8e4, t in [0, 2], rtol 1e-6, atol 1e-8), output
every 0.1 s. For each solver: one warm-up run (compilation, caches) excluded,
then the median wall time of ``--repeat`` runs, steps, rejections, rhs
evaluations, Jacobians, LU factorisations, status and the largest error against
a tight-tolerance Radau reference relative to each state's range. rk4 runs with
a fixed step below its stability limit (given in the table). Explicit methods
are capped at 200 000 steps, so on these problems they may end "failed".

Then the cache check: the first solve of a fresh process, for the compiled
integrators, once with a cold numba cache and once warm (a second process), to
show that the generated step loops are loaded from disk. The cache folder is
keyed by a fingerprint of the package source (printed): if it changes between
the processes, the "warm" run compiles again.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from _machine import machine  # noqa: E402


def problems():
    from _solver_problems import heat_chain, robertson

    from evcosim.solvers.base import OdeProblem
    rob = OdeProblem(rhs=robertson, p=np.array([0.04, 3e7, 1e4]), y0=np.array([1.0, 0.0, 0.0]),
                     atol=np.array([1e-8, 1e-14, 1e-8]))
    heat = OdeProblem(rhs=heat_chain, p=np.array([40.0, 1.0, 2 * np.pi]), y0=np.zeros(10),
                      atol=np.full(10, 1e-8))
    return [("robertson (3)", rob, np.linspace(0.0, 40.0, 401), 1e-4),
            ("heat chain (10)", heat, np.linspace(0.0, 2.0, 21), 2e-5)]


def run_table(names, repeat):
    from evcosim.solvers.base import SolverOptions
    from evcosim.solvers.registry import get_solver

    for title, pr, te, h_rk4 in problems():
        ref = get_solver("radau").solve(pr, te, SolverOptions(rtol=1e-11, atol=1e-6))
        rng = np.ptp(ref.y, axis=0)
        rng[rng == 0] = 1.0
        print(f"\n{title}: t in [0, {te[-1]:g}], rtol 1e-6, {te.size} output times")
        print(f"{'solver':15s} {'median ms':>10s} {'steps':>8s} {'rej':>6s} {'rhs':>9s} "
              f"{'jac':>6s} {'lu':>7s} {'max rel err':>12s}  status")
        for name in names:
            if name == "rk4":
                o = SolverOptions(h=h_rk4)
            else:
                o = SolverOptions(rtol=1e-6, atol=1.0, max_steps=200_000)
            solver = get_solver(name)
            r = solver.solve(pr, te, o)  # warm-up
            reps = repeat if r.stats.wall_time_s < 2.0 else 1
            times = []
            for _ in range(reps):
                r = solver.solve(pr, te, o)
                times.append(r.stats.wall_time_s)
            s = r.stats
            m = min(len(r.t), len(ref.t))
            err = np.max(np.abs(r.y[:m] - ref.y[:m]) / rng) if m else np.nan
            label = f"{name} h={h_rk4:g}" if name == "rk4" else name
            print(f"{label:15s} {1e3 * np.median(times):10.2f} {s.n_steps:8d} {s.n_rejected:6d} "
                  f"{s.n_rhs:9d} {s.n_jac:6d} {s.n_lu:7d} {err:12.2e}  {r.status}"
                  + ("" if r.status == "success" else f" at t={r.t_reached:.4g}"))


CHILD = r"""
import sys, time
sys.path.insert(0, {here!r})
t0 = time.perf_counter()
import numpy as np
from evcosim.solvers.base import SolverOptions
from evcosim.solvers.registry import get_solver
import bench_solvers as b
pr = b.problems()[1][1]
t1 = time.perf_counter()
out = []
for name, o in (("rk4", SolverOptions(h=2e-5)), ("rosenbrock23", SolverOptions()),
                ("trapezoid", SolverOptions())):
    a = time.perf_counter()
    r = get_solver(name).solve(pr, np.linspace(0.0, 0.2, 3), o)
    out.append(f"{{name}}={{time.perf_counter() - a:.3f}}")
from evcosim._cache import FINGERPRINT
print("import=%.3f " % (t1 - t0) + " ".join(out) + " (package fingerprint " + FINGERPRINT + ")")
"""


ARG_MODULE = """
import numpy as np
from numba import njit


@njit(cache=True)
def rhs(t, y, p, dy):
    dy[0] = -p[0] * y[0]


@njit(cache=True)
def loop(f, y0, p, h, n):
    y = y0.copy()
    dy = np.empty_like(y)
    t = 0.0
    for i in range(n):
        f(t, y, p, dy)
        y += h * dy
        t += h
    return y
"""

ARG_CHILD = r"""
import sys, time
sys.path.insert(0, {d!r})
import numpy as np
import argloop
a = time.perf_counter()
argloop.loop(argloop.rhs, np.ones(1), np.ones(1), 1e-3, 10)
hits = sum(argloop.loop.stats.cache_hits.values())
print("first call %.3f s, cache hits %d" % (time.perf_counter() - a, hits))
"""


def dispatcher_argument_check():
    """The design that does not work: a cached loop receiving the rhs as argument."""
    import tempfile
    print("\ncontrol: cache=True loop taking the rhs dispatcher as an argument "
          "(one-line Euler loop)")
    with tempfile.TemporaryDirectory() as d:
        with open(os.path.join(d, "argloop.py"), "w") as f:
            f.write(ARG_MODULE)
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(d, "cache"))
        for k in (1, 2, 3):
            out = subprocess.run([sys.executable, "-c", ARG_CHILD.format(d=d)], env=env,
                                 capture_output=True, text=True)
            print(f"  process {k}: {out.stdout.strip() or out.stderr.strip()[-300:]}")


def cache_check():
    import tempfile
    print("\ncache check: first solve in a new process [s] (rk4, rosenbrock23, trapezoid; "
          "10-state problem)")
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, EVCOSIM_CACHE_DIR=d)
        env.pop("NUMBA_CACHE_DIR", None)
        code = CHILD.format(here=HERE)
        for label in ("cold cache", "warm cache (2nd process)", "warm cache (3rd process)"):
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                 text=True)
            print(f"  {label:26s} {out.stdout.strip() or out.stderr.strip()[-300:]}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--solvers", default="")
    ap.add_argument("--no-cache-check", action="store_true")
    a = ap.parse_args(argv)
    from evcosim.solvers.registry import SOLVERS
    names = [s for s in a.solvers.split(",") if s] or list(SOLVERS)
    print(machine())
    run_table(names, a.repeat)
    if not a.no_cache_check:
        cache_check()
        dispatcher_argument_check()


if __name__ == "__main__":
    main()

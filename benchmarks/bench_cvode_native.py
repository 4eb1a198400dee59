"""CVODE through scikit-sundae (a Python call per right-hand side) against CVODE
driven from compiled code, on the built-in scenarios.

    python benchmarks/bench_cvode_native.py [--repeat 5] [scenario ...]

For every scenario: warm wall time of one solve (median of ``--repeat`` runs
after one warm-up run, which is excluded), steps, right-hand side evaluations,
and the largest difference of the two trajectories relative to each state's
range. Then the first solve of a new process with numba's disk cache warm
(measured in a child process, after a first child has filled the cache), split
into numba's one-time start-up (the first cached function loaded in a process)
and the solve itself.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _machine import machine  # noqa: E402

SCENARIOS = ("full-throttle", "bench", "pedal-cycle", "cycle")


def _setup(name):
    from evcosim.scenarios.build import build_model
    from evcosim.simulate import solver_options
    m = build_model(name)
    return m.assembly.problem(), m.t_eval, solver_options(m.config)


def warm(name: str, repeat: int) -> dict:
    from evcosim.solvers.cvode import CvodeBDF
    from evcosim.solvers.cvode_native import NativeCvodeBDF
    pr, t, o = _setup(name)
    out = {"n": pr.n, "n_out": t.size}
    res = {}
    for key, cls in (("py", CvodeBDF), ("native", NativeCvodeBDF)):
        s = cls()
        s.solve(pr, t, o)  # warm-up: compilation, caches
        walls = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            r = s.solve(pr, t, o)
            walls.append(time.perf_counter() - t0)
        res[key] = r
        out[key] = float(np.median(walls))
        out[key + "_min"] = float(np.min(walls))
    a, b = res["py"], res["native"]
    out["steps"] = b.stats.n_steps
    out["n_rhs"] = b.stats.n_rhs
    out["status"] = b.status
    if a.y.shape == b.y.shape:
        scale = np.ptp(a.y, axis=0) + o.atol * pr.atol
        out["diff"] = float(np.max(np.abs(a.y - b.y) / scale))
    else:
        out["diff"] = float("nan")
    return out


def first_run(name: str) -> dict:
    """In this (new) process: numba start-up, then the first native solve."""
    t0 = time.perf_counter()
    pr, t, o = _setup(name)
    t1 = time.perf_counter()
    pr.rhs(pr.t0, pr.y0.copy(), pr.p, np.zeros(pr.n))  # loads a cached function: numba start-up
    t2 = time.perf_counter()
    from evcosim.solvers.cvode_native import NativeCvodeBDF
    r = NativeCvodeBDF().solve(pr, t, o)
    t3 = time.perf_counter()
    return {"build": t1 - t0, "numba_start": t2 - t1, "first_solve": t3 - t2,
            "status": r.status}


def child(name: str) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--first-run", name]
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", default=list(SCENARIOS))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--first-run", metavar="SCENARIO", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.first_run:
        print(json.dumps(first_run(a.first_run)))
        return
    print(machine())
    print(f"warm wall time of one solve, median of {a.repeat} (warm-up excluded), CVODE BDF, "
          "scenario tolerances")
    head = (f"{'scenario':14s} {'n':>3s} {'outputs':>7s} {'steps':>6s} {'rhs':>6s} "
            f"{'scikit-sundae':>13s} {'native':>9s} {'(min)':>9s} {'speed-up':>8s} {'max diff':>9s}")
    print(head)
    print("-" * len(head))
    for name in a.scenarios:
        w = warm(name, a.repeat)
        print(f"{name:14s} {w['n']:3d} {w['n_out']:7d} {w['steps']:6d} {w['n_rhs']:6d} "
              f"{w['py'] * 1e3:10.2f} ms {w['native'] * 1e3:6.2f} ms {w['native_min'] * 1e3:6.2f} ms "
              f"{w['py'] / w['native']:7.1f}x "
              f"{w['diff']:9.1e}")
    print("\nfirst native solve in a new process (numba disk cache warm)")
    print(f"{'scenario':14s} {'numba start-up':>14s} {'first solve':>11s}")
    for name in a.scenarios:
        child(name)  # fills the cache if needed
        c = child(name)
        print(f"{name:14s} {c['numba_start'] * 1e3:11.0f} ms {c['first_solve'] * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()

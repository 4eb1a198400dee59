"""Benchmark of the multibody engine: one right-hand side evaluation after warm-up.

Run ``python benchmarks/bench_multibody.py``. Reports, per mechanism, the
coordinates / independent velocities / constraint rows, microseconds per
evaluation of the compiled ``free_rhs`` (the subsystem's derivatives with the
inputs held), and the time of the first call (JIT compile, or loading the cache).
Not a test: numbers depend on the machine.
"""

from __future__ import annotations

import sys
import time

import numpy as np


def _timeit(fn, *args, n_min=2000, t_min=0.5):
    fn(*args)
    n, best = n_min, np.inf
    t_total = 0.0
    while t_total < t_min:
        t0 = time.perf_counter()
        for _ in range(n):
            fn(*args)
        dt = time.perf_counter() - t0
        t_total += dt
        best = min(best, dt / n)
    return best


def main(argv=None):
    t0 = time.perf_counter()
    from evcosim.multibody import MultibodySystem, examples as ex
    from evcosim.multibody.dynamics import free_rhs
    t_import = time.perf_counter() - t0
    cases = [("10-body chain", ex.chain(10)),
             ("30-body tree", ex.random_tree(30, seed=3, types=("revolute", "prismatic", "universal",
                                                                 "spherical"))),
             ("four-bar", ex.four_bar()),
             ("car-like rig (14 dof, closed loops)", ex.car_rig())]
    rows = []
    for i, (label, model) in enumerate(cases):
        t0 = time.perf_counter()
        s = MultibodySystem(model)
        t_build = time.perf_counter() - t0
        y, p = s.y0.copy(), s.p
        dy = np.empty(y.size)
        t0 = time.perf_counter()
        free_rhs(0.0, y, p, dy)
        t_first = time.perf_counter() - t0
        us = _timeit(free_rhs, 0.0, y, p, dy) * 1e6
        rows.append((label, s.nz, s.ni, s.nm, us, t_build, t_first))
    print(f"import {t_import:.2f} s")
    print(f"| mechanism | z | ż_i | Φ rows | µs / rhs | build (incl. compile) [s] | first rhs call [s] |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.2f} | {r[5]:.2f} | {r[6]:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

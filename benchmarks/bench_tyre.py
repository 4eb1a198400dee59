"""Benchmark of the Magic Formula tyre: one combined-slip evaluation of four wheels.

Run ``python benchmarks/bench_tyre.py``. Four tyres (the 205/60R15 set, left and
right mirrored) get combined Fx, Fy and Mz (``evcosim.vehicle.tyre.forces``) at
slips, loads and cambers that change every call (read from arrays made beforehand),
inside one compiled loop, as a car's right-hand side will call them. It reports the
median and best of 7 batches in CPU time of the process, per four-wheel evaluation
and per tyre, after a warm-up call (compile time excluded).
Not a test: the numbers depend on the machine and its load.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from numba import njit

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _machine import machine  # noqa: E402
from evcosim.vehicle.tyre import coefficient_array, forces, shipped_tyre  # noqa: E402


@njit(cache=True)
def _loop(P, kappa, alpha, fz, gamma):
    acc = 0.0
    for i in range(kappa.shape[0]):
        for w in range(4):
            fx, fy, mz = forces(P[w], kappa[i, w], alpha[i, w], fz[i, w], gamma[i, w], 1.0, 1.0)
            acc += fx + fy + mz
    return acc


def main(n: int = 100_000, reps: int = 7) -> None:
    tyre = shipped_tyre("205/60R15")
    P = np.array([coefficient_array(tyre, side=s) for s in ("left", "right", "left", "right")])
    rng = np.random.default_rng(1)
    kappa = rng.uniform(-0.2, 0.2, (n, 4))
    alpha = rng.uniform(-0.15, 0.15, (n, 4))
    fz = rng.uniform(2000.0, 6000.0, (n, 4))
    gamma = rng.uniform(-0.03, 0.03, (n, 4))
    _loop(P, kappa[:10], alpha[:10], fz[:10], gamma[:10])      # compile / load from cache
    per = []
    for _ in range(reps):
        t0 = time.process_time()
        _loop(P, kappa, alpha, fz, gamma)
        per.append((time.process_time() - t0) / n * 1e9)
    med, best = float(np.median(per)), float(np.min(per))
    print(f"machine: {machine()}")
    print(f"combined Fx, Fy, Mz of four tyres, compiled loop, {reps} batches of {n} evaluations:")
    print(f"  median {med:.0f} ns per four-wheel evaluation ({med / 4:.0f} ns per tyre), best {best:.0f} ns")


if __name__ == "__main__":
    main()

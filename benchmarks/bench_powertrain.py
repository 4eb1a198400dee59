"""Speed of the powertrain composed from its components: one evaluation of the
composed subsystem (outputs and derivatives) from a compiled loop, and the vehicle
scenarios end to end, for each motor type and electrical level.

    python benchmarks/bench_powertrain.py [--repeats 5] [--evals 200000] [--drives dc,pmsm,pmsm-qs]
                                          [--scenarios full-throttle,pedal-cycle,cycle]

The evaluation is timed in a numba loop over states recorded along UDDS (no Python
per call), median of ``--repeats`` batches; the scenarios end to end (``run_model``
on a built model: the integration, outputs and audit), median of ``--repeats`` runs
after a warm-up run. These machines are shared: read the figures as ratios within
one run of this script.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _machine import machine  # noqa: E402

DRIVES = {"dc": [], "pmsm": ["powertrain.motor=pmsm"],
          "pmsm-qs": ["powertrain.motor=pmsm", "powertrain.electrical=quasi-static"]}


def evaluation_time(overrides, evals, repeats):
    """Median time [s] of one outputs-and-derivatives call of the composed powertrain."""
    from numba import njit

    from evcosim.scenarios.build import build_model
    from evcosim.simulate import run_model

    model = build_model("cycle", overrides)
    res = run_model(model)
    pt = model.assembly.by_name["powertrain"]
    xs = np.ascontiguousarray(np.array([res[f"powertrain.{s}"] for s in pt.states]).T[::20])
    us = np.ascontiguousarray(np.array([res["driver.gas"], res["driver.brake"], res["vehicle.omega_axle"]]).T[::20])
    fn = pt.outputs_derivatives_fn
    p = pt.params.copy()

    @njit
    def loop(xs, us, p, n):
        v = np.empty(21 + 16)
        dx = np.empty(xs.shape[1])
        s = 0.0
        for i in range(n):
            k = i % xs.shape[0]
            fn(0.0, xs[k], us[k], p, v, dx)
            s += dx[0]
        return s

    loop(xs, us, p, 10)
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        loop(xs, us, p, evals)
        out.append((time.perf_counter() - t0) / evals)
    return statistics.median(out), pt.n_x


def scenario_time(name, overrides, repeats):
    from evcosim.scenarios.build import build_model
    from evcosim.simulate import run_model
    model = build_model(name, overrides)
    run_model(model)
    out, r = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = run_model(model)
        out.append(time.perf_counter() - t0)
    return statistics.median(out), r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--evals", type=int, default=200_000)
    ap.add_argument("--drives", default=",".join(DRIVES))
    ap.add_argument("--scenarios", default="full-throttle,pedal-cycle,cycle")
    a = ap.parse_args(argv)
    print(machine())
    drives = [d for d in a.drives.split(",") if d]
    print("\n| drive | powertrain states | one evaluation [us] |\n|---|---:|---:|")
    for d in drives:
        t, n = evaluation_time(DRIVES[d], a.evals, a.repeats)
        print(f"| {d} | {n} | {t * 1e6:.3f} |")
    print("\n| scenario | drive | wall [s] | steps | audit residual | energy use [Wh/km] |\n|---|---|---:|---:|---:|---:|")
    for name in [s for s in a.scenarios.split(",") if s]:
        for d in drives:
            t, r = scenario_time(name, DRIVES[d], a.repeats)
            e = r.summary["figures"].get("energy_use_Wh_per_km")
            print(f"| {name} | {d} | {t:.4f} | {r.summary['solver']['n_steps']} | "
                  f"{r.summary['energy_audit']['relative_residual']:.1e} | {'' if e is None else f'{e:.2f}'} |")


if __name__ == "__main__":
    main()

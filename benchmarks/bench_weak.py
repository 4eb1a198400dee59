"""Weak against tight coupling at equal accuracy, per scheme.

Reference: the tight run with rtol 1e-10 (atol scales x 1e-6). The tight run with
the scenario's integrator settings has an error e_tight against it; for each weak
scheme the largest macro step H of the sequence 0.32 s x 2^(-j/4) whose error is
<= e_tight is found (adaptive schemes: the loosest coupling.rtol = H / 32), and
the wall time of that run is compared with the tight run's, the two timed
alternately (medians of ``--repeat`` runs, compiled code warm). Error norm: max
over the output times of |V - V_ref| / (1 m/s) and |Ia - Ia_ref| / (100 A).

Also measured: carrying CVODE on through the input jumps at the communication
points (restart = "never") against restarting it there (the default "jump").

    python benchmarks/bench_weak.py [--scenario pedal-cycle] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from evcosim.simulate import simulate

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _machine import machine  # noqa: E402

REF = ["solver.rtol=1e-10", "solver.atol=1e-6"]


def error(r, ref) -> float:
    return max(np.max(np.abs(r["vehicle.V"] - ref["vehicle.V"])),
               np.max(np.abs(r["powertrain.Ia"] - ref["powertrain.Ia"])) / 100.0)


def timed(name, settings, repeat):
    walls, r = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = simulate(name, settings)
        walls.append(time.perf_counter() - t0)
    return r, float(np.median(walls))


def paired(name, settings, repeat):
    """Median wall times of the weak run and of the tight run, taken alternately
    (the machine's load then weighs on both alike)."""
    w, t, r = [], [], None
    for _ in range(repeat):
        r, a = timed(name, settings, 1)
        _, b = timed(name, [], 1)
        w.append(a)
        t.append(b)
    return r, float(np.median(w)), float(np.median(t))


PF = 'coupling.gs_order="powertrain-first"'
NEVER = 'coupling.restart="never"'
SCHEMES = [
    ("jacobi k=1", ['coupling.scheme="jacobi"', "coupling.order=1"]),
    ("jacobi k=2", ['coupling.scheme="jacobi"', "coupling.order=2"]),
    ("gauss-seidel k=2 vehicle first (auto)", ['coupling.scheme="gauss-seidel"', "coupling.order=2",
                                               'coupling.gs_order="auto"']),
    ("gauss-seidel k=1 powertrain first (pf)", ['coupling.scheme="gauss-seidel"', "coupling.order=1", PF]),
    ("gauss-seidel k=2 powertrain first", ['coupling.scheme="gauss-seidel"', "coupling.order=2", PF]),
    ("gauss-seidel k=2 pf, restart never", ['coupling.scheme="gauss-seidel"', "coupling.order=2", PF, NEVER]),
    ("gauss-seidel k=2 pf, never, no breakpoints", ['coupling.scheme="gauss-seidel"', "coupling.order=2", PF, NEVER,
                                            "coupling.breakpoints=false"]),
    ("iterated k=2", ['coupling.scheme="iterated"', "coupling.order=2"]),
    ("gauss-seidel k=2 adaptive defect", ['coupling.scheme="gauss-seidel"', "coupling.order=2",
                                          'coupling.adaptive="defect"']),
]

#: macro steps tried, largest first: 0.32 s down to 0.1 ms in ratios 2^(1/4)
STEPS = [0.32 * 2.0 ** (-j / 4) for j in range(48)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="pedal-cycle")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    name = args.scenario
    print(f"machine: {machine()}")
    ref = simulate(name, REF)
    simulate(name)  # warm
    tight, t_tight = timed(name, [], args.repeat)
    e_tight = error(tight, ref)
    print(f"{name}: tight coupling (cvode-bdf, scenario settings) error {e_tight:.3e}, "
          f"wall {t_tight * 1e3:.1f} ms, {tight.summary['solver']['n_steps']} steps")
    print(f"{'scheme':44s} {'H [s]':>9s} {'error':>10s} {'points':>7s} {'wall [ms]':>10s} "
          f"{'tight [ms]':>10s} {'x tight':>8s}")
    rows = []
    for label, settings in SCHEMES:
        weak = ['scenario.coupling="weak"'] + settings
        adaptive = any("adaptive" in s for s in settings)
        found = None
        for H in STEPS:
            extra = [f"coupling.macro_step_s={H:.4g}"]
            if adaptive:  # the step follows the error estimate: tighten its tolerance instead
                extra = ["coupling.macro_step_s=0.001", f"coupling.rtol={H / 32:.3g}"]
            r = simulate(name, weak + extra)
            e = error(r, ref)
            if e <= e_tight:
                found = (H, extra, e)
                break
        if found is None:
            print(f"{label:44s} no step down to 1e-4 s meets {e_tight:.2e}")
            continue
        H, extra, e = found
        r, wall, t_pair = paired(name, weak + extra, args.repeat)
        c = r.summary["coupling"]
        shown = f"{c['H_min_used_s']:.1e}+" if adaptive else f"{H:.3g}"
        rows.append((wall / t_pair, label, weak + extra))
        print(f"{label:44s} {shown:>9s} {e:10.3e} {c['communication_points']:7d} {wall * 1e3:10.1f} "
              f"{t_pair * 1e3:10.1f} {wall / t_pair:8.2f}")
    if rows:
        ratio, label, settings = min(rows)
        print(f"best weak scheme: {label}, {ratio:.2f} x the tight wall time (target: within 2 x)")
        _, fast = timed(name, settings, args.repeat)
        _, slow = timed(name, settings + ["coupling.compiled=false"], args.repeat)
        print(f"its master loop compiled: {fast * 1e3:.1f} ms; in Python: {slow * 1e3:.1f} ms "
              f"({slow / fast:.1f} x)")
    print("\nCVODE at the communication points (gauss-seidel k=2, H = 5 ms):")
    for restart in ("jump", "always", "never"):
        s = ['scenario.coupling="weak"', 'coupling.scheme="gauss-seidel"', "coupling.order=2",
             "coupling.macro_step_s=0.005", f'coupling.restart="{restart}"']
        r, wall = timed(name, s, args.repeat)
        u = r.summary["coupling"]["units"]
        print(f"  restart={restart:7s} error {error(r, ref):.3e}  wall {wall * 1e3:7.1f} ms  CVODE steps "
              f"{u['powertrain']['n_steps'] + u['vehicle']['n_steps']}, restarts "
              f"{u['powertrain']['n_restarts'] + u['vehicle']['n_restarts']}")


if __name__ == "__main__":
    main()

"""Cost of the FMU wrapping: the powertrain and the car as exported FMUs (PythonFMU,
loaded through FMPy in this same Python) against the same subsystems as native
units, under the same master, scheme and macro step.

    python benchmarks/bench_fmi.py [--repeats 3] [--t-end 10] [--steps 0.01,0.001]

Rows: which units are FMUs; columns: median wall time of the whole co-simulation
(full-throttle scenario, Gauss-Seidel and Jacobi under the project's master,
evcosim.coupling.weak.master, its Python loop in every row), the cost per macro step, the
extra cost per FMU step against the native run, and the largest relative
difference of any output from the all-native run (0 means bit-identical). A
second table splits one FMU step into its FMI calls. Times are medians after one
warm-up run (JIT compile and FMU extraction excluded). These machines are shared:
read the figures as ratios within one run of this script.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _machine import machine  # noqa: E402

CONNECTIONS = [("vehicle.omega_axle", "powertrain.omega_axle"), ("powertrain.T_axle", "vehicle.T_axle"),
               ("powertrain.T_brake_front", "vehicle.T_brake_front"),
               ("powertrain.T_brake_rear", "vehicle.T_brake_rear"),
               ("driver.gas", "powertrain.gas"), ("driver.brake", "powertrain.brake")]
SEQUENCE = ["driver", "vehicle", "powertrain"]
CASES = [("none (all native)", ()), ("powertrain", ("powertrain",)), ("car", ("vehicle",)),
         ("powertrain + car", ("powertrain", "vehicle"))]


def units_for(fmus, which):
    from evcosim.fmi.cosim import native_unit
    from evcosim.fmi.unit import FmuUnit
    out = [native_unit("driver")]
    for role, key in (("powertrain", "powertrain"), ("vehicle", "car")):
        out.append(FmuUnit(fmus[key], name=role) if role in which else native_unit(role))
    return out


def run(fmus, which, scheme, H, t_end):
    from evcosim.fmi.cosim import cosimulate
    units = units_for(fmus, which)
    try:
        t0 = time.perf_counter()
        # the master's Python loop in every row (FMUs cannot run in the compiled one)
        res = cosimulate(units, CONNECTIONS, step=H, t_end=t_end, scheme=scheme, sequence=SEQUENCE,
                         compiled=False)
        return time.perf_counter() - t0, res
    finally:
        for u in units:
            if hasattr(u, "close"):
                u.close()


def call_split(fmus, repeats=2000):
    """Median time of each FMI call of one powertrain step, FMU against native."""
    from evcosim.fmi.cosim import native_unit
    from evcosim.fmi.unit import FmuUnit
    rows = []
    u_in = np.array([[1.0], [0.0], [50.0]])
    for label, unit in (("native", native_unit("powertrain")), ("FMU", FmuUnit(fmus["powertrain"]))):
        unit.setup(0.0)
        t, H = 0.0, 1e-3
        tim = {"set_inputs": [], "do_step": [], "get_outputs": [], "get_state": [], "set_state": []}
        for _ in range(repeats):
            a = time.perf_counter()
            unit.set_inputs(t, u_in)
            b = time.perf_counter()
            unit.do_step(t, H)
            c = time.perf_counter()
            unit.get_outputs()
            d = time.perf_counter()
            s = unit.get_state()
            e = time.perf_counter()
            unit.set_state(s)
            f = time.perf_counter()
            for k, v in zip(tim, (b - a, c - b, d - c, e - d, f - e)):
                tim[k].append(v)
            t += H
        rows.append((label, {k: statistics.median(v) * 1e6 for k, v in tim.items()}))
        if hasattr(unit, "close"):
            unit.close()
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--steps", default="0.01,0.001")
    args = ap.parse_args(argv)
    from evcosim.fmi.export import build_fmu
    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        fmus = {"powertrain": build_fmu("powertrain", dest=Path(d) / "powertrain.fmu"),
                "car": build_fmu("car", dest=Path(d) / "car.fmu")}
        print(f"FMU export (both): {time.perf_counter() - t0:.2f} s; native units and FMU engines: "
              f"NativeUnit, cvode-bdf, rtol 1e-8; t_end {args.t_end:g} s, full-throttle; "
              f"the project's master, input order 0\n")
        print("| FMUs | scheme | H [s] | steps | wall [s] | per step [us] | extra per FMU step [us] "
              "| max rel. diff. |")
        print("|---|---|---:|---:|---:|---:|---:|---:|")
        for H in (float(h) for h in args.steps.split(",")):
            for scheme in ("gauss-seidel", "jacobi"):
                base_wall, base = None, None
                for label, which in CASES:
                    run(fmus, which, scheme, H, min(args.t_end, 10 * H))    # warm-up
                    walls, res = [], None
                    for _ in range(args.repeats):
                        w, res = run(fmus, which, scheme, H, args.t_end)
                        walls.append(w)
                    wall = statistics.median(walls)
                    if base is None:
                        base_wall, base = wall, res
                    diff = max(np.max(np.abs(res[k] - base[k])) / max(np.max(np.abs(base[k])), 1e-300)
                               for k in base.columns)
                    extra = "" if not which else f"{(wall - base_wall) / res.n_steps / len(which) * 1e6:.0f}"
                    print(f"| {label} | {scheme} | {H:g} | {res.n_steps} | {wall:.3f} | "
                          f"{wall / res.n_steps * 1e6:.0f} | {extra} | {diff:.1e} |")
        print("\nOne powertrain step (H = 1 ms, median over 2000 steps), us per call:\n")
        rows = call_split(fmus)
        keys = list(rows[0][1])
        print("| unit | " + " | ".join(keys) + " |")
        print("|---|" + "---:|" * len(keys))
        for label, t in rows:
            print(f"| {label} | " + " | ".join(f"{t[k]:.1f}" for k in keys) + " |")


if __name__ == "__main__":
    main()

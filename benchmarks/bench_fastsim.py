"""evcosim against FASTSim on its own job: the energy of an electric car on UDDS and
HWFET, the road load matched.

    python benchmarks/bench_fastsim.py [--repeats 7] [--cycles udds,hwfet] [--configs NAME,...]

Both are timed as a user calls them from Python, warm (one run of each first, not
counted): FASTSim's vehicle, cycle and simulation built and run
(:func:`evcosim.peers.fastsim.run`), evcosim's ``simulate("cycle", ...)`` end to end
(the scenario read, the model built, integrated, its outputs, audit and summary).
The runs alternate, one of each in turn, and the table gives medians. The car is
evcosim's default; FASTSim's bundled electric car is given its mass, drag
coefficient, frontal area, rolling coefficient, wheel radius and inertia, and
evcosim is given FASTSim's gravity and air density
(:func:`evcosim.peers.fastsim.matched_overrides`). The energies compared are the
aerodynamic and rolling-resistance work over the cycle. These machines are shared:
read the times as ratios within one run of this script.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _machine import machine  # noqa: E402

CONFIGS = {
    "dc-dynamic-slip": ("DC machine, dynamic, slip tyre (the defaults)", []),
    "dc-dynamic-rolling": ("DC machine, dynamic, rolling tyre", ["vehicle.tyre=rolling"]),
    "dc-dynamic-rolling-1hz": ("DC machine, dynamic, rolling tyre, 1 Hz output",
                               ["vehicle.tyre=rolling", "scenario.output_step_s=1"]),
    "pmsm-dynamic-rolling": ("PMSM, dynamic, rolling tyre", ["powertrain.motor=pmsm", "vehicle.tyre=rolling"]),
    "pmsm-qs-rolling": ("PMSM, quasi-static, rolling tyre",
                        ["powertrain.motor=pmsm", "powertrain.electrical=quasi-static", "vehicle.tyre=rolling"]),
    "map-rolling": ("efficiency map, rolling tyre", ["powertrain.motor=map", "vehicle.tyre=rolling"]),
    "map-rolling-1hz": ("efficiency map, rolling tyre, 1 Hz output",
                        ["powertrain.motor=map", "vehicle.tyre=rolling", "scenario.output_step_s=1"]),
    "map-rolling-1hz-rtol4": ("efficiency map, rolling tyre, 1 Hz, rtol 1e-4",
                              ["powertrain.motor=map", "vehicle.tyre=rolling", "scenario.output_step_s=1",
                               "solver.rtol=1e-4"]),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--cycles", default="udds,hwfet")
    ap.add_argument("--configs", default=",".join(CONFIGS))
    args = ap.parse_args(argv)

    from evcosim.cycles import load_cycle
    from evcosim.peers import fastsim as peer
    from evcosim.scenarios.build import build_model
    from evcosim.simulate import simulate

    import fastsim
    road = build_model("cycle").config["vehicle"]
    configs = args.configs.split(",")
    print(f"machine: {machine()}; FASTSim {fastsim.__version__}")
    print(f"{'cycle':6s} {'evcosim configuration':48s} {'FASTSim ms':>10s} {'evcosim ms':>10s} {'ratio':>6s} "
          f"{'aero diff':>9s} {'roll diff':>9s} {'dist diff':>9s} {'steps':>6s}")
    for name in args.cycles.split(","):
        cyc = load_cycle(name)
        sd = peer.run(road, cyc)
        ref = peer.energies(sd)
        base = peer.matched_overrides(sd) + [f"driver.cycle={name}"]
        runs = {c: base + CONFIGS[c][1] for c in configs}
        results = {c: simulate("cycle", o) for c, o in runs.items()}     # warm-up, and the energies
        times = {c: [] for c in ["fastsim", *configs]}
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            peer.run(road, cyc)
            times["fastsim"].append(time.perf_counter() - t0)
            for c, o in runs.items():
                t0 = time.perf_counter()
                simulate("cycle", o)
                times[c].append(time.perf_counter() - t0)
        t_fs = statistics.median(times["fastsim"])
        for c in configs:
            r = results[c]
            t_ev = statistics.median(times[c])
            d = [(r[f"vehicle.{k}"][-1] - ref[q]) / ref[q] for k, q in (("E_aero", "aero"), ("E_roll", "rolling"),
                                                                          ("s", "distance"))]
            print(f"{name:6s} {CONFIGS[c][0]:48s} {1e3 * t_fs:10.1f} {1e3 * t_ev:10.1f} {t_ev / t_fs:6.2f} "
                  f"{100 * d[0]:+8.3f}% {100 * d[1]:+8.3f}% {100 * d[2]:+8.3f}% {r.summary['solver']['n_steps']:6d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

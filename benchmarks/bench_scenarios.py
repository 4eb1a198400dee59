"""Wall time of the built-in scenarios per integrator, the compiled right-hand side
against the same equations interpreted, and the cold start of a fresh process.

    python benchmarks/bench_scenarios.py [--repeats 5] [--solvers a,b] [--scenarios x,y]

Times are medians over ``--repeats`` runs after one warm-up run (JIT compile and
first-call costs excluded); the cold start is a new process with the numba cache
already on disk. These machines are shared: read the figures as ratios within one
run of this script.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _machine import machine  # noqa: E402

# solvers too slow on the long cycle to be worth timing there (explicit on a stiff problem)
SKIP_ON_CYCLE = {"rk4", "rk45", "rk23", "dop853", "radau"}


def time_runs(fn, repeats):
    fn()  # warm-up
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out), r


def scenario_table(scenarios, solvers, repeats):
    from evcosim.simulate import simulate
    rows = []
    for sc in scenarios:
        for m in solvers:
            if sc == "cycle" and m in SKIP_ON_CYCLE:
                continue
            kw = dict(h=1e-4) if m == "rk4" else {}
            med, r = time_runs(lambda: simulate(sc, method=m, **kw), repeats)
            rows.append((sc, m, r.status, med * 1e3, r.summary["solver"]["wall_time_s"] * 1e3,
                         r.summary["solver"]["n_steps"], r.summary["solver"]["n_rhs"],
                         r.summary["energy_audit"]["relative_residual"]))
    print("\n| scenario | integrator | status | run [ms] | of which solver [ms] | steps | rhs evals | audit residual |")
    print("|---|---|---|---:|---:|---:|---:|---:|")
    for sc, m, st, total, solver, steps, nrhs, res in rows:
        print(f"| {sc} | {m} | {st} | {total:.1f} | {solver:.1f} | {steps} | {nrhs} | {res:.1e} |")
    return rows


_RHS_SNIPPET = """
import time, numpy as np
from evcosim.scenarios.build import build_model
m = build_model('cycle'); pr = m.assembly.problem()
y = pr.y0.copy(); y[m.assembly.state_names.index('vehicle.V')] = 10.0
y[m.assembly.state_names.index('vehicle.omega_f')] = 10.0 / 0.437264
dy = np.zeros_like(y)
n = {n}
pr.rhs(5.0, y, pr.p, dy)
t0 = time.perf_counter()
for i in range(n):
    pr.rhs(5.0 + 1e-3 * i, y, pr.p, dy)
print((time.perf_counter() - t0) / n)
"""


def rhs_ratio():
    """Seconds per rhs evaluation called from Python, compiled and with NUMBA_DISABLE_JIT=1
    (the same source, interpreted: numpy scalar code)."""
    env = dict(os.environ)
    compiled = float(subprocess.check_output([sys.executable, "-c", _RHS_SNIPPET.format(n=200000)], env=env))
    env["NUMBA_DISABLE_JIT"] = "1"
    interp = float(subprocess.check_output([sys.executable, "-c", _RHS_SNIPPET.format(n=2000)], env=env))
    # the compiled evaluation itself, without the Python call: a compiled loop
    loop = float(subprocess.check_output([sys.executable, "-c", _LOOP_SNIPPET], env=dict(os.environ)))
    print("\n| right-hand side of the cycle scenario (18 states) | time per evaluation |")
    print("|---|---:|")
    print(f"| interpreted (NUMBA_DISABLE_JIT=1), called from Python | {interp * 1e6:.1f} us |")
    print(f"| compiled, called from Python | {compiled * 1e6:.2f} us |")
    print(f"| compiled, called from a compiled loop | {loop * 1e6:.3f} us |")
    print(f"| ratio interpreted / compiled (from Python) | {interp / compiled:.0f}x |")
    print(f"| ratio interpreted / compiled (compiled loop) | {interp / loop:.0f}x |")
    return interp, compiled, loop


_LOOP_SNIPPET = """
import time, numpy as np
from numba import njit
from evcosim.scenarios.build import build_model
m = build_model('cycle'); pr = m.assembly.problem()
rhs = pr.rhs
@njit
def loop(y, p, dy, n):
    s = 0.0
    for i in range(n):
        rhs(5.0 + 1e-6 * i, y, p, dy)
        s += dy[1]
    return s
y = pr.y0.copy(); y[m.assembly.state_names.index('vehicle.V')] = 10.0
y[m.assembly.state_names.index('vehicle.omega_f')] = 10.0 / 0.437264
dy = np.zeros_like(y)
loop(y, pr.p, dy, 10)
n = 1000000
t0 = time.perf_counter(); loop(y, pr.p, dy, n); print((time.perf_counter() - t0) / n)
"""


def cold_start(repeats):
    """A fresh process (numba cache on disk) to the first result: API and command line."""
    api = [sys.executable, "-c", "from evcosim.simulate import simulate; simulate('full-throttle')"]
    cli = [sys.executable, "-m", "evcosim.cli", "run", "full-throttle", "--quiet", "--out",
           os.path.join(os.environ.get("TMPDIR", "/tmp"), "evcosim-bench")]
    subprocess.check_call(api)  # fills the cache if empty
    rows = []
    for label, cmd in (("simulate('full-throttle') in a new process", api),
                       ("evcosim run full-throttle (writes parquet + summary)", cli)):
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.check_call(cmd)
            ts.append(time.perf_counter() - t0)
        rows.append((label, statistics.median(ts)))
    print("\n| cold start, numba cache warm | median [s] |")
    print("|---|---:|")
    for label, t in rows:
        print(f"| {label} | {t:.2f} |")
    return rows


def main():
    from evcosim.scenarios.loader import built_in_names
    from evcosim.solvers.registry import SOLVERS
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--solvers", default=",".join(SOLVERS))
    ap.add_argument("--scenarios", default=",".join(built_in_names()))
    ap.add_argument("--skip-ratio", action="store_true")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    scenario_table(args.scenarios.split(","), args.solvers.split(","), args.repeats)
    if not args.skip_ratio:
        rhs_ratio()
    cold_start(max(3, args.repeats // 2))


if __name__ == "__main__":
    main()

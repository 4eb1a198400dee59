"""What holds cvode-bdf's steps on a scenario, and the lightly damped modes behind it.

    python benchmarks/car_step_limits.py [--scenario car-cycle] [--t-end 200]
                                         [--no-stability-limit] [--modes 60,230]

Steps CVODE one step at a time (``CV_ONE_STEP``, from Python: slower than the
compiled driver, the same steps) over the first ``--t-end`` seconds, and after each
step reads its weighted local error estimate (``CVodeGetEstLocalErrors`` times
``CVodeGetErrWeights``) and the order used. It prints the states that most often
had the largest weighted error, the orders used, and the steps per 10 s.
``--no-stability-limit`` runs without CVODE's stability limit detection (which the
problem's ``lightly_damped`` turns on). ``--modes`` then linearises the assembled
problem at the given times of a run of the scenario (forward differences; the
quadrature states left out) and lists its oscillatory modes below damping ratio 0.5: frequency, damping ratio,
angle from the negative real axis (BDF3, BDF4 and BDF5 are stable only within 86,
73 and 52 deg of it) and the states with the largest share of the mode (in the states' own units).
Not a timing: the counts and modes do not depend on the machine.
"""

from __future__ import annotations

import argparse
import ctypes
from collections import Counter

import numpy as np

CV_ONE_STEP = 2
BDF_WEDGE_DEG = {3: 86.03, 4: 73.35, 5: 51.84}


def step_limits(scenario: str, t_end: float, stability_limit: bool) -> None:
    from evcosim.scenarios.build import build_model
    from evcosim.simulate import solver_options
    from evcosim.solvers import cvode_native as cn

    m = build_model(scenario, [f"scenario.t_end_s={t_end}"])
    prob = m.assembly.problem()
    prob.lightly_damped = prob.lightly_damped and stability_limit
    S = cn.sundials()
    lib = ctypes.CDLL(None)   # the SUNDIALS libraries are loaded with global symbols
    for name in ("CVodeGetEstLocalErrors", "CVodeGetErrWeights"):
        getattr(lib, name).argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.CVodeGetLastOrder.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)]
    cv = cn.CvodeMemory(S, cn.CV_BDF, "cvode-bdf", prob, solver_options(m.config),
                        extra=[("CVodeSetStopTime", lambda mem: S.CVodeSetStopTime(mem, t_end))])
    n = prob.n
    ele, ewt = S.N_VNew_Serial(n, cv.ctx), S.N_VNew_Serial(n, cv.ctx)
    try:
        e = np.ctypeslib.as_array((ctypes.c_double * n).from_address(S.N_VGetArrayPointer(ele)))
        w = np.ctypeslib.as_array((ctypes.c_double * n).from_address(S.N_VGetArrayPointer(ewt)))
        t, order = ctypes.c_double(0.0), ctypes.c_int()
        times, orders, worst = [], [], []
        while t.value < t_end * (1 - 1e-12):
            flag = S.CVode(cv.mem, t_end, cv.y, ctypes.byref(t), CV_ONE_STEP)
            if flag < 0:
                print(f"CVODE stopped at t = {t.value:.6g}: {cn.flag_text(flag)}")
                break
            lib.CVodeGetLastOrder(cv.mem, ctypes.byref(order))
            lib.CVodeGetEstLocalErrors(cv.mem, ele)
            lib.CVodeGetErrWeights(cv.mem, ewt)
            times.append(t.value)
            orders.append(order.value)
            worst.append(int(np.argmax(np.abs(e * w))))
    finally:
        S.N_VDestroy(ele)
        S.N_VDestroy(ewt)
        cv.close()
    print(f"{scenario}, 0 to {t_end:g} s, stability limit detection "
          f"{'on' if prob.lightly_damped else 'off'}: {len(times)} steps")
    print("state with the largest weighted local error (steps):")
    for k, c in Counter(worst).most_common(8):
        print(f"  {prob.state_names[k]:36s} {c}")
    print("orders used (steps):", dict(sorted(Counter(orders).items())))
    counts, _ = np.histogram(times, np.arange(0.0, t_end + 10.0, 10.0))
    print("steps per 10 s:", counts.tolist())


def modes(scenario: str, t_end: float, at: list[float]) -> None:
    from evcosim.scenarios.build import build_model
    from evcosim.simulate import run_model

    m = build_model(scenario, [f"scenario.t_end_s={max(max(at), 1.0)}"])
    r = run_model(m)
    prob = m.assembly.problem()
    Y = np.array([r.columns[n] for n in prob.state_names]).T
    for tq in at:
        i = int(np.searchsorted(r.t, tq))
        i = min(i, r.t.size - 1)
        t, y = float(r.t[i]), Y[i]
        J = prob.jacobian(t, y)   # the compiled CVODE Jacobian's increments
        # the quadratures (energy integrals) have zero columns: the modes are the rest's
        keep = np.array([j for j in range(y.size) if j not in set(prob.quadrature)])
        lam, V = np.linalg.eig(J[np.ix_(keep, keep)])
        speed = f" at {r['vehicle.V'][i]:.2f} m/s" if "vehicle.V" in r.columns else ""
        print(f"\nt = {t:.2f} s{speed}: oscillatory modes below damping ratio 0.5")
        for k in np.argsort(-np.abs(lam)):
            if lam[k].imag <= 1e-9:
                continue
            zeta = -lam[k].real / abs(lam[k])
            if zeta > 0.5 or abs(lam[k]) < 2 * np.pi * 0.1:
                continue
            angle = np.degrees(np.arccos(np.clip(zeta, -1.0, 1.0)))
            outside = [o for o, a in BDF_WEDGE_DEG.items() if angle > a]
            share = np.abs(V[:, k]) ** 2 / np.sum(np.abs(V[:, k]) ** 2)
            top = ", ".join(f"{prob.state_names[keep[q]]} {share[q]:.2f}" for q in np.argsort(-share)[:3])
            print(f"  {abs(lam[k]) / (2 * np.pi):7.2f} Hz  zeta {zeta:6.3f}  {angle:5.1f} deg"
                  f"  outside BDF{','.join(map(str, outside)) or '-'}  ({top})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="car-cycle")
    ap.add_argument("--t-end", type=float, default=200.0)
    ap.add_argument("--no-stability-limit", action="store_true")
    ap.add_argument("--modes", default="", help="comma-separated times [s] to linearise at")
    a = ap.parse_args(argv)
    step_limits(a.scenario, a.t_end, not a.no_stability_limit)
    if a.modes:
        modes(a.scenario, a.t_end, [float(s) for s in a.modes.split(",")])


if __name__ == "__main__":
    main()

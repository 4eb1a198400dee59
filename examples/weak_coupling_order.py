"""Weak-coupling order study: the co-simulation error shrinks as H^(k+1).

Runs full-throttle as a co-simulation of the powertrain and vehicle units (Jacobi
scheme) with input extrapolation orders k = 0, 1, 2 at macro steps H = 10, 5 and
2.5 ms, measures each against the tight run, prints the observed order
log2(e(2H) / e(H)) and draws the error over H. All integrators run at rtol 1e-10,
so the coupling error dominates. Error: max over the output times of
|V - V_tight| / (1 m/s) and |Ia - Ia_tight| / (100 A).

    python examples/weak_coupling_order.py [OUTDIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evcosim.simulate import simulate  # noqa: E402

TIGHT = ["solver.rtol=1e-10", "solver.atol=1e-6", "scenario.output_step_s=0.1"]
STEPS = (0.01, 0.005, 0.0025)
ORDERS = (0, 1, 2)


def error(r, ref) -> float:
    return max(np.max(np.abs(r["vehicle.V"] - ref["vehicle.V"])),
               np.max(np.abs(r["powertrain.Ia"] - ref["powertrain.Ia"])) / 100.0)


def main(outdir=None):
    out = Path(outdir or "out")
    out.mkdir(parents=True, exist_ok=True)
    ref = simulate("full-throttle", TIGHT)
    errors = {k: [error(simulate("full-throttle", TIGHT + ["scenario.coupling=weak", "coupling.scheme=jacobi",
                                                           f"coupling.order={k}", f"coupling.macro_step_s={H}"]),
                        ref) for H in STEPS]
              for k in ORDERS}
    fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
    H = np.array(STEPS)
    for k, e in errors.items():
        ax.loglog(H * 1e3, e, "o-", label=f"k = {k}")
        ax.loglog(H * 1e3, e[-1] * (H / H[-1]) ** (k + 1), "k:", lw=0.8)
    ax.set_xlabel("macro step H [ms]")
    ax.set_ylabel("error against the tight run [-]")
    ax.set_title("Jacobi, full-throttle (dotted: slope k + 1)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(out / "weak_coupling_order.png", dpi=80)
    plt.close(fig)
    print("claim: with extrapolation order k the error falls as H^(k+1) (observed order within 0.35)")
    for k, e in errors.items():
        order = np.log2(e[-2] / e[-1])
        print(f"  k = {k}: errors " + ", ".join(f"{x:.2e}" for x in e) + f"; observed order {order:.2f}")
        assert e[0] > e[1] > e[2]
        assert abs(order - (k + 1)) <= 0.35, (k, e, order)
    return errors


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

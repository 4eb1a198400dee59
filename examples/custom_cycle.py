"""A user-defined speed trace, tracked by the PI driver.

Writes a CSV cycle (time_s, speed_kmh: a 0-80-0 km/h trapezoid), runs it with
the `cycle` scenario and prints the tracking error and the energy use. Draws the
target and the actual speed with the +-2 km/h band.

    python examples/custom_cycle.py [OUTDIR]
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from evcosim.results.writer import write_result  # noqa: E402
from evcosim.simulate import simulate  # noqa: E402


def main(outdir=None):
    out = Path(outdir or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    path = out / "trapezoid.csv"
    rows = ["time_s,speed_kmh"]
    for t in range(0, 121):
        v = min(t * 4.0, 80.0) if t < 60 else max(80.0 - (t - 60) * 4.0, 0.0)
        rows.append(f"{t},{v}")
    path.write_text("\n".join(rows) + "\n")
    r = simulate("cycle", [f"driver.cycle={path}"])
    write_result(r, out / "run")
    f = r.summary["figures"]
    fig, ax = plt.subplots(figsize=(6, 3.4), layout="constrained")
    target = r["driver.v_target"] * 3.6
    ax.fill_between(r.t, target - 2, target + 2, color="0.85", label="target +-2 km/h")
    ax.plot(r.t, target, "k:", label="target")
    ax.plot(r.t, r["vehicle.speed_kmh"], label="car")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [km/h]")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(out / "custom_cycle.png", dpi=80)
    plt.close(fig)
    print(f"{path.name}: {f['distance_km']:.3f} km, {f['energy_use_Wh_per_km']:.1f} Wh/km, "
          f"tracking RMS {f['tracking_rms_kmh']:.2f} km/h, outside +-2 km/h {f['tracking_share_outside_2kmh']:.1%}")
    print("claim: the PI driver keeps the car within +-2 km/h of the trace at least 95 % of the time")
    assert r.ok and f["tracking_share_outside_2kmh"] < 0.05
    return r


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

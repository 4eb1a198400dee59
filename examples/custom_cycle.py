"""A user-defined speed trace, tracked by the PI driver.

Writes a CSV cycle (time_s, speed_kmh: a 0-80-0 km/h trapezoid), runs it with
the `cycle` scenario and prints the tracking error and the energy use.

    python examples/custom_cycle.py [OUTDIR]
"""

import sys
import tempfile
from pathlib import Path

from evcosim.results.writer import write_result
from evcosim.simulate import simulate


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
    print(f"{path.name}: {f['distance_km']:.3f} km, {f['energy_use_Wh_per_km']:.1f} Wh/km, "
          f"tracking RMS {f['tracking_rms_kmh']:.2f} km/h, outside +-2 km/h {f['tracking_share_outside_2kmh']:.1%}")
    assert r.ok and f["tracking_share_outside_2kmh"] < 0.05
    return r


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

"""Writes the built-in efficiency map ``fastsim-50kw`` (src/evcosim/components/maps/).

    python tools/make_motor_map.py

FASTSim's motor efficiency over output-power fraction (NREL FASTSim,
``python/fastsim/parameters.py``): a large (75 kW) and a small (7.5 kW) baseline
curve, the large one raised by 0.01 to a 0.95 peak (``modern_max``), blended by
f = (P_max - 7.5) / (75 - 7.5) clamped to [0, 1]. The map lays the curve for
P_max = 50 kW over a speed-torque grid, eta(n, T) = eta_F(T w / P_max) (linear in
the fraction, held above 1), with the envelope 260 N m up to 50 kW and constant
power above, to 12 000 rpm.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

FRACTION = [0.0, 0.02, 0.04, 0.06, 0.08, 0.10, 0.20, 0.40, 0.60, 0.80, 1.00]
LARGE = [0.83, 0.85, 0.87, 0.89, 0.90, 0.91, 0.93, 0.94, 0.94, 0.93, 0.92]
SMALL = [0.12, 0.16, 0.21, 0.29, 0.35, 0.42, 0.75, 0.92, 0.93, 0.93, 0.92]
P_MAX_KW, T_PEAK = 50.0, 260.0
SPEEDS = np.arange(0.0, 12000.0 + 1.0, 250.0)
TORQUES = np.arange(0.0, T_PEAK + 1.0, 10.0)


def curve(p_max_kw: float) -> np.ndarray:
    f = min(max((p_max_kw - 7.5) / (75.0 - 7.5), 0.0), 1.0)
    return f * (np.asarray(LARGE) + (0.95 - 0.94)) + (1.0 - f) * np.asarray(SMALL)


def table():
    eta_f = curve(P_MAX_KW)
    w = SPEEDS * math.pi / 30.0
    frac = np.outer(w, TORQUES) / (P_MAX_KW * 1e3)
    eta = np.interp(frac, FRACTION, eta_f)
    env = np.minimum(T_PEAK, np.divide(P_MAX_KW * 1e3, w, out=np.full_like(w, np.inf), where=w > 0))
    return eta, env


def main() -> None:
    eta, env = table()
    out = Path(__file__).resolve().parents[1] / "src/evcosim/components/maps/fastsim-50kw.toml"
    fmt = lambda a: ", ".join(f"{x:.9g}" for x in a)  # noqa: E731
    lines = [
        "# Written by tools/make_motor_map.py: edit that script, not this file.",
        "[map]",
        'source = "FASTSim (NREL) motor efficiency over output-power fraction, parameters.py: large and small '
        'baseline curves, the large raised to a 0.95 peak, blended for P_max = 50 kW, laid over speed and '
        'torque as eta(T w / P_max); envelope 260 N m to 50 kW, then constant power to 12 000 rpm"',
        f"speed_rpm = [{fmt(SPEEDS)}]",
        f"torque_Nm = [{fmt(TORQUES)}]",
        f"torque_max_Nm = [{fmt(env)}]",
        "efficiency = [",
        *(f"  [{fmt(r)}]," for r in eta),
        "]",
    ]
    out.write_text("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main()

"""FMU round trip: export the powertrain and the car as FMI 2.0 co-simulation FMUs,
import them through FMPy, and run them under the project's master.

The co-simulation of the FMUs (with the driver as a native unit) must give the
answer of the all-native co-simulation with the same scheme and macro step: the
FMUs carry the same engine. Draws the vehicle speed and the motor torque of
both runs over a 4 s full-throttle launch.

    python examples/fmu_round_trip.py [OUTDIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evcosim.fmi.cosim import cosimulate, native_unit  # noqa: E402
from evcosim.fmi.export import build_fmu  # noqa: E402
from evcosim.fmi.unit import FmuUnit  # noqa: E402

H, T_END = 0.01, 4.0
CONNECTIONS = [("vehicle.omega_axle", "powertrain.omega_axle"), ("powertrain.T_axle", "vehicle.T_axle"),
               ("powertrain.T_brake_front", "vehicle.T_brake_front"),
               ("powertrain.T_brake_rear", "vehicle.T_brake_rear"),
               ("driver.gas", "powertrain.gas"), ("driver.brake", "powertrain.brake")]
SEQUENCE = ["driver", "vehicle", "powertrain"]


def main(outdir=None):
    out = Path(outdir or "out")
    out.mkdir(parents=True, exist_ok=True)
    fmus = {"powertrain": build_fmu("powertrain", "full-throttle", dest=out / "powertrain.fmu"),
            "car": build_fmu("car", "full-throttle", dest=out / "car.fmu")}
    print("exported " + ", ".join(f"{p.name} ({p.stat().st_size / 1024:.0f} KiB)" for p in map(Path, fmus.values())))
    native = cosimulate([native_unit("driver"), native_unit("powertrain"), native_unit("vehicle")],
                        CONNECTIONS, step=H, t_end=T_END, scheme="gauss-seidel", sequence=SEQUENCE)
    units = [native_unit("driver"), FmuUnit(fmus["powertrain"], name="powertrain"),
             FmuUnit(fmus["car"], name="vehicle")]
    try:
        fmu = cosimulate(units, CONNECTIONS, step=H, t_end=T_END, scheme="gauss-seidel", sequence=SEQUENCE)
    finally:
        for u in units[1:]:
            u.close()

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4), layout="constrained")
    for a, name, label in ((ax[0], "vehicle.V", "vehicle speed [m/s]"), (ax[1], "powertrain.Tm", "motor torque [N m]")):
        a.plot(native.t, native[name], lw=3, alpha=0.4, label="native units")
        a.plot(fmu.t, fmu[name], "k--", lw=1, label="FMUs through FMPy")
        a.set_xlabel("time [s]")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[0].legend()
    fig.savefig(out / "fmu_round_trip.png", dpi=80)
    plt.close(fig)

    worst = max(np.max(np.abs(native[k] - fmu[k])) / max(np.max(np.abs(native[k])), 1e-300) for k in native.columns)
    print(f"{len(native.columns)} outputs over {fmu.n_steps} macro steps; speed after {T_END:g} s "
          f"{fmu['vehicle.V'][-1]:.3f} m/s; largest relative difference native - FMU: {worst:.1e}")
    print("claim: the FMUs under the master give the native units' answer within 1e-9 relative")
    assert fmu.status == native.status and native["vehicle.V"][-1] > 5.0
    assert native.columns.keys() == fmu.columns.keys()
    assert worst <= 1e-9
    return fmu


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

"""The reference study's SOC study: full-throttle launches at SOC 1.0, 0.7 and 0.4.

A lower initial charge means a lower open-circuit voltage, so the chopper has less
voltage to drive the armature current with: the pack sags further, the car
accelerates more slowly and is slower after 10 s. Draws speed, terminal voltage
and armature current over time for the three launches.

    python examples/soc_study.py [OUTDIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from evcosim.simulate import simulate  # noqa: E402

SOCS = (1.0, 0.7, 0.4)


def main(outdir=None):
    out = Path(outdir or "out")
    out.mkdir(parents=True, exist_ok=True)
    runs = {soc: simulate("full-throttle", [f"battery.soc0={soc}"]) for soc in SOCS}
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.2), layout="constrained")
    for soc, r in runs.items():
        f = r.summary["figures"]
        print(f"SOC {soc:.1f}: speed at 10 s {r['vehicle.speed_kmh'][-1]:5.1f} km/h, 0-50 km/h "
              f"{f['t_0_50kmh_s']:.2f} s, pack voltage {f['battery_voltage_min_V']:.1f}-"
              f"{f['battery_voltage_max_V']:.1f} V, peak battery power {f['peak_battery_power_kW']:.1f} kW")
        ax[0].plot(r.t, r["vehicle.speed_kmh"], label=f"SOC {soc:.1f}")
        ax[1].plot(r.t, r["powertrain.U_batt"])
        ax[2].plot(r.t, r["powertrain.Ia"])
    for a, label in zip(ax, ("speed [km/h]", "terminal voltage [V]", "armature current [A]")):
        a.set_xlabel("time [s]")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[0].legend()
    fig.savefig(out / "soc_study.png", dpi=80)
    plt.close(fig)
    v_end = [runs[s]["vehicle.speed_kmh"][-1] for s in SOCS]
    t50 = [runs[s].summary["figures"]["t_0_50kmh_s"] for s in SOCS]
    u_max = [runs[s].summary["figures"]["battery_voltage_max_V"] for s in SOCS]
    print("claim: the lower the initial SOC, the lower the pack voltage, the slower the launch")
    assert all(r.ok for r in runs.values())
    assert u_max[0] > u_max[1] > u_max[2]
    assert v_end[0] > v_end[1] > v_end[2]
    assert t50[0] < t50[1] < t50[2]
    return runs


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

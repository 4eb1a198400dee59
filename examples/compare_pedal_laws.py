"""Braking with the source's pedal law (plugging) against the regenerative law.

Runs the 60 s pedal schedule twice and prints where the energy went: with the
source's alpha < 0 the armature voltage reverses while braking and the pack
discharges; with the regenerative current controller it charges. Draws the
battery current and the state of charge of both runs.

    python examples/compare_pedal_laws.py [OUTDIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from evcosim.simulate import simulate  # noqa: E402


def main(outdir=None):
    out = Path(outdir or "out")
    out.mkdir(parents=True, exist_ok=True)
    runs = {law: simulate("pedal-cycle", [f"controller.pedal_law={law}"]) for law in ("regen", "source")}
    terms = sorted(runs["regen"].summary["energy_audit"]["terms_J"])
    print(f"{'energy term [kJ]':<62} {'regen':>9} {'source':>9}")
    for t in terms:
        print(f"{t:<62} " + " ".join(f"{runs[k].summary['energy_audit']['terms_J'][t] / 1e3:9.1f}"
                                     for k in ("regen", "source")))
    for law, r in runs.items():
        f = r.summary["figures"]
        print(f"{law}: final SOC {f['soc_final']:.5f}, regenerated {f['regenerated_energy_kWh'] * 1e3:.1f} Wh, "
              f"audit residual {r.summary['energy_audit']['relative_residual']:.1e}")
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4), layout="constrained")
    for law, r in runs.items():
        ax[0].plot(r.t, r["powertrain.I_batt"], lw=0.8, label=f"pedal law {law}")
        ax[1].plot(r.t, r["powertrain.SOC"], label=f"pedal law {law}")
    for a, label in zip(ax, ("battery current [A] (> 0 discharges)", "state of charge [-]")):
        a.set_xlabel("time [s]")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[1].legend()
    fig.savefig(out / "compare_pedal_laws.png", dpi=80)
    plt.close(fig)
    print("claim: the regenerative law ends the schedule with more charge than the source's law")
    assert runs["regen"].summary["figures"]["soc_final"] > runs["source"].summary["figures"]["soc_final"]
    return runs


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

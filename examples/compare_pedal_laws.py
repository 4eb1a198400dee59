"""Braking with the source's pedal law (plugging) against the regenerative law.

Runs the 60 s pedal schedule twice and prints where the energy went: with the
source's alpha < 0 the armature voltage reverses while braking and the pack
discharges; with the regenerative current controller it charges.

    python examples/compare_pedal_laws.py
"""

from evcosim.simulate import simulate


def main():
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
    assert runs["regen"].summary["figures"]["soc_final"] > runs["source"].summary["figures"]["soc_final"]


if __name__ == "__main__":
    main()

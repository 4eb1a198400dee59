"""Writes the built-in cell set ``pybamm-ecm-example`` (src/evcosim/components/cells/).

    python tools/make_cell_set.py

PyBaMM's example equivalent-circuit parameter set (pybamm-team/PyBaMM,
``src/pybamm/input/parameters/ecm/example_set.py``, BSD-3-Clause) states how its
tables were made, for demonstration, not as any particular cell: capacity 100 Ah;
DC internal resistance 1 mOhm at 25 degC and 50 % SOC, quadratic in SOC (1.2 mOhm
at 0 and 100 %), Arrhenius in temperature with Ea = 20 000 J/mol; R0 40 % and R1
60 % of it; C1 = 30 s / R1; thermal mass 1000 J/K per cell. This script tabulates
those rules (leaving out the resistance's weak dependence on the current, 0.01 mOhm
per 100 A, which the DC bus's loop-free solve cannot take) and takes the OCV at
every 5 % of SOC from the set's ``ecm_example_ocv.csv``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

# ecm_example_ocv.csv at SOC 0, 0.05, ..., 1 [V]
OCV = [3.2, 3.447387, 3.49369, 3.53625, 3.5755, 3.604768, 3.6254, 3.642472, 3.65459, 3.669629, 3.696514,
       3.727524, 3.768081, 3.813055, 3.85442, 3.893167, 3.936901, 3.989066, 4.045675, 4.104036, 4.187]
SOC = np.linspace(0.0, 1.0, 21)
TABLE_SOC = np.linspace(0.0, 1.0, 11)
TABLE_T = np.array([-10.0, 0.0, 10.0, 25.0, 40.0, 60.0])
EA, R_GAS, T_REF = 20000.0, 8.314, 298.15


def dcir(T_degC, soc):
    """Ohm: 1 mOhm at 25 degC and SOC 0.5, quadratic in SOC to 1.2 mOhm at the ends,
    Arrhenius in temperature."""
    shape = 1.0 + 0.2 * ((soc - 0.5) / 0.5) ** 2
    return 1e-3 * shape * math.exp(EA / R_GAS * (1.0 / (T_degC + 273.15) - 1.0 / T_REF))


def main() -> None:
    d = np.array([[dcir(T, s) for s in TABLE_SOC] for T in TABLE_T])
    r0, r1 = 0.4 * d, 0.6 * d
    c1 = 30.0 / r1
    fmt = lambda a: ", ".join(f"{x:.9g}" for x in a)  # noqa: E731
    rows = lambda m: "[\n" + "".join(f"  [{fmt(r)}],\n" for r in m) + "]"  # noqa: E731
    text = "\n".join([
        "# Written by tools/make_cell_set.py: edit that script, not this file.",
        "[cell]",
        'source = "PyBaMM example equivalent-circuit set (pybamm-team/PyBaMM, ecm/example_set.py, BSD-3-Clause): '
        'a demonstration cell, not a product; tables made by the rules it states"',
        "Q_cell_Ah = 100.0",
        "U_nominal_cell_V = 3.7",
        f"ocv_soc = [{fmt(SOC)}]",
        f"ocv_cell_V = [{fmt(OCV)}]",
        f"table_soc = [{fmt(TABLE_SOC)}]",
        f"table_T_degC = [{fmt(TABLE_T)}]",
        f"R0_table_cell_ohm = {rows(r0)}",
        f"R1_table_cell_ohm = {rows(r1)}",
        f"C_table_cell_F = {rows(c1)}",
        "T0_degC = 25.0",
        "cell_heat_capacity_J_per_K = 1000.0",
        "cell_hA_W_per_K = 5.0",
        "",
    ])
    out = Path(__file__).resolve().parents[1] / "src/evcosim/components/cells/pybamm-ecm-example.toml"
    out.write_text(text)
    print(out)


if __name__ == "__main__":
    main()

"""Energy audit: every run books the chemical energy drawn from the cells against
every sink and store.

Each subsystem lists its terms in ``meta["energy"]`` as (label, kind, signal,
sign): kind "state" is an energy integral carried as a state (its change over the
run), kind "delta" the change of an energy output (kinetic, magnetic, capacitor,
potential). Sign -1 marks a source, +1 a sink or store. Terms whose label starts
with "bond:" are power exchanged between subsystems (axle work): they close each
subsystem's own balance and cancel in the whole-car balance.

    residual = sum_k sign_k E_k            (J, zero for exact bookkeeping)
    relative residual = |residual| / throughput,   throughput = sum_k |E_k| / 2

over the non-bond terms. Because the integrals are states of the same ODE, the
residual measures the consistency of the model equations and the accuracy of the
integration, not of a post-hoc quadrature.
"""

from __future__ import annotations

import numpy as np


def energy_audit(assembly, y: np.ndarray, v: np.ndarray) -> dict:
    """Audit from the states ``y`` (m, n_x) and outputs ``v`` (m, n_v) of a run.

    Returns a dict with ``terms`` (label -> J, signed as booked: sources negative),
    ``per_subsystem`` residuals (J), ``residual_J``, ``throughput_J`` and
    ``relative_residual``.
    """
    terms, per_sub = {}, {}
    total, throughput = 0.0, 0.0
    for s in assembly.subsystems:
        sub_res = 0.0
        for label, kind, signal, sign in s.meta.get("energy", ()):
            if kind == "state":
                j = assembly.state_names.index(f"{s.name}.{signal}")
                value = float(y[-1, j] - y[0, j])
            else:
                j = assembly.output_names.index(f"{s.name}.{signal}")
                value = float(v[-1, j] - v[0, j])
            booked = sign * value
            sub_res += booked
            if not label.startswith("bond:"):
                terms[f"{s.name}: {label}"] = booked
                total += booked
                throughput += abs(value)
        if s.meta.get("energy"):
            per_sub[s.name] = sub_res
    throughput *= 0.5
    return dict(terms_J=terms, per_subsystem_residual_J=per_sub, residual_J=total, throughput_J=throughput,
                relative_residual=abs(total) / throughput if throughput > 0 else 0.0)

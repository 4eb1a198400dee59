"""Short reports of a multibody system: what it is made of and how it is partitioned."""

from __future__ import annotations

from .model import JOINT_DOF


def summary(system) -> str:
    """Bodies, joints, coordinates (independent marked), constraints and mobility."""
    m = system.model
    ind = set(system.independent)
    driven = {d.coordinate: d.kind for d in m.driven}
    L = [f"multibody model {m.name!r}",
         f"  bodies       {len(m.bodies)}: total mass {sum(b.mass for b in m.bodies):.6g} kg",
         f"  joints       {len(m.joints)}: " + ", ".join(
             f"{t} x{n}" for t, n in sorted(
                 {t: sum(1 for j in m.joints if j.type == t) for t in JOINT_DOF}.items()) if n),
         f"  coordinates  {system.nz} (tree), independent {system.ni}, dependent {system.nd}",
         f"  constraints  {system.nm} equations ({system.nd} independent"
         + (f", redundant: {', '.join(system.redundant_rows)}" if system.redundant_rows else "") + "): "
         + (", ".join(f"{c.name} ({c.type}, {c.n_eq})" for c in m.cuts) or "no cuts")
         + (f"; couplings {', '.join(k.name for k in m.couplings)}" if m.couplings else "")
         + (f"; {len(m.driven)} driven" if m.driven else ""),
         f"  inputs       {len(system.cm.inputs)}, outputs {len(system.cm.outputs)}",
         "  coordinate                      joint              kind       role"]
    for c, kind in zip(system.coordinates, system.cm.coord_kind):
        role = "independent" if c in ind else (f"driven ({driven[c]})" if c in driven else "dependent")
        L.append(f"  {c:<31s} {system.cm.coord_joint[c]:<18s} {kind:<10s} {role}")
    return "\n".join(L)

"""The figure set of a run, as PNG files (matplotlib, no screen needed).

Each figure is a function ``fig(t, cols, units, ax, summary) -> bool`` registered in
``FIGURES``; a figure whose signals the run lacks (the bench has no wheel slip) is
skipped. The 3D car's columns (``vehicle.<output>``) add the handling set: yaw rate,
lateral acceleration, sideslip and steering against time, steering against lateral
acceleration, the x-y path, wheel loads, tyre forces and suspension travel; a
longitudinal run draws none of it. matplotlib is imported when figures are drawn, so the names of
``FIGURES`` (the files a run folder may hold) cost nothing to read.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _meta(summary, *keys):
    """summary[k0][k1]..., or None where a level is missing or not a table."""
    for k in keys:
        if not isinstance(summary, dict):
            return None
        summary = summary.get(k)
    return summary


def _find(cols, suffix):
    for k in cols:
        if k.endswith(suffix):
            return k
    return None


def _scaled(cols, units, name, scale):
    """(values, unit) of a column, converted where ``scale`` maps its unit to
    (factor, new unit)."""
    unit = units.get(name, "")
    factor, unit = (scale or {}).get(unit, (1.0, unit))
    return cols[name] * factor, unit


def _time_plot(names, title, scale=None):
    """Signals against time; a second axis when the units differ; ``scale`` maps a
    unit to (factor, unit shown), e.g. :data:`DEGREES`."""
    def fig(t, cols, units, ax, summary):
        present = [n for n in names if n in cols]
        if not present:
            return False
        groups = {}
        for n in present:
            groups.setdefault(_scaled(cols, units, n, scale)[1], []).append(n)
        axes = [ax] + ([ax.twinx()] if len(groups) > 1 else [])
        lines = []
        for k, (a, (unit, group)) in enumerate(zip(axes, list(groups.items())[:2])):
            for j, n in enumerate(group):
                lines += a.plot(t, _scaled(cols, units, n, scale)[0], color=f"C{k * 3 + j}",
                                label=n.split(".")[-1])
            a.set_ylabel(" / ".join(n.split(".")[-1] for n in group) + f" [{unit}]")
        ax.grid(True, alpha=0.3)
        if len(lines) > 1:
            ax.legend(lines, [ln.get_label() for ln in lines])
        ax.set_xlabel("time [s]")
        ax.set_title(title)
        return True
    return fig


def _torque_power(t, cols, units, ax, summary):
    if "powertrain.nm_rpm" not in cols:
        return False
    n = cols["powertrain.nm_rpm"]
    ax.plot(n, cols["powertrain.Tm"], color="C0")
    ax.set_xlabel("motor speed [rpm]")
    ax.set_ylabel("motor torque Tm [N m]", color="C0")
    ax2 = ax.twinx()
    ax2.plot(n, cols["powertrain.Pm"] / 1e3, color="C1")
    ax2.set_ylabel("motor power Pm [kW]", color="C1")
    ax.grid(True, alpha=0.3)
    ax.set_title("torque and power against motor speed")
    return True


def _speed_axes(ax, title):
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [km/h]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title)
    return True


def _speeds(t, cols, units, ax, summary):
    v = _find(cols, ".speed_kmh")
    if v is None:
        return False
    ax.plot(t, cols[v], label="vehicle speed")
    r = _meta(summary, "parameters", "vehicle", "wheel_radius_m")
    if "vehicle.omega_f" in cols and isinstance(r, (int, float)) and r > 0:
        ax.plot(t, cols["vehicle.omega_f"] * r * 3.6, "--", label="driven wheel surface speed (omega r)")
    return _speed_axes(ax, "wheel and vehicle speed")


def _tracking(t, cols, units, ax, summary):
    v = _find(cols, ".speed_kmh")
    if "driver.v_target" not in cols or v is None:
        return False
    ax.plot(t, cols["driver.v_target"] * 3.6, label="target", color="k", lw=1)
    ax.plot(t, cols[v], label="actual", color="C0", lw=1)
    ax.fill_between(t, cols["driver.v_target"] * 3.6 - 2, cols["driver.v_target"] * 3.6 + 2,
                    color="k", alpha=0.1, label="+-2 km/h")
    name = _meta(summary, "scenario", "cycle")
    return _speed_axes(ax, f"{name if isinstance(name, str) else 'cycle'}: target against actual speed")


DEGREES = {"rad": (180.0 / math.pi, "deg"), "rad/s": (180.0 / math.pi, "deg/s")}
MILLIMETRES = {"m": (1e3, "mm")}

CAR = "vehicle"          # the 3D car's instance name: its columns are vehicle.<output>
WHEELS = ("fl", "fr", "rl", "rr")


def _per_wheel(signal):
    return [f"{CAR}.{signal}_{w}" for w in WHEELS]


def _steering_axes(ax, x, cols, units):
    """Road-wheel angle on ``ax``, hand-wheel angle on a second axis, against ``x``;
    False when neither is there."""
    drawn = []
    for name, color in ((f"{CAR}.road_wheel_angle", "C0"), (f"{CAR}.steer_hw", "C1")):
        if name not in cols:
            continue
        a = ax.twinx() if drawn else ax      # the hand-wheel angle is ~15 times larger
        v, unit = _scaled(cols, units, name, DEGREES)
        drawn += a.plot(x, v, color=color, label=name.split(".")[-1])
        a.set_ylabel(f"{name.split('.')[-1]} [{unit}]", color=color)
    if len(drawn) > 1:
        ax.legend(drawn, [ln.get_label() for ln in drawn])
    ax.grid(True, alpha=0.3)
    return bool(drawn)


def _steering(t, cols, units, ax, summary):
    if not _steering_axes(ax, t, cols, units):
        return False
    ax.set_xlabel("time [s]")
    ax.set_title("steering: road-wheel and hand-wheel angle")
    return True


def _steering_vs_ay(t, cols, units, ax, summary):
    ay = f"{CAR}.ay"
    if ay not in cols or not _steering_axes(ax, cols[ay], cols, units):
        return False
    ax.set_xlabel(f"lateral acceleration ay [{units.get(ay, 'm/s^2')}]")
    ax.set_title("steering against lateral acceleration")
    return True


def _path(t, cols, units, ax, summary):
    x, y = f"{CAR}.x", f"{CAR}.y"
    if x not in cols or y not in cols:
        return False
    ax.plot(cols[x], cols[y], color="C0")
    ax.plot(cols[x][:1], cols[y][:1], "o", color="C2", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x [{units.get(x, 'm')}]")
    ax.set_ylabel(f"y [{units.get(y, 'm')}]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title("path of the centre of mass (global x-y)")
    return True


def _efficiency_map(t, cols, units, ax, summary):
    """The motor-map run's efficiency over speed and torque, with its envelope."""
    if "dyno.E_dyno" not in cols:
        return False
    from ..scenarios.component_runs import efficiency, envelope
    n, T, eta = efficiency(t, cols)
    if eta.size < 3:
        return False
    from matplotlib.tri import Triangulation
    speeds, hi, lo = envelope(cols)
    tri = Triangulation(n, T)
    # the triangulation spans the points' hull: keep the triangles inside the envelope
    cn, cT = n[tri.triangles].mean(axis=1), T[tri.triangles].mean(axis=1)
    tri.set_mask((cT > np.interp(cn, speeds, hi)) | (cT < np.interp(cn, speeds, lo)))
    levels = [0.5, 0.6, 0.7, 0.8, 0.85, 0.88, 0.9, 0.92, 0.94, 0.96, 0.98, 1.0]
    cs = ax.tricontourf(tri, np.clip(eta, 0.5, 1.0), levels=levels, cmap="viridis")
    ax.figure.colorbar(cs, ax=ax, label="efficiency of motor and converter [-]")
    ax.plot(speeds, hi, color="k", label="envelope")
    ax.plot(speeds, lo, color="k")
    ax.set_xlabel("motor speed [rpm]")
    ax.set_ylabel("motor torque [N m]")
    ax.set_title("efficiency map (motoring above, generating below)")
    ax.legend(loc="upper right")
    return True


FIGURES = {
    "efficiency_map": _efficiency_map,
    "torque_power_vs_speed": _torque_power,
    "currents": _time_plot(["powertrain.Ia", "powertrain.If"], "armature and field current"),
    "battery_current_voltage": _time_plot(["powertrain.I_batt", "powertrain.U_batt"],
                                          "battery current and terminal voltage"),
    "battery_power": _time_plot(["powertrain.P_batt"], "battery power (discharge > 0)"),
    "soc": _time_plot(["powertrain.SOC"], "state of charge"),
    "speeds": _speeds,
    "pedals": _time_plot(["driver.gas", "driver.brake"], "pedal commands"),
    "duty_cycles": _time_plot(["powertrain.beta", "powertrain.alpha"], "field (beta) and armature (alpha) duty"),
    "u0": _time_plot(["powertrain.U0"], "battery RC-branch voltage U0"),
    "motor_torque_power": _time_plot(["powertrain.Tm"], "motor torque"),
    "cycle_tracking": _tracking,
    # the 3D car's handling set
    "yaw_rate": _time_plot([f"{CAR}.yaw_rate"], "yaw rate", DEGREES),
    "lateral_acceleration": _time_plot([f"{CAR}.ay"], "lateral acceleration (body y)"),
    "sideslip": _time_plot([f"{CAR}.beta"], "sideslip angle at the centre of mass", DEGREES),
    "steering": _steering,
    "steering_vs_lateral_acceleration": _steering_vs_ay,
    "path_xy": _path,
    "wheel_loads": _time_plot(_per_wheel("Fz"), "wheel loads Fz"),
    "tyre_forces_fx": _time_plot(_per_wheel("Fx"), "tyre longitudinal forces Fx (contact frame)"),
    "tyre_forces_fy": _time_plot(_per_wheel("Fy"), "tyre lateral forces Fy (contact frame)"),
    "suspension_travel": _time_plot(_per_wheel("travel"), "suspension travel (+ bump)", MILLIMETRES),
}


def write_figures(t, cols, units, outdir, summary=None) -> list[Path]:
    """Write every applicable figure to ``outdir`` and remove the files of those that
    do not apply (left by another run); returns the files written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, fn in FIGURES.items():
        (out / f"{name}.png").unlink(missing_ok=True)
        fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
        try:
            if fn(t, cols, units, ax, summary):
                fig.tight_layout()
                path = out / f"{name}.png"
                fig.savefig(path)
                files.append(path)
        finally:
            plt.close(fig)
    return files

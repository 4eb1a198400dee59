"""Suspension kinematic curves from the template alone (no dynamics).

The chassis is held at the design position and the loop-closure (position)
problem of the multibody model is solved for a sweep of one coordinate, all other
independent coordinates held: each axle's travel-arm angle (both sides at the same
angle, which with the mirrored axes is the mirror-image motion), then the rack.

Angles of a wheel from its spin axis a (unit, pointing left, global axes):

* camber [rad], positive with the top of the wheel leaning outwards:
  asin(-s a_z), s = +1 left, -1 right;
* toe [rad], positive toe-in (the front of the wheel towards the centre-line):
  atan2(s a_x, a_y);
* steer [rad], the road-wheel yaw, positive to the left: atan2(-a_x, a_y).

Wheel travel [m] is the wheel centre's rise from the design position (positive in
bump).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...multibody import MultibodySystem
from .template import CORNERS, RACK, SUSPENSIONS, car_model, column_ratio

SIDE = {tag: s for tag, _, s in CORNERS}
AXLES = {"front": ("fl", "fr"), "rear": ("rl", "rr")}


@dataclass
class Curves:
    """Kinematic curves of one car. ``travel[axle]`` (n,) [m] and, per corner,
    ``camber[tag]``, ``toe[tag]``, ``track_change[tag]`` (n,) [rad, rad, m outward];
    ``rack`` (k,) [m] and ``steer[tag]`` (k,) [rad], ``rack_toe[tag]`` [rad];
    ``residual`` the largest |Φ| of the constraint rows over every point; ``gains``
    the slopes at the design position."""

    car: str
    travel: dict = field(default_factory=dict)
    camber: dict = field(default_factory=dict)
    toe: dict = field(default_factory=dict)
    track_change: dict = field(default_factory=dict)
    arm_angle: dict = field(default_factory=dict)
    rack: np.ndarray | None = None
    steer: dict = field(default_factory=dict)
    residual: float = 0.0
    gains: dict = field(default_factory=dict)


def wheel_angles(system, z, tag):
    """(camber, toe, steer) [rad] and the wheel centre (3,) [m] of corner ``tag`` at
    coordinates z."""
    y = np.concatenate([z, np.zeros(system.ni)])
    pos, R = system.pose(0.0, y, f"upright_{tag}")
    a = R[:, 1]
    s = SIDE[tag]
    w = system.model.joint_of(f"wheel_{tag}")
    centre = pos + R @ np.asarray(w.child_point)
    return float(np.arcsin(-s * a[2])), float(np.arctan2(s * a[0], a[1])), float(np.arctan2(-a[0], a[1])), centre


def kinematic_system(car) -> MultibodySystem:
    """The car with a free rack (an independent coordinate), ready for the sweeps."""
    return MultibodySystem(car_model(car, rack=None))


def _closed(system, z, fixed):
    z = system.assemble(z, fixed=fixed, tol=1e-13)
    return z, float(np.abs(system.residual(z)).max())


def sweep(car, travel_m=0.08, points=17, rack_points=17, system=None) -> Curves:
    """Camber, toe and track change against wheel travel in [-travel_m, travel_m]
    (``points`` values, odd so that 0 is one) for each axle, and steer and toe against
    rack travel over the data's +- max_rack_travel_m. ``system``: a
    :func:`kinematic_system` to reuse."""
    system = system or kinematic_system(car)
    fixed = system.model.independent
    idx = system.cindex
    z0 = system.z0.copy()
    out = Curves(car.name)
    res = 0.0
    targets = np.linspace(-travel_m, travel_m, points)
    for axle, (left, right) in AXLES.items():
        arm = SUSPENSIONS[car[f"{axle}_suspension"]["template"]].travel_body
        jl, jr = f"{arm}_{left}", f"{arm}_{right}"
        h0 = wheel_angles(system, z0, left)[3][2]

        def travel(theta, z):
            z = z.copy()
            z[idx[jl]] = z[idx[jr]] = theta
            z, r = _closed(system, z, fixed)
            return wheel_angles(system, z, left)[3][2] - h0, z, r

        # slope d(travel)/d(angle) at design, then secant steps from the nearest point
        e = 1e-4
        slope = (travel(e, z0)[0] - travel(-e, z0)[0]) / (2 * e)
        sol = {}
        order = np.argsort(np.abs(targets))
        for i in order:
            h = targets[i]
            near = min(sol, key=lambda j: abs(targets[j] - h)) if sol else None
            th, zg = (0.0, z0) if near is None else (sol[near][0], sol[near][1])
            th1 = th + (h - (targets[near] if near is not None else 0.0)) / slope
            f0 = travel(th, zg)[0] - h
            f1, z1, r1 = travel(th1, zg)
            f1 -= h
            for _ in range(50):
                if abs(f1) < 1e-12:
                    break
                th, th1, f0 = th1, th1 - f1 * (th1 - th) / (f1 - f0), f1
                f1, z1, r1 = travel(th1, z1)
                f1 -= h
            else:
                from ...errors import ModelError
                raise ModelError(f"car {car.name!r}: no {axle} arm angle gives a wheel travel of {h:g} m")
            sol[i] = (th1, z1, r1)
        out.travel[axle] = targets.copy()
        for tag in (left, right):
            ang = [wheel_angles(system, sol[i][1], tag) for i in range(points)]
            out.camber[tag] = np.array([a[0] for a in ang])
            out.toe[tag] = np.array([a[1] for a in ang])
            y0 = wheel_angles(system, z0, tag)[3][1]
            out.track_change[tag] = np.array([SIDE[tag] * (a[3][1] - y0) for a in ang])
        out.arm_angle[axle] = np.array([sol[i][0] for i in range(points)])
        res = max(res, max(sol[i][2] for i in range(points)))
    rmax = car["steering"]["max_rack_travel_m"]
    out.rack = np.linspace(-rmax, rmax, rack_points)
    steer = {tag: [] for tag in AXLES["front"]}
    z = z0.copy()
    for r in out.rack:
        z[idx[RACK]] = r
        z, rr = _closed(system, z, fixed)
        res = max(res, rr)
        for tag in steer:
            steer[tag].append(wheel_angles(system, z, tag)[2])
    out.steer = {k: np.array(v) for k, v in steer.items()}
    out.residual = res
    out.gains = gains(out, car)
    return out


def _slope_at_zero(x, y):
    i = int(np.argmin(np.abs(x)))
    return float((y[i + 1] - y[i - 1]) / (x[i + 1] - x[i - 1]))


def gains(c: Curves, car) -> dict:
    """Slopes at the design position: camber and toe gain per corner [rad/m], steer
    per rack travel [rad/m] (mean of the two front wheels), and the steering column
    ratio (hand-wheel angle per pinion angle) that gives the data's overall
    steering ratio."""
    g = {}
    for axle, tags in AXLES.items():
        for tag in tags:
            g[f"camber_gain_{tag}_rad_per_m"] = _slope_at_zero(c.travel[axle], c.camber[tag])
            g[f"toe_gain_{tag}_rad_per_m"] = _slope_at_zero(c.travel[axle], c.toe[tag])
    ds = 0.5 * (_slope_at_zero(c.rack, c.steer["fl"]) + _slope_at_zero(c.rack, c.steer["fr"]))
    g["steer_per_rack_rad_per_m"] = ds
    g["column_ratio"] = column_ratio(car, ds)
    return g


def steer_per_rack(car, system=None, step_m: float = 1e-5) -> float:
    """Mean front road-wheel steer per rack travel [rad/m] at the design position: a
    central difference over rack travels +- ``step_m`` (chassis, arms and spins held,
    loops closed). ``system``: a :func:`kinematic_system` to reuse."""
    system = system or kinematic_system(car)
    z = system.z0.copy()
    mean = []
    for r in (step_m, -step_m):
        z[system.cindex[RACK]] = r
        zc, _ = _closed(system, z, system.model.independent)
        mean.append(np.mean([wheel_angles(system, zc, tag)[2] for tag in AXLES["front"]]))
    return float((mean[0] - mean[1]) / (2 * step_m))


def format_curves(c: Curves) -> str:
    """The curves as text tables (mm and degrees)."""
    d = np.degrees
    L = [f"suspension kinematics of car {c.car!r} (chassis fixed; camber + = top out, toe + = toe-in)",
         f"largest loop-closure residual along the sweeps: {c.residual:.2e}"]
    for axle, (l, r) in AXLES.items():
        L.append(f"{axle} axle")
        L.append(f"  {'travel mm':>9} {'camber L deg':>12} {'camber R deg':>12} {'toe L deg':>10} "
                 f"{'toe R deg':>10} {'track chg mm':>12}")
        for i, h in enumerate(c.travel[axle]):
            L.append(f"  {h * 1e3:9.1f} {d(c.camber[l][i]):12.4f} {d(c.camber[r][i]):12.4f} "
                     f"{d(c.toe[l][i]):10.4f} {d(c.toe[r][i]):10.4f} {c.track_change[l][i] * 1e3:12.2f}")
    L.append("steering (front wheels; steer + = to the left)")
    L.append(f"  {'rack mm':>9} {'steer L deg':>12} {'steer R deg':>12}")
    for i, r in enumerate(c.rack):
        L.append(f"  {r * 1e3:9.1f} {d(c.steer['fl'][i]):12.4f} {d(c.steer['fr'][i]):12.4f}")
    g = c.gains
    L.append("gains at the design position (slopes over the sweep points either side of it)")
    for axle, (l, _) in AXLES.items():
        L.append(f"  {axle}: camber {d(g[f'camber_gain_{l}_rad_per_m']) * 0.01:+.4f} deg per 10 mm bump, "
                 f"toe {d(g[f'toe_gain_{l}_rad_per_m']) * 0.01:+.4f} deg per 10 mm bump")
    L.append(f"  steer {d(g['steer_per_rack_rad_per_m']) * 1e-3:+.4f} deg per mm of rack; column ratio "
             f"{g['column_ratio']:.3f} (hand wheel per pinion) for the data's overall steering ratio")
    return "\n".join(L)


def plot_curves(c: Curves, path) -> None:
    """Camber and toe against travel (front, rear) and steer against rack travel, as a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    d = np.degrees
    fig, ax = plt.subplots(1, 3, figsize=(13, 4.2))
    for axle, (l, r) in AXLES.items():
        h = c.travel[axle] * 1e3
        ax[0].plot(d(c.camber[l]), h, label=f"{axle}")
        ax[1].plot(d(c.toe[l]), h, label=f"{axle}")
    ax[0].set(xlabel="camber [deg] (+ top out)", ylabel="wheel travel [mm] (+ bump)", title="camber")
    ax[1].set(xlabel="toe [deg] (+ toe-in)", ylabel="wheel travel [mm] (+ bump)", title="toe")
    ax[2].plot(c.rack * 1e3, d(c.steer["fl"]), label="left wheel")
    ax[2].plot(c.rack * 1e3, d(c.steer["fr"]), label="right wheel")
    ax[2].set(xlabel="rack travel [mm] (+ left)", ylabel="steer angle [deg] (+ left)", title="steer")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend()
    fig.suptitle(f"suspension kinematics, car {c.car!r} (left corners)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

"""A multibody mechanism built in Python: the four-bar linkage of the manual.

Builds the planar four-bar (crank 1 m, coupler 3 m, rocker 2.5 m, ground 3 m)
from bodies, revolute joints and one revolute cut joint that closes the loop,
integrates it for 3 s with the loops projected after every step, and checks it
against the closed-form position analysis (the rocker angle from the crank
angle, by intersecting two circles) and against energy conservation (no
dampers, no applied torque). Draws the linkage at a few instants and the rocker
angle against the closed form.

    python examples/multibody_four_bar.py [OUTDIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evcosim.multibody import Body, Cut, Joint, JointForce, Model, MultibodySystem  # noqa: E402
from evcosim.multibody.examples import four_bar_angles  # noqa: E402
from evcosim.solvers.base import SolverOptions  # noqa: E402
from evcosim.solvers.registry import get_solver  # noqa: E402

A, B, C, D = 1.0, 3.0, 2.5, 3.0     # crank, coupler, rocker, ground [m]


def four_bar() -> Model:
    return Model(
        "four_bar",
        bodies=[Body("crank", 1.0, com=(0.5, 0, 0), inertia=(1e-6, 0.083, 0.083)),
                Body("coupler", 2.0, com=(1.5, 0, 0), inertia=(1e-6, 1.5, 1.5)),
                Body("rocker", 1.5, com=(1.25, 0, 0), inertia=(1e-6, 0.78, 0.78))],
        joints=[Joint("crank", "revolute", "ground", "crank", axis=(0, 0, 1), q0=(0.6,), qd0=(2.0,)),
                Joint("coupler", "revolute", "crank", "coupler", point=(A, 0, 0), q0=(0.3,)),
                Joint("rocker", "revolute", "ground", "rocker", point=(D, 0, 0), q0=(1.6,))],
        cuts=[Cut("pin", "revolute", "coupler", (B, 0, 0), "rocker", (C, 0, 0))],
        forces=[JointForce("tau", "crank")],          # an input of the subsystem [N m], zero here
        independent=("crank",), gravity=(0, 0, -9.81))


def main(outdir=None):
    out = Path(outdir or "out")
    out.mkdir(parents=True, exist_ok=True)
    mbs = MultibodySystem(four_bar())   # assembles the loop from q0 and chooses the partition
    print(mbs.summary())
    t = np.linspace(0.0, 3.0, 61)
    res = get_solver("dop853").solve(mbs.problem(), t, SolverOptions(rtol=1e-10, atol=1e-2))
    assert res.success, res.message
    proj = mbs.projector()              # the outputs are interpolated: close the loop on them too
    ys = np.array([proj(ti, yi) for ti, yi in zip(res.t, res.y)])
    ic, ir = mbs.cindex["crank"], mbs.cindex["rocker"]
    rocker_exact = np.array([four_bar_angles(A, B, C, D, y[ic])[1] for y in ys])
    dev = np.abs(np.angle(np.exp(1j * (ys[:, ir] - rocker_exact)))).max()
    E = np.array([mbs.energy(ti, yi) for ti, yi in zip(res.t, ys)])
    drift = np.ptp(E) / mbs.kinetic_energy(0.0, ys[0])
    worst = max(after for _, _, after in mbs.residual_log)

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
    for k in range(0, len(t), 10):
        y = ys[k]
        pts = [mbs.point_position(t[k], y, "crank", (0, 0, 0)), mbs.point_position(t[k], y, "crank", (A, 0, 0)),
               mbs.point_position(t[k], y, "coupler", (B, 0, 0)), mbs.point_position(t[k], y, "rocker", (0, 0, 0))]
        xy = np.array(pts)[:, :2]
        ax[0].plot(xy[:, 0], xy[:, 1], "o-", alpha=0.4 + 0.6 * k / len(t), label=f"t = {t[k]:.1f} s")
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax[0].set_title("the linkage")
    ax[1].plot(t, np.unwrap(ys[:, ir]), label="engine")
    ax[1].plot(t, np.unwrap(rocker_exact), "k:", label="closed form")
    ax[1].set_xlabel("time [s]")
    ax[1].set_ylabel("rocker angle [rad]")
    ax[1].legend()
    ax[1].grid(alpha=0.3)
    fig.savefig(out / "multibody_four_bar.png", dpi=80)
    plt.close(fig)

    print(f"crank turned {ys[-1, ic] - ys[0, ic]:.2f} rad; rocker against the closed form: {dev:.1e} rad; "
          f"loop residual after projection {worst:.1e}; energy drift {drift:.1e} of the initial kinetic energy")
    print("claim: the rocker follows the closed-form position analysis within 1e-9 rad, the loop "
          "constraints hold within 1e-10, and the energy is conserved within 1e-7")
    assert ys[-1, ic] - ys[0, ic] > 2.0
    assert dev < 1e-9 and worst < 1e-10 and drift < 1e-7
    return res


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

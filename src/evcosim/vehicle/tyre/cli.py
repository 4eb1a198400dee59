"""The tyre command of the command line: ``evcosim tyre [NAME | FILE.tir]``.

Reads a shipped set or a ``.tir`` file and prints what the model makes of it: the
version, side, borrowed blocks, the sections not read, and per load the friction
coefficients, slip stiffnesses, peak slips and relaxation lengths. Bad input is the
usual one-line :class:`~evcosim.errors.ConfigError` (exit 2).
"""

from __future__ import annotations


def summary_rows(p, loads):
    """Per load [N]: (Fz, mu_x, mu_y, Kxk [N], Kya [N/rad], kappa at the Fx peak,
    |Fy| peak / Fz and the slip angle there [deg] on the alpha > 0 branch, sigma_k [m],
    sigma_a [m]) of coefficient array ``p`` (pure slip, gamma = 0; mu_x, mu_y are
    D/Fz, half the peak-to-peak span of the curves)."""
    import math

    import numpy as np

    from .mf import fx_pure, fy_pure, slip_stiffnesses
    from .transient import relaxation_lengths
    kap = np.linspace(-1.0, 1.0, 4001)
    alp = np.linspace(-0.5, 0.5, 4001)
    rows = []
    for fz in loads:
        fx = np.array([fx_pure(p, k, fz, 0.0) for k in kap])
        fy = np.array([fy_pure(p, a, fz, 0.0) for a in alp])
        kx, ky = slip_stiffnesses(p, fz, 0.0)
        sk, sa = relaxation_lengths(p, fz, 0.0)
        pos = alp >= 0.0
        i = np.argmax(np.abs(fy[pos]))
        rows.append((fz, (fx.max() - fx.min()) / (2 * fz), (fy.max() - fy.min()) / (2 * fz), kx, ky,
                     kap[np.argmax(fx)], abs(fy[pos][i]) / fz, math.degrees(alp[pos][i]), sk, sa))
    return rows


def cmd_tyre(args) -> int:
    from .mf import coefficient_array
    from .tir import load_tyre
    tyre = load_tyre(args.tyre, borrow_from=args.borrow_from)
    p = coefficient_array(tyre)
    print(f"{tyre.source}: Magic Formula {tyre.version / 10:.1f}, coefficients for the {tyre.side} side, "
          f"R0 {tyre.unloaded_radius_m:.4f} m, FNOMIN {tyre.nominal_load_N:.0f} N, "
          f"Fz0' {tyre.scaled_nominal_load_N:.1f} N")
    for block, src in sorted(tyre.borrowed.items()):
        print(f"  {block.replace('_', ' ')} coefficients borrowed from {src}")
    if tyre.unread_sections:
        print("  sections kept, not read: " + ", ".join(tyre.unread_sections))
    fz0 = tyre.scaled_nominal_load_N
    print(f"  {'Fz N':>7} {'mu_x':>6} {'mu_y':>6} {'Kxk N':>9} {'Kya N/rad':>10} {'kappa_pk':>8} "
          f"{'Fy_pk/Fz':>8} {'alpha_pk':>8} {'sig_k m':>7} {'sig_a m':>7}")
    for r in summary_rows(p, [0.5 * fz0, 0.75 * fz0, fz0, 1.5 * fz0]):
        print(f"  {r[0]:7.0f} {r[1]:6.3f} {r[2]:6.3f} {r[3]:9.0f} {r[4]:10.0f} {r[5]:8.3f} {r[6]:8.3f} {r[7]:7.2f}° "
              f"{r[8]:7.3f} {r[9]:7.3f}")
    return 0


def add_commands(sub) -> None:
    """Register ``evcosim tyre`` in the subparsers ``sub``."""
    t = sub.add_parser("tyre", help="read a shipped tyre set or a TYDEX .tir file and print its key figures")
    t.add_argument("tyre", nargs="?", default="205/60R15", help="205/60R15 (default), 245/40R18 or a .tir file")
    t.add_argument("--borrow-from", help="a set (name or .tir) lending the coefficient blocks the file lacks")
    t.set_defaults(func=cmd_tyre)

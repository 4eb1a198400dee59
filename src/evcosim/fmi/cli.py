"""The FMI commands of the command line: ``evcosim fmu-export`` and ``evcosim cosim``.

Registered into the main parser by :func:`add_commands`; errors are the usual
:class:`~evcosim.errors.EvcosimError` (one line, exit 2 for bad input).
"""

from __future__ import annotations

import sys


def _check_export_options(args) -> None:
    """The numeric options in the ranges of the scenario's [solver] keys, and a
    writable --out, before anything is built."""
    from pathlib import Path
    from ..results.writer import check_output_dir, check_output_file
    from ..scenarios.loader import SOLVER
    for opt, key in (("rtol", "rtol"), ("atol", "atol"), ("max_step", "max_step_s")):
        SOLVER.by_key[key].check(getattr(args, opt), key="--" + opt.replace("_", "-"))
    out = Path(args.out)   # a .fmu file, else a folder for <ModelIdentifier>.fmu (as build_fmu)
    (check_output_file if out.suffix == ".fmu" else check_output_dir)(out, key="--out")


def cmd_fmu_export(args) -> int:
    from .export import build_fmu, host_note
    _check_export_options(args)
    path = build_fmu(args.role, args.scenario, args.set, dest=args.out, method=args.method,
                     rtol=args.rtol, atol=args.atol, max_step=args.max_step)
    if not args.quiet:
        print(f"FMU of the {args.role} ({args.scenario}"
              + (f", {', '.join(args.set)}" if args.set else "") + f") in {path}")
        print(f"  FMI 2.0 co-simulation; {host_note(path)}")
    return 0


def cmd_cosim(args) -> int:
    from .cosim import run_connection_file
    res, out = run_connection_file(args.connections, output=args.out)
    if not args.quiet:
        names = ", ".join(sorted({k.split(".", 1)[0] for k in res.columns}))
        print(f"co-simulation {res.scheme}, H = {res.step:g} s, {res.n_steps} macro steps to "
              f"t = {res.t[-1]:g} s, units {names}: {res.wall_time_s:.2f} s")
        for w in res.info.get("warnings", []):
            print(f"  warning: {w}")
        if out is not None:
            print(f"  outputs in {out}")
        else:
            print("  no output file (give --out or cosim.output)", file=sys.stderr)
    if not res.ok:
        print(f"evcosim: co-simulation {res.status} at t = {res.t[-1]:.6g} s: {res.message}"
              + (f" (partial results in {out})" if out else ""), file=sys.stderr)
        return 1
    return 0


def add_commands(sub) -> None:
    """Add ``fmu-export`` and ``cosim`` to the main parser's subcommands."""
    from . import DEFAULT_ATOL, DEFAULT_METHOD, DEFAULT_RTOL, ROLES   # (no numpy at start-up)
    e = sub.add_parser("fmu-export", help="export the powertrain or the car as an FMI 2.0 "
                                          "co-simulation FMU (needs a Python with numpy, numba, "
                                          "scikit-sundae at run time)")
    e.add_argument("role", choices=ROLES)
    e.add_argument("--scenario", default="full-throttle", help="built-in name or TOML file")
    e.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scenario value (repeatable)")
    e.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU file to write")
    e.add_argument("--method", default=DEFAULT_METHOD, help=f"integrator (default {DEFAULT_METHOD})")
    e.add_argument("--rtol", type=float, default=DEFAULT_RTOL, help=f"default {DEFAULT_RTOL:g}")
    e.add_argument("--atol", type=float, default=DEFAULT_ATOL,
                   help=f"multiplier of the per-state absolute tolerances (default {DEFAULT_ATOL:g})")
    e.add_argument("--max-step", type=float, default=0.0, help="largest integrator step [s], 0: none")
    e.add_argument("--quiet", action="store_true")
    e.set_defaults(func=cmd_fmu_export)
    c = sub.add_parser("cosim", help="co-simulate FMUs and native subsystems from a connection file")
    c.add_argument("connections", metavar="CONNECTIONS.toml")
    c.add_argument("--out", help="CSV file (default: cosim.output of the file)")
    c.add_argument("--quiet", action="store_true")
    c.set_defaults(func=cmd_cosim)

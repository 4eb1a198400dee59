"""Command line: ``evcosim run | plot | study | list | show | params | fmu-export | cosim | tyre | car-curves``.

Bad input prints one line naming the key, file and line and what is allowed, and
exits 2; a run that ends on a physical limit or a solver failure writes its
partial results, says why, and exits 1. No tracebacks for either. Output places
are checked before a run; a reader that closes standard output early
(``evcosim run | head -1``) ends the command quietly after its files are written.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .errors import EvcosimError

SUMMARY_ROWS = [
    ("top_speed_kmh", "top speed", "km/h"), ("t_0_50kmh_s", "0-50 km/h", "s"),
    ("t_0_100kmh_s", "0-100 km/h", "s"), ("distance_km", "distance", "km"),
    ("peak_motor_torque_Nm", "peak motor torque", "N m"), ("peak_motor_power_kW", "peak motor power", "kW"),
    ("peak_battery_power_kW", "peak battery power", "kW"), ("peak_armature_current_A", "peak armature current", "A"),
    ("peak_battery_current_A", "peak battery current", "A"),
    ("battery_voltage_min_V", "battery voltage min", "V"), ("battery_voltage_max_V", "battery voltage max", "V"),
    ("soc_initial", "SOC initial", "-"), ("soc_final", "SOC final", "-"),
    ("energy_use_Wh_per_km", "energy use (battery, net)", "Wh/km"),
    ("regenerated_energy_kWh", "regenerated energy", "kWh"),
    ("range_km", "range", "km"),
    ("range_end", "range ended by", ""),
    ("tracking_rms_kmh", "tracking error RMS", "km/h"),
    ("tracking_share_outside_2kmh", "time outside +-2 km/h", "share"),
    # the 3D car's handling figures (results/handling.py), where the run defines them
    ("peak_lateral_acceleration_g", "peak lateral acceleration", "g"),
    ("peak_yaw_rate_deg_per_s", "peak yaw rate", "deg/s"), ("peak_sideslip_deg", "peak sideslip", "deg"),
    ("yaw_rate_gain_per_s", "yaw-rate gain (road wheel)", "1/s"),
    ("yaw_rate_gain_hand_wheel_per_s", "yaw-rate gain (hand wheel)", "1/s"),
    ("yaw_rate_gain_speed_kmh", "  at speed", "km/h"),
    ("understeer_gradient_deg_per_g", "understeer gradient", "deg/g"),
    ("steering_wheel_angle_gradient_deg_per_g", "hand-wheel angle gradient", "deg/g"),
    ("lane_change_final_offset_m", "lane change: final offset", "m"),
    ("fmvss126_peak_yaw_rate_deg_per_s", "FMVSS 126: peak yaw rate", "deg/s"),
    ("fmvss126_yaw_rate_ratio_1s_pct", "FMVSS 126: yaw ratio 1 s", "%"),
    ("fmvss126_yaw_rate_ratio_1_75s_pct", "FMVSS 126: yaw ratio 1.75 s", "%"),
    ("fmvss126_lateral_displacement_m", "FMVSS 126: lateral displ.", "m"),
]


def _fmt(v):
    if v is None:
        return "not reached"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def print_summary(summary: dict, out=None):
    out = out or sys.stdout
    fig = summary.get("figures", {})
    print(f"scenario {summary['scenario']['name']}: {summary['status']}"
          + (f" ({summary['message']})" if summary.get("message") else ""), file=out)
    for key, label, unit in SUMMARY_ROWS:
        if key in fig:
            print(f"  {label:<28} {_fmt(fig[key]):>12} {unit if fig[key] is not None else ''}".rstrip(),
                  file=out)
    for c in fig.get("cycles_driven", []):
        e = c["energy_use_Wh_per_km"]
        print(f"  {c['cycle'] + ('' if c['finished'] else ' (unfinished)'):<28} {c['distance_km']:>8.2f} km "
              f"{'-' if e is None else f'{e:.1f}':>9} Wh/km, SOC {c['soc_end']:.3f} at its end", file=out)
    au = summary.get("energy_audit", {})
    if au:
        print(f"  {'energy audit residual':<28} {au['relative_residual']:>12.2e} of "
              f"{au['throughput_J'] / 3.6e6:.4g} kWh throughput", file=out)
    for w in summary.get("warnings", []):
        print(f"  warning: {w}", file=out)
    if summary.get("layout"):
        print(f"  state layout: {summary['layout']}", file=out)
    s = summary["solver"]
    tm = summary.get("timing_s")
    took = (f"integration {tm['integration'] * 1e3:.1f} ms, compile {tm['compile'] * 1e3:.0f} ms, "
            f"output {tm['output'] * 1e3:.1f} ms" if tm else f"{s['wall_time_s'] * 1e3:.1f} ms")
    print(f"  solver {s['method']}: {s['n_steps']} steps ({s['n_rejected']} rejected), {s['n_rhs']} rhs, "
          f"{s['n_jac']} Jacobians; {took}", file=out)


def default_outdir(model) -> Path:
    """``out/<scenario name>``, and ``-<cycle>`` for a cycle run (the built-in cycle's
    name or the stem of a cycle file), so runs of different cycles keep apart."""
    name = model.config["scenario"]["name"]
    return Path("out") / (f"{name}-{model.cycle.name}" if model.cycle is not None else name)


VEHICLE_WORDS = {"car3d": "the car model"}
"""How the compile notice names a vehicle model (default: "the vehicle model")."""


def cmd_run(args) -> int:
    from .results.writer import check_output_dir, write_result
    from .scenarios.build import build_model, refuse_unused
    from .scenarios.loader import load_scenario
    from .simulate import CompileWatch, run_model, solver_options

    if args.method:
        from .solvers.registry import check_name
        check_name(args.method, key=None, source="--method")
    notify = None if args.quiet else lambda text: print(f"evcosim: {text}", file=sys.stderr, flush=True)
    # building a 3D car solves its static equilibrium with the compiled car model: a cold
    # cache compiles it here, and says so
    sc = load_scenario(args.scenario, args.set, origin="--set")
    with CompileWatch(VEHICLE_WORDS.get(sc.section("scenario").get("vehicle_model"), "the vehicle model"),
                      notify).listener():
        model = build_model(sc)
    options = solver_options(model.config, model.input_spacing)
    method = args.method or model.config["solver"]["method"]
    refuse_unused(model, method)
    outdir = check_output_dir(args.out or default_outdir(model), key="--out" if args.out else None)
    result = run_model(model, method=method, options=options, progress=sys.stderr.isatty() and not args.quiet,
                       notify=notify)
    fmt = args.format or model.config["output"]["format"]
    write_result(result, outdir, fmt)
    files = []
    if args.plot or model.config["output"]["plots"]:
        from .results.figures import write_figures
        files = write_figures(result.t, result.columns, result.units, outdir, result.summary)
    if not args.quiet:   # after the files: a closed standard output loses nothing
        print_summary(result.summary)
        print(f"  results{f' and {len(files)} figures' if files else ''} in {outdir}/")
    if not result.ok:
        print(f"evcosim: {result.message} (partial results written to {outdir}/)", file=sys.stderr)
        return 1
    return 0


def cmd_plot(args) -> int:
    from .results.figures import write_figures
    from .results.writer import check_output_dir, read_result
    t, cols, units, summary = read_result(args.outdir)
    to = check_output_dir(args.to, key="--to") if args.to else args.outdir
    files = write_figures(t, cols, units, to, summary)
    for f in files:
        print(f)
    return 0


def cmd_list(args) -> int:
    from .cycles import BUILT_IN
    from .scenarios.loader import built_in_names, load_scenario
    from .solvers.registry import SOLVERS
    print("scenarios:")
    for n in built_in_names():
        print(f"  {n:<16} {load_scenario(n).raw.get('scenario', {}).get('description', '')}")
    print("solvers:")
    for n, cls in SOLVERS.items():
        print(f"  {n:<16} {'stiff' if getattr(cls, 'stiff', False) else 'non-stiff'}"
              f"{', compiled loop' if getattr(cls, 'compiled', False) else ''}")
    print("cycles: " + ", ".join(BUILT_IN))
    from .vehicle.car3d.data import built_in_cars
    print("cars: " + ", ".join(f"car:{n}" for n in built_in_cars()))
    return 0


def cmd_show(args) -> int:
    from .scenarios.loader import built_in_names, built_in_path
    from .errors import ConfigError
    if args.scenario.startswith("car:"):
        from .vehicle.car3d.data import built_in_car_path
        sys.stdout.write(built_in_car_path(args.scenario).read_text())
        return 0
    if args.scenario not in built_in_names():
        raise ConfigError(f"no built-in scenario {args.scenario!r}", allowed=", ".join(built_in_names()))
    sys.stdout.write(built_in_path(args.scenario).read_text())
    return 0


def cmd_params(args) -> int:
    from .errors import ConfigError
    from .scenarios.build import all_schemas
    schemas = all_schemas()
    names = [s.section for s in schemas]
    if args.section and args.section not in names:
        raise ConfigError(f"no section {args.section!r}", allowed=", ".join(names))
    for s in schemas:
        if args.section and s.section != args.section:
            continue
        print(f"[{s.section}]  {s.doc}")
        for p in s.params:
            d = p.default if not isinstance(p.default, list) or len(p.default) < 8 else "[...]"
            print(f"  {p.key:<26} = {d!r:<14} {p.unit:<8} {p.doc}")
            print(f"  {'':<26}   allowed: {p.allowed()}")
    return 0


def _numbers(text: str) -> tuple:
    """Comma-separated numbers; a word that is not one stays text (refused by the check)."""
    def one(x):
        try:
            return float(x)
        except ValueError:
            return x.strip()
    return tuple(one(x) for x in text.split(","))


def cmd_study(args) -> int:
    from .results.writer import check_output_dir
    from .study import DEFAULT_STEPS, check_settings, format_table, notes, run_study, work_precision_plot
    methods = args.methods.split(",") if args.methods else None
    rtols = _numbers(args.rtols)
    check_settings(methods, rtols, DEFAULT_STEPS, args.repeats, prefix="--")
    out = check_output_dir(args.out or Path("out") / f"study-{Path(args.scenario).stem}",
                           key="--out" if args.out else None)
    rows, ref = run_study(args.scenario, args.set, methods=methods, rtols=rtols, repeats=args.repeats,
                          progress=lambda r: print(f"  {r.method} {r.setting}: {r.status}, {r.wall_ms:.1f} ms, "
                                                   f"error {r.error:.1e}", file=sys.stderr))
    table = format_table(rows) + "\n\n" + notes(ref)
    out.mkdir(parents=True, exist_ok=True)
    (out / "study.md").write_text(table + "\n")
    work_precision_plot(rows, out / "work_precision.png")
    print(table)
    print(f"table and work-precision diagram in {out}/", file=sys.stderr)
    return 0


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="evcosim", description="Forward-facing EV simulation")
    sub = ap.add_subparsers(dest="command")
    r = sub.add_parser("run", help="run a scenario (default: cycle, UDDS)")
    r.add_argument("scenario", nargs="?", default="cycle", help="built-in name or TOML file")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scenario value (repeatable)")
    r.add_argument("--method", help="integrator (overrides solver.method)")
    r.add_argument("--out", help="output folder (default out/<scenario name>, out/<scenario name>-<cycle> "
                                 "for a cycle run)")
    r.add_argument("--format", choices=("parquet", "csv"), help="time-series format")
    r.add_argument("--plot", action="store_true", help="also write the figures")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    r.set_defaults(func=cmd_run)
    p = sub.add_parser("plot", help="write the figures of a run folder")
    p.add_argument("outdir")
    p.add_argument("--to", help="folder for the PNG files (default: the run folder)")
    p.set_defaults(func=cmd_plot)
    st = sub.add_parser("study", help="every integrator against a tight reference: table and work-precision plot")
    st.add_argument("scenario", nargs="?", default="full-throttle")
    st.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    st.add_argument("--methods", help="comma-separated integrators (default: all)")
    st.add_argument("--rtols", default="1e-3,1e-5,1e-7", help="comma-separated relative tolerances")
    st.add_argument("--repeats", type=int, default=3, help="timed runs per setting (the shortest counts; after a warm-up)")
    st.add_argument("--out", help="folder for study.md and work_precision.png")
    st.set_defaults(func=cmd_study)
    sub.add_parser("list", help="built-in scenarios, solvers and cycles").set_defaults(func=cmd_list)
    s = sub.add_parser("show", help="print a built-in scenario file, or car:NAME a built-in car file (to copy and edit)")
    s.add_argument("scenario")
    s.set_defaults(func=cmd_show)
    pa = sub.add_parser("params", help="every parameter with unit, default, meaning and allowed values")
    pa.add_argument("section", nargs="?")
    pa.set_defaults(func=cmd_params)
    from .fmi.cli import add_commands as add_fmi_commands
    add_fmi_commands(sub)
    from .vehicle.tyre.cli import add_commands as add_tyre_commands
    add_tyre_commands(sub)
    from .vehicle.car3d.cli import add_commands as add_car_commands
    add_car_commands(sub)
    return ap


def main(argv=None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    if not getattr(args, "func", None):
        ap.print_help()
        return 2
    try:
        try:
            code = args.func(args)
        except EvcosimError as exc:
            print(f"evcosim: error: {exc}", file=sys.stderr)
            code = exc.exit_code
        except KeyboardInterrupt:
            print("evcosim: interrupted", file=sys.stderr)
            code = 130
        sys.stdout.flush()    # a closed pipe shows here, not at interpreter exit
        return code
    except BrokenPipeError:
        # the reader of standard output has gone (`evcosim run | head -1`); the files are
        # written. Quiet exit as the Python docs advise (signal module, note on SIGPIPE):
        # point stdout at devnull so the final flush at exit cannot raise again.
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (AttributeError, OSError, ValueError):
            pass
        return 1


if __name__ == "__main__":
    sys.exit(main())

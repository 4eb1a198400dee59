"""The car command of the command line: ``evcosim car-curves [CAR]``.

Prints the suspension kinematic curves of a car (a built-in name or a car file):
camber, toe and track change against wheel travel per axle, steer against rack
travel, and the gains at the design position; ``--plot FILE.png`` also draws them.
"""

from __future__ import annotations


def cmd_car_curves(args) -> int:
    from ...errors import ConfigError
    from .curves import format_curves, plot_curves, sweep
    from .data import load_car
    if not args.travel_mm > 0:
        raise ConfigError(f"got {args.travel_mm!r}", key="--travel-mm", allowed="a number > 0")
    if args.points < 3 or args.points % 2 == 0:
        raise ConfigError(f"got {args.points!r}", key="--points", allowed="an odd integer >= 3")
    from ...multibody import MultibodySystem
    from .template import car_model, layout
    car = load_car(args.car)
    print(layout(MultibodySystem(car_model(car))))
    c = sweep(car, travel_m=args.travel_mm * 1e-3, points=args.points, rack_points=args.points)
    print(format_curves(c))
    if args.plot:
        plot_curves(c, args.plot)
        print(f"figure in {args.plot}")
    return 0


def add_commands(sub) -> None:
    """Register ``evcosim car-curves`` in the subparsers ``sub``."""
    p = sub.add_parser("car-curves", help="suspension kinematic curves of a car (camber, toe, steer)")
    p.add_argument("car", nargs="?", default="sedan", help="built-in car name (sedan) or a car .yaml file")
    p.add_argument("--travel-mm", type=float, default=80.0, help="wheel travel swept each way [mm]")
    p.add_argument("--points", type=int, default=17, help="points per sweep (odd)")
    p.add_argument("--plot", metavar="FILE.png", help="also draw the curves")
    p.set_defaults(func=cmd_car_curves)

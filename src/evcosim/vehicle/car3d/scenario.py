"""The 3D car in a scenario: the ``[car]`` section and the builder that the scenario
registry (:data:`evcosim.scenarios.build.VEHICLE_MODELS`) calls for
``vehicle_model = "car3d"``.

The car comes from a car file (``file``: a built-in name or a path), its tyres from
the car file's ``wheels.tyre_set`` unless ``tyre`` names another set or ``.tir``
file; ``tyre_radius_m`` replaces the tyre's unloaded radius (a study variant: the
reference study's powertrain was sized for a 0.437 m wheel). The steering driver
(``[steering]``, :mod:`evcosim.drivers.steering`) is part of every car run; its
default law holds the hand wheel straight.
"""

from __future__ import annotations

import dataclasses
import math

from ...components import powertrain
from ...errors import ConfigError
from ...params import Param, Schema

SCHEMA = Schema("car", [
    Param("file", "sedan", "-", "car file: a built-in car (evcosim show car:sedan) or a path to a YAML file",
          kind="str"),
    Param("tyre", "", "-", "tyre set: a shipped set (evcosim tyre) or a .tir file (empty: the car file's)",
          kind="str"),
    Param("tyre_radius_m", 0.0, "m", "unloaded tyre radius replacing the tyre file's (0: the file's)", lo=0.0),
    Param("driven_axles", "", "-", "driven axles (empty: the car file's)", kind="str",
          choices=("", "front", "rear", "all")),
    Param("mu_left", 1.0, "-", "road friction under the left wheels (relative to the tyre data's surface)",
          lo=0.0, lo_open=True),
    Param("mu_right", 1.0, "-", "road friction under the right wheels", lo=0.0, lo_open=True),
    Param("grade_percent", 0.0, "%", "road grade (positive uphill)", lo=-50.0, hi=50.0),
    Param("road_profile", "flat", "-", "road profile of both tracks", kind="str", choices=("flat", "bump")),
    Param("bump_height_m", 0.05, "m", "bump: height H", lo=0.0, lo_open=True),
    Param("bump_length_m", 1.0, "m", "bump: length L of the cosine bump along x", lo=0.0, lo_open=True),
    Param("bump_x_m", 20.0, "m", "bump: global x where the bump starts"),
    Param("bump_tracks", "both", "-", "bump: under which tracks", kind="str", choices=("both", "left", "right")),
    Param("v0_mps", 0.0, "m/s", "initial forward speed (wheels rolling free)", lo=0.0),
    Param("brake_w_eps_radps", 0.5, "rad/s", "regularisation speed of the wheel brakes' sign", lo=0.0, lo_open=True),
    Param("g_mps2", 9.81, "m/s^2", "gravitational acceleration", lo=0.0, lo_open=True),
], doc="3D multibody car (vehicle_model = 'car3d')")

BUMP_TRACKS = {"both": (True, True), "left": (True, False), "right": (False, True)}


def car_build(cfg: dict, announce=None):
    """The :class:`~evcosim.vehicle.car3d.subsystem.CarBuild` of a resolved scenario."""
    from ..tyre import load_tyre
    from .data import load_car
    from .subsystem import build
    c = cfg["car"]
    car = _keyed(load_car, c["file"], "car.file")
    tyre = _keyed(load_tyre, c["tyre"] or car["wheels"]["tyre_set"], "car.tyre" if c["tyre"] else None)
    if c["tyre_radius_m"]:
        tyre = dataclasses.replace(tyre, values={**tyre.values, "UNLOADED_RADIUS": c["tyre_radius_m"]})
    if c["road_profile"] == "bump":
        bump = ("bump", c["bump_height_m"], c["bump_length_m"], c["bump_x_m"])
        profiles = tuple(bump if on else ("flat",) for on in BUMP_TRACKS[c["bump_tracks"]])
    else:
        profiles = (("flat",), ("flat",))
    ig = cfg["transmission"]["ratio"]
    if announce:
        announce()
    return build(car, tyre=tyre, driveline_inertia=powertrain.rotor_inertia(cfg) * ig ** 2,
                 driven=c["driven_axles"] or None, mu=(c["mu_left"], c["mu_right"]), profiles=profiles,
                 grade=math.atan(c["grade_percent"] / 100.0), g=c["g_mps2"], v0=c["v0_mps"],
                 brake_w_eps=c["brake_w_eps_radps"])


def _keyed(load, spec, key):
    """``load(spec)``, a refusal of the name itself placed at the scenario's ``key``
    (a problem inside the file keeps that file's own place)."""
    try:
        return load(spec)
    except ConfigError as e:
        if key and not e.source:
            raise ConfigError(e.detail, key=key, allowed=e.allowed) from None
        raise


def vehicle_car3d(cfg, sc=None):
    """Builder of the scenario registry: (car, connections, wheel radius [m],
    equivalent translational mass [kg], other subsystems (the steering driver))."""
    from ...drivers import steering
    from . import kernel as K
    cb = car_build(cfg)
    # the multibody workspace inside the parameter vector is scratch (its content
    # depends on the evaluations made while building): not part of the car's identity
    sub = dataclasses.replace(cb.subsystem, meta={**cb.subsystem.meta,
                                                  "scratch_params": (int(cb.subsystem.params[K.OFF_WS]),
                                                                     cb.subsystem.params.size)})
    locate = sc.locate if sc is not None else None
    st = steering.build(cfg["steering"], source=sc.source if sc is not None else None, locate=locate)
    conns = [("vehicle.omega_axle", "powertrain.omega_axle"), ("powertrain.T_axle", "vehicle.T_axle"),
             ("powertrain.T_brake_front", "vehicle.T_brake_front"),
             ("powertrain.T_brake_rear", "vehicle.T_brake_rear")]
    conns += [(f"steering.{s}", f"vehicle.{s}") for s in ("steer_hw", "steer_hw_rate", "steer_hw_acc")]
    if steering.needs_car_pose(cfg["steering"]):
        conns += [(f"vehicle.{s}", f"steering.{s}") for s in ("x", "y", "yaw", "V")]
    r = cb.tyre.unloaded_radius_m
    mass = sum(b.mass for b in cb.system.model.bodies)
    spin = sum(b.inertia[1][1] for b in cb.system.model.bodies if b.name.startswith("wheel_"))
    m_eq = mass + (spin + powertrain.rotor_inertia(cfg) * cfg["transmission"]["ratio"] ** 2) / r ** 2
    sub.meta["road_load"] = road_load(cfg, cb, mass)
    return sub, conns, r, m_eq, [st]


def road_load(cfg, cb, mass: float) -> dict:
    """The car's road load in the keys of the longitudinal model's section (what the
    speed-tracking driver's feed-forward reads): the car file's aero, the tyre's
    rolling resistance My = R0 Fz (QSY1 + QSY3 |vx| / LONGVL) as f0 = QSY1 and
    fv = QSY3 / LONGVL (exponent 1), the scenario's grade and gravity."""
    from .data import load_car
    a = load_car(cfg["car"]["file"])["aero"]
    td = cb.tyre
    return dict(mass_kg=float(mass), g_mps2=cfg["car"]["g_mps2"], grade_percent=cfg["car"]["grade_percent"],
                f0=td.value("QSY1"), fv=td.value("QSY3") / td.value("LONGVL"), fv_exponent=1.0,
                air_density_kgm3=a["air_density_kgm3"], Cx=a["drag_coefficient"], frontal_area_m2=a["frontal_area_m2"])

"""Car data files: reading and validating the YAML description of a 3D car.

A car file holds the chassis, the two suspensions (each names its template, which
fixes the hardpoints and bodies it needs), steering, wheels and tyres, brakes, aero,
driveline and anti-roll bars. Every key carries its unit in its name (``mass_kg``,
``stiffness_N_per_m``, ``hardpoints_m``); the schema below is the full list.
Built-in cars live in ``evcosim/vehicle/cars/`` (``car:sedan``).

Every problem is one :class:`~evcosim.errors.ConfigError` naming the file, the line
and the dotted key and what is allowed: an unknown or missing key, a wrong type, a
negative mass, stiffness or length, an inertia that is not positive semi-definite or
breaks the triangle inequality. Keys the template does not use yet (brakes, aero,
driveline) are validated all the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import ConfigError

CARS = Path(__file__).resolve().parent.parent / "cars"
PREFIX = "car:"


def built_in_cars() -> tuple[str, ...]:
    """Names of the shipped car files (``sedan``, ...)."""
    return tuple(sorted(p.stem for p in CARS.glob("*.yaml")))


def built_in_car_path(name: str) -> Path:
    """The shipped file of car ``name`` (with or without the ``car:`` prefix)."""
    name = name[len(PREFIX):] if name.startswith(PREFIX) else name
    if name not in built_in_cars():
        raise ConfigError(f"no built-in car {name!r}", key="car", allowed=", ".join(built_in_cars()))
    return CARS / f"{name}.yaml"


# --- value checks: each returns the clean value or raises ValueError(allowed) -----------
def _number(v, lo=None, positive=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise ValueError("a finite number" + (" > 0" if positive else f" >= {lo:g}" if lo is not None else ""))
    if positive and not v > 0:
        raise ValueError("a number > 0")
    if lo is not None and v < lo:
        raise ValueError(f"a number >= {lo:g}")
    return float(v)


def num(v):
    return _number(v)


def nonneg(v):
    return _number(v, lo=0.0)


def positive(v):
    return _number(v, positive=True)


def vec3(v):
    if (not isinstance(v, list) or len(v) != 3
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x) for x in v)):
        raise ValueError("a list of 3 finite numbers [m]")
    return [float(x) for x in v]


def direction(v):
    a = vec3(v)
    if np.linalg.norm(a) == 0.0:
        raise ValueError("a non-zero direction [x, y, z]")
    return a


def inertia(v):
    """[Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] [kg m^2], positive
    semi-definite, principal moments obeying the triangle inequality."""
    allowed = "[Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] in kg m^2"
    if (not isinstance(v, list) or len(v) not in (3, 6)
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x) for x in v)):
        raise ValueError(allowed)
    ixx, iyy, izz, ixy, ixz, iyz = (list(map(float, v)) + [0.0, 0.0, 0.0])[:6]
    J = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    ev = np.linalg.eigvalsh(J)
    if ev[0] < -1e-12 * max(1.0, ev[-1]):
        raise ValueError(f"{allowed}, positive semi-definite (principal moments {ev.round(6).tolist()})")
    if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
        raise ValueError(f"principal moments with I1 + I2 >= I3 (the triangle inequality of a rigid body; "
                         f"got {ev.round(6).tolist()})")
    return [float(x) for x in v]


def boolean(v):
    if not isinstance(v, bool):
        raise ValueError("true or false")
    return v


def text(v):
    if not isinstance(v, str) or not v:
        raise ValueError("a non-empty string")
    return v


def choice(*names):
    def check(v):
        if not isinstance(v, str) or v not in names:
            raise ValueError(", ".join(names))
        return v
    check.choices = names
    return check


BODY = {"mass_kg": nonneg, "inertia_kgm2": inertia}
SPRING = {"stiffness_N_per_m": nonneg, "free_length_m": positive, "preload_N": num}
DAMPER = {"damping_Ns_per_m": nonneg}
STOPS = {"enabled": boolean, "bump_clearance_m": nonneg, "rebound_clearance_m": nonneg,
         "stiffness_N_per_m": nonneg}


def suspension_schema(template) -> dict:
    """The keys of a suspension section for ``template`` (a class of
    :data:`evcosim.vehicle.car3d.template.SUSPENSIONS`)."""
    s = {"template": None,     # checked first, by the caller
         "location_m": vec3, "steered": boolean,
         "hardpoints_m": {h: vec3 for h in template.hardpoints},
         "bodies": {b: dict(BODY) for b in template.bodies},
         "axle_inertia_kgm2": nonneg, "spring": SPRING, "damper": DAMPER, "stops": STOPS}
    if template.axes:
        s["axes"] = {a: direction for a in template.axes}
    return s


SCHEMA = {
    "car": {"name": text, "description": text},
    "chassis": {"mass_kg": positive, "com_m": vec3, "inertia_kgm2": inertia},
    "front_suspension": "suspension",
    "rear_suspension": "suspension",
    "steering": {"type": choice("rack_pinion"), "location_m": vec3, "rack_mass_kg": nonneg,
                 "rack_inertia_kgm2": inertia, "rack_gain_m_per_rad": positive,
                 "max_rack_travel_m": positive, "overall_steering_ratio": positive},
    "wheels": {"rim_mass_kg": nonneg, "rim_inertia_kgm2": inertia, "rim_radius_m": positive,
               "rim_width_m": positive, "tyre_set": text, "tyre_mass_kg": nonneg,
               "tyre_inertia_kgm2": inertia},
    "brakes": {"front_max_torque_per_wheel_Nm": nonneg, "rear_max_torque_per_wheel_Nm": nonneg},
    "aero": {"drag_coefficient": nonneg, "frontal_area_m2": nonneg, "air_density_kgm3": nonneg,
             "centre_of_pressure_m": vec3},
    "driveline": {"driven_axles": choice("front", "rear", "all"), "differential": choice("open"),
                  "driveshaft_inertia_kgm2": nonneg, "differential_box_inertia_kgm2": nonneg},
    "anti_roll_bars": {"front_enabled": boolean, "rear_enabled": boolean,
                       "torsional_stiffness_Nm_per_rad": nonneg, "torsional_damping_Nms_per_rad": nonneg},
}


@dataclass(frozen=True)
class CarData:
    """A validated car file: ``data`` the nested mapping of plain values (units in the
    key names), ``source`` where it came from (for messages)."""

    data: dict
    source: str

    @property
    def name(self) -> str:
        return self.data["car"]["name"]

    def __getitem__(self, key):
        return self.data[key]


def _line(mapping, key=None):
    kl = getattr(mapping, "key_lines", {}) or {}
    return kl.get(key) if key in kl else getattr(mapping, "line", None)


def _validate(d, schema, path, source, header=None) -> dict:
    """``d`` checked against ``schema``; ``header`` is the line of the key that opens
    the section (missing keys are reported there)."""
    from .template import SUSPENSIONS
    if not isinstance(d, dict):
        raise ConfigError(f"expected a section (a mapping of keys), got {d!r}", key=path or None,
                          source=source, allowed="a mapping")
    where = f"{path}." if path else ""
    if schema == "suspension":
        t = d.get("template")
        if not isinstance(t, str) or t not in SUSPENSIONS:
            raise ConfigError(f"{'missing key' if t is None else f'unknown suspension template {t!r}'}",
                              key=f"{where}template", source=source,
                              line=_line(d, "template"), allowed=", ".join(SUSPENSIONS))
        schema = suspension_schema(SUSPENSIONS[t])
    unknown = [k for k in d if k not in schema]
    if unknown:
        k = unknown[0]
        raise ConfigError("unknown key", key=f"{where}{k}", source=source, line=_line(d, k),
                          allowed=", ".join(schema))
    out = {}
    for k, spec in schema.items():
        key = f"{where}{k}"
        if k not in d:
            raise ConfigError("missing key", key=key, source=source, line=header or _line(d),
                              allowed=", ".join(schema))
        if spec is None:
            out[k] = d[k]
        elif isinstance(spec, (dict, str)):
            if not isinstance(d[k], dict):
                raise ConfigError(f"expected a section (a mapping of keys), got {d[k]!r}", key=key,
                                  source=source, line=_line(d, k), allowed="a mapping")
            out[k] = _validate(d[k], spec, key, source, _line(d, k))
        else:
            try:
                out[k] = spec(d[k])
            except ValueError as e:
                raise ConfigError(f"got {d[k]!r}", key=key, source=source, line=_line(d, k),
                                  allowed=str(e)) from None
    return out


def car_from_text(text_: str, source: str) -> CarData:
    """Parse and validate the YAML ``text_`` of a car file named ``source``."""
    import yaml
    from ...multibody.model import _yaml_error, _yaml_loader
    try:
        d = yaml.load(text_, Loader=_yaml_loader())
    except yaml.YAMLError as e:
        what, line = _yaml_error(e)
        raise ConfigError(f"not valid YAML: {what}", source=source, line=line) from None
    return CarData(_validate(d, SCHEMA, "", source), source)


def load_car(spec: str | Path) -> CarData:
    """A car from a file path or a built-in name (``sedan`` or ``car:sedan``)."""
    from ...textfile import read_text
    s = str(spec)
    if s.startswith(PREFIX) or (not Path(s).suffix and s in built_in_cars()):
        path = built_in_car_path(s)
        return car_from_text(read_text(path, source=f"car:{path.stem}"), f"car:{path.stem}")
    path = Path(s)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise ConfigError(f"no built-in car {s!r} and not a .yaml file", key="car",
                          allowed="a built-in car (" + ", ".join(built_in_cars()) + ") or a .yaml file")
    return car_from_text(read_text(path), str(path))

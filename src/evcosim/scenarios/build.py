"""From a scenario to an assembled model: resolve every section, build the subsystems
from registries (no if/else over names), wire them.

Vehicle models and drivers are registered in ``VEHICLE_MODELS`` and ``DRIVERS``;
each entry builds its subsystem from resolved sections and declares the
connections it needs. The powertrain is common to all.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..components import powertrain
from ..coupling.tight import Assembly
from ..cycles import Cycle, load_sequence
from ..drivers import cycle_tracker, pedal_schedule, steering
from ..errors import ConfigError
from ..limits import check_table
from ..params import Param, Schema
from ..vehicle import bench, longitudinal
from ..vehicle.car3d import scenario as car_scenario
from .component_runs import COMPONENT_RUNS
from .loader import COUPLING, OUTPUT, SCENARIO, SOLVER, Scenario, load_scenario


@dataclass
class Model:
    """Everything a run needs: the wired subsystems and the resolved settings."""

    scenario: Scenario
    config: dict                     # section -> resolved dict (SI values)
    assembly: Assembly
    t_end: float
    t_eval: np.ndarray
    event_actions: dict              # "sub.event" -> "stop" | "error"
    cycle: Cycle | None = None
    roles: dict = field(default_factory=dict)   # role -> subsystem name ("vehicle", "driver", ...)
    input_knots: np.ndarray = field(default_factory=lambda: np.zeros(1))  # driver's table times [s]
    figures: object = None           # a component run's figures(t, columns) -> dict

    @property
    def input_spacing(self) -> float:
        """Shortest interval of the driver's time table [s] (inf for a single row)."""
        return float(np.min(np.diff(self.input_knots))) if self.input_knots.size > 1 else float("inf")


def _vehicle_longitudinal(cfg, sc=None):
    ig = cfg["transmission"]["ratio"]
    sub = longitudinal.build(cfg["vehicle"], driveline_inertia=powertrain.rotor_inertia(cfg) * ig ** 2,
                             driven_axle=cfg["powertrain"]["driven_axle"])
    conns = [("vehicle.omega_axle", "powertrain.omega_axle"), ("powertrain.T_axle", "vehicle.T_axle"),
             ("powertrain.T_brake_front", "vehicle.T_brake_front"),
             ("powertrain.T_brake_rear", "vehicle.T_brake_rear")]
    return sub, conns, cfg["vehicle"]["wheel_radius_m"], sub.meta["m_translational_kg"] + \
        sub.meta["J_driven_axle_kgm2"] / cfg["vehicle"]["wheel_radius_m"] ** 2, []


def _front_driven_only(cfg, sc, what: str):
    if cfg["powertrain"]["driven_axle"] != "front":
        _refuse(sc, "powertrain.driven_axle", f"is not read by {what}",
                "'front' (the default), or vehicle_model = 'longitudinal'")


def _vehicle_bench(cfg, sc=None):
    _front_driven_only(cfg, sc, "the bench (the powertrain drives a lumped load)")
    sub = bench.build(cfg["bench"], motor_inertia=powertrain.rotor_inertia(cfg), ratio=cfg["transmission"]["ratio"],
                      efficiency=cfg["transmission"]["efficiency"])
    conns = [("bench.omega_axle", "powertrain.omega_axle"), ("powertrain.T_axle", "bench.T_axle")]
    return sub, conns, cfg["bench"]["wheel_radius_m"], cfg["bench"]["mass_kg"], []


def _vehicle_car3d(cfg, sc=None):
    _front_driven_only(cfg, sc, "the 3D car (its car file says which wheels are driven)")
    return car_scenario.vehicle_car3d(cfg, sc)


VEHICLE_MODELS = {
    "longitudinal": ((longitudinal.SCHEMA,), _vehicle_longitudinal),
    "bench": ((bench.SCHEMA,), _vehicle_bench),
    "car3d": ((car_scenario.SCHEMA, steering.SCHEMA), _vehicle_car3d),
}
"""Vehicle models: name -> (the schemas of the sections it reads, builder(cfg, scenario)
-> (subsystem, connections, wheel radius [m], equivalent mass [kg], other subsystems))."""


def _read_pedals(cfg, sc):
    if cfg["scenario"]["t_end_s"] <= 0.0:
        _refuse(sc, "scenario.t_end_s", "a pedal schedule has no length of its own; t_end_s must be > 0",
                "(0, inf) s with driver = 'pedals'")
    return pedal_schedule.schedule_rows(cfg["pedals"])


def _driver_pedals(rows, cfg, sc, vsub, m_eq):
    sub = pedal_schedule.build(rows)
    return sub, [("driver.gas", "powertrain.gas"), ("driver.brake", "powertrain.brake")], None, rows[:, 0]


def _road_load(cfg, vsub):
    """The road-load parameters the speed-tracking driver's feed-forward uses: the
    longitudinal model's section, the bench's, or what the vehicle subsystem states
    (``meta["road_load"]``, same keys)."""
    return vsub.meta.get("road_load") or cfg.get("vehicle") or cfg["bench"]


def _read_cycle(cfg, sc):
    d = cfg["driver"]
    src, line = sc.locate("driver.cycle")
    t_end = cfg["scenario"]["t_end_s"]   # the run reads the cycle up to its end and the preview
    return load_sequence(d["cycle"], d["repeat"], origin=f"{src}:{line}" if line else src,
                         span=t_end + d["preview_s"] if t_end > 0 else None)


def _tracker(d, knots, speeds, cfg, vsub, m_eq):
    """The speed-tracking driver with gains ``d`` on the target (knots [s], speeds [m/s])."""
    sub = cycle_tracker.build(d, knots, speeds, m_eq=m_eq, vehicle=_road_load(cfg, vsub))
    return sub, [("driver.gas", "powertrain.gas"), ("driver.brake", "powertrain.brake"),
                 (f"{vsub.name}.V", "driver.V")]


def _driver_cycle(cyc, cfg, sc, vsub, m_eq):
    knots = cyc.t - cyc.t[0]
    return *_tracker(cfg["driver"], knots, cyc.v, cfg, vsub, m_eq), cyc, knots


def _read_speed(cfg, sc):
    """The target of the ``[speed]`` section as (knots [s], speeds [m/s]): v0 until
    ramp_start_s, then rising (or falling) at accel_mps2 to v_end_mps and held."""
    d = cfg["speed"]
    t_end = cfg["scenario"]["t_end_s"]
    if t_end <= 0.0:
        _refuse(sc, "scenario.t_end_s", "a speed target has no length of its own",
                "(0, inf) s with driver = 'speed'")
    v0, v1, a, t1 = d["v_mps"], d["v_end_mps"], d["accel_mps2"], d["ramp_start_s"]
    if a == 0.0:
        for k in ("v_end_mps", "ramp_start_s"):
            if d[k] != SPEED_SCHEMA.by_key[k].default:
                _refuse(sc, f"speed.{k}", "is not read when accel_mps2 = 0 (the target is held at v_mps)",
                        "the default, or a non-zero accel_mps2")
    if a == 0.0 or v1 == v0:
        knots = np.array([0.0, t_end + d["preview_s"] + 1.0])
        speeds = np.array([v0, v0])
    else:
        if (v1 - v0) * a < 0.0:
            _refuse(sc, "speed.accel_mps2", f"{a:g} m/s^2 moves away from v_end_mps = {v1:g} m/s "
                    f"(v_mps = {v0:g} m/s)", "an acceleration of the sign of v_end_mps - v_mps, or 0")
        t2 = t1 + (v1 - v0) / a
        # the ramp tabulated every second, as a cycle: the driver's monotone cubic
        # through the points is then the ramp, its corners rounded within a second
        ramp = np.linspace(t1, t2, int(np.ceil(t2 - t1)) + 1)
        knots = np.r_[0.0, ramp, max(t2, t_end) + d["preview_s"] + 1.0]
        speeds = np.r_[v0, v0 + a * (ramp - t1), v1]
        keep = np.r_[True, np.diff(knots) > 0.0]      # no hold before the ramp when it starts at 0
        knots, speeds = knots[keep], speeds[keep]
    return knots, speeds


def _driver_speed(target, cfg, sc, vsub, m_eq):
    """The speed-tracking driver on the target of :func:`_read_speed`."""
    knots, speeds = target
    return *_tracker(cfg["speed"], knots, speeds, cfg, vsub, m_eq), None, knots


#: the speed-tracking driver on a constant or ramping target: the cycle driver's gains
SPEED_SCHEMA = Schema("speed", [
    Param("v_mps", 80.0 / 3.6, "m/s", "target speed at the start (set car.v0_mps to start at it)", lo=0.0),
    Param("accel_mps2", 0.0, "m/s^2", "rate of the target's ramp (0: held at v_mps)"),
    Param("ramp_start_s", 0.0, "s", "start of the ramp", lo=0.0),
    Param("v_end_mps", 0.0, "m/s", "target speed at the end of the ramp, held after it", lo=0.0),
    *(p for p in cycle_tracker.SCHEMA.params if p.key not in ("cycle", "repeat")),
], doc="speed-tracking PI driver on a constant or ramping target speed")

DRIVERS = {
    "pedals": (pedal_schedule.SCHEMA, _read_pedals, _driver_pedals),
    "cycle": (cycle_tracker.SCHEMA, _read_cycle, _driver_cycle),
    "speed": (SPEED_SCHEMA, _read_speed, _driver_speed),
}
"""Drivers: name -> (schema, read(cfg, scenario) -> the driver's input table, checked,
build(table, cfg, scenario, vehicle subsystem, equivalent mass [kg]) -> (subsystem,
connections, cycle or None, the table's times [s])). The table is read before any
model is built: a bad row is then refused before anything is compiled. A reader of
a driver without a length of its own (no cycle) refuses scenario.t_end_s = 0."""

COMMON = {s.section: s for s in (SCENARIO, SOLVER, COUPLING, OUTPUT, *powertrain.SCHEMAS)}

#: sections used only with one value of a [scenario] key: section -> (key, value)
USED_WITH = {"coupling": ("coupling", "weak")}

def all_schemas() -> list:
    """Every section's schema, common ones first (``evcosim params``, the manual's reference)."""
    return list(COMMON.values()) + [s for d in powertrain.MOTORS.values() for s in d.schemas] + \
        [s for v in VEHICLE_MODELS.values() for s in v[0]] + [d[0] for d in DRIVERS.values()] + \
        [s for r in COMPONENT_RUNS.values() for s in r.schemas if s.section not in COMMON]


def schemas_for(vehicle_model: str, driver: str, coupling: str = "weak", motor: str = "dc") -> dict:
    """Section name -> schema for one choice of vehicle model, driver, coupling and motor."""
    top = dict(vehicle_model=vehicle_model, driver=driver, coupling=coupling)
    out = {n: s for n, s in COMMON.items() if n not in USED_WITH or top[USED_WITH[n][0]] == USED_WITH[n][1]}
    for s in powertrain.MOTORS[motor].schemas:
        out[s.section] = s
    for vs in VEHICLE_MODELS[vehicle_model][0]:
        out[vs.section] = vs
    ds = DRIVERS[driver][0]
    out[ds.section] = ds
    return out


def _locate_section(sc: Scenario, section: str) -> tuple[str, int | None, str]:
    """(source, line, key) where ``section`` was given: its header in the file, or
    the first override that sets a key of it."""
    if section in sc.lines:
        return sc.source, sc.lines[section], section
    for k in sorted(sc.override_keys):
        if k.split(".", 1)[0] == section:
            return (*sc.override_keys[k], k)
    src, line = sc.locate(section)
    return src, line, section


def resolve(sc: Scenario) -> dict:
    """Every section of the scenario validated and completed with defaults; a
    section the run does not use is refused (its settings would be ignored)."""
    top = SCENARIO.resolve(sc.section("scenario"), locate=sc.locate)
    motor = powertrain.SCHEMA.resolve(sc.section("powertrain"), locate=sc.locate)["motor"]
    if top["component"]:
        for k in ("vehicle_model", "driver", "coupling"):
            if k in sc.raw.get("scenario", {}):
                _refuse(sc, f"scenario.{k}", f"is not read by a run of one component (component = "
                        f"{top['component']!r})", "no vehicle_model, driver or coupling with a component")
        run = COMPONENT_RUNS[top["component"]]
        schemas = {s.section: s for s in (SCENARIO, SOLVER, OUTPUT, *run.schemas)}
        if run.powertrain:
            schemas.update({s.section: s for s in (*powertrain.SCHEMAS, *powertrain.MOTORS[motor].schemas)})
    else:
        schemas = schemas_for(top["vehicle_model"], top["driver"], top["coupling"], motor)
    for section in sc.raw:
        if section not in schemas:
            src, line, key = _locate_section(sc, section)
            choice = ", ".join(f"{k} = {top[k]!r}" for k in (("component",) if top["component"] else
                                                               ("vehicle_model", "driver", "coupling")))
            if "powertrain" in schemas:
                choice += f", powertrain.motor = {motor!r}"
            raise ConfigError(f"section [{section}] is not used by {choice}; its settings would be ignored",
                              key=key, source=src, line=line, allowed=", ".join(schemas))
    cfg = {name: schema.resolve(sc.section(name), locate=sc.locate) for name, schema in schemas.items()}
    cfg["scenario"] = top
    return cfg


#: keys a run uses only with some settings: key -> (used(cfg, fixed_step), who uses it);
#: ``fixed_step`` says whether an integrator of the run takes a fixed step
_ADAPTIVE = (lambda cfg, fixed: cfg["coupling"]["adaptive"] != "off",
             "only the adaptive macro step (coupling.adaptive) uses it")
USED_IF = {
    "solver.h_s": (lambda cfg, fixed: fixed, "only fixed-step integrators (rk4) take it"),
    **{f"coupling.{k}": _ADAPTIVE for k in ("rtol", "H_min_s", "H_max_s")},
}


def refuse_unused(model: "Model", method: str | None = None) -> None:
    """Refuse a key set to other than its default that a run of ``model`` with the
    integrator ``method`` (None: solver.method) would ignore (``USED_IF``)."""
    from ..solvers.registry import SOLVERS
    sc, cfg = model.scenario, model.config
    method = method or cfg["solver"]["method"]
    c = cfg.get("coupling")
    methods = [c["powertrain_method"] or method, c["vehicle_method"] or method] if c else [method]
    fixed = any(getattr(SOLVERS.get(m), "fixed", False) for m in methods)
    for key, (used, who) in USED_IF.items():
        section, k = key.split(".", 1)
        if section not in cfg or k not in sc.raw.get(section, {}):
            continue
        if cfg[section][k] != COMMON[section].by_key[k].default and not used(cfg, fixed):
            _refuse(sc, key, f"{cfg[section][k]!r} would be ignored: {who} (this run: "
                    f"{', '.join(sorted(set(methods)))}"
                    f"{', coupling.adaptive = ' + repr(cfg['coupling']['adaptive']) if 'coupling' in cfg else ''})",
                    f"the default {COMMON[section].by_key[k].default!r}, or a run that uses it")


def _refuse(sc: Scenario, key: str, message: str, allowed: str):
    src, line = sc.locate(key)
    raise ConfigError(message, key=key, source=src, line=line, allowed=allowed)


def check_span(sc: Scenario, cfg: dict, t_end: float, asm: Assembly, from_cycle: bool) -> None:
    """Settings that only make sense within the run's length, and the size of the
    output table, checked before anything is allocated."""
    top = cfg["scenario"]
    if top["output_step_s"] > t_end:   # steps longer than the run would be cut silently
        _refuse(sc, "scenario.output_step_s", f"{top['output_step_s']:g} s is longer than the run ({t_end:g} s)",
                f"(0, {t_end:g}] s")
    for key in ("h_s", "first_step_s"):
        h = cfg["solver"][key]
        if h > t_end:
            _refuse(sc, f"solver.{key}", f"{h:g} s is longer than the run ({t_end:g} s)",
                    f"(0, {t_end:g}] s, or 0 for the method's choice")
    c = cfg.get("coupling")
    if c is not None:
        if c["macro_step_s"] > t_end:
            _refuse(sc, "coupling.macro_step_s", f"{c['macro_step_s']:g} s is longer than the run ({t_end:g} s)",
                    f"(0, {t_end:g}] s")
        if c["H_max_s"] and c["H_min_s"] > c["H_max_s"]:
            _refuse(sc, "coupling.H_min_s", f"{c['H_min_s']:g} s is larger than H_max_s = {c['H_max_s']:g} s",
                    f"(0, {c['H_max_s']:g}] s")
    rows = t_end / top["output_step_s"] + 2
    key = "driver.cycle" if from_cycle else "scenario.t_end_s"
    src, line = sc.locate(key)
    # the output table: states, their rates and the outputs at every output time
    span = f"the cycle's {t_end:g} s" if from_cycle else f"{t_end:g} s"
    check_table(f"the output table ({span} every {top['output_step_s']:g} s)", rows,
                2 * asm.n_x + asm.n_v + 1, key=key, source=src, line=line,
                remedy="shorten the run (scenario.t_end_s) or coarsen scenario.output_step_s")


def build_model(sc: Scenario | str, overrides: list[str] | str | None = None, *,
                origin: str | tuple = "override") -> Model:
    """Resolve the scenario and wire its subsystems into an :class:`Assembly`.

    ``origin`` names the overrides in messages (see :func:`load_scenario`). A check
    that fails while the subsystems are built (a value against another, a table's
    row) is placed where its key was set: the file and line, or the override."""
    if isinstance(sc, Scenario):
        from .loader import apply_override, override_list
        for o in override_list(overrides):
            apply_override(sc, o, origin)
    else:
        sc = load_scenario(sc, overrides, origin=origin)
    try:
        return _build(sc)
    except ConfigError as exc:
        if exc.key and not exc.source:
            raise exc.located(*sc.locate(exc.key, row=exc.row)) from None
        raise


def _build(sc: Scenario) -> Model:
    cfg = resolve(sc)
    top = cfg["scenario"]
    if top["component"]:
        return _build_component(sc, cfg)
    _, read_input, build_driver = DRIVERS[top["driver"]]
    table = read_input(cfg, sc)
    powertrain.read_inputs(cfg)
    vsub, vconns, r_wheel, m_eq, extra = VEHICLE_MODELS[top["vehicle_model"]][1](cfg, sc)
    pt = powertrain.build(cfg, wheel_radius=r_wheel)
    dsub, dconns, cyc, knots = build_driver(table, cfg, sc, vsub, m_eq)
    asm = Assembly([vsub, pt, dsub, *extra], vconns + dconns)
    t_end = top["t_end_s"] or cyc.duration   # only a cycle has a length of its own (the readers check)
    check_span(sc, cfg, t_end, asm, from_cycle=top["t_end_s"] == 0.0)
    t_eval = _output_times(t_end, top["output_step_s"])
    roles = dict(vehicle=vsub.name, powertrain=pt.name, driver=dsub.name, **{s.name: s.name for s in extra})
    return Model(scenario=sc, config=cfg, assembly=asm, t_end=t_end, t_eval=t_eval,
                 event_actions=_event_actions(asm), cycle=cyc, roles=roles, input_knots=np.asarray(knots, float))


def _event_actions(asm: Assembly) -> dict:
    """"sub.event" -> "stop" | "error" of the members' stop events."""
    return {f"{s.name}.{ev}": act for s in asm.subsystems for ev, act in s.meta.get("event_actions", {}).items()}


def _output_times(t_end: float, step: float) -> np.ndarray:
    """The output times: every ``step`` from 0, and ``t_end``."""
    n = int(round(t_end / step))
    return np.linspace(0.0, t_end, n + 1) if abs(n * step - t_end) < 1e-9 * t_end \
        else np.append(np.arange(0.0, t_end, step), t_end)


def _build_component(sc: Scenario, cfg: dict) -> Model:
    """A run of one component (``scenario.component``) against its input history."""
    top = cfg["scenario"]
    asm, roles, knots, figures = COMPONENT_RUNS[top["component"]].build(cfg, sc)
    t_end = top["t_end_s"] or float(knots[-1])
    if t_end <= 0.0:
        _refuse(sc, "scenario.t_end_s", "the input history has no length", "(0, inf) s")
    check_span(sc, cfg, t_end, asm, from_cycle=False)
    t_eval = _output_times(t_end, top["output_step_s"])
    return Model(scenario=sc, config=cfg, assembly=asm, t_end=t_end, t_eval=t_eval,
                 event_actions=_event_actions(asm), roles=roles, input_knots=np.asarray(knots, float),
                 figures=figures)

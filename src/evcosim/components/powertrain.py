"""The electric powertrain: a layout of component subsystems, composed into one.

Layout of the separately excited DC machine (front-wheel drive, no clutch, no
gearbox)::

    battery --E0,R0--> bus <--channels, P_loss-- chopper <--commands-- controller
       ^                |                          ^                   ^   ^
       +---- I_batt ----+---- Ua, Uf --> motor ----+ Ia, If      Ui, If |   | gas, brake
                                          | Tm  ^ wm                     |   |
                                          v     |                        |   |
                          axle <-- T_axle -- gear <-- omega_axle ---------+---+

Each box is a :class:`~evcosim.subsystem.Subsystem` of its own module, with its
equations there: :mod:`.battery`, :mod:`.chopper`, :mod:`.dc_motor`,
:mod:`.transmission` (the gear and open differential), :mod:`.controllers` (pedal,
field-weakening and brake-blending laws) and :mod:`.bus` (the DC bus node, solved
in closed form). The tight-coupling generator composes them
(:meth:`~evcosim.coupling.tight.Assembly.as_subsystem`) into the one subsystem
``powertrain`` that vehicles, drivers, the weak master and the FMU export see:

States  ``[U0, SOC, E_chem, E_batt_ohmic, E_batt_rc, E_conv, Ia, If, E_arm_cu,
E_field_cu, E_trans, E_axle_out, E_term_out, E_term_in]`` (V, -, A, A, the rest J)
Inputs  ``[gas, brake, omega_axle]`` (pedals in [0, 1]; driven-axle speed rad/s)
Outputs the axle drive torque and friction brake torques for the vehicle, and every
electrical quantity people plot (see ``OUTPUTS``).

The motor shaft speed is not a state: it comes from the vehicle's wheel speeds and
the rotor inertia is lumped into the vehicle's driveline. The energy audit books
each component's terms (their modules list them); magnetic and capacitor energies
are outputs. Stop events: SOC reaching soc_min or soc_max (battery) and the pack's
power limit (the bus).

Motor types are registered in :data:`MOTORS` (``powertrain.motor``), each with the
sections it reads and the builder of its drive (motor, converter, controllers).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .._numeric import interp1
from ..coupling.tight import Assembly
from ..errors import ConfigError
from ..params import Param, Schema
from ..subsystem import Subsystem
from . import (battery, bms, bus, chopper, controllers, dc_motor, inverter, motor_map, pmsm, pmsm_control,
               transmission)

INPUTS = ("gas", "brake", "omega_axle")
OUTPUTS = ("T_axle", "T_brake_front", "T_brake_rear", "wm", "nm_rpm", "Tm", "Pm", "alpha", "beta",
           "Ua", "Uf", "Ui", "U_batt", "I_batt", "P_batt", "Uoc", "P_chem", "P_conv_loss", "disc",
           "E_cap", "E_mag")


@dataclass(frozen=True)
class Drive:
    """A motor type: the sections it reads and ``build(cfg, wheel_radius, U0) ->
    (members, connections, outputs, converter)`` (``U0`` [V] the DC link's voltage at
    the start): its converter, motor (``motor``) and controller (``controller``)
    subsystems, their connections to each other and to the bus beyond those every
    drive has (see :func:`build`), the powertrain outputs it adds (name ->
    member.output) and its converter's name, a port of the bus."""

    schemas: tuple
    build: Callable
    doc: str
    machine: str        # the section that holds the rotor inertia J_kgm2
    levels: tuple = ("dynamic",)   # the electrical levels it has; the first is "auto"'s
    brakes: str = ""    # the section that holds the brake blending's brake_front_share
    read: Callable | None = None   # read(cfg): its data files read and checked before any model is built


def _dc_drive(cfg: dict, wheel_radius: float, U0: float):
    m, c, tr, ct = cfg["motor"], cfg["converter"], cfg["transmission"], cfg["controller"]
    members = [chopper.build(c), dc_motor.build(m),
               controllers.build(ct, m, tr, wheel_radius=wheel_radius)]
    conns = [("motor.Ui", "controller.Ui"), ("motor.If", "controller.If"), ("gear.T_axle", "controller.T_axle"),
             *((f"controller.{n}", f"chopper.{n}") for n in controllers.OUTPUTS[:8]),
             ("motor.Ia", "chopper.Ia"), ("motor.If", "chopper.If"),
             ("bus.chopper_V1", "motor.Ua"), ("bus.chopper_V2", "motor.Uf")]
    outputs = dict(alpha="bus.chopper_duty1", beta="bus.chopper_duty2", Ua="bus.chopper_V1",
                   Uf="bus.chopper_V2", Ui="motor.Ui")
    return members, conns, outputs, "chopper"


def _pmsm_drive(cfg: dict, wheel_radius: float, U0: float):
    m, tr = cfg["pmsm"], cfg["transmission"]
    quasi_static = level(cfg) == "quasi-static"
    control = pmsm_control.build_ideal if quasi_static else pmsm_control.build
    members = [inverter.build(cfg["inverter"]), (pmsm.build_ideal if quasi_static else pmsm.build)(m),
               control(cfg["pmsm_control"], m, tr, wheel_radius=wheel_radius, U0=U0)]
    currents = ([("controller.id_ref", "motor.id_ref"), ("controller.iq_ref", "motor.iq_ref")] if quasi_static
                else [("motor.id", "controller.id"), ("motor.iq", "controller.iq"),
                      ("gear.T_axle", "controller.T_axle"), ("bus.inverter_V1", "motor.vd"),
                      ("bus.inverter_V2", "motor.vq")])
    conns = [*currents, ("bus.U_batt", "controller.U_batt"), ("controller.vd", "inverter.vd"),
             ("controller.vq", "inverter.vq"), ("motor.id", "inverter.id"), ("motor.iq", "inverter.iq"),
             ("controller.U_meas", "inverter.U_meas")]
    outputs = dict(id="motor.id", iq="motor.iq", vd="bus.inverter_V1", vq="bus.inverter_V2",
                   id_ref="controller.id_ref", iq_ref="controller.iq_ref", T_ref="controller.T_ref",
                   U_meas="controller.U_meas")
    return members, conns, outputs, "inverter"


def _map_drive(cfg: dict, wheel_radius: float, U0: float):
    c = cfg["motor_map"]
    mp = motor_map.load_map(c["file"])   # a bad file names itself; a bad name is placed at its key
    members = [motor_map.build(mp), motor_map.build_control(c, mp, cfg["transmission"], wheel_radius=wheel_radius)]
    conns = [("controller.T_ref", "motor.T_ref")]
    outputs = dict(T_ref="controller.T_ref", P_dc="motor.P_dc", P_conv_loss="motor.P_map_loss")
    return members, conns, outputs, "motor"


MOTORS = {
    "dc": Drive((dc_motor.SCHEMA, chopper.SCHEMA, controllers.SCHEMA), _dc_drive,
                "separately excited DC machine on a two-channel chopper (the reference study's)", "motor",
                brakes="controller"),
    "pmsm": Drive((pmsm.SCHEMA, inverter.SCHEMA, pmsm_control.SCHEMA), _pmsm_drive,
                  "interior permanent-magnet synchronous machine on an IGBT inverter, MTPA / field weakening / "
                  "MTPV and PI current control", "pmsm", ("dynamic", "quasi-static"), "pmsm_control"),
    "map": Drive((motor_map.SCHEMA,), _map_drive,
                 "efficiency-map machine with its converter, from a data file (no electrical states)",
                 "motor_map", ("quasi-static",), "motor_map", lambda cfg: motor_map.load_map(cfg["motor_map"]["file"])),
}
"""Motor types: name -> :class:`Drive`."""

SCHEMA = Schema("powertrain", [
    Param("motor", "dc", "-", "motor type and its converter and controllers", kind="str",
          choices=lambda: tuple(MOTORS)),
    Param("driven_axle", "front", "-", "the axle the central motor drives through its gear and differential "
          "(the longitudinal car); both: all-wheel drive through an open centre differential", kind="str",
          choices=("front", "rear", "both")),
    Param("electrical", "auto", "-", "the machine's currents: their transients (dynamic), or at their "
          "steady state for the commanded torque (quasi-static: no stiff current states); auto: dynamic "
          "where the drive has current states, quasi-static for a map", kind="str",
          choices=("auto", "dynamic", "quasi-static")),
], doc="the powertrain's layout")


def read_inputs(cfg: dict) -> None:
    """The motor type's data files read and checked (and kept for the build), before
    anything is built: a bad file is then refused before anything is compiled."""
    drive = MOTORS[cfg["powertrain"]["motor"]]
    if drive.read is not None:
        drive.read(cfg)


def level(cfg: dict) -> str:
    """The electrical level that runs: ``powertrain.electrical``, "auto" resolved by
    the motor type; a level the motor type does not have is refused."""
    drive, name = MOTORS[cfg["powertrain"]["motor"]], cfg["powertrain"]["motor"]
    chosen = cfg["powertrain"]["electrical"]
    if chosen == "auto":
        return drive.levels[0]
    if chosen not in drive.levels:
        others = "; ".join(f"{', '.join(map(repr, d.levels))} with motor = {n!r}" for n, d in MOTORS.items())
        raise ConfigError(f"{chosen!r} is not available for motor = {name!r} ({drive.doc})",
                          key="powertrain.electrical", allowed=f"'auto'; {others}")
    return chosen


SCHEMAS = (SCHEMA, battery.SCHEMA, transmission.SCHEMA, bms.SCHEMA)
"""The sections every vehicle run reads; each motor type adds its own (``Drive.schemas``)."""


def rotor_inertia(cfg: dict) -> float:
    """The rotor inertia [kg m^2] of the scenario's motor (resolved sections ``cfg``)."""
    return cfg[MOTORS[cfg["powertrain"]["motor"]].machine]["J_kgm2"]


def build(cfg: dict, *, wheel_radius: float, name: str = "powertrain") -> Subsystem:
    """The powertrain subsystem from resolved sections ``cfg[section]`` (SI values).

    ``wheel_radius`` [m] converts the regeneration cut-off speed to wheel speed."""
    drive = MOTORS[cfg["powertrain"]["motor"]]
    lvl = level(cfg)
    rear = cfg["powertrain"]["driven_axle"] == "rear"
    if rear:   # the controllers blend regeneration into the driven axle's share: the rear's
        c = cfg[drive.brakes]
        cfg = dict(cfg, **{drive.brakes: dict(c, brake_front_share=1.0 - c["brake_front_share"])})
    tr = cfg["transmission"]
    bat = battery.build(cfg["battery"])
    # the DC link's voltage at the start, Uoc(SOC0) - U0(0), by the battery's own law run
    # as Python: building compiles nothing (a bad input found later is then the only line)
    b = battery.with_cell_set(cfg["battery"])
    bp = battery.pack_values(b)
    E0 = float(interp1.py_func(b["soc0"], bp["ocv_soc"], bp["ocv_V"])) - b["U0_0_V"]
    members, conns, outs, conv = drive.build(cfg, wheel_radius, E0)
    # the energy audit lists the members' terms in this order: source first
    members = [bat, *members, transmission.build(tr), bus.build((conv,))]
    # the gas to the controller, through the battery management if it sets a limit
    gas = [("powertrain.gas", "controller.gas")]
    if bms.active(cfg["bms"]):
        members.append(bms.build(cfg["bms"], cfg["battery"], U0=E0))
        gas = [("powertrain.gas", "bms.gas"), ("bms.gas_out", "controller.gas"), ("battery.SOC", "bms.SOC"),
               ("bus.U_batt", "bms.U_batt"), ("bus.I_batt", "bms.I_batt")]
        outs = dict(outs, derate="bms.derate")
    # what every drive has: the pedals and speeds to its controller, the gear between
    # its motor and the axle, its converter a port of the bus, the pack on the bus
    conns = [*gas, ("powertrain.brake", "controller.brake"),
             ("powertrain.omega_axle", "controller.omega_axle"), ("gear.wm", "controller.wm"), *conns,
             *((f"{conv}.{n}", f"bus.{conv}_{n}") for n in bus.PORT_IN), ("gear.wm", "motor.wm"),
             ("motor.Tm", "gear.Tm"), ("powertrain.omega_axle", "gear.omega_axle"), ("battery.E0", "bus.E0"),
             ("battery.R0", "bus.R0"), ("battery.Uoc", "bus.Uoc"), ("bus.I_batt", "battery.I")]
    # every drive's outputs; a drive's own ``outs`` add to them or take their place
    shown = dict(T_axle="gear.T_axle", wm="gear.wm", nm_rpm="gear.nm_rpm", Pm="gear.Pm", U_batt="bus.U_batt",
                 I_batt="bus.I_batt", P_batt="bus.P_batt", Uoc="battery.Uoc", P_chem="battery.P_chem",
                 disc="bus.disc", E_cap="battery.E_cap",
                 # the controllers' "front" is the driven axle
                 T_brake_front=f"controller.T_brake_{'rear' if rear else 'front'}",
                 T_brake_rear=f"controller.T_brake_{'front' if rear else 'rear'}", Tm="motor.Tm",
                 P_conv_loss=f"{conv}.P_loss",
                 E_mag="motor.E_mag")
    shown.update(outs)
    # the DC machine's outputs in their order, then the other drives' own
    outputs = {o: shown[o] for o in (*(o for o in OUTPUTS if o in shown), *(o for o in shown if o not in OUTPUTS))}
    asm = Assembly(members, conns, name=name, inputs=INPUTS)
    sub = asm.as_subsystem(outputs, meta=dict(
        motor=cfg["powertrain"]["motor"], electrical=lvl,
        **{k: v for k, v in bat.meta.items() if k.startswith("pack_")},
        motor_J_kgm2=rotor_inertia(cfg), ratio=tr["ratio"], efficiency=tr["efficiency"]))
    electrical = [s for s in sub.states if s not in sub.quadrature]
    sub.meta["layout"] = (f"{lvl}: {len(electrical)} electrical states ({', '.join(electrical)}) and "
                          f"{len(sub.quadrature)} energy integrals, from {len(members)} components "
                          f"({', '.join(s.name for s in members)})")
    return sub

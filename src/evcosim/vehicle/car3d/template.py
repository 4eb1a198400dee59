"""The 3D car template: a validated car file turned into an :class:`evcosim.multibody.Model`.

Layout (all body frames coincide with the chassis reference frame at the design
position, so every joint coordinate is zero there and every hardpoint is written in
chassis coordinates, x forward, y left, z up):

* ``chassis`` on a floating joint from the ground (6 coordinates, ``zyx`` angles);
* ``rack`` on a prismatic joint along the chassis y axis (positive: the rack moves
  left), driven by the engine's driven-coordinate mechanism (held at 0 by default,
  any :class:`~evcosim.multibody.Driven` law of time, or the inputs ``steer_rack``,
  ``steer_rack_rate``, ``steer_rack_acc`` of a driver: see :func:`rack_drive`;
  :func:`hand_wheel_to_rack` turns a hand-wheel angle into rack travel);
* per corner a suspension from :data:`SUSPENSIONS` (the data file names it):
  ``double_wishbone`` (upper and lower arms on revolute joints to the chassis, the
  upright on a spherical joint on the lower arm, the upper ball joint a spherical
  cut, the tie rod a distance cut from the rack, or from the chassis for an
  unsteered axle: a toe link) or ``multi_link`` (the 5-link rear: upper A-arm on a
  revolute joint, trailing and lateral links on universal joints, the upright on a
  spherical joint on the trailing link, the upper-arm and lateral ball joints
  spherical cuts, the toe link a distance cut);
* the wheel (spindle, rim and tyre as one body) on a revolute joint of the upright
  about its y axis;
* coil-overs as point-to-point spring-dampers (spring and damper as separate
  elements, their own end points), the bump and rebound stops as tabulated springs
  on the spring's end points that act only beyond their clearances.

Right corners are the mirror image (y -> -y) of the left ones. Revolute and
universal axes of a right corner are the negated mirror of the left axes, so that
equal coordinates give mirror-image positions.

Seams for the blocks not built here: each wheel carries a wrench ``tyre_<corner>``
(six inputs, global axes, at the wheel centre) for the tyre forces and a joint torque
``drive_<corner>`` on its spin for the driveline and brakes.
"""

from __future__ import annotations

import numpy as np

from ...errors import ConfigError, ModelError
from ...multibody import Body, Cut, Driven, Joint, JointForce, Model, MultibodyError, Spring, Wrench

CORNERS = (("fl", "front_suspension", 1.0), ("fr", "front_suspension", -1.0),
           ("rl", "rear_suspension", 1.0), ("rr", "rear_suspension", -1.0))
"""(corner tag, suspension section, side sign: +1 left, -1 right)."""

MIRROR = np.array([1.0, -1.0, 1.0])


def _unit(v) -> tuple:
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    if n == 0.0:
        raise MultibodyError(f"zero-length axis {v.tolist()} (two hardpoints coincide)")
    return tuple(v / n)


def _inertia_side(J, s):
    """Inertia [Ixx, Iyy, Izz(, Ixy, Ixz, Iyz)] of the mirror image (Ixy, Iyz change sign)."""
    J = list(map(float, J))
    if len(J) == 6 and s < 0:
        J[3], J[5] = -J[3], -J[5]
    return tuple(J)


def _inertia_sum(*Js):
    """Sum of inertias about a common centre of mass given as 3 or 6 numbers."""
    out = np.zeros(6)
    for J in Js:
        out[:len(J)] += np.asarray(J, float)
    return tuple(out) if np.any(out[3:]) else tuple(out[:3])


class _Parts:
    """The lists a template appends to."""

    def __init__(self):
        self.bodies, self.joints, self.cuts, self.forces, self.independent = [], [], [], [], []


class Suspension:
    """Base of a suspension template: the keys it needs and how it builds one corner.

    ``hardpoints`` (names in ``hardpoints_m``), ``bodies`` (names in ``bodies``),
    ``axes`` (names in ``axes``, if any), ``travel_body``: the body whose revolute
    joint angle is the corner's independent travel coordinate, ``spring_body``: the
    body the spring and damper act on."""

    hardpoints: tuple = ()
    bodies: tuple = ()
    axes: tuple = ()
    travel_body = ""
    spring_body = ""

    def __init__(self, sec: dict, tag: str, s: float, car: dict):
        self.sec, self.tag, self.s, self.car = sec, tag, s, car
        self.loc = np.asarray(sec["location_m"], float)

    def pt(self, name) -> tuple:
        """Hardpoint ``name`` of this corner in chassis coordinates [m]."""
        h = np.asarray(self.sec["hardpoints_m"][name], float)
        return tuple(self.loc + (h * MIRROR if self.s < 0 else h))

    def axis(self, v) -> tuple:
        """A left-side direction as this corner's joint axis (negated mirror on the right)."""
        v = np.asarray(v, float)
        return _unit(v if self.s > 0 else -v * MIRROR)

    def name(self, part) -> str:
        return f"{part}_{self.tag}"

    def body(self, p: _Parts, part, com_point):
        b = self.sec["bodies"][part]
        p.bodies.append(Body(self.name(part), b["mass_kg"], com=self.pt(com_point),
                             inertia=_inertia_side(b["inertia_kgm2"], self.s)))

    def arm_joint(self, p: _Parts, part, front, back):
        """``part`` on a revolute joint to the chassis about the axis back -> front."""
        a = np.subtract(self.sec["hardpoints_m"][front], self.sec["hardpoints_m"][back])
        if not np.any(a):
            raise MultibodyError(f"hardpoints {front} and {back} coincide: no axis for the {part} ({self.tag})")
        p.joints.append(Joint(self.name(part), "revolute", "chassis", self.name(part),
                              point=self.pt(back), child_point=self.pt(back), axis=self.axis(a)))

    def ball_cut(self, p: _Parts, cut, part, point):
        p.cuts.append(Cut(self.name(cut), "spherical", self.name(part), self.pt(point),
                          self.name("upright"), self.pt(point)))

    def tie_rod(self, p: _Parts, inner_body):
        a, b = self.pt("tierod_inner"), self.pt("tierod_outer")
        p.cuts.append(Cut(self.name("tierod"), "distance", inner_body, a, self.name("upright"), b,
                          length=float(np.linalg.norm(np.subtract(b, a)))))

    def wheel(self, p: _Parts):
        """Spindle, rim and tyre as one body spinning about the upright's y axis."""
        w = self.car["wheels"]
        sp = self.sec["bodies"]["spindle"]
        m = sp["mass_kg"] + w["rim_mass_kg"] + w["tyre_mass_kg"]
        J = _inertia_sum(_inertia_side(sp["inertia_kgm2"], self.s), w["rim_inertia_kgm2"],
                         w["tyre_inertia_kgm2"])
        c = self.pt("spindle")
        n = self.name("wheel")
        p.bodies.append(Body(n, m, com=c, inertia=J))
        p.joints.append(Joint(n, "revolute", self.name("upright"), n, point=c, child_point=c,
                              axis=(0.0, 1.0, 0.0)))
        p.forces += [Wrench(f"tyre_{self.tag}", n, point=c), JointForce(f"drive_{self.tag}", n)]
        p.independent += [self.name(self.travel_body), n]

    def coil_over(self, p: _Parts):
        sp, dm, st = self.sec["spring"], self.sec["damper"], self.sec["stops"]
        arm = self.name(self.spring_body)
        a, b = self.pt("spring_chassis"), self.pt("spring_arm")
        L0, k = sp["free_length_m"], sp["stiffness_N_per_m"]
        # the data's preload is a compression; the engine's tension is positive pulling
        p.forces.append(Spring(self.name("spring"), "chassis", a, arm, b, stiffness=k,
                               free_length=L0, preload=-sp["preload_N"]))
        p.forces.append(Spring(self.name("damper"), "chassis", self.pt("shock_chassis"), arm,
                               self.pt("shock_arm"), damping=dm["damping_Ns_per_m"]))
        if st["enabled"]:
            cb, cr, ks, e = st["bump_clearance_m"], st["rebound_clearance_m"], st["stiffness_N_per_m"], 0.01
            x, f = [-cb - e, -cb, cr, cr + e], [-ks * e, 0.0, 0.0, ks * e]
            if cb == cr == 0.0:
                x, f = [-e, 0.0, e], [-ks * e, 0.0, ks * e]
            p.forces.append(Spring(self.name("stops"), "chassis", a, arm, b, free_length=L0,
                                   force_table=(tuple(x), tuple(f))))

    def build(self, p: _Parts, rack: str | None):
        raise NotImplementedError


class DoubleWishbone(Suspension):
    """Upper and lower A-arms (revolute to the chassis), upright on a spherical joint
    on the lower arm, the upper ball joint a spherical cut, the tie rod (or toe link
    of an unsteered axle) a distance cut; the spring acts on the lower arm."""

    hardpoints = ("spindle", "upright_com", "upper_arm_front", "upper_arm_back", "upper_arm_upright",
                  "upper_arm_com", "lower_arm_front", "lower_arm_back", "lower_arm_upright",
                  "lower_arm_com", "spring_chassis", "spring_arm", "shock_chassis", "shock_arm",
                  "tierod_inner", "tierod_outer")
    bodies = ("spindle", "upright", "upper_arm", "lower_arm")
    travel_body = "lower_arm"
    spring_body = "lower_arm"

    def build(self, p, rack):
        self.body(p, "lower_arm", "lower_arm_com")
        self.arm_joint(p, "lower_arm", "lower_arm_front", "lower_arm_back")
        self.body(p, "upper_arm", "upper_arm_com")
        self.arm_joint(p, "upper_arm", "upper_arm_front", "upper_arm_back")
        self.body(p, "upright", "upright_com")
        c = self.pt("lower_arm_upright")
        p.joints.append(Joint(self.name("upright"), "spherical", self.name("lower_arm"), self.name("upright"),
                              point=c, child_point=c))
        self.ball_cut(p, "upper_ball", "upper_arm", "upper_arm_upright")
        self.tie_rod(p, rack if (self.sec["steered"] and rack) else "chassis")
        self.wheel(p)
        self.coil_over(p)


class MultiLink(Suspension):
    """The 5-link rear: upper A-arm (two links, revolute to the chassis), trailing and
    lateral links on universal joints to the chassis (axes from ``axes``), the upright
    on a spherical joint on the trailing link, the upper-arm and lateral ball joints
    spherical cuts, the toe link a distance cut; spring and damper act on the trailing
    link."""

    hardpoints = ("spindle", "upright_com", "upper_arm_front", "upper_arm_back", "upper_arm_upright",
                  "upper_arm_com", "lateral_chassis", "lateral_upright", "lateral_com",
                  "trailing_chassis", "trailing_upright", "trailing_com", "spring_chassis", "spring_arm",
                  "shock_chassis", "shock_arm", "tierod_inner", "tierod_outer")
    bodies = ("spindle", "upright", "upper_arm", "lateral_link", "trailing_link")
    axes = ("trailing_chassis", "trailing_link", "lateral_chassis", "lateral_link")
    travel_body = "upper_arm"
    spring_body = "trailing_link"

    def link(self, p, part, chassis_point, com):
        self.body(p, part, com)
        ax = self.sec["axes"]
        c = self.pt(chassis_point)
        p.joints.append(Joint(self.name(part), "universal", "chassis", self.name(part), point=c,
                              child_point=c, axis=self.axis(ax[chassis_point]),
                              axis2=self.axis(ax[part])))

    def build(self, p, rack):
        self.link(p, "trailing_link", "trailing_chassis", "trailing_com")
        self.body(p, "upright", "upright_com")
        c = self.pt("trailing_upright")
        p.joints.append(Joint(self.name("upright"), "spherical", self.name("trailing_link"),
                              self.name("upright"), point=c, child_point=c))
        self.body(p, "upper_arm", "upper_arm_com")
        self.arm_joint(p, "upper_arm", "upper_arm_front", "upper_arm_back")
        self.link(p, "lateral_link", "lateral_chassis", "lateral_com")
        self.ball_cut(p, "upper_ball", "upper_arm", "upper_arm_upright")
        self.ball_cut(p, "lateral_ball", "lateral_link", "lateral_upright")
        self.tie_rod(p, rack if (self.sec["steered"] and rack) else "chassis")
        self.wheel(p)
        self.coil_over(p)


SUSPENSIONS: dict[str, type[Suspension]] = {"double_wishbone": DoubleWishbone, "multi_link": MultiLink}
"""Suspension templates by the name a data file gives in ``template``."""

RACK = "rack"
STEER_INPUT = "steer_rack"
"""Name of the rack's input with ``rack="input"``: inputs ``steer_rack`` [m],
``steer_rack_rate`` [m/s], ``steer_rack_acc`` [m/s^2]."""

RACK_DRIVES = {
    "hold": lambda: Driven(RACK, kind="constant", value=0.0),
    "input": lambda: Driven(RACK, kind="input", input=STEER_INPUT),
}
"""Named rack drives of :func:`rack_drive`."""


def rack_drive(car, law: Driven | str | None = "hold"):
    """The steering rack's drive: ``"hold"`` keeps it at 0 (a constant driven
    coordinate), ``"input"`` makes it follow the subsystem inputs ``steer_rack`` [m],
    ``steer_rack_rate`` [m/s] and ``steer_rack_acc`` [m/s^2] (a driver's smooth
    signal and its first two derivatives; :func:`hand_wheel_to_rack` converts a
    hand-wheel angle), a :class:`Driven` on coordinate ``rack`` gives any law of
    time, None leaves the rack free (an independent coordinate, as for the
    kinematic sweeps)."""
    if law is None or isinstance(law, Driven):
        return law
    if isinstance(law, str) and law in RACK_DRIVES:
        return RACK_DRIVES[law]()
    raise ValueError(f"rack drive {law!r}: use {', '.join(map(repr, RACK_DRIVES))}, a Driven law of time or None")


def column_ratio(car, steer_per_rack: float) -> float:
    """Steering-column ratio [-] (hand-wheel angle per pinion angle) that gives the
    data's ``steering.overall_steering_ratio`` (hand-wheel angle per mean road-wheel
    angle about the centre) with the rack gain ``steering.rack_gain_m_per_rad``
    (rack travel per pinion angle) and the kinematic gain ``steer_per_rack``
    [rad/m] (mean front road-wheel steer per rack travel at the design position;
    its sign is the rack's direction convention, the ratio is a magnitude)."""
    st = car["steering"]
    return st["overall_steering_ratio"] * st["rack_gain_m_per_rad"] * abs(steer_per_rack)


def hand_wheel_to_rack(car, hand_wheel_angle, steer_per_rack: float | None = None):
    """Rack travel [m] (positive left, the ``steer_rack`` input) for a hand-wheel
    angle [rad] (scalar or array; positive counter-clockwise, steering to the left,
    as ISO 8855): pinion angle = hand-wheel angle / :func:`column_ratio`, rack
    travel = ``rack_gain_m_per_rad`` * pinion angle, signed so that a positive
    hand-wheel angle steers the front wheels to the left. The result is linear, so
    the rate and acceleration inputs convert with the same function.

    ``steer_per_rack`` [rad/m]: the kinematic gain at the design position (default:
    :func:`evcosim.vehicle.car3d.curves.steer_per_rack`, computed from the
    template, which builds the kinematic model: compute it once and pass it for
    repeated calls)."""
    if steer_per_rack is None:
        from .curves import steer_per_rack as gain
        steer_per_rack = gain(car)
    if not steer_per_rack:
        raise ModelError(f"car {car.name!r}: the rack does not steer the wheels (steer per rack travel "
                         f"{steer_per_rack!r} rad/m), so no hand-wheel angle maps onto it")
    pinion = np.asarray(hand_wheel_angle, float) / column_ratio(car, steer_per_rack)
    return np.sign(steer_per_rack) * car["steering"]["rack_gain_m_per_rad"] * pinion


def car_model(car, rack: Driven | str | None = "hold", name: str | None = None) -> Model:
    """The multibody model of ``car`` (a :class:`~evcosim.vehicle.car3d.data.CarData`).

    ``rack``: see :func:`rack_drive`. Independent coordinates preferred: the chassis's
    six, each corner's travel-arm angle and wheel spin (and the rack when it is free)."""
    try:
        return _car_model(car, rack, name)
    except MultibodyError as e:
        # hardpoints that cannot make a mechanism (coincident pivots, parallel axes)
        raise ConfigError(f"the car's multibody model cannot be built: {e}", source=car.source) from None


def _car_model(car, rack, name) -> Model:
    c = car.data
    p = _Parts()
    ch = c["chassis"]
    p.bodies.append(Body("chassis", ch["mass_kg"], com=tuple(ch["com_m"]), inertia=tuple(ch["inertia_kgm2"])))
    p.joints.append(Joint("chassis", "floating", "ground", "chassis", sequence="zyx"))
    p.independent += list(p.joints[0].coordinates)
    st = c["steering"]
    p.bodies.append(Body(RACK, st["rack_mass_kg"], com=tuple(st["location_m"]),
                         inertia=tuple(st["rack_inertia_kgm2"])))
    p.joints.append(Joint(RACK, "prismatic", "chassis", RACK, point=tuple(st["location_m"]),
                          child_point=tuple(st["location_m"]), axis=(0.0, 1.0, 0.0)))
    drive = rack_drive(car, rack)
    if drive is None:
        p.independent.append(RACK)
    for tag, section, s in CORNERS:
        sec = c[section]
        SUSPENSIONS[sec["template"]](sec, tag, s, c).build(p, RACK)
    return Model(name or c["car"]["name"], bodies=p.bodies, joints=p.joints, cuts=p.cuts, forces=p.forces,
                 driven=[drive] if drive is not None else [], output_bodies=("chassis",),
                 independent=tuple(p.independent))


def layout(system) -> str:
    """The state layout of a built car: relative coordinates, independent velocities,
    constraint equations, electrical states (none until coupled to a powertrain)."""
    cuts = sum(c.n_eq for c in system.model.cuts)
    return (f"car {system.model.name!r}: {len(system.model.bodies)} bodies; {system.nz} relative coordinates, "
            f"{system.ni} independent velocities, {system.nz + system.ni} mechanical states; "
            f"{system.nm} constraint equations ({cuts} from {len(system.model.cuts)} cuts, "
            f"{len(system.model.driven)} driven), {system.nd} independent; 0 electrical states "
            "(not coupled to a powertrain)")


def static_checks(car, model: Model | None = None, g: float = 9.81) -> dict:
    """Mass properties of the whole car at the design position.

    Returns total mass [kg], centre of mass [m] (chassis frame), wheelbase and tracks
    [m] (from the wheel centres), and static wheel loads [N] per wheel, front and rear,
    by the lever rule on the whole car's centre of mass with the contact points below
    the wheel centres (exact for a rigid car on a level road, left and right equal),
    plus the estimate that puts each corner's unsprung mass on its own wheel and
    splits the sprung mass by its own centre of mass."""
    model = model or car_model(car)
    m = np.array([b.mass for b in model.bodies])
    r = np.array([b.com for b in model.bodies])
    M = float(m.sum())
    G = (m[:, None] * r).sum(0) / M
    c = car.data
    wc = {tag: np.asarray(c[sec]["location_m"]) + np.asarray(c[sec]["hardpoints_m"]["spindle"]) * (1, s, 1)
          for tag, sec, s in CORNERS}
    xf, xr = wc["fl"][0], wc["rl"][0]
    L = xf - xr
    front = M * g * (G[0] - xr) / L / 2
    rear = M * g * (xf - G[0]) / L / 2
    corner = {tag: sum(b.mass for b in model.bodies if b.name.endswith("_" + tag)) for tag in ("fl", "rl")}
    sprung = [b for b in model.bodies if b.name in ("chassis", RACK)]
    ms = sum(b.mass for b in sprung)
    xs = sum(b.mass * b.com[0] for b in sprung) / ms
    return {"total_mass_kg": M, "com_m": G, "wheelbase_m": L,
            "front_track_m": wc["fl"][1] - wc["fr"][1], "rear_track_m": wc["rl"][1] - wc["rr"][1],
            "wheel_centres_m": wc,
            "front_wheel_load_N": front, "rear_wheel_load_N": rear, "front_share": front / (front + rear),
            "front_corner_mass_kg": corner["fl"], "rear_corner_mass_kg": corner["rl"],
            "front_wheel_load_unsprung_split_N": (ms * (xs - xr) / L / 2 + corner["fl"]) * g,
            "rear_wheel_load_unsprung_split_N": (ms * (xf - xs) / L / 2 + corner["rl"]) * g}

"""The 3D car's data file, template and suspension kinematics (no dynamics).

Known answers: the derived values of the sedan's data note (total mass, wheel loads
from the mass distribution, spring forces at design, tracks and wheelbase), the
mobility of the mechanism counted by hand, and the front double wishbone's camber
and toe from an independent geometric construction (rotate the lower arm, find the
upper ball joint on its circle, trilaterate the tie-rod end, fit the upright's
rotation to the three points) written here with scipy and the raw hardpoints.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq, fsolve

from evcosim import cli
from evcosim.errors import ConfigError, ModelError
from evcosim.multibody import MultibodySystem
from evcosim.vehicle.car3d import car_model, hand_wheel_to_rack, layout, load_car, static_checks
from evcosim.vehicle.car3d.curves import kinematic_system, steer_per_rack, sweep, wheel_angles
from evcosim.vehicle.car3d.data import CarData, built_in_car_path, car_from_text

G = 9.81


@pytest.fixture(scope="module")
def car():
    return load_car("sedan")


@pytest.fixture(scope="module")
def raw():
    """The shipped file as plain YAML, independent of the car loader."""
    return yaml.safe_load(built_in_car_path("sedan").read_text())


@pytest.fixture(scope="module")
def system(car):
    return kinematic_system(car)


@pytest.fixture(scope="module")
def curves(car, system):
    return sweep(car, travel_m=0.08, points=9, rack_points=9, system=system)


# --- kinematics -------------------------------------------------------------------------
def test_loops_close_along_the_sweeps(curves):
    assert curves.residual < 1e-10


def _rot(axis, angle):
    """Rodrigues rotation matrix about the unit ``axis``."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _front_left_by_construction(raw, theta):
    """(camber, toe-in, wheel travel) of the front left corner for lower-arm angle
    ``theta`` [rad] about the axis back -> front, chassis and rack fixed."""
    fs = raw["front_suspension"]
    loc = np.array(fs["location_m"])
    h = {k: loc + np.array(v) for k, v in fs["hardpoints_m"].items()}
    L = _rot(h["lower_arm_front"] - h["lower_arm_back"], theta)
    lbj = h["lower_arm_back"] + L @ (h["lower_arm_upright"] - h["lower_arm_back"])
    ua = h["upper_arm_front"] - h["upper_arm_back"]
    kingpin = np.linalg.norm(h["upper_arm_upright"] - h["lower_arm_upright"])

    def ubj(phi):
        return h["upper_arm_back"] + _rot(ua, phi) @ (h["upper_arm_upright"] - h["upper_arm_back"])

    phi = brentq(lambda f: np.linalg.norm(ubj(f) - lbj) - kingpin, -0.6, 0.6)
    u = ubj(phi)
    d = {k: np.linalg.norm(h["tierod_outer"] - h[k]) for k in ("lower_arm_upright", "upper_arm_upright",
                                                                 "tierod_inner")}

    def spheres(t):
        return [np.linalg.norm(t - lbj) - d["lower_arm_upright"], np.linalg.norm(t - u) - d["upper_arm_upright"],
                np.linalg.norm(t - h["tierod_inner"]) - d["tierod_inner"]]

    t = fsolve(spheres, h["tierod_outer"], xtol=1e-13)
    assert np.abs(spheres(t)).max() < 1e-12
    A = np.array([h["lower_arm_upright"], h["upper_arm_upright"], h["tierod_outer"]])
    B = np.array([lbj, u, t])
    ca, cb = A.mean(0), B.mean(0)
    U, _, Vt = np.linalg.svd((B - cb).T @ (A - ca))       # Kabsch: B - cb = R (A - ca)
    R = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
    a = R[:, 1]
    centre = cb + R @ (h["spindle"] - ca)
    return np.arcsin(-a[2]), np.arctan2(a[0], a[1]), centre[2] - h["spindle"][2]


def test_front_camber_and_toe_match_an_independent_construction(curves, raw):
    for i, theta in enumerate(curves.arm_angle["front"]):
        camber, toe, travel = _front_left_by_construction(raw, theta)
        assert travel == pytest.approx(curves.travel["front"][i], abs=1e-9)
        assert camber == pytest.approx(curves.camber["fl"][i], abs=1e-9)
        assert toe == pytest.approx(curves.toe["fl"][i], abs=1e-9)


def _rear_left_by_construction(raw, theta):
    """(camber, toe-in, wheel travel) of the rear left multi-link corner for upper-arm
    angle ``theta``: the upright pose (rotation vector, translation) solving the upper
    ball joint on the rotated arm and the three rods (lateral, trailing and toe links
    as fixed distances from their chassis points)."""
    from scipy.spatial.transform import Rotation
    rs = raw["rear_suspension"]
    loc = np.array(rs["location_m"])
    h = {k: loc + np.array(v) for k, v in rs["hardpoints_m"].items()}
    ubj = h["upper_arm_back"] + _rot(h["upper_arm_front"] - h["upper_arm_back"], theta) @ (
        h["upper_arm_upright"] - h["upper_arm_back"])
    rods = [(h[c], h[u], np.linalg.norm(h[u] - h[c])) for c, u in (
        ("lateral_chassis", "lateral_upright"), ("trailing_chassis", "trailing_upright"),
        ("tierod_inner", "tierod_outer"))]
    o = h["upper_arm_upright"]         # the upright turns about its upper ball joint

    def pose(x):
        R = Rotation.from_rotvec(x[:3]).as_matrix()
        return R, lambda p: o + x[3:] + R @ (p - o)

    def eqs(x):
        R, move = pose(x)
        return list(move(o) - ubj) + [np.linalg.norm(move(u) - c) - L for c, u, L in rods]

    x = fsolve(eqs, np.zeros(6), xtol=1e-13)
    assert np.abs(eqs(x)).max() < 1e-12
    R, move = pose(x)
    a = R[:, 1]
    return np.arcsin(-a[2]), np.arctan2(a[0], a[1]), move(h["spindle"])[2] - h["spindle"][2]


def test_rear_multi_link_matches_an_independent_construction(curves, raw):
    for i, theta in enumerate(curves.arm_angle["rear"]):
        camber, toe, travel = _rear_left_by_construction(raw, theta)
        assert travel == pytest.approx(curves.travel["rear"][i], abs=1e-9)
        assert camber == pytest.approx(curves.camber["rl"][i], abs=1e-9)
        assert toe == pytest.approx(curves.toe["rl"][i], abs=1e-9)


def test_double_wishbone_camber_gain_in_bump_is_negative_and_toe_out(curves):
    bump = curves.travel["front"] > 0
    assert np.all(curves.camber["fl"][bump] < 0) and curves.gains["camber_gain_fl_rad_per_m"] < 0
    # the data note: strong bump steer, toe-out in bump
    assert np.all(curves.toe["fl"][bump] < 0)


def test_left_and_right_are_mirror_images(curves, car):
    for l, r in (("fl", "fr"), ("rl", "rr")):
        for q in (curves.camber, curves.toe, curves.track_change):
            assert np.abs(q[l] - q[r]).max() < 1e-14
    # the rack sweep: a rack travel to one side mirrors the other side's
    assert np.abs(curves.steer["fl"] + curves.steer["fr"][::-1]).max() < 1e-12
    m = car_model(car)
    for b in m.bodies:
        if b.name.endswith(("_fr", "_rr")):
            left = m.body(b.name[:-1] + "l")
            assert b.com == (left.com[0], -left.com[1], left.com[2]) and b.mass == left.mass


def test_steer_matches_a_rotation_about_the_kingpin_axis(curves, raw, car):
    """With the arms held, the ball joints stay put and the upright turns about the
    kingpin axis through them; the rack travel for a turn psi closes the tie rod
    (a quadratic in the rack travel)."""
    fs = raw["front_suspension"]
    loc = np.array(fs["location_m"])
    h = {k: loc + np.array(v) for k, v in fs["hardpoints_m"].items()}
    lbj, ubj = h["lower_arm_upright"], h["upper_arm_upright"]
    rod = np.linalg.norm(h["tierod_outer"] - h["tierod_inner"])

    def rack(psi):
        t = lbj + _rot(ubj - lbj, psi) @ (h["tierod_outer"] - lbj)
        dx, dy, dz = t - h["tierod_inner"]
        return dy - np.sqrt(rod ** 2 - dx ** 2 - dz ** 2)

    for r, steer in zip(curves.rack, curves.steer["fl"]):
        psi = brentq(lambda p: rack(p) - r, -1.2, 1.2, xtol=1e-15)
        a = _rot(ubj - lbj, psi)[:, 1]
        assert np.arctan2(-a[0], a[1]) == pytest.approx(steer, abs=1e-9)
    ratio = car["steering"]["overall_steering_ratio"]
    hand_wheel = ratio * abs(curves.gains["steer_per_rack_rad_per_m"]) * 0.01       # for 10 mm of rack
    pinion = 0.01 / car["steering"]["rack_gain_m_per_rad"]
    assert curves.gains["column_ratio"] == pytest.approx(hand_wheel / pinion, rel=1e-12)


# --- the driver's steering input -----------------------------------------------------------
def test_input_driven_rack_declares_its_inputs_with_units(car):
    sub = MultibodySystem(car_model(car, rack="input")).subsystem("car")
    names = ("steer_rack", "steer_rack_rate", "steer_rack_acc")
    assert set(names) <= set(sub.inputs)
    assert [sub.units[n] for n in names] == ["m", "m/s", "m/s^2"]
    assert "steer_rack" not in MultibodySystem(car_model(car)).subsystem("car").inputs


@pytest.mark.parametrize("i", [1, 6])        # rack travels -60 mm and +40 mm of the 9-point sweep
def test_input_driven_rack_closes_to_the_sweep_steer(car, curves, i):
    model = car_model(car, rack="input")
    sub = MultibodySystem(model).subsystem("car")
    u = np.zeros(len(sub.inputs))
    u[list(sub.inputs).index("steer_rack")] = curves.rack[i]
    mbs = MultibodySystem(model, u0=u)
    assert mbs.z0[mbs.cindex["rack"]] == pytest.approx(curves.rack[i], abs=1e-12)
    assert np.abs(mbs.residual(mbs.z0)).max() < 1e-10
    for tag in ("fl", "fr"):
        assert wheel_angles(mbs, mbs.z0, tag)[2] == pytest.approx(curves.steer[tag][i], abs=1e-9)


def test_hand_wheel_to_rack_from_the_data(car, raw, curves, system):
    st = raw["steering"]
    ds = curves.gains["steer_per_rack_rad_per_m"]
    hw = np.radians([-90.0, 15.0, 30.0])
    # by hand: column = ratio * gain * |ds|, pinion = hw / column, rack = gain * pinion,
    # signed so that a positive hand-wheel angle steers left (ds < 0: the rack moves right)
    column = st["overall_steering_ratio"] * st["rack_gain_m_per_rad"] * abs(ds)
    expect = -st["rack_gain_m_per_rad"] * hw / column
    assert ds < 0
    assert hand_wheel_to_rack(car, hw, steer_per_rack=ds) == pytest.approx(expect, rel=1e-14)
    # the definition of the overall ratio: hand-wheel angle / mean road-wheel angle about
    # the centre; with the local gain, 15 deg of hand wheel closes to 1 deg of mean steer
    # up to the cubic term of the steer curve (the mean of left and right is odd in the
    # rack): a relative error growing as the rack travel squared, 3.7e-5 here
    local = steer_per_rack(car, system)
    r = hand_wheel_to_rack(car, np.radians(15.0), steer_per_rack=local)
    z = system.z0.copy()
    z[system.cindex["rack"]] = r
    z = system.assemble(z, fixed=system.model.independent, tol=1e-13)
    mean = np.mean([wheel_angles(system, z, tag)[2] for tag in ("fl", "fr")])
    assert np.degrees(mean) == pytest.approx(15.0 / st["overall_steering_ratio"], rel=1e-4)
    assert hand_wheel_to_rack(car, np.radians(15.0)) == pytest.approx(r, rel=1e-12)
    with pytest.raises(ModelError, match="the rack does not steer the wheels"):
        hand_wheel_to_rack(car, 0.1, steer_per_rack=0.0)


# --- layout and static checks -------------------------------------------------------------
def test_layout_counts(car):
    mbs = MultibodySystem(car_model(car))
    # by hand: chassis 6, rack 1, front corner 1+1+3+1, rear corner 2+3+1+2+1
    nz = 6 + 1 + 2 * 6 + 2 * 9
    # front: upper ball 3 + tie rod 1; rear: two balls 3+3 + toe link 1; the driven rack 1
    nm = 2 * 4 + 2 * 7 + 1
    assert (mbs.nz, mbs.nm, mbs.ni) == (nz, nm, nz - nm)
    assert nz - nm == 6 + 4 + 4        # chassis, wheel travels, wheel spins
    assert f"{nz} relative coordinates, {nz - nm} independent velocities" in layout(mbs)
    assert np.abs(mbs.residual(mbs.z0)).max() == 0.0        # closed at the design position by construction


def test_mass_wheel_loads_and_geometry_from_the_data(car, raw, system):
    s = static_checks(car)
    fs, rs, w = raw["front_suspension"], raw["rear_suspension"], raw["wheels"]
    corner = {k: sum(b["mass_kg"] for b in sec["bodies"].values()) + w["rim_mass_kg"] + w["tyre_mass_kg"]
              for k, sec in (("f", fs), ("r", rs))}
    total = raw["chassis"]["mass_kg"] + raw["steering"]["rack_mass_kg"] + 2 * corner["f"] + 2 * corner["r"]
    assert s["total_mass_kg"] == pytest.approx(total, rel=1e-14)
    assert s["total_mass_kg"] == pytest.approx(1678.3, abs=0.05)                 # data note
    assert s["front_corner_mass_kg"] == pytest.approx(29.84, abs=0.005)
    assert s["rear_corner_mass_kg"] == pytest.approx(50.86, abs=0.005)
    assert 2 * (s["front_wheel_load_N"] + s["rear_wheel_load_N"]) == pytest.approx(total * G, rel=1e-12)
    # the note's estimate (unsprung mass on its own wheel): 4018 N front, 4214 N rear, 48.8 % front
    assert s["front_wheel_load_unsprung_split_N"] == pytest.approx(4018, abs=2)
    assert s["rear_wheel_load_unsprung_split_N"] == pytest.approx(4214, abs=2)
    # the exact rigid-car lever rule on the whole car's centre of mass is within 0.5 % of it
    assert s["front_wheel_load_N"] == pytest.approx(4018, rel=5e-3)
    assert s["rear_wheel_load_N"] == pytest.approx(4214, rel=5e-3)
    assert (s["wheelbase_m"], s["front_track_m"], s["rear_track_m"]) == pytest.approx((2.776, 1.5958, 1.600),
                                                                                     abs=1e-12)
    # design wheel centres from the solved model agree with the data
    y = np.concatenate([system.z0, np.zeros(system.ni)])
    for tag, c in s["wheel_centres_m"].items():
        w_ = system.model.joint_of(f"wheel_{tag}")
        assert system.point_position(0.0, y, f"wheel_{tag}", w_.child_point) == pytest.approx(c, abs=1e-14)


def test_spring_forces_at_design(car):
    m = car_model(car)
    springs = {f.name: f for f in m.forces if f.name.startswith("spring_")}
    for tag, expect in (("fl", 7492.6), ("rl", 9305.0)):
        f = springs[f"spring_{tag}"]
        L = np.linalg.norm(np.subtract(f.point_a, f.point_b))
        compression_force = -(f.preload + f.stiffness * (L - f.free_length))
        assert compression_force == pytest.approx(expect, rel=1e-3)          # data note


def test_both_templates_build(car):
    d = copy.deepcopy(car.data)
    front = d["front_suspension"]
    d["rear_suspension"] = dict(copy.deepcopy(front), location_m=[-1.388, 0.0, 0.25], steered=False)
    mbs = MultibodySystem(car_model(CarData(d, "double wishbone rear")))
    assert (mbs.nz, mbs.nm) == (6 + 1 + 4 * 6, 4 * 4 + 1) and mbs.ni == 14
    toe_links = [c for c in mbs.model.cuts if c.name.startswith("tierod_r")]
    assert [c.body_a for c in toe_links] == ["chassis", "chassis"]


# --- files ------------------------------------------------------------------------------
def test_show_prints_the_car_and_a_copy_loads(tmp_path, capsys, car):
    assert cli.main(["show", "car:sedan"]) == 0
    path = tmp_path / "mycar.yaml"
    path.write_text(capsys.readouterr().out)
    assert load_car(path).data == car.data


def test_stops_act_only_beyond_their_clearances(car):
    stops = {f.name: f for f in car_model(car).forces}["stops_fl"]
    st = car["front_suspension"]["stops"]
    x, f = map(np.array, stops.force_table)
    k, cb, cr = st["stiffness_N_per_m"], st["bump_clearance_m"], st["rebound_clearance_m"]
    # the engine extrapolates the end slopes; inside the table it is linear interpolation
    d = np.array([-cb - 0.005, -cb + 1e-3, 0.0, cr - 1e-3, cr + 0.005])
    assert np.interp(d, x, f) == pytest.approx([-k * 0.005, 0, 0, 0, k * 0.005], abs=1e-9)
    assert (f[1] - f[0]) / (x[1] - x[0]) == pytest.approx(k) and (f[-1] - f[-2]) / (x[-1] - x[-2]) == pytest.approx(k)
    assert k == 2 * car["front_suspension"]["spring"]["stiffness_N_per_m"] and stops.free_length == pytest.approx(
        car["front_suspension"]["spring"]["free_length_m"])


def test_car_curves_command_prints_and_plots(tmp_path, capsys):
    png = tmp_path / "curves.png"
    assert cli.main(["car-curves", "sedan", "--points", "5", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "37 relative coordinates, 14 independent velocities" in out and "camber" in out
    assert png.stat().st_size > 10_000


def _edit(text, old, new):
    assert old in text
    return text.replace(old, new, 1)


BAD = [  # (old, new), the key the message names, (text of the line it names, which occurrence)
    (("  mass_kg: 1515.0", "  mass_kg: -1515.0"), "chassis.mass_kg", ("  mass_kg: -1515.0", 0)),
    (("  mass_kg: 1515.0", "  mass_kg: heavy"), "chassis.mass_kg", ("  mass_kg: heavy", 0)),
    (("  mass_kg: 1515.0", "  mass_kg: 1515.0\n  mass_lb: 3340"), "chassis.mass_lb", ("  mass_lb: 3340", 0)),
    (("    stiffness_N_per_m: 167062.0", "    stiffness_N_per_m: -1.0"),
     "rear_suspension.spring.stiffness_N_per_m", ("    stiffness_N_per_m: -1.0", 0)),
    (("inertia_kgm2: [0.0250, 0.00653, 0.0284]", "inertia_kgm2: [0.0250, 0.00653, 0.05]"),
     "rear_suspension.bodies.upright.inertia_kgm2", ("    upright: {mass_kg: 3.201", 0)),
    (("  tyre_inertia_kgm2: [0.3395, 0.679, 0.3395]", "  tyre_inertia_kgm2: [0.156, 0.679, 0.156]"),
     "wheels.tyre_inertia_kgm2", ("  tyre_inertia_kgm2:", 0)),
    (("  driven_axles: front", "  driven_axles: middle"), "driveline.driven_axles", ("  driven_axles:", 0)),
    (("  template: multi_link", "  template: trailing_arm"), "rear_suspension.template",
     ("  template: trailing_arm", 0)),
    (("    lateral_com: [0.033, 0.440, -0.113]\n", ""), "rear_suspension.hardpoints_m.lateral_com",
     ("  hardpoints_m:", 1)),
    (("  mass_kg: 1515.0", "  mass_kg: 1515.0\n  mass_kg: 1600.0"), "duplicate key 'mass_kg'",
     ("  mass_kg: 1600.0", 0)),
]


@pytest.mark.parametrize("edit, key, marker", BAD)
def test_bad_car_files_get_one_line_naming_file_line_and_key(tmp_path, capsys, edit, key, marker):
    text = _edit(built_in_car_path("sedan").read_text(), *edit)
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_car(bad)
    msg = str(e.value)
    line = [i + 1 for i, s in enumerate(text.splitlines()) if s.startswith(marker[0])][marker[1]]
    assert msg.startswith(f"{bad}:{line}: ") and key in msg and "\n" not in msg, msg
    assert cli.main(["car-curves", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and key in err


def test_hardpoints_that_make_no_mechanism(tmp_path):
    text = _edit(built_in_car_path("sedan").read_text(), "    upper_arm_back: [-0.2500, 0.5100, 0.1100]",
                 "    upper_arm_back: [-0.1000, 0.4700, 0.1050]")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=rf"^{bad}: .*upper_arm_front and upper_arm_back coincide"):
        car_model(load_car(bad))


def test_not_yaml_and_unknown_car():
    with pytest.raises(ConfigError, match=r"^x\.yaml:2: not valid YAML"):
        car_from_text("a: [1,\nb: }", "x.yaml")
    with pytest.raises(ConfigError, match="no built-in car 'coupe'"):
        load_car("car:coupe")

"""Model description: validation names the offending item; files round-trip; summary."""

import numpy as np
import pytest

from evcosim.errors import ModelError
from evcosim.multibody import (Body, Cut, Joint, JointForce, Model, MultibodyError, MultibodySystem,
                               UserForce, load, save)
from evcosim.multibody import examples as ex


def _pend(**joint):
    kw = dict(name="hinge", type="revolute", parent="ground", child="bob", axis=(1, 0, 0))
    kw.update(joint)
    return Model("m", bodies=[Body("bob", 1.0, com=(0, 0, -1))], joints=[Joint(**kw)])


def test_errors_are_model_errors():
    assert issubclass(MultibodyError, ModelError)


def test_unknown_parent_named():
    with pytest.raises(MultibodyError, match="'hinge'.*unknown parent 'nobody'"):
        _pend(parent="nobody")


@pytest.mark.parametrize("axis, msg", [((0, 0, 0), "zero axis"), ((1, 1, 0), "not a unit vector")])
def test_bad_axis_named(axis, msg):
    with pytest.raises(MultibodyError, match=f"joint 'hinge' axis.*{msg}"):
        _pend(axis=axis)


def test_loop_without_cut_named():
    bodies = [Body("a", 1.0), Body("b", 1.0)]
    joints = [Joint("ja", "revolute", "ground", "a"), Joint("jb", "revolute", "a", "b"),
              Joint("jc", "revolute", "ground", "b")]
    with pytest.raises(MultibodyError, match="body 'b' has two input joints.*'jb'.*'jc'.*loop without a cut"):
        Model("loop", bodies=bodies, joints=joints)


def test_cycle_not_reaching_ground():
    bodies = [Body("a", 1.0), Body("b", 1.0)]
    joints = [Joint("ja", "revolute", "b", "a"), Joint("jb", "revolute", "a", "b")]
    with pytest.raises(MultibodyError, match="loop without a cut"):
        Model("cyc", bodies=bodies, joints=joints)


def test_zero_mass_free_body_named():
    with pytest.raises(MultibodyError, match="body 'float'.*free.*zero mass"):
        Model("z", bodies=[Body("float", 0.0, inertia=(1, 1, 1))],
              joints=[Joint("free", "floating", "ground", "float")])


def test_other_validation():
    with pytest.raises(MultibodyError, match="body 'x'.*triangle inequality"):
        Body("x", 1.0, inertia=(1.0, 1.0, 5.0))
    with pytest.raises(MultibodyError, match="unknown type 'hinge'"):
        Joint("j", "hinge", "ground", "b")
    with pytest.raises(MultibodyError, match="cut 'c': unknown body 'ghost'"):
        Model("m", bodies=[Body("b", 1.0)], joints=[Joint("j", "revolute", "ground", "b")],
              cuts=[Cut("c", "spherical", "b", (0, 0, 0), "ghost", (0, 0, 0))])
    with pytest.raises(MultibodyError, match="force 'tau': unknown coordinate 'nope'"):
        Model("m", bodies=[Body("b", 1.0)], joints=[Joint("j", "revolute", "ground", "b")],
              forces=[JointForce("tau", "nope")])
    with pytest.raises(MultibodyError, match="Euler sequence"):
        Joint("s", "spherical", "ground", "b", sequence="zzx")


def test_loops_that_cannot_close():
    m = ex.four_bar()
    bad = Model(m.name, bodies=m.bodies, joints=m.joints, forces=m.forces,
                cuts=[Cut("pin", "revolute", "coupler", (3.0, 0, 0), "rocker", (9.0, 0, 0))],
                independent=m.independent)
    with pytest.raises(MultibodyError, match="cannot close.*pin"):
        MultibodySystem(bad)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_file_round_trip(tmp_path, suffix):
    for m in (ex.four_bar(), ex.car_rig()):
        path = tmp_path / f"model{suffix}"
        save(m, path)
        m2 = load(path)
        assert m2 == m
        s1, s2 = MultibodySystem(m), MultibodySystem(m2)
        np.testing.assert_array_equal(s1.p, s2.p)
        dy1 = s1.problem().f()(0.0, s1.y0)
        dy2 = s2.problem().f()(0.0, s2.y0)
        np.testing.assert_array_equal(dy1, dy2)


def test_load_names_the_file_and_key(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nbodies:\n  - {name: b, mass: 1, colour: red}\njoints: []\n")
    with pytest.raises(MultibodyError, match="bad.yaml.*body 'b': unknown keys \\['colour'\\]"):
        load(path)


def test_user_force_cannot_be_saved(tmp_path):
    m = Model("m", bodies=[Body("b", 1.0, inertia=(1, 1, 1))],
              joints=[Joint("j", "revolute", "ground", "b")],
              forces=[UserForce("drag", "b", lambda *a: (np.zeros(3), np.zeros(3)))])
    with pytest.raises(MultibodyError, match="'drag' is a Python callback"):
        save(m, tmp_path / "m.yaml")


def test_summary_lists_everything():
    s = MultibodySystem(ex.car_rig())
    text = s.summary()
    assert "bodies       17" in text
    assert "coordinates  30 (tree), independent 14, dependent 16" in text
    assert "tierod3 (distance, 1)" in text
    assert text.count("independent") >= 14
    s4 = MultibodySystem(ex.four_bar())
    assert "redundant: pin[2], pin[3], pin[4]" in s4.summary()

"""Hostile model files: every wrong type, non-finite number, duplicated key and
undecodable byte is one MultibodyError naming the file (and line), the item and the key."""

import json

import pytest

from evcosim.errors import ModelError
from evcosim.multibody import MultibodySystem
from evcosim.multibody.model import MultibodyError, load

GOOD = """name: m
bodies:
  - name: arm
    mass: 1.0
    com: [0, 0, -0.5]
    inertia: [0.1, 0.1, 0.01]
joints:
  - name: hinge
    type: revolute
    parent: ground
    child: arm
    axis: [1, 0, 0]
    q0: [0.1]
forces:
  - type: spring
    name: cord
    body_a: arm
    point_a: [0, 0, -1]
    body_b: ground
    point_b: [0, 0, -2]
    stiffness: 10.0
    free_length: 0.5
  - type: joint_spring
    name: js
    coordinate: hinge
    stiffness: 1.0
"""


def test_the_base_file_loads(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(GOOD)
    m = load(path)
    assert m.body("arm").mass == 1.0 and m.forces[0].stiffness == 10.0
    MultibodySystem(m)


# (edit of the base file, what the message must name, the line it must name or None)
CASES = [
    (("mass: 1.0", "mass: heavy"), ["body 'arm' mass", "'heavy'"], 4),
    (("inertia: [0.1, 0.1, 0.01]", "inertia: big"), ["body 'arm' inertia", "'big'"], 6),
    (("inertia: [0.1, 0.1, 0.01]", "inertia: [[0.1, 0], [0, 0.1, 0], [0, 0, 0.01]]"),
     ["body 'arm' inertia", "ragged"], 6),
    (("com: [0, 0, -0.5]", "com: [0, 0]"), ["body 'arm' com", "3 finite numbers"], 5),
    (("com: [0, 0, -0.5]", "com: [0, '1', 0]"), ["body 'arm' com", "expected numbers"], 5),
    (("mass: 1.0", "mass: .nan"), ["body 'arm' mass", "finite"], 4),
    (("mass: 1.0", "mass: true"), ["body 'arm' mass"], 4),
    (("q0: [0.1]", "q0: abc"), ["joint 'hinge' q0", "'abc'"], 13),
    (("q0: [0.1]", "q0: [0.1, 0.2]"), ["joint 'hinge'", "q0 has 2 values"], 13),
    (("axis: [1, 0, 0]", "axis: x"), ["joint 'hinge' axis"], 12),
    (("type: revolute", "type: [revolute]"), ["joint 'hinge'", "unknown type"], 8),
    (("parent: ground", "parent: 3"), ["joint 'hinge' parent"], 10),
    (("stiffness: 10.0", "stiffness: stiff"), ["spring 'cord' stiffness", "'stiff'"], 21),
    (("stiffness: 10.0", "stiffness: .nan"), ["spring 'cord' stiffness", "finite"], 21),
    (("stiffness: 10.0", "stiffness: .inf"), ["spring 'cord' stiffness", "finite"], 21),
    (("stiffness: 10.0", "stiffness: -5"), ["spring 'cord' stiffness", ">= 0"], 21),
    (("free_length: 0.5", "free_length: .nan"), ["spring 'cord' free_length"], 22),
    (("free_length: 0.5", "free_length: 0.5\n    force_table: [[0.0, 1.0]]"),
     ["spring 'cord' force_table", "two rows"], 23),
    (("free_length: 0.5", "free_length: 0.5\n    force_table: [[0.0, 1.0], [5.0]]"),
     ["spring 'cord' force_table", "equal-length"], 23),
    (("free_length: 0.5", "free_length: 0.5\n    damping_table: [[0.0, x], [1, 2]]"),
     ["spring 'cord' damping_table", "expected numbers"], 23),
    (("stiffness: 1.0\n", "stiffness: 1.0\n    damping: .inf\n"), ["joint spring 'js' damping", "finite"], 27),
    (("coordinate: hinge", "coordinate: 7"), ["joint spring 'js' coordinate"], 25),
    (("forces:\n", "forces: [spring]\nunused:\n"), ["force #1", "'spring'"], None),
    (("forces:\n", "forces: spring\nunused:\n"), ["forces", "expected a list"], None),
    (("bodies:\n", "gravity: down\nbodies:\n"), ["gravity", "'down'"], None),
    (("    mass: 1.0\n", "    mass: 1.0\n    mass: 2.0\n"), ["duplicate key 'mass'", "first on line 4"], 5),
    (("name: m\n", "name: m\nname: n\n"), ["duplicate key 'name'"], 2),
    (("    child: arm\n", ""), ["joint 'hinge'", "missing keys ['child']"], 8),
    (("forces:\n", "driven:\n  - coordinate: hinge\n    kind: harmonic\n    amplitude: big\nforces:\n"),
     ["driven coordinate 'hinge' amplitude", "'big'"], 17),
    (("forces:\n", "driven:\n  - coordinate: hinge\n    kind: table\n    t: [0, 1]\n    values: [0, .inf]\n"
      "forces:\n"), ["driven coordinate 'hinge' values", "finite"], 18),
    (("forces:\n", "cuts:\n  - name: rod\n    type: distance\n    body_a: arm\n    point_a: [0, 0, 0]\n"
      "    body_b: ground\n    point_b: [0, 0, 1]\n    length: .nan\nforces:\n"), ["cut 'rod' length", "finite"], 21),
    (("forces:\n", "cuts:\n  - name: rod\n    type: distance\n    body_a: arm\n    point_a: [0, 0, 0]\n"
      "    body_b: ground\n    point_b: [0, 0, 1]\n    length: 1\n    axis_a: [a, b, c]\nforces:\n"),
     ["cut 'rod' axis_a", "expected numbers"], 22),
    (("forces:\n", "output_bodies: arm\nforces:\n"), ["output_bodies", "expected a list"], None),
]


def _expect(exc, path, names, line):
    msg = str(exc.value)
    assert isinstance(exc.value, ModelError)
    assert len(msg.splitlines()) == 1, msg
    assert msg.startswith(str(path)), msg
    if line is not None:
        assert msg.startswith(f"{path}:{line}:"), msg
    for n in names:
        assert n in msg, msg


@pytest.mark.parametrize("edit, names, line", CASES)
def test_bad_yaml_model_is_one_line_naming_file_item_and_key(tmp_path, edit, names, line):
    old, new = edit
    assert old in GOOD
    path = tmp_path / "bad.yaml"
    text = GOOD.replace(old, new, 1)
    if "unused:" in new:      # the forces list replaced by a scalar: drop its old items
        text = text[:text.index("unused:")]
    path.write_text(text)
    with pytest.raises(MultibodyError) as exc:
        load(path)
    _expect(exc, path, names, line)


def test_json_duplicates_and_non_finite_numbers(tmp_path):
    path = tmp_path / "m.json"
    path.write_text('{"name": "m", "name": "n", "bodies": [], "joints": []}')
    with pytest.raises(MultibodyError) as exc:
        load(path)
    _expect(exc, path, ["duplicate key 'name'"], None)
    path.write_text(json.dumps({"name": "m", "bodies": [{"name": "b", "mass": float("nan")}], "joints": []}))
    with pytest.raises(MultibodyError) as exc:
        load(path)
    _expect(exc, path, ["body 'b' mass", "finite"], None)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
@pytest.mark.parametrize("data, line", [
    (GOOD.encode().replace(b"name: m", b"name: m # caf\xe9"), 1),      # a latin-1 comment
    (b"name: m\n" + bytes(range(256)), 3),          # binary (byte 10 ends line 2)
])
def test_undecodable_model_file(tmp_path, suffix, data, line):
    path = tmp_path / f"bin{suffix}"
    path.write_bytes(data)
    with pytest.raises(MultibodyError) as exc:
        load(path)
    _expect(exc, path, ["not UTF-8", "byte 0x"], line)


def test_missing_model_file(tmp_path):
    with pytest.raises(MultibodyError) as exc:
        load(tmp_path / "none.yaml")
    _expect(exc, tmp_path / "none.yaml", ["cannot read"], None)

"""SI definitions of unit strings (FMI UnitDefinitions), against hand-derived
exponents and factors."""

import math

import pytest

from evcosim.errors import ModelError
from evcosim.fmi.si import base_unit, base_unit_attributes


@pytest.mark.parametrize("unit, exps, factor", [
    ("-", {}, 1.0),
    ("N m", {"kg": 1, "m": 2, "s": -2}, 1.0),
    ("V^2", {"kg": 2, "m": 4, "s": -6, "A": -2}, 1.0),
    ("rad/s", {"rad": 1, "s": -1}, 1.0),
    ("1/s", {"s": -1}, 1.0),
    ("m/s^2", {"m": 1, "s": -2}, 1.0),
    ("W/V", {"A": 1}, 1.0),                       # power over voltage is a current
    ("kWh", {"kg": 1, "m": 2, "s": -2}, 3.6e6),
    ("km/h", {"m": 1, "s": -1}, 1 / 3.6),
    ("rpm", {"rad": 1, "s": -1}, 2 * math.pi / 60),
    ("N m s/rad", {"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0),
])
def test_base_units(unit, exps, factor):
    e, f = base_unit(unit)
    assert e == exps
    assert f == pytest.approx(factor, rel=1e-15)


def test_attributes_and_refusals():
    assert base_unit_attributes("km/h") == {"m": "1", "s": "-1", "factor": repr(1 / 3.6)}
    assert base_unit_attributes("-") == {}
    for bad in ("furlong", "m/", "N m^x"):
        with pytest.raises(ModelError, match="unit"):
            base_unit(bad)

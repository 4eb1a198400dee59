"""Battery management (``[bms]``): the derating law against the smoothstep computed
here, and runs where the pack's limits bind."""

import numpy as np
import pytest

from evcosim.components import battery, bms
from evcosim.errors import ConfigError
from evcosim.simulate import simulate


def smooth(x):
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@pytest.mark.parametrize("soc, U_f, I_f", [(0.9, 330.0, 50.0), (0.25, 330.0, 50.0), (0.9, 305.0, 50.0),
                                           (0.9, 330.0, 190.0), (0.12, 300.0, 199.0), (0.05, 250.0, 300.0)])
def test_the_derating_factor_is_the_least_of_the_three_smoothsteps(soc, U_f, I_f):
    c = dict(bms.SCHEMA.defaults(), soc_derate_start=0.3, U_min_cell_V=3.4, I_max_A=200.0)
    b = dict(battery.SCHEMA.defaults(), soc_min=0.1)
    sub = bms.build(c, b, U0=330.0)
    v = np.zeros(2)
    sub.outputs_fn(0.0, np.array([U_f, I_f]), np.array([0.8, soc, 0.0, 0.0]), sub.params, v)
    k = min(smooth((soc - 0.1) / 0.2), smooth((U_f / 88 - 3.4) / 0.1), smooth((200.0 - I_f) / 20.0))
    assert v[1] == pytest.approx(k, rel=1e-12, abs=1e-15) and v[0] == pytest.approx(0.8 * k, rel=1e-12, abs=1e-15)


def test_without_limits_the_powertrain_has_no_battery_management():
    r = simulate("full-throttle", ["scenario.t_end_s=1"])
    assert not any(c.startswith("powertrain.U_f") or c == "powertrain.derate" for c in r.columns)
    assert not r.summary["warnings"]


def test_the_map_drive_holds_the_current_limit_and_says_so():
    """Full throttle with the map drive (its torque follows the request at once) and
    I_max = 120 A: the pack current never passes 120 A and reaches the fade band
    (108 A); without the limit it reaches 184 A; the summary warns; the audit closes."""
    free = simulate("full-throttle", ["powertrain.motor=map"])
    r = simulate("full-throttle", ["powertrain.motor=map", "bms.I_max_A=120"])
    assert free["powertrain.I_batt"].max() > 150.0
    assert 108.0 < r["powertrain.I_batt"].max() <= 120.0
    assert any("derated the torque request" in w for w in r.summary["warnings"])
    assert r.summary["energy_audit"]["relative_residual"] < 1e-4
    assert r.summary["figures"]["t_0_50kmh_s"] > free.summary["figures"]["t_0_50kmh_s"]


def test_the_dc_drive_holds_the_voltage_limit_after_the_measurements_lag():
    """The DC machine's armature current answers a pedal step within milliseconds,
    faster than the 0.1 s measurement: after 0.5 s the terminal voltage stays above
    3.4 V per cell (without the limit it falls to 2.4 V)."""
    free = simulate("full-throttle")
    r = simulate("full-throttle", ["bms.U_min_cell_V=3.4"])
    assert (free["powertrain.U_batt"] / 88).min() < 2.5
    after = r.t > 0.5
    assert (r["powertrain.U_batt"][after] / 88).min() >= 3.4


def test_a_derating_start_below_the_soc_limit_is_refused():
    with pytest.raises(ConfigError) as e:
        simulate("full-throttle", ["bms.soc_derate_start=0.05", "battery.soc_min=0.1"])
    assert e.value.key == "bms.soc_derate_start"

"""Cycles back to back and the range scenario (UDDS and HWFET until the pack's lower
SOC limit), against answers computed here from the cycle tables and the pack data."""

import numpy as np
import pytest

from evcosim.components import battery
from evcosim.cycles import load_cycle, load_sequence
from evcosim.errors import ConfigError
from evcosim.simulate import simulate


def test_a_sequence_joins_its_cycles_one_step_apart_and_repeats():
    u, h = load_cycle("udds"), load_cycle("hwfet")
    seq = load_sequence("udds+hwfet", 2)
    t_h = u.t[-1] + 1.0                          # HWFET starts one of its 1 s steps after UDDS ends
    t_u2 = t_h + h.t[-1] + 1.0
    expected_t = np.concatenate([u.t, h.t + t_h, u.t + t_u2, h.t + t_u2 + u.t[-1] + 1.0])
    np.testing.assert_array_equal(seq.t, expected_t)
    np.testing.assert_array_equal(seq.v, np.concatenate([u.v, h.v, u.v, h.v]))
    assert [s[0] for s in seq.segments] == ["udds", "hwfet", "udds", "hwfet"]
    assert seq.segments[1][1:] == (t_h, t_h + h.t[-1]) and seq.name == "udds+hwfetx2"
    assert load_sequence("udds").segments == ()              # one cycle once: as before


@pytest.mark.parametrize("spec, words", [("udds+", "empty name"), ("udds+nosuch", "nosuch")])
def test_a_bad_sequence_is_refused(spec, words):
    with pytest.raises(ConfigError, match=words) as e:
        simulate("cycle", [f"driver.cycle={spec}"])
    assert e.value.key == "driver.cycle"


@pytest.fixture(scope="module")
def range_run():
    r = simulate("range")
    assert r.status == "stopped" and "soc_min" in r.message, r.message
    return r


def test_the_range_ends_at_the_lower_soc_limit_having_drawn_the_ocv_integral(range_run):
    """Whatever the path of the SOC (regeneration moves it back up), the chemical
    energy drawn is Q int_{soc_min}^{soc0} Uoc dSOC: the closed-form integral of the
    pack's piecewise-linear OCV table, to 1e-6."""
    r = range_run
    b = r.summary["parameters"]["battery"]
    pk = battery.pack_values(b)
    assert r["powertrain.SOC"][-1] == pytest.approx(b["soc_min"], abs=1e-8)
    soc = np.unique(np.r_[pk["ocv_soc"], b["soc_min"], b["soc0"]])
    soc = soc[(soc >= b["soc_min"]) & (soc <= b["soc0"])]
    e_chem = pk["Q0_Ah"] * 3600.0 * np.trapezoid(np.interp(soc, pk["ocv_soc"], pk["ocv_V"]), soc)
    assert r["powertrain.E_chem"][-1] == pytest.approx(e_chem, rel=1e-6)


def test_the_cycles_driven_add_up_to_the_range(range_run):
    """Each finished cycle's distance is the cycle table's (trapezoid of its speeds)
    within 0.1 % (the driver's tracking); the rows add up to the range and to the
    battery's terminal energy; the last cycle is unfinished."""
    f = range_run.summary["figures"]
    rows = f["cycles_driven"]
    assert [c["cycle"] for c in rows[:4]] == ["udds", "hwfet", "udds", "hwfet"]
    for c in rows[:-1]:
        cyc = load_cycle(c["cycle"])
        assert c["finished"] and c["distance_km"] == pytest.approx(np.trapezoid(cyc.v, cyc.t) / 1e3, rel=1e-3)
    assert not rows[-1]["finished"]
    assert sum(c["distance_km"] for c in rows) == pytest.approx(f["range_km"], rel=1e-9)
    e = range_run["powertrain.E_term_out"][-1] - range_run["powertrain.E_term_in"][-1]
    assert sum(c["energy_use_Wh_per_km"] * c["distance_km"] for c in rows) * 3600.0 == pytest.approx(e, rel=1e-9)
    assert f["range_km"] == pytest.approx(f["distance_km"], rel=1e-12)


def test_a_run_that_does_not_reach_the_limit_has_no_range():
    r = simulate("range", ["driver.repeat=1"])
    assert r.status == "success"
    assert r.summary["figures"]["range_km"] is None and len(r.summary["figures"]["cycles_driven"]) == 2
    assert r.summary["figures"]["range_end"] is None


def test_the_command_line_prints_the_range_and_each_cycle(tmp_path, capsys):
    from evcosim.cli import main
    assert main(["run", "range", "--out", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "range" in out and "103.7 km" in out and "soc_min" in out
    assert out.count("udds ") >= 4 and "hwfet (unfinished)" in out


def test_the_trace_criterion_finds_the_first_five_seconds_five_kmh_below():
    from evcosim.results.record import trace_lost_at
    t = np.arange(0.0, 100.0, 0.5)
    target = np.full(t.size, 50.0)
    speed = target.copy()
    speed[(t >= 10) & (t < 14)] = 44.0            # 4 s below: not yet lost
    speed[t >= 30] = 44.9                         # lost from 30 s: 5 s later
    assert trace_lost_at(t, speed, target) == 35.0
    assert trace_lost_at(t, target - 4.9, target) is None


def test_with_soc_derating_the_range_ends_where_the_car_loses_the_trace(range_run):
    """bms.soc_derate_start = 0.2: the car slows as the pack nears its limit, so the
    range ends where it has run more than 5 km/h below the trace for 5 s, before the
    SOC limit's range without derating; the columns confirm the 5 s below."""
    r = simulate("range", ["bms.soc_derate_start=0.2"])
    f = r.summary["figures"]
    assert f["range_end"] == "trace" and f["range_km"] < range_run.summary["figures"]["range_km"]
    i = int(np.argmin(np.abs(r["vehicle.s"] - r["vehicle.s"][0] - 1e3 * f["range_km"])))
    last5 = (r.t > r.t[i] - 5.0) & (r.t <= r.t[i])
    assert np.all(r["vehicle.V"][last5] * 3.6 < r["driver.v_target"][last5] * 3.6 - 5.0)
    assert r["powertrain.SOC"][i] < 0.2

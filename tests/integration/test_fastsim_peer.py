"""evcosim's road-load energies on UDDS and HWFET against FASTSim's, the road load
matched (:mod:`evcosim.peers.fastsim`). FASTSim is a backward-facing tool written
elsewhere: its car follows the cycle exactly and books the road load per 1 s step;
evcosim's driver follows the cycle through the pedals and the road load is
integrated along the speed that results."""

import numpy as np
import pytest

pytest.importorskip("fastsim")

from evcosim.cycles import load_cycle  # noqa: E402
from evcosim.peers import fastsim as peer  # noqa: E402
from evcosim.scenarios.build import build_model  # noqa: E402
from evcosim.simulate import simulate  # noqa: E402

ROAD = build_model("cycle").config["vehicle"]


@pytest.fixture(scope="module", params=["udds", "hwfet"])
def fastsim_run(request):
    cyc = load_cycle(request.param)
    return request.param, cyc, peer.run(ROAD, cyc)


def test_fastsim_books_the_road_load_by_its_documented_step_law(fastsim_run):
    """P_rr = m g_F Crr vbar with g_F = 9.8 m/s^2, P_drag = 1/2 rho_F Cd A vbar^3 with
    one rho_F for every step: the law the matched overrides rest on."""
    name, cyc, sd = fastsim_run
    h = sd.to_dict()["veh"]["history"]
    v = np.asarray(h["speed_ach_meters_per_second"])
    assert np.array_equal(v, cyc.v)                    # FASTSim met the trace exactly
    vbar = 0.5 * (v[1:] + v[:-1])
    p_rr = np.asarray(h["pwr_rr_watts"])[1:]
    np.testing.assert_allclose(p_rr, ROAD["mass_kg"] * peer.G_FASTSIM * ROAD["f0"] * vbar, rtol=1e-12, atol=1e-9)
    rho = peer.air_density(sd)
    p_drag = np.asarray(h["pwr_drag_watts"])[1:]
    np.testing.assert_allclose(p_drag, 0.5 * rho * ROAD["Cx"] * ROAD["frontal_area_m2"] * vbar ** 3,
                               rtol=1e-12, atol=1e-9)


def test_road_load_energies_agree_with_fastsim(fastsim_run):
    """Aerodynamic and rolling-resistance work within 0.5 % of FASTSim's, the
    distance within 0.1 % (measured: aero -0.19 % on UDDS, -0.01 % on HWFET;
    rolling and distance within 0.006 %). The rolling tyre follows the same trace
    (tests/unit/test_rolling_tyre.py) and agrees alike (docs/validation.md)."""
    name, cyc, sd = fastsim_run
    ref = peer.energies(sd)
    r = simulate("cycle", peer.matched_overrides(sd) + [f"driver.cycle={name}"])
    assert r.ok, r.message
    assert r["vehicle.E_aero"][-1] == pytest.approx(ref["aero"], rel=5e-3)
    assert r["vehicle.E_roll"][-1] == pytest.approx(ref["rolling"], rel=5e-3)
    assert r["vehicle.s"][-1] == pytest.approx(ref["distance"], rel=1e-3)


def test_a_road_load_fastsim_cannot_take_is_refused():
    with pytest.raises(ValueError, match="vehicle.fv"):
        peer.vehicle(dict(ROAD, fv=1e-5))

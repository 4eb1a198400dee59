"""The energy audit at the integration's own accuracy: where the integration allows
it (fixed-step RK4, CVODE at rtol 1e-12) the books close to round-off or to
1e-9, so a term missing from them, however small (the motor's magnetic energy,
the bench shaft's kinetic energy, a converter loss), shows.

Limits are the tests' own, each a measured figure times a stated factor (see
tests/_audit.py for the measurements behind the general limits).
"""

import pytest

from _audit import check_audit
from evcosim.simulate import simulate

# scenario -> overrides keeping the run short enough for a 1e-4 s fixed step
SHORT = {"bench": [], "full-throttle": [], "pedal-cycle": [], "cycle": ["scenario.t_end_s=60"]}

# RK4 at h = 1e-4 s: measured 1.1e-14 to 2.1e-14 of the throughput (round-off
# over 1e5 to 6e5 steps); limit 1e-12, 50 times the worst
RK4_LIMIT = 1e-12

# cvode-bdf at rtol 1e-12, atol 1e-5 (x the states' scales): measured
# bench 1.9e-10, pedal-cycle 4.1e-10, cycle (100 s) 1.06e-9; limits 5 times each,
# rounded up. Full-throttle scatters at this tolerance with the smallest change of the
# run (the state vector's order, the initial SOC): over soc0 = 1, 0.99, 0.95, 0.9, 0.8
# and two orders of the powertrain's states the whole balance measured 2.7e-11 to
# 3.3e-10 and the subsystems' own up to 5.2e-10; limit 2e-9, 4 times the worst
CVODE_LIMIT = {"bench": 1e-9, "full-throttle": 2e-9, "pedal-cycle": 3e-9, "cycle": 6e-9}


@pytest.mark.parametrize("name", list(SHORT))
def test_audit_closes_to_round_off_with_fixed_step_rk4(name):
    r = simulate(name, SHORT[name], method="rk4", h=1e-4)
    assert r.status == "success", r.message
    au = check_audit(r, RK4_LIMIT)
    assert au["throughput_J"] > 1e5


@pytest.mark.parametrize("name", list(SHORT))
def test_audit_closes_at_tight_cvode_tolerance(name):
    over = ["scenario.t_end_s=100"] if name == "cycle" else []
    r = simulate(name, over, method="cvode-bdf", rtol=1e-12, atol=1e-5)
    assert r.status == "success", r.message
    check_audit(r, CVODE_LIMIT[name])


def test_the_smallest_booked_terms_are_far_above_the_tight_limit():
    """The tight limit is meaningful only if dropping a small term breaks it: the
    motor's magnetic energy change on the launch and the bench shaft's kinetic
    energy are each below 0.1 % of the throughput (the old test limit: measured
    4.1e-4 and 9.1e-4) yet orders of magnitude above the tight limits."""
    ft = simulate("full-throttle", method="rk4", h=1e-4).summary["energy_audit"]
    mag = abs(ft["terms_J"]["powertrain: motor magnetic energy change"]) / ft["throughput_J"]
    assert RK4_LIMIT * 1e3 < mag < 1e-3
    b = simulate("bench", method="rk4", h=1e-4).summary["energy_audit"]
    kin = abs(b["terms_J"]["bench: shaft kinetic energy change"]) / b["throughput_J"]
    assert RK4_LIMIT * 1e3 < kin < 1e-3

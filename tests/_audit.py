"""Energy-audit limits of the tests' own, and the check every simulating test gets.

The limits are measured, not taken from the source's warning constant (which
flags user runs at 1e-3 and may change for its own reasons). A run's residual
must satisfy |residual| <= rel x throughput + abs_J (results/audit.py), with
(rel, abs_J) from :func:`integration_limit`, measured on the built-in scenarios
(bench, full-throttle, pedal-cycle, cycle; 1 s up to the whole UDDS):

* RK4, fixed step h <= 1e-4 s: 1.1e-14 to 2.1e-14 of the throughput (round-off);
  limit 1e-12. h = 2e-4 and 5e-4 s: up to 7.0e-7 (bench); limit 3e-6. Up to
  h = 2e-3 s (the tyre mode's stability limit is near 1e-3 s): up to 6.9e-3;
  limit 2e-2. Beyond: none claimed.
* Adaptive integrators (cvode-bdf over rtol 1e-3 ... 1e-12 and atol 1 ... 1e-6;
  all 13 integrators at the defaults): the residual follows rtol where atol is
  small (worst 1.7e-2 at rtol 1e-3, the whole UDDS) and floors at an absolute
  figure set by atol where it is not (the energy states' absolute scale is
  1 J): worst 181 J at atol 1 (UDDS, 9e6 J throughput), 1.4 J at atol 1e-2,
  1.1e-3 J at atol 1e-6. Limit rel = 30 rtol, abs_J = 300 J x atol^0.8, at
  least 1.7 times every measured figure. The tight audit test
  (test_audit_tight.py) sets its own, tighter limits.

Each subsystem's own balance (with its power bond) must close to the same
limit. In a weak run each unit's integrator restarts at every communication
point, which costs a little each time (0.5 J x atol^(2/3) per restart allowed,
twice the measured figure, see :func:`limit_for`). Weak coupling also adds the
power-bond mismatch of the co-simulation (the axle work the powertrain
delivered minus what the vehicle received, reported as
``coupling.bond_energy_residual_J``): the whole-car residual less that mismatch
must close to the units' integration limit.
"""

from __future__ import annotations

import math

# RK4: (largest fixed step [s], relative limit)
RK4_LIMITS = ((1e-4 * (1 + 1e-9), 1e-12), (5e-4 * (1 + 1e-9), 3e-6), (2e-3 * (1 + 1e-9), 2e-2))


def integration_limit(method: str, rtol: float | None, atol: float | None,
                      h: float | None) -> tuple[float, float] | None:
    """(rel, abs_J) audit limit for a run of ``method`` at these settings (None:
    no limit is claimed, as for RK4 beyond its stability limit)."""
    if method == "rk4":
        for h_max, limit in RK4_LIMITS:
            if h is not None and h <= h_max:
                return limit, 0.0
        return None
    rtol = 1e-6 if rtol is None else rtol
    atol = 1.0 if atol is None else atol
    return 30.0 * rtol, 300.0 * atol ** 0.8


def unit_methods(result) -> list[str]:
    """The integrators that ran: one for a tight run, one per unit for a weak one."""
    c = result.summary.get("coupling")
    if c:
        return [u["method"] for u in c["units"].values()]
    return [result.summary["solver"]["method"]]


def limit_for(result, options) -> tuple[float, float] | None:
    """The loosest limit over the integrators that ran (weak units share the
    [solver] options; an RK4 unit steps once per communication step)."""
    limits = []
    c = result.summary.get("coupling")
    for m in unit_methods(result):
        h = options.h
        if m == "rk4" and c:
            h = c.get("H_max_used_s") or c["macro_step_s"]
        limits.append(integration_limit(m, options.rtol, options.atol, h))
    if any(x is None for x in limits):
        return None
    rel, abs_J = max(x[0] for x in limits), max(x[1] for x in limits)
    if c:
        # each unit restarts its integrator at every communication point (and at
        # every repeated or rejected step): measured 2.4e-5 J per restart at
        # atol 1e-6 and 0.25 J at atol 1 (pedal-cycle, full-throttle), growing
        # with the count; allowed twice that, 0.5 J x atol^(2/3) per restart
        atol = 1.0 if options.atol is None else options.atol
        restarts = c["macro_steps"] * max(c["rates"].values()) + c.get("iterations", 0) + \
            c.get("rejected_steps", 0)
        abs_J += restarts * 0.5 * atol ** (2.0 / 3.0)
    return rel, abs_J


def check_audit(result, rel: float, abs_J: float = 0.0) -> dict:
    """Assert the run's audit closes to rel x throughput + abs_J: the whole car
    (less the co-simulation's bond mismatch) and each subsystem. Returns the audit."""
    au = result.summary["energy_audit"]
    assert au, "the run booked no energy"
    thr = au["throughput_J"]
    bound = rel * thr + abs_J
    residual = au["residual_J"]
    c = result.summary.get("coupling")
    if c and c.get("bond_energy_residual_J") is not None:
        # the vehicle received E_drive, the powertrain delivered E_axle_out:
        # their difference is the coupling's, not the integration's
        residual = residual + c["bond_energy_residual_J"]
    what = f"test limit {rel:.1e} of the {thr:.4g} J throughput + {abs_J:.2g} J"
    assert math.isfinite(residual) and abs(residual) <= bound, \
        f"energy audit residual {residual:.4g} J ({abs(residual) / max(thr, 1e-300):.2e}) exceeds the {what}"
    for sub, res in au["per_subsystem_residual_J"].items():
        assert abs(res) <= bound, f"{sub}: own energy balance off by {res:.4g} J, beyond the {what}"
    return au

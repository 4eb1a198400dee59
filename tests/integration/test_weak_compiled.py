"""The compiled master loop gives the Python loop's answer, bit for bit.

Both run the same scheme with the same arithmetic in the same order, so every
column, every coupling figure and every integrator count must be equal, across
the schemes, orders, sequences, restart modes, multirate, NEPCE, both adaptive
step controls and stops.
"""

import warnings
from unittest import mock

import numpy as np
import pytest

from evcosim.coupling.weak import compiled
from evcosim.coupling.weak.master import CouplingWarning, Master
from evcosim.simulate import simulate

SHORT = ["scenario.t_end_s=16", "scenario.output_step_s=0.05", 'scenario.coupling="weak"']

CASES = {
    "gauss-seidel k=2": [],
    "gauss-seidel k=1 auto": ["coupling.order=1", 'coupling.gs_order="auto"'],
    "jacobi k=0": ['coupling.scheme="jacobi"', "coupling.order=0"],
    "jacobi k=2 restart always": ['coupling.scheme="jacobi"', 'coupling.restart="always"'],
    "iterated, gauss-seidel inner": ['coupling.scheme="iterated"', 'coupling.inner="gauss-seidel"',
                                     "coupling.macro_step_s=0.1"],
    "iterated, 1 iteration at most": ['coupling.scheme="iterated"', "coupling.max_iterations=1",
                                       "coupling.iteration_tol=1e-12", "coupling.atol=1e-9",
                                       "coupling.macro_step_s=0.1"],
    "nepce": ["coupling.nepce=true", "coupling.order=0", "coupling.macro_step_s=0.05"],
    "multirate, restart never": ["coupling.powertrain_rate=3", 'coupling.restart="never"',
                                 "coupling.macro_step_s=0.1"],
    "no breakpoints": ["coupling.breakpoints=false", "coupling.macro_step_s=0.12"],
    "adaptive defect": ['coupling.adaptive="defect"', "coupling.macro_step_s=0.001", "coupling.rtol=1e-4"],
    "adaptive richardson": ['coupling.adaptive="richardson"', "coupling.order=1", "coupling.H_max_s=0.2",
                            "coupling.macro_step_s=0.001", "coupling.rtol=1e-5", "coupling.atol=0.01"],
    "adaptive from a 1 s step": ['coupling.adaptive="defect"', "coupling.macro_step_s=1.0", "coupling.rtol=3e-8"],
    "adaptive, at the lower limit": ['coupling.adaptive="defect"', "coupling.H_min_s=0.05",
                                     "coupling.macro_step_s=0.1", "coupling.rtol=1e-9"],
}


def both(name, settings):
    """The run with the compiled and with the Python loop (checked to be the ones
    that ran); the warnings each gave must be the same too."""
    out = []
    for flag in ("true", "false"):
        with warnings.catch_warnings(record=True) as seen, \
                mock.patch.object(compiled, "run", wraps=compiled.run) as loop:
            warnings.simplefilter("always", CouplingWarning)
            out.append(simulate(name, settings + [f"coupling.compiled={flag}"]))
        assert loop.called == (flag == "true")
        out[-1].seen = [str(w.message) for w in seen if w.category is CouplingWarning]
    assert out[0].seen == out[1].seen
    return out


def assert_same(fast, slow):
    assert fast.status == slow.status and fast.message == slow.message
    assert np.array_equal(fast.t, slow.t)
    for k in slow.columns:
        assert np.array_equal(fast[k], slow[k], equal_nan=True), k
    assert counts(fast.summary["coupling"]) == counts(slow.summary["coupling"])


def counts(block: dict) -> dict:
    """The coupling summary without its wall times (which no test compares)."""
    return {k: counts(v) if isinstance(v, dict) else v for k, v in block.items()
            if not k.endswith("wall_time_s")}


@pytest.mark.parametrize("case", CASES)
def test_compiled_loop_equals_the_python_loop(case):
    fast, slow = both("pedal-cycle", SHORT + CASES[case])
    assert_same(fast, slow)
    if case.startswith("adaptive"):
        assert fast.summary["coupling"]["rejected_steps"] > 0
    if case.endswith("1 s step"):   # the history tables, sized for 1 s steps, had to grow
        assert fast.summary["coupling"]["macro_steps"] > 2 * 16 + 40
    if case.endswith("lower limit"):
        assert any("lower limit" in w for w in fast.seen)
    if case.startswith("iterated, 1"):
        # reported alike; more than the 64 rows the kernel's table starts with
        assert fast.summary["coupling"]["nonconverged_steps"] > 64 and fast.seen


@pytest.mark.parametrize("name, t_end", [("cycle", 30), ("bench", 5), ("full-throttle", 5)])
def test_compiled_loop_equals_the_python_loop_on_every_scenario(name, t_end):
    fast, slow = both(name, [f"scenario.t_end_s={t_end}", 'scenario.coupling="weak"',
                             "coupling.macro_step_s=0.05"])
    assert fast.ok
    assert_same(fast, slow)


@pytest.mark.parametrize("settings", [
    ["battery.soc0=0.001", "battery.soc_min=0.0", "battery.on_soc_limit=stop"],   # a stop event
    ["motor.Ra_ohm=0.001", "motor.La_H=0.0005"],                                  # a physical limit
])
def test_compiled_loop_stops_where_the_python_loop_does(settings):
    fast, slow = both("full-throttle", settings + ['scenario.coupling="weak"'])
    assert fast.status in ("stopped", "error")
    assert_same(fast, slow)


def masters(**kw):
    """A factory of masters over the pedal-cycle partition with WeakOptions ``kw``."""
    from evcosim.coupling.weak.scenario import build_units, weak_options
    from evcosim.scenarios.build import build_model
    from evcosim.scenarios.loader import load_scenario
    from evcosim.simulate import solver_options

    model = build_model(load_scenario("pedal-cycle", ['scenario.coupling="weak"']))
    opts = solver_options(model.config, model.input_spacing)

    def master(**more):
        units, conns, bonds, atol = build_units(model, opts, "cvode-bdf")
        wo = weak_options(model.config)
        wo.bonds, wo.atol = bonds, atol
        for k, v in {**kw, **more}.items():
            setattr(wo, k, v)
        return Master(units, conns, wo)

    return master, model


@pytest.mark.parametrize("loop", [True, False])
def test_both_loops_report_progress_without_changing_the_result(loop):
    master, model = masters(compiled=loop, H=0.05)
    seen = []
    quiet = master().run(0.0, model.t_end, record_times=model.t_eval)
    with mock.patch.object(compiled, "run", wraps=compiled.run) as kernel:
        told = master().run(0.0, model.t_end, record_times=model.t_eval, progress=seen.append)
    assert kernel.called == loop
    assert np.array_equal(quiet.t, told.t)
    for n in quiet.outputs:
        assert np.array_equal(quiet.outputs[n], told.outputs[n])
    assert 40 <= len(seen) <= 60 and np.all(np.diff(seen) > 0) and seen[-1] < model.t_end


def test_the_compiled_loop_serves_native_cvode_units_only():
    factory, _ = masters()

    def master(**kw):
        m = factory(**kw)
        for u in m.units:
            u.setup(0.0)
        return m

    assert compiled.eligible(master()) and compiled.eligible(master(adaptive="defect"))
    assert not compiled.eligible(master(parallel=True))
    assert not compiled.eligible(master(compiled=False))
    m = master()
    m.units[1]._stepper = None   # not a CVODE stepper
    assert not compiled.eligible(m)


def test_both_loops_stop_alike_at_max_steps_with_partial_results():
    """An adaptive run stops as failed when its macro steps (rejected ones included)
    reach coupling.max_steps; both loops stop at the same step."""
    fast, slow = both("pedal-cycle", SHORT + ['coupling.adaptive="defect"', "coupling.macro_step_s=0.001",
                                              "coupling.rtol=1e-4", "coupling.max_steps=30"])
    assert fast.status == "failed" and "max_steps = 30 communication steps reached" in fast.message
    c = fast.summary["coupling"]
    assert c["macro_steps"] + c["rejected_steps"] == 30
    assert 0.0 < fast.t[-1] < 16.0 and fast.summary["t_reached_s"] < 16.0
    assert_same(fast, slow)


def test_both_loops_stop_alike_at_the_memory_budget_of_the_history(monkeypatch):
    """An adaptive run's history grows with its steps: it stops where the memory
    budget would be exceeded (here set small), as failed, with partial results."""
    monkeypatch.setenv("EVCOSIM_MEMORY_BUDGET_BYTES", "3e5")
    fast, slow = both("pedal-cycle", SHORT + ['coupling.adaptive="defect"', "coupling.macro_step_s=0.001",
                                              "coupling.H_max_s=0.004"])
    assert fast.status == "failed" and "the coupling history's memory budget (3e+05 B" in fast.message
    assert 0.0 < fast.summary["t_reached_s"] < 16.0
    assert_same(fast, slow)

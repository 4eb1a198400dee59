import os
import sys

import pytest

# tests import their compiled test problems from this folder
sys.path.insert(0, os.path.dirname(__file__))

from _audit import check_audit, limit_for  # noqa: E402


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "audit(limit=None, abs_J=0, reason=''): the energy-audit limit of the runs of this test "
        "(limit=None with a reason: no audit check, e.g. a run meant to be inaccurate)")


@pytest.fixture(autouse=True)
def _every_run_closes_its_energy_audit(request, monkeypatch):
    """Every run a test makes through ``run_model`` (``simulate``, the CLI, the
    study) has its energy audit checked after the test, at the limit of its
    integrator and tolerance (tests/_audit.py) or the test's ``audit`` mark.
    Runs that end in a solver failure or a physical-limit error are not checked
    (their last step is not a converged one)."""
    import evcosim.simulate as sim

    real = sim.run_model
    runs = []

    def recording(model, *args, **kwargs):
        # any signature run_model has: the options are read, not replaced
        r = real(model, *args, **kwargs)
        options = kwargs.get("options") or sim.solver_options(model.config, model.input_spacing)
        runs.append((r, options))
        return r

    monkeypatch.setattr(sim, "run_model", recording)
    study = sys.modules.get("evcosim.study")
    if study is not None:
        monkeypatch.setattr(study, "run_model", recording)
    yield
    mark = request.node.get_closest_marker("audit")
    if mark is not None and mark.kwargs.get("limit") is None:
        assert mark.kwargs.get("reason"), "an audit mark without a limit needs a reason"
        return
    for r, options in runs:
        if r.status not in ("success", "stopped") or not r.t.size:
            continue
        limit = (mark.kwargs["limit"], mark.kwargs.get("abs_J", 0.0)) if mark is not None \
            else limit_for(r, options)
        if limit is not None:
            check_audit(r, *limit)

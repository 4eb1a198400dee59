"""The integrator study command on a short run."""

from evcosim.study import format_table, run_study, work_precision_plot


def test_study_ranks_tolerances_and_writes_the_diagram(tmp_path):
    rows, ref = run_study("full-throttle", ["scenario.t_end_s=2.0"], methods=["cvode-bdf", "rk4"],
                          rtols=(1e-3, 1e-8), steps=(1e-4,), repeats=1)
    assert [r.method for r in rows] == ["cvode-bdf", "cvode-bdf", "rk4"]
    loose, tight, rk4 = rows
    assert all(r.status == "success" for r in rows)
    assert tight.error < loose.error            # a tighter tolerance is closer to the reference
    assert rk4.error < 1e-5
    assert 0.9 < tight.oscillation < 1.1        # no chatter against the reference
    table = format_table(rows)
    assert table.count("\n") == 4 and "cvode-bdf" in table
    work_precision_plot(rows, tmp_path / "wp.png")
    assert (tmp_path / "wp.png").stat().st_size > 1000

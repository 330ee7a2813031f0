"""Every quick case of ``tyreroad bench`` runs to the end.

The bench reports a failing case as a row and carries on (so one broken case does not hide the
others' numbers); that leniency also let two cases break silently when the modules they call were
restructured. This test runs the quick cases once and fails on any row that holds an error. It
checks that the cases run, not their speed (speed is never asserted in a test).
"""

import pytest

from tyreroad.pipeline.bench import collect, run_cases


@pytest.mark.slow
def test_every_quick_bench_case_runs():
    cases, problems = collect()
    assert not problems, problems
    rows = run_cases(cases, quick=True)
    failed = {row["name"]: row["error"] for row in rows if "error" in row}
    assert not failed, failed
    ran = [row for row in rows if "skipped" not in row]
    assert len(ran) >= 10, [row["name"] for row in rows]

"""Every case of ``tyreroad bench`` works: registered, runs to the end, gives a row the table and
the JSON file take, with its floor fields.

The bench reports a failing case as a row and carries on (so one broken case does not hide the
others' numbers); that leniency also let two cases break silently when the modules they call were
restructured. This test runs each case's smoke run (:attr:`tyreroad.bench.BenchCase.smoke`: the
case's own code path, the same metrics, on reduced sizes and steps, so the whole bench takes
seconds here instead of minutes) and fails on any row that holds an error. It checks that the
cases work, not their speed (speed is never asserted in a test).
"""

import json
import math

import pytest

from tyreroad.pipeline.bench import MODULES, collect, report_json, run_cases, table


@pytest.mark.slow  # ~10-20 s of CPU: every quick case's smoke run, a worker process among them
def test_every_bench_case_runs_and_gives_a_complete_row():
    cases, problems = collect()
    assert not problems, problems  # every module of MODULES imports and lists CASES
    names = [c.name for c in cases]
    assert len(names) == len(set(names)), names  # --only needs unique names
    assert {c.run.__module__.split(".")[-1] for c in cases} >= {"bench", "bench_rolling"}
    assert len(MODULES) == 5
    # a quick case without a smoke run would be run at full size here: minutes, not seconds
    missing = [c.name for c in cases if not c.slow and c.smoke is None]
    assert not missing, f"give these cases a smoke run (BenchCase(smoke=...)): {missing}"

    rows = run_cases(cases, smoke=True)
    failed = {row["name"]: row["error"] for row in rows if "error" in row}
    assert not failed, failed
    ran = [row for row in rows if "skipped" not in row]
    assert len(ran) >= 10, [row["name"] for row in rows]
    for row in ran:
        assert row["description"] and row["seconds"] > 0, row["name"]
        # the floor fields, where a case counts one: positive and finite
        for key, value in row.items():
            if "floor" in key and value is not None:
                assert isinstance(value, int | float) and math.isfinite(value) and value > 0, (
                    row["name"],
                    key,
                    value,
                )
    with_floor = {r["name"] for r in ran if r.get("floor_seconds") is not None}
    assert {
        "greens-standard",
        "solver.time_20x20_all_active",
        "solver.time_20x20_partial",
    } <= with_floor
    block = next(r for r in ran if r["name"] == "rolling.block_20x20")
    assert block["fraction_of_floor"] > 0 and block["compiled_steps_per_second"] > 0

    # the table has one line per case (and the header), the JSON file reads back the same rows
    text = table(rows).splitlines()
    assert len(text) == 2 + len(rows) and all(
        any(line.startswith(r["name"]) for line in text) for r in rows
    )
    back = json.loads(report_json(rows, []))
    assert [r["name"] for r in back["cases"]] == [r["name"] for r in rows]
    assert back["machine"]["cores"] >= 1

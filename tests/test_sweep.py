"""Sweeps: expanding [sweep], validation of dotted keys, serial vs a local 2-worker dask cluster,
a failing case kept apart, an unreachable scheduler."""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import cloudpickle  # a dependency of dask.distributed, so always present with tyreroad
import numpy as np
import pytest
import test_pipeline_fakes as fakes
import xarray as xr

from tyreroad.errors import ConfigError, InputError
from tyreroad.pipeline import sweep as sweep_mod
from tyreroad.pipeline.config import load_config, parse_config
from tyreroad.pipeline.sweep import expand_sweep, run_sweep, with_values

SWEEP = """
[grid]
element_size = 0.002
elements = [4, 4]
[greens]
samples = 32
[contact]
approach_steps = 10
[sweep]
parameters = { "road.origin" = [[0.0, 0.0], [0.025, 0.0], [0.0, 0.025]] }
names = ["A", "B", "C"]
"""


def _sweep(config, out, cache, **options):
    """run_sweep on the stand-in stages: serial, no figures, silent, unless the test says."""
    defaults = {"figures": False, "stages": fakes.FAKE_STAGES, "log": lambda m: None}
    if "scheduler" not in options:
        defaults["workers"] = 0
    return run_sweep(config, out, cache, **{**defaults, **options})


def _config(tmp_path, text=SWEEP):
    (tmp_path / "sweep.toml").write_text(text)
    return load_config(tmp_path / "sweep.toml")


@pytest.fixture(scope="module")
def cluster():
    """One local 2-worker dask cluster for this module's cluster tests (starting one costs
    5-10 s on the shared machine); the workers cannot import the test folder, so the stand-in
    stages are shipped to them by value."""
    cloudpickle.register_pickle_by_value(fakes)
    try:
        with sweep_mod.Workers(workers=2) as pool:
            yield pool
    finally:
        cloudpickle.unregister_pickle_by_value(fakes)


@contextlib.contextmanager
def _worker_env(pool, **env):
    """Environment variables set in the cluster's worker processes for a block (the stand-in
    stages read them there: a failing case, the call log)."""

    def set_env(values):  # a local function: cloudpickle ships it by value
        import os

        for name, value in values.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value

    client = pool.client()
    client.run(set_env, env)
    try:
        yield
    finally:
        client.run(set_env, dict.fromkeys(env))


def test_product_and_zip(tmp_path):
    cfg = parse_config(
        {
            "sweep": {
                "parameters": {
                    "grid.elements": [[10, 10], [20, 20]],
                    "tread.thickness": [0.01, 0.02, 0.03],
                }
            }
        }
    )
    cases = expand_sweep(cfg)
    assert len(cases) == 6
    assert cases[-1].config.grid.elements == (20, 20) and cases[-1].config.tread.thickness == 0.03
    assert not cases[0].config.sweep.parameters  # a case is a plain run
    zipped = parse_config(
        {
            "sweep": {
                "mode": "zip",
                "parameters": {
                    "grid.elements": [[10, 10], [20, 20]],
                    "grid.element_size": [0.002, 0.001],
                },
            }
        }
    )
    cases = expand_sweep(zipped)
    assert [(c.config.grid.nx, c.config.grid.element_size) for c in cases] == [
        (10, 0.002),
        (20, 0.001),
    ]


def test_nested_keys_and_errors():
    cfg = parse_config({})
    assert with_values(cfg, {"tread.modulus.relaxed": 2e7}).tread.modulus.relaxed == 2e7
    assert with_values(cfg, {"road.synthetic.seed": 3}).road.synthetic.seed == 3
    with pytest.raises(ConfigError, match="did you mean 'grid.elements'"):
        expand_sweep(parse_config({"sweep": {"parameters": {"grid.element": [[1, 1]]}}}))
    with pytest.raises(ConfigError, match="did you mean 'road.origin'"):
        expand_sweep(parse_config({"sweep": {"parameters": {"raod.origin": [[0, 0]]}}}))
    with pytest.raises(ConfigError, match="is a table"):
        expand_sweep(parse_config({"sweep": {"parameters": {"tread.modulus": [1]}}}))
    with pytest.raises(ConfigError, match="out of range"):  # values are validated per case
        expand_sweep(parse_config({"sweep": {"parameters": {"tread.thickness": [-1.0]}}}))
    with pytest.raises(ConfigError, match="equal length"):
        expand_sweep(
            parse_config(
                {
                    "sweep": {
                        "mode": "zip",
                        "parameters": {"grid.elements": [[2, 2]], "tread.thickness": [0.01, 0.02]},
                    }
                }
            )
        )


def test_serial_sweep_combines_cases_and_reuses_greens(tmp_path):
    fakes.CALLS.clear()
    summary = _sweep(
        _config(tmp_path),
        tmp_path / "out",
        tmp_path / "cache",
    )
    assert summary["cases"] == ["A", "B", "C"] and not summary["failed"]
    assert fakes.CALLS["greens"] == 1 and fakes.CALLS["springs"] == 3  # one tread, three roads
    ds = xr.open_dataset(summary["dataset"]).load()
    assert list(ds["case"].values) == ["A", "B", "C"]
    np.testing.assert_array_equal(ds["road_origin"].values, [[0, 0], [0.025, 0], [0, 0.025]])
    assert ds["road_origin"].attrs["units"] == "m"
    assert ds["element_force"].dims == ("case", "step", "y", "x")
    # Each case equals its own serial run, read back from its folder.
    for name in ("A", "B", "C"):
        single = xr.open_dataset(tmp_path / "out" / "cases" / name / "contact.nc")
        np.testing.assert_array_equal(ds["total_force"].sel(case=name), single["total_force"])


def test_failing_case_is_reported_and_others_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("TYREROAD_FAKE_FAIL", "0.025")  # case B's origin
    messages = []
    summary = _sweep(
        _config(tmp_path),
        tmp_path / "out",
        tmp_path / "cache",
        figures=True,
        log=messages.append,
    )
    assert list(summary["failed"]) == ["B"] and "fake solver failure" in summary["failed"]["B"]
    assert (tmp_path / "out" / "figures" / "sweep_stiffness_force.png").exists()
    assert summary["cases"] == ["A", "C"]
    ds = xr.open_dataset(summary["dataset"])
    assert list(ds["case"].values) == ["A", "C"] and "B" in ds.attrs["sweep_failed"]
    assert any("case B: FAILED" in m for m in messages)


def test_grids_that_differ_keep_only_the_totals(tmp_path):
    text = SWEEP.replace(
        'parameters = { "road.origin" = [[0.0, 0.0], [0.025, 0.0], [0.0, 0.025]] }\n'
        'names = ["A", "B", "C"]',
        'parameters = { "grid.elements" = [[4, 4], [5, 5]], "grid.element_size" = [0.002, 0.0016] }'
        '\nmode = "zip"',
    )
    summary = _sweep(
        _config(tmp_path, text),
        tmp_path / "out",
        tmp_path / "cache",
    )
    ds = xr.open_dataset(summary["dataset"])
    assert "element_force" not in ds and ds["total_force"].dims == ("case", "step")
    assert ds["grid_elements"].shape == (2, 2)


def test_local_dask_cluster_matches_serial(tmp_path, cluster):
    progress = []
    dask = _sweep(
        _config(tmp_path),
        tmp_path / "dask",
        tmp_path / "cache-dask",
        workers=cluster,
        progress=lambda d, t, m: progress.append((d, t)),
    )
    serial = _sweep(
        _config(tmp_path),
        tmp_path / "serial",
        tmp_path / "cache-serial",
    )
    a = xr.open_dataset(dask["dataset"]).load()
    b = xr.open_dataset(serial["dataset"]).load()
    # Same code on the same inputs in another process: bit-identical results are expected.
    for name in ("total_force", "contact_stiffness", "element_force"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    assert progress[-1] == (3, 3)
    # One greens entry for the three cases, computed once by its own task.
    assert len(list((tmp_path / "cache-dask" / "greens").glob("*.json"))) == 1


def test_cluster_computes_each_shared_stage_once(tmp_path, cluster):
    # Every distinct (stage, cache key) is one task of the dask graph: on 2 workers, a rolling
    # sweep over rolling.speed (a key greens, springs and contact do not read) computes each of
    # those once, however the cases are scheduled (before, each case ran its own stages, and
    # two cases running at once both computed the springs.nc and contact.nc they shared).
    # Calls are counted in the worker processes through a log file.
    from collections import Counter

    log = tmp_path / "calls.log"
    text = SWEEP.replace("[sweep]", "[rolling]\nspeed = 10.0\nload = 10.0\n[sweep]").replace(
        '"road.origin" = [[0.0, 0.0], [0.025, 0.0], [0.0, 0.025]]',
        '"rolling.speed" = [5.0, 10.0, 15.0]',
    )
    with _worker_env(cluster, TYREROAD_FAKE_LOG=str(log)):
        run = _sweep(_config(tmp_path, text), tmp_path / "out", tmp_path / "cache", workers=cluster)
    assert Counter(log.read_text().split()) == {
        "greens": 1,
        "springs": 1,
        "contact": 1,
        "rolling": 3,
    }
    assert run["cases"] == ["A", "B", "C"] and not run["failed"]
    # the statuses read as a serial sweep's: the first case computed what the others share
    status = {
        n: {s: v["status"] for s, v in r["stages"].items()} for n, r in run["results"].items()
    }
    shared = ("greens", "springs", "contact")
    assert all(status["A"][s] == "computed" for s in shared), status
    assert all(status[n][s] == "cached" for n in "BC" for s in shared), status
    assert all(status[n]["rolling"] == "computed" for n in "ABC"), status
    # each speed's own result came back (the stand-in's coefficient is 1e-4 x speed)
    rolled = xr.open_dataset(run["dataset"]).load()
    np.testing.assert_allclose(rolled["rolling_resistance_coefficient"], [5e-4, 1e-3, 1.5e-3])


def test_unreachable_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_mod, "CONNECT_TIMEOUT", 1.0)  # default 5 s; keep the test short
    start = time.monotonic()
    with pytest.raises(InputError, match="could not reach the dask scheduler") as err:
        _sweep(
            _config(tmp_path),
            tmp_path / "out",
            tmp_path / "cache",
            scheduler="tcp://127.0.0.1:9",
        )
    assert "dask scheduler" in err.value.fix
    assert "within 1 s" in err.value.problem
    assert time.monotonic() - start < 15  # the connect timeout, not dask's default of 30 s


def test_failing_case_on_the_cluster(tmp_path, cluster):
    with _worker_env(cluster, TYREROAD_FAKE_FAIL="0.025"):  # case B's origin
        summary = _sweep(_config(tmp_path), tmp_path / "out", tmp_path / "cache", workers=cluster)
    assert list(summary["failed"]) == ["B"] and "fake solver failure" in summary["failed"]["B"]
    assert sorted(summary["cases"]) == ["A", "C"]


def test_warm_sweep_reads_nothing_and_rewrites_nothing(tmp_path, monkeypatch):
    def sweep(workers):
        return _sweep(
            _config(tmp_path),
            tmp_path / "out",
            tmp_path / "cache",
            workers=workers,
        )

    first = sweep(0)
    stamp = first["dataset"].stat().st_mtime_ns
    fakes.CALLS.clear()
    monkeypatch.setattr(sweep_mod, "dask_client", lambda *a: pytest.fail("cluster started"))
    second = sweep(2)  # all cached: no cluster, no stage, sweep.nc not rewritten
    assert not fakes.CALLS and second["dataset"].stat().st_mtime_ns == stamp
    assert all(
        v["status"] == "cached" for r in second["results"].values() for v in r["stages"].values()
    )
    # A damaged entry of one case: that case's contact runs again, the sweep is recombined.
    entry = Path(second["results"]["B"]["paths"]["contact"])
    entry.write_bytes(entry.read_bytes()[:-10])
    third = sweep(0)
    assert dict(fakes.CALLS) == {"contact": 1} and third["dataset"].stat().st_mtime_ns != stamp


def test_sweep_time_counts_each_shared_stage_once(tmp_path):
    # The sweep's time estimate sums each distinct (stage, key) once, as the sweep computes it:
    # a rolling sweep over 3 speeds costs greens + springs + contact once and the rolling
    # stage three times (plus CASE_SECONDS per case). The budget is refused just below that
    # total and accepted just above it (1e-9 either side: the same numbers summed in another
    # order; counting springs and contact per case would add ~0.9 % here).
    from tyreroad.limits import stage_estimates
    from tyreroad.pipeline.stages import REGISTRY

    text = (
        SWEEP.replace(
            "[sweep]",
            "[rolling]\nspeed = 10.0\nload = 10.0\nstart = 0.02\ndistance = 0.01\n[sweep]",
        )
        .replace("elements = [4, 4]", "elements = [40, 4]")
        .replace(
            '"road.origin" = [[0.0, 0.0], [0.025, 0.0], [0.0, 0.025]]',
            '"rolling.speed" = [5.0, 10.0, 15.0]',
        )
    )
    config = _config(tmp_path, text)
    cases = expand_sweep(config)
    per_case = [
        {
            e.stage: e.seconds
            for e in stage_estimates(c.config, [s.name for s in REGISTRY.plan(c.config)])
        }
        for c in cases
    ]
    assert set(per_case[0]) == {"greens", "springs", "contact", "rolling"}
    once = sum(per_case[0][s] for s in ("greens", "springs", "contact"))
    total = sweep_mod.CASE_SECONDS * 3 + once + sum(p["rolling"] for p in per_case)
    assert len(sweep_mod.check_budget(config, time_limit=(1 + 1e-9) * total)) == 3
    with pytest.raises(ConfigError, match="would take"):
        sweep_mod.check_budget(config, time_limit=(1 - 1e-9) * total)


def test_cases_of_different_lengths_keep_their_counts_and_pad_with_nan(tmp_path):
    # approach_steps differs: the shorter cases are padded along step with NaN; an integer count
    # (active_elements) then holds NaN there, not -2^63 from a cast back to int on writing
    text = SWEEP.replace(
        '"road.origin" = [[0.0, 0.0], [0.025, 0.0], [0.0, 0.025]]',
        '"contact.approach_steps" = [4, 6, 8]',
    )
    summary = _sweep(_config(tmp_path, text), tmp_path / "out", tmp_path / "cache")
    ds = xr.open_dataset(summary["dataset"]).load()
    active = ds["active_elements"]
    for name, steps in zip("ABC", (4, 6, 8), strict=True):
        single = xr.open_dataset(tmp_path / "out" / "cases" / name / "contact.nc")
        np.testing.assert_array_equal(
            active.sel(case=name).values[: steps + 1], single["active_elements"].values
        )
        assert np.all(np.isnan(active.sel(case=name).values[steps + 1 :]))
    # equal lengths stay integers
    (tmp_path / "same").mkdir()
    same = _sweep(_config(tmp_path / "same"), tmp_path / "same-out", tmp_path / "cache")
    assert xr.open_dataset(same["dataset"])["active_elements"].dtype.kind in "iu"

"""Rolling sweeps: ``[sweep]`` over ``[rolling]`` keys gathers each case's rolling.nc summary
(resistance coefficient, steady-state start, steady means) along ``case``; cached reruns, stale
case files, the figure, and the refusal of a rolling key without ``[rolling]``."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from rolling_cases import flat_strip_rolling

from tyreroad.errors import ConfigError
from tyreroad.pipeline.config import load_config, parse_config
from tyreroad.pipeline.sweep import check_budget, expand_sweep, rolling_summary, run_sweep

SPEEDS = [10.0, 15.0, 20.0]

# A rigid wheel on a flat 50 x 8 mm strip of 1 mm elements (the paper's Zener half-space tread),
# rolling 12 mm: the contact window (28 columns) stays on the strip; seconds per case.
CONFIG = (
    flat_strip_rolling(
        (50, 8),
        (0.06, 0.012),
        load=20.0,
        start=0.015,
        distance=0.012,
        frame_rate=0,
        tread=True,
        contact="approach_steps = 4",
    )
    + """[sweep]
parameters = { "rolling.speed" = SPEEDS }
"""
)


def _config(tmp_path, speeds=SPEEDS):
    path = tmp_path / "sweep.toml"
    path.write_text(CONFIG.replace("SPEEDS", json.dumps(speeds)))
    return load_config(path)


def _run(config, tmp_path, figures=False):
    return run_sweep(
        config,
        tmp_path / "out",
        tmp_path / "cache",
        workers=0,
        figures=figures,
        log=lambda message: None,
    )


@pytest.mark.slow
def test_rolling_sweep_gathers_each_case_and_reruns_from_the_cache(tmp_path):
    config = _config(tmp_path)
    assert len(check_budget(config)) == 3  # the rolling stage is estimated per case
    first = _run(config, tmp_path, figures=True)
    assert first["cases"] == ["10", "15", "20"] and not first["failed"]
    # Only [rolling] varies: one greens.nc (and one contact.nc) for the three speeds.
    statuses = [first["results"][n]["stages"] for n in first["cases"]]
    assert [s["greens"]["status"] for s in statuses] == ["computed", "cached", "cached"]
    assert [s["rolling"]["status"] for s in statuses] == ["computed"] * 3

    ds = xr.open_dataset(first["dataset"]).load()
    assert ds.attrs["tyreroad_kind"] == "rolling" and ds.attrs["tyreroad_sweep"] == "case"
    np.testing.assert_array_equal(ds["rolling_speed"].values, SPEEDS)
    assert ds["rolling_speed"].attrs["units"] == "m/s"
    assert "speed" not in ds.attrs  # swept: a coordinate, not the first case's attribute
    assert "time" not in ds.dims  # the series (51-102 steps here) stay in the cases' files
    for name, units in (
        ("rolling_resistance_coefficient", "1"), ("steady_state_time", "s"),
        ("mean_total_force", "N"), ("mean_approach", "m"), ("mean_resistance_force", "N"),
        ("mean_input_power", "W"),
    ):  # fmt: skip
        assert ds[name].dims == ("case",) and ds[name].attrs["units"] == units
    for name in first["cases"]:
        single = xr.open_dataset(tmp_path / "out" / "cases" / name / "rolling.nc").load()
        case = ds.sel(case=name)
        # the coefficient is the case's own attribute, copied: exactly equal
        assert (
            float(case["rolling_resistance_coefficient"])
            == (single.attrs["rolling_resistance_coefficient"])
        )
        assert float(case["steady_state_time"]) == single.attrs["steady_state_time"]
        steady = single["time"].values >= single.attrs["steady_state_time"]
        assert float(case["mean_approach"]) == np.mean(single["approach"].values[steady])
        # averaged over the same steps as the coefficient: mu = <F_r> / <F> to round-off
        # (1e-12 relative: two means of <= 102 doubles and one division)
        np.testing.assert_allclose(
            float(case["mean_resistance_force"]) / float(case["mean_total_force"]),
            float(case["rolling_resistance_coefficient"]),
            rtol=1e-12,
        )
        # the constant load (20 N) is met at every step (Newton tolerance 1e-9)
        np.testing.assert_allclose(float(case["mean_total_force"]), 20.0, rtol=1e-8)
    # The paper's Zener tread (tau = 6 us) on a smooth road at v tau / a <= 0.02 (Hertz half
    # length a = sqrt(R delta) ~ 5.6 mm at the ~105 um approach): the rising branch of the
    # coefficient against speed, which starts from zero at v -> 0.
    mu = ds["rolling_resistance_coefficient"].values
    assert np.all(mu > 0) and np.all(np.diff(mu) > 0)
    assert (tmp_path / "out" / "figures" / "sweep_rolling_resistance.png").exists()

    # A warm rerun: every stage cached, sweep.nc reused as it was.
    second = _run(config, tmp_path)
    assert all(
        stage["status"] == "cached"
        for outcome in second["results"].values()
        for stage in outcome["stages"].values()
    )
    again = xr.open_dataset(second["dataset"]).load()
    xr.testing.assert_identical(again, ds)

    # Dropping a speed: its case files go (the manifest's staleness handling), the rest cached.
    third = _run(_config(tmp_path, SPEEDS[:2]), tmp_path)
    assert third["cases"] == ["10", "15"]
    assert not (tmp_path / "out" / "cases" / "20" / "rolling.nc").exists()
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())["files"]
    assert manifest["cases/15/rolling.nc"]["stage"] == "rolling"
    assert "cases/20/rolling.nc" not in manifest
    two = xr.open_dataset(third["dataset"]).load()
    np.testing.assert_array_equal(two["rolling_resistance_coefficient"].values, mu[:2])


def test_rolling_sweep_keys_are_checked_and_kept():
    data = {
        "sweep": {"parameters": {"rolling.speed": [5.0, 10.0]}},
    }
    with pytest.raises(ConfigError) as err:
        expand_sweep(parse_config(data))
    assert "no [rolling] section" in err.value.problem
    assert "add [rolling]" in err.value.fix
    # with [rolling], a misspelt key names the right one
    data["rolling"] = {"speed": 10.0}
    data["sweep"]["parameters"] = {"rolling.sped": [5.0]}
    with pytest.raises(ConfigError) as err:
        expand_sweep(parse_config(data))
    assert "rolling.speed" in err.value.fix
    # a cylinder (crown_radius = inf, the default a config file cannot spell) survives the case
    # configs, each with its own speed and every other [rolling] key of the base config
    data["rolling"] = {"speed": 10.0, "load": 30.0}
    data["sweep"]["parameters"] = {"rolling.speed": [5.0, 7.5]}
    cases = expand_sweep(parse_config(data))
    assert [c.config.rolling.speed for c in cases] == [5.0, 7.5]
    assert all(c.config.rolling.crown_radius == np.inf for c in cases)
    assert all(c.config.rolling.load == 30.0 for c in cases)


def test_rolling_summary_means_the_steady_part_only():
    # A made-up run: 10 steps, steady from t = 4 s; the means must skip the first four steps
    # (values exact in binary, so the means are exact).
    time = np.arange(10.0)
    ramp = np.where(time < 4, 0.0, 1.0)
    series = {
        "approach": 2.0**-13 * ramp,
        "total_force": 20.0 * ramp + 1.0 * (time < 4),
        "resistance_force": 0.125 * ramp,
        "input_power": 2.0 * ramp,
    }
    ds = xr.Dataset(
        {name: ("time", values) for name, values in series.items()},
        coords={"time": time},
        attrs={"rolling_resistance_coefficient": 0.005, "steady_state_time": 4.0, "speed": 20.0},
    )
    summary = rolling_summary(ds)
    assert float(summary["mean_total_force"]) == 20.0
    assert float(summary["mean_approach"]) == 2.0**-13
    assert float(summary["mean_resistance_force"]) == 0.125
    assert float(summary["mean_input_power"]) == 2.0
    assert float(summary["rolling_resistance_coefficient"]) == 0.005
    assert summary["steady_state_time"].attrs["units"] == "s"

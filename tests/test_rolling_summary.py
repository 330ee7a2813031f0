"""Steady-state numbers of a rolling.nc (:mod:`tyreroad.contact.solver.rolling_io`): the steady
part, its means and spreads, the block-average standard error; and that the demo's rolling case
and the rolling sweep report the same numbers from them."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from tyreroad.contact.solver.rolling_io import (
    block_standard_error,
    correlation_steps,
    steady_mask,
    steady_standard_error,
    steady_summary,
)


def _square_wave(half_period: int, n: int) -> np.ndarray:
    """+1 for ``half_period`` steps, then -1 as long, repeated; n a multiple of the period."""
    return np.where((np.arange(n) // half_period) % 2 == 0, 1.0, -1.0)


def test_block_standard_error_of_known_block_means():
    # Blocks of 6 whose means are exactly m_b (a zero-mean +-d pattern inside each block): the
    # batch-means standard error is std(m, ddof=1) / sqrt(8) exactly; for m = 0.5 * (1 .. 8),
    # var(ddof=1) = 0.25 * 6, so the standard error is 0.5 sqrt(6 / 8). Round-off only: 1e-13.
    means = 0.5 * np.arange(1.0, 9.0)
    pattern = 0.25 * np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    x = (means[:, None] + pattern[None, :]).ravel()
    assert block_standard_error(x, 6) == pytest.approx(0.5 * math.sqrt(6 / 8), rel=1e-13)
    # a remainder shorter than a block is dropped: two extra values change nothing
    assert block_standard_error(np.append(x, [1e3, -1e3]), 6) == pytest.approx(
        0.5 * math.sqrt(6 / 8), rel=1e-13
    )
    # a block longer than n / 4 is shortened to n / 4: blocks of 12 (4 blocks) of this series
    # have means 0.75, 1.75, 2.75, 3.75 (pairs of the above), var(ddof=1) = 5/3, error /sqrt(4)
    assert block_standard_error(x, 1000) == pytest.approx(math.sqrt(5 / 3) / 2, rel=1e-13)
    with pytest.raises(ValueError, match="at least 2"):
        block_standard_error(np.ones(1), 1)


def test_correlation_time_of_a_square_wave_is_exact():
    # For a square wave of half-period L (n a multiple of 2L, mean exactly 0) the products
    # d_i d_(i+k) at k = L/2 are +1 for L/2 steps and -1 for L/2 in every L: the n - k terms sum
    # to +L/2 > 0; at k = L/2 + 1 to -2 (n/L - 1) + L/2 - 1 < 0. So the first lag at or below
    # zero is L/2 + 1 exactly (integer sums, no round-off).
    for half in (4, 10, 16):
        assert correlation_steps(_square_wave(half, 40 * half)) == half // 2 + 1
    assert correlation_steps(np.ones(10)) == 1  # no fluctuation
    assert correlation_steps(np.arange(5.0)) >= 1


def test_steady_standard_error_uses_blocks_of_twice_the_correlation_time():
    # a square wave of half-period 10 and 3 levels of amplitude: correlation time 6 steps (above),
    # so blocks of 12
    x = _square_wave(10, 600) * np.repeat([1.0, 2.0, 3.0], 200)
    assert correlation_steps(x) == 6
    assert steady_standard_error(x) == block_standard_error(x, 12)
    assert steady_standard_error(x) != block_standard_error(x, 10)  # the block length matters


def test_white_and_correlated_noise():
    # White noise: the batch-means standard error is sigma / sqrt(n). An AR(1) series with
    # phi = 0.9 (correlation time ~10 steps): the naive sigma / sqrt(n) is too small by
    # sqrt((1 + phi) / (1 - phi)) = 4.36, blocks of 200 >> 10 steps recover the true value.
    rng = np.random.default_rng(7)
    white = rng.normal(0.0, 2.0, 4000)
    # 400 blocks: the estimate's relative spread is 1 / sqrt(2 * 399) = 3.5 %; 15 % is ~4 sigma
    assert block_standard_error(white, 10) == pytest.approx(2.0 / np.sqrt(4000), rel=0.15)
    phi, n = 0.9, 40000
    noise = rng.normal(0.0, 1.0, n)
    ar = np.empty(n)
    ar[0] = noise[0]
    for i in range(1, n):
        ar[i] = phi * ar[i - 1] + noise[i]
    sigma_x = 1.0 / np.sqrt(1 - phi**2)
    true = sigma_x * np.sqrt((1 + phi) / (1 - phi) / n)
    # 200 blocks (7 % spread) and a bias of ~(correlation time / block) = 5 % low: 25 %
    assert block_standard_error(ar, 200) == pytest.approx(true, rel=0.25)
    assert block_standard_error(ar, 200) > 3.0 * np.std(ar) / np.sqrt(n)
    # the correlation time of a sinusoid of period 40: its autocorrelation first reaches zero a
    # quarter period on (10; 11 if rounding leaves lag 10 a hair above zero)
    assert correlation_steps(np.sin(2 * np.pi * np.arange(400) / 40)) in (10, 11)


def _made_up_run() -> xr.Dataset:
    """16 steps of 1 ms, steady from 6 ms: a transient, then values whose means and spreads
    are exact in binary (force 19/21 alternating: mean 20, std 1)."""
    time = 1e-3 * np.arange(16)
    steady = time >= 6e-3
    alternating = np.where(np.arange(16) % 2 == 0, -1.0, 1.0)
    series = {
        "total_force": np.where(steady, 20.0 + alternating, 100.0),
        "approach": np.where(steady, 2.0**-13, 0.0),
        "resistance_force": np.where(steady, 0.125 + 0.0625 * alternating, -5.0),
        "input_power": np.where(steady, 2.0, 50.0),
        "active_elements": np.where(steady, 7 + (alternating > 0), 0).astype(np.int32),
        "wheel_position": 0.02 * time,
    }
    return xr.Dataset(
        {name: ("time", values) for name, values in series.items()},
        coords={"time": time},
        attrs={
            "steady_state_time": 6e-3,
            "rolling_resistance_coefficient": 0.125 / 20.0,
            "time_step": 1e-3,
            "speed": 20.0,
        },
    )


def test_steady_summary_means_and_spreads_of_the_steady_part_only():
    ds = _made_up_run()
    s = steady_summary(ds)
    assert s["steady_state_time"] == 6e-3 and s["steps"] == 16 and s["steady_steps"] == 10
    assert s["mean_total_force"] == 20.0 and s["std_total_force"] == 1.0
    assert s["mean_approach"] == 2.0**-13 and s["std_approach"] == 0.0
    assert s["mean_resistance_force"] == 0.125 and s["std_resistance_force"] == 0.0625
    assert s["mean_input_power"] == 2.0
    assert s["mean_active_elements"] == 7.5 and s["std_active_elements"] == 0.5
    assert "mean_wheel_position" not in s  # not a steady quantity
    # the coefficient of the dataset is mean resistance over mean force of this part
    assert s["mean_resistance_force"] / s["mean_total_force"] == pytest.approx(
        ds.attrs["rolling_resistance_coefficient"], rel=1e-15
    )
    # the steady part starts at the step whose time equals steady_state_time
    np.testing.assert_array_equal(steady_mask(ds["time"].values, 6e-3), ds["time"].values >= 6e-3)
    # a dataset without some series (a foreign writer's) gives the others
    assert "mean_input_power" not in steady_summary(ds.drop_vars("input_power"))


def test_demo_and_sweep_report_the_same_steady_numbers():
    from tyreroad.pipeline.demo_rolling import summarise
    from tyreroad.pipeline.sweep import rolling_summary

    ds = _made_up_run()
    s = steady_summary(ds)
    demo = summarise(ds)
    sweep = rolling_summary(ds)
    assert demo["force_mean"] == s["mean_total_force"] == float(sweep["mean_total_force"])
    assert demo["approach_mean"] == s["mean_approach"] == float(sweep["mean_approach"])
    assert demo["resistance_mean"] == float(sweep["mean_resistance_force"])
    assert float(sweep["mean_input_power"]) == s["mean_input_power"]
    assert demo["force_std"] == s["std_total_force"] and demo["active_mean"] == 7.5
    assert demo["steady_time"] == float(sweep["steady_state_time"]) == 6e-3
    part = ds["resistance_force"].values[ds["time"].values >= 6e-3]
    assert demo["resistance_stderr"] == steady_standard_error(part)
    assert demo["coefficient_stderr"] == demo["resistance_stderr"] / 20.0


def test_a_run_too_short_to_be_steady_is_flagged():
    # 10 of 16 steps steady: no warning; a run whose steady part is its last step (it ended
    # before the memory plus the contact's passage) is flagged, naming the steps and the fix.
    from tyreroad.contact.solver.rolling_io import steady_notes
    from tyreroad.pipeline.stages import REGISTRY

    ds = _made_up_run()
    assert steady_notes(ds) == [] and REGISTRY["rolling"].notes(ds) == []
    short = ds.assign_attrs(steady_state_time=float(ds["time"][-1]))
    (note,) = steady_notes(short)
    assert "only 1 of the run's 16 steps are steady" in note and "rolling.distance" in note
    assert REGISTRY["rolling"].notes(short) == [note]

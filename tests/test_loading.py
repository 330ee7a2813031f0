"""Loading schedules: quasi-static ramps and prescribed approach histories delta(t)."""

import numpy as np
import pytest

from tyreroad.contact.config import ContactConfig
from tyreroad.contact.solver.loading import (
    harmonic,
    hold_each,
    impulse,
    loading_from_config,
    pressed_at_speed,
    ramp_approaches,
    read_history_file,
)
from tyreroad.errors import ConfigError, InputError

DT = 1 / 51200.0


def test_ramp_goes_up_in_equal_steps_and_back():
    up = ramp_approaches(2e-4, 4)
    # equal steps are exact to rounding (~1e-20 m); np.allclose's default atol (1e-8 m) sets the
    # tolerance here: 2e-4 of a step, ample for a wrong step count or end point
    assert np.allclose(up, [0, 5e-5, 1e-4, 1.5e-4, 2e-4])
    both = ramp_approaches(2e-4, 4, unload=True)
    assert both.size == 9 and both[4] == 2e-4 and both[-1] == 0.0
    assert np.allclose(both, both[::-1])  # the unloading retraces the loading


def test_time_stepped_ramp_holds_each_approach_and_records_the_last_step():
    loading = hold_each(np.array([0.0, 1e-5, 2e-5]), 5, DT)
    assert loading.approach.size == 15
    assert np.array_equal(np.flatnonzero(loading.record), [4, 9, 14])
    # copies of the inputs and multiples of dt: exact to rounding; the default tolerances
    # (atol 1e-8 m, 1e-3 of a step; approx rel 1e-6 of a time) separate any wrong hold or record
    assert np.allclose(loading.approach[loading.record], [0.0, 1e-5, 2e-5])
    assert loading.time[0] == pytest.approx(DT) and loading.time[-1] == pytest.approx(15 * DT)


def test_histories_at_the_sampling_rate():
    v = pressed_at_speed(0.02, 1e-4, 400, DT)
    # closed forms of the histories, exact to rounding: approx's default rel 1e-6, except for
    # v[0] = 3.9e-7 m where its absolute floor 1e-12 m sets the tolerance (2.6e-6 of it), and the
    # stated absolute 1e-12 m (1e-8 of the mean) for the mean over whole periods
    assert v[0] == pytest.approx(0.02 * DT)
    assert v.max() == 1e-4 and np.all(np.diff(v) >= 0)  # pressed, then held at the maximum
    h = harmonic(1e-4, 2e-5, 512.0, 100, DT)  # 512 Hz: exactly 100 samples per period
    assert h.mean() == pytest.approx(1e-4, abs=1e-12)
    assert h.max() == pytest.approx(1e-4 + 2e-5, rel=1e-6)
    p = impulse(1e-4, 1e-5, 20 * DT, 50, DT)
    assert p.max() == pytest.approx(1.1e-4) and np.all(p[20:] == 1e-4)
    one = impulse(0.0, 1e-5, 0.0, 5, DT)
    assert np.array_equal(one, [1e-5, 0, 0, 0, 0])


def test_history_file_is_resampled(tmp_path):
    path = tmp_path / "history.txt"
    path.write_text("# time approach\n0 0\n1e-3 1e-4\n")
    delta = read_history_file(path, DT)
    assert delta.size == 51  # t = dt .. 1 ms
    # linear interpolation of the file's two points: rounding only; with approx's absolute floor
    # (1e-12 m on 1e-5 m) the tolerance is in effect 1e-7 relative
    assert delta[-1] == pytest.approx(51 * DT * 0.1, rel=1e-9)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0 0 1\n1 1 1\n", "two columns"),
        ("0 0\n", "two columns"),
        ("0 0\n0 1e-5\n", "strictly increasing"),
        ("0 0\n1e-3 0.1\n", "metres"),
        ("0 0\n1e-3 nan\n", "NaN"),
        ("zero one\n", "numeric"),
    ],
)
def test_bad_history_files_are_explained(tmp_path, text, match):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as info:
        read_history_file(path, DT)
    assert "bad.txt" in info.value.problem and info.value.fix


def test_missing_history_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_history_file(tmp_path / "absent.txt", DT)


def test_loading_from_config():
    static = loading_from_config(ContactConfig(approach_steps=10), DT, 256)
    assert static.approach.size == 11 and static.time is None and static.record.all()
    timed = loading_from_config(ContactConfig(method="time", approach_steps=10), DT, 256)
    assert timed.approach.size == 11 * 257 and timed.record.sum() == 11  # default Ng + 1
    cfg = ContactConfig(method="time", loading="history", history="harmonic", duration=1e-3)
    harm = loading_from_config(cfg, DT, 256)
    assert harm.approach.size == round(1e-3 / DT) and harm.initial_approach == cfg.preload
    with pytest.raises(ConfigError, match="history_file"):
        loading_from_config(ContactConfig(loading="history", history="file"), DT, 256)
    with pytest.raises(ConfigError, match="duration"):
        loading_from_config(ContactConfig(loading="history", duration=1e-6), DT, 256)


def test_history_file_relative_to_base_dir(tmp_path):
    (tmp_path / "h.txt").write_text("0 5e-5\n2e-4 5e-5\n")
    cfg = ContactConfig(loading="history", history="file", history_file="h.txt")
    loading = loading_from_config(cfg.resolve_paths(tmp_path), DT, 256)
    # a constant history: the file's value to rounding (default atol 1e-8 m = 2e-4 of it)
    assert np.allclose(loading.approach, 5e-5) and loading.initial_approach == 5e-5

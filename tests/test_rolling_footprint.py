"""The footprint-scale rolling loop (contact.solver.rolling_footprint) against the readable
reference loop of contact.solver.rolling.roll (engine=False): one suite runs both paths.

The footprint path takes windows beyond rolling_engine.WINDOW_LIMIT elements; the tests lower
that limit so that a small case (6 x 10-element window, 60 elements) runs it, with elements
entering and leaving the contact and window moves every few steps."""

import numpy as np
import pytest
from rolling_cases import DT, TIGHT, A, assert_paths_agree, both_paths, rough_strip

from tyreroad.contact.interface.laws import PowerLawSprings
from tyreroad.contact.solver import rolling_engine, rolling_footprint
from tyreroad.contact.solver.operator import Compliance
from tyreroad.contact.solver.rolling import Wheel, crop_kernel, roll
from tyreroad.errors import SolverError


@pytest.fixture
def small_limit(monkeypatch):
    """Windows of more than 30 elements go to the footprint path; a spy records its runs. The
    linear solves' box grid has 5 columns: contacts of 4-6 columns use it or, when wider, the
    window's grid (both are exact: the runs must agree either way)."""
    runs = []
    monkeypatch.setattr(rolling_footprint, "box_columns", lambda window: 5)
    original = rolling_footprint.roll_footprint

    def spy(*args, **kwargs):
        runs.append(args[7])  # the window's columns
        return original(*args, **kwargs)

    monkeypatch.setattr(rolling_engine, "WINDOW_LIMIT", 30)
    monkeypatch.setattr(rolling_footprint, "roll_footprint", spy)
    return runs


def case(representation: str = "table", ng: int = 40):
    """A rough 6 x 60 strip, kernel reach 4 columns, Zener tread, springs (as
    test_rolling_engine: :func:`rolling_cases.rough_strip`)."""
    return rough_strip("springs", representation, ng)


def both(g, road, wheel, steps, law, **kw):
    """The footprint path and the reference loop, springs (:func:`rolling_cases.both_paths`)."""
    return both_paths(g, road, wheel, steps, law, "springs", **kw)


def assert_agree(fast, reference):
    """:func:`rolling_cases.assert_paths_agree`, the last forces included (to 1e-9 of the
    largest force)."""
    assert_paths_agree(fast, reference, last_force=True)


def test_footprint_rolling_under_load_agrees_with_the_reference(small_limit):
    g, road, law = case()
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    fast, reference = both(g, road, wheel, 100, law, window=10, frame_every=20)
    assert small_limit == [10]  # the footprint path ran (once: the reference is engine=False)
    assert_agree(fast, reference)
    # the run exercises what it should: the window moved past the periodic grid's period,
    # contact sets changed, and the load was held
    hist, _ = rolling_engine.periodic_history(g, DT, road.shape[0], 10, 15)
    assert fast.last_first_column - int(round(0.008 / A - 5)) > hist[10]
    assert np.ptp(reference.active_elements) >= 3
    np.testing.assert_allclose(fast.total_force, 15.0, rtol=1e-11)


def test_footprint_rolling_at_a_prescribed_approach_crowned_agrees(small_limit):
    # also the polynomial representation of the laws
    g, road, law = case("polynomial")
    wheel = Wheel(speed=8.0, radius=0.05, crown_radius=0.02, start=0.008, approach=1e-4)
    fast, reference = both(g, road, wheel, 60, law, window=12, frame_every=16)
    assert small_limit == [12]
    assert_agree(fast, reference)
    assert np.ptp(reference.total_force) > 0.05 * np.mean(reference.total_force)


def test_footprint_rolling_with_a_wheel_mass_agrees(small_limit):
    # Newmark average acceleration of the wheel: the joint Newton's residual m a(delta) - load
    # + sum F, and the same updates of velocity and acceleration as the reference
    g, road, law = case()
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0, wheel_mass=0.02)
    fast, reference = both(g, road, wheel, 40, law, window=10)
    assert small_limit == [10]
    assert_agree(fast, reference)
    assert np.ptp(reference.total_force) > 1e-3 * 15.0  # the mass makes the force vary


def test_footprint_rolling_across_shifts_of_several_columns_agrees(small_limit, monkeypatch):
    # faster than one column per step: the window moves by 2 columns in some steps; the linear
    # solves on the window's own grid (no box)
    monkeypatch.setattr(rolling_footprint, "box_columns", lambda window: window)
    g, road, law = case()
    wheel = Wheel(speed=40.0, radius=0.08, start=0.008, load=15.0)
    fast, reference = both(g, road, wheel, 24, law, window=10)
    assert small_limit == [10]
    assert_agree(fast, reference)
    assert np.max(np.diff(fast.wheel_position)) > 1.5 * A


def test_window_products_are_the_dense_products():
    # the FFT pair on the fast(n + L) grid must be the linear convolution (no wrap-around onto a
    # receiver): against the dense influence matrix of the reference's Compliance, for a kernel
    # reaching less far than the window (5 x 9 offsets on 7 x 11) and one reaching further
    # (cropped); rounding of an FFT pair ~1e-16 of |G| |x|, asked 1e-13
    rng = np.random.default_rng(1)
    ny, window = 7, 11
    for kernel in (rng.random((5, 9)), rng.random((17, 25))):
        conv, keep = rolling_footprint.window_products([kernel], ny, window)
        x = rng.random((ny, window))
        out = np.empty(ny * window)
        rolling_footprint._product(conv, 0, np.ascontiguousarray(x.T).ravel(), out)
        dense = Compliance(crop_kernel(kernel, ny, window), (ny, window)).matvec(x.ravel())
        scale = np.abs(kernel).max() * np.abs(x).sum()
        np.testing.assert_allclose(out.reshape(window, ny).T.ravel(), dense, atol=1e-13 * scale)


def test_dispatch_takes_only_footprint_springs_cases(small_limit, monkeypatch):
    # at or below the limit, rigid, an analytic law, the dense history and an asymmetric kernel
    # stay on the other paths
    g, road, law = case()
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    monkeypatch.setattr(rolling_engine, "WINDOW_LIMIT", 60)
    roll(g, DT, road, A, wheel, 2, law, "springs", window=10)  # 60 elements: the block loop
    monkeypatch.setattr(rolling_engine, "WINDOW_LIMIT", 30)
    roll(g, DT, road, A, wheel, 2, None, "rigid", window=10)
    roll(g, DT, road, A, wheel, 2, PowerLawSprings(3e8), "springs", window=10)
    roll(g, DT, road, A, wheel, 2, law, "springs", window=10, history_kind="dense")
    skewed = g.copy()
    skewed[:, 4, 5] *= 1.01  # one offset changed: G1 no longer symmetric
    assert not rolling_footprint.footprint_supports(law, "springs", "spectral", 60, skewed[0])
    assert small_limit == []
    roll(g, DT, road, A, wheel, 2, law, "springs", window=10)
    assert small_limit == [10]


def test_footprint_rolling_refuses_a_load_the_window_cannot_carry(small_limit):
    g, road, law = case()
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=400.0)
    with pytest.raises(SolverError, match="edge of the moving contact window"):
        roll(g, DT, road, A, wheel, 10, law, "springs", window=6, **TIGHT)
    assert small_limit == [6]


def test_footprint_rolling_with_a_grooved_relief_agrees(small_limit):
    # a finite relief and grooves (no rubber: NaN) every third column and along row 2, under
    # a load: the grooved elements carry nothing and the paths agree to 1e-9
    g, road, law = case()
    rng = np.random.default_rng(7)
    relief = 2e-6 * rng.random(road.shape)
    relief[:, ::3] = np.nan
    relief[2] = np.nan
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    fast, reference = both(g, road, wheel, 20, law, window=12, frame_every=10, relief=relief)
    assert small_limit == [12]
    assert_agree(fast, reference)
    cols = slice(fast.last_first_column, fast.last_first_column + 12)
    groove = np.isnan(relief[:, cols])
    assert np.all(fast.last_force[groove] == 0.0)
    assert np.count_nonzero(fast.last_force[~groove] > 0) >= 5

"""The compiled rolling loop (contact.solver.rolling_engine) against the readable reference loop
of contact.solver.rolling.roll (engine=False): one suite runs both paths on the same cases."""

import numpy as np
import pytest
from rolling_cases import DT, TIGHT, A
from rolling_cases import assert_paths_agree as assert_agree
from rolling_cases import both_paths as both
from rolling_cases import rough_strip as case

from tyreroad.contact.interface.laws import PowerLawSprings
from tyreroad.contact.solver import rolling_engine
from tyreroad.contact.solver.rolling import Wheel, roll
from tyreroad.errors import SolverError

# The cases (a rough 6 x 60 strip, kernel reach 4 columns and 40 steps: 120 steps at 8 m/s move
# the window 37 columns, so the periodic history grid of the compiled path wraps around), the
# two runs and their agreement check (1e-9 of each series' scale) are in tests/rolling_cases.py,
# shared with the footprint loop's tests.


@pytest.mark.parametrize(
    "formulation, representation, nested",
    [("rigid", "table", False), ("springs", "table", False), ("springs", "polynomial", False),
     ("springs", "table", True)],
)  # fmt: skip
def test_compiled_rolling_under_load_agrees_with_the_reference(
    formulation, representation, nested, monkeypatch
):
    # springs under a load: the coupled Newton (springs and load in one bordered system), and
    # with ``nested`` its fallback, a springs solve inside the scalar Newton on the approach
    if nested:
        monkeypatch.setattr(rolling_engine, "_COUPLED_LIMIT", 0)
    g, road, law = case(formulation, representation)
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    compiled, reference = both(g, road, wheel, 120, law, formulation, window=10, frame_every=20)
    assert_agree(compiled, reference)
    # the run exercises what it should: the window moved past the periodic grid's period,
    # contact sets changed, and the load was held
    columns = np.round((0.008 + 8.0 * DT * np.arange(121)) / A - 5).astype(int)
    lags, travel = rolling_engine.lag_cut(columns, 10, 4, g.shape[0])
    hist, _ = rolling_engine.periodic_history(g[:lags], DT, road.shape[0], 10, travel)
    period = hist[10]  # the periodic columns P (the tuple's ny field)
    assert compiled.last_first_column - int(round(0.008 / A - 5)) > period
    assert np.ptp(reference.active_elements) >= 3
    np.testing.assert_allclose(compiled.total_force, 15.0, rtol=1e-11)


@pytest.mark.parametrize("formulation", ["rigid", "springs"])
def test_compiled_rolling_at_a_prescribed_approach_agrees(formulation):
    g, road, law = case(formulation)
    wheel = Wheel(speed=8.0, radius=0.05, crown_radius=0.02, start=0.008, approach=1e-4)
    compiled, reference = both(g, road, wheel, 80, law, formulation, window=12, frame_every=16)
    assert_agree(compiled, reference)
    assert np.ptp(reference.total_force) > 0.05 * np.mean(reference.total_force)


@pytest.mark.parametrize("formulation", ["rigid", "springs"])
def test_compiled_rolling_with_a_wheel_mass_agrees(formulation):
    # Newmark average acceleration of the wheel's vertical motion: the same residual and the
    # same updates of velocity and acceleration in both paths
    g, road, law = case(formulation)
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0, wheel_mass=0.02)
    compiled, reference = both(g, road, wheel, 100, law, formulation, window=10)
    assert_agree(compiled, reference)
    assert np.ptp(reference.total_force) > 1e-3 * 15.0  # the mass makes the force vary


def test_compiled_rolling_with_a_segmented_reference_across_shifts_of_several_columns():
    # faster than one column per step: the window moves by 2 columns in some steps
    g, road, law = case("springs")
    wheel = Wheel(speed=40.0, radius=0.08, start=0.008, load=15.0)
    compiled, reference = both(g, road, wheel, 24, law, "springs", window=10)
    assert_agree(compiled, reference)
    assert np.max(np.diff(compiled.wheel_position)) > 1.5 * A
    # and the lags that cannot reach the window (forces more than window + reach columns
    # behind it) were cut from the compiled history: here all from lag 10 of 40 on
    columns = np.round((0.008 + 40.0 * DT * np.arange(25)) / A - 5).astype(int)
    assert rolling_engine.lag_cut(columns, 10, 4, g.shape[0])[0] <= 10


def test_compiled_rolling_refuses_a_load_the_window_cannot_carry():
    g, road, _ = case("rigid")
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=400.0)
    with pytest.raises(SolverError, match="edge of the moving contact window"):
        roll(g, DT, road, A, wheel, 10, None, "rigid", window=6, **TIGHT)


def test_unsupported_cases_run_the_reference(monkeypatch):
    # an analytic law, the dense reference history and windows beyond the limit stay in Python:
    # the compiled entry point must not be called for them
    def refuse(*args, **kwargs):
        raise AssertionError("the compiled loop ran an unsupported case")

    monkeypatch.setattr(rolling_engine, "roll_compiled", refuse)
    g, road, law = case("springs")
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    roll(g, DT, road, A, wheel, 3, PowerLawSprings(3e8), "springs", window=10)
    roll(g, DT, road, A, wheel, 3, law, "springs", window=10, history_kind="dense")
    monkeypatch.setattr(rolling_engine, "WINDOW_LIMIT", 59)
    roll(g, DT, road, A, wheel, 3, law, "springs", window=10)
    monkeypatch.setattr(rolling_engine, "WINDOW_LIMIT", 60)
    with pytest.raises(AssertionError, match="unsupported"):
        roll(g, DT, road, A, wheel, 3, law, "springs", window=10)


@pytest.mark.parametrize("formulation", ["rigid", "springs"])
def test_a_contact_set_outgrowing_the_kept_inverse_is_solved_again_bigger(formulation, monkeypatch):
    # the kept inverse starts with room for 4 elements (instead of up to 512): the ~25 elements
    # in contact make steps fail for capacity, the capacity doubles and the step is solved again
    # from its start; the run must still be the reference's
    grown = []

    class SmallEngine(rolling_engine.Engine):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            cap, m = 4, self.size
            self.capacity = cap
            self.kept = np.zeros(cap, dtype=np.int64)
            self.diag = np.zeros(cap)
            self.ainv = np.zeros((cap, cap))
            self.corr = np.zeros((cap, m))
            self.corr32 = np.zeros((cap, m), dtype=np.float32)

        def grow(self):
            done = super().grow()
            grown.append(self.capacity)
            return done

    monkeypatch.setattr(rolling_engine, "Engine", SmallEngine)
    monkeypatch.setattr(rolling_engine, "_COUPLED_LIMIT", 0)  # the nested solve keeps A^-1
    g, road, law = case(formulation)
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    compiled, reference = both(g, road, wheel, 30, law, formulation, window=10)
    assert_agree(compiled, reference)
    assert grown[:3] == [8, 16, 32]


def test_lag_cut_is_the_least_lag_beyond_reach_and_the_travel_of_the_rest():
    # brute force on irregular window motions (0-3 columns a step): J is the least lag from
    # which every force lies more than the reach behind the receivers of the window, and D the
    # largest distance back of the forces of lags 1..J-1
    rng = np.random.default_rng(1)
    for _ in range(20):
        steps, window, reach, ng = int(rng.integers(5, 60)), 6, 3, int(rng.integers(3, 40))
        columns = np.concatenate([[5], 5 + np.cumsum(rng.integers(0, 4, steps))])
        lags, travel = rolling_engine.lag_cut(columns, window, reach, ng)
        cols = columns[1:]

        need = window + reach
        reaches = [any(cols[n] - cols[n - j] < need for n in range(j, steps)) for j in range(99)]
        expect = next((j for j in range(1, ng + 1) if not reaches[j]), ng)
        assert lags == max(expect, 2) or (lags == ng and expect >= ng)
        back = [cols[n] - cols[max(n - (lags - 1), 0)] for n in range(steps)]
        assert travel == max(back)

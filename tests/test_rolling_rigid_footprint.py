"""The rigid footprint rolling loop (contact.solver.rolling_rigid: Polonsky & Keer's constrained
conjugate gradients per step) against the readable reference loop of
contact.solver.rolling.roll (engine=False: an exact active-set solve per step): one suite runs
both paths.

The rigid footprint path takes windows beyond rolling_engine.WINDOW_LIMIT elements; the tests
lower that limit (as test_rolling_footprint does for the springs) so that a small case (6 x
10-12-element windows on the rough 6 x 60 strip of rolling_cases) runs it, with elements
entering and leaving the contact and the window moving a column every few steps.

Tolerance of the agreement: the conjugate gradients stop when the gap on the contact set is
within ``tol * max|b|`` (tol = 1e-11, rolling_cases.TIGHT) and nothing outside penetrates by
more; the forces then carry that gap error times the window's stiffness, ~1e-11 to 6e-10 of
their scale measured on these cases. The tests ask 1e-8 (16x the worst measured): a wrong
loading equation, history or window shift moves them by 1e-3 or more."""

import numpy as np
import pytest
from rolling_cases import (
    DT,
    NU,
    TIGHT,
    A,
    E,
    assert_paths_agree,
    both_paths,
    force_small_footprint_windows,
    rough_strip,
)

from tyreroad.contact.solver import rolling_engine, rolling_rigid
from tyreroad.contact.solver.rolling import Wheel, roll
from tyreroad.contact.solver.rolling_window import periodic_history
from tyreroad.errors import SolverError
from tyreroad.tread_model.love import element_influence

RIGID_AGREE = 1e-8


@pytest.fixture
def small_limit(monkeypatch):
    """Small windows on the footprint paths (:func:`rolling_cases.force_small_footprint_windows`);
    the list records the rigid loop's runs (their window columns)."""
    return force_small_footprint_windows(monkeypatch, rolling_rigid, "roll_rigid_footprint", 6)


def assert_agree(fast, reference):
    """:func:`rolling_cases.assert_paths_agree` at RIGID_AGREE, the last forces included,
    spring work exactly zero (an element whose exact force is zero is never given one:
    clipping sets exact zeros, so the active counts match exactly)."""
    assert_paths_agree(fast, reference, last_force=True, tolerance=RIGID_AGREE, springs=False)


def test_rigid_footprint_rolling_under_load_agrees_with_the_reference(small_limit):
    g, road, _ = rough_strip("rigid")
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    fast, reference = both_paths(g, road, wheel, 100, None, "rigid", window=10, frame_every=20)
    assert small_limit == [10]  # the rigid footprint path ran (the reference is engine=False)
    assert_agree(fast, reference)
    # the run exercises what it should: the window moved past the periodic grid's period,
    # contact sets changed, and the load was held (force control rescales to it: rounding)
    hist, _ = periodic_history(g, DT, road.shape[0], 10, 15)
    assert fast.last_first_column - int(round(0.008 / A - 5)) > hist[10]
    assert np.ptp(reference.active_elements) >= 3
    np.testing.assert_allclose(fast.total_force, 15.0, rtol=1e-12)


def test_rigid_footprint_rolling_at_a_prescribed_approach_with_a_relief_agrees(small_limit):
    # a crowned wheel at a prescribed approach over a finite tread relief (constant over a
    # road cell: it joins the heights); the total force varies with the road
    g, road, _ = rough_strip("rigid")
    relief = 2e-6 * np.random.default_rng(7).random(road.shape)
    wheel = Wheel(speed=8.0, radius=0.05, crown_radius=0.02, start=0.008, approach=3e-5)
    fast, reference = both_paths(
        g, road, wheel, 60, None, "rigid", window=12, frame_every=16, relief=relief
    )
    assert small_limit == [12]
    assert_agree(fast, reference)
    assert np.ptp(reference.total_force) > 0.05 * np.mean(reference.total_force)
    assert np.ptp(reference.active_elements) >= 2


def test_rigid_footprint_rolling_with_a_wheel_mass_agrees(small_limit):
    # Newmark average acceleration: the constraint sum F + c delta = offset eliminated into the
    # operator G1 + 1 1^T / c; the same velocity and acceleration updates as the reference
    g, road, _ = rough_strip("rigid")
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0, wheel_mass=0.02)
    fast, reference = both_paths(g, road, wheel, 24, None, "rigid", window=10)
    assert small_limit == [10]
    assert_agree(fast, reference)
    assert np.ptp(reference.total_force) > 1e-3 * 15.0  # the mass makes the force vary


def test_dispatch_takes_only_rigid_footprint_cases(small_limit, monkeypatch):
    # at or below the limit, and with the dense history, rigid windows stay on the other
    # paths; an asymmetric kernel is refused (conjugate gradients need a symmetric G1)
    g, road, _ = rough_strip("rigid")
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    monkeypatch.setattr(rolling_engine, "WINDOW_LIMIT", 60)
    roll(g, DT, road, A, wheel, 2, None, "rigid", window=10)  # 60 elements: the block loop
    monkeypatch.setattr(rolling_engine, "WINDOW_LIMIT", 30)
    roll(g, DT, road, A, wheel, 2, None, "rigid", window=10, history_kind="dense")
    skewed = g[0].copy()
    skewed[4, 5] *= 1.01  # one offset changed: G1 no longer symmetric
    static = DT * g.sum(axis=0)
    assert not rolling_rigid.rigid_footprint_supports("rigid", "spectral", 60, skewed, static)
    assert not rolling_rigid.rigid_footprint_supports("springs", "spectral", 60, g[0], static)
    assert small_limit == []
    roll(g, DT, road, A, wheel, 2, None, "rigid", window=10)
    assert small_limit == [10]


def test_rigid_footprint_rolling_refuses_a_load_the_window_cannot_carry(small_limit):
    g, road, _ = rough_strip("rigid")
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=400.0)
    with pytest.raises(SolverError, match="edge of the moving contact window"):
        roll(g, DT, road, A, wheel, 10, None, "rigid", window=6, **TIGHT)
    assert small_limit == [6]


def test_rigid_footprint_rolling_of_a_sphere_on_an_elastic_halfspace_is_hertz(small_limit):
    # The static limit: a one-sample Green's function g[0] dt = the static half-space kernel
    # (an elastic tread: no history) makes every step the static contact of the wheel's
    # profile; a sphere (R = R_y = 50 mm) at a prescribed approach of 20 um over a flat road
    # then carries Hertz's force F = 4/3 E* R^1/2 delta^3/2 (Johnson 1985, eq. 4.23) at every
    # step. 0.1 mm elements, the contact circle (radius sqrt(R delta) = 1 mm) ~320 of the
    # window's 31 x 27: measured within 0.06 % of Hertz as the wheel moves 0.2 elements a
    # step; asked 0.5 % (the grid's discretisation of the circle; a wrong operator, box or
    # profile misses by percent). The resistance of a lossless tread is zero but for the grid's
    # asymmetry about the moving centre (odd in the offset, ~5e-6 of F measured): asked
    # below 1e-4 of F.
    a, radius, delta, dt = 1e-4, 0.05, 2e-5, 1e-5
    ny, nx, window = 31, 60, 27
    kernel = element_influence(
        a * np.arange(-(window - 1), window), a * np.arange(-(ny - 1), ny), a, E, NU
    )
    wheel = Wheel(speed=2.0, radius=radius, crown_radius=radius, start=0.0028, approach=delta)
    r = roll(kernel[None] / dt, dt, np.zeros((ny, nx)), a, wheel, 12, None, "rigid", window)
    assert small_limit == [window]
    hertz = 4 / 3 * E / (1 - NU**2) * np.sqrt(radius) * delta**1.5
    np.testing.assert_allclose(r.total_force, hertz, rtol=5e-3)
    assert np.max(np.abs(r.resistance_force)) < 1e-4 * hertz
    assert np.ptp(r.active_elements) > 0  # the contact set changed as the wheel moved

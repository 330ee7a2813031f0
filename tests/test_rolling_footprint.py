"""The footprint-scale rolling loop (contact.solver.rolling_footprint) against the readable
reference loop of contact.solver.rolling.roll (engine=False): one suite runs both paths.

The footprint path takes windows beyond rolling_engine.WINDOW_LIMIT elements; the tests lower
that limit so that a small case (6 x 10-element window, 60 elements) runs it, with elements
entering and leaving the contact and window moves every few steps."""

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

from tyreroad.contact.interface.laws import PowerLawSprings, SpringLaws
from tyreroad.contact.solver import rolling_engine, rolling_footprint
from tyreroad.contact.solver.operator import Compliance
from tyreroad.contact.solver.rolling import Wheel, crop_kernel, roll
from tyreroad.errors import SolverError
from tyreroad.tread_model.love import element_influence


@pytest.fixture
def small_limit(monkeypatch):
    """Small windows on the footprint paths (:func:`rolling_cases.force_small_footprint_windows`);
    the list records the springs loop's runs (their window columns)."""
    return force_small_footprint_windows(monkeypatch, rolling_footprint, "roll_footprint", 7)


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


def test_window_products_size_each_kernel_s_grid_by_its_own_reach():
    # the time loop's G1 and the rest state's static kernel in one call: each kernel gets the
    # grid of its own reach (the short one must not pay for the long one: before, both ran on
    # the longer kernel's grid) and each product is still the dense linear convolution
    # (rounding ~1e-16 of |G| |x|, asked 1e-13)
    import scipy.fft

    rng = np.random.default_rng(2)
    ny, window = 7, 11
    short, long = rng.random((3, 5)), rng.random((13, 21))
    conv, keep = rolling_footprint.window_products([short, long], ny, window)
    fast = scipy.fft.next_fast_len
    assert conv[0][0].shape == (fast(window + 2, real=True), fast(ny + 1, real=True))
    assert conv[1][0].shape == (fast(window + 10, real=True), fast(ny + 6, real=True))
    assert conv[0][0].size < conv[1][0].size
    x = rng.random((ny, window))
    for which, kernel in enumerate((short, long)):
        out = np.empty(ny * window)
        rolling_footprint._product(conv, which, np.ascontiguousarray(x.T).ravel(), out)
        dense = Compliance(crop_kernel(kernel, ny, window), (ny, window)).matvec(x.ravel())
        scale = np.abs(kernel).max() * np.abs(x).sum()
        np.testing.assert_allclose(out.reshape(window, ny).T.ravel(), dense, atol=1e-13 * scale)
        assert conv[which][7] == kernel[kernel.shape[0] // 2, kernel.shape[1] // 2]


def test_span_products_are_the_window_grid_s_products():
    # the products on the ladder of narrower grids (rolling_footprint.span_products) over the
    # sources' columns must be the linear convolution on the whole window (the receivers
    # beyond the reach exactly zero) and, on a loaded set, on its elements: against the
    # window's grid (itself the dense product, test above) for sources spanning 1 column to
    # the whole window, at the window's edges and inside; kernels of reach 4 and 9 columns
    # on 7 x 40. Rounding of two FFT pairs ~1e-16 of |G| |x| each, asked 1e-13
    rng = np.random.default_rng(3)
    ny, window = 7, 40
    for kernel in (rng.random((9, 9)), rng.random((5, 19))):
        kernel = kernel + kernel[::-1, ::-1]  # symmetric, as G1
        conv, keep = rolling_footprint.window_products([kernel], ny, window)
        lad, lad_keep = rolling_footprint.span_products([kernel], ny, window)
        columns = lad[1]
        assert (
            columns.size >= 4 and columns[-1] == conv[0][0].shape[0]
        )  # a ladder, the window on top
        used = set()
        for lo, hi in ((0, 0), (0, 5), (3, 9), (17, 17), (10, 30), (34, 39), (39, 39), (0, 39),
                       (5, 36)):  # fmt: skip
            x = np.zeros((window, ny))
            x[lo : hi + 1] = rng.random((hi - lo + 1, ny))
            x[lo, 0], x[hi, ny - 1] = 0.0, 0.0  # a zero at the span's ends: still inside it
            x = x.ravel()
            reference, out = np.empty(x.size), np.full(x.size, np.nan)
            rolling_footprint._product(conv, 0, x, reference)
            rolling_footprint._span_product(lad, 0, x, out)
            scale = np.abs(kernel).max() * np.abs(x).sum()
            np.testing.assert_allclose(out, reference, rtol=0, atol=1e-13 * scale)
            reach = (kernel.shape[1] - 1) // 2
            beyond = np.r_[0 : max(lo - reach, 0), min(hi + reach + 1, window) : window]
            assert np.all(out.reshape(window, ny)[beyond] == 0.0)
            members = np.flatnonzero(x)
            on_set = np.full(members.size, np.nan)
            rolling_footprint._set_product(lad, 0, members, x[members], on_set)
            np.testing.assert_allclose(on_set, reference[members], rtol=0, atol=1e-13 * scale)
            for need in (hi - lo + 2 * reach + 1, hi - lo + reach + 1):
                used.add(int(columns[np.searchsorted(columns, min(need, columns[-1]))]))
        assert len(used) >= 3  # the cases ran on several grids of the ladder
    x = np.zeros(ny * window)
    out = np.full(x.size, np.nan)
    rolling_footprint._span_product(lad, 0, x, out)  # no sources: no displacement
    assert np.all(out == 0.0)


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


@pytest.mark.parametrize("kind", [0, 1, 2])
def test_projected_conjugate_gradients_solve_the_bordered_newton_system(kind):
    # the one linear solve of a Newton iteration (rolling_footprint._pcg) against a dense solve
    # of A u = rhs + d 1 with d = 0 (prescribed approach), the load's 1^T u = -s (projected CG,
    # d the multiplier) or the wheel mass's 1^T u + c d = -s; A = diag(1/k) + G[a, a] on a
    # scattered loaded set of a 7 x 11 window, the static Love kernel (positive definite).
    # Asked to 1e-13 of the first weighted residual, the solution is held to 1e-10 of its
    # scale (the system's condition number is ~1e2: a hundred times the stopping level, with
    # margin)
    rng = np.random.default_rng(11)
    ny, window = 7, 11
    m = ny * window
    kernel = element_influence(A * np.arange(-4, 5), A * np.arange(-4, 5), A, E, NU)
    conv, keep = rolling_footprint.window_products([kernel], ny, window)
    members = np.sort(rng.choice(m, 40, replace=False)).astype(np.int64)
    k = 10 ** rng.uniform(5.0, 7.0, members.size)  # spring stiffnesses [N/m]
    invk = 1.0 / k
    rhs = 1e-6 * rng.standard_normal(members.size)  # [m]
    s, c = 0.3, 2e5  # load residual [N], wheel-mass coefficient [N/m]
    extra = c if kind == 2 else 0.0
    lad, lad_keep = rolling_footprint.span_products([kernel], ny, window)
    work = np.empty((9, m))  # _pcg's nine work vectors
    lists = (np.empty(m, np.int64), np.empty((m, 8), np.int32), np.empty(8))
    x = np.zeros(members.size)
    done, d, _ = rolling_footprint._pcg(
        conv, lad, 0, members, invk, rhs, x, kind, extra, s, 1e-13, 0.0, 0.0, np.empty(m),
        work, *lists, True,
    )  # fmt: skip
    assert done > 0
    # again on the same members with the neighbour lists kept (fresh=False, as a step's later
    # Newton iterations): the same solve, to the bit
    again = np.zeros(members.size)
    done_again, d_again, _ = rolling_footprint._pcg(
        conv, lad, 0, members, invk, rhs, again, kind, extra, s, 1e-13, 0.0, 0.0, np.empty(m),
        work, *lists, False,
    )  # fmt: skip
    assert done_again == done and d_again == d and np.array_equal(again, x)
    compliance = Compliance(crop_kernel(kernel, ny, window), (ny, window))
    dense = np.column_stack([compliance.matvec(unit) for unit in np.eye(m)])  # row order
    order = _column_order(ny, window)  # the window's column order: element ix * ny + iy
    g = dense[order][:, order][members][:, members]
    a = np.diag(invk) + g
    n = members.size
    if kind == 0:
        u, d_ref = np.linalg.solve(a, rhs), 0.0
    else:
        bordered = np.zeros((n + 1, n + 1))
        bordered[:n, :n] = a
        bordered[:n, n] = -1.0
        bordered[n, :n] = 1.0
        bordered[n, n] = extra
        sol = np.linalg.solve(bordered, np.append(rhs, -s))
        u, d_ref = sol[:n], sol[n]
        np.testing.assert_allclose(x.sum() + extra * d, -s, rtol=1e-10)
    np.testing.assert_allclose(x, u, atol=1e-10 * np.abs(u).max())
    assert abs(d - d_ref) <= 1e-10 * max(abs(d_ref), np.abs(rhs).max())


def _column_order(ny, window):
    """Row-order index of each column-order element (ix * ny + iy -> iy * window + ix)."""
    ix, iy = np.divmod(np.arange(ny * window), ny)
    return iy * window + ix


def test_own_share_solves_the_element_s_self_consistent_compression():
    # z + g0 F(z) = target (rolling_footprint._own_share): linear springs give the closed form
    # z = target / (1 + g0 k) (to the table's exactness for a linear law: rounding, 1e-12);
    # power-law springs satisfy the equation with their own law to 1e-12 of the target, and
    # the answer lies in (0, target)
    from tyreroad.contact.interface.laws import LinearSprings, law_value

    g0, k = 2e-5, 3e5  # self-compliance [m/N], stiffness [N/m]
    linear = SpringLaws.from_law(LinearSprings(k), 1, 1e-4, 32).arrays()
    for target in (1e-7, 3e-6, 5e-5):
        z = rolling_footprint._own_share(linear, 0, target, g0)
        assert z == pytest.approx(target / (1.0 + g0 * k), rel=1e-12)
    power = SpringLaws.from_law(PowerLawSprings(3e8), 1, 1e-4, 64).arrays()
    for target in (1e-8, 2e-6, 8e-5):
        z = rolling_footprint._own_share(power, 0, target, g0)
        f, _ = law_value(power, 0, z, rolling_footprint._bisect(power[1], 0, z))
        assert 0.0 < z < target
        assert abs(z + g0 * f - target) <= 1e-12 * target


def test_chunked_driver_reports_progress_and_names_a_failing_step():
    """rolling_window.run_in_chunks (both footprint loops' driver): chunks cover 1..steps,
    progress after each; a failed step raises SolverError naming its time and the fix; an edge
    status hands the force map and the time to on_edge."""
    from tyreroad.contact.solver import rolling_window as rw

    calls, reports = [], []

    def done(start, stop):
        calls.append((start, stop))
        return rw.DONE, stop

    rw.run_in_chunks(done, 10, 4, 1e-3, lambda: None, None, lambda n, s, what: reports.append(n),
                     "x {t}")  # fmt: skip
    assert calls == [(1, 5), (5, 9), (9, 11)] and reports == [4, 8, 10]
    with pytest.raises(SolverError, match=r"the loop's step at t = 0.007 s did not") as info:
        rw.run_in_chunks(lambda a, b: (rw.FAILED, 7), 10, 4, 1e-3, lambda: None, None, None,
                         "loop's step at t = {t} s did not converge")  # fmt: skip
    assert "contact.tolerance" in info.value.fix
    seen = []

    def on_edge(force, t):
        seen.append((force, t))
        raise SolverError("edge", "enlarge the window")

    with pytest.raises(SolverError, match="edge"):
        rw.run_in_chunks(lambda a, b: (rw.EDGE, 3), 10, 4, 1e-3, lambda: "map", on_edge, None, "")
    assert seen == [("map", 0.003)]

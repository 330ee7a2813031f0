"""The compiled time-stepping engine against the readable reference path (one suite, both):
agreement over long runs with contact sets changing, the bordered/downdated kept inverse against
a direct inverse, and results independent of the number of threads."""

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

from tyreroad.contact.interface.laws import PowerLawSprings, SpringLaws
from tyreroad.contact.solver import engine as engine_mod
from tyreroad.contact.solver.drivers import SolverSettings, run_time
from tyreroad.contact.solver.loading import Loading, harmonic
from tyreroad.tread_model.love import element_influence
from tyreroad.tread_model.timedomain import separable_zener_greens

E, NU, A = 25e6, 0.48, 1e-3  # the paper's static tread modulus [Pa], rubber, 1 mm elements
DT = 1.0 / 51200.0  # the paper's sampling interval [s]


def halfspace(n: int) -> np.ndarray:
    off = A * np.arange(-(n - 1), n)
    return element_influence(off, off, A, E, NU)


def zener(static: np.ndarray, ng: int = 32, ratio: float = 3.0, tau: float = 1e-4):
    """Standard-linear-solid creep normalised to the static kernel (g[j] dt = s((j+1) dt) -
    s(j dt), the tail beyond Ng folded into the last sample)."""
    return separable_zener_greens(static, DT, ng, ratio, tau)


def rough(n: int, rms: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n + 2, n + 2))
    z = (z[:-2, :-2] + z[1:-1, 1:-1] + z[2:, 2:] + z[1:-1, :-2] + z[:-2, 1:-1]) / 5
    return (rms * z / z.std()).ravel()


def law_of(representation: str, m: int) -> SpringLaws:
    # polynomial: F = c zeta^3 (k quadratic) is represented exactly by the degree-4 fit, so the
    # case exercises the polynomial evaluation without the fit's ringing
    if representation == "table":
        return SpringLaws.from_law(PowerLawSprings(5e8), m, 3e-4)
    return SpringLaws.from_law(PowerLawSprings(4e15, 3.0), m, 3e-4, 64, "polynomial", degree=4)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("formulation", "representation"),
    [("springs", "table"), ("springs", "polynomial"), ("rigid", None)],
)
def test_engine_equals_the_reference_over_2000_steps_with_changing_contact(
    formulation, representation
):
    # 2,000 steps of a 300 Hz approach of 35 um about a 60 um preload on a rough 8 x 8 window:
    # elements enter and leave contact throughout (checked). Both paths meet the Newton
    # tolerance 1e-10 of |b| at every step (rigid: exact to rounding on the same closed set),
    # so forces and compressions agree to 1e-9 of their largest values, and the contact sets
    # are identical at every step
    n = 8
    g = zener(halfspace(n))
    z1 = rough(n, 4e-5, seed=7)
    law = law_of(representation, n * n) if formulation == "springs" else None
    steps = 2000
    loading = Loading(harmonic(6e-5, 3.5e-5, 300.0, steps, DT), np.ones(steps, bool), None, 6e-5)
    runs = [
        run_time(
            g,
            DT,
            z1,
            (n, n),
            loading,
            law,
            SolverSettings(formulation=formulation, compiled=compiled, stiffness=False),
        ).arrays()
        for compiled in (True, False)
    ]
    engine, reference = runs
    for key in ("total_force", "element_force", "compression"):
        assert np.allclose(
            engine[key], reference[key], rtol=0, atol=1e-9 * np.abs(reference[key]).max()
        ), key
    assert np.array_equal(engine["active_elements"], reference["active_elements"])
    touching = reference["element_force"] > 0
    assert np.any(touching[1:] & ~touching[:-1])  # elements entered
    assert np.any(~touching[1:] & touching[:-1])  # and left
    assert 0 < reference["active_elements"].min() < reference["active_elements"].max() < n * n


def test_bordered_and_downdated_inverse_equals_a_direct_inverse():
    # the kept A^-1 (A = diag(c) + G1_kk) and C = G1[:, k] A^-1 after elements were added one by
    # one (bordering), removed (Schur downdate) and one diagonal changed (Sherman-Morrison)
    # equal those of a direct inverse on the final set to rounding (1e-10 of their largest
    # entries; condition number of A ~1e2, a few dozen updates); a non-symmetric kernel checks
    # that rows and columns are kept apart
    n = 6
    kernel = halfspace(n)
    kernel[n - 1, n] *= 1.2  # offset (0, +1) stiffer than (0, -1): G1 not symmetric
    g = kernel[None] / DT
    law = SpringLaws.from_law(PowerLawSprings(5e8), n * n, 3e-4)
    eng = engine_mod.Engine(g, DT, np.zeros(n * n), (n, n), law, correction=True)
    assert not eng.symmetric
    op, kept = eng._operator(), eng._kept()
    rng = np.random.default_rng(3)
    c = rng.uniform(1e-6, 5e-6, n * n)  # 1/k [m N-1], the same order as G1's diagonal
    members = list(rng.permutation(n * n)[:20])
    for e in members:
        assert engine_mod._add(op, kept, e, c[e])
    for e in members[3:9]:
        engine_mod._remove(kept, e)
    position = int(eng.position[members[12]])
    c[members[12]] *= 3.0
    assert engine_mod._rescale(op, kept, position, c[members[12]])
    count = int(eng.kstate[0])
    idx = eng.kept[:count]
    assert sorted(idx) == sorted(members[:3] + members[9:])
    g1 = np.array(
        [
            [kernel[i // n - j // n + n - 1, i % n - j % n + n - 1] for j in range(n * n)]
            for i in range(n * n)
        ]
    )
    direct = np.linalg.inv(np.diag(c[idx]) + g1[np.ix_(idx, idx)])
    kept_inverse = eng.ainv[:count, :count]
    assert np.allclose(kept_inverse, direct, rtol=0, atol=1e-10 * np.abs(direct).max())
    correction = (g1[:, idx] @ direct).T
    assert np.allclose(eng.corr[:count], correction, rtol=0, atol=1e-10 * np.abs(correction).max())


@pytest.mark.parametrize("symmetric", [True, False])
@pytest.mark.parametrize("loaded", [14, 36])
def test_chord_direction_from_the_kept_inverse_equals_the_direct_one(symmetric, loaded):
    # the engine's chord direction without a correction matrix, -r + G1[:, k] y with
    # y = A^-1 r_k from a float32 copy of A^-1 (its lower triangle when G1 is symmetric; with
    # every element kept, -diag(c) y), against the float64 direct formula: float32 rounding
    # of A^-1 and r_k (~6e-8 relative, times the condition number ~1e2 of A and the
    # cancellation in -r + G1 y, ~1e1 here) stays below 1e-4 of the largest component
    n = 6
    kernel = halfspace(n)
    if not symmetric:
        kernel[n - 1, n] *= 1.2
    eng = engine_mod.Engine(kernel[None] / DT, DT, np.zeros(n * n), (n, n),
                            SpringLaws.from_law(PowerLawSprings(5e8), n * n, 3e-4))  # fmt: skip
    assert eng.symmetric == symmetric and eng.corr.shape[0] == 0
    op, kept = eng._operator(), eng._kept()
    rng = np.random.default_rng(5)
    c = rng.uniform(1e-6, 5e-6, n * n)
    members = rng.permutation(n * n)[:loaded]
    for e in members:
        assert engine_mod._add(op, kept, e, c[e])
    r = rng.standard_normal(n * n) * 1e-6
    d = np.empty(n * n)
    engine_mod._kept_direction(op, kept, r, d)
    idx = eng.kept[:loaded]
    g1 = np.array(
        [
            [kernel[i // n - j // n + n - 1, i % n - j % n + n - 1] for j in range(n * n)]
            for i in range(n * n)
        ]
    )
    y = np.linalg.solve(np.diag(c[idx]) + g1[np.ix_(idx, idx)], r[idx])
    direct = -r + g1[:, idx] @ y
    assert np.allclose(d, direct, rtol=0, atol=1e-4 * np.abs(direct).max())


_THREADS_SCRIPT = """
import hashlib, numpy as np, sys
sys.path.insert(0, {tests!r})
from test_engine import DT, halfspace, law_of, rough, zener
from tyreroad.contact.solver.drivers import SolverSettings, run_time
from tyreroad.contact.solver.loading import Loading, harmonic
import tyreroad.contact.solver.engine as engine, tyreroad.contact.solver.history as history
# FFTW_MEASURE chooses plans by timing them, so two processes on loaded cores may run other
# (equally exact) algorithms, ~1e-14 apart; estimated plans are the same in every process
engine._MEASURE = engine._ESTIMATE
history._FFTW_FLAGS = ("FFTW_ESTIMATE",)
n = 16  # large enough that the grid and its FFTs would be split if anything were threaded
loading = Loading(harmonic(6e-5, 3e-5, 300.0, 200, DT), np.ones(200, bool), None, 6e-5)
out = run_time(zener(halfspace(n)), DT, rough(n, 4e-5, 7), (n, n), loading,
               law_of("table", n * n), SolverSettings(stiffness=False)).arrays()
digest = hashlib.sha256(out["element_force"].tobytes() + out["compression"].tobytes())
# the history in chunks of 100 spectral points (the path of large grids)
from tyreroad.contact.solver.engine import Engine
eng = Engine(zener(halfspace(n)), DT, rough(n, 4e-5, 7), (n, n), law_of("table", n * n),
             history_chunk=100)
assert eng._history()[12].size > 3
fields = [np.zeros((200, n * n)) for _ in range(3)]
assert eng.run(loading.approach, np.ones(200, bool), *fields, np.zeros((200, 4))) == 200
digest.update(fields[0].tobytes() + fields[1].tobytes())
print(digest.hexdigest())
"""


def test_engine_results_do_not_depend_on_the_number_of_threads():
    # the same runs in fresh processes limited to 1 and allowed 2 threads (numba, OpenMP,
    # BLAS), one of them with the history in chunks: the bytes of every force and
    # compression are identical (FFTW plans estimated, not measured: a measured plan may
    # differ between processes, which is not what this test is about)
    digests = []
    script = _THREADS_SCRIPT.format(tests=os.path.dirname(__file__))
    for threads in ("1", "2"):
        env = dict(os.environ)
        for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                     "TYREROAD_ENGINE_THREADS"):  # fmt: skip
            env[name] = threads
        done = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
        )
        digests.append(done.stdout.strip().splitlines()[-1])
    assert digests[0] == digests[1]
    assert len(digests[0]) == len(hashlib.sha256().hexdigest())


def test_engine_threads_give_the_same_bits_in_one_process():
    # one and two threads (the second gathers the older blocks' delay-line terms during each
    # block and takes half of the flush's chunks) on a run whose contact set changes, the
    # history in chunks of 100 spectral points (the flush is split), Ng = 32 in blocks of 4
    # (many flushes): every force, compression and summary value is the same float (the same
    # operations in the same order; in one process the FFTW plans are the same)
    n = 16
    g = zener(halfspace(n))
    z1 = rough(n, 4e-5, seed=7)
    approach = harmonic(6e-5, 3e-5, 300.0, 240, DT)
    outputs = []
    for threads in (1, 2, 1):
        eng = engine_mod.Engine(g, DT, z1, (n, n), law_of("table", n * n), block=4,
                                history_chunk=100, threads=threads)  # fmt: skip
        assert eng._history()[12].size > 3
        fields = [np.zeros((240, n * n)) for _ in range(3)]
        summary = np.zeros((240, 4))
        assert eng.run(approach, np.ones(240, bool), *fields, summary) == 240
        outputs.append(b"".join(a.tobytes() for a in (*fields, summary)))
    assert np.ptp(summary[:, 1]) > 0  # the contact set changes during the run
    assert engine_mod._WORKER  # the two-thread run used the worker
    assert outputs[0] == outputs[1] == outputs[2]


@pytest.mark.parametrize("parts", [1, 3])
def test_history_gathered_early_equals_the_flush_alone(parts):
    # the delay line's older terms gathered during a block (_history_partial, what the worker
    # thread does) and then the flush, against the flush computing them itself: the same bits
    # of w_old at every step (the same sums in the same order); one part (K = 1): nothing to
    # gather, the flush starts the sum
    rng = np.random.default_rng(5)
    block, shape = 4, (4, 5)
    g = rng.standard_normal((block * parts, 7, 9))
    g = 0.5 * (g + g[:, ::-1, ::-1])
    engines = [engine_mod.Engine(g, 1e-3, np.zeros(20), shape, None, "rigid", block=block,
                                 history_chunk=13) for _ in range(2)]  # fmt: skip
    hists = [e._history() for e in engines]
    rest = rng.standard_normal(20)
    for hist in hists:
        engine_mod.fill_history(hist, rest)
    w = np.empty((2, 20))
    for step in range(6 * block):
        if step % block == 1:
            engine_mod._history_partial(hists[1])
        for i, hist in enumerate(hists):
            engine_mod._history_w(hist, w[i])
        assert w[0].tobytes() == w[1].tobytes()
        f = rng.standard_normal(20)
        for hist in hists:
            engine_mod._history_push(hist, f)
    assert hists[1][9][4] == 0 and hists[1][9][2] == 6  # every gathered part was used


@pytest.mark.parametrize(("symmetric", "chunk"), [(True, None), (False, None), (True, 13)])
def test_history_sub_blocks_equal_the_sum_over_every_lag_bit_for_bit(symmetric, chunk):
    # the direct part in sub-blocks (_presum: the older lags of 4 coming steps summed into
    # their far rows once, each step sums its own sub-block's lags) against the same tuple
    # with one sub-block of the whole block (every step sums all its lags): the same products
    # added in the same order (sources oldest first), so the same bits of w_old at every
    # step, over 3 blocks of 14 steps (sub-blocks of 4, 4, 4, 2) from a filled rest state
    rng = np.random.default_rng(21)
    block, shape = 14, (4, 5)
    g = rng.standard_normal((3 * block, 7, 9))
    if symmetric:
        g = 0.5 * (g + g[:, ::-1, ::-1])
    hists = []
    for sub in (engine_mod._SUB, block):
        eng = engine_mod.Engine(g, 1e-3, np.zeros(20), shape, None, "rigid", block=block,
                                history_chunk=chunk)  # fmt: skip
        hist = eng._history()
        hists.append((eng, hist[:13] + (sub,) + hist[14:]))
    assert (hists[0][1][0].shape[0] > 0) == symmetric
    rest = rng.standard_normal(20)
    for _, hist in hists:
        engine_mod.fill_history(hist, rest)
    w = np.empty((2, 20))
    for _ in range(3 * block):
        for i, (_, hist) in enumerate(hists):
            engine_mod._history_w(hist, w[i])
        assert w[0].tobytes() == w[1].tobytes()
        f = rng.standard_normal(20) * (rng.random(20) < 0.6)
        for _, hist in hists:
            engine_mod._history_push(hist, f)


@pytest.mark.parametrize(
    ("block", "symmetric", "chunk"),
    [(b, s, None) for b in (1, 3, 8, None) for s in (True, False)]
    + [(None, True, 7), (3, False, 5)],
)
def test_compiled_history_equals_the_dense_sum(block, symmetric, chunk):
    # the engine's compiled history (_history_fill / _history_w / _history_push: direct lags in
    # the running block, the delay line of block spectra) against the plain double sum of
    # eq. (29) over 3 Ng steps from a filled rest state; a symmetric kernel takes the real
    # spectra of the direct part, an asymmetric one the complex; a small chunk splits the
    # 48 spectral points into chunks (the path of large grids, FFTW plans per chunk):
    # rounding only (1e-12 relative)
    from tyreroad.contact.solver.history import DenseHistory

    rng = np.random.default_rng(13)
    ng, shape = 20, (4, 5)
    g = rng.standard_normal((ng, 7, 9))
    if symmetric:
        g = 0.5 * (g + g[:, ::-1, ::-1])
    eng = engine_mod.Engine(
        g, 1e-3, np.zeros(20), shape, None, "rigid", block=block, history_chunk=chunk
    )
    hist = eng._history()
    assert (hist[12].size > 2) == (chunk is not None)
    assert (hist[0].shape[0] > 0) == symmetric  # the real direct part is taken when it exists
    dense = DenseHistory(g, 1e-3, shape)
    rest = rng.standard_normal(shape)
    dense.fill(rest)
    engine_mod.fill_history(hist, rest.ravel())
    w = np.empty(20)
    worst = 0.0
    for _ in range(3 * ng):
        expected = dense.history().ravel()
        engine_mod._history_w(hist, w)
        worst = max(worst, np.abs(w - expected).max() / np.abs(expected).max())
        f = rng.standard_normal(shape) * (rng.random(shape) < 0.6)
        dense.push(f)
        engine_mod._history_push(hist, f.ravel())
    assert worst < 1e-12


@pytest.mark.slow
def test_engine_equals_the_reference_when_the_contact_set_crosses_the_exact_newton_limit():
    # a nearly flat 12 x 12 window driven from 4 to all 144 elements in contact (1,200 Hz,
    # 70 um about an 80 um preload, 150 steps): the engine's exact Newton (fresh Cholesky, up
    # to _EXACT_LIMIT loaded elements) and its kept inverse (bordered, downdated, refreshed,
    # beyond it) both run and hand over to each other; both meet the Newton tolerance 1e-10
    # of |b|, so the fields agree with the reference to 1e-9 of their largest values
    n = 12
    g = zener(halfspace(n))
    z1 = rough(n, 5e-6, seed=5)
    steps = 150
    loading = Loading(harmonic(8e-5, 7e-5, 1200.0, steps, DT), np.ones(steps, bool), None, 8e-5)
    runs = [
        run_time(
            g,
            DT,
            z1,
            (n, n),
            loading,
            law_of("table", n * n),
            SolverSettings(compiled=compiled, stiffness=False),
        ).arrays()
        for compiled in (True, False)
    ]
    engine, reference = runs
    for key in ("total_force", "element_force", "compression"):
        assert np.allclose(
            engine[key], reference[key], rtol=0, atol=1e-9 * np.abs(reference[key]).max()
        ), key
    assert np.array_equal(engine["active_elements"], reference["active_elements"])
    active = reference["active_elements"]
    assert np.any(active > engine_mod._EXACT_LIMIT) and np.any(active <= engine_mod._EXACT_LIMIT)


def test_working_set_equals_the_whole_grid():
    # the springs step on a working set of candidates (b > -b_max / 2, rebuilt when an element
    # outside it could touch) against the step on the whole 12 x 12 grid, over 800 steps of a
    # 300 Hz approach with elements entering and leaving: both meet the Newton tolerance 1e-10
    # of |b|, so forces and compressions agree to 1e-9 of their largest values; the working
    # set must have been rebuilt at least once and stay smaller than the grid
    from tyreroad.contact.solver.drivers import _solve_one
    from tyreroad.contact.solver.operator import Compliance

    n = 12
    g = zener(halfspace(n))
    z1 = rough(n, 4e-5, seed=7)
    law = law_of("table", n * n)
    steps = 800
    delta = harmonic(6e-5, 3.5e-5, 300.0, steps, DT)
    rest = Compliance(DT * g.sum(axis=0), (n, n))
    state = _solve_one(
        rest, z1 - (z1.max() - 6e-5), law, np.arange(n * n), [], SolverSettings(stiffness=False)
    )
    fields = []
    for working_set in (False, True):
        eng = engine_mod.Engine(
            g, DT, z1, (n, n), law, initial=(state.force, state.compression),
            working_set=working_set,
        )  # fmt: skip
        out = [np.zeros((steps, n * n)) for _ in range(3)]
        summary = np.zeros((steps, 4))
        assert eng.run(delta, np.ones(steps, bool), *out, summary) == steps
        fields.append(out)
    assert eng.ws_state[1] >= 1 and 0 < eng.ws_size < n * n
    for whole, part in zip(fields[0][:2], fields[1][:2], strict=True):
        assert np.allclose(part, whole, rtol=0, atol=1e-9 * np.abs(whole).max())
    # recording every 7th step only: outside the working set the compressions are then
    # computed on those steps and the last (G1 >= 0 here); they must be the whole grid's
    record = np.arange(steps) % 7 == 3
    sparse = engine_mod.Engine(g, DT, z1, (n, n), law, initial=(state.force, state.compression),
                               working_set=True)  # fmt: skip
    assert sparse.g1_nonnegative
    out = [np.zeros((int(record.sum()), n * n)) for _ in range(3)]
    assert sparse.run(delta, record, *out, np.zeros((steps, 4))) == steps
    for whole, part in zip(fields[0][:2], out[:2], strict=True):
        assert np.allclose(part, whole[record], rtol=0, atol=1e-9 * np.abs(whole).max())
    last = fields[0][1][-1]
    assert np.allclose(sparse.compression, last, rtol=0, atol=1e-9 * np.abs(last).max())
    touching = fields[0][0] > 0
    assert np.any(touching[1:] & ~touching[:-1]) and np.any(~touching[1:] & touching[:-1])


def test_anderson_mixing_equals_its_readable_twin_and_solves_a_linear_chord():
    # the compiled mixing (_anderson: pairs in a ring, Cholesky with dropped pivots) against
    # the readable least squares (newton.anderson_direction) to rounding (1e-12 relative: a
    # 3 x 3 normal system of condition ~1e3); and on a linear chord iteration x <- x + P(b - Jx)
    # with P = J0^-1 of a drifted J the mixed iteration converges in fewer steps than the plain
    # one (the pairs span the few slow error modes of I - P J)
    from tyreroad.contact.solver.newton import anderson_direction

    rng = np.random.default_rng(4)
    m = 30
    accel = engine_mod.new_accel(m, 3)
    xs, ds = [], []
    for _ in range(5):
        x, d = rng.standard_normal(m), rng.standard_normal(m)
        xs.append(x)
        ds.append(d.copy())
        engine_mod._anderson(accel, x, d)
        pairs = min(len(xs) - 1, 3)
        dx = np.array([xs[-i] - xs[-i - 1] for i in range(1, pairs + 1)]).reshape(pairs, m)
        df = np.array([ds[-i] - ds[-i - 1] for i in range(1, pairs + 1)]).reshape(pairs, m)
        expected = anderson_direction(ds[-1], dx, df)
        assert np.allclose(d, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    # a dependent pair (the same difference twice) is dropped, not divided by zero
    engine_mod._anderson_reset(accel, False)
    base = rng.standard_normal(m)
    for x in (base, 2 * base, 3 * base):
        d = x.copy()
        engine_mod._anderson(accel, x, d)
        assert np.all(np.isfinite(d))

    a = rng.standard_normal((m, m))
    j0 = np.eye(m) + 0.2 * a @ a.T / m
    j = j0 + np.diag(rng.uniform(0.0, 0.1, m))  # the drift since P was made
    p = np.linalg.inv(j0)
    b = rng.standard_normal(m)
    counts = []
    for mixed in (False, True):
        accel = engine_mod.new_accel(m, 3)
        x = np.zeros(m)
        count = 0
        while np.abs(b - j @ x).max() > 1e-12 * np.abs(b).max() and count < 200:
            d = p @ (b - j @ x)
            if mixed:
                engine_mod._anderson(accel, x, d)
            x = x + d
            count += 1
        counts.append(count)
    assert counts[1] < 0.8 * counts[0], counts  # measured 8 against 12 iterations


def test_engine_threads_default_takes_a_second_thread_only_on_a_free_core(monkeypatch):
    """TYREROAD_ENGINE_THREADS wins when set; unset, two threads when the 1-minute load average
    leaves one of the process's cores free, else one (the results are the same bits either
    way: test_engine_threads_give_the_same_bits_in_one_process)."""
    import os

    from tyreroad import threads

    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.delenv("TYREROAD_ENGINE_THREADS", raising=False)
    for load, expected in ((0.2, 2), (1.0, 2), (1.3, 1), (7.5, 1)):
        monkeypatch.setattr(os, "getloadavg", lambda load=load: (load, load, load))
        assert threads.engine_threads() == expected, load
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0}, raising=False)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert threads.engine_threads() == 1  # one core: nothing to share
    for setting, expected in (("2", 2), ("1", 1), ("0", 1), ("many", 1)):
        monkeypatch.setenv("TYREROAD_ENGINE_THREADS", setting)
        assert threads.engine_threads() == expected, setting


def test_compiled_predictor_chooses_the_orders_of_the_reference():
    # the adaptive predictor's order choice (all six orders in one pass once usable,
    # engine._order_errors_5) and its predictions against the readable Predictor over 60
    # smooth-plus-noise steps: the order choice makes the same products and sums in the same
    # order, so the same order at every step; the predictions differ from the reference's
    # BLAS product only by rounding (1e-14 of the largest: 6 terms of binomial weights <= 20)
    from tyreroad.contact.solver.drivers import Predictor

    m = 50
    rng = np.random.default_rng(11)
    phase = rng.uniform(0, 2 * np.pi, m)
    reference = Predictor(m, 5, adaptive=True)
    weights = reference.weights.copy()
    recent, pstate = np.zeros_like(reference.recent), np.array([0, 2], dtype=np.int64)
    predicted = np.empty(m)
    orders = set()
    for step in range(60):
        z = 1e-5 * np.sin(0.05 * step + phase) + 1e-9 * rng.standard_normal(m) * (step % 7 == 0)
        if step:
            engine_mod._predict(recent, weights, pstate, True, z, predicted)
            expected = reference.predict()
            assert np.allclose(predicted, expected, rtol=0, atol=1e-14 * np.abs(expected).max())
        reference.push(z)
        engine_mod._predictor_push(recent, weights, pstate, True, z)
        assert pstate[1] == reference.order
        orders.add(reference.order)
    assert len(orders) >= 3  # the choice moves: the comparison is not of one fixed order

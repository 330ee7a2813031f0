"""Benchmark cases of rolling contact (``tyreroad bench``).

- ``rolling.block_20x20``: a crowned wheel rolling a 20 x 20-element contact window (1 mm
  elements) over a rough strip, nonlinear springs (F = c zeta^1.5), 256-sample Zener Green's
  functions at 51.2 kHz, 40 N; the compiled rolling loop
  (:mod:`tyreroad.contact.solver.rolling_engine`) and the reference loop side by side in one
  run (steps/s of the time loop after its first 256 steps, medians of 3; both on one BLAS
  thread), target 5,000 steps/s.
- ``rolling.footprint_window`` (slow): the rough-road footprint case of the issue: a 120 x 80 mm
  window of 1 mm elements (9,600) rolling a whole 300 x 80 mm seeded chippings strip under
  3.5 kN, springs, on the footprint loop (:mod:`~tyreroad.contact.solver.rolling_footprint`),
  alternated with the reference loop (the code before) for a few steps: steps/s (target 200),
  the counted floor (:func:`footprint_floor`), memory.
- ``rolling.moving_frame_20_speeds``: the moving-frame (Doppler) resistance-speed curve, 20
  speeds (target < 10 s).
- ``rolling.rigid_footprint`` (slow): the footprint window in rigid contact on the compiled
  rigid loop (:mod:`~tyreroad.contact.solver.rolling_rigid`), 3 runs of 356 steps (17-30 s
  in all): steps/s, the counted floor. Measured: 95.3 / 94.0 steps/s CPU / wall at load 1.9
  (92.2 / 63.3 at load 2.4), floor as run 264 (65 MFlop, 83 MB a step), 0.36 of it; against
  the reference loop's 0.95 / 1.51 steps/s wall / CPU in one process (98x wall). On the
  per-kernel product grids of :func:`~.rolling_footprint.window_products` (G1's 144 x 100
  instead of the static kernel's 240 x 160): 185.8 / 160.2 at load 0.6, floor 260, 0.71.

Measured (2026-12, 2 cores shared with other jobs): block, the compiled loop with the coupled
Newton and the lag-cut history (:mod:`~tyreroad.contact.solver.rolling_engine`) against the loop
before (nested load Newton, full 144 x 40 history), alternated in one process, medians of 5 runs:
5,659 against 1,242 steps/s CPU time (2,813 against 620 wall) at load 8.5; 3,040 against 788 (1,170
against 307 wall) in an earlier run at load 8. Floor (coupled count) 11,500 steps/s, the history
alone 13,900 (J = 100 lags on an 80 x 40 grid). Earlier (the loop before): 1,130 steps/s wall at
load ~3, the reference 167-284. Footprint window (load
average 8-9, alternated, 3 whole runs of 456 steps against 2 reference runs of 3 steps):
18.2 steps/s wall (17.3-19.7), 45.6 CPU, against the reference loop's 0.23 / 0.46 (79x wall,
99x CPU; its rest state alone ~30 s); the whole strip 28-30 s with the rest state; ~1,700
elements in contact, 6.4 joint Newton iterations and ~111 FFT products a step; floor as run
181 steps/s (84 MFlop and 110 MB a step; the history alone 838): 0.25 of it in CPU time; peak
traced memory 356 MiB (the periodic history's delay line). Steps of the code: Jacobi CG on
the window's grid 11.4 / 28.5 steps/s (150 products; load ~7), products on the contact's box
15.7 / 39.3 (alternated with the former, 1.36x; load ~9), the Gauss-Seidel preconditioner
18.2 / 45.6 (111 products); the force-extrapolating predictor, the projected CG for the load (no
tangent solves), stiffness-weighted Eisenstat-Walker stops and the loaded elements stepping by
u / k (:mod:`~.rolling_footprint`): 32.9 / 69.7 against 17.4 / 36.8 for the code before (medians of
5 runs alternated in one shell, load average 8-12; 1.9x), 4.29 Newton iterations and 50.1 products
a step, floor as run 336-340 steps/s (44 MFlop and 62-64 MB a step; the history alone 900-980):
0.21 of it in CPU time, the target 200 not reached. (Before: the reference loop, rigid, ~2,500
elements in contact, 0.24 steps/s, 1 GB peak.) Then (:mod:`~.rolling_footprint`'s profile: the
time loop's products had run on the static kernel's grid, 240 x 160, not the 144 x 100 the floor
counted): a product grid per kernel, a box of 80 x 100, the line search's laws once, lighter
sweeps: 178.6 / 178.6 steps/s CPU / wall against 87.5 / 87.0 for the code before (medians of 5
whole runs alternated in one shell, load average 0.6-1.1; 2.04x), 171.5 / 119 against 83.5 /
57.7 at load 3.1-3.7; the same 4.29 Newton iterations and 50.1 products a step; the bench at
load 1.0: 159 steps/s (158-162, wall equal to CPU), 3.5-3.6 s for the strip, floor as run 378
(41 MFlop, 58 MB a step), 0.42 of it; at load 3.6: 180 CPU, 133 wall; peak traced memory 252
MiB (356 before); on the engine's newer history kernels (load 2.6): 184 steps/s, wall equal to
CPU, floor 375, 0.49 of it; then the products on grids over the sources' columns
(:func:`~.rolling_footprint.span_products`: 96 x 100 and 72-75 x 100 for 144 x 100 and the box's
80 x 100) and lighter conjugate-gradient passes: 196.1 against 171.1 steps/s CPU for the code
before (medians of 6 whole runs alternated in one shell, load 3.3-4.4; 205.7 against 182.8 in
the quietest pair, wall equal to CPU), the same 4.29 Newton iterations and 50.1 products a step;
the bench at load 5.8: 195 steps/s CPU (97 wall), floor as run 423 (35 MFlop, 52 MB a step, the
products counted on the grids they ran on), 0.46 of it; the target 200 steps/s met on a quiet
core only.
Moving-frame curve of 20 speeds: 5.1 s against 52.5 s for the code before (alternated in one
process, medians of 5, load average 5.5-8; coefficients equal to 7e-15): the LU solves on one
BLAS thread (two threads spinning on a loaded machine made each ~30x slower), the load and the
active set in one iteration (:func:`~tyreroad.contact.solver.moving_frame.loaded_lcp`), the
compliance on one quadrant of the wavenumber grid, contiguous warm-started chains of speeds on
dask threads (no process start-up). Earlier: 19.5-22.6 s under load (5.1 s quiet).

Floor of a rolling step (per step, :func:`rolling_floor`): the history term on one periodic grid
of ``window + reach + travel`` columns (:func:`tyreroad.contact.solver.history.partitioned_cost`;
the travel of the window over the lags that reach it, J - 1 steps: 39 of 78 columns at block
scale, over the J = 100 lags) plus the per-step solve: at block scale the coupled Newton's
Cholesky of the contact set and two products with its columns of G1 per iteration; else at
least one product with the dense window compliance per Newton iteration (M^2 doubles
streamed: 400 elements 1.3 MB; 10,000 elements do not fit a dense matrix and use FFT
products, ~5 per iteration) and, under a load, ~3 solves for the approach.
"""

from __future__ import annotations

import os
import time
import tracemalloc

import numpy as np

from tyreroad.bench import BenchCase
from tyreroad.contact.interface.laws import PowerLawSprings, SpringLaws
from tyreroad.contact.solver.bench import machine_rates
from tyreroad.contact.solver.history import default_partition, partitioned_cost
from tyreroad.contact.solver.rolling import Wheel, roll
from tyreroad.contact.solver.rolling_engine import lag_cut
from tyreroad.threads import pinned
from tyreroad.tread_model.love import element_influence
from tyreroad.tread_model.timedomain import separable_zener_greens

E, NU, A = 25e6, 0.48, 1e-3
FS = 51200.0
DT = 1.0 / FS


def _zener(static: np.ndarray, ng: int = 256, ratio: float = 3.0, tau: float = 1e-4):
    return separable_zener_greens(static, DT, ng, ratio, tau)


def _static(ny: int, nx: int) -> np.ndarray:
    return element_influence(A * np.arange(-(nx - 1), nx), A * np.arange(-(ny - 1), ny), A, E, NU)


def rolling_floor(
    ny: int,
    window: int,
    reach: int,
    ng: int,
    iterations: float,
    travel: int = 0,
    contact: float | None = None,
) -> dict:
    """Floor of a rolling step: seconds per step at the measured machine rates.

    The history term on one grid periodic along the strip of ``window + reach + travel``
    columns (the exact history of the compiled loop, :mod:`~.rolling_engine`; the reference's
    ~2.5 live segments of ``2 (window + reach)`` columns cost ~2-3 times more) by
    :func:`tyreroad.contact.solver.history.partitioned_cost` (partition length
    :func:`~tyreroad.contact.solver.history.default_partition`), the larger of its flop and byte
    time,
    plus the per-step solve: per Newton iteration one product with the dense window compliance
    (M^2 doubles streamed) up to M = 2,000 elements, ~5 FFT products beyond; or, given the
    ``contact`` set n (the compiled loop's coupled Newton on small windows), per iteration a
    Cholesky factorisation of the n x n contact matrix (n^3 / 3 flops) and two products with
    the n loaded columns of G1 (2 n M doubles from cache at the matrix-vector rate).

    Parameters
    ----------
    ny : int
        Rows of the window (elements across).
    window : int
        Columns of the candidate window.
    reach : int
        Column reach L of the Green's functions (largest offset held).
    ng : int
        Time samples Ng of the Green's functions.
    iterations : float
        Newton iterations per step (including the load's approach solves).
    travel : int
        Columns the window moves in Ng steps.
    contact : float, optional
        Elements in contact (the coupled Newton's count; None: the dense-product count).

    Returns
    -------
    dict
        ``floor_seconds_per_step``, ``history_floor`` and ``solve_floor`` [s].
    """
    rates = machine_rates()
    flops_rate, bandwidth = rates["flops"], rates["daxpy"]  # [flop/s], streaming [byte/s]
    period = window + reach + travel
    # padded to >= the period; the compiled loop's partitioned history
    cost = partitioned_cost(ng, (ny, (period + 2) // 2), default_partition(ng))
    history = max(cost["flops"] / flops_rate, cost["bytes"] / bandwidth)
    m = ny * window
    if contact is not None:
        n = float(contact)
        solve = iterations * (n**3 / 3.0 / flops_rate + 2 * 8.0 * n * m / rates["dgemv"])
    elif m <= 2000:
        solve = iterations * 8.0 * m * m / bandwidth
    else:
        solve = iterations * 5 * (2.5 * 4 * m * np.log2(4 * m) / flops_rate)
    return {"floor_seconds_per_step": history + solve, "history_floor": history,
            "solve_floor": solve}  # fmt: skip


def _case(ny, nx, ng=256, radius=0.3, crown=0.1, load=40.0):
    g = _zener(_static(min(ny, 20), 20), ng)
    road = 2e-5 * np.random.default_rng(3).standard_normal((ny, nx))
    wheel = Wheel(speed=20.0, radius=radius, crown_radius=crown, start=0.08, load=load)
    return g, road, wheel


def _timed(g, road, wheel, steps, law, formulation, window, engine, memory=False):
    """One run: steps/s of the time loop after its first 256 steps (the progress reports;
    the rest state, plans and kernel spectra excluded; a run of at most 256 steps: of the whole
    run, set-up included), set-up seconds, peak traced memory."""
    marks = []

    def progress(n, total, stage):
        marks.append((n, time.perf_counter(), time.process_time()))

    if memory:
        tracemalloc.start()
    t, cpu = time.perf_counter(), time.process_time()
    r = roll(g, DT, road, A, wheel, steps, law, formulation, window, progress=progress,
             engine=engine)  # fmt: skip
    seconds, cpu_seconds = time.perf_counter() - t, time.process_time() - cpu
    peak = tracemalloc.get_traced_memory()[1] if memory else 0
    if memory:
        tracemalloc.stop()
    (n0, t0, c0), (n1, t1, c1) = marks[0], marks[-1]
    if n1 == n0:  # one report (a run of <= 256 steps, the smoke run): the whole run's rates
        return r, steps / seconds, 0.0, seconds, peak, steps / max(cpu_seconds, 1e-9)
    setup = t0 - t - n0 * (t1 - t0) / (n1 - n0)
    return r, (n1 - n0) / (t1 - t0), setup, seconds, peak, (n1 - n0) / (c1 - c0)


def _rows_of(out, name, g, road, wheel, steps, law, window, engine, repeats=3):
    """One path of the block case: a run tracing memory, then ``repeats`` timed runs (median)."""
    r, _, setup, seconds, peak, _ = _timed(
        g, road, wheel, steps, law, "springs", window, engine, True
    )
    runs = [_timed(g, road, wheel, steps, law, "springs", window, engine) for _ in range(repeats)]
    rates = [run[1] for run in runs]
    out[f"{name}_seconds"] = seconds
    out[f"{name}_steps_per_second"] = float(np.median(rates))
    out[f"{name}_steps_per_second_runs"] = [float(x) for x in rates]
    # CPU time of the process (single-threaded loop): what the run costs on a loaded machine
    out[f"{name}_cpu_steps_per_second"] = float(np.median([run[5] for run in runs]))
    out[f"{name}_setup_seconds"] = float(setup)
    out[f"{name}_peak_memory_mib"] = peak / 2**20
    out["active_elements_mean"] = float(np.mean(r.active_elements))


def block_20x20(steps: int = 512, repeats: int = 3) -> dict:
    """Bench case ``rolling.block_20x20``: 512 steps of a crowned wheel, 20 x 20 window, springs;
    the compiled loop and the reference side by side in one run.

    Parameters
    ----------
    steps : int
        Steps per run (the rate is timed from the progress report at step 256 on; shorter runs,
        the smoke run's, are timed whole).
    repeats : int
        Timed runs per path (median).

    Returns
    -------
    dict
        ``seconds`` of the compiled run; per path (``compiled_``, ``reference_``): seconds of
        the run, steps/s (median of 3 runs after a run that also traces memory), set-up
        seconds, peak traced memory [MiB]; their ratio; the target 5,000 steps/s, the floor
        and the fraction of it; mean contact elements; the load average of the machine.
    """
    ny, nx, window = 20, 400, 20
    law = SpringLaws.from_law(PowerLawSprings(2e8), ny * nx, 1e-4, 128)
    g, road, wheel = _case(ny, nx, radius=0.05, crown=0.05)
    roll(g, DT, road, A, wheel, 4, law, "springs", window)  # compilation, plans
    out = {"load_average_1min": os.getloadavg()[0]}
    for name, engine in (("compiled", True), ("reference", False)):
        with pinned():  # both paths on one BLAS thread (the reference's dense solves too)
            _rows_of(out, name, g, road, wheel, steps, law, window, engine, repeats)
    # the compiled loop's history: the lags that reach the window, on their periodic grid
    position = wheel.start + wheel.speed * DT * np.arange(steps + 1)
    lags, travel = lag_cut(np.round(position / A - window / 2).astype(int), window, 19, g.shape[0])
    # per step ~4.5 coupled Newton iterations and the product of the step's displacement
    floor = rolling_floor(ny, window, 19, lags, 5.5, travel, out["active_elements_mean"])
    rate = out["compiled_steps_per_second"]
    out.update(
        seconds=out["compiled_seconds"],
        speedup=rate / out["reference_steps_per_second"],
        steps_per_second=rate,
        target_steps_per_second=5000.0,
        floor_steps_per_second=float(1.0 / floor["floor_seconds_per_step"]),
        history_floor_steps_per_second=float(1.0 / floor["history_floor"]),
        history_lags=lags,
        history_period_columns=window + 19 + travel,
        fraction_of_floor=float(rate * floor["floor_seconds_per_step"]),
        reference_fraction_of_floor=float(
            out["reference_steps_per_second"] * floor["floor_seconds_per_step"]
        ),
        load_average_1min_end=os.getloadavg()[0],
    )
    return out


def chippings_strip(length: float = 0.3, width: float = 0.08, seed: int = 2008) -> np.ndarray:
    """Element heights z1 = z_max [m] of 1 mm elements on a seeded synthetic chippings road.

    The ``dense_asphalt_0_8_chippings`` recipe of :mod:`tyreroad.contact.road.synthetic`
    (MPD 0.5 mm) sampled at 0.2 mm (5 x 5 samples per element; the stones are 2-8 mm), the
    largest sample of each element.

    Parameters
    ----------
    length : float
        Strip length along x [m].
    width : float
        Strip width [m].
    seed : int
        Seed of the recipe.

    Returns
    -------
    ndarray (ny, nx)
        Element heights [m] (ny = width / 1 mm, nx = length / 1 mm).
    """
    from tyreroad.contact.road.synthetic import ChippingRecipe, chipping_heights

    per = 5  # samples per element side
    recipe = ChippingRecipe(
        "dense_asphalt_0_8_chippings", size=(length, width), resolution=A / per, seed=seed
    )
    z = chipping_heights(recipe)
    ny, nx = int(round(width / A)), int(round(length / A))
    return z[: ny * per, : nx * per].reshape(ny, per, nx, per).max(axis=(1, 3))


def footprint_floor(
    ny: int,
    window: int,
    reach: int,
    ng: int,
    travel: int,
    products: float,
    grid: tuple,
    box_products: float = 0.0,
    box_grid: tuple = (1, 1),
) -> dict:
    """Floor of a step of the footprint loop (:mod:`~.rolling_footprint`) as it runs.

    The history on the periodic grid (as :func:`rolling_floor`) plus ``products`` FFT products
    on the window's ``grid`` and ``box_products`` on the linear solves' ``box_grid`` (px x py
    real points N each): two real 2-D FFTs (2 x 2.5 N log2 N flops), the spectral product
    (3 N flops), and ~10 passes of 8 N bytes (zeroing, scatter, the transforms' reads and
    writes, gather); each part the larger of its flop and byte time at the machine's rates
    (:func:`~tyreroad.contact.solver.bench.machine_rates`).

    Parameters
    ----------
    ny : int
        Rows of the window.
    window : int
        Columns of the window.
    reach : int
        Column reach L of the Green's functions.
    ng : int
        Time samples Ng.
    travel : int
        Columns the window moves in Ng steps.
    products : float
        FFT products per step on the window's grid (the Newton's residuals and directions).
    grid : (int, int)
        The window's product grid (px, py).
    box_products : float
        FFT products per step on the box grid (the conjugate gradients).
    box_grid : (int, int)
        The box grid (px, py).

    Returns
    -------
    dict
        ``floor_seconds_per_step``, ``history_floor``, ``product_floor`` (one product) [s],
        ``flops_per_step`` and ``bytes_per_step``.
    """
    rates = machine_rates()
    flops_rate, bandwidth = rates["flops"], rates["daxpy"]
    period = window + reach + travel
    cost = partitioned_cost(ng, (ny, (period + 2) // 2), default_partition(ng))
    history = max(cost["flops"] / flops_rate, cost["bytes"] / bandwidth)

    def product(points):
        flops = 2 * 2.5 * points * np.log2(points) + 3.0 * points
        return flops, 10 * 8.0 * points, max(flops / flops_rate, 10 * 8.0 * points / bandwidth)

    full, box = product(grid[0] * grid[1]), product(box_grid[0] * box_grid[1])
    return {
        "floor_seconds_per_step": history + products * full[2] + box_products * box[2],
        "history_floor": history,
        "product_floor": full[2],
        "box_product_floor": box[2],
        "flops_per_step": cost["flops"] + products * full[0] + box_products * box[0],
        "bytes_per_step": cost["bytes"] + products * full[1] + box_products * box[1],
    }


# the footprint case: a 120 x 80 mm window of 1 mm elements on a 300 x 80 mm chippings strip
FOOTPRINT = dict(length=0.3, width=0.08, window=120, load=3500.0, radius=0.3, start=0.061)


def _footprint_run(g, road, law, wheel, steps, window, engine, memory=False) -> dict:
    """One run: steps/s (wall, CPU) of the time loop after its first 256 steps (progress
    marks; the reference loop, run for a few steps: after its rest state, marked where it
    fills its history), seconds, peak traced memory."""
    from tyreroad.contact.solver import rolling

    marks = []

    def progress(n, total, stage):
        marks.append((n, time.perf_counter(), time.process_time()))

    fill = rolling.WindowedHistory.fill
    if not engine:

        def marked_fill(self, *args):
            fill(self, *args)
            progress(0, steps, "rolling")

        rolling.WindowedHistory.fill = marked_fill

    if memory:
        tracemalloc.start()
    t, c = time.perf_counter(), time.process_time()
    try:
        r = roll(g, DT, road, A, wheel, steps, law, "springs", window, progress=progress,
                 engine=engine)  # fmt: skip
    finally:
        rolling.WindowedHistory.fill = fill
    out = {"seconds": time.perf_counter() - t, "cpu_seconds": time.process_time() - c}
    if memory:
        out["peak_memory_mib"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    if len(marks) >= 2:
        (n0, t0, c0), (n1, t1, c1) = marks[0], marks[-1]
        out["steps_per_second"] = (n1 - n0) / (t1 - t0)
        out["cpu_steps_per_second"] = (n1 - n0) / (c1 - c0)
    out["result"] = r
    return out


def footprint_window(runs: int = 3, reference_steps: int = 3) -> dict:
    """Bench case ``rolling.footprint_window``: a rough-road rolling case at footprint scale.

    A cylinder R = 0.3 m at 20 m/s under 3.5 kN (a car tyre's share of its axle load) rolls the
    whole of a 300 x 80 mm seeded chippings strip (:func:`chippings_strip`) with a 120 x 80 mm
    window of 1 mm elements (9,600 elements, ~1,700 in contact), nonlinear springs
    (F = c zeta^1.5), the bench's 256-sample Zener tread at 51.2 kHz: 456 steps, the wheel
    centre from 61 to 239 mm, the footprint loop (:mod:`~.rolling_footprint`). ``runs`` whole
    runs (median of the steps/s after the first 256 steps) alternated with runs of the
    reference loop (the code before: the Python loop with conjugate gradients) for
    ``reference_steps`` steps after its rest state, in the same process, on one BLAS thread.

    Parameters
    ----------
    runs : int
        Whole runs of the footprint loop.
    reference_steps : int
        Steps of each of the two reference runs (after its rest state, ~30 s).

    Returns
    -------
    dict
        Steps/s (wall and CPU) against the target 200, the floor and the fraction of it,
        flops and bytes per step, FFT products and Newton iterations per step, the whole
        run's seconds, the reference's steps/s, mean contact elements, peak memory, load.
    """
    from tyreroad.contact.solver import rolling_footprint

    f = FOOTPRINT
    road = chippings_strip(f["length"], f["width"])
    ny, nx = road.shape
    window = f["window"]
    g = _zener(_static(20, 20))
    law = SpringLaws.from_law(PowerLawSprings(2e8), ny * nx, 1e-4, 128)
    wheel = Wheel(speed=20.0, radius=f["radius"], start=f["start"], load=f["load"])
    steps = int(((nx - window / 2 - 0.5) * A - wheel.start) / (wheel.speed * DT))
    out = {"load_average_1min": os.getloadavg()[0], "steps": steps, "window_elements": ny * window}
    with pinned():
        roll(g, DT, road, A, wheel, 2, law, "springs", window)  # compilation, plans
        fast = [
            _footprint_run(g, road, law, wheel, steps, window, True, i == 0) for i in range(runs)
        ]
        diagnostics = dict(rolling_footprint.last_diagnostics)
        ref = [
            _footprint_run(g, road, law, wheel, n, window, False) for n in (1, 1 + reference_steps)
        ]
    r = fast[0]["result"]
    rate = float(np.median([x["steps_per_second"] for x in fast]))
    cpu_rate = float(np.median([x["cpu_steps_per_second"] for x in fast]))
    products = float(np.mean(diagnostics["products"][256:]))
    travel = int(np.ceil(g.shape[0] * wheel.speed * DT / A)) + 2
    # every product on the grid the loop chose for it (the ladder of
    # rolling_footprint.span_products over the sources' columns): the floor counts the
    # products as run, on their mean grid points (N log N at the mean N: within 1 % of the
    # sum over the grids of 72-96 x 100 points)
    points = float(np.sum(diagnostics["products"][256:] * diagnostics["product_points"][256:]))
    points /= float(np.sum(diagnostics["products"][256:]))
    newton = float(np.mean(diagnostics["newton_iterations"][256:]))
    floor = footprint_floor(ny, window, 19, g.shape[0], travel, products, (points, 1.0))
    ref_rate = float(np.median([x["steps_per_second"] for x in ref]))
    ref_cpu = float(np.median([x["cpu_steps_per_second"] for x in ref]))
    out.update(
        seconds=fast[0]["seconds"],
        whole_run_seconds=[x["seconds"] for x in fast],
        steps_per_second=rate,
        steps_per_second_runs=[x["steps_per_second"] for x in fast],
        cpu_steps_per_second=cpu_rate,
        target_steps_per_second=200.0,
        floor_steps_per_second=float(1.0 / floor["floor_seconds_per_step"]),
        history_floor_steps_per_second=float(1.0 / floor["history_floor"]),
        fraction_of_floor=float(cpu_rate * floor["floor_seconds_per_step"]),
        flops_per_step=floor["flops_per_step"],
        bytes_per_step=floor["bytes_per_step"],
        products_per_step=products,
        product_grid_points_mean=points,
        newton_iterations_per_step=newton,
        active_elements_mean=float(np.mean(r.active_elements)),
        mean_total_force=float(np.mean(r.total_force)),
        peak_memory_mib=fast[0]["peak_memory_mib"],
        reference_steps_per_second=ref_rate,
        reference_cpu_steps_per_second=ref_cpu,
        reference_steps_per_second_runs=[x["steps_per_second"] for x in ref],
        speedup=rate / ref_rate,
        speedup_cpu=cpu_rate / ref_cpu,
        load_average_1min_end=os.getloadavg()[0],
    )
    return out


def rigid_footprint(runs: int = 3, steps: int = 356) -> dict:
    """Bench case ``rolling.rigid_footprint`` (slow): the footprint case of
    :func:`footprint_window` (120 x 80 mm window on the 300 mm chippings strip, 3.5 kN, 20 m/s,
    the 256-sample Zener tread) in the rigid formulation, on the compiled rigid loop
    (:mod:`~tyreroad.contact.solver.rolling_rigid`: constrained conjugate gradients per step).

    A short case: ``runs`` runs of ``steps`` steps (each ~4 s) in one process on one BLAS
    thread; the loop's steps/s is that of the steps after the first 256 (the progress marks:
    rest state, plans and set-up excluded), wall and CPU time, medians over the runs. The floor
    (:func:`footprint_floor`) counts the history and the FFT products per step as run, all on
    the window's grid (an upper bound: most conjugate-direction products run on the smaller
    box grid); the element passes of the conjugate gradients (~6 over the window per
    iteration) are not in it. The reference loop (the code before for rigid footprint
    windows, ~1 step/s) is not run here: its rest state alone takes seconds.

    Parameters
    ----------
    runs : int
        Runs of the loop.
    steps : int
        Steps of each run (more than 256).

    Returns
    -------
    dict
        Steps/s (wall, CPU; medians and runs), the floor and the fraction of it, FFT products
        and CG iterations per step, mean contact elements, the runs' seconds, load.
    """
    from tyreroad.contact.solver import rolling_rigid
    from tyreroad.contact.solver.rolling_footprint import window_products

    f = FOOTPRINT
    road = chippings_strip(f["length"], f["width"])
    ny, nx = road.shape
    window = f["window"]
    g = _zener(_static(20, 20))
    wheel = Wheel(speed=20.0, radius=f["radius"], start=f["start"], load=f["load"])
    out = {"load_average_1min": os.getloadavg()[0], "steps": steps}

    def timed():
        marks = []

        def progress(n, total, stage):
            marks.append((n, time.perf_counter(), time.process_time()))

        t = time.perf_counter()
        r = roll(g, DT, road, A, wheel, steps, None, "rigid", window, progress=progress)
        (n0, t0, c0), (n1, t1, c1) = marks[0], marks[-1]
        return (n1 - n0) / (t1 - t0), (n1 - n0) / (c1 - c0), time.perf_counter() - t, r

    with pinned():
        roll(g, DT, road, A, wheel, 2, None, "rigid", window)  # compilation, plans
        results = [timed() for _ in range(runs)]
        diagnostics = dict(rolling_rigid.last_diagnostics)
    r = results[0][3]
    products = float(np.mean(diagnostics["products"][256:]))
    travel = int(np.ceil(g.shape[0] * wheel.speed * DT / A)) + 2
    conv, _ = window_products([DT * g[0]], ny, window)
    floor = footprint_floor(ny, window, 19, g.shape[0], travel, products, conv[0][0].shape)
    rate_cpu = float(np.median([x[1] for x in results]))
    out.update(
        steps_per_second=float(np.median([x[0] for x in results])),
        steps_per_second_runs=[x[0] for x in results],
        cpu_steps_per_second=rate_cpu,
        cpu_steps_per_second_runs=[x[1] for x in results],
        run_seconds=[x[2] for x in results],
        floor_steps_per_second=float(1.0 / floor["floor_seconds_per_step"]),
        history_floor_steps_per_second=float(1.0 / floor["history_floor"]),
        fraction_of_floor=float(rate_cpu * floor["floor_seconds_per_step"]),
        flops_per_step=floor["flops_per_step"],
        bytes_per_step=floor["bytes_per_step"],
        products_per_step=products,
        cg_iterations_per_step=float(np.mean(diagnostics["cg_iterations"][256:])),
        active_elements_mean=float(np.mean(r.active_elements)),
        mean_total_force=float(np.mean(r.total_force)),
        window_elements=ny * window,
        load_average_1min_end=os.getloadavg()[0],
    )
    return out


def moving_frame_curve(speeds: int = 20, workers: int = 2) -> dict:
    """Bench case ``rolling.moving_frame_20_speeds``: the moving-frame resistance curve, 20 speeds.

    Zener tread (4 mm, bonded), speeds 0.1-40 m/s, 14 x 24 elements of 0.5 mm, 12 N, two workers.

    Parameters
    ----------
    speeds : int
        Speeds of the curve (geometric from 0.1 to 40 m/s).
    workers : int
        Workers of the curve (:func:`~.moving_frame.resistance_curve`: chains of speeds).

    Returns
    -------
    dict
        Seconds, number of speeds, the peak resistance coefficient [1] and its speed [m/s].
    """
    from tyreroad.contact.solver.moving_frame import TreadLayer, resistance_curve
    from tyreroad.tread_model.modulus import ZenerModulus

    layer = TreadLayer(0.004, NU, 1100.0, "bonded", ZenerModulus(E, 3 * E, 1e-3))
    speed_values = np.geomspace(0.1, 40.0, speeds)
    t = time.perf_counter()
    mu = resistance_curve(layer, speed_values, 0.05, 0.05, 5e-4, (14, 24), 12.0, workers=workers)
    seconds = time.perf_counter() - t
    return {
        "seconds": seconds,
        "speeds": len(speed_values),
        "peak_coefficient": float(np.max(mu)),
        "peak_speed": float(speed_values[int(np.argmax(mu))]),
    }


CASES: list[BenchCase] = [
    BenchCase(
        "rolling.block_20x20",
        "rolling, 20x20 window, springs, rough strip, Ng = 256: steps/s (target 5,000)",
        block_20x20,
        smoke=lambda: block_20x20(steps=24, repeats=1),
    ),
    BenchCase(
        "rolling.footprint_window",
        "rolling, 120x80 mm footprint window on a 300 mm chippings strip, springs, 3.5 kN: "
        "steps/s (target 200), floor, memory",
        footprint_window,
        slow=True,
    ),
    BenchCase(
        "rolling.rigid_footprint",
        "rolling, the 120x80 mm footprint window on the chippings strip, rigid contact, 3.5 kN: "
        "steps/s of the compiled rigid loop (a short run), floor",
        rigid_footprint,
        slow=True,
    ),
    BenchCase(
        "rolling.moving_frame_20_speeds",
        "moving-frame (Doppler) resistance-speed curve, 20 speeds",
        moving_frame_curve,
        target_seconds=10.0,
        smoke=lambda: moving_frame_curve(speeds=2),  # a speed per worker
    ),
]

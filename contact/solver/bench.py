"""Benchmark cases of the contact solver (``tyreroad bench``).

- ``solver.static_curve_20x20``: quasi-static force-approach curve by the static method, 20 x 20
  elements of 1 mm, 200 approach steps, nonlinear springs on a rough window. Target < 1 s.
- ``solver.time_20x20_all_active``: time stepping with 256-sample Green's functions, all 400
  elements in contact (flat window, preloaded, 500 Hz harmonic approach). Target >= 10,000
  steps/s; real time is 51,200 steps/s at the paper's 51.2 kHz.
- ``solver.time_20x20_partial``: the same on a rough window in partial contact (~25 of 400
  elements; the contact set changes most steps). Target >= 15,000 steps/s.
- ``solver.time_footprint_150x100`` (slow): footprint scale (15,000 elements, rough window,
  partial contact, ~60 elements loaded). Target >= 500 steps/s within 2 GiB. Its engine runs
  alternate the default threads (:func:`tyreroad.threads.engine_threads`: 2 on a free core,
  else 1) with the other of 1 and 2 (``threads_<n>_steps_per_second``): a second thread pays
  in wall time only on a free core.

Each time case runs the compiled engine (:mod:`tyreroad.contact.solver.engine`) and, in the same
process, the readable reference path (:class:`~tyreroad.contact.solver.drivers.TimeStepper`,
the Python step of earlier versions) on the same problem, and reports for both the median
steps/s of several runs, and for the engine:

- the counted floor: flops and bytes per step (:func:`engine_cost`: the residual products with
  G1 (the loaded elements' columns, or an FFT pair when many are loaded), the directions (a
  Cholesky factorisation on few loaded elements, else the lower triangle of a float32 kept
  inverse, 2 n^2 bytes, and a G1 product unless every element is loaded, Anderson-mixed), the
  law, the predictor, and the history term of
  :func:`~tyreroad.contact.solver.history.partitioned_cost`) against this machine's one-core
  throughput measured once (:func:`machine_rates`: a dense matrix product for the flop rate, a
  DAXPY over the history's working set and a DGEMV on a cache-resident matrix for bandwidths),
  and the fraction of that floor reached;
- the peak memory (Python-tracked arrays, tracemalloc; the engine's state is numpy arrays) and
  the process's peak resident set;
- the real-time factor, steps/s / 51,200.

The tread in all cases is Love's half-space element kernel (static) times a standard-linear-solid
time kernel; the springs are F = c zeta^1.5 sampled into a 256-sample table
(:meth:`~tyreroad.contact.interface.laws.SpringLaws.from_law`), as springs.nc's ``table``
representation. The cost does not depend on where g comes from. The bench machine has 2 cores
shared with other work: quote medians and the noise.
"""

from __future__ import annotations

import math
import resource
import time
import tracemalloc

import numpy as np
import scipy.fft

from tyreroad.bench import BenchCase
from tyreroad.contact.interface.laws import PowerLawSprings, SpringLaws
from tyreroad.contact.solver.drivers import SolverSettings, TimeStepper, _solve_one, run_static
from tyreroad.contact.solver.engine import _EXACT_LIMIT, ANDERSON_DEPTH, Engine
from tyreroad.contact.solver.history import partitioned_cost
from tyreroad.contact.solver.loading import harmonic, ramp_approaches
from tyreroad.contact.solver.operator import Compliance
from tyreroad.threads import engine_threads, pinned
from tyreroad.tread_model.love import element_influence
from tyreroad.tread_model.timedomain import separable_zener_greens

FS = 51200.0
DT = 1.0 / FS
E, NU, A = 25e6, 0.48, 1e-3
LAW = PowerLawSprings(5e8)


def _static_kernel(ny: int, nx: int) -> np.ndarray:
    return element_influence(A * np.arange(-(nx - 1), nx), A * np.arange(-(ny - 1), ny), A, E, NU)


def _zener(static: np.ndarray, ng: int = 256, ratio: float = 3.0, tau: float = 1e-3):
    """Standard-linear-solid creep, normalised so that dt * sum_j g[j] is the static kernel."""
    return separable_zener_greens(static, DT, ng, ratio, tau)


def _rough(ny: int, nx: int, rms: float = 5e-5, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((ny + 2, nx + 2))
    z = (z[:-2, :-2] + z[1:-1, 1:-1] + z[2:, 2:] + z[1:-1, :-2] + z[:-2, 1:-1]) / 5
    return (rms * z / z.std()).ravel()


def machine_rates(n: int = 400, repeats: int = 10, working_set: int = 8 * 2**20) -> dict:
    """This machine's throughput, measured once (best of several rounds): ``flops`` [flop/s] of
    an n x n dense matrix product; ``daxpy`` [byte/s], y += a x over ``working_set`` bytes
    (8 MB ~ the history's spectra: read 2, write 1); ``dgemv`` [byte/s], an n x n matrix-vector
    product with the matrix in cache (what the Newton products stream).

    Parameters
    ----------
    n : int
        Matrix size of the product and matrix-vector tests.
    repeats : int
        Products per timing round.
    working_set : int
        Bytes of the DAXPY vectors.
    """
    with pinned(1):  # the engine runs on one core: so does the floor
        return _rates(n, repeats, working_set)


def _rates(n: int, repeats: int, working_set: int) -> dict:
    rng = np.random.default_rng(0)
    a = rng.random((n, n))
    a @ a
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(repeats):
            a @ a
        best = min(best, time.perf_counter() - t)
    flops = repeats * 2.0 * n**3 / best
    x = np.ones(working_set // 16)
    y = np.zeros_like(x)
    best = np.inf
    for _ in range(20):
        t = time.perf_counter()
        y += 1.5 * x
        best = min(best, time.perf_counter() - t)
    daxpy = 3 * x.nbytes / best
    v = np.ones(n)
    a @ v
    best = np.inf
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(200):
            a @ v
        best = min(best, (time.perf_counter() - t) / 200)
    return {"flops": flops, "daxpy": daxpy, "dgemv": a.nbytes / best}


def static_curve(n: int = 20, steps: int = 200) -> dict:
    """The static method's 200-step curve on a rough 20 x 20 window: seconds and iterations.

    Parameters
    ----------
    n : int
        Elements per side of the window.
    steps : int
        Approach steps.
    """
    compliance = Compliance(_static_kernel(n, n), (n, n))
    z1 = _rough(n, n)
    approaches = ramp_approaches(2e-4, steps)
    t = time.perf_counter()
    run_static(compliance, z1, approaches[-2:], LAW)  # loads the compiled products (numba cache)
    warm_up = time.perf_counter() - t
    t = time.perf_counter()
    trace = run_static(compliance, z1, approaches, LAW)
    seconds = time.perf_counter() - t
    return {
        "seconds": seconds,
        "approach_steps": len(approaches),
        "warm_up_seconds": warm_up,
        "newton_iterations_mean": float(np.mean(trace.iterations)),
        "final_force_N": float(trace.total_force[-1]),
        "final_active": int(trace.active_elements[-1]),
    }


def engine_cost(
    m: int,
    loaded: float,
    iterations: float,
    ng: int,
    shape,
    block: int,
    working: float | None = None,
) -> dict:
    """Flops and bytes per time step of the engine as run (its code paths, the mean loaded
    elements and iterations of the run): ``iterations + 1`` residual products with G1 (the
    loaded elements' dense columns, 2 n M flops and 8 n M bytes, when few are loaded, else an
    FFT pair on the padded grid), ``iterations`` directions (up to
    :data:`~tyreroad.contact.solver.engine._EXACT_LIMIT` loaded elements a Cholesky
    factorisation, n^3 / 3 flops, plus one product; beyond, ``A^-1 r_a`` from the lower
    triangle of the float32 kept inverse: n^2 flops, 2 n^2 bytes, one product with G1 unless
    every element is loaded, and the Anderson mixing, ~40 M flops), the law sweeps
    (~30 flops per element) and the history term of
    :func:`~tyreroad.contact.solver.history.partitioned_cost`. With a working set of
    ``working`` elements the Newton runs on it (M -> working) and one product on the whole
    grid gives the compressions outside it.

    Parameters
    ----------
    m : int
        Elements M.
    loaded : float
        Mean loaded elements per step.
    iterations : float
        Mean Newton iterations per step.
    ng : int
        Green's function samples Ng.
    shape : (ny, nx)
        Element grid.
    block : int
        History partition length L.
    working : float or None
        Mean working-set size (None: the whole grid).
    """
    ny, nx = shape
    py = scipy.fft.next_fast_len(2 * ny - 1, real=True)
    px = scipy.fft.next_fast_len(2 * nx - 1, real=True)
    grid = py * px
    pair_flops = 5.0 * grid * math.log2(grid) + 8.0 * py * (px // 2 + 1)
    pair_bytes = 4 * 8.0 * grid + 3 * 16.0 * py * (px // 2 + 1)
    size = m if working is None else working
    if working is not None or loaded <= int(0.75 * pair_flops / (2.0 * m)):
        product_flops, product_bytes = 2.0 * loaded * size, 8.0 * loaded * size
    else:
        product_flops, product_bytes = pair_flops, pair_bytes
    residual = (iterations + 1) * (product_flops + 8 * size)
    if loaded <= _EXACT_LIMIT:
        direction_flops = iterations * (loaded**3 / 3.0 + 2.0 * loaded * size)
        direction_bytes = iterations * (8.0 * loaded**2 + 8.0 * loaded * size)
    else:
        # the float32 kept inverse's lower triangle (engine._kept_direction), a product with
        # G1 unless every element is loaded, then the Anderson mixing of the chord direction
        # (engine._anderson: the new pair, the normal equations and the update over
        # ANDERSON_DEPTH pairs, k (k + 1) + 2 k + 3 k + 4 flops and ~2 k + 4 vectors per element)
        k = ANDERSON_DEPTH
        direction_flops = iterations * (loaded**2 + (k * (k + 1) + 5 * k + 4) * size)
        direction_bytes = iterations * (2.0 * loaded**2 + (2 * k + 4) * 8.0 * size)
        if loaded < size:
            direction_flops += iterations * product_flops
            direction_bytes += iterations * product_bytes
    law = (iterations + 1) * 30.0 * size
    newton_flops = residual + direction_flops + law
    newton_bytes = (iterations + 1) * product_bytes + direction_bytes
    newton_bytes += (iterations + 1) * 6 * 8.0 * size  # z, b, r, F, k streamed per iteration
    if working is not None:  # the compressions outside the working set, from the kernel
        newton_flops += 2.0 * loaded * m
        newton_bytes += 16.0 * m
    predictor = 2 * 6 * 6 * 2.0 * m  # the adaptive order choice and prediction
    newton_flops += predictor
    newton_bytes += 8 * 8.0 * m
    hist = partitioned_cost(ng, shape, block, rows=ny)  # the row passes over the element rows
    return {
        "newton_flops": newton_flops,
        "newton_bytes": newton_bytes,
        "history_flops": hist["flops"],
        "history_bytes": hist["bytes"],
    }


def floor_seconds(cost: dict, rates: dict) -> dict:
    """The floor [s] of one step: each part at the larger of its flop bound (measured matrix
    product rate) and byte bound (Newton: the DGEMV bandwidth of cache-resident matrices;
    history: the DAXPY bandwidth of its working set).

    Parameters
    ----------
    cost : dict
        From :func:`engine_cost`.
    rates : dict
        From :func:`machine_rates`.
    """
    newton = max(cost["newton_flops"] / rates["flops"], cost["newton_bytes"] / rates["dgemv"])
    history = max(cost["history_flops"] / rates["flops"], cost["history_bytes"] / rates["daxpy"])
    return {"newton": newton, "history": history, "step": newton + history}


def _problem(ny: int, nx: int, z1: np.ndarray, preload: float):
    g = _zener(_static_kernel(ny, nx))
    law = SpringLaws.from_law(LAW, ny * nx, 3e-4)
    settings = SolverSettings(stiffness=False, store_fields=False, predictor="adaptive")
    rest = Compliance(DT * g.sum(axis=0), (ny, nx))
    b = z1 - (float(np.max(z1)) - preload)
    state = _solve_one(rest, b, law, np.arange(z1.size), [], settings)
    return g, law, settings, state


def _time_engine(g, law, settings, state, z1, shape, delta, runs: int, threads=(None,)) -> dict:
    """Median steps/s of ``runs`` runs of the engine over ``delta`` (each from the same rest
    state; 16 warm-up steps first), with iterations, loaded elements and memory; with several
    ``threads`` settings (:class:`Engine` ``threads``; None: its default) their runs alternate
    and the others' medians come as ``threads_<n>_steps_per_second`` (wall) and
    ``threads_<n>_cpu_steps_per_second`` (the CPU time of all the process's threads)."""
    rates, cpu_rates, iterations, loaded = {}, {}, [], []
    tracemalloc.start()
    t = time.perf_counter()
    engine = Engine(g, DT, z1, shape, law, predictor=settings.predictor)
    setup = time.perf_counter() - t
    for _ in range(runs):
        for count in threads:
            engine = None  # the last run's state goes before the next is built (peak memory)
            engine = Engine(
                g,
                DT,
                z1,
                shape,
                law,
                predictor=settings.predictor,
                initial=(state.force, state.compression),
                threads=count,
            )
            m = z1.size
            empty = [np.zeros((0, m))] * 3
            warm = np.zeros((16, 4))
            engine.run(delta[:16], np.zeros(16, bool), *empty, warm)
            summary = np.zeros((delta.size - 16, 4))
            t, cpu = time.perf_counter(), time.process_time()
            done = engine.run(delta[16:], np.zeros(delta.size - 16, bool), *empty, summary)
            seconds = time.perf_counter() - t
            cpu_rates.setdefault(count, []).append((delta.size - 16) / (time.process_time() - cpu))
            if done < delta.size - 16:
                raise RuntimeError(f"bench case failed at step {done}")
            rates.setdefault(count, []).append((delta.size - 16) / seconds)
            if count == threads[0]:
                iterations.append(float(summary[:, 2].mean()))
                loaded.append(float(summary[:, 1].mean()))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    first = threads[0]
    others = {}
    for count in threads[1:]:
        others[f"threads_{count}_steps_per_second"] = float(np.median(rates[count]))
        others[f"threads_{count}_cpu_steps_per_second"] = float(np.median(cpu_rates[count]))
    return {
        "steps_per_second": float(np.median(rates[first])),
        "steps_per_second_runs": rates[first],
        "cpu_steps_per_second": float(np.median(cpu_rates[first])),
        "iterations": float(np.median(iterations)),
        "loaded": float(np.median(loaded)),
        "setup_seconds": setup,
        "peak_memory_mib": peak / 2**20,
        "block": engine.block,
        "refreshes": engine.refreshes,
        "working_set": engine.ws_size if engine.working_set else None,
        "threads": engine_threads() if first is None else first,
        "others": others,
    }


def _time_reference(g, law, settings, z1, shape, preload, delta, runs: int) -> tuple:
    """Median steps/s (wall clock, CPU time) of the readable reference path
    (:class:`TimeStepper`, Python per step)."""
    rates, cpu_rates = [], []
    for _ in range(runs):
        stepper = TimeStepper(g, DT, z1, shape, law, settings, initial_approach=preload)
        for d in delta[:4]:
            stepper.step(float(d))
        t, cpu = time.perf_counter(), time.process_time()
        for d in delta[4:]:
            stepper.step(float(d))
        rates.append((delta.size - 4) / (time.perf_counter() - t))
        cpu_rates.append((delta.size - 4) / (time.process_time() - cpu))
    return float(np.median(rates)), float(np.median(cpu_rates))


def _case(ny, nx, z1, preload, amplitude, steps, reference_steps, runs=5, reference_runs=3,
          threads=(None,)):  # fmt: skip
    # one BLAS thread: the engine runs on one core, and the reference's BLAS products wait
    # for their threads on a shared machine (~20x slower under load, tyreroad.threads)
    with pinned(1):
        return _run_case(ny, nx, z1, preload, amplitude, steps, reference_steps, runs,
                         reference_runs, threads)  # fmt: skip


def _run_case(ny, nx, z1, preload, amplitude, steps, reference_steps, runs, reference_runs,
              threads):  # fmt: skip
    shape = (ny, nx)
    g, law, settings, state = _problem(ny, nx, z1, preload)
    delta = harmonic(preload, amplitude, 500.0, steps + 16, DT)
    fast = _time_engine(g, law, settings, state, z1, shape, delta, runs, threads)
    reference, reference_cpu = _time_reference(
        g, law, settings, z1, shape, preload, delta[: reference_steps + 4], reference_runs
    )
    rates = machine_rates()
    cost = engine_cost(
        ny * nx,
        fast["loaded"],
        fast["iterations"],
        g.shape[0],
        shape,
        fast["block"],
        fast["working_set"],
    )
    floor = floor_seconds(cost, rates)
    rate = fast["steps_per_second"]
    return {
        "seconds": steps / rate,
        "floor_seconds": floor["step"] * steps,
        # the four the bench table shows: speed, against the floor, memory, real time
        "steps_per_second": rate,
        "fraction_of_floor": rate * floor["step"],
        "peak_memory_mib": fast["peak_memory_mib"],
        "real_time_factor": rate / FS,
        "floor_steps_per_second": 1.0 / floor["step"],
        "reference_steps_per_second": reference,
        "speed_up": rate / reference,
        "cpu_steps_per_second": fast["cpu_steps_per_second"],
        "reference_cpu_steps_per_second": reference_cpu,
        "newton_floor_steps_per_second": 1.0 / floor["newton"],
        "history_floor_steps_per_second": 1.0 / floor["history"],
        "flops_per_step": cost["newton_flops"] + cost["history_flops"],
        "bytes_per_step": cost["newton_bytes"] + cost["history_bytes"],
        **{f"{k}_per_step": v for k, v in cost.items()},
        "machine_flops_per_second": rates["flops"],
        "machine_daxpy_bytes_per_second": rates["daxpy"],
        "machine_dgemv_bytes_per_second": rates["dgemv"],
        "newton_iterations_mean": fast["iterations"],
        "active_mean": fast["loaded"],
        "kept_inverse_rebuilds": fast["refreshes"],
        "steps_per_second_runs": fast["steps_per_second_runs"],
        "max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "setup_seconds": fast["setup_seconds"],
        "history_partition": fast["block"],
        "working_set_elements": fast["working_set"] or ny * nx,
        "steps": steps,
        "threads": fast["threads"],
        **fast["others"],
    }


def time_all_active(
    steps: int = 4096, reference_steps: int = 512, runs: int = 5, reference_runs: int = 3
) -> dict:
    """20 x 20, flat window: all 400 elements in contact throughout.

    Parameters
    ----------
    steps : int
        Timed steps per run.
    reference_steps, runs, reference_runs : int
        Timed steps of the reference path; runs of the engine and of the reference (medians).
    """
    return _case(20, 20, np.zeros(400), 8e-5, 1e-5, steps, reference_steps, runs, reference_runs)


def time_partial(
    steps: int = 4096, reference_steps: int = 512, runs: int = 5, reference_runs: int = 3
) -> dict:
    """20 x 20 rough window in partial contact: the contact set changes most steps.

    Parameters
    ----------
    steps : int
        Timed steps per run.
    reference_steps, runs, reference_runs : int
        Timed steps of the reference path; runs of the engine and of the reference (medians).
    """
    return _case(
        20, 20, _rough(20, 20, seed=2), 8e-5, 2e-5, steps, reference_steps, runs, reference_runs
    )


# the smoke runs of the time cases (tyreroad.bench.BenchCase.smoke): every path of the case
# (engine, reference, machine rates, floor) on a few steps
_SMOKE_STEPS = {"steps": 32, "reference_steps": 8, "runs": 1, "reference_runs": 1}


def time_footprint(steps: int = 256) -> dict:
    """150 x 100 rough window in partial contact (footprint scale), with the engine's default
    threads and, alternated with it, the other of 1 and 2 (``threads_<n>_steps_per_second``:
    a second thread gathers the delay line and shares the flush, a gain in wall time only
    when a core is free).

    Parameters
    ----------
    steps : int
        Timed steps per run.
    """
    first = engine_threads()
    return _case(100, 150, _rough(100, 150, seed=3), 6e-5, 5e-6, steps, 16, runs=3,
                 reference_runs=1, threads=(first, 2 if first == 1 else 1))  # fmt: skip


CASES: list[BenchCase] = [
    BenchCase(
        "solver.static_curve_20x20",
        "static method, 20x20 springs, 200 approach steps (quasi-static curve)",
        static_curve,
        target_seconds=1.0,
        smoke=lambda: static_curve(8, 20),
    ),
    BenchCase(
        "solver.time_20x20_all_active",
        "time stepping, 20x20 all active, Ng = 256 (target 10,000 steps/s; real time 51,200)",
        time_all_active,
        target_seconds=4096 / 10000,
        smoke=lambda: time_all_active(**_SMOKE_STEPS),
    ),
    BenchCase(
        "solver.time_20x20_partial",
        "time stepping, 20x20 rough window in partial contact, Ng = 256 (target 15,000 steps/s)",
        time_partial,
        target_seconds=4096 / 15000,
        smoke=lambda: time_partial(**_SMOKE_STEPS),
    ),
    BenchCase(
        "solver.time_footprint_150x100",
        "time stepping, 150x100 elements, Ng = 256, partial contact (target 500 steps/s, 2 GiB)",
        time_footprint,
        target_seconds=256 / 500,
        slow=True,
    ),
]

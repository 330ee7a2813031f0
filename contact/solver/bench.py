"""Benchmark cases of the contact solver (``tyreroad bench``).

- ``solver.static_curve_20x20``: quasi-static force-approach curve by the static method, 20 x 20
  elements of 1 mm, 200 approach steps, nonlinear springs on a rough window. Target < 1 s.
- ``solver.time_20x20_all_active``: time stepping with 256-sample Green's functions, all 400
  elements in contact (flat window, preloaded, 500 Hz harmonic approach). Target real time:
  51,200 steps/s at the paper's 51.2 kHz. Reports the achieved rate, the floor of the algorithm
  and the achieved fraction of it, and how far from real time it is.

  Floor (per step, M = 400 elements; :func:`step_floor`). The step is memory-bound, not
  flop-bound (~5 Mflop per step would take ~80 us at the dense-flop rate, but the products
  are matrix-vector products, 2 flops per 8-byte matrix entry):

  * Newton (chord) iterations, eqs. (32)-(33): with ``n`` iterations, ``n + 1`` products with G1
    for the residuals (float64; from one triangle, 4 M^2 = 0.64 MB, when G1 is symmetric, as
    reciprocity makes it) and ``n`` with the float32 Woodbury correction C (4 M^2 = 0.64 MB)
    for the directions. Each product streams its matrix once; the floor takes the measured time
    of one such product on this machine with the matrix hot in cache (``gemv_seconds``:
    ~11 us and ~7 us on the 2-core Xeon of the bench, i.e. ~150 us for n = 7, the default
    quadratic warm start, ~100 us for n = 4, the adaptive one).
  * History term, eqs. (14), (29) (:func:`contact.convolution.spectral_cost`): ~0.7 Mflop and
    ~1.2 MB of kernel and force spectra per step; its floor is the larger of flops / measured
    dense-flop rate and bytes / measured copy bandwidth over an 8 MB working set (~40 us).

  Measured (2026-12, 2 shared cores, OPENBLAS_NUM_THREADS=1): 1,500-2,200 steps/s with the
  default warm start (was 900-1,000 before the float32 chord correction, dsymv, warm table
  search, compiled in-block sum and pyfftw block transforms) and ~2,800 steps/s with the
  adaptive predictor, 30-45 % of these floors; the rest is cache traffic between the history
  and the Newton matrices (~4 MB of working set against 2 MB of L2 per core; measured alone
  the chord iteration costs ~30 us, inside the time loop ~40 us) and per-call overhead.

  Real time needs < 19.5 us per step, i.e. < 1.3 MB streamed at ~65 GB/s: one G1 product is
  ~11 us and a step needs 5-8 of them, so real time is out of reach for a dense 400 x 400
  chord iteration by a factor ~10 (floor) to ~20 (achieved), whatever the overhead.
- ``solver.time_20x20_partial``: the same time stepping on a rough window in partial contact
  (the contact set changes most steps: the Python Newton path with small factorisations).
- ``solver.time_footprint_150x100`` (slow): time stepping at footprint scale (15,000 elements,
  rough window, partial contact): steps/s and peak memory.

The tread in all cases is Love's half-space element kernel (static) times a standard-linear-solid
time kernel; the springs are F = c zeta^1.5, for time stepping tabulated like springs.nc's
``table`` representation (256 samples per element), which runs the compiled chord kernel. The cost
does not depend on where g comes from.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np

from tyreroad.bench import BenchCase
from tyreroad.contact.interface.laws import PowerLawSprings, SpringLaws
from tyreroad.contact.solver._kernels import DSYMV, _product
from tyreroad.contact.solver.drivers import SolverSettings, TimeStepper, run_static
from tyreroad.contact.solver.history import spectral_cost
from tyreroad.contact.solver.loading import harmonic, ramp_approaches
from tyreroad.contact.solver.operator import Compliance
from tyreroad.tread_model.love import element_influence

FS = 51200.0
DT = 1.0 / FS
E, NU, A = 25e6, 0.48, 1e-3
LAW = PowerLawSprings(5e8)


def _static_kernel(ny: int, nx: int) -> np.ndarray:
    return element_influence(A * np.arange(-(nx - 1), nx), A * np.arange(-(ny - 1), ny), A, E, NU)


def _zener(static: np.ndarray, ng: int = 256, ratio: float = 3.0, tau: float = 1e-3):
    """Standard-linear-solid creep, normalised to the static kernel (DESIGN.md convention)."""
    t = DT * np.arange(ng + 1)
    s = 1.0 / ratio + (1.0 - 1.0 / ratio) * (1.0 - np.exp(-t / tau))
    s[0] = 0.0
    h = np.diff(s)
    h[-1] += 1.0 - h.sum()
    return h[:, None, None] * static[None] / DT


def _rough(ny: int, nx: int, rms: float = 5e-5, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((ny + 2, nx + 2))
    z = (z[:-2, :-2] + z[1:-1, 1:-1] + z[2:, 2:] + z[1:-1, :-2] + z[:-2, 1:-1]) / 5
    return (rms * z / z.std()).ravel()


def machine_rates(n: int = 400, repeats: int = 10, working_set: int = 8 * 2**20):
    """Measured dense matrix-product rate [flop/s] (n x n) and copy bandwidth [byte/s] over a
    ``working_set`` of bytes (read + write; 8 MB ~ the history's spectra)."""
    a = np.random.default_rng(0).random((n, n))
    a @ a
    t = time.perf_counter()
    for _ in range(repeats):
        a @ a
    flops = repeats * 2.0 * n**3 / (time.perf_counter() - t)
    big = np.ones(working_set // 16)
    out = np.empty_like(big)
    np.copyto(out, big)
    best = np.inf
    for _ in range(20):
        t = time.perf_counter()
        np.copyto(out, big)
        best = min(best, time.perf_counter() - t)
    return flops, 2 * big.nbytes / best


def static_curve() -> dict:
    n = 20
    compliance = Compliance(_static_kernel(n, n), (n, n))
    z1 = _rough(n, n)
    approaches = ramp_approaches(2e-4, 200)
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


def _newton_cost(
    m: int, iterations: float, factorisations: float, symmetric: bool = True
) -> tuple[float, float]:
    """Flops and bytes per step of the compiled chord iterations as run (:func:`step_floor`):
    ``iterations + 1`` products with G1 (float64; one triangle, 4 m^2 bytes, if symmetric) and
    ``iterations`` with the float32 correction C (4 m^2 bytes), 2 m^2 flops each, plus O(m)
    law work; per refactorisation the shifted matrix, its Cholesky factor and inverse and the
    Woodbury correction (~3 m^3 flops, ~4 x 8 m^2 bytes)."""
    flops = (2 * iterations + 1) * 2.0 * m * m + 60.0 * m * (iterations + 1)
    flops += factorisations * 3.0 * m**3
    bytes_ = (iterations + 1) * (4.0 if symmetric else 8.0) * m * m + iterations * 4.0 * m * m
    bytes_ += factorisations * 4 * 8.0 * m * m
    return flops, bytes_


def gemv_seconds(m: int, repeats: int = 2000, dtype=np.float64, symmetric: bool = False) -> float:
    """Measured time [s] of one dense m x m matrix-vector product of ``dtype`` (``symmetric``:
    the kernel's dsymv, :func:`contact.solver._product`) with the matrix hot in cache (best
    of five rounds): the lower bound of one chord product."""
    a = np.random.default_rng(1).random((m, m)).astype(dtype)
    v = np.ones(m, dtype)
    if symmetric:
        a = a + a.T

        def product():
            return _product(a, v, True, DSYMV)
    else:

        def product():
            return a @ v

    product()
    best = np.inf
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(repeats // 5):
            product()
        best = min(best, (time.perf_counter() - t) / (repeats // 5))
    return best


def step_floor(
    m: int,
    iterations: float,
    factorisations: float,
    history: dict,
    rates: tuple[float, float],
    symmetric: bool = True,
) -> dict:
    """Floor [s] of one time step of this algorithm: the chord products at their measured
    rate (:func:`gemv_seconds`), refactorisations at the dense-flop rate, the history term at
    the larger of its flop and byte bounds (``history`` from :func:`spectral_cost`,
    ``rates`` = (flop/s, byte/s) from :func:`machine_rates`)."""
    peak_flops, bandwidth = rates
    newton = (iterations + 1) * gemv_seconds(m, symmetric=symmetric)
    newton += iterations * gemv_seconds(m, dtype=np.float32)
    newton += factorisations * 3.0 * m**3 / peak_flops
    hist = max(history["flops"] / peak_flops, history["bytes"] / bandwidth)
    return {"newton": newton, "history": hist, "step": newton + hist}


def _stepping(
    ny: int,
    nx: int,
    z1: np.ndarray,
    preload: float,
    amplitude: float,
    steps: int,
    predictor: str = "quadratic",
):
    """Set up a :class:`TimeStepper` (timed apart) and time ``steps`` steps of a 500 Hz
    harmonic approach about ``preload`` with the warm start ``predictor``."""
    g = _zener(_static_kernel(ny, nx))
    settings = SolverSettings(stiffness=False, store_fields=False, predictor=predictor)
    t = time.perf_counter()
    law = SpringLaws.from_law(LAW, ny * nx, 3e-4)
    stepper = TimeStepper(g, DT, z1, (ny, nx), law, settings, initial_approach=preload)
    setup = time.perf_counter() - t
    delta = harmonic(preload, amplitude, 500.0, steps + 16, DT)
    for d in delta[:16]:  # warm-up: first factorisation, caches
        stepper.step(float(d))
    iterations, active = [], []
    made = stepper.instantaneous.factorisations
    t = time.perf_counter()
    for d in delta[16:]:
        state = stepper.step(float(d))
        iterations.append(state.iterations)
        active.append(int(state.active.sum()))
    seconds = time.perf_counter() - t
    factorisations = (stepper.instantaneous.factorisations - made) / steps
    # the history term alone, with the forces of the run
    kernel, force = stepper.kernel, stepper.past[-1].force.reshape(ny, nx)
    t = time.perf_counter()
    for _ in range(steps):
        kernel.history()
        kernel.push(force)
    history_seconds = time.perf_counter() - t
    symmetric = stepper.instantaneous.symmetric
    return (
        g,
        seconds,
        setup,
        float(np.mean(iterations)),
        active,
        factorisations,
        history_seconds,
        symmetric,
    )


def time_all_active(steps: int = 2048, ny: int = 20, nx: int = 20) -> dict:
    """The default solver path (quadratic warm start, as ``compute_contact``) and, beside it,
    the adaptive predictor (``SolverSettings(predictor='adaptive')``)."""
    z1 = np.zeros(ny * nx)  # flat: every element touches under the preload
    run = _stepping(ny, nx, z1, 8e-5, 1e-5, steps)
    g, seconds, setup, iterations, active, factorisations, history_seconds = run[:7]
    symmetric = run[7]
    adaptive = _stepping(ny, nx, z1, 8e-5, 1e-5, steps, predictor="adaptive")
    rate, rate_adaptive = steps / seconds, steps / adaptive[1]
    m = ny * nx
    hist = spectral_cost(g.shape[0], (ny, nx))
    newton_flops, newton_bytes = _newton_cost(m, iterations, factorisations, symmetric)
    rates = machine_rates()
    floor = step_floor(m, iterations, factorisations, hist, rates, symmetric)
    floor_adaptive = step_floor(m, adaptive[3], adaptive[5], hist, rates, symmetric)
    return {
        "steps_per_second": rate,
        "floor_steps_per_second": 1.0 / floor["step"],
        "adaptive_steps_per_second": rate_adaptive,
        "adaptive_floor_steps_per_second": 1.0 / floor_adaptive["step"],
        "fraction_of_floor": floor["step"] * rate,
        "adaptive_fraction_of_floor": floor_adaptive["step"] * rate_adaptive,
        "slower_than_real_time": FS / rate,
        "adaptive_slower_than_real_time": FS / rate_adaptive,
        "seconds": seconds,
        "setup_seconds": setup,
        "steps": steps,
        "history_only_steps_per_second": steps / history_seconds,
        "active_min": int(min(active)),
        "newton_iterations_mean": iterations,
        "adaptive_newton_iterations_mean": adaptive[3],
        "factorisations_per_step": factorisations,
        "symmetric_g1": symmetric,
        "flops": (hist["flops"] + newton_flops) * steps,
        "bytes": (hist["bytes"] + newton_bytes) * steps,
        "flops_per_step_history": hist["flops"],
        "bytes_per_step_history": hist["bytes"],
        "flops_per_step_newton": newton_flops,
        "bytes_per_step_newton": newton_bytes,
        "history_block": hist["block"],
        "machine_flops_per_second": rates[0],
        "machine_bytes_per_second": rates[1],
        "floor_seconds": floor["step"] * steps,
        "history_floor_steps_per_second": 1.0 / floor["history"],
        "newton_floor_steps_per_second": 1.0 / floor["newton"],
    }


def time_partial(steps: int = 1024, n: int = 20) -> dict:
    """Time stepping on a rough 20 x 20 window in partial contact (~25 of 400 elements): the
    contact set changes at most steps, each change hands the step to the Python Newton path
    with a fresh (small) factorisation."""
    z1 = _rough(n, n, seed=2)
    g, seconds, setup, iterations, active, factorisations, _ = _stepping(
        n, n, z1, 8e-5, 2e-5, steps
    )[:7]
    return {
        "seconds": seconds,
        "steps_per_second": steps / seconds,
        "active_mean": float(np.mean(active)),
        "newton_iterations_mean": iterations,
        "factorisations_per_step": factorisations,
        "setup_seconds": setup,
        "steps": steps,
    }


def time_footprint(steps: int = 64) -> dict:
    ny, nx = 100, 150
    tracemalloc.start()
    z1 = _rough(ny, nx, seed=3)
    run = _stepping(ny, nx, z1, 6e-5, 5e-6, steps)
    g, seconds, setup, iterations, active, factorisations, history_seconds = run[:7]
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {
        "seconds": seconds,
        "setup_seconds": setup,
        "steps": steps,
        "steps_per_second": steps / seconds,
        "history_only_steps_per_second": steps / history_seconds,
        "elements": ny * nx,
        "active_mean": float(np.mean(active)),
        "newton_iterations_mean": iterations,
        "peak_memory_mib": peak / 2**20,
        "green_function_mib": g.nbytes / 2**20,
        "flops_per_step_history": spectral_cost(g.shape[0], (ny, nx))["flops"],
    }


CASES: list[BenchCase] = [
    BenchCase(
        "solver.static_curve_20x20",
        "static method, 20x20 springs, 200 approach steps (quasi-static curve)",
        static_curve,
        target_seconds=1.0,
    ),
    BenchCase(
        "solver.time_20x20_all_active",
        "time stepping, 20x20 all active, Ng = 256, 2048 steps (target 51,200 steps/s)",
        time_all_active,
        target_seconds=2048 / FS,
    ),
    BenchCase(
        "solver.time_20x20_partial",
        "time stepping, 20x20 rough window in partial contact, Ng = 256, 1024 steps",
        time_partial,
    ),
    BenchCase(
        "solver.time_footprint_150x100",
        "time stepping, 150x100 elements, Ng = 256, partial contact: steps/s and memory",
        time_footprint,
        slow=True,
    ),
]

"""Benchmark cases of the full-resolution reference (``tyreroad bench``).

- ``reference.greens_halfspace_256`` / ``reference.greens_layer_256``: static element Green's
  functions of 256 x 256 elements (511 x 511 offsets), built directly (:mod:`tread_model.static`).
  Targets 0.2 s and 2 s, both under 300 MiB. Floor: the half-space evaluates 257^2 corners
  (~100 ns each: 7 ms); the layer three corner grids plus two matrix products of ~800 x 800
  wavenumbers (~0.3 Gflop).
- ``reference.solve_256``: one static rigid solve of a 256 x 256 window of the bundled road at
  its 38 um resolution (half-space, approach 20 % of the window's height range), constrained
  conjugate gradients to a gap of 1e-12; side by side with ContactMechanics'
  ``constrained_conjugate_gradients`` on ``FreeFFTElasticHalfSpace`` (the same non-periodic
  problem and pixel, pentol 1e-12 of the approach) when it is installed (``pip install
  '.[peer]'``). Target: within 1.2x the peer's time in the same run.
- ``reference.validation_study`` (slow): the study without the refined laws (A-D, 10x10 ..
  20x20 against four 527 x 527 references at 30, 60, 120 N), uncached; the positions in worker
  processes (one per core this process may use, at most four).
- ``reference.validation_study_demo`` (slow): the study as ``tyreroad demo`` runs it, with the
  calibrated, average and drawn laws at 20 x 20. Target 60 s.
- ``reference.solve_1024`` (slow): a 5 cm window of a synthetic road at 50 um (1024 x 1024), the
  bonded 10 mm tread, displacement control. Target under 2 minutes and 4 GiB.

Timing discipline: medians of several runs, alternating with the peer; wall time and the
process CPU time (the machine's 2 cores are shared, so wall time includes waiting); FFTs on one
thread (``TYREROAD_FFT_THREADS``), BLAS pinned to one thread with threadpoolctl when it is
installed (else ``OPENBLAS_NUM_THREADS=1`` must be set before the run).
"""

from __future__ import annotations

import resource
import statistics
import time
import tracemalloc

import numpy as np

from tyreroad.bench import BenchCase
from tyreroad.contact.solver import fullres
from tyreroad.threads import pinned
from tyreroad.tread_model import static
from tyreroad.tread_model.layer import plane_strain_modulus

E, NU, H = 25e6, 0.48, 0.01
E_STAR = plane_strain_modulus(E, NU)
REPEATS = 5


def _pinned():
    return pinned(1)


def _timed(func, repeats: int = REPEATS) -> tuple[float, float, object]:
    """Median wall and CPU seconds of ``func()`` over ``repeats`` runs, and its last result."""
    wall, cpu = [], []
    out = None
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        out = func()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), out


def _peak(func) -> float:
    """Peak traced (Python + numpy) memory [MiB] of one ``func()`` call."""
    tracemalloc.start()
    try:
        func()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def _greens(base: str, n: int = 256, repeats: int = REPEATS) -> dict:
    def build():
        return static.static_element_greens(38e-6, n, n, E, NU, H, base)

    with _pinned():
        wall, cpu, _ = _timed(build, repeats)
        peak = _peak(build)
    return {"seconds": wall, "cpu_seconds": cpu, "peak_memory_mib": peak}


def _road_window(n: int) -> tuple[np.ndarray, float]:
    from tyreroad.contact.config import RoadConfig
    from tyreroad.contact.road.windows import load_road, window_slices

    road = load_road(RoadConfig())
    a = float(road.attrs["resolution_x"])
    sy, sx = window_slices(road, (0.004, 0.004), (n * a, n * a))
    return np.asarray(road.values[sy, sx], float), a


def run_solve_256(n: int = 256, rounds: int = 3) -> dict:
    """One 256 x 256 solve of the bundled road beside ContactMechanics (module doc).

    Parameters
    ----------
    n : int
        Pixels per side of the window.
    rounds : int
        Alternating rounds of the two solvers (medians).
    """
    z, a = _road_window(n)
    n = z.shape[0]
    approach = 0.2 * float(np.ptp(z))
    with _pinned():
        kernel = static.static_element_greens(a, n, n, E, NU, H, "halfspace")
        operator = fullres.FFTOperator(kernel, (n, n))

        def ours():
            return fullres.constrained_cg(operator, z, approach=approach, tolerance=1e-12)

        peer = None
        try:
            import ContactMechanics as cm
            from ContactMechanics.Optimization.ConstrainedConjugateGradients import (
                constrained_conjugate_gradients,
            )

            substrate = cm.FreeFFTElasticHalfSpace((n, n), E_STAR, (n * a, n * a))

            def peer():
                return constrained_conjugate_gradients(
                    substrate,
                    z,
                    offset=approach - float(z.max()),
                    pentol=1e-12 * approach,
                    forcetol=1e-20,
                    thermotol=1e-14,
                    maxiter=100000,
                )
        except ImportError:
            pass
        walls, cpus, peer_walls, peer_cpus = [], [], [], []
        result = peer_result = None
        for _ in range(rounds):  # alternate, so both see the same machine load
            w, c, result = _timed(ours, 1)
            walls.append(w)
            cpus.append(c)
            if peer is not None:
                w, c, peer_result = _timed(peer, 1)
                peer_walls.append(w)
                peer_cpus.append(c)
    out = {
        "seconds": statistics.median(walls),
        "cpu_seconds": statistics.median(cpus),
        "iterations": result.iterations,
        "products_per_solve": operator.products / len(walls),
        "floor_seconds": None,
        "contact_pixels": int(result.contact.sum()),
    }
    if peer is not None:
        force = np.asarray(peer_result.jac)
        out.update(
            peer_seconds=statistics.median(peer_walls),
            peer_cpu_seconds=statistics.median(peer_cpus),
            peer_iterations=int(peer_result.nit),
            ratio_to_peer=statistics.median(walls) / statistics.median(peer_walls),
            cpu_ratio_to_peer=statistics.median(cpus) / statistics.median(peer_cpus),
            max_force_difference=float(np.max(np.abs(result.force - force)) / force.max()),
        )
    else:
        out["peer"] = "ContactMechanics not installed (pip install '.[peer]')"
    return out


def run_solve_1024() -> dict:
    """One 1024 x 1024 solve of a synthetic road on the bonded tread (module doc)."""
    from tyreroad.contact.config import SyntheticRoadConfig
    from tyreroad.contact.road.synthetic import recipe_from_config, synthetic_road

    road = synthetic_road(
        recipe_from_config(SyntheticRoadConfig(size=(0.0512, 0.0512), resolution=50e-6))
    )
    z = np.asarray(road.values, float)[:1024, :1024]
    n = z.shape[0]
    tracemalloc.start()
    w0, c0 = time.perf_counter(), time.process_time()
    with _pinned():
        kernel = static.static_element_greens(50e-6, n, n, E, NU, H, "bonded")
        greens_seconds = time.perf_counter() - w0
        operator = fullres.FFTOperator(kernel, (n, n))
        solution = fullres.constrained_cg(operator, z, approach=2e-4, tolerance=1e-8)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return {
        "seconds": wall,
        "cpu_seconds": cpu,
        "seconds_greens": greens_seconds,
        "iterations": solution.iterations,
        "total_force_n": solution.total_force,
        "peak_memory_mib": peak,
        "max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def run_study(variants: bool = False) -> dict:
    """The demo's validation study (A-D, 10x10 .. 20x20, 30/60/120 N), uncached; ``variants``:
    with the refined and representative laws, as ``tyreroad demo`` runs it. Wall time, the CPU
    time of this process and its worker processes, and the per-position times summed.

    Parameters
    ----------
    variants : bool
        Also the calibrated, average and drawn laws.
    """
    from tyreroad.contact.config import RoadConfig
    from tyreroad.contact.reference.validation import run_study as study
    from tyreroad.contact.reference.validation import study_workers
    from tyreroad.contact.road.positions import POSITIONS
    from tyreroad.contact.road.windows import load_road

    def cpu() -> float:
        own = resource.getrusage(resource.RUSAGE_SELF)
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime

    road = load_road(RoadConfig())
    w0, c0 = time.perf_counter(), cpu()
    result = study(
        road, POSITIONS, (10, 12, 14, 16, 18, 20), (30.0, 60.0, 120.0), variants=variants
    )
    out = {"seconds": time.perf_counter() - w0, "cpu_seconds": cpu() - c0}
    out["workers"] = study_workers(len(POSITIONS))
    for part in ("reference", "springs", "variants"):
        out[f"seconds_{part}"] = sum(v for k, v in result.seconds.items() if k.startswith(part))
    return out


CASES: list[BenchCase] = [
    BenchCase(
        "reference.greens_halfspace_256",
        "static Green's functions, half-space, 256 x 256 elements (Love, corner grid)",
        lambda: _greens("halfspace"),
        target_seconds=0.2,
        smoke=lambda: _greens("halfspace", 32, 1),
    ),
    BenchCase(
        "reference.greens_layer_256",
        "static Green's functions, bonded 10 mm layer, 256 x 256 elements of 38 um",
        lambda: _greens("bonded"),
        target_seconds=2.0,
        smoke=lambda: _greens("bonded", 32, 1),
    ),
    BenchCase(
        "reference.solve_256",
        "one rigid static solve, 256 x 256 bundled-road window, beside ContactMechanics",
        run_solve_256,
        target_seconds=None,
        smoke=lambda: run_solve_256(32, 1),
    ),
    BenchCase(
        "reference.solve_1024",
        "one rigid static solve, 1024 x 1024 (5 cm at 50 um), bonded layer, under 4 GiB",
        run_solve_1024,
        target_seconds=120.0,
        slow=True,
    ),
    BenchCase(
        "reference.validation_study",
        "the validation study without the refined laws: 4 references (527 x 527), 24 springs runs",
        run_study,
        target_seconds=None,
        slow=True,
    ),
    BenchCase(
        "reference.validation_study_demo",
        "the demo's validation study: the above plus the calibrated, average and drawn laws",
        lambda: run_study(variants=True),
        target_seconds=60.0,
        slow=True,
    ),
]

"""Benchmark cases of the tread stage (``tyreroad bench``): the paper's standard case and the
footprint scale. Each ``run()`` times one full ``compute_greens`` (modulus, kernels, layer
compliance, kernel products, time transform, dataset assembly; not the file write) and reports
where the time goes and the peak memory.

Peak memory (footprint case): ``tracemalloc`` (numpy reports its buffers to it) gives the peak of
Python and numpy allocations during the run; ``ru_maxrss`` is the whole process's high-water mark
(interpreter and libraries included, and earlier work in the same process).
"""

from __future__ import annotations

import resource
import time
import tracemalloc

from tyreroad.bench import BenchCase
from tyreroad.tread_model.config import GreensConfig, GridConfig, TreadConfig
from tyreroad.tread_model.greens import compute_greens_with_details


def _run(elements: tuple[int, int], trace_memory: bool) -> dict:
    """One timed compute_greens. ``trace_memory`` runs it under tracemalloc, which slows the
    many small numpy temporaries of the kernel build (x2-3 for the standard case), so the
    standard case is timed without it and reports ru_maxrss only."""
    if trace_memory:
        tracemalloc.start()
    start = time.perf_counter()
    try:
        ds, res = compute_greens_with_details(
            TreadConfig(), GridConfig(elements=elements), GreensConfig()
        )
        seconds = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1] if trace_memory else None
    finally:
        if trace_memory:
            tracemalloc.stop()
    t = res.timings
    # floor: the kernel products at the machine's double-precision peak, ~60 GFLOP/s
    # (2 cores x 16 flop/cycle (AVX2 FMA) x ~2 GHz); the rest of the work is not counted
    return {
        "seconds": seconds,
        "floor_seconds": t["flops"] / 60e9,
        "flops": t["flops"],
        "bytes": int(ds.nbytes),
        "peak_memory_mib": peak / 2**20 if peak is not None else None,
        "max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "seconds_kernels": t["kernels"],
        "seconds_compliance": t["compliance"],
        "seconds_products": t["products"],
        "seconds_transform": t["transform"],
        "seconds_dataset": t["dataset"],
        "offset_pairs": int(res.u.size),
        "frequencies": int(res.frequency.size),
        "wavenumber_nodes": int(t["wavenumber_nodes"]),
        "max_static_sum_error": float(ds.attrs["max_static_sum_error"]),
        "self_compliance_m_per_n": float(ds.attrs["self_compliance"]),
    }


def run_standard() -> dict:
    """The paper's standard case: 20 x 20 elements (39 x 39 offsets), 256 samples at 51.2 kHz."""
    return _run((20, 20), trace_memory=False)


def run_footprint() -> dict:
    """Footprint scale: 150 x 100 elements (299 x 199 offsets), 256 samples at 51.2 kHz."""
    return _run((150, 100), trace_memory=True)


CASES: list[BenchCase] = [
    BenchCase(
        "greens-standard",
        "tread Green's functions, 20 x 20 elements, 256 samples at 51.2 kHz",
        run_standard,
        target_seconds=10.0,
        smoke=lambda: _run((4, 4), trace_memory=False),
    ),
    BenchCase(
        "greens-footprint",
        "tread Green's functions, 150 x 100 elements (299 x 199 offsets), under 4 GiB",
        run_footprint,
        target_seconds=300.0,
        slow=True,
    ),
]

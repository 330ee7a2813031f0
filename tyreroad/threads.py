"""Thread pools pinned for deterministic timings on shared cores.

BLAS (through numpy and scipy) starts one thread per core by default; on a machine whose cores
other work shares, a dense 400 x 400 Cholesky factorisation then waits for its threads and
takes ~20x longer than on one thread (measured: 44 ms against 2 ms on the 2-core machine of
the bench, under load). :func:`pinned` limits BLAS and OpenMP pools with threadpoolctl
(Sklearn developers, BSD); the FFTs of the full-resolution solver take their thread count from
``TYREROAD_FFT_THREADS`` (default 1, :func:`tyreroad.contact.solver.fullres.fft_threads`);
the compiled time-stepping engine its worker thread from ``TYREROAD_ENGINE_THREADS`` (default:
:func:`engine_threads` chooses 2 when a core is free, else 1: a second thread pays in wall time
only on a free core).
"""

from __future__ import annotations

import contextlib
import functools
import os


def blas_threads() -> int:
    """BLAS threads: ``TYREROAD_BLAS_THREADS`` if set, else 1."""
    try:
        return max(1, int(os.environ.get("TYREROAD_BLAS_THREADS", "1")))
    except ValueError:
        return 1


def engine_threads() -> int:
    """Threads of the compiled time-stepping engine's runs
    (:class:`tyreroad.contact.solver.engine.Engine`): ``TYREROAD_ENGINE_THREADS`` if set to a
    whole number, else chosen when a run starts: 2 when the process may use two or more cores
    and the 1-minute load average leaves one of them free, else 1. Results do not depend on it
    (the same bits; see the engine's module docstring for what a second thread does); only the
    speed does: at the footprint scale a second thread on a free core gave 594 against 372
    steps/s, on a busy one ~15 % less than one thread (so the choice looks at the load).
    """
    setting = os.environ.get("TYREROAD_ENGINE_THREADS", "").strip()
    if setting:
        try:
            return max(1, int(setting))
        except ValueError:
            return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        return 1
    return 2 if cores >= 2 and load <= cores - 1 else 1


def pinned(threads: int | None = None):
    """Context manager limiting the BLAS/OpenMP thread pools to ``threads`` (default
    :func:`blas_threads`); does nothing when threadpoolctl is absent (then set
    ``OPENBLAS_NUM_THREADS`` before starting Python).

    Parameters
    ----------
    threads : int, optional
        Thread limit (default :func:`blas_threads`).
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=blas_threads() if threads is None else threads)


def with_pinned_threads(func):
    """Decorator: run ``func`` inside :func:`pinned` (signature and doc kept).

    Parameters
    ----------
    func
        The function to wrap.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with pinned():
            return func(*args, **kwargs)

    return wrapper

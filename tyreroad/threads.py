"""Thread pools pinned for deterministic timings on shared cores.

BLAS (through numpy and scipy) starts one thread per core by default; on a machine whose cores
other work shares, a dense 400 x 400 Cholesky factorisation then waits for its threads and
takes ~20x longer than on one thread (measured: 44 ms against 2 ms on the 2-core machine of
the bench, under load). :func:`pinned` limits BLAS and OpenMP pools with threadpoolctl
(Sklearn developers, BSD); the FFTs of the full-resolution solver take their thread count from
``TYREROAD_FFT_THREADS`` (default 1, :func:`tyreroad.contact.solver.fullres.fft_threads`);
the compiled time-stepping engine its worker thread from ``TYREROAD_ENGINE_THREADS`` (default 1,
:func:`engine_threads`: a second thread pays in wall time only on a free core).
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
    (:class:`tyreroad.contact.solver.engine.Engine`): ``TYREROAD_ENGINE_THREADS`` if set, else
    1 (results do not depend on it; see the engine's module docstring for what a second
    thread does and when it pays)."""
    try:
        return max(1, int(os.environ.get("TYREROAD_ENGINE_THREADS", "1")))
    except ValueError:
        return 1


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

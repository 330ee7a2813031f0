"""Compiled kernels shared by the solver paths (numba): the product with a dense influence
matrix (from one triangle through BLAS dsymv when it is symmetric, or from the loaded rows) and
the convergence test of a Newton step. Their plain references: ``matrix @ x`` and the
``converged`` test of :func:`tyreroad.contact.solver.newton.solve_springs_step`; the tests run
both. The compiled time-stepping engine built on them is :mod:`tyreroad.contact.solver.engine`.
"""

from __future__ import annotations

import ctypes

import numba
import numpy as np
from numba.extending import get_cython_function_address


@numba.njit(cache=True)
def _converged(r, f, k, tolerance, scale):  # pragma: no cover - compiled
    rmax = 0.0
    kmax = 0.0
    fmax = 0.0
    ferr = 0.0
    for e in range(r.size):
        rmax = max(rmax, abs(r[e]))
        kmax = max(kmax, k[e])
        fmax = max(fmax, f[e])
        ferr = max(ferr, abs(k[e] * r[e]))
    eps = 2.220446049250313e-16
    return rmax <= tolerance * scale and ferr <= tolerance * fmax + 64 * eps * scale * kmax


_VOID_P = ctypes.c_void_p
DSYMV = ctypes.CFUNCTYPE(None, *(10 * [_VOID_P]))(
    get_cython_function_address("scipy.linalg.cython_blas", "dsymv")
)


@numba.njit(cache=True)
def _product(g, x, symmetric, dsymv):  # pragma: no cover - compiled
    """G x [m] of element forces x [N] for the compiled kernel. Symmetric G: over the loaded
    elements only when they are few (< 40 %: the sum of their rows of G, which are its
    columns), else BLAS dsymv on the lower triangle (C order); otherwise the general
    product."""
    if not symmetric:
        return g @ x
    loaded = np.flatnonzero(x)
    if 5 * loaded.size < 2 * x.size:  # partial contact: M |a| instead of M^2 / 2 entries
        y = np.zeros(x.size)
        for e in loaded:
            xe = x[e]
            row = g[e]
            for j in range(x.size):
                y[j] += xe * row[j]
        return y
    y = np.empty(x.size)
    n = np.array([x.size], np.int32)
    inc = np.array([1], np.int32)
    alpha = np.array([1.0])
    beta = np.array([0.0])
    uplo = np.array([ord("U")], np.uint8)  # Fortran's upper triangle of the C-order array
    dsymv(
        uplo.ctypes,
        n.ctypes,
        alpha.ctypes,
        g.ctypes,
        n.ctypes,
        x.ctypes,
        inc.ctypes,
        beta.ctypes,
        y.ctypes,
        inc.ctypes,
    )
    return y

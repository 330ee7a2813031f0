"""Compiled kernels of the solver (numba): the chord-iteration step for tabulated laws, the
symmetric product through BLAS dsymv, the convergence test. Each has a plain reference in
:mod:`tyreroad.contact.solver.newton`, and the tests run both.
"""

from __future__ import annotations

import ctypes

import numba
import numpy as np
from numba.extending import get_cython_function_address

from tyreroad.contact.interface.laws import _table_law_from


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


@numba.njit(cache=True)
def _chord_kernel(
    g,
    symmetric,
    dsymv,
    correction,
    nodes,
    b,
    z,
    comp,
    force_tab,
    stiff_tab,
    interval,
    tolerance,
    max_iterations,
):  # pragma: no cover - compiled
    """Chord iterations of :func:`solve_springs_step` with a kept Jacobian, for one time step:
    the direction ``dzeta = -(I + G D)^-1 r = -r + C r[nodes]`` with the Woodbury correction
    ``C`` (M x n, float32, see :func:`chord_correction`) of the stiffnesses D kept on the
    elements ``nodes``; the residual of eq. (32) with G in double precision; the same line
    search (4 halvings) and convergence tests as the Python path. The single-precision C only
    perturbs the direction (relative 1e-6, against a contraction of 1e-2 to 1e-1 per
    iteration): the iterates converge to the same tolerance on the exact residual.
    Updates ``z`` and the table intervals ``interval`` in place.
    Returns (status, iterations, |r|_inf, force, stiffness): status 0 converged, 1 the Python
    path must take over (the contact set changes, the line search fails or the contraction is
    worse than 4x: a fresh Jacobian is due), 2 out of iterations."""
    m = z.size
    force = np.empty(m)
    stiff = np.empty(m)
    _table_law_from(comp, force_tab, stiff_tab, z, force, stiff, interval)
    r = z - b + _product(g, force, symmetric, dsymv)
    bscale = max(np.max(np.abs(b)), 1e-300)
    member = np.zeros(m, dtype=np.bool_)
    member[nodes] = True
    f_t = np.empty(m)
    k_t = np.empty(m)
    r_nodes = np.empty(nodes.size, dtype=np.float32)
    iterations = 0
    while True:
        if _converged(r, force, stiff, tolerance, bscale):
            return 0, iterations, np.max(np.abs(r)), force, stiff
        if iterations >= max_iterations:
            return 2, iterations, np.max(np.abs(r)), force, stiff
        for e in range(m):
            if (stiff[e] > 0.0) != member[e]:
                return 1, iterations, np.max(np.abs(r)), force, stiff
        for i in range(nodes.size):
            r_nodes[i] = r[nodes[i]]
        step = (correction @ r_nodes).astype(np.float64) - r
        for e in range(m):
            if (z[e] + step[e] > 0.0) != (z[e] > 0.0):
                return 1, iterations, np.max(np.abs(r)), force, stiff
        norm = np.sqrt(np.sum(r * r))
        alpha = 1.0
        accepted = False
        trial = z.copy()
        r_t = r
        norm_t = norm
        for _ in range(4):
            trial = z + alpha * step
            _table_law_from(comp, force_tab, stiff_tab, trial, f_t, k_t, interval)
            r_t = trial - b + _product(g, f_t, symmetric, dsymv)
            norm_t = np.sqrt(np.sum(r_t * r_t))
            if norm_t <= (1.0 - 1e-4 * alpha) * norm or _converged(
                r_t, f_t, k_t, tolerance, bscale
            ):
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            return 1, iterations, np.max(np.abs(r)), force, stiff
        z[:] = trial
        force[:] = f_t
        stiff[:] = k_t
        r = r_t
        iterations += 1
        if norm_t > 0.25 * norm and not _converged(r, force, stiff, tolerance, bscale):
            return 1, iterations, np.max(np.abs(r)), force, stiff

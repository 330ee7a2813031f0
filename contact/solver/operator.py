"""The influence operator: element Green's functions as a matrix or an FFT product."""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.linalg.lapack as _lapack
import scipy.optimize
import scipy.sparse.linalg

from tyreroad.contact.solver._kernels import DSYMV, _product


# --- the influence operator -------------------------------------------------------------------
def influence_matrix(kernel: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Dense influence matrix [m N-1] ``G[e, m] = kernel[iy_e - iy_m + ny-1, ix_e - ix_m + nx-1]``
    of a translation-invariant kernel on centred offsets (receiver minus source).

    Parameters
    ----------
    kernel : ndarray (2 ny - 1, 2 nx - 1)
        Kernel on centred offsets [m N-1].
    shape : (ny, nx)
        Element grid.
    """
    return Compliance(kernel, shape, dense_limit=0).submatrix(np.arange(shape[0] * shape[1]))


class Compliance:
    """Influence operator G [m N-1] of a kernel (2 ny - 1, 2 nx - 1) on the ny x nx grid.

    Products with the dense matrix for small grids (M <= min(dense_limit, 1024)), otherwise by
    FFT or, for few loaded elements, by summing their kernel columns; solves on a subset of
    elements by Cholesky (dense, cached for a repeated system) or, for subsets larger than
    ``dense_limit``, by conjugate gradients with FFT products.
    """

    def __init__(self, kernel: np.ndarray, shape: tuple[int, int], dense_limit: int = 2000):
        ny, nx = shape
        kernel = np.asarray(kernel, dtype=float)
        if kernel.shape != (2 * ny - 1, 2 * nx - 1):
            raise ValueError(f"kernel {kernel.shape} does not fit the grid {shape}")
        self.kernel = kernel
        self.shape = (ny, nx)
        self.size = ny * nx
        self.iy, self.ix = np.divmod(np.arange(self.size), nx)
        self.diagonal = float(kernel[ny - 1, nx - 1])
        self.dense_limit = dense_limit
        self.matrix = None
        self.symmetric = False  # G = G^T to rounding (reciprocity): products from one triangle
        if self.size <= min(dense_limit, 1024):
            self.matrix = self.submatrix(np.arange(self.size))
            asymmetry = np.max(np.abs(self.matrix - self.matrix.T))
            self.symmetric = bool(asymmetry <= 1e-13 * np.max(np.abs(self.matrix)))
        py = scipy.fft.next_fast_len(2 * ny - 1, real=True)
        px = scipy.fft.next_fast_len(2 * nx - 1, real=True)
        self.pad = (py, px)
        # loaded elements below which summing kernel columns beats an FFT pair (~4 ns per
        # point and log2 level of the FFTs, ~1 ns per point plus ~5 us per column)
        self._column_limit = 4.0 * py * px * math.log2(py * px) / (self.size + 5000.0)
        embedded = np.zeros((py, px))
        embedded[np.arange(-(ny - 1), ny)[:, None] % py, np.arange(-(nx - 1), nx)[None, :] % px] = (
            kernel
        )
        self.kernel_hat = scipy.fft.rfft2(embedded)
        self._cache: tuple | None = None
        self.factorisations = 0  # dense factorisations made (for the bench's operation count)
        self.chord_cache: tuple | None = None  # (kept inverse, float32 chord correction C)

    def submatrix(self, rows: np.ndarray, cols: np.ndarray | None = None) -> np.ndarray:
        """G[rows, cols] [m N-1] (receivers ``rows``, sources ``cols``, default ``rows``).

        Parameters
        ----------
        rows : ndarray of int
            Receiver elements.
        cols : ndarray of int or None
            Source elements (default ``rows``).
        """
        cols = rows if cols is None else cols
        ny, nx = self.shape
        if self.matrix is not None:
            return self.matrix[np.ix_(rows, cols)]
        dy = self.iy[rows][:, None] - self.iy[cols][None, :] + ny - 1
        dx = self.ix[rows][:, None] - self.ix[cols][None, :] + nx - 1
        return self.kernel[dy, dx]

    def matvec(self, force: np.ndarray) -> np.ndarray:
        """Displacements [m] (M,) of all elements under element forces [N] (M,).

        Parameters
        ----------
        force : ndarray (M,)
            Element forces [N].
        """
        if self.matrix is not None:
            if self.symmetric:  # one triangle, or the loaded rows (see _product)
                return _product(self.matrix, np.ascontiguousarray(force, float), True, DSYMV)
            return self.matrix @ force
        ny, nx = self.shape
        loaded = np.flatnonzero(force)
        if loaded.size <= self._column_limit:
            out = np.zeros((ny, nx))
            for j in loaded:
                iy, ix = self.iy[j], self.ix[j]
                out += (
                    force[j]
                    * self.kernel[ny - 1 - iy : 2 * ny - 1 - iy, nx - 1 - ix : 2 * nx - 1 - ix]
                )
            return out.ravel()
        grid = np.zeros(self.pad)
        grid[:ny, :nx] = force.reshape(ny, nx)
        out = scipy.fft.irfft2(scipy.fft.rfft2(grid) * self.kernel_hat, s=self.pad)
        return out[:ny, :nx].ravel()

    def _restricted(self, idx: np.ndarray, scale: np.ndarray | None):
        def apply(u: np.ndarray) -> np.ndarray:
            full = np.zeros(self.size)
            full[idx] = u if scale is None else scale * u
            out = self.matvec(full)[idx]
            return out if scale is None else u + scale * out

        return apply

    def _solve(self, idx: np.ndarray, scale: np.ndarray | None, rhs: np.ndarray) -> np.ndarray:
        if idx.size == 0:
            return np.zeros(0)
        if idx.size <= self.dense_limit:
            cache = self._cache
            if (
                cache is not None
                and np.array_equal(cache[0], idx)
                and (
                    cache[1] is scale  # the chord iteration passes the cached scale itself
                    or (
                        scale is not None
                        and cache[1] is not None
                        and np.array_equal(cache[1], scale)
                    )
                )
            ):
                factor = cache[2]
            else:
                a = self.submatrix(idx)
                if scale is not None:
                    a = scale[:, None] * a * scale[None, :]
                    a[np.diag_indices_from(a)] += 1.0
                # LAPACK directly: the scipy wrappers' checks cost more than a 400 x 400 solve
                self.factorisations += 1
                chol, info = _lapack.dpotrf(a, lower=0, clean=0, overwrite_a=0)
                if info == 0:
                    factor = ("cho", chol)
                else:  # not positive definite (ripple in a measured kernel): LU
                    lu, piv, info = _lapack.dgetrf(a)
                    if info != 0:
                        raise np.linalg.LinAlgError("singular contact system")
                    factor = ("lu", (lu, piv))
                self._cache = (idx.copy(), None if scale is None else scale.copy(), factor)
                if factor[0] == "cho":  # first use: two triangular solves
                    return _lapack.dpotrs(chol, rhs, lower=0)[0]
            if factor[0] == "cho":
                factor = self._invert()
            if factor[0] == "inv":
                return factor[1] @ rhs
            return _lapack.dgetrs(factor[1][0], factor[1][1], rhs)[0]
        # large active sets: matrix-free conjugate gradients with FFT products
        op = scipy.sparse.linalg.LinearOperator(
            (idx.size, idx.size), matvec=self._restricted(idx, scale), dtype=float
        )
        diag = np.full(idx.size, self.diagonal) if scale is None else 1.0 + scale**2 * self.diagonal
        precond = scipy.sparse.linalg.LinearOperator(
            (idx.size, idx.size), matvec=lambda v: v / diag, dtype=float
        )
        sol, info = scipy.sparse.linalg.cg(op, rhs, rtol=1e-13, maxiter=2000, M=precond)
        if info != 0:
            raise np.linalg.LinAlgError(f"conjugate gradients did not converge ({info})")
        return sol

    def cached_scale(self, idx: np.ndarray) -> np.ndarray | None:
        """The scale of the factorised shifted system on ``idx``, if one is kept.

        Parameters
        ----------
        idx : ndarray of int
            Elements of the system.
        """
        cache = self._cache
        if cache is not None and cache[1] is not None and np.array_equal(cache[0], idx):
            return cache[1]
        return None

    def _invert(self) -> tuple:
        """Replace the kept Cholesky factor by the explicit inverse: once a factorised system is
        reused (chord iterations, tangent stiffness), one matrix-vector product per solve is ~4x
        faster than two triangular solves."""
        idx, scale, (kind, chol) = self._cache
        upper, _ = _lapack.dpotri(chol, lower=0)
        factor = ("inv", np.triu(upper) + np.triu(upper, 1).T)
        self._cache = (idx, scale, factor)
        return factor

    def factorised_inverse(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(elements, scale, (I + S G S)^-1) of the kept shifted system, or None if none is kept
        (or it is not positive definite)."""
        cache = self._cache
        if cache is None or cache[1] is None or cache[2][0] == "lu":
            return None
        factor = self._invert() if cache[2][0] == "cho" else cache[2]
        return cache[0], cache[1], factor[1]

    def forget(self) -> None:
        """Drop the kept factorisation (the next solve factorises afresh)."""
        self._cache = None

    def solve(self, idx: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """x with G[idx, idx] x = rhs (forces [N] giving displacements ``rhs`` [m]).

        Parameters
        ----------
        idx : ndarray of int
            Elements of the system.
        rhs : ndarray
            Displacements [m].
        """
        return self._solve(idx, None, rhs)

    def solve_shifted(self, idx: np.ndarray, scale: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """u with (I + S G[idx, idx] S) u = rhs, S = diag(scale), scale = sqrt(k) [N^1/2 m^-1/2].

        Parameters
        ----------
        idx : ndarray of int
            Elements of the system.
        scale : ndarray
            sqrt(k) [N^1/2 m^-1/2].
        rhs : ndarray
            Right-hand side [m^1/2 N^1/2].
        """
        return self._solve(idx, scale, rhs)

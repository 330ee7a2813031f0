"""Brute-force layer compliance U_z(k, omega) in mpmath: the oracle of tests/test_layer.py.

Test-only (mpmath is a test dependency, never imported by the runtime package). It solves the
textbook boundary-value problem of a viscoelastic layer on a rigid base directly, independent of
the rearrangements in :func:`tyreroad.tread_model.layer.surface_compliance`.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np

from tyreroad.tread_model.layer import BASES


def _check_base(base: str) -> None:
    if base not in BASES:
        raise ValueError(f"base must be one of {BASES}, not {base!r}")


def reference_surface_compliance(
    k: float,
    omega: float,
    thickness: float,
    youngs_modulus: complex,
    poisson_ratio: float,
    density: float,
    base: str = "bonded",
    digits: int | None = None,
) -> complex:
    """Plain brute-force U_z(k, omega) at ``digits`` decimal digits (mpmath): the test oracle.

    Solves the textbook boundary-value problem directly, independent of the rearrangements used
    by :func:`surface_compliance`: potentials phi = A1 cosh(alpha zeta) + A2 sinh(alpha zeta),
    psi = A3 cosh(beta zeta) + A4 sinh(beta zeta), u_x = i k phi - psi', u_z = phi' + i k psi,
    stresses from Hooke's law with lambda = 2 mu nu / (1 - 2 nu), and the four boundary conditions
    as a 4x4 linear system (2x2 with decaying exponentials for the half-space). The P/S degeneracy
    at omega -> 0 is absorbed by the working precision, so keep omega h / c_s >~ 1e-6 and nu < 0.5.
    The default ``digits`` covers both losses of the textbook system: about 2 |a| / ln 10 digits to
    the cancelling e^{2a} terms (a = alpha h or beta h, whichever is larger) and 2 log10(1/eps h^2)
    to the P/S degeneracy. Scalar arguments only; slow (about 1 ms per point).
    """
    _check_base(base)
    if digits is None:
        mu0 = abs(complex(youngs_modulus)) / (2 * (1 + poisson_ratio))
        ks2h2 = density * omega**2 / mu0 * thickness**2
        size = abs(k * thickness) + np.sqrt(ks2h2)
        digits = 40 + int(0.9 * size) + int(2 * max(0.0, -np.log10(max(ks2h2, 1e-300))))
    with mp.workdps(digits):
        k = mp.mpf(k)
        w = mp.mpf(omega)
        h = mp.mpf(thickness)
        nu = mp.mpf(poisson_ratio)
        mu = mp.mpc(youngs_modulus) / (2 * (1 + nu))
        lam = 2 * mu * nu / (1 - 2 * nu)
        rho = mp.mpf(density)
        kp2 = rho * w**2 / (lam + 2 * mu)
        ks2 = rho * w**2 / mu
        alpha = mp.sqrt(k**2 - kp2)
        beta = mp.sqrt(k**2 - ks2)
        if mp.re(alpha) < 0 or (mp.re(alpha) == 0 and mp.im(alpha) * w < 0):
            alpha = -alpha
        if mp.re(beta) < 0 or (mp.re(beta) == 0 and mp.im(beta) * w < 0):
            beta = -beta
        ik = 1j * k

        def rows(fs, gs):
            """(u_x, u_z, s_xz, s_zz) for phi, psi given as (value, d/dzeta, d2/dzeta2) triples."""
            f, f1, f2 = fs
            g, g1, g2 = gs
            ux = ik * f - g1
            uz = f1 + ik * g
            dux = ik * f1 - g2
            duz = f2 + ik * g1
            sxz = mu * (dux + ik * uz)
            szz = lam * (ik * ux + duz) + 2 * mu * duz
            return [ux, uz, sxz, szz]

        zero3 = (0, 0, 0)
        if base == "halfspace":
            # zeta <= 0 below the surface; exp(alpha zeta), exp(beta zeta) decay with depth.
            cols = [rows((1, alpha, alpha**2), zero3), rows(zero3, (1, beta, beta**2))]
            mat = [[cols[0][2], cols[1][2]], [cols[0][3], cols[1][3]]]
            amp = _gauss_solve(mat, [0, 0, 0, -1][2:])
            uz_top = amp[0] * cols[0][1] + amp[1] * cols[1][1]
            return complex(-uz_top)

        def basis(zeta):
            ca, sa = mp.cosh(alpha * zeta), mp.sinh(alpha * zeta)
            cb, sb = mp.cosh(beta * zeta), mp.sinh(beta * zeta)
            return [
                rows((ca, alpha * sa, alpha**2 * ca), zero3),
                rows((sa, alpha * ca, alpha**2 * sa), zero3),
                rows(zero3, (cb, beta * sb, beta**2 * cb)),
                rows(zero3, (sb, beta * cb, beta**2 * sb)),
            ]

        bot = basis(0)
        top = basis(h)
        base_rows = (0, 1) if base == "bonded" else (1, 2)  # (u_x, u_z) or (u_z, s_xz)
        mat = [[0] * 4 for _ in range(4)]
        for j in range(4):
            mat[0][j] = bot[j][base_rows[0]]
            mat[1][j] = bot[j][base_rows[1]]
            mat[2][j] = top[j][2]
            mat[3][j] = top[j][3]
        amp = _gauss_solve(mat, [0, 0, 0, -1])
        uz_top = sum(amp[j] * top[j][1] for j in range(4))
        return complex(-uz_top)


def _gauss_solve(mat: list[list], rhs: list) -> list:
    """Gaussian elimination with partial pivoting on a small dense system (any number type).

    mpmath's lu_solve refuses near-singular matrices by a fixed relative tolerance; here the
    working precision alone decides, which is what the oracle needs close to omega = 0.
    """
    n = len(rhs)
    a = [list(row) + [rhs[i]] for i, row in enumerate(mat)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(a[r][col]))
        a[col], a[piv] = a[piv], a[col]
        for r in range(col + 1, n):
            f = a[r][col] / a[col][col]
            for c in range(col, n + 1):
                a[r][c] -= f * a[col][c]
    x = [0] * n
    for r in range(n - 1, -1, -1):
        x[r] = (a[r][n] - sum(a[r][c] * x[c] for c in range(r + 1, n))) / a[r][r]
    return x

"""Plain, slow evaluations of what the package computes quickly; each is an independent method.

- :func:`angular_kernel`: 2-D Gauss-Legendre average of J0 over the source square, against the
  Bessel-series :func:`tyreroad.tread_model.element.angular_kernel`;
- :func:`step_response`: the trapezoid sine sum at arbitrary times as a matrix product, against
  the FFT of :func:`tyreroad.tread_model.timedomain.step_response`;
- :func:`element_law`: area by counting, stiffness from the punch, force by adaptive quadrature
  (paper eqs. 34-36), against the vectorised
  :func:`tyreroad.contact.interface.springs.element_laws`.
"""

from __future__ import annotations

import numpy as np
import scipy.integrate
import scipy.special as sp

from tyreroad.contact.interface import punch
from tyreroad.contact.interface.springs import FLAT_DEPTH


def angular_kernel(
    k: np.ndarray, x: np.ndarray, y: np.ndarray, element_size: float, n_gauss: int = 24
) -> np.ndarray:
    """2-D Gauss-Legendre average of J0(k r) over the source square [1], shape (len(k), len(x)).

    Accurate for k a up to ~ n_gauss (a the element size).
    """
    g, w = np.polynomial.legendre.leggauss(n_gauss)
    s = 0.5 * element_size * g
    sx, sy = np.meshgrid(s, s)
    ww = np.outer(w, w).ravel() / 4.0
    out = np.empty((len(k), len(x)))
    for j, (xo, yo) in enumerate(zip(x, y, strict=True)):
        dist = np.hypot(xo - sx.ravel(), yo - sy.ravel())
        out[:, j] = sp.j0(np.outer(k, dist)) @ ww
    return out


def _trapezoid_weights(n_freq: int) -> np.ndarray:
    w = np.ones(n_freq)
    w[0] = w[-1] = 0.5
    return w


def step_response(
    real_response: np.ndarray, frequency: np.ndarray, times: np.ndarray, taper: np.ndarray
) -> np.ndarray:
    """Trapezoid sum of (2/pi) int W Re H sin(omega t)/omega d omega at arbitrary ``times`` [s].

    O(N_t N_f) work. ``real_response`` shape (N_f,) or (N_f, n); ``frequency`` [Hz] uniform
    from 0; ``taper`` W of length N_f.
    """
    omega = 2 * np.pi * np.asarray(frequency, dtype=float)
    t = np.asarray(times, dtype=float)
    d_omega = omega[1] - omega[0]
    weights = _trapezoid_weights(omega.size) * taper * d_omega * 2 / np.pi
    kernel = np.empty((t.size, omega.size))
    kernel[:, 0] = t  # lim sin(omega t)/omega
    kernel[:, 1:] = np.sin(np.outer(t, omega[1:])) / omega[1:]
    return (kernel * weights) @ np.asarray(real_response, dtype=float)


def element_law(
    heights: np.ndarray,
    zeta: float,
    element_size: float,
    youngs_modulus: float,
    poisson_ratio: float,
    base: str,
) -> tuple[float, float, float]:
    """``(A [m2], k [N m-1], F [N])`` of one element at compression ``zeta`` [m] (eqs. 34-36).

    ``heights`` are the element's sample heights [m] (NaN ignored), ``0 <= zeta < z_max - z_min``;
    each sample stands for ``element_size^2 / n``.
    """
    z = np.asarray(heights, dtype=float)
    z = z[np.isfinite(z)]
    d_a = element_size**2 / z.size
    z_max, zsat = z.max(), max(z.max() - z.min(), FLAT_DEPTH)

    def area(s: float) -> float:
        return d_a * np.count_nonzero(z >= z_max - s)

    def k(s: float) -> float:
        return float(
            punch.stiffness(np.sqrt(area(s) / np.pi), zsat - s, youngs_modulus, poisson_ratio, base)
        )

    steps = np.unique(np.concatenate(([0.0], z_max - z, [zeta])))
    steps = steps[steps <= zeta]
    force = sum(
        scipy.integrate.quad(k, a, b, epsrel=1e-10, limit=200)[0]
        for a, b in zip(steps[:-1], steps[1:], strict=True)
    )
    return area(zeta), k(zeta), force

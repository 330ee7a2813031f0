"""Element frequency response of a layer: uniform unit force on a square element, displacement at
the receiver's centre, for a set of centre-to-centre offsets (paper eq. 6).

Method
------
A unit force spread uniformly over the square source element |x|, |y| <= a/2 has the 2-D transform
P(kx, ky) = sinc(kx a/2) sinc(ky a/2) (sinc(u) = sin(u)/u). The displacement at offset X = (X, Y)
at angular frequency omega is

    H(X, omega) = 1/(4 pi^2) * integral U_z(|k|, omega) P(k) e^{i k.X} d^2k,

with U_z the layer's surface compliance. U_z = 2/(E* k) + R(k, omega), E* = E(omega)/(1 - nu^2)
the complex plane-strain modulus at that frequency. The 1/k half-space part converges slowly and is
added in closed form: its element response is Love's uniformly loaded rectangle
(:mod:`.love`) divided by E*(omega). Note that at omega > 0 the dynamic half-space is not
2/(E* k); the difference (inertia) is part of R, which decays like 1/k^3 (and exponentially for the
layer's own part, like e^{-2 k h}).

The remainder is integrated in polar coordinates. The angular integral is done analytically by
expanding the load in angular harmonics, P(k, theta) = sum_m p_m(k) cos(4 m theta) (the square's
symmetry leaves only multiples of 4), and Jacobi-Anger:

    H_R(X) = 1/(2 pi) * int_0^inf [U_z k - 2/E*] Abar(k; X) dk,
    Abar(k; R, phi) = sum_m p_m(k) J_{4m}(k R) cos(4 m phi)  (square average of J0(k|X - x'|)).

The radial integral uses composite Gauss-Legendre panels whose width grows with k (relative width
``relative_width``; fine near k = 0 where the layer's thickness resonances and the wave poles of
the lightly damped low frequencies sit; capped so that J0(k R_max) is resolved with one panel per
period). ``U_z k - 2/E*`` is finite at k = 0 (U_z is finite there for a layer), so the integrand
has no singularity. The kernel Abar does not depend on frequency: it is built once, and the
response at every frequency is one matrix product.

For large offset sets (footprint scale) the offsets farther than ``near_radius`` use the integral
only up to ``far_wavenumber``: above it R is the smooth 1/k^3 inertia tail whose contribution to
far offsets is negligible (oscillating Bessel kernel; checked in the tests), which keeps the kernel
matrix small.

Limits: poles on the real k axis (a lossless tread) cannot be integrated this way; the material
loss of a causal viscoelastic model moves them off the axis by a relative ~eta/2 (eta = E''/E').
The panels must be narrower than that where such poles exist: greens.wavenumber_rule_for sets
their width from the loss factor (for the half-space's Rayleigh pole and the sliding layer's plate
wave at low frequency, where a Zener eta -> 0), and refuses a lossless tread. The tests compare
the rule with adaptive quadrature at frequencies with poles on the path.

References: Love (1929) doi:10.1098/rsta.1929.0009; Andersson & Kropp (2008)
doi:10.1016/j.jsv.2008.04.013, eq. (6).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from math import factorial

import numpy as np
import scipy.special as sp

from tyreroad.tread_model.layer import plane_strain_modulus
from tyreroad.tread_model.love import rectangle_displacement

# U_z(k, omega, E) [m3 N-1]: the layer's surface compliance at wavenumbers k [rad m-1], angular
# frequency omega [rad s-1] and the (complex) Young's modulus E [Pa] at that frequency.
Compliance = Callable[[np.ndarray, float, complex], np.ndarray]

GAUSS_ORDER = 8  # nodes per radial panel
_HARMONIC_TOL = 1e-10  # |p_m| below this is dropped (P is O(1))


@dataclass(frozen=True)
class WavenumberRule:
    """Radial quadrature nodes ``k`` [rad m-1] and weights [rad m-1] on [0, k_max]."""

    k: np.ndarray
    weights: np.ndarray

    @property
    def k_max(self) -> float:
        """The last node [rad m-1]."""
        return float(self.k[-1])


def wavenumber_rule(
    k_max: float,
    min_panel: float,
    max_panel: float,
    relative_width: float | Callable[[float], float],
    order: int = GAUSS_ORDER,
) -> WavenumberRule:
    """Composite Gauss-Legendre rule on [0, k_max].

    Panel widths are ``relative_width * k`` clipped to [min_panel, max_panel]: uniform near 0,
    geometric in between (constant relative resolution for wave poles), uniform again at high k
    (where the Bessel kernel's oscillation, not R, sets the resolution).

    Parameters
    ----------
    k_max : float
        End of the rule [rad m-1].
    min_panel, max_panel : float
        Narrowest and widest panel [rad m-1].
    relative_width : float or callable
        Panel width relative to k [-]; a function of k [rad m-1] to make it narrower where
        lightly damped poles sit.
    order : int, optional
        Gauss-Legendre nodes per panel.

    Returns
    -------
    WavenumberRule
        Nodes ``k`` [rad m-1] and weights [rad m-1].
    """
    rel = relative_width if callable(relative_width) else (lambda _k: relative_width)
    if not (k_max > 0 and 0 < min_panel <= max_panel):
        raise ValueError("wavenumber_rule needs k_max > 0 and 0 < min_panel <= max_panel")
    edges = [0.0]
    while edges[-1] < k_max:
        width = min(max(rel(edges[-1]) * edges[-1], min_panel), max_panel)
        edges.append(min(edges[-1] + width, k_max))
    edges = np.asarray(edges)
    x, w = np.polynomial.legendre.leggauss(order)
    lo, hi = edges[:-1, None], edges[1:, None]
    k = 0.5 * (hi + lo) + 0.5 * (hi - lo) * x[None, :]
    weights = 0.5 * (hi - lo) * w[None, :]
    return WavenumberRule(k.ravel(), weights.ravel())


def square_load_harmonics(k: np.ndarray, element_size: float, n_harmonics: int) -> np.ndarray:
    """Angular harmonics p_m(k), m = 0..n_harmonics, of the square element load [1].

    ``P(k, theta) = sinc(k a cos(theta)/2) sinc(k a sin(theta)/2) = sum_m p_m(k) cos(4 m theta)``.
    P is even in theta and symmetric about pi/4, so
    ``p_m = (8/pi) int_0^{pi/4} P cos(4 m theta) d theta`` (m >= 1),
    ``p_0 = (4/pi) int_0^{pi/4} P``.

    Parameters
    ----------
    k : ndarray
        Wavenumbers [rad m-1].
    element_size : float
        Edge a of the square element [m].
    n_harmonics : int
        Highest harmonic m.

    Returns
    -------
    ndarray
        ``p[len(k), n_harmonics + 1]`` [1].
    """
    k = np.asarray(k, dtype=float)
    # P has at most ~k a / 2 radians of phase over the quadrant: 96 nodes on [0, pi/4] resolve
    # harmonics to 4m ~ 60 and k a ~ 60 to ~1e-12.
    n_theta = 96
    x, w = np.polynomial.legendre.leggauss(n_theta)
    theta = np.pi / 8 * (x + 1)
    w = np.pi / 8 * w
    half = 0.5 * element_size * k[:, None]
    load = np.sinc(half * np.cos(theta) / np.pi) * np.sinc(half * np.sin(theta) / np.pi)
    m = np.arange(n_harmonics + 1)
    basis = np.cos(4 * m[None, :] * theta[:, None]) * w[:, None]  # (n_theta, M)
    p = load @ basis * (8 / np.pi)
    p[:, 0] *= 0.5
    return p


def harmonics_needed(k_max: float, element_size: float) -> int:
    """Number of angular harmonics beyond m = 0 that matter up to ``k_max``.

    Parameters
    ----------
    k_max : float
        Largest wavenumber [rad m-1].
    element_size : float
        Edge of the square element [m].

    Returns
    -------
    int
        Harmonics whose coefficient exceeds the drop tolerance (1e-10) somewhere below ``k_max``.
    """
    # cos(4 m theta) content of P decays fast once 4 m > k a / 2 (phase range of the sincs).
    return int(np.ceil((0.5 * k_max * element_size + 16) / 4))


def _bessel_series(x: np.ndarray, orders: np.ndarray, terms: int = 10) -> np.ndarray:
    """J_n(x) by its power series (A&S 9.1.10), accurate to ~1e-16 for x <= 1."""
    q = -((0.5 * x) ** 2)
    out = np.empty((orders.size,) + x.shape)
    for i, n in enumerate(orders):
        term = (0.5 * x) ** n / factorial(n)
        acc = term.copy()
        for j in range(1, terms):
            term = term * q / (j * (j + n))
            acc += term
        out[i] = acc
    return out


def _bessel_miller(x: np.ndarray, n_max: int) -> np.ndarray:
    """J_n(x), n = 0..n_max, by Miller's downward recurrence normalised with
    1 = J_0 + 2 sum_k J_{2k} (A&S 9.1.46, 9.12); for 1 <= x <= ~n_max (no overflow there)."""
    start = 2 * (n_max + 16 + int(np.max(x, initial=0.0)) // 2)  # even, well above n_max and x
    out = np.empty((n_max + 1,) + x.shape)
    nxt = np.zeros_like(x)
    cur = np.full_like(x, 1e-30)
    norm = np.zeros_like(x)
    for n in range(start, 0, -1):
        # cur = f_n, nxt = f_{n+1}  ->  f_{n-1}
        prev = (2.0 * n / x) * cur - nxt
        if n <= n_max:
            out[n] = cur
        if n % 2 == 0:
            norm += 2.0 * cur
        nxt, cur = cur, prev
        big = np.abs(cur) > 1e250  # rescale before overflow: only the ratios matter
        if big.any():
            cur[big] *= 1e-250
            nxt[big] *= 1e-250
            norm[big] *= 1e-250
            out[n:, big] *= 1e-250
    norm += cur  # f_0
    out[0] = cur
    return out / norm


def bessel_multiples_of_four(x: np.ndarray, n_max: int) -> np.ndarray:
    """J_{4m}(x) for m = 0..n_max [1].

    Three regimes, each stable and accurate to ~1e-14 (checked against scipy.special.jv in the
    tests): upward recurrence J_{n+1} = (2n/x) J_n - J_{n-1} from scipy's J0, J1 where every
    order is below the argument (x > 4 n_max); Miller's downward recurrence for 1 <= x <= 4 n_max;
    the power series for x < 1. About 20x cheaper than scipy.special.jv per order.

    Parameters
    ----------
    x : ndarray
        Arguments [1], non-negative.
    n_max : int
        Highest m.

    Returns
    -------
    ndarray
        Shape ``(n_max + 1,) + x.shape``.
    """
    x = np.asarray(x, dtype=float)
    out = np.empty((n_max + 1,) + x.shape)
    top = 4 * n_max
    unstable = x <= top
    # run the upward recurrence on the whole array (the unstable entries are overwritten below)
    xs = np.where(unstable, top + 1.0, x)
    out[0] = sp.j0(x)
    prev, cur = sp.j0(xs), sp.j1(xs)
    two_over_x = 2.0 / xs
    for n in range(1, top):
        prev, cur = cur, n * two_over_x * cur - prev
        if (n + 1) % 4 == 0:
            out[(n + 1) // 4] = cur
    if n_max == 0:
        return out
    orders = 4 * np.arange(n_max + 1)
    small = x < 1.0
    if small.any():
        out[:, small] = _bessel_series(x[small], orders)
    middle = unstable & ~small
    if middle.any():
        out[:, middle] = _bessel_miller(x[middle], top)[orders]
    return out


def angular_kernel(
    k: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    element_size: float,
    block: int = 256,
    progress: Callable[[int, int, str], None] | None = None,
) -> np.ndarray:
    """Square average of J0(k |X - x'|) over the source element, Abar(k; X) [1].

    Fast form via angular harmonics and Bessel functions J_{4m}(k R).

    Parameters
    ----------
    k : ndarray
        Wavenumbers [rad m-1].
    x, y : ndarray
        Receiver-minus-source offsets [m].
    element_size : float
        Edge of the square element [m].
    block : int, optional
        Offsets per block (bounds the temporaries).
    progress : callable, optional
        ``progress(done, total, message)``.

    Returns
    -------
    ndarray
        Shape ``(len(k), len(x))`` [1].
    """
    k = np.asarray(k, dtype=float)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    out = np.empty((k.size, x.size))
    if x.size == 0 or k.size == 0:
        return out
    n_harm = harmonics_needed(float(k.max()), element_size)
    p = square_load_harmonics(k, element_size, n_harm)
    # harmonics below the tolerance at every k are skipped; m is contiguous from 0 in practice
    significant = np.nonzero((np.abs(p) > _HARMONIC_TOL).any(axis=0))[0]
    n_used = int(significant.max())
    for lo in range(0, x.size, block):
        sl = slice(lo, lo + block)
        radius = np.hypot(x[sl], y[sl])
        phi = np.arctan2(y[sl], x[sl])
        bessel = bessel_multiples_of_four(k[:, None] * radius[None, :], n_used)
        acc = p[:, :1] * bessel[0]
        for m in range(1, n_used + 1):
            acc += p[:, m : m + 1] * bessel[m] * np.cos(4 * m * phi)[None, :]
        out[:, sl] = acc
        if progress is not None:
            progress(min(lo + block, x.size), x.size, "element kernels")
    return out


@dataclass(frozen=True)
class ElementQuadrature:
    """Everything frequency-independent of the element integral for one set of offsets.

    ``x``, ``y`` [m] offsets (receiver centre minus source centre); ``love`` [m N-1 Pa] the
    half-space element response for E* = 1 Pa; ``near`` boolean mask of offsets integrated to
    ``rule.k_max``, the others to ``far_count`` nodes; ``kernel_near`` (Nk, Nnear) and
    ``kernel_far`` (Nfar_k, Nfar) hold w_j Abar(k_j; X) / (2 pi).
    """

    x: np.ndarray
    y: np.ndarray
    element_size: float
    rule: WavenumberRule
    love: np.ndarray
    near: np.ndarray
    far_count: int
    kernel_near: np.ndarray
    kernel_far: np.ndarray


def element_quadrature(
    x: np.ndarray,
    y: np.ndarray,
    element_size: float,
    rule: WavenumberRule,
    near_radius: float = np.inf,
    far_wavenumber: float = np.inf,
    progress: Callable[[int, int, str], None] | None = None,
) -> ElementQuadrature:
    """Build the frequency-independent kernels for a set of offsets.

    Parameters
    ----------
    x, y : ndarray
        Receiver-minus-source offsets [m].
    element_size : float
        Edge of the square element [m].
    rule : WavenumberRule
        The radial quadrature.
    near_radius : float, optional
        Offsets with ``|X| <= near_radius`` [m] integrate up to ``rule.k_max``; the others
        only up to ``far_wavenumber``.
    far_wavenumber : float, optional
        Wavenumber limit of the far offsets [rad m-1].
    progress : callable, optional
        ``progress(done, total, message)``.

    Returns
    -------
    ElementQuadrature
        Love's coefficients and the weighted angular kernels.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    love = _love_unit(x, y, element_size)
    near = np.hypot(x, y) <= near_radius * (1 + 1e-12)
    far_count = int(np.searchsorted(rule.k, far_wavenumber, side="right"))
    far_count = max(min(far_count, rule.k.size), 1)
    scale = rule.weights / (2 * np.pi)
    kernel_near = angular_kernel(rule.k, x[near], y[near], element_size) * scale[:, None]
    kf = rule.k[:far_count]
    kernel_far = angular_kernel(kf, x[~near], y[~near], element_size, progress=progress)
    kernel_far *= scale[:far_count, None]
    return ElementQuadrature(
        x, y, element_size, rule, love, near, far_count, kernel_near, kernel_far
    )


def _love_unit(x: np.ndarray, y: np.ndarray, element_size: float) -> np.ndarray:
    """Half-space element response for E* = 1 Pa at offsets x, y [m] -> [m N-1 Pa]."""
    return rectangle_displacement(x, y, element_size, element_size, 1.0, 0.0)


def remainder_integrand(
    compliance: Compliance,
    k: np.ndarray,
    omega: float,
    youngs_modulus: complex,
    poisson_ratio: float,
) -> np.ndarray:
    """``k * R(k, omega) = U_z k - 2 / E*`` [m2 N-1]: finite at k = 0, decaying like 1/k^2.

    Parameters
    ----------
    compliance : callable
        ``U_z(k, omega, E)`` [m3 N-1] of the layer.
    k : ndarray
        Wavenumbers [rad m-1].
    omega : float
        Angular frequency [rad s-1].
    youngs_modulus : complex
        E at ``omega`` [Pa].
    poisson_ratio : float
        nu [-].

    Returns
    -------
    ndarray
        The integrand at ``k`` [m2 N-1].
    """
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    return compliance(k, omega, youngs_modulus) * k - 2.0 / e_star


def element_response(
    quad: ElementQuadrature,
    compliance: Compliance,
    omega: np.ndarray,
    youngs_modulus: np.ndarray,
    poisson_ratio: float,
    progress: Callable[[int, int, str], None] | None = None,
    timings: dict[str, float] | None = None,
) -> np.ndarray:
    """Element frequency response H(omega, X) [m N-1].

    Half-space part: Love's rectangle / E*(omega); remainder: the radial quadrature of
    :func:`element_quadrature`.

    Parameters
    ----------
    quad : ElementQuadrature
        The kernels of the offsets.
    compliance : callable
        ``U_z(k, omega, E)`` [m3 N-1] of the layer.
    omega : ndarray
        Angular frequencies [rad s-1].
    youngs_modulus : ndarray
        Complex E(omega) [Pa] at each ``omega``.
    poisson_ratio : float
        nu [-].
    progress : callable, optional
        ``progress(done, total, message)``.
    timings : dict, optional
        Receives the seconds spent in the compliance and in the products.

    Returns
    -------
    ndarray
        Complex, shape ``(len(omega), len(quad.x))`` [m N-1].
    """
    start = time.perf_counter()
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    modulus = np.atleast_1d(np.asarray(youngs_modulus, dtype=complex))
    k = quad.rule.k
    integrand = np.empty((omega.size, k.size), dtype=complex)
    for i, (w, e) in enumerate(zip(omega, modulus, strict=True)):
        integrand[i] = remainder_integrand(compliance, k, float(w), complex(e), poisson_ratio)
        if progress is not None and (i % 32 == 0 or i == omega.size - 1):
            progress(i + 1, omega.size, "layer compliance")
    mid = time.perf_counter()
    e_star = plane_strain_modulus(modulus, poisson_ratio)
    out = quad.love[None, :] / e_star[:, None]
    out = out.astype(complex)
    stacked = np.concatenate([integrand.real, integrand.imag])  # real BLAS products
    n = omega.size
    if quad.near.any():
        prod = stacked @ quad.kernel_near
        out[:, quad.near] += prod[:n] + 1j * prod[n:]
    if (~quad.near).any():
        prod = stacked[:, : quad.far_count] @ quad.kernel_far
        out[:, ~quad.near] += prod[:n] + 1j * prod[n:]
    if timings is not None:
        timings["compliance"] = mid - start
        timings["products"] = time.perf_counter() - mid
    return out


def product_flops(quad: ElementQuadrature, n_omega: int) -> int:
    """Floating-point operations of the kernel products of :func:`element_response`.

    Parameters
    ----------
    quad : ElementQuadrature
        The kernels.
    n_omega : int
        Number of frequencies.

    Returns
    -------
    int
        Flops: a real kernel times complex values, multiplications and additions counted
        separately.
    """
    near = quad.kernel_near.shape[0] * quad.kernel_near.shape[1]
    far = quad.kernel_far.shape[0] * quad.kernel_far.shape[1]
    return 2 * (2 * n_omega) * (near + far)

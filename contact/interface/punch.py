"""Rigid flat frictionless circular punch on an elastic layer on a rigid base (paper sec. 2.6).

The interfacial springs (eqs. 34-36) need the stiffness of a punch of radius ``a`` pressed into a
layer of thickness ``h``: ``k = 2 E* a kappa(a/h, nu)`` with ``E* = E / (1 - nu^2)``; ``kappa = 1``
for the half-space (Boussinesq; Barber, Elasticity) and grows without bound as ``h -> 0``.

The paper does not say how it obtained the punch stiffness on a layer. The choice made here is
to solve the punch problem exactly, as the Fredholm integral equation of the second kind below,
on the same static layer compliance as the tread model (:mod:`tyreroad.tread_model.layer`), so
that the springs and the Green's functions describe one tread.

Derivation (Lebedev & Ufliand 1958, PMM 22, 442; Hayes, Keer, Herrmann & Mockros 1972, J. Biomech.
5, 541-551, doi:10.1016/0021-9290(72)90010-3). The layer's static surface compliance under an
axisymmetric pressure ``p(r)`` with Hankel transform ``P(k) = int_0^inf p(r) J0(kr) r dr`` is
``U_z(k) = 2 H(kh) / (E* k)`` (``tread_model.layer.static_compliance_ratio``), so the surface
displacement is ``w(r) = (2/E*) int_0^inf H(kh) P(k) J0(kr) dk``. Write the pressure through an
auxiliary function ``g`` on ``[0, a]``, ``P(k) = int_0^a g(t) cos(kt) dt`` (this makes ``p = 0`` for
``r > a``; ``g = const`` is Boussinesq's punch pressure ``~ 1/sqrt(a^2 - r^2)``). With
``J0(kr) = (2/pi) int_0^r cos(kt) / sqrt(r^2 - t^2) dt``::

    w(r) = (2/E*) int_0^r [ g(t) - (2/pi) int_0^a g(s) M(t, s) ds ] / sqrt(r^2 - t^2) dt,
    M(t, s) = int_0^inf (1 - H(kh)) cos(kt) cos(ks) dk.

A rigid punch gives ``w = delta`` for ``r < a``; Abel's equation then forces the bracket to equal
``E* delta / pi``. In ``t = a tau``, ``s = a sigma``, ``u = kh``, ``lam = a/h`` and
``phi = pi g / (E* delta)`` this is the Fredholm equation of the second kind::

    phi(tau) - (lam/pi) int_0^1 [C(lam (tau - sigma)) + C(lam (tau + sigma))] phi(sigma) dsigma = 1,
    C(x) = int_0^inf (1 - H(u)) cos(x u) du,

and the force ``F = 2 pi int_0^a g dt = 2 E* a delta kappa`` with ``kappa = int_0^1 phi dtau``.
For ``H = 1`` (half-space) ``C = 0``, ``phi = 1``, ``kappa = 1``: the normalisation checks. For
small ``lam`` the Neumann series gives ``kappa = 1 + c lam + (c lam)^2 + O(lam^3)`` with
``c = (2/pi) int_0^inf (1 - H) du`` (``C(x) -> C(0)`` over the punch).

Numerics: ``C(x)`` is one cosine transform of the smooth, exponentially decaying ``1 - H(u)``
(``~ u^2 e^{-2u}``). It is computed once per ``(nu, base)`` by the trapezoid rule (a DCT-I) after
subtracting ``f'(0) u e^{-u}``, whose transform ``(1 - x^2)/(1 + x^2)^2`` is added back exactly:
that removes the kink of the even extension at ``u = 0`` which would otherwise alias as a ``1/x^2``
tail. The equation is solved by Nystrom's method on equal panels of 16-point Gauss-Legendre rules,
their number growing with ``lam`` (the kernel has width ``1/lam`` in ``tau``); converged to < 1e-6
(nu < 0.5) and < 1e-4 (nu = 0.5) at ``lam = 100``. ``kappa`` is tabulated over log-spaced ``a/h``
(1e-3 .. 100, 16 per decade) once per ``(nu, base)`` (cached, ~0.06 s) and interpolated
monotonically (PCHIP of ``log kappa`` in ``log(a/h)``); below the table ``1 + c lam``, above it a
thin-layer (lubrication) solution with edge corrections fitted to the end of the table.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.fft
import scipy.interpolate
import scipy.linalg
import scipy.special
from numpy.typing import ArrayLike

from tyreroad.tread_model.layer import check_base, plane_strain_modulus, static_compliance_ratio

# Table range of a/h and its density: 16 points per decade keeps the PCHIP interpolation error
# below 1e-5 relative (tests/test_punch.py checks midpoints against direct solves).
TABLE_MIN = 1e-3
TABLE_MAX = 100.0
TABLE_PER_DECADE = 16

# Quadrature range of the small-a/h slope c: 1 - H(u) decays like u^2 e^{-2u} and the subtracted
# u e^{-u} like e^{-u}: both < 1e-24 of their integrals beyond u = 60.
_U_CUT = 60.0


def _check(poisson_ratio: float, base: str) -> None:
    check_base(base)
    if not -1.0 < poisson_ratio <= 0.5:
        raise ValueError(f"poisson_ratio must be in (-1, 0.5], not {poisson_ratio}")


def deficit(u: ArrayLike, poisson_ratio: float, base: str) -> np.ndarray:
    """``1 - H(u)``: the layer's static compliance deficit relative to the half-space [1].

    Parameters
    ----------
    u : array_like
        ``k h`` [1], wavenumber times layer thickness.
    poisson_ratio : float
        nu [-] of the layer.
    base : {"bonded", "sliding", "halfspace"}
        The layer/base interface (``halfspace``: no layer).

    Returns
    -------
    ndarray
        ``1 - H(u)`` [1], decaying like ``u^2 e^(-2u)``.
    """
    return 1.0 - static_compliance_ratio(np.asarray(u, dtype=float), poisson_ratio, base)


def _deficit_slope(poisson_ratio: float, base: str) -> float:
    """``d(1 - H)/du`` at ``u = 0`` by a one-sided difference inside the series region of ``H``.

    ``H`` is odd-analytic near 0 (``H = H1 u + H3 u^3 + ...``), so ``H(eps)/eps`` has error
    ``O(eps^2) = 1e-12``.
    """
    eps = 1e-6
    return -float(static_compliance_ratio(np.array([eps]), poisson_ratio, base)[0]) / eps


class KernelTransform:
    """``C(x) = int_0^inf (1 - H(u)) cos(x u) du`` for ``0 <= x <= x_max`` (tabulated, splined).

    Parameters
    ----------
    poisson_ratio : float
        Poisson ratio nu [1].
    base : str
        ``"bonded"`` or ``"sliding"``.
    x_max : float
        Largest argument needed [1] (``2 lam`` for the largest ``lam``).
    du : float
        Trapezoid spacing in ``u`` [1]; aliasing error ~ ``|f'''(0)| (du/2pi)^4``.
    """

    def __init__(self, poisson_ratio: float, base: str, x_max: float, du: float = 2e-3):
        self.x_max = float(x_max)
        slope = _deficit_slope(poisson_ratio, base)
        # x-grid spacing of the DCT is pi / U_pad; 0.02 keeps the cubic spline error ~1e-9
        # (C'''' = int u^4 (1-H) cos is O(1)).
        u_pad = max(_U_CUT, np.pi / 0.02)
        n = int(np.ceil(u_pad / du))
        u = np.arange(n + 1) * du
        # the whole padded range: 1 - H underflows to 0 beyond ~25, the subtracted u e^{-u} not
        f = np.empty(n + 1)
        f[1:] = deficit(u[1:], poisson_ratio, base) - slope * u[1:] * np.exp(-u[1:])
        f[0] = 1.0  # H(0) = 0 for a layer on a rigid base (H ~ u); the series is 0/0 at u = 0
        # DCT-I = trapezoid rule: y_m = f_0 + (-1)^m f_n + 2 sum_{j=1}^{n-1} f_j cos(pi j m / n)
        y = scipy.fft.dct(f, type=1) * (0.5 * du)
        x = np.pi * np.arange(n + 1) / (n * du)
        keep = x <= self.x_max + 1.0
        self._x = x[keep]
        self._spline = scipy.interpolate.CubicSpline(self._x, y[keep])
        self._slope = slope

    def __call__(self, x: ArrayLike) -> np.ndarray:
        x = np.abs(np.asarray(x, dtype=float))
        x2 = x * x
        return self._spline(x) + self._slope * (1.0 - x2) / (1.0 + x2) ** 2


# Gauss-Legendre order of one panel of the composite Nystrom rule.
PANEL_ORDER = 16


def panels_for(lam: float) -> int:
    """Panels of the composite rule for ``lam``.

    The kernel has width ~1 in ``x = lam tau``, so the panel count grows like ``lam`` (one
    16-point panel per 3 units of ``x``, converged to < 1e-6 for nu < 0.5 and < 1e-4 for nu = 0.5
    at ``lam = 100``; tests/test_punch.py refines).

    Parameters
    ----------
    lam : float
        ``a / h`` [1].

    Returns
    -------
    int
        Number of panels.
    """
    return int(np.ceil(lam / 3.0)) + 1


@functools.lru_cache(maxsize=4)
def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    t, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (t + 1.0), 0.5 * w


def solve_kappa(
    lam: float,
    poisson_ratio: float,
    base: str = "bonded",
    panels: int | None = None,
    kernel: KernelTransform | None = None,
    order: int = PANEL_ORDER,
) -> float:
    """kappa(a/h) by Nystrom solution of the Fredholm equation (module doc) [1].

    Parameters
    ----------
    lam : float
        Punch radius over layer thickness a/h [1], > 0.
    poisson_ratio : float
        Poisson ratio nu [1].
    base : str
        ``"bonded"``, ``"sliding"`` or ``"halfspace"``.
    panels : int, optional
        Equal panels on [0, 1], each with an ``order``-point Gauss-Legendre rule (default
        :func:`panels_for`).
    kernel : KernelTransform, optional
        A precomputed ``C(x)`` covering ``x <= 2 lam``.
    order : int
        Gauss-Legendre points per panel.

    This is the plain reference solver; :func:`kappa` interpolates a table of it. On equal panels
    ``tau_i -+ sigma_j`` take only ``(2P - 1) order^2`` distinct values, so ``C`` is evaluated
    there and gathered into the ``n x n`` matrix, ``n = P order``.
    """
    _check(poisson_ratio, base)
    if base == "halfspace":
        return 1.0
    p = panels or panels_for(lam)
    if kernel is None or kernel.x_max < 2.0 * lam:
        kernel = KernelTransform(poisson_ratio, base, 2.0 * lam)
    t, w = _gauss_legendre(order)
    # node (q, a) of panel q sits at tau = (q + t_a)/p: differences depend on q - r, sums on q + r
    ta = t[:, None]
    tb = t[None, :]
    diff = kernel(lam / p * (np.arange(-(p - 1), p)[:, None, None] + ta - tb))
    summ = kernel(lam / p * (np.arange(2 * p - 1)[:, None, None] + ta + tb))
    q = np.arange(p)
    kern = (
        (
            diff[(q[:, None] - q[None, :]) + p - 1]  # (q, r, a, b)
            + summ[q[:, None] + q[None, :]]
        )
        .transpose(0, 2, 1, 3)
        .reshape(p * order, p * order)
    )
    # Symmetrised Nystrom system for psi = sqrt(w) phi: the operator has the symbol H(u) > 0,
    # so the matrix is symmetric positive definite and Cholesky (half of LU's work) applies.
    root = np.sqrt(np.tile(w, p) / p)
    matrix = np.eye(p * order) - (lam / np.pi) * (root[:, None] * kern * root[None, :])
    try:
        psi = scipy.linalg.solve(matrix, root, assume_a="pos", check_finite=False)
    except np.linalg.LinAlgError:  # not definite at this resolution: fall back to LU
        psi = scipy.linalg.solve(matrix, root, check_finite=False)
    return float(root @ psi)


def small_lambda_slope(poisson_ratio: float, base: str = "bonded") -> float:
    """``c`` in ``kappa = 1 + c a/h + O((a/h)^2)``: ``(2/pi) int_0^inf (1 - H(u)) du`` [1].

    Trapezoid rule with the kink at ``u = 0`` subtracted, as in :class:`KernelTransform`.

    Parameters
    ----------
    poisson_ratio : float
        nu [-] of the layer.
    base : {"bonded", "sliding", "halfspace"}, optional
        The layer/base interface (``halfspace``: no layer).

    Returns
    -------
    float
        c [1].
    """
    _check(poisson_ratio, base)
    if base == "halfspace":
        return 0.0
    # the same trapezoid + slope subtraction as C(0): int u e^{-u} du = 1
    u = np.arange(0.0, _U_CUT, 1e-3)
    slope = _deficit_slope(poisson_ratio, base)
    f = np.ones_like(u)  # 1 - H(0) = 1; the series of H is 0/0 at u = 0
    f[1:] = deficit(u[1:], poisson_ratio, base) - slope * u[1:] * np.exp(-u[1:])
    integral = 1e-3 * (f.sum() - 0.5 * f[0]) + slope
    return 2.0 / np.pi * integral


def thin_layer_limit(a_over_h: ArrayLike, poisson_ratio: float, base: str = "bonded") -> np.ndarray:
    """Leading thin-layer (``a/h -> inf``) asymptote of kappa [1].

    - sliding base: uniaxial compression of the layer, ``k = pi a^2 E* / h`` -> ``(pi/2) a/h``;
    - bonded, compressible: constrained (oedometric) compression,
      ``k = pi a^2 E (1-nu) / ((1+nu)(1-2nu) h)`` -> ``(pi/2) (1-nu)^2/(1-2nu) a/h``;
    - bonded, incompressible (nu = 0.5): squeeze flow between a frictionless punch and a bonded
      base, ``k = 3 pi G a^4 / (8 h^3)`` -> ``(3 pi/64) (a/h)^3``.

    Parameters
    ----------
    a_over_h : array_like
        Punch radius over layer thickness [1].
    poisson_ratio : float
        nu [-] of the layer.
    base : {"bonded", "sliding", "halfspace"}, optional
        The layer/base interface (``halfspace``: no layer).

    Returns
    -------
    ndarray
        The asymptote of kappa [1].
    """
    lam = np.asarray(a_over_h, dtype=float)
    if base == "halfspace":
        return np.ones_like(lam)
    if base == "sliding":
        return 0.5 * np.pi * lam
    if poisson_ratio >= 0.5:
        return 3.0 * np.pi / 64.0 * lam**3
    return 0.5 * np.pi * (1.0 - poisson_ratio) ** 2 / (1.0 - 2.0 * poisson_ratio) * lam


def lubrication_kappa(
    a_over_h: ArrayLike, poisson_ratio: float, base: str = "bonded"
) -> np.ndarray:
    """Thin-layer (lubrication) kappa covering both thin bonded regimes [1].

    For a thin bonded layer under a frictionless punch the radial displacement is parabolic across
    the thickness (no slip at the base, no shear at the punch); mass balance with a constrained
    modulus ``M = E (1-nu)/((1+nu)(1-2nu))`` gives ``p - (h^2 M / 3G) lap p = M delta / h``, so
    ``p = (M delta/h)(1 - I0(beta r)/I0(beta a))`` with ``beta^2 = 3G/(M h^2)`` and::

        kappa = (pi/2) (M/E*) lam (1 - 2 I1(z) / (z I0(z))),  z = lam sqrt(3G/M).

    For ``z -> 0`` this is squeeze flow, ``(3 pi/32)(1-nu) lam^3`` (``(3 pi/64) lam^3`` at
    nu = 0.5), for ``z -> inf`` the oedometric ``(pi/2)(1-nu)^2/(1-2nu) lam``: the crossover
    between them (at ``lam ~ 8`` for nu = 0.48, far beyond the table for nu -> 0.5) is what the
    table's extension above ``TABLE_MAX`` needs. The sliding base has no such crossover:
    ``(pi/2) lam``.

    Parameters
    ----------
    a_over_h : array_like
        ``lam = a / h`` [1].
    poisson_ratio : float
        nu [-] of the layer.
    base : {"bonded", "sliding", "halfspace"}, optional
        The layer/base interface (``halfspace``: no layer).

    Returns
    -------
    ndarray
        kappa [1].
    """
    lam = np.asarray(a_over_h, dtype=float)
    if base == "halfspace":
        return np.ones_like(lam)
    if base == "sliding":
        return 0.5 * np.pi * lam
    nu = poisson_ratio
    if nu >= 0.5:
        return 3.0 * np.pi / 64.0 * lam**3
    m_over_estar = (1.0 - nu) ** 2 / (1.0 - 2.0 * nu)
    # G/M = (1-2nu) / (2(1-nu))
    z = lam * np.sqrt(1.5 * (1.0 - 2.0 * nu) / (1.0 - nu))
    return 0.5 * np.pi * m_over_estar * lam * _bessel_deficit(z)


# Beyond this argument I1(z)/I0(z) is taken from its asymptotic series: scipy's ive (AMOS)
# returns NaN for z > ~1.07e9, which thin compressible layers reach (a/h ~ 1e9 at saturation),
# and at z = 1e3 the four-term series already agrees with ive to 5e-16 (tests/test_punch.py).
_BESSEL_ASYMPTOTIC = 1e3


def _bessel_deficit(z: np.ndarray) -> np.ndarray:
    """``1 - 2 I1(z) / (z I0(z))`` [1] for ``z >= 0``, finite for every finite ``z``.

    Small ``z``: ``z^2/8 - ...``; moderate: exponentially scaled Bessel functions (no overflow);
    large: ``I1/I0 = 1 - 1/(2z) - 1/(8z^2) - 1/(8z^3) - 25/(128 z^4) + O(z^-5)``
    (Abramowitz & Stegun 9.7.1), since AMOS gives NaN past ``|z| ~ 1e9``.
    """
    z = np.asarray(z, dtype=float)
    out = np.empty_like(z)
    small = z < 1e-3
    large = z > _BESSEL_ASYMPTOTIC
    mid = ~(small | large)
    out[small] = z[small] ** 2 / 8.0  # 1 - 2 I1/(z I0) = z^2/8 - z^4/96 + ...
    zm = z[mid]
    out[mid] = 1.0 - 2.0 * scipy.special.ive(1, zm) / (zm * scipy.special.ive(0, zm))
    zl = z[large]
    with np.errstate(over="ignore"):
        ratio = 1.0 - 0.5 / zl - 0.125 / zl**2 - 0.125 / zl**3 - 25.0 / 128.0 / zl**4
    out[large] = 1.0 - 2.0 * ratio / zl
    return out


@functools.lru_cache(maxsize=16)
def _table(poisson_ratio: float, base: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(log lam, log kappa, small-lam slope c) on ``TABLE_MIN .. TABLE_MAX`` by direct solves."""
    decades = np.log10(TABLE_MAX / TABLE_MIN)
    lam = np.logspace(
        np.log10(TABLE_MIN), np.log10(TABLE_MAX), int(round(decades * TABLE_PER_DECADE)) + 1
    )
    kernel = KernelTransform(poisson_ratio, base, 2.0 * TABLE_MAX)
    kap = np.array([solve_kappa(v, poisson_ratio, base, kernel=kernel) for v in lam])
    # stiffening with thinner layers is physical; a violation means the solver failed
    if not np.all(np.diff(kap) > 0):
        raise RuntimeError(f"kappa table not monotone for nu={poisson_ratio}, base={base}")
    return np.log(lam), np.log(kap), small_lambda_slope(poisson_ratio, base)


@functools.lru_cache(maxsize=16)
def _interpolant(poisson_ratio: float, base: str):
    log_lam, log_kap, _ = _table(poisson_ratio, base)
    return scipy.interpolate.PchipInterpolator(log_lam, log_kap, extrapolate=False)


@functools.lru_cache(maxsize=16)
def _extension(poisson_ratio: float, base: str) -> tuple[float, float]:
    """``(b, c)`` of ``kappa = lubrication_kappa (1 + b/lam + c/lam^2)`` through the table at
    ``TABLE_MAX / 2`` and ``TABLE_MAX``: the edge corrections of the thin-layer solution. Checked
    against direct solves at ``2, 4 TABLE_MAX``: < 3e-5 relative for nu <= 0.49, 2e-4 at 0.499."""
    pts = np.array([TABLE_MAX / 2, TABLE_MAX])
    ratio = np.exp(_interpolant(poisson_ratio, base)(np.log(pts))) / lubrication_kappa(
        pts, poisson_ratio, base
    )
    lhs = np.stack([1.0 / pts, 1.0 / pts**2], axis=1)
    b, c = np.linalg.solve(lhs, ratio - 1.0)
    return float(b), float(c)


def kappa(a_over_h: ArrayLike, poisson_ratio: float, base: str = "bonded") -> float | np.ndarray:
    """Stiffness factor kappa(a/h, nu) of a rigid flat frictionless punch on a layer [1].

    ``k = 2 E* a kappa`` (see :func:`stiffness`); kappa = 1 for the half-space.

    Parameters
    ----------
    a_over_h : array_like
        Punch radius over layer thickness [1], >= 0 (``inf`` allowed: returns ``inf``).
    poisson_ratio : float
        Poisson ratio nu [1], in (-1, 0.5].
    base : str
        ``"bonded"`` (default), ``"sliding"`` or ``"halfspace"``.

    Inside ``[TABLE_MIN, TABLE_MAX]``: monotone PCHIP of a table of :func:`solve_kappa` in log-log.
    Below: ``1 + c a/h`` (error ``O((a/h)^2) < 2e-6``). Above: the thin-layer
    :func:`lubrication_kappa` with edge corrections fitted to the table (:func:`_extension`;
    continuous at ``TABLE_MAX``). Raises ValueError for a negative ``a/h``, an unknown base or a
    Poisson ratio outside (-1, 0.5].
    """
    _check(poisson_ratio, base)
    lam = np.asarray(a_over_h, dtype=float)
    if np.any(lam < 0) or np.any(np.isnan(lam)):
        raise ValueError("a_over_h must be >= 0 (punch radius over layer thickness)")
    scalar = lam.ndim == 0
    lam = np.atleast_1d(lam)
    if base == "halfspace":
        out = np.ones_like(lam)
        return float(out[0]) if scalar else out
    poisson_ratio = float(poisson_ratio)
    log_lam, log_kap, slope = _table(poisson_ratio, base)
    out = np.empty_like(lam)
    low = lam < TABLE_MIN
    high = lam > TABLE_MAX
    mid = ~(low | high)
    out[low] = 1.0 + slope * lam[low]
    with np.errstate(divide="ignore"):
        out[mid] = np.exp(_interpolant(poisson_ratio, base)(np.log(lam[mid])))
    if np.any(high):
        b, c = _extension(poisson_ratio, base)
        lh = lam[high]
        with np.errstate(invalid="ignore", divide="ignore"):
            out[high] = lubrication_kappa(lh, poisson_ratio, base) * (1.0 + b / lh + c / lh**2)
        out[high & np.isinf(lam)] = np.inf
    return float(out[0]) if scalar else out


def stiffness(
    radius: ArrayLike,
    thickness: ArrayLike,
    youngs_modulus: float,
    poisson_ratio: float,
    base: str = "bonded",
) -> float | np.ndarray:
    """Normal stiffness of a rigid flat frictionless circular punch on a layer [N/m].

    ``k = 2 E* a kappa(a/h, nu)``, ``E* = E / (1 - nu^2)`` (Barber, Elasticity, for kappa = 1).

    Parameters
    ----------
    radius : array_like
        Punch radius a [m], >= 0.
    thickness : array_like
        Layer thickness h [m], > 0 (ignored for ``base="halfspace"``).
    youngs_modulus : float
        Young's modulus E [Pa].
    poisson_ratio : float
        Poisson ratio nu [1].
    base : str
        ``"bonded"``, ``"sliding"`` or ``"halfspace"``.
    """
    a = np.asarray(radius, dtype=float)
    h = np.asarray(thickness, dtype=float)
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(a > 0, a / h, 0.0)
    k = 2.0 * e_star * a * kappa(lam, poisson_ratio, base)
    return float(k) if np.ndim(k) == 0 else k

"""Surface compliance of an elastic/viscoelastic layer on a rigid base under normal traction.

For a traction p(k) e^{i omega t} on the surface of a layer of thickness h, the normal surface
displacement is w(k, omega) = U_z(k, omega) p(k, omega) (k the magnitude of the wavenumber vector:
the problem is axisymmetric in the wavenumber plane). ``U_z`` has units [m Pa-1 ... per unit
wavenumber-domain traction], i.e. [m3 N-1] in the 2-D transform convention.

Static closed forms (this module, below): U_z = 2 H(kh, nu) / (E* k), E* = E / (1 - nu^2), with H
the layer's compliance relative to the half-space (H = 1 for the half-space):

- bonded base  : H = (2 K sinh 2t - 4t) / (2 K cosh 2t + 1 + K^2 + 4 t^2), K = 3 - 4 nu, t = kh
- sliding base : H = (cosh 2t - 1) / (sinh 2t + 2t)

These are the classical results for a layer on a rigid foundation (e.g. K.L. Johnson, Contact
Mechanics, CUP 1985; Jaffar, Int. J. Mech. Sci. 31 (1989) 229, doi:10.1016/0020-7403(89)90113-9).
Limits: H -> 1 for t >> 1; for t -> 0 the bonded layer tends to constrained (oedometric)
compression, U_z -> h (1+nu)(1-2nu) / (E (1-nu)), and the sliding layer to U_z -> h / E*.

Dynamic compliance: :func:`surface_compliance` (complex modulus, inertia; bonded, sliding,
half-space; formulation in the comment block above it), exact and smooth through omega -> 0,
overflow-free at any k h, and continuous up to nu = 0.5. The tests check it against a
plain textbook 4x4 solve in mpmath (``tests/oracles/layer_mpmath.py``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

BASES = ("bonded", "sliding", "halfspace")


def check_base(base: str) -> None:
    """Refuse an unknown base.

    Parameters
    ----------
    base : str
        One of :data:`BASES` (``"bonded"``, ``"sliding"``, ``"halfspace"``).

    Raises
    ------
    ValueError
        For another value.
    """
    if base not in BASES:
        raise ValueError(f"base must be one of {BASES}, not {base!r}")


def plane_strain_modulus(youngs_modulus: ArrayLike, poisson_ratio: float) -> np.ndarray | float:
    """Plane-strain modulus ``E* = E / (1 - nu^2)``.

    The one place this formula is written: the layer compliances, Love's rectangle, the element
    response, the punch stiffness and ``tyreroad inspect`` all call it (through
    :class:`tyreroad.tread_model.tread.Tread` where a tread is at hand).

    Parameters
    ----------
    youngs_modulus : array_like
        E [Pa], real or complex.
    poisson_ratio : float
        nu [-].

    Returns
    -------
    ndarray or float
        E* [Pa].
    """
    return youngs_modulus / (1.0 - poisson_ratio**2)


def static_compliance_ratio(
    kh: ArrayLike, poisson_ratio: float, base: str = "bonded"
) -> np.ndarray:
    """Static layer compliance relative to the half-space, H(kh) = U_z E* k / 2 [1].

    Parameters
    ----------
    kh : array_like
        Wavenumber times layer thickness [1], >= 0.
    poisson_ratio : float
        Poisson ratio nu [1], in (-1, 0.5].
    base : str
        ``"bonded"`` (no slip at the rigid base), ``"sliding"`` (frictionless) or ``"halfspace"``.

    Evaluated without overflow for large kh (ratios rewritten in exp(-2t)) and with a series for
    small kh, so the result is accurate over the whole range.
    """
    check_base(base)
    t = np.asarray(kh, dtype=float)
    if base == "halfspace":
        return np.ones_like(t)
    out = np.empty_like(t)
    small = t < 1e-2
    large = ~small
    tl = t[large]
    ts = t[small]
    e = np.exp(-2.0 * tl)  # e^{-2t} in (0, 1]: no overflow for large t
    if base == "bonded":
        K = 3.0 - 4.0 * poisson_ratio
        # numerator and denominator multiplied by 2 e^{-2t}
        num = 2.0 * K * (1.0 - e * e) - 8.0 * tl * e
        den = 2.0 * K * (1.0 + e * e) + 2.0 * (1.0 + K * K + 4.0 * tl * tl) * e
        out[large] = num / den
        # Taylor series to t^7 (error O(t^9)): exact in the incompressible limit K -> 1, where
        # the leading term 4 (K - 1) t vanishes and the closed form cancels catastrophically.
        t2 = ts * ts
        num_s = ts * (
            4.0 * (K - 1.0) + t2 * (8.0 * K / 3 + t2 * (8.0 * K / 15 + t2 * 16.0 * K / 315))
        )
        den_s = (1.0 + K) ** 2 + t2 * (4.0 * K + 4.0 + t2 * (4.0 * K / 3 + t2 * 8.0 * K / 45))
        out[small] = num_s / den_s
    else:  # sliding: (cosh 2t - 1)/(sinh 2t + 2t) = (1 - e)^2 / (1 - e^2 + 4 t e)
        out[large] = (1.0 - e) ** 2 / (1.0 - e * e + 4.0 * tl * e)
        t2 = ts * ts
        num_s = 2.0 * t2 * (1.0 + t2 * (1.0 / 3 + t2 * (2.0 / 45 + t2 / 315)))
        den_s = 4.0 * ts * (1.0 + t2 * (1.0 / 3 + t2 * (1.0 / 15 + t2 * 2.0 / 315)))
        out[small] = num_s / den_s
    return out


def static_surface_compliance(
    k: ArrayLike,
    thickness: float,
    youngs_modulus: float,
    poisson_ratio: float,
    base: str = "bonded",
) -> np.ndarray:
    """Static surface compliance U_z(k) = 2 H(kh) / (E* k) [m Pa-1 m-1... see module doc].

    Parameters
    ----------
    k : array_like
        Wavenumber magnitude [rad m-1], > 0.
    thickness : float
        Layer thickness h [m].
    youngs_modulus : float
        Young's modulus E [Pa].
    poisson_ratio : float
        Poisson ratio nu [1].
    base : str
        ``"bonded"``, ``"sliding"`` or ``"halfspace"``.
    """
    k = np.asarray(k, dtype=float)
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    return 2.0 * static_compliance_ratio(k * thickness, poisson_ratio, base) / (e_star * k)


def constrained_compliance(
    thickness: float, youngs_modulus: float, poisson_ratio: float, base: str = "bonded"
) -> float:
    """The k -> 0 limit of U_z: ``h (1 + nu)(1 - 2 nu) / (E (1 - nu))`` bonded, ``h / E*`` sliding.

    Parameters
    ----------
    thickness : float
        h [m].
    youngs_modulus : float
        E [Pa].
    poisson_ratio : float
        nu [-].
    base : {"bonded", "sliding"}, optional
        The layer/base interface.

    Returns
    -------
    float
        The compliance [m Pa-1].
    """
    check_base(base)
    if base == "bonded":
        nu = poisson_ratio
        return thickness * (1 + nu) * (1 - 2 * nu) / (youngs_modulus * (1 - nu))
    if base == "sliding":
        return thickness / plane_strain_modulus(youngs_modulus, poisson_ratio)
    return np.inf


# --------------------------------------------------------------------------------------------
# Dynamic surface compliance U_z(k, omega)
# --------------------------------------------------------------------------------------------
#
# Formulation (derived for this module; 2-D plane strain along the wavenumber direction, which is
# enough because the layer is axisymmetric in the wavenumber plane). Time factor e^{i omega t},
# fields ~ e^{i k x}; zeta = z + h from the base (zeta = 0) to the loaded surface (zeta = h).
# Lame potentials phi, psi with phi'' = alpha^2 phi, psi'' = beta^2 psi,
#     alpha^2 = k^2 - k_p^2,  beta^2 = k^2 - k_s^2,  k_s^2 = rho omega^2 / mu,
#     k_p^2 = (1 - 2 nu) / (2 (1 - nu)) k_s^2  (no lambda appears: smooth as nu -> 1/2).
# With eps = alpha^2 - beta^2 = k_s^2 / n, n = 2 (1 - nu), m = 1 - 2 nu (so k_s^2 = n eps,
# k_p^2 = m eps), the P and S solutions become linearly dependent as eps -> 0 (omega -> 0). The
# bonded base is handled by the two solutions that satisfy u = w = 0 at zeta = 0, each divided by
# eps; they stay independent at eps = 0 and reduce to the Papkovich (static) solutions. In the
# dimensionless variables a = alpha h, b = beta h, t = k h, e = eps h^2, the compliance is
#
#   bonded :  U_z = (h / mu) N / D,
#             N = n [t^2 P - m shc(a) cosh b],
#             P = (shc(d) - shc(a+b)) / (2 a b)    (|d| <= |a+b|/2, i.e. a ~ b)
#               = (shc(a) cosh b - cosh a shc(b)) / (a^2 - b^2)    (otherwise),
#             D = 4 t^2 b^2 R2 + 2 n t^2 R1 - n^2 cosh a cosh b + n^2 t^2 shc(a) shc(b),
#             R2 = (shc(a) shc(b) - shc(d/2)^2) / (a+b)^2,
#             R1 = -(d shc(d/2)^2 + 2 shc(a) sinh b) / (a+b),
#   sliding:  U_z = (h / mu) n a^2 shc(a) shc(b) / D_s,
#             D_s = 2 t^2 (shc(a+b) + shc(d)) - n^2 e cosh(a) shc(b),
#
# with d = a - b and shc(x) = sinh(x)/x. Every term is a product of one alpha- and one
# beta-function or a function of a +- b, so the e^{2a} parts that cancel analytically in the
# textbook 4x4 determinant never appear: multiplying N and D by e^{-(a+b)} (Re a, Re b >= 0) makes
# every term bounded, with no overflow at any k h. For small |a|, |b| (<= _SERIES_RADIUS) the
# same quantities are evaluated from the layer's 2x2 boundary matrix with divided differences of
# cosh(sqrt s), sinh(sqrt s)/sqrt s and sqrt s sinh(sqrt s) summed as power series in s = a^2, b^2
# (exact through a = b, i.e. omega -> 0). At omega = 0 both reduce to the static closed forms
# above (checked in tests/test_layer.py). At k = 0: U_z = tan(k_p h) / (rho c_p omega), the
# thickness resonance of uniform compression (both bases).
#
#   half-space: U_z = -k_s^2 alpha / (mu R),  R = (2 k^2 - k_s^2)^2 - 4 k^2 alpha beta  (Lamb 1904,
#   doi:10.1098/rsta.1904.0013), evaluated for |k_s^2| < k^2 / 2 in the rationalized form
#   R / eps = k^2 [-16 + 8 n (3n - 2m) x - 8 n^3 x^2 + n^4 x^3] / ((2 - n x)^2 + 4 alpha beta / k^2)
#   with x = eps / k^2, which is free of the 0/0 at omega -> 0.
#
# Sign: w = U_z p is positive into the layer for a compressive traction p (w > 0 compresses the
# tread), so every static value is positive: U_z(k, 0) = 2 H / (E* k).

_SERIES_RADIUS = 2.0  # |a|, |b| below which the power series are used (converge to 1e-30 there)
_SERIES_TERMS = 18


def _ratio_or_one(num: np.ndarray, x: np.ndarray) -> np.ndarray:
    """num / x with the limit 1 where x = 0 (num is then 0 too, e.g. -expm1(-2x) / 2x)."""
    zero = x == 0
    if not np.any(zero):
        return num / x
    return np.where(zero, 1.0 + 0j, num / np.where(zero, 1.0, x))


def _scaled_parts(a: np.ndarray, b: np.ndarray) -> dict[str, np.ndarray]:
    """The building blocks of the closed forms, each times e^{-(a+b)} or e^{-a}, e^{-b}.

    Re a, Re b >= 0, so every exponential below has a non-positive real exponent: no overflow at
    any k h. Uses one expm1 per argument (accurate for small arguments, unlike 1 - e^{-2x}):
    ``sha`` = shc(a) e^{-a}, ``ca`` = cosh(a) e^{-a} (same for b), ``shab`` = shc(a+b) e^{-(a+b)},
    ``q1`` = shc(a-b) e^{-(a+b)}, ``q2`` = shc((a-b)/2)^2 e^{-(a+b)}.
    """
    em2a = np.expm1(-2.0 * a)
    em2b = np.expm1(-2.0 * b)
    d = a - b
    pos = d.real >= 0
    ad = np.where(pos, d, -d)  # shc is even: use the argument with Re >= 0
    emd = np.expm1(-ad)
    half = _ratio_or_one(-emd, ad)  # shc(ad/2) e^{-ad/2}
    # e^{ad - a - b} directly: 1 + expm1(.) would leave ~1e-17 of rounding where it is ~0
    far = np.exp(-2.0 * np.where(pos, b, a))
    apb = a + b
    return {
        "sha": _ratio_or_one(-0.5 * em2a, a),
        "shb": _ratio_or_one(-0.5 * em2b, b),
        "ca": 1.0 + 0.5 * em2a,
        "cb": 1.0 + 0.5 * em2b,
        # 1 - e^{-2(a+b)} = -(em2a + em2b + em2a em2b)
        "shab": _ratio_or_one(-0.5 * (em2a + em2b + em2a * em2b), apb),
        "q2": half * half * far,
        "q1": half * (1.0 + 0.5 * emd) * far,  # shc(2y) = shc(y) cosh(y)
    }


def _branch_sqrt(z2: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """sqrt with Re >= 0; on the cut (no damping) Im has the sign of omega, the limit of a lossy
    medium for e^{i omega t}."""
    r = np.sqrt(z2)
    return np.where(sign * r.imag < 0, np.conj(r), r)


def _series_divided(s1: np.ndarray, s2: np.ndarray, coeffs: list[float]):
    """f(s1), f(s2) and the divided difference (f(s1) - f(s2))/(s1 - s2) of f(s) = sum c_j s^j.

    The divided difference is summed as sum_j c_j h_{j-1}(s1, s2) with the complete homogeneous
    polynomials h_j = s1 h_{j-1} + s2^j, so it is exact (no cancellation) at s1 = s2.
    """
    f1 = np.full_like(s1, coeffs[0])
    f2 = np.full_like(s2, coeffs[0])
    dd = np.zeros_like(s1)
    p1 = np.ones_like(s1)
    p2 = np.ones_like(s2)
    hom = np.ones_like(s1)  # h_0
    for j in range(1, len(coeffs)):
        c = coeffs[j]
        dd = dd + c * hom
        p1 = p1 * s1
        p2 = p2 * s2
        f1 = f1 + c * p1
        f2 = f2 + c * p2
        hom = s1 * hom + p2
    return f1, f2, dd


def _factorials(n: int) -> list[float]:
    out = [1.0]
    for j in range(1, n + 1):
        out.append(out[-1] * j)
    return out


_FACT = _factorials(2 * _SERIES_TERMS + 2)
_C_COEFFS = [1.0 / _FACT[2 * j] for j in range(_SERIES_TERMS)]  # cosh(sqrt s)
_G_COEFFS = [1.0 / _FACT[2 * j + 1] for j in range(_SERIES_TERMS)]  # sinh(sqrt s)/sqrt s
_T_COEFFS = [0.0] + [1.0 / _FACT[2 * j - 1] for j in range(1, _SERIES_TERMS)]  # sqrt s sinh sqrt s


def _bonded_series(t, s1, s2, n, m):
    """Bonded N, D (dimensionless, unscaled) from the 2x2 boundary matrix, small |a|, |b|."""
    ca, cb, dc = _series_divided(s1, s2, _C_COEFFS)
    sa, sb, ds = _series_divided(s1, s2, _G_COEFFS)
    _, _, d1 = _series_divided(s1, s2, _T_COEFFS)
    t2 = t * t
    # surface tractions / mu of the two base-satisfying solutions (columns), per unit amplitude
    a11 = 2.0 * t2 * dc - n * ca
    a22 = 2.0 * t2 * dc + n * cb
    a12 = t * (2.0 * s2 * ds + n * sa)
    a21 = t * (2.0 * d1 - n * sb)
    den = a11 * a22 - a12 * a21
    num = n * (t2 * (ds * cb - dc * sb) - m * sa * cb)
    return num, den


def _bonded_scaled(t, s1, s2, a, b, n, m):
    """Bonded N, D times e^{-(a+b)} (dimensionless), cancellation-free closed form."""
    p = _scaled_parts(a, b)
    t2 = t * t
    d = a - b
    apb = a + b
    sha, shb, q2 = p["sha"], p["shb"], p["q2"]
    r2 = (sha * shb - q2) / (apb * apb)
    r1 = -(d * q2 + 2.0 * sha * b * shb) / apb
    den = 4.0 * t2 * s2 * r2 + 2.0 * n * t2 * r1 + (n * n) * (t2 * sha * shb - p["ca"] * p["cb"])
    near = np.abs(d) <= 0.5 * np.abs(apb)  # a ~ b: the divided form of P has no cancellation
    # P = (shc(a) cosh(b) - cosh(a) shc(b)) / (a^2 - b^2) = (shc(a-b) - shc(a+b)) / (2ab)
    if np.all(near):
        pp = (p["q1"] - p["shab"]) / (2.0 * a * b)
    else:
        ab = np.where(near, a * b, 1.0)
        s12 = np.where(near, 1.0, s1 - s2)
        pp = np.where(
            near, (p["q1"] - p["shab"]) / (2.0 * ab), (sha * p["cb"] - p["ca"] * shb) / s12
        )
    num = n * (t2 * pp - m * sha * p["cb"])
    return num, den


def _sliding(t, e, a, b, n):
    """Sliding-base N, D times e^{-(a+b)} (dimensionless); valid for all a, b."""
    p = _scaled_parts(a, b)
    num = n * a * a * p["sha"] * p["shb"]
    den = 2.0 * t * t * (p["shab"] + p["q1"]) - (n * n) * e * p["ca"] * p["shb"]
    return num, den


def _halfspace(k, ks2, alpha, beta, n, m, mu):
    """Dynamic half-space compliance -k_s^2 alpha / (mu R) (Lamb's denominator R), k > 0."""
    x = (ks2 / n) / (k * k)  # eps / k^2
    ah = alpha / k
    bh = beta / k
    small = np.abs(n * x) < 0.5
    poly = -16.0 + x * (8.0 * n * (3.0 * n - 2.0 * m) + x * (-8.0 * n**3 + x * n**4))
    conj_sum = (2.0 - n * x) ** 2 + 4.0 * ah * bh
    u_small = -n * ah * conj_sum / (mu * k * poly)
    r = (2.0 - n * x) ** 2 - 4.0 * ah * bh
    xs = np.where(small, 1.0, x)
    u_large = -n * xs * ah / (mu * k * np.where(small, 1.0, r))
    return np.where(small, u_small, u_large)


def surface_compliance(
    k: ArrayLike,
    omega: ArrayLike,
    thickness: float,
    youngs_modulus: ArrayLike,
    poisson_ratio: float,
    density: float,
    base: str = "bonded",
) -> np.ndarray:
    # ready: validated against the mpmath 4x4 oracle (rel. err < 1e-12, bonded/sliding/halfspace)
    """Dynamic surface compliance U_z(k, omega) of a viscoelastic layer on a rigid base [m Pa-1].

    The normal displacement of the loaded surface, positive into the layer, per unit normal
    traction, both in the wavenumber-frequency domain (time factor e^{i omega t}); units as
    :func:`static_surface_compliance` (m Pa-1 = m3 N-1 in the 2-D transform convention).
    Formulation and sources: the comment block above this function.

    Parameters
    ----------
    k : array_like
        Wavenumber magnitude [rad m-1], >= 0 (k = 0 only for a layer).
    omega : array_like
        Angular frequency [rad s-1], broadcast with ``k``.
    thickness : float
        Layer thickness h [m] (ignored for ``base="halfspace"``).
    youngs_modulus : complex or array_like
        Complex Young's modulus E(omega) [Pa] at that omega, broadcast with ``omega``
        (E'' >= 0 for omega > 0 in the e^{i omega t} convention).
    poisson_ratio : float
        Poisson ratio nu [1], real, in (-1, 0.5] (0.5 = incompressible is allowed).
    density : float
        Mass density rho [kg m-3].
    base : str
        ``"bonded"`` (u = w = 0 at the base), ``"sliding"`` (w = 0, no shear traction) or
        ``"halfspace"``.

    Returns
    -------
    ndarray of complex
        U_z with the broadcast shape of (k, omega, youngs_modulus). At omega = 0 the static closed
        form :func:`static_surface_compliance` (at k = 0: :func:`constrained_compliance`).

    Notes
    -----
    At (k, omega) -> (0, 0) the sliding layer has no unique limit: h/E* along omega = 0 (the layer
    can expand laterally), h (1+nu)(1-2nu)/(E(1-nu)) along k = 0 (lateral inertia prevents it).
    """
    check_base(base)
    nu = float(poisson_ratio)
    if not -1.0 < nu <= 0.5:
        raise ValueError(f"poisson_ratio must be in (-1, 0.5], not {nu}")
    kk, ww, ee = np.broadcast_arrays(
        np.asarray(k, dtype=float), np.asarray(omega, dtype=float), np.asarray(youngs_modulus)
    )
    if np.any(kk < 0):
        raise ValueError("k is a wavenumber magnitude and must be >= 0")
    shape = kk.shape
    kk = kk.ravel()
    ww = ww.ravel()
    ee = ee.ravel().astype(complex)
    out = np.empty(kk.shape, dtype=complex)
    n = 2.0 * (1.0 - nu)
    m = 1.0 - 2.0 * nu

    static = ww * ww == 0.0  # also |omega| < 1e-154, whose square underflows: the static limit
    if np.any(static):
        ks, es = kk[static], ee[static]
        zero = ks == 0.0
        res = np.empty(ks.shape, dtype=complex)
        kpos = np.where(zero, 1.0, ks)
        res[:] = (
            2.0
            * static_compliance_ratio(kpos * thickness, nu, base)
            / (plane_strain_modulus(es, nu) * kpos)
        )
        if np.any(zero):
            if base == "halfspace":
                res[zero] = np.inf
            else:
                res[zero] = constrained_compliance(thickness, 1.0, nu, base) / es[zero]
        out[static] = res

    dyn = ~static
    if np.any(dyn):
        everywhere = bool(np.all(dyn))  # the common case: skip the masked copies
        kd, wd, ed = (kk, ww, ee) if everywhere else (kk[dyn], ww[dyn], ee[dyn])
        mu = ed / (2.0 * (1.0 + nu))
        ks2 = density * wd * wd / mu  # k_s^2 [m-2]
        sgn = np.sign(wd)
        if base == "halfspace":
            kp2 = m / n * ks2
            alpha = _branch_sqrt(kd * kd - kp2 + 0j, sgn)
            beta = _branch_sqrt(kd * kd - ks2 + 0j, sgn)
            kpos = np.where(kd == 0.0, 1.0, kd)
            res = _halfspace(kpos, ks2, alpha, beta, n, m, mu)
            out[dyn] = np.where(kd == 0.0, np.inf, res)
        else:
            h = thickness
            t = kd * h
            e = ks2 * h * h / n  # eps h^2
            s1 = t * t - m * e
            s2 = t * t - n * e
            a = _branch_sqrt(s1, sgn)
            b = _branch_sqrt(s2, sgn)
            if base == "sliding":
                num, den = _sliding(t, e, a, b, n)
            else:
                small = np.maximum(np.abs(a), np.abs(b)) <= _SERIES_RADIUS
                if not np.any(small):
                    num, den = _bonded_scaled(t, s1, s2, a, b, n, m)
                elif np.all(small):
                    num, den = _bonded_series(t, s1, s2, n, m)
                else:
                    num = np.empty_like(a)
                    den = np.empty_like(a)
                    num[small], den[small] = _bonded_series(t[small], s1[small], s2[small], n, m)
                    big = ~small
                    num[big], den[big] = _bonded_scaled(
                        t[big], s1[big], s2[big], a[big], b[big], n, m
                    )
            out[dyn] = h * num / (mu * den)
    return out.reshape(shape)

"""Layer surface compliance U_z(k, omega): limits, closed forms, an mpmath oracle, invariants.

Sources of the expected values:
- static layer closed forms: K.L. Johnson, Contact Mechanics (CUP 1985); the existing static
  functions of tread_model.layer, verified against mpmath;
- half-space: H. Lamb, Phil. Trans. R. Soc. A 203 (1904) 1, doi:10.1098/rsta.1904.0013 (static
  limit 2/(E* k); Rayleigh pole at k = omega / c_R);
- Rayleigh equation: (2 - xi)^2 = 4 sqrt(1 - gamma xi) sqrt(1 - xi), xi = c^2/c_s^2,
  gamma = c_s^2/c_p^2 (e.g. Achenbach, Wave Propagation in Elastic Solids, 1973, eq. 5.62);
- uniform compression (k = 0) of a layer on a rigid base: 1-D wave equation, derived in the test.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles.layer_mpmath import reference_surface_compliance
from scipy.optimize import brentq

from tyreroad.tread_model.layer import (
    _SERIES_RADIUS,
    constrained_compliance,
    static_surface_compliance,
    surface_compliance,
)

H = 0.01  # layer thickness [m] (paper's tread)
RHO = 1100.0  # rubber density [kg m-3]
E0 = 25e6  # static Young's modulus [Pa]
NUS = (0.3, 0.48, 0.499, 0.4999)


def shear_speed(e: complex, nu: float) -> float:
    return float(np.sqrt(abs(e) / (2 * (1 + nu)) / RHO))


def p_speed(e: complex, nu: float) -> complex:
    m_mod = e * (1 - nu) / ((1 + nu) * (1 - 2 * nu))  # P-wave modulus lambda + 2 mu
    return np.sqrt(m_mod / RHO)


# ---------------------------------------------------------------------------------------------
# static limits
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("base", ["bonded", "sliding", "halfspace"])
@pytest.mark.parametrize("nu", NUS)
def test_omega_zero_is_static_and_continuous(base, nu):
    """omega = 0 returns the static closed form; omega -> 0 tends to it continuously.

    The dynamic correction is O((k_s h)^2) for the bonded layer and O((k_s / k)^2) for the sliding
    one at small k h (lateral inertia: the limits k -> 0 and omega -> 0 do not commute there), so
    omega is chosen with k_s <= 1e-6 k: corrections <= 1e-12 (measured worst 8e-12 with rounding):
    rtol 1e-10 (was 1e-8, the original continuity requirement).
    """
    k = np.logspace(-3, 4, 50) / H
    static = static_surface_compliance(k, H, E0, nu, base)
    np.testing.assert_allclose(surface_compliance(k, 0.0, H, E0, nu, RHO, base), static, rtol=1e-14)
    omega = 1e-6 * shear_speed(E0, nu) * k.min()
    dyn = surface_compliance(k, omega, H, E0, nu, RHO, base)
    np.testing.assert_allclose(dyn, static, rtol=1e-10)


@pytest.mark.parametrize("nu", NUS)
def test_small_k_limits(nu):
    """k -> 0 (static): bonded -> h(1+nu)(1-2nu)/(E(1-nu)) (oedometric), sliding -> h/E*.

    At kh = 1e-5 the correction is O((kh)^2) relative = 1e-10 (sliding: O(kh)/nu-dependent
    coefficient), hence rtol 1e-8. For nu -> 0.5 the bonded value tends to 0 as 1 - 2 nu; the
    next term in kh^2 is relatively larger, so the test uses an absolute tolerance of 1e-8 of
    h/E* there as well.
    """
    k = 1e-5 / H
    omega = 1e-9  # [rad/s] the dynamic path, not the omega = 0 shortcut
    for base in ("bonded", "sliding"):
        expected = constrained_compliance(H, E0, nu, base)
        got = surface_compliance(k, omega, H, E0, nu, RHO, base)
        scale = H * (1 - nu**2) / E0
        assert abs(got - expected) <= 1e-8 * scale, (base, got, expected)
    # k = 0 exactly on the omega = 0 path: the limit itself
    # (abs=0: compliances are ~1e-10 m/Pa, below approx's default absolute tolerance 1e-12)
    assert surface_compliance(0.0, 0.0, H, E0, nu, RHO, "bonded") == pytest.approx(
        constrained_compliance(H, E0, nu, "bonded"), rel=1e-14, abs=0
    )


@pytest.mark.parametrize("base", ["bonded", "sliding"])
def test_large_kh_tends_to_halfspace(base):
    """For k h >> 1 and k > k_s (evanescent waves) the base is not felt: layer == half-space.

    The base enters through e^{-2 Re(a)} < e^{-60} at kh >= 30, k > 1.5 k_s: rtol 1e-12.
    Also finite (no overflow) at kh = 1e4, where it must equal 2/(E* k) at low frequency.
    """
    nu = 0.48
    e = 30e6 + 3e6j
    omega = 2 * np.pi * np.array([0.0, 1e3, 1e4, 5e4])
    ks = omega / shear_speed(e, nu)
    k = np.maximum(30 / H, 1.5 * ks.max()) * np.array([1.0, 3.0, 10.0, 1e4 / 30])
    kk, ww = np.meshgrid(k, omega)
    layer = surface_compliance(kk, ww, H, e, nu, RHO, base)
    half = surface_compliance(kk, ww, H, e, nu, RHO, "halfspace")
    assert np.all(np.isfinite(layer))
    np.testing.assert_allclose(layer, half, rtol=1e-12)
    e_star = e / (1 - nu**2)
    np.testing.assert_allclose(half[0], 2 / (e_star * k), rtol=1e-14)


# ---------------------------------------------------------------------------------------------
# independent brute-force oracle
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("base", ["bonded", "sliding", "halfspace"])
@pytest.mark.parametrize("nu", NUS)
def test_against_mpmath_4x4(base, nu):
    """Agreement with the high-precision textbook boundary-value solve (4x4, cosh/sinh basis).

    Grid: kh in 1e-3..300, omega h / c_s in 1e-4..30 (the paper's 25.6 kHz is about 14 for the
    default tread), elastic and lossy moduli; includes points on both sides of the internal
    series/closed-form switch (|a|, |b| = _SERIES_RADIUS) and near k = k_s. Measured worst error
    4.3e-14 (bonded, nu = 0.48): tolerance 1e-12 (was 1e-9, the original requirement; 23x over
    the measured value). Undamped half-space points
    with k = k_s exactly are excluded: U depends on sqrt(k^2 - k_s^2) there, so rounding of the
    inputs alone changes it by 1e-8.
    """
    khs = (1e-3, 0.3, 0.99 * _SERIES_RADIUS, 1.01 * _SERIES_RADIUS, 7.0, 40.0, 300.0)
    wns = (1e-4, 0.5, 1.9, 2.1, 6.0, 30.0)
    worst = 0.0
    for e in (E0, 50e6 + 25e6j):
        cs = shear_speed(e, nu)
        kh = np.array(khs)[:, None]
        wn = np.array(wns)[None, :]
        if base == "halfspace" and np.imag(e) == 0:
            wn = wn * 0.97  # keep off the branch point k = k_s
        u = surface_compliance(kh / H, wn * cs / H, H, e, nu, RHO, base)
        for i in range(kh.shape[0]):
            for j in range(wn.shape[1]):
                ref = reference_surface_compliance(
                    kh[i, 0] / H, wn[0, j] * cs / H, H, e, nu, RHO, base
                )
                worst = max(worst, abs(u[i, j] / ref - 1))
    assert worst < 1e-12


def test_oracle_matches_static_closed_form():
    """The oracle itself against the static closed form: guards against an oracle bug shared by
    both. At omega h / c_s = 1e-8 the dynamic correction O((k_s / k)^2) is <= 1e-12 (kh >= 0.01)
    and the P/S degeneracy costs the oracle ~32 of its 70+ digits. Measured worst 7.4e-13
    (half-space, kh = 0.01: the dynamic correction itself): tolerance 1e-11. (Before: omega h/c_s
    = 1e-5 with approx(rel=1e-9), whose default abs=1e-12 on values ~1e-10 m/Pa let through
    relative errors of 1e-2; the dynamic correction there is 7e-7.)"""
    for base in ("bonded", "sliding", "halfspace"):
        for kh in (0.01, 1.0, 8.0):
            omega = 1e-8 * shear_speed(E0, 0.48) / H
            ref = reference_surface_compliance(kh / H, omega, H, E0, 0.48, RHO, base)
            stat = static_surface_compliance(kh / H, H, E0, 0.48, base)
            assert ref == pytest.approx(stat, rel=1e-11, abs=0)


# ---------------------------------------------------------------------------------------------
# dynamics: closed forms and invariants
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("base", ["bonded", "sliding"])
@pytest.mark.parametrize("nu", (0.3, 0.48, 0.4999))
def test_thickness_resonance_at_k0(base, nu):
    """k = 0: uniform compression, a 1-D P wave in -h < z < 0 with w(-h) = 0 and sigma(0) = -p:
    w(z) = A sin(k_p (z + h)), M k_p A cos(k_p h) = p, so U_z(0, omega) = tan(k_p h)/(M k_p)
    = tan(omega h / c_p) / (rho c_p omega), M = rho c_p^2. Positive below the first resonance
    omega h / c_p = pi/2 (the layer is compressed), as the static value h/M. The lateral
    boundary condition does not matter at k = 0 (no lateral motion), so bonded == sliding.
    Both formulas are evaluated in double precision: rtol 1e-12.
    """
    for e in (E0, 40e6 + 10e6j):
        cp = p_speed(e, nu)
        omega = np.array([1e-3, 0.3, 1.2, 1.5, 2.5, 7.0]) * abs(cp) / H
        expected = np.tan(omega * H / cp) / (RHO * cp * omega)
        got = surface_compliance(0.0, omega, H, e, nu, RHO, base)
        np.testing.assert_allclose(got, expected, rtol=1e-12)
        # continuous in k at fixed omega (analytic in k^2): the change is O((k/k_p)^2) (sliding:
        # k -> 0 and omega -> 0 do not commute), so k = 1e-6 k_p changes it by ~1e-12
        near = surface_compliance(1e-6 * omega / abs(cp), omega, H, e, nu, RHO, base)
        np.testing.assert_allclose(near, got, rtol=1e-10)


def rayleigh_speed_ratio(nu: float) -> float:
    """c_R / c_s from the Rayleigh equation (source in the module docstring)."""
    gamma = (1 - 2 * nu) / (2 * (1 - nu))

    def f(xi):
        return (2 - xi) ** 2 - 4 * np.sqrt(1 - gamma * xi) * np.sqrt(1 - xi)

    return float(np.sqrt(brentq(f, 1e-6, 1 - 1e-12, xtol=1e-15)))


@pytest.mark.parametrize("nu", (0.25, 0.48, 0.4999))
def test_halfspace_rayleigh_pole(nu):
    """With a small loss factor (1e-4) |U_z| of the half-space peaks at k = omega / c_R.

    The pole sits at k_R (1 - i eta/2 + ...) for E(1 + i eta); on the real axis |U| peaks at
    Re k_pole = k_R (1 + O(eta^2)). The peak is located by a parabola through the three largest
    samples of a scan with step 1e-6 k_R: tolerance 1e-5 relative.
    Also checked: Viktorov's approximation c_R/c_s = (0.87 + 1.12 nu)/(1 + nu) to 0.5 %
    (I.A. Viktorov, Rayleigh and Lamb Waves, Plenum 1967).
    """
    eta = 1e-4
    e = E0 * (1 + 1j * eta)
    omega = 2 * np.pi * 5e3
    ratio = rayleigh_speed_ratio(nu)
    assert ratio == pytest.approx((0.87 + 1.12 * nu) / (1 + nu), rel=5e-3)
    k_r = omega / (ratio * np.sqrt(E0 / (2 * (1 + nu)) / RHO))
    k = k_r * (1 + np.linspace(-1e-3, 1e-3, 2001))
    mag = np.abs(surface_compliance(k, omega, H, e, nu, RHO, "halfspace"))
    i = int(np.argmax(mag))
    y0, y1, y2 = mag[i - 1], mag[i], mag[i + 1]
    step = k[1] - k[0]
    k_peak = k[i] + 0.5 * step * (y0 - y2) / (y0 - 2 * y1 + y2)
    assert k_peak == pytest.approx(k_r, rel=1e-5)
    # a real pole: the peak is far above the static level 2/(E* k)
    assert y1 > 100 * 2 * (1 - nu**2) / (E0 * k_r)


@pytest.mark.parametrize("base", ["bonded", "sliding", "halfspace"])
def test_conjugate_symmetry_and_passivity(base):
    """Real time signals: U(k, -omega; conj E) = conj U(k, omega; E) (exactly, same arithmetic
    up to signs: rtol 1e-14). Passivity: the mean power (omega/2) |p|^2 (-Im U) delivered to a
    lossy layer is >= 0, i.e. Im U_z <= 0 for omega > 0 and E'' > 0 (e^{i omega t})."""
    nu = 0.48
    k = np.logspace(-2, 3, 80)[:, None] / H
    omega = 2 * np.pi * np.linspace(10.0, 1e5, 60)[None, :]
    tau = 6.217e-6
    e = 25e6 + 50e6 * 1j * omega * tau / (1 + 1j * omega * tau)  # Zener, E'' > 0
    u = surface_compliance(k, omega, H, e, nu, RHO, base)
    u_neg = surface_compliance(k, -omega, H, np.conj(e), nu, RHO, base)
    np.testing.assert_allclose(u_neg, np.conj(u), rtol=1e-14)
    assert np.all(u.imag <= 1e-20 * np.abs(u))


@pytest.mark.parametrize("base", ["bonded", "sliding"])
def test_incompressible_limit_is_smooth(base):
    """nu -> 0.5: finite at 0.499, 0.4999 and at 0.5 itself, and converging linearly in
    (0.5 - nu) (U_z is analytic in nu there): the differences to nu = 0.5 shrink tenfold per
    decade of 0.5 - nu, within 2 % (the quadratic term is relatively 1e-3..1e-4)."""
    k = np.array([0.0, 1e-3, 0.5, 3.0, 50.0])[:, None] / H
    # frequencies with k_p h << 1 at nu = 0.499 (k_p h <= 0.12): above, the thickness resonances
    # tan(k_p h) move with nu and the expansion in 0.5 - nu needs ever smaller steps
    omega = 2 * np.pi * np.array([0.0, 100.0, 1e3, 4e3])[None, :]
    e = 30e6 + 5e6j
    u = {
        nu: surface_compliance(k, omega, H, e, nu, RHO, base)
        for nu in (0.499, 0.4999, 0.49999, 0.5)
    }
    for v in u.values():
        assert np.all(np.isfinite(v))
    d1 = np.abs(u[0.499] - u[0.5])
    d2 = np.abs(u[0.4999] - u[0.5])
    d3 = np.abs(u[0.49999] - u[0.5])
    mask = d1 > 1e-6 * np.abs(u[0.5]).max()
    if base == "sliding":
        mask[0, 0] = False  # (k, omega) = (0, 0): no limit for the sliding layer (see docstring)
    np.testing.assert_allclose(d2[mask] / d1[mask], 0.1, rtol=0.02)
    np.testing.assert_allclose(d3[mask] / d2[mask], 0.1, rtol=0.02)


def test_broadcasting_matches_scalar_calls():
    """k (N, 1) x omega (1, M) with a per-omega modulus (1, M) gives (N, M), equal to scalar
    calls (identical arithmetic: rtol 1e-15)."""
    k = np.array([0.0, 10.0, 300.0, 5e3])[:, None]
    omega = np.array([0.0, 1e3, 1e5])[None, :]
    e = np.array([25e6, 26e6 + 1e6j, 60e6 + 20e6j])[None, :]
    u = surface_compliance(k, omega, H, e, 0.48, RHO, "bonded")
    assert u.shape == (4, 3)
    for i in range(4):
        for j in range(3):
            one = surface_compliance(k[i, 0], omega[0, j], H, e[0, j], 0.48, RHO, "bonded")
            assert one.shape == ()
            assert one == pytest.approx(u[i, j], rel=1e-15, abs=0)  # U ~ 1e-10: no abs floor


def test_bad_arguments():
    with pytest.raises(ValueError, match="base"):
        surface_compliance(1.0, 1.0, H, E0, 0.48, RHO, "glued")
    with pytest.raises(ValueError, match="magnitude"):
        surface_compliance(-1.0, 1.0, H, E0, 0.48, RHO, "bonded")
    with pytest.raises(ValueError, match="poisson_ratio"):
        surface_compliance(1.0, 1.0, H, E0, 0.6, RHO, "bonded")


@pytest.mark.parametrize("base", ["bonded", "sliding"])
def test_internal_switches_are_seamless(base):
    """The bonded layer switches between power series (max(|a|, |b|) <= _SERIES_RADIUS) and the
    scaled closed form, and inside the latter between two exact forms of P at |a-b| = |a+b|/2
    (a = alpha h, b = beta h). Random points straddling both switches, against the oracle:
    all exact formulations, so rtol 1e-11 (measured ~1e-13)."""
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(60):
        nu = float(rng.choice([0.3, 0.48, 0.4999]))
        e = E0 * (1 + 1j * float(rng.choice([0.0, 1e-3, 0.3])))
        cs = shear_speed(e, nu)
        if rng.random() < 0.5:  # series switch: |(t, w)| ~ radius
            r = rng.uniform(0.97, 1.03) * _SERIES_RADIUS
            th = rng.uniform(0, np.pi / 2)
            kh, wn = r * np.cos(th), r * np.sin(th)
        else:  # P switch: |a - b| ~ |a + b| / 2, i.e. k somewhat above k_s
            wn = rng.uniform(2.0, 20.0)
            kh = wn * rng.uniform(1.0, 1.6)
        u = surface_compliance(kh / H, wn * cs / H, H, e, nu, RHO, base)
        ref = reference_surface_compliance(kh / H, wn * cs / H, H, e, nu, RHO, base)
        worst = max(worst, abs(u / ref - 1))
    assert worst < 1e-11

"""Element frequency response (tread_model.element): the numerical wavenumber machinery against
closed forms, the fast angular kernel against its plain reference, and Love's coefficients."""

import numpy as np
import pytest
from oracles import plain

from tyreroad.tread_model import element as el
from tyreroad.tread_model.layer import static_surface_compliance

A = 1e-3  # element size [m]


def rectangle_potential(x, y, a, height):
    """int over the square |x'|,|y'| <= a/2 of dA' / sqrt(|r - r'|^2 + height^2) [m], the closed
    form of the Newtonian potential of a uniform rectangle (e.g. MacMillan, The Theory of the
    Potential, 1930, sec. 5): F(u, v) = u ln(v + R) + v ln(u + R) - b atan(u v / (b R))."""

    def corner(u, v):
        r = np.sqrt(u * u + v * v + height * height)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.nan_to_num(u * np.log(v + r)) + np.nan_to_num(v * np.log(u + r))
            if height > 0:
                t = t - height * np.arctan(u * v / (height * r))
        return t

    h = a / 2
    return corner(x + h, y + h) - corner(x - h, y + h) - corner(x + h, y - h) + corner(x - h, y - h)


OFFSETS_X = np.array([0.0, A, A, 2 * A, 5 * A, 3 * A, 12 * A])
OFFSETS_Y = np.array([0.0, 0.0, A, 0.0, 3 * A, A, 7 * A])


def test_angular_kernel_fast_equals_reference():
    """Bessel-harmonic form vs 2-D Gauss average of J0 over the source square (40 x 40 points for
    k a <= 30). Both compute the same integral by independent routes. Measured worst difference
    1.7e-10 (|J0| <= 1; the Gauss rule's own error at the largest k a): tolerance 1e-9."""
    k = np.linspace(0.5, 30 / A, 41)
    fast = el.angular_kernel(k, OFFSETS_X, OFFSETS_Y, A)
    ref = plain.angular_kernel(k, OFFSETS_X, OFFSETS_Y, A, n_gauss=40)
    assert np.max(np.abs(fast - ref)) < 1e-9


def test_bessel_recurrences_equal_scipy():
    """Upward recurrence, Miller's downward recurrence and the series (element.py) against
    scipy.special.jv over all three regimes; 1e-13 absolute (|J| <= 1; measured 6.7e-15)."""
    import scipy.special as sp

    x = np.concatenate([[0.0, 1e-300, 1e-8, 0.999, 1.0], np.linspace(0, 120, 24001), [3e4]])
    for n_max in (0, 1, 3, 8, 16):
        got = el.bessel_multiples_of_four(x, n_max)
        for m in range(n_max + 1):
            assert np.max(np.abs(got[m] - sp.jv(4 * m, x))) < 1e-13


def test_square_load_harmonics_resum_to_the_load():
    k = np.array([10.0, 3e3, 2e4])
    p = el.square_load_harmonics(k, A, 12)
    theta = np.linspace(0, 2 * np.pi, 37)
    resum = p @ np.cos(4 * np.arange(13)[:, None] * theta[None, :])
    half = 0.5 * A * k[:, None]
    exact = np.sinc(half * np.cos(theta) / np.pi) * np.sinc(half * np.sin(theta) / np.pi)
    # 13 harmonics resolve the sinc product at k a <= 20 to rounding: measured 4.5e-14 of the
    # peak 1, tolerance 1e-12 (was 1e-10)
    assert np.max(np.abs(resum - exact)) < 1e-12


@pytest.mark.parametrize("height", [0.1 * A, A, 5 * A])
def test_remainder_quadrature_against_closed_form(height):
    """Kernel U = 2 (1 + e^{-k b}) / (E* k): its half-space part goes through Love's closed form,
    its remainder 2 e^{-kb}/(E* k) through the numerical radial quadrature. The exact element
    response is [rect(b=0) + rect(b)] / (pi E* a^2). Tolerance 1e-6 of the self term: the
    remainder's truncation at k a = 60 leaves e^{-60 b/a} (= 2.5e-3 relative to the remainder for
    b = 0.1 a, itself ~1e-4 of the self term)."""
    e_star = 1.0

    def compliance(k, omega, modulus):
        return 2 * (1 + np.exp(-k * height)) / (e_star * k)

    rule = el.wavenumber_rule(60 / A, 0.5, 2 * np.pi / np.hypot(12 * A, 7 * A), 0.04)
    quad = el.element_quadrature(OFFSETS_X, OFFSETS_Y, A, rule)
    h = el.element_response(quad, compliance, np.zeros(1), np.ones(1), 0.0)[0].real
    exact = (
        rectangle_potential(OFFSETS_X, OFFSETS_Y, A, 0.0)
        + rectangle_potential(OFFSETS_X, OFFSETS_Y, A, height)
    ) / (np.pi * e_star * A * A)
    assert np.max(np.abs(h - exact)) < 1e-6 * exact[0]


def test_far_offsets_with_truncated_wavenumbers_agree_with_full_integral():
    """Offsets beyond near_radius stop at far_wavenumber (element.py): above it R is the smooth
    inertia tail. Compare both routes on a dynamic bonded-layer-like kernel with an inertia tail
    2 k_s^2 / (E* k^3) (k_s = 1.2e3 rad/m: the default tread's shear wavenumber at 25.6 kHz).
    Tolerance 1e-5 of the self term (the estimate in element.py gives ~1e-6)."""
    ks = 1.2e3

    def compliance(k, omega, modulus):
        return 2 / k * (1 + ks**2 / (k * k + ks**2)) + 0j

    rule = el.wavenumber_rule(30 / A, 0.5, 2 * np.pi / (14 * A), 0.04)
    full = el.element_quadrature(OFFSETS_X, OFFSETS_Y, A, rule)
    split = el.element_quadrature(
        OFFSETS_X, OFFSETS_Y, A, rule, near_radius=4 * A, far_wavenumber=8 * ks
    )
    assert split.near.sum() == 5  # (0,0), (1,0), (1,1), (2,0), (3,1); far: (5,3), (12,7)
    one = np.ones(1)
    h_full = el.element_response(full, compliance, one, one, 0.0)[0]
    h_split = el.element_response(split, compliance, one, one, 0.0)[0]
    assert np.max(np.abs(h_full - h_split)) < 1e-5 * abs(h_full[0])


def test_love_coefficients_from_the_halfspace_kernel():
    """Static half-space: U = 2/(E* k), the remainder vanishes and the element response is Love's
    closed form. Expected numbers: issue 2 / Love (1929) doi:10.1098/rsta.1929.0009, in units of
    1/(E* a): self 4 ln(1 + sqrt 2)/pi = 1.1222, (1,0) 0.33042, (1,1) 0.23068, (2,0) 0.16078
    (quoted to 5 digits: tolerance 6e-5)."""
    nu, modulus = 0.48, 25e6
    e_star = modulus / (1 - nu**2)

    def compliance(k, omega, e):
        return static_surface_compliance(k, 0.01, e, nu, "halfspace")

    rule = el.wavenumber_rule(30 / A, 0.5, 2 * np.pi / (3 * A), 0.04)
    x = np.array([0, A, A, 2 * A])
    y = np.array([0, 0, A, 0])
    quad = el.element_quadrature(x, y, A, rule)
    h = el.element_response(quad, compliance, np.zeros(1), np.array([modulus]), nu)[0]
    np.testing.assert_allclose(h.real * e_star * A, [1.1222, 0.33042, 0.23068, 0.16078], atol=6e-5)
    assert np.all(h.imag == 0)


def test_thick_bonded_layer_tends_to_the_halfspace():
    """U_z -> 2/(E* k) for k h >> 1 (half-space limit): a layer much thicker than the element
    gives Love's coefficients up to a nearly uniform shift of order a/h (the layer's finite depth
    stiffens the long wavelengths). The shift must shrink like 1/h: halving it from h = 50a to
    100a (measured ratio 2.0002: rel 1e-3, was 10 %), and be below 2 a/h of the self term."""
    nu, modulus = 0.48, 25e6
    e_star = modulus / (1 - nu**2)
    x = np.array([0, A, A, 2 * A])
    y = np.array([0, 0, A, 0])
    love = np.array([1.1222, 0.33042, 0.23068, 0.16078])
    shifts = []
    for h in (50 * A, 100 * A):

        def compliance(k, omega, e, h=h):
            return static_surface_compliance(k, h, e, nu, "bonded")

        rule = el.wavenumber_rule(30 / A, 0.02 / h, 2 * np.pi / (3 * A), 0.04)
        quad = el.element_quadrature(x, y, A, rule)
        coef = el.element_response(quad, compliance, np.zeros(1), np.array([modulus]), nu)[0].real
        shift = coef * e_star * A - love
        assert np.all(np.abs(shift) < 2 * A / h * love[0])
        assert np.ptp(shift) < 0.05 * np.abs(shift).max()  # nearly uniform
        shifts.append(shift[0])
    assert shifts[0] / shifts[1] == pytest.approx(2.0, rel=1e-3)


def test_wavenumber_rule_integrates_exactly():
    rule = el.wavenumber_rule(100.0, 0.1, 5.0, 0.05)
    assert rule.k[0] > 0 and rule.k_max < 100.0
    # Gauss-Legendre panels integrate 1 exactly and the smooth e^{-k/7} to rounding (measured
    # 1e-16 and 0): rel 1e-13 (the second was approx's default 1e-6)
    assert np.sum(rule.weights) == pytest.approx(100.0, rel=1e-13)
    assert np.sum(rule.weights * np.exp(-rule.k / 7)) == pytest.approx(
        7 * (1 - np.exp(-100 / 7)), rel=1e-13
    )


@pytest.mark.parametrize(("base", "frequency"), [("bonded", 2500.0), ("halfspace", 300.0)])
def test_production_rule_against_adaptive_quadrature(base, frequency):
    """The Gauss-panel rule of greens.wavenumber_rule_for against scipy's adaptive quadrature of
    the same radial integral with the plain angular kernel, at a frequency with wave poles on the
    path: the bonded layer above its 2.2 kHz cut-off, the half-space's lightly damped Rayleigh
    pole at 300 Hz (loss factor 0.023). Measured worst 1.3e-10 (bonded) and 2.3e-12 (half-space)
    of the self term: tolerance 2e-9 (was 1e-8), 10x over the bonded value plus QUADPACK's noise."""
    from scipy import integrate

    from tyreroad.tread_model import greens as gr
    from tyreroad.tread_model.config import ModulusConfig
    from tyreroad.tread_model.modulus import modulus_from_config
    from tyreroad.tread_model.tread import Tread

    modulus = modulus_from_config(ModulusConfig())
    layer = Tread(0.01, 0.48, 1100.0, base, modulus)
    rule, _ = gr.wavenumber_rule_for(layer, gr.Numerics(51200.0, 256), A, 0.027)
    x, y = np.array([0.0, 10 * A]), np.array([0.0, 5 * A])
    quad = el.element_quadrature(x, y, A, rule)
    omega = 2 * np.pi * frequency
    e = complex(modulus(np.array([omega]))[0])
    fast = el.element_response(quad, layer.compliance, np.array([omega]), np.array([e]), 0.48)[0]
    e_star = e / (1 - 0.48**2)
    for j in range(2):

        def integrand(k, part, j=j):
            v = el.remainder_integrand(layer.compliance, np.array([k]), omega, e, 0.48)[0]
            kern = plain.angular_kernel(np.array([k]), x[j : j + 1], y[j : j + 1], A)
            return part(v * kern[0, 0]) / (2 * np.pi)

        parts = [
            integrate.quad(integrand, 0, rule.k_max, args=(p,), limit=4000, epsabs=1e-16)[0]
            for p in (np.real, np.imag)
        ]
        exact = quad.love[j] / e_star + parts[0] + 1j * parts[1]
        assert abs(fast[j] - exact) < 2e-9 * abs(fast[0])

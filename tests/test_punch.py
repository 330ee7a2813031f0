"""Flat punch on a layer (contact.punch): kernel, normalisation, limits, convergence, table.

Sources of the expected numbers:
- half-space: kappa = 1 (Boussinesq flat punch, k = 2 E* a; Barber, Elasticity, ch. on contact);
- small a/h: the Neumann series of the Fredholm equation (derivation in contact/punch.py):
  kappa = 1 + c lam + (c lam)^2 + O(lam^3), c = (2/pi) int_0^inf (1 - H(u)) du;
- thin layers: the sliding layer in uniaxial compression, k = pi a^2 E*/h; the compressible bonded
  layer in oedometric compression, k = pi a^2 E (1-nu)/((1+nu)(1-2nu) h); the incompressible
  bonded layer in squeeze flow under a frictionless punch, k = 3 pi G a^4 / (8 h^3)
  (e.g. Johnson, Contact Mechanics, CUP 1985, sec. 5.9; Hayes et al. 1972 for the setting).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

from tyreroad.contact.interface import punch
from tyreroad.tread_model.layer import static_compliance_ratio

CASES = [("bonded", 0.3), ("bonded", 0.48), ("sliding", 0.3), ("bonded", 0.5)]


def deficit(u, nu, base):
    return 1.0 - float(static_compliance_ratio(np.array([u]), nu, base)[0]) if u > 0 else 1.0


@pytest.mark.parametrize("base, nu", [("bonded", 0.48), ("sliding", 0.3), ("bonded", 0.5)])
def test_kernel_transform_matches_adaptive_quadrature(base, nu):
    """C(x) = int (1 - H) cos(xu) du: DCT + slope subtraction vs QUADPACK's Fourier integrator."""
    kernel = punch.KernelTransform(nu, base, 200.0)
    for x in (0.0, 0.7, 3.0, 20.0, 150.0):
        if x == 0.0:
            ref = scipy.integrate.quad(deficit, 0, 40, args=(nu, base), limit=400)[0]
        else:
            ref = scipy.integrate.quad(
                deficit, 0, 40, args=(nu, base), weight="cos", wvar=x, limit=800
            )[0]
        # 1e-9: spline interpolation of the DCT grid (spacing 0.02) and QUADPACK's own error
        assert kernel(np.array([x]))[0] == pytest.approx(ref, abs=1e-9)


class _ZeroKernel:
    x_max = np.inf

    def __call__(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))


def test_halfspace_normalisation():
    """H = 1 (no layer deficit): phi = 1 and kappa = 1 exactly, through the same assembly."""
    for lam in (0.01, 1.0, 50.0):
        assert punch.solve_kappa(lam, 0.3, "bonded", kernel=_ZeroKernel()) == pytest.approx(
            1.0, abs=1e-13
        )
    assert punch.kappa(7.0, 0.3, "halfspace") == 1.0
    e, nu, a = 25e6, 0.48, 1e-3
    # kappa = 1 exactly: the same product, rounding only (measured 0; was approx's default 1e-6)
    assert punch.stiffness(a, 1e-3, e, nu, "halfspace") == pytest.approx(
        2 * e / (1 - nu**2) * a, rel=1e-14
    )


@pytest.mark.parametrize("base, nu", CASES)
def test_small_a_over_h_series(base, nu):
    """kappa = 1 + c lam + (c lam)^2 + O(lam^3), c by adaptive quadrature of 1 - H (independent
    of the module's trapezoid)."""
    c = 2 / np.pi * scipy.integrate.quad(deficit, 0, 40, args=(nu, base), limit=400)[0]
    assert punch.small_lambda_slope(nu, base) == pytest.approx(c, rel=1e-7)
    for lam in (3e-3, 1e-2):
        for value in (punch.solve_kappa(lam, nu, base), punch.kappa(lam, nu, base)):
            second = (value - 1 - c * lam) / (c * lam) ** 2
            # the O(lam^3) remainder is ~ lam relative to the second-order term: 2 % at 1e-2
            assert second == pytest.approx(1.0, abs=2.5 * lam + 2e-3)


@pytest.mark.parametrize(
    "base, nu, lam",
    [
        ("bonded", 0.48, 10.0),
        ("bonded", 0.48, 100.0),
        ("bonded", 0.5, 100.0),
        ("sliding", 0.3, 100.0),
    ],
)
def test_refinement_converges(base, nu, lam):
    """Doubling the Nystrom panels changes kappa by < 1e-4 (the stated convergence); doubling the
    trapezoid resolution of C(x) changes it by < 1e-5 (the kernel error, ~1e-10, is amplified by
    the conditioning of the thin-layer equation, ~ kappa: measured 8e-7 for nu = 0.5, lam = 100)."""
    kernel = punch.KernelTransform(nu, base, 2 * lam)
    p = punch.panels_for(lam)
    coarse = punch.solve_kappa(lam, nu, base, panels=p, kernel=kernel)
    fine = punch.solve_kappa(lam, nu, base, panels=2 * p, kernel=kernel)
    assert coarse == pytest.approx(fine, rel=1e-4)
    fine_u = punch.KernelTransform(nu, base, 2 * lam, du=1e-3)
    assert punch.solve_kappa(lam, nu, base, panels=p, kernel=fine_u) == pytest.approx(
        coarse, rel=1e-5
    )


@pytest.mark.parametrize("base, nu", CASES)
def test_table_interpolation_matches_direct_solves(base, nu):
    """PCHIP in log-log between table points (16 per decade): < 2e-5 at midpoints."""
    edges = np.logspace(-3, 2, 81)
    mids = np.sqrt(edges[1:] * edges[:-1])[5::12]
    kernel = punch.KernelTransform(nu, base, 2 * punch.TABLE_MAX)
    direct = np.array([punch.solve_kappa(v, nu, base, kernel=kernel) for v in mids])
    np.testing.assert_allclose(punch.kappa(mids, nu, base), direct, rtol=2e-5)


@pytest.mark.parametrize("base, nu", [("bonded", 0.48), ("bonded", 0.3), ("sliding", 0.3)])
def test_extension_beyond_table_matches_direct_solves(base, nu):
    """Above TABLE_MAX kappa is the lubrication solution with edge corrections fitted to the
    table's end; here it is checked against independent Nystrom solves at a/h = 200 and 400
    (n = 1088 and 2160 nodes). The solves are converged to < 3e-6 (1.5x the panels changed them
    by 1.4e-6 at most); the extension measured 1.7e-5 (bonded 0.48), 2.6e-6 (bonded 0.3), 3e-7
    (sliding) off them: 1e-4 allowed. The bare lubrication solution is 0.09-1.4 % off, so the
    check would see a lost edge correction (asserted: it is > 8x the tolerance off)."""
    lams = np.array([200.0, 400.0])
    kernel = punch.KernelTransform(nu, base, 2 * lams.max())
    direct = np.array([punch.solve_kappa(v, nu, base, kernel=kernel) for v in lams])
    np.testing.assert_allclose(punch.kappa(lams, nu, base), direct, rtol=1e-4)
    bare = punch.lubrication_kappa(lams, nu, base)
    assert np.all(np.abs(bare / direct - 1) > 8e-4)


@pytest.mark.parametrize(
    "base, nu, tol100",
    [
        # kappa/limit - 1 ~ b/lam with b = 0.245 (bonded 0.3), 0.35 (sliding), 6 (nu = 0.5):
        # the edge correction of the thin-layer solution; tolerance at lam = 100 from that.
        ("bonded", 0.3, 0.004),
        ("sliding", 0.3, 0.005),
        ("sliding", 0.48, 0.005),
        ("bonded", 0.5, 0.07),
    ],
)
def test_thin_layer_limits(base, nu, tol100):
    lams = np.array([20.0, 50.0, 100.0])
    ratio = punch.kappa(lams, nu, base) / punch.thin_layer_limit(lams, nu, base)
    error = np.abs(ratio - 1)
    assert np.all(np.diff(error) < 0), ratio  # approaching 1 as a/h grows
    assert error[-1] < tol100
    # first-order convergence: (ratio - 1) * lam nearly constant (within 10 % from 50 to 100)
    slope = (ratio - 1) * lams
    assert slope[2] == pytest.approx(slope[1], rel=0.1)


def test_thin_limit_of_nearly_incompressible_bonded_layer():
    """nu = 0.48 (the paper's tread): cubic growth first, then the oedometric limit, reached from
    below (the lubrication solution's crossover near a/h ~ 8); 0.3 % at a/h = 1000. At 1000 kappa
    is the extension, built on the thin-layer solution: a consistency check only; the extension
    is checked against direct solves in test_extension_beyond_table_matches_direct_solves."""
    lams = np.array([20.0, 50.0, 100.0, 1000.0])
    ratio = punch.kappa(lams, 0.48) / punch.thin_layer_limit(lams, 0.48)
    assert np.all(np.diff(ratio) > 0) and np.all(ratio < 1)
    assert ratio[-1] == pytest.approx(1.0, abs=0.004)


@pytest.mark.parametrize("base, nu", CASES + [("sliding", 0.5), ("bonded", 0.0)])
def test_monotone_in_a_over_h(base, nu):
    lam = np.logspace(-5, 5, 2001)
    k = punch.kappa(lam, nu, base)
    assert np.all(np.diff(k) > 0)
    # kappa - 1 = c lam + ... = 0.7e-5..1.1e-5 at lam = 1e-5 (measured, all cases): 1e-4
    assert k[0] == pytest.approx(1.0, abs=1e-4)


def test_continuous_in_nu_near_incompressible():
    """kappa(nu) -> kappa(0.5) as nu -> 0.5 (H is continuous in nu, K = 3 - 4 nu -> 1)."""
    lam = np.array([0.5, 1.0, 3.0, 10.0])
    ref = punch.kappa(lam, 0.5)
    gaps = [np.max(np.abs(punch.kappa(lam, nu) / ref - 1)) for nu in (0.499, 0.4999, 0.49999)]
    assert np.all(np.diff(gaps) < 0)
    assert gaps[-1] < 2e-3  # the gap closes like (1 - 2 nu) lam^2: 1.3e-3 at lam = 10


def test_lubrication_kappa_limits():
    """Both thin-layer regimes of the lubrication formula (its derivation in the docstring)."""
    lam = np.array([1e-3, 1e5])
    nu = 0.45
    k = punch.lubrication_kappa(lam, nu)
    # small z: squeeze flow 3 pi G a^4 / (8 h^3), i.e. (3 pi/32)(1 - nu) lam^3 (3 pi/64 at 0.5);
    # large z: oedometric
    # the next terms: O(z^2) = 1e-6 relative at z = 1e-3 (measured 0: the formula's series branch),
    # rel 1e-5 (was 1e-4); the oedometric end is approached like 1/z: measured 3.8e-5 at z = 1e5,
    # rel 4e-4 (was 1e-3)
    # abs=0: k[0] ~ 1.6e-10, below approx's absolute floor 1e-12 times 1e5
    assert k[0] == pytest.approx(3 * np.pi / 32 * (1 - nu) * lam[0] ** 3, rel=1e-5, abs=0)
    assert k[1] == pytest.approx(float(punch.thin_layer_limit(lam[1], nu)), rel=4e-4)


def test_stiffness_is_two_estar_a_kappa():
    e, nu, a, h = 25e6, 0.48, 4e-4, 1e-4
    expected = 2 * e / (1 - nu**2) * a * punch.kappa(a / h, nu)
    assert punch.stiffness(a, h, e, nu) == pytest.approx(expected, rel=1e-14)
    assert punch.stiffness(0.0, h, e, nu) == 0.0
    radii = np.array([1e-5, 1e-4, 1e-3])
    assert np.all(np.diff(punch.stiffness(radii, h, e, nu)) > 0)


def test_bad_arguments():
    with pytest.raises(ValueError, match="base"):
        punch.kappa(1.0, 0.3, "glued")
    with pytest.raises(ValueError, match="poisson_ratio"):
        punch.kappa(1.0, 0.6)

"""Static element Green's functions built directly (tread_model.static) against the quadrature
path of the dynamic element code (tread_model.greens.static_greens) and closed forms."""

import numpy as np
import pytest
import scipy.integrate

from tyreroad.errors import ConfigError
from tyreroad.tread_model import static as st
from tyreroad.tread_model.config import ModulusConfig, TreadConfig
from tyreroad.tread_model.greens import static_greens
from tyreroad.tread_model.love import element_influence
from tyreroad.tread_model.tread import Tread

E, NU, H, A = 25e6, 0.48, 0.01, 1e-3


def _layer(base):
    modulus = ModulusConfig(model="constant", youngs_modulus=E)  # an elastic tread: static only
    return Tread.from_config(TreadConfig(thickness=H, poisson_ratio=NU, base=base, modulus=modulus))


@pytest.mark.parametrize("depth", [0.0, 2e-4, 3e-3])
def test_depth_potential_against_quadrature(depth):
    """The closed form of int dA'/sqrt(r^2 + c^2) over a square against adaptive 2-D quadrature
    (epsabs 1e-13 of an O(a) integral), inside, on the edge and far from the square."""
    for x, y in ((0.0, 0.0), (0.3 * A, 0.1 * A), (0.5 * A, 0.5 * A), (-4 * A, 2.5 * A)):
        closed = st.depth_potential(np.array(x), np.array(y), A / 2, A / 2, depth)

        def f(v, u, x=x, y=y):
            return 1.0 / np.sqrt((x - u) ** 2 + (y - v) ** 2 + depth**2)

        # the 1/r point of the c = 0 case sits inside: split the square there
        cuts_x = sorted({-A / 2, A / 2, min(max(x, -A / 2), A / 2)})
        cuts_y = sorted({-A / 2, A / 2, min(max(y, -A / 2), A / 2)})
        ref = sum(
            scipy.integrate.dblquad(f, u0, u1, v0, v1, epsabs=1e-15, epsrel=1e-12)[0]
            for u0, u1 in zip(cuts_x[:-1], cuts_x[1:], strict=True)
            for v0, v1 in zip(cuts_y[:-1], cuts_y[1:], strict=True)
        )
        assert abs(float(closed) - ref) < 1e-10 * A


def test_halfspace_is_love_exactly():
    """The corner-grid evaluation equals Love's rectangle offset by offset (rounding: the same
    corner function, differenced in another order)."""
    g = st.static_element_greens(A, 7, 5, E, NU, H, "halfspace")
    love = element_influence(A * np.arange(-6, 7), A * np.arange(-4, 5), A, E, NU)
    assert g.shape == (9, 13)
    assert np.max(np.abs(g - love)) < 1e-13 * love.max()


@pytest.mark.slow  # the quadrature path builds its wavenumber rule: ~3-15 s per base
@pytest.mark.parametrize("base", ["bonded", "sliding"])
def test_layer_equals_quadrature_path(base):
    """Two independent routes to g_static: the banded wavenumber sum with a closed-form split
    (this module) and the dynamic code's radial Gauss-Legendre quadrature with angular harmonics
    at omega = 0. Measured agreement 3e-11 of the self term; 1e-9 leaves a margin of 30 and still
    catches any error in the split, whose parts are each of the order of the self term."""
    n = 6
    ref = static_greens(_layer(base), A, n, n)
    new = st.static_element_greens(A, n, n, E, NU, H, base)
    assert np.max(np.abs(new - ref)) < 1e-9 * ref.max()


def test_layer_converged_in_the_period():
    """Doubling the period L of the wavenumber sum changes g by < 1e-10 of the self term (the
    images of the remainder are that small; measured 3e-11)."""
    n = 8
    length = st.layer_modes(A, n, n, H)[0]
    g1 = st.layer_static_greens(A, n, n, E, NU, H, "bonded")
    g2 = st.layer_static_greens(A, n, n, E, NU, H, "bonded", period=2 * length)
    assert np.max(np.abs(g2 - g1)) < 1e-10 * g1.max()


def test_layer_limits():
    """A layer much thicker than the window is the half-space (its deficit 1 - H ~ e^{-2kh} is
    nil over the offsets); a thin layer's self term is below the half-space's (the rigid base
    stiffens it) and its far field decays (within 5 h)."""
    n = 10
    hs = st.static_element_greens(A, n, n, E, NU, H, "halfspace")
    thick = st.static_element_greens(A, n, n, E, NU, 2.0, "bonded")
    # thick layer: deficit ~ a/h of the self term at h = 2 m, a = 1 mm
    assert np.max(np.abs(thick - hs)) < 2e-3 * hs.max()
    thin = st.static_element_greens(A, n, n, E, NU, 2e-3, "bonded")
    c = n - 1
    assert thin[c, c] < hs[c, c]
    assert abs(thin[c, c + 9]) < 0.02 * thin[c, c]


def test_periodic_symmetric_and_refuses_halfspace():
    """The periodic kernel is even modulo the cell (image sum; 1e-9 of the self term covers the
    closed part's truncated images, measured 6e-11); the half-space has none."""
    k = st.periodic_static_greens(A, 12, 10, E, NU, 3e-3, "bonded")
    assert k.shape == (10, 12)
    assert np.max(np.abs(k[1:, 1:] - k[:0:-1, :0:-1])) < 1e-9 * k[0, 0]
    with pytest.raises(ValueError, match="half-space"):
        st.periodic_static_greens(A, 12, 10, E, NU, 3e-3, "halfspace")


def test_refuses_a_layer_thin_against_the_window():
    with pytest.raises(ConfigError, match="wavenumbers"):
        st.static_element_greens(1e-3, 200, 200, E, NU, 1e-5, "bonded")


def test_elastic_tread_allowed():
    """Only the static modulus enters: any E works, no loss factor is needed."""
    g = st.static_element_greens(38e-6, 16, 16, 5e6, 0.499, 0.01, "bonded")
    assert np.all(np.isfinite(g)) and g[15, 15] > 0

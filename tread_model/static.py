"""Static element Green's functions built directly: closed form for the half-space, a banded
wavenumber sum for the layer. The fast path behind ``g_static`` at scan resolution.

The element Green's function (paper eq. 6) at zero frequency is the surface displacement at the
receiver's centre per unit force spread uniformly over the source element (a square of side a)::

    g(X) = 1/(4 pi^2) int U_z(|k|) P(k) e^{i k.X} d^2k,    P = sinc(kx a/2) sinc(ky a/2),

with the static layer compliance ``U_z = 2 H(kh) / (E* k)`` (:mod:`tread_model.layer`).

Half-space (``H = 1``): Love's uniformly loaded rectangle (:mod:`tread_model.love`), evaluated on
the (n+1) x (n+1) grid of element corners once and differenced (each corner is shared by four
elements), for one quadrant of offsets and mirrored: O(N) time and memory.

Layer. ``U_z`` is split into a part with a closed form and a remainder that decays exponentially
in k, so that a short, uniform wavenumber sum carries it::

    U_z = S + Q,    S(k) = 2/(E* k) [1 - (4/3) e^{-kc} + (1/3) e^{-2kc}]
                         = 2/(E* k) (1 - e^{-kc}) (1 - e^{-kc}/3).

``2 e^{-kc}/(E* k)`` is the transform of the potential ``1/(pi E* sqrt(r^2 + c^2))`` of a point
force seen from depth c, so S's element response is the closed form
``(I_0 - (4/3) I_c + (1/3) I_2c) / (pi E* a^2)`` with ``I_c`` the integral of
``1/sqrt(r^2 + c^2)`` over the source square (:func:`depth_potential`; ``I_0`` is Love's).
The weights 4/3 and -1/3 cancel the 1/k pole and the term linear in k of ``(1 - e^{-kc})/k``, so
``Q = U_z - S`` is finite at k = 0 and even in k to O(k^3): its element response decays like
``c^4 / r^5`` at large offsets, beyond the layer's own exponentially decaying response. At large
k, ``Q ~ (8/3) e^{-kc} / (E* k)`` (and the layer's deficit ``~ e^{-2kh}``). The remainder's
element response is therefore the trapezoid (Poisson) sum over a uniform wavenumber grid of
spacing ``2 pi / L`` up to ``K = 40 / min(c, 2h)`` (``e^{-40}`` below rounding), which equals the
image sum of the remainder with period L; L exceeds twice the window plus ``PERIOD_MARGIN``
layer thicknesses, so the images are below ~1e-12 of the self term (checked in the tests by
doubling L). By symmetry (even in kx and ky) the sum is a product of two cosine matrices,
``g_Q = C_y Q C_x^T / L^2``, on one quadrant of offsets. c = h/4 (:func:`split_depth`).

Cost: the k grid has ``M = K L / (2 pi) ~ 25 (2 W/h + PERIOD_MARGIN)`` points per axis for a
window W, independent of the element size; the products cost ``n M (n + M)`` flops and ``n M``
memory, below the O(N log N) of one FFT product of the solver for every window the tread
supports (W up to tens of h). Layers much thinner than the element are not this method's
domain (M grows like W/h): :func:`static_element_greens` refuses when M exceeds ``MAX_MODES``
and the quadrature path (:func:`tread_model.greens.static_greens`) serves those small grids.

Only the static modulus enters, so an elastic (lossless) tread is allowed here: no wave poles
are integrated.

References: Love (1929) doi:10.1098/rsta.1929.0009; Johnson, Contact Mechanics (CUP 1985)
sec. 3.2; Andersson & Kropp (2008) doi:10.1016/j.jsv.2008.04.013, eq. (6).
"""

from __future__ import annotations

import numpy as np

from tyreroad.errors import ConfigError
from tyreroad.tread_model.layer import (
    BASES,
    constrained_compliance,
    plane_strain_modulus,
    static_compliance_ratio,
)

# Layer thicknesses added to twice the window in the period L of the wavenumber sum: the
# layer's response has decayed below 1e-13 of the self term by then (tests double L).
PERIOD_MARGIN = 30.0
# e^{-DECAY} is the size of the neglected remainder at the wavenumber cut-off K.
DECAY = 40.0
# Largest number of wavenumbers per axis of the remainder's sum.
MAX_MODES = 8000
# Layer thicknesses within which the images of the closed part are summed for a periodic cell
# (its c^4/r^5 tail beyond leaves ~1e-10 of the self term; tests compare with tiled windows).
IMAGE_REACH = 40.0


def depth_corner(x: np.ndarray, y: np.ndarray, depth: float) -> np.ndarray:
    """Antiderivative F(x, y) [m] with d2F/dxdy = 1/sqrt(x^2 + y^2 + c^2), c = ``depth`` [m]:
    ``x asinh(y/sqrt(x^2+c^2)) + y asinh(x/sqrt(y^2+c^2)) - c atan(x y / (c R))``.

    At c = 0 this is Love's corner function (:func:`tread_model.love._corner`); the atan term is
    the solid angle of the rectangle seen from depth c. The form with asinh avoids the
    cancellation of ``ln(y + R)`` for y < 0 (the ``x ln sqrt(x^2 + c^2)`` parts it drops cancel in
    the four-corner difference).

    Parameters
    ----------
    x, y
        Corner coordinates relative to the field point [m].
    depth : float
        Depth c of the field point below the surface [m] (0: Love's corner).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if depth == 0.0:
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.nan_to_num(x * np.arcsinh(y / np.abs(x)), nan=0.0)
            ty = np.nan_to_num(y * np.arcsinh(x / np.abs(y)), nan=0.0)
        return tx + ty
    c2 = depth * depth
    r = np.sqrt(x * x + y * y + c2)
    return (
        x * np.arcsinh(y / np.sqrt(x * x + c2))
        + y * np.arcsinh(x / np.sqrt(y * y + c2))
        - depth * np.arctan(x * y / (depth * r))
    )


def depth_potential(
    x: np.ndarray, y: np.ndarray, half_x: float, half_y: float, depth: float
) -> np.ndarray:
    """Integral of ``1/sqrt(|X - x'|^2 + c^2)`` [m] over the rectangle |x'| <= half_x,
    |y'| <= half_y, seen from X = (x, y) [m]; c = ``depth`` [m] (c = 0: Love's integral).

    Parameters
    ----------
    x, y
        Field point relative to the rectangle's centre [m].
    half_x, half_y
        Half sides of the rectangle [m].
    depth : float
        Depth c [m].
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return (
        depth_corner(x + half_x, y + half_y, depth)
        - depth_corner(x - half_x, y + half_y, depth)
        - depth_corner(x + half_x, y - half_y, depth)
        + depth_corner(x - half_x, y - half_y, depth)
    )


def _quadrant_potential(element_size: float, nx: int, ny: int, depth: float) -> np.ndarray:
    """``depth_potential`` of a square element at the offsets (iy a, ix a), 0 <= ix < nx,
    0 <= iy < ny, from the (ny+1) x (nx+1) corner grid: each corner is evaluated once."""
    a = element_size
    cx = (np.arange(nx + 1) - 0.5) * a
    cy = (np.arange(ny + 1) - 0.5) * a
    corner = depth_corner(cx[None, :], cy[:, None], depth)
    return corner[1:, 1:] - corner[1:, :-1] - corner[:-1, 1:] + corner[:-1, :-1]


def mirror_quadrant(quadrant: np.ndarray) -> np.ndarray:
    """(ny, nx) values at offsets (iy, ix) >= 0 -> the (2ny-1, 2nx-1) centred offset grid
    (the kernel is even in both offsets).

    Parameters
    ----------
    quadrant : ndarray
        Values at offsets (iy, ix) >= 0, shape (ny, nx).
    """
    q = np.asarray(quadrant)
    rows = np.concatenate([q[:0:-1], q], axis=0)
    return np.concatenate([rows[:, :0:-1], rows], axis=1)


def halfspace_static_greens(
    element_size: float, nx: int, ny: int, youngs_modulus: float, poisson_ratio: float
) -> np.ndarray:
    """Static element Green's function of the half-space [m N-1] on the (2ny-1, 2nx-1) centred
    offset grid: Love's rectangle, g = I_0 / (pi E* a^2).

    Parameters
    ----------
    element_size : float
        Edge a of the square element [m].
    nx, ny
        Elements along x and y.
    youngs_modulus : float
        Young's modulus E [Pa].
    poisson_ratio : float
        Poisson ratio nu [1].
    """
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    quad = _quadrant_potential(element_size, nx, ny, 0.0)
    return mirror_quadrant(quad / (np.pi * e_star * element_size**2))


def split_depth(thickness: float) -> float:
    """Depth c [m] of the closed-form split (module doc): a quarter of the layer thickness.

    The images of the period-L sum leave an error ~ (c/L)^4 a/L of the self term (the c^4/r^5
    tail): c = h gives ~1e-8 at the default L, c = h/4 ~3e-11, for 4x the wavenumbers (still
    ~800 per axis at 20 x 20 mm).

    Parameters
    ----------
    thickness : float
        Layer thickness h [m].
    """
    return 0.25 * float(thickness)


def remainder_compliance(
    k: np.ndarray,
    thickness: float,
    youngs_modulus: float,
    poisson_ratio: float,
    base: str,
    depth: float,
) -> np.ndarray:
    """``Q(k) = U_z(k) - S(k)`` [m3 N-1] (module doc), finite at k = 0; k [rad m-1] >= 0.

    Parameters
    ----------
    k : ndarray
        Wavenumber magnitudes [rad m-1], >= 0.
    thickness : float
        Layer thickness h [m].
    youngs_modulus : float
        Static Young's modulus E [Pa].
    poisson_ratio : float
        Poisson ratio nu [1].
    base : str
        'bonded' or 'sliding'.
    depth : float
        Split depth c [m] (:func:`split_depth`).
    """
    k = np.asarray(k, dtype=float)
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    out = np.empty_like(k)
    zero = k == 0.0
    kp = np.where(zero, 1.0, k)
    em1 = -np.expm1(-kp * depth)  # 1 - e^{-kc}, accurate at small kc
    split = em1 * (1.0 - (1.0 - em1) / 3.0)  # (1 - e^{-kc})(1 - e^{-kc}/3)
    ratio = static_compliance_ratio(kp * thickness, poisson_ratio, base)
    out[:] = 2.0 * (ratio - split) / (e_star * kp)
    if np.any(zero):
        # U_z(0) = constrained compliance; S(0) = 2/E* (4c/3 - 2c/3) = 4c / (3 E*)
        u0 = constrained_compliance(thickness, youngs_modulus, poisson_ratio, base)
        out[zero] = u0 - 4.0 * depth / (3.0 * e_star)
    return out


def layer_modes(
    element_size: float, nx: int, ny: int, thickness: float
) -> tuple[float, float, int]:
    """(period L [m], wavenumber cut-off K [rad m-1], modes per axis M) of the remainder sum.

    Parameters
    ----------
    element_size : float
        Element edge [m].
    nx, ny
        Elements along x and y.
    thickness : float
        Layer thickness h [m].
    """
    window = max(nx, ny) * element_size
    depth = split_depth(thickness)
    period = 2.0 * window + PERIOD_MARGIN * thickness
    cutoff = DECAY / min(depth, 2.0 * thickness)
    modes = int(np.ceil(cutoff * period / (2.0 * np.pi))) + 1
    return period, cutoff, modes


def layer_static_greens(
    element_size: float,
    nx: int,
    ny: int,
    youngs_modulus: float,
    poisson_ratio: float,
    thickness: float,
    base: str = "bonded",
    period: float | None = None,
) -> np.ndarray:
    """Static element Green's function of a layer on a rigid base [m N-1] on the
    (2ny-1, 2nx-1) centred offset grid (module doc: closed form plus banded wavenumber sum).

    ``period`` [m] overrides L (the tests check convergence in L; a periodic cell of that
    period is :func:`periodic_static_greens`).

    Parameters
    ----------
    element_size : float
        Edge a of the square element [m].
    nx, ny
        Elements along x and y.
    youngs_modulus : float
        Static Young's modulus E [Pa].
    poisson_ratio : float
        Poisson ratio nu [1].
    thickness : float
        Layer thickness h [m].
    base : str
        'bonded' or 'sliding'.
    period : float, optional
        Period L of the wavenumber sum [m] (default :func:`layer_modes`).
    """
    if base not in BASES or base == "halfspace":
        raise ValueError(f"layer_static_greens needs base 'bonded' or 'sliding', not {base!r}")
    a = element_size
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    depth = split_depth(thickness)
    closed = _closed_part(a, nx, ny, e_star, depth)
    length = layer_modes(a, nx, ny, thickness)[0] if period is None else float(period)
    remainder = _remainder_sum(a, nx, ny, youngs_modulus, poisson_ratio, thickness, base, length)
    return mirror_quadrant(closed + remainder)


def _remainder_sum(
    a: float,
    nx: int,
    ny: int,
    youngs_modulus: float,
    poisson_ratio: float,
    thickness: float,
    base: str,
    period: float | tuple[float, float],
) -> np.ndarray:
    """(1/(Lx Ly)) sum over k = 2 pi (mx/Lx, my/Ly) of Q(|k|) P(k) cos(kx x) cos(ky y) on the
    quadrant of offsets (ny, nx): the image sum of the remainder with periods (Lx, Ly)."""
    lx, ly = (period, period) if np.isscalar(period) else period
    depth = split_depth(thickness)
    cutoff = DECAY / min(depth, 2.0 * thickness)

    def axis(length: float, count: int) -> tuple[np.ndarray, np.ndarray]:
        dk = 2.0 * np.pi / length
        modes = int(np.ceil(cutoff / dk)) + 1
        if modes > MAX_MODES:
            raise ConfigError(
                f"the static layer Green's function would need {modes} wavenumbers per axis "
                f"(layer {thickness:.3g} m thin against a period of {length:.3g} m)",
                "use the quadrature path (tyreroad green) for this grid, or a thicker layer",
            )
        k = dk * np.arange(modes)
        weight = np.full(modes, 2.0)
        weight[0] = 1.0  # the cosine form of the sum over m in Z counts m = 0 once
        load = np.sinc(k * a / (2.0 * np.pi))  # sinc(k a/2) (numpy: sin(pi x)/(pi x))
        return k, np.cos(np.outer(a * np.arange(count), k)) * (weight * load)[None, :]

    kx, cos_x = axis(lx, nx)
    ky, cos_y = axis(ly, ny)
    kk = np.hypot(ky[:, None], kx[None, :])
    q = remainder_compliance(kk, thickness, youngs_modulus, poisson_ratio, base, depth)
    return (cos_y @ q @ cos_x.T) / (lx * ly)


def _closed_part(a: float, nx: int, ny: int, e_star: float, depth: float) -> np.ndarray:
    """Element response of S (module doc) on the quadrant (ny, nx) [m N-1]."""
    return (
        _quadrant_potential(a, nx, ny, 0.0)
        - (4.0 / 3.0) * _quadrant_potential(a, nx, ny, depth)
        + (1.0 / 3.0) * _quadrant_potential(a, nx, ny, 2.0 * depth)
    ) / (np.pi * e_star * a * a)


def periodic_static_greens(
    element_size: float,
    nx: int,
    ny: int,
    youngs_modulus: float,
    poisson_ratio: float,
    thickness: float,
    base: str = "bonded",
) -> np.ndarray:
    """Periodic static element kernel [m N-1] of a cell of nx x ny elements on a layer:
    ``sum over images m of g(X + m L)``, shape (ny, nx), offset (iy, ix) at [iy, ix] (offsets
    taken modulo the cell). The remainder is summed on the cell's reciprocal lattice (exact
    image sum); the closed part over the images within ``IMAGE_REACH`` layer thicknesses
    (its tail ~ c^4 / r^5 beyond is below 1e-12 of the self term). The half-space has no
    periodic static kernel (the image sum of 1/r diverges): ValueError.

    Parameters
    ----------
    element_size : float
        Edge a of the square element [m].
    nx, ny
        Elements of the cell along x and y.
    youngs_modulus : float
        Static Young's modulus E [Pa].
    poisson_ratio : float
        Poisson ratio nu [1].
    thickness : float
        Layer thickness h [m].
    base : str
        'bonded' or 'sliding'.
    """
    if base not in ("bonded", "sliding"):
        raise ValueError(
            "a periodic cell needs a layer on a rigid base ('bonded' or 'sliding'): on the "
            "half-space the image sum of the 1/r response diverges"
        )
    a = element_size
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    depth = split_depth(thickness)
    lx, ly = nx * a, ny * a
    reach = IMAGE_REACH * thickness
    mx, my = int(np.ceil(reach / lx)), int(np.ceil(reach / ly))
    big = _closed_part(a, (mx + 1) * nx, (my + 1) * ny, e_star, depth)
    ix = np.abs(np.arange(nx)[None, :] + nx * np.arange(-mx, mx + 1)[:, None]).ravel()
    iy = np.abs(np.arange(ny)[None, :] + ny * np.arange(-my, my + 1)[:, None]).ravel()
    fold_x = np.zeros((ix.size, nx))
    fold_x[np.arange(ix.size), np.tile(np.arange(nx), 2 * mx + 1)] = 1.0
    fold_y = np.zeros((iy.size, ny))
    fold_y[np.arange(iy.size), np.tile(np.arange(ny), 2 * my + 1)] = 1.0
    closed = fold_y.T @ big[np.ix_(iy, ix)] @ fold_x
    remainder = _remainder_sum(a, nx, ny, youngs_modulus, poisson_ratio, thickness, base, (lx, ly))
    return closed + remainder


def static_element_greens(
    element_size: float,
    nx: int,
    ny: int,
    youngs_modulus: float,
    poisson_ratio: float,
    thickness: float,
    base: str = "bonded",
) -> np.ndarray:
    """Static element Green's function g_static [m N-1] of the tread on the (2ny-1, 2nx-1)
    centred offset grid of an nx x ny element grid: half-space or layer (module doc).

    Parameters
    ----------
    element_size : float  Edge a of the square element [m] (one scan sample is allowed).
    nx, ny : int  Elements along x and y.
    youngs_modulus : float  Static Young's modulus E [Pa].
    poisson_ratio : float  Poisson ratio nu [1].
    thickness : float  Layer thickness h [m] (ignored for the half-space).
    base : str  ``"bonded"``, ``"sliding"`` or ``"halfspace"``.
    """
    if base not in BASES:
        raise ValueError(f"base must be one of {BASES}, not {base!r}")
    if base == "halfspace":
        return halfspace_static_greens(element_size, nx, ny, youngs_modulus, poisson_ratio)
    return layer_static_greens(element_size, nx, ny, youngs_modulus, poisson_ratio, thickness, base)

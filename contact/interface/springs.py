"""Interfacial contact springs of a road window: springs.nc (paper sec. 2.1 and 2.6, eqs. 34-36).

Discretisation (paper sec. 2.1)
    The window ``[origin, origin + elements * element_size)`` is cut into square elements; a road
    sample belongs to the element that contains its centre (half-open boxes; the road's
    ``check_window`` gives the window's samples). When the element size is not a whole number of
    sample spacings, elements hold different numbers of samples (1 mm at 38 um: 26 or 27 per
    axis); each finite sample of an element then stands for an equal share ``dA = L^2 / n`` of the
    element's area, so that the full contact area is the element area ``L^2`` in every element.
    ``z_max`` (the matching point) is the highest sample of the element, ``z_min`` the lowest.

Interfacial law of one element (eqs. 34-36)
    ``A(zeta) = dA * #{samples with z >= z_max - zeta}`` (Heaviside with H(0) = 1: the top
    sample is in contact from ``zeta = 0`` on), ``r_eq = sqrt(A/pi)``,
    ``h(zeta) = z_max - zeta - z_min`` and ``k(zeta) = 2 E* r_eq kappa(r_eq/h, nu)`` for a rigid
    flat punch on a layer (:mod:`.punch`), ``F(zeta) = int_0^zeta k``. ``A`` is a step
    function; between steps ``r_eq`` is constant and ``F`` is integrated exactly through the
    universal integral ``int kappa(lam)/lam^2 dlam`` (:class:`PunchIntegral`), so no quadrature
    error depends on how close to saturation the law goes.

Saturation (the paper leaves it open; this is the choice made here)
    At ``zeta_sat = z_max - z_min`` the layer thickness vanishes and ``k -> inf`` (F diverges too:
    logarithmically for a compressible layer). The law is therefore tabulated on
    ``0 <= zeta <= zeta_end = saturation_fraction * zeta_sat`` (default 0.98), where ``k`` is
    already hundreds of times the half-space value; beyond ``zeta_end`` the spring continues
    linearly with its last stiffness, so ``F`` and ``k`` stay finite, continuous and monotone for
    every compression. springs.nc records ``saturation_compression = zeta_sat``;
    ``SpringLaws.saturation`` is ``zeta_end``, from which the solver flags an element as
    saturated. A flat
    element (``zeta_sat`` below ``FLAT_DEPTH`` = 1 nm, under any scan's height resolution) is given
    ``zeta_sat = FLAT_DEPTH``: its law is a very stiff spring, the bulk in direct contact.

Representations (the paper fits a polynomial; the monotone table is the choice made here)
    ``table`` (default): ``k`` piecewise linear between the law samples, ``F`` its exact integral
    (piecewise quadratic). ``F`` is C1 and convex, ``k`` continuous and non-decreasing, so Newton's
    method sees a consistent, monotone law. ``polynomial`` (the paper's): a least-squares
    polynomial (degree 10) of ``k`` on ``[0, zeta_fit]``, ``zeta_fit = polynomial_range *
    zeta_sat`` (default 0.5: a degree-10 polynomial cannot follow the ``1/h`` rise towards
    saturation), ``F`` its analytic integral, linear beyond ``zeta_fit``. It can oscillate
    (negative ``k``, non-monotone ``F``, mostly at small compressions), which springs.nc flags per
    element (``polynomial_monotone``, ``polynomial_error``).

springs.nc (docs/design.md, "Datasets")
    ``z_max``, ``z_min``, ``saturation_compression``, ``samples_per_element``, ``sample_area``
    (y, x); ``law_compression`` (0 .. zeta_end), ``law_force`` (the table's F), ``law_stiffness``,
    ``law_area``, ``law_force_exact`` (y, x, law_sample); ``table_error`` (max force deviation of
    the table from the exact F, relative to F at zeta_end); ``law_polynomial`` (y, x, degree),
    ``polynomial_end``, ``polynomial_error``, ``polynomial_monotone``. At first contact ``k`` jumps
    from 0 to the stiffness of one sample's punch, ``2 E* sqrt(dA/pi)``: the scan's resolution.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.interpolate
import xarray as xr

from tyreroad.contact.config import RoadConfig, SpringsConfig
from tyreroad.contact.interface import punch
from tyreroad.contact.interface.laws import fit_polynomial, polynomial_law, table_force
from tyreroad.errors import InputError
from tyreroad.ncio import global_attrs, sha256_file
from tyreroad.progress import ProgressCallback, silent
from tyreroad.schema import SPRINGS, read_dataset
from tyreroad.tread_model.config import GridConfig, TreadConfig
from tyreroad.tread_model.layer import plane_strain_modulus
from tyreroad.tread_model.tread import Tread

# Saturation depth given to a perfectly flat element [m] (see module doc).
FLAT_DEPTH = 1e-9
# Fewest samples an element may hold: 2 x 2 resolves at least a tilt.
MIN_SAMPLES = 4
# Largest fraction of drop-out samples one element may hold (before filling): beyond half, the
# element's z_max and A(zeta) would come mostly from the Laplace fill, not from the scan.
ELEMENT_MISSING_MAX = 0.5
# Elements per chunk of the vectorised law computation (~6 MB per array at 729 samples).
CHUNK = 1024
# Uniform samples of k on [0, zeta_fit] for the least-squares polynomial.
FIT_SAMPLES = 201

REQUIRED = SPRINGS.required_variables  # the schema: tyreroad.schema.SPRINGS


# --- discretisation ----------
@dataclass(frozen=True)
class ElementSamples:
    """The fine road samples of every element, flat index ``e = iy * nx + ix``.

    heights : (n_el, n_max)  Each element's sample heights [m], sorted descending, NaN-padded.
    counts : (n_el,)  Number of finite samples per element.
    x, y : element centres [m].
    """

    heights: np.ndarray
    counts: np.ndarray
    x: np.ndarray
    y: np.ndarray
    element_size: float

    @property
    def z_max(self) -> np.ndarray:
        """Matching point of each element: its highest sample [m]."""
        return self.heights[:, 0]

    @property
    def z_min(self) -> np.ndarray:
        """Lowest sample of each element [m]."""
        return self.heights[np.arange(self.counts.size), self.counts - 1]

    @property
    def sample_area(self) -> np.ndarray:
        """Area each sample stands for, ``L^2 / n`` [m2]."""
        return self.element_size**2 / self.counts


def _groups(
    coord: np.ndarray, lo: float, size: float, n: int, spacing: float
) -> tuple[np.ndarray, np.ndarray]:
    """Start/end indices into ``coord`` of the samples of each of ``n`` elements along one axis.

    A sample belongs to element ``floor((c - lo)/size)`` (its centre's element); a centre lying
    on an edge up to 1e-6 of the sample ``spacing`` goes to the element on the right, the same
    tolerance as the road's window slices (``tyreroad.contact.road.windows.window_slices``).
    """
    index = np.floor((coord - lo + 1e-6 * spacing) / size).astype(int)
    starts = np.searchsorted(index, np.arange(n), side="left")
    ends = np.searchsorted(index, np.arange(n), side="right")
    return starts, ends


def discretise(
    road: xr.DataArray,
    origin: Sequence[float],
    element_size: float,
    elements: Sequence[int],
    max_missing_fraction: float | None = None,
) -> ElementSamples:
    """Cut the contact window of ``road`` into elements (paper sec. 2.1; rule in module doc).

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m], coords ``x``, ``y`` [m] at sample centres, attrs ``resolution_x``,
        ``resolution_y`` [m] (``tyreroad.contact.road.windows.load_road``).
    origin : (x0, y0)
        Lower-left corner of the window [m].
    element_size : float
        Edge of a square element [m].
    elements : (nx, ny)
        Number of elements along x and y.
    max_missing_fraction : float, optional
        Largest fraction of drop-outs in the window (default: the road's attribute).

    Raises InputError for an element or window larger than the scan, a window outside the scan,
    a scan coarser than the element, too many drop-outs in the window, or an element of which
    more than ``ELEMENT_MISSING_MAX`` (half) of the samples were drop-outs: the road's
    ``missing`` coordinate records them before filling, so a filled-in hole is caught too.
    """
    from tyreroad.contact.road.windows import check_window

    nx, ny = int(elements[0]), int(elements[1])
    road = _ascending(road)
    for axis, count in (("x", nx), ("y", ny)):
        c = road[axis].values
        d = _spacing(road, axis)
        span = c[-1] - c[0] + d
        if element_size > span:
            raise InputError(
                f"an element of {element_size:.4g} m is larger than the road scan along {axis} "
                f"({span:.4g} m)",
                "use smaller elements ([grid] element_size) or a larger scan",
            )
        if count * element_size > span * (1 + 1e-9):
            raise InputError(
                f"the contact window ({count} elements of {element_size:.4g} m = "
                f"{count * element_size:.4g} m along {axis}) is larger than the road scan "
                f"({span:.4g} m)",
                "use fewer or smaller elements ([grid]) or a larger scan",
            )
    extent = (nx * element_size, ny * element_size)
    sy, sx = check_window(road, origin, extent, element_size, max_missing_fraction)
    z = np.asarray(road.values[sy, sx], dtype=float)
    xs = road["x"].values[sx]
    ys = road["y"].values[sy]
    cx0, cx1 = _groups(xs, origin[0], element_size, nx, _spacing(road, "x"))
    cy0, cy1 = _groups(ys, origin[1], element_size, ny, _spacing(road, "y"))
    wx, wy = cx1 - cx0, cy1 - cy0
    per_element = np.outer(wy, wx)
    if per_element.min() < MIN_SAMPLES:
        raise InputError(
            f"the road scan is coarser than the element: some elements of {element_size:.4g} m "
            f"hold only {per_element.min()} samples (at least {MIN_SAMPLES} are needed)",
            "use a finer scan or larger elements ([grid] element_size)",
        )
    # gather every element's block of samples, padded to the largest block
    mx, my = int(wx.max()), int(wy.max())
    col = cx0[:, None] + np.arange(mx)[None, :]
    row = cy0[:, None] + np.arange(my)[None, :]
    col_ok = col < cx1[:, None]
    row_ok = row < cy1[:, None]
    block = z[
        np.minimum(row, z.shape[0] - 1)[:, None, :, None],
        np.minimum(col, z.shape[1] - 1)[None, :, None, :],
    ]
    ok = row_ok[:, None, :, None] & col_ok[None, :, None, :]
    block = np.where(ok, block, np.nan).reshape(ny * nx, my * mx)
    x = origin[0] + (np.arange(nx) + 0.5) * element_size
    y = origin[1] + (np.arange(ny) + 0.5) * element_size
    # drop-outs per element, from the scan's record of them (``missing``, kept by the road's
    # cleaning) or from unfilled NaN: a filled-in element is interpolated, not measured
    lost = ~np.isfinite(z)
    if "missing" in road.coords:
        lost |= np.asarray(road["missing"].values[sy, sx], dtype=bool)
    lost_block = lost[
        np.minimum(row, z.shape[0] - 1)[:, None, :, None],
        np.minimum(col, z.shape[1] - 1)[None, :, None, :],
    ]
    lost_count = (
        np.count_nonzero((lost_block & ok).reshape(ny * nx, my * mx), axis=1) / per_element.ravel()
    )
    if lost_count.max() > ELEMENT_MISSING_MAX:
        e = int(np.argmax(lost_count))
        iy, ix = divmod(e, nx)
        raise InputError(
            f"contact element (iy={iy}, ix={ix}) at x = {x[ix]:.6g} m, y = {y[iy]:.6g} m: "
            f"{lost_count[e]:.0%} of its road samples are drop-outs (more than "
            f"{ELEMENT_MISSING_MAX:.0%}); its heights would be invented by the fill, not measured",
            "move the window ([road] origin) off the hole in the scan, or repair the scan",
        )
    heights = -np.sort(-block, axis=1)  # descending; NaN (padding, drop-outs) last
    counts = np.count_nonzero(np.isfinite(heights), axis=1)
    return ElementSamples(heights, counts, x, y, float(element_size))


def element_blocks(
    road: xr.DataArray, origin: Sequence[float], element_size: float, elements: Sequence[int]
) -> np.ndarray:
    """Each element's road samples in place: (n_el, my, mx) [m], NaN-padded, flat element index
    ``e = iy * nx + ix`` (the same elements as :func:`contact.interface.springs.discretise`).

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m].
    origin : Sequence[float]
        Window corner (x0, y0) [m].
    element_size : float
        Element edge [m].
    elements : Sequence[int]
        (nx, ny).
    """
    from tyreroad.contact.road.windows import check_window

    nx, ny = int(elements[0]), int(elements[1])
    sy, sx = check_window(road, origin, (nx * element_size, ny * element_size))
    z = np.asarray(road.values[sy, sx], float)
    cx0, cx1 = _groups(road["x"].values[sx], origin[0], element_size, nx, _spacing(road, "x"))
    cy0, cy1 = _groups(road["y"].values[sy], origin[1], element_size, ny, _spacing(road, "y"))
    mx, my = int((cx1 - cx0).max()), int((cy1 - cy0).max())
    out = np.full((ny * nx, my, mx), np.nan)
    for iy in range(ny):
        for ix in range(nx):
            block = z[cy0[iy] : cy1[iy], cx0[ix] : cx1[ix]]
            out[iy * nx + ix, : block.shape[0], : block.shape[1]] = block
    return out


def calibrated_element_laws(road, road_cfg, grid, tread, youngs_modulus: float, springs_cfg):
    """The calibrated laws of a springs window as :class:`contact.interface.springs.ElementLaws`
    (``[springs] law = "calibrated"``; the table representation only).

    Parameters
    ----------
    road
        ``height(y, x)`` [m].
    road_cfg
        ``[road]``.
    grid
        ``[grid]``.
    tread
        ``[tread]``.
    youngs_modulus : float
        Young's modulus of the springs [Pa].
    springs_cfg
        ``[springs]``.
    """
    from tyreroad.contact.interface.calibration import calibrated_laws
    from tyreroad.errors import ConfigError
    from tyreroad.threads import pinned

    if springs_cfg.representation != "table":
        raise ConfigError(
            "[springs] law = 'calibrated' is tabulated; the polynomial representation fits the "
            "punch law only",
            "set [springs] representation = 'table' (or law = 'punch')",
        )
    blocks = element_blocks(road, road_cfg.origin, grid.element_size, grid.elements)
    with pinned():
        laws = calibrated_laws(
            blocks,
            grid.element_size,
            youngs_modulus,
            tread.poisson_ratio,
            tread.thickness,
            tread.base,
            springs_cfg.law_samples,
        )
    return ElementLaws(laws["compression"], laws["area"], laws["stiffness"], laws["force"])


def _ascending(road: xr.DataArray) -> xr.DataArray:
    for axis in ("x", "y"):
        c = road[axis].values
        if c.size > 1 and c[1] < c[0]:
            road = road.isel({axis: slice(None, None, -1)})
    return road


def _spacing(road: xr.DataArray, axis: str) -> float:
    key = f"resolution_{axis}"
    if key in road.attrs:
        return float(road.attrs[key])
    c = road[axis].values
    if c.size < 2:
        raise InputError(
            f"the road has a single sample along {axis} and no {key} attribute",
            "give an areal road (extrude a profile: "
            "tyreroad.contact.road.cleaning.extrude_profile)",
        )
    return float(np.median(np.diff(c)))


# --- the punch integral ----------
class PunchIntegral:
    """``R(lam) = int_0^lam (kappa(mu) - 1 - c mu) / mu^2 dmu`` for one (nu, base), splined.

    With it the force of a punch of fixed radius ``r`` while the layer thins from ``h0`` to ``h1``
    is exact: ``int k dzeta = 2 E* [r (h0 - h1) + c r^2 ln(h0/h1) + r^2 (R(r/h1) - R(r/h0))]``
    (``k = 2 E* r kappa(r/h)``, ``dzeta = -dh``, ``h = r/lam``). ``kappa = 1 + c lam`` below
    ``punch.TABLE_MIN``, so ``R = 0`` there.
    """

    LAM_MAX = 1e9

    def __init__(self, poisson_ratio: float, base: str):
        self.poisson_ratio = poisson_ratio
        self.base = base
        self.slope = punch.small_lambda_slope(poisson_ratio, base)
        # 400 points per decade: trapezoid in log(mu) of a smooth integrand, error < 1e-6
        lo = np.log(punch.TABLE_MIN)
        t = np.linspace(lo, np.log(self.LAM_MAX), int((np.log10(self.LAM_MAX) + 3) * 400) + 1)
        mu = np.exp(t)
        g = (punch.kappa(mu, poisson_ratio, base) - 1.0 - self.slope * mu) / mu  # dmu = mu dt
        r = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(t))))
        self._spline = scipy.interpolate.CubicSpline(t, r)

    def R(self, lam: np.ndarray) -> np.ndarray:
        """Remainder ``R(lam)`` of the universal integral, tabulated; 0 below ``punch.TABLE_MIN``.

        Parameters
        ----------
        lam : ndarray
            ``a / h`` [1].

        Returns
        -------
        ndarray
            R [1].
        """
        t = np.log(np.clip(lam, punch.TABLE_MIN, self.LAM_MAX))
        return self._spline(t)

    def force(self, radius: np.ndarray, h0: np.ndarray, h1: np.ndarray, e_star: float):
        """``int k dzeta`` as the layer under a punch of fixed radius thins from h0 to h1.

        Parameters
        ----------
        radius : ndarray
            Punch radius ``r_eq`` [m].
        h0, h1 : ndarray
            Layer thickness at the start and the end of the interval [m], ``h1 <= h0``.
        e_star : float
            Plane-strain modulus E* [Pa].

        Returns
        -------
        ndarray
            The force increment [N].
        """
        r2 = radius * radius
        with np.errstate(divide="ignore", invalid="ignore"):
            log_term = np.where(r2 > 0, self.slope * r2 * np.log(h0 / h1), 0.0)
            rr = np.where(r2 > 0, r2 * (self.R(radius / h1) - self.R(radius / h0)), 0.0)
        return 2.0 * e_star * (radius * (h0 - h1) + log_term + rr)


@functools.lru_cache(maxsize=8)
def punch_integral(poisson_ratio: float, base: str) -> PunchIntegral:
    """The :class:`PunchIntegral` of one layer (cached per ``(nu, base)``).

    Parameters
    ----------
    poisson_ratio : float
        nu [-] of the layer.
    base : {"bonded", "sliding", "halfspace"}
        The layer/base interface (``halfspace``: no layer).

    Returns
    -------
    PunchIntegral
        Its table.
    """
    return PunchIntegral(float(poisson_ratio), base)


# --- the interfacial law ----------
def contact_area(depths: np.ndarray, zeta: np.ndarray, sample_area: float | np.ndarray):
    """Estimated real contact area ``A(zeta)`` (eq. 34) [m2] of one or many elements.

    Parameters
    ----------
    depths : (..., N)
        ``z_max - z_i`` of the element's samples [m], any order, NaN for padding.
    zeta : (..., M)
        Compressions [m].
    sample_area : float or (...,)
        Area per sample ``dA`` [m2].
    """
    depths = np.asarray(depths, dtype=float)
    zeta = np.asarray(zeta, dtype=float)
    inside = depths[..., :, None] <= zeta[..., None, :]  # NaN compares False
    return np.asarray(sample_area)[..., None] * np.count_nonzero(inside, axis=-2)


def compression_grid(samples: int) -> np.ndarray:
    """Normalised law compressions ``s_j = zeta_j / zeta_end`` in [0, 1].

    The smoothstep ``3u^2 - 2u^3`` of uniform ``u``: dense at the first contact (where A(zeta)
    starts) and at the end (where ``k ~ 1/h`` rises steeply).

    Parameters
    ----------
    samples : int
        Number of law samples.

    Returns
    -------
    ndarray
        ``s`` [-], increasing from 0 to 1.
    """
    u = np.linspace(0.0, 1.0, samples)
    return u * u * (3.0 - 2.0 * u)


@dataclass(frozen=True)
class ElementLaws:
    """Exact interfacial laws of all elements at given compressions (arrays (n_el, M))."""

    compression: np.ndarray
    area: np.ndarray
    stiffness: np.ndarray
    force: np.ndarray


def _flat_counts(depths: np.ndarray, zeta: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Per row, ``#{depths <= zeta}``: one searchsorted over rows offset by 2 (depths sorted
    ascending and NaN-padded per row, normalised by ``scale`` into [0, 1])."""
    n_el, n = depths.shape
    rows = np.arange(n_el)[:, None]
    keys = (np.nan_to_num(depths / scale[:, None], nan=1.5) + 2.0 * rows).ravel()
    query = (zeta / scale[:, None] + 2.0 * rows).ravel()
    pos = np.searchsorted(keys, query, side="right").reshape(zeta.shape)
    return pos - n * rows


def element_laws(
    samples: ElementSamples,
    zeta: np.ndarray,
    youngs_modulus: float,
    poisson_ratio: float,
    base: str,
) -> ElementLaws:
    """A, k and F (eqs. 34-36) of every element at the given compressions.

    Exact for the sampled surface: F is summed interval by interval between the steps of A.
    Elements are processed in chunks of ``CHUNK`` to bound memory at footprint scale.

    Parameters
    ----------
    samples : ElementSamples
        The road samples of each element (:func:`discretise`).
    zeta : ndarray
        Compressions ``(n_el, M)`` [m] in ``[0, zeta_sat)`` (``zeta_sat`` with the
        ``FLAT_DEPTH`` floor).
    youngs_modulus : float
        E of the tread [Pa].
    poisson_ratio : float
        nu [-].
    base : {"bonded", "sliding", "halfspace"}
        The tread's base.

    Returns
    -------
    ElementLaws
        ``compression`` [m], ``area`` [m2], ``stiffness`` [N m-1], ``force`` [N], each
        ``(n_el, M)``.
    """
    n_el = samples.counts.size
    if n_el > CHUNK:
        parts = [
            _element_laws(
                _rows(samples, slice(i, i + CHUNK)),
                zeta[i : i + CHUNK],
                youngs_modulus,
                poisson_ratio,
                base,
            )
            for i in range(0, n_el, CHUNK)
        ]
        return ElementLaws(
            *(np.concatenate(v) for v in zip(*(dataclasses.astuple(p) for p in parts), strict=True))
        )
    return _element_laws(samples, zeta, youngs_modulus, poisson_ratio, base)


def _rows(samples: ElementSamples, rows: slice) -> ElementSamples:
    return dataclasses.replace(samples, heights=samples.heights[rows], counts=samples.counts[rows])


def _element_laws(
    samples: ElementSamples,
    zeta: np.ndarray,
    youngs_modulus: float,
    poisson_ratio: float,
    base: str,
) -> ElementLaws:
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    depths = samples.z_max[:, None] - samples.heights  # ascending, NaN-padded
    zsat = _saturation(samples)
    d_a = samples.sample_area
    radius_of = np.sqrt(d_a[:, None] * np.arange(1, depths.shape[1] + 1)[None, :] / np.pi)
    integral = punch_integral(poisson_ratio, base)
    # F at every step of A, up to the largest compression asked for
    top = zeta.max(axis=1, keepdims=True)
    lo = np.minimum(np.nan_to_num(depths[:, :-1], nan=np.inf), top)
    hi = np.minimum(np.nan_to_num(depths[:, 1:], nan=np.inf), top)
    steps = integral.force(radius_of[:, :-1], zsat[:, None] - lo, zsat[:, None] - hi, e_star)
    f_step = np.concatenate([np.zeros((depths.shape[0], 1)), np.cumsum(steps, axis=1)], axis=1)
    # at each compression: the step it lies on, then the partial interval
    count = _flat_counts(depths, zeta, zsat)  # >= 1: depth 0 (the top sample) <= zeta
    i = count - 1
    radius = np.take_along_axis(radius_of, i, axis=1)
    start = np.take_along_axis(depths, i, axis=1)
    force = np.take_along_axis(f_step, i, axis=1) + integral.force(
        radius, zsat[:, None] - start, zsat[:, None] - zeta, e_star
    )
    h = zsat[:, None] - zeta
    stiffness = np.asarray(punch.stiffness(radius, h, youngs_modulus, poisson_ratio, base))
    area = d_a[:, None] * count
    return ElementLaws(zeta, area, stiffness, force)


def _saturation(samples: ElementSamples) -> np.ndarray:
    return np.maximum(samples.z_max - samples.z_min, FLAT_DEPTH)


# --- springs.nc ----------
def springs_modulus(tread: Tread, springs_cfg: SpringsConfig) -> float:
    """Young's modulus of the springs: |E| of the tread at ``modulus_frequency``.

    At 0 Hz the static modulus, so that springs and Green's functions describe one tread.

    Parameters
    ----------
    tread : Tread
        The tread.
    springs_cfg : SpringsConfig
        The ``[springs]`` section (``modulus_frequency`` [Hz]).

    Returns
    -------
    float
        E [Pa].
    """
    if springs_cfg.modulus_frequency == 0.0:
        return tread.static_modulus
    omega = 2.0 * np.pi * springs_cfg.modulus_frequency
    return float(np.abs(tread.youngs_modulus(np.array([omega]))[0]))


def compute_springs(
    road: xr.DataArray,
    road_cfg: RoadConfig,
    grid: GridConfig,
    tread: TreadConfig,
    springs_cfg: SpringsConfig,
    progress: ProgressCallback | None = None,
    *,
    base_dir: Path | None = None,
) -> xr.Dataset:
    """springs.nc of the window ``[road] origin`` / ``[grid]`` on ``road``.

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m] (``tyreroad.contact.road.windows.load_road``).
    road_cfg, grid, tread, springs_cfg
        The ``[road]``, ``[grid]``, ``[tread]`` and ``[springs]`` sections.
    progress : callable, optional
        ``progress(done, total, message)``.
    base_dir : Path, optional
        Folder that relative path keys of ``tread`` (``[tread.modulus] table_file``) are taken
        from (:meth:`tyreroad.config.Section.resolve_paths`); a config read by ``load_config``
        is resolved already. The table's sha256 is recorded in ``input_sha256``.
    """
    progress = progress or silent
    total = 4
    progress(0, total, "springs")
    samples = discretise(
        road, road_cfg.origin, grid.element_size, grid.elements, road_cfg.max_missing_fraction
    )
    progress(1, total, "springs")
    if base_dir is not None:
        tread = tread.resolve_paths(base_dir)
    layer = Tread.from_config(tread)
    nu, base = layer.poisson_ratio, layer.base
    youngs = springs_modulus(layer, springs_cfg)
    zsat = _saturation(samples)
    end = springs_cfg.saturation_fraction * zsat
    s = compression_grid(springs_cfg.law_samples)
    law = element_laws(samples, end[:, None] * s[None, :], youngs, nu, base)
    if springs_cfg.law == "calibrated":  # the laws of full-resolution isolated-element solves
        law = calibrated_element_laws(road, road_cfg, grid, tread, youngs, springs_cfg)
        end = law.compression[:, -1]
    progress(2, total, "springs")
    force = table_force(law.compression, law.stiffness)
    scale = np.maximum(law.force[:, -1], np.finfo(float).tiny)
    table_error = np.max(np.abs(force - law.force), axis=1) / scale
    # the paper's polynomial: fitted to uniform samples of the exact k on [0, zeta_fit]
    fit_end = min(springs_cfg.polynomial_range, springs_cfg.saturation_fraction) * zsat
    s_fit = np.linspace(0.0, 1.0, FIT_SAMPLES)
    fit = element_laws(samples, fit_end[:, None] * s_fit[None, :], youngs, nu, base)
    coef = fit_polynomial(fit.compression, fit.stiffness, springs_cfg.polynomial_degree)
    f_poly, k_poly = polynomial_law(coef, s_fit[None, :], fit_end[:, None])
    poly_error = np.max(np.abs(f_poly - fit.force), axis=1) / np.maximum(
        fit.force[:, -1], np.finfo(float).tiny
    )
    monotone = np.all(k_poly >= 0.0, axis=1) & np.all(np.diff(k_poly, axis=1) >= 0.0, axis=1)
    progress(3, total, "springs")

    nx, ny = grid.elements
    shape = (ny, nx)

    def grid2(a: np.ndarray) -> np.ndarray:
        return a.reshape(shape + a.shape[1:])

    variables = {
        "z_max": grid2(samples.z_max),
        "z_min": grid2(samples.z_min),
        "saturation_compression": grid2(samples.z_max - samples.z_min),
        "samples_per_element": grid2(samples.counts).astype(np.int32),
        "sample_area": grid2(samples.sample_area),
        "law_compression": grid2(law.compression),
        "law_force": grid2(force),
        "law_stiffness": grid2(law.stiffness),
        "law_area": grid2(law.area),
        "law_force_exact": grid2(law.force),
        "table_error": grid2(table_error),
        "law_polynomial": grid2(coef),
        "polynomial_end": grid2(fit_end),
        "polynomial_error": grid2(poly_error),
        "polynomial_monotone": grid2(monotone).astype(np.int8),
    }
    data = {name: SPRINGS.variable(name, values) for name, values in variables.items()}
    coords = {
        "x": SPRINGS.variable("x", samples.x),
        "y": SPRINGS.variable("y", samples.y),
        "degree": SPRINGS.variable("degree", np.arange(coef.shape[1])),
    }
    ds = xr.Dataset(data, coords=coords)
    config_toml = "\n".join(sec.to_toml() for sec in (tread, grid, road_cfg, springs_cfg))
    inputs = {"road": str(road.attrs.get("sha256", "unknown"))}
    if layer.table_file is not None:  # the same key as greens.nc: both read one master curve
        inputs["modulus_table"] = sha256_file(layer.table_file)
    ds.attrs.update(
        global_attrs(
            "springs",
            config_toml,
            inputs=inputs,
            references=[
                "Hayes W.C., Keer L.M., Herrmann G., Mockros L.F. (1972) A mathematical analysis "
                "for indentation tests of articular cartilage. J. Biomech. 5, 541-551. "
                "doi:10.1016/0021-9290(72)90010-3",
            ],
        )
    )
    ds.attrs.update(
        {
            "element_size": float(grid.element_size),
            "thickness": float(tread.thickness),
            "poisson_ratio": float(nu),
            "base": base,
            "youngs_modulus": youngs,
            "modulus_frequency": float(springs_cfg.modulus_frequency),
            "representation": springs_cfg.representation,
            "law": springs_cfg.law,
            "saturation_fraction": float(springs_cfg.saturation_fraction),
            "nx": int(nx),
            "ny": int(ny),
            "origin_x": float(road_cfg.origin[0]),
            "origin_y": float(road_cfg.origin[1]),
        }
    )
    progress(4, total, "springs")
    return ds


def read_springs(path: str | Path) -> xr.Dataset:
    """Read and validate a springs.nc against :data:`tyreroad.schema.SPRINGS`.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    xr.Dataset
        The loaded dataset.

    Raises
    ------
    DatasetError
        Another kind of file, or a required variable, dim, unit or attribute missing or wrong;
        or laws that are not finite and monotone (:mod:`tyreroad.integrity`).
    """
    from tyreroad.integrity import require

    return require(read_dataset(path, SPRINGS), "springs", path)

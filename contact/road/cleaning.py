"""Cleaning a road: drop-out fill, spike removal, detrending, profile extrusion.

Cleaning (:func:`clean_road`, used by :func:`load_road`)
    optional spike removal (:func:`despike`), drop-out interpolation (:func:`fill_missing`, a
    Laplace fill), detrending none/mean/plane/line (:func:`detrend`). Which samples were missing is
    kept in the boolean coordinate ``missing(y, x)`` (and its count in the attr
    ``missing_samples``) so that :func:`check_window` can enforce
    ``[road] max_missing_fraction`` on the contact window.

Profiles as roads
    A profile becomes an areal road by extrusion across the width ``[road] profile_width``: every
    row is the same profile. This is an approximation: it has no transverse roughness, so each
    element's fine samples are ridges running across the tread (a line contact per asperity) and
    the contact area grows differently with compression than on a real, isotropic texture.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from tyreroad.contact.config import RoadConfig
from tyreroad.contact.road.readers import road_dataarray
from tyreroad.errors import ConfigError, InputError
from tyreroad.ncio import var_attrs


# ------------------------------------------------------------------------------------------------
# Cleaning: small pure functions on z[iy, ix]
# ------------------------------------------------------------------------------------------------
def fill_missing(z: np.ndarray) -> np.ndarray:
    """Fill NaN samples by Laplace interpolation (a harmonic fill).

    The missing samples solve the discrete Laplace equation with the known samples as boundary
    values and zero-gradient conditions at the scan's edges: a smooth membrane spanned over each
    hole (in a profile, linear interpolation and constant extension at the ends). Solved exactly
    as one sparse linear system over the missing samples.

    Parameters
    ----------
    z : ndarray
        Heights ``z[iy, ix]`` [m] (or a profile of one row), NaN where missing.

    Returns
    -------
    ndarray
        The heights with every NaN replaced; a copy.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    z = np.array(z, dtype=float)
    miss = ~np.isfinite(z)
    if not miss.any():
        return z
    if miss.all():
        raise InputError(
            "every sample is missing (NaN): nothing to interpolate from", "check the road file"
        )
    ny, nx = z.shape
    number = -np.ones(z.shape, dtype=np.int64)
    iy, ix = np.nonzero(miss)
    number[iy, ix] = np.arange(iy.size)
    rows, cols, vals = [], [], []
    rhs = np.zeros(iy.size)
    diag = np.zeros(iy.size)
    me = number[iy, ix]
    for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        jy, jx = iy + dy, ix + dx
        inside = (jy >= 0) & (jy < ny) & (jx >= 0) & (jx < nx)
        jy_c, jx_c = np.clip(jy, 0, ny - 1), np.clip(jx, 0, nx - 1)
        diag += inside
        unknown = inside & miss[jy_c, jx_c]
        rows.append(me[unknown])
        cols.append(number[jy_c[unknown], jx_c[unknown]])
        vals.append(-np.ones(unknown.sum()))
        known = inside & ~miss[jy_c, jx_c]
        rhs[known] += z[jy_c[known], jx_c[known]]
    rows.append(me)
    cols.append(me)
    vals.append(diag)
    a = coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(iy.size, iy.size),
    ).tocsc()
    # A hole with no known sample around it would make the system singular; only a fully
    # missing scan does that, and that is refused above (the grid is connected).
    # the matrix is symmetric: a minimum-degree ordering on A^T + A keeps the fill-in of large
    # holes small (a 500 x 500 hole solves in about 1.5 s, twice as fast as the default)
    z[iy, ix] = spsolve(a, rhs, permc_spec="MMD_AT_PLUS_A")
    return z


def despike(z: np.ndarray, threshold: float, size: int = 5) -> tuple[np.ndarray, int]:
    """Mark spikes as missing: ``|z - local median| > threshold * local std``.

    The local median and standard deviation are over a ``size x size`` neighbourhood (``1 x size``
    for a profile); the standard deviation excludes the sample itself, so that a spike cannot
    hide behind its own contribution. Existing NaN samples are ignored.

    Parameters
    ----------
    z : ndarray
        Heights ``z[iy, ix]`` [m], NaN where missing.
    threshold : float
        Spike threshold in local standard deviations [-].
    size : int, optional
        Edge of the neighbourhood [samples].

    Returns
    -------
    z : ndarray
        The heights with spikes set to NaN.
    count : int
        Number of spikes found.
    """
    from scipy import ndimage

    z = np.array(z, dtype=float)
    miss = ~np.isfinite(z)
    work = z
    if miss.any():
        idx = ndimage.distance_transform_edt(miss, return_distances=False, return_indices=True)
        work = z[tuple(idx)]
    shape = (1, size) if z.shape[0] == 1 else (size, size)
    med = ndimage.median_filter(work, size=shape, mode="nearest")
    r = work - med
    n = shape[0] * shape[1]
    s2 = ndimage.uniform_filter(r * r, size=shape, mode="nearest") * n
    local_var = np.maximum(s2 - r * r, 0.0) / (n - 1)
    spikes = (np.abs(r) > threshold * np.sqrt(local_var)) & ~miss & (local_var > 0)
    z[spikes] = np.nan
    return z, int(spikes.sum())


def detrend(z: np.ndarray, mode: str = "plane", dx: float = 1.0, dy: float = 1.0) -> np.ndarray:
    """Remove the mean, a least-squares plane or a line per profile from the heights.

    NaN samples are ignored in the fit and stay NaN.

    Parameters
    ----------
    z : ndarray
        Heights ``z[iy, ix]`` [m].
    mode : {"plane", "mean", "line", "none"}, optional
        ``mean``: the mean; ``plane``: a least-squares plane; ``line``: a least-squares line of
        each profile along x; ``none``: nothing.
    dx, dy : float, optional
        Sample spacings along x and y [m] (the plane's coordinates).

    Returns
    -------
    ndarray
        The detrended heights [m].

    Raises
    ------
    tyreroad.errors.ConfigError
        For an unknown ``mode``.
    """
    z = np.array(z, dtype=float)
    if mode == "none":
        return z
    ok = np.isfinite(z)
    if mode == "mean":
        return z - np.mean(z[ok])
    ny, nx = z.shape
    x = (np.arange(nx) - (nx - 1) / 2) * dx
    if mode == "line" or (mode == "plane" and ny == 1):
        out = np.empty_like(z)
        for i in range(ny):
            row, m = z[i], ok[i]
            if m.sum() < 2:
                out[i] = row - (row[m].mean() if m.any() else 0.0)
                continue
            b, a = np.polyfit(x[m], row[m], 1)
            out[i] = row - a - b * x
        return out
    if mode == "plane":
        y = (np.arange(ny) - (ny - 1) / 2) * dy
        if ok.all():
            # on a complete grid with centred coordinates 1, x and y are orthogonal: the
            # least-squares plane separates into the mean and two independent slopes
            bx = np.sum(z.sum(axis=0) * x) / (ny * np.dot(x, x))
            by = np.sum(z.sum(axis=1) * y) / (nx * np.dot(y, y))
            return z - z.mean() - bx * x[None, :] - by * y[:, None]
        yy, xx = np.meshgrid(y, x, indexing="ij")
        a = np.column_stack([np.ones(ok.sum()), xx[ok], yy[ok]])
        coef = np.linalg.lstsq(a, z[ok], rcond=None)[0]
        return z - coef[0] - coef[1] * xx - coef[2] * yy
    raise ConfigError(
        f"road.detrend = {mode!r} is not one of 'none', 'mean', 'plane', 'line'",
        "use one of 'none', 'mean', 'plane', 'line'",
    )


def extrude_profile(road: xr.DataArray, width: float) -> xr.DataArray:
    """An areal road from a profile: the profile repeated across ``width`` at its spacing.

    Approximation: no transverse roughness (see the module doc).

    Parameters
    ----------
    road : xarray.DataArray
        A profile, ``height(y, x)`` [m] with one row.
    width : float
        Width across the profile [m].

    Returns
    -------
    xarray.DataArray
        ``height(y, x)`` [m] with the profile in every row.
    """
    dx = float(road.attrs["resolution_x"])
    ny = max(1, int(round(width / dx)))
    z = np.repeat(road.values[:1], ny, axis=0)
    attrs = dict(road.attrs)
    attrs.update(
        kind="profile (extruded)",
        resolution_y=dx,
        note="extruded across the width: no transverse roughness",
    )
    out = road_dataarray(z, dx, dx, attrs)
    out = out.assign_coords(x=("x", road.x.values, road.x.attrs))
    if "missing" in road.coords:
        miss = np.repeat(road["missing"].values[:1], ny, axis=0)
        out = out.assign_coords(missing=(("y", "x"), miss, road["missing"].attrs))
    return out


# A scan with more drop-outs than this (or than [road] max_missing_fraction, if larger) is
# refused before it is filled: the fill would invent most of the road.
MAX_FILLED_FRACTION = 0.5


def clean_road(road: xr.DataArray, cfg: RoadConfig) -> xr.DataArray:
    """Despike, fill drop-outs, detrend and (for a profile) extrude a road as ``[road]`` says.

    Adds the coordinate ``missing(y, x)`` (True where the sample was a drop-out or a spike) and
    attrs ``missing_samples``, ``despiked``, ``detrend``, ``max_missing_fraction``.

    Parameters
    ----------
    road : xarray.DataArray
        ``height(y, x)`` [m] as read (:func:`read_road`), NaN where missing.
    cfg : RoadConfig
        The ``[road]`` section: ``despike``, ``fill_missing``, ``detrend``, ``profile_width``.

    Returns
    -------
    xarray.DataArray
        The cleaned road ``height(y, x)`` [m].
    """
    z = road.values.astype(float)
    spikes = 0
    if cfg.despike is not None:
        z, spikes = despike(z, cfg.despike)
    miss = ~np.isfinite(z)
    if miss.all():
        raise InputError(
            f"{road.attrs.get('source_file', 'road')}: every sample is missing",
            "check the road file",
        )
    fraction = float(miss.mean())
    limit = max(cfg.max_missing_fraction, MAX_FILLED_FRACTION)
    if cfg.fill_missing and fraction > limit:
        # checked before the fill: a Laplace fill of most of a large scan takes minutes and GiB
        raise InputError(
            f"{road.attrs.get('source_file', 'road')}: {100 * fraction:.3g} % of the scan's "
            f"samples are missing, more than {100 * limit:.3g} % that are filled",
            "repair or crop the scan to its measured part, or raise [road] "
            "max_missing_fraction if interpolating that much is acceptable",
        )
    if cfg.fill_missing:
        z = fill_missing(z)
    dx, dy = float(road.attrs["resolution_x"]), float(road.attrs["resolution_y"])
    z = detrend(z, cfg.detrend, dx, dy)
    out = road.copy(data=z)
    out.attrs.update(
        missing_samples=int(miss.sum()),
        despiked=spikes,
        detrend=cfg.detrend,
        max_missing_fraction=float(cfg.max_missing_fraction),
        filled=int(cfg.fill_missing),
    )
    out = out.assign_coords(
        missing=(("y", "x"), miss, var_attrs("1", "sample was a drop-out or spike (filled)"))
    )
    if road.attrs.get("kind") == "profile":
        out = extrude_profile(out, cfg.profile_width)
    return out

"""Dataset integrity: the invariants every consumer of the datasets relies on.

The readers (``read_greens``, ``read_springs``, ``read_contact``, ``read_rolling``,
``read_reference``) call :func:`require`, so a damaged or inconsistent file is refused before it
is used; ``tyreroad inspect`` and ``tyreroad plot`` report the same checks (:func:`problems`).
Each check returns a list of problems (empty: the file passes).

greens.nc (``g[j] dt = s((j+1)dt) - s(j dt)``, the step response s)
    - every value of ``g`` and ``g_static`` finite;
    - the static sum ``dt * sum_j g[j]`` equals ``g_static``: relative to the self term, within
      ``STATIC_SUM_TOLERANCE`` (a single flipped bit or a rescaled ``g_static`` breaks it; the
      tread model itself refuses records that miss by more than its ``static_sum_tolerance``,
      0.5 % by default, so 5 % leaves room for other programs' Green's functions);
    - reciprocity / symmetry of the square element grid: ``g_static(-y, -x) = g_static(y, x)``
      (Betti: the response at e to a load at m equals that at m to a load at e);
    - a positive self term, and no off-diagonal compliance larger in magnitude than it (a
      compliance matrix is positive semi-definite, so ``|G_em| <= sqrt(G_ee G_mm) = G_00``);
    - the static compliance matrix over the grid positive definite (its Cholesky factor exists)
      where the grid is small enough (``n <= CHOLESKY_MAX`` elements): the static solver relies
      on it (a unique contact solution; Newton converges).
springs.nc
    - ``z_max``, ``z_min`` and the sampled laws finite, ``z_max >= z_min``;
    - ``law_compression`` increasing along ``law_sample``, ``law_force`` non-decreasing,
      ``law_stiffness >= 0`` (the interfacial law is monotone: sec. 2.6 of the paper).
contact.nc
    - every per-step value finite.
rolling.nc
    - every per-time-step value and every force-map value finite (coordinates included).
reference.nc
    - every per-step and per-map value finite, except ``contact_stiffness``, which is NaN where
      it was not computed (``[reference] stiffness = false``); inf is refused there too;
    - ``total_force``, ``element_force`` and ``pressure`` non-negative (rigid frictionless
      contact only pushes);
    - the force-approach curve monotone: ordered by approach, ``total_force`` does not decrease
      (rigid contact on a positive definite compliance: pushing further in cannot lower the
      force), beyond ``MONOTONE_TOLERANCE`` of the largest force.
"""

from __future__ import annotations

import os

import numpy as np
import xarray as xr

from tyreroad.errors import DatasetError

# Largest relative miss of dt * sum(g) against g_static, relative to the self term g_static(0,0).
STATIC_SUM_TOLERANCE = 0.05
# Relative asymmetry of g_static tolerated (float32 round-off of a foreign writer is ~1e-7).
SYMMETRY_TOLERANCE = 1e-6
# Largest grid (elements) whose static matrix is checked by a Cholesky factorisation:
# n^3/3 flops, ~0.5 s at n = 2500 on one core.
CHOLESKY_MAX = 2500
# Largest decrease of reference.nc's total force along increasing approach, relative to its
# largest force: each step is converged to the file's ``tolerance`` (default 1e-8, config cap
# 1e-2) on the gaps, so the force is uncertain by about that much; 10 x tolerance (at least 1e-6)
# keeps honest files while a swapped, sign-flipped or rescaled value (order 1) is refused.
MONOTONE_TOLERANCE = 1e-6


def _finite(ds: xr.Dataset, names) -> list[str]:
    out = []
    for name in names:
        if name in ds.variables and ds[name].dtype.kind == "f":
            values = np.asarray(ds[name].values)
            bad = int(np.count_nonzero(~np.isfinite(values)))
            if bad:
                out.append(f"{name} holds {bad} NaN or inf value(s)")
    return out


def _finite_along(
    ds: xr.Dataset, dims: tuple[str, ...], skip: tuple[str, ...] = (), coordinates: bool = True
) -> list[str]:
    """:func:`_finite` of every variable of ``ds`` that spans one of ``dims`` (the per-step or
    per-map values of a result dataset), except those in ``skip``; ``coordinates=False`` looks
    at the data variables only."""
    names = ds.variables if coordinates else ds.data_vars
    return _finite(ds, [n for n in names if set(dims) & set(ds[n].dims) and n not in skip])


def static_sum(ds: xr.Dataset) -> np.ndarray | None:
    """The static sum ``dt * sum_j g[j]`` [m N-1] of a greens dataset (paper eqs. 13-14 with
    0-based g: it equals ``g_static`` once the response has decayed within the record); None for
    a static-only file (no time records).

    Parameters
    ----------
    ds : xarray.Dataset
        A greens dataset (dt from :func:`greens_time_step`).

    Returns
    -------
    ndarray (offset_y, offset_x) or None
    """
    if "g" not in ds or "time" not in ds["g"].dims:
        return None
    return greens_time_step(ds) * np.asarray(ds["g"].sum("time").values, dtype=float)


def greens_time_step(ds: xr.Dataset) -> float:
    """The time step dt [s] of a greens dataset's records: ``1 / sampling_frequency`` (its
    attribute), else the first time of the records (``time = (j + 1) dt``).

    Parameters
    ----------
    ds : xarray.Dataset
        A greens dataset with time records.

    Returns
    -------
    float
    """
    fs = ds.attrs.get("sampling_frequency")
    return 1.0 / float(fs) if fs else float(ds["time"].values[0])


def greens_problems(ds: xr.Dataset) -> list[str]:
    """The integrity problems of a greens dataset (empty: it passes).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset, loaded.
    """
    out = _finite(ds, ("g", "g_static"))
    if out or "g_static" not in ds:
        return out
    gs = np.asarray(ds["g_static"].values, dtype=float)
    cy, cx = gs.shape[0] // 2, gs.shape[1] // 2
    self_term = float(gs[cy, cx])
    if not self_term > 0:
        return [f"the self term g_static(0, 0) = {self_term:.4g} m/N is not positive"]
    summed = static_sum(ds)
    if summed is not None:
        miss = float(np.max(np.abs(summed - gs))) / self_term
        if not miss <= STATIC_SUM_TOLERANCE:
            out.append(
                f"dt*sum(g) misses g_static by {100 * miss:.3g} % of the self term (more than "
                f"{100 * STATIC_SUM_TOLERANCE:g} %): g and g_static do not belong together"
            )
    asym = float(np.max(np.abs(gs - gs[::-1, ::-1]))) / self_term
    if not asym <= SYMMETRY_TOLERANCE:
        out.append(
            f"g_static is not symmetric (g_static(-y, -x) differs from g_static(y, x) by "
            f"{asym:.3g} of the self term): reciprocity fails"
        )
    off = np.abs(gs).copy()
    off[cy, cx] = 0.0
    if float(off.max()) > self_term * (1.0 + 1e-9):
        out.append(
            f"an off-diagonal static compliance ({float(off.max()):.4g} m/N) exceeds the self "
            f"term ({self_term:.4g} m/N): no compliance matrix can hold it"
        )
    if not out:
        out += _definite(gs)
    return out


def _definite(gs: np.ndarray) -> list[str]:
    """Cholesky of the static compliance matrix G[e, m] = g_static(y_e - y_m, x_e - x_m)."""
    ny, nx = (gs.shape[0] + 1) // 2, (gs.shape[1] + 1) // 2
    if nx * ny > CHOLESKY_MAX:
        return []
    iy, ix = np.divmod(np.arange(nx * ny), nx)
    matrix = gs[(iy[:, None] - iy[None, :]) + ny - 1, (ix[:, None] - ix[None, :]) + nx - 1]
    try:
        np.linalg.cholesky(0.5 * (matrix + matrix.T))
    except np.linalg.LinAlgError:
        return [
            "the static compliance matrix over the grid is not positive definite: a load "
            "pattern would do negative work"
        ]
    return []


def springs_problems(ds: xr.Dataset) -> list[str]:
    """The integrity problems of a springs dataset (empty: it passes).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset, loaded.
    """
    laws = ("law_compression", "law_force", "law_stiffness", "law_area")
    out = _finite(ds, ("z_max", "z_min", *laws))
    if out:
        return out
    if "z_max" in ds and "z_min" in ds and np.any(ds["z_max"].values < ds["z_min"].values):
        out.append("z_max is below z_min for some elements")
    axis = "law_sample"
    if "law_compression" in ds:
        step = ds["law_compression"].diff(axis).values
        if np.any(step <= 0):
            out.append(f"law_compression is not increasing along {axis} ({_count(step <= 0)})")
    if "law_force" in ds:
        force = ds["law_force"].values
        step = np.diff(force, axis=ds["law_force"].get_axis_num(axis))
        if np.any(step < -1e-12 * max(float(np.max(np.abs(force))), 1e-300)):
            out.append(f"law_force decreases along {axis} ({_count(step < 0)})")
        if np.any(force < 0):
            out.append("law_force is negative somewhere (contact forces are compressive, >= 0)")
    if "law_stiffness" in ds and np.any(ds["law_stiffness"].values < 0):
        out.append(f"law_stiffness is negative ({_count(ds['law_stiffness'].values < 0)})")
    return out


def _count(mask: np.ndarray) -> str:
    return f"{int(np.count_nonzero(mask))} sample(s)"


def contact_problems(ds: xr.Dataset) -> list[str]:
    """The integrity problems of a contact dataset (empty: it passes). A sweep's failed cases
    are NaN by design and are not counted.

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset, loaded.
    """
    if "case" in ds.dims:
        return []
    return _finite_along(ds, ("step", "time"), coordinates=False)


def rolling_problems(ds: xr.Dataset) -> list[str]:
    """The integrity problems of a rolling dataset (empty: it passes).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset, loaded.

    Returns
    -------
    list of str
        One sentence per problem.
    """
    return _finite_along(ds, ("time", "frame"))


def reference_problems(ds: xr.Dataset) -> list[str]:
    """The integrity problems of a reference dataset (empty: it passes).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset, loaded.

    Returns
    -------
    list of str
        One sentence per problem.
    """
    out = _finite_along(ds, ("step", "map_load"), skip=("contact_stiffness",))
    if "contact_stiffness" in ds and np.any(np.isinf(ds["contact_stiffness"].values)):
        out.append("contact_stiffness holds inf value(s)")
    if out:
        return out
    for name in ("total_force", "element_force", "pressure"):
        if name in ds and np.any(ds[name].values < 0):
            out.append(
                f"{name} is negative ({_count(ds[name].values < 0)}): rigid contact only pushes"
            )
    if "approach" in ds and "total_force" in ds and ds.sizes.get("step", 0) > 1:
        approach = np.asarray(ds["approach"].values, dtype=float)
        force = np.asarray(ds["total_force"].values, dtype=float)[
            np.argsort(approach, kind="stable")
        ]
        tolerance = float(ds.attrs.get("tolerance", 0.0))
        slack = max(MONOTONE_TOLERANCE, 10.0 * tolerance) * max(
            float(np.max(np.abs(force))), 1e-300
        )
        if np.any(np.diff(force) < -slack):
            out.append(
                "total_force decreases as the approach increases "
                f"({_count(np.diff(force) < -slack)}): the force-approach curve is not monotone"
            )
    return out


CHECKS = {
    "greens": greens_problems,
    "springs": springs_problems,
    "contact": contact_problems,
    "rolling": rolling_problems,
    "reference": reference_problems,
}


def problems(ds: xr.Dataset, kind: str | None = None) -> list[str]:
    """The problems of a dataset of ``kind`` (default: its ``tyreroad_kind``).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset, loaded.
    kind : str, optional
        ``"greens"``, ``"springs"``, ``"contact"``, ``"rolling"`` or ``"reference"``; other
        kinds have no checks.
    """
    kind = kind or ds.attrs.get("tyreroad_kind")
    check = CHECKS.get(str(kind))
    return check(ds) if check else []


def require(ds: xr.Dataset, kind: str, path: str | os.PathLike) -> xr.Dataset:
    """``ds`` if it passes the checks of ``kind``, else :class:`DatasetError` naming them.

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset, loaded.
    kind : str
        ``"greens"``, ``"springs"``, ``"contact"``, ``"rolling"`` or ``"reference"``.
    path : path-like
        Where it was read from (for the message).
    """
    found = problems(ds, kind)
    if found:
        command = {"greens": "green", "rolling": "roll"}.get(kind, kind)
        raise DatasetError(
            f"{path}: the {kind} dataset is inconsistent: " + "; ".join(found),
            f"the file is damaged or was edited; recreate it with 'tyreroad {command}'",
        )
    return ds

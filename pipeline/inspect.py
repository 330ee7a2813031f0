"""``tyreroad inspect FILE.nc``: which stage made a dataset, from what, its dims and key numbers.

Key numbers (what a user checks first):

- greens: the self term's static compliance g_static(0, 0) [m/N], compared with the half-space
  value of Love's uniformly loaded square, 4 ln(1 + sqrt 2) / (pi E* a) (a bonded layer is stiffer),
  and the static sum check ``dt * sum_j g[j] = g_static`` (paper eqs. 13-14, 0-based g);
- springs: the range of z_max and z_min, the saturation compression z_max - z_min per element,
  the largest force and stiffness of the sampled laws;
- contact: the largest total force, the contact stiffness there, the active elements, and the
  stiffness at 120 N (the load on a 2 cm x 2 cm block, paper sec. 4.2) when reached.
"""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr

from tyreroad.errors import DatasetError
from tyreroad.ncio import input_hashes, open_dataset, sha256_file
from tyreroad.schema import SCHEMAS, Schema
from tyreroad.tread_model.layer import plane_strain_modulus

LOVE_SELF = 4.0 * np.log(1.0 + np.sqrt(2.0)) / np.pi  # centre of a unit-loaded square, x 1/(E* a)


def _fmt(value: float, unit: str) -> str:
    return f"{value:.4g} {unit}"


def _interp_at(x: np.ndarray, y: np.ndarray, at: float) -> float | None:
    good = np.isfinite(x) & np.isfinite(y)
    x, y = x[good], y[good]
    if x.size < 2 or at < x.min() or at > x.max():
        return None
    order = np.argsort(x, kind="stable")
    return float(np.interp(at, x[order], y[order]))


def greens_numbers(ds: xr.Dataset) -> list[str]:
    """Key numbers of a greens.nc: self term against the half-space, static sum, record length.

    Parameters
    ----------
    ds : xarray.Dataset
        greens.nc.

    Returns
    -------
    list of str
        One line per number.
    """
    lines = []
    gs = ds["g_static"]
    self_term = float(gs.sel(offset_x=0.0, offset_y=0.0, method="nearest"))
    lines.append(f"self-term static compliance g_static(0,0) = {_fmt(self_term, 'm/N')}")
    e0 = ds.attrs.get("youngs_modulus_static")
    nu = ds.attrs.get("poisson_ratio")
    a = ds.attrs.get("element_size")
    if e0 and nu is not None and a:
        half = LOVE_SELF / (plane_strain_modulus(float(e0), float(nu)) * float(a))
        lines.append(
            f"  half-space (Love) value {_fmt(half, 'm/N')}; ratio layer/half-space "
            f"{self_term / half:.4f} (base {ds.attrs.get('base', '?')}, "
            f"h/a = {float(ds.attrs.get('thickness', np.nan)) / float(a):.3g})"
        )
    if "g" in ds and "time" in ds.dims:
        from tyreroad.integrity import greens_time_step, static_sum

        t = ds["time"].values
        dt = greens_time_step(ds)
        err = np.max(np.abs(static_sum(ds) - gs.values)) / np.max(np.abs(gs.values))
        lines.append(f"static sum check max|dt*sum(g) - g_static| / max|g_static| = {err:.2e}")
        tail = float(np.abs(ds["g"].isel(time=-1)).max() / np.abs(ds["g"]).max())
        lines.append(f"last sample / peak of |g| = {tail:.2e} (decay within the record)")
        lines.append(f"samples {t.size} at {_fmt(1.0 / dt, 'Hz')} ({_fmt(t.size * dt, 's')})")
    return lines


def springs_numbers(ds: xr.Dataset) -> list[str]:
    """Key numbers of a springs.nc: heights, saturation compressions, the laws' largest values.

    Parameters
    ----------
    ds : xarray.Dataset
        springs.nc.

    Returns
    -------
    list of str
        One line per number.
    """
    zmax, zmin = ds["z_max"].values, ds["z_min"].values
    sat = zmax - zmin
    lines = [
        f"z_max range [{zmax.min() * 1e6:.1f}, {zmax.max() * 1e6:.1f}] um, "
        f"z_min range [{zmin.min() * 1e6:.1f}, {zmin.max() * 1e6:.1f}] um",
        f"saturation compression z_max - z_min: min {sat.min() * 1e6:.1f} um, median "
        f"{np.median(sat) * 1e6:.1f} um, max {sat.max() * 1e6:.1f} um",
        f"first contact: element peak spread (max - min of z_max) "
        f"{(zmax.max() - zmax.min()) * 1e6:.1f} um",
    ]
    if "law_force" in ds:
        lines.append(
            f"sampled laws: largest force {_fmt(float(ds['law_force'].max()), 'N')}, "
            f"largest stiffness {_fmt(float(ds['law_stiffness'].max()), 'N/m')}"
        )
    for key in ("representation", "youngs_modulus", "element_size", "thickness"):
        if key in ds.attrs:
            lines.append(f"{key} = {ds.attrs[key]}")
    return lines


def _contact_curve(ds: xr.Dataset, label: str = "") -> list[str]:
    f = ds["total_force"].values
    k = ds["contact_stiffness"].values
    d = ds["approach"].values
    good = np.isfinite(f)
    if not good.any():
        return [f"{label}no finite steps"]
    i = int(np.nanargmax(f))
    active = ds["active_elements"].values[i] if "active_elements" in ds else "?"
    n = ds.sizes.get("x", 0) * ds.sizes.get("y", 0)
    lines = [
        f"{label}max total force {_fmt(f[i], 'N')} at approach {d[i] * 1e6:.2f} um; "
        f"stiffness there {_fmt(k[i], 'N/m')}; active elements {active}" + (f" of {n}" if n else "")
    ]
    if "saturated_elements" in ds and np.nanmax(ds["saturated_elements"].values) > 0:
        sat = ds["saturated_elements"].values
        lines.append(
            f"{label}saturated springs: up to {int(np.nanmax(sat))} elements "
            f"(first at step {int(np.argmax(sat > 0))})"
        )
    at120 = _interp_at(f, k, 120.0)
    if at120 is not None:
        lines.append(f"{label}stiffness at 120 N: {_fmt(at120, 'N/m')}")
    return lines


def contact_numbers(ds: xr.Dataset) -> list[str]:
    """Key numbers of a contact.nc: largest force, the stiffness there, active elements.

    Parameters
    ----------
    ds : xarray.Dataset
        contact.nc.

    Returns
    -------
    list of str
        One line per number.
    """
    lines = [f"formulation {ds.attrs.get('formulation', '?')}"]
    if "case" in ds.dims:
        lines.append(f"sweep of {ds.sizes['case']} cases: {', '.join(map(str, ds['case'].values))}")
        swept = [c for c in ds.coords if "config_key" in ds[c].attrs]
        for name in ds["case"].values:
            case = ds.sel(case=name)
            values = ", ".join(
                f"{ds[c].attrs['config_key']} = {np.asarray(case[c].values).tolist()}"
                for c in swept
            )
            lines.append(f"  {name}: {values}")
            lines += _contact_curve(case, "    ")
        if ds.attrs.get("sweep_failed"):
            lines.append("failed cases:\n    " + ds.attrs["sweep_failed"].replace("\n", "\n    "))
        return lines
    return lines + _contact_curve(ds)


def schema_summary(ds: xr.Dataset, schema: Schema, path: str | os.PathLike) -> str:
    """One line on how a dataset meets its declared schema (:mod:`tyreroad.schema`).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset.
    schema : Schema
        Its declared schema.
    path : str or os.PathLike
        The file, for the message.

    Returns
    -------
    str
        ``ok`` or the first problem the reader would raise, plus the variables the schema does
        not declare.
    """
    try:
        schema.check(ds, path)
        verdict = f"ok ({schema.file}: required variables, dims, units and attributes)"
    except DatasetError as err:
        verdict = f"NOT a valid {schema.file}: {err.problem.removeprefix(f'{path}: ')}"
    extra = schema.undeclared(ds)
    if extra:
        verdict += "; not in the schema: " + ", ".join(extra)
    return verdict


_MULTILINE_ARRAY = re.compile(r"\[\n((?:[ \t]+[^\n]*,\n)+)\]")


def compact_toml(text: str) -> str:
    """TOML with its one-value-per-line arrays (as tomli_w writes them) on one line.

    Parameters
    ----------
    text : str
        TOML.

    Returns
    -------
    str
        The same TOML, compact.
    """

    def join(match: re.Match) -> str:
        items = [line.strip().rstrip(",") for line in match.group(1).splitlines()]
        return "[" + ", ".join(items) + "]"

    return _MULTILINE_ARRAY.sub(join, text)


def describe(path: str | os.PathLike) -> str:
    """A human-readable summary of a greens, springs, contact (or sweep) dataset.

    Parameters
    ----------
    path : str or os.PathLike
        The netCDF file.

    Returns
    -------
    str
        Which stage made it, from what (config, input sha256), dims and key numbers.

    Raises
    ------
    tyreroad.errors.DatasetError
        For a file that is not a tyreroad dataset.
    """
    path = Path(path)
    ds = open_dataset(path)
    kind = ds.attrs.get("tyreroad_kind")
    if kind is None:
        raise DatasetError(
            f"{path}: a netCDF file, but not a tyreroad dataset (no 'tyreroad_kind' attribute)",
            "inspect a greens.nc, springs.nc or contact.nc written by tyreroad",
        )
    lines = [
        f"{path}  ({path.stat().st_size / 1024:.0f} kB, sha256 {sha256_file(path)[:16]}...)",
        f"kind     {kind}"
        + (" (sweep along 'case')" if "case" in ds.dims else "")
        + f", made by {ds.attrs.get('source', '?')}",
        f"history  {ds.attrs.get('history', '?')}",
    ]
    hashes = input_hashes(ds)
    if hashes:
        lines.append("inputs   " + "\n         ".join(f"{k}: {v}" for k, v in hashes.items()))
    lines.append("dims     " + ", ".join(f"{d}={n}" for d, n in ds.sizes.items()))
    lines.append(
        "vars     "
        + ", ".join(f"{name} [{ds[name].attrs.get('units', '?')}]" for name in ds.data_vars)
    )
    if kind == "rolling" and "case" in ds.dims:
        # a rolling sweep holds the scalar summaries of the cases' rolling.nc, not their series
        lines.append("schema   a rolling sweep: per-case summaries of cases/<name>/rolling.nc")
    elif kind in SCHEMAS:
        lines.append("schema   " + schema_summary(ds, SCHEMAS[kind], path))
    numbers = {"greens": greens_numbers, "springs": springs_numbers, "contact": contact_numbers}
    if kind in numbers:
        try:
            body = numbers[kind](ds)
        except KeyError as exc:
            raise DatasetError(
                f"{path}: {kind} dataset lacks {exc}",
                "the file is damaged or from an incompatible version; recreate it",
            ) from None
        lines.append("numbers")
        lines += [f"  {line}" for line in body]
    from tyreroad.integrity import problems

    found = problems(ds, kind)
    lines.append("checks   " + ("all passed" if not found else "FAILED:"))
    lines += [f"  - {p}" for p in found]
    config = ds.attrs.get("config")
    if config:
        try:
            tomllib.loads(config)
            ok = ""
        except tomllib.TOMLDecodeError:
            ok = "  (not valid TOML)"
        lines.append(f"config{ok}\n  " + compact_toml(config).strip().replace("\n", "\n  "))
    return "\n".join(lines)

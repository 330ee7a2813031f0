"""Road surfaces: reading scans and profiles, cleaning them, and the contact window.

A road inside tyreroad is an ``xarray.DataArray`` named ``height`` with dims ``(y, x)``, coords
``x``, ``y`` [m] at sample centres, heights [m] with z up, from the road towards the tread.

Reading (:func:`read_road`)
    - areal scans through SurfaceTopography (x3p, sdf, sur, plu, opd, Gwyddion gwy, plain-text
      matrices, npy, its own netCDF, ...): the unit comes from the file (``.unit``) and is converted
      to metres; undefined data (masked arrays) become NaN;
    - the tyreroad netCDF road schema ``height(y, x)`` with ``units`` attributes, read by xarray;
    - profiles: two-column text/CSV (distance, height) as laser profilometers export them, a header
      naming the units (``x [mm]``, ``height (um)``, ``z_um``) where it says; empty fields, ``NaN``,
      ``-`` or missing rows are drop-outs (NaN).
    An irregularly sampled profile is interpolated linearly onto a uniform grid of its median
    spacing. Units the file does not give come from the ``units`` argument (``[road] units``); a
    unit stated in the file wins. Plausibility:
    a road with an rms height above 5 cm or below 10 nm, lengths beyond 100 m, or a sample spacing
    coarser than 5 mm (or finer than 10 nm) is refused with an error naming the likely unit mistake.

"""

from __future__ import annotations

import contextlib
import csv
import functools
import hashlib
import io
import math
import re
import typing
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from tyreroad.errors import InputError
from tyreroad.ncio import sha256_file, var_attrs

#: File name of the bundled road in ``data/roads`` (made by :mod:`tyreroad.contact.road.synthetic`).
BUNDLED_ROAD = "dense_asphalt_0_8.nc"
#: Recipe of the bundled road (also in :data:`tyreroad.contact.road.synthetic.RECIPES`).
BUNDLED_RECIPE = "dense_asphalt_0_8"

_UNITS = {
    "m": 1.0,
    "meter": 1.0,
    "metre": 1.0,
    "meters": 1.0,
    "metres": 1.0,
    "cm": 1e-2,
    "mm": 1e-3,
    "millimeter": 1e-3,
    "millimetre": 1e-3,
    "millimeters": 1e-3,
    "millimetres": 1e-3,
    "um": 1e-6,
    "µm": 1e-6,
    "μm": 1e-6,
    "micron": 1e-6,
    "microns": 1e-6,
    "micrometer": 1e-6,
    "micrometre": 1e-6,
    "micrometers": 1e-6,
    "micrometres": 1e-6,
    "nm": 1e-9,
    "nanometer": 1e-9,
    "nanometre": 1e-9,
}
_ACCEPTED = "m, mm, um (µm), nm"
_PROFILE_SUFFIXES = {".csv", ".txt", ".dat", ".asc", ".prf", ".tsv", ".xyz"}
_NETCDF_SUFFIXES = {".nc", ".nc4", ".cdf", ".netcdf"}

# Plausibility limits of a road texture scan (SI).
_RMS_MAX, _RMS_MIN = 0.05, 1e-8
_LENGTH_MAX = 100.0
_SPACING_MAX, _SPACING_MIN = 5e-3, 1e-8


def unit_factor(unit: str | None, where: str) -> float:
    """Metres per ``unit``.

    Parameters
    ----------
    unit : str or None
        ``m``, ``mm``, ``um``/``µm``, ``nm`` or a spelled-out form; None means metres.
    where : str
        What the unit belongs to, for the error message.

    Returns
    -------
    float
        The factor [m per unit].

    Raises
    ------
    tyreroad.errors.InputError
        For an unknown unit.
    """
    if unit is None:
        raise InputError(f"{where}: no length unit", f"give one of {_ACCEPTED}")
    key = unit.strip().lower().replace("μ", "µ")
    if key in _UNITS:
        return _UNITS[key]
    raise InputError(
        f"{where}: unknown length unit {unit!r}", f"use one of {_ACCEPTED} in the file or config"
    )


# ------------------------------------------------------------------------------------------------
# Reading
# ------------------------------------------------------------------------------------------------
_TEXT_SUFFIXES = (".txt", ".csv", ".asc", ".dat", ".xyz", ".tsv")


def _refuse_binary_text(path: Path, suffix: str) -> None:
    """A file named as text that holds binary bytes: refused here, since the text matrix parser
    of SurfaceTopography can crash the interpreter on such input."""
    if suffix not in _TEXT_SUFFIXES:
        return
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    if not head.strip():
        raise InputError(f"{path}: the file is empty", "check the road file (no data)")
    if b"\0" in head:
        raise InputError(
            f"{path}: named as a text file ({suffix}), but it holds binary data",
            "give the scan in its own format (x3p, sdf, sur, plu, opd, gwy) or as a text "
            "matrix / two-column profile",
        )


def read_road(
    path: str | Path, units: str | None = None, resolution: float | None = None
) -> xr.DataArray:
    """Read a road scan or profile as a ``height(y, x)`` DataArray [m]; drop-outs are NaN.

    Parameters
    ----------
    path : str or Path  The file (format from its suffix and content, see the module doc).
    units : str, optional  Unit of heights and lengths when the file does not give it
        (``m``, ``mm``, ``um``, ``nm``). A unit given in the file wins.
    resolution : float, optional  Sample spacing [m] for files that hold no lateral size
        (a headerless text matrix, npy).

    Returns
    -------
    xr.DataArray  ``height(y, x)``; a profile has one row (``attrs["kind"] == "profile"``).
        attrs: ``source_file``, ``sha256``, ``format``, ``kind``, ``resolution_x``,
        ``resolution_y`` [m], ``units_from`` ("file" or "argument").
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(
            f"{path} is a directory, not a road file",
            "give the scan or profile file inside it, e.g. tyreroad road DIR/scan.x3p",
        )
    if not path.is_file():
        raise InputError(
            f"{path}: no such road file",
            "check [road] file (relative paths are taken from the config file's folder)",
        )
    suffix = path.suffix.lower()
    _refuse_tyreroad_dataset(path)
    _refuse_binary_text(path, suffix)
    if suffix in _NETCDF_SUFFIXES and _is_road_netcdf(path):
        road = _read_road_netcdf(path, units)
    elif suffix in _PROFILE_SUFFIXES and _looks_like_profile(path):
        road = _read_profile_text(path, units)
    else:
        road = _read_surface_topography(path, units, resolution)
    road.attrs["source_file"] = str(path.resolve())
    road.attrs["sha256"] = sha256_file(path)
    if units is not None and road.attrs.get("units_from") == "file":
        import warnings

        warnings.warn(
            f"{path} states its own unit ({road.attrs.get('height_unit', '?')}), which wins: "
            f"--units / [road] units = {units!r} is ignored (remove it, or fix the file's unit)",
            UserWarning,
            stacklevel=2,
        )
    check_plausible(
        road.values,
        road.attrs["resolution_x"],
        road.attrs["resolution_y"],
        str(path),
        road.attrs["units_from"],
        road.attrs.get("height_unit", "m"),
        road.attrs.get("length_unit", "m"),
    )
    return road


def road_dataarray(
    z: np.ndarray, dx: float, dy: float | None = None, attrs: dict | None = None
) -> xr.DataArray:
    """Wrap heights as the road DataArray, coordinates at sample centres.

    Parameters
    ----------
    z : ndarray
        Heights ``z[iy, ix]`` [m].
    dx : float
        Sample spacing along x [m].
    dy : float, optional
        Sample spacing along y [m]; default ``dx``.
    attrs : dict, optional
        Attributes to add.

    Returns
    -------
    xarray.DataArray
        ``height(y, x)`` [m] with ``x = (i + 1/2) dx`` [m] (the scan covers ``[0, nx dx]``), and
        likewise ``y``.
    """
    z = np.atleast_2d(np.asarray(z, dtype=float))
    dy = dx if dy is None else dy
    ny, nx = z.shape
    x = (np.arange(nx) + 0.5) * dx
    y = (np.arange(ny) + 0.5) * dy
    da = xr.DataArray(
        z,
        dims=("y", "x"),
        coords={
            "x": ("x", x, var_attrs("m", "distance along the road (driving direction)")),
            "y": ("y", y, var_attrs("m", "distance across the road")),
        },
        name="height",
        attrs=var_attrs("m", "road surface height (z up)"),
    )
    da.attrs.update({"resolution_x": float(dx), "resolution_y": float(dy)})
    da.attrs.update(attrs or {})
    return da


def _candidates(value: float, unit: str, lo: float, hi: float) -> list[str]:
    """Units (of m, mm, um, nm) other than ``unit`` that would put ``value`` [m], read in
    ``unit``, into ``[lo, hi]`` [m]: what the file's numbers probably are."""
    f = unit_factor(unit, "unit")
    others = [u for u in ("m", "mm", "um", "nm") if not math.isclose(_UNITS[u], f)]
    return [u for u in others if lo <= value / f * _UNITS[u] <= hi] or others


def check_plausible(
    z: np.ndarray,
    dx: float,
    dy: float,
    where: str,
    units_from: str = "file",
    height_unit: str = "m",
    length_unit: str = "m",
) -> None:
    """Refuse heights or lengths that only a unit mistake explains.

    Limits: rms height in [10 nm, 5 cm] (0 allowed: a flat test surface), scan length <= 100 m,
    sample spacing in [10 nm, 5 mm].

    Parameters
    ----------
    z : ndarray
        Heights [m], NaN where missing.
    dx, dy : float
        Sample spacings [m].
    where : str
        The file, for the message.
    units_from : {"file", "argument"}, optional
        Where the unit came from (whom the message blames).
    height_unit, length_unit : str, optional
        The units the numbers were read in; the message names them and the units that would have
        made the numbers plausible.

    Raises
    ------
    tyreroad.errors.InputError
        When a limit is broken.
    """
    from_file = units_from == "file"
    source = "the file" if from_file else "--units / [road] units"
    hint = (
        "the unit stated in the file is wrong" if from_file else "--units / [road] units is wrong"
    )

    def fail(problem: str, candidates: list[str]) -> typing.NoReturn:
        options = "|".join(candidates)
        fix = (
            "the file states its unit, so --units / [road] units do not apply: correct the unit "
            "in the file's header or metadata, or re-export it"
            if from_file
            else f"give the unit of the file's numbers: --units {options}, or [road] units"
        )
        raise InputError(f"{where}: {problem} ({hint})", fix)

    def read_as(what: str, unit: str, candidates: list[str]) -> str:
        return f"the {what} were read as {unit} (from {source}) but are probably in " + " or ".join(
            candidates
        )

    finite = z[np.isfinite(z)]
    if finite.size == 0:
        raise InputError(f"{where}: every sample is missing (NaN)", "check the file: no data")
    rms = float(np.std(finite))
    if rms > _RMS_MAX or 0 < rms < _RMS_MIN:
        # a road texture is 10 um .. 5 mm rms: suggest the units that put the numbers there
        cand = _candidates(rms, height_unit, 1e-5, 5e-3)
        size = (
            f"is not a road texture (> {_RMS_MAX} m)"
            if rms > _RMS_MAX
            else "is implausibly small for a road (< 10 nm)"
        )
        fail(f"rms height {rms:.3g} m {size}; {read_as('heights', height_unit, cand)}", cand)
    ny, nx = z.shape
    length = max(nx * dx, ny * dy if ny > 1 else 0.0)
    if length > _LENGTH_MAX:
        cand = _candidates(length, length_unit, 1e-3, _LENGTH_MAX)
        fail(
            f"the scan is {length:.3g} m long (> {_LENGTH_MAX} m); "
            + read_as("lengths", length_unit, cand),
            cand,
        )
    spacing = max(dx, dy if ny > 1 else 0.0)
    if spacing > _SPACING_MAX:
        cand = _candidates(spacing, length_unit, 1e-6, 1e-3)
        fail(
            f"sample spacing {spacing:.3g} m is coarser than 5 mm: either "
            + read_as("lengths", length_unit, cand)
            + ", or this is not a texture scan (use a finer one)",
            cand,
        )
    if min(dx, dy) < _SPACING_MIN:
        cand = _candidates(min(dx, dy), length_unit, 1e-6, 1e-3)
        fail(
            f"sample spacing {min(dx, dy):.3g} m is finer than 10 nm; "
            + read_as("lengths", length_unit, cand),
            cand,
        )


def _refuse_tyreroad_dataset(path: Path) -> None:
    """InputError for a greens/springs/contact dataset given as a road (any suffix: the netCDF
    and HDF5 signatures are checked, not the name)."""
    with path.open("rb") as f:
        magic = f.read(8)
    if not (magic.startswith(b"CDF") or magic.startswith(b"\x89HDF")):
        return
    try:
        with xr.open_dataset(path) as ds:
            kind = ds.attrs.get("tyreroad_kind")
    except Exception:  # unreadable by xarray: not a tyreroad dataset, let the readers judge
        return
    if kind in ("greens", "springs", "contact"):
        stage = "green" if kind == "greens" else kind  # the CLI command that writes it
        raise InputError(
            f"{path}: this is a tyreroad {kind} dataset (made by 'tyreroad {stage}'), not a road",
            "give a road scan or profile ([road] file, or the FILE of 'tyreroad road'); "
            f"'tyreroad inspect {path.name}' describes a {kind} dataset",
        )


def _is_road_netcdf(path: Path) -> bool:
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return "height" in ds.variables and ds["height"].dims in (("y", "x"), ("x",))
    except Exception:  # not netCDF4/HDF5 or not readable: leave it to SurfaceTopography
        return False


def _read_road_netcdf(path: Path, units: str | None) -> xr.DataArray:
    with xr.open_dataset(path, engine="netcdf4") as ds:
        h = ds["height"].load()
    units_from = "file"
    used: dict[str, str] = {}  # the unit each quantity was read in

    def factor(attrs: dict, what: str) -> float:
        nonlocal units_from
        if "units" in attrs:
            used[what] = str(attrs["units"])
        elif units is None:
            raise InputError(
                f"{path}: {what} has no 'units' attribute",
                'add units = "m" to the variable, or pass --units / [road] units',
            )
        else:
            used[what], units_from = units, "argument"
        return unit_factor(used[what], f"{path}: {what}")

    fz = factor(h.attrs, "variable height")
    if h.ndim == 1:
        h = h.expand_dims(y=[0.0])
    for axis in ("x", "y"):  # image-style files store y (or x) descending
        c = h[axis].values
        if c.size > 1 and c[1] < c[0]:
            h = h.isel({axis: slice(None, None, -1)})
    x = np.asarray(h["x"].values, dtype=float) * factor(h["x"].attrs, "coordinate x")
    dx = _uniform_spacing(x, path, "x")
    if h.sizes["y"] > 1:
        y = np.asarray(h["y"].values, dtype=float) * factor(h["y"].attrs, "coordinate y")
        dy = _uniform_spacing(y, path, "y")
        kind = "areal"
    else:
        y, dy, kind = np.zeros(1), dx, "profile"
    road = road_dataarray(
        h.values.astype(float) * fz,
        dx,
        dy,
        {
            "format": "netcdf (tyreroad road)",
            "kind": kind,
            "units_from": units_from,
            "height_unit": used["variable height"],
            "length_unit": used["coordinate x"],
        },
    )
    return road.assign_coords(x=("x", x, road.x.attrs), y=("y", y, road.y.attrs))


def _uniform_spacing(c: np.ndarray, path: Path, name: str) -> float:
    d = np.diff(c)
    if c.size < 2:
        raise InputError(
            f"{path}: coordinate {name} has fewer than 2 samples",
            "a road needs at least 2 samples along each axis",
        )
    if np.any(d <= 0):
        raise InputError(
            f"{path}: coordinate {name} is not strictly increasing",
            f"sort the file along {name}; repeated positions are not allowed",
        )
    if np.ptp(d) > 1e-6 * np.mean(d) + 1e-15:
        raise InputError(
            f"{path}: coordinate {name} is not uniformly spaced",
            "resample the scan onto a regular grid",
        )
    return float(np.mean(d))


def _read_surface_topography(path: Path, units: str | None, resolution: float | None):
    try:
        from SurfaceTopography import open_topography

        reader = open_topography(str(path))
    except Exception as exc:  # the readers raise many types for foreign files
        raise InputError(
            f"{path}: not a readable road scan ({type(exc).__name__}: {exc})",
            "use x3p, sdf, sur, plu, opd, gwy, a text matrix, a two-column profile (csv/txt) or "
            "the netCDF road schema height(y, x)",
        ) from None
    _check_detected_format(path, reader)
    channel = reader.default_channel
    kwargs: dict = {}
    unit, units_from = channel.unit, "file"
    if unit is None:
        if units is None:
            raise InputError(
                f"{path}: the file does not say its unit",
                f"pass --units or set [road] units ({_ACCEPTED})",
            )
        unit, units_from = units, "argument"
        kwargs["unit"] = unit
    f = unit_factor(unit, str(path))
    if channel.physical_sizes is None:
        if resolution is None:
            raise InputError(
                f"{path}: the file does not give its lateral size",
                "set [road] resolution (sample spacing in m)",
            )
        kwargs["physical_sizes"] = tuple(n * resolution / f for n in channel.nb_grid_pts)
    try:
        with warnings.catch_warnings():
            # SurfaceTopography's netCDF3 reader warns about its own memory map on close
            warnings.filterwarnings("ignore", message="Cannot close a netcdf_file")
            topo = reader.topography(**kwargs)
            heights = np.ma.filled(np.ma.masked_invalid(topo.heights()).astype(float), np.nan)
            reader.close()
    except Exception as exc:
        raise InputError(
            f"{path}: cannot read the topography ({type(exc).__name__}: {exc})",
            "check that the file is complete and of a supported format",
        ) from None
    attrs = {
        "format": str(reader.format()),
        "units_from": units_from,
        "height_unit": str(unit),
        "length_unit": str(unit),
    }
    sizes = np.atleast_1d(topo.physical_sizes).astype(float) * f
    if topo.dim == 1:
        n = heights.size
        return road_dataarray(
            heights[None, :] * f, sizes[0] / n, None, {**attrs, "kind": "profile"}
        )
    nx, ny = heights.shape  # SurfaceTopography indexes [ix, iy]
    return road_dataarray(heights.T * f, sizes[0] / nx, sizes[1] / ny, {**attrs, "kind": "areal"})


# Text suffixes: SurfaceTopography's plain-text readers ("asc" matrix, "xyz" points) read any of
# them, whatever the suffix says.
_TEXT_FORMATS = {"asc", "xyz"}


@functools.cache
def _formats_of_suffix() -> dict[str, frozenset[str]]:
    """SurfaceTopography reader format ids (``Reader.format()``) per file suffix, from each
    reader's ``file_extensions()``: e.g. ``.x3p -> {x3p}``, ``.dat -> {asc, metropro, xyz}``."""
    from SurfaceTopography.IO import readers

    table: dict[str, set[str]] = {}
    for reader in readers:
        try:
            extensions = reader.file_extensions()
        except RuntimeError:  # a reader without typical extensions
            continue
        for ext in extensions:
            table.setdefault("." + ext.lower(), set()).add(reader.format())
    for suffix in _PROFILE_SUFFIXES | {".txt", ".asc", ".dat", ".csv"}:
        table.setdefault(suffix, set()).update(_TEXT_FORMATS)
    return {k: frozenset(v) for k, v in table.items()}


def _check_detected_format(path: Path, reader) -> None:
    """Refuse a file whose content SurfaceTopography detected as another format than its suffix
    names (random bytes named ``.x3p`` are otherwise "read" by a raw-binary reader such as
    NASA SRTM ``hgt``, which accepts any file of a square number of int16). Unknown suffixes
    are not checked."""
    expected = _formats_of_suffix().get(path.suffix.lower())
    found = str(reader.format())
    if expected is None or found in expected:
        return
    with contextlib.suppress(Exception):
        reader.close()
    name = path.suffix.lower()
    raise InputError(
        f"{path}: named {name} but its content is not {'/'.join(sorted(expected))}: "
        f"SurfaceTopography detected it as {found!r} ({reader.name()}); the file is damaged, "
        "truncated or not what its name says",
        f"re-export the scan as a valid {name} file, or give it the suffix of its real format",
    )


# --- profiles -----------------------------------------------------------------------------------
_NUM = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_MISSING_TOKENS = {"", "nan", "na", "n/a", "-", "--", "null", "none", "inf", "-inf", "+inf"}
_BRACKET_UNIT = re.compile(r"[\[\(\{]\s*([^\]\)\}]+?)\s*[\]\)\}]")
_SUFFIX_UNIT = re.compile(r"[_\s]([a-zA-Zµμ]+)\s*$")
_UNIT_COMMENT = re.compile(r"\bunits?\s*[:=]\s*([a-zA-Zµμ]+)", re.IGNORECASE)


def _is_number(tok: str) -> bool:
    return bool(_NUM.match(tok.strip()))


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    toks = [t.strip() for t in next(csv.reader(io.StringIO(line), delimiter=delim))]
    if delim != ",":  # ';' or tab separated files often use a decimal comma
        toks = [t.replace(",", ".") for t in toks]
    return toks


def _text_lines(path: Path) -> list[str]:
    try:
        return path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc})", "check the file's permissions") from None


def _delimiter(lines: Sequence[str]) -> str | None:
    sample = [ln for ln in lines if ln.strip() and not ln.lstrip().startswith(("#", "%", ";"))][:50]
    for d in (";", "\t", ","):
        if sample and all(d in ln for ln in sample[1:] or sample):
            return d
    return None


def _looks_like_profile(path: Path) -> bool:
    """Two columns of data (distance, height): a profile; wider tables go to the matrix reader."""
    lines = _text_lines(path)
    delim = _delimiter(lines)
    widths = []
    for ln in lines:
        s = ln.strip()
        if s and not s.startswith(("#", "%", ";")):
            toks = _split(s, delim)
            if toks and _is_number(toks[0]):
                widths.append(len(toks))
        if len(widths) >= 200:
            break
    return bool(widths) and max(widths) <= 2


def _unit_in(text: str) -> str | None:
    m = _BRACKET_UNIT.search(text) or _SUFFIX_UNIT.search(text)
    if m and m.group(1).strip().lower().replace("μ", "µ") in _UNITS:
        return m.group(1).strip()
    return None


def _header_units(line: str, delim: str | None) -> list[str | None]:
    """(distance unit, height unit) named by a header line, None where it names none."""
    toks = _split(line, delim)
    if len(toks) == 2:
        return [_unit_in(t) for t in toks]
    # e.g. "distance (mm)  height (um)" split on whitespace: take the bracketed units in order
    found = [
        u for u in _BRACKET_UNIT.findall(line) if u.strip().lower().replace("μ", "µ") in _UNITS
    ]
    return found if len(found) == 2 else [None, None]


def _read_profile_text(path: Path, units: str | None) -> xr.DataArray:
    lines = _text_lines(path)
    delim = _delimiter(lines)
    header: list[str] = []
    names: str | None = None  # the column-name line
    dist: list[float] = []
    height: list[float] = []
    for lineno, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith(("#", "%", ";")):
            header.append(s)
            continue
        toks = _split(s, delim)
        if not dist and not _is_number(toks[0]):
            header.append(s)
            names = s
            continue
        if not _is_number(toks[0]):
            raise InputError(
                f"{path}, line {lineno}: distance {toks[0]!r} is not a number",
                "every data row needs a distance; mark drop-outs in the height column",
            )
        if len(toks) > 2:
            raise InputError(
                f"{path}, line {lineno}: {len(toks)} columns, expected 2",
                "a profile has two columns: distance, height",
            )
        hz = toks[1] if len(toks) > 1 else ""
        if _is_number(hz):
            height.append(float(hz))
        elif hz.strip().lower() in _MISSING_TOKENS:
            height.append(math.nan)
        else:
            raise InputError(
                f"{path}, line {lineno}: height {hz!r} is not a number",
                "leave the field empty or write NaN for a drop-out",
            )
        dist.append(float(toks[0]))
    if len(dist) < 2:
        raise InputError(f"{path}: fewer than 2 profile samples", "check the file")

    # Units: per column from the header names, else a 'units: mm' comment, else the argument.
    comment_unit = None
    for h in header:
        m = _UNIT_COMMENT.search(h)
        if m and m.group(1).lower().replace("μ", "µ") in _UNITS:
            comment_unit = m.group(1)
    col_units: list[str | None] = [None, None]
    if names is not None:
        col_units = _header_units(names, delim)
    elif header:  # column names in the last comment line, e.g. "# x [mm], z [um]"
        col_units = _header_units(header[-1].lstrip("#%; "), delim)
    units_from = "file"
    factors, used = [], []
    for which, u in zip(("distance", "height"), col_units, strict=True):
        u = u or comment_unit
        if u is None:
            if units is None:
                raise InputError(
                    f"{path}: the header does not give the unit of the {which} column",
                    f"write it in the header, e.g. 'x [mm], height [um]', or pass --units / "
                    f"[road] units ({_ACCEPTED})",
                )
            u, units_from = units, "argument"
        factors.append(unit_factor(u, f"{path}: {which} column"))
        used.append(str(u))
    x = np.asarray(dist) * factors[0]
    z = np.asarray(height) * factors[1]
    d = np.diff(x)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"{path}: distance does not increase at sample {i + 2} ({dist[i]} -> {dist[i + 1]})",
            "the distance column must increase strictly; sort the file or remove repeated rows",
        )
    z, dx = _to_uniform(x, z)
    road = road_dataarray(
        z[None, :],
        dx,
        None,
        {
            "format": f"profile ({path.suffix.lstrip('.')})",
            "kind": "profile",
            "units_from": units_from,
            "length_unit": used[0],
            "height_unit": used[1],
        },
    )
    # keep the file's distances (a window origin on a long profile refers to them)
    return road.assign_coords(x=("x", x[0] + dx * np.arange(z.size), road.x.attrs))


def _to_uniform(x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, float]:
    """Put a profile on a uniform grid of its median spacing.

    Rows missing from an otherwise regular file (gaps of whole samples) become NaN; a really
    irregular profile is linearly interpolated (a grid point between two NaN samples stays NaN).
    """
    dx = float(np.median(np.diff(x)))
    idx = np.rint((x - x[0]) / dx).astype(int)
    if np.max(np.abs(x - x[0] - idx * dx)) < 0.1 * dx and np.all(np.diff(idx) > 0):
        out = np.full(idx[-1] + 1, np.nan)
        out[idx] = z
        return out, dx
    grid = x[0] + dx * np.arange(int(np.floor((x[-1] - x[0]) / dx)) + 1)
    valid = np.isfinite(z)
    out = np.interp(grid, x[valid], z[valid])
    # grid points whose bracketing original samples include a drop-out are drop-outs too
    j = np.clip(np.searchsorted(x, grid), 1, x.size - 1)
    near_gap = ~valid[j - 1] | ~valid[j]
    exact = np.isclose(grid, x[j - 1]) & valid[j - 1] | np.isclose(grid, x[j]) & valid[j]
    out[near_gap & ~exact] = np.nan
    return out, dx


def recipe_sha256(text: str) -> str:
    """sha256 of a recipe's TOML text (the ``sha256`` attribute of a generated road).

    Parameters
    ----------
    text : str
        The recipe as TOML.

    Returns
    -------
    str
        Hex digest.
    """
    return hashlib.sha256(text.encode("utf-8")).hexdigest()

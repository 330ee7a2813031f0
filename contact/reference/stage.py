"""The reference stage: the road window at the scan's own resolution, rigid contact -> reference.nc.

Every road sample of the window is a contact element (the pixel: square, of the scan's spacing),
the tread is the same layer as the model's (static modulus, thickness, Poisson ratio, base), and
the contact is the rigid formulation (no springs: closed or open per pixel) solved by constrained
conjugate gradients on an FFT operator (:mod:`contact.solver.fullres`) with the static element
Green's functions built directly (:mod:`tread_model.static`). This is the problem the paper's
interfacial springs (sec. 2.6) stand in for; a finer scan resolves more of it.

Loading: the approach ramp of ``[contact] max_approach`` / ``approach_steps`` (displacement
control; ``delta = 0`` when the highest sample first touches, the datum of the springs model), or
the total forces of ``[reference] loads`` (force control). Pressure maps are solved at
``[reference] map_loads`` by force control.

reference.nc: dim ``step``: ``approach``, ``total_force``, ``contact_stiffness`` (tangent, from
the converged contact set), ``active_elements`` (pixels in contact), ``contact_area``
(pixels x pixel area), ``iterations``; ``element_force(step, y, x)`` [N] (float32, compressed:
most pixels carry nothing) on the scan's own grid (``x``, ``y`` the sample centres); dim
``map_load``: ``pressure(map_load, y, x)`` [Pa], ``map_approach``, ``map_area``. Attribute
``formulation = "rigid"``.

The window is the model's limit: a load that pushes contact to the window's edge is carried by a
window too small for it (outside, the road is absent). That is warned about once per solve,
naming the total forces (:class:`ReferenceWarning`), not refused; ``at_edge(step)`` and
``map_at_edge(map_load)`` record it for every load.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import xarray as xr

from tyreroad.config import dumps_toml
from tyreroad.contact.config import ContactConfig, RoadConfig
from tyreroad.contact.reference.config import ReferenceConfig
from tyreroad.contact.road.windows import check_window
from tyreroad.contact.solver import fullres
from tyreroad.contact.solver.loading import ramp_approaches
from tyreroad.errors import InputError
from tyreroad.ncio import global_attrs, var_attrs
from tyreroad.threads import with_pinned_threads
from tyreroad.tread_model import static
from tyreroad.tread_model.config import GridConfig, TreadConfig
from tyreroad.tread_model.tread import Tread

REQUIRED = (
    "approach",
    "total_force",
    "contact_stiffness",
    "active_elements",
    "element_force",
    "contact_area",
)
# |dx - dy| / dx above which a scan's pixels are not square.
SQUARE_TOLERANCE = 1e-6

REFERENCES = (
    "Polonsky I.A., Keer L.M. (1999) A numerical method for solving rough contact problems "
    "based on the multi-level multi-summation and conjugate gradient techniques. Wear 231, "
    "206-219. doi:10.1016/S0043-1648(99)00113-1",
    "Liu S., Wang Q., Liu G. (2000) A versatile method of discrete convolution and FFT (DC-FFT) "
    "for contact analyses. Wear 243, 101-111. doi:10.1016/S0043-1648(00)00427-0",
    "Love A.E.H. (1929) Phil. Trans. R. Soc. A 228, 377-420. doi:10.1098/rsta.1929.0009",
)


class ReferenceWarning(UserWarning):
    """The reference solution is at a limit of its window (contact at the window's edge)."""


def window_heights(
    road: xr.DataArray, origin, grid: GridConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The window's road samples ``z`` (ny_s, nx_s) [m], their centres ``x``, ``y`` [m] and the
    pixel size [m]. InputError for a window outside or larger than the scan, or a scan whose
    spacing differs between x and y (the pixel must be square for the element kernel).

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m] with ``resolution_x``, ``resolution_y`` attrs.
    origin
        Lower-left corner (x0, y0) of the window [m].
    grid : GridConfig
        The ``[grid]`` section: the window is ``elements * element_size``.
    """
    dx = float(road.attrs.get("resolution_x", np.median(np.diff(road["x"].values))))
    dy = float(road.attrs.get("resolution_y", np.median(np.diff(road["y"].values))))
    if abs(dx - dy) > SQUARE_TOLERANCE * dx:
        raise InputError(
            f"the road scan's spacing differs between x ({dx:.6g} m) and y ({dy:.6g} m); the "
            "full-resolution reference needs square pixels",
            "resample the scan to one spacing (e.g. with SurfaceTopography's interpolation) "
            "before 'tyreroad reference'",
        )
    extent = (grid.nx * grid.element_size, grid.ny * grid.element_size)
    sy, sx = check_window(road, origin, extent)
    z = np.asarray(road.values[sy, sx], dtype=float)
    return z, road["x"].values[sx], road["y"].values[sy], dx


def _edge_contact(contact: np.ndarray) -> bool:
    return bool(
        contact[0].any() or contact[-1].any() or contact[:, 0].any() or contact[:, -1].any()
    )


def edge_message(forces: list[float], where: str = "") -> str:
    """The warning for contact at the window's edge, naming the total forces [N] (and
    ``where``, e.g. the positions) at which it happens.

    Parameters
    ----------
    forces : list[float]
        Total forces [N] whose contact set reaches the edge.
    where : str
        What else names the cases (prefixed to the forces).
    """
    if where:
        at = where
    elif len(forces) > 4:  # a ramp: the range, not every step
        at = f"at {len(forces)} total forces from {min(forces):.4g} to {max(forces):.4g} N"
    else:
        at = "at " + ", ".join(f"{f:.4g}" for f in forces) + " N"
    return (
        f"the full-resolution contact reaches the edge of the window {at}: beyond it the road "
        "is absent, so the window carries this load only as an island would (the model's "
        "limit); fix: enlarge the window ([grid] elements) or lower [contact] max_approach / "
        "the loads"
    )


@with_pinned_threads
def compute_reference(
    road: xr.DataArray,
    road_cfg: RoadConfig,
    grid: GridConfig,
    tread: TreadConfig,
    contact_cfg: ContactConfig,
    reference_cfg: ReferenceConfig,
    progress: Callable[[int, int, str], None] | None = None,
    base_dir: Path | None = None,
) -> xr.Dataset:
    """reference.nc of the window of ``road`` (module doc).

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m] (``contact.road.windows.load_road``).
    road_cfg, grid, tread, contact_cfg, reference_cfg : Section
        The ``[road]``, ``[grid]``, ``[tread]``, ``[contact]`` and ``[reference]`` sections.
    progress : callable, optional
        ``progress(done, total, what)``.
    base_dir : Path, optional
        Unused: paths in a config read by ``load_config`` are absolute already (kept for the
        stage functions' common signature).

    Returns
    -------
    xr.Dataset
        reference.nc (module doc).
    """
    timings: dict[str, float] = {}
    start = time.perf_counter()
    z, x, y, pixel = window_heights(road, road_cfg.origin, grid)
    ny, nx = z.shape
    youngs = Tread.from_config(tread).static_modulus
    nu, h, base = tread.poisson_ratio, tread.thickness, tread.base
    if reference_cfg.periodic:
        if base == "halfspace":
            raise InputError(
                "[reference] periodic = true needs a layer: the half-space has no periodic static "
                "response (the image sum of 1/r diverges)",
                "set [tread] base = 'bonded' or 'sliding', or periodic = false",
            )
        kernel = static.periodic_static_greens(pixel, nx, ny, youngs, nu, h, base)
    else:
        kernel = static.static_element_greens(pixel, nx, ny, youngs, nu, h, base)
    timings["greens"] = time.perf_counter() - start
    start = time.perf_counter()
    operator = fullres.FFTOperator(kernel, (ny, nx), periodic=reference_cfg.periodic)
    timings["plan"] = time.perf_counter() - start
    tol, maxit = reference_cfg.tolerance, reference_cfg.max_iterations

    if reference_cfg.loads is not None:
        controls = [("load", float(f)) for f in reference_cfg.loads]
    else:
        approaches = ramp_approaches(contact_cfg.max_approach, contact_cfg.approach_steps)
        controls = [("approach", float(d)) for d in approaches]
    total = len(controls) + len(reference_cfg.map_loads)
    rows: dict[str, list] = {
        k: [] for k in ("approach", "force", "stiffness", "active", "its", "edge")
    }
    fields = []
    previous = None
    start = time.perf_counter()
    for i, (kind, value) in enumerate(controls):
        sol = fullres.constrained_cg(
            operator, z, start=previous, tolerance=tol, max_iterations=maxit, **{kind: value}
        )
        stiffness = np.nan
        if reference_cfg.stiffness:
            # from zero: the previous step's increments, on another set, start no better
            # (measured: 29-38 products from zero, 29-42 from them, at a tolerance of 1e-6)
            stiffness, _ = fullres.closed_set_stiffness(operator, sol.contact, tol, maxit)
        previous = sol.force if sol.total_force > 0 else previous
        rows["approach"].append(sol.approach)
        rows["force"].append(sol.total_force)
        rows["stiffness"].append(stiffness)
        rows["active"].append(int(sol.contact.sum()))
        rows["its"].append(sol.iterations)
        rows["edge"].append(_edge_contact(sol.contact))
        fields.append(sol.force.astype(np.float32))
        if progress:
            progress(i + 1, total, "reference")
    timings["curve"] = time.perf_counter() - start
    maps, map_approach, map_area, map_edge = [], [], [], []
    start = time.perf_counter()
    for j, load in enumerate(reference_cfg.map_loads):
        sol = fullres.constrained_cg(
            operator, z, load=float(load), start=previous, tolerance=tol, max_iterations=maxit
        )
        map_edge.append(_edge_contact(sol.contact))
        maps.append((sol.force / pixel**2).astype(np.float32))
        map_approach.append(sol.approach)
        map_area.append(sol.contact.sum() * pixel**2)
        if progress:
            progress(len(controls) + j + 1, total, "reference")
    timings["maps"] = time.perf_counter() - start
    if reference_cfg.periodic:  # a periodic cell has no edge
        rows["edge"] = [False] * len(rows["edge"])
        map_edge = [False] * len(map_edge)
    edge = any(rows["edge"]) or any(map_edge)
    if edge:
        at = [f for f, e in zip(rows["force"], rows["edge"], strict=True) if e]
        at += [float(f) for f, e in zip(reference_cfg.map_loads, map_edge, strict=True) if e]
        warnings.warn(edge_message(sorted(set(at))), ReferenceWarning, stacklevel=2)
    area = np.asarray(rows["active"], float) * pixel**2
    step_dims = ("step",)
    data = {
        "approach": (step_dims, np.asarray(rows["approach"]), var_attrs("m", "approach")),
        "total_force": (step_dims, np.asarray(rows["force"]), var_attrs("N", "total force")),
        "contact_stiffness": (
            step_dims,
            np.asarray(rows["stiffness"]),
            var_attrs("N m-1", "tangent contact stiffness 1^T G_cc^-1 1 of the contact set"),
        ),
        "active_elements": (
            step_dims,
            np.asarray(rows["active"], np.int32),
            var_attrs("1", "pixels (road samples) in contact"),
        ),
        "contact_area": (step_dims, area, var_attrs("m2", "real contact area")),
        "iterations": (
            step_dims,
            np.asarray(rows["its"], np.int32),
            var_attrs("1", "constrained conjugate-gradient iterations"),
        ),
        "at_edge": (
            step_dims,
            np.asarray(rows["edge"], np.int8),
            var_attrs("1", "1 where the contact set reaches the window's edge"),
        ),
        "element_force": (
            ("step", "y", "x"),
            np.asarray(fields, np.float32).reshape(len(fields), ny, nx),
            var_attrs("N", "contact force of each road sample (pixel)"),
        ),
    }
    if maps:
        data["pressure"] = (
            ("map_load", "y", "x"),
            np.asarray(maps, np.float32),
            var_attrs("Pa", "contact pressure at the map load"),
        )
        data["map_approach"] = (
            ("map_load",),
            np.asarray(map_approach),
            var_attrs("m", "approach at the map load"),
        )
        data["map_area"] = (
            ("map_load",),
            np.asarray(map_area),
            var_attrs("m2", "real contact area at the map load"),
        )
        data["map_at_edge"] = (
            ("map_load",),
            np.asarray(map_edge, np.int8),
            var_attrs("1", "1 where the contact set at the map load reaches the window's edge"),
        )
    coords = {
        "step": ("step", np.arange(len(fields)), var_attrs("1", "solved step")),
        "x": ("x", np.asarray(x, float), var_attrs("m", "road sample centre x")),
        "y": ("y", np.asarray(y, float), var_attrs("m", "road sample centre y")),
        "map_load": (
            "map_load",
            np.asarray(reference_cfg.map_loads, float),
            var_attrs("N", "total force of the pressure map"),
        ),
    }
    ds = xr.Dataset(data, coords=coords)
    config_toml = dumps_toml(
        {
            "tread": tread.to_dict(),
            "grid": grid.to_dict(),
            "road": road_cfg.to_dict(),
            "contact": contact_cfg.to_dict(),
            "reference": reference_cfg.to_dict(),
        }
    )
    ds.attrs.update(
        global_attrs(
            "reference",
            config_toml,
            inputs={"road": str(road.attrs.get("sha256", "unknown"))},
            references=REFERENCES,
            title="tyreroad full-resolution rigid contact of the road window",
        )
    )
    ds.attrs.update(
        formulation="rigid",
        element_size=pixel,
        thickness=h,
        poisson_ratio=nu,
        base=base,
        youngs_modulus=youngs,
        origin_x=float(road_cfg.origin[0]),
        origin_y=float(road_cfg.origin[1]),
        periodic=int(reference_cfg.periodic),
        tolerance=tol,
        edge_contact=int(edge),
        fft_threads=operator.threads,
        seconds_greens=timings["greens"],
        seconds_plan=timings["plan"],
        seconds_curve=timings["curve"],
        seconds_maps=timings["maps"],
        method=(
            "static element Green's functions built directly (Love's rectangle; layer: "
            "closed-form split and banded wavenumber sum); constrained conjugate gradients "
            "(Polonsky & Keer) on a zero-padded FFT operator (FFTW)"
        ),
    )
    return ds


def read_reference(path: str | Path) -> xr.Dataset:
    """Read and validate a reference.nc against :data:`tyreroad.schema.REFERENCE` and its
    integrity (:func:`tyreroad.integrity.reference_problems`: finite values, non-negative forces,
    a monotone force-approach curve).

    Parameters
    ----------
    path : str | Path
        A reference.nc.

    Returns
    -------
    xarray.Dataset
        The dataset, loaded.

    Raises
    ------
    DatasetError
        The file is unreadable, does not follow the schema or fails an integrity check.
    """
    from tyreroad.integrity import require
    from tyreroad.schema import REFERENCE, read_dataset

    return require(read_dataset(path, REFERENCE), "reference", path)

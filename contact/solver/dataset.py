"""contact.nc: the contact stage (greens.nc + springs.nc + loading), its checks and its dataset."""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import xarray as xr

from tyreroad.contact.config import ContactConfig
from tyreroad.contact.interface.laws import SpringLaw
from tyreroad.contact.solver.drivers import SolverSettings, Trace, run_static, run_time
from tyreroad.contact.solver.loading import loading_from_config
from tyreroad.contact.solver.operator import Compliance
from tyreroad.errors import DatasetError, SolverError
from tyreroad.ncio import global_attrs, sha256_file
from tyreroad.schema import CONTACT, read_dataset
from tyreroad.threads import with_pinned_threads

CONTACT_VARIABLES = tuple(
    name for name in CONTACT.required_variables if not CONTACT[name].coordinate
)  # the schema: tyreroad.schema.CONTACT


# --- datasets -----------------------------------------------------------------------------------
def central_kernel(kernel: np.ndarray, ny: int, nx: int) -> np.ndarray:
    """The offsets (2 ny - 1, 2 nx - 1) around zero of a kernel on a larger centred offset grid
    (last two axes).

    Parameters
    ----------
    kernel : ndarray (..., 2 Ky - 1, 2 Kx - 1)
        Kernel on centred offsets.
    ny, nx : int
        Element grid of the solve (ny <= Ky, nx <= Kx).
    """
    cy = (kernel.shape[-2] - 1) // 2
    cx = (kernel.shape[-1] - 1) // 2
    return kernel[..., cy - (ny - 1) : cy + ny, cx - (nx - 1) : cx + nx]


def _source(ds: xr.Dataset, name: str) -> str:
    return str(ds.encoding.get("source", f"the {name} dataset"))


def _springs_modulus_frequency(springs: xr.Dataset) -> float:
    if "modulus_frequency" in springs.attrs:
        return float(springs.attrs["modulus_frequency"])
    try:
        cfg = tomllib.loads(springs.attrs.get("config", ""))
        return float(cfg.get("springs", {}).get("modulus_frequency", 0.0))
    except (tomllib.TOMLDecodeError, TypeError, ValueError):
        return 0.0


def check_compatible(greens: xr.Dataset, springs: xr.Dataset) -> None:
    """Raise :class:`DatasetError` unless ``springs`` was built on the same elements and tread as
    ``greens`` and its window fits the Green's offsets.

    Parameters
    ----------
    greens : xarray.Dataset
        greens.nc.
    springs : xarray.Dataset
        springs.nc.
    """
    gname, sname = _source(greens, "greens"), _source(springs, "springs")
    for key in ("element_size", "thickness", "poisson_ratio", "base"):
        if key not in greens.attrs or key not in springs.attrs:
            where = gname if key not in greens.attrs else sname
            raise DatasetError(
                f"{where} lacks the attribute {key!r}", "recreate it with this tyreroad version"
            )

    def differ(a, b) -> bool:
        if isinstance(a, str) or isinstance(b, str):
            return str(a) != str(b)
        return abs(float(a) - float(b)) > 1e-9 * max(abs(float(a)), abs(float(b)))

    if differ(greens.attrs["element_size"], springs.attrs["element_size"]):
        raise DatasetError(
            f"element size differs: {gname} has {greens.attrs['element_size']} m, {sname} has "
            f"{springs.attrs['element_size']} m",
            "build both with the same [grid] element_size",
        )
    ny, nx = springs.sizes["y"], springs.sizes["x"]
    oy, ox = greens.sizes["offset_y"], greens.sizes["offset_x"]
    if 2 * ny - 1 > oy or 2 * nx - 1 > ox:
        raise DatasetError(
            f"the springs window of {nx} x {ny} elements ({sname}) needs {2 * nx - 1} x "
            f"{2 * ny - 1} offsets, but {gname} has only {ox} x {oy}",
            "compute the Green's functions for at least as many [grid] elements as the springs",
        )
    for key in ("thickness", "poisson_ratio", "base"):
        if differ(greens.attrs[key], springs.attrs[key]):
            raise DatasetError(
                f"the springs were built for another tread: {key} = {greens.attrs[key]} in "
                f"{gname} but {springs.attrs[key]} in {sname}",
                "rebuild springs.nc with the [tread] of the Green's functions "
                "('tyreroad springs CONFIG --greens greens.nc')",
            )
    if (
        "youngs_modulus" in springs.attrs
        and "youngs_modulus_static" in greens.attrs
        and _springs_modulus_frequency(springs) == 0.0
        and differ(greens.attrs["youngs_modulus_static"], springs.attrs["youngs_modulus"])
    ):
        raise DatasetError(
            f"the springs used E = {springs.attrs['youngs_modulus']} Pa ({sname}) but the tread's "
            f"static modulus is {greens.attrs['youngs_modulus_static']} Pa ({gname})",
            "rebuild springs.nc with the [tread.modulus] of the Green's functions, or set "
            "[springs] modulus_frequency if another modulus is intended",
        )


def _hash(ds: xr.Dataset) -> str:
    source = ds.encoding.get("source")
    if source and Path(source).exists():
        return sha256_file(source)
    import hashlib

    return hashlib.sha256(
        (ds.attrs.get("config", "") + ds.attrs.get("input_sha256", "")).encode()
    ).hexdigest()


def trace_dataset(
    trace: Trace,
    shape: tuple[int, int],
    x: np.ndarray,
    y: np.ndarray,
    cfg: ContactConfig,
    inputs: dict[str, str] | None = None,
) -> xr.Dataset:
    """contact.nc from a run's recorded steps.

    Parameters
    ----------
    trace : Trace
        The recorded steps.
    shape : (ny, nx)
        Element grid.
    x, y : ndarray
        Element centres [m].
    cfg : ContactConfig
        The contact stage's config (stored as attributes).
    inputs : dict
        sha256 of the input datasets.
    """
    a = trace.arrays()
    n = len(trace)
    ny, nx = shape
    coords = {
        "step": CONTACT.variable("step", np.arange(n)),
        "y": CONTACT.variable("y", np.asarray(y, float)),
        "x": CONTACT.variable("x", np.asarray(x, float)),
    }
    variables = {
        "approach": a["approach"],
        "total_force": a["total_force"],
        "contact_stiffness": a["contact_stiffness"],
        "active_elements": a["active_elements"].astype("int32"),
        "iterations": a["iterations"].astype("int32"),
        "residual": a["residual"],
        "saturated_elements": a["saturated_elements"].astype("int32"),
    }
    if a["element_force"].size:
        variables["element_force"] = a["element_force"].reshape(n, ny, nx)
        variables["compression"] = a["compression"].reshape(n, ny, nx)
    if a["time"].size:
        variables["time"] = a["time"]
    data = {name: CONTACT.variable(name, values) for name, values in variables.items()}
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        global_attrs(
            "contact",
            cfg.to_toml(),
            inputs=inputs or {},
            references=[
                "M. Hintermueller, K. Ito, K. Kunisch, SIAM J. Optim. 13 (2002) 865-888, "
                "doi:10.1137/S1052623401383558 (primal-dual active set, rigid formulation)"
            ],
        )
    )
    ds.attrs["formulation"] = cfg.formulation
    ds.attrs["method"] = cfg.method
    ds.attrs["loading"] = cfg.loading if cfg.loading == "ramp" else f"history:{cfg.history}"
    return ds


# one BLAS thread (tyreroad.threads): the dense Cholesky and triangular solves of a window are
# small, and a pool of one thread per core waits for shared cores (a test module's static
# curves 157 s against 13 s at load ~5)
@with_pinned_threads
def compute_contact(
    greens: xr.Dataset,
    springs: xr.Dataset,
    cfg: ContactConfig,
    progress: Callable[[int, int, str], None] | None = None,
    base_dir: Path | None = None,
    law: SpringLaw | None = None,
) -> xr.Dataset:
    """Solve the contact of the tread (greens.nc) on the road window (springs.nc) under the
    loading of ``cfg``; returns the contact.nc dataset. Raises :class:`DatasetError` for
    incompatible inputs and :class:`SolverError` (with the partial dataset) on failure.

    ``base_dir``, if given, is the folder a relative ``history_file`` is taken from
    (:meth:`tyreroad.config.Section.resolve_paths`; a config read by ``load_config`` is
    resolved already); ``law`` overrides the springs' laws
    (default ``contact.springs.SpringLaws.from_dataset(springs)``).

    Parameters
    ----------
    greens : xarray.Dataset
        greens.nc.
    springs : xarray.Dataset
        springs.nc.
    cfg : ContactConfig
        Formulation, method, loading and solver settings.
    progress : callable or None
        progress(done, total, label).
    base_dir : Path or None
        Directory against which a relative ``history_file`` resolves.
    law : SpringLaw or None
        Interfacial laws replacing the dataset's.
    """
    check_compatible(greens, springs)
    if "thickness" in greens.attrs and greens.attrs.get("base") != "halfspace":
        from tyreroad.contact.config import check_approach

        check_approach(cfg, float(greens.attrs["thickness"]), "the tread of the datasets")
    ny, nx = springs.sizes["y"], springs.sizes["x"]
    shape = (ny, nx)
    z1 = np.asarray(springs["z_max"].transpose("y", "x").values, float).ravel()
    if not np.all(np.isfinite(z1)):
        raise DatasetError(f"{_source(springs, 'springs')}: z_max holds NaN", "recreate it")
    dt = 1.0 / float(greens.attrs["sampling_frequency"])
    if cfg.formulation == "rigid":
        law = None
    elif law is None:
        from tyreroad.contact.interface.laws import SpringLaws

        law = SpringLaws.from_dataset(springs)
    g_static = central_kernel(
        np.asarray(greens["g_static"].transpose("offset_y", "offset_x").values, float), ny, nx
    )
    static = Compliance(g_static, shape)
    settings = SolverSettings(
        cfg.formulation,
        cfg.tolerance,
        cfg.max_iterations,
        True,
        True,
        cfg.saturation,
        predictor=cfg.predictor,
    )
    if cfg.method != "static":
        from tyreroad.tread_model.greens import require_time_records

        require_time_records(greens, f"[contact] method = {cfg.method!r}")
    ng = greens.sizes.get("time", 0)
    if base_dir is not None:
        cfg = cfg.resolve_paths(base_dir)
    loading = loading_from_config(cfg, dt, ng)
    inputs = {"greens": _hash(greens), "springs": _hash(springs)}
    try:
        if cfg.method == "static":
            trace = run_static(static, z1, loading.approach, law, settings, progress, loading.time)
        else:
            g = central_kernel(
                np.asarray(greens["g"].transpose("time", "offset_y", "offset_x").values, float),
                ny,
                nx,
            )
            trace = run_time(
                g,
                dt,
                z1,
                shape,
                loading,
                law,
                settings,
                static,
                cfg.history_kernel,
                {"block": min(cfg.history_block, ng)}
                if cfg.history_kernel == "spectral" and cfg.history_block
                else None,
                progress,
            )
    except SolverError as err:
        if isinstance(err.partial, Trace):
            err.partial = trace_dataset(
                err.partial, shape, springs["x"].values, springs["y"].values, cfg, inputs
            )
        raise
    return trace_dataset(trace, shape, springs["x"].values, springs["y"].values, cfg, inputs)


def read_contact(path: str | Path) -> xr.Dataset:
    """Read and validate a contact.nc against :data:`tyreroad.schema.CONTACT` (variables, dims,
    units, the ``formulation`` attribute); :class:`DatasetError` otherwise.

    Parameters
    ----------
    path : str or Path
        A contact.nc file.
    """
    from tyreroad.integrity import require

    return require(read_dataset(path, CONTACT), "contact", path)


def saturation_note(ds: xr.Dataset) -> str | None:
    """A warning for the user when springs ran past the end of their tabulated law (springs.nc
    ``saturation_fraction`` of ``z_max - z_min``), where the law is only a linear continuation;
    None when no element saturated. The CLI and ``tyreroad run`` print it.

    Parameters
    ----------
    ds : xarray.Dataset
        A contact.nc dataset.
    """
    if "saturated_elements" not in ds:
        return None
    counts = np.asarray(ds["saturated_elements"].values)
    if counts.size == 0 or counts.max() <= 0:
        return None
    first = int(np.argmax(counts > 0))
    return (
        f"{int(counts.max())} spring(s) were compressed beyond the end of their law (first at "
        f"approach {float(ds['approach'].values[first]) * 1e6:.4g} um); there the law continues "
        "linearly with its last stiffness, so forces beyond that point are an extrapolation: "
        "lower [contact] max_approach, or set [contact] saturation = 'error' to stop there"
    )

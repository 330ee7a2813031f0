"""netCDF conventions shared by greens.nc, springs.nc and contact.nc (docs/design.md, "Datasets").

Every dataset is CF-style: each variable carries ``units`` and ``long_name``; global attributes
carry ``tyreroad_kind`` (which stage made it), ``source`` (package and version), ``history``,
``config`` (the stage's config as TOML text), ``input_sha256`` (TOML table of input name ->
sha256) and ``references``. Files are written atomically: to a temporary file in the target
folder, fsynced, then renamed, so an interrupted run never leaves a half-written dataset under the
final name.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import hashlib
import os
import tempfile
import tomllib
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from tyreroad import REFERENCE, __version__
from tyreroad.errors import DatasetError, InputError

# Refuse to start writing onto a filesystem with less space than this [B]: the smallest
# dataset tyreroad writes is ~20 kB; netCDF/HDF5 reports a full disk only as "HDF error".
MIN_FREE_SPACE = 1 << 20

KINDS = ("greens", "springs", "contact", "road", "rolling", "reference")


def sha256_file(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """Hex sha256 of a file's bytes.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    chunk : int, optional
        Bytes read at a time.

    Returns
    -------
    str
        The digest.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            digest.update(block)
    return digest.hexdigest()


def global_attrs(
    kind: str,
    config_toml: str,
    inputs: Mapping[str, str] | None = None,
    references: Iterable[str] = (),
    title: str | None = None,
) -> dict[str, str]:
    """Global attributes for a dataset made by a stage.

    Parameters
    ----------
    kind : str
        The stage's dataset kind (``"greens"``, ``"springs"``, ``"contact"``, ...).
    config_toml : str
        The TOML of the config sections the stage read.
    inputs : Mapping, optional
        Input name -> sha256 (use :func:`sha256_file`).
    references : iterable of str, optional
        Literature beyond the paper.
    title : str, optional
        The dataset's title.

    Returns
    -------
    dict
        ``Conventions``, ``title``, ``tyreroad_kind``, ``source``, ``history``, ``config``,
        ``input_sha256``, ``references``.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown dataset kind {kind!r}")
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    refs = [REFERENCE, *references]
    input_lines = "\n".join(f'"{k}" = "{v}"' for k, v in sorted((inputs or {}).items()))
    return {
        "Conventions": "CF-1.8",
        "title": title or f"tyreroad {kind} dataset",
        "tyreroad_kind": kind,
        "source": f"tyreroad {__version__}",
        "history": f"{now} created by tyreroad {__version__} ({kind} stage)",
        "config": config_toml,
        "input_sha256": input_lines,
        "references": "\n".join(refs),
    }


def input_hashes(ds: xr.Dataset) -> dict[str, str]:
    """The ``input_sha256`` attribute of a dataset as a dict.

    Parameters
    ----------
    ds : xarray.Dataset
        A tyreroad dataset.

    Returns
    -------
    dict
        Input name -> sha256; empty when the attribute is absent.
    """
    text = ds.attrs.get("input_sha256", "")
    return dict(tomllib.loads(text)) if text else {}


def _check_cf(ds: xr.Dataset) -> None:
    missing = [
        name
        for name in list(ds.data_vars) + list(ds.coords)
        if "units" not in ds[name].attrs or "long_name" not in ds[name].attrs
    ]
    if missing:
        raise ValueError(f"variables without units/long_name: {missing}")


def check_output_path(path: str | os.PathLike, inputs: Iterable = ()) -> Path:
    """Fail early, before any computation, when ``path`` cannot be written as a file.

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    inputs : iterable of path-like
        The command's own input files (None entries ignored): ``path`` may not be one of them.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    tyreroad.errors.InputError
        When ``path`` is a directory, names one of ``inputs`` (it would be overwritten), its
        folder cannot be created or written to, or its disk is full.
    """
    path = Path(path)
    for given in inputs:
        if given is None:
            continue
        given = Path(given)
        same = path.resolve() == given.resolve()
        if not same and path.exists() and given.exists():
            same = os.path.samefile(path, given)
        if same:
            raise InputError(
                f"the output {path} is also an input of this command ({given}): writing it "
                "would destroy the input",
                "give -o a different file name",
            )
    if path.is_dir():
        raise InputError(
            f"output {path} is a directory", f"give a file name, e.g. -o {path / 'out.nc'}"
        )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"cannot create the output folder {path.parent} ({exc.strerror})",
            "choose an output path in a folder you can write to",
        ) from None
    if not os.access(path.parent, os.W_OK) or _read_only_mount(path.parent):
        raise InputError(
            f"the output folder {path.parent} is not writable",
            "choose an output path in a folder you can write to",
        )
    try:
        st = os.statvfs(path.parent)
        free = st.f_bavail * st.f_frsize
    except (OSError, AttributeError):
        free = None
    if free is not None and free < MIN_FREE_SPACE:
        raise InputError(
            f"cannot write {path}: the disk is full ({free} bytes free on {path.parent})",
            "free space on that disk, or write elsewhere (-o / --out / --cache-dir)",
        )
    return path


def _read_only_mount(folder: Path) -> bool:
    """Whether ``folder`` sits on a read-only filesystem (``access`` says so for root too, but a
    bind mount can hide it; statvfs is the filesystem's own word)."""
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):
        return False


def _disk_full(folder: Path, exc: BaseException) -> bool:
    """Whether a failed write was (most likely) a full disk: ENOSPC, or the HDF5 library's
    generic "NetCDF: HDF error" while the filesystem has (almost) no space left."""
    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return True
    if "HDF error" in str(exc) or isinstance(exc, OSError | RuntimeError):
        try:
            st = os.statvfs(folder)
        except OSError:
            return False
        return st.f_bavail * st.f_frsize < 1 << 20
    return False


def _write_failed(path: Path, exc: BaseException) -> InputError | None:
    """The user's error for a write that failed for a reason outside the program."""
    if _disk_full(path.parent, exc):
        return InputError(
            f"cannot write {path}: the disk is full (no space left on {path.parent})",
            "free space on that disk, or write elsewhere (-o / --out / --cache-dir)",
        )
    if isinstance(exc, PermissionError):
        return InputError(
            f"cannot write {path}: permission denied",
            "choose an output path in a folder you can write to",
        )
    return None


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success fsync it and rename it onto ``path``.

    On any exception (including KeyboardInterrupt) the temporary file is removed and an existing
    ``path`` is left untouched, so readers never see a half-written file under the final name.

    Parameters
    ----------
    path : str or os.PathLike
        The final file.

    Yields
    ------
    Path
        The temporary file to write.
    """
    path = check_output_path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise (_write_failed(path, exc) or exc) from None
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        # mkstemp creates 0600; give the file the permissions a plain open() would have.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
        _fsync_folder(path.parent)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        error = _write_failed(path, exc) if isinstance(exc, Exception) else None
        if error is not None:
            raise error from None
        raise


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable (POSIX); a no-op where folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write a text file atomically (see :func:`atomic_output`).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    text : str
        Its content (UTF-8).

    Returns
    -------
    Path
        ``path``.
    """
    with atomic_output(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_dataset(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write a dataset to netCDF atomically (see :func:`atomic_output`).

    Checks first that every variable has ``units`` and ``long_name``.

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset.
    path : str or os.PathLike
        The file.

    Returns
    -------
    Path
        The final path.

    Raises
    ------
    ValueError
        For a variable without ``units`` or ``long_name``.
    OSError
        When the file cannot be written (nothing is left under ``path`` then).
    """
    _check_cf(ds)
    encoding = {
        name: {"zlib": True, "complevel": 1}
        for name, var in ds.data_vars.items()
        if var.dtype.kind in "fiu" and var.size > 1024
    }
    with atomic_output(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    return Path(path)


def open_dataset(
    path: str | os.PathLike,
    kind: str | None = None,
    required: Iterable[str] = (),
    allow_undeclared: bool = False,
    nan_allowed: Iterable[str] = (),
) -> xr.Dataset:
    """Read a tyreroad dataset fully into memory and check its kind and required variables.

    Parameters
    ----------
    path : str or os.PathLike
        The netCDF file.
    kind : str, optional
        The expected ``tyreroad_kind``.
    required : iterable of str, optional
        Variables that must be present.
    allow_undeclared : bool, optional
        Accept a file without a ``tyreroad_kind`` attribute (written by another program) when
        it holds the ``required`` variables.
    nan_allowed : iterable of str, optional
        Required variables in which NaN means "not computed" and is accepted (inf is not).

    Returns
    -------
    xarray.Dataset
        The dataset, loaded (the file is closed).

    Raises
    ------
    tyreroad.errors.InputError
        For a missing file.
    tyreroad.errors.DatasetError
        For a foreign or damaged file, another kind, or missing variables.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file", "check the path")
    try:
        with xr.open_dataset(path, engine="netcdf4") as handle:
            ds = handle.load()
    except Exception as exc:  # netCDF4/HDF5 raise many types for a damaged file
        raise DatasetError(
            f"{path}: not a readable netCDF file ({type(exc).__name__}: {exc})",
            "the file is damaged or truncated; recreate it with the tyreroad stage that made it",
        ) from None
    found = ds.attrs.get("tyreroad_kind")
    if kind is not None and found != kind and not (allow_undeclared and found is None):
        what = f"a tyreroad {found} dataset" if found else "not a tyreroad dataset"
        raise DatasetError(
            f"{path}: expected a {kind} dataset, but this is {what}",
            f"pass a file written by 'tyreroad {_stage_command(kind)}'",
        )
    absent = [name for name in required if name not in ds.variables]
    if absent:
        raise DatasetError(
            f"{path}: {kind or found} dataset lacks {', '.join(absent)}",
            "the file is damaged or from an incompatible version; recreate it",
        )
    for name in required:
        values = ds[name].values
        if name in nan_allowed:  # NaN marks "not computed" there; inf is still damage
            values = values[~np.isnan(values)] if values.dtype.kind == "f" else values
        if values.dtype.kind == "f" and not np.all(np.isfinite(values)):
            raise DatasetError(
                f"{path}: variable {name} holds NaN or inf values",
                "the file is damaged; recreate it",
            )
    return ds


def _stage_command(kind: str) -> str:
    return {"greens": "green", "springs": "springs", "contact": "contact"}.get(kind, kind)


def var_attrs(units: str, long_name: str, **extra: str) -> dict[str, str]:
    """Attributes of one CF variable.

    Parameters
    ----------
    units : str
        UDUNITS-style unit (``"m N-1 s-1"``; ``"1"`` for a ratio).
    long_name : str
        What the variable is.
    **extra : str
        Further attributes.

    Returns
    -------
    dict
        ``units``, ``long_name`` and ``extra``.
    """
    return {"units": units, "long_name": long_name, **extra}

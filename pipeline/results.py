"""Result folders of runs, sweeps and the demo: placing files, figure records, sweep cases.

This is the lowest layer of the pipeline besides the config: it imports nothing of
``tyreroad.pipeline``, so the cache, the stage registry, the runs, the sweeps, the figures and the
demo can all use it without importing each other (the module graph of the package is a DAG; see
``tests/test_pipeline_stages.py``).

- :func:`place_file` puts a cache entry into an output folder (a hard link where possible);
- :func:`recorded_outputs`, :func:`record_outputs` and :func:`figures_once` let a warm rerun know
  that its figures were already drawn from the same results (the stamp: the stage cache keys), so
  it draws nothing and need not even import matplotlib;
- :func:`sweep_cases` splits a combined ``sweep.nc`` back into its cases.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from tyreroad import __version__
from tyreroad.ncio import write_text

FIGURE_FORMATS = 2  # every figure is saved as PNG and PDF (tyreroad.pipeline.plots.FORMATS)


def place_file(source: Path, target: Path) -> Path:
    """Put a copy of ``source`` at ``target`` atomically.

    A hard link when both are on one filesystem (no bytes copied), else a copy; an existing
    ``target`` is replaced.

    Parameters
    ----------
    source : Path
        The file to place (e.g. a cache entry).
    target : Path
        Where it should appear; its folder is created.

    Returns
    -------
    Path
        ``target``.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.exists() and os.path.samefile(source, target):
        # already this very file (a warm rerun): renaming a second link onto it would be a
        # POSIX no-op that leaves the temporary link behind
        return target
    tmp = target.parent / f".{target.name}.{os.getpid()}.link.tmp"
    if tmp.exists():
        tmp.unlink()
    try:
        try:
            os.link(source, tmp)
        except OSError:
            shutil.copy2(source, tmp)
        os.replace(tmp, target)
        if tmp.exists():  # rename onto a link of the same inode does nothing (POSIX)
            tmp.unlink()
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise
    return target


def recorded_outputs(
    out_dir: Path, name: str, stamp: Mapping[str, Any] | None
) -> list[Path] | None:
    """The files recorded under ``name`` in ``out_dir``, if made from the same results.

    Parameters
    ----------
    out_dir : Path
        The folder holding ``figures-<name>.json`` and the figures.
    name : str
        Which record (``"run"``, ``"sweep"``, ``"demo"``).
    stamp : mapping or None
        What the figures are made from (e.g. the stage cache keys); None never matches.

    Returns
    -------
    list of Path or None
        The recorded files when the stamp and the package version are unchanged and every file
        still exists; else None (draw again).
    """
    if stamp is None:
        return None
    path = Path(out_dir) / f"figures-{name}.json"
    try:
        old = json.loads(path.read_text())
        same = old["stamp"] == dict(stamp) and old.get("tyreroad_version") == __version__
        if same and all(Path(p).exists() for p in old["figures"]):
            return [Path(p) for p in old["figures"]]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def record_outputs(
    out_dir: Path, name: str, stamp: Mapping[str, Any] | None, figures: list[Path]
) -> list[Path]:
    """Note which results ``figures`` were made from (see :func:`recorded_outputs`).

    Parameters
    ----------
    out_dir : Path
        The folder for ``figures-<name>.json``.
    name : str
        Which record.
    stamp : mapping or None
        What the figures are made from; None records nothing.
    figures : list of Path
        The files drawn.

    Returns
    -------
    list of Path
        ``figures``.
    """
    if stamp is not None:
        record = {
            "stamp": dict(stamp),
            "tyreroad_version": __version__,  # new code may draw other figures
            "figures": [str(p) for p in figures],
        }
        write_text(Path(out_dir) / f"figures-{name}.json", json.dumps(record, indent=1))
    return figures


def figures_once(
    out_dir: Path,
    name: str,
    stamp: Mapping[str, Any] | None,
    draw: Callable[[], list[Path]],
    log: Callable[[str], None] | None = None,
) -> list[Path]:
    """Call ``draw()`` unless the figures of ``stamp`` are already recorded in ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        The figure folder.
    name : str
        Which record (``"run"``, ``"sweep"``, ``"demo"``).
    stamp : mapping or None
        What the figures are made from (None: always draw, record nothing).
    draw : callable
        Draws the figures and returns their paths (PNG and PDF of each).
    log : callable, optional
        Receives ``figures  up to date`` or ``figures  drew N in s``.

    Returns
    -------
    list of Path
        The figure files.
    """
    out_dir = Path(out_dir)
    log = log or (lambda message: None)
    previous = recorded_outputs(out_dir, name, stamp)
    if previous is not None:
        log("figures  up to date")
        return previous
    start = time.perf_counter()
    figures = draw()
    seconds = time.perf_counter() - start
    log(f"figures  drew {len(figures) // FIGURE_FORMATS} in {seconds:.1f} s ({out_dir})")
    return record_outputs(out_dir, name, stamp, figures)


def sweep_cases(ds: xr.Dataset) -> dict[str, xr.Dataset]:
    """The cases of a combined sweep dataset, each without its NaN padding.

    Parameters
    ----------
    ds : xr.Dataset
        A ``sweep.nc`` (contact results along ``case``; cases with fewer steps are NaN-padded).

    Returns
    -------
    dict of str to xr.Dataset
        Each case by name, with only its finite ``total_force`` [N] steps.
    """
    out = {}
    for name in ds["case"].values:
        case = ds.sel(case=name)
        good = np.isfinite(case["total_force"].values)
        out[str(name)] = case.isel(step=np.nonzero(good)[0])
    return out

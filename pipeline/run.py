"""Staged, cached runs: ``tyreroad run CONFIG --out DIR`` and :func:`run_pipeline`.

The stages and what each reads are declared once in :mod:`tyreroad.pipeline.stages`; for the
three of the paper::

    greens  <- [tread] [grid] [greens]                       (+ a modulus table file, if any)
    springs <- [tread] [grid] [road] [springs] + road file sha256
    contact <- [contact] + the cache keys of greens and springs  (+ a history file, if any)

so a changed road recomputes springs and contact and reuses the Green's functions, and a rerun
with nothing changed executes no stage (:mod:`tyreroad.pipeline.cache`). A run executes the
stages of :meth:`Registry.plan <tyreroad.pipeline.stages.Registry.plan>` in order; tests pass a
registry with small stand-in stages to make failure modes testable.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import xarray as xr

from tyreroad.errors import InputError
from tyreroad.ncio import write_dataset, write_text
from tyreroad.pipeline import stages as stages_module
from tyreroad.pipeline.cache import Cache, resolve_directory
from tyreroad.pipeline.config import Config
from tyreroad.pipeline.results import place_file
from tyreroad.pipeline.stages import (
    Registry,
    draw_figures,
    print_notes,
    run_stage,
    stage_keys,
)
from tyreroad.progress import ProgressCallback

__all__ = ["run_pipeline", "stage_keys"]


# --- running ----------------------------------------------------------------------------------
def _print(message: str) -> None:
    print(message, flush=True)


def run_pipeline(
    config: Config,
    out_dir: str | Path | None,
    cache_dir: str | Path | None = None,
    figures: bool = True,
    progress: ProgressCallback | None = None,
    *,
    stages: Registry | None = None,
    use_cache: bool | None = None,
    log: Callable[[str], None] | None = _print,
) -> dict[str, Any]:
    """Run every stage of ``config`` (greens, springs, contact, ...) through the cache.

    Parameters
    ----------
    config : Config
        The whole config.
    out_dir : str or Path or None
        Gets (hard links where possible) each stage's output (``greens.nc``, ``springs.nc``,
        ``contact.nc``), ``run.json`` and, with ``figures``, ``figures/*.png|pdf``; None leaves
        the results in the cache.
    cache_dir : str or Path, optional
        The cache folder (default: ``[cache] directory``, ``$TYREROAD_CACHE``,
        ``~/.cache/tyreroad``).
    figures : bool
        Draw the stages' figures (skipped when drawn before from the same results).
    progress : callable, optional
        ``progress(done, total, what)`` of the computing stages.
    stages : Registry, optional
        The stages (default :data:`tyreroad.pipeline.stages.REGISTRY`; tests pass stand-ins).
    use_cache : bool, optional
        Default ``[cache] enabled``; without the cache ``out_dir`` is needed.
    log : callable, optional
        One-line messages (stage cached/computed).

    Returns
    -------
    dict
        ``{stage: Path, ..., "figures": [Path, ...], "stages": {stage: {"status":
        "cached"|"computed", "seconds": s, "key": key}}, "cache_dir": Path}``.

    Raises
    ------
    TyreroadError
        For bad input; a failing stage that computed part of its result (a
        :class:`~tyreroad.errors.SolverError` with ``partial``) leaves it in
        ``out_dir/<stage>.partial.nc``.
    """
    registry = stages_module.REGISTRY if stages is None else stages
    log = log or (lambda message: None)
    use_cache = config.cache.enabled if use_cache is None else use_cache
    if out_dir is None and not use_cache:
        raise ValueError("out_dir is needed when the cache is off")
    out = Path(out_dir) if out_dir is not None else None
    directory = resolve_directory(cache_dir, config.cache.directory, config.base_dir)
    if use_cache:
        try:
            directory.mkdir(parents=True, exist_ok=True)
            from tyreroad.ncio import check_output_path

            check_output_path(directory / "greens" / ".probe")
        except InputError as exc:
            raise InputError(
                f"cannot use the cache folder {directory}: {exc.problem}",
                "pass --cache-dir DIR (or [cache] directory, or $TYREROAD_CACHE) naming a "
                "writable folder, or run with --no-cache",
            ) from None
        except OSError as exc:
            raise InputError(
                f"cannot use the cache folder {directory}: {exc.strerror or exc}",
                "pass --cache-dir DIR (or [cache] directory, or $TYREROAD_CACHE) naming a "
                "writable folder, or run with --no-cache",
            ) from None
    cache = Cache(directory, log=log)
    keys = stage_keys(config, registry)
    plan = [registry[name] for name in keys]
    manifest = None
    if out is not None:  # --out holds only the current config's datasets (pipeline.outdir)
        from tyreroad.pipeline.outdir import prepare

        names = {stage.name: stage.output_name for stage in plan}
        manifest = prepare(out, names, {name: keys[name][0] for name in keys}, log)
    result: dict[str, Any] = {"stages": {}, "cache_dir": directory, "figures": []}
    stored: dict[str, Path] = {}  # where each upstream dataset lives (cache entry or out_dir)

    for stage in plan:
        name = stage.name
        key, toml, inputs = keys[name]
        output = out / stage.output_name if out is not None else None
        hit = cache.lookup(name, key) if use_cache else None
        if hit is not None:
            path = hit
            status, seconds = "cached", 0.0
            log(f"{name:<8} cached    ({directory / name / key[:12]}...)")
        else:
            if out is not None:  # a stale result of other inputs must not survive a failure
                output.unlink(missing_ok=True)
                (out / "run.json").unlink(missing_ok=True)
            start = time.perf_counter()
            ds = _compute(stage, registry, stored, config, progress, output)
            seconds = time.perf_counter() - start
            print_notes(stage, ds)
            if use_cache:
                path = cache.store(name, key, ds, toml, inputs)
            else:
                path = write_dataset(ds, output)
            status = "computed"
            log(f"{name:<8} computed  ({seconds:.1f} s)")
        stored[name] = path
        if out is not None and path.parent != out:
            path = place_file(path, output)
        if manifest is not None:
            manifest.record(stage.output_name, name, key, toml)
        result[name] = path
        result["stages"][name] = {"status": status, "seconds": round(seconds, 3), "key": key}

    if out is not None:
        summary = {
            "config": config.section_toml(*registry.sections(plan)),
            "stages": result["stages"],
            "cache_dir": str(directory),
        }
        write_text(out / "run.json", json.dumps(summary, indent=1))
    if figures and out is not None:
        stamp = {s: result["stages"][s]["key"] for s in result["stages"]}
        paths = {stage.name: result[stage.name] for stage in plan}
        result["figures"] = draw_figures(paths, out / "figures", config, stamp, log, registry)
    return result


def _compute(
    stage, registry: Registry, stored: dict[str, Path], config: Config, progress, output
) -> xr.Dataset:
    # Upstream datasets are read only here: a cached stage never needs them.
    upstream = {name: registry[name].read(stored[name]) for name in stage.upstream}
    return run_stage(stage, config, upstream, progress, output)


def check_out_folder(out: Path, inputs=()) -> Path:
    """Refuse, before any work, an ``--out`` that is a file or cannot be written.

    Parameters
    ----------
    out : Path
        ``--out``.
    inputs : iterable of Path
        The command's inputs, which the folder's files may not be.

    Returns
    -------
    Path
        ``out``.
    """
    from tyreroad.ncio import check_output_path

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(
            f"--out {out} is a file, not a folder",
            f"give --out a folder (e.g. --out {out.with_suffix('')}-run); tyreroad writes "
            "greens.nc, springs.nc, contact.nc and figures into it",
        )
    existed = out.exists()
    try:
        check_output_path(out / "run.json", inputs=inputs)
    finally:
        if not existed and out.is_dir():
            out.rmdir()  # only probed: the run makes it again
    return out

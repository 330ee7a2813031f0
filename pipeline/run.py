"""Staged, cached runs: ``tyreroad run CONFIG --out DIR`` and :func:`run_pipeline`.

The three stages (DESIGN.md, "The data flow") each read only their own config sections::

    greens  <- [tread] [grid] [greens]                       (+ a modulus table file, if any)
    springs <- [tread] [grid] [road] [springs] + road file sha256
    contact <- [contact] + the cache keys of greens and springs  (+ a history file, if any)

so a changed road recomputes springs and contact and reuses the Green's functions, and a rerun
with nothing changed executes no stage (:mod:`pipeline.cache`). The stage functions are looked up
through a :class:`Stages` registry; tests substitute small fakes to make failure modes testable.
"""

from __future__ import annotations

import inspect
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import xarray as xr

from tyreroad.errors import InputError, SolverError
from tyreroad.ncio import open_dataset, sha256_file, write_dataset, write_text
from tyreroad.pipeline.cache import (
    Cache,
    place_file,
    recorded_outputs,
    resolve_directory,
    stage_key,
)
from tyreroad.pipeline.config import Config
from tyreroad.progress import ProgressCallback

STAGE_SECTIONS: dict[str, tuple[str, ...]] = {
    "greens": ("tread", "grid", "greens"),
    "springs": ("tread", "grid", "road", "springs"),
    "contact": ("contact",),
}
OUTPUT_NAMES = {"greens": "greens.nc", "springs": "springs.nc", "contact": "contact.nc"}


# --- the stage registry ---------------------------------------------------------------------
def _base_dir(func: Callable, cfg: Config) -> dict[str, Path]:
    """``base_dir=`` for stage functions that resolve relative paths (modulus table, history)."""
    return {"base_dir": cfg.base_dir} if "base_dir" in inspect.signature(func).parameters else {}


def _real_greens(cfg: Config, progress: ProgressCallback | None) -> xr.Dataset:
    from tyreroad.tread_model.greens import compute_greens

    return compute_greens(
        cfg.tread, cfg.grid, cfg.greens, progress=progress, **_base_dir(compute_greens, cfg)
    )


def _real_springs(cfg: Config, progress: ProgressCallback | None) -> xr.Dataset:
    from tyreroad.contact.interface.springs import compute_springs
    from tyreroad.contact.road.windows import load_road

    road = load_road(cfg.road, cfg.base_dir)
    return compute_springs(
        road, cfg.road, cfg.grid, cfg.tread, cfg.springs, progress=progress, base_dir=cfg.base_dir
    )


def _real_contact(
    greens: xr.Dataset, springs: xr.Dataset, cfg: Config, progress: ProgressCallback | None
) -> xr.Dataset:
    from tyreroad.contact.solver.dataset import compute_contact, saturation_note

    ds = compute_contact(
        greens, springs, cfg.contact, progress=progress, **_base_dir(compute_contact, cfg)
    )
    if note := saturation_note(ds):
        print(f"tyreroad: warning: {note}", file=sys.stderr)
    return ds


def _real_read(stage: str, path: Path) -> xr.Dataset:
    if stage == "greens":
        from tyreroad.tread_model.greens import read_greens

        return read_greens(path)
    if stage == "springs":
        from tyreroad.contact.interface.springs import read_springs

        return read_springs(path)
    from tyreroad.contact.solver.dataset import read_contact

    return read_contact(path)


def _real_road_hashes(cfg: Config) -> dict[str, str]:
    """sha256 of the road's source (a file, or the bundled road); a synthetic road's recipe is
    already in the [road] TOML that the springs key hashes."""
    if cfg.road.file is not None:
        path = cfg.resolve(cfg.road.file)
        if not path.exists():
            raise InputError(
                f"road.file = {cfg.road.file!r}: {path} does not exist",
                "check the path (relative paths are relative to the config file's folder), "
                "or remove 'file' to use the bundled road",
            )
        return {"road": sha256_file(path)}
    if cfg.road.synthetic is not None:
        return {}
    from tyreroad.contact.road.windows import bundled_road_path, load_road

    path = bundled_road_path()
    if path.exists():
        return {"road": sha256_file(path)}
    # The bundled file is absent (non-editable install): load_road regenerates it from its
    # recipe and reports that road's sha256.
    return {"road": str(load_road(cfg.road, cfg.base_dir).attrs["sha256"])}


@dataclass(frozen=True)
class Stages:
    """The stage functions a run calls (the real ones by default; fakes in tests).

    ``greens(cfg, progress)``, ``springs(cfg, progress)`` and ``contact(greens_ds, springs_ds,
    cfg, progress)`` return datasets; ``read(stage, path)`` opens and validates one;
    ``road_hashes(cfg)`` gives the sha256 of the road's source for the springs key.
    """

    greens: Callable[[Config, Any], xr.Dataset] = _real_greens
    springs: Callable[[Config, Any], xr.Dataset] = _real_springs
    contact: Callable[[xr.Dataset, xr.Dataset, Config, Any], xr.Dataset] = _real_contact
    read: Callable[[str, Path], xr.Dataset] = _real_read
    road_hashes: Callable[[Config], dict[str, str]] = _real_road_hashes

    @property
    def real_road(self) -> bool:
        """Whether the springs come from the real road (so figures can show the scan)."""
        return self.springs is _real_springs


REAL_STAGES = Stages()


def generic_read(stage: str, path: Path) -> xr.Dataset:
    """Schema-free reader (kind check only), for stand-in stages."""
    return open_dataset(path, kind=stage)


# --- keys --------------------------------------------------------------------------------------
def _file_hash(cfg: Config, name: str | None, what: str) -> dict[str, str]:
    if name is None:
        return {}
    path = cfg.resolve(name)
    if not path.exists():
        raise InputError(f"{what} = {name!r}: {path} does not exist", "check the path")
    return {what: sha256_file(path)}


def stage_inputs(cfg: Config, stages: Stages = REAL_STAGES) -> dict[str, dict[str, str]]:
    """Input hashes of each stage (without the upstream keys of contact)."""
    modulus = cfg.tread.modulus
    table = _file_hash(
        cfg, modulus.table_file if modulus.model == "table" else None, "tread.modulus.table_file"
    )
    history = cfg.contact.history_file
    uses_history = cfg.contact.loading == "history" and cfg.contact.history == "file"
    return {
        "greens": dict(table),
        "springs": {**table, **stages.road_hashes(cfg)},
        "contact": _file_hash(cfg, history if uses_history else None, "contact.history_file"),
    }


def stage_keys(cfg: Config, stages: Stages = REAL_STAGES) -> dict[str, tuple[str, str, dict]]:
    """(key, config TOML, inputs) of every stage of ``cfg``."""
    inputs = stage_inputs(cfg, stages)
    out: dict[str, tuple[str, str, dict]] = {}
    for stage in ("greens", "springs"):
        toml = cfg.section_toml(*STAGE_SECTIONS[stage])
        out[stage] = (stage_key(stage, toml, inputs[stage]), toml, inputs[stage])
    toml = cfg.section_toml(*STAGE_SECTIONS["contact"])
    contact_inputs = {
        **inputs["contact"],
        "greens_key": out["greens"][0],
        "springs_key": out["springs"][0],
    }
    out["contact"] = (stage_key("contact", toml, contact_inputs), toml, contact_inputs)
    return out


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
    stages: Stages | None = None,
    use_cache: bool | None = None,
    log: Callable[[str], None] | None = _print,
) -> dict[str, Any]:
    """Run greens, springs and contact for ``config`` through the cache.

    Writes (hard links where possible) ``greens.nc``, ``springs.nc``, ``contact.nc`` and, with
    ``figures``, ``figures/*.png|pdf`` into ``out_dir`` (None: leave the results in the cache).
    Returns ``{"greens": Path, "springs": Path, "contact": Path, "figures": [Path, ...],
    "stages": {stage: {"status": "cached"|"computed", "seconds": s, "key": key}},
    "cache_dir": Path}``.
    """
    stages = stages or REAL_STAGES
    log = log or (lambda message: None)
    use_cache = config.cache.enabled if use_cache is None else use_cache
    if out_dir is None and not use_cache:
        raise ValueError("out_dir is needed when the cache is off")
    out = Path(out_dir) if out_dir is not None else None
    directory = resolve_directory(cache_dir, config.cache.directory, config.base_dir)
    if use_cache:
        try:
            directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(
                f"cannot use the cache folder {directory}: {exc.strerror or exc}",
                "pass --cache-dir DIR (or [cache] directory, or $TYREROAD_CACHE) naming a "
                "writable folder, or run with --no-cache",
            ) from None
    cache = Cache(directory, log=log)
    keys = stage_keys(config, stages)
    result: dict[str, Any] = {"stages": {}, "cache_dir": directory, "figures": []}
    stored: dict[str, Path] = {}  # where each upstream dataset lives (cache entry or out_dir)

    for stage in ("greens", "springs", "contact"):
        key, toml, inputs = keys[stage]
        hit = cache.lookup(stage, key) if use_cache else None
        if hit is not None:
            path = hit
            status, seconds = "cached", 0.0
            log(f"{stage:<8} cached    ({directory / stage / key[:12]}...)")
        else:
            if out is not None:  # a stale result of other inputs must not survive a failure
                (out / OUTPUT_NAMES[stage]).unlink(missing_ok=True)
                (out / "run.json").unlink(missing_ok=True)
            start = time.perf_counter()
            if stage == "contact":
                ds = _run_contact(stages, stored, config, progress, out)
            else:
                ds = getattr(stages, stage)(config, progress)
            seconds = time.perf_counter() - start
            if use_cache:
                path = cache.store(stage, key, ds, toml, inputs)
            else:
                path = write_dataset(ds, out / OUTPUT_NAMES[stage])
            status = "computed"
            log(f"{stage:<8} computed  ({seconds:.1f} s)")
        stored[stage] = path
        if out is not None and path.parent != out:
            path = place_file(path, out / OUTPUT_NAMES[stage])
        result[stage] = path
        result["stages"][stage] = {"status": status, "seconds": round(seconds, 3), "key": key}

    if out is not None:
        summary = {
            "config": config.section_toml("tread", "grid", "greens", "road", "springs", "contact"),
            "stages": result["stages"],
            "cache_dir": str(directory),
        }
        write_text(out / "run.json", json.dumps(summary, indent=1))
    if figures and out is not None:
        stamp = {s: result["stages"][s]["key"] for s in result["stages"]}
        previous = recorded_outputs(out / "figures", "run", stamp)
        if previous is not None:  # checked here too: a warm rerun need not import matplotlib
            log("figures  up to date")
            result["figures"] = previous
        else:
            from tyreroad.pipeline.plots import run_figures

            paths = {s: result[s] for s in ("greens", "springs", "contact")}
            road = None
            if stages.real_road:  # the window figure shows the scan under the grid
                from tyreroad.contact.road.windows import load_road

                road = load_road(config.road, config.base_dir)
            result["figures"] = run_figures(paths, out / "figures", stamp=stamp, log=log, road=road)
    return result


def _run_contact(
    stages: Stages, stored: dict[str, Path], config: Config, progress, out: Path | None
) -> xr.Dataset:
    # Upstream datasets are read only here: a cached contact never needs them.
    greens = stages.read("greens", stored["greens"])
    springs = stages.read("springs", stored["springs"])
    try:
        return stages.contact(greens, springs, config, progress)
    except SolverError as err:
        if err.partial is not None and out is not None:
            partial = write_dataset(err.partial, out / "contact.partial.nc")
            err.fix = (err.fix or "") + f" (what was computed is in {partial})"
        raise

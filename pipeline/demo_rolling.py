"""The demo's rolling case: a wheel rolling over a seeded synthetic chippings road.

The paper stops at a block pressed onto the road; this case rolls the demo's tread (its 20 x 20
greens.nc of 1 mm elements: the tread's reach) over a 220 x 20 mm strip of 1 mm elements cut from
a seeded ``dense_asphalt_0_8_chippings`` road (:mod:`tyreroad.contact.road.synthetic`, sampled
at 76 um, generated from the config, so no scan is needed), in the springs formulation
(Andersson & Kropp 2008, eqs. 29-33) at the block scale of the paper: a wheel R = 0.3 m with a
crown R_y = 80 mm at a prescribed approach of 0.32 mm (about 72 N, a contact of ~86 elements),
20 m/s over 160 mm (410 steps at the demo's 51.2 kHz). The approach is prescribed so that the
road texture shows in the contact force: its spectrum is the excitation of the tyre (under a
constant load the total force would be constant and the approach would fluctuate instead).

The resistance on this road is reported with its standard error
(:func:`~tyreroad.contact.solver.rolling_io.steady_standard_error`),
and the report says when it is not distinguishable from zero, as it is here: on a rough road the
resistance ``sum F (x_e - X) / R`` is dominated by the road's geometry (the pressure on the
faces of the stones ahead of and behind the wheel centre; per step ~0.3 N against a mean of a
few hundredths of a newton), whose mean over a stretch is a boundary term (the stored energy at
its ends over its length, of either sign) that falls off only as 1 / length. The ~110 mm of
steady rolling the demo affords leave it uncertain by about 0.07 N (three times the mean of
-0.022 N), so the sign of the mean is not a result here (the smooth-road cases of the rolling
tests are where the resistance is checked). A stretch long enough to resolve it (the error falls
as 1 / length: metres, not millimetres) is beyond the demo's ~20 s budget for this case.

Through the cache like the rest of the demo: the strip's springs.nc under the key ``tyreroad
run`` gives it, rolling.nc under a key of its sections and of the greens and springs keys. The
report gains a section (steady mean force, resistance coefficient, start of the steady state,
force spectrum peak) and the figures ``rolling_time``, ``rolling_spectrum``,
``rolling_force_maps``.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from tyreroad.ncio import write_text
from tyreroad.pipeline.config import Config, parse_config
from tyreroad.pipeline.sweep import config_dict

STRIP = (220, 20)  # elements (x, y) of 1 mm: a 220 x 20 mm strip (the issue: 200 mm or more)
ROAD = {
    "recipe": "dense_asphalt_0_8_chippings",
    "size": [0.222, 0.021],  # [m] the strip plus a margin
    # [m] twice the recipe's 38 um: the strip is ~2x the bundled 50 x 50 mm road's area and is
    # generated on every cold run (8 s at 38 um, 2 s at 76 um on 2 shared cores); 13 samples per
    # 1 mm element still resolve the chippings, the microtexture starts at 0.15 mm instead
    "resolution": 76e-6,
    "seed": 2008,
}
# the fields of summarise(); a kept summary.json of another version is recomputed
SUMMARY_VERSION = 2
WHEEL = {
    "speed": 20.0,  # [m/s]
    "radius": 0.3,  # [m]
    "crown_radius": 0.08,  # [m]
    "approach": 3.2e-4,  # [m] about 72 N on this road
    "start": 0.03,  # [m]
    "distance": 0.16,  # [m]
    "frame_rate": 2000.0,  # [Hz] force maps in the wheel frame
}


def rolling_config(base: Config) -> Config:
    """The rolling case's config: the demo's tread, springs and greens sections, the strip.

    Parameters
    ----------
    base : Config
        The demo's standard case.

    Returns
    -------
    Config
        ``[grid]`` the 220 x 20 strip of 1 mm elements, ``[road]`` the seeded chippings road
        (origin at its corner), ``[contact]`` springs, ``[rolling]`` the wheel.
    """
    data = config_dict(base)
    data["grid"] = {**data["grid"], "elements": list(STRIP), "element_size": 1e-3}
    data["road"] = {"origin": [0.0, 0.0], "synthetic": dict(ROAD)}
    data["contact"] = {**data["contact"], "formulation": "springs"}
    data["rolling"] = dict(WHEEL)
    data.pop("sweep", None)
    return parse_config(data, base.base_dir)


def start_kernel_warmup() -> subprocess.Popen | None:
    """Compile the rolling loop's kernels into numba's on-disk cache in a background process.

    In a fresh clone the compiled rolling loop (:mod:`tyreroad.contact.solver.rolling_engine`)
    takes ~60-80 s of CPU to compile, all on the first call; the demo starts this process
    before its static stages, so that on a free core the compilation overlaps them and the
    rolling case then loads the kernels from the cache (:func:`wait_for_warmup`). Nothing is
    started when the cache already holds the loop.

    Returns
    -------
    subprocess.Popen or None
        The process (:func:`warm_kernels`), or None.
    """
    from tyreroad.contact.solver import rolling_engine

    with contextlib.suppress(AttributeError):  # numba's cache layout: a hint only
        if os.path.exists(rolling_engine._roll._cache._cache_file._index_path):
            return None
    code = "from tyreroad.pipeline.demo_rolling import warm_kernels; warm_kernels()"
    return subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


def wait_for_warmup(process: subprocess.Popen | None, timeout: float = 900.0) -> None:
    """Wait for :func:`start_kernel_warmup`'s process (stopped after ``timeout`` [s]: the
    rolling case then compiles the kernels itself, as it does when the process failed).

    Parameters
    ----------
    process : subprocess.Popen or None
        The warm-up process.
    timeout : float
        Longest wait [s].
    """
    if process is None:
        return
    try:
        process.wait(timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def warm_kernels() -> None:
    """A few steps of a small compiled rolling run (springs, table laws, a prescribed approach:
    the demo's case), which compiles the rolling loop for the argument types of every compiled
    rolling run into numba's cache."""
    from tyreroad.contact.interface.laws import PowerLawSprings, SpringLaws
    from tyreroad.contact.solver.rolling import Wheel, roll
    from tyreroad.tread_model.love import element_influence
    from tyreroad.tread_model.timedomain import separable_zener_greens

    size, dt = 1e-3, 1.0 / 25600.0  # [m], [s]
    offsets = size * np.arange(-4, 5)
    static = element_influence(offsets, offsets, size, 25e6, 0.48)  # [m N-1]
    g = separable_zener_greens(static, dt, 40, 3.0, 1e-4)
    road = 4e-6 * np.random.default_rng(4).standard_normal((6, 40))  # [m]
    law = SpringLaws.from_law(PowerLawSprings(3e8), road.size, 2e-5, 64, "table")
    wheel = Wheel(speed=8.0, radius=0.05, crown_radius=0.02, start=0.008, approach=1e-4)
    roll(g, dt, road, size, wheel, 4, law, "springs", window=12)


def run_rolling_case(
    out: Path,
    base: Config,
    cache_dir: Path,
    greens_path: Path,
    greens_key: str,
    figures: bool = True,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Roll the demo's tread over the seeded chippings strip (cached); its figures and numbers.

    Parameters
    ----------
    out : Path
        The demo folder (``rolling/rolling.nc``, ``figures/rolling_*``).
    base : Config
        The demo's standard case.
    cache_dir : Path
        The run cache folder.
    greens_path : Path
        The demo's greens.nc (20 x 20 elements of 1 mm: the tread's reach).
    greens_key : str
        Its cache key (part of the rolling key).
    figures : bool
        Draw the rolling figures (skipped when drawn before from the same result).
    log : callable
        One-line messages.

    Returns
    -------
    dict
        ``path`` (rolling.nc), ``summary`` (:func:`summarise`, kept in ``rolling/summary.json``
        with the rolling key), ``seconds`` (of this case),
        ``status`` ('cached' or 'computed'), ``figures`` (paths) and ``config``.
    """
    from tyreroad.pipeline.cache import Cache, stage_key
    from tyreroad.pipeline.results import place_file
    from tyreroad.pipeline.stages import REGISTRY, run_stage, stage_keys

    start = time.perf_counter()
    config = rolling_config(base)
    cache = Cache(cache_dir, log=log)
    springs_stage, rolling_stage = REGISTRY["springs"], REGISTRY["rolling"]
    springs_key, springs_toml, springs_inputs = stage_keys(config)["springs"]
    springs_path = cache.lookup("springs", springs_key)
    if springs_path is None:
        ds = run_stage(springs_stage, config, {})
        springs_path = cache.store("springs", springs_key, ds, springs_toml, springs_inputs)
        log("rolling: springs of the 220 x 20 mm chippings strip computed")
    inputs: dict[str, str] = {}
    for hashes in rolling_stage.hashes:
        inputs.update(hashes(config))
    inputs.update({"greens_key": greens_key, "springs_key": springs_key})
    toml = config.section_toml(*rolling_stage.sections)
    key = stage_key("rolling", toml, inputs)
    path = cache.lookup("rolling", key)
    status = "cached"
    if path is None:
        greens = REGISTRY["greens"].read(greens_path)
        springs = springs_stage.read(springs_path)
        ds = run_stage(rolling_stage, config, {"greens": greens, "springs": springs})
        path = cache.store("rolling", key, ds, toml, inputs)
        status = "computed"
    log(f"rolling {status}")
    placed = place_file(path, out / "rolling" / "rolling.nc")
    with xr.open_dataset(placed) as handle:
        ds = handle.load()
    # the numbers of this rolling.nc, kept beside it (a warm rerun needs no spectrum, no scipy)
    record = out / "rolling" / "summary.json"
    summary = None
    if record.exists():
        with contextlib.suppress(ValueError, KeyError, TypeError):
            kept = json.loads(record.read_text())
            fresh = kept["key"] == key and kept.get("version") == SUMMARY_VERSION
            summary = kept["summary"] if fresh else None
    if summary is None:
        summary = summarise(ds)
        record_text = {"key": key, "version": SUMMARY_VERSION, "summary": summary}
        write_text(record, json.dumps(record_text, indent=1))
    drawn: list[Path] = []
    if figures:
        from tyreroad.pipeline.results import figures_once

        def draw() -> list[Path]:
            from tyreroad.pipeline import plots  # matplotlib: only when drawing

            fig_dir = out / "figures"
            return (
                plots.plot_rolling_time(ds, fig_dir)
                + plots.plot_rolling_spectrum(ds, fig_dir)
                + plots.plot_rolling_maps(ds, fig_dir)
            )

        drawn = figures_once(out / "figures", "demo_rolling", {"rolling": key}, draw, log)
    return {
        "path": placed,
        "summary": summary,
        "seconds": time.perf_counter() - start,
        "status": status,
        "figures": drawn,
        "config": config,
    }


def summarise(ds: xr.Dataset) -> dict[str, float]:
    """The rolling case's numbers from its rolling.nc.

    The steady means and spreads are :func:`~tyreroad.contact.solver.rolling_io.steady_summary`'s,
    the resistance's standard error
    :func:`~tyreroad.contact.solver.rolling_io.steady_standard_error`'s; the spectrum is of the
    total force over the steady part.

    Parameters
    ----------
    ds : xr.Dataset
        A rolling dataset.

    Returns
    -------
    dict of str to float
        ``steady_time`` [s] (start of the steady part), ``steps``, ``force_mean`` and
        ``force_std`` [N], ``approach_mean`` [m], ``resistance_mean`` [N] and
        ``resistance_stderr`` [N] (block averages over blocks of twice the resistance's
        correlation time), ``coefficient`` [1] and ``coefficient_stderr`` [1] (the
        resistance's standard error over the mean force), ``active_mean`` (elements in
        contact), ``peak_frequency`` [Hz] (largest narrow-band PSD of the total force over the
        steady part, 0 Hz excluded),
        ``peak_band`` [Hz] and ``peak_level`` [dB re 1 N] (the strongest 1/3-octave band).
    """
    from tyreroad.contact.solver.rolling_io import (
        force_psd,
        steady_mask,
        steady_standard_error,
        steady_summary,
        third_octave_levels,
    )

    steady = steady_summary(ds)
    part = steady_mask(ds["time"].values, steady["steady_state_time"])
    force = np.asarray(ds["total_force"].values, float)[part]
    f, p = force_psd(force, float(ds.attrs["time_step"]))
    centres, levels = third_octave_levels(f, p)
    best = int(np.argmax(levels))
    stderr = steady_standard_error(np.asarray(ds["resistance_force"].values, float)[part])
    return {
        "steady_time": steady["steady_state_time"],
        "steps": steady["steps"],
        "force_mean": steady["mean_total_force"],
        "force_std": steady["std_total_force"],
        "approach_mean": steady["mean_approach"],
        "resistance_mean": steady["mean_resistance_force"],
        "resistance_stderr": stderr,
        "coefficient": float(ds.attrs["rolling_resistance_coefficient"]),
        "coefficient_stderr": stderr / abs(steady["mean_total_force"]),
        "active_mean": steady["mean_active_elements"],
        "peak_frequency": float(f[1:][np.argmax(p[1:])]),
        "peak_band": float(centres[best]),
        "peak_level": float(levels[best]),
    }


def report_section(case: dict[str, Any]) -> list[str]:
    """The report.md lines of the rolling case.

    Parameters
    ----------
    case : dict
        The result of :func:`run_rolling_case`.

    Returns
    -------
    list of str
        Markdown lines: a heading, the case, a table of its numbers, the figures.
    """
    s = case["summary"]
    zero = abs(s["resistance_mean"]) < 2.0 * s["resistance_stderr"]
    verdict = (
        "The mean resistance is not distinguishable from zero (within two standard errors): "
        "on this rough road over this stretch it is dominated by the road's geometry (the "
        "pressure on the stones' faces ahead of and behind the wheel centre, whose mean is a "
        "boundary term falling as 1 / length), so its sign is not a result."
        if zero
        else "The mean resistance differs from zero by more than two standard errors."
    )
    cfg = case["config"]
    w, road = cfg.rolling, cfg.road.synthetic
    nx, ny = cfg.grid.elements
    a = cfg.grid.element_size
    return [
        "## Rolling over a seeded chippings road",
        "",
        f"The tread above rolls over a {nx * a * 1e3:.0f} x {ny * a * 1e3:.0f} mm strip of "
        f"{a * 1e3:g} mm elements of a synthetic `{road.recipe}` road (seed {road.seed}), "
        f"springs formulation: wheel R = {w.radius * 1e3:.0f} mm, crown R_y = "
        f"{w.crown_radius * 1e3:.0f} mm, prescribed approach {w.approach * 1e3:g} mm, "
        f"{w.speed:g} m/s over {w.distance * 1e3:.0f} mm ({s['steps']} steps; the demo's "
        "greens.nc is the tread's reach).",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| steady state from | {s['steady_time'] * 1e3:.2f} ms |",
        f"| total force (steady mean +- std) | {s['force_mean']:.1f} +- {s['force_std']:.1f} N |",
        f"| elements in contact (mean) | {s['active_mean']:.0f} |",
        f"| resistance force (mean +- standard error) | {s['resistance_mean']:.4f} +- "
        f"{s['resistance_stderr']:.4f} N |",
        f"| rolling resistance coefficient | {s['coefficient']:.3e} +- "
        f"{s['coefficient_stderr']:.1e} |",
        f"| force spectrum peak (narrow band) | {s['peak_frequency']:.0f} Hz |",
        f"| strongest 1/3-octave band | {s['peak_band']:.0f} Hz, {s['peak_level']:.1f} dB re 1 N |",
        "",
        verdict + " Standard errors from block averages over blocks of twice the resistance's "
        "correlation time.",
        "",
        f"Rolling case: {case['seconds']:.1f} s ({case['status']}). Figures: "
        "`figures/rolling_time`, `figures/rolling_spectrum`, `figures/rolling_force_maps`.",
    ]

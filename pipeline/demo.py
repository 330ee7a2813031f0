"""``tyreroad demo``: the paper's standard case on the bundled road, with figures and a report.

What it runs (Andersson & Kropp 2008, sec. 3-4; the default config is the standard case: a 10 mm
bonded tread, Zener modulus 25 -> 75 MPa, 20 x 20 elements of 1 mm, 256 samples at 51.2 kHz):

1. positions A-D: springs and contact at four windows of the road (Figs. 10-12), one greens.nc for
   all four;
2. springs against rigid (Lagrange multiplier) contact at position A (Fig. 8);
3. the discretisation sweep: 10 x 10 ... 20 x 20 elements over the same 2 cm window at A,
   element size 0.02 m / n (Fig. 9);
4. figures (PNG and PDF) and ``report.md``: the stiffness near 120 N (the load on a 2 cm block,
   sec. 4.2) at A-D against the flat full-contact stiffness ``1^T G^-1 1`` of the same tread, and
   the spread of the Fig. 9 stiffnesses at 100 N (the paper: below 5 %);
5. (real stages) the validation study (:mod:`tyreroad.pipeline.validation`) and the rolling case:
   the tread rolling over a seeded 220 mm chippings strip (:mod:`tyreroad.pipeline.demo_rolling`).

Everything goes through the cache, so a warm rerun executes no stage and redraws no figure.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from tyreroad.ncio import write_text
from tyreroad.pipeline import stages as stages_module
from tyreroad.pipeline.cache import resolve_directory
from tyreroad.pipeline.config import Config, parse_config
from tyreroad.pipeline.results import figures_once, sweep_cases
from tyreroad.pipeline.run import run_pipeline
from tyreroad.pipeline.stages import Registry, draw_figures
from tyreroad.pipeline.sweep import Workers, config_dict, run_sweep
from tyreroad.tread_model.greens import flat_block_stiffness

WINDOW = 0.02  # [m] the paper's 2 cm x 2 cm tread block (sec. 3)
DISCRETISATIONS = (10, 12, 14, 16, 18, 20)  # elements per side (paper Fig. 9)
LOAD_BLOCK = 120.0  # [N] expected force on a 2 cm x 2 cm block (sec. 4.2)
LOAD_FIG9 = 100.0  # [N] where the paper compares the discretisations (sec. 4.1)
# [m] The element peaks z_max of a 2 cm window of the bundled road (MPD 0.5 mm) spread over about
# 0.4 mm, so the default 0.2 mm approach stays far below the 120 N of sec. 4.2.
DEMO_APPROACH = 6e-4


def positions() -> dict[str, tuple[float, float]]:
    """Origins [m] of the windows A-D on the bundled road (:data:`contact.positions.POSITIONS`)."""
    from tyreroad.contact.road.positions import POSITIONS

    return {k: tuple(v) for k, v in POSITIONS.items()}


def stiffness_at(ds: xr.Dataset, force: float) -> float | None:
    """Contact stiffness [N/m] at total force ``force`` [N], or None if the load is not reached.

    Linear interpolation on the loading branch (up to the largest force).

    Parameters
    ----------
    ds : xr.Dataset
        A contact dataset (``total_force`` [N], ``contact_stiffness`` [N m-1] along ``step``).
    force : float
        The total force [N].

    Returns
    -------
    float or None
        The stiffness [N m-1].
    """
    f = np.asarray(ds["total_force"].values, float)
    k = np.asarray(ds["contact_stiffness"].values, float)
    good = np.isfinite(f) & np.isfinite(k)
    f, k = f[good], k[good]
    if f.size < 2 or force > f.max():
        return None
    upto = int(np.argmax(f)) + 1  # the loading branch only
    return float(np.interp(force, np.maximum.accumulate(f[:upto]), k[:upto]))


def demo_configs(base: Config) -> dict[str, Config]:
    """The three jobs of the demo as configs: positions, rigid at A, discretisation sweep.

    Parameters
    ----------
    base : Config
        The standard case (the demo's approach of 0.6 mm).

    Returns
    -------
    dict of str to Config
        ``positions`` (a zip sweep over the origins A-D), ``rigid`` (the rigid formulation at A)
        and ``discretisation`` (10 x 10 ... 20 x 20 elements over the 2 cm window at A).
    """
    pos = positions()
    data = config_dict(base)
    a = pos["A"]
    positions_cfg = parse_config(
        {
            **data,
            "sweep": {
                "parameters": {"road.origin": [list(v) for v in pos.values()]},
                "names": list(pos),
                "mode": "zip",
            },
        },
        base.base_dir,
    )
    rigid = {
        **data,
        "road": {**data["road"], "origin": list(a)},
        "contact": {**data["contact"], "formulation": "rigid"},
    }
    disc = {
        **data,
        "road": {**data["road"], "origin": list(a)},
        "sweep": {
            "mode": "zip",
            "parameters": {
                "grid.elements": [[n, n] for n in DISCRETISATIONS],
                "grid.element_size": [WINDOW / n for n in DISCRETISATIONS],
            },
            "names": [f"{n}x{n}" for n in DISCRETISATIONS],
        },
    }
    return {
        "positions": positions_cfg,
        "rigid": parse_config(rigid, base.base_dir),
        "discretisation": parse_config(disc, base.base_dir),
    }


def _cases(path: Path) -> dict[str, xr.Dataset]:
    with xr.open_dataset(path) as handle:
        return sweep_cases(handle.load())


def write_figures(
    out: Path,
    results: dict[str, Any],
    config: Config | None = None,
    stages: Registry | None = None,
) -> list[Path]:
    """The demo's comparison figures (Figs. 8-12) and force maps; the run figures of A.

    Parameters
    ----------
    out : Path
        The demo folder (figures go to ``out/figures``).
    results : dict
        The results of the three jobs (:func:`run_demo`).
    config : Config, optional
        The config of position A (its road is drawn under the springs window).
    stages : Registry, optional
        The stages that made the results (their figure functions draw the run figures of A).

    Returns
    -------
    list of Path
        The figure files (PNG and PDF).
    """
    from tyreroad.pipeline import plots

    fig_dir = out / "figures"
    pos = _cases(results["positions"]["dataset"])
    disc = _cases(results["discretisation"]["dataset"])
    with xr.open_dataset(results["rigid"]["contact"]) as handle:
        rigid = handle.load()
    first = next(iter(pos))
    paths = plots.plot_relations(
        {
            f"springs (this model), {first}": pos[first],
            f"rigid (Lagrange multipliers), {first}": rigid,
        },
        fig_dir,
        "fig08_springs_vs_rigid",
        "Fig. 8, springs vs rigid",
    )
    paths += plots.plot_relations(
        {f"{name} elements": ds for name, ds in reversed(disc.items())},
        fig_dir,
        "fig09_discretisation",
        "Fig. 9, discretisation",
        which=("stiffness-force",),
        force_marks={LOAD_FIG9: f"{LOAD_FIG9:.0f} N (the paper compares here)"},
    )
    labelled = {f"position {name}": ds for name, ds in pos.items()}
    marks = {LOAD_BLOCK: f"{LOAD_BLOCK:.0f} N: a 2 cm block under a tyre (sec. 4.2)"}
    for number, relation in (
        (10, "force-indentation"),
        (11, "stiffness-indentation"),
        (12, "stiffness-force"),
    ):
        paths += plots.plot_relations(
            labelled,
            fig_dir,
            f"fig{number}_positions",
            f"Fig. {number}, positions A-D",
            which=(relation,),
            force_marks=marks,
        )
    paths += plots.plot_force_maps(
        pos[first], fig_dir, loads=(30.0, 60.0, LOAD_BLOCK), name=f"force_maps_{first}"
    )
    a = results["positions"]["results"][first]["paths"]
    upstream = {s: Path(a[s]) for s in ("greens", "springs")}
    paths += draw_figures(upstream, fig_dir, config, registry=stages)
    return paths


def report(results: dict[str, Any], k_flat: float, seconds: float) -> str:
    """report.md: the numbers the paper quotes, from this run; each section once.

    Parameters
    ----------
    results : dict
        The results of the three jobs and ``rigid_config`` (:func:`run_demo`).
    k_flat : float
        The flat full-contact stiffness ``1^T G^-1 1`` [N m-1].
    seconds : float
        The wall time of the run [s].

    Returns
    -------
    str
        Markdown text.
    """
    pos = _cases(results["positions"]["dataset"])
    disc = _cases(results["discretisation"]["dataset"])
    with xr.open_dataset(results["rigid"]["contact"]) as handle:
        rigid = handle.load()
    cfg = results["rigid_config"]
    tread, grid, contact = cfg.tread, cfg.grid, cfg.contact
    lines = [
        "# tyreroad demo: the paper's standard case on the bundled road",
        "",
        "Andersson & Kropp (2008), doi:10.1016/j.jsv.2008.04.013: a 2 cm x 2 cm tread block "
        f"({tread.thickness * 1e3:g} mm, {tread.base}, {tread.modulus.model} modulus, E(0 Hz) = "
        f"{tread.modulus.relaxed / 1e6:g} MPa, nu = {tread.poisson_ratio:g}), "
        f"{grid.nx} x {grid.ny} elements, quasi-static approach ({contact.method}).",
        "",
        f"Loading: approach up to {DEMO_APPROACH * 1e3:g} mm in "
        f"{contact.approach_steps} steps (the element peaks of a window "
        "spread over about 1.3 mm: stone tops and binder gaps).",
        "",
        f"Flat full-contact stiffness (1^T G^-1 1, every element in direct contact with the "
        f"bulk): **{k_flat / 1e6:.2f} MN/m** (paper: above 4 MN/m).",
        "",
        f"## Positions A-D: contact stiffness at {LOAD_BLOCK:.0f} N (paper Fig. 12: 1.5-2.5 MN/m)",
        "",
        "| position | origin [mm] | max force [N] | stiffness at 120 N [MN/m] | ratio to flat |",
        "|---|---|---|---|---|",
    ]
    origins = positions()
    for name, ds in pos.items():
        k = stiffness_at(ds, LOAD_BLOCK)
        o = origins.get(name, (np.nan, np.nan))
        fmax = float(ds["total_force"].max())
        lines.append(
            f"| {name} | ({o[0] * 1e3:.0f}, {o[1] * 1e3:.0f}) | {fmax:.0f}"
            f" | {'not reached' if k is None else f'{k / 1e6:.3f}'} | "
            f"{'-' if k is None else f'{k / k_flat:.2f}'} |"
        )
    kmax = max(float(np.nanmax(ds["contact_stiffness"].values)) for ds in pos.values())
    lines += [
        "",
        f"Largest stiffness reached at A-D: {kmax / 1e6:.3f} MN/m = {kmax / k_flat:.2f} of the "
        "flat full contact (paper: between zero and about half).",
    ]
    kr = stiffness_at(rigid, LOAD_BLOCK)
    first = next(iter(pos))
    ks = stiffness_at(pos[first], LOAD_BLOCK)
    lines += [
        "",
        f"## Springs vs rigid at {first} (Fig. 8)",
        "",
        f"At {LOAD_BLOCK:.0f} N: springs "
        f"{'not reached' if ks is None else f'{ks / 1e6:.3f} MN/m'}, rigid "
        f"{'not reached' if kr is None else f'{kr / 1e6:.3f} MN/m'}"
        + (f" (ratio {ks / kr:.2f})." if ks and kr else "."),
        "",
        f"## Discretisation at {LOAD_FIG9:.0f} N (Fig. 9; paper: spread below 5 %)",
        "",
        "| elements | element size [mm] | stiffness at 100 N [MN/m] |",
        "|---|---|---|",
    ]
    ks9 = {}
    for name, ds in disc.items():
        n = int(name.split("x")[0])
        k = stiffness_at(ds, LOAD_FIG9)
        if k is not None:
            ks9[name] = k
        lines.append(
            f"| {name} | {WINDOW / n * 1e3:.4g} | "
            f"{'not reached' if k is None else f'{k / 1e6:.3f}'} |"
        )
    if len(ks9) >= 2:
        values = np.array(list(ks9.values()))
        spread = (values.max() - values.min()) / values.mean()
        lines += [
            "",
            f"Spread (max - min) / mean over {len(ks9)} discretisations: **{100 * spread:.1f} %**.",
        ]
    if results.get("validation") is not None:
        from tyreroad.pipeline.validation import report_section

        lines += ["", *report_section(results["validation"], results.get("window_samples"))]
    if results.get("rolling") is not None:
        from tyreroad.pipeline.demo_rolling import report_section as rolling_section

        lines += ["", *rolling_section(results["rolling"])]
    failed = {
        k: v for job in ("positions", "discretisation") for k, v in results[job]["failed"].items()
    }
    if failed:
        lines += ["", "## Failed cases", ""] + [
            f"- {k}: {v.splitlines()[0]}" for k, v in failed.items()
        ]
    lines += ["", f"Wall time of this demo run: {seconds:.1f} s. Figures: `figures/`.", ""]
    return "\n".join(lines)


def run_demo(
    out: str | Path = "tyreroad-demo",
    cache_dir: str | Path | None = None,
    workers: int = 2,
    stages: Registry | None = None,
    log: Callable[[str], None] = print,
    figures: bool = True,
    base: Config | None = None,
    validation: bool = True,
    rolling: bool = True,
) -> dict[str, Any]:
    """Run the demo into ``out`` through the cache.

    Parameters
    ----------
    out : str or Path
        The demo folder (``report.md``, ``demo.json``, the jobs' results, ``figures/``).
    cache_dir : str or Path, optional
        The cache folder (default as for ``tyreroad run``).
    workers : int
        dask workers for the two sweeps (0: serial in this process).
    stages : Registry, optional
        The stages (default :data:`tyreroad.pipeline.stages.REGISTRY`; tests pass stand-ins).
    log : callable
        One-line progress messages.
    figures : bool
        Draw the figures (skipped when drawn before from the same results).
    base : Config, optional
        The case to run (default: the standard case with a 0.6 mm approach).
    validation : bool
        Also run the validation study (the springs model against the full-resolution reference
        at A-D for every discretisation, :mod:`tyreroad.pipeline.validation`; real stages only).
    rolling : bool
        Also run the rolling case (the tread over a seeded chippings strip,
        :mod:`tyreroad.pipeline.demo_rolling`; real stages only).

    Returns
    -------
    dict
        The results of the three jobs (``positions``, ``rigid``, ``discretisation``), ``report``
        (the path of report.md), ``seconds``, ``figures`` and, with the study, ``validation``;
        with the rolling case, ``rolling``
        (:func:`tyreroad.pipeline.demo_rolling.run_rolling_case`).
    """
    start = time.perf_counter()
    stages = stages_module.REGISTRY if stages is None else stages
    out = Path(out)
    if base is None:
        default = Config()
        base = Config(contact=default.contact.replace(max_approach=DEMO_APPROACH))
    configs = demo_configs(base)
    cache = resolve_directory(cache_dir, base.cache.directory, base.base_dir)
    results: dict[str, Any] = {}
    warmup = None
    if rolling and stages is stages_module.REGISTRY:
        from tyreroad.pipeline.demo_rolling import start_kernel_warmup, wait_for_warmup

        # the rolling loop compiles (cold: ~1 min of CPU) while the static stages run
        warmup = start_kernel_warmup()
    try:
        results.update(_static_jobs(out, configs, cache, workers, stages, log))
        results["rigid_config"] = configs["rigid"]
        if validation and stages is stages_module.REGISTRY:  # the real road at its resolution
            results.update(_validation(out, base, configs, cache, figures, log))
        if rolling and stages is stages_module.REGISTRY:  # real greens.nc: the tread's reach
            wait_for_warmup(warmup)
            results["rolling"] = _rolling(out, base, results["rigid"], cache, figures, log)
    finally:
        if warmup is not None and warmup.poll() is None:
            warmup.kill()
            warmup.wait()
    grid = configs["rigid"].grid
    with xr.open_dataset(results["rigid"]["greens"]) as greens:  # verified by the cache
        g_static = np.asarray(greens["g_static"].values, float)
    k_flat = flat_block_stiffness(g_static, grid.nx, grid.ny)
    if figures:
        results["figures"] = _figures_once(out, results, configs, stages, log)
    seconds = time.perf_counter() - start
    text = report(results, k_flat, seconds)
    write_text(out / "report.md", text)
    summary = {
        "seconds": round(seconds, 2),
        "flat_contact_stiffness": k_flat,
        "positions": {k: str(v) for k, v in positions().items()},
        "failed": {**results["positions"]["failed"], **results["discretisation"]["failed"]},
    }
    if results.get("rolling") is not None:
        summary["rolling"] = results["rolling"]["summary"]
    write_text(out / "demo.json", json.dumps(summary, indent=1))
    results["report"] = out / "report.md"
    results["seconds"] = seconds
    log(f"demo: {seconds:.1f} s; report {out / 'report.md'}")
    return results


def _static_jobs(out: Path, configs, cache: Path, workers: int, stages, log) -> dict:
    """The three static jobs: positions A-D, rigid contact at A, the discretisation sweep."""
    results: dict[str, Any] = {}
    with Workers(workers=workers) as pool:  # one cluster for both sweeps, started if needed
        log("== positions A-D (one greens.nc, four road windows)")
        results["positions"] = run_sweep(
            configs["positions"],
            out / "positions",
            cache,
            workers=pool,
            figures=False,
            stages=stages,
            log=log,
        )
        log("== rigid contact at A (Fig. 8)")
        results["rigid"] = run_pipeline(
            configs["rigid"],
            out / "rigid",
            cache,
            figures=False,
            stages=stages,
            log=lambda m: log(f"rigid: {m}"),
        )
        log("== discretisation sweep 10x10 .. 20x20 over one 2 cm window (Fig. 9)")
        results["discretisation"] = run_sweep(
            configs["discretisation"],
            out / "discretisation",
            cache,
            workers=pool,
            figures=False,
            stages=stages,
            log=log,
        )
    return results


def _validation(out: Path, base: Config, configs, cache: Path, figures: bool, log) -> dict:
    """The validation study (cached), its table validation.md and figure fig13_validation."""
    from tyreroad.contact.road.windows import load_road
    from tyreroad.pipeline import validation as val

    log("== validation: springs model vs full-resolution reference at A-D, 10x10 .. 20x20")
    road = load_road(configs["rigid"].road)
    study, computed = val.cached_study(
        base,
        road,
        positions(),
        DISCRETISATIONS,
        cache,
        base.contact.max_approach,
        base.contact.approach_steps,
        log=log,
    )
    val.write_validation(study, out)
    fig = out / "figures" / "fig13_validation.png"
    paths = (
        val.plot_validation(study, out / "figures")
        if figures and (computed or not fig.exists())
        else []
    )
    from tyreroad.contact.reference.stage import window_heights
    from tyreroad.tread_model.config import GridConfig

    # the reference's own window (every sample whose centre lies in it), not 2 cm / spacing
    grid = GridConfig(element_size=WINDOW / 20, elements=(20, 20))
    samples = window_heights(road, positions()["A"], grid)[0].shape[0]
    return {"validation": study, "validation_figures": paths, "window_samples": samples}


def _rolling(out: Path, base: Config, rigid: dict, cache: Path, figures: bool, log) -> dict:
    """The rolling case (cached) with the demo's greens.nc, its figures and numbers."""
    from tyreroad.pipeline.demo_rolling import run_rolling_case

    log("== rolling: the tread over a seeded 220 mm chippings strip")
    key = rigid["stages"]["greens"]["key"]
    return run_rolling_case(out, base, cache, Path(rigid["greens"]), key, figures, log)


def _figures_once(out: Path, results, configs, stages: Registry, log) -> list[Path]:
    """Draw the demo figures unless the same results were drawn before (warm reruns)."""
    stamp = {
        job: [v["stages"]["contact"]["key"] for v in results[job]["results"].values()]
        for job in ("positions", "discretisation")
    }
    stamp["rigid"] = results["rigid"]["stages"]["contact"]["key"]

    def draw() -> list[Path]:
        return write_figures(out, results, configs["rigid"], stages)

    return figures_once(out / "figures", "demo", stamp, draw, log)


def main_demo(args: argparse.Namespace) -> int:
    """``tyreroad demo [--out DIR] [--cache-dir DIR] [--workers N] [--no-validation]
    [--no-rolling]``.

    Parameters
    ----------
    args : argparse.Namespace
        ``out``, ``cache_dir``, ``workers``, ``no_validation``, ``no_rolling``.

    Returns
    -------
    int
        0, or 1 when a case failed.
    """
    results = run_demo(
        args.out,
        args.cache_dir,
        workers=args.workers,
        validation=not getattr(args, "no_validation", False),
        rolling=not getattr(args, "no_rolling", False),
    )
    print((Path(args.out) / "report.md").read_text())
    return 1 if any(results[j]["failed"] for j in ("positions", "discretisation")) else 0

"""The demo's validation study (:mod:`contact.reference.validation`): cached, drawn, reported.

The study's results are kept as JSON in the run cache under a key of everything they depend on
(the tread, springs and road sections, the road file's sha256, positions, discretisations,
loads and the approach ramp), so a warm demo rerun neither solves nor redraws.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from tyreroad.contact.reference.validation import (
    EDGE_MARK,
    METRICS,
    Study,
    error_table,
    run_study,
    variant_table,
    with_edge_note,
)
from tyreroad.ncio import write_text
from tyreroad.pipeline.cache import stage_key
from tyreroad.pipeline.config import Config

# Bumped whenever the study computes something new, so that older cached results are not reused.
STUDY_VERSION = 3  # 3: the reference records whether its contact reaches the edge
LOADS = (30.0, 60.0, 120.0)  # [N] compared loads: sec. 4.2's 120 N on a 2 cm block, and below


def study_key(config: Config, positions: dict, discretisations: Sequence[int], extra: dict) -> str:
    """The study's cache key.

    Parameters
    ----------
    config : Config
        Its tread, road and springs sections enter the key.
    positions : dict
        Name -> window origin [m].
    discretisations : sequence of int
        Elements per side.
    extra : dict
        Loads, the ramp, the study version and ``inputs`` (sha256 of the road).

    Returns
    -------
    str
    """
    toml = config.section_toml("tread", "road", "springs")
    spec = json.dumps(
        {"positions": positions, "discretisations": list(discretisations), **extra},
        sort_keys=True,
    )
    return stage_key("validation", toml + spec, extra.get("inputs"))


def cached_study(
    config: Config,
    road,
    positions: dict[str, tuple[float, float]],
    discretisations: Sequence[int],
    cache_dir: Path,
    max_approach: float,
    approach_steps: int,
    loads: Sequence[float] = LOADS,
    log: Callable[[str], None] = print,
) -> tuple[Study, bool]:
    """The study (from the cache when present) and whether it was computed now.

    Parameters
    ----------
    config : Config
        The demo's base config (tread, springs, road sections).
    road
        The road at scan resolution.
    positions : dict[str, tuple[float, float]]
        Name -> window origin [m].
    discretisations : Sequence[int]
        Elements per side.
    cache_dir : Path
        The run cache folder.
    max_approach : float
        Largest approach of the model's ramp [m].
    approach_steps : int
        Steps of the ramp.
    loads : Sequence[float]
        Compared total forces [N].
    log : Callable[[str], None]
        One-line messages.
    """
    extra = {
        "study": STUDY_VERSION,
        "loads": list(loads),
        "max_approach": max_approach,
        "approach_steps": approach_steps,
        "inputs": {"road": str(road.attrs.get("sha256", "unknown"))},
    }
    key = study_key(config, {k: list(v) for k, v in positions.items()}, discretisations, extra)
    path = Path(cache_dir) / "validation" / f"{key}.json"
    if path.exists():
        data = json.loads(path.read_text())
        study = Study(tuple(data["loads"]))
        study.reference = {
            p: {float(f): v for f, v in r.items()} for p, r in data["reference"].items()
        }
        study.model = {
            p: {int(n): {float(f): v for f, v in by.items()} for n, by in m.items()}
            for p, m in data["model"].items()
        }
        study.seconds = data["seconds"]
        study.variants = {
            p: {v: {float(f): x for f, x in by.items()} for v, by in m.items()}
            for p, m in data.get("variants", {}).items()
        }
        log("validation cached")
        return study, False
    start = time.perf_counter()
    study = run_study(
        road,
        positions,
        discretisations,
        loads,
        tread=config.tread,
        springs_cfg=config.springs,
        max_approach=max_approach,
        approach_steps=approach_steps,
        log=log,
    )
    study.seconds["total"] = time.perf_counter() - start
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(
        path,
        json.dumps(
            {
                "loads": study.loads,
                "reference": study.reference,
                "model": study.model,
                "seconds": study.seconds,
                "variants": study.variants,
            },
            indent=1,
        ),
    )
    log(f"validation computed ({study.seconds['total']:.1f} s)")
    return study, True


def plot_validation(study: Study, out_dir: Path, name: str = "fig13_validation") -> list[Path]:
    """Errors of the springs model against the full-resolution reference: one panel per metric
    (approach, stiffness, real contact area at equal force), error [%] against the element size,
    one colour per position, one marker per load.

    Parameters
    ----------
    study : Study
        The study.
    out_dir : Path
        Figure folder.
    name : str
        File stem.
    """
    import matplotlib.pyplot as plt

    errors = study.errors()
    titles = {
        "approach": "approach at equal force",
        "stiffness": "contact stiffness at equal force",
        "area": "real contact area at equal force",
    }
    markers = ["o", "s", "^", "D", "v"]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharex=True)
    for ax, metric in zip(axes, METRICS, strict=True):
        for c, (pos, by_n) in enumerate(errors.items()):
            for j, load in enumerate(study.loads):
                ns = [n for n in sorted(by_n) if by_n[n][load] is not None]
                size = [20.0 / n for n in ns]  # [mm]: the 2 cm window over n elements
                vals = [100 * by_n[n][load][metric] for n in ns]
                edge = study.at_edge(pos, load)  # open markers: contact at the window's edge
                ax.plot(
                    size,
                    vals,
                    marker=markers[j % len(markers)],
                    color=f"C{c}",
                    markerfacecolor="none" if edge else f"C{c}",
                    label=(f"{pos}, {load:.0f} N" + (" (edge)" if edge else ""))
                    if metric == "approach"
                    else None,
                    lw=1,
                    ms=4,
                )
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_title(titles[metric], fontsize=10)
        ax.set_xlabel("element size [mm]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("springs model - reference [% of reference]")
    fig.legend(loc="center right", fontsize=7, ncol=1)
    title = "Interfacial springs vs full-resolution rigid contact (scan resolution)"
    if study.edges():
        title += "\nopen markers: the reference's contact reaches the window's edge"
    fig.suptitle(title, fontsize=10 if study.edges() else None)
    fig.tight_layout(rect=(0, 0, 0.9, 0.95))
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in ("png", "pdf"):
        path = out_dir / f"{name}.{ext}"
        fig.savefig(path, dpi=150)
        paths.append(path)
    plt.close(fig)
    return paths


def report_section(study: Study, window_samples: int | None = None) -> list[str]:
    """The report's section: what was compared, the 20 x 20 table, the summary over all
    discretisations, the timing.

    Parameters
    ----------
    study : Study
        The study.
    window_samples : int, optional
        Road samples per window side (for the text).
    """
    errors = study.errors()
    lines = [
        "## Validation: the springs model against the full-resolution reference",
        "",
        "The same tread on the same 2 cm windows, solved at the scan's own resolution "
        + (f"({window_samples} x {window_samples} road samples) " if window_samples else "")
        + "with rigid contact (`tyreroad reference`): the check the paper could not make "
        "(sec. 5). Relative errors of the springs model at equal total force; a negative "
        "approach error means the model reaches the force at a smaller approach.",
        "",
        "### Standard discretisation (20 x 20 elements of 1 mm)",
        "",
        *error_table(study, discretisation=20),
        "",
        "### Every discretisation: largest |error| over positions and loads",
        "",
        "| elements | approach | stiffness | area |",
        "|---|---|---|---|",
    ]
    ns = sorted({n for by_n in errors.values() for n in by_n})
    for n in ns:
        cells = []
        for metric in METRICS:
            vals = [
                abs(err[metric])
                for by_n in errors.values()
                for err in by_n.get(n, {}).values()
                if err is not None
            ]
            cells.append(f"{100 * max(vals):.1f} %" if vals else "-")
        lines.append(f"| {n}x{n} | " + " | ".join(cells) + " |")
    if study.variants:
        lines += [
            "",
            "### Refined and representative laws (20 x 20)",
            "",
            '`calibrated` (`[springs] law = "calibrated"`): each element\'s law from a '
            "full-resolution rigid solve of its own samples alone (no neighbours), made "
            "consistent with the element's bulk compliance. `average`: one law (the mean of the "
            "punch laws) for every element. `drawn 5`: the paper's sec. 5 proposal, 5 laws "
            "drawn at random from the elements' punch laws and dealt out at random (three "
            "seeds).",
            "",
            *variant_table(study),
            "",
            *_gap_summary(study),
        ]
    ref_seconds = sum(v for k, v in study.seconds.items() if k.startswith("reference"))
    springs_seconds = sum(v for k, v in study.seconds.items() if k.startswith("springs"))
    laws_seconds = sum(v for k, v in study.seconds.items() if k.startswith("variants"))
    total = study.seconds.get("total")
    wall = f"{total:.1f} s wall for the whole study; " if total is not None else ""
    lines += [
        "",
        f"Full table: `validation.md`. Study time: {wall}summed over the positions (which may run "
        f"in parallel processes), reference {ref_seconds:.1f} s, springs models "
        f"{springs_seconds:.1f} s, refined and representative laws {laws_seconds:.1f} s "
        "(cached on reruns).",
        "",
    ]
    return lines


def _gap_summary(study: Study) -> list[str]:
    """Mean |error| over positions and loads per law: how much of the gap each closes."""
    base = study.errors()
    rows = {"punch (paper)": {p: base[p][20] for p in base if 20 in base[p]}}
    for pos, by_v in study.variant_errors().items():
        for name, by_load in by_v.items():
            rows.setdefault(name, {})[pos] = by_load
    lines = ["| law | mean abs approach error | stiffness | area |", "|---|---|---|---|"]
    for name, by_pos in rows.items():
        cells = []
        for metric in METRICS:
            vals = [
                abs(err[metric])
                for by_load in by_pos.values()
                for err in by_load.values()
                if err is not None
            ]
            cells.append(f"{100 * sum(vals) / len(vals):.1f} %" if vals else "-")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def write_validation(study: Study, out: Path) -> Path:
    """validation.md: the full error table (every position, discretisation and load) and the
    reference values.

    Parameters
    ----------
    study : Study
        The study.
    out : Path
        The demo folder.
    """
    lines = ["# Validation: springs model vs full-resolution reference", ""]
    lines += error_table(study)
    if study.variants:
        lines += ["", "## Refined and representative laws (20 x 20)", "", *variant_table(study)]
    lines += [
        "",
        "## Reference values",
        "",
        "| position | load [N] | approach [um] | stiffness [MN/m] | area [mm2] | load on the "
        "window's boundary pixels |",
        "|---|---|---|---|---|---|",
    ]
    rows = []
    for pos, by_load in study.reference.items():
        for load, v in by_load.items():
            mark = f" {EDGE_MARK}" if study.at_edge(pos, load) else ""
            share = f"{100 * v['edge_share']:.1f} %" if "edge_share" in v else "-"
            rows.append(
                f"| {pos} | {load:.0f}{mark} | {v['approach'] * 1e6:.2f} | "
                f"{v['stiffness'] / 1e6:.4f} | {v['area'] * 1e6:.3f} | {share} |"
            )
    lines += with_edge_note(study, rows)
    lines.append("")
    return write_text(out / "validation.md", "\n".join(lines))

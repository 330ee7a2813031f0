"""The validation study: the interfacial-springs model against the full-resolution reference.

The paper (Andersson & Kropp 2008, sec. 5) could only validate its springs "indirectly". Here
the same tread on the same road window is solved twice:

- the model: n x n elements of the window (element size W/n), each with its interfacial spring
  (sec. 2.6, eqs. 34-36), static method (``g_static``), springs formulation;
- the reference: every road sample an element, rigid formulation (no springs needed: the
  roughness is resolved), constrained conjugate gradients (:mod:`contact.reference.stage`).

Both start at ``delta = 0`` when the highest road sample first touches (the highest sample is
the highest matching point), so approaches compare directly. At equal total force F the study
reports the model's relative errors against the reference in

- approach ``delta(F)``,
- tangent contact stiffness ``K(F)``,
- real contact area ``A(F)``: the model's estimate is the sum of the elements' ``A_e(zeta_e)``
  (eq. 34, the area of the samples above ``z_max - zeta``) at their compressions; the
  reference's is the area of the pixels in contact.

The model is evaluated on its quasi-static curve and interpolated linearly in F; the reference is
solved at each F by force control. The static Green's functions of both come from
:mod:`tread_model.static` (they agree with the dynamic quadrature path's g_static to ~3e-11).
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from tyreroad.contact.config import ContactConfig, RoadConfig, SpringsConfig
from tyreroad.contact.interface.laws import SpringLaws, table_force
from tyreroad.contact.interface.springs import compute_springs, contact_area, discretise
from tyreroad.contact.reference.config import ReferenceConfig
from tyreroad.contact.reference.stage import (
    ReferenceWarning,
    compute_reference,
    edge_message,
    window_heights,
)
from tyreroad.contact.solver import fullres
from tyreroad.contact.solver.dataset import central_kernel
from tyreroad.contact.solver.drivers import SolverSettings, run_static
from tyreroad.contact.solver.loading import ramp_approaches
from tyreroad.contact.solver.operator import Compliance
from tyreroad.threads import with_pinned_threads
from tyreroad.tread_model import static
from tyreroad.tread_model.config import GridConfig, TreadConfig
from tyreroad.tread_model.tread import Tread

METRICS = ("approach", "stiffness", "area")


@dataclass
class Curve:
    """A force-approach relation with stiffness and real contact area (arrays over steps)."""

    approach: np.ndarray  # [m]
    force: np.ndarray  # [N]
    stiffness: np.ndarray  # [N m-1]
    area: np.ndarray  # [m2]

    def at(self, load: float) -> dict[str, float] | None:
        """Approach, stiffness and area at total force ``load`` [N] (linear in F on the loading
        branch), or None when the curve does not reach it.

        Parameters
        ----------
        load : float
            Total force [N].
        """
        f = np.maximum.accumulate(self.force)
        if load > f[-1]:
            return None
        return {
            "approach": float(np.interp(load, f, self.approach)),
            "stiffness": float(np.interp(load, f, self.stiffness)),
            "area": float(np.interp(load, f, self.area)),
        }


def springs_curve(
    road: xr.DataArray,
    road_cfg: RoadConfig,
    grid: GridConfig,
    tread: TreadConfig,
    springs_cfg: SpringsConfig,
    approaches: np.ndarray,
    springs: xr.Dataset | None = None,
    law=None,
    area_law: tuple[np.ndarray, np.ndarray] | None = None,
    until_force: float | None = None,
) -> Curve:
    """The springs model's quasi-static curve (static method) on ``grid`` at ``road_cfg.origin``.

    ``springs``: a springs.nc of that window (computed if None); ``law``: laws overriding its
    own (a refined or representative law set), with ``area_law`` = (compression, area) tables
    (n_el, samples) [m], [m2] of the contact area those laws predict.

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m].
    road_cfg : RoadConfig
        ``[road]`` (its origin is the window's corner).
    grid : GridConfig
        ``[grid]``: the elements.
    tread : TreadConfig
        ``[tread]``.
    springs_cfg : SpringsConfig
        ``[springs]``.
    approaches : ndarray
        Approaches [m] of the quasi-static ramp.
    springs : xr.Dataset, optional
        A springs.nc of this window (computed when None).
    law
        Laws replacing the dataset's own.
    area_law : tuple[ndarray, ndarray], optional
        (compression, area) tables (n_el, samples) [m], [m2] the replacing laws predict.
    until_force : float, optional
        Stop the ramp after the first step whose total force reaches this [N]: the curve
        below it, and so :meth:`Curve.at` at every load up to it, is the full ramp's (a
        prefix of the same solves).
    """
    if springs is None:
        springs = compute_springs(road, road_cfg, grid, tread, springs_cfg)
    n_y, n_x = springs.sizes["y"], springs.sizes["x"]
    youngs = Tread.from_config(tread).static_modulus
    kernel = static.static_element_greens(
        grid.element_size, n_x, n_y, youngs, tread.poisson_ratio, tread.thickness, tread.base
    )
    compliance = Compliance(central_kernel(kernel, n_y, n_x), (n_y, n_x))
    laws = law if law is not None else SpringLaws.from_dataset(springs)
    z1 = np.asarray(springs["z_max"].transpose("y", "x").values, float).ravel()
    trace = run_static(
        compliance, z1, approaches, laws, SolverSettings("springs"), stop_force=until_force
    )
    a = trace.arrays()
    compression = np.maximum(a["compression"], 0.0)  # (steps, elements)
    touching = a["compression"].T > 0  # an element out of contact has no area (eq. 34 at zeta<0)
    if area_law is None and springs.attrs.get("law", "punch") == "calibrated":
        area_law = area_tables(springs)  # the area of the calibrated solves
    if area_law is not None:
        comp, tab = area_law
        area = np.array(
            [np.interp(compression[:, e], comp[e], tab[e]) for e in range(comp.shape[0])]
        )
    else:  # eq. 34 exactly, from the element's samples
        samples = discretise(road, road_cfg.origin, grid.element_size, grid.elements)
        depths = samples.z_max[:, None] - samples.heights
        area = contact_area(depths, compression.T, samples.sample_area)  # (elements, steps)
    return Curve(
        a["approach"], a["total_force"], a["contact_stiffness"], (area * touching).sum(axis=0)
    )


def reference_points(
    road: xr.DataArray,
    road_cfg: RoadConfig,
    window: GridConfig,
    tread: TreadConfig,
    loads: Sequence[float],
    tolerance: float = 1e-6,
) -> tuple[dict[float, dict[str, float]], xr.Dataset]:
    """The reference at each load [N] (force control): approach, stiffness, area, ``edge``
    (whether its contact set reaches the window's edge: recorded, not warned about here, so
    that the study names every such case once, :func:`run_study`) and ``edge_share`` (the
    share of the load on the window's boundary pixels); and its reference.nc
    dataset (the pressure maps are its ``element_force`` steps).

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m].
    road_cfg : RoadConfig
        ``[road]``.
    window : GridConfig
        ``[grid]`` whose extent is the window.
    tread : TreadConfig
        ``[tread]``.
    loads : Sequence[float]
        Total forces [N].
    tolerance : float
        Relative gap tolerance of the solves [1].
    """
    cfg = ReferenceConfig(loads=tuple(float(v) for v in loads), map_loads=(), tolerance=tolerance)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReferenceWarning)  # reported per load in ``edge``
        ds = compute_reference(road, road_cfg, window, tread, ContactConfig(), cfg)
    out = {}
    for i, load in enumerate(loads):
        out[float(load)] = {
            "approach": float(ds["approach"].values[i]),
            "stiffness": float(ds["contact_stiffness"].values[i]),
            "area": float(ds["contact_area"].values[i]),
            "edge": bool(ds["at_edge"].values[i]),
            "edge_share": _edge_share(ds["element_force"].values[i]),
        }
    return out, ds


def _edge_share(force: np.ndarray) -> float:
    """The share of the total force [1] carried by the window's boundary pixels."""
    f = np.asarray(force, float)
    inner = f[1:-1, 1:-1].sum() if min(f.shape) > 2 else 0.0
    total = f.sum()
    return float((total - inner) / total) if total > 0 else 0.0


def area_tables(springs: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """(law_compression, law_area) of a springs.nc as (n_el, samples) arrays [m], [m2].

    Parameters
    ----------
    springs : xr.Dataset
        A springs.nc.
    """
    n_el = springs.sizes["y"] * springs.sizes["x"]
    comp = springs["law_compression"].transpose("y", "x", ...).values.reshape(n_el, -1)
    area = springs["law_area"].transpose("y", "x", ...).values.reshape(n_el, -1)
    return comp, area


def average_area(tables: tuple[np.ndarray, np.ndarray], grid: np.ndarray) -> np.ndarray:
    """The mean over elements of A(zeta) on ``grid`` [m] (beyond a table: its last area).

    Parameters
    ----------
    tables : tuple[ndarray, ndarray]
        (compression, area) tables (n_el, samples) [m], [m2].
    grid : ndarray
        Compressions [m].
    """
    comp, area = tables
    return np.mean([np.interp(grid, comp[e], area[e]) for e in range(comp.shape[0])], axis=0)


def average_law(laws: SpringLaws, samples: int = 128) -> SpringLaws:
    """One law for every element: the mean over elements of k(zeta) on a common compression
    grid up to the largest table end (each law continued with its last stiffness beyond its own
    end, as the solver does), F its integral. The elements keep their own matching points.

    Parameters
    ----------
    laws : SpringLaws
        The elements' laws.
    samples : int
        Points of the common compression grid.
    """
    n_el = laws.compression.shape[0]
    top = float(np.max(laws.compression[:, -1]))
    grid = top * np.linspace(0.0, 1.0, samples) ** 2
    stiff = np.empty((n_el, samples))
    for e in range(n_el):
        c, k = laws.compression[e], laws.stiffness[e]
        stiff[e] = np.where(grid > c[-1], k[-1], np.interp(grid, c, k))
    mean_k = stiff.mean(axis=0)
    # F from k as the table representation integrates it (k piecewise linear), so that the
    # pair is consistent for Newton's method
    mean_f = table_force(grid[None, :], mean_k[None, :])[0]
    tile = np.tile
    return SpringLaws(
        tile(grid, (n_el, 1)),
        tile(mean_f, (n_el, 1)),
        tile(mean_k, (n_el, 1)),
        np.full(n_el, top),
        "table",
        None,
        None,
    )


def drawn_laws(laws: SpringLaws, count: int, seed: int) -> tuple[SpringLaws, np.ndarray]:
    """The paper's sec. 5 proposal: ``count`` representative laws drawn at random from the
    elements' laws, and every element given one of them at random (seeded); also the index of
    the element whose law each element got.

    Parameters
    ----------
    laws : SpringLaws
        The elements' laws.
    count : int
        Number of representative laws drawn.
    seed : int
        Random seed.
    """
    rng = np.random.default_rng(seed)
    n_el = laws.compression.shape[0]
    pool = rng.choice(n_el, size=count, replace=False)
    pick = pool[rng.integers(0, count, size=n_el)]
    drawn = SpringLaws(
        laws.compression[pick],
        laws.force[pick],
        laws.stiffness[pick],
        laws.saturation_compression[pick],
        "table",
        None,
        None,
    )
    return drawn, pick


VARIANTS = ("calibrated", "average", "drawn 5 (seed 1)", "drawn 5 (seed 2)", "drawn 5 (seed 3)")


def variant_curves(
    road,
    road_cfg,
    grid,
    tread,
    springs_cfg,
    approaches,
    punch: xr.Dataset | None = None,
    until_force: float | None = None,
) -> dict[str, Curve]:
    """The model with refined or simplified laws on one window: the calibrated per-element
    laws, one average law, and three random draws of 5 representative laws (of the punch
    laws, the paper's).

    Parameters
    ----------
    road
        ``height(y, x)`` [m].
    road_cfg
        ``[road]``.
    grid
        ``[grid]``.
    tread
        ``[tread]``.
    springs_cfg
        ``[springs]``.
    approaches
        Approaches [m] of the ramp.
    punch : xr.Dataset, optional
        The springs.nc of the paper's punch laws on this window and grid (computed if None).
    until_force : float, optional
        Each ramp stops once it reaches this total force [N] (:func:`springs_curve`).
    """
    import dataclasses

    if punch is None:
        punch = compute_springs(road, road_cfg, grid, tread, springs_cfg)
    laws = SpringLaws.from_dataset(punch)
    calibrated = compute_springs(
        road, road_cfg, grid, tread, dataclasses.replace(springs_cfg, law="calibrated")
    )
    out = {
        "calibrated": springs_curve(
            road,
            road_cfg,
            grid,
            tread,
            springs_cfg,
            approaches,
            calibrated,
            until_force=until_force,
        )
    }
    tables = area_tables(punch)
    mean = average_law(laws)
    grid_c = mean.compression[0]
    mean_area = np.tile(average_area(tables, grid_c), (mean.compression.shape[0], 1))
    out["average"] = springs_curve(
        road,
        road_cfg,
        grid,
        tread,
        springs_cfg,
        approaches,
        punch,
        mean,
        (mean.compression, mean_area),
        until_force,
    )
    for seed in (1, 2, 3):
        drawn, pick = drawn_laws(laws, 5, seed)
        out[f"drawn 5 (seed {seed})"] = springs_curve(
            road,
            road_cfg,
            grid,
            tread,
            springs_cfg,
            approaches,
            punch,
            drawn,
            (tables[0][pick], tables[1][pick]),
            until_force,
        )
    return out


@dataclass
class Study:
    """Results of the study: errors[position][discretisation][load][metric] (relative, the
    model minus the reference over the reference; None where the model does not reach the
    load), and the values themselves."""

    loads: tuple[float, ...]
    reference: dict = field(default_factory=dict)  # position -> load -> metric -> value
    model: dict = field(default_factory=dict)  # position -> n -> load -> metric -> value | None
    seconds: dict = field(default_factory=dict)
    variants: dict = field(default_factory=dict)  # position -> variant -> load -> metric | None

    def _relative_errors(self, results: dict) -> dict:
        """``results[position][key][load][metric]`` relative to the reference at that load."""
        out: dict = {}
        for pos, by_key in results.items():
            for key, by_load in by_key.items():
                for load, values in by_load.items():
                    ref = self.reference[pos][load]
                    out.setdefault(pos, {}).setdefault(key, {})[load] = (
                        None if values is None else {m: values[m] / ref[m] - 1.0 for m in METRICS}
                    )
        return out

    def edges(self) -> dict[str, list[float]]:
        """Position -> the loads [N] at which the reference's contact reaches the window's edge
        (only positions with any)."""
        out: dict[str, list[float]] = {}
        for pos, by_load in self.reference.items():
            loads = [load for load, v in by_load.items() if v.get("edge")]
            if loads:
                out[pos] = loads
        return out

    def at_edge(self, position: str, load: float) -> bool:
        """Whether the reference's contact at ``position`` and ``load`` [N] reaches the
        window's edge.

        Parameters
        ----------
        position : str
            The position's name.
        load : float
            Total force [N].
        """
        return bool(self.reference.get(position, {}).get(load, {}).get("edge"))

    def variant_errors(self) -> dict:
        """Relative errors of the refined and representative laws (as :meth:`errors`)."""
        return self._relative_errors(self.variants)

    def errors(self) -> dict:
        """errors[position][n][load][metric]: model / reference - 1 (None: not reached)."""
        return self._relative_errors(self.model)


def study_workers(positions: int, workers: int | None = None) -> int:
    """Processes for the study: ``workers`` if given, else the cores this process may run on
    (``os.sched_getaffinity``), at most one per position.

    Parameters
    ----------
    positions : int
        Positions of the study.
    workers : int, optional
        Processes asked for (1: in this process).
    """
    if workers is None:
        try:
            workers = len(os.sched_getaffinity(0))
        except AttributeError:  # not on Linux
            workers = os.cpu_count() or 1
    return max(1, min(int(workers), positions))


@with_pinned_threads
def study_position(
    road: xr.DataArray,
    name: str,
    origin: tuple[float, float],
    discretisations: Sequence[int],
    loads: tuple[float, ...],
    tread: TreadConfig,
    springs_cfg: SpringsConfig,
    window: float,
    approaches: np.ndarray,
    variants: bool,
) -> tuple[dict, dict, dict, dict]:
    """One position of the study: the reference at the loads, the model for every
    discretisation and (``variants``) the refined and representative laws at 20 x 20.

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m].
    name : str
        The position's name (for the timings).
    origin : tuple[float, float]
        Window origin (x0, y0) [m].
    discretisations : Sequence[int]
        Elements per side n.
    loads : tuple[float, ...]
        Total forces [N].
    tread : TreadConfig
        ``[tread]``.
    springs_cfg : SpringsConfig
        ``[springs]``.
    window : float
        Window edge [m].
    approaches : ndarray
        The model's quasi-static ramp [m].
    variants : bool
        Also the refined and representative laws.

    Returns
    -------
    reference, model, variants, seconds : dict
        ``load -> metric``, ``n -> load -> metric``, ``variant -> load -> metric`` and timings.
    """
    road_cfg = RoadConfig(origin=tuple(origin))
    seconds: dict[str, float] = {}
    start = time.perf_counter()
    grid_ref = GridConfig(element_size=window / 20, elements=(20, 20))
    reference, _ = reference_points(road, road_cfg, grid_ref, tread, loads)
    seconds[f"reference {name}"] = time.perf_counter() - start
    start = time.perf_counter()
    model: dict = {}
    top = max(loads)  # the ramps stop there: the curves below it are all the study reads
    punch = {}  # n -> springs.nc, the 20 x 20 one reused by the variants
    for n in discretisations:
        grid = GridConfig(element_size=window / n, elements=(n, n))
        punch[n] = compute_springs(road, road_cfg, grid, tread, springs_cfg)
        curve = springs_curve(
            road, road_cfg, grid, tread, springs_cfg, approaches, punch[n], until_force=top
        )
        model[n] = {load: curve.at(load) for load in loads}
    seconds[f"springs {name}"] = time.perf_counter() - start
    laws: dict = {}
    if variants:  # refined and representative laws on the standard 20 x 20 grid
        start = time.perf_counter()
        grid = GridConfig(element_size=window / 20, elements=(20, 20))
        curves = variant_curves(
            road, road_cfg, grid, tread, springs_cfg, approaches, punch.get(20), top
        )
        laws = {v: {load: c.at(load) for load in loads} for v, c in curves.items()}
        seconds[f"variants {name}"] = time.perf_counter() - start
    return reference, model, laws, seconds


def run_study(
    road: xr.DataArray,
    positions: dict[str, tuple[float, float]],
    discretisations: Sequence[int],
    loads: Sequence[float],
    tread: TreadConfig | None = None,
    springs_cfg: SpringsConfig | None = None,
    window: float = 0.02,
    max_approach: float = 6e-4,
    approach_steps: int = 100,
    log: Callable[[str], None] = lambda message: None,
    variants: bool = True,
    workers: int | None = None,
) -> Study:
    """The springs model for every position and discretisation n x n (element ``window / n``)
    against the reference of each position, at the ``loads`` [N].

    The positions are independent, so they run in ``workers`` processes (default: the cores
    this process may use, :func:`study_workers`); each process runs its positions exactly as
    one process would (BLAS and FFTs on one thread each), so the results do not depend on the
    number of workers beyond rounding (FFTW's measured plans may differ between processes).

    Parameters
    ----------
    road : xr.DataArray
        ``height(y, x)`` [m] at scan resolution.
    positions : dict[str, tuple[float, float]]
        Name -> window origin (x0, y0) [m].
    discretisations : Sequence[int]
        Elements per side n.
    loads : Sequence[float]
        Total forces [N] compared.
    tread : TreadConfig, optional
        ``[tread]`` (default the paper's).
    springs_cfg : SpringsConfig, optional
        ``[springs]`` (default).
    window : float
        Window edge [m].
    max_approach : float
        Largest approach of the model's ramp [m].
    approach_steps : int
        Steps of the ramp.
    log : Callable[[str], None]
        One-line messages.
    variants : bool
        Also the calibrated, average and drawn laws at 20 x 20.
    workers : int, optional
        Processes (1: all in this process; default :func:`study_workers`).
    """
    tread = tread or TreadConfig()
    springs_cfg = springs_cfg or SpringsConfig()
    approaches = ramp_approaches(max_approach, approach_steps)
    study = Study(tuple(float(v) for v in loads))
    jobs = {
        name: (road, name, tuple(origin), tuple(discretisations), study.loads, tread)
        + (springs_cfg, window, approaches, variants)
        for name, origin in positions.items()
    }
    workers = study_workers(len(jobs), workers)

    def keep(name: str, result: tuple[dict, dict, dict, dict]) -> None:
        study.reference[name], study.model[name], laws, seconds = result
        if variants:
            study.variants[name] = laws
        study.seconds.update(seconds)
        done = ", ".join(f"{k.split()[0]} {v:.1f} s" for k, v in seconds.items())
        log(f"validation: {name} ({done})")

    if workers == 1:
        for name, job in jobs.items():
            keep(name, study_position(*job))
    else:
        _in_processes(jobs, workers, keep, road, positions, window)
    at_edge = study.edges()
    if at_edge:  # once for the study, naming every case (the workers' own warnings are off)
        cases = "; ".join(
            f"{pos} at {', '.join(f'{f:.0f}' for f in fs)} N" for pos, fs in at_edge.items()
        )
        warnings.warn(
            edge_message([], where=f"({cases}; flagged in the study's tables)"),
            ReferenceWarning,
            stacklevel=2,
        )
    return study


def _in_processes(jobs: dict, workers: int, keep: Callable, road, positions, window) -> None:
    """Run the positions' ``jobs`` in ``workers`` processes, handing each result to ``keep``
    in the positions' order (:func:`run_study`)."""
    import multiprocessing
    import threading
    from concurrent.futures import ProcessPoolExecutor

    # fork: the children start with the road, the imports, numba's compiled kernels and the
    # reference window's FFTW plans, measured once here. Forking a process that runs other
    # Python threads (a dask client, say) can deadlock a child on a lock held by one of them:
    # then spawn (the children import and plan themselves, a few seconds each).
    if threading.active_count() == 1:
        first = next(iter(positions.values()))
        grid_ref = GridConfig(element_size=window / 20, elements=(20, 20))
        fullres.plan_window(window_heights(road, first, grid_ref)[0].shape)
        context = multiprocessing.get_context("fork")
    else:
        context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = {name: pool.submit(study_position, *job) for name, job in jobs.items()}
        for name, future in futures.items():  # in the positions' order
            keep(name, future.result())


EDGE_MARK = "*"


def edge_note(study: Study) -> str:
    """What ``EDGE_MARK`` means, with the share of the load the window's boundary pixels carry
    in the flagged cases.

    Parameters
    ----------
    study : Study
        The study.
    """
    shares = [
        100 * v["edge_share"]
        for pos, by_load in study.reference.items()
        for load, v in by_load.items()
        if study.at_edge(pos, load) and "edge_share" in v
    ]
    carried = (
        f" (the window's boundary pixels carry {min(shares):.1f}-{max(shares):.1f} % of the load)"
        if shares
        else ""
    )
    return (
        f"{EDGE_MARK} the reference's contact reaches the window's edge at this load{carried}. "
        "The window is the tread block: beyond it neither model has road in contact (the "
        "springs model's block is the same window), so both solve the same problem, and a road "
        "of stones cut by the window carries load on its edge."
    )


def _load_cell(study: Study, pos: str, load: float) -> str:
    return f"{load:.0f} {EDGE_MARK}" if study.at_edge(pos, load) else f"{load:.0f}"


def with_edge_note(study: Study, lines: list[str]) -> list[str]:
    """``lines`` and, when the study has a load whose reference reaches the window's edge, the
    note saying what its flag means (:func:`edge_note`).

    Parameters
    ----------
    study : Study
        The study.
    lines : list[str]
        Markdown rows of a table.
    """
    return [*lines, "", edge_note(study)] if study.edges() else lines


def variant_table(study: Study) -> list[str]:
    """Markdown rows: position, law, load, the three relative errors [%] (20 x 20 elements),
    the paper's per-element punch laws first; loads whose reference reaches the window's edge
    flagged (``EDGE_MARK``, explained below the table).

    Parameters
    ----------
    study : Study
        The study.
    """
    lines = [
        "| position | law | load [N] | approach error | stiffness error | area error |",
        "|---|---|---|---|---|---|",
    ]
    base = study.errors()
    for pos, by_v in study.variant_errors().items():
        rows = {"punch (paper)": base.get(pos, {}).get(20, {}), **by_v}
        for name, by_load in rows.items():
            for load, err in by_load.items():
                if err is None:
                    cells = "not reached | - | -"
                else:
                    cells = " | ".join(f"{100 * err[m]:+.1f} %" for m in METRICS)
                lines.append(f"| {pos} | {name} | {_load_cell(study, pos, load)} | {cells} |")
    return with_edge_note(study, lines)


def error_table(study: Study, discretisation: int | None = None) -> list[str]:
    """Markdown rows: position, elements, load, the three relative errors [%]; loads whose
    reference reaches the window's edge flagged (``EDGE_MARK``, explained below the table).

    Parameters
    ----------
    study : Study
        The study.
    discretisation : int, optional
        Only this n (default all).
    """
    lines = [
        "| position | elements | load [N] | approach error | stiffness error | area error |",
        "|---|---|---|---|---|---|",
    ]
    for pos, by_n in study.errors().items():
        for n, by_load in by_n.items():
            if discretisation is not None and n != discretisation:
                continue
            for load, err in by_load.items():
                if err is None:
                    cells = "not reached | - | -"
                else:
                    cells = " | ".join(f"{100 * err[m]:+.1f} %" for m in METRICS)
                lines.append(f"| {pos} | {n}x{n} | {_load_cell(study, pos, load)} | {cells} |")
    return with_edge_note(study, lines)

"""Benchmark cases of the springs stage (``tyreroad bench``).

- ``springs.window_20x20``: springs.nc of the paper's standard window, 20 x 20 elements of 1 mm on
  a 38 um scan (26-27 samples per axis, ~700 per element) of the dense-asphalt recipe, from a cold
  start (kappa table and punch integral built, as in a fresh ``tyreroad springs``). Target < 2 s.
  Also reports the warm time (tables cached) and the time of one SpringLaws.evaluate on 15,000
  compressions (what the solver calls every Newton iteration at footprint scale).
- ``springs.kappa_table``: the kappa(a/h) table of one (nu, base): 81 Nystrom solves.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from tyreroad.bench import BenchCase
from tyreroad.contact.config import RoadConfig, SpringsConfig
from tyreroad.contact.interface import punch, springs
from tyreroad.contact.interface.laws import SpringLaws
from tyreroad.tread_model.config import GridConfig, TreadConfig


def _clear_caches() -> None:
    for cached in (punch._table, punch._interpolant, punch._extension, springs.punch_integral):
        cached.cache_clear()


def _window_20x20(n: int = 20) -> dict:
    """The springs.nc of an n x n window of 1 mm elements (20: the case; fewer: its smoke run)."""
    from tyreroad.contact.road import synthetic as roughness

    side = (n + 4) * 1e-3  # the window and a 2 mm margin around it
    recipe = dataclasses.replace(roughness.RECIPES["dense_asphalt_0_8"], size=(side, side))
    road = roughness.synthetic_road(recipe)
    args = (
        road,
        RoadConfig(origin=(0.002, 0.002)),
        GridConfig(element_size=1e-3, elements=(n, n)),
        TreadConfig(),
        SpringsConfig(),
    )
    _clear_caches()
    t0 = time.perf_counter()
    ds = springs.compute_springs(*args)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    springs.compute_springs(*args)
    warm = time.perf_counter() - t0
    laws = SpringLaws.from_dataset(ds)
    rng = np.random.default_rng(0)
    m = 15000
    idx = rng.integers(0, laws.saturation_compression.size, m)
    zeta = rng.uniform(-0.1, 1.1, m) * laws.saturation_compression[idx]
    laws.evaluate(zeta, idx)
    t0 = time.perf_counter()
    repeats = 20
    for _ in range(repeats):
        laws.evaluate(zeta, idx)
    evaluate = (time.perf_counter() - t0) / repeats
    samples = int(ds.samples_per_element.values.sum())
    return {
        "seconds": cold,
        "warm_seconds": warm,
        "evaluate_15000_seconds": evaluate,
        "samples": samples,
        "samples_per_element": samples / n**2,
        "table_error_max": float(ds.table_error.max()),
        "polynomial_error_median": float(np.median(ds.polynomial_error.values)),
        "polynomial_monotone_fraction": float(ds.polynomial_monotone.mean()),
    }


def _kappa_table() -> dict:
    _clear_caches()
    t0 = time.perf_counter()
    punch._table(0.48, "bonded")
    seconds = time.perf_counter() - t0
    n = [punch.panels_for(v) * punch.PANEL_ORDER for v in np.logspace(-3, 2, 81)]
    flops = float(sum(k**3 / 3.0 for k in n))  # the Cholesky factorisations
    return {"seconds": seconds, "flops": flops, "largest_system": max(n)}


CASES: list[BenchCase] = [
    BenchCase(
        "springs.window_20x20",
        "springs.nc of 20 x 20 elements of 1 mm at 38 um (~700 samples each), cold start",
        _window_20x20,
        target_seconds=2.0,
        smoke=lambda: _window_20x20(4),
    ),
    BenchCase(
        "springs.kappa_table",
        "kappa(a/h) table for nu = 0.48, bonded: 81 Nystrom solves (a/h = 1e-3 .. 100)",
        _kappa_table,
        target_seconds=0.5,
        smoke=_kappa_table,  # 0.2-0.5 s: its own smoke run
    ),
]

"""Benchmark cases: each stage lists its standard cases; ``tyreroad bench`` runs and tabulates them.

A case's ``run()`` does its own set-up, times only the work being measured and returns a dict of
metrics: at least ``seconds``; where a floor is known, ``floor_seconds`` (from counted flops and
bytes) and free-form numbers such as ``steps_per_second``, ``flops``, ``bytes``,
``peak_memory_mib``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class BenchCase:
    """One standard performance case of a stage, listed in that stage's ``bench.py`` ``CASES``.

    Attributes
    ----------
    name : str
        Short unique name (``tyreroad bench --only`` matches it).
    description : str
        What is measured, in one line.
    run : callable
        ``run() -> dict`` of metrics: at least ``seconds`` [s]; where known ``floor_seconds`` [s].
    target_seconds : float, optional
        The time the case should stay under [s].
    slow : bool
        A footprint-scale case, skipped by ``tyreroad bench --quick``.
    smoke : callable, optional
        ``smoke() -> dict``: the same code path as ``run`` on reduced sizes and steps (seconds,
        not minutes), returning the same metrics; what the test suite runs to check that the
        case works (its numbers are not speeds worth quoting).
    """

    name: str
    description: str
    run: Callable[[], dict]
    target_seconds: float | None = None
    slow: bool = False  # footprint-scale cases; skipped by ``tyreroad bench --quick``
    smoke: Callable[[], dict] | None = None

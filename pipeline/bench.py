"""``tyreroad bench``: the stages' standard performance cases in one table and a JSON file.

Each stage lists its cases as ``CASES`` (a list of :class:`tyreroad.bench.BenchCase`) in
the ``bench`` module beside it (:data:`MODULES`). A case's ``run()`` times its own work and
returns metrics (at least ``seconds``; ideally ``floor_seconds`` from counted flops and bytes).
The JSON file records the machine (cpu model, cores, memory, Python, numpy, the BLAS in use)
so that numbers from different machines can be compared. A case's ``smoke`` runs its code path on
reduced sizes (:func:`run_cases` ``smoke=True``): what the test suite runs to check every case
works, in seconds.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib
import json
import os
import platform
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from tyreroad import __version__
from tyreroad.bench import BenchCase
from tyreroad.errors import InputError
from tyreroad.ncio import write_text

MODULES = (
    "tyreroad.tread_model.bench",
    "tyreroad.contact.interface.bench",
    "tyreroad.contact.solver.bench",
    "tyreroad.contact.solver.bench_rolling",
    "tyreroad.contact.reference.bench",
)
KEY_METRICS = 4  # metrics per row in the table; the JSON has them all


def collect(modules: tuple[str, ...] | None = None) -> tuple[list[BenchCase], list[str]]:
    """All cases of the stage modules that exist, and notes about those that do not.

    Parameters
    ----------
    modules : tuple of str, optional
        Module names holding ``CASES`` (default :data:`MODULES`).

    Returns
    -------
    cases : list of BenchCase
        The cases.
    notes : list of str
        One line per module that could not be imported.
    """
    cases, notes = [], []
    for name in MODULES if modules is None else modules:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and name.startswith(exc.name):
                notes.append(f"{name}: not available yet, skipped")
                continue
            raise
        found = getattr(module, "CASES", None)
        if not found:
            notes.append(f"{name}: defines no CASES, skipped")
            continue
        cases += list(found)
    return cases, notes


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gib() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                return round(int(line.split()[1]) / 1024**2, 2)
    except (OSError, ValueError):
        pass
    return None


def machine_info() -> dict[str, Any]:
    """CPU, cores, memory, Python, numpy and BLAS (via threadpoolctl when installed)."""
    import numpy as np

    info: dict[str, Any] = {
        "cpu_model": _cpu_model(),
        "cores": os.cpu_count(),
        "cores_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "memory_gib": _memory_gib(),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "tyreroad": __version__,
    }
    try:
        from threadpoolctl import threadpool_info

        info["blas"] = [
            {k: lib.get(k) for k in ("internal_api", "version", "num_threads", "threading_layer")}
            for lib in threadpool_info()
        ]
    except ImportError:
        blas = np.show_config(mode="dicts").get("Build Dependencies", {}).get("blas", {})
        info["blas"] = {k: blas.get(k) for k in ("name", "version")} if blas else "unknown"
    for name in ("scipy", "pyfftw", "numba", "xarray"):
        try:
            info[name] = importlib.import_module(name).__version__
        except (ImportError, AttributeError):
            pass
    return info


def run_cases(
    cases: list[BenchCase], quick: bool = False, only: str | None = None, smoke: bool = False
) -> list[dict]:
    """Run the selected cases; a case that raises is reported and the others still run.

    Parameters
    ----------
    cases : list of BenchCase
        The cases.
    quick : bool, optional
        Skip the slow (footprint-scale) ones.
    only : str, optional
        Run only cases whose name contains this.
    smoke : bool, optional
        Run each case's ``smoke`` (its code path on reduced sizes: a check that it works, not a
        measurement) instead of ``run``; a case without one is skipped.

    Returns
    -------
    list of dict
        One row per case: name, seconds (median of the repeats), target, floor, metrics, or why
        it was skipped or failed.
    """
    rows = []
    for case in cases:
        if only and only not in case.name:
            continue
        if quick and case.slow:
            rows.append(
                {
                    "name": case.name,
                    "skipped": "slow (--quick)",
                    "target_seconds": case.target_seconds,
                }
            )
            continue
        if smoke and case.smoke is None:
            rows.append(
                {
                    "name": case.name,
                    "skipped": "no smoke run",
                    "target_seconds": case.target_seconds,
                }
            )
            continue
        print(f"running {case.name}: {case.description}", file=sys.stderr, flush=True)
        start = time.perf_counter()
        try:
            metrics = dict(case.smoke() if smoke else case.run())
        except Exception as exc:  # a broken case must not hide the others' numbers
            rows.append(
                {
                    "name": case.name,
                    "error": f"{type(exc).__name__}: {exc}",
                    "traceback": traceback.format_exc(),
                    "target_seconds": case.target_seconds,
                }
            )
            continue
        metrics.setdefault("seconds", time.perf_counter() - start)
        rows.append(
            {
                "name": case.name,
                "description": case.description,
                "target_seconds": case.target_seconds,
                **metrics,
            }
        )
    return rows


def _num(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def table(rows: list[dict]) -> str:
    """A plain-text table: case, seconds, target, floor, ratio to target, key metrics.

    Parameters
    ----------
    rows : list of dict
        The rows of :func:`run_cases`.

    Returns
    -------
    str
        The table.
    """
    fixed = {
        "name",
        "description",
        "seconds",
        "target_seconds",
        "floor_seconds",
        "traceback",
        "skipped",
        "error",
    }
    head = f"{'case':<34} {'seconds':>9} {'target':>8} {'floor':>9} {'ok':>3}  metrics"
    lines = [head, "-" * len(head)]
    for r in rows:
        if "skipped" in r or "error" in r:
            state = r.get("skipped") or f"ERROR {r['error']}"
            lines.append(
                f"{r['name']:<34} {'-':>9} {_num(r.get('target_seconds')):>8} "
                f"{'-':>9} {'-':>3}  {state}"
            )
            continue
        target = r.get("target_seconds")
        ok = "-" if target is None else ("yes" if r["seconds"] <= target else "NO")
        metrics = [(k, v) for k, v in r.items() if k not in fixed and isinstance(v, int | float)]
        extra = ", ".join(f"{k}={_num(v)}" for k, v in metrics[:KEY_METRICS])
        if len(metrics) > KEY_METRICS:
            extra += f", ... ({len(metrics) - KEY_METRICS} more in the JSON)"
        lines.append(
            f"{r['name']:<34} {_num(r['seconds']):>9} {_num(target):>8} "
            f"{_num(r.get('floor_seconds')):>9} {ok:>3}  {extra}"
        )
    return "\n".join(lines)


def report_json(rows: list[dict], notes: list[str]) -> str:
    """The JSON file of a bench run: when, the machine (:func:`machine_info`), notes, the rows.

    Parameters
    ----------
    rows : list of dict
        The rows of :func:`run_cases`.
    notes : list of str
        The notes of :func:`collect`.

    Returns
    -------
    str
        The JSON text.
    """
    report = {
        "created": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "machine": machine_info(),
        "notes": notes,
        "cases": rows,
    }
    return json.dumps(report, indent=1, default=str)


def main_bench(args: argparse.Namespace) -> int:
    """``tyreroad bench [--quick] [--only NAME] [--json FILE]``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status: 0, or 1 when a case failed.
    """
    cases, notes = collect()
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    if args.only and not any(args.only in c.name for c in cases):
        names = ", ".join(c.name for c in cases) or "none"
        raise InputError(
            f"no benchmark case matches --only {args.only!r}", f"use part of one of: {names}"
        )
    rows = run_cases(cases, quick=args.quick, only=args.only)
    print(table(rows))
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, report_json(rows, notes))
    print(f"wrote {path}")
    return 1 if any("error" in r for r in rows) else 0

"""Parameter sweeps over any config key, run on dask.distributed, combined along ``case``.

A ``[sweep]`` table names dotted config keys with a list of values each::

    [sweep]
    parameters = { "road.origin" = [[0.0, 0.0], [0.025, 0.0]], "grid.elements" = [[10, 10]] }
    mode = "product"          # every combination; "zip" pairs the i-th values
    names = ["A", "B", ...]   # optional case labels

Each case is an ordinary run through the same content-addressed cache, so cases whose inputs to a
stage are the same (the same cache key) share that stage's dataset: cases that share the tread,
grid and sampling share one greens.nc, cases that differ only in ``[contact]`` one springs.nc, a
rolling sweep over ``rolling.speed`` one contact.nc. On a cluster every distinct stage key is one
task of the dask graph (it waits for the tasks of its upstream keys), and each case waits for
the tasks of its stages, so no dataset is computed twice however the cases are scheduled. Results
come back as contact datasets and are combined into one ``sweep.nc`` along a ``case`` dimension
with the swept values as coordinates. A failing case is reported and the finished ones are kept.

A config with ``[rolling]`` (whose keys may then be swept too, e.g. ``"rolling.speed"``) makes
every case roll the wheel: ``sweep.nc`` then holds, along ``case``, the scalar summaries of each
case's rolling.nc (:func:`rolling_summary`: the resistance coefficient, the steady-state start
and the steady means of force, approach, resistance and power), not the time series, whose
lengths differ between cases; each case's rolling.nc stays in ``cases/<name>/``.

Workers: a local ``LocalCluster(n_workers, threads_per_worker=1, processes=True)``, an existing
cluster at ``tcp://HOST:PORT`` (its workers must see the cache folder, e.g. on a shared disk), or
``workers=0`` for a serial loop in this process.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import logging
import math
import tempfile
import time
import typing
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np
import xarray as xr

from tyreroad.config import Section, dumps_toml, nearest
from tyreroad.errors import ConfigError, InputError, TyreroadError
from tyreroad.ncio import write_dataset
from tyreroad.pipeline import stages as stages_module
from tyreroad.pipeline.cache import Cache, resolve_directory
from tyreroad.pipeline.config import SECTIONS, Config, parse_config
from tyreroad.pipeline.results import figures_once, place_file
from tyreroad.pipeline.run import run_pipeline
from tyreroad.pipeline.stages import Registry, run_stage, stage_keys
from tyreroad.progress import ProgressCallback

SWEEPABLE = ("tread", "grid", "greens", "road", "springs", "contact", "rolling")
OPTIONAL = ("rolling",)  # sweepable sections a config may lack (None in Config)
TARGET = "contact"  # the stage whose datasets are combined along ``case`` (without [rolling])
ROLLING = "rolling"  # ... and with [rolling]: the scalar summaries of its rolling.nc
CONNECT_TIMEOUT = 5.0  # [s] an unreachable scheduler fails after this long
# [s] what a case costs besides its stages' estimates: reading the road, the cache lookups,
# writing and placing its files (measured 0.3-1 s per case of the 4 x 4-element test case on
# the 2 shared cores, stages cached or not).
CASE_SECONDS = 0.5


@dataclass(frozen=True)
class SweepCase:
    """One case of a sweep.

    Attributes
    ----------
    name : str
        Its label (``sweep.names``, or the values joined).
    values : dict
        The swept dotted config keys and this case's values.
    config : Config
        The whole config of the case (without [sweep]).
    """

    name: str
    values: dict[str, Any]
    config: Config


def sweep_sections(config: Config) -> tuple[str, ...]:
    """The sweepable sections ``config`` has (``[rolling]`` only when it is given).

    Parameters
    ----------
    config : Config
        The whole config.

    Returns
    -------
    tuple of str
    """
    return tuple(s for s in SWEEPABLE if s not in OPTIONAL or getattr(config, s) is not None)


def target_stage(config: Config) -> str:
    """The stage whose results a sweep of ``config`` combines: ``"rolling"`` with ``[rolling]``,
    else ``"contact"``.

    Parameters
    ----------
    config : Config
        The whole config.

    Returns
    -------
    str
    """
    return ROLLING if config.rolling is not None else TARGET


def _require_section(config: Config, dotted: str) -> None:
    """Refuse a key of an optional section (``[rolling]``) the config does not have."""
    section = dotted.split(".")[0]
    if section in OPTIONAL and getattr(config, section) is None:
        raise ConfigError(
            f"sweep.parameters: '{dotted}' is a [{section}] key, but the config has no "
            f"[{section}] section, so no case would use it",
            f"add [{section}] to the config (for [rolling]: speed, radius, load or approach, "
            "start, distance) so that every case rolls the wheel, or sweep a key of another "
            "section",
        )


# --- expanding the [sweep] table --------------------------------------------------------------
def _section_type(hint: Any) -> type[Section] | None:
    """The Section class a field holds (``X`` or ``X | None``), or None for a plain value."""
    for tp in (hint, *typing.get_args(hint)):
        if isinstance(tp, type) and issubclass(tp, Section):
            return tp
    return None


def _field(dotted: str) -> dataclasses.Field:
    """The config field of a dotted key, or a ConfigError naming the nearest valid key."""
    parts = dotted.split(".")
    if parts[0] not in SWEEPABLE:
        guess = nearest(parts[0], SWEEPABLE)
        rest = ".".join(parts[1:])
        raise ConfigError(
            f"sweep.parameters: '{dotted}' is not in a sweepable section",
            f"did you mean '{guess}.{rest}'?"
            if guess
            else f"use a key of {', '.join(f'[{s}]' for s in SWEEPABLE)}",
        )
    if len(parts) == 1:
        raise ConfigError(
            f"sweep.parameters: '{dotted}' names a whole section",
            f"sweep one key, e.g. '{dotted}.KEY'",
        )
    cls: type[Section] = SECTIONS[parts[0]]
    for i, part in enumerate(parts[1:], start=1):
        fields = {f.name: f for f in dataclasses.fields(cls)}
        prefix = ".".join(parts[:i])
        if part not in fields:
            guess = nearest(part, fields)
            raise ConfigError(
                f"sweep.parameters: unknown key '{dotted}'",
                f"did you mean '{prefix}.{guess}'?"
                if guess
                else f"valid keys of [{prefix}]: {', '.join(fields)}",
            )
        sub = _section_type(typing.get_type_hints(cls)[part])
        if i == len(parts) - 1:
            if sub is not None:
                raise ConfigError(
                    f"sweep.parameters: '{dotted}' is a table",
                    f"sweep one of its keys, e.g. '{dotted}.{dataclasses.fields(sub)[0].name}'",
                )
            return fields[part]
        if sub is None:
            raise ConfigError(
                f"sweep.parameters: '{prefix}.{part}' is a value, not a table",
                f"sweep '{prefix}.{part}' itself",
            )
        cls = sub
    raise AssertionError("unreachable")


def field_units(dotted: str) -> str:
    """Units of a dotted config key as declared by its ``option`` ("1" when none).

    Parameters
    ----------
    dotted : str
        E.g. ``"road.origin"``.

    Returns
    -------
    str
        UDUNITS spelling (``"m"``), ``"1"`` for a pure number or an unknown key.
    """
    try:
        return _field(dotted).metadata.get("units") or "1"
    except ConfigError:
        return "1"


def config_dict(config: Config) -> dict[str, dict]:
    """The config as nested TOML-ready dicts (defaults filled in), without [sweep].

    Parameters
    ----------
    config : Config
        The whole config.

    Returns
    -------
    dict of str to dict
    """
    return {
        name: _section_dict(getattr(config, name)) for name in (*sweep_sections(config), "cache")
    }


def _section_dict(section: Section) -> dict[str, Any]:
    """``section.to_dict()`` without the non-finite defaults (``rolling.crown_radius = inf``, a
    cylinder) that a config file cannot spell and :func:`parse_config` refuses; parsing fills
    them in again, so the dict parses back to ``section``."""
    defaults = {f.name: f.default for f in dataclasses.fields(section)}
    return {
        key: value
        for key, value in section.to_dict().items()
        if not (isinstance(value, float) and not math.isfinite(value) and value == defaults[key])
    }


def with_values(config: Config, values: dict[str, Any]) -> Config:
    """``config`` with dotted keys set to ``values``, validated again, and no [sweep].

    Parameters
    ----------
    config : Config
        The whole config.
    values : dict
        Dotted config key -> value (in the key's config units, e.g. [m]).

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
        For an unknown key or a value the key does not accept (naming the case).
    """
    data = config_dict(config)
    for dotted, value in values.items():
        _field(dotted)
        _require_section(config, dotted)
        table = data
        *parents, last = dotted.split(".")
        for part in parents:
            table = table.setdefault(part, {})
        table[last] = list(value) if isinstance(value, tuple) else value
    try:
        return parse_config(data, base_dir=config.base_dir)
    except ConfigError as err:
        keys = ", ".join(f"{k} = {v!r}" for k, v in values.items())
        raise ConfigError(f"sweep case ({keys}): {err.problem}", err.fix) from None


def _label(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "x".join(_label(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def expand_sweep(config: Config) -> list[SweepCase]:
    """The cases of ``config.sweep`` (product or zip of the parameter lists).

    Parameters
    ----------
    config : Config
        A config with a [sweep] table.

    Returns
    -------
    list of SweepCase

    Raises
    ------
    ConfigError
        For an empty sweep, unknown keys, lists of unequal length in zip mode, or names that do
        not match the cases.
    """
    sweep = config.sweep
    params = dict(sweep.parameters)
    if not params:
        raise ConfigError("[sweep] has no parameters", 'add parameters = {"road.origin" = [...]}')
    for key, values in params.items():
        _field(key)
        _require_section(config, key)
        if not isinstance(values, list) or not values:
            raise ConfigError(
                f"sweep.parameters.{key} must be a non-empty list of values",
                f'write "{key}" = [value1, value2, ...]',
            )
    keys = list(params)
    if sweep.mode == "zip":
        lengths = {k: len(v) for k, v in params.items()}
        if len(set(lengths.values())) != 1:
            raise ConfigError(
                f"sweep mode 'zip' needs lists of equal length, got {lengths}",
                "give every parameter the same number of values, or use mode = 'product'",
            )
        combos = list(zip(*(params[k] for k in keys), strict=True))
    else:
        combos = list(itertools.product(*(params[k] for k in keys)))
    if sweep.names is not None and len(sweep.names) != len(combos):
        raise ConfigError(
            f"sweep.names has {len(sweep.names)} labels for {len(combos)} cases",
            "give one name per case, or omit names",
        )
    cases = []
    for i, combo in enumerate(combos):
        values = dict(zip(keys, combo, strict=True))
        name = sweep.names[i] if sweep.names else ",".join(_label(v) for v in combo)
        cases.append(SweepCase(name, values, with_values(config, values)))
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise ConfigError("sweep case names are not unique", "give distinct sweep.names")
    return cases


def check_budget(
    config: Config,
    memory: float | None = None,
    time_limit: float | None = None,
    workers: int = 1,
    stages: Registry | None = None,
) -> list[SweepCase]:
    """Refuse a sweep past the budget before any case runs: every case's stages (each case is
    estimated from its own config, so a swept key that scales the work is seen at its largest),
    memory x ``workers``; and the whole sweep's time, the cases' estimates summed (a stage's
    dataset that cases share, the same cache key, counted once; CASE_SECONDS per case besides)
    over the workers running at once.

    Parameters
    ----------
    config : Config
        A config with a [sweep] table (its ``[limits]`` is the budget).
    memory, time_limit : float, optional
        ``--memory-limit`` [B] and ``--time-limit`` [s].
    workers : int
        Cases running at once (0: serial, as 1).
    stages : Registry, optional
        The stages (default :data:`tyreroad.pipeline.stages.REGISTRY`).

    Returns
    -------
    list of SweepCase
        The cases (expanded and validated).

    Raises
    ------
    ConfigError
        For a case past the budget (naming it) or a sweep whose total time is.
    """
    from tyreroad.limits import enforce, format_duration, limits_with, stage_estimates

    stages = stages_module.REGISTRY if stages is None else stages
    cases = expand_sweep(config)
    limits = limits_with(config.limits, memory, time_limit)
    total, shared = CASE_SECONDS * len(cases), set()
    for case in cases:
        estimates = stage_estimates(case.config, [s.name for s in stages.plan(case.config)])
        try:
            enforce(estimates, limits, max(workers, 1))
        except ConfigError as err:
            raise ConfigError(f"sweep case {case.name}: {err.problem}", err.fix) from None
        try:
            keys = stage_keys(case.config, stages)
        except TyreroadError:  # a missing input file: the case reports it when it runs
            keys = {}
        for est in estimates:
            if est.stage in keys:
                shared_key = (est.stage, keys[est.stage][0])
                if shared_key in shared:
                    continue
                shared.add(shared_key)
            total += est.seconds
    seconds = total / max(workers, 1)
    if seconds > limits.time:
        raise ConfigError(
            f"the sweep's {len(cases)} cases would take ~{format_duration(seconds)} together "
            f"({max(workers, 1)} at once), more than the budget of {format_duration(limits.time)}",
            f"sweep fewer values, or raise the budget: [limits] time = {seconds * 1.5:.2g} "
            f"(or --time-limit {seconds * 1.5:.2g})",
        )
    return cases


# --- tasks (run on the workers) --------------------------------------------------------------
def _stage_task(
    name: str,
    config: Config,
    cache_dir: str,
    stages: Registry,
    key: str,
    toml: str,
    inputs: dict[str, str],
    upstream_keys: dict[str, str],
    *_after: Any,
) -> dict[str, Any]:
    """Compute (or find) the dataset of stage ``name`` under ``key`` in the shared cache, its
    upstream datasets taken from there (their tasks, ``_after``, ran first); what happened."""
    cache = Cache(cache_dir)
    if cache.lookup(name, key) is not None:
        return {"status": "cached", "seconds": 0.0}
    upstream = {}
    for up, up_key in upstream_keys.items():
        entry = cache.lookup(up, up_key)
        if entry is None:
            raise InputError(
                f"the {up} dataset (key {up_key[:12]}) that {name} needs is not in the cache "
                f"{cache_dir} after its task",
                "give every worker the same cache folder (a shared disk), then run again",
            )
        upstream[up] = stages[up].read(entry)
    start = time.perf_counter()
    ds = run_stage(stages[name], config, upstream)
    seconds = time.perf_counter() - start
    cache.store(name, key, ds, toml, inputs)
    return {"status": "computed", "seconds": seconds}


def _case_task(
    config: Config, cache_dir: str | None, use_cache: bool, stages: Registry, _after: Any = None
) -> dict[str, Any]:
    """Run one case; return its target dataset (in memory, under the target stage's name:
    ``"contact"``, or ``"rolling"`` with [rolling]) and the stage statuses."""
    messages: list[str] = []
    with contextlib.ExitStack() as stack:
        out = None
        if not use_cache:
            out = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="tyreroad-case-")))
        result = run_pipeline(
            config,
            out,
            cache_dir=cache_dir,
            figures=False,
            stages=stages,
            use_cache=use_cache,
            log=messages.append,
        )
        target = target_stage(config)
        dataset = stages[target].read(result[target]).load()
    return {
        target: dataset,
        "stages": result["stages"],
        "paths": {s: str(result[s]) for s in result["stages"]},
        "messages": messages,
    }


def _all_cached(config: Config, cache_dir: Path, stages: Registry) -> bool:
    try:
        keys = stage_keys(config, stages)
    except TyreroadError:
        return False  # let the case task report it
    cache = Cache(cache_dir)
    return all(cache.lookup(stage, keys[stage][0]) is not None for stage in keys)


# --- the cluster -------------------------------------------------------------------------------
@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A dask.distributed client: to ``scheduler`` (tcp://HOST:PORT) or a new local cluster.

    Parameters
    ----------
    scheduler : str or None
        An existing scheduler's address; None starts a ``LocalCluster``.
    workers : int
        Worker processes of the local cluster (one thread each).

    Yields
    ------
    distributed.Client
    """
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(
                f"could not reach the dask scheduler at {scheduler} within {CONNECT_TIMEOUT:g} s "
                f"({type(exc).__name__}: {exc})",
                f"start one there ('dask scheduler' and 'dask worker {scheduler}' on each worker "
                "machine, sharing the cache folder), check the address and port, or leave out "
                "--scheduler to use a local cluster",
            ) from None
        with client:
            yield client
        return
    with (
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


class Workers:
    """Where sweep cases run: a dask client made on first use and shared by several sweeps
    (so the demo starts one cluster, and a fully cached sweep starts none). Use as a context
    manager; ``workers = 0`` without ``scheduler`` means a serial loop in this process.

    Parameters
    ----------
    scheduler : str, optional
        A dask scheduler address tcp://HOST:PORT.
    workers : int
        Local worker processes (0 with no scheduler: serial).
    """

    def __init__(self, scheduler: str | None = None, workers: int = 2):
        self.scheduler = scheduler
        self.workers = workers
        self._stack = contextlib.ExitStack()
        self._client = None

    @property
    def serial(self) -> bool:
        """Whether cases run in this process, one after the other."""
        return self.workers == 0 and not self.scheduler

    def describe(self) -> str:
        """Where cases run, for the log (``serial``, ``local cluster, 2 workers``, an address)."""
        if self.scheduler:
            return self.scheduler
        return "serial" if self.serial else f"local cluster, {self.workers} workers"

    def client(self) -> Any:
        """The dask client, connected or started on first use."""
        if self._client is None:
            self._client = self._stack.enter_context(dask_client(self.scheduler, self.workers))
        return self._client

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()


# --- running and combining -----------------------------------------------------------------
def run_cases(
    cases: list[SweepCase],
    cache_dir: Path,
    *,
    scheduler: str | None = None,
    workers: int | Workers = 2,
    use_cache: bool = True,
    stages: Registry | None = None,
    progress: ProgressCallback | None = None,
    log: Callable[[str], None] = print,
) -> tuple[dict[str, dict], dict[str, str]]:
    """Run ``cases``; a failing case is reported and the others are kept.

    Parameters
    ----------
    cases : list of SweepCase
        The cases.
    cache_dir : Path
        The shared cache folder (workers must see it).
    scheduler : str, optional
        A dask scheduler address (when ``workers`` is a count).
    workers : int or Workers
        A count of local workers, or a shared :class:`Workers`.
    use_cache : bool
        Run through the cache (the shared Green's functions are computed first).
    stages : Registry, optional
        The stages (default :data:`tyreroad.pipeline.stages.REGISTRY`).
    progress : callable, optional
        ``progress(done, total, "sweep cases")``.
    log : callable
        One line per finished case.

    Returns
    -------
    tuple of dict
        (finished outcomes by name, error messages by name).
    """
    if not isinstance(workers, Workers):
        with Workers(scheduler, workers) as pool:
            return run_cases(
                cases,
                cache_dir,
                workers=pool,
                use_cache=use_cache,
                stages=stages,
                progress=progress,
                log=log,
            )
    pool = workers
    stages = stages_module.REGISTRY if stages is None else stages
    done: dict[str, dict] = {}
    failed: dict[str, str] = {}
    total = len(cases)

    def finish(name: str, outcome: dict | None, error: BaseException | None) -> None:
        if error is not None:
            text = str(error) if isinstance(error, TyreroadError) else repr(error)
            failed[name] = text
            log(f"case {name}: FAILED: {text.splitlines()[0]}")
        else:
            done[name] = outcome
            states = ", ".join(
                f"{s} {v['status']}"
                + (f" ({v['seconds']:.1f} s)" if v["status"] == "computed" else "")
                for s, v in outcome["stages"].items()
            )
            log(f"case {name}: {states}")
        if progress is not None:
            progress(len(done) + len(failed), total, "sweep cases")

    if pool.serial:
        for case in cases:
            try:
                outcome = _case_task(case.config, str(cache_dir), use_cache, stages)
            except Exception as exc:  # one failing case must not lose the others
                finish(case.name, None, exc)
            else:
                finish(case.name, outcome, None)
        return done, failed

    if use_cache and not pool.scheduler:
        # Cases whose stages are all cached need no cluster (a warm rerun starts no workers).
        pending = []
        for case in cases:
            if _all_cached(case.config, cache_dir, stages):
                try:
                    outcome = _case_task(case.config, str(cache_dir), use_cache, stages)
                except Exception as exc:
                    finish(case.name, None, exc)
                else:
                    finish(case.name, outcome, None)
            else:
                pending.append(case)
        cases = pending
        if not cases:
            return done, failed

    from distributed import as_completed

    client = pool.client()
    # One task per distinct (stage, cache key), submitted after the tasks of its upstream keys;
    # the case that first needs a key owns its result in the case's statuses (as in a serial
    # sweep, where the first case computes a dataset and the others find it cached).
    where = hashlib.sha256(str(cache_dir).encode()).hexdigest()[:8]  # same key, other cache
    stage_futures: dict[tuple[str, str], Any] = {}
    owners: dict[tuple[str, str], str] = {}
    case_futures: dict[Any, tuple[str, dict[str, str]]] = {}
    for case in cases:
        deps: list[Any] = []
        case_keys: dict[str, str] = {}
        if use_cache:
            try:
                keys = stage_keys(case.config, stages)
            except TyreroadError as exc:
                finish(case.name, None, exc)
                continue
            for name, (key, toml, inputs) in keys.items():
                task = (name, key)
                if task not in stage_futures:
                    upstream = {u: keys[u][0] for u in stages[name].upstream}
                    after = [stage_futures[(u, k)] for u, k in upstream.items()]
                    stage_futures[task] = client.submit(
                        _stage_task,
                        name,
                        case.config,
                        str(cache_dir),
                        stages,
                        key,
                        toml,
                        inputs,
                        upstream,
                        *after,
                        key=f"{name}-{key}-{where}",
                    )
                    owners[task] = case.name
                deps.append(stage_futures[task])
                case_keys[name] = key
        future = client.submit(
            _case_task, case.config, str(cache_dir), use_cache, stages, deps, pure=False
        )
        case_futures[future] = (case.name, case_keys)
    for future in as_completed(list(case_futures)):
        name, case_keys = case_futures[future]
        if future.status == "error":  # a failed stage task fails the cases that need it
            finish(name, None, future.exception())
            continue
        outcome = future.result()
        for stage, key in case_keys.items():
            task = stage_futures[(stage, key)]
            if owners[(stage, key)] == name and stage in outcome["stages"]:
                ran = task.result()
                if ran["status"] == "computed":
                    outcome["stages"][stage] = {
                        "status": "computed",
                        "seconds": round(ran["seconds"], 3),
                        "key": key,
                    }
        finish(name, outcome, None)
    return done, failed


def _coord_for(key: str, values: list[Any]) -> tuple[str, xr.DataArray]:
    name = key.replace(".", "_")
    attrs = {"units": field_units(key), "long_name": f"swept config key {key}", "config_key": key}
    array = np.asarray(values)
    if array.dtype.kind in "OU":
        array = np.asarray([str(v) for v in values])
        return name, xr.DataArray(array, dims="case", attrs={**attrs, "units": "1"})
    if array.ndim == 1:
        return name, xr.DataArray(array, dims="case", attrs=attrs)
    dims = ("case", f"{name}_component")
    return name, xr.DataArray(array.reshape(len(values), -1), dims=dims, attrs=attrs)


# The steady means a rolling sweep gathers (names of rolling_io.steady_summary), each from the
# rolling.nc time series of the same name without ``mean_``.
ROLLING_MEANS = (
    "mean_total_force",
    "mean_approach",
    "mean_resistance_force",
    "mean_input_power",
)
# The scalar attributes of rolling.nc a rolling sweep gathers as variables.
ROLLING_SCALARS = ("rolling_resistance_coefficient", "steady_state_time")


def rolling_summary(ds: xr.Dataset) -> xr.Dataset:
    """The scalar summary of one rolling.nc: what a rolling sweep gathers along ``case``.

    The resistance coefficient [1] and the steady-state start [s] are the dataset's own
    attributes; the steady means of total force [N], approach [m], resistance force [N] and
    input power [W] are those of
    :func:`~tyreroad.contact.solver.rolling_io.steady_summary` (the steps at
    ``time >= steady_state_time``, the part the coefficient is averaged over), so
    ``coefficient = mean_resistance_force / mean_total_force``. Names, units and meanings
    come from :data:`tyreroad.schema.ROLLING`.

    Parameters
    ----------
    ds : xr.Dataset
        A rolling dataset.

    Returns
    -------
    xr.Dataset
        Scalar variables, the attributes of ``ds`` (its per-step series are left out).
    """
    from tyreroad.contact.solver.rolling_io import steady_summary
    from tyreroad.schema import ROLLING as SCHEMA

    variables = {v.name: v for v in SCHEMA.variables}
    attributes = {a.name: a for a in SCHEMA.attributes}
    data = {}
    for name in ROLLING_SCALARS:
        doc = attributes[name].doc
        # the schema writes an attribute's units last, in brackets: "... steady [s]"
        meaning, _, units = doc.rpartition(" [")
        data[name] = xr.DataArray(
            float(ds.attrs[name]), attrs={"units": units.rstrip("]"), "long_name": meaning}
        )
    steady = steady_summary(ds)
    for name in ROLLING_MEANS:
        declared = variables[name.removeprefix("mean_")]
        data[name] = xr.DataArray(
            steady[name],
            attrs={
                "units": declared.units,
                "long_name": f"steady mean of the {declared.long_name}",
            },
        )
    return xr.Dataset(data, attrs=dict(ds.attrs))


def _common_attrs(parts: list[xr.Dataset]) -> dict[str, Any]:
    """The attributes every dataset of ``parts`` has with the same value."""

    def same(a: Any, b: Any) -> bool:
        try:
            return bool(np.array_equal(a, b))
        except (TypeError, ValueError):
            return False

    first = parts[0].attrs
    return {
        k: v for k, v in first.items() if all(k in p.attrs and same(p.attrs[k], v) for p in parts)
    }


def _prepare_contact(parts: list[xr.Dataset]) -> tuple[list[xr.Dataset], bool]:
    """The contact datasets ready to concatenate along ``case``, and whether their grids agree
    (per-element variables kept, element centres per case) or not (per-element variables
    dropped)."""
    prepared = []
    shapes = {(p.sizes.get("y"), p.sizes.get("x")) for p in parts}
    same_grid = len(shapes) == 1
    for ds in parts:
        ds = ds.copy()
        if same_grid and "x" in ds.dims and "y" in ds.dims:
            # Windows at different origins cover different parts of the road: the element
            # centres become per-case coordinates and x, y plain positional dimensions.
            centres = {f"element_{d}": ds[d].variable.copy() for d in ("x", "y")}
            ds = ds.drop_vars([d for d in ("x", "y") if d in ds.coords])
            ds = ds.assign_coords(centres)
            for d in ("x", "y"):
                ds[f"element_{d}"].attrs = {
                    "units": "m",
                    "long_name": f"element centre {d} on the road",
                }
        elif not same_grid:
            ds = ds.drop_vars([v for v in ds.variables if {"x", "y"} & set(ds[v].dims)])
        prepared.append(ds)
    return prepared, same_grid


def combine(cases: list[SweepCase], done: dict[str, dict], failed: dict[str, str]) -> xr.Dataset:
    """One dataset along ``case`` from the finished cases' contact datasets (or, for a config
    with ``[rolling]``, their rolling summaries, :func:`rolling_summary`).

    Per-element variables (dims y, x) are kept when every case has the same grid shape; their
    road coordinates then become ``element_x(case, x)`` / ``element_y(case, y)``, since windows at
    different origins cover different parts of the road.

    Parameters
    ----------
    cases : list of SweepCase
        All cases, in order.
    done : dict
        Outcomes of the finished cases by name (their ``contact`` datasets).
    failed : dict
        Error messages of the failed cases by name (kept in the ``sweep_failed`` attribute).

    Returns
    -------
    xr.Dataset
        The contact variables (or rolling summaries) along ``case``, the swept values as
        coordinates. A rolling sweep keeps only the attributes all its cases share (a case's
        ``speed`` or ``radius`` is a swept coordinate then, not an attribute).

    Raises
    ------
    InputError
        When every case failed.
    """
    finished = [c for c in cases if c.name in done]
    if not finished:
        raise InputError(
            f"every sweep case failed ({len(failed)}): "
            + "; ".join(f"{k}: {v.splitlines()[0]}" for k, v in failed.items()),
            "fix the first error above and run again",
        )
    target = target_stage(cases[0].config)
    if target == ROLLING:
        parts = prepared = [rolling_summary(done[c.name][ROLLING]) for c in finished]
        same_grid = True
    else:
        parts = [done[c.name][TARGET] for c in finished]
        prepared, same_grid = _prepare_contact(parts)
    combined = xr.concat(
        prepared,
        dim="case",
        join="outer",
        combine_attrs="drop_conflicts",
        data_vars="all",
        coords="different",
        compat="equals",
    )
    for variable in combined.variables.values():
        # Cases of different lengths (approach steps) are padded with NaN, which turns integer
        # counts into floats; writing them back as integers would store the NaN as -2^63.
        encoded = variable.encoding.get("dtype")
        if variable.dtype.kind == "f" and encoded is not None and np.dtype(encoded).kind in "iu":
            del variable.encoding["dtype"]
    combined = combined.assign_coords(
        case=xr.DataArray(
            [c.name for c in finished], dims="case", attrs={"units": "1", "long_name": "sweep case"}
        )
    )
    for key in cases[0].values:
        name, coord = _coord_for(key, [c.values[key] for c in finished])
        combined = combined.assign_coords({name: coord})
    attrs = dict(parts[0].attrs) if target == TARGET else _common_attrs(parts)
    attrs.update(
        tyreroad_sweep="case",
        sweep_parameters=dumps_toml(
            {"parameters": {k: [c.values[k] for c in cases] for k in cases[0].values}}
        ),
        sweep_cases=",".join(c.name for c in finished),
        sweep_failed="\n".join(f"{k}: {v.splitlines()[0]}" for k, v in failed.items()),
    )
    if target == TARGET:
        attrs["per_element_variables"] = (
            "kept" if same_grid else "dropped (grids differ between cases)"
        )
    # Cases differ in config and inputs; each case's own contact.nc (rolling.nc) keeps them.
    attrs.pop("config", None)
    attrs.pop("input_sha256", None)
    attrs["history"] = (
        f"{time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} {len(finished)} {target} results "
        f"combined along 'case' by the tyreroad sweep"
    )
    attrs["case_configs"] = "\n".join(
        f"# case {c.name}\n{c.config.section_toml(*sweep_sections(c.config))}" for c in finished
    )
    combined.attrs = attrs
    return combined


def _sweep_stamp(cases: list[SweepCase], stages: Registry) -> str | None:
    """sha256 over the case names and their target (contact or rolling) keys (None if a key
    cannot be made)."""
    try:
        keys = [(c.name, stage_keys(c.config, stages)[target_stage(c.config)][0]) for c in cases]
    except TyreroadError:
        return None
    return hashlib.sha256(json.dumps(keys).encode()).hexdigest()


def _reuse(
    path: Path, stamp: str, cases: list[SweepCase], cache_dir: Path, stages: Registry
) -> dict[str, dict] | None:
    """The outcomes of a complete earlier sweep with the same stamp whose cache entries are all
    still valid, without reading any dataset; None when anything must run or be combined."""
    if not path.exists():
        return None
    try:
        with netCDF4.Dataset(path) as handle:
            if getattr(handle, "sweep_stamp", None) != stamp:
                return None
    except OSError:
        return None
    cache = Cache(cache_dir)
    done = {}
    for case in cases:
        keys = stage_keys(case.config, stages)
        paths, stages_info = {}, {}
        for stage, (key, _, _) in keys.items():
            entry = cache.lookup(stage, key)
            if entry is None:
                return None
            paths[stage] = str(entry)
            stages_info[stage] = {"status": "cached", "seconds": 0.0, "key": key}
        done[case.name] = {"stages": stages_info, "paths": paths, "messages": []}
    return done


def _case_file(name: str, stage: str, stages: Registry) -> str:
    """Where a case's dataset of ``stage`` lies in the sweep folder (``cases/A/contact.nc``)."""
    return f"cases/{name}/{stages[stage].output_name}"


def _case_keys(
    cases: list[SweepCase], stages: Registry, use_cache: bool
) -> dict[str, dict[str, tuple[str, str]]]:
    """Case name -> stage -> (cache key, key TOML) of the files the sweep places (all stages
    through the cache, else the target dataset only); a case whose keys cannot be made (its
    error is reported when it runs) has none."""
    out: dict[str, dict[str, tuple[str, str]]] = {}
    for case in cases:
        try:
            keys = stage_keys(case.config, stages)
        except TyreroadError:
            out[case.name] = {}
            continue
        target = target_stage(case.config)
        names = keys if use_cache else [target] if target in keys else []
        out[case.name] = {stage: (keys[stage][0], keys[stage][1]) for stage in names}
    return out


def combined_toml(config: Config) -> str:
    """The TOML a sweep.nc's manifest entry hashes: the [sweep] table and the swept sections.

    Parameters
    ----------
    config : Config
        The config with its [sweep].

    Returns
    -------
    str
    """
    return dumps_toml({"sweep": config.sweep.to_dict()}) + config.key_toml(*sweep_sections(config))


def _prepare_folder(out: Path, cases, keys, stamp, stages: Registry, log):
    """The sweep folder with only the current config's datasets (:mod:`.outdir`): sweep.nc
    of this stamp, each case's datasets of its keys; the rest tyreroad wrote is removed."""
    from tyreroad.pipeline.outdir import prepare_files

    expected: dict[str, str | None] = {"sweep.nc": stamp}
    for case in cases:
        for stage, (key, _) in keys.get(case.name, {}).items():
            expected[_case_file(case.name, stage, stages)] = key
    return prepare_files(out, expected, log, figures_record="figures-sweep.json")


def run_sweep(
    config: Config,
    out_dir: str | Path,
    cache_dir: str | Path | None = None,
    *,
    scheduler: str | None = None,
    workers: int | Workers = 2,
    figures: bool = True,
    use_cache: bool | None = None,
    progress: ProgressCallback | None = None,
    stages: Registry | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run the [sweep] of ``config``; write ``sweep.nc``, ``cases/<name>/*.nc`` and figures.

    Parameters
    ----------
    config : Config
        A config with a [sweep] table.
    out_dir : str or Path
        The sweep folder.
    cache_dir : str or Path, optional
        The cache folder (default as for ``tyreroad run``).
    scheduler : str, optional
        A dask scheduler address tcp://HOST:PORT.
    workers : int or Workers
        Local dask workers (0: serial), or a shared :class:`Workers`.
    figures : bool
        Draw the sweep's figures (skipped when drawn before from the same results).
    use_cache : bool, optional
        Default ``[cache] enabled``.
    progress : callable, optional
        ``progress(done, total, "sweep cases")``.
    stages : Registry, optional
        The stages (default :data:`tyreroad.pipeline.stages.REGISTRY`).
    log : callable
        One-line messages.

    Returns
    -------
    dict
        ``{"dataset": Path, "cases": [names finished], "failed": {name: message},
        "results": {name: outcome}, "seconds": s, "figures": [Path, ...]}``.
    """
    start = time.perf_counter()
    stages = stages_module.REGISTRY if stages is None else stages
    use_cache = config.cache.enabled if use_cache is None else use_cache
    out = Path(out_dir)
    cases = expand_sweep(config)
    directory = resolve_directory(cache_dir, config.cache.directory, config.base_dir)
    where = (
        workers.describe()
        if isinstance(workers, Workers)
        else (scheduler or ("serial" if workers == 0 else f"local cluster, {workers} workers"))
    )
    log(f"sweep: {len(cases)} cases ({where})")
    identity = _sweep_stamp(cases, stages)  # what sweep.nc is made from (its manifest key)
    stamp = identity if use_cache else None  # reuse needs the cache entries
    keys = _case_keys(cases, stages, use_cache)
    manifest = _prepare_folder(out, cases, keys, identity, stages, log)
    reused = _reuse(out / "sweep.nc", stamp, cases, directory, stages) if stamp else None
    if reused is not None:
        done, failed = reused, {}
        for name in done:
            log(f"case {name}: " + ", ".join(f"{s} cached" for s in done[name]["stages"]))
    else:
        done, failed = run_cases(
            cases,
            directory,
            scheduler=scheduler,
            workers=workers,
            use_cache=use_cache,
            stages=stages,
            progress=progress,
            log=log,
        )
    targets = {c.name: target_stage(c.config) for c in cases}
    for name, outcome in done.items():
        for stage, path in outcome["paths"].items():
            path = Path(path)
            relative = _case_file(name, stage, stages)
            if use_cache and path.exists():  # the cache is local: link, do not copy bytes
                place_file(path, out / relative)
            elif stage == targets[name]:
                write_dataset(outcome[stage], out / relative)
            else:
                continue
            key, toml = keys.get(name, {}).get(stage, (None, ""))
            if key is not None:
                manifest.record(relative, stage, key, toml)
    if reused is not None:
        dataset = out / "sweep.nc"
    else:
        combined = combine(cases, done, failed)
        if stamp and not failed:
            combined.attrs["sweep_stamp"] = stamp
        dataset = write_dataset(combined, out / "sweep.nc")
    if identity:
        manifest.record("sweep.nc", "sweep", identity, combined_toml(config))
    summary: dict[str, Any] = {
        "dataset": dataset,
        "cases": [c.name for c in cases if c.name in done],
        "failed": failed,
        "results": done,
        "seconds": time.perf_counter() - start,
        "figures": [],
    }
    if figures:

        def draw() -> list[Path]:
            from tyreroad.pipeline.plots import plot_file

            return plot_file(dataset, out / "figures")

        key = {"sweep": stamp} if stamp and not failed else None
        summary["figures"] = figures_once(out / "figures", "sweep", key, draw)
    if failed:
        log(
            f"sweep: {len(failed)} of {len(cases)} cases failed: {', '.join(failed)}; "
            f"the {len(done)} finished ones are in {dataset}"
        )
    return summary

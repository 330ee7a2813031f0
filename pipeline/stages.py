"""The stage registry: every stage of the pipeline declared once, read by the runs and the CLI.

A :class:`Stage` says what a stage reads, computes and writes:

- ``name``: the dataset kind (``tyreroad_kind``), the cache folder and, with ``.nc``, the output
  file (``greens`` -> ``greens.nc``);
- ``sections``: the config sections it reads; their TOML text (defaults filled in) enters its
  cache key, so a change elsewhere in the config does not recompute it;
- ``upstream``: the stages whose datasets it takes (in this order) and whose cache keys enter its
  key; ``optional_upstream`` of those may be left out on the command line (``None`` is passed);
- ``hashes``: functions giving the sha256 of the files it reads besides the config (a road scan,
  a modulus table, a loading history), which enter its key;
- ``compute(*upstream_datasets, config, progress)``: the stage itself, returning a dataset;
- ``read(path)``: the validating reader of its dataset;
- ``notes(ds)``: warnings for the user about a computed dataset (e.g. saturated springs);
- ``figures(ds, out_dir, config)``: its figures (PNG and PDF) for ``tyreroad run``/``plot``;
- ``command``: its subcommand ``tyreroad NAME CONFIG [--UPSTREAM FILE ...] -o FILE`` with extra
  options, an optional ``prepare`` hook (adjust the config from the options) and ``check`` hook
  (warnings before computing);
- ``when(config)``: whether ``tyreroad run`` executes it for this config (default: always).

What is written once here for every stage: the cache keys (:func:`stage_keys`), running a stage
with its partial output on failure (:func:`run_stage`: a :class:`~tyreroad.errors.SolverError`
carrying a partial dataset is written to ``<output>.partial.nc``), the warnings printed after a
stage (:func:`print_notes`), and the figures of a run (:func:`draw_figures`).
:mod:`tyreroad.pipeline.run`, :mod:`~tyreroad.pipeline.sweep`, :mod:`~tyreroad.pipeline.demo` and
:mod:`~tyreroad.pipeline.cli` read :data:`REGISTRY`; none of them names a stage's function.

Adding a stage
--------------
One entry: write its compute adapter (taking the upstream datasets, the :class:`Config` and a
progress callback) beside the others below and add a :class:`Stage` to :data:`REGISTRY`, e.g. for
rolling contact (``tyreroad roll CONFIG --greens G [--springs S] -o rolling.nc``)::

    REGISTRY.register(Stage(
        name="rolling",                       # rolling.nc, cache folder rolling/
        sections=("rolling", "contact"),      # [rolling] must be a section of Config
        upstream=("greens", "springs"),
        optional_upstream=("springs",),       # the CLI may leave --springs out (rigid)
        compute=_compute_rolling,             # (greens, springs | None, config, progress)
        read=_read("tyreroad.contact.rolling.dataset", "read_rolling"),
        figures=_figures("rolling_figures"),  # a function in tyreroad.pipeline.plots
        command=Command("roll", "rolling contact -> rolling.nc", "TOML config ([rolling])"),
        when=lambda config: bool(config.rolling.speed),  # or leave out: always run
    ))

and the full-resolution reference (``tyreroad reference CONFIG -o reference.nc``) as
``Stage(name="reference", sections=("tread", "grid", "road", "contact"), hashes=(road_hashes,),
compute=..., read=..., command=Command("reference", ...), when=...)``. Its dataset schema is one
entry in :mod:`tyreroad.schema` and its name one in :data:`tyreroad.ncio.KINDS`. Nothing else
changes: ``tyreroad run`` executes it after its upstream stages, caches it under a key of its
sections, file hashes and upstream keys, links it into the output folder, draws its figures and
prints its notes; the CLI grows the subcommand. ``tests/test_pipeline_stages.py`` registers a toy
stage this way and runs it through ``run`` and the CLI.

Module graph
------------
Everything this module uses is imported where it is used: the cache's key function, the result
helpers, the config and the stage implementations (tread model, road, springs, solver) and the
figures (:mod:`tyreroad.pipeline.plots`) when a stage runs. So reading the registry (building the
CLI, ``tyreroad --help``, ``tyreroad cache list``) imports neither xarray nor any numerics, and no
module it imports imports it back (the module graph stays a DAG).
"""

from __future__ import annotations

import dataclasses
import importlib
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tyreroad.errors import DatasetError, InputError, SolverError

if TYPE_CHECKING:  # only for annotations: building the CLI from the registry imports no xarray
    import xarray as xr

    from tyreroad.pipeline.config import Config
    from tyreroad.progress import ProgressCallback

Hashes = Callable[["Config"], dict[str, str]]
Figures = Callable[["xr.Dataset", Path, "Config | None"], list[Path]]


@dataclass(frozen=True)
class Option:
    """One extra command-line option of a stage's subcommand (``argparse`` arguments).

    Attributes
    ----------
    flags : tuple of str
        Option strings, e.g. ``("--greens",)``.
    kwargs : mapping
        Keyword arguments of :meth:`argparse.ArgumentParser.add_argument`.
    """

    flags: tuple[str, ...]
    kwargs: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Command:
    """The subcommand of a stage: ``tyreroad NAME CONFIG [--UPSTREAM FILE ...] -o OUTPUT``.

    Every upstream stage becomes an option ``--<upstream>`` naming its dataset file (required
    unless it is in the stage's ``optional_upstream``); ``-o/--output`` defaults to the stage's
    output name.

    Attributes
    ----------
    name : str
        The subcommand (``green`` for the greens stage).
    help : str
        One line for ``tyreroad --help``.
    config_help : str
        Help of the CONFIG argument (which sections it reads).
    options : tuple of Option
        Options beyond CONFIG, the upstream files and ``-o``.
    prepare : callable, optional
        ``prepare(args, config) -> config``: adjust the config from the options before computing
        (``springs --greens`` takes the tread from a greens.nc).
    check : callable, optional
        ``check(args, config, upstream) -> list of str``: warnings printed before computing
        (``contact`` names config values that the datasets override).
    """

    name: str
    help: str
    config_help: str = "TOML config"
    options: tuple[Option, ...] = ()
    prepare: Callable[[Any, Config], Config] | None = None
    check: Callable[[Any, Config, Mapping[str, xr.Dataset | None]], list[str]] | None = None


@dataclass(frozen=True)
class Stage:
    """One stage of the pipeline (see the module docstring for what each field means).

    Attributes
    ----------
    name : str
        Dataset kind, cache folder and output stem.
    sections : tuple of str
        Config sections the stage reads (their TOML enters the cache key).
    compute : callable
        ``compute(*upstream_datasets, config, progress) -> xr.Dataset``.
    read : callable
        ``read(path) -> xr.Dataset``, the validating reader of the stage's dataset.
    upstream : tuple of str
        Stages whose datasets ``compute`` takes, in this order.
    optional_upstream : tuple of str
        Those of ``upstream`` the command line may omit (``compute`` then gets None).
    hashes : tuple of callable
        ``hash(config) -> {input name: sha256}`` of the files the stage reads.
    notes : callable, optional
        ``notes(ds) -> list of str``: warnings about a computed dataset.
    figures : callable, optional
        ``figures(ds, out_dir, config) -> list of Path``.
    command : Command, optional
        The stage's subcommand; None for a stage only ``tyreroad run`` executes.
    when : callable, optional
        ``when(config) -> bool``: whether ``tyreroad run`` executes the stage (None: always).
    output : str, optional
        Output file name (default ``<name>.nc``).
    """

    name: str
    sections: tuple[str, ...]
    compute: Callable[..., xr.Dataset]
    read: Callable[[Path], xr.Dataset]
    upstream: tuple[str, ...] = ()
    optional_upstream: tuple[str, ...] = ()
    hashes: tuple[Hashes, ...] = ()
    notes: Callable[[xr.Dataset], list[str]] | None = None
    figures: Figures | None = None
    command: Command | None = None
    when: Callable[[Config], bool] | None = None
    output: str | None = None

    @property
    def output_name(self) -> str:
        """The stage's output file name (``greens.nc``)."""
        return self.output or f"{self.name}.nc"

    def replace(self, **changes: Any) -> Stage:
        """A copy with ``changes`` (e.g. a stand-in ``compute`` in tests).

        Parameters
        ----------
        **changes
            Fields of :class:`Stage` and their new values.

        Returns
        -------
        Stage
        """
        return dataclasses.replace(self, **changes)


class Registry(Mapping[str, Stage]):
    """The stages in dependency order (each after its upstream stages).

    Parameters
    ----------
    stages : iterable of Stage
        Registered in this order (see :meth:`register`).
    """

    def __init__(self, stages: Iterable[Stage] = ()):
        self._stages: dict[str, Stage] = {}
        for stage in stages:
            self.register(stage)

    def __getitem__(self, name: str) -> Stage:
        return self._stages[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._stages)

    def __len__(self) -> int:
        return len(self._stages)

    def __repr__(self) -> str:
        return f"Registry({', '.join(self._stages)})"

    def register(self, stage: Stage) -> Stage:
        """Add ``stage`` after the registered ones.

        Parameters
        ----------
        stage : Stage
            Its upstream stages must be registered already; its name and subcommand must be new.

        Returns
        -------
        Stage
            ``stage``.

        Raises
        ------
        ValueError
            For a duplicate name or subcommand, an unknown upstream stage, or an optional upstream
            that is not upstream.
        """
        if stage.name in self._stages:
            raise ValueError(f"stage {stage.name!r} is registered already")
        unknown = [u for u in stage.upstream if u not in self._stages]
        if unknown:
            raise ValueError(f"stage {stage.name!r}: upstream {unknown} not registered before it")
        if not set(stage.optional_upstream) <= set(stage.upstream):
            raise ValueError(f"stage {stage.name!r}: optional_upstream must be upstream stages")
        commands = {s.command.name for s in self._stages.values() if s.command}
        if stage.command is not None and stage.command.name in commands:
            raise ValueError(f"subcommand {stage.command.name!r} is taken")
        self._stages[stage.name] = stage
        return stage

    def replace(self, name: str, **changes: Any) -> Registry:
        """A new registry with stage ``name`` changed (:meth:`Stage.replace`); self is kept.

        Parameters
        ----------
        name : str
            The stage to change.
        **changes
            Fields of :class:`Stage`.

        Returns
        -------
        Registry
        """
        return Registry(s.replace(**changes) if n == name else s for n, s in self._stages.items())

    def with_stage(self, stage: Stage) -> Registry:
        """A new registry with ``stage`` registered after the others; self is kept.

        Parameters
        ----------
        stage : Stage
            The stage to add (see :meth:`register`).

        Returns
        -------
        Registry
        """
        return Registry([*self._stages.values(), stage])

    def plan(self, config: Config) -> list[Stage]:
        """The stages ``tyreroad run`` executes for ``config``, upstream first.

        A stage runs when its ``when`` allows and all its upstream stages run.

        Parameters
        ----------
        config : Config
            The whole config.

        Returns
        -------
        list of Stage
        """
        planned: dict[str, Stage] = {}
        for name, stage in self._stages.items():
            wanted = stage.when is None or stage.when(config)
            if wanted and all(u in planned for u in stage.upstream):
                planned[name] = stage
        return list(planned.values())

    def sections(self, stages: Iterable[Stage] | None = None) -> tuple[str, ...]:
        """The config sections that ``stages`` read, in registry order, each once.

        Parameters
        ----------
        stages : iterable of Stage, optional
            Default: every registered stage.

        Returns
        -------
        tuple of str
        """
        out: dict[str, None] = {}
        for stage in self._stages.values() if stages is None else stages:
            out.update(dict.fromkeys(stage.sections))
        return tuple(out)

    def command(self, subcommand: str) -> Stage:
        """The stage whose subcommand is ``subcommand``.

        Parameters
        ----------
        subcommand : str
            E.g. ``"green"``.

        Returns
        -------
        Stage

        Raises
        ------
        KeyError
            When no stage has that subcommand.
        """
        for stage in self._stages.values():
            if stage.command is not None and stage.command.name == subcommand:
                return stage
        raise KeyError(subcommand)


# --- keys --------------------------------------------------------------------------------------
def stage_keys(
    config: Config, registry: Registry | None = None
) -> dict[str, tuple[str, str, dict[str, str]]]:
    """Cache key, config TOML and inputs of every stage ``tyreroad run`` executes for ``config``.

    The key (:func:`tyreroad.pipeline.cache.stage_key`) hashes the stage name, the TOML of its
    sections (:meth:`Config.key_toml <tyreroad.pipeline.config.Config.key_toml>`: a path key
    only as its file's suffix), the sha256 of its input files and the keys of its upstream
    stages (as ``<upstream>_key``), so anything that can change a result changes its key, and
    nothing else: a moved checkout, or the same files under another folder, still hits.

    Parameters
    ----------
    config : Config
        The whole config.
    registry : Registry, optional
        Default :data:`REGISTRY`.

    Returns
    -------
    dict
        ``{stage: (key, config_toml, inputs)}`` in run order.

    Raises
    ------
    InputError
        When an input file named by the config does not exist.
    """
    from tyreroad.pipeline.cache import stage_key

    registry = REGISTRY if registry is None else registry
    out: dict[str, tuple[str, str, dict[str, str]]] = {}
    for stage in registry.plan(config):
        inputs: dict[str, str] = {}
        for hashes in stage.hashes:
            inputs.update(hashes(config))
        inputs.update({f"{u}_key": out[u][0] for u in stage.upstream})
        # paths enter as their files' sha256 (the hashes above), not as where the files lie
        toml = config.key_toml(*stage.sections)
        out[stage.name] = (stage_key(stage.name, toml, inputs), toml, inputs)
    return out


def file_hash(config: Config, name: str | None, what: str) -> dict[str, str]:
    """``{what: sha256}`` of the file ``name`` (relative to the config's folder); ``{}`` for None.

    Parameters
    ----------
    config : Config
        The whole config (resolves relative paths).
    name : str or None
        The file as the config names it.
    what : str
        The dotted config key naming it (the input's name in the key and in errors).

    Returns
    -------
    dict of str to str

    Raises
    ------
    InputError
        When the file does not exist.
    """
    if name is None:
        return {}
    from tyreroad.ncio import sha256_file

    path = config.resolve(name)
    if not path.exists():
        raise InputError(f"{what} = {name!r}: {path} does not exist", "check the path")
    return {what: sha256_file(path)}


def modulus_table_hash(config: Config) -> dict[str, str]:
    """sha256 of the ``[tread.modulus] table_file`` when the modulus model is ``table``.

    Parameters
    ----------
    config : Config
        The whole config.

    Returns
    -------
    dict of str to str
        ``{"tread.modulus.table_file": sha256}``, or empty.
    """
    modulus = config.tread.modulus
    table = modulus.table_file if modulus.model == "table" else None
    return file_hash(config, table, "tread.modulus.table_file")


def road_hashes(config: Config) -> dict[str, str]:
    """sha256 of the road's source: the road file, or the bundled road.

    A synthetic road's recipe is already in the ``[road]`` TOML of the springs key.

    Parameters
    ----------
    config : Config
        The whole config.

    Returns
    -------
    dict of str to str
        ``{"road": sha256}``, or empty for a synthetic road.

    Raises
    ------
    InputError
        When ``[road] file`` does not exist.
    """
    from tyreroad.ncio import sha256_file

    road = config.road
    if road.file is not None:
        path = config.resolve(road.file)
        if not path.exists():
            raise InputError(
                f"road.file = {road.file!r}: {path} does not exist",
                "check the path (relative paths are relative to the config file's folder), "
                "or remove 'file' to use the bundled road",
            )
        return {"road": sha256_file(path)}
    if road.synthetic is not None:
        return {}
    from tyreroad.contact.road.windows import bundled_road_path, load_road

    path = bundled_road_path()
    if path.exists():
        return {"road": sha256_file(path)}
    # The bundled file is absent: load_road regenerates it from its recipe and reports that
    # road's sha256.
    return {"road": str(load_road(road).attrs["sha256"])}


def relief_hash(config: Config) -> dict[str, str]:
    """sha256 of ``[rolling] relief_file`` (the tread-pattern height map) when one is given.

    Parameters
    ----------
    config : Config
        The whole config.

    Returns
    -------
    dict of str to str
        ``{"rolling.relief_file": sha256}``, or empty.
    """
    rolling = getattr(config, "rolling", None)
    name = rolling.relief_file if rolling is not None else None
    return file_hash(config, name, "rolling.relief_file")


def history_hash(config: Config) -> dict[str, str]:
    """sha256 of ``[contact] history_file`` when the loading history comes from a file.

    Parameters
    ----------
    config : Config
        The whole config.

    Returns
    -------
    dict of str to str
        ``{"contact.history_file": sha256}``, or empty.
    """
    contact = config.contact
    uses_file = contact.loading == "history" and contact.history == "file"
    return file_hash(config, contact.history_file if uses_file else None, "contact.history_file")


# --- running one stage ---------------------------------------------------------------------------
def partial_path(output: str | Path) -> Path:
    """Where the partial result of a failed stage goes: ``contact.nc`` -> ``contact.partial.nc``.

    Parameters
    ----------
    output : str or Path
        The stage's output file.

    Returns
    -------
    Path
    """
    return Path(output).with_suffix(".partial.nc")


def run_stage(
    stage: Stage,
    config: Config,
    upstream: Mapping[str, xr.Dataset | None],
    progress: ProgressCallback | None = None,
    output: str | Path | None = None,
) -> xr.Dataset:
    """Compute ``stage``; on a failure carrying a partial result, keep that result.

    Parameters
    ----------
    stage : Stage
        The stage.
    config : Config
        The whole config.
    upstream : mapping
        The datasets of ``stage.upstream`` (None for a missing optional one).
    progress : callable, optional
        ``progress(done, total, what)``.
    output : str or Path, optional
        Where the result will be written; a :class:`SolverError` with a ``partial`` dataset then
        writes it to :func:`partial_path` of this and names that file in the error's fix.

    Returns
    -------
    xr.Dataset
        The stage's dataset.
    """
    args = [upstream.get(name) for name in stage.upstream]
    try:
        return stage.compute(*args, config, progress)
    except SolverError as err:
        if err.partial is not None and output is not None:
            from tyreroad.ncio import write_dataset

            partial = write_dataset(err.partial, partial_path(output))
            err.fix = (err.fix or "") + f" (what was computed is in {partial})"
        raise


def print_notes(stage: Stage, ds: xr.Dataset, who: str = "tyreroad") -> list[str]:
    """Print the stage's warnings about ``ds`` to stderr as ``<who>: warning: ...``.

    Parameters
    ----------
    stage : Stage
        The stage that made ``ds`` (its ``notes``).
    ds : xr.Dataset
        The computed dataset.
    who : str
        The prefix (``tyreroad``, or ``tyreroad contact`` for a subcommand).

    Returns
    -------
    list of str
        The notes printed.
    """
    notes = stage.notes(ds) if stage.notes is not None else []
    for note in notes:
        print(f"{who}: warning: {note}", file=sys.stderr)
    return notes


def draw_figures(
    paths: Mapping[str, Path],
    out_dir: Path,
    config: Config | None = None,
    stamp: Mapping[str, str] | None = None,
    log: Callable[[str], None] | None = None,
    registry: Registry | None = None,
) -> list[Path]:
    """The figures of a run's datasets, skipped when ``stamp`` (the stage keys) is unchanged.

    Parameters
    ----------
    paths : mapping
        ``{stage: dataset file}``; stages without ``figures`` are skipped.
    out_dir : Path
        The figure folder.
    config : Config, optional
        The run's config (the springs figure then shows the road scan under the grid).
    stamp : mapping, optional
        What the figures are made from (see :func:`tyreroad.pipeline.results.figures_once`).
    log : callable, optional
        One-line messages.
    registry : Registry, optional
        Default :data:`REGISTRY`.

    Returns
    -------
    list of Path
        The figure files (PNG and PDF).
    """
    from tyreroad.ncio import open_dataset
    from tyreroad.pipeline.results import figures_once

    registry = REGISTRY if registry is None else registry

    def draw() -> list[Path]:
        figures: list[Path] = []
        for name, path in paths.items():
            stage = registry[name]
            if stage.figures is not None:
                figures += stage.figures(open_dataset(path, name), Path(out_dir), config)
        return figures

    return figures_once(Path(out_dir), "run", stamp, draw, log)


# --- the stages of tyreroad ----------------------------------------------------------------------
def _read(module: str, function: str) -> Callable[[Path], xr.Dataset]:
    """A reader imported when first called (keeps the registry free of numerics imports)."""

    def read(path: Path) -> xr.Dataset:
        return getattr(importlib.import_module(module), function)(path)

    read.__name__ = read.__qualname__ = function
    read.__doc__ = f"``{module}.{function}(path)``."
    return read


def _figures(function: str, road: bool = False) -> Figures:
    """A figure function of :mod:`tyreroad.pipeline.plots`, imported when first called.

    With ``road`` the figures also get the road the config names (the springs window figure
    shows the scan under the grid); without a config they get None.
    """

    def figures(ds: xr.Dataset, out_dir: Path, config: Config | None = None) -> list[Path]:
        from tyreroad.pipeline import plots

        extra = {}
        if road:
            extra["road"] = None
            if config is not None:
                from tyreroad.contact.road.windows import load_road

                extra["road"] = load_road(config.road)
        return getattr(plots, function)(ds, Path(out_dir), **extra)

    figures.__name__ = figures.__qualname__ = function
    return figures


def generic_reader(kind: str) -> Callable[[Path], xr.Dataset]:
    """A schema-free reader that checks only the dataset kind (for stand-in stages in tests).

    Parameters
    ----------
    kind : str
        The ``tyreroad_kind`` the file must have.

    Returns
    -------
    callable
        ``read(path) -> xr.Dataset``.
    """

    def read(path: Path) -> xr.Dataset:
        from tyreroad.ncio import open_dataset

        return open_dataset(path, kind=kind)

    read.__name__ = read.__qualname__ = f"read_{kind}"
    return read


def compute_greens_stage(config: Config, progress: ProgressCallback | None) -> xr.Dataset:
    """greens.nc from ``[tread] [grid] [greens]`` (``tyreroad.tread_model.greens``).

    Parameters
    ----------
    config : Config
        The whole config.
    progress : callable or None
        ``progress(done, total, what)``.

    Returns
    -------
    xr.Dataset
    """
    from tyreroad.tread_model.greens import compute_greens

    return compute_greens(config.tread, config.grid, config.greens, progress=progress)


def compute_springs_stage(config: Config, progress: ProgressCallback | None) -> xr.Dataset:
    """springs.nc from ``[tread] [grid] [road] [springs]`` and the road the config names.

    Parameters
    ----------
    config : Config
        The whole config.
    progress : callable or None
        ``progress(done, total, what)``.

    Returns
    -------
    xr.Dataset
    """
    from tyreroad.contact.interface.springs import compute_springs
    from tyreroad.contact.road.windows import load_road

    road = load_road(config.road)
    return compute_springs(
        road, config.road, config.grid, config.tread, config.springs, progress=progress
    )


def compute_contact_stage(
    greens: xr.Dataset, springs: xr.Dataset, config: Config, progress: ProgressCallback | None
) -> xr.Dataset:
    """contact.nc from greens.nc, springs.nc and ``[contact]``.

    Parameters
    ----------
    greens : xr.Dataset
        The tread's Green's functions.
    springs : xr.Dataset
        The road window's interfacial laws.
    config : Config
        The whole config (only ``[contact]`` is read).
    progress : callable or None
        ``progress(done, total, what)``.

    Returns
    -------
    xr.Dataset
    """
    from tyreroad.contact.solver.dataset import compute_contact

    return compute_contact(greens, springs, config.contact, progress=progress)


def saturation_notes(ds: xr.Dataset) -> list[str]:
    """The saturation warning of a contact dataset (springs compressed past their law), if any.

    Parameters
    ----------
    ds : xr.Dataset
        A contact dataset (``saturated_elements(step)`` when the solver counted them).

    Returns
    -------
    list of str
    """
    if "saturated_elements" not in ds:  # checked first: no solver import for other datasets
        return []
    from tyreroad.contact.solver.dataset import saturation_note

    note = saturation_note(ds)
    return [note] if note else []


def steady_notes(ds: xr.Dataset) -> list[str]:
    """The warning of a rolling dataset whose steady part is a few steps only, if any
    (:func:`tyreroad.contact.solver.rolling_io.steady_notes`).

    Parameters
    ----------
    ds : xr.Dataset
        A rolling dataset.

    Returns
    -------
    list of str
    """
    from tyreroad.contact.solver.rolling_io import steady_notes as notes

    return notes(ds)


def tread_from_greens(
    config: Config, greens: xr.Dataset, source: str = "the greens dataset"
) -> Config:
    """``config`` with the ``[tread]`` recorded in ``greens`` (springs made for that tread).

    Parameters
    ----------
    config : Config
        The whole config.
    greens : xr.Dataset
        A greens.nc whose ``config`` attribute holds the TOML it was made from.
    source : str
        How to name ``greens`` in an error (e.g. its file name).

    Returns
    -------
    Config

    Raises
    ------
    DatasetError
        When ``greens`` records no config (e.g. written by another program).
    """
    from tyreroad.pipeline.config import config_from_toml_text

    if "config" not in greens.attrs:
        raise DatasetError(
            f"{source} does not record the tread config it was made for",
            "give the tread in [tread] of the config instead of --greens",
        )
    tread = config_from_toml_text(greens.attrs["config"]).tread
    return dataclasses.replace(config, tread=tread)


def _tread_from_greens(args: Any, config: Config) -> Config:
    """``tyreroad springs --greens greens.nc``: the tread recorded in that greens.nc."""
    if not getattr(args, "greens", None):
        return config
    from tyreroad.tread_model.greens import read_greens

    return tread_from_greens(config, read_greens(args.greens), str(args.greens))


def ignored_sections(
    args: Any, config: Config, upstream: Mapping[str, xr.Dataset | None]
) -> list[str]:
    """Config values that ``tyreroad contact`` ignores because the datasets fix them.

    ``contact`` takes the tread and grid from greens.nc and springs.nc: every [tread] or [grid]
    value the config file sets that disagrees with them is named, so it is not silently ignored.

    Parameters
    ----------
    args : argparse.Namespace
        The subcommand's arguments (``config``: the config file).
    config : Config
        The config read from it.
    upstream : mapping
        ``{"greens": xr.Dataset, "springs": xr.Dataset}``.

    Returns
    -------
    list of str
        One warning per disagreeing value.
    """
    import tomllib

    greens, springs = upstream["greens"], upstream["springs"]
    given = tomllib.loads(Path(args.config).read_text())
    pairs = []
    if "tread" in given:
        for key in ("thickness", "poisson_ratio", "base"):
            if key in given["tread"]:
                used = greens.attrs.get(key)
                used = used.item() if hasattr(used, "item") else used
                pairs.append((f"tread.{key}", getattr(config.tread, key), used))
    if "grid" in given:
        if "element_size" in given["grid"]:
            used = float(greens.attrs["element_size"])
            pairs.append(("grid.element_size", config.grid.element_size, used))
        if "elements" in given["grid"]:
            found = [int(springs.attrs.get("nx", -1)), int(springs.attrs.get("ny", -1))]
            pairs.append(("grid.elements", list(config.grid.elements), found))
    notes = []
    for key, value, used in pairs:
        same = (
            value == used
            if isinstance(value, str | list)
            else used is not None and abs(float(value) - float(used)) <= 1e-9 * abs(float(used))
        )
        if not same:
            notes.append(
                f"{key} = {value!r} in {args.config} is ignored: the datasets were made with "
                f"{used!r} (rebuild greens.nc/springs.nc to change it)"
            )
    return notes


GREENS = Stage(
    name="greens",
    sections=("tread", "grid", "greens"),
    compute=compute_greens_stage,
    read=_read("tyreroad.tread_model.greens", "read_greens"),
    hashes=(modulus_table_hash,),
    figures=_figures("greens_figures"),
    command=Command(
        "green", "tread Green's functions -> greens.nc", "TOML config ([tread], [grid], [greens])"
    ),
)
SPRINGS = Stage(
    name="springs",
    sections=("tread", "grid", "road", "springs"),
    compute=compute_springs_stage,
    read=_read("tyreroad.contact.interface.springs", "read_springs"),
    hashes=(modulus_table_hash, road_hashes),
    figures=_figures("springs_figures", road=True),
    command=Command(
        "springs",
        "interfacial springs of a road window -> springs.nc",
        "TOML config ([tread], [grid], [road], [springs])",
        options=(
            Option(("--greens",), {"type": Path, "help": "take the tread from this greens.nc"}),
        ),
        prepare=_tread_from_greens,
    ),
)
CONTACT = Stage(
    name="contact",
    sections=("contact",),
    compute=compute_contact_stage,
    read=_read("tyreroad.contact.solver.dataset", "read_contact"),
    upstream=("greens", "springs"),
    hashes=(history_hash,),
    notes=saturation_notes,
    figures=_figures("contact_figures"),
    command=Command(
        "contact",
        "contact solution -> contact.nc",
        "TOML config ([contact])",
        check=ignored_sections,
    ),
)


def compute_rolling_stage(
    greens: xr.Dataset, springs: xr.Dataset | None, config: Config, progress
) -> xr.Dataset:
    """rolling.nc from greens.nc, the strip (springs.nc, or ``[road]``/``[grid]`` for the rigid
    formulation) and ``[rolling]``.

    Parameters
    ----------
    greens : xr.Dataset
        The tread's Green's functions (any grid: their offsets are the tread's reach).
    springs : xr.Dataset or None
        The strip's interfacial laws (the springs formulation needs them).
    config : Config
        The whole config (``[rolling]``, ``[contact]``, and without springs ``[road]``,
        ``[grid]``).
    progress : callable or None
        ``progress(done, total, what)``.

    Returns
    -------
    xr.Dataset
    """
    import numpy as np

    from tyreroad.contact.solver.rolling_io import compute_rolling, road_strip
    from tyreroad.errors import ConfigError

    if config.rolling is None:
        raise ConfigError(
            "the config has no [rolling] section",
            "add [rolling] with speed, radius, load (or approach), start, distance",
        )
    formulation = config.contact.formulation
    law = None
    inputs = {"greens": greens.attrs.get("sha256", "")} if "sha256" in greens.attrs else {}
    if springs is not None:
        road = np.asarray(springs["z_max"].transpose("y", "x").values, float)
        element_size = float(springs["x"].values[1] - springs["x"].values[0])
        if formulation == "springs":
            from tyreroad.contact.interface.laws import SpringLaws

            law = SpringLaws.from_dataset(springs)
    else:
        if formulation == "springs":
            raise ConfigError(
                "[contact] formulation = 'springs' needs the interfacial springs of the strip",
                "give --springs springs.nc (tyreroad springs CONFIG), or set [contact] "
                "formulation = 'rigid'",
            )
        road = road_strip(config)
        element_size = config.grid.element_size
    text = config.section_toml("road", "grid", "contact", "rolling")
    return compute_rolling(
        greens, road, element_size, config.rolling, formulation, law, progress, inputs, text
    )


ROLLING = Stage(
    name="rolling",
    sections=("rolling", "contact", "road", "grid"),
    compute=compute_rolling_stage,
    read=_read("tyreroad.contact.solver.rolling_io", "read_rolling"),
    upstream=("greens", "springs"),
    optional_upstream=("springs",),
    hashes=(road_hashes, relief_hash),
    notes=steady_notes,
    figures=_figures("rolling_figures"),
    command=Command(
        "roll",
        "a wheel rolling over the road strip -> rolling.nc",
        "TOML config ([rolling], [contact]; [road], [grid] without --springs)",
    ),
    when=lambda config: config.rolling is not None,
)


def compute_reference_stage(config: Config, progress: ProgressCallback | None) -> xr.Dataset:
    """reference.nc from ``[tread] [grid] [road] [contact] [reference]`` and the road.

    Parameters
    ----------
    config : Config
        The whole config.
    progress : callable or None
        ``progress(done, total, what)``.

    Returns
    -------
    xr.Dataset
    """
    from tyreroad.contact.reference.stage import compute_reference
    from tyreroad.contact.road.windows import load_road

    road = load_road(config.road)
    return compute_reference(
        road,
        config.road,
        config.grid,
        config.tread,
        config.contact,
        config.reference,
        progress=progress,
    )


REFERENCE = Stage(
    name="reference",
    sections=("tread", "grid", "road", "contact", "reference"),
    compute=compute_reference_stage,
    read=_read("tyreroad.contact.reference.stage", "read_reference"),
    hashes=(modulus_table_hash, road_hashes),
    command=Command(
        "reference",
        "full-resolution rigid contact of the road window -> reference.nc",
        "TOML config ([tread], [grid], [road], [contact], [reference])",
    ),
    when=lambda config: bool(config.reference.enabled),
)

#: The stages of ``tyreroad run``, in order; the CLI's stage subcommands.
REGISTRY = Registry([GREENS, SPRINGS, CONTACT, ROLLING, REFERENCE])

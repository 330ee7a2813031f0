"""The ``tyreroad`` command (DESIGN.md, "Command line").

Every subcommand turns a :class:`TyreroadError` into a two-line message (problem, fix) and exit
status 2; other exceptions are bugs and keep their traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from pathlib import Path

from tyreroad import __version__
from tyreroad.errors import DatasetError, SolverError, TyreroadError
from tyreroad.progress import TerminalProgress


def _cmd_green(args: argparse.Namespace) -> int:
    from tyreroad.ncio import check_output_path, write_dataset
    from tyreroad.pipeline.config import load_config
    from tyreroad.tread_model.greens import compute_greens

    check_output_path(args.output)
    cfg = load_config(args.config)
    ds = compute_greens(
        cfg.tread, cfg.grid, cfg.greens, progress=TerminalProgress(), base_dir=cfg.base_dir
    )
    write_dataset(ds, args.output)
    print(f"wrote {args.output}")
    return 0


def _cmd_springs(args: argparse.Namespace) -> int:
    from tyreroad.contact.interface.springs import compute_springs
    from tyreroad.contact.road.windows import load_road
    from tyreroad.ncio import check_output_path, write_dataset
    from tyreroad.pipeline.config import config_from_toml_text, load_config
    from tyreroad.tread_model.greens import read_greens

    check_output_path(args.output)
    cfg = load_config(args.config)
    tread = cfg.tread
    if args.greens:
        greens = read_greens(args.greens)
        if "config" not in greens.attrs:
            raise DatasetError(
                f"{args.greens} does not record the tread config it was made for",
                "give the tread in [tread] of the config instead of --greens",
            )
        tread = config_from_toml_text(greens.attrs["config"]).tread
    road = load_road(cfg.road, cfg.base_dir)
    ds = compute_springs(
        road,
        cfg.road,
        cfg.grid,
        tread,
        cfg.springs,
        progress=TerminalProgress(),
        base_dir=cfg.base_dir,
    )
    write_dataset(ds, args.output)
    print(f"wrote {args.output}")
    return 0


def _cmd_contact(args: argparse.Namespace) -> int:
    from tyreroad.contact.interface.springs import read_springs
    from tyreroad.contact.solver.dataset import compute_contact, saturation_note
    from tyreroad.ncio import check_output_path, write_dataset
    from tyreroad.pipeline.config import load_config
    from tyreroad.tread_model.greens import read_greens

    check_output_path(args.output)
    cfg = load_config(args.config)
    greens = read_greens(args.greens)
    springs = read_springs(args.springs)
    for note in _ignored_sections(args.config, cfg, greens, springs):
        print(f"tyreroad contact: warning: {note}", file=sys.stderr)
    try:
        ds = compute_contact(
            greens, springs, cfg.contact, progress=TerminalProgress(), base_dir=cfg.base_dir
        )
    except SolverError as err:
        if err.partial is not None:
            partial = Path(args.output).with_suffix(".partial.nc")
            write_dataset(err.partial, partial)
            err.fix = (err.fix or "") + f" (what was computed is in {partial})"
        raise
    write_dataset(ds, args.output)
    print(f"wrote {args.output}")
    if note := saturation_note(ds):
        print(f"tyreroad contact: warning: {note}", file=sys.stderr)
    return 0


def _ignored_sections(config_path: Path, cfg, greens, springs) -> list[str]:
    """``contact`` takes the tread and grid from the datasets (DESIGN.md); name every [tread] or
    [grid] value the config file sets that disagrees with them, so it is not silently ignored."""
    import tomllib

    given = tomllib.loads(Path(config_path).read_text())
    pairs = []
    if "tread" in given:
        for key in ("thickness", "poisson_ratio", "base"):
            if key in given["tread"]:
                used = greens.attrs.get(key)
                used = used.item() if hasattr(used, "item") else used
                pairs.append((f"tread.{key}", getattr(cfg.tread, key), used))
    if "grid" in given:
        if "element_size" in given["grid"]:
            used = float(greens.attrs["element_size"])
            pairs.append(("grid.element_size", cfg.grid.element_size, used))
        if "elements" in given["grid"]:
            found = [int(springs.attrs.get("nx", -1)), int(springs.attrs.get("ny", -1))]
            pairs.append(("grid.elements", list(cfg.grid.elements), found))
    notes = []
    for key, value, used in pairs:
        same = (
            value == used
            if isinstance(value, str | list)
            else used is not None and abs(float(value) - float(used)) <= 1e-9 * abs(float(used))
        )
        if not same:
            notes.append(
                f"{key} = {value!r} in {config_path} is ignored: the datasets were made with "
                f"{used!r} (rebuild greens.nc/springs.nc to change it)"
            )
    return notes


def _cmd_inspect(args: argparse.Namespace) -> int:
    from tyreroad.pipeline.inspect import describe

    print(describe(args.file))
    return 0


def _cmd_road(args: argparse.Namespace) -> int:
    from tyreroad.contact.road.describe import describe_road

    info = describe_road(args.file, units=args.units, resolution=args.resolution)
    if args.json:
        print(json.dumps(info, indent=2, default=str))
    else:
        width = max(len(k) for k in info)
        for key, value in info.items():
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"{key:<{width}}  {text}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    """``tyreroad run CONFIG --out DIR [--cache-dir D] [--no-cache] [--no-figures]
    [--scheduler tcp://H:P] [--workers N]``: all stages (or a [sweep]), cached, with figures."""
    # Here, above both run and sweep: run_sweep calls run_pipeline, so run.py must not import
    # sweep.py back.
    from tyreroad.pipeline.config import load_config
    from tyreroad.pipeline.run import run_pipeline

    config = load_config(args.config)
    use_cache = False if getattr(args, "no_cache", False) else None
    progress = TerminalProgress()
    if config.sweep.parameters:
        from tyreroad.pipeline.sweep import run_sweep

        summary = run_sweep(
            config,
            args.out,
            cache_dir=args.cache_dir,
            scheduler=getattr(args, "scheduler", None),
            workers=getattr(args, "workers", 2),
            figures=not args.no_figures,
            use_cache=use_cache,
            progress=progress,
        )
        print(f"wrote {summary['dataset']}")
        return 1 if summary["failed"] else 0
    if getattr(args, "scheduler", None):
        print("note: --scheduler is used only by a [sweep]; running locally", file=sys.stderr)
    result = run_pipeline(
        config,
        args.out,
        cache_dir=args.cache_dir,
        figures=not args.no_figures,
        progress=progress,
        use_cache=use_cache,
    )
    figures = len(result["figures"])
    print(f"wrote {args.out}/ (greens.nc, springs.nc, contact.nc, {figures} figures)")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from tyreroad.pipeline.demo import main_demo

    return main_demo(args)


def _cmd_bench(args: argparse.Namespace) -> int:
    from tyreroad.pipeline.bench import main_bench

    return main_bench(args)


def _cmd_plot(args: argparse.Namespace) -> int:
    from tyreroad.pipeline.plots import main_plot

    return main_plot(args)


def _cmd_cache(args: argparse.Namespace) -> int:
    from tyreroad.pipeline.cache import main_cache

    return main_cache(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tyreroad",
        description="Tyre/road contact with nonlinear interfacial springs (Andersson & Kropp 2008)",
    )
    parser.add_argument("--version", action="version", version=f"tyreroad {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("green", help="tread Green's functions -> greens.nc")
    p.add_argument("config", type=Path, help="TOML config ([tread], [grid], [greens])")
    p.add_argument("-o", "--output", type=Path, default=Path("greens.nc"))
    p.set_defaults(func=_cmd_green)

    p = sub.add_parser("springs", help="interfacial springs of a road window -> springs.nc")
    p.add_argument("config", type=Path, help="TOML config ([tread], [grid], [road], [springs])")
    p.add_argument("-o", "--output", type=Path, default=Path("springs.nc"))
    p.add_argument("--greens", type=Path, help="take the tread from this greens.nc")
    p.set_defaults(func=_cmd_springs)

    p = sub.add_parser("contact", help="contact solution -> contact.nc")
    p.add_argument("config", type=Path, help="TOML config ([contact])")
    p.add_argument("--greens", type=Path, required=True)
    p.add_argument("--springs", type=Path, required=True)
    p.add_argument("-o", "--output", type=Path, default=Path("contact.nc"))
    p.set_defaults(func=_cmd_contact)

    p = sub.add_parser("run", help="all stages, cached, with figures")
    p.add_argument("config", type=Path)
    p.add_argument("--out", type=Path, default=Path("tyreroad-out"))
    p.add_argument("--cache-dir", type=Path, help="cache folder (overrides [cache] directory)")
    p.add_argument("--no-cache", action="store_true", help="recompute every stage")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--scheduler", help="dask scheduler address tcp://HOST:PORT for a [sweep]")
    p.add_argument("--workers", type=int, default=2, help="local dask workers for a [sweep]")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("inspect", help="summary of a greens, springs or contact dataset")
    p.add_argument("file", type=Path)
    p.set_defaults(func=_cmd_inspect)

    p = sub.add_parser("road", help="size, resolution, missing samples, rms and MPD of a road file")
    p.add_argument("file", type=Path)
    p.add_argument("--units", choices=("m", "mm", "um", "nm"), help="unit when the file has none")
    p.add_argument(
        "--resolution", type=float, help="sample spacing [m] when the file has none (npy, text)"
    )
    p.add_argument("--json", action="store_true", help="print JSON (lengths in m)")
    p.set_defaults(func=_cmd_road)

    p = sub.add_parser("demo", help="the paper's standard case on the bundled road")
    p.add_argument("--out", type=Path, default=Path("tyreroad-demo"))
    p.add_argument("--cache-dir", type=Path)
    p.add_argument(
        "--workers",
        type=int,
        default=0,
        help="dask workers for the sweeps (default 0: serial, as fast on 2 cores)",
    )
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("bench", help="standard performance cases: a table and JSON")
    p.add_argument("--json", type=Path, default=Path("tyreroad-bench.json"))
    p.add_argument("--quick", action="store_true", help="skip the footprint-scale cases")
    p.add_argument("--only", help="run only cases whose name contains this")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("plot", help="figures of a dataset (PNG and PDF)")
    p.add_argument("file", type=Path)
    p.add_argument("--out", type=Path, help="folder for the figures (default: beside the file)")
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser("cache", help="list or clear the run cache")
    p.add_argument("action", choices=("list", "clear"))
    p.add_argument("--cache-dir", type=Path)
    p.set_defaults(func=_cmd_cache)
    return parser


def _format_warning(message, category, filename, lineno, line=None) -> str:
    """Warnings (e.g. a non-causal modulus table) as one line for the user, not a source line."""
    return f"tyreroad: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.formatwarning = _format_warning
    try:
        return args.func(args)
    except BrokenPipeError:
        # output piped into e.g. `head`, which closed early: not an error of ours. Point stdout
        # at /dev/null so the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except TyreroadError as err:
        print(f"tyreroad {args.command}: error: {err.problem}", file=sys.stderr)
        if err.fix:
            print(f"  fix: {err.fix}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"tyreroad {args.command}: interrupted; no partial output was kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

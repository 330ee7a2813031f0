"""Reliability: every bad input is refused before work starts, clearly, and nothing is lost.

A table-driven catalogue of bad inputs across config, roads, datasets, solver, pipeline and the
file system. Each case runs the real CLI in-process (``tyreroad.pipeline.cli.main``) under a
timeout guard and asserts

- exit status 2 and the CLI's two-line message (``tyreroad CMD: error: ...`` then
  ``  fix: ...``), whose text names the fix (a per-case pattern);
- no traceback;
- no file changed, added or left behind in the case's folder (its cache included): the folder is
  snapshotted (path -> sha256) before and after.

Then a bounded property-based fuzz of configs (hypothesis) asserting no traceback and no hang,
and (slow) SIGKILL of ``tyreroad run`` at 20 random moments asserting no corrupt or stale output
and the identical result on rerun.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import random
import signal
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from rolling_cases import flat_strip_rolling

from tyreroad.pipeline.cli import main

# The tiny stand-in case: 4 x 4 elements, 32 samples; every stage runs in seconds.
TINY = """
[grid]
elements = [4, 4]
[greens]
samples = 32
sampling_frequency = 25600.0
[road]
origin = [0.004, 0.004]
[contact]
approach_steps = 10
"""

# Valid bases of the rolling and reference commands (roll takes the greens.nc of TINY).
ROLL_BASE = flat_strip_rolling(
    (50, 12), (0.06, 0.015), load=10.0, start=0.016, distance=0.01, frame_rate=5000.0
)
REFERENCE_BASE = (
    TINY
    + """
[reference]
map_loads = [5.0]
"""
)
# A case that hangs is a failure: no refusal may take longer than this [s] (the slowest
# legitimate refusal reads a small road or a dataset: well under a second).
CASE_TIMEOUT = 60


# --- helpers ----------------------------------------------------------------------------------
def snapshot(folder: Path) -> dict[str, str]:
    """relative path -> sha256 (files) or 'dir' of everything under ``folder``."""
    out = {}
    for path in sorted(folder.rglob("*")):
        rel = str(path.relative_to(folder))
        if path.is_dir():
            out[rel] = "dir"
        else:
            out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


class Hang(Exception):
    pass


@contextlib.contextmanager
def time_limit(seconds: int):
    """Raise :class:`Hang` in the main thread after ``seconds`` (SIGALRM)."""

    def _raise(signum, frame):
        raise Hang(f"no answer within {seconds} s")

    previous = signal.signal(signal.SIGALRM, _raise)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run_cli(argv: list[str], capsys, timeout: int = CASE_TIMEOUT) -> tuple[int, str]:
    """(exit status, stderr) of ``tyreroad ARGV`` in this process; a traceback fails the test."""
    with time_limit(timeout):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse
            rc = exc.code if isinstance(exc.code, int) else 2
        except Hang:
            raise
        except Exception as exc:  # a traceback would reach the user
            pytest.fail(f"traceback: {type(exc).__name__}: {exc}")
    err = capsys.readouterr().err
    return rc, err


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and key in out else value
    return out


def config(tmp: Path, extra: str = "", name: str = "case.toml", base: str = TINY) -> Path:
    """TINY with the tables and keys of ``extra`` merged in (extra wins)."""
    import tomllib

    import tomli_w

    merged = _merge(tomllib.loads(base), tomllib.loads(extra))
    return write(tmp / name, tomli_w.dumps(merged))


def modified(src: Path, dst: Path, change: Callable[[xr.Dataset], None]) -> Path:
    with xr.open_dataset(src) as handle:
        ds = handle.load()
    change(ds)
    ds.to_netcdf(dst)
    return dst


# --- the datasets every dataset case starts from (built once by the real stages) ---------------
@pytest.fixture(scope="module")
def good(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("good")
    cfg = write(folder / "tiny.toml", TINY)
    paths = {k: folder / f"{k}.nc" for k in ("greens", "springs", "contact")}
    assert main(["green", str(cfg), "-o", str(paths["greens"])]) == 0
    assert main(["springs", str(cfg), "-o", str(paths["springs"])]) == 0
    argv = ["contact", str(cfg), "--greens", str(paths["greens"]), "--springs"]
    assert main([*argv, str(paths["springs"]), "-o", str(paths["contact"])]) == 0
    # the time-stepping engine compiles here, outside the fuzz cases' SIGALRM guard: an alarm
    # inside a cold numba compile (tens of seconds under load) leaves the dispatcher without
    # its compiled object ("no compiled object yet") for every later call in the process
    timed = write(folder / "timed.toml", TINY + 'method = "time"\n')
    argv = ["contact", str(timed), "--greens", str(paths["greens"]), "--springs"]
    assert main([*argv, str(paths["springs"]), "-o", str(folder / "timed.nc")]) == 0
    paths["config"] = cfg
    paths["roll_config"] = write(folder / "roll.toml", ROLL_BASE)
    paths["rolling"] = folder / "rolling.nc"
    argv = ["roll", str(paths["roll_config"]), "--greens", str(paths["greens"]), "-o"]
    assert main([*argv, str(paths["rolling"])]) == 0
    paths["reference_config"] = write(folder / "reference.toml", REFERENCE_BASE)
    paths["reference"] = folder / "reference.nc"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # contact at the window's edge: the tiny window's limit
        argv = ["reference", str(paths["reference_config"]), "-o", str(paths["reference"])]
        assert main(argv) == 0
    return paths


# --- read-only folders and a full disk --------------------------------------------------------
def _can_mount() -> bool:
    if os.geteuid() != 0 or not sys.platform.startswith("linux"):
        return False
    probe = Path(f"/tmp/tyreroad-mount-probe-{os.getpid()}")
    probe.mkdir(exist_ok=True)
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(probe)]).returncode
    if ok == 0:
        subprocess.run(["umount", str(probe)])
    probe.rmdir()
    return ok == 0


CAN_MOUNT = _can_mount()


def read_only_folder(path: Path) -> Path:
    """A folder nobody may write to: a read-only tmpfs as root, else a mode 555 folder."""
    path.mkdir(parents=True, exist_ok=True)
    if os.geteuid() == 0:
        if not CAN_MOUNT:
            pytest.skip("root without mount: no folder is read-only")
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=64k,ro", "tmpfs", str(path)], check=True
        )
        MOUNTS.append(path)
    else:
        path.chmod(0o555)
    return path


def full_disk(path: Path, size: str = "64k") -> Path:
    """A folder on a tiny tmpfs filled to the last byte (root only)."""
    if not CAN_MOUNT:
        pytest.skip("needs root and mount for a full filesystem")
    path.mkdir(parents=True, exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], check=True)
    MOUNTS.append(path)
    with contextlib.suppress(OSError), open(path / ".filler", "wb") as fh:
        while True:
            fh.write(b"\0" * 4096)
            fh.flush()
    return path


MOUNTS: list[Path] = []


@pytest.fixture(autouse=True)
def _unmount():
    yield
    while MOUNTS:
        subprocess.run(["umount", str(MOUNTS.pop())])


# --- the catalogue ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    name: str
    area: str
    setup: Callable[[Path, dict], list]  # (folder, good datasets) -> argv
    fix: str  # a pattern the message must contain (case-insensitive): the fix it names


def cfg_case(name: str, extra: str, fix: str, command: str = "green", area: str = "config"):
    def setup(tmp: Path, good: dict) -> list:
        path = config(tmp, extra)
        if command == "green":
            return ["green", path, "-o", tmp / "greens.nc"]
        if command == "springs":
            return ["springs", path, "-o", tmp / "springs.nc"]
        if command == "run":
            return ["run", path, "--out", tmp / "out", "--cache-dir", tmp / "cache", "--no-figures"]
        if command == "contact":
            argv = ["contact", path, "--greens", good["greens"], "--springs", good["springs"]]
            return [*argv, "-o", tmp / "contact.nc"]
        raise ValueError(command)

    return Case(name, area, setup, fix)


# A wheel rolling 30 mm over a flat 70 x 10 mm strip (1 mm elements) with the tiny greens.nc.
ROLL = flat_strip_rolling(
    (70, 10), (0.08, 0.012), load=20.0, start=0.02, distance=0.03, frame_rate=0,
    road="origin = [0.0, 0.0]",
)  # fmt: skip


def roll_case(name: str, change: Callable[[str], str], fix: str, area: str = "solver"):
    """``tyreroad roll`` on ROLL edited by ``change`` (text -> text)."""

    def setup(tmp: Path, good: dict) -> list:
        path = config(tmp, change(ROLL))
        return ["roll", path, "--greens", good["greens"], "-o", tmp / "rolling.nc"]

    return Case(name, area, setup, fix)


def _edit(old: str, new: str) -> Callable[[str], str]:
    def change(text: str) -> str:
        assert old in text
        return text.replace(old, new)

    return change


def ds_case(name: str, kind: str, change, fix: str, command: str = "contact"):
    def setup(tmp: Path, good: dict) -> list:
        bad = modified(good[kind], tmp / f"bad_{kind}.nc", change)
        files = {"greens": good["greens"], "springs": good["springs"], kind: bad}
        if command == "inspect":
            return ["inspect", bad]
        if command == "plot":
            return ["plot", bad, "--out", tmp / "figs"]
        if command == "springs":
            return ["springs", good["config"], "--greens", bad, "-o", tmp / "s.nc"]
        argv = ["contact", good["config"], "--greens", files["greens"], "--springs"]
        return [*argv, files["springs"], "-o", tmp / "contact.nc"]

    return Case(name, "dataset", setup, fix)


def _scale(var: str, factor: float):
    def change(ds):
        ds[var] = ds[var] * factor if factor else ds[var]

    return change


def _flip_bit(ds):
    g = ds["g"].values.copy()
    as_int = g.view(np.uint64)
    j, iy, ix = 0, g.shape[1] // 2, g.shape[2] // 2
    as_int[j, iy, ix] ^= np.uint64(1) << np.uint64(60)  # an exponent bit: x 2^(+-256)
    ds["g"] = (ds["g"].dims, as_int.view(np.float64), ds["g"].attrs)


def _flip_static_bit(ds):
    g = ds["g_static"].values.copy()
    as_int = g.view(np.uint64)
    as_int[g.shape[0] // 2, g.shape[1] // 2 + 1] ^= np.uint64(1) << np.uint64(55)
    ds["g_static"] = (ds["g_static"].dims, as_int.view(np.float64), ds["g_static"].attrs)


def _set(var: str, index, value):
    def change(ds):
        values = ds[var].values.copy()
        values[index] = value
        ds[var] = (ds[var].dims, values, ds[var].attrs)

    return change


def _asymmetric(ds):
    values = ds["g_static"].values.copy()
    cy, cx = values.shape[0] // 2, values.shape[1] // 2
    values[cy, cx + 1] *= 1.5
    ds["g_static"] = (ds["g_static"].dims, values, ds["g_static"].attrs)
    g = ds["g"].values.copy()
    g[:, cy, cx + 1] *= 1.5  # consistent static sum: only the symmetry is broken
    ds["g"] = (ds["g"].dims, g, ds["g"].attrs)


def _negative_neighbour(ds):
    values = ds["g_static"].values.copy()
    cy, cx = values.shape[0] // 2, values.shape[1] // 2
    for dy, dx in ((0, 1), (0, -1)):
        values[cy + dy, cx + dx] = -1.2 * values[cy, cx]
    scale = values / np.where(ds["g_static"].values == 0, 1, ds["g_static"].values)
    ds["g_static"] = (ds["g_static"].dims, values, ds["g_static"].attrs)
    ds["g"] = (ds["g"].dims, ds["g"].values * scale[None], ds["g"].attrs)


def _reverse_law(var: str):
    def change(ds):
        values = ds[var].values.copy()
        values[0, 0] = values[0, 0][::-1].copy()
        ds[var] = (ds[var].dims, values, ds[var].attrs)

    return change


def _negative_stiffness(ds):
    values = ds["law_stiffness"].values.copy()
    values[1, 1, 5] = -abs(values[1, 1, 5]) - 1.0
    ds["law_stiffness"] = (ds["law_stiffness"].dims, values, ds["law_stiffness"].attrs)


def _road_file(tmp: Path, missing: float = 0.0, n: int = 400, spacing: float = 1e-4) -> Path:
    """A plain-text areal height matrix [mm] with a fraction of drop-outs."""
    rng = np.random.default_rng(3)
    z = rng.normal(0.0, 0.3, (n, n))  # mm
    z[rng.random(z.shape) < missing] = np.nan
    path = tmp / "road.nc"
    x = np.arange(n) * spacing
    da = xr.DataArray(
        z * 1e-3,
        dims=("y", "x"),
        coords={"x": ("x", x, {"units": "m"}), "y": ("y", x, {"units": "m"})},
        name="height",
        attrs={"units": "m"},
    )
    da.to_dataset().to_netcdf(path)
    return path


def road_case(name: str, make_road, extra: str, fix: str, command: str = "springs"):
    def setup(tmp: Path, good: dict) -> list:
        road = make_road(tmp)
        origin = "[1.0, 1.0]" if "off the road" in name else "[0.001, 0.001]"
        head = f'[road]\nfile = "{road.name}"\norigin = {origin}\n'
        tail = extra
        if tail.startswith("[road]"):
            head, tail = head + tail.removeprefix("[road]"), ""
        path = config(tmp, head + tail)
        if command == "road":
            return ["road", road]
        return ["springs", path, "-o", tmp / "springs.nc"]

    return Case(name, "road", setup, fix)


def _same_output_as(kind: str):
    def setup(tmp: Path, good: dict) -> list:
        cfg = config(tmp)
        if kind == "config":
            return ["green", cfg, "-o", cfg]
        greens = tmp / "greens.nc"
        greens.write_bytes(good["greens"].read_bytes())
        springs = tmp / "springs.nc"
        springs.write_bytes(good["springs"].read_bytes())
        if kind == "greens-of-springs":
            return ["springs", cfg, "--greens", greens, "-o", greens]
        return ["contact", cfg, "--greens", greens, "--springs", springs, "-o", springs]

    return setup


def _run_out_is_file(tmp: Path, good: dict) -> list:
    (tmp / "results").write_text("my notes\n")
    cfg = config(tmp)
    return ["run", cfg, "--out", tmp / "results", "--cache-dir", tmp / "cache"]


def _read_only_out(command: str):
    def setup(tmp: Path, good: dict) -> list:
        cfg = config(tmp)
        folder = read_only_folder(tmp / "ro")
        if command == "green":
            return ["green", cfg, "-o", folder / "greens.nc"]
        if command == "plot":
            return ["plot", good["contact"], "--out", folder]
        if command == "cache":
            return ["run", cfg, "--out", tmp / "out", "--cache-dir", folder, "--no-figures"]
        return ["run", cfg, "--out", folder / "out", "--cache-dir", tmp / "cache"]

    return setup


def _full_disk(command: str):
    def setup(tmp: Path, good: dict) -> list:
        cfg = config(tmp)
        folder = full_disk(tmp / "full")
        if command == "green":
            return ["green", cfg, "-o", folder / "greens.nc"]
        return ["run", cfg, "--out", folder / "out", "--cache-dir", tmp / "cache", "--no-figures"]

    return setup


def _sweep_workers(workers: int):
    def setup(tmp: Path, good: dict) -> list:
        cfg = config(tmp, '[sweep]\nparameters = { "contact.max_approach" = [1e-4, 2e-4] }')
        argv = ["run", cfg, "--out", tmp / "out", "--cache-dir", tmp / "cache", "--no-figures"]
        return [*argv, "--workers", workers]

    return setup


MPa = "did you mean 2.5e\\+?0?7 Pa"
CASES: list[Case] = [
    # --- config: ranges, types, names --------------------------------------------------------
    cfg_case("poisson above 0.5", "[tread]\npoisson_ratio = 0.6", "poisson_ratio"),
    cfg_case("poisson below -1", "[tread]\npoisson_ratio = -1.5", "poisson_ratio"),
    cfg_case("modulus in MPa (zener)", "[tread.modulus]\nrelaxed = 25.0\nunrelaxed = 75.0", MPa),
    cfg_case(
        "modulus in MPa (constant)",
        '[tread.modulus]\nmodel = "constant"\nyoungs_modulus = 25.0',
        MPa,
    ),
    cfg_case(
        "modulus in MPa (springs)",
        '[tread.modulus]\nmodel = "constant"\nyoungs_modulus = 25.0',
        MPa,
        command="springs",
    ),
    cfg_case("modulus of steel x 1e4", "[tread.modulus]\nunrelaxed = 1e15", "unrelaxed"),
    cfg_case("density in g/cm3", "[tread]\ndensity = 1.1", "did you mean 1100 kg/m\\^3"),
    cfg_case("density absurd", "[tread]\ndensity = 1e9", "density"),
    cfg_case("thickness in mm", "[tread]\nthickness = 10.0", "metres"),
    cfg_case("thickness of a picometre", "[tread]\nthickness = 1e-12", "thickness"),
    cfg_case("thickness NaN", "[tread]\nthickness = nan", "thickness"),
    cfg_case("thickness a string", '[tread]\nthickness = "10 mm"', "a number"),
    cfg_case("thickness misspelt", "[tread]\nthicknes = 0.01", "did you mean 'thickness'"),
    cfg_case("base misspelt", '[tread]\nbase = "bonde"', "did you mean 'bonded'"),
    cfg_case("unknown section", "[treads]\nthickness = 0.01", "did you mean \\[tread\\]"),
    cfg_case("element size of a picometre", "[grid]\nelement_size = 1e-12", "element_size"),
    cfg_case("element size in mm", "[grid]\nelement_size = 1.0", "metres"),
    cfg_case("zero elements", "[grid]\nelements = [0, 4]", "elements"),
    cfg_case("one-entry elements", "[grid]\nelements = [4]", "length 2"),
    cfg_case("a million elements", "[grid]\nelements = [1000, 1000]", "limits|memory-limit"),
    cfg_case("samples 1e9", "[greens]\nsamples = 1e9", "limits|memory-limit"),
    cfg_case("samples 1", "[greens]\nsamples = 1", "samples"),
    cfg_case("sampling negative", "[greens]\nsampling_frequency = -5.0", "sampling_frequency"),
    cfg_case(
        "record shorter than the waves",
        "[greens]\nsampling_frequency = 1e12",
        "sampling_frequency|samples",
    ),
    cfg_case("wavenumber_max 1e9", "[greens]\nwavenumber_max = 1e9", "limits|memory-limit"),
    cfg_case(
        "wavenumber_resolution 1e-9",
        "[greens]\nwavenumber_resolution = 1e-9",
        "limits|memory-limit",
    ),
    cfg_case(
        "frequency_oversampling 1e7",
        "[greens]\nfrequency_oversampling = 10000000",
        "limits|memory-limit",
    ),
    cfg_case("taper reversed", "[greens]\ntaper_start = 0.45\ntaper_end = 0.42", "taper"),
    cfg_case(
        "zener unrelaxed below relaxed",
        "[tread.modulus]\nrelaxed = 75e6\nunrelaxed = 25e6",
        "unrelaxed > relaxed",
    ),
    cfg_case(
        "prony lengths differ",
        '[tread.modulus]\nmodel = "prony"\nprony_moduli = [1e6, 2e6]\nprony_times = [1e-5]',
        "one relaxation time per Prony modulus",
    ),
    cfg_case("table without data", '[tread.modulus]\nmodel = "table"', "table_file"),
    cfg_case(
        "table file missing",
        '[tread.modulus]\nmodel = "table"\ntable_file = "nope.csv"',
        "check the path|table_file",
    ),
    cfg_case(
        "law_samples 1e9", "[springs]\nlaw_samples = 1000000000", "limits|memory-limit", "springs"
    ),
    cfg_case(
        "approach deeper than the tread",
        "[tread]\nthickness = 2e-3\n[contact]\nmax_approach = 5e-3",
        "max_approach",
        "run",
    ),
    cfg_case(
        "approach deeper than the datasets' tread",
        "[contact]\nmax_approach = 0.0099",
        "max_approach",
        "contact",
        area="solver",
    ),
    cfg_case("approach absurd", "[contact]\nmax_approach = 0.5", "metres", "contact"),
    cfg_case("approach inf", "[contact]\nmax_approach = inf", "finite", "contact"),
    cfg_case(
        "approach steps 1e9",
        "[contact]\napproach_steps = 1000000000",
        "limits|memory-limit",
        "contact",
        area="solver",
    ),
    cfg_case(
        "history duration 1e4 s",
        '[contact]\nloading = "history"\nhistory = "harmonic"\nduration = 1e4',
        "limits|memory-limit|time-limit",
        "contact",
        area="solver",
    ),
    cfg_case(
        "history file missing",
        '[contact]\nloading = "history"\nhistory = "file"\nhistory_file = "nope.txt"',
        "check the path|history_file",
        "contact",
    ),
    cfg_case("tolerance loose", "[contact]\ntolerance = 0.5", "tolerance", "contact"),
    cfg_case(
        "formulation misspelt", '[contact]\nformulation = "rigd"', "did you mean 'rigid'", "contact"
    ),  # fmt: skip
    cfg_case("limits below need", "[limits]\nmemory = 1e3", "memory"),
    cfg_case("limits unknown key", "[limits]\nram = 1e9", "did you mean 'memory'|valid keys"),
    Case(
        "TOML syntax error",
        "config",
        lambda tmp, good: [
            "green",
            write(tmp / "bad.toml", "[tread\nthickness = 1"),
            "-o",
            tmp / "g.nc",
        ],  # fmt: skip
        "fix the syntax",
    ),
    Case(
        "config is a folder",
        "config",
        lambda tmp, good: ["green", tmp, "-o", tmp / "g.nc"],
        "pass a TOML config file",
    ),
    Case(
        "config missing",
        "config",
        lambda tmp, good: ["green", tmp / "absent.toml", "-o", tmp / "g.nc"],
        "check the path",
    ),
    Case(
        "config is binary",
        "config",
        lambda tmp, good: ["green", good["greens"], "-o", tmp / "g.nc"],
        "TOML",
    ),
    # --- roads -----------------------------------------------------------------------------
    road_case("road file missing", lambda tmp: tmp / "absent.nc", "", "check \\[road\\] file"),
    road_case(
        "road file garbage",
        lambda tmp: (tmp / "junk.txt").write_bytes(bytes(range(256)) * 40) and tmp / "junk.txt",
        "",
        "road|file",
    ),
    road_case(
        "road file empty",
        lambda tmp: (tmp / "empty.txt").write_text("") or tmp / "empty.txt",
        "",
        "road|file",
    ),
    road_case(
        "road with 85 % drop-outs",
        lambda tmp: _road_file(tmp, missing=0.85, n=1500),
        "",
        "max_missing_fraction",
    ),
    road_case("road all NaN", lambda tmp: _road_file(tmp, missing=1.01), "", "check the file"),
    road_case(
        "window off the road",
        lambda tmp: _road_file(tmp),
        "",
        "origin",
    ),
    road_case(
        "elements finer than the scan",
        lambda tmp: _road_file(tmp, n=60, spacing=2e-3),
        "[grid]\nelement_size = 1e-3\nelements = [4, 4]",
        "element_size|scan",
    ),
    road_case(
        "road file is a folder",
        lambda tmp: (tmp / "dir.nc").mkdir() or tmp / "dir.nc",
        "",
        "road|file",
    ),  # fmt: skip
    road_case(
        "road command: missing file", lambda tmp: tmp / "absent.txt", "", "check", command="road"
    ),  # fmt: skip
    cfg_case(
        "synthetic road resolution coarser than an element",
        "[road.synthetic]\nresolution = 2e-3\nsize = [0.1, 0.05]",
        "element_size|resolution",
        "springs",
        area="road",
    ),
    cfg_case(
        "synthetic road smaller than the window",
        "[road.synthetic]\nsize = [0.002, 0.002]",
        "larger scan|size",
        "springs",
        area="road",
    ),
    # --- datasets --------------------------------------------------------------------------
    ds_case("g_static x 1000", "greens", _scale("g_static", 1000.0), "recreate|tyreroad green"),
    ds_case("g one flipped bit", "greens", _flip_bit, "recreate|tyreroad green"),
    ds_case("g_static one flipped bit", "greens", _flip_static_bit, "recreate|tyreroad green"),
    ds_case("g NaN", "greens", _set("g", (3, 1, 1), np.nan), "recreate"),
    ds_case("g_static asymmetric", "greens", _asymmetric, "recreate|symmetr"),
    ds_case("g_static negative self term", "greens", _scale("g_static", -1.0), "sign|positive"),
    ds_case("g_static not positive definite", "greens", _negative_neighbour, "recreate|definite"),
    ds_case("springs law NaN", "springs", _set("law_force", (0, 0, 3), np.nan), "recreate"),
    ds_case(
        "springs law_compression reversed",
        "springs",
        _reverse_law("law_compression"),
        "recreate|increasing",
    ),
    ds_case("springs law_force decreasing", "springs", _reverse_law("law_force"), "recreate"),
    ds_case("springs negative stiffness", "springs", _negative_stiffness, "recreate"),
    ds_case(
        "inspect: g_static x 1000",
        "greens",
        _scale("g_static", 1000.0),
        "recreate",
        command="inspect",
    ),  # fmt: skip
    ds_case(
        "inspect: springs NaN",
        "springs",
        _set("law_force", (0, 0, 3), np.nan),
        "recreate",
        command="inspect",
    ),  # fmt: skip
    ds_case(
        "inspect: contact NaN",
        "contact",
        _set("total_force", 2, np.nan),
        "recreate",
        command="inspect",
    ),  # fmt: skip
    ds_case(
        "plot: contact NaN", "contact", _set("total_force", 2, np.nan), "recreate", command="plot"
    ),  # fmt: skip
    ds_case(
        "springs --greens with NaN",
        "greens",
        _set("g", (3, 1, 1), np.nan),
        "recreate",
        command="springs",
    ),  # fmt: skip
    Case(
        "greens and springs swapped",
        "dataset",
        lambda tmp, good: [
            "contact",
            good["config"],
            "--greens",
            good["springs"],
            "--springs",
            good["greens"],
            "-o",
            tmp / "c.nc",
        ],  # fmt: skip
        "tyreroad green",
    ),
    Case(
        "greens truncated",
        "dataset",
        lambda tmp, good: [
            "contact",
            good["config"],
            "--greens",
            _truncated(tmp, good["greens"]),
            "--springs",
            good["springs"],
            "-o",
            tmp / "c.nc",
        ],  # fmt: skip
        "recreate",
    ),
    Case(
        "inspect a text file",
        "dataset",
        lambda tmp, good: ["inspect", good["config"]],
        "recreate|netCDF",
    ),
    # --- pipeline and file system ------------------------------------------------------------
    Case("green -o its own config", "filesystem", _same_output_as("config"), "different|-o"),
    Case(
        "springs -o its --greens",
        "filesystem",
        _same_output_as("greens-of-springs"),
        "different|-o",
    ),  # fmt: skip
    Case(
        "contact -o its --springs",
        "filesystem",
        _same_output_as("springs-of-contact"),
        "different|-o",
    ),  # fmt: skip
    Case("run --out names a file", "filesystem", _run_out_is_file, "folder|--out"),
    Case("green -o read-only folder", "filesystem", _read_only_out("green"), "writ"),
    Case("run --out read-only", "filesystem", _read_only_out("run"), "writ"),
    Case("run read-only cache", "filesystem", _read_only_out("cache"), "--no-cache|--cache-dir"),
    Case("plot into read-only folder", "filesystem", _read_only_out("plot"), "writ"),
    Case("green onto a full disk", "filesystem", _full_disk("green"), "disk|space"),
    Case("run onto a full disk", "filesystem", _full_disk("run"), "disk|space"),
    Case(
        "green -o a folder",
        "filesystem",
        lambda tmp, good: ["green", config(tmp), "-o", tmp],
        "file name",
    ),  # fmt: skip
    # --- rolling ------------------------------------------------------
    roll_case(
        "rolling speed zero", _edit("speed = 10.0", "speed = 0.0"), "rolling.speed", "config"
    ),
    roll_case(
        "rolling backwards", _edit("speed = 10.0", "speed = -5.0"), "rolling.speed", "config"
    ),
    roll_case(
        "rolling beyond the shear wave speed",
        _edit("speed = 10.0", "speed = 200.0"),
        "rolling.speed < .*",
    ),
    roll_case(
        "rolling load and approach",
        _edit("load = 20.0", "load = 20.0\napproach = 1e-4"),
        "keep one",
        "config",
    ),
    roll_case(
        "rolling off the strip's end",
        _edit("distance = 0.03", "distance = 0.2"),
        "rolling.start|rolling.distance|longer road",
    ),
    roll_case(
        "rolling load the window cannot carry",
        _edit("load = 20.0", "load = 20.0\nwindow = 4"),
        "rolling.window",
    ),
    roll_case(
        "rolling contact longer than the strip",
        _edit("load = 20.0", "load = 2000.0"),
        "smaller rolling.load",
    ),
    roll_case(
        "rolling contact wider than the strip",
        lambda text: _edit("load = 20.0", "load = 200.0")(
            _edit("elements = [70, 10]", "elements = [150, 6]")(
                _edit("size = [0.08, 0.012]", "size = [0.16, 0.008]")(
                    _edit("start = 0.02", "start = 0.06")(text)
                )
            )
        ),
        "wider grid|crown_radius",
    ),
    roll_case(
        "rolling grooves in the rigid formulation",
        _edit("load = 20.0", "load = 20.0\ngroove_pitch = 0.01\ngroove_width = 0.002"),
        "springs",
    ),
    roll_case(
        "rolling springs without --springs",
        _edit('formulation = "rigid"', 'formulation = "springs"'),
        "--springs",
    ),
    Case("sweep --workers -1", "pipeline", _sweep_workers(-1), "--workers"),
    Case("sweep --workers 10000", "pipeline", _sweep_workers(10000), "--workers|memory"),
    cfg_case(
        "sweep of an unknown key",
        '[sweep]\nparameters = { "contact.max_aproach" = [1e-4] }',
        "max_approach",
        "run",
        area="pipeline",
    ),
    cfg_case(
        "sweep value out of range",
        '[sweep]\nparameters = { "tread.poisson_ratio" = [0.3, 0.7] }',
        "poisson_ratio",
        "run",
        area="pipeline",
    ),
]


# --- the stages added after the catalogue was written: rolling and reference -------------------
# Every class of the "What was seen" list, for `tyreroad roll` and `tyreroad reference`
# (and for `run` with them): impossible parameters, mismatched grids, NaN in a dataset, requests
# past the budget, -o naming an input, unwritable/full/folder outputs.
NO_LOAD = ROLL_BASE.replace("load = 10.0\n", "")


def rolling_case(
    name: str,
    extra: str,
    fix: str,
    area: str = "config",
    base: str = ROLL_BASE,
    greens: str = "greens",
    springs: str | None = None,
    command: str = "roll",
):
    def setup(tmp: Path, good: dict) -> list:
        path = config(tmp, extra, base=base)
        if command == "run":
            return ["run", path, "--out", tmp / "out", "--cache-dir", tmp / "cache",
                    "--no-figures"]  # fmt: skip
        argv = ["roll", path, "--greens", good[greens]]
        if springs:
            argv += ["--springs", good[springs]]
        return [*argv, "-o", tmp / "rolling.nc"]

    return Case(name, area, setup, fix)


def reference_case(name: str, extra: str, fix: str, area: str = "config",
                   command: str = "reference"):  # fmt: skip
    def setup(tmp: Path, good: dict) -> list:
        path = config(tmp, extra, base=REFERENCE_BASE)
        if command == "run":
            return ["run", path, "--out", tmp / "out", "--cache-dir", tmp / "cache",
                    "--no-figures"]  # fmt: skip
        return ["reference", path, "-o", tmp / "reference.nc"]

    return Case(name, area, setup, fix)


def new_ds_case(name: str, kind: str, change, fix: str, command: str):
    def setup(tmp: Path, good: dict) -> list:
        bad = modified(good[kind], tmp / f"bad_{kind}.nc", change)
        if command == "inspect":
            return ["inspect", bad]
        if command == "plot":
            return ["plot", bad, "--out", tmp / "figs"]
        return ["roll", good["roll_config"], "--greens", bad, "-o", tmp / "rolling.nc"]

    return Case(name, "dataset", setup, fix)


def _road_not_square(tmp: Path) -> Path:
    """A netCDF road whose y spacing is 1.5 x its x spacing."""
    rng = np.random.default_rng(4)
    n = 200
    x, y = np.arange(n) * 1e-4, np.arange(n) * 1.5e-4
    da = xr.DataArray(rng.normal(0.0, 3e-4, (n, n)), dims=("y", "x"), name="height",
                      coords={"x": ("x", x, {"units": "m"}), "y": ("y", y, {"units": "m"})},
                      attrs={"units": "m"})  # fmt: skip
    path = tmp / "road.nc"
    da.to_dataset().to_netcdf(path)
    return path


def _reference_on(make_road):
    def setup(tmp: Path, good: dict) -> list:
        road = make_road(tmp)
        path = config(tmp, f'[road]\nfile = "{road.name}"\norigin = [0.001, 0.001]',
                      base=REFERENCE_BASE)  # fmt: skip
        return ["reference", path, "-o", tmp / "reference.nc"]

    return setup


def _stage_output(kind: str):
    """-o naming an input, a folder, a read-only folder or a full disk, for roll/reference."""

    def setup(tmp: Path, good: dict) -> list:
        roll_cfg = config(tmp, base=ROLL_BASE, name="roll.toml")
        ref_cfg = config(tmp, base=REFERENCE_BASE, name="ref.toml")
        greens = tmp / "greens.nc"
        greens.write_bytes(good["greens"].read_bytes())
        roll = ["roll", roll_cfg, "--greens", greens, "-o"]
        if kind == "roll -o its --greens":
            return [*roll, greens]
        if kind == "reference -o its config":
            return ["reference", ref_cfg, "-o", ref_cfg]
        if kind == "roll -o a folder":
            return [*roll, tmp]
        if kind == "roll -o read-only":
            return [*roll, read_only_folder(tmp / "ro") / "rolling.nc"]
        if kind == "reference -o read-only":
            return ["reference", ref_cfg, "-o", read_only_folder(tmp / "ro") / "reference.nc"]
        if kind == "reference onto a full disk":
            return ["reference", ref_cfg, "-o", full_disk(tmp / "full") / "reference.nc"]
        if kind == "roll onto a full disk":
            return [*roll, full_disk(tmp / "full") / "rolling.nc"]
        raise ValueError(kind)

    return setup


LONG_STRIP = (
    "[grid]\nelements = [100000, 12]\n[road.synthetic]\nsize = [100.1, 0.015]\n"
    "[rolling]\nspeed = 1.0\ndistance = 99.0\n"
)
CASES += [
    # --- rolling: impossible parameters --------------------------------------------------------
    rolling_case("roll: frame rate above the time steps", "[rolling]\nframe_rate = 1e6",
                 "frame_rate <="),
    rolling_case("roll: wheel centre off the strip", "[rolling]\nlateral_offset = 0.01",
                 "lateral_offset"),
    rolling_case("roll: approach deeper than the tread", "[rolling]\napproach = 0.009",
                 "approach", base=NO_LOAD),
    rolling_case("roll: approach in millimetres", "[rolling]\napproach = 0.5", "metres",
                 base=NO_LOAD),
    rolling_case("roll: negative radius", "[rolling]\nradius = -0.3", "radius"),
    rolling_case("roll: window of 2 columns", "[rolling]\nwindow = 2", "window"),
    # --- rolling: past the budget ---------------------------------------------------------------
    rolling_case("roll: 99 m at 1 m/s", LONG_STRIP, "limits|--memory-limit|--time-limit",
                 area="solver"),
    rolling_case("run: rolling 1.5e6 steps", "[rolling]\nspeed = 0.001\ndistance = 0.03",
                 "limits|--time-limit", area="pipeline", command="run"),
    # --- rolling: datasets that do not fit ------------------------------------------------------
    rolling_case("roll: greens of another element size than the strip",
                 "[grid]\nelement_size = 2e-3\nelements = [30, 8]\n[road.synthetic]\n"
                 "size = [0.07, 0.02]\nresolution = 5e-4\n[rolling]\nstart = 0.02",
                 "element_size", area="dataset"),
    rolling_case("roll: greens and springs swapped", "", "tyreroad green", area="dataset",
                 greens="springs"),
    new_ds_case("roll: greens with NaN", "greens", _set("g", (3, 1, 1), np.nan), "recreate",
                "roll"),
    new_ds_case("roll: g_static x 1000", "greens", _scale("g_static", 1000.0),
                "recreate|tyreroad green", "roll"),
    new_ds_case("inspect: rolling NaN", "rolling", _set("total_force", 2, np.nan), "recreate",
                "inspect"),
    new_ds_case("plot: rolling NaN", "rolling", _set("total_force", 2, np.nan), "recreate",
                "plot"),
    new_ds_case("inspect: reference NaN", "reference", _set("total_force", 1, np.nan),
                "recreate", "inspect"),
    new_ds_case("inspect: reference force negative", "reference",
                _set("total_force", 1, -5.0), "recreate", "inspect"),
    # --- reference ----------------------------------------------------------------------------
    reference_case("reference: periodic half-space",
                   '[tread]\nbase = "halfspace"\n[reference]\nperiodic = true', "periodic"),
    reference_case("reference: window off the road", "[road]\norigin = [1.0, 1.0]", "origin"),
    reference_case("reference: a 200 mm window at scan resolution",
                   "[grid]\nelements = [200, 200]", "limits|--memory-limit", area="solver"),
    reference_case("reference: 1e7 approach steps", "[contact]\napproach_steps = 10000000",
                   "limits|--memory-limit|--time-limit", area="solver"),
    reference_case("reference: unreachable tolerance", "[reference]\ntolerance = 1e-300",
                   "tolerance", area="solver"),
    reference_case("reference: a load in kN", "[reference]\nloads = [5e12]", "loads|load"),
    reference_case("run: reference past the budget",
                   "[grid]\nelements = [200, 200]\n[reference]\nenabled = true",
                   "limits|--memory-limit", area="pipeline", command="run"),
    Case("reference: scan pixels not square", "road", _reference_on(_road_not_square),
         "resample"),
    # --- roll/reference outputs --------------------------------------------------------------
    Case("roll -o its --greens", "filesystem", _stage_output("roll -o its --greens"),
         "different|-o"),
    Case("reference -o its config", "filesystem", _stage_output("reference -o its config"),
         "different|-o"),
    Case("roll -o a folder", "filesystem", _stage_output("roll -o a folder"), "file name"),
    Case("roll -o read-only folder", "filesystem", _stage_output("roll -o read-only"), "writ"),
    Case("reference -o read-only folder", "filesystem", _stage_output("reference -o read-only"),
         "writ"),
    Case("roll onto a full disk", "filesystem", _stage_output("roll onto a full disk"),
         "disk|space"),
    Case("reference onto a full disk", "filesystem", _stage_output("reference onto a full disk"),
         "disk|space"),
    # --- sweeps: each case estimated, and the sweep's total -------------------------------------
    cfg_case("sweep case past the budget",
             '[sweep]\nparameters = { "greens.samples" = [32, 1000000000] }',
             "sweep case|limits", "run", area="pipeline"),
    cfg_case("sweep total past the budget",
             '[limits]\ntime = 30.0\n[sweep]\nparameters = { "contact.max_approach" = '
             + str([round(1e-4 + 1e-7 * i, 8) for i in range(2000)]) + " }",
             "sweep|time", "run", area="pipeline"),
]  # fmt: skip


def _truncated(tmp: Path, source: Path) -> Path:
    data = source.read_bytes()
    path = tmp / "truncated.nc"
    path.write_bytes(data[: len(data) // 2])
    return path


def test_catalogue_size():
    areas = {case.area for case in CASES}
    assert len(CASES) >= 60, len(CASES)
    assert areas == {"config", "road", "dataset", "solver", "pipeline", "filesystem"}, areas
    assert len({c.name for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_bad_input_refused(case: Case, tmp_path, good, capsys):
    import re

    folder = tmp_path / "case"
    folder.mkdir()
    argv = case.setup(folder, good)
    capsys.readouterr()
    before = snapshot(folder)
    good_before = {k: v.read_bytes() for k, v in good.items()}
    rc, err = run_cli(argv, capsys)
    after = snapshot(folder)
    assert "Traceback" not in err
    assert rc == 2, f"exit {rc}; stderr:\n{err}"
    lines = [line for line in err.splitlines() if line.strip()]
    errors = [i for i, line in enumerate(lines) if ": error: " in line]
    assert errors, err
    i = errors[-1]
    assert lines[i].startswith(f"tyreroad {argv[0]}: error: "), err
    assert i + 1 < len(lines) and lines[i + 1].startswith("  fix: "), err
    assert re.search(case.fix, "\n".join(lines[i:]), re.IGNORECASE), err
    assert after == before, "files changed or left behind"
    assert {k: v.read_bytes() for k, v in good.items()} == good_before


# --- property-based fuzz of configs -------------------------------------------------------------
# Bounded for CI: FUZZ_EXAMPLES configs, each under FUZZ_TIMEOUT seconds (a hang fails), run with
# a small budget (--time-limit / --memory-limit) so that valid but large configs are refused by
# the estimate instead of computed; the whole fuzz takes ~20-40 s on 2 cores.
FUZZ_EXAMPLES = 60
FUZZ_TIMEOUT = 30

hypothesis = pytest.importorskip("hypothesis")
st = hypothesis.strategies

_NUMBERS = st.one_of(
    st.sampled_from([0, 1, -1, 2, 4, 0.5, 0.48, 1e-12, 1e-3, 0.01, 25.0, 25e6, 1e9, 1e30, -1e-3]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**12), max_value=10**12),
)
_VALUES = st.one_of(
    _NUMBERS,
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(["bonded", "sliding", "halfspace", "zener", "constant", "table", "rigid"]),
    st.lists(_NUMBERS, max_size=3),
)
_KEYS = {
    "tread": ["thickness", "density", "poisson_ratio", "base", "thicknes"],
    "tread.modulus": ["model", "relaxed", "unrelaxed", "relaxation_time", "youngs_modulus",
                      "alpha", "prony_moduli", "prony_times"],
    "grid": ["element_size", "elements"],
    "greens": ["sampling_frequency", "samples", "frequency_oversampling", "wavenumber_max",
               "wavenumber_resolution", "taper_start", "taper_end"],
    "springs": ["representation", "law_samples", "polynomial_degree"],
    "contact": ["formulation", "method", "max_approach", "approach_steps", "duration"],
    "limits": ["memory", "time"],
}  # fmt: skip


@st.composite
def configs(draw) -> dict:
    import tomllib

    cfg = tomllib.loads(TINY)
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        section = draw(st.sampled_from(sorted(_KEYS)))
        key = draw(st.sampled_from(_KEYS[section]))
        table = cfg
        for part in section.split("."):
            table = table.setdefault(part, {})
        table[key] = draw(_VALUES)
    return cfg


@hypothesis.settings(
    max_examples=FUZZ_EXAMPLES,
    deadline=None,  # the per-example guard is FUZZ_TIMEOUT (SIGALRM), a hang fails the test
    suppress_health_check=list(hypothesis.HealthCheck),
    database=None,
    derandomize=True,  # the same 60 configs in every CI run
)
@hypothesis.given(cfg=configs())
def test_fuzzed_configs_never_traceback(cfg, tmp_path_factory):
    import io
    from contextlib import redirect_stderr, redirect_stdout

    import tomli_w

    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / "fuzz.toml"
    try:
        path.write_text(tomli_w.dumps(cfg))
    except (TypeError, ValueError):  # not representable in TOML (e.g. mixed-type arrays)
        return
    err = io.StringIO()
    argv = ["green", str(path), "-o", str(folder / "g.nc"), "--time-limit", "5",
            "--memory-limit", "5e8"]  # fmt: skip
    with redirect_stderr(err), redirect_stdout(io.StringIO()), time_limit(FUZZ_TIMEOUT):
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code
        except Hang:
            pytest.fail(f"hang on {cfg}")
        except Exception as exc:
            pytest.fail(f"traceback on {cfg}: {type(exc).__name__}: {exc}")
    text = err.getvalue()
    assert "Traceback" not in text
    assert rc in (0, 2), (rc, text)
    if rc == 2:
        assert "error:" in text and "fix:" in text or "usage:" in text, text
    leftovers = [p.name for p in folder.iterdir() if p.name not in ("fuzz.toml", "g.nc")]
    assert not leftovers, leftovers


# The other stages' sections, each fuzzed through its own command from a valid base config (the
# greens.nc and springs.nc of `good` where the command reads datasets). Bounded as above: per
# stage FUZZ_STAGE_EXAMPLES configs, each under FUZZ_TIMEOUT, budget --time-limit 5 s and
# --memory-limit 5e8 B; the four take ~1-2 min together on 2 shared cores (most examples are
# refused in milliseconds; the valid ones compute a tiny case in ~0.1-2 s).
FUZZ_STAGE_EXAMPLES = int(os.environ.get("TYREROAD_FUZZ_EXAMPLES", "50"))  # more: a longer hunt
_STAGE_KEYS = {
    "springs": {
        "road": ["origin", "units", "detrend", "fill_missing", "max_missing_fraction", "despike",
                 "resolution", "profile_width"],
        "road.synthetic": ["recipe", "seed", "size", "resolution", "hurst", "rms", "mpd",
                           "amplitude", "wavelength", "coverage"],
        "springs": ["representation", "law", "polynomial_degree", "law_samples",
                    "modulus_frequency", "polynomial_range", "saturation_fraction"],
        "grid": ["element_size", "elements"],
        "tread": ["poisson_ratio", "thickness"],
    },
    "contact": {
        "contact": ["formulation", "method", "loading", "max_approach", "approach_steps",
                    "unload", "steps_per_approach", "history", "duration", "speed", "amplitude",
                    "frequency", "preload", "tolerance", "max_iterations", "saturation",
                    "history_kernel", "predictor", "history_block"],
        "limits": ["memory", "time"],
    },
    "rolling": {
        "rolling": ["speed", "radius", "crown_radius", "load", "approach", "start", "distance",
                    "lateral_offset", "wheel_mass", "frame_rate", "window"],
        "contact": ["formulation", "tolerance"],
        "grid": ["elements"],
        "road.synthetic": ["recipe", "size", "resolution", "amplitude", "wavelength"],
    },
    "reference": {
        "reference": ["loads", "map_loads", "periodic", "tolerance", "max_iterations",
                      "stiffness"],
        "contact": ["max_approach", "approach_steps"],
        "grid": ["element_size", "elements"],
        "road": ["origin"],
        "tread": ["base", "thickness"],
    },
}  # fmt: skip
_STAGE_VALUES = st.one_of(
    _VALUES,
    st.sampled_from(["flat", "sinusoid", "springs", "table", "polynomial", "time", "static",
                     "history", "harmonic", "ramp", "none", "bonded", "halfspace"]),
    st.sampled_from([1e-4, 2e-4, 5e-3, 0.3, 20.0, 1e3, 1e6, 2.5e-4, 0.012, 64, 100, 8]),
)  # fmt: skip


_FACTORS = [1.0, 0.9, 1.1, 0.5, 2.0, 0.1, 10.0, 1e-3, 1e3, 0.0, -1.0, 1e-6, 1e6, 1e12]


def _field_of(section: str, key: str):
    """The dataclass field of ``[section] key`` (dotted sections for nested tables)."""
    import dataclasses
    import typing

    from tyreroad.pipeline.config import SECTIONS

    parts = section.split(".")
    cls = SECTIONS[parts[0]]
    for part in parts[1:]:
        hint = typing.get_type_hints(cls)[part]
        cls = next(t for t in (hint, *typing.get_args(hint)) if isinstance(t, type))
    return {f.name: f for f in dataclasses.fields(cls)}[key]


@st.composite
def _near(draw, section: str, key: str, current):
    """A value for ``[section] key`` near its current (or default) value: scaled, at and past
    its declared bounds, another of its choices, or anything (:data:`_STAGE_VALUES`)."""
    import dataclasses

    field = _field_of(section, key)
    meta = field.metadata
    value = current
    if value is None and field.default is not dataclasses.MISSING:
        value = field.default
    options = [_STAGE_VALUES]
    if meta.get("choices"):
        choices = list(meta["choices"])
        options.append(st.sampled_from(choices + [c[:-1] for c in choices if c]))
    bounds = [meta[b] for b in ("gt", "ge", "lt", "le") if meta.get(b) is not None]
    if bounds:
        options.append(st.sampled_from([b * f for b in bounds for f in (1.0, 1 - 1e-9, 1 + 1e-9)]))
    if isinstance(value, bool):
        options.append(st.booleans())
    elif isinstance(value, int | float) and not isinstance(value, bool):
        options.append(st.sampled_from(_FACTORS).map(lambda f: type(value)(value * f)))
    elif (
        isinstance(value, tuple | list) and value and all(isinstance(v, int | float) for v in value)
    ):
        options.append(st.sampled_from(_FACTORS).map(lambda f: [type(v)(v * f) for v in value]))
        options.append(st.lists(st.sampled_from(list(value) + [0, -1, 1e6]), max_size=4))
    # mostly the key's own neighbourhood (where bugs live), sometimes anything at all
    if len(options) > 1 and draw(st.integers(min_value=0, max_value=5)) > 0:
        return draw(st.one_of(options[1:]))
    return draw(options[0])


def _stage_argv(stage: str, path: Path, folder: Path, good: dict) -> list[str]:
    out = str(folder / "out.nc")
    if stage == "springs":
        return ["springs", str(path), "-o", out]
    if stage == "contact":
        return ["contact", str(path), "--greens", str(good["greens"]), "--springs",
                str(good["springs"]), "-o", out]  # fmt: skip
    if stage == "rolling":
        return ["roll", str(path), "--greens", str(good["greens"]), "-o", out]
    return ["reference", str(path), "-o", out]


@pytest.mark.parametrize("stage", sorted(_STAGE_KEYS))
@hypothesis.settings(
    max_examples=FUZZ_STAGE_EXAMPLES,
    deadline=None,
    suppress_health_check=list(hypothesis.HealthCheck),
    database=None,
    derandomize=not os.environ.get("TYREROAD_FUZZ_RANDOM"),  # CI: the same configs every run
)
@hypothesis.given(data=st.data())
def test_fuzzed_stage_configs_never_traceback(stage, data, good, tmp_path_factory):
    import io
    import tomllib
    import warnings
    from contextlib import redirect_stderr, redirect_stdout

    import tomli_w

    base = {"rolling": ROLL_BASE, "reference": REFERENCE_BASE}.get(stage, TINY)
    cfg = tomllib.loads(base)
    keys = _STAGE_KEYS[stage]
    for _ in range(data.draw(st.integers(min_value=1, max_value=3), label="changes")):
        section = data.draw(st.sampled_from(sorted(keys)), label="section")
        key = data.draw(st.sampled_from(keys[section]), label="key")
        table = cfg
        for part in section.split("."):
            table = table.setdefault(part, {})
        current = table.get(key)
        table[key] = data.draw(_near(section, key, current), label=f"{section}.{key}")
    folder = tmp_path_factory.mktemp(f"fuzz-{stage}")
    path = folder / "fuzz.toml"
    try:
        path.write_text(tomli_w.dumps(cfg))
    except (TypeError, ValueError):
        return
    err = io.StringIO()
    argv = [*_stage_argv(stage, path, folder, good), "--time-limit", "5", "--memory-limit", "5e8"]
    with (
        redirect_stderr(err),
        redirect_stdout(io.StringIO()),
        warnings.catch_warnings(),
        time_limit(FUZZ_TIMEOUT),
    ):
        warnings.simplefilter("ignore")  # warnings are answers too (e.g. contact at the edge)
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code
        except Hang:
            pytest.fail(f"hang on {cfg}")
        except Exception as exc:
            pytest.fail(f"traceback on {cfg}: {type(exc).__name__}: {exc}")
    text = err.getvalue()
    hypothesis.event(f"exit {rc}")  # --hypothesis-show-statistics: how many computed
    hypothesis.event(text.partition("error: ")[2][:40] or "-")
    assert "Traceback" not in text
    assert rc in (0, 2), (rc, text)
    if rc == 2:
        assert "error:" in text and "fix:" in text or "usage:" in text, text
    # a solver failure keeps what it computed in out.partial.nc and names it in the fix
    kept = ("fuzz.toml", "out.nc", "out.partial.nc" if "out.partial.nc" in text else "out.nc")
    leftovers = [p.name for p in folder.iterdir() if p.name not in kept]
    assert not leftovers, leftovers


# --- SIGKILL at random moments of `tyreroad run` -------------------------------------------------
KILLS = 20
KILL_CONFIGS = {
    "A": TINY.replace("approach_steps = 10", "approach_steps = 10\nmax_approach = 1.5e-4"),
    "B": TINY.replace("approach_steps = 10", "approach_steps = 10\nmax_approach = 2.5e-4"),
}


def _run_command(cfg: Path, out: Path, cache: Path) -> list[str]:
    return [sys.executable, "-m", "tyreroad.pipeline.cli", "run", str(cfg), "--out", str(out),
            "--cache-dir", str(cache), "--no-figures"]  # fmt: skip


def _assert_consistent(out: Path, keys: dict[str, str], killed: bool) -> None:
    """Every dataset in ``out`` is readable and made from the config of ``keys`` (manifest key).

    A SIGKILL between creating a temporary and renaming it leaves that temporary (no process can
    clean up after SIGKILL); the contract (``tyreroad.pipeline.outdir``) is that it is one of
    tyreroad's own temporaries, never read as a result, and deleted by the next run before it
    does any work. So after a kill only such temporaries may be there, after a completed run none.
    """
    import json

    from tyreroad.errors import DatasetError
    from tyreroad.ncio import open_dataset
    from tyreroad.pipeline.outdir import _TEMPORARY

    if not out.exists():
        return
    hidden = [p.name for p in out.iterdir() if p.name.startswith(".")]
    if killed:
        foreign = [name for name in hidden if not _TEMPORARY.fullmatch(name)]
        assert not foreign, f"hidden files that are not tyreroad's temporaries: {foreign}"
    else:
        assert not hidden, f"temporaries left in --out by a completed run: {hidden}"
    manifest = json.loads((out / "manifest.json").read_text()) if any(out.glob("*.nc")) else {}
    for path in out.glob("*.nc"):
        try:
            open_dataset(path)
        except DatasetError as err:  # pragma: no cover - the failure this test exists for
            pytest.fail(f"corrupt dataset left behind: {path}: {err}")
        entry = manifest["files"][path.name]
        assert entry["key"] == keys[entry["stage"]], f"stale {path.name} in --out"


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs POSIX signals")
def test_run_killed_at_random_moments(tmp_path):
    from tyreroad.pipeline.config import load_config
    from tyreroad.pipeline.run import stage_keys

    rng = random.Random(12)
    paths = {name: write(tmp_path / f"{name}.toml", text) for name, text in KILL_CONFIGS.items()}
    keys = {n: {s: v[0] for s, v in stage_keys(load_config(p)).items()} for n, p in paths.items()}
    out, cache = tmp_path / "out", tmp_path / "cache"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}

    def manifest_signature():
        try:
            info = (out / "manifest.json").stat()
        except FileNotFoundError:
            return None
        return info.st_ino, info.st_mtime_ns, info.st_size

    # The config whose run last wrote the manifest owns the folder. A run killed before its
    # preparation (still importing) has changed nothing: the folder is still its predecessor's,
    # complete and consistent. Once it has written the manifest (a new file each time: the
    # atomic rename), every dataset must be its own.
    owner = None
    start = time.monotonic()
    for i in range(KILLS):
        name = "AB"[i % 2]  # alternate configs: a kill must not leave the other's results
        before = manifest_signature()
        proc = subprocess.Popen(
            _run_command(paths[name], out, cache),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
        time.sleep(rng.uniform(0.3, 1.7))  # import, cache lookups, stages, placing files
        proc.kill()
        proc.wait(timeout=30)
        if manifest_signature() != before:
            owner = name
        _assert_consistent(out, keys[owner or name], killed=True)
    elapsed = time.monotonic() - start
    final = subprocess.run(_run_command(paths["A"], out, cache), capture_output=True, timeout=120)
    assert final.returncode == 0, final.stderr
    _assert_consistent(out, keys["A"], killed=False)  # it also removed any left by a kill
    fresh = subprocess.run(
        _run_command(paths["A"], tmp_path / "fresh", tmp_path / "fresh-cache"),
        capture_output=True,
        timeout=120,
    )
    assert fresh.returncode == 0, fresh.stderr
    for name in ("greens.nc", "springs.nc", "contact.nc"):
        with xr.open_dataset(out / name) as a, xr.open_dataset(tmp_path / "fresh" / name) as b:
            for var in a.data_vars:
                np.testing.assert_array_equal(a[var].values, b[var].values, err_msg=var)
    assert elapsed < 60


# --- the answers to single items, checked directly ------------------------------------------------
@pytest.mark.parametrize("nu", [-0.9, -0.3, 0.0, 0.1, 0.15, 0.3, 0.49])
def test_punch_whole_poisson_range(nu):
    """kappa is finite and increasing over the accepted Poisson range up to a/h = 1e12 (the
    springs integrate it to 1e9), and meets the oedometric thin-layer limit
    (pi/2)(1-nu)^2/(1-2nu) a/h there: the edge corrections are O(h/a) = 1e-9 relative."""
    from tyreroad.contact.interface import punch

    lam = np.logspace(-4, 12, 161)
    k = punch.kappa(lam, nu)
    assert np.all(np.isfinite(k))
    assert np.all(np.diff(k) > 0)
    far = np.array([1e9, 1e12])
    # 1e-6: the b/lam + c/lam^2 edge corrections (|b| < 100) at lam >= 1e9, with margin
    np.testing.assert_allclose(punch.kappa(far, nu), punch.thin_layer_limit(far, nu), rtol=1e-6)


def test_bessel_deficit_continuous_at_switch():
    """The asymptotic series and the scaled Bessel functions agree where they meet (z = 1e3) to
    round-off (1e-12 relative: the series' first omitted term is ~1e-15 there)."""
    import scipy.special

    from tyreroad.contact.interface.punch import _BESSEL_ASYMPTOTIC, _bessel_deficit

    z = np.array([_BESSEL_ASYMPTOTIC * (1 + 1e-9), 1e4, 1e6])  # all on the series side
    direct = 1 - 2 * scipy.special.ive(1, z) / (z * scipy.special.ive(0, z))
    np.testing.assert_allclose(_bessel_deficit(z), direct, rtol=1e-12)
    huge = _bessel_deficit(np.array([1e9, 1e15]))  # where ive gives NaN
    assert np.all(np.isfinite(huge)) and np.all(huge < 1)


def test_springs_low_poisson_ratio(tmp_path, capsys):
    """`tyreroad springs` at nu = 0.1 (a scipy error before) gives finite, monotone laws."""
    from tyreroad.integrity import springs_problems

    cfg = config(tmp_path, "[tread]\npoisson_ratio = 0.1")
    rc, err = run_cli(["springs", cfg, "-o", tmp_path / "s.nc"], capsys, timeout=120)
    assert rc == 0, err
    with xr.open_dataset(tmp_path / "s.nc") as ds:
        assert springs_problems(ds.load()) == []


def test_good_datasets_pass_integrity(good):
    from tyreroad.integrity import problems

    for kind in ("greens", "springs", "contact"):
        with xr.open_dataset(good[kind]) as ds:
            assert problems(ds.load(), kind) == [], kind


def test_cache_refuses_swapped_entries(tmp_path):
    """Two valid entries whose .nc and .json pairs are swapped: neither is served."""
    from tyreroad.pipeline.cache import Cache

    cache = Cache(tmp_path)
    ds = {k: xr.Dataset({"v": ("x", [float(i)], {"units": "1", "long_name": "v"})})
          for i, k in enumerate(("a" * 64, "b" * 64))}  # fmt: skip
    for key, data in ds.items():
        data.attrs["tyreroad_kind"] = "greens"
        cache.store("greens", key, data)
    folder = tmp_path / "greens"
    for ext in ("nc", "json"):
        a, b, t = folder / f"{'a' * 64}.{ext}", folder / f"{'b' * 64}.{ext}", folder / "t"
        a.rename(t)
        b.rename(a)
        t.rename(b)
    assert cache.lookup("greens", "a" * 64) is None
    assert cache.lookup("greens", "b" * 64) is None


def test_place_file_twice_leaves_no_temporary(tmp_path):
    """A warm rerun places the same cache file again: no hidden hard-link temporary stays."""
    from tyreroad.pipeline.results import place_file

    source = write(tmp_path / "cache" / "x.nc", "data")
    for _ in range(2):
        place_file(source, tmp_path / "out" / "greens.nc")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["greens.nc"]


@pytest.mark.parametrize(
    "exc", [OSError(28, "No space left on device"), RuntimeError("NetCDF: HDF error")]
)
def test_full_disk_named(tmp_path, monkeypatch, exc):
    """A write failing for a full disk says so (ENOSPC, or HDF5's bare "HDF error" while the
    filesystem reports no space) and leaves no temporary."""
    from tyreroad import ncio
    from tyreroad.errors import InputError

    ds = xr.Dataset({"v": ("x", [1.0], {"units": "1", "long_name": "v"})})

    def fail(self, *args, **kwargs):
        raise exc

    monkeypatch.setattr(xr.Dataset, "to_netcdf", fail)
    real_statvfs = os.statvfs
    calls = {"n": 0}

    class Full:
        f_bavail, f_frsize, f_flag = 0, 4096, 0

    def statvfs(path):  # room when the write starts (the up-front check), none after it failed
        calls["n"] += 1
        return real_statvfs(path) if calls["n"] == 1 else Full()

    monkeypatch.setattr(ncio.os, "statvfs", statvfs)
    with pytest.raises(InputError, match="disk is full"):
        ncio.write_dataset(ds, tmp_path / "g.nc")
    assert list(tmp_path.iterdir()) == []


def test_units_given_for_a_file_that_states_its_own(tmp_path):
    """[road] units / --units for a file with its own unit: a warning says the file wins."""
    from tyreroad.contact.road.readers import read_road

    path = _road_file(tmp_path, n=40)
    with pytest.warns(UserWarning, match="wins"):
        read_road(path, units="mm")


# --- the Python API: the CLI's validation and budget ---------------------------------------------
API_TINY = {
    "grid": {"elements": [4, 4]},
    "greens": {"samples": 32, "sampling_frequency": 25600.0},
    "road": {"origin": [0.004, 0.004]},
    "contact": {"approach_steps": 10},
}


@pytest.mark.parametrize(
    "function, extra, match",
    [
        ("compute_greens", {"greens": {"wavenumber_max": 1e9}}, "greens stage would"),
        ("compute_springs", {"springs": {"law_samples": 10**9}}, "springs stage would"),
        ("compute_contact", {"contact": {"approach_steps": 10**9}}, "contact stage would"),
        ("compute_reference", {"grid": {"elements": [200, 200]}}, "reference stage would"),
    ],
)
def test_api_refuses_past_the_budget(function, extra, match):
    """Each compute_* refuses before any work, with the estimate, as the CLI does."""
    import tyreroad
    from tyreroad.errors import ConfigError

    with time_limit(CASE_TIMEOUT), pytest.raises(ConfigError, match=match) as info:
        getattr(tyreroad, function)(_merge(API_TINY, extra))
    assert "--memory-limit" in info.value.fix or "--time-limit" in info.value.fix


def test_api_limits_keyword_raises_and_lowers_the_budget():
    """``limits=`` replaces [limits] for one call: a tiny budget refuses the tiny case, a
    generous one lets through what [limits] refuses."""
    import tyreroad
    from tyreroad.errors import ConfigError

    with pytest.raises(ConfigError, match="more than the budget of 1 MB"):
        tyreroad.compute_greens(API_TINY, limits={"memory": 1e6})
    with pytest.raises(ConfigError, match="limits="):
        tyreroad.compute_greens(API_TINY, limits={"ram": 1e9})
    # [limits] time = 1e-3 s refuses; limits= raises it for this call
    strict = _merge(API_TINY, {"limits": {"time": 1e-3}})
    with pytest.raises(ConfigError, match="would take"):
        tyreroad.compute_greens(strict)
    ds = tyreroad.compute_greens(strict, limits={"time": 600.0})
    assert ds.sizes["time"] == 32


def test_api_validates_a_config_built_in_code():
    """A Config assembled in code gets the cross-section checks a file gets (approach deeper
    than the tread was accepted by the API before)."""
    import dataclasses

    import tyreroad
    from tyreroad.errors import ConfigError

    cfg = tyreroad.load_config(API_TINY)
    deep = dataclasses.replace(
        cfg,
        tread=cfg.tread.replace(thickness=2e-3),
        contact=cfg.contact.replace(max_approach=5e-3),
    )
    with pytest.raises(ConfigError, match="max_approach"):
        tyreroad.load_config(deep)
    with pytest.raises(ConfigError, match="max_approach"):
        tyreroad.compute_contact(deep)


# --- cache keys: file contents, not where the files lie ------------------------------------------
def test_keys_do_not_hold_paths_and_a_moved_checkout_still_hits(tmp_path, capsys):
    """A config naming a road file, a modulus table and a loading history by relative path:
    its keys hold none of the absolute paths (they held them before: moving the folder
    recomputed everything); the folder moved elsewhere gives the same keys and a warm run;
    a changed file content gives a new key."""
    import shutil

    from tyreroad.pipeline.config import load_config
    from tyreroad.pipeline.stages import stage_keys

    first = tmp_path / "first"
    first.mkdir()
    _road_file(first, n=60)
    table = "frequency,storage,loss\n0,2.5e7,1e5\n1e3,2.6e7,2e6\n1e6,7e7,1e6\n"
    write(first / "modulus.csv", table)
    write(first / "history.txt", "0 0\n1e-3 1e-4\n2e-3 0\n")
    extra = (
        '[road]\nfile = "road.nc"\norigin = [0.001, 0.001]\n'
        '[tread.modulus]\nmodel = "table"\ntable_file = "modulus.csv"\n'
        '[contact]\nloading = "history"\nhistory = "file"\nhistory_file = "history.txt"\n'
    )
    cfg_path = config(first, extra, name="run.toml")
    keys = stage_keys(load_config(cfg_path))
    for _, (_, toml, _) in keys.items():
        assert str(first) not in toml, toml
    moved = tmp_path / "elsewhere" / "moved"
    shutil.copytree(first, moved)
    moved_keys = stage_keys(load_config(moved / "run.toml"))
    assert {s: k[0] for s, k in moved_keys.items()} == {s: k[0] for s, k in keys.items()}
    (moved / "history.txt").write_text("0 0\n1e-3 2e-4\n2e-3 0\n")
    changed = stage_keys(load_config(moved / "run.toml"))
    assert changed["contact"][0] != keys["contact"][0]
    assert changed["greens"][0] == keys["greens"][0]  # the history is contact's input only


def test_moved_run_folder_is_served_from_the_cache(tmp_path, capsys):
    """`tyreroad run` of a config with a road file, then the config and road moved: every stage
    cached."""
    import shutil

    first = tmp_path / "a"
    first.mkdir()
    _road_file(first, n=60)
    cfg = config(first, '[road]\nfile = "road.nc"\norigin = [0.001, 0.001]\n', name="run.toml")
    cache = tmp_path / "cache"
    argv = ["run", cfg, "--out", first / "out", "--cache-dir", cache, "--no-figures"]
    assert run_cli(argv, capsys, timeout=300)[0] == 0
    moved = tmp_path / "b" / "moved"
    shutil.copytree(first, moved)
    capsys.readouterr()
    argv = ["run", moved / "run.toml", "--out", moved / "out2", "--cache-dir", cache]
    with time_limit(300):
        assert main([str(a) for a in [*argv, "--no-figures"]]) == 0
    out = capsys.readouterr().out
    assert "computed" not in out and out.count("cached") == 3, out


# --- a sweep's folder: a manifest, stale files removed --------------------------------------------
def _manifest(out: Path) -> dict:
    import json

    return json.loads((out / "manifest.json").read_text())["files"]


def _sweep_argv(cfg: Path, tmp: Path) -> list:
    return ["run", cfg, "--out", tmp / "out", "--cache-dir", tmp / "cache", "--no-figures",
            "--workers", "0"]  # fmt: skip


def test_sweep_folder_has_a_manifest_and_drops_stale_cases(tmp_path, capsys, monkeypatch):
    """A sweep's folder names every dataset with its key; a changed sweep removes the cases and
    the sweep.nc of the old one before any work, so a rerun killed early leaves only the current
    config's files (before: no manifest, the old case B stayed beside the new sweep)."""
    from tyreroad.pipeline import sweep
    from tyreroad.pipeline.config import load_config
    from tyreroad.pipeline.stages import stage_keys

    first = config(tmp_path, '[sweep]\nparameters = { "contact.max_approach" = [1e-4, 2e-4] }\n'
                   'names = ["A", "B"]')  # fmt: skip
    assert run_cli(_sweep_argv(first, tmp_path), capsys, timeout=300)[0] == 0
    out = tmp_path / "out"
    files = _manifest(out)
    assert set(files) == {"sweep.nc"} | {
        f"cases/{c}/{s}.nc" for c in "AB" for s in ("greens", "springs", "contact")
    }
    cases = {c.name: c for c in sweep.expand_sweep(load_config(first))}
    for name, entry in files.items():
        if name != "sweep.nc":
            case = name.split("/")[1]
            assert entry["key"] == stage_keys(cases[case].config)[entry["stage"]][0], name

    # the sweep changes (B's value replaced by C's); the rerun is interrupted after preparing
    second = config(tmp_path, '[sweep]\nparameters = { "contact.max_approach" = [1e-4, 3e-4] }\n'
                    'names = ["A", "C"]', name="case2.toml")  # fmt: skip

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep, "run_cases", interrupted)
    rc, err = run_cli(_sweep_argv(second, tmp_path), capsys)
    assert rc == 130, err
    assert not (out / "cases" / "B").exists()
    assert not (out / "sweep.nc").exists()  # made from the A, B sweep
    assert set(_manifest(out)) == {f"cases/A/{s}.nc" for s in ("greens", "springs", "contact")}
    monkeypatch.undo()
    assert run_cli(_sweep_argv(second, tmp_path), capsys, timeout=300)[0] == 0
    assert set(_manifest(out)) == {"sweep.nc"} | {
        f"cases/{c}/{s}.nc" for c in "AC" for s in ("greens", "springs", "contact")
    }
    hidden = [p for p in out.rglob(".*") if p.is_file()]
    assert not hidden, hidden


def test_run_into_a_sweep_folder_removes_the_sweep(tmp_path, capsys):
    """`run` without [sweep] into a former sweep folder: sweep.nc and cases/ go (tyreroad wrote
    them, the manifest says so); a file the user put there stays."""
    swept = config(tmp_path, '[sweep]\nparameters = { "contact.max_approach" = [1e-4] }')
    assert run_cli(_sweep_argv(swept, tmp_path), capsys, timeout=300)[0] == 0
    out = tmp_path / "out"
    write(out / "notes.txt", "mine\n")
    plain = config(tmp_path, name="plain.toml")
    argv = ["run", plain, "--out", out, "--cache-dir", tmp_path / "cache", "--no-figures"]
    assert run_cli(argv, capsys, timeout=300)[0] == 0
    assert sorted(_manifest(out)) == ["contact.nc", "greens.nc", "springs.nc"]
    assert not (out / "sweep.nc").exists() and not (out / "cases").exists()
    assert (out / "notes.txt").read_text() == "mine\n"


# --- the rolling and reference estimates against the runs they were calibrated on ---------------
# Measured on the 2 shared cores (tyreroad/limits.py states how): (strip ny, nx, greens n, Ng,
# load [N], crown radius [m], window given or None, formulation) -> seconds per step, peak
# bytes (None: not taken).
ROLL_MEASURED = [
    ((10, 70, 10, 64, 20.0, 0.1, None, "rigid"), 17.3e-3, 15.3e6),
    ((10, 70, 20, 64, 20.0, 0.1, None, "rigid"), 22.4e-3, 18.9e6),
    ((10, 70, 10, 256, 20.0, 0.1, None, "rigid"), 47.8e-3, 43.4e6),
    ((20, 120, 10, 64, 50.0, 0.1, None, "rigid"), 50.3e-3, None),  # model 50 against 55 MB
    # bench rolling.footprint_window and rolling.rigid_footprint (one engine thread, load
    # 3.4-4.1, three runs each, the slowest kept): the springs footprint loop, whole runs of 456
    # steps (rest state included) 6.90-7.25 s, tracemalloc peak 309 MiB; the rigid footprint
    # loop, runs of 356 steps 5.63-6.32 s (peak not taken)
    ((80, 300, 20, 256, 3500.0, math.inf, 120, "springs"), 15.9e-3, 324e6),
    ((80, 300, 20, 256, 3500.0, math.inf, 120, "rigid"), 17.8e-3, None),
]


@pytest.mark.parametrize("row", ROLL_MEASURED, ids=lambda r: str(r[0][:4]))
def test_rolling_estimate_covers_the_measured_runs(row):
    """The estimate is at or above each measured run, and within 3x of it (what it is for:
    refusing requests off by orders of magnitude, not predicting run times)."""
    from tyreroad.contact.config import RollingConfig
    from tyreroad.limits import rolling_estimate

    (ny, nx, gn, ng, load, crown, window, formulation), seconds, peak = row
    distance = 0.03 if window is None else 10 * 20 / 51200
    speed = 10.0 if window is None else 20.0
    cfg = RollingConfig(speed=speed, radius=0.3, crown_radius=crown, load=load, start=0.02,
                        distance=distance, frame_rate=10000.0 if window is None else 0.0,
                        window=window)  # fmt: skip
    est = rolling_estimate(cfg, (ny, nx), (ng, 2 * gn - 1, 2 * gn - 1), 51200.0, 1e-3, 25e6, 0.48,
                           formulation)  # fmt: skip
    steps = round(distance / speed * 51200)
    per_step = est.seconds / steps
    assert seconds <= per_step <= 3 * seconds, per_step
    if peak is not None:
        assert peak <= est.memory <= 2 * peak, est.memory


@pytest.mark.parametrize(
    "elements, steps, maps, stiffness, seconds",
    [(4, 5, 1, True, 0.97), (8, 5, 1, True, 4.7), (8, 10, 3, True, 7.4), (16, 5, 1, True, 17.0)],
)
def test_reference_estimate_covers_the_measured_runs(elements, steps, maps, stiffness, seconds):
    """The reference estimate on the bundled road's 38 um pixels is at or above each measured
    run and within 4x (the 11 k-pixel run is dominated by the planning the model counts)."""
    from tyreroad.contact.config import ContactConfig
    from tyreroad.contact.reference.config import ReferenceConfig
    from tyreroad.limits import reference_estimate
    from tyreroad.tread_model.config import GridConfig

    est = reference_estimate(
        ReferenceConfig(map_loads=(30.0, 60.0, 120.0)[:maps], stiffness=stiffness),
        ContactConfig(approach_steps=steps, max_approach=2e-4),
        GridConfig(elements=(elements, elements)),
        3.8e-5,
    )
    assert seconds <= est.seconds <= 4 * seconds, est.seconds

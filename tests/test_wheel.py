"""The built wheel, installed alone in a fresh venv outside the checkout, runs ``tyreroad demo``.

What can be wrong with an installed (non-editable) tyreroad and is invisible from a checkout:
a subpackage or the bundled road missing from the wheel, top-level names other than ``tyreroad``
in site-packages, code that finds its data through ``__file__`` of the checkout, a runtime
import of a test-only package. The test

1. copies the project's folders to a temporary directory (the build writes ``build/`` and an
   egg-info next to the sources; the shared checkout stays clean) and builds the wheel with
   ``pip wheel --no-deps`` (pip fetches the build backend, setuptools and wheel, into an isolated
   build environment, as any user's build does);
2. checks the wheel: every source module and the bundled road are in it, under ``tyreroad/``,
   and nothing else is at its top level but ``tyreroad`` and its dist-info;
3. creates a venv in a temporary directory, installs the wheel there (its dependencies come from
   the package index through pip, ~1 min on a cold pip cache);
4. from a folder outside the checkout, with an empty ``TYREROAD_CACHE``, runs
   ``tyreroad demo --out X`` and compares the numbers of ``report.md`` with the checkout's demo
   (pinned below; the demo must keep them to the printed digits).

About 2 min (build 5 s, install 60 s, demo 40 s on 2 cores): the one test here over the ~30 s
of a slow test, because nothing shorter checks an install.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SOURCES = ("pyproject.toml", "README.md", "tyreroad", "tread_model", "contact", "pipeline", "data")
FOLDER_OF = {  # installed subpackage -> folder of the repository (pyproject package-dir)
    "tyreroad": "tyreroad",
    "tyreroad/tread_model": "tread_model",
    "tyreroad/contact": "contact",
    "tyreroad/pipeline": "pipeline",
    "tyreroad/data": "data",
}

# The numbers of the checkout's report.md (tyreroad demo on the bundled road, default config),
# in order: the flat stiffness, the A-D table, the largest stiffness, springs vs rigid at A, the
# Fig. 9 table, the spread. The demo must keep them to the printed digits.
EXPECTED_REPORT_NUMBERS = [
    "2.77",
    "A", "895", "1.431", "0.52",
    "B", "840", "1.330", "0.48",
    "C", "884", "1.374", "0.50",
    "D", "697", "0.854", "0.31",
    "2.206", "0.80",
    "1.431", "1.652", "0.87",
    "10x10", "1.378",
    "12x12", "1.372",
    "14x14", "1.388",
    "16x16", "1.364",
    "18x18", "1.363",
    "20x20", "1.368",
    "1.8",
]  # fmt: skip
RESULT_PATTERNS = (
    r"\*\*([\d.]+)[^*]*\*\*",  # bold values
    r"Largest stiffness.*?: ([\d.]+) MN/m = ([\d.]+) of",
    r"springs ([\d.]+) MN/m, rigid ([\d.]+) MN/m \(ratio ([\d.]+)\)",
)


def report_numbers(text: str) -> list[str]:
    """The results printed in report.md: the row label and the computed columns of each table
    row (origin and element size are inputs), the bold values and the stiffness sentences; not
    the wall time, which varies."""
    out: list[str] = []
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) == 5 and re.fullmatch(r"[A-D]", cells[0]):
            out += [cells[0], *cells[2:]]
        elif line.startswith("|") and len(cells) == 3 and re.fullmatch(r"\d+x\d+", cells[0]):
            out += [cells[0], cells[2]]
        else:
            for pattern in RESULT_PATTERNS:
                for match in re.finditer(pattern, line):
                    out += match.groups()
    return out


def clean_env(cache: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["TYREROAD_CACHE"] = str(cache)
    env["MPLBACKEND"] = "Agg"
    return env


def test_report_numbers_parser():
    """The parser reads table rows and bold values and skips headings and the wall time."""
    text = (
        "## Positions: stiffness at 120 N\n| A | (4, 4) | 394 | 0.905 | 0.33 |\n|---|---|\n"
        "| 10x10 | 2 | 0.840 |\nSpread: **6.2 %**.\nWall time of this demo run: 36.6 s.\n"
    )
    assert report_numbers(text) == ["A", "394", "0.905", "0.33", "10x10", "0.840", "6.2"]


@pytest.mark.slow
def test_wheel_installs_alone_and_runs_the_demo(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(path, src / name)
    dist = tmp_path / "dist"
    build = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps"]
    subprocess.run([*build, "-w", str(dist), str(src)], check=True, cwd=tmp_path)
    (wheel,) = dist.glob("tyreroad-*.whl")

    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names}
    assert top == {"tyreroad", wheel.name.split("-py")[0] + ".dist-info"}, top
    assert "tyreroad/data/roads/dense_asphalt_0_8.nc" in names
    assert "tyreroad/data/roads/dense_asphalt_0_8.toml" in names
    for installed, folder in FOLDER_OF.items():
        for module in (REPO / folder).rglob("*.py"):
            rel = module.relative_to(REPO / folder).as_posix()
            if "__pycache__" not in rel and f"{installed}/{rel}" not in names:
                pytest.fail(f"{folder}/{rel} is not in the wheel as {installed}/{rel}")

    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    install = [str(python), "-m", "pip", "install", "-q", str(wheel)]
    subprocess.run(install, check=True, cwd=tmp_path, env=clean_env(tmp_path / "unused"))
    (site,) = (env_dir / "lib").glob("python3*/site-packages")
    for stray in ("contact", "pipeline", "tread_model", "data"):
        assert not (site / stray).exists(), f"{stray}/ landed in site-packages"
    (dist_info,) = site.glob("tyreroad-*.dist-info")
    record = (dist_info / "RECORD").read_text().splitlines()
    owned = {line.split(",")[0].split("/")[0] for line in record}
    assert owned <= {"tyreroad", dist_info.name, ".."}, owned  # '..' is bin/tyreroad

    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    cache = tmp_path / "cache"
    cache.mkdir()
    env = clean_env(cache)
    probe = (
        "import tyreroad.contact.punch as p, tyreroad.contact.road.windows as w; "
        "print(p.__file__); print(w.bundled_road_path()); print(p.kappa(0.0, 0.48))"
    )
    lines = subprocess.run(
        [str(python), "-c", probe], check=True, cwd=run_dir, env=env, capture_output=True, text=True
    ).stdout.splitlines()
    assert Path(lines[0]).is_relative_to(site) and Path(lines[1]).is_relative_to(site)
    assert float(lines[2]) == 1.0  # kappa -> 1 as a/h -> 0 (the half-space punch)

    # --no-validation: the validation study against the full-resolution reference takes
    # minutes (four 527 x 527 references) and has its own tests (tests/test_reference.py); the
    # pinned numbers below are the paper's part of the report; --no-rolling: the rolling case
    # (~20 s) has its own test (tests/test_pipeline_demo.py)
    demo = subprocess.run(
        [
            str(env_dir / "bin" / "tyreroad"),
            "demo",
            "--no-validation",
            "--no-rolling",
            "--out",
            str(run_dir / "demo"),
        ],
        cwd=run_dir,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert demo.returncode == 0, demo.stderr[-3000:]
    report = (run_dir / "demo" / "report.md").read_text()
    assert report_numbers(report) == EXPECTED_REPORT_NUMBERS, report
    assert not list(REPO.glob("build")), "the build must not write into the checkout"

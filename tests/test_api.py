"""The Python API (tyreroad.api): its documented examples run, it is light to import, and it
computes what the stages compute.

The README's "Python API" section and the docstrings of ``tyreroad`` and ``tyreroad.api`` are run
as doctests, so an example that no longer matches the code fails here.
"""

from __future__ import annotations

import doctest
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import tyreroad
import tyreroad.api

README = Path(__file__).resolve().parents[1] / "README.md"
FLAGS = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS

# A 4 x 4 window with 64-sample Green's functions: each stage well under a second.
SMALL = {"grid": {"elements": [4, 4]}, "greens": {"samples": 64}}


def _run(test: doctest.DocTest) -> None:
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.attempted > 0, f"{test.name}: no examples found"
    assert result.failed == 0, f"{test.name}: {result.failed} of {result.attempted} examples failed"


def readme_section(title: str) -> str:
    """The text of one ``## title`` section of the README."""
    text = README.read_text()
    marker = f"\n## {title}\n"
    assert marker in text, f"README has no '## {title}' section"
    return text.split(marker, 1)[1].split("\n## ", 1)[0]


def test_readme_python_api_examples_run():
    section = readme_section("Python API")
    test = doctest.DocTestParser().get_doctest(section, {}, "README: Python API", str(README), 0)
    _run(test)


@pytest.mark.parametrize("module", [tyreroad, tyreroad.api], ids=lambda m: m.__name__)
def test_docstring_examples_run(module):
    tests = doctest.DocTestFinder().find(module)
    assert tests, f"{module.__name__} has no doctests"
    for test in tests:
        if test.examples:
            _run(test)


def test_import_tyreroad_stays_light():
    # The API is exported through PEP 562 __getattr__: importing the package must not load
    # xarray, numpy or any stage, and the first attribute access must.
    code = (
        "import sys, tyreroad\n"
        "heavy = [m for m in ('xarray', 'numpy', 'tyreroad.api', 'tyreroad.tread_model')"
        " if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "tyreroad.compute_greens\n"
        "assert 'tyreroad.api' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_every_exported_name_is_documented_and_listed():
    for name in tyreroad._API:
        func = getattr(tyreroad, name)
        assert func is getattr(tyreroad.api, name)
        assert "Parameters\n    ----------" in (func.__doc__ or ""), name
    assert set(tyreroad._API) <= set(dir(tyreroad))
    with pytest.raises(AttributeError):
        tyreroad.no_such_function  # noqa: B018


def test_load_config_accepts_path_dict_and_config(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text("[grid]\nelements = [4, 4]\n[greens]\nsamples = 64\n")
    from_file = tyreroad.load_config(path)
    from_dict = tyreroad.load_config(SMALL)
    assert from_file.grid == from_dict.grid and from_file.greens == from_dict.greens
    assert tyreroad.load_config(from_file) is from_file
    assert from_file.base_dir == tmp_path.resolve()


def test_springs_take_the_tread_from_greens():
    # Springs made against a greens.nc must describe that tread, whatever [tread] says: the
    # Poisson ratio changes kappa and E*, so the laws differ measurably between 0.45 and 0.48.
    greens_cfg = tyreroad.load_config({**SMALL, "tread": {"poisson_ratio": 0.45}})
    greens = tyreroad.compute_greens(greens_cfg)
    road = tyreroad.load_road()
    via_greens = tyreroad.compute_springs(SMALL, greens, road=road)
    direct = tyreroad.compute_springs(greens_cfg, road=road)
    default = tyreroad.compute_springs(SMALL, road=road)
    xr.testing.assert_equal(via_greens["law_force"], direct["law_force"])
    assert not np.allclose(via_greens["law_force"], default["law_force"], rtol=1e-3)

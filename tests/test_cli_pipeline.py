"""The pipeline's subcommands through ``pipeline.cli.main`` on real files in a temporary folder:
run / rerun / road change / damaged entry, inspect, plot, bench, and the bad-input messages."""

from __future__ import annotations

import sys
import types

import pytest
import test_pipeline_fakes as fakes
import xarray as xr

from tyreroad.bench import BenchCase
from tyreroad.pipeline import bench, stages, sweep
from tyreroad.pipeline.cli import main
from tyreroad.pipeline.inspect import describe

TINY = fakes.TINY_CONFIG


@pytest.fixture
def work(tmp_path, monkeypatch):
    monkeypatch.setattr(stages, "REGISTRY", fakes.FAKE_STAGES)  # the CLI's default stages
    monkeypatch.chdir(tmp_path)
    (tmp_path / "road.txt").write_text("0 1\n1 0\n")
    (tmp_path / "run.toml").write_text(TINY)
    fakes.CALLS.clear()
    return tmp_path


def _run(capsys, *extra):
    code = main(["run", "run.toml", "--out", "out", "--cache-dir", "cache", "--no-figures", *extra])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _lines(out, word):
    return [line.split()[0] for line in out.splitlines() if f" {word} " in f" {line} "]


def test_run_rerun_road_change_damage(work, capsys):
    code, out, _ = _run(capsys)
    assert code == 0 and _lines(out, "computed") == ["greens", "springs", "contact"]
    code, out, _ = _run(capsys)
    assert code == 0 and _lines(out, "cached") == ["greens", "springs", "contact"]
    assert dict(fakes.CALLS) == {"greens": 1, "springs": 1, "contact": 1}
    (work / "road.txt").write_text("0 1\n1 3\n")
    code, out, _ = _run(capsys)
    assert _lines(out, "cached") == ["greens"]
    assert _lines(out, "computed") == ["springs", "contact"]
    for entry in (work / "cache" / "springs").glob("*.nc"):
        entry.write_bytes(entry.read_bytes()[:-64])  # truncate every springs entry
    code, out, _ = _run(capsys)
    assert code == 0 and "damaged" in out and _lines(out, "computed") == ["springs"]


def test_config_typo_is_a_two_line_error(work, capsys):
    (work / "run.toml").write_text("[grid]\nelement_sise = 0.001\n")
    code, _, err = _run(capsys)
    assert code == 2
    assert "unknown key 'element_sise' in [grid]" in err and "did you mean 'element_size'" in err
    assert "Traceback" not in err


def test_unreachable_scheduler_via_cli(work, capsys, monkeypatch):
    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT", 1.0)
    (work / "run.toml").write_text(TINY + '[sweep]\nparameters = {"road.origin" = [[0, 0]]}\n')
    code, _, err = _run(capsys, "--scheduler", "tcp://127.0.0.1:9")
    assert code == 2 and "could not reach the dask scheduler" in err and "fix:" in err


def test_inspect_each_kind(work, capsys):
    _run(capsys)
    for kind, expect in (
        ("greens", "self-term static compliance"),
        ("springs", "saturation compression"),
        ("contact", "max total force"),
    ):
        assert main(["inspect", f"out/{kind}.nc"]) == 0
        out = capsys.readouterr().out
        assert f"kind     {kind}" in out and expect in out and "config" in out
    text = describe(work / "out" / "greens.nc")
    assert "static sum check" in text and "half-space (Love)" in text
    assert "inputs   road:" in describe(work / "out" / "springs.nc")


def test_inspect_foreign_and_damaged_files(work, capsys):
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(work / "foreign.nc")
    assert main(["inspect", "foreign.nc"]) == 2
    assert "not a tyreroad dataset" in capsys.readouterr().err
    (work / "broken.nc").write_bytes(b"CDF\x01 truncated")
    assert main(["inspect", "broken.nc"]) == 2
    assert "not a readable netCDF file" in capsys.readouterr().err
    assert main(["inspect", "missing.nc"]) == 2
    assert "no such file" in capsys.readouterr().err


def test_plot_command(work, capsys):
    _run(capsys)
    assert main(["plot", "out/springs.nc", "--out", "figs"]) == 0
    assert (work / "figs" / "stiffness_functions.png").exists()
    assert (work / "figs" / "road_window.pdf").exists()


def test_run_with_figures(work, capsys):
    code = main(["run", "run.toml", "--out", "out", "--cache-dir", "cache"])
    assert code == 0
    assert (work / "out" / "figures" / "contact_stiffness_force.png").exists()
    main(["run", "run.toml", "--out", "out", "--cache-dir", "cache"])
    assert "figures  up to date" in capsys.readouterr().out


def test_bench_collects_runs_and_writes_json(work, capsys, monkeypatch):
    module = types.ModuleType("fake_bench_stage")
    module.CASES = [
        BenchCase(
            "fast_case",
            "a quick one",
            lambda: {"seconds": 0.01, "floor_seconds": 0.002, "steps_per_second": 1e4},
            0.1,
        ),
        BenchCase("slow_case", "footprint", lambda: {"seconds": 9.0}, 5.0, slow=True),
        BenchCase("broken_case", "raises", lambda: 1 / 0, 1.0),
    ]
    monkeypatch.setitem(sys.modules, "fake_bench_stage", module)
    monkeypatch.setattr(bench, "MODULES", ("fake_bench_stage", "no_such_stage.bench"))
    code = main(["bench", "--quick", "--json", "b.json"])
    captured = capsys.readouterr()
    assert code == 1  # a broken case is a failure, reported with the others' numbers
    assert "no_such_stage.bench: not available yet" in captured.err
    assert "fast_case" in captured.out and "steps_per_second=1e+04" in captured.out
    assert "slow (--quick)" in captured.out and "ERROR ZeroDivisionError" in captured.out
    import json

    report = json.loads((work / "b.json").read_text())
    assert report["machine"]["cores"] >= 1 and report["machine"]["python"]
    assert [c["name"] for c in report["cases"]] == ["fast_case", "slow_case", "broken_case"]
    assert main(["bench", "--only", "nothing-like-this"]) == 2
    assert main(["bench", "--only", "fast", "--json", "c.json"]) == 0


def test_compact_toml_keeps_the_meaning():
    import tomllib

    from tyreroad.pipeline.config import Config
    from tyreroad.pipeline.inspect import compact_toml

    text = Config().section_toml("tread", "grid", "road", "contact")
    short = compact_toml(text)
    assert tomllib.loads(short) == tomllib.loads(text)
    assert "elements = [20, 20]" in short and len(short.splitlines()) < len(text.splitlines())

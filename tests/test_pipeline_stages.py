"""The stage registry: a stage added as one entry runs through ``run``, the cache and the CLI.

The toy stage below is registered the way rolling contact will be (upstream greens, optional
springs, its own config sections, a subcommand, notes, figures, a partial result on failure) and
is then driven only through the generic code: nothing in run.py, cli.py or the cache names it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import test_pipeline_fakes as fakes
import xarray as xr

from tyreroad.errors import SolverError
from tyreroad.ncio import open_dataset
from tyreroad.pipeline import stages
from tyreroad.pipeline.cache import stage_key
from tyreroad.pipeline.cli import main
from tyreroad.pipeline.config import Config, load_config
from tyreroad.pipeline.run import run_pipeline
from tyreroad.pipeline.stages import Command, Option, Registry, Stage, stage_keys

TOY_CALLS: list[dict] = []


def toy_compute(greens, springs, config: Config, progress=None) -> xr.Dataset:
    """Self compliance of the greens times a factor; the springs' element count if given."""
    TOY_CALLS.append({"springs": springs is not None, "config": config})
    if config.contact.approach_steps == 13:  # the test's way to make the stage fail midway
        partial = _toy_dataset(-1.0, 0, "partial")
        raise SolverError("toy failed midway", "this case is made to fail", partial=partial)
    compliance = float(greens["g_static"].values.max())
    elements = springs.sizes["x"] * springs.sizes["y"] if springs is not None else 0
    return _toy_dataset(compliance * config.contact.max_approach, elements, "complete")


def _toy_dataset(value: float, elements: int, state: str) -> xr.Dataset:
    ds = xr.Dataset(
        {
            "toy_value": ((), value, {"units": "m2 N-1", "long_name": "compliance x approach"}),
            "toy_elements": ((), elements, {"units": "1", "long_name": "elements of springs"}),
        }
    )
    ds.attrs = {"tyreroad_kind": "toy", "state": state}
    return ds


def toy_notes(ds: xr.Dataset) -> list[str]:
    return ["toy without springs"] if int(ds["toy_elements"]) == 0 else []


def toy_figures(ds: xr.Dataset, out_dir: Path, config: Config | None = None) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "toy.txt"
    path.write_text(f"{float(ds['toy_value'])}\n")
    return [path, path]  # stands for the PNG and PDF pair of a real figure


def toy_label(args, config: Config) -> Config:
    # an option of the subcommand that changes the config, as ``springs --greens`` does
    if getattr(args, "scale", None) is None:
        return config
    approach = config.contact.max_approach * args.scale
    return dataclasses.replace(config, contact=config.contact.replace(max_approach=approach))


TOY = Stage(
    name="toy",
    sections=("contact",),
    compute=toy_compute,
    read=stages.generic_reader("toy"),
    upstream=("greens", "springs"),
    optional_upstream=("springs",),
    notes=toy_notes,
    figures=toy_figures,
    command=Command(
        "toy",
        "a toy stage -> toy.nc",
        options=(Option(("--scale",), {"type": float}),),
        prepare=toy_label,
    ),
)


@pytest.fixture
def work(tmp_path, monkeypatch):
    (tmp_path / "road.txt").write_text("0 1\n1 0\n")
    (tmp_path / "run.toml").write_text(fakes.TINY_CONFIG)
    monkeypatch.chdir(tmp_path)
    registry = fakes.FAKE_STAGES
    for name in ("greens", "springs", "contact"):  # their figures take seconds, not needed here
        registry = registry.replace(name, figures=None)
    registry = registry.with_stage(TOY)
    monkeypatch.setattr(stages, "REGISTRY", registry)  # what run and the CLI read by default
    fakes.CALLS.clear()
    TOY_CALLS.clear()
    return tmp_path


def test_run_executes_a_registered_stage_after_its_upstream_and_caches_it(work, capsys):
    config = load_config(work / "run.toml")
    first = run_pipeline(config, work / "out", work / "cache", figures=True)
    assert list(first["stages"]) == ["greens", "springs", "contact", "toy"]
    assert first["stages"]["toy"]["status"] == "computed"
    assert TOY_CALLS[-1]["springs"] is True  # run passes every upstream dataset
    toy = open_dataset(work / "out" / "toy.nc", "toy")
    greens = open_dataset(work / "out" / "greens.nc", "greens")
    expected = float(greens["g_static"].max()) * config.contact.max_approach
    assert float(toy["toy_value"]) == pytest.approx(expected, rel=1e-12)  # float64 round trip
    assert int(toy["toy_elements"]) == 16  # the 4 x 4 elements of TINY_CONFIG
    assert (work / "out" / "figures" / "toy.txt").exists()
    assert "toy" in (work / "out" / "run.json").read_text()

    again = run_pipeline(config, work / "out", work / "cache", figures=True)
    assert {s: v["status"] for s, v in again["stages"].items()} == dict.fromkeys(
        ("greens", "springs", "contact", "toy"), "cached"
    )
    assert len(TOY_CALLS) == 1

    # its key follows its own section: a new [contact] value recomputes contact and toy only
    changed = dataclasses.replace(config, contact=config.contact.replace(max_approach=3e-4))
    third = run_pipeline(changed, work / "out", work / "cache", figures=False)
    status = {s: v["status"] for s, v in third["stages"].items()}
    assert status == {
        "greens": "cached",
        "springs": "cached",
        "contact": "computed",
        "toy": "computed",
    }


def test_the_toy_key_is_its_sections_files_and_upstream_keys(work):
    config = load_config(work / "run.toml")
    keys = stage_keys(config)
    inputs = {"greens_key": keys["greens"][0], "springs_key": keys["springs"][0]}
    assert keys["toy"][0] == stage_key("toy", config.section_toml("contact"), inputs)


def test_cli_subcommand_of_a_registered_stage(work, capsys):
    assert main(["green", "run.toml", "-o", "g.nc"]) == 0
    assert main(["springs", "run.toml", "-o", "s.nc"]) == 0
    capsys.readouterr()
    # springs is optional for the toy, as --springs will be for `tyreroad roll`
    assert main(["toy", "run.toml", "--greens", "g.nc", "-o", "t.nc", "--scale", "2"]) == 0
    out, err = capsys.readouterr()
    assert "wrote t.nc" in out
    assert "tyreroad toy: warning: toy without springs" in err  # the stage's notes
    greens = open_dataset("g.nc", "greens")
    default = load_config("run.toml").contact.max_approach
    value = float(open_dataset("t.nc", "toy")["toy_value"])
    assert value == pytest.approx(float(greens["g_static"].max()) * 2 * default, rel=1e-12)
    assert TOY_CALLS[-1]["springs"] is False

    assert main(["toy", "run.toml", "--greens", "g.nc", "--springs", "s.nc", "-o", "t2.nc"]) == 0
    assert int(open_dataset("t2.nc", "toy")["toy_elements"]) == 16
    assert "warning" not in capsys.readouterr().err

    with pytest.raises(SystemExit):  # --greens is a required upstream
        main(["toy", "run.toml", "-o", "t3.nc"])
    assert "--greens" in capsys.readouterr().err

    assert main(["plot", "t2.nc", "--out", "figs"]) == 0  # drawn by the registry entry
    assert (work / "figs" / "toy.txt").exists()
    assert main(["cache", "list", "--cache-dir", "cache"]) == 0


def test_a_partial_result_is_kept_by_run_and_by_the_cli(work, capsys):
    text = fakes.TINY_CONFIG.replace("approach_steps = 10", "approach_steps = 13")
    (work / "fail.toml").write_text(text)
    with pytest.raises(SolverError, match="toy failed") as info:
        run_pipeline(load_config(work / "fail.toml"), work / "out", work / "cache", figures=False)
    partial = work / "out" / "toy.partial.nc"
    assert str(partial) in info.value.fix
    assert open_dataset(partial, "toy").attrs["state"] == "partial"
    assert not (work / "out" / "toy.nc").exists()

    assert main(["green", "fail.toml", "-o", "g.nc"]) == 0
    capsys.readouterr()
    assert main(["toy", "fail.toml", "--greens", "g.nc", "-o", "res.nc"]) == 2
    err = capsys.readouterr().err
    assert "tyreroad toy: error: toy failed midway" in err and "res.partial.nc" in err
    assert open_dataset(work / "res.partial.nc", "toy").attrs["state"] == "partial"
    assert not (work / "res.nc").exists()


def test_when_leaves_a_stage_out_of_run(work):
    registry = fakes.FAKE_STAGES.with_stage(TOY.replace(when=lambda config: False))
    config = load_config(work / "run.toml")
    result = run_pipeline(config, work / "out", work / "cache", figures=False, stages=registry)
    assert list(result["stages"]) == ["greens", "springs", "contact"]
    assert not TOY_CALLS


def test_registration_errors():
    registry = Registry([stages.GREENS])
    with pytest.raises(ValueError, match="registered already"):
        registry.register(stages.GREENS)
    with pytest.raises(ValueError, match="upstream"):
        registry.register(stages.CONTACT)  # springs is not registered before it
    with pytest.raises(ValueError, match="optional_upstream"):
        registry.register(TOY.replace(upstream=("greens",)))
    with pytest.raises(ValueError, match="subcommand"):
        registry.register(
            TOY.replace(
                name="toy2", upstream=(), optional_upstream=(), command=stages.GREENS.command
            )
        )


def test_the_real_registry_keeps_the_keys_of_before():
    """The keys as the code before the registry built them (cache entries made then still hit):
    greens from [tread][grid][greens], springs from those plus [road][springs] and the road file,
    contact from [contact] and both upstream keys."""
    from tyreroad.ncio import sha256_file
    from tyreroad.pipeline.stages import REGISTRY

    config = Config()
    keys = stage_keys(config, REGISTRY)
    road = {"road": sha256_file(_bundled_road())}
    greens = stage_key("greens", config.section_toml("tread", "grid", "greens"), {})
    springs = stage_key("springs", config.section_toml("tread", "grid", "road", "springs"), road)
    contact = stage_key(
        "contact", config.section_toml("contact"), {"greens_key": greens, "springs_key": springs}
    )
    assert [k[0] for k in keys.values()] == [greens, springs, contact]
    # the rolling stage and the full-resolution reference (registered after them) run only for a
    # config with [rolling], and with [reference] enabled
    assert REGISTRY.sections() == (
        "tread", "grid", "greens", "road", "springs", "contact", "rolling", "reference"
    )  # fmt: skip
    assert [REGISTRY[s].output_name for s in REGISTRY] == [
        "greens.nc", "springs.nc", "contact.nc", "rolling.nc", "reference.nc"
    ]  # fmt: skip
    assert [REGISTRY[s].command.name for s in REGISTRY] == [
        "green", "springs", "contact", "roll", "reference"
    ]  # fmt: skip


def _bundled_road() -> Path:
    from tyreroad.contact.road.windows import bundled_road_path

    path = bundled_road_path()
    assert path.exists(), "the bundled road is package data and must be installed"
    return path


def test_saturation_note_comes_from_the_contact_entry():
    ds = xr.Dataset(
        {
            "approach": ("step", np.array([0.0, 1e-5, 2e-5])),
            "saturated_elements": ("step", np.array([0, 2, 3])),
        }
    )
    notes = stages.CONTACT.notes(ds)
    assert len(notes) == 1 and "3 spring(s)" in notes[0] and "10 um" in notes[0]
    assert stages.CONTACT.notes(ds.drop_vars("saturated_elements")) == []


def test_building_the_cli_from_the_registry_imports_no_numerics():
    """``tyreroad --help`` reads the registry; it must not pay for xarray, numpy or the stages."""
    import subprocess
    import sys

    code = (
        "import sys; from tyreroad.pipeline.cli import build_parser; build_parser(); "
        "heavy = ('xarray', 'numpy', 'netCDF4', 'numba', 'tyreroad.tread_model.greens'); "
        "print([m for m in heavy if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

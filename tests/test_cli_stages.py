"""The stage commands green/springs/contact on real files: outputs, and clear errors (exit 2,
a 'fix:' line, no traceback, no output file) for bad input."""

import pytest

from tyreroad.pipeline.cli import main

SMALL = """
[grid]
elements = [4, 4]
[greens]
samples = 64
sampling_frequency = 25600.0
[road]
origin = [0.004, 0.004]
[contact]
approach_steps = 10
max_approach = 3e-4
"""


@pytest.fixture(scope="module")
def stage_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stages")
    config = folder / "small.toml"
    config.write_text(SMALL)
    assert main(["green", str(config), "-o", str(folder / "greens.nc")]) == 0
    assert main(["springs", str(config), "-o", str(folder / "springs.nc")]) == 0
    return folder, config


def test_stage_chain_writes_three_datasets(stage_files):
    folder, config = stage_files
    out = folder / "contact.nc"
    args = ["contact", str(config), "--greens", str(folder / "greens.nc")]
    assert main([*args, "--springs", str(folder / "springs.nc"), "-o", str(out)]) == 0
    from tyreroad.contact.solver.dataset import read_contact

    ds = read_contact(out)
    assert ds.sizes["step"] == 11 and float(ds["total_force"][-1]) > 0


def test_contact_names_config_values_it_ignores(stage_files, tmp_path, capsys):
    folder, _ = stage_files
    other = tmp_path / "other.toml"
    other.write_text(SMALL + "\n[tread]\nthickness = 0.02\n")
    args = ["contact", str(other), "--greens", str(folder / "greens.nc")]
    assert main([*args, "--springs", str(folder / "springs.nc"), "-o", str(tmp_path / "c.nc")]) == 0
    assert "tread.thickness = 0.02" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("command", "needle"),
    [
        (["green", "{cfg}", "-o", "{tmp}"], "is a directory"),
        (["green", "{tmp}", "-o", "{tmp}/g.nc"], "is a directory, not a config file"),
        (["green", "{tmp}/missing.toml", "-o", "{tmp}/g.nc"], "does not exist"),
        (["springs", "{cfg}", "-o", "{tmp}/s.nc", "--greens", "{cfg}"], "not a readable netCDF"),
        (
            [
                "contact",
                "{cfg}",
                "--greens",
                "{springs}",
                "--springs",
                "{springs}",
                "-o",
                "{tmp}/c.nc",
            ],
            "expected a greens dataset",
        ),
    ],
)
def test_bad_input_gives_a_message_and_no_file(stage_files, tmp_path, capsys, command, needle):
    folder, config = stage_files
    names = {"cfg": config, "tmp": tmp_path, "springs": folder / "springs.nc"}
    argv = [part.format(**names) for part in command]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "fix:" in err and "Traceback" not in err
    assert not [p for p in tmp_path.iterdir() if p.suffix == ".nc"]


def test_time_stepping_predictors_agree(stage_files):
    # Both warm starts converge to the same Newton tolerance (1e-10 relative), so the force
    # curves agree to well within 1e-8 of the largest force.
    from tyreroad.contact.config import ContactConfig
    from tyreroad.contact.interface.springs import read_springs
    from tyreroad.contact.solver.dataset import compute_contact
    from tyreroad.tread_model.greens import read_greens

    folder, _ = stage_files
    greens, springs = read_greens(folder / "greens.nc"), read_springs(folder / "springs.nc")
    curves = {}
    for predictor in ("quadratic", "adaptive"):
        cfg = ContactConfig(method="time", approach_steps=8, max_approach=3e-4, predictor=predictor)
        curves[predictor] = compute_contact(greens, springs, cfg)["total_force"].values
    scale = curves["quadratic"].max()
    assert scale > 0
    assert abs(curves["adaptive"] - curves["quadratic"]).max() < 1e-8 * scale

"""``tyreroad roll``: config section, rolling.nc, figures, and the CLI's clear errors."""

import numpy as np
import pytest
from rolling_cases import flat_strip_rolling, halfspace_tread

from tyreroad.pipeline.cli import main
from tyreroad.pipeline.config import parse_config

# A wheel rolling 30 mm over a flat 70 x 10 mm strip (the paper's Zener half-space tread), and
# the tread's greens.nc on 10 x 10 elements (tests/rolling_cases.py).
CONFIG = flat_strip_rolling(
    (70, 10), (0.08, 0.012), load=20.0, start=0.02, distance=0.03, frame_rate=10000, tread=True
)
GREENS = halfspace_tread((10, 10))


@pytest.fixture(scope="module")
def greens_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("roll")
    (folder / "greens.toml").write_text(GREENS)
    assert main(["green", str(folder / "greens.toml"), "-o", str(folder / "greens.nc")]) == 0
    return folder / "greens.nc"


def test_roll_writes_the_contract_dataset_and_its_figures(greens_file, tmp_path, capsys):
    from tyreroad.contact.solver.rolling_io import read_rolling

    config = tmp_path / "roll.toml"
    config.write_text(CONFIG)
    out = tmp_path / "rolling.nc"
    assert main(["roll", str(config), "--greens", str(greens_file), "-o", str(out)]) == 0
    ds = read_rolling(out)
    for name, unit in (
        ("wheel_position", "m"), ("approach", "m"), ("total_force", "N"),
        ("resistance_force", "N"), ("input_power", "W"), ("active_elements", "1"),
        ("element_force", "N"),
    ):  # fmt: skip
        assert ds[name].attrs["units"] == unit and ds[name].attrs["long_name"]
    assert ds["element_force"].dims == ("frame", "y", "x")
    for attr in ("rolling_resistance_coefficient", "steady_state_time", "speed", "radius",
                 "crown_radius", "formulation"):  # fmt: skip
        assert attr in ds.attrs
    # the constant load is met at every step (Newton tolerance 1e-9)
    assert np.allclose(ds["total_force"].values, 20.0, rtol=1e-8)
    # X = start + v t
    assert np.allclose(ds["wheel_position"].values, 0.02 + 10.0 * ds["time"].values)
    # the paper's Zener (tau = 6 us) at 10 m/s is nearly elastic: a small positive coefficient
    assert 0 < ds.attrs["rolling_resistance_coefficient"] < 0.01
    assert main(["plot", str(out), "--out", str(tmp_path / "fig")]) == 0
    names = {p.name for p in (tmp_path / "fig").iterdir()}
    assert {"rolling_time.png", "rolling_spectrum.png", "rolling_force_maps.png",
            "rolling_patch.gif"} <= names  # fmt: skip
    assert main(["inspect", str(out)]) == 0
    assert "rolling" in capsys.readouterr().out


def test_roll_bad_input_gets_problem_and_fix(greens_file, tmp_path, capsys):
    def run(text: str) -> str:
        config = tmp_path / "bad.toml"
        config.write_text(text)
        code = main(["roll", str(config), "--greens", str(greens_file), "-o",
                     str(tmp_path / "r.nc")])  # fmt: skip
        assert code == 2
        return capsys.readouterr().err

    both = CONFIG.replace("load = 20.0", "load = 20.0\napproach = 1e-4")
    assert "both load and approach" in run(both)
    assert "fix" in run(CONFIG.replace("speed = 10.0", "speed = 0.0"))
    err = run(CONFIG.replace("speed = 10.0", "speed = 200.0"))
    assert "shear wave speed" in err
    err = run(CONFIG.replace("distance = 0.03", "distance = 0.2"))
    assert "leaves the road strip" in err
    err = run(CONFIG.replace('formulation = "rigid"', 'formulation = "springs"'))
    assert "--springs" in err


def test_rolling_section_defaults_and_approach_alone():
    cfg = parse_config({"rolling": {"approach": 1e-4}})
    assert cfg.rolling.load is None and cfg.rolling.approach == 1e-4
    assert parse_config({}).rolling is None


def test_flat_recipe_is_accepted_and_a_tiny_rms_file_still_refused(tmp_path):
    # The flat recipe is exactly zero (rms 0: a flat test surface, accepted by design); a road
    # file whose rms is 5 nm stays refused as a unit mistake (the check is not loosened).
    from tyreroad.contact.config import RoadConfig, SyntheticRoadConfig
    from tyreroad.contact.road.readers import read_road
    from tyreroad.contact.road.synthetic import recipe_from_config, save_road_netcdf, synthetic_road
    from tyreroad.contact.road.windows import load_road
    from tyreroad.errors import InputError

    flat = load_road(RoadConfig(synthetic=SyntheticRoadConfig(recipe="flat")))
    assert float(np.abs(flat.values).max()) == 0.0
    recipe = recipe_from_config(SyntheticRoadConfig(recipe="flat", size=(0.02, 0.01)))
    road = synthetic_road(recipe)
    path = save_road_netcdf(road, tmp_path / "flat.nc", recipe.to_toml(), packed=False)
    assert float(np.abs(read_road(path).values).max()) == 0.0
    wavy = recipe_from_config(
        SyntheticRoadConfig(recipe="sinusoid", size=(0.02, 0.01), amplitude=5e-9, wavelength=4e-3)
    )
    tiny = save_road_netcdf(
        synthetic_road(wavy), tmp_path / "tiny.nc", wavy.to_toml(), packed=False
    )
    with pytest.raises(InputError, match="10 nm"):
        read_road(tiny)

"""Config parsing: defaults are the paper's standard case; bad keys and values are named clearly."""

import tomllib

import pytest

from tyreroad.errors import ConfigError
from tyreroad.pipeline.config import Config, config_from_toml_text, load_config, parse_config


def test_defaults_are_the_papers_standard_case():
    # Andersson & Kropp 2008 sec. 3: 1 cm tread on a rigid backing, 20 x 20 elements over
    # 2 cm x 2 cm, Green's functions of 256 samples at 51.2 kHz.
    cfg = Config()
    assert cfg.tread.thickness == 0.01
    assert cfg.tread.base == "bonded"
    assert cfg.grid.elements == (20, 20)
    assert cfg.grid.element_size * cfg.grid.nx == pytest.approx(0.02)
    assert cfg.greens.samples == 256
    assert cfg.greens.sampling_frequency == 51200.0
    assert cfg.contact.formulation == "springs"


def test_section_toml_round_trips_with_defaults_filled():
    cfg = parse_config({"tread": {"thickness": 0.012}, "grid": {"elements": [10, 12]}})
    text = cfg.section_toml("tread", "grid", "greens")
    again = config_from_toml_text(text)
    assert again.tread == cfg.tread
    assert again.grid == cfg.grid
    assert tomllib.loads(text)["tread"]["modulus"]["model"] == "zener"


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"tread": {"thicknes": 0.01}}, "did you mean 'thickness'"),
        ({"treed": {}}, "did you mean [tread]"),
        ({"tread": {"poisson_ratio": 0.5}}, "must be < 0.5"),
        ({"tread": {"poisson_ratio": -1.0}}, "must be > -1"),
        ({"tread": {"thickness": -0.01}}, "must be > 0"),
        ({"tread": {"thickness": 10.0}}, "in metres"),
        ({"tread": {"density": 0}}, "must be > 0"),
        ({"tread": {"base": "glued"}}, "is not one of"),
        ({"tread": {"modulus": {"model": "zenner"}}}, "did you mean 'zener'"),
        ({"tread": {"modulus": {"relaxed": 80e6}}}, "unrelaxed"),
        ({"grid": {"element_size": "1 mm"}}, "expected a number"),
        ({"grid": {"elements": [20]}}, "of length 2"),
        ({"grid": {"elements": [20, 0]}}, "must be >= 1"),
        ({"greens": {"samples": 2.5}}, "expected an integer"),
        ({"contact": {"max_approach": 0.2}}, "in metres"),
        ({"tread": 3}, "must be a table"),
    ],
)
def test_bad_config_is_named_with_a_fix(data, needle):
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    assert needle in str(info.value)
    assert "fix:" in str(info.value)


def test_load_config_reports_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[tread\nthickness = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


def test_relative_paths_resolve_against_the_config_folder(tmp_path):
    path = tmp_path / "sub" / "c.toml"
    path.parent.mkdir()
    path.write_text('[road]\nfile = "scan.x3p"\n')
    cfg = load_config(path)
    assert cfg.resolve(cfg.road.file) == path.parent.resolve() / "scan.x3p"


def test_modulus_keys_the_model_ignores_are_named():
    from tyreroad.tread_model.config import ConfigWarning

    with pytest.warns(ConfigWarning, match="does not use youngs_modulus"):
        parse_config({"tread": {"modulus": {"model": "zener", "youngs_modulus": 3e7}}})
    # a config written back in full (every key, as datasets record it) reads silently
    import warnings

    text = parse_config({"tread": {"modulus": {"model": "prony"}}}).section_toml("tread")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        config_from_toml_text(text)

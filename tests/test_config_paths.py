"""Config paths are resolved once, when the config is read: ``~`` expanded, relative paths taken
from the config file's folder; every stage, the cache keys and the recorded config then use the
same absolute path.

The regression this guards: ``table_file = "~/m.csv"`` used to hash fine in the cache key (which
expanded ``~``) and then fail in the green stage (which did not)."""

from pathlib import Path

import numpy as np
import pytest

from tyreroad.errors import InputError
from tyreroad.ncio import input_hashes, sha256_file
from tyreroad.pipeline.config import config_from_toml_text, load_config
from tyreroad.pipeline.stages import stage_keys
from tyreroad.tread_model.greens import compute_greens
from tyreroad.tread_model.modulus import ZenerModulus
from tyreroad.tread_model.tread import Tread

# A cheap greens stage (2 x 2 elements of 2 mm, 64 samples) that still reads the table.
SMALL = """
[grid]
element_size = 0.002
elements = [2, 2]
[greens]
samples = 64
"""


def _write_table(path: Path) -> None:
    """The paper's Zener tread as a master curve, 1 Hz .. 1 MHz (past the ~0.2 MHz that the
    greens stage's wave-speed estimate evaluates: no extrapolation warnings)."""
    freq = np.logspace(0, 6, 25)
    e = ZenerModulus(25e6, 75e6, 6.217e-6)(2 * np.pi * freq)
    path.write_text(
        "".join(
            f"{f:.17g},{a:.17g},{b:.17g}\n" for f, a, b in zip(freq, e.real, e.imag, strict=True)
        )
    )


def _config(folder: Path, table_file: str, extra: str = "") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "run.toml"
    path.write_text(
        f'[tread.modulus]\nmodel = "table"\ntable_file = "{table_file}"\n{SMALL}{extra}'
    )
    return path


def _hash_and_load(config_path: Path, table: Path) -> None:
    """The cache key's hash, the modulus the stages build and greens.nc's recorded input all
    come from the one file ``table``."""
    cfg = load_config(config_path)
    assert cfg.tread.modulus.table_file == str(table)
    _, _, inputs = stage_keys(cfg)["greens"]  # what the cache key hashes
    assert inputs["tread.modulus.table_file"] == sha256_file(table)
    tread = Tread.from_config(cfg.tread)
    assert tread.table_file == table
    # the table is the Zener tread sampled from 1 Hz: its static value is E(1 Hz) of that model
    # to the interpolation's end-point extrapolation; 1e-3 bounds the Zener change below 1 Hz
    # (2*pi*1 Hz*tau ~ 4e-5) with a wide margin.
    assert tread.static_modulus == pytest.approx(25e6, rel=1e-3)
    ds = compute_greens(cfg.tread, cfg.grid, cfg.greens)
    assert input_hashes(ds) == {"modulus_table": sha256_file(table)}


def test_home_relative_table_file_hashes_and_loads(tmp_path, monkeypatch):
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    _write_table(home / "m.csv")
    config_path = _config(tmp_path / "configs", "~/m.csv")
    monkeypatch.chdir(tmp_path)  # neither the config's folder nor home
    _hash_and_load(config_path, home / "m.csv")


def test_table_next_to_the_config_hashes_and_loads(tmp_path, monkeypatch):
    folder = tmp_path / "study"
    folder.mkdir()
    _write_table(folder / "m.csv")
    config_path = _config(folder, "m.csv")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # a relative path must not be taken from the working folder
    _hash_and_load(config_path, folder / "m.csv")


def test_every_path_key_is_resolved_once(tmp_path, monkeypatch):
    home = tmp_path / "home"
    monkeypatch.setenv("HOME", str(home))
    extra = (
        '[road]\nfile = "scans/road.txt"\n'
        '[contact]\nloading = "history"\nhistory = "file"\nhistory_file = "~/h.txt"\n'
        '[cache]\ndirectory = "cache"\n'
    )
    folder = tmp_path / "study"
    cfg = load_config(_config(folder, "tables/m.csv", extra))
    assert cfg.tread.modulus.table_file == str(folder / "tables" / "m.csv")
    assert cfg.road.file == str(folder / "scans" / "road.txt")
    assert cfg.contact.history_file == str(home / "h.txt")
    assert cfg.cache.directory == str(folder / "cache")
    # resolving again (a config read back from a dataset, a sweep case) changes nothing
    again = config_from_toml_text(cfg.section_toml("tread", "road", "contact", "cache"), tmp_path)
    assert again.tread == cfg.tread and again.road == cfg.road and again.contact == cfg.contact
    assert cfg.tread.resolve_paths(tmp_path / "other") == cfg.tread


def test_missing_table_is_named_with_its_resolved_path(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    cfg = load_config(_config(tmp_path / "configs", "~/absent.csv"))
    with pytest.raises(InputError, match=str(tmp_path / "home" / "absent.csv")):
        stage_keys(cfg)
    with pytest.raises(InputError, match=str(tmp_path / "home" / "absent.csv")):
        Tread.from_config(cfg.tread)

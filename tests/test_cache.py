"""The content-addressed cache: keys, atomic entries, verification on read, location, list/clear."""

from __future__ import annotations

import json

import pytest
from test_pipeline_fakes import fake_greens

from tyreroad.ncio import open_dataset
from tyreroad.pipeline import cache as cache_mod
from tyreroad.pipeline.cache import Cache, resolve_directory, stage_key
from tyreroad.pipeline.cli import main
from tyreroad.pipeline.config import Config


def test_key_depends_on_config_inputs_and_version(monkeypatch):
    base = stage_key("greens", "[grid]\nelement_size = 0.001\n", {"road": "a"})
    assert base == stage_key("greens", "[grid]\nelement_size = 0.001\n", {"road": "a"})
    assert base != stage_key("springs", "[grid]\nelement_size = 0.001\n", {"road": "a"})
    assert base != stage_key("greens", "[grid]\nelement_size = 0.002\n", {"road": "a"})
    assert base != stage_key("greens", "[grid]\nelement_size = 0.001\n", {"road": "b"})
    monkeypatch.setattr(cache_mod, "__version__", "999.0")
    assert base != stage_key("greens", "[grid]\nelement_size = 0.001\n", {"road": "a"})


def test_store_then_lookup_round_trip(tmp_path):
    cache = Cache(tmp_path)
    ds = fake_greens(Config())
    path = cache.store("greens", "k1", ds, "[grid]\n", {})
    assert cache.lookup("greens", "k1") == path
    info = json.loads(path.with_suffix(".json").read_text())
    assert info["size"] == path.stat().st_size and len(info["sha256"]) == 64
    assert open_dataset(path, "greens")["g"].shape == ds["g"].shape
    assert cache.lookup("greens", "other") is None


@pytest.mark.parametrize("damage", ["flip", "truncate", "manifest", "delete"])
def test_damaged_entry_is_deleted_not_served(tmp_path, damage):
    messages = []
    cache = Cache(tmp_path, log=messages.append)
    path = cache.store("greens", "k1", fake_greens(Config()), "", {})
    manifest = path.with_suffix(".json")
    if damage == "flip":
        data = bytearray(path.read_bytes())
        data[len(data) // 2] ^= 0xFF
        path.write_bytes(bytes(data))
    elif damage == "truncate":
        path.write_bytes(path.read_bytes()[:100])
    elif damage == "manifest":
        manifest.write_text("{not json")
    else:
        path.unlink()
    assert cache.lookup("greens", "k1") is None
    assert not manifest.exists() and not path.exists()
    assert messages and "damaged" in messages[0]


def test_entry_of_wrong_kind_is_rejected(tmp_path):
    # A file whose sha256 matches its manifest but is not a greens dataset (e.g. copied by hand).
    cache = Cache(tmp_path)
    cache.store("springs", "k1", fake_greens(Config()), "", {})
    assert cache.lookup("springs", "k1") is None


def test_orphan_without_manifest_is_not_an_entry(tmp_path):
    cache = Cache(tmp_path)
    path = cache.store("greens", "k1", fake_greens(Config()), "", {})
    path.with_suffix(".json").unlink()  # as if killed between the two renames
    assert cache.lookup("greens", "k1") is None
    assert cache.entries() == []


def test_directory_precedence(tmp_path, monkeypatch):
    monkeypatch.setenv("TYREROAD_CACHE", str(tmp_path / "env"))
    assert resolve_directory(None) == (tmp_path / "env").resolve()
    assert resolve_directory(None, "rel", tmp_path) == (tmp_path / "rel").resolve()
    assert resolve_directory(tmp_path / "cli", "rel", tmp_path) == (tmp_path / "cli").resolve()
    monkeypatch.delenv("TYREROAD_CACHE")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert resolve_directory(None) == (tmp_path / "home/.cache/tyreroad").resolve()


def test_cli_cache_list_and_clear(tmp_path, capsys):
    cache = Cache(tmp_path)
    cache.store("greens", "a" * 64, fake_greens(Config()), "", {})
    (tmp_path / "greens" / f".{'a' * 64}.nc.123.tmp").write_bytes(b"partial")  # a killed write
    assert main(["cache", "list", "--cache-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "1 entries" in out and "aaaaaaaaaaaa" in out and "ok" in out
    assert main(["cache", "clear", "--cache-dir", str(tmp_path)]) == 0
    assert "removed 3 files" in capsys.readouterr().out
    assert cache.entries() == [] and list((tmp_path / "greens").iterdir()) == []


def test_clear_removes_only_cache_files(tmp_path):
    # A --cache-dir pointed at a results folder by mistake must lose nothing but cache entries.
    folder = tmp_path / "greens"
    folder.mkdir()
    key = "ab" * 32
    entry, manifest, partial = f"{key}.nc", f"{key}.json", f".{key}.nc.x1y2.tmp"
    for name in (entry, manifest, partial, "greens.nc", "my-results.json", "notes.tmp"):
        (folder / name).write_text("x")
    assert Cache(tmp_path).clear() == 3
    assert sorted(p.name for p in folder.iterdir()) == ["greens.nc", "my-results.json", "notes.tmp"]

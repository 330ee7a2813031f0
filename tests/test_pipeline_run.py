"""Staged, cached runs on real netCDF files (stand-in stages): rerun, road change, damaged entry,
interrupted runs (exception mid-store, a process killed by a signal mid-stage and mid-write)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import test_pipeline_fakes as fakes

from tyreroad.ncio import open_dataset
from tyreroad.pipeline import cache as cache_mod
from tyreroad.pipeline.config import load_config
from tyreroad.pipeline.run import run_pipeline, stage_keys

TINY = fakes.TINY_CONFIG


@pytest.fixture
def setup(tmp_path):
    (tmp_path / "road.txt").write_text("0 1\n1 0\n")
    (tmp_path / "run.toml").write_text(TINY)
    fakes.CALLS.clear()
    return tmp_path


def _run(tmp_path, messages=None, **kw):
    log = messages.append if messages is not None else None
    return run_pipeline(
        load_config(tmp_path / "run.toml"),
        tmp_path / "out",
        tmp_path / "cache",
        figures=False,
        stages=fakes.FAKE_STAGES,
        log=log,
        **kw,
    )


def _status(result):
    return {s: v["status"] for s, v in result["stages"].items()}


def _outputs_valid(out: Path) -> None:
    for kind in ("greens", "springs", "contact"):
        path = out / f"{kind}.nc"
        if path.exists():  # a killed run may leave no output, but never a corrupt one
            open_dataset(path, kind).close()


def test_run_then_rerun_executes_nothing(setup):
    first = _run(setup)
    assert _status(first) == dict.fromkeys(("greens", "springs", "contact"), "computed")
    assert dict(fakes.CALLS) == {"greens": 1, "springs": 1, "contact": 1}
    _outputs_valid(setup / "out")
    messages = []
    second = _run(setup, messages)
    assert _status(second) == dict.fromkeys(("greens", "springs", "contact"), "cached")
    assert dict(fakes.CALLS) == {"greens": 1, "springs": 1, "contact": 1}  # no stage executed
    assert all("cached" in m for m in messages)
    assert (setup / "out" / "run.json").exists()


def test_changed_road_reuses_greens(setup):
    _run(setup)
    (setup / "road.txt").write_text("0 2\n1 0\n")  # same name, new content: new sha256
    result = _run(setup)
    assert _status(result) == {"greens": "cached", "springs": "computed", "contact": "computed"}
    assert dict(fakes.CALLS) == {"greens": 1, "springs": 2, "contact": 2}


def test_changed_contact_key_recomputes_contact_only(setup):
    _run(setup)
    (setup / "run.toml").write_text(TINY.replace("approach_steps = 10", "approach_steps = 12"))
    result = _run(setup)
    assert _status(result) == {"greens": "cached", "springs": "cached", "contact": "computed"}
    assert open_dataset(setup / "out" / "contact.nc", "contact").sizes["step"] == 13


def test_keys_read_only_their_sections(setup):
    cfg = load_config(setup / "run.toml")
    keys = stage_keys(cfg, fakes.FAKE_STAGES)
    other = load_config(setup / "run.toml").__class__(
        **{**cfg.__dict__, "springs": cfg.springs.replace(law_samples=99)}
    )
    keys2 = stage_keys(other, fakes.FAKE_STAGES)
    assert keys["greens"][0] == keys2["greens"][0]
    assert keys["springs"][0] != keys2["springs"][0]
    assert keys["contact"][0] != keys2["contact"][0]  # it depends on the springs key


def test_damaged_cache_entry_is_recomputed(setup):
    first = _run(setup)
    entry = first["cache_dir"] / "greens" / f"{first['stages']['greens']['key']}.nc"
    data = bytearray(entry.read_bytes())
    data[-200] ^= 0x55
    entry.write_bytes(bytes(data))
    messages = []
    second = _run(setup, messages)
    assert second["stages"]["greens"]["status"] == "computed"
    assert any("damaged" in m for m in messages)
    assert fakes.CALLS["greens"] == 2
    _outputs_valid(setup / "out")


def test_exception_between_dataset_and_manifest(setup, monkeypatch):
    def boom(path, text):
        raise OSError("disk full (injected)")

    monkeypatch.setattr(cache_mod, "write_text", boom)
    with pytest.raises(OSError, match="injected"):
        _run(setup)
    monkeypatch.undo()
    result = _run(setup)  # the orphan dataset is not trusted: greens runs again
    assert result["stages"]["greens"]["status"] == "computed"
    assert fakes.CALLS["greens"] == 2
    _outputs_valid(setup / "out")


def _spawn(tmp_path, env_extra):
    env = {**os.environ, **env_extra, "PYTHONPATH": str(Path(fakes.__file__).parent)}
    args = [
        sys.executable,
        fakes.__file__,
        str(tmp_path / "run.toml"),
        str(tmp_path / "out"),
        str(tmp_path / "cache"),
    ]
    return subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _wait_for(path: Path, proc, timeout=60.0):
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, "the child never reached the slow stage"
        time.sleep(0.05)


@pytest.mark.parametrize("stage", ["greens", "springs"])
def test_run_killed_during_a_stage(setup, stage):
    marker = setup / "started"
    log = setup / "executed.log"
    proc = _spawn(
        setup,
        {
            "TYREROAD_FAKE_SLEEP_STAGE": stage,
            "TYREROAD_FAKE_STARTED": str(marker),
            "TYREROAD_FAKE_LOG": str(log),
        },
    )
    try:
        _wait_for(marker, proc)
        while marker.read_text() != stage:
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    _outputs_valid(setup / "out")
    assert not (setup / "out" / "contact.nc").exists()
    result = _run(setup)
    expected = "cached" if stage == "springs" else "computed"
    assert result["stages"]["greens"]["status"] == expected
    assert result["stages"]["contact"]["status"] == "computed"
    _outputs_valid(setup / "out")


def test_run_killed_while_writing(setup, tmp_path):
    # Kill the child while netCDF bytes are being written: to_netcdf is slowed down after it
    # has written the temporary file, so the kill lands between write and rename.
    marker = setup / "writing"
    script = (
        "import sys, time, pathlib, xarray as xr\n"
        "orig = xr.Dataset.to_netcdf\n"
        "def slow(self, path, *a, **k):\n"
        "    r = orig(self, path, *a, **k)\n"
        f"    pathlib.Path({str(marker)!r}).write_text(str(path))\n"
        "    time.sleep(60)\n"
        "    return r\n"
        "xr.Dataset.to_netcdf = slow\n"
        "import test_pipeline_fakes as f\n"
        f"f.main([{str(setup / 'run.toml')!r}, {str(setup / 'out')!r}, {str(setup / 'cache')!r}])\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(fakes.__file__).parent)}
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, stderr=subprocess.PIPE)
    try:
        _wait_for(marker, proc)
        partial = Path(marker.read_text())
        assert partial.exists() and partial.name.endswith(".tmp")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    cache_files = list((setup / "cache" / "greens").iterdir())
    assert [p.suffix for p in cache_files] == [".tmp"]  # only the hidden temporary file
    result = _run(setup)
    assert result["stages"]["greens"]["status"] == "computed"
    _outputs_valid(setup / "out")


def test_temporaries_of_a_killed_run_are_removed_by_the_next(setup):
    # What a SIGKILL can leave in --out: the temporary of an atomic write (ncio.atomic_output:
    # ".<name>.<random>.tmp") and of a placed hard link (place_file: ".<name>.<pid>.link.tmp").
    # The next run deletes them before it does any work; hidden files of the user's stay.
    _run(setup)
    out = setup / "out"
    ours = [".manifest.json.qea_icdf.tmp", ".contact.nc.4242.link.tmp", ".greens.nc.a1b2c3.tmp"]
    theirs = [".notes", ".keep.tmp.bak"]
    for name in ours + theirs:
        (out / name).write_bytes(b"partial")
    result = _run(setup)
    assert set(_status(result).values()) == {"cached"}  # a warm rerun cleans too
    hidden = sorted(p.name for p in out.iterdir() if p.name.startswith("."))
    assert hidden == sorted(theirs)
    _outputs_valid(out)


def test_no_cache_writes_straight_to_out(setup):
    result = _run(setup, use_cache=False)
    assert _status(result) == dict.fromkeys(("greens", "springs", "contact"), "computed")
    assert not (setup / "cache").exists()
    _outputs_valid(setup / "out")


def test_missing_road_file_is_a_clear_error(setup):
    from tyreroad.errors import InputError
    from tyreroad.pipeline.stages import REGISTRY

    (setup / "road.txt").unlink()
    with pytest.raises(InputError, match="road.file"):
        stage_keys(load_config(setup / "run.toml"), REGISTRY)


def test_failed_stage_leaves_no_stale_result(setup, monkeypatch):
    from tyreroad.errors import SolverError

    _run(setup)
    text = TINY.replace('file = "road.txt"', 'file = "road.txt"\norigin = [0.025, 0.0]')
    (setup / "run.toml").write_text(text)
    monkeypatch.setenv("TYREROAD_FAKE_FAIL", "0.025")
    with pytest.raises(SolverError, match="fake solver failure"):
        _run(setup)
    # The old contact.nc belonged to another road window: it is gone, not left to mislead.
    assert not (setup / "out" / "contact.nc").exists()
    _outputs_valid(setup / "out")
    monkeypatch.delenv("TYREROAD_FAKE_FAIL")
    assert _run(setup)["stages"]["contact"]["status"] == "computed"


def test_unusable_cache_folder_is_a_clear_error(setup):
    from tyreroad.errors import InputError

    (setup / "blocker").write_text("a file, not a folder")
    with pytest.raises(InputError, match="cannot use the cache folder") as err:
        run_pipeline(
            load_config(setup / "run.toml"),
            setup / "out",
            setup / "blocker" / "c",
            figures=False,
            stages=fakes.FAKE_STAGES,
            log=None,
        )
    assert "--cache-dir" in err.value.fix

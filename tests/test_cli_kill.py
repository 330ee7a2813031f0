"""`tyreroad run` on the real stages, killed (SIGKILL) while the contact stage is running: no
corrupt dataset is left in the output folder or the cache, and the next run completes, reusing
the finished stages."""

import os
import signal
import subprocess
import sys
import time

import pytest

from tyreroad.errors import DatasetError
from tyreroad.ncio import open_dataset

CONFIG = """
[grid]
elements = [4, 4]
[greens]
samples = 64
sampling_frequency = 25600.0
[road]
origin = [0.004, 0.004]
[contact]
method = "time"
approach_steps = 200
max_approach = 3e-4
"""


def _command(folder):
    return [
        sys.executable, "-m", "tyreroad.pipeline.cli", "run", str(folder / "run.toml"),
        "--out", str(folder / "out"), "--cache-dir", str(folder / "cache"), "--no-figures",
    ]  # fmt: skip


def _assert_no_corrupt_dataset(folder):
    for path in folder.rglob("*.nc"):
        try:
            open_dataset(path)
        except DatasetError as err:  # pragma: no cover - the failure this test exists for
            pytest.fail(f"corrupt dataset left behind: {path}: {err}")


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs POSIX signals")
def test_run_killed_during_contact_then_completes(tmp_path):
    (tmp_path / "run.toml").write_text(CONFIG)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        _command(tmp_path), stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=env
    )
    deadline = time.monotonic() + 120
    try:
        for line in proc.stderr:
            if line.startswith("contact"):  # the contact stage's progress: it is running now
                proc.send_signal(signal.SIGKILL)
                break
            assert time.monotonic() < deadline, "the run never reached the contact stage"
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not list((tmp_path / "cache" / "contact").glob("*.nc"))
    _assert_no_corrupt_dataset(tmp_path)
    rerun = subprocess.run(_command(tmp_path), capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    status = {line.split()[0]: line.split()[1] for line in rerun.stdout.splitlines()[:3]}
    assert status == {"greens": "cached", "springs": "cached", "contact": "computed"}
    _assert_no_corrupt_dataset(tmp_path)
    assert open_dataset(tmp_path / "out" / "contact.nc", "contact").sizes["step"] == 201

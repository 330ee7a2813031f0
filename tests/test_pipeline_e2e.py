"""End to end on the real stages, tiny case (4 x 4 elements of 1 mm, 64 samples): the command line
on real files (run, rerun, road change, damaged entry, inspect, plot) and a 2-worker dask sweep
against the serial one."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from tyreroad.pipeline.cli import main
from tyreroad.pipeline.config import load_config
from tyreroad.pipeline.sweep import run_sweep

TINY = """
[grid]
element_size = 0.001
elements = [4, 4]
[greens]
samples = 64
[road]
file = "road.nc"
origin = [0.0005, 0.0005]
[contact]
max_approach = 3e-5
approach_steps = 12
"""


def _road(path, seed):
    """A 6 mm x 6 mm random road at 50 um in the netCDF road schema."""
    n, dx = 120, 50e-6
    rng = np.random.default_rng(seed)
    z = 2e-5 * rng.standard_normal((n, n))
    x = dx * (np.arange(n) + 0.5)
    ds = xr.Dataset(
        {"height": (("y", "x"), z, {"units": "m", "long_name": "road height"})},
        coords={
            "x": ("x", x, {"units": "m", "long_name": "x"}),
            "y": ("y", x, {"units": "m", "long_name": "y"}),
        },
    )
    ds.to_netcdf(path)


@pytest.fixture
def work(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _road(tmp_path / "road.nc", 1)
    (tmp_path / "run.toml").write_text(TINY)
    return tmp_path


def _run(capsys):
    code = main(["run", "run.toml", "--out", "out", "--cache-dir", "cache", "--no-figures"])
    out = capsys.readouterr().out
    status = {
        line.split()[0]: line.split()[1]
        for line in out.splitlines()
        if line.split()[:1] and line.split()[0] in ("greens", "springs", "contact")
    }
    return code, status, out


def test_cli_on_real_stages(work, capsys):
    code, status, _ = _run(capsys)
    assert code == 0 and set(status.values()) == {"computed"}
    contact = xr.open_dataset(work / "out" / "contact.nc")
    assert contact["total_force"].values[-1] > 0
    code, status, _ = _run(capsys)
    assert set(status.values()) == {"cached"}
    _road(work / "road.nc", 2)  # a new scan under the same name
    code, status, _ = _run(capsys)
    assert status == {"greens": "cached", "springs": "computed", "contact": "computed"}
    entry = next((work / "cache" / "greens").glob("*.nc"))
    entry.write_bytes(entry.read_bytes()[: entry.stat().st_size // 2])
    code, status, out = _run(capsys)
    assert status["greens"] == "computed" and "damaged" in out
    assert main(["inspect", "out/greens.nc"]) == 0
    text = capsys.readouterr().out
    assert "static sum check" in text
    assert main(["inspect", "out/contact.nc"]) == 0
    assert "max total force" in capsys.readouterr().out
    assert main(["plot", "out/contact.nc", "--out", "figs"]) == 0
    assert (work / "figs" / "contact_stiffness_force.png").exists()


def test_dask_sweep_equals_serial_on_real_stages(work):
    text = TINY + '[sweep]\nparameters = { "road.origin" = [[0.0005, 0.0005], [0.001, 0.0015]] }\n'
    (work / "sweep.toml").write_text(text)
    cfg = load_config(work / "sweep.toml")
    serial = run_sweep(
        cfg, work / "serial", work / "cache-s", workers=0, figures=False, log=lambda m: None
    )
    dask = run_sweep(
        cfg, work / "dask", work / "cache-d", workers=2, figures=False, log=lambda m: None
    )
    a = xr.open_dataset(serial["dataset"]).load()
    b = xr.open_dataset(dask["dataset"]).load()
    assert not serial["failed"] and not dask["failed"]
    # The same code on the same inputs in another process: the numbers agree to rounding
    # (BLAS/FFTW may pick different kernels per process; 1e-12 relative is far below any
    # physical effect and far above exact equality's demands).
    for name in ("total_force", "contact_stiffness", "element_force"):
        np.testing.assert_allclose(b[name].values, a[name].values, rtol=1e-12, atol=0)

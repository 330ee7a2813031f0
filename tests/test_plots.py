"""Figures: every kind of dataset gets its figures (PNG and PDF), titled and labelled; a warm rerun
draws nothing; foreign files are refused."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest
import test_pipeline_fakes as fakes
import xarray as xr

from tyreroad.errors import DatasetError
from tyreroad.ncio import write_dataset
from tyreroad.pipeline import plots
from tyreroad.pipeline.config import Config


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ds")
    cfg = Config(grid=Config().grid.replace(elements=(6, 5)))
    g, s = fakes.fake_greens(cfg), fakes.fake_springs(cfg)
    c = fakes.fake_contact(g, s, cfg)
    return {
        k: write_dataset(ds, folder / f"{k}.nc")
        for k, ds in (("greens", g), ("springs", s), ("contact", c))
    }


@pytest.mark.parametrize(
    "kind, names",
    [
        ("greens", {"modulus", "greens_time", "greens_static"}),
        ("springs", {"road_window", "stiffness_functions"}),
        (
            "contact",
            {
                "contact_force_indentation",
                "contact_stiffness_indentation",
                "contact_stiffness_force",
                "force_maps",
            },
        ),
    ],
)
def test_plot_file_draws_what_fits(files, tmp_path, monkeypatch, kind, names):
    # each figure of the kind, as PNG and PDF; every panel titled, both axes labelled with a unit
    # in brackets; every figure closed afterwards
    seen = []
    original = plots.save

    def spy(fig, out_dir, name):
        for ax in fig.axes:
            if ax.get_label() == "<colorbar>":
                continue
            # Stacked panels sharing x label it once, on the bottom one.
            xlabel = " ".join(a.get_xlabel() for a in ax.get_shared_x_axes().get_siblings(ax))
            seen.append((name, ax.get_title(), xlabel, ax.get_ylabel()))
        return original(fig, out_dir, name)

    monkeypatch.setattr(plots, "save", spy)
    paths = plots.plot_file(files[kind], tmp_path)
    assert {p.stem for p in paths} == names
    assert {p.suffix for p in paths} == {".png", ".pdf"}
    assert all(p.stat().st_size > 1000 for p in paths)
    assert {name for name, *_ in seen} == names  # every figure went through save
    for name, title, xlabel, ylabel in seen:
        assert title, name
        assert "[" in xlabel and "]" in xlabel, (name, xlabel)  # a unit in brackets
        assert "[" in ylabel and "]" in ylabel, (name, ylabel)
    assert plt.get_fignums() == []  # every figure closed


def test_warm_run_figures_draw_nothing(files, tmp_path, monkeypatch):
    springs = {"springs": files["springs"]}  # one dataset is enough; drawing takes seconds
    stamp = {"springs": "b"}
    first = plots.run_figures(springs, tmp_path, stamp=stamp)
    monkeypatch.setattr(plots, "plot_dataset", lambda *a, **k: pytest.fail("redrawn"))
    assert plots.run_figures(springs, tmp_path, stamp=stamp) == first
    monkeypatch.undo()
    first[0].unlink()  # a missing figure is drawn again
    assert plots.run_figures(springs, tmp_path, stamp=stamp)[0].exists()


def test_selected_elements_span_the_heights(files):
    springs = xr.open_dataset(files["springs"])
    picks = plots.selected_elements(springs, 5)
    zmax = springs["z_max"].values
    heights = [zmax[p] for p in picks]
    assert len(set(picks)) == 5
    assert heights[0] == zmax.max() and heights[-1] == zmax.min()
    assert heights == sorted(heights, reverse=True)


def test_step_at_force():
    ds = xr.Dataset({"total_force": ("step", np.array([0.0, 10.0, 50.0, 120.0]))})
    assert plots.step_at_force(ds, 50.0) == 2
    assert plots.step_at_force(ds, 130.0) is None


def test_foreign_file_is_refused(tmp_path):
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(tmp_path / "foreign.nc")
    with pytest.raises(DatasetError, match="not a tyreroad dataset"):
        plots.plot_file(tmp_path / "foreign.nc", tmp_path)


def test_time_history_and_road_figures(files, tmp_path):
    contact = xr.open_dataset(files["contact"]).load()
    contact["time"] = (
        "step",
        1e-4 * np.arange(contact.sizes["step"]),
        {"units": "s", "long_name": "time"},
    )
    assert [p.name for p in plots.plot_time_history(contact, tmp_path)] == [
        "contact_time_history.png",
        "contact_time_history.pdf",
    ]
    x = 1e-4 * np.arange(50)
    road = xr.Dataset(
        {"height": (("y", "x"), 1e-4 * np.sin(x[None, :] * 1e3) * np.ones((50, 1)))},
        coords={"x": x, "y": x},
        attrs={"tyreroad_kind": "road"},
    )
    assert {p.stem for p in plots.plot_dataset(road, tmp_path)} == {"road"}

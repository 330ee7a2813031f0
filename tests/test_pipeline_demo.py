"""The demo: its small numerical helpers against closed forms, and a whole (stand-in) demo run:
jobs, figures, report; a warm rerun executes no stage and draws no figure."""

from __future__ import annotations

import numpy as np
import pytest
import test_pipeline_fakes as fakes
import xarray as xr

from tyreroad.pipeline.config import Config
from tyreroad.pipeline.demo import DISCRETISATIONS, demo_configs, stiffness_at
from tyreroad.tread_model.greens import flat_block_stiffness
from tyreroad.tread_model.love import rectangle_displacement


def test_flat_stiffness_limits():
    # One element: K = 1 / g_static(0, 0).
    assert flat_block_stiffness(np.array([[2e-6]]), 1, 1) == pytest.approx(5e5, rel=1e-12)
    # Uncoupled elements (a Winkler bed): K = N / g0.
    kernel = np.zeros((7, 9))
    kernel[3, 4] = 1e-6
    assert flat_block_stiffness(kernel, 5, 4) == pytest.approx(20 / 1e-6, rel=1e-12)


def test_flat_stiffness_of_a_half_space_square():
    # A rigid square punch of side L on a half-space is within a few per cent of the circular
    # punch of equal area, K = 2 E* a with a = L / sqrt(pi) (Sneddon 1965, Int. J. Eng. Sci. 3,
    # 47-57, doi:10.1016/0020-7225(65)90019-4): K / (E* L) = 2 / sqrt(pi) = 1.128. With uniform
    # pressure per element the edge singularity is under-resolved, so K rises with refinement
    # (10 -> 20 -> 40 elements: 1.115, 1.133, 1.143; extrapolated ~1.15, 2 % above the circle).
    e, nu, side = 25e6, 0.48, 0.02
    e_star = e / (1 - nu**2)
    ratios = []
    for n in (10, 20, 40):
        a = side / n
        off = a * np.arange(-(n - 1), n)
        g = rectangle_displacement(off[None, :], off[:, None], a, a, e, nu)
        ratios.append(flat_block_stiffness(g, n, n) / (e_star * side))
    assert ratios[0] < ratios[1] < ratios[2]
    assert ratios[1] == pytest.approx(2 / np.sqrt(np.pi), rel=0.03)


def test_stiffness_at_interpolates_the_loading_branch():
    ds = xr.Dataset(
        {
            "total_force": ("step", np.array([0.0, 50.0, 150.0, 100.0])),
            "contact_stiffness": ("step", np.array([0.0, 1e6, 2e6, -1.0])),
        }
    )
    assert stiffness_at(ds, 100.0) == pytest.approx(1.5e6)
    assert stiffness_at(ds, 200.0) is None


def test_demo_configs_follow_the_paper():
    configs = demo_configs(Config())
    disc = configs["discretisation"].sweep
    sizes = disc.parameters["grid.element_size"]
    counts = [e[0] for e in disc.parameters["grid.elements"]]
    assert counts == list(DISCRETISATIONS)
    # Every discretisation covers the same 2 cm window (paper Fig. 9: 1 mm ... 2 mm elements).
    np.testing.assert_allclose(np.array(sizes) * np.array(counts), 0.02, rtol=1e-12)
    assert configs["rigid"].contact.formulation == "rigid"
    assert configs["rigid"].road.origin == configs["discretisation"].road.origin
    assert configs["positions"].sweep.names == ("A", "B", "C", "D")


def test_demo_run_with_stand_in_stages(tmp_path):
    from tyreroad.pipeline.demo import run_demo

    fakes.CALLS.clear()
    messages = []
    first = run_demo(
        tmp_path / "demo",
        tmp_path / "cache",
        workers=0,
        stages=fakes.FAKE_STAGES,
        log=messages.append,
    )
    # Greens: one for 20 x 20 (positions, rigid and the 20x20 case) plus five other grids.
    assert fakes.CALLS["greens"] == len(DISCRETISATIONS)
    assert fakes.CALLS["contact"] == 4 + 1 + len(DISCRETISATIONS) - 1  # 20x20 at A is cached
    report = first["report"].read_text()
    assert "| A |" in report and "| D |" in report and "Spread" in report
    assert _headings(report) == DEMO_HEADINGS
    assert report.count("Wall time of this demo run") == 1
    figures = {p.name for p in (tmp_path / "demo" / "figures").glob("*.png")}
    for name in (
        "fig08_springs_vs_rigid_stiffness_indentation",
        "fig09_discretisation_stiffness_force",
        "fig10_positions_force_indentation",
        "fig11_positions_stiffness_indentation",
        "fig12_positions_stiffness_force",
        "force_maps_A",
        "stiffness_functions",
        "road_window",
        "greens_time",
        "modulus",
    ):
        assert f"{name}.png" in figures
    before = dict(fakes.CALLS)
    messages.clear()
    run_demo(
        tmp_path / "demo",
        tmp_path / "cache",
        workers=2,
        stages=fakes.FAKE_STAGES,
        log=messages.append,
    )
    assert dict(fakes.CALLS) == before  # warm: no stage ran, no cluster was needed
    assert "figures  up to date" in messages


DEMO_HEADINGS = [
    "# tyreroad demo: the paper's standard case on the bundled road",
    "## Positions A-D: contact stiffness at 120 N (paper Fig. 12: 1.5-2.5 MN/m)",
    "## Springs vs rigid at A (Fig. 8)",
    "## Discretisation at 100 N (Fig. 9; paper: spread below 5 %)",
]


def _headings(report: str) -> list[str]:
    return [line for line in report.splitlines() if line.startswith("#")]


def test_demo_report_names_each_section_once_also_with_failed_cases(tmp_path, monkeypatch):
    from tyreroad.pipeline.demo import run_demo

    # the stand-in contact fails for windows at x = 26 mm: positions B and D
    monkeypatch.setenv("TYREROAD_FAKE_FAIL", "0.026")
    results = run_demo(
        tmp_path / "demo",
        tmp_path / "cache",
        workers=0,
        stages=fakes.FAKE_STAGES,
        log=lambda message: None,
        figures=False,
    )
    assert set(results["positions"]["failed"]) == {"B", "D"}
    report = results["report"].read_text()
    headings = _headings(report)
    assert headings == [*DEMO_HEADINGS, "## Failed cases"]
    assert len(set(headings)) == len(headings)
    failed_lines = [line for line in report.splitlines() if line.startswith("- ")]
    assert [line.split(":")[0] for line in failed_lines] == ["- B", "- D"]
    assert report.count("Spread (max - min)") == 1
    assert report.count("Wall time of this demo run") == 1


@pytest.mark.slow
def test_demo_report_has_the_rolling_case_with_finite_numbers(tmp_path, monkeypatch):
    # The rolling case end to end with the real stages on a smaller strip (140 x 16 mm, 70 mm
    # rolled; the demo's own case is 220 x 20 mm, 160 mm, ~10 s): a seeded chippings road,
    # springs, rolling.nc, figures, the report section. Every number of the section must be
    # finite, the mean force positive (the prescribed approach presses the wheel into the road)
    # and the force must fluctuate on the rough road (a spectrum to show); a warm rerun takes
    # rolling.nc from the cache and draws no figure. The section follows the demo's others.
    import math
    import re

    from tyreroad.contact.solver import rolling_engine
    from tyreroad.ncio import write_dataset
    from tyreroad.pipeline import demo_rolling
    from tyreroad.pipeline.demo import report, run_demo
    from tyreroad.tread_model.greens import compute_greens

    # 16 mm wide and 70 mm rolled: on the chippings recipe with its denser, squarer stones the
    # contact at the demo's approach is wider than on the earlier recipe (it reached a 12 mm
    # strip's side) and 50 mm left too short a steady part for a spectrum
    monkeypatch.setattr(demo_rolling, "STRIP", (140, 16))
    monkeypatch.setattr(demo_rolling, "ROAD", {**demo_rolling.ROAD, "size": [0.142, 0.017]})
    monkeypatch.setattr(demo_rolling, "WHEEL", {**demo_rolling.WHEEL, "distance": 0.07})
    small = Config(grid=Config().grid.replace(elements=(10, 10)))  # the tread's reach: 10 mm
    greens = write_dataset(
        compute_greens(small.tread, small.grid, small.greens), tmp_path / "greens.nc"
    )
    key = "greens-of-this-test"
    messages = []
    case = demo_rolling.run_rolling_case(
        tmp_path / "demo", small, tmp_path / "cache", greens, key, log=messages.append
    )
    s = case["summary"]
    assert all(math.isfinite(v) for v in s.values()), s
    # the demo's background warm-up (start_kernel_warmup) is only worth its ~1 min of CPU if it
    # compiles the very specialisation of the rolling loop that this case called: it must add
    # no signature (a new one would be a second cold compile); with the loop in numba's cache
    # no process starts
    before = set(rolling_engine._roll.signatures)
    assert before
    demo_rolling.warm_kernels()
    assert set(rolling_engine._roll.signatures) == before
    assert demo_rolling.start_kernel_warmup() is None
    assert s["force_mean"] > 0 and s["force_std"] > 0.01 * s["force_mean"]
    assert 0 < s["peak_frequency"] < 0.5 * Config().greens.sampling_frequency  # below Nyquist
    assert (tmp_path / "demo" / "rolling" / "rolling.nc").exists()
    assert {"rolling_time.png", "rolling_spectrum.png", "rolling_force_maps.png"} <= {
        p.name for p in (tmp_path / "demo" / "figures").iterdir()
    }
    messages.clear()
    again = demo_rolling.run_rolling_case(
        tmp_path / "demo", small, tmp_path / "cache", greens, key, log=messages.append
    )
    assert again["status"] == "cached" and "figures  up to date" in messages
    assert again["summary"] == s
    # the section in the demo's report, after the demo's own sections, once
    results = run_demo(
        tmp_path / "fake", tmp_path / "fake-cache", workers=0, stages=fakes.FAKE_STAGES,
        log=lambda m: None, figures=False,
    )  # fmt: skip
    text = report({**results, "rolling": case}, 4e6, 1.0)
    headings = _headings(text)
    assert headings == [*DEMO_HEADINGS, "## Rolling over a seeded chippings road"]
    section = text.split("## Rolling over")[1]
    assert not re.search(r"\bnan\b|\binf\b", section, re.IGNORECASE)
    assert f"{s['coefficient']:.3e}" in section and f"{s['force_mean']:.1f}" in section
    # the resistance with its standard error and the verdict on its sign
    assert f"{s['resistance_stderr']:.4f}" in section and s["resistance_stderr"] > 0
    zero = abs(s["resistance_mean"]) < 2 * s["resistance_stderr"]
    assert ("not distinguishable from zero" in section) == zero

"""The reference stage (tyreroad reference -> reference.nc), the isolated-element calibration of
the interfacial laws, and the validation study's pieces, on small synthetic windows."""

import numpy as np
import pytest
import xarray as xr

from tyreroad.contact.config import ContactConfig, RoadConfig, SyntheticRoadConfig
from tyreroad.contact.interface import calibration as cal
from tyreroad.contact.interface.laws import SpringLaws, evaluate_law
from tyreroad.contact.interface.springs import element_blocks
from tyreroad.contact.reference import validation as val
from tyreroad.contact.reference.config import ReferenceConfig
from tyreroad.contact.reference.stage import ReferenceWarning, compute_reference, read_reference
from tyreroad.contact.road.windows import load_road
from tyreroad.contact.solver import fullres
from tyreroad.errors import InputError
from tyreroad.pipeline.cli import main
from tyreroad.tread_model import static
from tyreroad.tread_model.config import GridConfig, TreadConfig

SMALL = """
[grid]
element_size = 1e-3
elements = [4, 4]
[road.synthetic]
size = [0.008, 0.008]
resolution = 1e-4
cutoff_wavelength = 3e-4
[road]
origin = [0.002, 0.002]
[contact]
max_approach = 1e-4
approach_steps = 6
[reference]
map_loads = [2.0]
"""
SYNTH = SyntheticRoadConfig(size=(0.008, 0.008), resolution=1e-4, cutoff_wavelength=3e-4)


@pytest.fixture(scope="module")
def road():
    return load_road(RoadConfig(synthetic=SYNTH))


def test_cli_writes_the_contract(tmp_path):
    config = tmp_path / "ref.toml"
    config.write_text(SMALL)
    out = tmp_path / "reference.nc"
    assert main(["reference", str(config), "-o", str(out)]) == 0
    ds = read_reference(out)
    assert ds.attrs["formulation"] == "rigid"
    assert ds.sizes["step"] == 7 and ds["element_force"].dims == ("step", "y", "x")
    assert ds.sizes["x"] == 40 and ds.sizes["y"] == 40  # 4 mm of 0.1 mm samples
    pixel = float(ds.attrs["element_size"])
    np.testing.assert_allclose(ds["contact_area"], ds["active_elements"] * pixel**2)
    force = ds["total_force"].values
    assert np.all(np.diff(force) > 0) and force[0] == 0.0
    np.testing.assert_allclose(ds["element_force"].sum(("y", "x")), force, rtol=1e-6)  # float32
    assert float(ds["pressure"].sum() * pixel**2) == pytest.approx(2.0, rel=1e-6)


def test_stiffness_is_the_slope_of_the_curve(road):
    """The tangent stiffness of the contact set (CG on the closed set) against the centred
    difference of the force at +-0.1 % approach: they differ by the set's change over the
    difference (measured < 1 %; 3 % allowed)."""
    cfg = ReferenceConfig(map_loads=(), tolerance=1e-11)
    grid = GridConfig(element_size=1e-3, elements=(4, 4))
    rc = RoadConfig(synthetic=SYNTH, origin=(0.002, 0.002))
    d = 8e-5
    ds = compute_reference(
        road, rc, grid, TreadConfig(), ContactConfig(max_approach=d, approach_steps=1), cfg
    )
    z, *_ = _window(road, rc, grid)
    k = static.static_element_greens(1e-4, 40, 40, 25e6, 0.48, 0.01, "bonded")
    op = fullres.FFTOperator(k, z.shape)
    hi = fullres.constrained_cg(op, z, approach=d * 1.001, tolerance=1e-12).total_force
    lo = fullres.constrained_cg(op, z, approach=d * 0.999, tolerance=1e-12).total_force
    assert float(ds["contact_stiffness"][-1]) == pytest.approx((hi - lo) / (0.002 * d), rel=0.03)


def _window(road, rc, grid):
    from tyreroad.contact.reference.stage import window_heights

    return window_heights(road, rc.origin, grid)


def test_force_control_holds_the_loads(road):
    cfg = ReferenceConfig(loads=(1.0, 3.0), map_loads=(), tolerance=1e-10)
    grid = GridConfig(element_size=1e-3, elements=(4, 4))
    rc = RoadConfig(synthetic=SYNTH, origin=(0.002, 0.002))
    ds = compute_reference(road, rc, grid, TreadConfig(), ContactConfig(), cfg)
    np.testing.assert_allclose(ds["total_force"], [1.0, 3.0], rtol=1e-12)
    assert ds["approach"].values[1] > ds["approach"].values[0] > 0


def test_contact_at_the_window_edge_warns():
    """A road rising towards the window's edge: the load is carried at the edge, where the road
    is cut off; the stage says so (and how to change it) but still solves."""
    x = (np.arange(30) + 0.5) * 1e-4
    tilted = xr.DataArray(
        np.tile(1e-4 * x / x[-1], (30, 1)),
        dims=("y", "x"),
        coords={"x": x, "y": x},
        attrs={"resolution_x": 1e-4, "resolution_y": 1e-4},
    )
    grid = GridConfig(element_size=1e-3, elements=(3, 3))
    with pytest.warns(ReferenceWarning, match="edge of the window") as record:
        ds = compute_reference(
            tilted,
            RoadConfig(origin=(0.0, 0.0)),
            grid,
            TreadConfig(),
            ContactConfig(max_approach=2e-5, approach_steps=2),
            ReferenceConfig(map_loads=()),
        )
    assert len(record) == 1 and "enlarge the window" in str(record[0].message)
    assert ds.attrs["edge_contact"] == 1
    # per step: the first (approach 0) carries nothing, the loaded ones touch the edge
    assert ds["at_edge"].values.tolist() == [0, 1, 1]
    assert f"{float(ds['total_force'].values[-1]):.4g} N" in str(record[0].message)


def test_contact_inside_the_window_is_not_flagged(recwarn):
    """A bump in the middle of the window: contact stays inside, no step is flagged and
    nothing is warned."""
    x = (np.arange(30) + 0.5) * 1e-4
    r2 = (x[None, :] - 1.5e-3) ** 2 + (x[:, None] - 1.5e-3) ** 2
    bump = xr.DataArray(
        -r2 / (2 * 0.02),  # a sphere of 20 mm radius, its top at the centre
        dims=("y", "x"),
        coords={"x": x, "y": x},
        attrs={"resolution_x": 1e-4, "resolution_y": 1e-4},
    )
    ds = compute_reference(
        bump,
        RoadConfig(origin=(0.0, 0.0)),
        GridConfig(element_size=1e-3, elements=(3, 3)),
        TreadConfig(),
        ContactConfig(max_approach=5e-6, approach_steps=2),
        ReferenceConfig(map_loads=(0.01,)),
    )
    assert ds["total_force"].values[-1] > 0 and ds["active_elements"].values[-1] > 1
    assert ds["at_edge"].values.tolist() == [0, 0, 0] and ds["map_at_edge"].values.tolist() == [0]
    assert ds.attrs["edge_contact"] == 0
    assert not [w for w in recwarn if issubclass(w.category, ReferenceWarning)]


def test_bad_input(road):
    grid = GridConfig(element_size=1e-3, elements=(4, 4))
    rc = RoadConfig(synthetic=SYNTH, origin=(0.002, 0.002))
    stretched = road.copy()
    stretched.attrs["resolution_y"] = 1.5e-4
    with pytest.raises(InputError, match="spacing differs") as err:
        compute_reference(stretched, rc, grid, TreadConfig(), ContactConfig(), ReferenceConfig())
    assert "resample" in err.value.fix
    big = GridConfig(element_size=1e-3, elements=(12, 12))
    with pytest.raises(InputError, match="outside the road scan"):
        compute_reference(road, rc, big, TreadConfig(), ContactConfig(), ReferenceConfig())
    with pytest.raises(InputError, match="periodic"):
        compute_reference(
            road,
            rc,
            grid,
            TreadConfig(base="halfspace"),
            ContactConfig(),
            ReferenceConfig(periodic=True),
        )


def test_batched_solves_equal_single_solves(road):
    """The batched isolated-element solves against fullres.constrained_cg window by window:
    the same algorithm, both to a gap of 1e-10 (forces to 1e-8 of the largest)."""
    blocks = element_blocks(road, (0.002, 0.002), 1e-3, (3, 3))
    assert blocks.shape == (9, 10, 10)
    kernel = static.static_element_greens(1e-4, 10, 10, 25e6, 0.48, 0.01, "bonded")
    op = cal.BatchOperator(kernel, (10, 10))
    assert op.matrix is not None  # 100 pixels: the dense fast path
    depth = np.nanmax(blocks, axis=(1, 2)) - np.nanmin(blocks, axis=(1, 2))
    forces = cal.batched_rigid(op, blocks, 0.3 * depth, tolerance=1e-10)
    single = fullres.FFTOperator(kernel, (10, 10))
    # the FFT product (the readable reference) gives the same forces: both paths equal the
    # linear convolution to rounding (~1e-15), so the solves agree to their tolerance
    fft = cal.BatchOperator(kernel, (10, 10), dense=False)
    assert fft.matrix is None
    probe = np.random.default_rng(0).uniform(0, 1, (9, 10, 10))
    np.testing.assert_allclose(op.matvec(probe), fft.matvec(probe), rtol=1e-12)
    via_fft = cal.batched_rigid(fft, blocks, 0.3 * depth, tolerance=1e-10)
    assert np.max(np.abs(forces - via_fft)) < 1e-8 * forces.max()
    for e in range(9):
        ref = fullres.constrained_cg(single, blocks[e], approach=0.3 * depth[e], tolerance=1e-10)
        assert np.max(np.abs(forces[e] - ref.force)) < 1e-8 * ref.force.max()
    k = cal.batched_stiffness(op, forces > 0, tolerance=1e-10)
    k_ref, _ = fullres.closed_set_stiffness(single, forces[4] > 0, 1e-10)
    assert k[4] == pytest.approx(k_ref, rel=1e-8)


def test_calibrated_law_reproduces_the_isolated_element(road):
    """By construction spring + bulk (zeta + g0 F) give the isolated element's approach: the
    one-element springs model with the calibrated law against the full-resolution solve of
    the element alone, at approaches inside the table (law tabulated at 64 samples from 24
    solves, linear between: 2 % in force)."""
    blocks = element_blocks(road, (0.002, 0.002), 1e-3, (1, 1))
    laws = cal.calibrated_laws(blocks, 1e-3, 25e6, 0.48, 0.01, "bonded", 64)
    comp, force, stiff = laws["compression"][0], laws["force"][0], laws["stiffness"][0]
    assert np.all(np.diff(comp) > 0) and np.all(stiff > 0) and np.all(np.diff(force) >= 0)
    g0 = static.static_element_greens(1e-3, 1, 1, 25e6, 0.48, 0.01, "bonded")[0, 0]
    kernel = static.static_element_greens(1e-4, 10, 10, 25e6, 0.48, 0.01, "bonded")
    single = fullres.FFTOperator(kernel, (10, 10))
    for zeta in (0.3 * comp[-1], 0.7 * comp[-1]):
        f = float(np.interp(zeta, comp, force))
        ref = fullres.constrained_cg(single, blocks[0], approach=zeta + g0 * f, tolerance=1e-10)
        assert ref.total_force == pytest.approx(f, rel=0.02)


def _laws(n_el=6, seed=0):
    rng = np.random.default_rng(seed)
    comp = np.tile(np.linspace(0, 1e-5, 8), (n_el, 1)) * rng.uniform(1, 2, (n_el, 1))
    stiff = 1e4 + 1e9 * comp * rng.uniform(1, 3, (n_el, 1))
    from tyreroad.contact.interface.laws import table_force

    return SpringLaws(comp, table_force(comp, stiff), stiff, comp[:, -1], "table", None, None)


def test_average_and_drawn_laws():
    """The average of identical laws is that law; a draw of 3 deals out exactly 3 of them."""
    one = _laws(1)
    same = SpringLaws(
        *(np.repeat(v, 5, axis=0) for v in (one.compression, one.force, one.stiffness)),
        np.repeat(one.saturation_compression, 5),
        "table",
        None,
        None,
    )
    mean = val.average_law(same, samples=200)
    z = np.linspace(0, one.compression[0, -1], 7)
    got = evaluate_law(mean, np.tile(z, 5), np.repeat(np.arange(5), 7))[0]
    want = evaluate_law(one, z, np.zeros(7, int))[0]
    np.testing.assert_allclose(got.reshape(5, 7), np.tile(want, (5, 1)), rtol=1e-3, atol=1e-12)
    drawn, pick = val.drawn_laws(_laws(10), 3, seed=4)
    assert np.unique(pick).size <= 3 and drawn.compression.shape == (10, 8)


def test_study_on_a_small_window(road):
    """The study's bookkeeping on a 4 mm window of 2 x 2 elements: the model's errors are its
    values over the reference's minus one, and the reference is compute_reference's."""
    study = val.run_study(
        road,
        {"P": (0.002, 0.002)},
        (2,),
        (1.0,),
        window=0.004,
        max_approach=1.5e-4,
        approach_steps=30,
        variants=False,
    )
    model = study.model["P"][2][1.0]
    ref = study.reference["P"][1.0]
    err = study.errors()["P"][2][1.0]
    for m in val.METRICS:
        assert err[m] == pytest.approx(model[m] / ref[m] - 1.0)
    assert 0 < ref["approach"] < 1.5e-4 and ref["stiffness"] > 0
    assert "| P | 2x2 | 1 |" in "\n".join(val.error_table(study))


def test_study_names_and_flags_the_loads_at_the_window_edge(road):
    """At this 4 mm window the reference's contact stays inside at 1 N and reaches the edge at
    3 N: the study warns once, naming the position and that load, records it, and its tables
    flag that row only (with the note saying what the flag means)."""
    with pytest.warns(ReferenceWarning) as record:
        study = val.run_study(
            road,
            {"Q": (0.004, 0.002)},
            (2,),
            (1.0, 3.0),
            window=0.004,
            max_approach=3e-4,
            approach_steps=30,
            variants=False,
            workers=1,
        )
    messages = [str(w.message) for w in record if issubclass(w.category, ReferenceWarning)]
    assert len(messages) == 1 and "Q at 3 N" in messages[0]
    assert study.edges() == {"Q": [3.0]}
    assert study.at_edge("Q", 3.0) and not study.at_edge("Q", 1.0)
    table = val.error_table(study)
    assert any(row.startswith(f"| Q | 2x2 | 3 {val.EDGE_MARK} |") for row in table)
    assert any(row.startswith("| Q | 2x2 | 1 |") for row in table)
    assert table[-1] == val.edge_note(study) and "% of the load" in table[-1]
    unflagged = val.Study(study.loads, reference={"Q": {1.0: study.reference["Q"][1.0]}})
    unflagged.model = {"Q": {2: {1.0: study.model["Q"][2][1.0]}}}
    assert not any(row.startswith(val.EDGE_MARK) for row in val.error_table(unflagged))
    assert 0 < study.reference["Q"][3.0]["edge_share"] < 1


def test_report_table_figure_and_cache_keep_the_edge_flags(road, tmp_path, monkeypatch):
    """The demo's outputs of a study with one load at the window's edge: the report section's
    20 x 20 table, validation.md (errors and reference values) and the figure flag it, and a
    cached study read back keeps the flag (the cache holds what the tables need)."""
    from tyreroad.pipeline import validation as pval
    from tyreroad.pipeline.config import Config

    kwargs = dict(window=0.004, max_approach=3e-4, approach_steps=30, variants=False, workers=1)
    with pytest.warns(ReferenceWarning):
        study = val.run_study(road, {"Q": (0.004, 0.002)}, (20,), (1.0, 3.0), **kwargs)
    section = "\n".join(pval.report_section(study, 40))
    assert f"| Q | 20x20 | 3 {val.EDGE_MARK} |" in section and val.edge_note(study) in section
    assert "| Q | 20x20 | 1 |" in section
    text = pval.write_validation(study, tmp_path).read_text()
    assert f"| Q | 3 {val.EDGE_MARK} |" in text and "| Q | 1 |" in text
    assert text.count(val.edge_note(study)) == 2  # below the error table and the reference values
    paths = pval.plot_validation(study, tmp_path / "figures")
    assert all(p.stat().st_size > 0 for p in paths)
    monkeypatch.setattr(pval, "run_study", lambda *a, **k: study)
    logs: list[str] = []
    args = (Config(), road, {"Q": (0.004, 0.002)}, (20,), tmp_path / "cache", 3e-4, 30)
    first, computed = pval.cached_study(*args, loads=(1.0, 3.0), log=logs.append)
    again, recomputed = pval.cached_study(*args, loads=(1.0, 3.0), log=logs.append)
    assert computed and not recomputed and logs[-1] == "validation cached"
    assert again.edges() == {"Q": [3.0]} and not again.at_edge("Q", 1.0)


def test_truncated_ramp_gives_the_full_ramps_values(road):
    """``until_force``: the springs ramp stops after the first step reaching the largest load
    compared; the steps before are the same solves, so the curve's values at every load up
    to it are the full ramp's exactly (1e-12 relative), with fewer steps solved."""
    from tyreroad.contact.config import SpringsConfig
    from tyreroad.contact.solver.loading import ramp_approaches

    args = (
        road,
        RoadConfig(synthetic=SYNTH, origin=(0.002, 0.002)),
        GridConfig(element_size=1e-3, elements=(4, 4)),
        TreadConfig(),
        SpringsConfig(),
        ramp_approaches(3e-4, 40),
    )
    full = val.springs_curve(*args)
    top = float(full.force[len(full.force) // 2])
    short = val.springs_curve(*args, until_force=top)
    assert len(short.force) < len(full.force) and short.force[-1] >= top
    for load in (0.3 * top, 0.8 * top, top):
        for m, v in full.at(load).items():
            assert short.at(load)[m] == pytest.approx(v, rel=1e-12)


def test_study_in_worker_processes_equals_one_process(road):
    """Positions computed in two worker processes (the default on a 2-core machine) give the
    study of one process: each process runs the same solves, so the values agree to rounding
    and the CG tolerance (1e-6 of the approach: 1e-5 relative allowed; FFTW's measured plans may
    differ between processes at ~1e-15). The variants (calibrated, average, drawn laws) run in
    the children too."""
    positions = {"P": (0.002, 0.002), "Q": (0.004, 0.002)}
    args = (road, positions, (2,), (1.0,))
    kwargs = dict(window=0.004, max_approach=1.5e-4, approach_steps=30, variants=True)
    assert val.study_workers(2, None) >= 1 and val.study_workers(2, 8) == 2
    one = val.run_study(*args, workers=1, **kwargs)
    two = val.run_study(*args, workers=2, **kwargs)
    assert list(two.reference) == list(positions)  # in the positions' order
    for name in positions:
        for m in val.METRICS:
            assert two.reference[name][1.0][m] == pytest.approx(
                one.reference[name][1.0][m], rel=1e-5
            )
            assert two.model[name][2][1.0][m] == pytest.approx(one.model[name][2][1.0][m], rel=1e-5)
        assert set(two.variants[name]) == set(val.VARIANTS)


def test_study_spawns_its_workers_when_other_threads_run(road):
    """With another Python thread alive (a dask client, say) the workers are spawned, not
    forked; the values are those of one process (tolerance as above)."""
    import threading

    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        positions = {"P": (0.002, 0.002), "Q": (0.004, 0.002)}
        kwargs = dict(window=0.004, max_approach=1.5e-4, approach_steps=30, variants=False)
        spawned = val.run_study(road, positions, (2,), (1.0,), workers=2, **kwargs)
    finally:
        stop.set()
    one = val.run_study(road, positions, (2,), (1.0,), workers=1, **kwargs)
    for name in positions:
        for m in val.METRICS:
            assert spawned.reference[name][1.0][m] == pytest.approx(
                one.reference[name][1.0][m], rel=1e-5
            )

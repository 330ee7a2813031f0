"""Integrity of rolling.nc and reference.nc on read (tyreroad.integrity): a real file passes, a
damaged one (NaN, negative force, non-monotone force-approach curve) is refused by its reader
with a DatasetError that names the variable and says how to recover."""

import numpy as np
import pytest

from tyreroad.contact.config import ContactConfig, RoadConfig, RollingConfig, SyntheticRoadConfig
from tyreroad.contact.reference.config import ReferenceConfig
from tyreroad.contact.reference.stage import compute_reference, read_reference
from tyreroad.contact.road.windows import load_road
from tyreroad.contact.solver.rolling import Wheel, memory_time, roll
from tyreroad.contact.solver.rolling_io import read_rolling, rolling_dataset
from tyreroad.errors import DatasetError
from tyreroad.ncio import write_dataset
from tyreroad.tread_model.config import GridConfig, TreadConfig
from tyreroad.tread_model.love import element_influence
from tyreroad.tread_model.timedomain import separable_zener_greens

A, DT = 1e-3, 1.0 / 25600.0


def _rewrite(ds, path, name, index, value):
    damaged = ds.copy(deep=True)
    damaged[name].values[index] = value
    write_dataset(damaged, path)
    return path


@pytest.fixture(scope="module")
def rolling_ds():
    """A short rolling run (Zener-like tread, rigid contact, flat strip) with force maps."""
    ny, nx = 8, 80
    static = element_influence(A * np.arange(-19, 20), A * np.arange(-(ny - 1), ny), A, 25e6, 0.48)
    g = separable_zener_greens(static, DT, 32, modulus_ratio=3.0, relaxation_time=2e-4)
    wheel = Wheel(speed=5.0, radius=0.1, crown_radius=0.1, start=0.02, load=10.0)
    result = roll(g, DT, np.zeros((ny, nx)), A, wheel, 40, formulation="rigid", frame_every=10)
    return rolling_dataset(result, memory_time(g, DT), RollingConfig(), {}, "")


@pytest.fixture(scope="module")
def reference_ds():
    """The reference stage on a 4 mm synthetic window (40 x 40 pixels), one pressure map."""
    synth = SyntheticRoadConfig(size=(0.008, 0.008), resolution=1e-4, cutoff_wavelength=3e-4)
    rc = RoadConfig(synthetic=synth, origin=(0.002, 0.002))
    return compute_reference(
        load_road(RoadConfig(synthetic=synth)),
        rc,
        GridConfig(element_size=1e-3, elements=(4, 4)),
        TreadConfig(),
        ContactConfig(max_approach=1e-4, approach_steps=4),
        ReferenceConfig(map_loads=(2.0,)),
    )


def test_a_real_rolling_file_passes_and_a_nan_poisoned_one_is_refused(rolling_ds, tmp_path):
    good = tmp_path / "rolling.nc"
    write_dataset(rolling_ds, good)
    assert read_rolling(good)["frame_offset"].size == 4  # 40 steps, a map every 10
    # frame_offset is optional in the schema: only the integrity check can catch it
    for name, index in (("frame_offset", 1), ("element_force", (2, 3, 4)), ("input_power", 5)):
        bad = _rewrite(rolling_ds, tmp_path / f"bad_{name}.nc", name, index, np.nan)
        with pytest.raises(DatasetError) as err:
            read_rolling(bad)
        assert name in err.value.problem and "NaN" in err.value.problem
        assert "recreate" in err.value.fix
        if name == "frame_offset":  # refused by the integrity check, which names the command
            assert "tyreroad roll" in err.value.fix


def test_a_real_reference_file_passes_and_damaged_ones_are_refused(reference_ds, tmp_path):
    good = tmp_path / "reference.nc"
    write_dataset(reference_ds, good)
    ds = read_reference(good)
    assert ds.sizes["step"] == 5 and float(ds["total_force"][-1]) > 0
    force = reference_ds["total_force"].values
    cases = {
        # NaN in an optional variable: only the integrity check can catch it
        "pressure NaN": ("pressure", (0, 20, 20), np.nan, "NaN"),
        "map_area NaN": ("map_area", 0, np.nan, "NaN"),
        "negative pixel force": ("element_force", (-1, 0, 0), -1.0, "negative"),
        # the last step's force below the one before it: the curve turns back
        "non-monotone curve": ("total_force", -1, 0.5 * force[-2], "not monotone"),
    }
    for label, (name, index, value, words) in cases.items():
        bad = _rewrite(reference_ds, tmp_path / f"{name}.nc", name, index, value)
        with pytest.raises(DatasetError) as err:
            read_reference(bad)
        assert name in err.value.problem and words in err.value.problem, label
        assert "tyreroad reference" in err.value.fix, label


def test_uncomputed_stiffness_is_not_an_integrity_problem(reference_ds):
    # [reference] stiffness = false writes NaN stiffness by design; inf is damage
    from tyreroad.integrity import reference_problems

    ds = reference_ds.copy(deep=True)
    ds["contact_stiffness"].values[:] = np.nan
    assert reference_problems(ds) == []
    ds["contact_stiffness"].values[1] = np.inf
    assert reference_problems(ds) == ["contact_stiffness holds inf value(s)"]


def test_a_reference_without_stiffness_reads_back(tmp_path):
    """``[reference] stiffness = false`` writes NaN stiffness ("not computed"); its own reader must
    accept that file (the generic finiteness check of required variables once refused it)."""
    synth = SyntheticRoadConfig(size=(0.008, 0.008), resolution=1e-4, cutoff_wavelength=3e-4)
    rc = RoadConfig(synthetic=synth, origin=(0.002, 0.002))
    ds = compute_reference(
        load_road(RoadConfig(synthetic=synth)),
        rc,
        GridConfig(element_size=1e-3, elements=(4, 4)),
        TreadConfig(),
        ContactConfig(max_approach=1e-4, approach_steps=2),
        ReferenceConfig(stiffness=False),
    )
    assert np.all(np.isnan(ds["contact_stiffness"].values))
    back = read_reference(write_dataset(ds, tmp_path / "reference.nc"))
    np.testing.assert_array_equal(back["total_force"].values, ds["total_force"].values)


def test_static_sum_telescopes_to_the_step_response_at_the_record_end():
    # g[j] dt = s((j+1) dt) - s(j dt) with s(t) = (1 - exp(-t/tau)) g_static: dt * sum_j g[j]
    # telescopes to s(Ng dt) = (1 - exp(-Ng dt / tau)) g_static exactly (round-off: 1e-14).
    # The same dt comes from the sampling_frequency attribute or from time[0] = dt.
    import xarray as xr

    from tyreroad.integrity import greens_problems, greens_time_step, static_sum

    static = element_influence(A * np.arange(-3, 4), A * np.arange(-3, 4), A, 25e6, 0.48)
    ng, tau = 16, 4 * DT
    s = 1.0 - np.exp(-DT * np.arange(ng + 1) / tau)
    g = (np.diff(s) / DT)[:, None, None] * static[None]
    ds = xr.Dataset(
        {
            "g": (("time", "offset_y", "offset_x"), g),
            "g_static": (("offset_y", "offset_x"), static),
        },
        coords={"time": DT * np.arange(1, ng + 1)},
        attrs={"sampling_frequency": 1.0 / DT},
    )
    expected = (1.0 - np.exp(-ng * DT / tau)) * static
    np.testing.assert_allclose(static_sum(ds), expected, rtol=1e-14)
    bare = ds.copy()
    bare.attrs = {}
    assert greens_time_step(bare) == pytest.approx(DT, rel=1e-15)
    np.testing.assert_allclose(static_sum(bare), expected, rtol=1e-14)
    assert static_sum(ds.drop_vars("g")) is None  # a static-only file
    # the record ends at exp(-4) = 1.8 % short of g_static: within the 5 % of the check; a
    # g_static rescaled by 10 % is not
    assert greens_problems(ds) == []
    ds["g_static"] = 1.1 * ds["g_static"]
    assert any("misses g_static" in p for p in greens_problems(ds))

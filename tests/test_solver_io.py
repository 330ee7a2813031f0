"""compute_contact / read_contact: contact.nc, compatibility checks, failures with partial output.
Greens- and springs-like datasets are built here from closed forms (Love's half-space kernel)."""

import numpy as np
import pytest
import xarray as xr

from tyreroad.contact.config import ContactConfig
from tyreroad.contact.interface.laws import LinearSprings, PowerLawSprings
from tyreroad.contact.solver.dataset import (
    CONTACT_VARIABLES,
    check_compatible,
    compute_contact,
    read_contact,
)
from tyreroad.errors import DatasetError, SolverError
from tyreroad.ncio import global_attrs, write_dataset
from tyreroad.schema import GREENS, SPRINGS
from tyreroad.tread_model.love import element_influence

A, E, NU, FS = 1e-3, 25e6, 0.48, 51200.0


def greens_like(n: int, ng: int = 8, q: float = 0.1) -> xr.Dataset:
    """Half-space static kernel x a geometric time kernel (sum of g dt = g_static)."""
    off = A * np.arange(-(n - 1), n)
    static = element_influence(off, off, A, E, NU)
    h = q ** np.arange(ng)
    g = (h / h.sum())[:, None, None] * static[None] * FS
    ds = xr.Dataset(
        {"g": GREENS.variable("g", g), "g_static": GREENS.variable("g_static", static)},
        coords={
            "time": GREENS.variable("time", np.arange(1, ng + 1) / FS),
            "offset_y": GREENS.variable("offset_y", off),
            "offset_x": GREENS.variable("offset_x", off),
        },
    )
    ds.attrs.update(global_attrs("greens", "[tread]\n"))
    ds.attrs.update(
        element_size=A,
        sampling_frequency=FS,
        thickness=0.01,
        poisson_ratio=NU,
        base="halfspace",
        youngs_modulus_static=E,
        density=1100.0,
    )
    return ds


def springs_like(n: int, seed: int = 0, k: float | None = None) -> xr.Dataset:
    """Matching-point heights of a rough window and, with ``k``, linear laws in table form
    (a full springs.nc); without ``k`` only what the rigid formulation reads."""
    rng = np.random.default_rng(seed)
    z = 5e-5 * rng.standard_normal((n, n))
    x = A * (np.arange(n) + 0.5)
    data = {"z_max": SPRINGS.variable("z_max", z)}
    if k is not None:
        s = np.linspace(0, 2e-4, 16)
        data["z_min"] = SPRINGS.variable("z_min", z - 3e-4)
        for name, values in (
            ("law_compression", s),
            ("law_force", k * s),
            ("law_stiffness", np.full(16, k)),
            ("law_area", A * A * s / s[-1]),
        ):
            data[name] = SPRINGS.variable(name, np.broadcast_to(values, (n, n, 16)).copy())
    ds = xr.Dataset(data, coords={"y": SPRINGS.variable("y", x), "x": SPRINGS.variable("x", x)})
    ds.attrs.update(global_attrs("springs", "[springs]\nmodulus_frequency = 0.0\n"))
    ds.attrs.update(
        element_size=A,
        thickness=0.01,
        poisson_ratio=NU,
        base="halfspace",
        youngs_modulus=E,
        representation="table",
        nx=n,
        ny=n,
    )
    return ds


LAW = PowerLawSprings(5e8)


def test_stand_in_datasets_pass_the_real_readers(tmp_path):
    """The stand-ins above are real greens.nc / springs.nc as far as the readers can tell, so the
    tests built on them exercise the files the stages write; a window without laws is not."""
    from tyreroad.contact.interface.springs import read_springs
    from tyreroad.tread_model.greens import read_greens

    write_dataset(greens_like(4), tmp_path / "greens.nc")
    write_dataset(springs_like(4, k=1e6), tmp_path / "springs.nc")
    write_dataset(springs_like(4), tmp_path / "heights.nc")
    check_compatible(read_greens(tmp_path / "greens.nc"), read_springs(tmp_path / "springs.nc"))
    with pytest.raises(DatasetError, match="lacks z_min, law_compression"):
        read_springs(tmp_path / "heights.nc")


def test_static_springs_dataset_and_round_trip(tmp_path):
    cfg = ContactConfig(max_approach=1e-4, approach_steps=10)
    ds = compute_contact(greens_like(6), springs_like(6), cfg, law=LAW)
    for name in CONTACT_VARIABLES + ("iterations", "residual", "saturated_elements"):
        assert name in ds and "units" in ds[name].attrs and "long_name" in ds[name].attrs
    assert ds.sizes["step"] == 11 and ds["element_force"].dims == ("step", "y", "x")
    assert ds.attrs["formulation"] == "springs" and ds.attrs["method"] == "static"
    assert ds.attrs["tyreroad_kind"] == "contact" and "max_approach" in ds.attrs["config"]
    assert "greens" in ds.attrs["input_sha256"] and "springs" in ds.attrs["input_sha256"]
    assert np.allclose(ds.total_force, ds.element_force.sum(("y", "x")), rtol=1e-12)
    assert np.array_equal(ds.active_elements, (ds.element_force > 0).sum(("y", "x")))
    assert ds.total_force[0] == 0 and np.all(np.diff(ds.total_force) > 0)
    path = write_dataset(ds, tmp_path / "contact.nc")
    back = read_contact(path)
    assert np.allclose(back.total_force, ds.total_force)


@pytest.mark.parametrize("formulation", ["springs", "rigid"])
def test_time_method_through_the_api_matches_static(formulation):
    # decaying kernel (0.1^j): Ng + 1 steps per approach reach the static state to ~1e-9;
    # tolerance 1e-6 relative (the issue's).
    greens, springs = greens_like(5), springs_like(5, seed=2)
    base = dict(formulation=formulation, max_approach=8e-5, approach_steps=8)
    still = compute_contact(greens, springs, ContactConfig(**base), law=LAW)
    timed = compute_contact(greens, springs, ContactConfig(method="time", **base), law=LAW)
    assert "time" in timed and "time" not in still
    f_s, f_t = still.total_force.values[1:], timed.total_force.values[1:]
    assert np.all(np.abs(f_t - f_s) <= 1e-6 * f_s)


def test_prescribed_history_is_written_per_time_step():
    cfg = ContactConfig(
        method="time",
        loading="history",
        history="harmonic",
        duration=2e-3,
        preload=5e-5,
        amplitude=1e-5,
        frequency=1000.0,
    )
    ds = compute_contact(greens_like(4), springs_like(4), cfg, law=LAW)
    assert ds.sizes["step"] == round(2e-3 * FS)
    assert np.allclose(np.diff(ds.time), 1 / FS)
    assert ds.attrs["loading"] == "history:harmonic"


def test_window_smaller_than_the_greens_offsets_uses_the_central_part():
    # greens for 8 x 8 elements, springs window 5 x 5: the same result as greens made for 5 x 5
    cfg = ContactConfig(max_approach=8e-5, approach_steps=4, formulation="rigid")
    small = compute_contact(greens_like(5), springs_like(5, seed=3), cfg)
    large = compute_contact(greens_like(8), springs_like(5, seed=3), cfg)
    assert np.allclose(small.total_force, large.total_force, rtol=1e-12)


def test_the_springs_laws_of_a_dataset_drive_the_solver():
    from tyreroad.contact.interface import laws as springs_mod

    springs = springs_like(5, seed=4, k=2e5)
    cfg = ContactConfig(max_approach=8e-5, approach_steps=4)
    from_file = compute_contact(greens_like(5), springs, cfg)
    assert isinstance(springs_mod.SpringLaws.from_dataset(springs), springs_mod.SpringLaws)
    linear = compute_contact(greens_like(5), springs, cfg, law=LinearSprings(2e5))
    assert np.allclose(from_file.total_force, linear.total_force, rtol=1e-10)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (("springs", "element_size", 1.1e-3), ["element size", "0.0011", "0.001"]),
        (("springs", "thickness", 0.008), ["thickness", "0.008", "0.01"]),
        (("springs", "poisson_ratio", 0.45), ["poisson_ratio", "0.45"]),
        (("springs", "base", "bonded"), ["base", "bonded", "halfspace"]),
        (("springs", "youngs_modulus", 30e6), ["30000000", "25000000"]),
    ],
)
def test_incompatible_datasets_are_explained(change, words):
    greens, springs = greens_like(4), springs_like(4)
    springs.attrs[change[1]] = change[2]
    with pytest.raises(DatasetError) as info:
        check_compatible(greens, springs)
    text = str(info.value)
    for word in words:
        assert word in text
    assert info.value.fix


def test_window_beyond_the_greens_offsets_is_explained():
    with pytest.raises(DatasetError, match="offsets") as info:
        check_compatible(greens_like(3), springs_like(4))
    assert "elements" in info.value.fix


def test_another_modulus_is_accepted_when_the_springs_say_so():
    springs = springs_like(4)
    springs.attrs["youngs_modulus"] = 40e6
    springs.attrs["modulus_frequency"] = 1000.0
    check_compatible(greens_like(4), springs)


def test_failure_raises_with_the_partial_dataset(tmp_path):
    cfg = ContactConfig(max_approach=1e-4, approach_steps=5, max_iterations=1)
    with pytest.raises(SolverError) as info:
        compute_contact(greens_like(5), springs_like(5), cfg, law=LAW)
    partial = info.value.partial
    assert isinstance(partial, xr.Dataset) and 1 <= partial.sizes["step"] < 6
    assert "residual" in info.value.problem and "step" in info.value.problem
    write_dataset(partial, tmp_path / "contact.partial.nc")  # a valid contact.nc


def test_read_contact_rejects_other_files(tmp_path):
    path = write_dataset(greens_like(3), tmp_path / "greens.nc")
    with pytest.raises(DatasetError, match="contact"):
        read_contact(path)


def test_springs_tables_feed_the_compiled_engine():
    # springs.nc's laws are one SpringLaws whose compiled evaluation equals its plain reference
    # (same formulas and order: bitwise), and a time-stepped run through the compiled engine
    # equals the Python reference path with the same linear law (1e-9: both converge to the
    # 1e-10 Newton tolerance)
    from tyreroad.contact.interface.laws import SpringLaws

    springs = springs_like(5, seed=4, k=2e5)
    laws = SpringLaws.from_dataset(springs)
    z = np.random.default_rng(0).uniform(-1e-5, 3e-4, 25)
    for a, b in zip(
        laws.evaluate_reference(z, np.arange(25)), laws.evaluate(z, np.arange(25)), strict=True
    ):
        assert np.array_equal(a, b)
    cfg = ContactConfig(method="time", max_approach=8e-5, approach_steps=3)
    fast = compute_contact(greens_like(5), springs, cfg)
    plain = compute_contact(greens_like(5), springs, cfg, law=LinearSprings(2e5))
    assert np.allclose(fast.total_force, plain.total_force, rtol=1e-9)


def test_saturation_note_names_the_first_saturated_step():
    import xarray as xr

    from tyreroad.contact.solver.dataset import saturation_note

    ds = xr.Dataset(
        {"saturated_elements": ("step", [0, 0, 3, 5]), "approach": ("step", [0, 1e-4, 2e-4, 3e-4])}
    )
    note = saturation_note(ds)
    assert note is not None and note.startswith("5 spring(s)") and "approach 200 um" in note
    assert saturation_note(ds.isel(step=[0, 1])) is None

"""Interfacial springs (contact.springs): discretisation, A(zeta) on analytic surfaces, the laws,
their representations, springs.nc and bad input.

Sources of the expected numbers: the geometry of the test surfaces (areas of level sets of a
pyramid, a cone and a sinusoid), the half-space flat punch k = 2 E* a (Barber, Elasticity) with the
small-a/h correction of contact.punch, and the paper's eqs. 34-36 (Andersson & Kropp 2008).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from oracles import plain

from tyreroad.contact.config import RoadConfig, SpringsConfig
from tyreroad.contact.interface import laws as interface_laws
from tyreroad.contact.interface import punch, springs
from tyreroad.contact.road.readers import road_dataarray
from tyreroad.errors import ConfigError, DatasetError, InputError
from tyreroad.ncio import write_dataset
from tyreroad.tread_model.config import GridConfig, TreadConfig

E, NU = 25e6, 0.48
E_STAR = E / (1 - NU**2)
TREAD = TreadConfig()  # the paper's tread: 10 mm, nu = 0.48, bonded, E(0 Hz) = 25 MPa


def make_road(z, dx):
    road = road_dataarray(z, dx)
    road.attrs["sha256"] = "0" * 64
    return road


def rough_road(n=160, dx=38e-6, seed=1, rms=1e-4):
    """A seeded random surface with a few-mm correlation (real-looking roughness)."""
    rng = np.random.default_rng(seed)
    white = rng.standard_normal((n, n))
    q = np.fft.fftfreq(n, dx)
    qq = np.hypot(q[:, None], q[None, :])
    spectrum = 1.0 / (1.0 + (qq * 1e-3) ** 2) ** 1.4  # roll-off at 1 mm, H ~ 0.4 beyond
    z = np.fft.ifft2(np.fft.fft2(white) * np.sqrt(spectrum)).real
    return make_road(z * rms / z.std(), dx)


def springs_of(road, nx, ny, size, origin=(0.0, 0.0), **cfg):
    return springs.compute_springs(
        road,
        RoadConfig(origin=origin),
        GridConfig(element_size=size, elements=(nx, ny)),
        TREAD,
        SpringsConfig(**cfg),
    )


# --- discretisation --------------------------------------------------------------------------
def test_discretise_assigns_samples_by_centre():
    """1 mm at 38 um is not a whole number of samples: 26 or 27 per axis by the centre rule,
    every sample of the window in exactly one element, areas L^2 / n."""
    dx = 38e-6
    n = 140
    z = np.random.default_rng(0).normal(size=(n, n)) * 1e-5
    road = make_road(z, dx)
    el = springs.discretise(road, (0.0, 0.0), 1e-3, (5, 5))
    assert set(np.unique(el.counts)) <= {26 * 26, 26 * 27, 27 * 27}
    centre = (np.arange(n) + 0.5) * dx
    inside = np.count_nonzero(centre < 5e-3)
    assert el.counts.sum() == inside**2
    np.testing.assert_allclose(el.sample_area * el.counts, 1e-6)
    # element (iy=1, ix=2) holds exactly the samples with centres in its box
    xc = (np.arange(n) + 0.5) * dx
    box = z[(xc >= 1e-3) & (xc < 2e-3)][:, (xc >= 2e-3) & (xc < 3e-3)]
    e = 1 * 5 + 2
    assert el.z_max[e] == box.max() and el.z_min[e] == box.min()
    assert el.counts[e] == box.size


# --- A(zeta) on analytic surfaces --------------------------------------------------------------
def element_area(z, dx, zeta):
    road = make_road(z, dx)
    el = springs.discretise(road, (0.0, 0.0), z.shape[1] * dx, (1, 1))
    depths = el.z_max[:, None] - el.heights
    return springs.contact_area(depths, np.atleast_2d(zeta), el.sample_area)[0]


def test_area_of_pyramid_grows_as_zeta_squared():
    """z = -c max(|x|, |y|): the level set above z_max - zeta is a square of side 2 zeta/c, so
    A = (2 zeta/c)^2 up to one sample row (the discrete count is exact: n1(zeta)^2 samples)."""
    n, dx, c = 101, 10e-6, 0.5
    x = (np.arange(n) - (n - 1) / 2) * dx
    z = -c * np.maximum(np.abs(x)[:, None], np.abs(x)[None, :])
    zeta = np.linspace(0.02, 0.9, 40) * c * x.max()
    area = element_area(z, dx, zeta)
    n1 = np.array([np.count_nonzero(c * np.abs(x) <= s + 1e-15) for s in zeta])
    np.testing.assert_allclose(area, (n * dx) ** 2 / n**2 * n1**2, rtol=1e-12)
    side = 2 * zeta / c
    assert np.all(np.abs(np.sqrt(area) - side) <= 1.01 * dx)  # within one sample
    slope = np.polyfit(np.log(zeta[10:]), np.log(area[10:]), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.03)


def test_area_of_cone():
    """z = -c rho: A = pi (zeta/c)^2; the sampled disc differs by its perimeter times ~dx/2."""
    n, dx, c = 201, 5e-6, 1.0
    x = (np.arange(n) - (n - 1) / 2) * dx
    rho = np.hypot(x[:, None], x[None, :])
    zeta = np.linspace(0.1, 0.95, 12) * c * x.max()
    area = element_area(-c * rho, dx, zeta)
    radius = zeta / c
    exact = np.pi * radius**2
    assert np.all(np.abs(area - exact) <= 2 * np.pi * radius * dx)


def test_area_of_flat_is_a_step():
    """A flat element is in full contact as soon as it is touched (H(0) = 1 in eq. 34)."""
    z = np.full((30, 30), 2e-4)
    area = element_area(z, 1e-3 / 30, np.array([0.0, 1e-9, 1e-6]))
    np.testing.assert_allclose(area, 1e-6)


def test_area_of_sinusoid():
    """z = a cos(2 pi x / L) across one period: the fraction above a - zeta is
    arccos(1 - zeta/a)/pi; the sampled fraction is within one sample column per level crossing
    (2 crossings: 2/n)."""
    n, a = 200, 1e-4
    dx = 1e-3 / n
    x = (np.arange(n) + 0.5) * dx
    z = np.broadcast_to(a * np.cos(2 * np.pi * x / 1e-3), (n, n)).copy()
    zmax = z.max()
    zeta = np.linspace(0.05, 1.9, 25) * a
    fraction = element_area(z, dx, zeta) / 1e-6
    exact = np.arccos(np.clip((zmax - zeta) / a, -1, 1)) / np.pi
    assert np.all(np.abs(fraction - exact) <= 2.0 / n)


# --- the laws ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rough():
    road = rough_road()
    ds = springs_of(road, 4, 4, 1e-3, origin=(0.5e-3, 0.5e-3))
    return road, ds


def test_exact_force_matches_plain_quadrature(rough):
    """element_laws (steps of A + the universal punch integral) vs the plain reference (adaptive
    quadrature of k between the steps), on three compressions of one element: < 1e-6."""
    road, ds = rough
    el = springs.discretise(road, (0.5e-3, 0.5e-3), 1e-3, (4, 4))
    e = 5
    zsat = float(el.z_max[e] - el.z_min[e])
    zeta = np.array([[0.03, 0.4, 0.9]]) * zsat
    one = dataclasses.replace(
        el, heights=el.heights[e : e + 1], counts=el.counts[e : e + 1], x=el.x[:1], y=el.y[:1]
    )
    law = springs.element_laws(one, zeta, E, NU, "bonded")
    for j in range(3):
        a, k, f = plain.element_law(el.heights[e], zeta[0, j], 1e-3, E, NU, "bonded")
        # abs=0: areas are ~1e-9 m2, where approx's absolute floor 1e-12 would pass anything
        assert law.area[0, j] == pytest.approx(a, rel=1e-12, abs=0)
        assert law.stiffness[0, j] == pytest.approx(k, rel=1e-12)
        # 1e-6: the trapezoid (400 per decade) of the punch integral R(lam)
        assert law.force[0, j] == pytest.approx(f, rel=1e-6)


def test_laws_monotone_continuous_and_zero_at_first_contact(rough):
    _, ds = rough
    laws = interface_laws.SpringLaws.from_dataset(ds)
    n_el = laws.saturation_compression.size
    s = np.linspace(-0.05, 1.2, 3001)
    for e in range(n_el):
        zeta = s * laws.saturation_compression[e]
        f, k = laws.evaluate(zeta, np.full(zeta.size, e))
        assert np.all(f[s <= 0] == 0) and np.all(k[s <= 0] == 0)
        assert np.all(np.diff(f[s > 0]) > 0)
        assert np.all(np.diff(k[s > 0]) >= 0)
        assert np.all(np.isfinite(f)) and np.all(np.isfinite(k))
        # k is dF/dzeta of the representation (what Newton needs): central differences with a
        # step of 1e-7 zeta_sat; 1e-5 covers the O(step) kinks of k at the law samples
        live = zeta[(s > 0.01) & (s < 1.1)]
        eps = 1e-7 * laws.saturation_compression[e]
        ix = np.full(live.size, e)
        fp, _ = laws.evaluate(live + eps, ix)
        fm, _ = laws.evaluate(live - eps, ix)
        np.testing.assert_allclose((fp - fm) / (2 * eps), laws.evaluate(live, ix)[1], rtol=1e-5)
    assert np.all(ds.law_force.values[..., 0] == 0)


def test_stiffness_grows_without_bound_towards_saturation(rough):
    """k ~ 1/h for the compressible layer: each decade closer to saturation raises k ~10x."""
    road, _ = rough
    el = springs.discretise(road, (0.5e-3, 0.5e-3), 1e-3, (4, 4))
    zsat = el.z_max - el.z_min
    h = np.array([1e-2, 1e-3, 1e-4])
    law = springs.element_laws(el, zsat[:, None] * (1 - h[None, :]), E, NU, "bonded")
    growth = law.stiffness[:, 1:] / law.stiffness[:, :-1]
    assert np.all(growth > 5)  # 10 in the oedometric limit; > 5 allows the last area step


def test_first_contact_is_the_half_space_punch(rough):
    """At zeta -> 0+ one sample touches: k = 2 E* r kappa(r/h) with r = sqrt(dA/pi) << h, i.e.
    the half-space punch (Barber) times 1 + c r/h (c from contact.punch)."""
    _, ds = rough
    a0 = ds.law_area.values[..., 0]
    r = np.sqrt(a0 / np.pi)
    k0 = ds.law_stiffness.values[..., 0]
    h = ds.saturation_compression.values
    c = punch.small_lambda_slope(NU)
    ratio = k0 / (2 * E_STAR * r)
    # kappa - 1 ~ c r/h is at most 0.055 on this road (measured): 0.2 only bounds the order of
    # magnitude; the series below is the sharp check
    assert np.all(ratio - 1 < 0.2)
    # kappa = 1 + c lam + (c lam)^2 + ...: second-order remainder < 2 (c lam)^2 (measured: at
    # most 1.02 (c lam)^2, i.e. the (c lam)^2 term itself)
    np.testing.assert_array_less(np.abs(ratio - 1 - c * r / h), 2 * (c * r / h) ** 2 + 1e-9)


def test_table_converges_to_the_exact_force(rough):
    """The table integrates k piecewise linearly: its force error at the samples shrinks like
    1/M^2 (measured 0.4 % at 64 samples on real-looking roads)."""
    road, ds = rough
    assert float(ds.table_error.max()) < 0.01
    fine = springs_of(road, 4, 4, 1e-3, origin=(0.5e-3, 0.5e-3), law_samples=256)
    assert float(fine.table_error.max()) < float(ds.table_error.max()) / 8


def test_polynomial_and_table_agree_where_the_fit_is_good(rough):
    """Paper's degree-10 polynomial on [0, 0.5 zeta_sat] vs the table force. Measured on 400
    elements of the dense-asphalt recipe: median/max deviation 0.9/5.5 % at 0.1 zeta_sat, 0.2/2 %
    at 0.3, 0.15/1.2 % at 0.5; tolerances 10 % and 3 % from those, medians 2 %. Beyond its range
    the polynomial continues linearly and misses the saturation stiffening (far below the table
    at 0.9 zeta_sat)."""
    road, ds = rough
    table = interface_laws.SpringLaws.from_dataset(ds)
    poly = interface_laws.SpringLaws.from_dataset(ds, "polynomial")
    idx = np.arange(table.saturation_compression.size)
    for frac, tol in ((0.1, 0.1), (0.3, 0.03), (0.5, 0.03)):
        ft, _ = table.evaluate(frac * table.saturation_compression, idx)
        fp, _ = poly.evaluate(frac * table.saturation_compression, idx)
        np.testing.assert_allclose(fp, ft, rtol=tol)
        assert np.median(np.abs(fp / ft - 1)) < 0.02
    ft, kt = table.evaluate(0.9 * table.saturation_compression, idx)
    fp, kp = poly.evaluate(0.9 * table.saturation_compression, idx)
    assert np.all(kp < 0.5 * kt)


def test_polynomial_oscillates_over_the_whole_law(rough):
    """Fitted up to near saturation, where k ~ 1/h, the polynomial rings: negative stiffness at
    small compressions, non-monotone force; springs.nc flags it (polynomial_monotone = 0)."""
    road, _ = rough
    ds = springs_of(road, 4, 4, 1e-3, origin=(0.5e-3, 0.5e-3), polynomial_range=0.98)
    poly = interface_laws.SpringLaws.from_dataset(ds, "polynomial")
    idx = np.arange(poly.saturation_compression.size)
    s = np.linspace(0.001, 0.3, 300)
    ks = np.stack([poly.evaluate(v * poly.saturation_compression, idx)[1] for v in s])
    assert np.mean(np.any(ks < 0, axis=0)) > 0.5
    assert np.mean(ds.polynomial_monotone.values == 0) > 0.5
    assert float(ds.polynomial_error.max()) > float(ds.table_error.max())


def test_flat_element_is_a_stiff_finite_spring():
    """z_max = z_min: saturation at once; the law uses FLAT_DEPTH (1 nm) and stays finite."""
    road = make_road(np.zeros((60, 60)), 1e-3 / 30)
    ds = springs_of(road, 2, 2, 1e-3)
    laws = interface_laws.SpringLaws.from_dataset(ds)
    f, k = laws.evaluate(np.array([1e-10, 1e-6]), np.array([0, 3]))
    assert np.all(np.isfinite(f)) and np.all(k > 1e3 * 2 * E_STAR * np.sqrt(1e-6 / np.pi))
    np.testing.assert_allclose(ds.law_area.values, 1e-6)


# --- springs.nc --------------------------------------------------------------------------------
def test_dataset_contract_and_round_trip(rough, tmp_path):
    _, ds = rough
    for name in ("z_max", "z_min", "law_compression", "law_force", "law_stiffness", "law_area"):
        assert name in ds and "units" in ds[name].attrs
    assert ds.law_compression.dims == ("y", "x", "law_sample")
    assert np.all(np.diff(ds.law_compression.values, axis=-1) > 0)
    np.testing.assert_allclose(ds.x.values, 0.5e-3 + (np.arange(4) + 0.5) * 1e-3)
    for key, value in dict(
        element_size=1e-3,
        thickness=0.01,
        poisson_ratio=0.48,
        base="bonded",
        youngs_modulus=25e6,
        representation="table",
        nx=4,
        ny=4,
    ).items():
        assert ds.attrs[key] == value
    assert "[springs]" in ds.attrs["config"] and "[tread.modulus]" in ds.attrs["config"]
    path = write_dataset(ds, tmp_path / "springs.nc")
    back = springs.read_springs(path)
    for name in ds.data_vars:
        np.testing.assert_array_equal(back[name].values, ds[name].values)
    zeta = np.linspace(0, 3e-4, 50)
    idx = np.arange(50) % 16
    np.testing.assert_array_equal(
        interface_laws.SpringLaws.from_dataset(back).evaluate(zeta, idx),
        interface_laws.SpringLaws.from_dataset(ds).evaluate(zeta, idx),
    )


def test_read_springs_rejects_other_files(tmp_path, rough):
    _, ds = rough
    with pytest.raises(InputError, match="no such file"):
        springs.read_springs(tmp_path / "absent.nc")
    other = ds.copy()
    other.attrs["tyreroad_kind"] = "contact"
    path = write_dataset(other, tmp_path / "contact.nc")
    with pytest.raises(DatasetError, match="expected a springs dataset"):
        springs.read_springs(path)


# --- bad input ---------------------------------------------------------------------------------
def test_bad_inputs_give_clear_errors():
    road = rough_road(n=60)  # 60 x 38 um = 2.28 mm
    with pytest.raises(InputError, match="element of .* is larger than the road scan"):
        springs_of(road, 1, 1, 3e-3)
    with pytest.raises(InputError, match="window .* is larger than the road scan"):
        springs_of(road, 3, 1, 1e-3)
    with pytest.raises(InputError, match="outside the road scan"):
        springs_of(road, 2, 2, 1e-3, origin=(0.5e-3, 0.0))
    with pytest.raises(InputError, match="outside the road scan"):
        springs_of(road, 1, 1, 1e-3, origin=(-1e-3, 0.0))
    coarse = make_road(np.zeros((6, 6)), 0.6e-3)
    with pytest.raises(InputError, match="coarse"):
        springs_of(coarse, 2, 2, 1e-3)
    z = rough_road(n=60).values.copy()
    z[:27, :27] = np.nan
    with pytest.raises(InputError, match="NaN"):
        springs_of(make_road(z, 38e-6), 2, 2, 1e-3)
    with pytest.raises(ConfigError, match="representation"):
        SpringsConfig.from_dict({"representation": "spline"})
    with pytest.raises(ConfigError, match="saturation_fraction"):
        SpringsConfig.from_dict({"saturation_fraction": 1.0})


def test_modulus_follows_the_tread():
    """The springs use the tread's E at 0 Hz; a constant-modulus tread gives that modulus."""
    road = rough_road(n=60)
    tread = TreadConfig.from_dict({"modulus": {"model": "constant", "youngs_modulus": 10e6}})
    ds = springs.compute_springs(
        road, RoadConfig(), GridConfig(element_size=1e-3, elements=(2, 2)), tread, SpringsConfig()
    )
    assert ds.attrs["youngs_modulus"] == 10e6
    ref = springs_of(road, 2, 2, 1e-3)
    # k is linear in E*: same nu, so the ratio is 10/25
    np.testing.assert_allclose(ds.law_stiffness.values, 0.4 * ref.law_stiffness.values, rtol=1e-12)


def test_chunked_laws_equal_one_pass(rough, monkeypatch):
    """Footprint-scale chunking (CHUNK elements at a time) gives the same laws."""
    road, _ = rough
    el = springs.discretise(road, (0.5e-3, 0.5e-3), 1e-3, (4, 4))
    zeta = (el.z_max - el.z_min)[:, None] * springs.compression_grid(16)[None, :] * 0.9
    whole = springs.element_laws(el, zeta, E, NU, "bonded")
    monkeypatch.setattr(springs, "CHUNK", 5)
    parts = springs.element_laws(el, zeta, E, NU, "bonded")
    for a, b in zip(dataclasses.astuple(whole), dataclasses.astuple(parts), strict=True):
        np.testing.assert_array_equal(a, b)


def test_modulus_at_a_frequency():
    """[springs] modulus_frequency > 0 takes |E| of the tread there (stiffer than at 0 Hz for the
    paper's Zener tread)."""
    road = rough_road(n=60)
    grid = GridConfig(element_size=1e-3, elements=(1, 1))
    ds = springs.compute_springs(
        road, RoadConfig(), grid, TREAD, SpringsConfig(modulus_frequency=5000.0)
    )
    assert 25e6 < ds.attrs["youngs_modulus"] < 75e6
    assert ds.attrs["modulus_frequency"] == 5000.0


def test_saturation_flag_is_the_end_of_the_law(rough):
    """SpringLaws.saturation (what the solver flags) = saturation_fraction * (z_max - z_min)."""
    _, ds = rough
    laws = interface_laws.SpringLaws.from_dataset(ds)
    np.testing.assert_allclose(laws.saturation, 0.98 * laws.saturation_compression, rtol=1e-12)
    np.testing.assert_allclose(
        laws.saturation_compression, (ds.z_max - ds.z_min).values.ravel(), rtol=1e-12
    )


def test_bench_cases_are_declared():
    from tyreroad.contact.interface.bench import CASES

    assert any(c.name == "springs.window_20x20" and c.target_seconds == 2.0 for c in CASES)


def test_window_on_sample_centres_keeps_every_sample():
    """Origin and element edges on sample centres (up to rounding): each such sample goes to the
    element on its right, none is lost; 1 mm = 25 samples of 40 um exactly."""
    dx = 40e-6
    road = make_road(np.random.default_rng(2).normal(size=(80, 80)) * 1e-5, dx)
    origin = (float(road.x[3]), float(road.y[3]))  # a centre, 3.5 dx from the scan's edge
    el = springs.discretise(road, origin, 1e-3, (2, 2))
    np.testing.assert_array_equal(el.counts, 625)


@pytest.mark.parametrize("representation", ["table", "polynomial"])
def test_vectorised_evaluate_equals_the_plain_reference(rough, representation):
    _, ds = rough
    laws = interface_laws.SpringLaws.from_dataset(ds, representation)
    rng = np.random.default_rng(5)
    idx = rng.integers(0, 16, 400)
    zeta = rng.uniform(-0.1, 1.1, 400) * laws.saturation_compression[idx]
    zeta[:16] = laws.compression[idx[:16], rng.integers(0, 64, 16)]  # on the samples exactly
    f, k = laws.evaluate(zeta, idx)
    f_ref, k_ref = laws.evaluate_reference(zeta, idx)
    # Horner vs power sums of the degree-10 polynomial; the table agrees to rounding. Measured
    # 1.7e-3 and 3e-3 of the old tolerances (rtol 1e-9): rtol 3e-11, 10x over the measured
    np.testing.assert_allclose(f, f_ref, rtol=3e-11, atol=1e-15)
    np.testing.assert_allclose(k, k_ref, rtol=3e-11, atol=1e-9)


def test_law_area_is_eq_34(rough):
    """law_area (by the offset searchsorted) equals the plain count of eq. 34."""
    road, ds = rough
    el = springs.discretise(road, (0.5e-3, 0.5e-3), 1e-3, (4, 4))
    zeta = ds.law_compression.values.reshape(16, -1)
    area = springs.contact_area(el.z_max[:, None] - el.heights, zeta, el.sample_area)
    np.testing.assert_array_equal(area, ds.law_area.values.reshape(16, -1))


def test_halfspace_tread_gives_the_boussinesq_law(rough):
    """base = 'halfspace': kappa = 1, so k = 2 E* sqrt(A/pi) exactly and no stiffening at
    saturation; F is then the plain sum of 2 E* r_eq over the steps of A (checked against the
    reference quadrature)."""
    road, _ = rough
    tread = TREAD.replace(base="halfspace")
    ds = springs.compute_springs(
        road,
        RoadConfig(origin=(0.5e-3, 0.5e-3)),
        GridConfig(element_size=1e-3, elements=(2, 2)),
        tread,
        SpringsConfig(),
    )
    k = ds.law_stiffness.values
    np.testing.assert_allclose(k, 2 * E_STAR * np.sqrt(ds.law_area.values / np.pi), rtol=1e-13)
    el = springs.discretise(road, (0.5e-3, 0.5e-3), 1e-3, (2, 2))
    zeta = float(ds.law_compression.values[0, 0, 40])
    _, _, f = plain.element_law(el.heights[0], zeta, 1e-3, E, NU, "halfspace")
    assert float(ds.law_force_exact.values[0, 0, 40]) == pytest.approx(f, rel=1e-9)


def test_relative_modulus_table_file_is_taken_from_base_dir(tmp_path, monkeypatch):
    """A relative [tread.modulus] table_file resolves against ``base_dir`` (the config's folder,
    not the working directory), and its sha256 goes into springs.nc's input_sha256."""
    from tyreroad.ncio import input_hashes, sha256_file
    from tyreroad.tread_model.config import ModulusConfig
    from tyreroad.tread_model.modulus import ZenerModulus, modulus_from_config

    freq = np.logspace(0, 5, 16)
    e = ZenerModulus(25e6, 75e6, 6.217e-6)(2 * np.pi * freq)  # the paper's tread as a table
    table = tmp_path / "master.csv"
    table.write_text(
        "f,E1,E2\n"
        + "".join(
            f"{f:.17g},{a:.17g},{b:.17g}\n" for f, a, b in zip(freq, e.real, e.imag, strict=True)
        )
    )
    monkeypatch.chdir(tmp_path.parent)  # master.csv is not in the working directory
    mod = ModulusConfig(model="table", table_file="master.csv")
    tread = dataclasses.replace(TREAD, modulus=mod)
    args = (
        rough_road(n=60),
        RoadConfig(),
        GridConfig(element_size=1e-3, elements=(2, 2)),
        tread,
        SpringsConfig(),
    )
    with pytest.raises(InputError, match="not found"):
        springs.compute_springs(*args)  # without base_dir: relative to the cwd, absent there
    ds = springs.compute_springs(*args, base_dir=tmp_path)
    assert ds.attrs["youngs_modulus"] == modulus_from_config(mod.resolve_paths(tmp_path)).static
    hashes = input_hashes(ds)
    assert hashes["modulus_table"] == sha256_file(table)
    assert hashes["road"] == "0" * 64


def test_element_of_drop_outs_is_refused_even_when_filled():
    """An element whose samples were (nearly) all drop-outs is an error (issue 3), although the
    road's Laplace fill has given it heights: the ``missing`` coordinate remembers the hole."""
    from tyreroad.contact.road.cleaning import clean_road

    raw = rough_road(n=160)  # 6.08 mm: 4 x 4 elements of 1 mm from (0.5, 0.5) mm
    z = raw.values.copy()
    # element (iy=1, ix=2) spans x in [2.5, 3.5) mm, y in [1.5, 2.5) mm: the samples with
    # centres (i + 1/2) 38 um there are columns 66..91 and rows 39..65
    z[39:66, 66:92] = np.nan
    # the window loses 27 * 26 of ~16 * 26.3^2 samples (6 %): allowed by a 10 % window limit
    cfg = RoadConfig(origin=(0.5e-3, 0.5e-3), max_missing_fraction=0.1)
    road = clean_road(raw.copy(data=z), cfg)
    assert np.isfinite(road.values).all() and int(road["missing"].sum()) == 27 * 26
    grid = GridConfig(element_size=1e-3, elements=(4, 4))
    with pytest.raises(InputError, match=r"\(iy=1, ix=2\) at x = 0\.003 m, y = 0\.002 m") as err:
        springs.compute_springs(road, cfg, grid, TREAD, SpringsConfig())
    assert "100%" in str(err.value) and "origin" in err.value.fix
    # a hole of 40 % of the element (under the 50 % threshold) is interpolated and accepted
    z = raw.values.copy()
    z[39:66, 66:76] = np.nan  # 10 of 26 columns
    road = clean_road(raw.copy(data=z), cfg)
    ds = springs.compute_springs(road, cfg, grid, TREAD, SpringsConfig())
    assert np.isfinite(ds.law_force.values).all()

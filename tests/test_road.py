"""Reading, cleaning and loading roads; the contact window; bad input (issue 3, Roads)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from SurfaceTopography import Topography

from tyreroad.contact.config import RoadConfig, SyntheticRoadConfig
from tyreroad.contact.road import cleaning, describe, readers, windows
from tyreroad.contact.road.synthetic import save_road_netcdf
from tyreroad.errors import ConfigError, InputError
from tyreroad.pipeline.cli import main as cli_main

DX = 40e-6


def _heights(ny=24, nx=32, seed=0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((ny, nx)) * 2e-4  # [m], road-like rms


# ------------------------------------------------------------------------------------------------
# Areal formats through SurfaceTopography, round trip through our netCDF
# ------------------------------------------------------------------------------------------------
WRITERS = {
    # name: (suffix, writer(topography, path), height tolerance relative to max |z|)
    "x3p": (".x3p", lambda t, p: t.to_x3p(p), 0.0),  # float64 in the file
    "gwy": (".gwy", lambda t, p: t.to_gwy(p), 0.0),  # float64
    "st-netcdf": (".nc", lambda t, p: t.to_netcdf(p), 0.0),  # SurfaceTopography's own schema
    "matrix": (".txt", lambda t, p: t.to_matrix(p), 0.0),  # %.18e text: exact
}


@pytest.mark.parametrize("fmt", sorted(WRITERS))
@pytest.mark.parametrize("unit", ["m", "mm", "um"])
def test_areal_formats_round_trip_through_netcdf(tmp_path, fmt, unit):
    suffix, write, _tol = WRITERS[fmt]
    z = _heights()
    z[3, 5] = np.nan  # a drop-out
    f = {"m": 1.0, "mm": 1e3, "um": 1e6}[unit]
    ny, nx = z.shape
    topo = Topography(np.ma.masked_invalid(z.T * f), (nx * DX * f, ny * DX * f), unit=unit)
    path = tmp_path / f"scan{suffix}"
    write(topo, str(path))
    road = readers.read_road(path)
    assert road.dims == ("y", "x") and road.shape == z.shape
    assert road.attrs["resolution_x"] == pytest.approx(DX, rel=1e-7)  # ST netCDF: float32 sizes
    assert road.attrs["resolution_y"] == pytest.approx(DX, rel=1e-7)
    assert int(np.isnan(road.values).sum()) == 1 and np.isnan(road.values[3, 5])
    # unit conversion by a power of ten: a few ulp
    np.testing.assert_allclose(road.values, z, rtol=1e-14, atol=0)
    # ... and through our netCDF (float32 when NaN are present: 6e-8 relative)
    nc = save_road_netcdf(road, tmp_path / "road.nc")
    back = readers.read_road(nc)
    assert back.attrs["format"] == "netcdf (tyreroad road)"
    np.testing.assert_allclose(back.values, z, rtol=1e-7)
    np.testing.assert_allclose(back.x.values, road.x.values, rtol=1e-12)


def test_sdf_ascii_written_by_hand(tmp_path):
    # No SurfaceTopography writer exists for SDF; this file follows the ISO 25178-71 ASCII
    # layout (header, '*', NumProfiles rows of NumPoints heights, '*'; lengths in m, heights
    # times Zscale) with one 'BAD' drop-out. Heights are written with 13 digits: 1e-12 rel.
    z = _heights(5, 7)
    header = [
        "aISO-1.0", "ManufacID = tyreroad", "CreateDate = 010120261200",
        "ModDate = 010120261200", "NumPoints = 7", "NumProfiles = 5", "Xscale = 4.0E-05",
        "Yscale = 5.0E-05", "Zscale = 1.0E-06", "Zresolution = -1", "Compression = 0",
        "DataType = 7", "CheckType = 0", "*",
    ]  # fmt: skip
    rows = [
        " ".join("BAD" if (i, j) == (2, 3) else f"{z[i, j] * 1e6:.12e}" for j in range(7))
        for i in range(5)
    ]
    path = tmp_path / "scan.sdf"
    path.write_text("\n".join([*header, *rows, "*", ""]))
    road = readers.read_road(path)
    assert road.attrs["format"] == "sdf"
    assert road.attrs["resolution_x"] == pytest.approx(4e-5)
    assert road.attrs["resolution_y"] == pytest.approx(5e-5)
    assert np.argwhere(np.isnan(road.values)).tolist() == [[2, 3]]
    ok = np.isfinite(road.values)
    np.testing.assert_allclose(road.values[ok], z[ok], rtol=1e-12)


def test_areal_wrong_unit_in_file(tmp_path):
    z = _heights() * 1e6  # um numbers ...
    ny, nx = z.shape
    topo = Topography(z.T, (nx * 40.0, ny * 40.0), unit="m")  # ... labelled as metres
    path = tmp_path / "bad.x3p"
    topo.to_x3p(str(path))
    with pytest.raises(InputError, match="rms height .*unit stated in the file") as err:
        readers.read_road(path, units="um")  # the file's unit wins: the argument cannot rescue it
    assert "correct the unit in the file" in err.value.fix


def test_npy_needs_units_and_resolution(tmp_path):
    from SurfaceTopography.IO.NPY import save_npy

    z = _heights()
    path = tmp_path / "scan.npy"
    save_npy(str(path), Topography(z.T * 1e6, (1.0, 1.0), unit="um"))
    with pytest.raises(InputError, match="does not say its unit"):
        readers.read_road(path)
    with pytest.raises(InputError, match="lateral size"):
        readers.read_road(path, units="um")
    road = readers.read_road(path, units="um", resolution=DX)
    np.testing.assert_allclose(road.values, z, rtol=1e-14)
    assert road.attrs["resolution_x"] == pytest.approx(DX)
    assert road.attrs["units_from"] == "argument"


def test_plain_text_matrix_without_header(tmp_path):
    z = _heights(10, 12)
    path = tmp_path / "plain.txt"
    np.savetxt(path, z * 1e3)  # rows along x, in mm, no header
    road = readers.read_road(path, units="mm", resolution=DX)
    np.testing.assert_allclose(road.values, z, rtol=1e-14)
    with pytest.raises(InputError, match="unit"):
        readers.read_road(path)


def test_own_netcdf_schema_packed(tmp_path):
    z = _heights()
    road = readers.road_dataarray(z, DX, 2 * DX)
    path = save_road_netcdf(road, tmp_path / "r.nc", packed=True)
    back = readers.read_road(path)
    step = np.abs(z).max() / 32000
    assert np.abs(back.values - z).max() <= 0.5 * step * (1 + 1e-9)
    assert back.attrs["resolution_y"] == pytest.approx(2 * DX)
    assert back.attrs["sha256"] and back.attrs["source_file"].endswith("r.nc")


def test_unreadable_file(tmp_path):
    path = tmp_path / "junk.sur"
    path.write_bytes(b"\x00\x01garbage")
    with pytest.raises(InputError, match="not a readable road scan"):
        readers.read_road(path)
    with pytest.raises(InputError, match="no such road file"):
        readers.read_road(tmp_path / "absent.x3p")


@pytest.mark.parametrize("suffix", [".x3p", ".sdf", ".opd", ".sur"])
def test_garbage_with_a_known_suffix_is_refused(tmp_path, suffix):
    # 5000 random bytes: SurfaceTopography's detection tries every reader and the raw NASA SRTM
    # (hgt) reader accepts them; with a unit and a spacing given, the int16 "heights" (rms
    # ~19 mm read as um) pass the plausibility check, so only the suffix check refuses them.
    path = tmp_path / f"scan{suffix}"
    path.write_bytes(np.random.default_rng(0).bytes(5000))
    with pytest.raises(InputError, match=rf"named \{suffix} but its content is not") as err:
        readers.read_road(path, units="um", resolution=DX)
    assert str(path) in str(err.value) and "detected it as 'hgt'" in str(err.value)
    assert "re-export" in err.value.fix


def test_suffix_formats_come_from_the_readers():
    table = readers._formats_of_suffix()
    assert table[".x3p"] == {"x3p"} and table[".sdf"] == {"sdf"} and table[".opd"] == {"opd"}
    assert {"asc", "xyz"} <= table[".csv"] and {"asc", "metropro"} <= table[".dat"]


@pytest.mark.parametrize("kind", ["greens", "springs", "contact"])
def test_tyreroad_datasets_are_not_roads(tmp_path, kind):
    import xarray as xr

    from tyreroad.ncio import global_attrs, var_attrs, write_dataset

    ds = xr.Dataset({"z_max": (("y", "x"), np.zeros((2, 2)), var_attrs("m", "some variable"))})
    ds.attrs.update(global_attrs(kind, ""))
    path = write_dataset(ds, tmp_path / f"{kind}.nc")
    with pytest.raises(InputError, match=f"this is a tyreroad {kind} dataset .*not a road"):
        readers.read_road(path)
    renamed = tmp_path / f"{kind}.x3p"  # found by content, not by name
    path.rename(renamed)
    with pytest.raises(InputError, match=f"tyreroad {kind} dataset"):
        readers.read_road(renamed)


def test_a_directory_is_not_a_road(tmp_path, capsys):
    with pytest.raises(InputError, match="is a directory"):
        readers.read_road(tmp_path)
    assert cli_main(["road", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is a directory" in err and "no such road file" not in err


# ------------------------------------------------------------------------------------------------
# Profiles
# ------------------------------------------------------------------------------------------------
def test_profile_csv_with_dropouts(tmp_path):
    # 12 samples at 0.5 mm: two empty fields, one NaN, one "-" and one missing row (x = 3.0)
    # -> 5 missing samples of 12.
    rows = ["distance [mm],height (um)"]
    heights = {}
    for i in range(12):
        x = 0.5 * i
        h = 100 * np.sin(i)
        heights[i] = h
        if i == 6:
            continue  # missing row
        field = {2: "", 4: "NaN", 7: "", 9: "-"}.get(i, f"{h:.6f}")
        rows.append(f"{x:.1f},{field}")
    path = tmp_path / "prof.csv"
    path.write_text("\n".join(rows) + "\n")
    road = readers.read_road(path)
    assert road.attrs["kind"] == "profile" and road.shape == (1, 12)
    z = road.values[0]
    assert int(np.isnan(z).sum()) == 5
    assert np.flatnonzero(np.isnan(z)).tolist() == [2, 4, 6, 7, 9]
    assert road.attrs["resolution_x"] == pytest.approx(0.5e-3)
    assert z[1] == pytest.approx(heights[1] * 1e-6, rel=1e-6)  # um -> m
    info = describe.describe_road(path)
    assert info["missing"] == 5 and info["missing_fraction"] == pytest.approx(5 / 12)
    assert info["ny"] == 1 and info["dy"] is None


def test_profile_whitespace_units_from_comment_or_argument(tmp_path):
    x = np.arange(50) * 0.1
    z = np.cos(x) * 0.2
    path = tmp_path / "p.txt"
    np.savetxt(path, np.column_stack([x, z]), header="units: mm\nx z")
    road = readers.read_road(path)
    np.testing.assert_allclose(road.values[0], z * 1e-3)
    path2 = tmp_path / "p2.dat"
    np.savetxt(path2, np.column_stack([x, z]))
    with pytest.raises(InputError, match="does not give the unit"):
        readers.read_road(path2)
    assert readers.read_road(path2, units="mm").attrs["units_from"] == "argument"


@pytest.mark.parametrize(
    "header",
    ["distance (mm)  height (um)", "# x [mm] z [um]", "x_mm\tz_um", "x [mm];z [um]"],
)
def test_profile_header_units(tmp_path, header):
    delim = {"x_mm\tz_um": "\t", "x [mm];z [um]": ";"}.get(header, "  ")
    body = [f"{0.1 * i:.1f}{delim}{50 * np.cos(i):.5f}" for i in range(40)]
    if delim == ";":  # decimal comma, as such files are often written
        body = [line.replace(".", ",") for line in body]
    path = tmp_path / "p.txt"
    path.write_text("\n".join([header, *body]) + "\n")
    road = readers.read_road(path)
    assert road.attrs["resolution_x"] == pytest.approx(1e-4)
    np.testing.assert_allclose(road.values[0], 50e-6 * np.cos(np.arange(40)), atol=1e-11)


def test_describe_long_profile_uses_iso_baselines(tmp_path):
    # A 250 mm laser profile at 0.5 mm: two whole 100 mm baselines (the last 50 mm unused).
    # A cosine of 10 mm wavelength, symmetric about each baseline's centre (crests half a
    # sample from the nearest samples), has MPD = A cos(pi dx / lambda) (see test_texture).
    dx, lam, a = 0.5e-3, 10e-3, 0.4e-3
    i = np.arange(500)
    t = (i % 200) - 99.5
    z = a * np.cos(2 * np.pi * t * dx / lam)
    path = tmp_path / "laser.csv"
    lines = ["x [m],z [m]"] + [f"{k * dx:.6f},{v:.9e}" for k, v in zip(i, z, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    info = describe.describe_road(path)
    assert info["mpd_baseline"] == pytest.approx(0.1)
    assert info["mpd_baselines"] == 2 and info["mpd_note"].startswith("100 mm")
    assert info["mpd"] == pytest.approx(a * np.cos(np.pi * dx / lam), rel=1e-8)  # 9-digit file
    assert 10e-3 in info["ltx_wavelength"]
    assert info["ltx_wavelength"][int(np.argmax(info["ltx_level"]))] == pytest.approx(10e-3)


def test_irregular_profile_is_interpolated(tmp_path):
    # jittered positions (+/- 30 % of the spacing): linear interpolation onto the median spacing
    # reproduces a linear profile exactly, up to the file's 9 decimals of mm (5e-13 m)
    rng = np.random.default_rng(2)
    x = np.cumsum(0.1 * (1 + 0.6 * (rng.random(300) - 0.5)))  # mm
    z = 0.02 * x - 1.0  # mm
    path = tmp_path / "irregular.csv"
    rows = [f"{a:.9f},{b:.9f}" for a, b in zip(x, z, strict=True)]
    path.write_text("x [mm],z [mm]\n" + "\n".join(rows) + "\n")
    road = readers.read_road(path)
    dx = road.attrs["resolution_x"]
    assert dx == pytest.approx(np.median(np.diff(x)) * 1e-3)
    grid = x[0] * 1e-3 + dx * np.arange(road.sizes["x"])
    np.testing.assert_allclose(road.x.values, grid, atol=1e-12)  # the file's distances are kept
    np.testing.assert_allclose(road.values[0], 0.02 * grid - 1e-3, rtol=0, atol=1e-12)


def test_profile_non_increasing_distance(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("x [mm],z [mm]\n0.0,0.1\n0.5,0.2\n0.5,0.1\n1.0,0.0\n")
    with pytest.raises(InputError, match="does not increase at sample 3"):
        readers.read_road(path)


def test_units_plausibility(tmp_path):
    x = np.arange(200) * 0.1  # mm
    z = np.sin(x) * 0.5  # mm
    path = tmp_path / "p.csv"
    np.savetxt(path, np.column_stack([x, z]), delimiter=",", header="x,z", comments="")
    with pytest.raises(InputError, match="rms height .* read as m"):
        readers.read_road(path, units="m")  # heights of 0.35 "m" rms
    path.write_text(
        "x [m],z [mm]\n" + "\n".join(f"{a:.1f},{b:.4f}" for a, b in zip(x, z, strict=True))
    )
    with pytest.raises(InputError, match="coarser than 5 mm"):
        readers.read_road(path)  # 0.1 "m" spacing
    path.write_text(
        "x [mm],z [nm]\n" + "\n".join(f"{a:.1f},{b:.4f}" for a, b in zip(x, z, strict=True))
    )
    with pytest.raises(InputError, match="implausibly small"):
        readers.read_road(path)
    # heights written in um, read in the unit given (mm): the message names mm, not m
    path.write_text(
        "x [mm],z\n" + "\n".join(f"{a:.1f},{b * 1e3:.4f}" for a, b in zip(x, z, strict=True))
    )
    with pytest.raises(InputError, match="read as mm .*--units.*probably in um") as err:
        readers.read_road(path, units="mm")
    assert "read as m " not in str(err.value) and "--units um" in err.value.fix
    path.write_text("x [furlong],z [mm]\n0,1\n1,2\n")
    with pytest.raises(InputError, match="does not give the unit"):
        readers.read_road(path)  # an unknown bracketed unit is no unit; the fix names the choices


def test_profile_extrusion_in_load_road(tmp_path):
    x = np.arange(400) * 0.05
    z = 0.3 * np.sin(2 * np.pi * x / 4.0)
    path = tmp_path / "p.csv"
    np.savetxt(path, np.column_stack([x, z]), delimiter=",", header="x_mm,z_mm", comments="")
    road = windows.load_road(RoadConfig(file="p.csv", profile_width=0.01, detrend="none"), tmp_path)
    assert road.shape == (200, 400)  # 10 mm / 0.05 mm rows
    np.testing.assert_array_equal(road.values[0], road.values[-1])  # no transverse roughness
    np.testing.assert_allclose(road.values[0], z * 1e-3)
    assert road.attrs["kind"] == "profile (extruded)"
    windows.check_window(road, (0.0, 0.0), (0.01, 0.01), element_size=1e-3)


# ------------------------------------------------------------------------------------------------
# Cleaning
# ------------------------------------------------------------------------------------------------
def test_fill_missing_reproduces_harmonic_fields():
    # Linear functions satisfy the discrete Laplace equation, so interior holes in a plane are
    # filled exactly (to the sparse solver's rounding, 1e-12 relative).
    ny, nx = 30, 40
    yy, xx = np.mgrid[0:ny, 0:nx]
    plane = 1e-4 * (0.3 + 0.02 * xx - 0.05 * yy)
    z = plane.copy()
    z[5:12, 8:20] = np.nan
    z[20, 30] = np.nan
    z[25:27, 2:4] = np.nan
    np.testing.assert_allclose(cleaning.fill_missing(z), plane, rtol=1e-12, atol=1e-18)


def test_fill_missing_profile_is_linear_interpolation():
    z = np.array([[0.0, np.nan, np.nan, 3.0, np.nan]])
    np.testing.assert_allclose(cleaning.fill_missing(z), [[0.0, 1.0, 2.0, 3.0, 3.0]])


def test_despike_finds_spikes():
    z = _heights(40, 40, seed=2) * 0.05
    spikes = [(5, 5), (20, 31), (33, 8)]
    dirty = z.copy()
    for iy, ix in spikes:
        dirty[iy, ix] += 5e-3  # 500 local standard deviations
    out, n = cleaning.despike(dirty, threshold=6.0)
    assert n == len(spikes)
    assert all(np.isnan(out[s]) for s in spikes)


def test_detrend_modes():
    ny, nx = 20, 30
    yy, xx = np.mgrid[0:ny, 0:nx] * DX
    rough = _heights(ny, nx, seed=4)
    tilted = rough + 0.01 * xx - 0.02 * yy + 1e-3
    plane_removed = cleaning.detrend(tilted, "plane", DX, DX)
    # rounding of heights carrying the 1 mm offset: eps * 1e-3 m = 2e-19 m; measured 1.7e-20 and
    # 5e-20 m: atol 1e-18 m here and below (was 1e-15)
    np.testing.assert_allclose(plane_removed, cleaning.detrend(rough, "plane", DX, DX), atol=1e-18)
    # the complete-grid shortcut agrees with a plain least-squares fit (rounding)
    a = np.column_stack([np.ones(xx.size), xx.ravel(), yy.ravel()])
    coef = np.linalg.lstsq(a, tilted.ravel(), rcond=None)[0]
    np.testing.assert_allclose(plane_removed, tilted - (a @ coef).reshape(ny, nx), atol=1e-18)
    holed = tilted.copy()
    holed[3, 4] = np.nan  # takes the general (masked least-squares) path
    np.testing.assert_allclose(
        cleaning.detrend(holed, "plane", DX, DX)[0], plane_removed[0], atol=2e-6
    )
    lines = cleaning.detrend(tilted, "line", DX, DX)
    assert np.allclose(lines.mean(axis=1), 0.0, atol=1e-15)
    assert cleaning.detrend(tilted, "mean").mean() == pytest.approx(0.0, abs=1e-18)  # 1.5e-20
    np.testing.assert_array_equal(cleaning.detrend(tilted, "none"), tilted)


# ------------------------------------------------------------------------------------------------
# load_road, check_window, describe_road
# ------------------------------------------------------------------------------------------------
def _road_file(tmp_path, z, name="r.nc", dx=DX):
    return save_road_netcdf(readers.road_dataarray(z, dx), tmp_path / name, packed=False)


def test_load_road_fills_and_records_missing(tmp_path):
    z = _heights(100, 100)
    z[10:14, 10:14] = np.nan  # 16 drop-outs in the lower-left
    _road_file(tmp_path, z)
    road = windows.load_road(RoadConfig(file="r.nc", detrend="none"), tmp_path)
    assert np.all(np.isfinite(road.values))
    assert road.attrs["missing_samples"] == 16 and int(road["missing"].sum()) == 16
    np.testing.assert_allclose(road.values[~road["missing"].values], z[np.isfinite(z)], rtol=1e-7)
    # a 1.6 mm window containing the hole: 16 of 1600 = 1 %: fine at 5 %, refused at 0.5 %
    windows.check_window(road, (0.0, 0.0), (1.6e-3, 1.6e-3))
    with pytest.raises(InputError, match=r"16 of 1600 samples .* max_missing_fraction"):
        windows.check_window(road, (0.0, 0.0), (1.6e-3, 1.6e-3), max_missing_fraction=0.005)
    # the same limit from the config
    strict = windows.load_road(RoadConfig(file="r.nc", max_missing_fraction=0.001), tmp_path)
    with pytest.raises(InputError, match="missing in the scan"):
        windows.check_window(strict, (0.0, 0.0), (1.6e-3, 1.6e-3))
    # windows away from the hole are clean
    windows.check_window(strict, (2e-3, 2e-3), (1.6e-3, 1.6e-3))


def test_load_road_despikes_and_fills(tmp_path):
    z = _heights(60, 60, seed=9) * 0.05
    spikes = [(10, 10), (30, 41), (50, 5)]
    dirty = z.copy()
    for s in spikes:
        dirty[s] -= 4e-3  # downward spikes (dust-free drop-in of the laser)
    _road_file(tmp_path, dirty)
    road = windows.load_road(RoadConfig(file="r.nc", despike=6.0, detrend="none"), tmp_path)
    assert road.attrs["despiked"] == 3 and road.attrs["missing_samples"] == 3
    assert all(road["missing"].values[s] for s in spikes)
    # the Laplace fill of a single sample is the mean of its 4 neighbours: well inside the
    # local height range (rms 1e-5 m here), far from the 4 mm spike
    assert np.all(np.abs(road.values - z) < 1e-4)


def test_descending_netcdf_coordinates(tmp_path):
    z = _heights(6, 8)
    road = readers.road_dataarray(z, DX)
    flipped = road.isel(y=slice(None, None, -1))
    path = save_road_netcdf(flipped, tmp_path / "flip.nc", packed=False)
    back = readers.read_road(path)
    np.testing.assert_allclose(back.values, z, rtol=1e-7)
    assert np.all(np.diff(back.y.values) > 0)


def test_window_slices_and_bad_windows(tmp_path):
    road = readers.road_dataarray(np.zeros((100, 100)), DX)  # 4 mm x 4 mm
    sy, sx = windows.window_slices(road, (0.0, 0.0), (2e-3, 2e-3))
    assert (sy, sx) == (slice(0, 50), slice(0, 50))
    sy2, sx2 = windows.window_slices(road, (2e-3, 0.0), (2e-3, 2e-3))
    assert sx2 == slice(50, 100)  # side by side: no shared sample
    with pytest.raises(InputError, match="outside the road scan"):
        windows.check_window(road, (3e-3, 0.0), (2e-3, 2e-3))
    with pytest.raises(InputError, match="outside the road scan"):
        windows.check_window(road, (0.0, -1e-4), (2e-3, 2e-3))
    with pytest.raises(InputError, match="too coarse"):
        windows.check_window(road, (0.0, 0.0), (2e-3, 2e-3), element_size=6e-5)
    nan_road = road.copy(data=np.full((100, 100), np.nan))
    with pytest.raises(InputError, match="NaN"):
        windows.check_window(nan_road, (0.0, 0.0), (1e-3, 1e-3))


def test_load_road_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="both 'file'"):
        windows.load_road(RoadConfig(file="x.nc", synthetic=SyntheticRoadConfig()), tmp_path)
    with pytest.raises(InputError, match="no such road file"):
        windows.load_road(RoadConfig(file="absent.nc"), tmp_path)
    z = np.full((10, 10), np.nan)
    _road_file(tmp_path, z, "allnan.nc")
    with pytest.raises(InputError, match="every sample is missing"):
        windows.load_road(RoadConfig(file="allnan.nc"), tmp_path)


def test_load_road_synthetic_and_bundled():
    cfg = RoadConfig(synthetic=SyntheticRoadConfig(size=(0.01, 0.005), mpd=0.4e-3))
    road = windows.load_road(cfg, None)
    assert road.shape == (132, 263)
    assert road.attrs["source_file"] == "synthetic:dense_asphalt_0_8"
    assert len(road.attrs["sha256"]) == 64
    bundled = windows.load_road(RoadConfig(), None)
    assert bundled.shape == (1316, 1316)
    assert bundled.attrs["source_file"].endswith("dense_asphalt_0_8.nc")
    assert bundled.attrs["resolution_x"] == pytest.approx(38e-6)


def test_bundled_road_is_package_data(monkeypatch, tmp_path):
    # found through importlib.resources inside the installed tyreroad.data package, so a wheel
    # finds it as a checkout does; a broken installation is refused with a clear message
    import importlib.resources

    path = windows.bundled_road_path()
    assert path.parent.parent == Path(str(importlib.resources.files("tyreroad.data")))
    monkeypatch.setattr(importlib.resources, "files", lambda package: tmp_path)
    with pytest.raises(InputError, match="missing from this installation"):
        windows.load_road(RoadConfig(), None)


def test_describe_road_and_cli(tmp_path, capsys):
    from tyreroad.contact.road.synthetic import RoadRecipe, synthetic_road

    r = RoadRecipe(
        name="t",
        size=(0.012, 0.006),
        resolution=40e-6,
        rolloff_wavelength=3e-3,
        mpd=0.45e-3,
        skewness=-0.5,
        seed=1,
    )
    road = synthetic_road(r)
    path = save_road_netcdf(road, tmp_path / "t.nc", packed=False)
    info = describe.describe_road(path)
    json.dumps(info, allow_nan=False)  # JSON-able, no NaN
    assert (info["nx"], info["ny"]) == (300, 150)
    # float32 storage moves each height by <= 6e-8 of it, and the MPD by no more (measured
    # 1.3e-9): rel 1e-6 (was 1e-4)
    assert info["mpd"] == pytest.approx(0.45e-3, rel=1e-6)
    assert info["size_x"] == pytest.approx(0.012)
    assert info["missing"] == 0 and len(info["ltx_wavelength"]) == len(info["ltx_level"])
    # the binned PSD integrates back to about the variance: the Hann window and the row
    # detrending lose ~7 % of it at the longest wavelengths of this 12 mm scan, the trapezoid
    # over 24 log bins ~5 % more: 15 % allowed
    q, c = np.array(info["psd_wavenumber"]), np.array(info["psd"])
    assert len(q) == len(c) > 10
    var = np.sum(0.5 * (c[1:] + c[:-1]) * np.diff(q))  # trapezoid rule
    assert var == pytest.approx(info["rms"] ** 2, rel=0.15)
    assert cli_main(["road", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mpd"] == pytest.approx(info["mpd"]) and out["rms"] == pytest.approx(info["rms"])

"""Tread-pattern relief in rolling (contact.solver.rolling.tread_relief and roll(relief=...)):
a constant relief is an approach shift, grooves (no rubber) carry no force and make the force
ring at the groove passing frequency, and the compiled loop equals the reference with them."""

import math

import numpy as np
import pytest
from rolling_cases import AGREE, DT, TIGHT, A
from rolling_cases import assert_paths_agree as assert_agree
from rolling_cases import rough_strip as case

from tyreroad.contact.config import RollingConfig
from tyreroad.contact.solver.rolling import Wheel, roll, tread_relief
from tyreroad.contact.solver.rolling_io import relief_from_config
from tyreroad.errors import ConfigError, InputError

START, SPEED, RADIUS = 0.008, 8.0, 0.05


def strip_relief(road, **recipe):
    ny, nx = road.shape
    x, y = (np.arange(nx) + 0.5) * A, (np.arange(ny) + 0.5) * A
    return tread_relief(x, y, START, ny * A / 2, 2 * math.pi * RADIUS, **recipe)


def test_a_constant_relief_is_the_approach_shifted_by_it():
    # relief_e = c everywhere lowers every gap by c: at a prescribed approach delta the run is
    # the run at delta - c (the same forces); under a load the forces are the same and the
    # approach is larger by c. Compiled and reference paths.
    g, road, law = case("springs")
    c = 3e-5
    relief = np.full(road.shape, c)
    kw = dict(window=12, frame_every=20, **TIGHT)
    crown = 0.02
    shifted = roll(g, DT, road, A, Wheel(SPEED, RADIUS, crown, START, approach=1e-4 - c),
                   60, law, "springs", **kw)  # fmt: skip
    for engine in (True, False):
        with_relief = roll(g, DT, road, A, Wheel(SPEED, RADIUS, crown, START, approach=1e-4),
                           60, law, "springs", engine=engine, relief=relief, **kw)  # fmt: skip
        scale = np.max(shifted.total_force)
        assert np.max(np.abs(with_relief.total_force - shifted.total_force)) <= AGREE * scale
        np.testing.assert_allclose(with_relief.frame_force, shifted.frame_force,
                                   atol=AGREE * scale)  # fmt: skip
    loaded = roll(g, DT, road, A, Wheel(SPEED, RADIUS, start=START, load=15.0), 60, law,
                  "springs", window=10, **TIGHT)  # fmt: skip
    raised = roll(g, DT, road, A, Wheel(SPEED, RADIUS, start=START, load=15.0), 60, law,
                  "springs", window=10, relief=relief, **TIGHT)  # fmt: skip
    # 1e-9 of the approach: the load Newton's tolerance (1e-12 of the load) over the stiffness
    np.testing.assert_allclose(raised.approach, loaded.approach + c, rtol=0, atol=AGREE * 1e-4)
    np.testing.assert_allclose(raised.total_force, loaded.total_force, rtol=AGREE)


def test_grooved_elements_carry_no_force_and_the_compiled_loop_equals_the_reference():
    # transverse grooves (1 mm every ~3 mm) and a longitudinal one across a rough strip with a
    # finite relief besides, under a load: the paths agree to 1e-9; the grooved elements that
    # the wheel passes carry nothing, though their neighbours do
    g, road, law = case("springs")
    rng = np.random.default_rng(7)
    relief = strip_relief(road, groove_pitch=3e-3, groove_width=1e-3,
                          longitudinal_grooves=(1e-3,), longitudinal_width=0.8e-3)  # fmt: skip
    relief += np.where(np.isnan(relief), 0.0, 2e-6 * rng.random(road.shape))
    groove = np.isnan(relief)
    assert 0.2 < groove.mean() < 0.7
    wheel = Wheel(SPEED, RADIUS, start=START, load=15.0)
    compiled, reference = (
        roll(g, DT, road, A, wheel, 20, law, "springs", window=12, frame_every=10,
             engine=engine, relief=relief, **TIGHT)
        for engine in (True, False)
    )  # fmt: skip
    assert_agree(compiled, reference)
    cols = slice(compiled.last_first_column, compiled.last_first_column + 12)
    last = compiled.last_force
    assert np.all(last[groove[:, cols]] == 0.0)
    assert np.count_nonzero(last[~groove[:, cols]] > 0) >= 5
    # the grooves touch the contact: without them those elements would be loaded
    plain = roll(g, DT, road, A, wheel, 20, law, "springs", window=12, **TIGHT)
    assert np.count_nonzero(plain.last_force[groove[:, cols]] > 0) >= 3


def test_transverse_grooves_make_the_force_ring_at_the_groove_passing_frequency():
    # a flat road and a prescribed approach: without a pattern the force of a cylinder is
    # steady apart from the road grid's own ripple at v/a; with transverse grooves of pitch p
    # the loaded rubber changes with period p in the wheel position: the force spectrum peaks at
    # v/p (closed form; p = C / round(C / 4 mm) = 3.977 mm, 2011.6 Hz at 8 m/s), within one
    # frequency bin (fs / N = 64 Hz) below the grid's v/a = 8 kHz
    g, _, law = case("springs")
    steps, ny = 400, 6
    nx = int((START + SPEED * steps * DT) / A) + 16
    road = np.zeros((ny, nx))
    from tyreroad.contact.interface.laws import PowerLawSprings, SpringLaws

    law = SpringLaws.from_law(PowerLawSprings(3e8), ny * nx, 2e-5, 64)
    relief = strip_relief(road, groove_pitch=4e-3, groove_width=1e-3)
    wheel = Wheel(SPEED, RADIUS, start=START, approach=2e-5)
    r = roll(g, DT, road, A, wheel, steps, law, "springs", window=14, relief=relief)
    force = r.total_force[100:] - np.mean(r.total_force[100:])
    spectrum = np.abs(np.fft.rfft(force * np.hanning(force.size)))
    freq = np.fft.rfftfreq(force.size, DT)
    below = freq < 5000.0
    peak = freq[below][np.argmax(spectrum[below])]
    circumference = 2 * math.pi * RADIUS
    pitch = circumference / round(circumference / 4e-3)
    assert peak == pytest.approx(SPEED / pitch, abs=freq[1])


def test_bad_relief_input_is_refused_with_a_fix(tmp_path):
    with pytest.raises(ConfigError, match="groove_width"):
        RollingConfig.from_dict({"groove_pitch": 0.01, "groove_width": 0.02})
    with pytest.raises(ConfigError, match="relief_spacing"):
        RollingConfig.from_dict({"relief_file": str(tmp_path / "map.npy")})
    with pytest.raises(ConfigError, match="neither"):
        RollingConfig.from_dict({"relief_file": "map.txt"})
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros(5))
    cfg = RollingConfig.from_dict({"relief_file": str(bad), "relief_spacing": [1e-3, 1e-3]})
    with pytest.raises(InputError, match="shape"):
        relief_from_config(cfg, np.arange(4) * A, np.arange(3) * A, 1.5e-3)
    g, road, _ = case("rigid")
    grooves = strip_relief(road, groove_pitch=3e-3, groove_width=1e-3)
    with pytest.raises(InputError, match="springs formulation"):
        roll(g, DT, road, A, Wheel(SPEED, RADIUS, start=START, load=15.0), 3, None, "rigid",
             window=10, relief=grooves)  # fmt: skip


def test_a_relief_map_file_is_read_in_the_tread_coordinates(tmp_path):
    # a .npy map of 2 x 4 samples (spacing 1 mm along, 2 mm across): repeated along the
    # circumference with its own length (4 mm), nearest sample, rows centred on the wheel
    hmap = np.array([[0.0, 1.0, 2.0, np.nan], [10.0, 11.0, 12.0, 13.0]]) * 1e-6
    path = tmp_path / "map.npy"
    np.save(path, hmap)
    cfg = RollingConfig.from_dict(
        {"relief_file": str(path), "relief_spacing": [1e-3, 2e-3], "start": 0.0, "radius": 0.05}
    )
    x = (np.arange(8) + 0.5) * 1e-3 - 0.5e-3  # cell centres on s = 0, 1, ... 7 mm
    y = np.array([-1e-3, 1e-3]) + 5e-3
    relief = relief_from_config(cfg, x, y, 5e-3)
    np.testing.assert_array_equal(np.isnan(relief), np.isnan(np.tile(hmap, 2)))
    np.testing.assert_allclose(relief, np.tile(hmap, 2), equal_nan=True)

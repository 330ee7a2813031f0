"""Texture characterisation: MPD (ISO 13473-1), L_TX (ISO 13473-4 spirit), PSD, Hurst exponent."""

from __future__ import annotations

import numpy as np
import pytest

from tyreroad.contact.road import texture
from tyreroad.contact.road.synthetic import gaussian_surface


def test_mpd_of_symmetric_cosine_is_its_amplitude():
    # A cosine symmetric about each 100 mm baseline's centre has zero least-squares slope, and
    # each half's peak is the crest A; the only error is sampling: here the crests lie half a
    # spacing from the nearest samples, so MPD = A cos(pi dx / lambda) (4.9e-4 below A) to
    # rounding, and any other sampling would give a value between that and A.
    a, lam, dx = 0.7e-3, 10e-3, 0.1e-3
    nb = 1000  # samples per 100 mm baseline
    i = np.arange(5 * nb)
    t = (i % nb) - (nb - 1) / 2  # position relative to the baseline centre [samples]
    z = a * np.cos(2 * np.pi * t * dx / lam)
    m = texture.mpd(z, dx)
    # abs=0: approx's default absolute floor 1e-12 would be 1.4e-9 of this 0.7 mm (measured: 0)
    assert m == pytest.approx(a * np.cos(np.pi * dx / lam), rel=1e-12, abs=0)


@pytest.mark.parametrize("phase", [0.0, 0.3, 1.1, 2.5])
def test_mpd_of_sinusoid_any_phase(phase):
    # With an arbitrary phase the slope suppression tilts the baseline by the regression slope
    # of the sinusoid, -12 A/(k L^2) at most, i.e. by at most 6 A / (2 pi n) at the baseline's
    # ends (n periods per baseline): with n = 50, |MPD - A| <= 1.9 % of A.
    a, lam, dx = 0.5e-3, 2e-3, 0.05e-3
    x = np.arange(6000) * dx  # three 100 mm baselines
    z = a * np.sin(2 * np.pi * x / lam + phase)
    n = 0.1 / lam
    assert texture.mpd(z, dx) == pytest.approx(a, rel=6 / (2 * np.pi * n))


def test_mpd_is_offset_and_tilt_invariant_and_homogeneous():
    rng = np.random.default_rng(1)
    z = rng.standard_normal(4000) * 1e-4
    dx = 0.1e-3
    x = np.arange(z.size) * dx
    base = texture.mpd(z, dx)
    # slope suppression removes any straight line exactly, to the rounding of heights offset by
    # 0.3 m against an MPD of 0.33 mm (eps * 0.3 / 3e-4 ~ 2e-13; measured 3.4e-14): rel 1e-11 (was
    # 1e-9, and in effect 3e-9 through approx's absolute floor 1e-12, hence abs=0); scaling is
    # exact (measured 0)
    assert texture.mpd(z + 0.3 + 0.02 * x, dx) == pytest.approx(base, rel=1e-11, abs=0)
    assert texture.mpd(3.0 * z, dx) == pytest.approx(3.0 * base, rel=1e-12, abs=0)


def test_mpd_areal_is_mean_over_rows_and_short_profiles_use_whole_length():
    a = np.array([0.2e-3, 0.4e-3, 0.9e-3])
    dx, lam = 0.1e-3, 5e-3
    n = 500  # 50 mm: shorter than the 100 mm baseline
    t = np.arange(n) - (n - 1) / 2
    z = a[:, None] * np.cos(2 * np.pi * t * dx / lam)[None, :]
    assert texture.baseline_samples(n, dx) == n
    # per-row sampling error as in the symmetric-cosine test: cos(pi dx/lam) = 0.998
    assert texture.mpd(z, dx) == pytest.approx(a.mean(), rel=2.0e-3)


def test_ltx_of_pure_sinusoid_peaks_in_its_band_at_its_rms():
    # 25 whole periods of an 8 mm wave: the Hann-windowed line and its two neighbours fall in
    # the 8 mm band (edges 7.13-8.98 mm), so the band level is 20 log10(A/sqrt 2 / 1 um). The
    # symmetric (non-periodic) Hann window leaks a little: 0.02 dB allowed.
    a, lam, dx = 0.3e-3, 8e-3, 0.1e-3
    x = np.arange(2000) * dx
    z = a * np.sin(2 * np.pi * x / lam)
    bands, level = texture.texture_level_spectrum(z, dx)
    k = int(np.argmax(level))
    assert bands[k] == pytest.approx(8e-3)
    assert level[k] == pytest.approx(20 * np.log10(a / np.sqrt(2) / 1e-6), abs=0.02)
    # the one-third-octave neighbours hold only window leakage
    assert level[k - 1] < level[k] - 20 and level[k + 1] < level[k] - 20


def test_ltx_hann_agrees_with_exact_periodic_spectrum():
    # Rows of a generated surface are periodic, so their plain FFT (no window, no detrending)
    # has no leakage and gives the realisation's exact band powers; the Hann-windowed, detrended
    # estimate meant for measured profiles must agree. The window mixes neighbouring lines with
    # random phases: a relative scatter ~ 1/sqrt(lines in band x independent rows), ~0.15 dB in
    # wide bands, up to ~0.8 dB in the 1-2-line long-wave bands (two seeds tried: max 0.75 dB).
    dx = 38e-6
    z = gaussian_surface((1024, 2048), dx, dx, 2e-3, 0.1e-3, 0.8, np.random.default_rng(5))
    b1, l1 = texture.texture_level_spectrum(z, dx, window=None, detrend=False)
    b2, l2 = texture.texture_level_spectrum(z, dx, window="hann")
    np.testing.assert_array_equal(b1, b2)
    assert b1.size >= 15
    assert np.max(np.abs(l2 - l1)) < 1.0
    assert np.mean(np.abs(l2 - l1)) < 0.3


def test_ltx_bands_are_limited_to_what_the_profile_resolves():
    dx = 38e-6
    z = np.random.default_rng(0).standard_normal(1316) * 1e-4
    bands, _ = texture.texture_level_spectrum(z, dx)
    length = z.size * dx
    upper = bands * 10 ** (1 / 20) * 1.01  # nominal vs exact centres differ by < 1 %
    assert np.all(upper <= 0.4 * length)
    assert bands.min() == pytest.approx(0.5e-3)


def test_psd_1d_parseval():
    # Without a window the one-sided periodogram sums to the variance of the detrended
    # profile exactly (Parseval); with the power-normalised Hann window to within the
    # estimator's bias for a broadband signal (5 % here; measured 0.76 %). The variance is 4e-8
    # m^2, below approx's absolute floor 1e-12 for rel 1e-12: abs=0 (Parseval measured 1e-16).
    rng = np.random.default_rng(3)
    z = rng.standard_normal((4, 1024)) * 2e-4
    dx = 38e-6
    q, c = texture.psd_1d(z, dx, window=None, detrend=False)
    var = np.mean((z - z.mean(axis=1, keepdims=True)) ** 2)
    assert np.sum(c) * q[0] == pytest.approx(var, rel=1e-12, abs=0)
    q, c = texture.psd_1d(z, dx, window="hann")
    assert np.sum(c) * q[0] == pytest.approx(var, rel=0.05)


def test_log_binned_keeps_power_laws():
    q = np.arange(1, 1001) * 10.0
    c = 3.0 * q**-2.6
    qb, cb = texture.log_binned(q, c, bins=12)
    assert qb.size == 12 and np.all(np.diff(qb) > 0)
    # bin means of a power law at geometric centres: the slope survives to 1e-2
    assert np.polyfit(np.log(qb), np.log(cb), 1)[0] == pytest.approx(-2.6, abs=0.01 * 2.6)


@pytest.mark.parametrize("hurst", [0.5, 0.8])
def test_radial_psd_slope_recovers_hurst(hurst):
    # Generated with C2 ~ q^-2(1+H) between roll-off (1 mm) and cut-off (30 um); the fit over
    # [2 q_r, q_s / 1.5] of the periodogram averaged in 40 log bins: with ~1e5 modes the
    # statistical scatter of H is ~0.01; 0.04 allowed for bin-edge effects.
    dx = 1e-5
    z = gaussian_surface((1024, 1024), dx, dx, 1e-3, 3e-5, hurst, np.random.default_rng(7))
    q, c2 = texture.psd_radial(z, dx, dx)
    q_r, q_s = 2 * np.pi / 1e-3, 2 * np.pi / 3e-5
    assert texture.hurst_from_psd(q, c2, (2 * q_r, q_s / 1.5), dim=2) == pytest.approx(
        hurst, abs=0.04
    )


def test_profile_psd_slope_recovers_hurst():
    # Profiles of an isotropic self-affine surface have C1 ~ q^-(1+2H) well inside the
    # self-affine range (the projection integrates C2 over q_y, which bends the spectrum near
    # the roll-off and the cut-off): fit over [4 q_r, q_s / 4], 0.08 allowed.
    dx, hurst = 1e-5, 0.7
    z = gaussian_surface((512, 2048), dx, dx, 1e-3, 2e-5, hurst, np.random.default_rng(11))
    q, c1 = texture.psd_1d(z, dx, window=None)
    q_r, q_s = 2 * np.pi / 1e-3, 2 * np.pi / 2e-5
    assert texture.hurst_from_psd(q, c1, (4 * q_r, q_s / 4), dim=1) == pytest.approx(
        hurst, abs=0.08
    )


def test_rms_and_skewness():
    z = np.array([0.0, 0.0, 0.0, 4.0])  # mean 1, deviations -1,-1,-1,3
    # four exact numbers: rounding only (measured 0), rel 1e-14 (was approx's default 1e-6)
    assert texture.rms_height(z) == pytest.approx(np.sqrt(3.0), rel=1e-14)
    assert texture.skewness(z) == pytest.approx((3 * -1 + 27) / 4 / 3**1.5, rel=1e-14)
    assert texture.skewness(np.zeros(5)) == 0.0


def test_nan_is_refused():
    with pytest.raises(ValueError, match="fill drop-outs"):
        texture.mpd(np.array([0.0, np.nan, 1.0]), 1e-3)

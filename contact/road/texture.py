"""Road texture characterisation: rms height, mean profile depth, texture level spectrum, PSD.

All functions are pure, act on numpy arrays in SI units and expect heights without drop-outs (the
road loader fills them first, as ISO 13473-1 asks). Areal scans are ``z[iy, ix]``; "profiles" are
the rows, i.e. lines along ``x`` (the driving direction).

Sources
-------
- ISO 13473-1:2019, Characterization of pavement texture by use of surface profiles, Part 1:
  Determination of mean profile depth (MPD). See also the reference implementation by P. Andren and
  T. Lundberg, "Mean Profile Depth: A Reference Implementation", VTI (2021).
- ISO 13473-4:2008, Part 4: Spectral analysis of surface profiles (one-third-octave texture levels
  L_TX re 1 um).
- B.N.J. Persson et al., "On the nature of surface roughness with application to contact mechanics,
  sealing, rubber friction and adhesion", J. Phys.: Condens. Matter 17 (2005) R1,
  doi:10.1088/0953-8984/17/1/R01 (PSD conventions and self-affine spectra).
"""

from __future__ import annotations

import numpy as np

#: ISO 13473-1 baseline length [m].
MPD_BASELINE = 0.1
#: Reference amplitude of the texture level L_TX [m] (ISO 13473-4).
LTX_REFERENCE = 1e-6
#: Nominal one-third-octave band centre wavelengths [mm] of ISO 13473-4 (base-ten series).
NOMINAL_BANDS_MM = (
    0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0,
    20.0, 25.0, 31.5, 40.0, 50.0,
)  # fmt: skip


def _rows(height: np.ndarray) -> np.ndarray:
    z = np.asarray(height, dtype=float)
    if z.ndim == 1:
        z = z[None, :]
    if z.ndim != 2:
        raise ValueError(f"heights must be a profile (n,) or an areal scan (ny, nx), not {z.shape}")
    if not np.all(np.isfinite(z)):
        raise ValueError("heights contain NaN or inf: fill drop-outs first")
    return z


def rms_height(height: np.ndarray) -> float:
    """Root-mean-square height about the mean (Sq, or Rq for a profile).

    Parameters
    ----------
    height : ndarray
        Heights [m]: a profile ``(n,)`` or an areal scan ``z[iy, ix]``, without NaN.

    Returns
    -------
    float
        The rms height [m].

    Raises
    ------
    ValueError
        For NaN or inf heights or more than two dimensions.
    """
    z = _rows(height)
    return float(np.sqrt(np.mean((z - z.mean()) ** 2)))


def skewness(height: np.ndarray) -> float:
    """Skewness of the height distribution (Ssk); 0 for a flat surface.

    Parameters
    ----------
    height : ndarray
        Heights [m]: a profile ``(n,)`` or an areal scan ``z[iy, ix]``, without NaN.

    Returns
    -------
    float
        The skewness [-].

    Raises
    ------
    ValueError
        For NaN or inf heights or more than two dimensions.
    """
    z = _rows(height)
    d = z - z.mean()
    s2 = np.mean(d**2)
    return float(np.mean(d**3) / s2**1.5) if s2 > 0 else 0.0


def baseline_samples(n: int, dx: float, baseline: float = MPD_BASELINE) -> int:
    """Samples per MPD baseline: ``round(baseline / dx)``, or the whole profile when it is shorter.

    Parameters
    ----------
    n : int
        Samples of the profile.
    dx : float
        Sample spacing [m].
    baseline : float, optional
        Baseline length [m] (ISO 13473-1: 0.1 m).

    Returns
    -------
    int
        Samples per baseline.
    """
    return int(min(n, max(2, round(baseline / dx))))


def mean_segment_depth(segments: np.ndarray) -> np.ndarray:
    """Mean segment depth MSD of baselines (ISO 13473-1).

    Slope suppression: the least-squares line of each baseline is removed, so the baseline's
    average level is zero; then ``MSD = (peak of first half + peak of second half) / 2`` above it.

    Parameters
    ----------
    segments : ndarray
        Heights ``segments[..., n]`` [m], one baseline per last axis.

    Returns
    -------
    ndarray
        MSD per baseline [m].
    """
    seg = np.asarray(segments, dtype=float)
    n = seg.shape[-1]
    t = np.arange(n) - (n - 1) / 2.0
    mean = seg.mean(axis=-1, keepdims=True)
    slope = (seg @ t)[..., None] / np.dot(t, t)
    resid = seg - mean - slope * t
    half = n // 2
    return 0.5 * (resid[..., :half].max(axis=-1) + resid[..., half:].max(axis=-1))


def mpd(height: np.ndarray, dx: float, baseline: float = MPD_BASELINE) -> float:
    """Mean profile depth MPD [m] per ISO 13473-1 (profiles along the last axis).

    Each profile is cut into consecutive baselines of ``baseline`` [m] (100 mm in the standard;
    left-over samples at the end are not used); MPD is the mean of the mean segment depths of all
    baselines of all profiles. For an areal scan this is the mean over its parallel profiles
    (rows). A profile shorter than one baseline is evaluated as a single baseline of its whole
    length (see :func:`baseline_samples`; MPD then tends to be lower than on 100 mm).
    The standard's other steps on measured profiles (drop-out interpolation, spike removal,
    optional low-pass filtering against sampling noise) belong to the road loader
    (:func:`tyreroad.contact.road.cleaning.clean_road`) and are not repeated here.

    Parameters
    ----------
    height : ndarray  Profile (n,) or scan (ny, nx) [m], no NaN.
    dx : float  Sample spacing along the profile [m].
    baseline : float  Baseline length [m].
    """
    z = _rows(height)
    nb = baseline_samples(z.shape[1], dx, baseline)
    m = z.shape[1] // nb
    segments = z[:, : m * nb].reshape(z.shape[0], m, nb)
    return float(mean_segment_depth(segments).mean())


def _detrend_rows(z: np.ndarray) -> np.ndarray:
    n = z.shape[-1]
    t = np.arange(n) - (n - 1) / 2.0
    mean = z.mean(axis=-1, keepdims=True)
    slope = (z @ t)[..., None] / np.dot(t, t)
    return z - mean - slope * t


def _window(n: int, window: str | None) -> np.ndarray:
    if window is None:
        return np.ones(n)
    if window == "hann":
        return np.hanning(n)
    raise ValueError(f"window must be 'hann' or None, not {window!r}")


def psd_1d(
    height: np.ndarray, dx: float, window: str | None = "hann", detrend: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided profile PSD averaged over the rows.

    Normalised so that ``sum(C1) * dq`` is the profile variance (Parseval; the window is
    power-normalised), i.e. ``var = integral_0^inf C1(q) dq``. For an isotropic self-affine surface
    ``C1 ~ q^-(1+2H)`` in the self-affine range.

    Parameters
    ----------
    height : ndarray
        Heights [m]: a profile ``(n,)`` or an areal scan ``z[iy, ix]``, without NaN.
    dx : float
        Sample spacing along x [m].
    window : str or None, optional
        ``"hann"`` or None (periodic data).
    detrend : bool, optional
        Remove each row's least-squares line first.

    Returns
    -------
    q : ndarray
        Wavenumbers ``2 pi k / (n dx)``, k = 1..n/2 [rad m-1].
    C1 : ndarray
        PSD [m3 rad-1] (m^2 per rad/m).
    """
    z = _rows(height)
    n = z.shape[1]
    if detrend:
        z = _detrend_rows(z)
    w = _window(n, window)
    w = w / np.sqrt(np.mean(w**2))
    spec = np.fft.rfft(z * w, axis=-1)
    power = np.mean(np.abs(spec) ** 2, axis=0) / n**2
    power[1:] *= 2.0
    if n % 2 == 0:
        power[-1] /= 2.0  # the Nyquist line is not doubled
    dq = 2 * np.pi / (n * dx)
    k = np.arange(power.size)
    return k[1:] * dq, power[1:] / dq


def psd_radial(
    height: np.ndarray,
    dx: float,
    dy: float,
    window: str | None = None,
    bins: int = 40,
) -> tuple[np.ndarray, np.ndarray]:
    """Radially averaged areal PSD ``C2(|q|)`` on logarithmic bins.

    Normalised so that ``integral C2 d^2q`` (over the full plane) is the height variance; for an
    isotropic self-affine surface ``C2 ~ q^-2(1+H)``. Without a window the scan is taken as
    periodic (right for generated roads); use ``window="hann"`` on measured scans.

    Parameters
    ----------
    height : ndarray
        Heights ``z[iy, ix]`` [m], without NaN.
    dx, dy : float
        Sample spacings [m].
    window : str or None, optional
        ``"hann"`` or None (periodic data).
    bins : int, optional
        Number of logarithmic bins.

    Returns
    -------
    q : ndarray
        Bin centres (geometric) [rad m-1], only bins holding spectral lines.
    C2 : ndarray
        PSD [m4 rad-2].
    """
    z = _rows(height)
    ny, nx = z.shape
    z = z - z.mean()
    wy, wx = _window(ny, window), _window(nx, window)
    w = np.outer(wy, wx)
    w = w / np.sqrt(np.mean(w**2))
    spec = np.fft.fft2(z * w)
    dqx, dqy = 2 * np.pi / (nx * dx), 2 * np.pi / (ny * dy)
    c2 = np.abs(spec) ** 2 / (nx * ny) ** 2 / (dqx * dqy)
    qx = np.fft.fftfreq(nx, d=dx) * 2 * np.pi
    qy = np.fft.fftfreq(ny, d=dy) * 2 * np.pi
    q = np.hypot(qy[:, None], qx[None, :]).ravel()
    c2 = c2.ravel()
    qmin, qmax = max(dqx, dqy), min(np.pi / dx, np.pi / dy)
    edges = np.geomspace(qmin, qmax, bins + 1)
    idx = np.digitize(q, edges) - 1
    ok = (idx >= 0) & (idx < bins)
    counts = np.bincount(idx[ok], minlength=bins)
    sums = np.bincount(idx[ok], weights=c2[ok], minlength=bins)
    centres = np.sqrt(edges[:-1] * edges[1:])
    has = counts > 0
    return centres[has], sums[has] / counts[has]


def log_binned(q: np.ndarray, psd: np.ndarray, bins: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Average a PSD over logarithmically spaced wavenumber bins (empty bins dropped).

    Parameters
    ----------
    q : ndarray
        Wavenumbers [rad m-1], positive.
    psd : ndarray
        The PSD at ``q`` (any units).
    bins : int, optional
        Number of bins over the range of ``q``.

    Returns
    -------
    q : ndarray
        Per bin, the geometric mean of its lines' wavenumbers [rad m-1] (not the bin's centre:
        the lowest bins hold one or two lines).
    psd : ndarray
        The mean PSD of those lines.
    """
    q, psd = np.asarray(q, dtype=float), np.asarray(psd, dtype=float)
    edges = np.geomspace(q[0], q[-1] * (1 + 1e-12), bins + 1)
    idx = np.clip(np.digitize(q, edges) - 1, 0, bins - 1)
    counts = np.bincount(idx, minlength=bins)
    sums = np.bincount(idx, weights=psd, minlength=bins)
    logq = np.bincount(idx, weights=np.log(q), minlength=bins)
    has = counts > 0
    return np.exp(logq[has] / counts[has]), sums[has] / counts[has]


def hurst_from_psd(
    q: np.ndarray, psd: np.ndarray, q_range: tuple[float, float], dim: int = 2
) -> float:
    """Hurst exponent from the log-log slope of a PSD.

    Parameters
    ----------
    q : ndarray
        Wavenumbers [rad m-1].
    psd : ndarray
        The PSD at ``q``.
    q_range : tuple of float
        The fitted range ``(q_min, q_max)`` [rad m-1].
    dim : {2, 1}, optional
        2: areal ``C2 ~ q^-2(1+H)``; 1: profile ``C1 ~ q^-(1+2H)``.

    Returns
    -------
    float
        H [-].
    """
    q, psd = np.asarray(q), np.asarray(psd)
    sel = (q >= q_range[0]) & (q <= q_range[1]) & (psd > 0)
    if sel.sum() < 3:
        raise ValueError(f"fewer than 3 PSD points in q range {q_range}")
    slope = np.polyfit(np.log(q[sel]), np.log(psd[sel]), 1)[0]
    return float(-slope / 2 - 1) if dim == 2 else float((-slope - 1) / 2)


def third_octave_bands(
    shortest: float = 0.5e-3, longest: float = 50e-3
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One-third-octave texture wavelength bands (ISO 13473-4, base-ten series).

    Exact centres are ``10^(k/10)`` mm, edges ``centre * 10^(-/+ 1/20)``.

    Parameters
    ----------
    shortest, longest : float, optional
        Nominal centre wavelengths of the first and last band [m].

    Returns
    -------
    nominal, centre, lower, upper : ndarray
        Wavelengths [m]; ``lower < centre < upper``.
    """
    k = np.arange(-3, 18)  # 0.5 mm ... 50 mm
    centre = 10.0 ** (k / 10.0) * 1e-3
    nominal = np.asarray(NOMINAL_BANDS_MM) * 1e-3
    keep = (centre >= shortest * 0.99) & (centre <= longest * 1.01)
    c = centre[keep]
    return nominal[keep], c, c * 10 ** (-1 / 20), c * 10 ** (1 / 20)


def texture_level_spectrum(
    height: np.ndarray,
    dx: float,
    shortest: float = 0.5e-3,
    longest: float = 50e-3,
    window: str | None = "hann",
    detrend: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """One-third-octave texture level spectrum ``L_TX = 20 log10(a / 1 um)`` [dB].

    In the spirit of ISO 13473-4 (FFT method): ``a`` is the rms amplitude of the profile in the
    band, from the row-averaged narrow-band PSD of :func:`psd_1d`. Each spectral line stands for
    the wavenumber interval ``q_k +/- dq/2``; a line straddling a band edge gives each band the
    share of its power that its interval overlaps (so band levels do not jump with how many lines
    happen to fall inside a narrow band). A band is reported only when lines ``k >= 3`` cover it
    (the lowest lines carry the window's leakage of the mean and trend; so its longest wavelength
    is at most 0.4 of the profile length) and its shortest wavelength is at least twice the sample
    spacing: a 50 mm scan resolves bands up to 16 mm.

    Parameters
    ----------
    height : ndarray
        Heights [m]: a profile ``(n,)`` or an areal scan ``z[iy, ix]``, without NaN.
    dx : float
        Sample spacing along x [m].
    shortest, longest : float, optional
        Nominal centre wavelengths of the first and last band considered [m].
    window : str or None, optional
        Window of :func:`psd_1d` (default Hann).
    detrend : bool, optional
        Remove each row's linear trend first.

    Returns
    -------
    nominal : ndarray
        Nominal band centre wavelengths of the reported bands [m].
    level : ndarray
        L_TX [dB re 1 um].
    """
    q, c1 = psd_1d(height, dx, window=window, detrend=detrend)
    dq = q[0]
    power = c1 * dq  # variance per line
    lo_k, hi_k = q - dq / 2, q + dq / 2
    nominal, _centre, lower, upper = third_octave_bands(shortest, longest)
    out_nom, out_lev = [], []
    for nom, lam_lo, lam_hi in zip(nominal, lower, upper, strict=True):
        q_lo, q_hi = 2 * np.pi / lam_hi, 2 * np.pi / lam_lo
        if q_lo < 2.5 * dq or q_hi > hi_k[-1] or lam_lo < 2 * dx:
            continue
        overlap = np.clip(np.minimum(hi_k, q_hi) - np.maximum(lo_k, q_lo), 0.0, None) / dq
        a = np.sqrt(np.sum(power * overlap))
        out_nom.append(nom)
        out_lev.append(20 * np.log10(max(a, 1e-300) / LTX_REFERENCE))
    return np.asarray(out_nom), np.asarray(out_lev)

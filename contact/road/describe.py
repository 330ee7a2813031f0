"""Description of a road file (``tyreroad road FILE``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tyreroad.contact.road import texture
from tyreroad.contact.road.cleaning import detrend, fill_missing
from tyreroad.contact.road.readers import read_road


# ------------------------------------------------------------------------------------------------
# Description (tyreroad road FILE)
# ------------------------------------------------------------------------------------------------
def describe_road(
    path: str | Path, units: str | None = None, resolution: float | None = None
) -> dict:
    """Size, resolution, drop-outs and texture of a road file (``tyreroad road FILE``).

    Drop-outs are filled (:func:`fill_missing`) before characterising, as ISO 13473-1 asks; ``rms``
    and ``skewness`` are of the plane-detrended heights; ``mpd`` is per ISO 13473-1 along x, the
    mean over the rows of an areal scan (``mpd_baseline`` says which baseline was used: 0.1 m, or
    the whole length for shorter scans); ``ltx_wavelength``/``ltx_level`` are the one-third-octave
    texture level spectrum (ISO 13473-4 spirit, dB re 1 um) for the bands the scan resolves;
    ``psd_wavenumber`` [rad m-1] / ``psd`` [m3] the row-averaged profile PSD
    (:func:`tyreroad.contact.road.texture.psd_1d`, ``var = integral C1 dq``) averaged in 24 log
    bins.

    Parameters
    ----------
    path : str or Path
        The road file (any format :func:`read_road` reads).
    units : str, optional
        Unit of heights and lengths when the file does not say (``m``, ``mm``, ``um``, ``nm``).
    resolution : float, optional
        Sample spacing [m] for files that hold no lateral size.

    Returns
    -------
    dict
        All lengths in m; JSON-able (no NaN: absent values are None).

    Raises
    ------
    tyreroad.errors.InputError
        For a missing or unreadable file.
    """
    road = read_road(path, units, resolution)
    z = road.values
    miss = int(np.count_nonzero(~np.isfinite(z)))
    zf = fill_missing(z) if miss else z
    dx, dy = float(road.attrs["resolution_x"]), float(road.attrs["resolution_y"])
    profile = road.attrs["kind"] == "profile"
    zd = detrend(zf, "plane", dx, dy)
    ny, nx = z.shape
    nb = texture.baseline_samples(nx, dx)
    lam, lev = texture.texture_level_spectrum(zd, dx)
    psd_q, psd = texture.log_binned(*texture.psd_1d(zd, dx), bins=24)
    return {
        "file": str(Path(path)),
        "format": road.attrs["format"],
        "kind": road.attrs["kind"],
        "nx": nx,
        "ny": ny,
        "dx": dx,
        "dy": None if profile else dy,
        "size_x": nx * dx,
        "size_y": None if profile else ny * dy,
        "missing": miss,
        "missing_fraction": miss / z.size,
        "rms": texture.rms_height(zd),
        "mpd": texture.mpd(zf, dx),
        "mpd_baseline": nb * dx,
        "mpd_baselines": (nx // nb) * ny,
        "mpd_note": (
            "profiles shorter than the 100 mm ISO 13473-1 baseline: one baseline of the whole "
            "length each (MPD tends to be lower than on 100 mm)"
            if nb < round(texture.MPD_BASELINE / dx)
            else "100 mm baselines (ISO 13473-1)"
        ),
        "skewness": texture.skewness(zd),
        "min": float(zd.min()),
        "max": float(zd.max()),
        "ltx_wavelength": [round(float(v), 6) for v in lam],
        "ltx_level": [round(float(v), 2) for v in lev],
        "psd_wavenumber": [float(f"{v:.4g}") for v in psd_q],
        "psd": [float(f"{v:.4g}") for v in psd],
        "sha256": road.attrs["sha256"],
    }

"""The rolling stage at its edges: the ``[rolling]`` config section, rolling.nc (the time series,
wheel-frame force maps and the steady-state resistance coefficient), the steady-state numbers of
a rolling.nc (:func:`steady_summary`: means and spreads over the steady part; the block-average
standard error of a steady mean, :func:`steady_standard_error`; the one place the demo's rolling
case and the rolling sweeps take them from), and the force spectra (narrow-band PSD, 1/3-octave
band levels in dB re 1 N).

The physics is in :mod:`tyreroad.contact.solver.rolling` (road frame, time stepping) and
:mod:`tyreroad.contact.solver.moving_frame` (wheel frame, Doppler, smooth roads).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.signal
import xarray as xr

from tyreroad.config import dumps_toml
from tyreroad.contact.config import RollingConfig
from tyreroad.contact.solver.rolling import (
    RollingResult,
    Wheel,
    memory_time,
    resistance_coefficient,
    roll,
    steady_state_start,
    tread_relief,
)
from tyreroad.errors import DatasetError, InputError
from tyreroad.ncio import global_attrs, var_attrs


def check_speed(speed: float, shear_speed: float) -> None:
    """Refuse a speed at or beyond the tread's (slowest) shear wave speed: the formulation's limit.

    Beyond it the stationary layer radiates shear (and then Rayleigh) waves ahead of the contact,
    the steady moving-load solution is no longer unique and the flat-layer, normal-contact
    idealisation (no Mach cone, no tangential traction) does not describe the tyre.

    Parameters
    ----------
    speed : float
        Rolling speed [m/s].
    shear_speed : float
        Shear wave speed of the tread at its relaxed modulus [m/s].

    Raises
    ------
    InputError
        ``speed >= shear_speed``.
    """
    if speed >= shear_speed:
        raise InputError(
            f"rolling.speed = {speed:g} m/s is not below the tread's shear wave speed "
            f"{shear_speed:.4g} m/s (at its relaxed modulus): the formulation holds only below it",
            f"give rolling.speed < {shear_speed:.4g} m/s",
        )


def compute_rolling(
    greens: xr.Dataset,
    road: np.ndarray,
    element_size: float,
    cfg: RollingConfig,
    formulation: str = "rigid",
    law=None,
    progress: Callable[[int, int, str], None] | None = None,
    inputs: dict[str, str] | None = None,
    config_toml: str = "",
) -> xr.Dataset:
    """Roll over the strip ``road`` with the tread of ``greens``; the rolling.nc dataset.

    Parameters
    ----------
    greens : xarray.Dataset
        greens.nc: Green's functions ``g`` [m N-1 s-1] and the tread's attributes (element size,
        sampling frequency, static Young's modulus, Poisson's ratio, density).
    road : ndarray (ny, nx)
        Element heights z_max [m] of the road strip.
    element_size : float
        Element side of the road strip [m]; must equal that of ``greens``.
    cfg : RollingConfig
        The ``[rolling]`` section (speed, radius, crown radius, start, lateral offset, load or
        approach, wheel mass, distance, frame rate, window).
    formulation : str
        ``'rigid'`` or ``'springs'``.
    law : SpringLaw, optional
        Interfacial springs (strip-flat element index), needed for ``'springs'``.
    progress : callable, optional
        Called as ``progress(step, steps, 'rolling')``.
    inputs : dict of str to str, optional
        Input datasets recorded in the provenance attributes.
    config_toml : str
        The run's configuration as TOML, recorded in the dataset.

    Returns
    -------
    xarray.Dataset
        The rolling.nc dataset (:func:`rolling_dataset`).

    Raises
    ------
    DatasetError
        Element sizes of greens.nc and the road strip differ.
    InputError
        A speed at or beyond the shear wave speed, or a bad rolling configuration.
    """
    a = float(greens.attrs["element_size"])
    if not math.isclose(a, element_size, rel_tol=1e-9):
        raise DatasetError(
            f"greens.nc has elements of {a:g} m, the road strip {element_size:g} m",
            "use greens and springs made with the same [grid] element_size",
        )
    shear = math.sqrt(
        float(greens.attrs["youngs_modulus_static"])
        / (2 * (1 + float(greens.attrs["poisson_ratio"])))
        / float(greens.attrs["density"])
    )
    check_speed(cfg.speed, shear)
    fs = float(greens.attrs["sampling_frequency"])
    dt = 1.0 / fs
    from tyreroad.tread_model.greens import require_time_records

    require_time_records(greens, "rolling (tyreroad roll)")
    g = np.asarray(greens["g"].transpose("time", "offset_y", "offset_x").values, float)
    ny, nx = road.shape
    wheel = Wheel(
        speed=cfg.speed,
        radius=cfg.radius,
        crown_radius=cfg.crown_radius,
        start=cfg.start,
        lateral=ny * a / 2 + cfg.lateral_offset,
        load=cfg.load,
        approach=cfg.approach,
        wheel_mass=cfg.wheel_mass,
    )
    steps = max(2, int(round(cfg.distance / cfg.speed * fs)))
    frame_every = int(round(fs / cfg.frame_rate)) if cfg.frame_rate > 0 else 0
    relief = relief_from_config(cfg, (np.arange(nx) + 0.5) * a, (np.arange(ny) + 0.5) * a,
                                wheel.lateral)  # fmt: skip
    result = roll(
        g, dt, road, a, wheel, steps, law, formulation, cfg.window, frame_every,
        progress=progress, relief=relief,
    )  # fmt: skip
    memory = memory_time(g, dt)
    return rolling_dataset(result, memory, cfg, inputs or {}, config_toml)


def relief_from_config(
    cfg: RollingConfig, x: np.ndarray, y: np.ndarray, centre_y: float
) -> np.ndarray | None:
    """The tread-pattern relief of ``[rolling]`` over the strip's cells [m]
    (:func:`~tyreroad.contact.solver.rolling.tread_relief`; NaN: no rubber), or None without
    one: transverse grooves (``groove_pitch``, ``groove_width``), longitudinal grooves
    (``longitudinal_grooves``, ``longitudinal_groove_width``) and a height map
    (``relief_file``: a .npy array with ``relief_spacing``, or a netCDF file with
    ``relief(y, s)`` [m] on uniform coordinates ``s`` from 0 and ``y`` centred on the wheel),
    all in the tread's coordinates (period: the circumference 2 pi ``radius``).

    Parameters
    ----------
    cfg : RollingConfig
        ``[rolling]``.
    x, y : ndarray
        Strip cell centres along and across [m].
    centre_y : float
        Wheel centre Y [m].

    Raises
    ------
    InputError
        A relief file that cannot be read, is not a 2-D map, or has non-uniform or off-centre
        coordinates.
    """
    if not (cfg.groove_pitch or cfg.longitudinal_grooves or cfg.relief_file):
        return None
    height_map, spacing = None, None
    if cfg.relief_file:
        height_map, spacing = _read_relief(str(cfg.relief_file), cfg.relief_spacing)
    return tread_relief(
        x, y, cfg.start, centre_y, 2 * math.pi * cfg.radius, cfg.relief_phase,
        cfg.groove_pitch, cfg.groove_width, tuple(cfg.longitudinal_grooves or ()),
        cfg.longitudinal_groove_width, height_map, spacing,
    )  # fmt: skip


def _read_relief(path: str, spacing) -> tuple[np.ndarray, tuple[float, float]]:
    """The relief map of ``rolling.relief_file`` and its spacing (ds, dy) [m]."""
    fix = "give a 2-D map [m]: rows across the tread, columns along its circumference"
    try:
        if path.endswith(".npy"):
            hmap = np.load(path, allow_pickle=False)
            ds, dy = (float(v) for v in spacing)
        else:
            with xr.open_dataset(path) as ds_:
                var = ds_["relief"].transpose("y", "s")
                hmap = np.asarray(var.values, float)
                s_c, y_c = np.asarray(var["s"], float), np.asarray(var["y"], float)
            ds = float(np.mean(np.diff(s_c))) if s_c.size > 1 else 1.0
            dy = float(np.mean(np.diff(y_c))) if y_c.size > 1 else 1.0
            uniform = np.allclose(np.diff(s_c), ds, rtol=1e-6) and np.allclose(
                np.diff(y_c), dy, rtol=1e-6
            )
            if not (uniform and abs(s_c[0]) < 1e-6 * ds and abs(np.mean(y_c)) < 0.5 * dy):
                raise InputError(
                    f"rolling.relief_file {path}: the coordinates s and y must be uniform, s "
                    "from 0 and y centred on the wheel centre",
                    "resample the map onto such a grid",
                )
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"rolling.relief_file {path} cannot be read as a relief map ({exc})",
                         fix) from None  # fmt: skip
    hmap = np.asarray(hmap, float)
    if hmap.ndim != 2 or hmap.size == 0:
        raise InputError(f"rolling.relief_file {path} holds an array of shape {hmap.shape}", fix)
    if not np.all(np.isfinite(hmap) | np.isnan(hmap)):
        raise InputError(f"rolling.relief_file {path} holds infinite heights", fix)
    return hmap, (ds, dy)


def rolling_dataset(
    result: RollingResult, memory: float, cfg: RollingConfig, inputs: dict, config_toml: str
) -> xr.Dataset:
    """The rolling.nc dataset of a run (names and units as the contract fixes them).

    The steady part starts at :func:`~tyreroad.contact.solver.rolling.steady_state_start` with the
    memory plus the time the contact window takes to pass a point; the resistance coefficient is
    averaged over it.

    Parameters
    ----------
    result : RollingResult
        The run.
    memory : float
        Memory time of the Green's functions [s]
        (:func:`~tyreroad.contact.solver.rolling.memory_time`).
    cfg : RollingConfig
        The ``[rolling]`` section of the run.
    inputs : dict
        Input datasets recorded in the provenance attributes.
    config_toml : str
        The run's configuration as TOML, recorded in the dataset.

    Returns
    -------
    xarray.Dataset
        Time series, wheel-frame force maps and the attributes (resistance coefficient [1],
        steady-state time [s], speed [m/s], radii [m], formulation, time step [s]).
    """
    contact_time = 2.0 * np.max(np.abs(result.window_x)) / result.speed
    steady = steady_state_start(result, memory + contact_time)
    mu = resistance_coefficient(result, steady)
    data = {
        "wheel_position": (("time",), result.wheel_position, var_attrs("m", "wheel centre x (X)")),
        "approach": (("time",), result.approach, var_attrs("m", "approach delta")),
        "total_force": (("time",), result.total_force, var_attrs("N", "total contact force")),
        "resistance_force": (
            ("time",),
            result.resistance_force,
            var_attrs("N", "horizontal reaction on the wheel, > 0 opposes the motion"),
        ),
        "input_power": (
            ("time",),
            result.input_power,
            var_attrs("W", "power delivered to the tread through the contact, sum F dw/dt"),
        ),
        "active_elements": (
            ("time",),
            result.active_elements.astype(np.int32),
            var_attrs("1", "elements in contact"),
        ),
        "element_force": (
            ("frame", "y", "x"),
            result.frame_force,
            var_attrs("N", "element contact force in the wheel frame"),
        ),
        "frame_offset": (
            ("frame",),
            result.frame_offset,
            var_attrs("m", "x of the map's centre column minus the wheel centre X"),
        ),
    }
    coords = {
        "time": ("time", result.time, var_attrs("s", "time")),
        "frame_time": ("frame", result.frame_time, var_attrs("s", "time of the force map")),
        "x": ("x", result.window_x, var_attrs("m", "x from the map's centre column (wheel frame)")),
        "y": ("y", result.y, var_attrs("m", "y from the wheel centre")),
    }
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        global_attrs(
            "rolling",
            config_toml,
            inputs=inputs,
            references=[
                "rolling: rigid belt on a flat stationary layer in the road frame, checked "
                "against the steady moving-frame (Doppler) solution"
            ],
            title="tyreroad rolling contact (road frame)",
        )
    )
    ds.attrs.update(
        rolling_resistance_coefficient=mu,
        steady_state_time=steady,
        speed=result.speed,
        radius=result.radius,
        crown_radius=result.crown_radius,
        formulation=result.formulation,
        time_step=result.dt,
        idealisation=(
            "rigid belt carrying a flat stationary layer, parabolic (small-angle) wheel profile, "
            "frictionless normal contact, no slip"
        ),
    )
    return ds


def force_psd(force: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Narrow-band PSD [N^2 Hz^-1] of the force fluctuation against frequency [Hz].

    Mean removed; Welch, Hann window, segments of up to 1/4 of the record, 50 % overlap.

    Parameters
    ----------
    force : ndarray
        Force time series [N].
    dt : float
        Time step [s].

    Returns
    -------
    frequency : ndarray
        Frequencies [Hz].
    psd : ndarray
        One-sided power spectral density [N^2 Hz^-1].
    """
    x = np.asarray(force, float) - np.mean(force)
    nper = max(8, min(x.size, 2 ** int(math.floor(math.log2(max(x.size // 4, 8))))))
    f, p = scipy.signal.welch(x, fs=1.0 / dt, window="hann", nperseg=nper, detrend=False)
    return f, p


# The per-step series of rolling.nc whose steady means and spreads :func:`steady_summary` gives.
STEADY_SERIES = ("total_force", "approach", "resistance_force", "input_power", "active_elements")


def steady_mask(time: np.ndarray, steady_time: float) -> np.ndarray:
    """The steps of the steady part: ``time >= steady_time``, the steps the resistance
    coefficient is averaged over (:func:`~tyreroad.contact.solver.rolling.resistance_coefficient`).

    Parameters
    ----------
    time : ndarray (n,)
        Times of the steps [s].
    steady_time : float
        Start of the steady part [s] (rolling.nc's ``steady_state_time``).

    Returns
    -------
    ndarray of bool (n,)
    """
    return np.asarray(time, float) >= steady_time


def correlation_steps(x: np.ndarray) -> int:
    """Steps until the autocorrelation of ``x`` (mean removed) first drops to zero or below.

    Direct sums (``numpy.correlate``, O(n^2)): exact to round-off at every lag, which decides the
    step where the autocorrelation crosses zero.

    Parameters
    ----------
    x : ndarray (n,)
        A series (any unit).

    Returns
    -------
    int
        The first lag [steps] with autocorrelation <= 0 (at least 1; ``n`` when it stays
        positive; 1 for a constant series).
    """
    d = np.asarray(x, float) - np.mean(x)
    power = float(d @ d)
    if power == 0.0:
        return 1
    lags = np.correlate(d, d, "full")[d.size - 1 :] / power
    below = np.flatnonzero(lags <= 0.0)
    return int(below[0]) if below.size else int(d.size)


def block_standard_error(x: np.ndarray, block: int) -> float:
    """Standard error of the mean of a correlated series by block averages (batch means).

    The series is cut into ``nb = n // block`` consecutive blocks (the remainder at the end is
    dropped; ``block`` is reduced so that at least 4 blocks remain, or 2 for n < 8) and the
    standard error is ``std(block means, ddof=1) / sqrt(nb)``: for blocks longer than the
    correlation time the block means are nearly independent. For a resistance whose mean over
    a block is a boundary term (a stored energy difference over the block's length) the block
    means are anti-correlated (their boundary terms telescope), so this errs on the large side.

    Parameters
    ----------
    x : ndarray (n,)
        The series (n >= 2).
    block : int
        Block length [steps].

    Returns
    -------
    float
        The standard error of ``mean(x)`` (unit of x).

    Raises
    ------
    ValueError
        Fewer than 2 values.
    """
    x = np.asarray(x, float)
    n = x.size
    if n < 2:
        raise ValueError(f"a standard error needs at least 2 values, got {n}")
    block = max(1, min(int(block), n // (4 if n >= 8 else 2)))
    blocks = n // block
    means = x[: blocks * block].reshape(blocks, block).mean(axis=1)
    return float(np.std(means, ddof=1) / math.sqrt(blocks))


def steady_standard_error(x: np.ndarray) -> float:
    """Standard error of the steady mean of ``x``: :func:`block_standard_error` over blocks of
    twice its correlation time (:func:`correlation_steps`), long enough for nearly independent
    block means.

    Parameters
    ----------
    x : ndarray (n,)
        The steady part of a series (n >= 2; any unit).

    Returns
    -------
    float
        The standard error of ``mean(x)`` (unit of x).
    """
    return block_standard_error(x, 2 * correlation_steps(x))


def steady_summary(ds: xr.Dataset) -> dict[str, float | int]:
    """The steady-state numbers of one rolling.nc: where its steady part starts, and the mean and
    standard deviation over it of every series of :data:`STEADY_SERIES` it holds.

    The steady part is the steps at ``time >= steady_state_time`` (:func:`steady_mask`), the
    part the dataset's ``rolling_resistance_coefficient`` is averaged over, so
    ``mean_resistance_force / mean_total_force`` is that coefficient. Standard errors of a mean
    need the series' correlation (O(n^2), :func:`steady_standard_error`) and are left to the
    caller that reports one.

    Parameters
    ----------
    ds : xr.Dataset
        A rolling dataset (the time series and the ``steady_state_time`` attribute [s]).

    Returns
    -------
    dict
        ``steady_state_time`` [s], ``steps`` (all), ``steady_steps``, and per series ``S``
        ``mean_S`` and ``std_S`` (population standard deviation) in the series' unit (total
        force [N], approach [m], resistance force [N], input power [W], active elements [1]).
    """
    time = np.asarray(ds["time"].values, float)
    steady_time = float(ds.attrs["steady_state_time"])
    part = steady_mask(time, steady_time)
    out: dict[str, float | int] = {
        "steady_state_time": steady_time,
        "steps": int(time.size),
        "steady_steps": int(np.count_nonzero(part)),
    }
    for name in STEADY_SERIES:
        if name in ds:
            values = np.asarray(ds[name].values)[part]
            out[f"mean_{name}"] = float(np.mean(values))
            out[f"std_{name}"] = float(np.std(values))
    return out


# A steady part shorter than this many steps, or than this fraction of the run, gets a warning:
# its means are a few steps' values (on a flat road the approach still ripples as elements pass,
# ~2-5 steps per element at 10-20 m/s and 51.2 kHz; on a rough road the correlation time is
# longer), not a steady state's.
STEADY_MIN_STEPS = 8
STEADY_MIN_FRACTION = 0.1


def steady_notes(ds: xr.Dataset) -> list[str]:
    """A warning when a rolling.nc's steady part is too short to average (fewer than
    :data:`STEADY_MIN_STEPS` steps or :data:`STEADY_MIN_FRACTION` of the run): the run ended
    before the Green's functions' memory plus the contact's passage, so the coefficient and the
    steady means are those of its last few steps.

    Parameters
    ----------
    ds : xr.Dataset
        A rolling dataset.

    Returns
    -------
    list of str
        The warning, or nothing.
    """
    s = steady_summary(ds)
    n, steps = s["steady_steps"], s["steps"]
    if n >= STEADY_MIN_STEPS and n >= STEADY_MIN_FRACTION * steps:
        return []
    speed = float(ds.attrs.get("speed", 0.0))
    time = np.asarray(ds["time"].values, float)
    start_distance = speed * (s["steady_state_time"] - time[0]) if speed > 0 else 0.0
    return [
        f"only {n} of the run's {steps} steps are steady (from t = "
        f"{1e3 * s['steady_state_time']:.3g} ms): the rolling resistance coefficient and the "
        "steady means average those steps alone, not a steady state; roll a longer "
        f"rolling.distance (the steady part starts ~{1e3 * start_distance:.3g} mm in)"
    ]


def third_octave_levels(frequency: np.ndarray, psd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """1/3-octave band levels [dB re 1 N] of a one-sided PSD.

    L = 10 log10(integral of the PSD over the band / (1 N)^2), bands with exact centres
    1000 * 2^(n/3) Hz (IEC 61260 base-2), edges at 2^(+-1/6) times the centre; bands fully inside
    the PSD's range only.

    Parameters
    ----------
    frequency : ndarray
        Evenly spaced frequencies [Hz] from 0 (as :func:`force_psd` gives them).
    psd : ndarray
        One-sided PSD [N^2 Hz^-1] at ``frequency``.

    Returns
    -------
    centres : ndarray
        Band centre frequencies [Hz].
    levels : ndarray
        Band levels [dB re 1 N] (-inf for a band without power).
    """
    df = frequency[1] - frequency[0]
    n = np.arange(-30, 14)
    centres = 1000.0 * 2.0 ** (n / 3)
    lo, hi = centres * 2 ** (-1 / 6), centres * 2 ** (1 / 6)
    keep = (lo >= frequency[1]) & (hi <= frequency[-1])
    levels = []
    for a, b in zip(lo[keep], hi[keep], strict=True):
        inside = (frequency >= a) & (frequency < b)
        power = float(np.sum(psd[inside]) * df)
        levels.append(10 * math.log10(power) if power > 0 else -np.inf)
    return centres[keep], np.asarray(levels)


def road_strip(cfg, base_dir=None) -> np.ndarray:
    """Element heights z_max [m] of the strip ``[road]`` origin / ``[grid]`` of a config.

    The rigid formulation's road when no springs.nc is given.

    Parameters
    ----------
    cfg : Config
        A run configuration with ``[road]`` and ``[grid]`` sections.
    base_dir : path-like, optional
        Folder that relative road paths are taken from.

    Returns
    -------
    ndarray (ny, nx)
        Element heights z_max [m].
    """
    from tyreroad.contact.interface.springs import discretise
    from tyreroad.contact.road.windows import load_road

    road = load_road(cfg.road, base_dir)
    samples = discretise(
        road,
        cfg.road.origin,
        cfg.grid.element_size,
        cfg.grid.elements,
        cfg.road.max_missing_fraction,
    )
    nx, ny = cfg.grid.elements
    return np.asarray(samples.z_max, float).reshape(ny, nx)


def read_rolling(path) -> xr.Dataset:
    """Read and validate a rolling.nc (:data:`tyreroad.schema.ROLLING`) and its integrity
    (:func:`tyreroad.integrity.rolling_problems`: every value finite).

    Parameters
    ----------
    path : path-like
        The rolling.nc file.

    Returns
    -------
    xarray.Dataset
        The dataset.

    Raises
    ------
    InputError
        The file does not exist.
    DatasetError
        The file is unreadable, does not follow the schema or holds NaN or inf values.
    """
    from tyreroad.integrity import require
    from tyreroad.schema import ROLLING, read_dataset

    return require(read_dataset(path, ROLLING), "rolling", path)


__all__ = [
    "STEADY_SERIES",
    "RollingConfig",
    "block_standard_error",
    "check_speed",
    "compute_rolling",
    "correlation_steps",
    "dumps_toml",
    "force_psd",
    "read_rolling",
    "rolling_dataset",
    "steady_mask",
    "steady_notes",
    "steady_standard_error",
    "steady_summary",
    "third_octave_levels",
]

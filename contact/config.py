"""Config sections read by the contact stage: ``[road]``, ``[road.synthetic]``, ``[springs]``,
``[contact]``, and by the rolling stage: ``[rolling]``. Defaults are the paper's standard case
(Andersson & Kropp 2008, sec. 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from tyreroad.config import Section, check, option


def deepest_approach(cfg: ContactConfig) -> float:
    """The largest approach a contact config asks for [m] (ramp, or a history's preload plus
    amplitude).

    Parameters
    ----------
    cfg : ContactConfig
        The loading.
    """
    if cfg.loading == "history" and cfg.history in ("harmonic", "impulse"):
        return cfg.preload + cfg.amplitude
    if cfg.loading == "history" and cfg.history == "ramp":
        return max(cfg.max_approach, cfg.speed * cfg.duration)
    return cfg.max_approach


# Largest approach as a fraction of the tread thickness: beyond a nominal compressive strain of
# 50 % the small-strain (linear) layer model and the springs' punch solution mean nothing, and an
# approach of the whole thickness would press the tread through to its base.
MAX_APPROACH_FRACTION = 0.5


def check_approach(cfg: ContactConfig, thickness: float, where: str = "the tread") -> None:
    """Refuse an approach beyond ``MAX_APPROACH_FRACTION`` of the tread thickness.

    Parameters
    ----------
    cfg : ContactConfig
        The loading.
    thickness : float
        Tread thickness [m].
    where : str
        What the thickness belongs to (for the message).
    """
    deepest = deepest_approach(cfg)
    if deepest > MAX_APPROACH_FRACTION * thickness:
        from tyreroad.errors import ConfigError

        deeper = "deeper than the tread" if deepest >= thickness else "over half of it"
        raise ConfigError(
            f"contact.max_approach: the approach reaches {deepest:g} m into {where} of "
            f"thickness {thickness:g} m ({deeper}): a linear layer cannot be compressed by "
            f"more than {100 * MAX_APPROACH_FRACTION:g} % of its thickness",
            f"lower contact.max_approach (or preload + amplitude) below "
            f"{MAX_APPROACH_FRACTION * thickness:g} m, typically a few percent of the thickness "
            "(the paper: 2e-4 m into 0.01 m)",
        )


def check_rolling(
    cfg: RollingConfig,
    sampling_frequency: float,
    strip_width: float,
    strip_length: float,
    thickness: float | None = None,
) -> None:
    """Refuse ``[rolling]`` values the rolling stage cannot honour with the Green's functions'
    time step and the strip: more force maps per second than time steps (they would silently be
    none), a wheel centre off the strip across it, a roll that ends beyond the strip's end (the
    solver's finer check, window included, stays in ``contact.solver.rolling.roll``), a
    prescribed approach beyond ``MAX_APPROACH_FRACTION`` of the tread (as for ``[contact]``).

    Parameters
    ----------
    cfg : RollingConfig
        ``[rolling]``.
    sampling_frequency : float
        Sampling frequency of the Green's functions [Hz] (one time step each 1/fs).
    strip_width : float
        Width of the road strip across the rolling direction [m].
    strip_length : float
        Its length along the rolling direction [m].
    thickness : float, optional
        Tread thickness [m] (None: a half-space, no limit).
    """
    from tyreroad.errors import ConfigError

    if cfg.frame_rate > sampling_frequency * (1 + 1e-9):
        raise ConfigError(
            f"rolling.frame_rate = {cfg.frame_rate:g} Hz is above the time steps' rate "
            f"{sampling_frequency:g} Hz: a force map is recorded at most once per time step",
            f"give rolling.frame_rate <= {sampling_frequency:g} Hz (or 0 for no maps)",
        )
    if abs(cfg.lateral_offset) >= strip_width / 2:
        raise ConfigError(
            f"rolling.lateral_offset = {cfg.lateral_offset:g} m puts the wheel centre off the "
            f"strip, which is {strip_width:g} m wide",
            f"give |rolling.lateral_offset| < {strip_width / 2:g} m (0: the middle of the strip)",
        )
    if cfg.approach is not None and thickness is not None:
        if cfg.approach > MAX_APPROACH_FRACTION * thickness:
            raise ConfigError(
                f"rolling.approach = {cfg.approach:g} m into a tread of thickness {thickness:g} m "
                f"is more than {100 * MAX_APPROACH_FRACTION:g} % of it: a linear layer cannot be "
                "compressed that far",
                f"give rolling.approach below {MAX_APPROACH_FRACTION * thickness:g} m (or a "
                "rolling.load instead)",
            )
    end = cfg.start + cfg.distance
    if end >= strip_length:
        raise ConfigError(
            f"the wheel leaves the road strip: rolling.start + rolling.distance = {end:g} m "
            f"ends beyond the strip, which is {strip_length:g} m long",
            f"roll a shorter rolling.distance (less than {strip_length - cfg.start:g} m from "
            "rolling.start, minus half the contact window), or use a longer strip "
            "([grid] elements)",
        )


@dataclass(frozen=True)
class SyntheticRoadConfig(Section):
    """A seeded random self-affine road (used when [road] names no file)."""

    NAME = "road.synthetic"
    recipe: str = option("dense_asphalt_0_8", doc="named recipe; the keys below override it")
    seed: int = option(2008, doc="random seed", ge=0)
    size: tuple[float, ...] = option(
        (0.1, 0.05), doc="road size [Lx, Ly]", units="m", length=2, gt=0
    )
    resolution: float = option(38e-6, doc="sample spacing", units="m", gt=0)
    rolloff_wavelength: float | None = option(None, doc="roll-off wavelength", units="m", gt=0)
    cutoff_wavelength: float | None = option(None, doc="short-wavelength cut-off", units="m", gt=0)
    hurst: float | None = option(None, doc="Hurst exponent H", gt=0, lt=1)
    rms: float | None = option(None, doc="target rms height", units="m", gt=0)
    mpd: float | None = option(None, doc="target mean profile depth (ISO 13473-1)", units="m", gt=0)
    skewness: float | None = option(
        None, doc="target height skewness (asphalt: negative), by a monotone transform", ge=-3, le=3
    )
    chipping_sizes: tuple[float, ...] | None = option(
        None,
        doc="chippings recipes: size range [d_min, d_max] of the surface stones (Fuller grading)",
        units="m",
        length=2,
        gt=0,
    )
    coverage: float | None = option(
        None, doc="chippings recipes: target area fraction covered by stones", gt=0, lt=0.9
    )
    microtexture_rms: float | None = option(
        None, doc="chippings recipes: rms of the short-wavelength microtexture", units="m", ge=0
    )
    microtexture_hurst: float | None = option(
        None, doc="chippings recipes: Hurst exponent of the microtexture", gt=0, lt=1
    )
    microtexture_wavelengths: tuple[float, ...] | None = option(
        None,
        doc="chippings recipes: [shortest, longest] microtexture wavelength",
        units="m",
        length=2,
        gt=0,
    )
    amplitude: float | None = option(
        None, doc="'sinusoid' recipe: amplitude of z = A sin(2 pi x / wavelength)", units="m", ge=0
    )
    wavelength: float | None = option(
        None, doc="'sinusoid' recipe: wavelength along x", units="m", gt=0
    )


@dataclass(frozen=True)
class RoadConfig(Section):
    """The road: a scan file or a synthetic road, and the contact window on it."""

    NAME = "road"
    file: str | None = option(
        None, doc="road scan (x3p, sdf, sur, plu, opd, gwy, txt, csv, nc)", path=True
    )
    units: str | None = option(
        None, doc="height/length unit when the file does not say", choices=("m", "mm", "um", "nm")
    )
    origin: tuple[float, ...] = option(
        (0.0, 0.0), doc="lower-left corner of the contact window on the road", units="m", length=2
    )
    detrend: str = option("plane", doc="detrending", choices=("none", "mean", "plane", "line"))
    fill_missing: bool = option(True, doc="interpolate drop-outs (NaN) in the scan")
    max_missing_fraction: float = option(
        0.05, doc="largest fraction of missing samples allowed in the window", ge=0, le=1
    )
    despike: float | None = option(
        None, doc="remove spikes beyond this many local standard deviations", gt=0
    )
    resolution: float | None = option(
        None, doc="sample spacing when the file does not give its lateral size", units="m", gt=0
    )
    profile_width: float = option(
        0.04, doc="width across which a profile is extruded into an areal road", units="m", gt=0
    )
    synthetic: SyntheticRoadConfig | None = option(
        None, doc="[road.synthetic] table: a generated road instead of a file"
    )


@dataclass(frozen=True)
class SpringsConfig(Section):
    """Interfacial springs (paper sec. 2.6, eqs. 34-36)."""

    NAME = "springs"
    representation: str = option(
        "table",
        doc="'table' (monotone) or 'polynomial' (paper, degree 10)",
        choices=("table", "polynomial"),
    )
    law: str = option(
        "punch",
        doc="'punch' (the paper's flat-punch estimate, eqs. 34-36) or 'calibrated' (each "
        "element's own roughness solved at scan resolution, isolated; table representation)",
        choices=("punch", "calibrated"),
    )
    polynomial_degree: int = option(10, doc="degree of the polynomial representation", ge=1, le=20)
    law_samples: int = option(64, doc="samples of each element's law in springs.nc", ge=8)
    modulus_frequency: float = option(
        0.0, doc="frequency at which the tread modulus is taken for the springs", units="Hz", ge=0
    )
    polynomial_range: float = option(
        0.5,
        doc="the polynomial is fitted on [0, polynomial_range * (z_max - z_min)] (capped at "
        "saturation_fraction) and continues linearly beyond",
        gt=0,
        lt=1,
    )
    saturation_fraction: float = option(
        0.98,
        doc="each law is tabulated up to this fraction of its saturation compression "
        "z_max - z_min; beyond, the spring continues linearly with its last stiffness",
        gt=0.5,
        lt=1,
    )


@dataclass(frozen=True)
class ContactConfig(Section):
    """Contact solver and loading (paper sec. 2.5, 3)."""

    NAME = "contact"
    formulation: str = option("springs", doc="interfacial law", choices=("springs", "rigid"))
    method: str = option(
        "static",
        doc="'static' (g_static) or 'time' (time stepping, paper)",
        choices=("static", "time"),
    )
    loading: str = option(
        "ramp",
        doc="'ramp' (quasi-static approach steps) or 'history' (prescribed delta(t))",
        choices=("ramp", "history"),
    )
    max_approach: float = option(2e-4, doc="largest approach delta", units="m", gt=0)
    approach_steps: int = option(100, doc="approach steps of the ramp", ge=1)
    unload: bool = option(False, doc="also unload back to zero approach")
    steps_per_approach: int | None = option(
        None, doc="time steps per approach step with method='time' (default Ng + 1)", ge=1
    )
    history: str = option(
        "ramp",
        doc="delta(t) shape for loading='history'",
        choices=("ramp", "harmonic", "impulse", "file"),
    )
    history_file: str | None = option(
        None, doc="two-column text: time [s], approach [m]", path=True
    )
    duration: float = option(0.01, doc="length of a prescribed history", units="s", gt=0)
    speed: float = option(0.02, doc="approach speed of a 'ramp' history", units="m/s", gt=0)
    amplitude: float = option(
        2e-5, doc="amplitude of a 'harmonic'/'impulse' history", units="m", ge=0
    )
    frequency: float = option(500.0, doc="frequency of a 'harmonic' history", units="Hz", gt=0)
    preload: float = option(
        1e-4, doc="static approach about which a history moves", units="m", ge=0
    )
    tolerance: float = option(1e-10, doc="Newton tolerance, relative", gt=0, lt=1e-2)
    max_iterations: int = option(50, doc="Newton iterations per step", ge=1)
    saturation: str = option(
        "record",
        doc="springs at saturation: 'record' (count them per step) or 'error' (stop)",
        choices=("record", "error"),
    )
    history_kernel: str = option(
        "spectral",
        doc="history convolution: 'spectral' (FFT, fast) or 'dense' (reference)",
        choices=("spectral", "dense"),
    )
    predictor: str = option(
        "quadratic",
        doc="warm start of time steps: 'quadratic' extrapolation or 'adaptive' (order up to 5, "
        "~40 % fewer Newton iterations; results agree to the Newton tolerance)",
        choices=("quadratic", "adaptive"),
    )
    history_block: int | None = option(
        None,
        doc="time block of the partitioned history convolution (reference path: default "
        "~sqrt(Ng log Ng); compiled engine: its partition length, default 32 for Ng = 256)",
        ge=1,
    )

    def __post_init__(self) -> None:
        check(
            self.max_approach < 0.01,
            "contact.max_approach",
            f"{self.max_approach} m is far beyond any tread indentation",
            "give the approach in metres, e.g. 2e-4 for 0.2 mm",
        )


@dataclass(frozen=True)
class RollingConfig(Section):
    """A wheel rolling over the road strip (road frame; see tyreroad.contact.solver.rolling)."""

    NAME = "rolling"
    speed: float = option(20.0, doc="rolling speed along +x", units="m/s", gt=0)
    radius: float = option(0.3, doc="wheel radius in the rolling direction", units="m", gt=0)
    crown_radius: float = option(
        math.inf, doc="crown radius across the wheel (inf: a cylinder)", units="m", gt=0
    )
    load: float | None = option(
        None, doc="constant axle load (default 1000 N unless an approach is given)", units="N"
    )
    approach: float | None = option(None, doc="prescribed approach instead of a load", units="m")
    start: float = option(
        0.02, doc="wheel centre x at t = 0 from the strip's lower-left corner", units="m", ge=0
    )
    distance: float = option(0.2, doc="distance rolled", units="m", gt=0)
    lateral_offset: float = option(
        0.0, doc="wheel centre y from the middle of the strip", units="m"
    )
    wheel_mass: float = option(
        0.0, doc="wheel mass for a vertical degree of freedom (0: constant load)", units="kg", ge=0
    )
    frame_rate: float = option(
        2000.0, doc="force maps in the wheel frame per second (0: none)", units="Hz", ge=0
    )
    window: int | None = option(
        None, doc="columns of the moving contact window (default from the rest state)", ge=4
    )
    # tread-pattern relief (tyreroad.contact.solver.rolling.tread_relief): in the tread's own
    # coordinates, period = the circumference 2 pi radius; grooves are elements without rubber
    groove_pitch: float | None = option(
        None,
        doc="pitch of transverse tread grooves along the circumference (rounded to a whole "
        "number around it; none: no transverse grooves)",
        units="m",
        gt=0,
    )
    groove_width: float = option(
        0.0, doc="width of the transverse grooves along the circumference", units="m", ge=0
    )
    longitudinal_grooves: tuple[float, ...] | None = option(
        None, doc="lateral centres of longitudinal grooves from the wheel centre", units="m"
    )
    longitudinal_groove_width: float = option(
        0.0, doc="width of the longitudinal grooves", units="m", ge=0
    )
    relief_file: str | None = option(
        None,
        doc="tread relief height map (.npy: rows across, columns along the circumference; "
        ".nc: relief(y, s)); > 0 recessed, NaN no rubber",
        path=True,
    )
    relief_spacing: tuple[float, ...] | None = option(
        None, doc="sample spacing [along, across] of a .npy relief_file", units="m", length=2
    )
    relief_phase: float = option(
        0.0, doc="tread coordinate along the circumference in contact at t = 0", units="m", ge=0
    )

    def __post_init__(self) -> None:
        check(
            self.groove_pitch is None or 0 < self.groove_width < self.groove_pitch,
            "rolling.groove_width",
            f"{self.groove_width} m with a groove pitch of {self.groove_pitch} m",
            "give a groove width > 0 and below rolling.groove_pitch",
        )
        check(
            not self.longitudinal_grooves or self.longitudinal_groove_width > 0,
            "rolling.longitudinal_groove_width",
            "longitudinal grooves without a width",
            "give rolling.longitudinal_groove_width > 0 (metres)",
        )
        check(
            self.relief_file is None or str(self.relief_file).endswith((".npy", ".nc")),
            "rolling.relief_file",
            f"{self.relief_file!r} is neither a .npy nor a .nc file",
            "give a NumPy array (.npy, with rolling.relief_spacing) or a netCDF file with "
            "relief(y, s) [m]",
        )
        check(
            not (self.relief_file and str(self.relief_file).endswith(".npy"))
            or (self.relief_spacing is not None and min(self.relief_spacing) > 0),
            "rolling.relief_spacing",
            "a .npy relief map needs its sample spacing",
            "give rolling.relief_spacing = [along, across] in metres, both > 0",
        )
        if self.load is None and self.approach is None:
            object.__setattr__(self, "load", 1000.0)  # the default: a constant axle load
        check(
            not (self.load is not None and self.approach is not None),
            "[rolling]",
            "both load and approach are given",
            "keep one: load = ... (constant axle load) or approach = ... (prescribed)",
        )
        check(
            self.load is None or self.load > 0,
            "rolling.load",
            f"{self.load} N is not a load",
            "give a load > 0 in newtons",
        )
        check(
            self.approach is None or 0 < self.approach < 0.01,
            "rolling.approach",
            f"{self.approach} m is not a tread indentation",
            "give the approach in metres, e.g. 1e-4",
        )

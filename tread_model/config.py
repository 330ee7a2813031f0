"""Config sections read by the tread-model stage: ``[tread]``, ``[tread.modulus]``, ``[grid]``,
``[greens]``. Defaults are the paper's standard case (Andersson & Kropp 2008, sec. 3)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from tyreroad.config import Section, check, option
from tyreroad.errors import ConfigError
from tyreroad.tread_model.layer import BASES

MODULUS_MODELS = ("constant", "zener", "fractional_zener", "prony", "table")


# The [tread.modulus] keys each model reads, besides 'model' itself.
MODEL_KEYS = {
    "constant": {"youngs_modulus"},
    "zener": {"relaxed", "unrelaxed", "relaxation_time"},
    "fractional_zener": {"relaxed", "unrelaxed", "relaxation_time", "alpha"},
    "prony": {"relaxed", "prony_moduli", "prony_times"},
    "table": {
        "table_file", "table_frequency", "table_storage", "table_loss", "reference_temperature",
        "temperature", "wlf_c1", "wlf_c2", "table_representation", "kk_tolerance",
    },
}  # fmt: skip


# Plausible ranges of the tread's material constants, for unit slips (a modulus in MPa, a density
# in g/cm^3): rubber compounds span ~0.1 MPa (soft gels) to ~1 GPa (glassy, far above the
# transition); nothing softer than 10 kPa or stiffer than steel (200 GPa) is a tread.
MODULUS_RANGE = (1e4, 2e11)  # [Pa]
DENSITY_RANGE = (100.0, 20000.0)  # [kg/m^3]: foams .. tungsten-filled compounds
THICKNESS_MIN = 1e-5  # [m]: a 10 um film is no tread layer
ELEMENT_SIZE_MIN = 1e-6  # [m]: below any road scan's lateral resolution


def check_modulus(where: str, value: float) -> None:
    """Refuse a modulus outside MODULUS_RANGE, recognising a value given in MPa.

    Parameters
    ----------
    where : str
        The config key.
    value : float
        Its value [Pa].
    """
    lo, hi = MODULUS_RANGE
    if lo <= value <= hi:
        return
    if lo <= value * 1e6 <= hi:
        raise ConfigError(
            f"{where} = {value:g} Pa is not the modulus of a tread compound (it looks like MPa)",
            f"did you mean {value * 1e6:g} Pa? moduli are in Pa: write {where} = {value * 1e6:g}",
        )
    raise ConfigError(
        f"{where} = {value:g} Pa is outside the moduli of tread compounds ({lo:g} .. {hi:g} Pa)",
        f"give {where} in Pa, e.g. 25e6 for 25 MPa",
    )


def static_modulus(modulus: ModulusConfig) -> float | None:
    """E at 0 Hz [Pa] of a modulus config, None for a table (read later).

    Parameters
    ----------
    modulus : ModulusConfig
        ``[tread.modulus]``.
    """
    if modulus.model == "constant":
        return modulus.youngs_modulus
    if modulus.model == "table":
        return None
    return modulus.relaxed


def check_record(tread: TreadConfig, grid: GridConfig, greens: GreensConfig) -> None:
    """Refuse a Green's function record shorter than the tread's slowest wave transit.

    The response of the layer settles only after shear waves (speed ``c_s = sqrt(G/rho)``,
    ``G = E0 / (2 (1 + nu))``, the relaxed modulus: the slowest) have crossed the layer and come
    back, ``2 h / c_s`` (the element size for a half-space). A record ``samples /
    sampling_frequency`` shorter than that cannot reach the static compliance, which the static
    sum check would find only after the whole computation.

    Parameters
    ----------
    tread, grid, greens : TreadConfig, GridConfig, GreensConfig
        The sections of the tread-model stage.
    """
    e0 = static_modulus(tread.modulus)
    if e0 is None:
        return
    c_s = math.sqrt(e0 / (2.0 * (1.0 + tread.poisson_ratio) * tread.density))
    length = grid.element_size if tread.base == "halfspace" else 2.0 * tread.thickness
    transit = length / c_s
    record = greens.samples / greens.sampling_frequency
    if record < transit:
        raise ConfigError(
            f"the Green's function record ({greens.samples} samples at "
            f"{greens.sampling_frequency:g} Hz = {record:.3g} s) is shorter than the tread's "
            f"slowest wave transit ({transit:.3g} s: shear waves at {c_s:.3g} m/s over "
            f"{length:g} m), so g can never settle to the static compliance",
            f"lower greens.sampling_frequency to <= {greens.samples / transit:.4g} Hz or raise "
            f"greens.samples to >= {math.ceil(transit * greens.sampling_frequency)} (the paper: "
            "256 at 51200 Hz)",
        )


class ConfigWarning(UserWarning):
    """A config value that is valid but has no effect."""


@dataclass(frozen=True)
class ModulusConfig(Section):
    """Complex Young's modulus E(omega) of the tread compound."""

    NAME = "tread.modulus"
    model: str = option("zener", doc="modulus model", choices=MODULUS_MODELS)
    youngs_modulus: float = option(
        25e6, doc="E of the 'constant' (elastic) model", units="Pa", gt=0
    )
    relaxed: float = option(
        25e6, doc="E at 0 Hz (zener, fractional_zener, prony)", units="Pa", gt=0
    )
    unrelaxed: float = option(
        75e6, doc="E at infinite frequency (zener, fractional_zener)", units="Pa", gt=0
    )
    relaxation_time: float = option(
        6.217e-6, doc="relaxation time (zener, fractional_zener)", units="s", gt=0
    )
    alpha: float = option(1.0, doc="fractional order of fractional_zener (1 = zener)", gt=0, le=1)
    prony_moduli: tuple[float, ...] = option(
        (50e6,), doc="Prony series moduli E_i added to 'relaxed'", units="Pa", gt=0
    )
    prony_times: tuple[float, ...] = option(
        (6.217e-6,), doc="Prony series relaxation times tau_i", units="s", gt=0
    )
    table_file: str | None = option(
        None,
        doc="CSV/text master curve: frequency [Hz], storage E' [Pa], loss E'' [Pa]",
        path=True,
    )
    table_frequency: tuple[float, ...] | None = option(
        None, doc="inline master curve frequencies (instead of table_file)", units="Hz", gt=0
    )
    table_storage: tuple[float, ...] | None = option(
        None, doc="inline master curve storage modulus E'", units="Pa", gt=0
    )
    table_loss: tuple[float, ...] | None = option(
        None, doc="inline master curve loss modulus E''", units="Pa", ge=0
    )
    reference_temperature: float = option(
        293.15, doc="temperature of the master curve (table)", units="K", gt=0
    )
    temperature: float = option(
        293.15, doc="temperature to shift the master curve to", units="K", gt=0
    )
    wlf_c1: float = option(8.86, doc="WLF constant C1 (table)")
    wlf_c2: float = option(101.6, doc="WLF constant C2 (table)", units="K", gt=0)
    table_representation: str = option(
        "interpolate",
        doc="table: 'interpolate' the data log-log, or 'prony_fit': the causal non-negative "
        "Prony series fitted by the Kramers-Kronig check",
        choices=("interpolate", "prony_fit"),
    )
    kk_tolerance: float = option(
        0.05,
        doc="table: largest Kramers-Kronig (causal Prony fit) misfit, relative to |E*|, "
        "accepted without a warning",
        units="1",
        gt=0,
    )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, where: str | None = None) -> ModulusConfig:
        """The section from its TOML table; warns about keys the chosen model ignores.

        Parameters
        ----------
        data : Mapping or None
            The ``[tread.modulus]`` table.
        where : str, optional
            Where the table came from, for messages.

        Returns
        -------
        ModulusConfig
            The validated section.

        Raises
        ------
        tyreroad.errors.ConfigError
            For unknown keys or invalid values.
        """
        section = super().from_dict(data, where)
        # Only values that differ from the defaults: a config written back in full (as datasets
        # record it) repeats every key and must read silently.
        default = cls()
        unused = sorted(
            key
            for key in set(data or {}) - MODEL_KEYS[section.model] - {"model"}
            if getattr(section, key) != getattr(default, key)
        )
        if unused:
            warnings.warn(
                f"[tread.modulus] model = '{section.model}' does not use {', '.join(unused)}: "
                "ignored (set model to the one these keys belong to, or remove them)",
                ConfigWarning,
                stacklevel=2,
            )
        return section

    def __post_init__(self) -> None:
        used = MODEL_KEYS[self.model] & {"youngs_modulus", "relaxed", "unrelaxed"}
        for key in sorted(used):
            check_modulus(f"tread.modulus.{key}", getattr(self, key))
        if self.model == "prony":
            for i, value in enumerate(self.prony_moduli):
                check_modulus(f"tread.modulus.prony_moduli[{i}]", value)
        if self.model in ("zener", "fractional_zener"):
            check(
                self.unrelaxed > self.relaxed,
                "[tread.modulus]",
                f"unrelaxed ({self.unrelaxed:g} Pa) must exceed relaxed ({self.relaxed:g} Pa)",
                "set unrelaxed > relaxed, or use model = 'constant' for an elastic tread",
            )
        if self.model == "prony":
            check(
                len(self.prony_moduli) == len(self.prony_times) and len(self.prony_moduli) > 0,
                "[tread.modulus]",
                f"prony_moduli has {len(self.prony_moduli)} entries, prony_times "
                f"{len(self.prony_times)}",
                "give one relaxation time per Prony modulus",
            )
        if self.model == "table":
            inline = (self.table_frequency, self.table_storage, self.table_loss)
            check(
                self.table_file is not None or all(v is not None for v in inline),
                "[tread.modulus]",
                "model = 'table' needs table_file or table_frequency/table_storage/table_loss",
                "point table_file to a CSV of frequency [Hz], E' [Pa], E'' [Pa]",
            )


@dataclass(frozen=True)
class TreadConfig(Section):
    """The tread: a viscoelastic layer on a rigid base (bonded or sliding), or a half-space."""

    NAME = "tread"
    thickness: float = option(0.01, doc="layer thickness h", units="m", gt=0)
    density: float = option(1100.0, doc="mass density", units="kg/m^3", gt=0)
    poisson_ratio: float = option(0.48, doc="Poisson ratio nu", units="1", gt=-1, lt=0.5)
    base: str = option("bonded", doc="layer/base interface or half-space", choices=BASES)
    modulus: ModulusConfig = option(default_factory=ModulusConfig, doc="[tread.modulus] table")

    def __post_init__(self) -> None:
        check(
            self.thickness < 1.0,
            "tread.thickness",
            f"{self.thickness} m is not a tread thickness",
            "give the thickness in metres, e.g. 0.01 for 10 mm",
        )
        check(
            self.thickness >= THICKNESS_MIN,
            "tread.thickness",
            f"{self.thickness:g} m is thinner than any tread layer (>= {THICKNESS_MIN:g} m)",
            "give the thickness in metres, e.g. 0.01 for 10 mm",
        )
        lo, hi = DENSITY_RANGE
        if not lo <= self.density <= hi:
            if lo <= self.density * 1000.0 <= hi:
                raise ConfigError(
                    f"tread.density = {self.density:g} kg/m^3 is not a rubber density (it looks "
                    "like g/cm^3)",
                    f"did you mean {self.density * 1000:g} kg/m^3? write tread.density = "
                    f"{self.density * 1000:g}",
                )
            raise ConfigError(
                f"tread.density = {self.density:g} kg/m^3 is outside {lo:g} .. {hi:g} kg/m^3",
                "give the density in kg/m^3, e.g. 1100 for rubber",
            )


@dataclass(frozen=True)
class GridConfig(Section):
    """The regular element grid of the contact window (paper sec. 2.1)."""

    NAME = "grid"
    element_size: float = option(1e-3, doc="edge of a square contact element", units="m", gt=0)
    elements: tuple[int, ...] = option((20, 20), doc="number of elements [nx, ny]", length=2, ge=1)

    def __post_init__(self) -> None:
        check(
            self.element_size < 0.1,
            "grid.element_size",
            f"{self.element_size} m is not a contact element size",
            "give the element size in metres, e.g. 1e-3 for 1 mm",
        )
        check(
            self.element_size >= ELEMENT_SIZE_MIN,
            "grid.element_size",
            f"{self.element_size:g} m is finer than any road scan resolves "
            f"(>= {ELEMENT_SIZE_MIN:g} m)",
            "give the element size in metres, e.g. 1e-3 for 1 mm",
        )

    @property
    def nx(self) -> int:
        """Elements along x."""
        return self.elements[0]

    @property
    def ny(self) -> int:
        """Elements along y."""
        return self.elements[1]


@dataclass(frozen=True)
class GreensConfig(Section):
    """Time sampling of the Green's functions (paper sec. 3: 256 samples at 51.2 kHz)."""

    NAME = "greens"
    sampling_frequency: float = option(51200.0, doc="sampling frequency f_s", units="Hz", gt=0)
    samples: int = option(256, doc="length Ng of the Green's functions", ge=2)
    # numerical knobs of the element integral and the time-domain transform (the modules
    # element and timedomain); the defaults converge the self term to better than 0.1 %
    frequency_oversampling: int = option(
        4,
        doc="internal frequency spacing df = sampling_frequency / (this * samples); the record "
        "is free of wrap-around for t < this/2 * samples / sampling_frequency",
        ge=2,
    )
    taper_start: float = option(
        0.4, doc="low-pass taper: pass band up to this fraction of sampling_frequency", gt=0, lt=0.5
    )
    taper_end: float = option(
        0.5, doc="low-pass taper: zero from this fraction of sampling_frequency", gt=0, le=0.5
    )
    wavenumber_max: float = option(
        30.0,
        doc="largest wavenumber of the remainder integral, times element_size",
        units="1",
        gt=1.0,
    )
    wavenumber_resolution: float = option(
        0.04,
        doc="relative width of the Gauss-Legendre wavenumber panels (8 nodes each)",
        units="1",
        gt=0,
        le=0.5,
    )
    stored_response_offsets: int = option(
        20,
        doc="store the element frequency response for offsets up to this many elements",
        ge=0,
    )
    static_sum_tolerance: float = option(
        0.005,
        doc="largest relative miss of dt*sum(g) against g_static (where |g_static| > 1 % "
        "of the self term) before the record is refused as too short",
        units="1",
        gt=0,
    )

    def __post_init__(self) -> None:
        check(
            self.taper_end > self.taper_start,
            "[greens]",
            f"taper_end ({self.taper_end}) must exceed taper_start ({self.taper_start})",
            "set e.g. taper_start = 0.4, taper_end = 0.5 (fractions of sampling_frequency)",
        )

"""Complex Young's modulus E(omega) of the tread compound: causal linear viscoelastic models.

Convention: time factor e^{i omega t}, so a passive (dissipative) material has E'' >= 0 for
omega > 0, and E(-omega) = conj(E(omega)) (real time signals). Every model here is causal: its
E(omega) is the Fourier transform of a relaxation function that vanishes for t < 0, so E' and
E'' obey the Kramers-Kronig relations (e.g. N.W. Tschoegl, The Phenomenological Theory of Linear
Viscoelastic Behavior, Springer 1989, doi:10.1007/978-3-642-73602-5, ch. 4 and 7).

Models
------
- ``constant``: E(omega) = E (elastic).
- ``zener`` (standard linear solid, relaxation form):
  E(omega) = E0 + (Einf - E0) i omega tau / (1 + i omega tau). The default (E0 = 25 MPa,
  Einf = 75 MPa, tau = 6.217 us) gives 25 MPa at 0 Hz and 50 + 25i MPa at 25.6 kHz, the end
  points of the paper's tread (Andersson & Kropp 2008, sec. 3, doi:10.1016/j.jsv.2008.04.013):
  at omega tau = 1, E = E0 + (Einf - E0)(1 + i)/2.

The paper's tread, and the choice made here
-------------------------------------------
The paper gives E' rising from 25 MPa at 0 Hz to 50 MPa and E'' from 0 to 25 MPa at the top of
its band (25.6 kHz, half the 51.2 kHz sampling) but not the curve between. Read as two linear
ramps this modulus is not causal: E'' proportional to f at low frequency requires
E' - E'(0) ~ f^2 by the Kramers-Kronig relations (the table model's check measures a ~12 %
misfit for the ramps). The default is therefore the Zener model above, the simplest causal
model through both end points; tau = 1 / (2 pi 25.6 kHz) = 6.217 us puts omega tau = 1 at the
top of the band.
- ``fractional_zener``: E0 + (Einf - E0) (i omega tau)^alpha / (1 + (i omega tau)^alpha),
  0 < alpha <= 1 (Bagley & Torvik, J. Rheol. 30 (1986) 133, doi:10.1122/1.549887); alpha = 1 is
  the Zener model.
- ``prony`` (generalized Maxwell): E_r + sum_i E_i i omega tau_i / (1 + i omega tau_i), E_i > 0.
- ``table``: a master curve E'(f), E''(f) at a reference temperature, shifted to ``temperature``
  by the WLF equation (Williams, Landel & Ferry, J. Am. Chem. Soc. 77 (1955) 3701,
  doi:10.1021/ja01619a008): log10 a_T = -C1 (T - Tref) / (C2 + T - Tref), E(f, T) = E(f a_T, Tref).
  Interpolated linearly in log-log. Extrapolation beyond the data (with a warning): above the
  highest frequency E' and E'' are held constant; below the lowest, E' is held constant and E''
  falls linearly in f to 0 at 0 Hz (the terminal behaviour of a solid, so that E(0) is real).
  A Kramers-Kronig check runs when the table is built: a non-negative Prony series (relaxation
  times log-spaced 8 per decade, 1.5 decades beyond the data) is fitted to E' and E'' together
  by bounded least squares; data from any causal passive material are matched by such a series,
  so a largest residual (relative to |E*| at each point) above ``kk_tolerance`` means the data
  are not causal (or too noisy), and a :class:`CausalityWarning` says by how much. With
  ``table_representation = "prony_fit"`` that fitted series is used instead of the interpolated
  data: exactly causal at every frequency (the Green's functions then have no acausal content
  from the modulus), at the price of the fit's misfit to the data.
"""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import lsq_linear

from tyreroad.errors import ConfigError, InputError
from tyreroad.tread_model.config import ModulusConfig

TWO_PI = 2.0 * math.pi


class ModulusWarning(UserWarning):
    """A modulus model is used outside the range where its data are known."""


class CausalityWarning(ModulusWarning):
    """Tabulated E', E'' are not consistent with the Kramers-Kronig relations."""


class Modulus(ABC):
    """A causal complex Young's modulus: ``E(omega [rad/s]) -> complex ndarray [Pa]``."""

    model: str = ""

    @abstractmethod
    def _positive(self, omega: np.ndarray) -> np.ndarray:
        """E at omega >= 0 [Pa] (complex)."""

    def __call__(self, omega: ArrayLike) -> np.ndarray:
        """Complex modulus E(omega) [Pa] at angular frequencies ``omega`` [rad s-1].

        Negative frequencies give the complex conjugate (real relaxation function).
        """
        w = np.asarray(omega, dtype=float)
        e = np.asarray(self._positive(np.abs(w)), dtype=complex)
        return np.where(w < 0, np.conj(e), e)

    @property
    def static(self) -> float:
        """E at omega = 0 [Pa] (real)."""
        return float(self._positive(np.zeros(1))[0].real)

    @abstractmethod
    def describe(self) -> str:
        """One line: the model and its parameters."""

    def __repr__(self) -> str:
        return f"<{type(self).__name__}: {self.describe()}>"


def _mpa(x: float) -> str:
    return f"{x / 1e6:.4g} MPa"


class ConstantModulus(Modulus):
    """Elastic: E(omega) = E [Pa] at every frequency."""

    model = "constant"

    def __init__(self, youngs_modulus: float):
        self.youngs_modulus = float(youngs_modulus)

    def _positive(self, omega: np.ndarray) -> np.ndarray:
        return np.full(omega.shape, self.youngs_modulus, dtype=complex)

    def describe(self) -> str:
        """One line: the model and its parameters."""
        return f"constant (elastic): E = {_mpa(self.youngs_modulus)}"


class FractionalZenerModulus(Modulus):
    """E0 + (Einf - E0) (i omega tau)^alpha / (1 + (i omega tau)^alpha), 0 < alpha <= 1.

    Parameters
    ----------
    relaxed : float
        E0, the modulus at 0 Hz [Pa].
    unrelaxed : float
        Einf, the modulus at infinite frequency [Pa], > E0.
    relaxation_time : float
        tau [s].
    alpha : float
        Fractional order [1]; 1 is the Zener model.
    """

    model = "fractional_zener"

    def __init__(self, relaxed: float, unrelaxed: float, relaxation_time: float, alpha: float):
        self.relaxed = float(relaxed)
        self.unrelaxed = float(unrelaxed)
        self.relaxation_time = float(relaxation_time)
        self.alpha = float(alpha)

    def _positive(self, omega: np.ndarray) -> np.ndarray:
        # (i x)^alpha = x^alpha e^{i pi alpha / 2} for x >= 0, written out so that x = 0 is exact
        x = omega * self.relaxation_time
        z = x**self.alpha * np.exp(0.5j * math.pi * self.alpha)
        return self.relaxed + (self.unrelaxed - self.relaxed) * z / (1.0 + z)

    def describe(self) -> str:
        """One line: the model and its parameters."""
        return (
            f"fractional_zener: E0 = {_mpa(self.relaxed)}, Einf = {_mpa(self.unrelaxed)}, "
            f"tau = {self.relaxation_time:.4g} s, alpha = {self.alpha:g}"
        )


class ZenerModulus(FractionalZenerModulus):
    """Standard linear solid: E0 + (Einf - E0) i omega tau / (1 + i omega tau) [Pa]."""

    model = "zener"

    def __init__(self, relaxed: float, unrelaxed: float, relaxation_time: float):
        super().__init__(relaxed, unrelaxed, relaxation_time, 1.0)

    def _positive(self, omega: np.ndarray) -> np.ndarray:
        z = 1j * omega * self.relaxation_time
        return self.relaxed + (self.unrelaxed - self.relaxed) * z / (1.0 + z)

    def describe(self) -> str:
        """One line: the model and its parameters."""
        return (
            f"zener: E0 = {_mpa(self.relaxed)}, Einf = {_mpa(self.unrelaxed)}, "
            f"tau = {self.relaxation_time:.4g} s"
        )


class PronyModulus(Modulus):
    """Generalized Maxwell model: E_r + sum_i E_i i omega tau_i / (1 + i omega tau_i) [Pa].

    Parameters
    ----------
    relaxed : float
        E_r, the modulus at 0 Hz [Pa].
    moduli : sequence of float
        E_i [Pa], > 0 (non-negative relaxation spectrum: passive and causal).
    times : sequence of float
        tau_i [s], > 0.
    """

    model = "prony"

    def __init__(self, relaxed: float, moduli: ArrayLike, times: ArrayLike):
        self.relaxed = float(relaxed)
        self.moduli = np.asarray(moduli, dtype=float).ravel()
        self.times = np.asarray(times, dtype=float).ravel()
        if self.moduli.shape != self.times.shape:
            raise ConfigError(
                f"[tread.modulus] prony_moduli has {self.moduli.size} entries, prony_times "
                f"{self.times.size}",
                "give one relaxation time per Prony modulus",
            )

    def _positive(self, omega: np.ndarray) -> np.ndarray:
        z = 1j * omega[..., None] * self.times
        return self.relaxed + np.sum(self.moduli * z / (1.0 + z), axis=-1)

    def describe(self) -> str:
        """One line: the model and its parameters."""
        return (
            f"prony: E_r = {_mpa(self.relaxed)}, {self.moduli.size} terms, "
            f"sum E_i = {_mpa(float(self.moduli.sum()))}, "
            f"tau {self.times.min():.3g}..{self.times.max():.3g} s"
        )


# ---------------------------------------------------------------------------------------------
# Tabulated master curve
# ---------------------------------------------------------------------------------------------


def wlf_shift(temperature: float, reference_temperature: float, c1: float, c2: float) -> float:
    """WLF shift factor a_T [1]: ``log10 a_T = -C1 (T - Tref) / (C2 + T - Tref)``.

    ``E(f, T) = E(f a_T, Tref)``: above Tref (a_T < 1) the compound behaves as at a lower
    frequency, i.e. it is softer.

    Parameters
    ----------
    temperature : float
        T [K].
    reference_temperature : float
        Tref of the master curve [K].
    c1 : float
        C1 [-].
    c2 : float
        C2 [K].

    Returns
    -------
    float
        a_T [1].
    """
    dt = temperature - reference_temperature
    if c2 + dt <= 0:
        raise ConfigError(
            f"[tread.modulus] WLF shift undefined: C2 + T - Tref = {c2 + dt:g} K <= 0 "
            f"(temperature {temperature:g} K, reference_temperature {reference_temperature:g} K, "
            f"wlf_c2 {c2:g} K)",
            "WLF holds above the glass transition only: raise temperature or check wlf_c2",
        )
    return 10.0 ** (-c1 * dt / (c2 + dt))


def read_table(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a master curve: columns frequency [Hz], E' [Pa], E'' [Pa]; CSV or whitespace.

    Separators: commas, whitespace, or semicolons (then a comma is a decimal comma, as in
    European spreadsheets). Header lines (non-numeric) before the data and ``#`` comments are
    skipped; columns beyond the third (e.g. tan delta) are ignored.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    frequency, storage, loss : ndarray
        [Hz], [Pa], [Pa].

    Raises
    ------
    tyreroad.errors.InputError
        For a missing or unreadable file, or rows that are not numbers.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(
            f"modulus table file not found: {path}",
            "set [tread.modulus] table_file to an existing CSV/text file (relative paths are "
            "relative to the config file)",
        )
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(
            f"modulus table {path} cannot be read as text: {exc}",
            "give a text file with three columns: frequency [Hz], storage E' [Pa], loss E'' [Pa]",
        ) from None
    rows: list[list[float]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if ";" in line:  # ';'-separated: a ',' inside a field is a decimal comma
            fields = [s.strip().replace(",", ".") for s in line.split(";") if s.strip()]
        else:
            fields = line.replace(",", " ").split()
        try:
            values = [float(s) for s in fields]
        except ValueError:
            if not rows:
                continue  # a header line
            raise InputError(
                f"modulus table {path}, line {lineno}: cannot parse {raw.strip()!r} as numbers",
                "every data line must hold three numbers: frequency [Hz], E' [Pa], E'' [Pa]",
            ) from None
        if len(values) < 3:
            raise InputError(
                f"modulus table {path}, line {lineno}: {len(values)} column(s), need 3",
                "columns: frequency [Hz], storage E' [Pa], loss E'' [Pa]",
            )
        rows.append(values[:3])
    if not rows:
        raise InputError(
            f"modulus table {path} holds no numeric data",
            "give three columns: frequency [Hz], storage E' [Pa], loss E'' [Pa]",
        )
    data = np.array(rows, dtype=float)
    return data[:, 0], data[:, 1], data[:, 2]


def _check_table(freq: np.ndarray, storage: np.ndarray, loss: np.ndarray, where: str) -> None:
    """Reject tables a causal passive master curve cannot have: ConfigError/InputError."""
    err = InputError if "file" in where else ConfigError
    if not (freq.shape == storage.shape == loss.shape):
        raise err(
            f"{where}: frequency, storage and loss have {freq.size}, {storage.size} and "
            f"{loss.size} entries",
            "give the same number of frequencies, storage and loss values",
        )
    if freq.size < 3:
        raise err(
            f"{where}: {freq.size} point(s); a master curve needs at least 3",
            "tabulate E', E'' at 3 or more frequencies (better: several per decade)",
        )
    for name, v in (("frequency", freq), ("storage", storage), ("loss", loss)):
        if not np.all(np.isfinite(v)):
            raise err(f"{where}: {name} has non-finite values", f"remove NaN/inf from {name}")
    if np.any(freq <= 0):
        raise err(
            f"{where}: frequency {freq[freq <= 0][0]:g} Hz is not positive",
            "frequencies [Hz] must be > 0 (the 0 Hz value follows from extrapolation)",
        )
    if np.any(np.diff(freq) <= 0):
        i = int(np.argmax(np.diff(freq) <= 0))
        raise err(
            f"{where}: frequencies not strictly increasing "
            f"({freq[i]:g} Hz then {freq[i + 1]:g} Hz)",
            "sort the table by frequency and merge duplicate frequencies",
        )
    if np.any(storage <= 0):
        raise err(
            f"{where}: storage modulus {storage[storage <= 0][0]:g} Pa is not positive",
            "E' [Pa] must be > 0; check the columns and units (Pa, not MPa)",
        )
    if np.any(loss < 0):
        i = int(np.argmax(loss < 0))
        raise err(
            f"{where}: negative loss modulus {loss[i]:g} Pa at {freq[i]:g} Hz (an active material)",
            "E'' must be >= 0 (e^{i omega t}: a passive material dissipates); check its sign",
        )


def prony_fit(
    freq: np.ndarray, storage: np.ndarray, loss: np.ndarray, per_decade: int = 8
) -> tuple[float, np.ndarray, np.ndarray, float]:
    """Non-negative Prony series fitted to E', E'' together (the Kramers-Kronig check).

    Relaxation times log-spaced ``per_decade`` per decade from 1.5 decades above the highest to
    1.5 decades below the lowest angular frequency; the residuals are weighted by 1/|E*| so every
    point counts relatively.

    Parameters
    ----------
    freq : ndarray
        Frequencies [Hz].
    storage, loss : ndarray
        E', E'' at ``freq`` [Pa].
    per_decade : int, optional
        Relaxation times per decade.

    Returns
    -------
    relaxed : float
        E_r [Pa].
    moduli : ndarray
        E_i [Pa], non-negative.
    times : ndarray
        tau_i [s].
    discrepancy : float
        Max over points of ``|E_fit - E_data| / |E_data|`` for E' and E'' separately [-].
    """
    w = TWO_PI * freq
    lo = math.log10(1.0 / w.max()) - 1.5
    hi = math.log10(1.0 / w.min()) + 1.5
    tau = np.logspace(lo, hi, int(round((hi - lo) * per_decade)) + 1)
    x = w[:, None] * tau[None, :]
    a_storage = np.hstack([np.ones((w.size, 1)), x * x / (1.0 + x * x)])
    a_loss = np.hstack([np.zeros((w.size, 1)), x / (1.0 + x * x)])
    scale = np.hypot(storage, loss)
    a = np.vstack([a_storage / scale[:, None], a_loss / scale[:, None]])
    b = np.concatenate([storage / scale, loss / scale])
    res = lsq_linear(a, b, bounds=(0.0, np.inf), method="bvls", tol=1e-12)
    coef = res.x
    mismatch = max(
        float(np.max(np.abs(a_storage @ coef - storage) / scale)),
        float(np.max(np.abs(a_loss @ coef - loss) / scale)),
    )
    keep = coef[1:] > 0
    return float(coef[0]), coef[1:][keep], tau[keep], mismatch


class TableModulus(Modulus):
    """Tabulated master curve at ``reference_temperature``, WLF-shifted to ``temperature``.

    Parameters
    ----------
    frequency, storage, loss : array_like
        Master curve at Tref: f [Hz] (> 0, increasing), E' [Pa] (> 0), E'' [Pa] (>= 0).
    reference_temperature, temperature : float
        Tref and T [K].
    wlf_c1 : float
        C1 [1].
    wlf_c2 : float
        C2 [K].
    source : str
        Where the data came from (file name or "inline"), for messages.
    kk_tolerance : float
        Largest relative Prony-fit residual accepted silently (see module docstring).
    representation : str
        ``"interpolate"``: log-log interpolation of the data (the default); ``"prony_fit"``: the
        fitted non-negative Prony series itself, exactly causal at every frequency, its
        relaxation times shifted by a_T.
    """

    model = "table"

    def __init__(
        self,
        frequency: ArrayLike,
        storage: ArrayLike,
        loss: ArrayLike,
        reference_temperature: float = 293.15,
        temperature: float = 293.15,
        wlf_c1: float = 8.86,
        wlf_c2: float = 101.6,
        source: str = "inline",
        kk_tolerance: float = 0.05,
        representation: str = "interpolate",
    ):
        self.frequency = np.asarray(frequency, dtype=float).ravel()
        self.storage = np.asarray(storage, dtype=float).ravel()
        self.loss = np.asarray(loss, dtype=float).ravel()
        self.source = source
        where = f"modulus table file {source}" if source != "inline" else "[tread.modulus] table"
        _check_table(self.frequency, self.storage, self.loss, where)
        self.reference_temperature = float(reference_temperature)
        self.temperature = float(temperature)
        self.shift = wlf_shift(temperature, reference_temperature, wlf_c1, wlf_c2)
        self._logf = np.log(self.frequency)
        self._log_storage = np.log(self.storage)
        self._loss_positive = bool(np.all(self.loss > 0))
        self._log_loss = np.log(self.loss) if self._loss_positive else None
        if representation not in ("interpolate", "prony_fit"):
            raise ConfigError(
                f"[tread.modulus] table_representation = {representation!r} is not known",
                "use 'interpolate' or 'prony_fit'",
            )
        self.representation = representation
        fit = prony_fit(self.frequency, self.storage, self.loss)
        self.kk_discrepancy = fit[3]
        # the fitted series at T: E(f, T) = E(f a_T, Tref) shifts every tau by a_T
        self.fitted = PronyModulus(fit[0], fit[1], fit[2] * self.shift)
        self.kk_tolerance = float(kk_tolerance)
        if self.kk_discrepancy > self.kk_tolerance:
            warnings.warn(
                f"modulus table {source}: E' and E'' are not Kramers-Kronig consistent (not "
                f"causal): the best non-negative Prony series misses the data by up to "
                f"{100 * self.kk_discrepancy:.1f} % of |E*| (tolerance "
                f"{100 * self.kk_tolerance:.1f} %, [tread.modulus] kk_tolerance). The Green's "
                "functions computed from it may show response before the load; use measured "
                "master-curve data or a Prony/Zener model",
                CausalityWarning,
                stacklevel=2,
            )

    def _reference(self, f: np.ndarray) -> np.ndarray:
        """E at reduced frequencies f [Hz] (>= 0) on the master curve, with extrapolation."""
        fmin, fmax = self.frequency[0], self.frequency[-1]
        fc = np.clip(f, fmin, fmax)
        logf = np.log(fc)
        storage = np.exp(np.interp(logf, self._logf, self._log_storage))
        if self._loss_positive:
            loss = np.exp(np.interp(logf, self._logf, self._log_loss))
        else:  # zeros in E'': linear in E'' against log f
            loss = np.interp(logf, self._logf, self.loss)
        # the end values exactly (not exp(log(.))), so that E(0) equals .static to the last bit
        low, high = f <= fmin, f >= fmax
        storage = np.where(low, self.storage[0], np.where(high, self.storage[-1], storage))
        loss = np.where(low, self.loss[0] * f / fmin, np.where(high, self.loss[-1], loss))
        return storage + 1j * loss

    def _positive(self, omega: np.ndarray) -> np.ndarray:
        fr = omega / TWO_PI * self.shift
        fmin, fmax = self.frequency[0], self.frequency[-1]
        outside = (fr > 0) & ((fr < fmin * (1 - 1e-12)) | (fr > fmax * (1 + 1e-12)))
        if np.any(outside):
            lo, hi = float(fr[outside].min()), float(fr[outside].max())
            warnings.warn(
                f"modulus table {self.source}: E requested at reduced frequencies "
                f"{lo:.4g}..{hi:.4g} Hz (a_T = {self.shift:.4g}), outside the data "
                f"{fmin:.4g}..{fmax:.4g} Hz; extrapolated: "
                + (
                    "E' held constant, E'' held constant above the table and falling linearly "
                    "to 0 at 0 Hz below it"
                    if self.representation == "interpolate"
                    else "by the fitted Prony series (plateaus of E' at both ends, E'' -> 0)"
                ),
                ModulusWarning,
                stacklevel=3,
            )
        if self.representation == "prony_fit":
            return self.fitted._positive(omega)
        return self._reference(fr)

    @property
    def static(self) -> float:
        """E at 0 Hz [Pa]: E' at the lowest tabulated frequency (held constant below it), or the
        fitted series' relaxed modulus with ``prony_fit``.
        """
        if self.representation == "prony_fit":
            return self.fitted.relaxed
        return float(self.storage[0])

    def describe(self) -> str:
        """One line: the model and its parameters."""
        return (
            f"table: {self.source}, {self.frequency.size} points "
            f"{self.frequency[0]:.4g}..{self.frequency[-1]:.4g} Hz at Tref = "
            f"{self.reference_temperature:g} K, shifted to T = {self.temperature:g} K "
            f"(a_T = {self.shift:.4g}), {self.representation}; "
            f"KK discrepancy {100 * self.kk_discrepancy:.2g} %"
        )


def modulus_from_config(cfg: ModulusConfig) -> Modulus:
    """Build the modulus model of a ``[tread.modulus]`` section.

    ``table_file`` is read as given: a config read by ``tyreroad.pipeline.config.load_config``
    holds it absolute (``~`` expanded, relative to the config file's folder); a section built in
    Python with a relative path reads it relative to the current folder.

    Parameters
    ----------
    cfg : ModulusConfig
        The section.

    Returns
    -------
    Modulus
        The model: ``E(omega [rad s-1]) -> complex [Pa]``.

    Raises
    ------
    tyreroad.errors.ConfigError
        For parameters the model cannot take.
    tyreroad.errors.InputError
        For an unreadable table file.
    """
    if cfg.model == "constant":
        return ConstantModulus(cfg.youngs_modulus)
    if cfg.model == "zener":
        return ZenerModulus(cfg.relaxed, cfg.unrelaxed, cfg.relaxation_time)
    if cfg.model == "fractional_zener":
        return FractionalZenerModulus(cfg.relaxed, cfg.unrelaxed, cfg.relaxation_time, cfg.alpha)
    if cfg.model == "prony":
        return PronyModulus(cfg.relaxed, cfg.prony_moduli, cfg.prony_times)
    if cfg.model == "table":
        common = dict(
            reference_temperature=cfg.reference_temperature,
            temperature=cfg.temperature,
            wlf_c1=cfg.wlf_c1,
            wlf_c2=cfg.wlf_c2,
            kk_tolerance=cfg.kk_tolerance,
            representation=cfg.table_representation,
        )
        inline = (cfg.table_frequency, cfg.table_storage, cfg.table_loss)
        if cfg.table_file is not None and any(v is not None for v in inline):
            raise ConfigError(
                "[tread.modulus] both table_file and inline table_frequency/table_storage/"
                "table_loss are given",
                "keep one of them",
            )
        if cfg.table_file is not None:
            path = Path(cfg.table_file)
            freq, storage, loss = read_table(path)
            return TableModulus(freq, storage, loss, source=str(path), **common)
        return TableModulus(cfg.table_frequency, cfg.table_storage, cfg.table_loss, **common)
    raise ConfigError(
        f"[tread.modulus] model = {cfg.model!r} is not known",
        "use one of: constant, zener, fractional_zener, prony, table",
    )

"""Steady rolling on a smooth road in the wheel's frame: the Doppler (moving-frame) method.

A load pattern p(xi, y) that is stationary in the frame of a wheel rolling at speed v along +x is,
on the road, ``p(x - v t, y)``. Its Fourier component ``exp(i k_x x)`` therefore oscillates in
time as ``exp(-i v k_x t)``: in the convention of the tread model (time factor ``exp(i omega t)``)
each wavenumber is excited at the single frequency ``omega = -v k_x`` (Doppler). The steady
displacement of the tread surface in the wheel frame is then one product per wavenumber,

    W(k_x, k_y) = U_z(|k|, -v k_x) P(k_x, k_y),

with U_z the layer's surface compliance (:func:`tyreroad.tread_model.layer.surface_compliance`,
complex modulus E(omega), inertia included). Since U_z(k, -omega) is the complex conjugate of
U_z(k, omega), the real-space kernel is real; it is not symmetric (the viscoelastic lag makes the
response behind the load larger than ahead of it), which is where rolling resistance comes from.

Discretisation (the element convention of the Green's functions): the force of element m is
spread uniformly over its square of side a (transform ``sinc(k_x a/2) sinc(k_y a/2)``), the
displacement is taken at the receiver's centre. The kernel is computed on an FFT grid ``q`` times
finer than the elements over a periodic cell of length L (images of the creep wake, length ~ v
times the retardation time, must decay within L: checked). The slowly converging high-wavenumber
tail of ``1/k`` is handled as in the tread model: a static half-space part with a tail modulus
E_t (the modulus at the element-scale Doppler frequency v pi / a) is subtracted in the wavenumber
domain and added back in closed form (Love's uniformly loaded rectangle,
:func:`tyreroad.tread_model.love.element_influence`); at k = 0 the subtracted ``1/k`` is replaced
by its average over the k = 0 cell, so that the mean displacement of the periodic cell is that of
the unbounded layer to O((a/L)^2).

The contact of a rigid smooth wheel (parabolic profile, the small-angle form of the circle, as in
the road-frame driver :mod:`tyreroad.contact.solver.rolling`) is then a real linear
complementarity problem on the wheel-frame element grid: find F >= 0 with the gap
``g = profile - delta + K F >= 0`` and F g = 0, with K non-symmetric. It is solved by a primal-dual
active set (Hintermueller, Ito & Kunisch 2002, doi:10.1137/S1052623401383558) with LU solves of
the closed set; under a load the approach is one more unknown of the same active set (on a
closed set the forces are linear in delta and the load fixes it: :func:`loaded_lcp`, one LU per
set), with Newton on delta (tangent ``dF/d delta = 1^T K_cc^-1 1``, piecewise linear in delta:
finite convergence) around complete LCP solves as the fallback. Speed: the compliance is
evaluated on one quadrant of the wavenumber grid (U_z depends on |k| and omega = -v k_x, and
U_z(k, -omega) = conj U_z(k, omega)); the dense solves run on one BLAS thread; a resistance
curve (:func:`resistance_curve`) chains neighbouring speeds, each active set starting from the
last one's.
Resistance: ``F_r = sum_e F_e xi_e / R`` (xi from the wheel centre; > 0 opposes the motion).

Two compliances (``sampling``). By default U_z(k, omega) itself: the continuous problem, the
limit the road-frame time stepping converges to as dt -> 0 (at first order: the held forces
lead by dt/2). With a :class:`TimeSampling` (that of a greens.nc) the compliance is the
z-transform of the sampled kernel at the Doppler frequency, ``H_d(k, omega) = sum_j (s_k((j+1)
dt) - s_k(j dt)) exp(-i omega j dt)`` (:class:`SampledCompliance`): what the time stepping
applies to a force pattern travelling at v, hold, taper, record length and aliasing included.
One exception, stated there: what a single wavenumber of a tread with inertia has not settled
by the end of the record (surface waves, on a half-space at every k) is a wave far outside the
time stepping's kernel, which the periodic cell would fold back onto the contact; it is moved
to the record's last sample, so that the static limit is the time stepping's (without it the
static approach on a half-space was 0.4-2 % off). A lossless tread, which the time stepping
cannot run, and a record too short for the creep, which no greens.nc has, are refused. Then
the two methods share one discretisation in time and differ only in method
(time stepping on the road grid with the windowed history against one steady solve in the
wheel frame), which is what their agreement checks; the continuous compliance measures the time
stepping's own discretisation error. The alternative, a second-order time stepping (forces
interpolated linearly in time, the contact condition at mid-step), would change the paper's
scheme (eqs. 14, 29-33) that the whole contact solver shares, and the trapezoidal rule on a
constrained (rigid contact) system is prone to undamped oscillation; it is not done.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.linalg

from tyreroad.errors import DatasetError, InputError, SolverError
from tyreroad.threads import pinned, with_pinned_threads
from tyreroad.tread_model import timedomain
from tyreroad.tread_model.layer import plane_strain_modulus, surface_compliance
from tyreroad.tread_model.love import element_influence


@dataclass(frozen=True)
class TreadLayer:
    """The tread as the moving-frame method needs it (SI units); ``modulus(omega [rad s-1])``
    returns the complex Young's modulus [Pa] (negative omega: the complex conjugate)."""

    thickness: float  # [m]
    poisson_ratio: float  # [1]
    density: float  # [kg m-3]
    base: str
    modulus: object  # tyreroad.tread_model.modulus.Modulus

    def shear_speed(self) -> float:
        """Slowest shear wave speed sqrt(G(0)/rho) [m s-1] (the relaxed modulus is the lowest)."""
        e0 = float(np.real(self.modulus(np.zeros(1))[0]))
        return math.sqrt(e0 / (2.0 * (1.0 + self.poisson_ratio)) / self.density)


def _sinc(x: np.ndarray) -> np.ndarray:
    return np.sinc(x / np.pi)


@dataclass(frozen=True)
class TimeSampling:
    """The time discretisation of a greens.nc (the road-frame time stepping's kernel):
    sampling frequency f_s [Hz], samples Ng, frequency oversampling of the causal transform and
    the low-pass taper edges (fractions of f_s); see :mod:`tyreroad.tread_model.timedomain`.
    ``static_sum_tolerance`` [1] is the greens stage's bound on the record's static-sum miss
    (``greens.static_sum_tolerance``): a record the tread's creep does not complete within it
    has no greens.nc, and :class:`SampledCompliance` refuses it too."""

    sampling_frequency: float
    samples: int
    oversampling: int = 4
    taper_start: float = 0.4
    taper_end: float = 0.5
    static_sum_tolerance: float = 0.005

    @classmethod
    def from_greens(cls, greens) -> TimeSampling:
        """The sampling of a greens.nc made by tyreroad's tread model.

        Parameters
        ----------
        greens : xarray.Dataset
            greens.nc: its ``sampling_frequency`` and ``samples`` attributes and the ``[greens]``
            table of the config it records (frequency oversampling, taper edges).

        Returns
        -------
        TimeSampling
            f_s, Ng, the frequency oversampling and the taper edges of that greens.nc.

        Raises
        ------
        DatasetError
            The dataset records no ``[greens]`` config (not made by this tread model: its
            time discretisation is unknown), or it is static-only (an elastic tread: no time
            records, so no time stepping to reproduce).
        """
        import tomllib

        if int(greens.attrs.get("static_only", 0)) or int(greens.attrs.get("samples", 0)) < 2:
            raise DatasetError(
                "this greens.nc is static-only (an elastic tread: no time records g), so it has "
                "no time sampling and the time stepping cannot run it",
                "use the continuous compliance (sampling=None) for this tread",
            )

        try:
            table = tomllib.loads(str(greens.attrs.get("config", "")))["greens"]
        except (tomllib.TOMLDecodeError, KeyError):
            raise DatasetError(
                "this greens.nc records no [greens] config: its time discretisation (frequency "
                "oversampling, taper) is unknown",
                "use a greens.nc made by `tyreroad green`, or give TimeSampling(...) by hand",
            ) from None
        return cls(
            float(greens.attrs["sampling_frequency"]),
            int(greens.attrs["samples"]),
            int(table.get("frequency_oversampling", 4)),
            float(table.get("taper_start", 0.4)),
            float(table.get("taper_end", 0.5)),
            float(table.get("static_sum_tolerance", 0.005)),
        )


class SampledCompliance:
    """The z-transform of the time-sampled surface compliance: the compliance the road-frame
    time stepping applies, as a function of wavenumber and frequency.

    The time stepping (:mod:`tyreroad.contact.solver.rolling`) convolves forces held over each
    step with ``g[j] dt = s((j+1) dt) - s(j dt)``, j < Ng, where s is the causal, low-pass
    tapered step response (:func:`tyreroad.tread_model.timedomain.step_response`). A force
    ``F exp(i omega N dt)`` therefore gives the displacement ``H_d(omega) F exp(i omega N dt)``,

        H_d(k, omega) = sum_{j=0}^{Ng-1} (s_k((j+1) dt) - s_k(j dt)) exp(-i omega j dt)
                        + r_k exp(-i omega (Ng-1) dt),

    the z-transform of the sampled kernel at z = exp(i omega dt), with the remainder r_k of the
    record folded into its last sample (below). It differs from U_z(k, omega) by the hold (to
    first order a phase lead ``exp(i omega dt / 2)``: the held force acts on average dt/2 before
    the time it belongs to), the taper (the causal partner of the cut Re U_z) and the record
    length Ng; it is periodic in omega with 2 pi / dt (aliasing). Computed here per wavenumber
    as the tread model does per element (the transforms are linear and act per frequency, so
    they commute with the spatial integral): s_k from Re U_z(k, omega_i) on the internal
    frequency grid, then H_d on an omega grid ``omega_oversampling`` times finer than the DFT of
    the Ng samples, on a grid uniform in log k. Queries interpolate with 4-point Lagrange
    polynomials in log k (of k H_d) and in omega.

    The record's remainder. The element Green's functions of the time stepping reach their
    static sum within the record (``dt sum g = g_static`` at every offset of the greens grid, to
    ``greens.static_sum_tolerance``: :func:`tyreroad.tread_model.greens.compute_greens` refuses
    a shorter record), but a single wavenumber of a tread with inertia need not: on a half-space
    (and a sliding layer) surface waves exist at every k, and at low k (omega = c_R k) a Zener
    tread damps them only weakly (loss factor ~ 2 omega tau), so s_k(T) still rings, and the
    largest patterns (k < 1 / (c_R T)) have not even built up. Summed over all wavenumbers that
    remainder is a wave front at r ~ c_R T (0.4 m at 5 ms), far outside the greens grid (the
    time stepping crops its kernel to that grid), but the periodic FFT cell of
    :func:`doppler_kernel` (side L < c_R T) folds it back onto the contact, mostly as a uniform
    offset of the displacement: with the plain truncated sum the static approach of the paper's
    Zener (tau 6.2 us) on a half-space was 0.4 to 2.2 % off, of either sign (a 2 mm rib of 0.5
    mm elements and crowned wheels on 1 mm elements, records of 2.5 and 5 ms), where the time
    stepping and the continuous compliance agree to 1e-4. Each wavenumber's remainder beyond
    what a massless tread leaves, ``r_k = c(T) U_z(k, 0) - s_k(T)``, is therefore added at the
    last lag, c(T) the sampled creep reached at T (the step response of Re E(0)/E(omega) on the
    same grid, the same for all k; the remainder of the time stepping's own kernels at the
    grid's offsets once the waves have left: it is kept). Then H_d(k, 0) = c(T) U_z(k, 0)
    exactly (the static sum that the Green's functions meet), a massless tread is unchanged (r_k
    = 0 to rounding), and at omega != 0 the fold is exact up to a relative O(v / c_R) of r_k:
    summation by parts leaves ``i omega dt sum_{j >= Ng} (s_k(j dt) - s_k(inf)) exp(-i omega j
    dt)``, which is ~omega / omega_wave of the remainder for a ringing one (omega = v k_x
    against c_R k) and ~v / c of it for a building-up one. ``unsettled`` is the largest |r_k| /
    U_z(k, 0) of the table (the size of what was folded).

    A lossless (elastic) tread with inertia never settles: its waves ring undamped at every
    wavenumber, and the remainder's O(v / c_R) part does not vanish (measured: a spurious
    resistance coefficient -1e-4 and +0.3 % approach at 5 m/s on a half-space). The time
    stepping has no Green's functions for it either (its greens.nc is static-only,
    :func:`tyreroad.tread_model.greens.compute_greens`), so there is nothing to reproduce: a
    loss factor below :data:`tyreroad.tread_model.greens.LOSSLESS` anywhere on the internal
    frequency grid is refused (use the continuous compliance, ``sampling=None``, which is exact
    for it).

    Parameters
    ----------
    layer : TreadLayer
        The tread layer.
    sampling : TimeSampling
        The time discretisation of the Green's functions.
    k_min, k_max : float
        Wavenumber range [rad m-1] the queries will span (k_min > 0).
    per_decade : int
        Wavenumbers per decade of the table.
    omega_oversampling : int
        Frequency points per DFT bin of the Ng samples.

    Raises
    ------
    InputError
        A lossless tread (a loss factor below ``LOSSLESS`` somewhere in the band), or a record
        within which the tread's sampled creep misses its end value by more than
        ``sampling.static_sum_tolerance`` (no greens.nc has such a record).
    """

    def __init__(
        self,
        layer: TreadLayer,
        sampling: TimeSampling,
        k_min: float,
        k_max: float,
        per_decade: int = 48,
        omega_oversampling: int = 8,
    ):
        fs, ng = float(sampling.sampling_frequency), int(sampling.samples)
        self.dt = 1.0 / fs
        freq = timedomain.internal_frequencies(fs, ng, sampling.oversampling)
        taper = timedomain.lowpass_taper(freq, fs, sampling.taper_start, sampling.taper_end)
        omega_i = 2 * np.pi * freq
        modulus = layer.modulus(omega_i)
        _refuse_lossless(modulus[1:], freq[1:])
        # the sampled creep c(t) of E(0) / E(omega): what a massless tread leaves at T
        creep_curve = timedomain.step_response(np.real(modulus[0] / modulus), freq, fs, taper)
        _refuse_short_record(creep_curve, sampling)
        creep = creep_curve[ng]
        # a uniform grid in log k with two extra points each side for the 4-point stencil
        lo, hi = math.log10(k_min), math.log10(k_max)
        count = max(4, int(math.ceil((hi - lo) * per_decade)))
        self.log_step = (hi - lo) / count
        self.log_first = lo - 2 * self.log_step
        k = 10.0 ** (self.log_first + self.log_step * np.arange(count + 5))
        self.samples_per_period = int(omega_oversampling) * ng
        rows = self.samples_per_period // 2 + 1
        table = np.empty((rows + 4, k.size), dtype=complex)
        unsettled = 0.0
        for cols in np.array_split(np.arange(k.size), max(1, k.size // 32)):
            with np.errstate(invalid="ignore", over="ignore"):
                u = surface_compliance(
                    k[None, cols],
                    omega_i[:, None],
                    layer.thickness,
                    modulus[:, None],
                    layer.poisson_ratio,
                    layer.density,
                    layer.base,
                )
            step = timedomain.step_response(u.real, freq, fs, taper)
            held = np.diff(step[: ng + 1], axis=0)  # g[j] dt, j < Ng
            # the remainder of the record beyond a massless tread's, folded into the last lag
            remainder = creep * u[0].real - step[ng]
            held[-1] += remainder
            unsettled = max(unsettled, float(np.max(np.abs(remainder) / u[0].real)))
            table[2:-2, cols] = np.fft.rfft(held, n=self.samples_per_period, axis=0) * k[cols]
        # H_d(-omega) = conj H_d(omega), and H_d is 2 pi/dt periodic: mirror two rows each end
        table[:2] = np.conj(table[4:2:-1])
        table[-2:] = np.conj(table[-4:-6:-1])
        self.table = table
        self.unsettled = unsettled

    def __call__(self, k: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """H_d(k, omega) [m3 N-1] at wavenumbers ``k`` [rad m-1] and frequencies ``omega``
        [rad s-1] (broadcast), within the table's wavenumber range.

        Parameters
        ----------
        k : ndarray
            Wavenumber magnitudes [rad m-1].
        omega : ndarray
            Angular frequencies [rad s-1].

        Returns
        -------
        ndarray of complex
            The sampled compliance, the broadcast shape of ``k`` and ``omega``.
        """
        k, omega = np.broadcast_arrays(np.asarray(k, float), np.asarray(omega, float))
        shape = k.shape
        k, omega = k.ravel(), omega.ravel()
        out = np.empty(k.size, dtype=complex)
        for part in np.array_split(np.arange(k.size), max(1, k.size // 2**17)):
            out[part] = self._lookup(k[part], omega[part])
        return out.reshape(shape)

    def _lookup(self, k: np.ndarray, omega: np.ndarray) -> np.ndarray:
        period = self.samples_per_period
        phase = np.mod(omega * self.dt / (2 * np.pi), 1.0)  # in periods of 2 pi / dt
        mirrored = phase > 0.5
        pos = np.where(mirrored, 1.0 - phase, phase) * period + 2.0  # table row (padded)
        kpos = (np.log10(k) - self.log_first) / self.log_step
        value = np.zeros(k.size, dtype=complex)
        row0 = np.clip(np.floor(pos).astype(int) - 1, 0, self.table.shape[0] - 4)
        col0 = np.clip(np.floor(kpos).astype(int) - 1, 0, self.table.shape[1] - 4)
        wr = _lagrange4(pos - row0)
        wc = _lagrange4(kpos - col0)
        for i in range(4):
            for j in range(4):
                value += wr[i] * wc[j] * self.table[row0 + i, col0 + j]
        value /= k
        return np.where(mirrored, np.conj(value), value)


def _refuse_lossless(modulus: np.ndarray, frequency: np.ndarray) -> None:
    """Refuse a tread whose loss factor E''/E' falls below ``greens.LOSSLESS`` somewhere on the
    internal frequency grid (``frequency`` [Hz], ``modulus`` [Pa]): :class:`SampledCompliance`."""
    from tyreroad.tread_model.greens import LOSSLESS

    loss = np.imag(modulus) / np.real(modulus)
    worst = int(np.argmin(loss))
    if loss[worst] < LOSSLESS:
        raise InputError(
            f"the tread's loss factor E''/E' is {loss[worst]:.2g} at {frequency[worst]:g} Hz: "
            "a (nearly) lossless tread has no time-sampled Green's functions (its waves never "
            "decay; its greens.nc is static-only), so the time stepping's sampled compliance "
            "does not exist for it",
            "use the continuous compliance (sampling=None), exact for an elastic tread, or a "
            "viscoelastic modulus (e.g. zener)",
        )


def _refuse_short_record(creep: np.ndarray, sampling: TimeSampling) -> None:
    """Refuse a record ``Ng / f_s`` within which the tread's sampled creep ``creep`` [1] (the
    normalised step response of E(0)/E(omega), time first, 2 Ng + 1 long) misses its end value 1
    by more than ``sampling.static_sum_tolerance``: every element's static sum would miss by
    as much, and the greens stage refuses such a record (the time stepping has none)."""
    ng, fs = int(sampling.samples), float(sampling.sampling_frequency)
    tolerance = float(sampling.static_sum_tolerance)
    miss = abs(1.0 - float(creep[ng]))
    if miss <= tolerance:
        return
    unsettled = np.nonzero(np.abs(1.0 - creep) > 0.5 * tolerance)[0]
    settle = int(unsettled[-1]) + 1 if unsettled.size else ng
    need = int(2 ** math.ceil(math.log2(max(settle, 2))))
    fix = (
        f"set greens.samples >= {need} at this sampling frequency"
        if settle < creep.size - 1
        else f"raise greens.samples to {4 * ng} or more (the creep had not settled by "
        f"{1e3 * (creep.size - 1) / fs:.3g} ms)"
    )
    raise InputError(
        f"the record of {ng} samples at {fs:g} Hz ({1e3 * ng / fs:.3g} ms) is too short for the "
        f"tread's creep: it reaches {100 * (1 - miss):.4g} % of the static compliance (tolerance "
        f"{100 * tolerance:.2g} %), so no greens.nc has this sampling and the time stepping "
        "would miss the static limit",
        fix,
    )


def _lagrange4(x: np.ndarray) -> tuple[np.ndarray, ...]:
    """Weights of the 4-point Lagrange interpolation at x (nodes 0, 1, 2, 3)."""
    return (
        -(x - 1) * (x - 2) * (x - 3) / 6,
        x * (x - 2) * (x - 3) / 2,
        -x * (x - 1) * (x - 3) / 2,
        x * (x - 1) * (x - 2) / 6,
    )


def doppler_kernel(
    layer: TreadLayer,
    speed: float,
    element_size: float,
    shape: tuple[int, int],
    oversampling: int = 4,
    cell: float | None = None,
    sampling: TimeSampling | None = None,
) -> np.ndarray:
    """Wheel-frame element kernel K [m N-1] of steady motion at ``speed`` [m s-1].

    ``K[oy + ny - 1, ox + nx - 1]`` is the steady displacement at the centre of the element at
    offset (ox, oy) elements (receiver minus source, wheel frame, x along the motion) per unit
    force spread over the source element. At speed 0 this is the static element kernel of the
    layer.

    Parameters
    ----------
    layer : TreadLayer
        The tread layer (thickness, Poisson's ratio, density, base, complex modulus).
    speed : float
        Rolling speed v [m s-1] along +x.
    element_size : float
        Element side a [m].
    shape : tuple of int
        (ny, nx) elements of the wheel-frame grid.
    oversampling : int
        FFT points per element side.
    cell : float, optional
        Side of the periodic FFT cell [m]. Default: the larger of 8 times the grid's extent and
        12 creep wakes v tau_max plus twice the extent (the latter capped at 16 times the
        extent); a given cell is raised to at least twice the extent.
    sampling : TimeSampling, optional
        Use the compliance of the time-sampled Green's functions (:class:`SampledCompliance`,
        the time stepping's own discretisation) instead of U_z(k, omega).

    Returns
    -------
    ndarray (2 ny - 1, 2 nx - 1)
        Element kernel [m N-1] on centred offsets.

    Raises
    ------
    InputError
        With ``sampling``: a lossless tread or a record too short for its creep
        (:class:`SampledCompliance`).
    """
    ny, nx = shape
    a = float(element_size)
    h = a / oversampling
    n = _cell_points(layer, speed, a, shape, oversampling, cell)
    kx = 2 * np.pi * scipy.fft.fftfreq(n, h)
    ky = kx
    kxx, kyy = np.meshgrid(kx, ky)  # [iy, ix]
    kk = np.hypot(kxx, kyy)
    omega = -speed * kxx
    nu = layer.poisson_ratio
    dk = 2 * np.pi / (n * h)
    if sampling is None:

        def compliance(k, w):
            e = layer.modulus(w.ravel()).reshape(w.shape)
            return surface_compliance(k, w, layer.thickness, e, nu, layer.density, layer.base)

    else:  # the k = 0 cell below is sampled down to dk / 64
        compliance = SampledCompliance(layer, sampling, dk / 128, 1.01 * float(kk.max()))
    # tail modulus: the element-scale Doppler frequency; exact subtraction at speed 0
    e_tail = float(np.real(layer.modulus(np.array([speed * np.pi / a]))[0]))
    e_star_tail = float(plane_strain_modulus(e_tail, nu))
    kpos = np.where(kk == 0.0, 1.0, kk)
    with np.errstate(invalid="ignore", over="ignore"):
        # U_z depends on |k| and omega = -v k_x only: the rows k_y and -k_y are equal, and
        # U_z(k, -omega) = conj U_z(k, omega): the column -k_x is the conjugate of k_x. Only
        # the quadrant k_x, k_y >= 0 is evaluated (a quarter of the grid).
        half = n // 2 + 1
        u = np.empty(kk.shape, dtype=complex)
        u[:half, :half] = compliance(kpos[:half, :half], omega[:half, :half])
        u[:half, half:] = np.conj(u[:half, 1 : n - half + 1][:, ::-1])
        u[half:] = u[1 : n - half + 1][::-1]
    diff = u - 2.0 / (e_star_tail * kpos)
    # The column k_x = 0 is excited at omega = 0 (relaxed), but the relaxed band of a slow
    # modulus is only |k_x| < 1/(v tau) wide, possibly far narrower than the cell dk: each entry
    # of that column is the average of the difference over its cell in k_x (midpoint rule, 32
    # points; an even count never hits k_x = 0), and the k = 0 entry over its square cell
    # (32 x 32 points: the integrable 1/k singularity), so that the mean displacement of the
    # periodic cell is that of the unbounded layer.
    sub = ((np.arange(32) + 0.5) / 32 - 0.5) * dk
    diff[:, 0] = _cell_mean(compliance, speed, e_star_tail, sub[None, :], ky[:, None])
    skx, sky = np.meshgrid(sub, sub)
    diff[0, 0] = np.mean(_cell_mean(compliance, speed, e_star_tail, skx, sky, axis=None))
    load = _sinc(kxx * a / 2) * _sinc(kyy * a / 2)
    fine = np.real(scipy.fft.ifft2(diff * load)) / h**2
    oy = np.arange(-(ny - 1), ny)
    ox = np.arange(-(nx - 1), nx)
    regular = fine[(oy * oversampling % n)[:, None], (ox * oversampling % n)[None, :]]
    love = element_influence(ox * a, oy * a, a, e_tail, nu)
    return regular + love


def _cell_points(layer, speed, element_size, shape, oversampling, cell=None) -> int:
    """FFT points n along each side of :func:`doppler_kernel`'s periodic cell (side n h,
    h = a / oversampling)."""
    ny, nx = shape
    extent = max(nx, ny) * element_size
    wake = speed * _longest_time(layer.modulus)
    # images of the creep wake (decaying like exp(-x / (v tau))) are ~exp(-12) at 12 wakes; a
    # wake longer than the cell has crept only by ~L / (v tau) at the images: the cell is capped
    length = max(8.0 * extent, min(12.0 * wake + 2.0 * extent, 16.0 * extent))
    if cell is not None:
        length = max(float(cell), 2 * extent)
    return scipy.fft.next_fast_len(int(math.ceil(length * oversampling / element_size)))


def _cell_mean(compliance, speed, e_star_tail, kx, ky, axis=-1) -> np.ndarray:
    """Mean over the given sub-cell points of U_z(|k|, -v k_x) - 2/(E_t* |k|) [m3 N-1]
    (``compliance(k, omega)``: U_z or its sampled form)."""
    kx, ky = np.broadcast_arrays(kx, ky)
    k = np.hypot(kx, ky)
    with np.errstate(invalid="ignore", over="ignore"):
        u = compliance(k, -speed * kx)
    return np.mean(u - 2.0 / (e_star_tail * k), axis=axis)


def _longest_time(modulus) -> float:
    """The longest relaxation/retardation time [s] of a modulus model (0 if none is known)."""
    tau = getattr(modulus, "relaxation_time", None)
    times = getattr(modulus, "times", None)
    longest = 0.0
    if tau is not None:
        ratio = abs(
            getattr(modulus, "unrelaxed", 1.0) / max(getattr(modulus, "relaxed", 1.0), 1e-300)
        )
        longest = float(tau) * max(ratio, 1.0)
    if times is not None:
        longest = max(longest, float(np.max(times)))
    return longest


@dataclass
class SteadyRolling:
    """Steady rolling in the wheel frame. ``force`` (ny, nx) [N] element forces; ``xi``, ``y``
    (nx,), (ny,) element centres from the wheel centre [m]; ``approach`` delta [m];
    ``total_force`` [N]; ``resistance_force`` [N]; ``coefficient`` = resistance / force;
    ``centroid`` [m] pressure centroid along x from the wheel centre (> 0: ahead);
    ``displacement`` (ny, nx) [m]."""

    force: np.ndarray
    xi: np.ndarray
    y: np.ndarray
    approach: float
    total_force: float
    resistance_force: float
    coefficient: float
    centroid: float
    displacement: np.ndarray
    closed: np.ndarray | None = None  # (ny, nx) elements in contact (a warm start elsewhere)


def solve_lcp(
    kernel_matrix: np.ndarray,
    b: np.ndarray,
    closed: np.ndarray | None = None,
    max_iterations: int = 200,
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid contact with a non-symmetric compliance: a real linear complementarity problem.

    Find F >= 0 with penetration p = b - K F <= 0 and F p = 0, by a primal-dual active set
    (Hintermueller, Ito & Kunisch 2002, doi:10.1137/S1052623401383558) with LU solves of the
    closed set.

    Parameters
    ----------
    kernel_matrix : ndarray (M, M)
        Element compliance matrix K [m N-1] (need not be symmetric).
    b : ndarray (M,)
        Free penetration [m] (> 0: the undeformed surfaces overlap).
    closed : ndarray (M,) of bool, optional
        Initial guess of the elements in contact (default: ``b > 0``).
    max_iterations : int
        Largest number of active-set updates.

    Returns
    -------
    force : ndarray (M,)
        Element forces [N].
    closed : ndarray (M,) of bool
        Elements in contact.

    Raises
    ------
    SolverError
        The active set cycles or does not settle within ``max_iterations``.
    """
    m = b.size
    closed = (b > 0) if closed is None else closed.copy()
    tol = 64 * np.finfo(float).eps * max(float(np.max(np.abs(b), initial=0.0)), 1e-300)
    seen = set()
    for _ in range(max_iterations):
        force = np.zeros(m)
        idx = np.flatnonzero(closed)
        if idx.size:
            force[idx] = scipy.linalg.solve(kernel_matrix[np.ix_(idx, idx)], b[idx])
        pen = b - kernel_matrix @ force
        new = np.where(closed, force > 0, pen > tol)
        if np.array_equal(new, closed):
            return force, closed
        key = new.tobytes()
        if key in seen:
            break
        seen.add(key)
        closed = new
    raise SolverError(
        "the moving-frame contact problem did not settle (the active set cycles)",
        "use a finer element grid or a lower speed",
    )


def loaded_lcp(
    kernel_matrix: np.ndarray,
    profile: np.ndarray,
    load: float,
    closed: np.ndarray,
    max_iterations: int = 200,
) -> tuple[np.ndarray, np.ndarray, float, float] | None:
    """Rigid contact under a total load: the complementarity problem of :func:`solve_lcp` with
    the approach delta as one more unknown and ``sum F = load`` as one more equation.

    On a closed set C the forces are linear in delta, ``F_C = delta x1 - x2`` with
    ``x1 = K_CC^-1 1`` and ``x2 = K_CC^-1 profile_C`` (one LU factorisation, two solves), so
    the load fixes ``delta = (load + 1^T x2) / 1^T x1`` in closed form; then the primal-dual
    active-set update of :func:`solve_lcp` at that delta, until the set repeats. One
    factorisation per set instead of a Newton on delta around a complete LCP solve per trial
    delta (the same solution: complementary, and the load to rounding).

    Parameters
    ----------
    kernel_matrix : ndarray (M, M)
        Element compliance matrix K [m N-1] (need not be symmetric).
    profile : ndarray (M,)
        Undeformed wheel height above its lowest point [m] (penetration ``delta - profile``).
    load : float
        Total normal load [N] (> 0).
    closed : ndarray (M,) of bool
        Initial guess of the elements in contact (at least one).
    max_iterations : int
        Largest number of active-set updates.

    Returns
    -------
    (force, closed, delta, stiffness) or None
        Element forces [N], the closed set, the approach [m] and the tangent ``dF/d delta =
        1^T K_CC^-1 1`` [N m-1]; None if the set cycles, empties or does not settle (the
        caller then falls back to the Newton on delta).
    """
    m = profile.size
    closed = closed.copy()
    seen = set()
    ones = np.ones(m)
    for _ in range(max_iterations):
        idx = np.flatnonzero(closed)
        if idx.size == 0:
            return None
        lu = scipy.linalg.lu_factor(kernel_matrix[np.ix_(idx, idx)], check_finite=False)
        x = scipy.linalg.lu_solve(lu, np.stack([ones[idx], profile[idx]], axis=1))
        stiffness = float(np.sum(x[:, 0]))
        if not (stiffness > 0 and np.all(np.isfinite(x))):
            return None
        delta = (load + float(np.sum(x[:, 1]))) / stiffness
        force = np.zeros(m)
        force[idx] = delta * x[:, 0] - x[:, 1]
        b = delta - profile
        tol = 64 * np.finfo(float).eps * max(float(np.max(np.abs(b))), 1e-300)
        pen = b - kernel_matrix @ force
        new = np.where(closed, force > 0, pen > tol)
        if np.array_equal(new, closed):
            return force, closed, delta, stiffness
        key = new.tobytes()
        if key in seen:
            return None
        seen.add(key)
        closed = new
    return None


def wheel_profile(xi: np.ndarray, y: np.ndarray, radius: float, crown_radius: float) -> np.ndarray:
    """Undeformed wheel height above its lowest point [m] on the wheel-frame grid.

    The parabola xi^2/(2R) + y^2/(2R_y), the small-angle form of the circle (R_y = inf: a
    cylinder).

    Parameters
    ----------
    xi : ndarray (nx,)
        Element centres along x from the wheel centre [m].
    y : ndarray (ny,)
        Element centres across from the wheel centre [m].
    radius : float
        Wheel radius R [m].
    crown_radius : float
        Crown radius R_y [m] (inf: a cylinder).

    Returns
    -------
    ndarray (ny, nx)
        Height [m] (shape (1, nx) for a cylinder, broadcastable to (ny, nx)).
    """
    across = 0.0 if math.isinf(crown_radius) else y[:, None] ** 2 / (2 * crown_radius)
    return xi[None, :] ** 2 / (2 * radius) + across


@with_pinned_threads  # one BLAS thread: the LU solves are small (see tyreroad.threads)
def steady_rolling(
    layer: TreadLayer,
    speed: float,
    radius: float,
    crown_radius: float,
    element_size: float,
    shape: tuple[int, int],
    load: float | None = None,
    approach: float | None = None,
    offset: float = 0.0,
    oversampling: int = 4,
    kernel: np.ndarray | None = None,
    tolerance: float = 1e-10,
    sampling: TimeSampling | None = None,
    closed: np.ndarray | None = None,
) -> SteadyRolling:
    """Steady rolling of a rigid smooth wheel over a smooth road, in the wheel frame.

    The grid of ny x nx elements is centred on the wheel, shifted by ``offset`` along x: element
    centres at xi = (i - (nx-1)/2) a + offset. Under a load the forces and the approach are
    found together by the loaded active set (:func:`loaded_lcp`), or, should it not settle, by
    Newton on delta with the tangent dF/d delta = 1^T K_cc^-1 1 around :func:`solve_lcp`.

    Parameters
    ----------
    layer : TreadLayer
        The tread layer.
    speed : float
        Rolling speed v [m s-1] (0: static), below the layer's shear wave speed.
    radius : float
        Wheel radius R [m].
    crown_radius : float
        Crown radius R_y [m] (inf: a cylinder).
    element_size : float
        Element side a [m].
    shape : tuple of int
        (ny, nx) elements of the wheel-frame grid.
    load : float, optional
        Total normal load [N] (give exactly one of ``load`` and ``approach``).
    approach : float, optional
        Prescribed approach delta [m].
    offset : float
        Shift of the grid along x [m].
    oversampling : int
        FFT points per element side of the kernel (:func:`doppler_kernel`).
    kernel : ndarray (2 ny - 1, 2 nx - 1), optional
        A precomputed :func:`doppler_kernel` [m N-1] for this speed and grid.
    tolerance : float
        Relative tolerance [1] of the total force against the load.
    sampling : TimeSampling, optional
        Evaluate the kernel with the time-sampled compliance of a greens.nc (the time
        stepping's discretisation, :class:`SampledCompliance`) instead of U_z(k, omega).
    closed : ndarray (ny, nx) of bool, optional
        Start of the active set under a load (e.g. the ``closed`` of the solution at a nearby
        speed); default: the elements the undeformed wheel penetrates at a first estimate of
        delta.

    Returns
    -------
    SteadyRolling
        Forces, approach, resistance, coefficient, centroid and displacement.

    Raises
    ------
    InputError
        Both or neither of load and approach, a negative speed or one at or beyond the shear wave
        speed, a contact reaching the edge of the grid, or with ``sampling`` a lossless tread
        or a record too short for its creep (:class:`SampledCompliance`).
    SolverError
        The approach under the load does not converge.
    """
    if (load is None) == (approach is None):
        raise InputError("give either a load or an approach", "set exactly one of them")
    if speed < 0:
        raise InputError(f"speed {speed} m/s is negative", "give a speed >= 0")
    cs = layer.shear_speed()
    if speed >= cs:
        raise InputError(
            f"speed {speed:g} m/s reaches the tread's shear wave speed {cs:.4g} m/s: the steady "
            "moving-load solution of the layer is not unique beyond it",
            "roll slower than the shear wave speed",
        )
    ny, nx = shape
    a = element_size
    xi = (np.arange(nx) - (nx - 1) / 2) * a + offset
    y = (np.arange(ny) - (ny - 1) / 2) * a
    if kernel is None:
        kernel = doppler_kernel(layer, speed, a, shape, oversampling, sampling=sampling)
    iy, ix = np.divmod(np.arange(ny * nx), nx)
    mat = kernel[(iy[:, None] - iy[None, :]) + ny - 1, (ix[:, None] - ix[None, :]) + nx - 1]
    profile = np.broadcast_to(wheel_profile(xi, y, radius, crown_radius), (ny, nx)).ravel()

    def solve(delta, closed):
        return solve_lcp(mat, delta - profile, closed)

    if approach is not None:
        delta = float(approach)
        force, closed = solve(delta, None)
    else:
        # start from the stiffness of the element under the wheel centre
        delta = math.sqrt(load * float(kernel[ny - 1, nx - 1]) * 1e-3) + 1e-9
        start = profile < delta if closed is None else np.asarray(closed, bool).ravel()
        if not start.any():
            start = profile <= profile.min()
        loaded = loaded_lcp(mat, profile, float(load), start)
        if loaded is not None:
            force, _, delta, _ = loaded
        else:  # the set did not settle: Newton on delta around complete LCP solves
            force, delta = _newton_on_delta(solve, mat, delta, float(load), tolerance)
    force = force.reshape(ny, nx)
    if (
        force[:, 0].any()
        or force[:, -1].any()
        or (not math.isinf(crown_radius) and (force[0].any() or force[-1].any()))
    ):
        raise InputError(
            "the contact reaches the edge of the wheel-frame grid",
            "use more elements or a smaller load",
        )
    total = float(force.sum())
    resistance = float(np.sum(force * xi[None, :]) / radius)
    return SteadyRolling(
        force,
        xi,
        y,
        float(delta),
        total,
        resistance,
        resistance / total if total > 0 else 0.0,
        float(np.sum(force * xi[None, :]) / total) if total > 0 else 0.0,
        (mat @ force.ravel()).reshape(ny, nx),
        force > 0,
    )


def _newton_on_delta(solve, mat, delta, load, tolerance):
    """Newton on delta for sum F(delta) = load, each trial an LCP solve ``solve(delta, closed)``
    (tangent 1^T K_cc^-1 1; doubling while nothing touches). Returns (force, delta)."""
    closed = None
    for _ in range(100):
        force, closed = solve(delta, closed)
        total = force.sum()
        idx = np.flatnonzero(closed)
        if idx.size == 0:
            delta *= 2.0
            continue
        stiff = float(np.sum(scipy.linalg.solve(mat[np.ix_(idx, idx)], np.ones(idx.size))))
        if abs(total - load) <= tolerance * load:
            return force, delta
        delta += (load - total) / stiff
    raise SolverError("the approach under the load did not converge", "check the load")


def resistance_curve(
    layer: TreadLayer,
    speeds: np.ndarray,
    radius: float,
    crown_radius: float,
    element_size: float,
    shape: tuple[int, int],
    load: float,
    oversampling: int = 2,
    workers: int = 2,
    scheduler: str = "threads",
) -> np.ndarray:
    """Rolling resistance coefficient [1] at each of ``speeds`` by the moving-frame method.

    A dask sweep of :func:`steady_rolling`: the speeds, in increasing order, split into
    ``workers`` contiguous chains of about equal cost (a speed costs ~n^2, n the FFT points of
    its kernel's cell, which grows with the creep wake v tau), one task per chain; within a
    chain each speed's active set starts from the solution at the speed before (the contact
    changes little between neighbouring speeds: fewer LU factorisations). The results do not
    depend on the split (each solve converges to the same complementary solution).

    Parameters
    ----------
    layer : TreadLayer
        The tread layer.
    speeds : ndarray
        Rolling speeds [m s-1].
    radius : float
        Wheel radius R [m].
    crown_radius : float
        Crown radius R_y [m] (inf: a cylinder).
    element_size : float
        Element side a [m].
    shape : tuple of int
        (ny, nx) elements of the wheel-frame grid.
    load : float
        Total normal load [N].
    oversampling : int
        FFT points per element side of the kernels.
    workers : int
        Parallel tasks (0: serial, synchronous scheduler).
    scheduler : str
        dask scheduler of the tasks: ``'threads'`` (default: the compliance, the FFTs and the
        LU solves run in numpy/scipy with the GIL released, and no process has to start and
        import the package, ~1-2 s each) or ``'processes'``.

    Returns
    -------
    ndarray
        Resistance coefficient [1] per speed (in the order given).
    """
    import dask

    speeds = np.asarray(speeds, float)
    order = np.argsort(speeds, kind="stable")
    cost = np.array(
        [_cell_points(layer, float(v), element_size, shape, oversampling) ** 2 for v in speeds]
    )[order]
    chains = _contiguous_chains(cost, max(1, workers))
    tasks = [
        dask.delayed(_curve_chain)(
            layer, speeds[order[chain]], radius, crown_radius, element_size, shape, load,
            oversampling,
        )
        for chain in chains
    ]  # fmt: skip
    # one BLAS thread for the whole sweep: each solve pins its own too, and threads entering and
    # leaving those limits concurrently then only ever restore this one
    with pinned():
        if workers:
            parts = dask.compute(*tasks, scheduler=scheduler, num_workers=workers)
        else:
            parts = dask.compute(*tasks, scheduler="synchronous")
    out = np.empty(speeds.size)
    out[order] = np.concatenate(parts)
    return out


def _contiguous_chains(cost: np.ndarray, parts: int) -> list[np.ndarray]:
    """Split indices 0..n-1 into at most ``parts`` contiguous runs of about equal summed cost."""
    total = np.cumsum(cost)
    cuts = np.searchsorted(total, total[-1] * np.arange(1, parts) / parts, side="right")
    return [c for c in np.split(np.arange(cost.size), np.unique(cuts)) if c.size]


def _curve_chain(layer, speeds, radius, crown_radius, element_size, shape, load, oversampling):
    """Coefficients [1] of consecutive speeds, each solve warm-started from the last."""
    closed = None
    out = []
    for v in speeds:
        res = steady_rolling(layer, float(v), radius, crown_radius, element_size, shape,
                             load=load, oversampling=oversampling, closed=closed)  # fmt: skip
        closed = res.closed
        out.append(res.coefficient)
    return np.array(out)

"""Resource budget: estimates of the memory and time a run needs, refused past ``[limits]``.

Every key that scales the work (``grid.elements``, ``greens.samples``,
``greens.frequency_oversampling``, ``greens.wavenumber_max``, ``greens.wavenumber_resolution``,
``springs.law_samples``, ``contact.approach_steps``, ``contact.duration``; for rolling
``rolling.distance / rolling.speed`` at the Green's functions' sampling frequency,
``rolling.frame_rate``, ``rolling.window``; for the reference the window's pixels at the road's
spacing, ``reference.loads`` or the approach steps, ``reference.map_loads``; ``--workers``) enters
an estimate made before any stage starts (:func:`check_config`, :func:`check_stage`; the CLI and
the Python API both call them). A stage whose estimate exceeds the budget is refused with the
estimate, the keys that drive it, and how to raise the budget::

    [limits]
    memory = 8e9     # [B]  default: half of this machine's physical memory
    time = 14400.0   # [s]  default: 4 hours

or ``--memory-limit 8e9`` / ``--time-limit 3600`` on the command line (the command line wins).

The estimates count the dominant arrays (bytes) and operations of each stage; times use
``FLOP_RATE`` and the per-evaluation costs below (measured orders of magnitude on one core of a
2020s laptop; the rolling and reference constants calibrated against measured runs, as their
comments state). They are meant to catch requests that are off by orders of magnitude, not to
predict run times: a request is refused only when the estimate exceeds the budget.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from tyreroad.config import Section, option
from tyreroad.errors import ConfigError

FLOP_RATE = 2e9  # [flop/s] dense BLAS products, one core
COMPLIANCE_SECONDS = 1e-6  # [s] one evaluation of the layer compliance U_z(k, omega)
LAW_SAMPLE_SECONDS = 2e-6  # [s] one sample of one element's interfacial law
STEP_SECONDS_PER_ELEMENT = 2e-7  # [s] one solver step, per element and history sample
WORKER_OVERHEAD = 4e8  # [B] a dask worker process with numpy, scipy, xarray loaded


def physical_memory() -> float:
    """This machine's physical memory [B] (4 GB if it cannot be read)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 4e9


@dataclass(frozen=True)
class LimitsConfig(Section):
    """The resource budget of one command (estimates beyond it are refused up front)."""

    NAME = "limits"
    memory: float | None = option(
        None, doc="memory budget (default: half the physical memory)", units="B", gt=0
    )
    time: float = option(14400.0, doc="time budget of one stage", units="s", gt=0)

    @property
    def memory_bytes(self) -> float:
        """The memory budget [B] (the default resolved)."""
        return self.memory if self.memory is not None else 0.5 * physical_memory()


@dataclass(frozen=True)
class Estimate:
    """What one stage needs: ``memory`` [B], ``seconds`` [s], and the keys that drive them."""

    stage: str
    memory: float
    seconds: float
    drivers: str


def format_size(n: float) -> str:
    """A byte count for a message (``"3.2 GB"``, ``"15 MB"``).

    Parameters
    ----------
    n : float
        Bytes [B].
    """
    return f"{n / 1e9:.3g} GB" if n >= 1e8 else f"{n / 1e6:.3g} MB"


def format_duration(s: float) -> str:
    """A duration for a message (``"12 s"``, ``"3.5 h"``, ``"2 days"``).

    Parameters
    ----------
    s : float
        Seconds [s].
    """
    if s >= 86400:
        return f"{s / 86400:.3g} days"
    return f"{s / 3600:.3g} h" if s >= 3600 else f"{s:.3g} s"


def greens_estimate(tread, grid, greens) -> Estimate:
    """The tread-model stage: the compliance on (frequency x wavenumber), the kernel products
    over (wavenumber x offset pair), the responses and the stored g.

    Parameters
    ----------
    tread, grid, greens : TreadConfig, GridConfig, GreensConfig
        The sections the stage reads.
    """
    nx, ny, a = grid.nx, grid.ny, grid.element_size
    n_omega = greens.frequency_oversampling * greens.samples // 2 + 1
    big, small = max(nx, ny), min(nx, ny)
    pairs = big * small - small * (small - 1) // 2
    rel = greens.wavenumber_resolution
    k_max = greens.wavenumber_max / a
    max_panel = 2 * math.pi / max(a * math.hypot(nx - 1, ny - 1), 2 * a)
    min_panel = min(rel / tread.thickness, max_panel)
    k_a, k_b = min_panel / rel, max_panel / rel
    panels = min(k_a, k_max) / min_panel
    if k_max > k_a:
        panels += math.log(min(k_b, k_max) / k_a) / math.log1p(rel)
    if k_max > k_b:
        panels += (k_max - k_b) / max_panel
    nodes = 8.0 * panels
    offsets = (2 * nx - 1) * (2 * ny - 1)
    memory = 32.0 * n_omega * nodes + 8.0 * nodes * pairs + 48.0 * n_omega * pairs
    memory += 24.0 * greens.samples * offsets
    seconds = n_omega * nodes * COMPLIANCE_SECONDS + 4.0 * n_omega * nodes * pairs / FLOP_RATE
    drivers = (
        "grid.elements, greens.samples, greens.frequency_oversampling, greens.wavenumber_max, "
        "greens.wavenumber_resolution"
    )
    return Estimate("greens", memory, seconds, drivers)


def springs_estimate(grid, road, springs) -> Estimate:
    """The springs stage: every element's sampled law, and a synthetic road's samples.

    Parameters
    ----------
    grid, road, springs : GridConfig, RoadConfig, SpringsConfig
        The sections the stage reads.
    """
    elements = grid.nx * grid.ny
    memory = 64.0 * elements * springs.law_samples
    seconds = elements * springs.law_samples * LAW_SAMPLE_SECONDS
    drivers = "grid.elements, springs.law_samples"
    if road.synthetic is not None:
        s = road.synthetic
        samples = (s.size[0] / s.resolution) * (s.size[1] / s.resolution)
        memory += 80.0 * samples  # the height map, its spectrum and the cleaning copies
        seconds += samples * 1e-7
        drivers += ", road.synthetic.size / resolution"
    return Estimate("springs", memory, seconds, drivers)


def contact_steps(contact, samples: int, sampling_frequency: float) -> float:
    """Solver steps of a contact config: ramp steps (x steps per approach in time stepping), or
    the time steps of a prescribed history.

    Parameters
    ----------
    contact : ContactConfig
        The loading.
    samples : int
        Length Ng of the Green's functions [1].
    sampling_frequency : float
        Their sampling frequency [Hz].
    """
    if contact.loading == "history":
        return contact.duration * sampling_frequency + 1
    steps = (contact.approach_steps + 1) * (2 if contact.unload else 1)
    if contact.method == "time":
        steps *= contact.steps_per_approach or samples + 1
    return float(steps)


def contact_estimate(contact, elements: int, samples: int, sampling_frequency: float) -> Estimate:
    """The contact stage: per-step element forces and compressions, the force history.

    Parameters
    ----------
    contact : ContactConfig
        The loading and solver.
    elements : int
        Number of contact elements [1].
    samples : int
        Length Ng of the Green's functions [1].
    sampling_frequency : float
        Their sampling frequency [Hz].
    """
    steps = contact_steps(contact, samples, sampling_frequency)
    timed = contact.method == "time" or contact.loading == "history"
    history = samples if timed else 1
    memory = 16.0 * steps * elements + 32.0 * samples * 4 * elements
    seconds = steps * elements * (history * STEP_SECONDS_PER_ELEMENT + 1e-6)
    drivers = "grid.elements, contact.approach_steps, contact.duration (history), greens.samples"
    return Estimate("contact", memory, seconds, drivers)


def _fast_length(n: int) -> int:
    """The FFT length the solvers pad to: the smallest 2^a 3^b 5^c >= n (as scipy's
    ``next_fast_len``, without importing it)."""
    best = 1 << max(0, int(n - 1).bit_length())
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return max(best, 1)


def _history_block(ng: int) -> int:
    """The partitioned convolution's block length, near sqrt(2.5 Ng log2 Ng) (the rule of
    ``contact.solver.history.default_block``, without its fast-length adjustment)."""
    return 1 if ng <= 2 else max(1, min(ng, round(math.sqrt(2.5 * ng * math.log2(ng)))))


# --- rolling ------------------------------------------------------------------------------------
# Calibration (how the constants below were set). `tyreroad roll`'s stage was timed (the second
# of two runs in one process; tracemalloc peak of the stage) on the 2 shared cores with other jobs
# running: rigid, half-space paper tread, flat road, R = 0.3 m, R_y = 0.1 m, 10 m/s over 30 mm
# (154 steps at 51.2 kHz, maps at 10 kHz). Measured (model):
#   strip 70 x 10, greens 10 x 10, Ng = 64:  window 28 (26), 17 (31) ms/step, peak 15 (18) MB
#   strip 70 x 10, greens 20 x 20, Ng = 64:  window 28 (26), 22 (36) ms/step, peak 19 (23) MB
#   strip 70 x 10, greens 10 x 10, Ng = 256: window 28 (26), 48 (49) ms/step, peak 43 (59) MB
#   strip 120 x 20, greens 10 x 10, Ng = 64: window 40 (34), 50 (71) ms/step, peak 55 (50) MB
# and the two time-stepping rows of `tyreroad bench` (contact.solver.bench_rolling, Ng = 256):
#   block 20 x 20 window, springs: 37 (99) ms/step; footprint 125 x 80 window, rigid, ~2,500
#   elements in contact: 4.2 (4.4) s/step, peak 1 (1.8) GB.
# The memory model counts the arrays of contact.solver.rolling (g and its crop, kernel spectra,
# per-segment history buffers, the window's dense compliances, maps, series). The time model is
# a per-step overhead (the Python per-step solve), the history FFT work at ROLL_FLOP_RATE and the
# solves at FLOP_RATE (dense inverses of the contact set, Hertz-sized; CG beyond
# ROLL_DENSE_LIMIT), set so that the model is at or above every row, within 3x. The compiled
# rolling engine, where it runs, is faster: the estimate is then an upper bound.
ROLL_STEP_SECONDS = 8e-3  # [s] per-step overhead of the Python per-step solve (Newton on delta)
ROLL_FLOP_RATE = 9e7  # [flop/s] effective rate of the per-step history FFTs and products
ROLL_SEGMENTS = 3  # live history segments at once (module docstring of rolling.py: ~2-3)
ROLL_DENSE_LIMIT = 2000  # [1] window elements solved densely (Compliance's dense_limit)
ROLL_SOLVES_PER_STEP = 2  # dense inverses per step (the step's solve, the load's tangent)
ROLL_CG_SOLVES_PER_STEP = 10  # CG solves per step beyond it (the load's Newton on delta)
ROLL_WINDOW_PROBE = 48  # columns of the probe that sizes the default window (rolling.roll)
# The footprint loops (windows beyond the compiled block loop's ROLL_COMPILED_LIMIT elements:
# contact.solver.rolling_footprint for springs, contact.solver.rolling_rigid for rigid contact):
# one exact history on a grid periodic along the strip (window + reach + the window's travel in
# Ng steps, by 2 ny - 1 rows), and per step ROLL_FOOTPRINT_PRODUCTS FFT products on the window's
# fast(window + reach) x fast(ny + reach) grid (the springs loop's joint Newton, the rigid loop's
# constrained CG). Calibration: `tyreroad bench`'s rolling.footprint_window and
# rolling.rigid_footprint (120 x 80 window on a 300 x 80 mm chippings strip, 3.5 kN, ~1,700
# elements in contact, Ng = 256, one engine thread, load average 3.4-4.1, three runs each):
# springs, whole runs of 456 steps with their rest state, 6.90-7.25 s wall (15.1-15.9 ms/step;
# CPU 6.2 ms/step), 50.1 products a step, tracemalloc peak 309 MiB (the model 487); rigid, runs
# of 356 steps 5.63-6.32 s wall (15.8-17.8 ms/step; CPU 6.0 ms/step), 54 products a step. The
# model: 35 ms/step, 2.0-2.2x the slowest runs (and ~6x a quiet machine's, where wall ~ CPU).
# Memory: the partitioned history's delay line and kernel spectra on the periodic grid, the
# kernel spectra while they are built, the strip's laws. The reference loop, which the rolling
# stage takes beyond ROLL_COMPILED_LIMIT only for a measured kernel that is not symmetric (the
# tread model's are), is 250-700x slower (rigid 125 x 80: 4.2 s/step): not covered here.
ROLL_COMPILED_LIMIT = 2048  # [1] window elements of the block loop (rolling_engine.WINDOW_LIMIT)
ROLL_FOOTPRINT_PRODUCTS = 100  # [1] FFT products per step (measured 50-54; 2x for rougher roads)
ROLL_FOOTPRINT_RATE = 3e9  # [flop/s] their effective wall rate on the 2 shared cores (load ~4)
ROLL_FOOTPRINT_STEP_SECONDS = 2e-3  # [s] per step: history (alone ~1 ms), laws, vector updates


def contact_half_length(rolling, ny: int, element_size: float, youngs_modulus: float,
                        poisson_ratio: float) -> float:  # fmt: skip
    """Half-length [m] of the wheel's contact along x, for the estimates: the undeformed
    wheel's intersection for a prescribed approach, else Hertz on the relaxed half-space (a
    sphere of radius R, or a cylinder across the strip's width): larger than on a layer, so an
    estimate based on it does not fall short.

    Parameters
    ----------
    rolling : RollingConfig
        ``[rolling]``.
    ny : int
        Rows of the strip [1].
    element_size : float
        Element side [m].
    youngs_modulus : float
        The tread's relaxed Young's modulus [Pa].
    poisson_ratio : float
        Its Poisson ratio [1].
    """
    from tyreroad.tread_model.layer import plane_strain_modulus

    e_star = float(plane_strain_modulus(youngs_modulus, poisson_ratio))
    radius = rolling.radius
    if rolling.approach is not None:
        return math.sqrt(2.0 * radius * rolling.approach)
    if math.isinf(rolling.crown_radius):
        line_load = rolling.load / max(ny * element_size, element_size)
        return math.sqrt(4.0 * line_load * radius / (math.pi * e_star))  # Johnson 1985, eq. 4.43
    return (3.0 * rolling.load * radius / (4.0 * e_star)) ** (1.0 / 3.0)  # Johnson, eq. 4.22


def rolling_window(rolling, ny: int, nx: int, element_size: float, youngs_modulus: float,
                   poisson_ratio: float) -> int:  # fmt: skip
    """Columns of the rolling stage's moving window: ``[rolling] window``, else the default of
    :func:`tyreroad.contact.solver.rolling.roll` (twice the rest contact length plus 4, at least
    8, the length measured on a probe of ROLL_WINDOW_PROBE columns) with the contact length of
    :func:`contact_half_length`; never more than the strip.

    Parameters
    ----------
    rolling : RollingConfig
        ``[rolling]``.
    ny, nx : int
        Rows and columns of the strip [1].
    element_size : float
        Element side [m].
    youngs_modulus : float
        The tread's relaxed Young's modulus [Pa].
    poisson_ratio : float
        Its Poisson ratio [1].
    """
    if rolling.window is not None:
        return int(min(rolling.window, nx))
    half = contact_half_length(rolling, ny, element_size, youngs_modulus, poisson_ratio)
    length = min(math.ceil(2.0 * half / element_size), ROLL_WINDOW_PROBE)
    return int(min(nx, max(8, 2 * length + 4)))


def rolling_estimate(
    rolling,
    strip: tuple[int, int],
    greens_shape: tuple[int, int, int],
    sampling_frequency: float,
    element_size: float,
    youngs_modulus: float,
    poisson_ratio: float,
    formulation: str = "rigid",
) -> Estimate:
    """The rolling stage: per time step the window's solve and the exact history over the live
    segments (module docstring of ``contact.solver.rolling``), the series and the force maps;
    windows beyond ROLL_COMPILED_LIMIT elements on the footprint loops
    (``contact.solver.rolling_footprint``, ``contact.solver.rolling_rigid``: their periodic
    history and FFT products).

    Parameters
    ----------
    rolling : RollingConfig
        ``[rolling]``: ``distance / speed`` and the sampling frequency give the steps,
        ``frame_rate`` the force maps, ``window`` (or the load) the window.
    strip : tuple of int
        ``(ny, nx)`` elements of the road strip [1].
    greens_shape : tuple of int
        ``(Ng, 2 my - 1, 2 mx - 1)`` of the Green's functions [1].
    sampling_frequency : float
        Their sampling frequency [Hz] (the time step's inverse).
    element_size : float
        Element side [m].
    youngs_modulus : float
        The tread's relaxed Young's modulus [Pa] (sizes the default window).
    poisson_ratio : float
        Its Poisson ratio [1].
    formulation : str
        ``[contact] formulation``: 'springs' or 'rigid'.
    """
    ny, nx = strip
    ng, gy, gx = greens_shape
    window = rolling_window(rolling, ny, nx, element_size, youngs_modulus, poisson_ratio)
    steps = max(2.0, round(rolling.distance / rolling.speed * sampling_frequency))
    frame_every = round(sampling_frequency / rolling.frame_rate) if rolling.frame_rate else 0
    frames = steps / frame_every + 1 if frame_every > 0 else 0.0
    reach = (gx - 1) // 2
    width = 2 * (window + reach)  # a segment: S = window + reach columns, plus window + reach
    py, px = _fast_length(2 * ny - 1), _fast_length(2 * width - 1)
    cells = py * (px // 2 + 1)
    block = _history_block(ng)
    nfft = _fast_length(block + ng - 1)
    window_elements = ny * window
    memory = 8.0 * ng * gy * gx  # g as read
    memory += 8.0 * ng * (2 * ny - 1) * (2 * width - 1)  # g cropped to a segment's offsets
    memory += 16.0 * cells * (ng + nfft)  # kernel spectra in space, and in time
    memory += 16.0 * cells * (2 * block + ng) * (ROLL_SEGMENTS + 1)  # the segments' buffers
    if window_elements <= 1024:  # Compliance keeps the dense matrix (static and instantaneous)
        memory += 2 * 8.0 * window_elements**2
    memory += 3 * 8.0 * ny * nx  # strip-sized state (displacement, compression, force)
    memory += 2 * 8.0 * frames * window_elements  # the maps, and their array in the dataset
    memory += 2 * 8 * 8.0 * steps  # eight series, and the dataset's copy
    fft = 2.5 * py * px * math.log2(max(py * px, 2))
    per_segment = cells * (4.0 * block + 10.0 * nfft * math.log2(max(nfft, 2)) / block) + 2 * fft
    history = ROLL_SEGMENTS * per_segment
    half = contact_half_length(rolling, ny, element_size, youngs_modulus, poisson_ratio)
    touching = math.pi * (half / element_size) ** 2  # Hertz's circle, in elements
    if math.isinf(rolling.crown_radius) or rolling.approach is not None:
        touching = ny * 2.0 * half / element_size  # a band across the strip
    touching = min(window_elements, max(touching, 1.0))
    if window_elements <= ROLL_DENSE_LIMIT:  # dense inverses of the contact set
        solve = ROLL_SOLVES_PER_STEP * 2.0 * touching**3
    else:  # conjugate gradients with FFT products on the window, ~2 sqrt(M) iterations each
        grid = _fast_length(2 * ny - 1) * _fast_length(2 * window - 1)
        product = 5.0 * grid * math.log2(max(grid, 2))
        solve = ROLL_CG_SOLVES_PER_STEP * 2.0 * math.sqrt(window_elements) * product
    seconds = steps * (ROLL_STEP_SECONDS + history / ROLL_FLOP_RATE + solve / FLOP_RATE)
    if window_elements > ROLL_COMPILED_LIMIT:  # the footprint loops, springs or rigid
        memory, seconds = _footprint_estimate(
            rolling, ny, nx, window, reach, gy, ng, steps, frames, sampling_frequency, element_size
        )
    drivers = (
        f"{steps:.3g} steps = rolling.distance / rolling.speed x sampling frequency, "
        f"{frames:.3g} force maps (rolling.frame_rate), a window of {window} columns x {ny} rows "
        "(rolling.window, strip), greens.samples"
    )
    return Estimate("rolling", memory, seconds, drivers)


def _footprint_estimate(rolling, ny, nx, window, reach, gy, ng, steps, frames, fs, a):
    """(memory [B], seconds) of the footprint loops (see ROLL_FOOTPRINT_*)."""
    travel = math.ceil(ng * rolling.speed / fs / a) + 2
    period = _fast_length(max(window + reach + travel, 2 * reach + 1))
    cells = period * (_fast_length(2 * ny - 1) // 2 + 1)
    block = 2 ** round(math.log2(math.sqrt(4.0 * ng)))  # ~ history.default_partition (32 at 256)
    parts = -(-ng // block)
    memory = 8.0 * ng * gy * (2 * reach + 1)  # g as read
    memory += 16.0 * cells * ng  # the kernel spectra per lag while the history is built
    memory += 16.0 * cells * 2 * block * (2 * parts + 1) + 16.0 * cells * block  # delay line
    memory += 8.0 * ny * nx * 3 * 128  # the strip's laws (tables of ~128 samples)
    memory += 2 * 8.0 * frames * ny * window + 2 * 8 * 8.0 * steps  # maps and series
    grid = _fast_length(window + reach) * _fast_length(ny + reach)
    fft = 5.0 * grid * math.log2(max(grid, 2))
    per_step = ROLL_FOOTPRINT_STEP_SECONDS + ROLL_FOOTPRINT_PRODUCTS * fft / ROLL_FOOTPRINT_RATE
    return memory, steps * per_step


# --- reference ----------------------------------------------------------------------------------
# Calibration: `tyreroad reference`'s stage on the bundled road (38 um samples), windows of 4 x 4
# .. 16 x 16 mm (11,236 .. 177,241 pixels), 6 or 11 approach steps, 1 or 3 pressure maps, on the
# 2 shared cores with other jobs running: 23-27 constrained-CG iterations per solve; measured
# (model) 0.97 (3.3) s for 11 k pixels and 6 steps, 4.7 (6.2) s for 44 k, 7.4 (9.5) s for 44 k,
# 11 steps and 3 maps, 8.2 (7.2) s for 100 k without stiffness solves, 17 (19) s for 177 k;
# FFTW planning 1.4-2.5 s per new shape. The model: REFERENCE_ITERATIONS per solve, two padded
# real FFTs per iteration at REFERENCE_FLOP_RATE, and the planning. Memory: the padded FFT
# arrays, the kernel, the CG vectors and the stored float32 fields (with the dataset's copy);
# the stage's tracemalloc peaks (road included) stayed below the model plus the road.
REFERENCE_ITERATIONS = 40  # [1] CG iterations per solve (measured 23-27; margin for rough roads)
REFERENCE_FLOP_RATE = 2.5e9  # [flop/s] padded real FFTs and vector updates, one core
REFERENCE_PLAN_SECONDS = 2.5  # [s] FFTW_MEASURE planning of a new shape (measured 1.4-2.5 s)


def reference_estimate(reference, contact, grid, spacing: float) -> Estimate:
    """The reference stage: every road sample of the window an element, constrained conjugate
    gradients on the zero-padded FFT operator, one force field per step (module docstring of
    ``contact.reference.stage``).

    Parameters
    ----------
    reference : ReferenceConfig
        ``[reference]``: the loads (or the ramp), the pressure maps, the stiffness solves.
    contact : ContactConfig
        ``[contact]``: the approach ramp's steps when no loads are given.
    grid : GridConfig
        ``[grid]``: the window is ``elements * element_size``.
    spacing : float
        The road's sample spacing [m] (the pixel).
    """
    nx = max(1, round(grid.nx * grid.element_size / spacing))
    ny = max(1, round(grid.ny * grid.element_size / spacing))
    pixels = float(nx * ny)
    if reference.periodic:
        py, px = ny, nx
    else:
        py, px = _fast_length(2 * ny - 1), _fast_length(2 * nx - 1)
    padded = float(py * px)
    steps = len(reference.loads) if reference.loads is not None else contact.approach_steps + 1
    maps = len(reference.map_loads)
    solves = steps * (2 if reference.stiffness else 1) + maps
    memory = 4 * 8.0 * padded + 3 * 16.0 * padded / 2  # real arrays and spectra of the plans
    memory += 8.0 * (2 * ny - 1) * (2 * nx - 1) + 16.0 * padded / 2  # kernel and its spectrum
    memory += 12 * 8.0 * pixels  # the CG's vectors (force, gap, direction, masks, start)
    memory += 2 * 4.0 * pixels * (steps + maps)  # the float32 fields, and the dataset's copy
    iteration = 5.0 * padded * math.log2(max(padded, 2)) + 20.0 * pixels
    seconds = solves * REFERENCE_ITERATIONS * iteration / REFERENCE_FLOP_RATE
    seconds += REFERENCE_PLAN_SECONDS + pixels * 2e-6  # planning, the static kernel
    drivers = (
        f"{nx} x {ny} = {pixels:.3g} pixels (grid.elements x grid.element_size / the road's "
        f"spacing {spacing:.3g} m), {steps} steps (reference.loads or contact.approach_steps), "
        f"{maps} pressure maps (reference.map_loads)"
    )
    return Estimate("reference", memory, seconds, drivers)


def limits_with(cfg_limits: LimitsConfig | None, memory: float | None, time: float | None):
    """``[limits]`` with the command line's ``--memory-limit`` / ``--time-limit`` applied.

    Parameters
    ----------
    cfg_limits : LimitsConfig or None
        The config's ``[limits]``.
    memory : float or None
        ``--memory-limit`` [B].
    time : float or None
        ``--time-limit`` [s].
    """
    limits = cfg_limits or LimitsConfig()
    if memory is not None:
        limits = limits.replace(memory=memory)
    if time is not None:
        limits = limits.replace(time=time)
    return limits


def enforce(estimates: list[Estimate], limits: LimitsConfig, workers: int = 1) -> None:
    """Refuse the first estimate beyond the budget (memory x ``workers`` for a sweep).

    Parameters
    ----------
    estimates : list of Estimate
        What each stage needs.
    limits : LimitsConfig
        The budget.
    workers : int
        Processes running a stage at once (a sweep's workers).
    """
    budget = limits.memory_bytes
    for est in estimates:
        memory = est.memory + (WORKER_OVERHEAD if workers > 1 else 0.0)
        memory *= max(workers, 1)
        per = f" x {workers} workers" if workers > 1 else ""
        if memory > budget:
            raise ConfigError(
                f"the {est.stage} stage would need ~{format_size(memory)} of memory{per} "
                f"(driven by {est.drivers}), more than the budget of {format_size(budget)}",
                f"reduce those keys{' or --workers' if workers > 1 else ''}, or raise the budget: "
                f"[limits] memory = {memory * 1.2:.2g} (or --memory-limit {memory * 1.2:.2g})",
            )
        if est.seconds > limits.time:
            raise ConfigError(
                f"the {est.stage} stage would take ~{format_duration(est.seconds)} (driven by "
                f"{est.drivers}), more than the budget of {format_duration(limits.time)}",
                f"reduce those keys, or raise the budget: [limits] time = "
                f"{est.seconds * 1.5:.2g} (or --time-limit {est.seconds * 1.5:.2g})",
            )


def road_spacing(road) -> float:
    """The sample spacing [m] of a ``[road]``: a synthetic road's resolution (nothing generated),
    else the road file (or the bundled road) read once.

    Parameters
    ----------
    road : RoadConfig
        ``[road]``.
    """
    if road.synthetic is not None:
        return float(road.synthetic.resolution)
    from tyreroad.contact.road.windows import load_road

    da = load_road(road)
    x = da["x"].values
    return float(da.attrs.get("resolution_x", x[1] - x[0] if x.size > 1 else 1.0))


def stage_estimates(cfg, stages) -> list[Estimate]:
    """The estimates of the named stages of a whole config (each stage from its own sections).

    Parameters
    ----------
    cfg : Config
        The whole config.
    stages : iterable of str
        Of ``"greens"``, ``"springs"``, ``"contact"``, ``"rolling"``, ``"reference"``; others
        (stand-in stages of tests) have no estimate.
    """
    estimates = []
    g = cfg.greens
    if "greens" in stages:
        estimates.append(greens_estimate(cfg.tread, cfg.grid, g))
    if "springs" in stages:
        estimates.append(springs_estimate(cfg.grid, cfg.road, cfg.springs))
    if "contact" in stages:
        n = cfg.grid.nx * cfg.grid.ny
        estimates.append(contact_estimate(cfg.contact, n, g.samples, g.sampling_frequency))
    if "rolling" in stages and getattr(cfg, "rolling", None) is not None:
        from tyreroad.contact.config import check_rolling
        from tyreroad.tread_model.tread import Tread

        grid = cfg.grid
        a = grid.element_size
        layer = None if cfg.tread.base == "halfspace" else cfg.tread.thickness
        check_rolling(cfg.rolling, g.sampling_frequency, grid.ny * a, grid.nx * a, layer)
        shape = (g.samples, 2 * grid.ny - 1, 2 * grid.nx - 1)  # the run's greens: its own grid
        youngs = Tread.from_config(cfg.tread).static_modulus
        estimates.append(
            rolling_estimate(cfg.rolling, (grid.ny, grid.nx), shape, g.sampling_frequency,
                             grid.element_size, youngs, cfg.tread.poisson_ratio,
                             cfg.contact.formulation)
        )  # fmt: skip
    if "reference" in stages:
        spacing = road_spacing(cfg.road)
        estimates.append(reference_estimate(cfg.reference, cfg.contact, cfg.grid, spacing))
    return estimates


def dataset_estimate(stage: str, cfg, upstream) -> Estimate | None:
    """The estimate of a stage that reads datasets, from their grid and record (the config's
    ``[grid]`` and ``[greens]`` do not describe them); None when the datasets are not given.

    Parameters
    ----------
    stage : str
        ``"contact"`` or ``"rolling"``.
    cfg : Config
        The whole config (``[contact]``, ``[rolling]``; ``[grid]`` for a rolling strip without
        springs).
    upstream : mapping
        ``{"greens": Dataset, "springs": Dataset or None}``.
    """
    greens, springs = upstream.get("greens"), upstream.get("springs")
    if greens is None:
        return None
    fs = float(greens.attrs["sampling_frequency"])
    ng = int(greens.sizes.get("time", 0))  # 0: a static-only dataset
    if stage == "contact":
        if springs is None:
            return None
        elements = int(springs.sizes.get("x", 1)) * int(springs.sizes.get("y", 1))
        return contact_estimate(cfg.contact, elements, ng, fs)
    if stage != "rolling" or getattr(cfg, "rolling", None) is None:
        return None
    from tyreroad.contact.config import check_rolling

    a = float(greens.attrs["element_size"])
    if springs is not None:
        strip = (int(springs.sizes["y"]), int(springs.sizes["x"]))
        x = springs["x"].values
        strip_element = float(x[1] - x[0]) if x.size > 1 else a
    else:
        strip = (cfg.grid.ny, cfg.grid.nx)
        strip_element = cfg.grid.element_size
    if not math.isclose(a, strip_element, rel_tol=1e-6):
        from tyreroad.errors import DatasetError

        raise DatasetError(
            f"greens.nc has elements of {a:g} m, the road strip {strip_element:g} m",
            "use greens and springs made with the same [grid] element_size (the strip without "
            "--springs is [grid])",
        )
    layer = None if greens.attrs.get("base") == "halfspace" else greens.attrs.get("thickness")
    layer = float(layer) if layer is not None else None
    check_rolling(cfg.rolling, fs, strip[0] * a, strip[1] * a, layer)
    shape = (ng, int(greens.sizes["offset_y"]), int(greens.sizes["offset_x"]))
    youngs = greens.attrs.get("youngs_modulus_static")
    if youngs is None:
        from tyreroad.tread_model.tread import Tread

        youngs = Tread.from_config(cfg.tread).static_modulus
    nu = float(greens.attrs.get("poisson_ratio", cfg.tread.poisson_ratio))
    return rolling_estimate(
        cfg.rolling, strip, shape, fs, a, float(youngs), nu, cfg.contact.formulation
    )


def check_stage(stage: str, cfg, upstream=None, memory=None, time=None) -> Estimate | None:
    """Refuse one stage past the budget before it starts (the CLI's stage commands and the
    Python API call this): from its datasets when it reads them, else from the config.

    Parameters
    ----------
    stage : str
        The stage name.
    cfg : Config
        The whole config (its ``limits`` is the budget).
    upstream : mapping, optional
        The stage's input datasets by stage name.
    memory, time : float or None
        Overrides of ``[limits] memory`` [B] and ``time`` [s].

    Returns
    -------
    Estimate or None
        The estimate (None for a stage without one).
    """
    estimate = dataset_estimate(stage, cfg, upstream or {})
    estimates = [estimate] if estimate is not None else stage_estimates(cfg, (stage,))
    enforce(estimates, limits_with(getattr(cfg, "limits", None), memory, time))
    return estimates[0] if estimates else None


def check_config(cfg, stages=("greens", "springs", "contact"), memory=None, time=None, workers=1):
    """Estimate the ``stages`` of a whole config and refuse past the budget.

    Parameters
    ----------
    cfg : Config
        The whole config (its ``limits`` is the budget).
    stages : tuple of str
        Which of ``"greens"``, ``"springs"``, ``"contact"``, ``"rolling"``, ``"reference"`` will
        run.
    memory, time : float or None
        ``--memory-limit`` [B] and ``--time-limit`` [s], overriding ``[limits]``.
    workers : int
        Processes running a stage at once.

    Returns
    -------
    list of Estimate
        The estimates (all within the budget).
    """
    limits = limits_with(getattr(cfg, "limits", None), memory, time)
    estimates = stage_estimates(cfg, stages)
    enforce(estimates, limits, workers)
    return estimates


def check_workers(workers: int) -> None:
    """Refuse a worker count that is negative or far beyond this machine's cores.

    Parameters
    ----------
    workers : int
        ``--workers``.
    """
    cores = os.cpu_count() or 1
    if workers < 0:
        raise ConfigError(
            f"--workers {workers}: a number of worker processes cannot be negative",
            f"give --workers 0 (serial) .. {4 * cores} (this machine has {cores} cores)",
        )
    if workers > 4 * cores:
        raise ConfigError(
            f"--workers {workers} is more than 4 x the {cores} cores of this machine: each worker "
            f"is a process of ~{format_size(WORKER_OVERHEAD)}, and they would only compete",
            f"give --workers {cores} (or up to {4 * cores}), or use --scheduler for a cluster",
        )


def parse_bytes(text: str) -> float:
    """``"8e9"``, ``"8GB"``, ``"512MiB"`` -> bytes (argparse type of ``--memory-limit``).

    Parameters
    ----------
    text : str
        The command-line value.
    """
    import argparse

    units = {"": 1, "B": 1, "KB": 1e3, "MB": 1e6, "GB": 1e9, "TB": 1e12,
             "KIB": 2**10, "MIB": 2**20, "GIB": 2**30, "TIB": 2**40}  # fmt: skip
    s = text.strip().upper().replace(" ", "")
    number = s.rstrip("KMGTIB")
    try:
        value = float(number) * units[s[len(number) :]]
    except (KeyError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a size, e.g. 8e9 or 8GB") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: the memory limit must be positive")
    return value


def positive_seconds(text: str) -> float:
    """argparse type of ``--time-limit`` [s].

    Parameters
    ----------
    text : str
        The command-line value.
    """
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: the time limit must be positive")
    return value

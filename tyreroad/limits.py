"""Resource budget: estimates of the memory and time a run needs, refused past ``[limits]``.

Every key that scales the work (``grid.elements``, ``greens.samples``,
``greens.frequency_oversampling``, ``greens.wavenumber_max``, ``greens.wavenumber_resolution``,
``springs.law_samples``, ``contact.approach_steps``, ``contact.duration``, ``--workers``) enters
an estimate made before any stage starts (:func:`check_config`). A stage whose estimate exceeds the
budget is refused with the estimate, the keys that drive it, and how to raise the budget::

    [limits]
    memory = 8e9     # [B]  default: half of this machine's physical memory
    time = 14400.0   # [s]  default: 4 hours

or ``--memory-limit 8e9`` / ``--time-limit 3600`` on the command line (the command line wins).

The estimates count the dominant arrays (bytes) and operations of each stage; times use
``FLOP_RATE`` and the per-evaluation costs below (measured orders of magnitude on one core of a
2020s laptop). They are meant to catch requests that are off by orders of magnitude, not to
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


def _size(n: float) -> str:
    return f"{n / 1e9:.3g} GB" if n >= 1e8 else f"{n / 1e6:.3g} MB"


def _duration(s: float) -> str:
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
                f"the {est.stage} stage would need ~{_size(memory)} of memory{per} (driven by "
                f"{est.drivers}), more than the budget of {_size(budget)}",
                f"reduce those keys{' or --workers' if workers > 1 else ''}, or raise the budget: "
                f"[limits] memory = {memory * 1.2:.2g} (or --memory-limit {memory * 1.2:.2g})",
            )
        if est.seconds > limits.time:
            raise ConfigError(
                f"the {est.stage} stage would take ~{_duration(est.seconds)} (driven by "
                f"{est.drivers}), more than the budget of {_duration(limits.time)}",
                f"reduce those keys, or raise the budget: [limits] time = "
                f"{est.seconds * 1.5:.2g} (or --time-limit {est.seconds * 1.5:.2g})",
            )


def check_config(cfg, stages=("greens", "springs", "contact"), memory=None, time=None, workers=1):
    """Estimate the ``stages`` of a whole config and refuse past the budget.

    Parameters
    ----------
    cfg : Config
        The whole config (its ``limits`` is the budget).
    stages : tuple of str
        Which of ``"greens"``, ``"springs"``, ``"contact"`` will run.
    memory, time : float or None
        ``--memory-limit`` [B] and ``--time-limit`` [s], overriding ``[limits]``.
    workers : int
        Processes running a stage at once.
    """
    limits = limits_with(getattr(cfg, "limits", None), memory, time)
    estimates = []
    if "greens" in stages:
        estimates.append(greens_estimate(cfg.tread, cfg.grid, cfg.greens))
    if "springs" in stages:
        estimates.append(springs_estimate(cfg.grid, cfg.road, cfg.springs))
    if "contact" in stages:
        n = cfg.grid.nx * cfg.grid.ny
        g = cfg.greens
        estimates.append(contact_estimate(cfg.contact, n, g.samples, g.sampling_frequency))
    enforce(estimates, limits, workers)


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
            f"is a process of ~{_size(WORKER_OVERHEAD)}, and they would only compete",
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

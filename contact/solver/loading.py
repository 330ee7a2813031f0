"""Loading of the tread block: the approach delta per solved step (paper sec. 3).

The approach ``delta`` [m] moves the tread's undeformed surface towards the road; ``delta = 0``
when the highest matching point first touches. Two kinds of loading:

- a quasi-static ramp: ``approach_steps`` equal steps from 0 to ``max_approach`` and, if
  ``unload``, back to 0. With the static method each approach is one solve; with time stepping each
  approach is held for ``steps_per_approach`` time steps (default Ng + 1, the paper's "more time
  steps than the Green's functions have samples") and the last step of each approach is recorded.
- a prescribed history delta(t) at the Green's functions' sampling rate, recorded every time step:
  ``ramp`` (pressed at ``speed`` up to ``max_approach``, then held), ``harmonic`` (``preload`` +
  ``amplitude`` sin(2 pi f t)), ``impulse`` (``preload`` + a Hann pulse of height ``amplitude`` and
  length 1/``frequency``) or ``file`` (two columns: time [s], approach [m], linearly interpolated).
  Histories about a preload start from the static equilibrium at the preload.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tyreroad.contact.config import ContactConfig
from tyreroad.errors import ConfigError, InputError


@dataclass(frozen=True)
class Loading:
    """The approach of every solved step and which steps are written out.

    approach : ndarray (n,)  Approach of each solved step [m].
    record : ndarray (n,) of bool  Steps that appear in contact.nc.
    time : ndarray (n,) or None  Time of each step [s] (time stepping), step N at N dt.
    initial_approach : float  Approach at which the system rests before step 0 [m].
    """

    approach: np.ndarray
    record: np.ndarray
    time: np.ndarray | None
    initial_approach: float = 0.0
    description: str = ""


def ramp_approaches(max_approach: float, approach_steps: int, unload: bool = False) -> np.ndarray:
    """Approaches [m] of a quasi-static ramp: 0, max/n, ..., max and, with ``unload``, back to 0.

    Parameters
    ----------
    max_approach : float
        Largest approach [m].
    approach_steps : int
        Steps from 0 to it.
    unload : bool
        Also back to 0.
    """
    up = np.linspace(0.0, max_approach, approach_steps + 1)
    return np.concatenate([up, up[-2::-1]]) if unload else up


def hold_each(approaches: np.ndarray, steps_per_approach: int, dt: float) -> Loading:
    """Time-stepping version of a ramp: each approach held for ``steps_per_approach`` steps.

    Parameters
    ----------
    approaches : ndarray
        Approaches [m].
    steps_per_approach : int
        Time steps each is held.
    dt : float
        Time step [s].
    """
    approach = np.repeat(np.asarray(approaches, float), steps_per_approach)
    record = np.zeros(approach.size, dtype=bool)
    record[steps_per_approach - 1 :: steps_per_approach] = True
    time = dt * np.arange(1, approach.size + 1)
    return Loading(approach, record, time, 0.0, f"ramp, {steps_per_approach} steps per approach")


def pressed_at_speed(speed: float, max_approach: float, steps: int, dt: float) -> np.ndarray:
    """delta(t) = min(speed t, max_approach) at t = dt, 2 dt, ... [m].

    Parameters
    ----------
    speed : float
        Approach speed [m s-1].
    max_approach : float
        Held from there on [m].
    steps : int
        Time steps.
    dt : float
        Time step [s].
    """
    t = dt * np.arange(1, steps + 1)
    return np.minimum(speed * t, max_approach)


def harmonic(
    preload: float, amplitude: float, frequency: float, steps: int, dt: float
) -> np.ndarray:
    """delta(t) = preload + amplitude sin(2 pi frequency t) at t = dt, 2 dt, ... [m].

    Parameters
    ----------
    preload : float
        Mean approach [m].
    amplitude : float
        Amplitude [m].
    frequency : float
        Frequency [Hz].
    steps : int
        Time steps.
    dt : float
        Time step [s].
    """
    t = dt * np.arange(1, steps + 1)
    return preload + amplitude * np.sin(2.0 * np.pi * frequency * t)


def impulse(preload: float, amplitude: float, width: float, steps: int, dt: float) -> np.ndarray:
    """delta(t) = preload + a Hann pulse of peak ``amplitude`` [m] and length ``width`` [s],
    starting at t = 0; a pulse shorter than two steps is one sample of height ``amplitude``.

    Parameters
    ----------
    preload : float
        Approach before and after [m].
    amplitude : float
        Peak of the pulse [m].
    width : float
        Pulse length [s].
    steps : int
        Time steps.
    dt : float
        Time step [s].
    """
    t = dt * np.arange(1, steps + 1)
    if width < 2 * dt:
        pulse = np.where(np.arange(steps) == 0, 1.0, 0.0)
    else:
        pulse = np.where(t < width, 0.5 * (1.0 - np.cos(2.0 * np.pi * t / width)), 0.0)
    return preload + amplitude * pulse


def read_history_file(path: Path, dt: float) -> np.ndarray:
    """Read a two-column text file (time [s], approach [m]) and sample it at t = dt, 2 dt, ...
    up to its last time, by linear interpolation.

    Parameters
    ----------
    path : Path
        Two-column text file: time [s], approach [m].
    dt : float
        Time step [s].
    """
    if not path.exists():
        raise InputError(f"contact.history_file {path}: no such file", "check the path")
    try:
        data = np.loadtxt(path, comments="#", delimiter=None, ndmin=2)
    except ValueError as exc:
        raise InputError(
            f"contact.history_file {path}: not a two-column numeric text file ({exc})",
            "write one 'time approach' pair per line, in s and m",
        ) from None
    if data.shape[1] != 2 or data.shape[0] < 2:
        raise InputError(
            f"contact.history_file {path}: found {data.shape[0]} rows of {data.shape[1]} columns",
            "give at least two rows of two columns: time [s], approach [m]",
        )
    t, delta = data[:, 0], data[:, 1]
    if not np.all(np.isfinite(data)):
        raise InputError(f"contact.history_file {path}: holds NaN or inf", "remove those rows")
    if np.any(np.diff(t) <= 0):
        raise InputError(
            f"contact.history_file {path}: times are not strictly increasing",
            "sort the rows by time and remove duplicates",
        )
    if np.any(np.abs(delta) >= 0.01):
        raise InputError(
            f"contact.history_file {path}: approaches up to {np.abs(delta).max():g} m",
            "give the approach in metres (e.g. 1e-4 for 0.1 mm)",
        )
    steps = int(np.floor(t[-1] / dt + 1e-9))
    if steps < 1:
        raise InputError(
            f"contact.history_file {path}: lasts {t[-1]:g} s, less than one time step {dt:g} s",
            "give a longer history",
        )
    return np.interp(dt * np.arange(1, steps + 1), t, delta)


def loading_from_config(cfg: ContactConfig, dt: float, ng: int) -> Loading:
    """The steps to solve for ``cfg`` with time step ``dt`` [s] and Ng-sample Green's functions.

    Parameters
    ----------
    cfg : ContactConfig
        The contact config.
    dt : float
        Time step [s].
    ng : int
        Green's function samples Ng.
    """
    if cfg.loading == "ramp":
        approaches = ramp_approaches(cfg.max_approach, cfg.approach_steps, cfg.unload)
        if cfg.method == "static":
            return Loading(approaches, np.ones(approaches.size, bool), None, 0.0, "ramp")
        return hold_each(approaches, cfg.steps_per_approach or ng + 1, dt)
    steps = int(round(cfg.duration / dt))
    if steps < 1:
        raise ConfigError(
            f"contact.duration = {cfg.duration} s is shorter than one time step ({dt:g} s)",
            "give a longer duration",
        )
    initial = 0.0
    if cfg.history == "ramp":
        approach = pressed_at_speed(cfg.speed, cfg.max_approach, steps, dt)
    elif cfg.history == "harmonic":
        approach = harmonic(cfg.preload, cfg.amplitude, cfg.frequency, steps, dt)
        initial = cfg.preload
    elif cfg.history == "impulse":
        approach = impulse(cfg.preload, cfg.amplitude, 1.0 / cfg.frequency, steps, dt)
        initial = cfg.preload
    else:
        if cfg.history_file is None:
            raise ConfigError(
                "contact.history = 'file' but contact.history_file is not set",
                "set history_file to a two-column text file (time [s], approach [m])",
            )
        path = Path(cfg.history_file)  # absolute once the config is read (load_config)
        approach = read_history_file(path, dt)
        initial = float(approach[0])
    time = dt * np.arange(1, approach.size + 1)
    return Loading(approach, np.ones(approach.size, bool), time, initial, f"history {cfg.history}")

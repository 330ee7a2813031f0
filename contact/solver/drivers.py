"""Solver drivers: quasi-static curves through the static compliance, and time stepping
(the paper's protocol, sec. 2.5 and 3), both on the same per-step solves.

Time stepping has two paths: the compiled engine (:mod:`tyreroad.contact.solver.engine`, the
whole run in native code; the default where it applies) and the readable reference
(:class:`TimeStepper`: one Python call per step of :func:`_solve_one`), which the tests hold the
engine to. Module layout: public API (settings, traces, drivers), with one compiled kernel (the
predictor's order choice) in its own section.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np

from tyreroad.contact.interface.laws import SpringLaw
from tyreroad.contact.solver.engine import Engine, engine_supports
from tyreroad.contact.solver.history import make_history
from tyreroad.contact.solver.loading import Loading
from tyreroad.contact.solver.newton import (
    StepSolution,
    solve_rigid_step,
    solve_springs_step,
    tangent_stiffness,
)
from tyreroad.contact.solver.operator import Compliance
from tyreroad.errors import SolverError


# --- drivers ------------------------------------------------------------------------------------
@dataclass
class Trace:
    """Recorded steps of a run (lists while running; ``arrays()`` for output)."""

    approach: list = field(default_factory=list)
    total_force: list = field(default_factory=list)
    contact_stiffness: list = field(default_factory=list)
    active_elements: list = field(default_factory=list)
    element_force: list = field(default_factory=list)
    compression: list = field(default_factory=list)
    iterations: list = field(default_factory=list)
    residual: list = field(default_factory=list)
    saturated_elements: list = field(default_factory=list)
    time: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded lists as arrays, by field name."""
        return {f.name: np.asarray(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def __len__(self) -> int:
        return len(self.approach)


@dataclass(frozen=True)
class SolverSettings:
    """formulation : 'springs' | 'rigid'; tolerance : relative Newton tolerance;
    max_iterations : per step; stiffness : compute the tangent stiffness of recorded steps;
    store_fields : keep per-element force and compression; saturation : 'record' | 'error';
    chord : reuse factorised Jacobians across iterations and time steps (time stepping only);
    compiled : time stepping runs in the compiled engine (:class:`~.engine.Engine`: the whole
    step in native code) when it supports the case (rigid, or springs with
    :class:`~tyreroad.contact.interface.laws.SpringLaws`, spectral history); False: the
    readable reference path (:class:`TimeStepper`), step by step in Python;
    predictor : warm start of time steps, 'quadratic' (the fixed extrapolation
    through the last three compressions, as in earlier versions) or 'adaptive'
    (:class:`Predictor`, order up to 5: ~40 % fewer chord iterations under smooth loading).
    Both converge to the same tolerance, so their results differ at that level only (forces
    ~1e-11 relative, the tangent stiffness of steps with barely touching elements up to ~2e-9,
    their stiffness k ~ zeta being known to the absolute compression tolerance)."""

    formulation: str = "springs"
    tolerance: float = 1e-10
    max_iterations: int = 50
    stiffness: bool = True
    store_fields: bool = True
    saturation: str = "record"
    chord: bool = True
    compiled: bool = True
    predictor: str = "quadratic"


def _extrapolate(z: list[np.ndarray]) -> np.ndarray | None:
    """Polynomial extrapolation one step ahead through the given equally spaced values."""
    if not z:
        return None
    if len(z) == 1:
        return z[0]
    if len(z) == 2:
        return 2.0 * z[1] - z[0]
    return 3.0 * (z[2] - z[1]) + z[0]


class Predictor:
    """Warm start of time steps: the extrapolation one step ahead through the last p + 1
    compressions, ``z[n] ~ sum_{i=1}^{p+1} (-1)^(i+1) C(p+1, i) z[n-i]`` (the polynomial of
    degree p through them), with the order p <= ``max_order`` that would have predicted the step
    just solved best. Under smooth loading each order gains ~omega dt in accuracy and the chord
    iterations start closer (20 x 20 bench, 500 Hz at 51.2 kHz: 7 -> 4 iterations per step on
    average); rough or impulsive loading falls back to low orders by itself."""

    def __init__(self, size: int, max_order: int = 5, adaptive: bool = True):
        if max_order < 0:
            raise ValueError(f"max_order = {max_order} must be >= 0")
        n = max_order + 1
        self.recent = np.zeros((n, size))  # the last n compressions, newest last
        self.count = 0
        self.order = min(2, max_order)
        self.adaptive = adaptive
        # weights[p] @ recent is the order-p prediction (weight of z[n-i] in column n - i)
        self.weights = np.zeros((n, n))
        for p in range(n):
            for i in range(1, p + 2):
                self.weights[p, n - i] = (-1) ** (i + 1) * math.comb(p + 1, i)

    def predict(self) -> np.ndarray | None:
        """The start [m] (M,) of the coming step, or None before the first step."""
        if self.count == 0:
            return None
        if not self.adaptive:  # the plain quadratic extrapolation, as for the static method
            return _extrapolate(list(self.recent[-min(self.count, 3) :]))
        return self.weights[min(self.order, self.count - 1)] @ self.recent

    def push(self, compression: np.ndarray) -> None:
        """Record a solved step's compression [m] and choose the order for the next.

        Parameters
        ----------
        compression : ndarray (M,)
            The solved step's compressions [m].
        """
        if self.adaptive and self.count >= 2:  # orders 0 .. count - 1 could have predicted it
            usable = min(self.count, self.recent.shape[0])
            self.order = _best_order(self.weights[:usable], self.recent, compression)
        self.recent[:-1] = self.recent[1:]
        self.recent[-1] = compression
        self.count += 1


# --- compiled kernel: the Predictor's order choice (plain form in its docstring) ----------------
@numba.njit(cache=True)
def _best_order(weights, recent, solved):  # pragma: no cover - compiled
    """argmin over p of max_e |(weights[p] @ recent)_e - solved_e| (:meth:`Predictor.push`;
    compiled: the plain numpy expression costs ~10x more than the prediction it steers)."""
    best, order = np.inf, 0
    for p in range(weights.shape[0]):
        error = 0.0
        for e in range(solved.size):
            z = 0.0
            for j in range(recent.shape[0]):
                z += weights[p, j] * recent[j, e]
            error = max(error, abs(z - solved[e]))
        if error < best:
            best, order = error, p
    return order


def _solve_one(
    compliance: Compliance,
    b: np.ndarray,
    law: SpringLaw | None,
    index: np.ndarray,
    past: list[StepSolution],
    settings: SolverSettings,
    chord: bool = False,
    start: np.ndarray | None = None,
) -> StepSolution:
    """One solve, warm-started from the previous steps ``past`` (oldest first): rigid from the
    last closed set, springs from ``start`` if given (time stepping: :class:`Predictor`), else
    the polynomial extrapolation of the last (up to) three compressions, which follows smooth
    loading to third order."""
    if settings.formulation == "rigid":
        return solve_rigid_step(
            compliance,
            b,
            past[-1].active if past else None,
            settings.max_iterations,
        )
    if start is None:
        start = _extrapolate([p.compression for p in past[-3:]])
    return solve_springs_step(
        compliance,
        b,
        law,
        index,
        start,
        settings.tolerance,
        settings.max_iterations,
        chord and settings.chord,
    )


def _saturated(law: SpringLaw | None, zeta: np.ndarray, index: np.ndarray) -> int:
    limit = getattr(law, "saturation", None)
    if limit is None:
        return 0
    return int(np.count_nonzero(zeta >= np.asarray(limit).ravel()[index]))


def _fail(
    trace: Trace,
    step: int,
    delta: float,
    state: StepSolution,
    settings: SolverSettings,
    time: float | None = None,
) -> SolverError:
    when = f"step {step} (approach {delta:.6g} m" + (f", t = {time:.6g} s)" if time else ")")
    return SolverError(
        f"Newton-Raphson did not converge at {when} within {settings.max_iterations} "
        f"iterations: residual {state.residual:.3g} m with {int(state.active.sum())} active "
        "elements",
        "use smaller steps (more contact.approach_steps, or a slower history), raise "
        "contact.max_iterations, or loosen contact.tolerance; check the spring laws near "
        "saturation",
        partial=trace,
    )


def _record(
    trace: Trace,
    delta: float,
    state: StepSolution,
    stiffness: float,
    sat: int,
    iterations: int,
    residual: float,
    settings: SolverSettings,
    time: float | None,
) -> None:
    trace.approach.append(delta)
    trace.total_force.append(float(state.force.sum()))
    trace.contact_stiffness.append(stiffness)
    trace.active_elements.append(int(state.active.sum()))
    if settings.store_fields:
        trace.element_force.append(state.force.copy())
        trace.compression.append(state.compression.copy())
    trace.iterations.append(iterations)
    trace.residual.append(residual)
    trace.saturated_elements.append(sat)
    if time is not None:
        trace.time.append(time)


def _check_saturation(trace: Trace, sat: int, step: int, delta: float, settings: SolverSettings):
    if sat and settings.saturation == "error":
        raise SolverError(
            f"{sat} spring(s) reached saturation (compression >= z_max - z_min) at step {step} "
            f"(approach {delta:.6g} m): the springs cannot carry this load",
            "reduce contact.max_approach, or set contact.saturation = 'record' to go on",
            partial=trace,
        )


def run_static(
    compliance: Compliance,
    z1: np.ndarray,
    approaches: np.ndarray,
    law: SpringLaw | None = None,
    settings: SolverSettings = SolverSettings(),
    progress: Callable[[int, int, str], None] | None = None,
    times: np.ndarray | None = None,
    stop_force: float | None = None,
) -> Trace:
    """Quasi-static curve with the static compliance: one solve per approach [m] (method
    'static'). ``z1`` (M,) road heights at the matching points [m].

    Parameters
    ----------
    compliance : Compliance
        Static compliance g_static [m N-1].
    z1 : ndarray (M,)
        Road heights at the matching points [m].
    approaches : ndarray
        Approach of each solve [m].
    law : SpringLaw or None
        Interfacial laws (None: rigid).
    settings : SolverSettings
    progress : callable or None
        progress(done, total, label).
    times : ndarray or None
        Time of each step [s], recorded if given.
    stop_force : float or None
        Stop after the first step whose total force reaches this [N] (the steps before are
        solved exactly as without it; None: every approach).
    """
    index = np.arange(z1.size)
    top = float(np.max(z1))
    trace = Trace()
    past: list[StepSolution] = []
    for i, delta in enumerate(approaches):
        b = z1 - (top - delta)
        state = _solve_one(compliance, b, law, index, past, settings)
        past = [*past[-2:], state]
        if not state.converged:
            raise _fail(trace, i, float(delta), state, settings)
        stiff = (
            tangent_stiffness(compliance, state, settings.formulation)
            if settings.stiffness
            else np.nan
        )
        sat = _saturated(law, state.compression, index)
        _check_saturation(trace, sat, i, float(delta), settings)
        _record(
            trace,
            float(delta),
            state,
            stiff,
            sat,
            state.iterations,
            state.residual,
            settings,
            None if times is None else float(times[i]),
        )
        if progress is not None:
            progress(i + 1, len(approaches), "contact (static)")
        if stop_force is not None and trace.total_force[-1] >= stop_force:
            break
    return trace


class TimeStepper:
    """State of a time-stepping run (method 'time', eqs. 29-33): the history kernel, the
    instantaneous compliance G1 = dt g[0] and the last two solutions (warm start).

    g : (Ng, 2 ny - 1, 2 nx - 1) Green's functions [m N-1 s-1]; dt : time step [s];
    z1 : (M,) road heights [m]; history : 'spectral' (fast) or 'dense' (reference) kernel.
    ``initial_approach`` [m]: the system starts at rest in the steady state of the discrete
    system under that approach (compliance dt * sum_j g[j]), as if held there forever.
    """

    def __init__(
        self,
        g: np.ndarray,
        dt: float,
        z1: np.ndarray,
        shape: tuple[int, int],
        law: SpringLaw | None = None,
        settings: SolverSettings = SolverSettings(),
        history: str = "spectral",
        history_options: dict | None = None,
        initial_approach: float = 0.0,
    ):
        if settings.predictor not in ("adaptive", "quadratic"):
            raise ValueError(f"predictor {settings.predictor!r}: use 'adaptive' or 'quadratic'")
        g = np.asarray(g, float)
        self.z1 = np.asarray(z1, float)
        self.top = float(np.max(self.z1))
        self.index = np.arange(self.z1.size)
        self.law, self.settings = law, settings
        self.instantaneous = Compliance(dt * g[0], shape)
        self.kernel = make_history(history, g, dt, shape, **(history_options or {}))
        self.past: list[StepSolution] = []  # the last three solutions, oldest first
        self.steps = 0
        if initial_approach > 0:
            rest = Compliance(dt * g.sum(axis=0), shape)
            b = self.z1 - (self.top - initial_approach)
            self.past = [_solve_one(rest, b, law, self.index, [], settings)]
            self.kernel.fill(self.past[0].force.reshape(shape))
        self.predictor = Predictor(
            self.z1.size,
            5 if settings.predictor == "adaptive" else 2,
            settings.predictor == "adaptive",
        )
        for p in self.past:
            self.predictor.push(p.compression)

    def step(self, delta: float) -> StepSolution:
        """Advance one time step to approach ``delta`` [m]; the returned solution has
        ``converged`` False (and the history is not advanced) if Newton failed.

        Parameters
        ----------
        delta : float
            Approach of the step [m].
        """
        b = self.z1 - (self.top - delta) - self.kernel.history().ravel()
        start = self.predictor.predict()
        state = _solve_one(
            self.instantaneous,
            b,
            self.law,
            self.index,
            self.past,
            self.settings,
            chord=True,
            start=start,
        )
        if state.converged:
            self.kernel.push(state.force)
            self.past = [*self.past[-2:], state]
            self.predictor.push(state.compression)
            self.steps += 1
        return state


def run_time(
    g: np.ndarray,
    dt: float,
    z1: np.ndarray,
    shape: tuple[int, int],
    loading: Loading,
    law: SpringLaw | None = None,
    settings: SolverSettings = SolverSettings(),
    static: Compliance | None = None,
    history: str = "spectral",
    history_options: dict | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> Trace:
    """Time stepping through ``loading`` (approach per step, which steps to record), see
    :class:`TimeStepper`. ``static``: compliance for the tangent stiffness of recorded steps
    (default dt * sum_j g[j]).

    Parameters
    ----------
    g : ndarray (Ng, 2 ny - 1, 2 nx - 1)
        Green's functions [m N-1 s-1].
    dt : float
        Time step [s].
    z1 : ndarray (M,)
        Road heights at the matching points [m].
    shape : (ny, nx)
        Element grid.
    loading : Loading
        Approach per step and the steps to record.
    law : SpringLaw or None
        Interfacial laws (None: rigid). The compiled engine takes SpringLaws; an analytic law runs
        the reference path.
    settings : SolverSettings
        ``compiled`` selects the engine.
    static : Compliance or None
        Compliance for the tangent stiffness of recorded steps.
    history : {'spectral', 'dense'}
        History kernel of the reference path (the engine is spectral).
    history_options : dict or None
        E.g. ``{'block': B}``.
    progress : callable or None
        progress(done, total, label).
    """
    g = np.asarray(g, float)
    if settings.compiled and history == "spectral" and engine_supports(law, settings.formulation):
        return _run_compiled(
            g, dt, z1, shape, loading, law, settings, static, history_options, progress
        )
    stepper = TimeStepper(
        g, dt, z1, shape, law, settings, history, history_options, loading.initial_approach
    )
    if static is None and settings.stiffness:
        static = Compliance(dt * g.sum(axis=0), shape)
    trace = Trace()
    total = loading.approach.size
    iterations = 0
    worst = 0.0
    for n in range(total):
        delta = float(loading.approach[n])
        state = stepper.step(delta)
        t = None if loading.time is None else float(loading.time[n])
        if not state.converged:
            raise _fail(trace, n, delta, state, settings, t)
        iterations += state.iterations
        worst = max(worst, state.residual)
        if loading.record[n]:
            sat = _saturated(law, state.compression, stepper.index)
            _check_saturation(trace, sat, n, delta, settings)
            stiff = (
                tangent_stiffness(static, state, settings.formulation)
                if settings.stiffness
                else np.nan
            )
            _record(trace, delta, state, stiff, sat, iterations, worst, settings, t)
            iterations, worst = 0, 0.0
        if progress is not None and (n % 256 == 0 or n == total - 1):
            progress(n + 1, total, "contact (time stepping)")
    return trace


def _run_compiled(
    g: np.ndarray,
    dt: float,
    z1: np.ndarray,
    shape: tuple[int, int],
    loading: Loading,
    law: SpringLaw | None,
    settings: SolverSettings,
    static: Compliance | None,
    history_options: dict | None,
    progress: Callable[[int, int, str], None] | None,
    chunk: int = 4096,
) -> Trace:
    """:func:`run_time` through the compiled :class:`~.engine.Engine`: the steps run in native
    code in chunks of ``chunk`` (progress between chunks); a step the engine cannot solve
    (its line search or active set fails, or its contact set outgrows the dense inverse) is
    solved by the reference :func:`_solve_one` and handed back. The recorded steps are then
    assembled as by the reference (tangent stiffness and saturation from their states)."""
    z1 = np.asarray(z1, float).ravel()
    m = z1.size
    index = np.arange(m)
    rigid = settings.formulation == "rigid"
    initial = None
    if loading.initial_approach > 0:
        rest = Compliance(dt * g.sum(axis=0), shape)
        b = z1 - (float(np.max(z1)) - loading.initial_approach)
        state = _solve_one(rest, b, law, index, [], settings)
        initial = (state.force, state.compression)
    engine = Engine(
        g,
        dt,
        z1,
        shape,
        None if rigid else law,
        settings.formulation,
        settings.tolerance,
        settings.max_iterations,
        settings.predictor,
        initial,
        **(history_options or {}),
    )
    total = loading.approach.size
    record = np.asarray(loading.record, bool)
    n_rec = int(np.count_nonzero(record))
    fields = [np.zeros((n_rec, m)) for _ in range(3)]  # force, compression, stiffness
    summary = np.zeros((total, 4))  # total force, active, iterations, residual
    instantaneous = None
    n = 0
    while n < total:
        stop = min(total, n + chunk)
        done = engine.run(loading.approach, record, *fields, summary, start=n, stop=stop)
        if done < stop:  # the reference solves this step, the engine goes on from it
            if engine.grow():
                n = done
                continue
            if instantaneous is None:
                instantaneous = Compliance(dt * g[0], shape)
            b = engine.b.copy()
            if rigid:
                state = solve_rigid_step(instantaneous, b, engine.closed, settings.max_iterations)
            else:
                state = solve_springs_step(
                    instantaneous,
                    b,
                    law,
                    index,
                    engine.compression,
                    settings.tolerance,
                    settings.max_iterations,
                )
            if not state.converged:
                trace = _compiled_trace(
                    engine, loading, summary, fields, done, law, static, settings
                )
                raise _fail(
                    trace,
                    done,
                    float(loading.approach[done]),
                    state,
                    settings,
                    None if loading.time is None else float(loading.time[done]),
                )
            engine.accept(state.force, state.compression, state.stiffness)
            summary[done] = (
                state.force.sum(),
                state.active.sum(),
                state.iterations,
                state.residual,
            )
            if record[done]:
                row = int(np.count_nonzero(record[:done]))
                for out, value in zip(
                    fields, (state.force, state.compression, state.stiffness), strict=True
                ):
                    out[row] = value
            stop = done + 1
        n = stop
        if progress is not None:
            progress(n, total, "contact (time stepping)")
    if static is None and settings.stiffness:
        static = Compliance(dt * g.sum(axis=0), shape)
    return _compiled_trace(engine, loading, summary, fields, total, law, static, settings)


def _compiled_trace(
    engine: Engine,
    loading: Loading,
    summary: np.ndarray,
    fields: list[np.ndarray],
    steps: int,
    law: SpringLaw | None,
    static: Compliance | None,
    settings: SolverSettings,
) -> Trace:
    """The recorded steps among the first ``steps`` as the reference records them."""
    trace = Trace()
    rigid = settings.formulation == "rigid"
    iterations, worst, row = 0, 0.0, 0
    index = np.arange(engine.size)
    for n in range(steps):
        iterations += int(summary[n, 2])
        worst = max(worst, float(summary[n, 3]))
        if not loading.record[n]:
            continue
        force, compression, stiffness = (f[row] for f in fields)
        row += 1
        delta = float(loading.approach[n])
        active = force > 0 if rigid else compression > 0
        state = StepSolution(force, compression, stiffness, iterations, worst, active)
        sat = _saturated(law, compression, index)
        _check_saturation(trace, sat, n, delta, settings)
        stiff = (
            tangent_stiffness(static, state, settings.formulation)
            if settings.stiffness and static is not None
            else np.nan
        )
        t = None if loading.time is None else float(loading.time[n])
        _record(trace, delta, state, stiff, sat, iterations, worst, settings, t)
        iterations, worst = 0, 0.0
    return trace

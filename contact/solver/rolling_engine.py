"""The compiled rolling loop: the time loop of :func:`tyreroad.contact.solver.rolling.roll` in
native code, every step of a run inside one numba call.

It runs the same mathematics as the readable reference (the per-step loop of
:func:`~tyreroad.contact.solver.rolling.roll` with
:func:`~tyreroad.contact.solver.newton.solve_springs_step` / ``solve_rigid_step`` and the
:class:`~tyreroad.contact.solver.rolling.WindowedHistory` of
:class:`~tyreroad.contact.solver.history.SpectralHistory` segments; road-frame formulation and
idealisation as stated there), built from the compiled kernels of
:mod:`tyreroad.contact.solver.engine` (imported, not copied): the history ``_history_w`` /
``_history_push``, the springs and rigid steps ``_springs_step`` / ``_rigid_step`` with their
kept inverse of the contacting set (bordering, downdating) and the operator ``_apply``. Per
step, in compiled code:

Wheel gap
    ``b_e = z1_e - z2_ref + delta - (x_e - X_N)^2 / (2 R) - (y_e - Y)^2 / (2 R_y) - w_old_e`` on
    the candidate window, from the wheel position of the step (the parabola of the reference;
    ``R_y = inf``: no term). A tread-pattern relief is not in the reference yet, so not here.

Layout
    The window is stored column by column (element ``e = ix * ny + iy``, x slowest): a move of
    the window by s columns is then a shift of every per-element array by ``s ny`` entries, and
    the spring laws of the window are a contiguous slice (a view) of the strip's laws stored in
    the same order. The window's compliance ``G1 = dt g[0]`` is translation invariant, so the
    operator of an :class:`~tyreroad.contact.solver.engine.Engine` built once on the transposed
    window grid (``window x ny``; its builder makes the operator, kept-inverse and state
    tuples) serves every position.

Moving the window
    The kept inverse ``A^-1`` of the contacting set is *relabelled*, not rebuilt: elements of the
    columns that leave are removed (Schur downdate; the edge check keeps them unloaded, so
    normally there are none), the others keep their inverse (``A`` depends only on offsets
    between kept elements), and the correction matrix ``C = G1[:, kept] A^-1`` keeps its rows
    for the receivers that stay; only the ``s ny`` entering receivers get their rows
    ``G1[i, kept] A^-1`` computed (O(s ny n^2)). This is the generalisation
    :func:`_shift_window` of the engine's kept-set kernels.

History (eqs. 14, 29)
    One spectral history on a grid *periodic in x* and padded to ``ny + cy - 1`` rows (cy - 1
    the kernel's row reach): road column c lives in grid column ``c mod P``. Only the lags that
    can reach the window are kept: a force j steps old lies in the window of its step, and once
    the window has moved ``window + L`` columns on (L the kernel's column reach) it can no
    longer touch any receiver, so the lags ``j >= J`` (:func:`lag_cut`: the least such J over
    the run, at most Ng) contribute exactly zero and are cut. The forces of lags 1..J-1 lie at
    most D columns behind the window's first column, receivers and sources within ``window +
    D`` columns of each other, so a period ``P >= window + L + D`` keeps every offset apart
    and the circular convolution is the reference's linear one exactly (the reference sends
    the forces to segments of ``S + window + L`` columns instead; both keep every past force
    as long as it acts on the window). At block scale and 20 m/s this is J = 100 of Ng = 256
    and an 80 x 40 grid instead of 144 x 40 (the history 65 us a step instead of 227, CPU).
    The grid never moves: forces leave the window but stay on the grid until the periodic
    column is reused. The history is the engine's uniformly partitioned convolution
    (:func:`~tyreroad.contact.solver.engine.build_history`, partition length
    :func:`~tyreroad.contact.solver.history.default_partition` of J; built by
    :func:`~tyreroad.contact.solver.rolling_window.periodic_history`), so the engine's history
    kernels run on it unchanged; it sums lags 1..J-1 only. The rest state (the forces at
    X(0), taken as having acted at every step <= 0, on fixed columns) is a separate exact
    term, ``sum_s T[n](r - s) F0_s`` with the suffix sums ``T[n] = dt sum_{j >= n} g[j]``
    (:func:`rest_kernel`, :func:`_rest_history`), for the first Ng steps.

Loading
    A prescribed approach: the engine's springs or rigid step. A constant load, or with a
    wheel mass the Newmark average-acceleration residual of the reference, on springs: one
    Newton on the compressions and the approach together (:func:`_coupled_springs`; a bordered
    system, a fresh Cholesky factorisation of the contact matrix per iteration, ~4.5
    iterations a step at block scale), started from the linear extrapolation of the last two
    steps' compressions and approaches; its loaded elements move along their force (the
    law's inverse, :func:`_law_inverse`), which the tread's compliance makes nearly linear.
    Contact sets beyond ``_COUPLED_LIMIT`` elements, polynomial-law edge cases the line search
    cannot take, and the rigid formulation use the nested solve: the reference's scalar Newton
    on delta (tangent ``dF/d delta = 1^T A^-1 1`` from the kept inverse, refined on the exact
    stiffnesses by two rounds of iterative refinement; bisection safeguard) around the
    engine's step, inexact where that is safe (far from the root the springs are solved to
    the square of the relative load residual, at most 1e-6; the next solve starts from the
    first-order change ``dzeta = (1 - G1 dF/d delta) d delta``; the approach accepted is always
    solved to the step's tolerance). Both stop on the reference's two tests (springs residual,
    load residual), so the result is the reference's to its tolerances.

Speed (``tyreroad bench --only rolling``)
    Block case (20 x 20 window, ~34 elements in contact, Ng = 256 at 20 m/s), per step: the
    history 65 us CPU, ~4.5 coupled iterations of ~20 us. Before (the nested solve: ~3.5
    solves of ~2.3 springs iterations and a kept-inverse rebuild for each tangent, on the full
    144 x 40 history) against after, alternated in one process, medians of 5: 1,242 -> 5,659
    steps/s CPU (620 -> 2,813 wall) at load 8.5; 788 -> 3,040 CPU (307 -> 1,170 wall) in an
    earlier run at load 8. Floor (``bench_rolling.rolling_floor``) 11,500 steps/s: the history
    on the 80 x 40 grid 13,900, the solve ~70,000. Windows beyond :data:`WINDOW_LIMIT`
    elements run on the footprint loops (see :func:`compiled_rolling_supports`).

Outputs per step are those of the reference (position, approach, total force, resistance
``sum F (x_e - X) / R``, input power ``sum F dw / dt``, active elements, spring work) and the
force maps every ``frame_every`` steps; :func:`roll_compiled` returns the fields of the
reference's :class:`~tyreroad.contact.solver.rolling.RollingResult` (this module does not import
:mod:`~tyreroad.contact.solver.rolling`: the rooms import in one direction). A step the engine
cannot hold (a contact set beyond the kept inverse's capacity) grows the capacity and is solved
again.

The window's set-up (laws in column order, grooves, heights, loading, the periodic history,
the output table and fields) is :mod:`~tyreroad.contact.solver.rolling_window`'s, shared with
the footprint loops.

Module layout: public API (:func:`compiled_rolling_supports`, :func:`roll_compiled`), then the
Python-side builders (:func:`lag_cut`, :func:`rest_kernel`), then the compiled kernels
(section ``compiled kernels``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from tyreroad.contact.interface.laws import SpringLaw, SpringLaws, evaluate_all
from tyreroad.contact.solver._kernels import _converged
from tyreroad.contact.solver.engine import (
    STATUS_CONVERGED,
    Engine,
    _apply,
    _cholesky,
    _cholesky_solve,
    _column,
    _forget_kept,
    _history_push,
    _history_w,
    _norm2,
    _refresh_springs,
    _remove,
    _rigid_step,
    _row,
    _springs_step,
    _sync_springs,
    engine_supports,
)
from tyreroad.contact.solver.newton import StepSolution
from tyreroad.contact.solver.rolling_window import (
    OUTPUT_COLUMNS,
    _advance_wheel,
    _gap,
    _gather_history,
    _law_view,
    _on_edge,
    _record_step,
    _scatter_forces,
    _shift_array,
    _to_columns,
    _to_rows,
    output_arrays,
    periodic_history,
    rolling_fields,
    window_setup,
)
from tyreroad.errors import SolverError
from tyreroad.threads import pinned

# status codes of the compiled loop
_DONE, _FAILED, _LOAD_FAILED, _EDGE = 0, 1, 2, 3
# largest candidate window [elements] run compiled (see compiled_rolling_supports)
WINDOW_LIMIT = 2048
# largest contact set [elements] the coupled Newton of a loaded springs step factorises afresh
# (a Cholesky of n^3 / 3 flops per iteration: ~0.4 ms at 192); beyond it the nested solve
_COUPLED_LIMIT = 192
# the engine's _springs_step takes its iteration limit as a typed value: a literal 60 types as
# Literal[int](60), a specialisation of its own
_SPRINGS_ITERATIONS = np.int64(60)
# columns of the per-step output table
_OUT = OUTPUT_COLUMNS


# --- public API ---------------------------------------------------------------------------------
def compiled_rolling_supports(
    law: SpringLaw | None, formulation: str, history_kind: str, window_elements: int
) -> bool:
    """Whether :func:`roll_compiled` runs this case: what the engine supports
    (:func:`~tyreroad.contact.solver.engine.engine_supports`: rigid, or springs with
    :class:`~tyreroad.contact.interface.laws.SpringLaws`, table or polynomial), the spectral
    history (the reference's ``history_kind='dense'`` and ``whole_strip`` modes stay in Python)
    and a window of at most :data:`WINDOW_LIMIT` elements.

    Beyond that limit the kept dense inverse is the wrong tool: every element entering or
    leaving the contact costs O(M n) for the correction matrix C (M window elements, n in
    contact), ~100 of them per step at footprint scale, and the first contact set is bordered
    element by element (measured: a 125 x 80 window with ~2,500 elements in contact ran 3 steps
    in 384 s, against the reference's conjugate gradients at ~4 s a step); springs windows
    beyond it run on :mod:`~tyreroad.contact.solver.rolling_footprint`, rigid ones on
    :mod:`~tyreroad.contact.solver.rolling_rigid` (no dense matrix: FFT products on the
    window).

    Parameters
    ----------
    law : SpringLaw or None
        The interfacial laws.
    formulation : str
        'springs' or 'rigid'.
    history_kind : str
        The reference's history kind ('spectral' or 'dense').
    window_elements : int
        Elements of the candidate window (rows times columns).
    """
    return (
        history_kind == "spectral"
        and engine_supports(law, formulation)
        and window_elements <= WINDOW_LIMIT
    )


def roll_compiled(
    g: np.ndarray,
    instantaneous: np.ndarray,
    dt: float,
    road: np.ndarray,
    element_size: float,
    steps: int,
    law: SpringLaws | None,
    formulation: str,
    window: int,
    frame_every: int,
    columns: np.ndarray,
    positions: np.ndarray,
    centre_y: float,
    radius: float,
    crown_radius: float,
    load: float | None,
    approach: float | None,
    wheel_mass: float,
    rest: StepSolution,
    rest_approach: float,
    rest_displacement: np.ndarray,
    on_edge: Callable[[np.ndarray, float], None],
    tolerance: float = 1e-10,
    load_tolerance: float = 1e-9,
    progress: Callable[[int, int, str], None] | None = None,
    chunk: int = 256,
    dense_limit: int = 4096,
    relief: np.ndarray | None = None,
    no_rubber: np.ndarray | None = None,
) -> dict[str, np.ndarray | int]:
    """The rolling run of :func:`~tyreroad.contact.solver.rolling.roll` from its rest state, in
    compiled code (see the module docstring); ``roll`` builds its result from the fields.

    Parameters
    ----------
    g : ndarray (Ng, 2 my - 1, 2 mx - 1)
        Green's functions of the tread [m N-1 s-1] on centred element offsets.
    instantaneous : ndarray (1, 2 ny - 1, 2 window - 1)
        ``g[0]`` [m N-1 s-1] on the offsets of the window.
    dt : float
        Time step [s].
    road : ndarray (ny, nx)
        Element heights z1 of the strip [m].
    element_size : float
        Element side a [m].
    steps : int
        Time steps to run.
    law : SpringLaws or None
        Interfacial springs on the strip (flat index ``iy * nx + ix``); None for rigid.
    formulation : str
        'springs' or 'rigid'.
    window : int
        Columns of the candidate window.
    frame_every : int
        Record a force map every this many steps (0: none).
    columns : ndarray (steps + 1,) of int
        Strip column of the window's first column at each step (checked inside the strip).
    positions : ndarray (steps + 1,)
        Wheel centre X at each step [m].
    centre_y : float
        Wheel centre Y [m].
    radius : float
        Wheel radius R [m].
    crown_radius : float
        Crown radius R_y [m] (inf: a cylinder).
    load : float or None
        Constant axle load [N] (None: the approach is prescribed).
    approach : float or None
        Prescribed approach [m] (None: under ``load``).
    wheel_mass : float
        Wheel mass [kg] (0: none; > 0 with a load: Newmark).
    rest : StepSolution
        The rest state at X(0) on the window at ``columns[0]`` (natural order ``iy * window +
        ix``).
    rest_approach : float
        Its approach [m].
    rest_displacement : ndarray (ny * window,)
        Surface displacement of the rest state [m] (its static compliance times its forces).
    on_edge : callable
        Called as ``on_edge(force, t)`` with the (ny, window) forces [N] of a step whose contact
        reached the window's (or, crowned, the strip's side) edge at time t [s]; must raise
        (the reference's error).
    tolerance : float
        Relative tolerance of the springs Newton [1].
    load_tolerance : float
        Relative tolerance of the total force against the load [1].
    progress : callable, optional
        Called as ``progress(step, steps, 'rolling')`` every ``chunk`` steps and at the end.
    chunk : int
        Steps per compiled call (progress reports between calls).
    dense_limit : int
        Largest contact set the kept inverse may hold [elements].
    relief : ndarray (ny, nx), optional
        Tread-pattern relief over each road cell [m] (finite; the reference's, its NaN
        replaced by 0).
    no_rubber : ndarray (ny, nx) of bool, optional
        Elements without rubber (springs: their law is zero, they never carry force).

    Returns
    -------
    dict
        The per-step series of :class:`~tyreroad.contact.solver.rolling.RollingResult`
        (``time`` .. ``spring_work``), the frames (``frame_time``, ``frame_force`` (frame, ny,
        window), ``frame_offset``), ``last_force`` (ny, window) and ``last_first_column``.
    """
    g = np.asarray(g, float)
    rigid = formulation == "rigid"
    win = window_setup(
        road, element_size, window, columns, positions, None if rigid else law, dt, radius,
        crown_radius, centre_y, wheel_mass, load, approach, tolerance, load_tolerance, relief,
        no_rubber,
    )  # fmt: skip
    ny, m, xe, ye, z1_t = win.ny, win.elements, win.xe, win.ye, win.heights
    columns, positions, law_t = win.columns, win.positions, win.laws
    mode, wheel_t = win.mode, win.wheel

    # the window's operator, kept inverse and state: an Engine on the transposed window grid
    # with the instantaneous kernel only (its history is not used)
    g1 = np.ascontiguousarray(np.asarray(instantaneous, float).transpose(0, 2, 1))
    eng = Engine(g1, dt, np.zeros(m), (window, ny), None, "rigid", tolerance, 60,
                 "quadratic", block=1, dense_limit=dense_limit, correction=True)  # fmt: skip
    reach = (g.shape[2] - 1) // 2
    lags, travel = lag_cut(columns, window, reach, g.shape[0])
    hist, hist_keep = periodic_history(g[:lags], dt, ny, window, travel)
    px = hist[10]  # the periodic columns P
    tail = rest_kernel(g, dt, ny)

    # the rest state (taken as having acted forever): its history is the separate term of
    # rest_kernel; the periodic history starts empty
    first0 = int(columns[0])
    rest_f = _to_columns(rest.force, ny, window)
    rest_at = np.flatnonzero(rest_f).astype(np.int64)
    rest_t = (tail, rest_at, rest_f[rest_at].copy(), first0)
    force, zeta, stiff, closed = eng.force, eng.compression, eng.stiffness, eng.closed
    force[:] = rest_f
    zeta[:] = _to_columns(rest.compression, ny, window)
    closed[:] = rest_f > 0
    if not rigid:
        stiff[:] = _to_columns(rest.stiffness, ny, window)
    w_prev = _to_columns(np.asarray(rest_displacement).ravel(), ny, window)
    zeta_prev = zeta.copy()

    # delta_{N-1}, delta_{N-2}, wheel velocity, acceleration
    control = np.array([rest_approach, rest_approach, 0.0, 0.0])
    # current first column; solves and iterations (or active-set passes) so far
    # and coupled solves, coupled iterations
    # (the last: the coupled Newton's largest contact set, read here so that a test may lower it)
    where = np.array([first0, 0, 0, 0, 0, _COUPLED_LIMIT], np.int64)
    table, frames = output_arrays(win, steps, len(_OUT), frame_every)
    scratch = (np.zeros(px * ny), np.zeros(px * ny), np.zeros(m), np.zeros(m), np.zeros(m),
               zeta.copy())  # fmt: skip

    with pinned():  # one BLAS thread: the dense updates are small (see tyreroad.threads)
        n = 1
        restart = False
        while n <= steps:
            stop = min(steps, n + chunk - 1)
            status, n_at = _roll(
                n, stop + 1, rigid, mode, columns, positions, xe, ye, z1_t, wheel_t,
                law_t, eng._operator(), eng._kept(), eng._state(), hist, rest_t,
                scratch, control, where, w_prev, zeta_prev, table, frames, frame_every, restart,
            )  # fmt: skip
            restart = False
            if status == _DONE:
                n = stop + 1
                if progress is not None:
                    progress(n - 1, steps, "rolling")
                continue
            if status == _FAILED and eng.grow():
                n, restart = n_at, True  # the contact set outgrew the kept inverse: again, bigger
                continue
            t = n_at * dt
            if status == _EDGE:
                on_edge(_to_rows(eng.force, ny, window), t)
            if status == _LOAD_FAILED:
                raise SolverError(
                    "the approach under the load did not converge within 80 Newton steps",
                    "check the load (can the window carry it?) or use a finer time step",
                )
            raise SolverError(
                f"the compiled rolling step at t = {t:.6g} s did not converge (contact set of "
                f"{int(eng.kstate[0])} elements, dense limit {dense_limit})",
                "use a finer time step (greens.sampling_frequency), loosen contact.tolerance, or "
                "run the reference path (roll(..., engine=False))",
            )

    return rolling_fields(win, dt, steps, table, frames, frame_every, eng.force)


# --- Python-side builders -----------------------------------------------------------------------
def lag_cut(columns: np.ndarray, window: int, reach: int, ng: int) -> tuple[int, int]:
    """The lags of the Green's functions that can reach the window, and how far back their
    forces lie: ``(J, D)``.

    A force of step N - j lies in the window of that step, at columns up to
    ``columns[N - j] + window - 1``; the receivers of step N start at ``columns[N]``. Once
    ``columns[N] - columns[N - j] >= window + L`` (L the column reach of g) for every N, no
    force j or more steps old reaches any receiver: the lags ``j >= J`` (J the least such j,
    at most Ng) add exactly zero to the window and are cut from the periodic history. The
    forces of lags 1..J-1 lie at most ``D = max_N (columns[N] - columns[N - J + 1])`` columns
    behind the window's first column. At block scale and 20 m/s (0.39 columns a step) J = 100
    of Ng = 256 and D = 39 instead of 100.

    Parameters
    ----------
    columns : ndarray (steps + 1,) of int
        Strip column of the window's first column at each step (non-decreasing).
    window : int
        Columns of the candidate window.
    reach : int
        Column reach L of the Green's functions.
    ng : int
        Time samples Ng of the Green's functions.

    Returns
    -------
    (int, int)
        J (2 <= J <= Ng, or Ng when smaller) and D [columns].
    """
    cols = np.asarray(columns, np.int64)[1:]  # the windows of the solved steps 1..steps
    steps = cols.size
    need = window + reach

    def far_enough(j: int) -> bool:  # non-decreasing in j (the columns never move back)
        return j >= steps or int(np.min(cols[j:] - cols[:-j])) >= need

    lo, hi = 1, ng
    if far_enough(ng):
        while lo < hi:
            mid = (lo + hi) // 2
            if far_enough(mid):
                hi = mid
            else:
                lo = mid + 1
    lags = max(min(hi, ng), min(2, ng))
    back = lags - 1
    if steps == 0 or back == 0:
        return lags, 0
    travel = int(cols[min(back, steps) - 1] - cols[0])
    if back < steps:
        travel = max(travel, int(np.max(cols[back:] - cols[:-back])))
    return lags, travel


def rest_kernel(g: np.ndarray, dt: float, ny: int) -> np.ndarray:
    """``T[n] = dt sum_{j >= n} g[j]`` [m N-1] on the offsets of the strip's rows: the
    history at step n of the rest state's forces, which acted at every step <= 0 (a constant
    force on fixed columns; :func:`_rest_history` applies it while it reaches the window).

    Parameters
    ----------
    g : ndarray (Ng, 2 my - 1, 2 mx - 1)
        Green's functions [m N-1 s-1] on centred offsets.
    dt : float
        Time step [s].
    ny : int
        Rows of the strip (row offsets beyond it are cropped).

    Returns
    -------
    ndarray (Ng, 2 cy - 1, 2 mx - 1)
        The suffix sums, cy = min(my, ny).
    """
    my = (g.shape[1] + 1) // 2
    cy = min(my, ny)
    kernel = np.asarray(g, float)[:, my - cy : my + cy - 1, :]
    return np.ascontiguousarray(dt * np.cumsum(kernel[::-1], axis=0)[::-1])


# --- compiled kernels ---------------------------------------------------------------------------
# Compile time: numba gives every compiled function called from another one its own LLVM module
# with all of its callees linked in, optimised and turned into machine code again; a chain of
# such calls recompiles the shared engine kernels once per level (the rolling loop's cold
# compile was ~80 s of CPU). The intermediate solvers of the loop that have a single call site
# (_shift_window, _solve_loaded, _solve_at, _tangent, _coupled_springs) are therefore inlined
# into their caller (numba's ``inline="always"``, on numba's IR): their code is compiled once,
# inside _roll, and no module of their own repeats the engine kernels below them (-10 % CPU of
# the cold compile, measured side by side; same results to the bit).
@numba.njit(cache=True)
def _rest_history(rest_t, n, first, ny, out):  # pragma: no cover - compiled
    """Add the rest state's history at step n to ``out`` (the window at column ``first``,
    column order): ``sum_s T[n](r - s) F0_s`` over the rest forces F0 on their columns
    (:func:`rest_kernel`); nothing once n >= Ng or the forces are out of reach."""
    tail, at, values, first0 = rest_t
    if n >= tail.shape[0] or at.size == 0:
        return
    kern = tail[n]
    cy = (kern.shape[0] + 1) // 2
    reach = (kern.shape[1] - 1) // 2
    window = out.size // ny
    for q in range(at.size):
        sx, sy = divmod(at[q], ny)
        f = values[q]
        for ix in range(window):
            dx = first + ix - (first0 + sx)
            if dx < -reach or dx > reach:
                continue
            col = kern[:, dx + reach]
            for iy in range(max(0, sy - cy + 1), min(ny, sy + cy)):
                out[ix * ny + iy] += f * col[iy - sy + cy - 1]


@numba.njit(cache=True, inline="always")  # into its one caller: see the section note
def _shift_window(op, kept_t, state, w_prev, zeta_prev, s):  # pragma: no cover
    """Move the window by ``s`` elements (s ny: columns times rows): relabel the kept inverse
    (drop the elements that leave, keep A^-1 of the others, shift C's receiver rows and compute
    those of the entering receivers), and shift the state and the last
    step's fields (entering elements: zero, as the reference's shifted warm start). A
    generalisation of the engine's kept-set kernels to a translated grid."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    m = corr.shape[1]
    p = 0
    while p < kstate[0]:
        e = kept[p]
        if e < s:
            _remove(kept_t, e)  # the last one moves to p: look at p again
        else:
            p += 1
    n = kstate[0]
    for p in range(n):
        position[kept[p]] = -1
        kept[p] -= s
    for p in range(n):
        position[kept[p]] = p
    if s < m:
        for q in range(n):
            row = corr[q]
            for i in range(m - s):
                row[i] = row[i + s]
        # C rows of the entering receivers: G1[i, kept] A^-1
        g_row = np.empty(m)
        gk = np.empty(n)
        for i in range(max(m - s, 0), m):
            _row(op, i, g_row)
            nonzero = False
            for p in range(n):
                gk[p] = g_row[kept[p]]
                nonzero = nonzero or gk[p] != 0.0
            for q in range(n):
                corr[q, i] = 0.0
            if nonzero:
                for p in range(n):
                    gp = gk[p]
                    if gp != 0.0:
                        row = ainv[p]
                        for q in range(n):
                            corr[q, i] += gp * row[q]
    kstate[2] = 1
    force, zeta, stiff, closed, interval, b = state
    _shift_array(force, s)
    _shift_array(zeta, s)
    _shift_array(stiff, s)
    _shift_array(closed, s)
    _shift_array(interval, s)
    _shift_array(b, s)
    _shift_array(w_prev, s)
    _shift_array(zeta_prev, s)


@numba.njit(cache=True)
def _kept_sum(op, kept_t, stiff, rigid, scratch):  # pragma: no cover - compiled
    """1^T A^-1 1 on the kept set, A = diag(1/k) + G1_kk (springs, the exact current k) or
    G1_CC (rigid): the kept inverse (chord stiffnesses) and two rounds of iterative refinement
    on the exact A. The reference is :func:`~tyreroad.contact.solver.newton.tangent_stiffness`
    with the instantaneous compliance. Leaves dF/d delta (the refined ``A^-1 1`` on the kept
    set, zero elsewhere) in ``scratch[0]`` and its G1 product in ``scratch[1]``."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    n = kstate[0]
    full, gfull = scratch
    if n == 0:
        full[:] = 0.0
        gfull[:] = 0.0
        return 0.0
    x = np.zeros(n)
    res = np.ones(n)
    for sweep in range(3):
        for p in range(n):
            row = ainv[p]
            acc = 0.0
            for q in range(n):
                acc += row[q] * res[q]
            x[p] += acc
        full[:] = 0.0
        for p in range(n):
            full[kept[p]] = x[p]
        _apply(op, full, gfull)
        if sweep == 2:
            break
        for p in range(n):
            e = kept[p]
            ax = gfull[e] + (0.0 if rigid else x[p] / stiff[e])
            res[p] = 1.0 - ax
    return x.sum()


@numba.njit(cache=True, inline="always")  # into its one caller: see the section note
def _solve_at(rigid, law, op, kept_t, state, base, delta, tolerance, fresh, stats):
    # pragma: no cover - compiled
    """The step's contact at approach ``delta``: b = base + delta, then the engine's rigid or
    springs step. Springs start from the last solve's compressions (on a step's first solve the
    last step's, shifted with the window: the reference's start; the engine's quadratic
    predictor extrapolates badly where elements enter and leave the contact and measured ~3x
    more kept-inverse rebuilds per step); rigid from the last closed set (``fresh``: from
    b > 0, the reference's start)."""
    force, zeta, stiff, closed, interval, b = state
    m = base.size
    for e in range(m):
        b[e] = base[e] + delta
    if rigid:
        if fresh:
            for e in range(m):
                closed[e] = b[e] > 0.0
        # np.int64: a literal 100 would type as Literal[int](100), a second specialisation of
        # the engine's _rigid_step (and its kernels) beside the engine's own int64 one
        status, its, _ = _rigid_step(op, kept_t, state, b, np.int64(100))
    else:
        status, its, _ = _springs_step(law, op, kept_t, state, b, tolerance, _SPRINGS_ITERATIONS)
    stats[0] += 1
    stats[1] += its
    return status


@numba.njit(cache=True, inline="always")  # into its one caller: see the section note
def _tangent(rigid, op, kept_t, state, scratch):  # pragma: no cover - compiled
    """dF/d delta of the solved step (0 without contact); NaN if the kept set cannot be
    brought to the contact set (a capacity failure)."""
    force, zeta, stiff, closed, interval, b = state
    if not rigid:
        if not _sync_springs(op, kept_t, stiff):
            # np.bool_: a literal True types as Literal[bool](True), a second specialisation of
            # the engine's _refresh_springs beside its own bool one (the engine passes a flag)
            if not _refresh_springs(op, kept_t, stiff, np.bool_(True)):
                return np.nan
    return _kept_sum(op, kept_t, stiff, rigid, scratch)


@numba.njit(cache=True, inline="always")  # into its one caller: see the section note
def _solve_loaded(rigid, mode, law, op, kept_t, state, base, guess, control, wheel_t,
                  scratch, restart, stats):  # fmt: skip  # pragma: no cover - compiled
    """The step under the loading: the approach prescribed, or the scalar Newton on delta of the
    reference (``rolling._scalar_newton``: residual total force - load, or the Newmark
    residual m a(delta) - load + F; tangent plus 4 m / dt^2; bisection safeguard).
    Returns (status, delta)."""
    force = state[0]
    mass, dt, load = wheel_t[3], wheel_t[4], wheel_t[5]
    force_tol, tolerance = wheel_t[6], wheel_t[7]
    if mode == 0:
        status = _solve_at(rigid, law, op, kept_t, state, base, load, tolerance, restart, stats)
        return (0 if status == STATUS_CONVERGED else 1), load
    extra = 4.0 * mass / dt**2 if mode == 2 else 0.0
    delta_n, velocity, acceleration = control[0], control[2], control[3]
    lo, hi = -np.inf, np.inf
    delta = guess if np.isfinite(guess) else 0.0
    # inexact Newton: while delta is far from its root the springs are solved to a looser
    # tolerance (the square of the relative load residual, at most 1e-6, at least the step's
    # own); the delta accepted is always solved to the step's tolerance
    inner = min(1e-6, tolerance) if rigid else max(tolerance, 1e-6)
    for it in range(80):
        fresh = it == 0 and restart
        status = _solve_at(rigid, law, op, kept_t, state, base, delta, inner, fresh, stats)
        if status != STATUS_CONVERGED:
            return 1, delta
        total = 0.0
        for e in range(force.size):
            total += force[e]
        if mode == 2:
            acc = 4.0 / dt**2 * (delta - delta_n - dt * velocity) - acceleration
            r = mass * acc - load + total
        else:
            r = total - load
        if abs(r) <= force_tol:
            if inner <= tolerance:
                return 0, delta
            inner = tolerance  # solve this delta to the step's tolerance and test it again
            continue
        # the bracket only from residuals well above a loose solve's force error
        if inner <= tolerance or abs(r) > 1e3 * inner * load:
            if r > 0:
                hi = min(hi, delta)
            else:
                lo = max(lo, delta)
        inner = max(tolerance, min(inner, (r / load) ** 2))
        active = False
        for e in range(force.size):
            active = active or force[e] > 0.0
        tangent = _tangent(rigid, op, kept_t, state, scratch) if active else 0.0
        if not np.isfinite(tangent):
            return 1, delta
        stiffness = extra + tangent
        trial = delta + (-r / stiffness if stiffness > 0 else np.inf)
        if not (lo < trial < hi):
            if np.isfinite(lo) and np.isfinite(hi):
                trial = 0.5 * (lo + hi)
            elif np.isfinite(hi):
                trial = delta + max(abs(delta), 1e-7)
            else:
                step = max(abs(delta), 1e-7)
                trial = delta + step if r < 0 else delta - step
        if not rigid and active:
            # first-order start of the next solve: dzeta/d delta = 1 - G1 dF/d delta, with
            # dF/d delta = A^-1 1 on the kept set and its G1 product left by _kept_sum
            gfull = scratch[1]
            zeta = state[1]
            for e in range(zeta.size):
                zeta[e] += (trial - delta) * (1.0 - gfull[e])
        delta = trial
    return 2, delta


@numba.njit(cache=True)
def _coupled_residual(law, op, base, zeta, delta, b, force, stiff, interval, r):
    # pragma: no cover - compiled
    """The springs residual ``r = zeta - b + G1 F(zeta)`` at approach delta (b = base +
    delta) with the laws' F and k; returns (total force [N], max |b| [m])."""
    m = zeta.size
    for e in range(m):
        b[e] = base[e] + delta
    evaluate_all(law, zeta, force, stiff, interval)
    _apply(op, force, r)
    total = 0.0
    bscale = 0.0
    for e in range(m):
        r[e] += zeta[e] - b[e]
        total += force[e]
        bscale = max(bscale, abs(b[e]))
    return total, max(bscale, 1e-300)


@numba.njit(cache=True)
def _load_residual(mode, total, delta, control, wheel_t):  # pragma: no cover - compiled
    """The load equation's residual [N]: total - load, or (Newmark) m a(delta) - load + total."""
    if mode == 2:
        mass, dt = wheel_t[3], wheel_t[4]
        acc = 4.0 / dt**2 * (delta - control[0] - dt * control[2]) - control[3]
        return mass * acc - wheel_t[5] + total
    return total - wheel_t[5]


@numba.njit(cache=True)
def _law_inverse(law, e, f):  # pragma: no cover - compiled
    """The compression [m] at which element e's law carries force f [N] > 0 (the inverse of
    :func:`~tyreroad.contact.interface.laws.law_value`; table laws: the interval by bisection
    on the force samples, then the root of the interval's quadratic; beyond the end its
    linear continuation). NaN for polynomial laws (no closed-form inverse)."""
    kind, comp, f_tab, k_tab, coef, end, f_end, k_end = law
    if f >= f_end[e]:
        return end[e] + (f - f_end[e]) / k_end[e] if k_end[e] > 0.0 else np.nan
    if kind == 1:
        return np.nan
    lo, hi = 0, comp.shape[1] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if f_tab[e, mid] <= f:
            lo = mid
        else:
            hi = mid
    z0 = comp[e, lo]
    dz = comp[e, lo + 1] - z0
    k0 = k_tab[e, lo]
    q = f - f_tab[e, lo]
    root = (dz * k0) ** 2 + 2.0 * dz * (k_tab[e, lo + 1] - k0) * q
    den = dz * k0 + math.sqrt(max(root, 0.0))
    t = 2.0 * q / den if den > 0.0 else 1.0
    return z0 + dz * min(max(t, 0.0), 1.0)


@numba.njit(cache=True, inline="always")  # into its one caller: see the section note
def _coupled_springs(mode, law, op, state, base, delta, control, wheel_t, work, limit, stats):
    # pragma: no cover - compiled
    """The springs step and the load equation in one Newton (a bordered system): unknowns
    the compressions zeta and the approach delta,

        r(zeta, delta) = zeta - (base + delta) + G1 F(zeta) = 0,
        s(zeta, delta) = sum F(zeta) + c delta - (load + const) = 0

    (c = 4 m / dt^2 with a wheel mass (Newmark), else 0). With the loaded elements a
    (k > 0), ``A = diag(1/k_a) + G1_aa`` (one fresh Cholesky factorisation per iteration) and
    ``y1 = A^-1 r_a``, ``y2 = A^-1 1``: ``d delta = (sum y1 - s) / (sum y2 + c)``,
    ``dF_a = -y1 + d delta y2``, ``d zeta = -r + d delta - G1 dF``: the exact Newton step of
    the pair (quadratic convergence), instead of a springs Newton inside a scalar Newton on
    delta. A backtracking line search on ``|r|^2 + (s / (sum y2 + c))^2`` (Armijo) guards
    each step. Converged when the springs test of the reference (``_converged`` on r) and
    ``|s| <= load_tolerance load`` hold together: the reference's two tolerances, so the
    result is the reference's to them. Returns (status, delta): 0 converged; 1 not (more than
    :data:`_COUPLED_LIMIT` loaded elements, no contact, a non-positive-definite A or a failed
    line search: the caller falls back to the nested solve)."""
    force, zeta, stiff, closed, interval, b = state
    r, trial, f_t, k_t, r_t, b_t, d, full, gfull = work
    m = zeta.size
    tolerance, force_tol = wheel_t[7], wheel_t[6]
    extra = 4.0 * wheel_t[3] / wheel_t[4] ** 2 if mode == 2 else 0.0
    total, bscale = _coupled_residual(law, op, base, zeta, delta, b, force, stiff, interval, r)
    s = _load_residual(mode, total, delta, control, wheel_t)
    g1t = op[0]
    column = np.empty(m)
    stats[0] += 1
    for _ in range(40):
        if abs(s) <= force_tol and _converged(r, force, stiff, tolerance, bscale):
            return 0, delta
        # np.int64(0), not 0: while numba types the loop, a counter started at a literal 0 is
        # Literal[int](0) for a pass, and the calls it reaches (_cholesky, _cholesky_solve)
        # are compiled once for that intermediate type too (census of a cold test run)
        n = np.int64(0)
        for e in range(m):
            if stiff[e] > 0.0:
                n += 1
        if n == 0 or n > limit:
            return 1, delta
        members = np.empty(n, dtype=np.int64)
        n = np.int64(0)
        for e in range(m):
            if stiff[e] > 0.0:
                members[n] = e
                n += 1
        a = np.empty((n, n))
        for q in range(n):
            if g1t.shape[0] > 0:
                col = g1t[members[q]]
            else:
                _column(op, members[q], column)
                col = column
            for p in range(n):
                a[p, q] = col[members[p]]
            a[q, q] += 1.0 / stiff[members[q]]
        if not _cholesky(a, n):
            return 1, delta
        y1 = np.empty(n)
        y2 = np.ones(n)
        for p in range(n):
            y1[p] = r[members[p]]
        _cholesky_solve(a, n, y1)
        _cholesky_solve(a, n, y2)
        den = extra
        num = -s
        for p in range(n):
            den += y2[p]
            num += y1[p]
        if not den > 0.0:
            return 1, delta
        step = num / den
        full[:] = 0.0
        for p in range(n):
            full[members[p]] = step * y2[p] - y1[p]
        _apply(op, full, gfull)
        for e in range(m):
            d[e] = step - r[e] - gfull[e]
        merit = math.sqrt(_norm2(r) ** 2 + (s / den) ** 2)
        alpha = 1.0
        accepted = False
        for _ls in range(40):
            for e in range(m):
                trial[e] = zeta[e] + alpha * d[e]
            # the loaded elements move along their force: F + alpha dF, zeta from the law's
            # inverse (the tread's compliance dominates their residual and is linear in F,
            # so this converges in far fewer iterations than moving zeta, where the law's
            # curvature times the large change of the gap per step spoils the linearisation)
            for p in range(n):
                e = members[p]
                f_new = force[e] + alpha * full[e]
                if f_new > 0.0:
                    z_new = _law_inverse(law, e, f_new)
                    if np.isfinite(z_new):
                        trial[e] = z_new
                else:
                    trial[e] = min(trial[e], 0.0)  # opens: the convex law would hold it
            delta_t = delta + alpha * step
            total, scale_t = _coupled_residual(law, op, base, trial, delta_t, b_t, f_t, k_t,
                                               interval, r_t)  # fmt: skip
            s_t = _load_residual(mode, total, delta_t, control, wheel_t)
            merit_t = math.sqrt(_norm2(r_t) ** 2 + (s_t / den) ** 2)
            if merit_t <= (1.0 - 1e-4 * alpha) * merit or (
                abs(s_t) <= force_tol and _converged(r_t, f_t, k_t, tolerance, scale_t)
            ):
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            return 1, delta
        zeta[:] = trial
        force[:] = f_t
        stiff[:] = k_t
        r[:] = r_t
        b[:] = b_t
        delta, s, bscale = delta_t, s_t, scale_t
        stats[1] += 1
    return 1, delta


@numba.njit(cache=True)
def _roll(start, stop, rigid, mode, columns, positions, xe, ye, z1_t, wheel_t, law,
          op, kept_t, state, hist, rest_t, scratch, control, where, w_prev, zeta_prev, table,
          frames, frame_every, restart):  # fmt: skip  # pragma: no cover - compiled
    """The rolling time loop over steps start..stop-1 (1-based step numbers): move the window,
    history, gap, loaded solve, edge check, outputs, push. Returns (status, step)."""
    force, zeta, stiff, closed, interval, b = state
    hist_out, grid, w_old, base, w_now, zeta_back = scratch
    ny = ye.size
    m = w_old.size
    px = hist[10]  # the periodic columns P (the tuple's ny field)
    crowned = np.isfinite(wheel_t[1])
    pair = (np.empty(m), np.empty(m))
    work = (np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m),
            np.empty(m), np.empty(m), np.empty(m))  # fmt: skip
    zeta_start = np.empty(m)
    for n in range(start, stop):
        first = columns[n]
        if first != where[0]:
            _shift_window(op, kept_t, state, w_prev, zeta_prev, (first - where[0]) * ny)
            _shift_array(zeta_back, (first - where[0]) * ny)
            where[0] = first
        law_w = _law_view(law, first * ny, first * ny + m)
        _history_w(hist, hist_out)
        _gather_history(hist_out, px, first, ny, w_old)
        _rest_history(rest_t, n, first, ny, w_old)
        _gap(first, positions[n], xe, ye, z1_t, wheel_t, base)
        for e in range(m):
            base[e] -= w_old[e]
        guess = 2.0 * control[0] - control[1]
        fresh = restart and n == start
        status = 1
        if not rigid and mode != 0 and where[5] > 0:
            zeta_start[:] = zeta
            for e in range(m):
                zeta[e] = 2.0 * zeta[e] - zeta_back[e]
            status, delta = _coupled_springs(mode, law_w, op, state, base, guess, control,
                                             wheel_t, work, where[5], where[3:5])  # fmt: skip
            if status == 0:
                _forget_kept(kept_t)
            else:
                zeta[:] = zeta_start  # the nested solve from the reference's start
        if status != 0:
            status, delta = _solve_loaded(rigid, mode, law_w, op, kept_t, state, base, guess,
                                          control, wheel_t, pair, fresh, where[1:])  # fmt: skip
        if status != 0:
            return (1 if status == 1 else 2), n
        # the contact must stay inside the window (and, crowned, the strip's width)
        if _on_edge(force, ny, crowned):
            return 3, n
        _apply(op, force, w_now)
        total = _record_step(force, w_now, w_old, w_prev, zeta, zeta_prev, not rigid, ny, xe,
                             first, positions[n], wheel_t, delta, table[n - 1])  # fmt: skip
        if frame_every > 0 and n % frame_every == 0:
            frames[n // frame_every - 1] = force
        # the step's forces into the history, on the periodic grid
        _scatter_forces(force, px, first, ny, grid)
        _history_push(hist, grid)
        _advance_wheel(mode, control, wheel_t, total, delta)
        w_prev[:] = w_now
        zeta_back[:] = zeta_prev
        zeta_prev[:] = zeta
    return 0, stop

"""The compiled rolling loop for footprint-scale windows in the rigid (Lagrange multiplier)
formulation: the time loop of :func:`tyreroad.contact.solver.rolling.roll` in native code for
windows beyond :data:`~tyreroad.contact.solver.rolling_engine.WINDOW_LIMIT` elements.

It runs the same equations as the readable reference (the per-step loop of
:func:`~tyreroad.contact.solver.rolling.roll`, engine=False, with
:func:`~tyreroad.contact.solver.newton.solve_rigid_step` and the scalar Newton on the approach;
road-frame formulation and idealisation as stated there): per step N the frictionless rigid
contact of the Andersson & Kropp model (2008, doi:10.1016/j.jsv.2008.04.013, eqs. 29-33 with
rigid contact) on the candidate window at the wheel position X_N,

    gap = G1 F - (base + delta) >= 0,   F >= 0,   F gap = 0,       G1 = dt g[0],

``base = z1 - z2_ref - profile - w_old`` (the history ``w_old`` of the past forces), with the
loading: a prescribed approach delta; a constant load ``sum F = load`` (delta unknown); or a
wheel mass, the Newmark average-acceleration residual of the reference ``m a(delta) - load +
sum F = 0``, i.e. ``sum F + c delta = offset`` with ``c = 4 m / dt^2`` and ``offset = load +
m (4 / dt^2 (delta_{N-1} + dt u_{N-1}) + a_{N-1})``. G1 is symmetric positive definite, so
the solution is unique and both paths meet at it to their tolerances.

Algorithm: constrained conjugate gradients (Polonsky & Keer, Wear 231 (1999) 206-219,
doi:10.1016/S0043-1648(99)00113-1), as :func:`~tyreroad.contact.solver.fullres.constrained_cg`
states it for the static full-resolution problem (restart rule and refresh period shared from
there), written here as a compiled kernel (:func:`_constrained_cg`) on the rolling window:
conjugate gradients on the contact set ``S = {F > 0}`` with the gap as the residual, forces
that turn negative clipped to zero, penetrating elements outside S entering with the step's
force. The three loadings are three forms of the same iteration:

Prescribed approach
    ``b = base + delta`` fixed: Polonsky & Keer's displacement control.
Constant load
    Their force control: the gap's mean over S is removed from the residual and from the
    products (the conjugate directions stay on ``sum dF = 0``), F is rescaled to the load after
    each step, and the approach is that mean, ``delta = mean_S (G1 F - base)`` (the multiplier
    of the load constraint).
Wheel mass (Newmark)
    The constraint ``sum F + c delta = offset`` eliminated: ``delta = (offset - sum F) / c``
    turns the step into the displacement-controlled problem of the operator ``G1 + 1 1^T / c``
    (symmetric positive definite, a rank-one term: ``sum F / c`` added to every product) and
    ``b = base + offset / c``. No outer loop on delta.

Convergence (the test of :func:`~tyreroad.contact.solver.fullres.constrained_cg`): no element
outside S penetrates by more than ``tol * scale`` and ``max_S |gap| <= tol * scale``, on
displacements from a full product (incremental updates are confirmed), with ``tol`` the
run's ``contact.tolerance`` and ``scale = max |base + delta_guess|`` over the window (the
largest free penetration or clearance of the step, as the springs loops weigh their residual);
every force is >= 0 by construction. The reference solves each step exactly (an active-set
loop, to rounding), so the paths agree to about ``tol`` times the window's condition
(measured 1e-12 to 6e-10 of each series' scale at ``tol = 1e-11`` on the tests' rough strip,
the tests ask 1e-8; at footprint scale with the default tolerances 3e-9 on the force maps and
the same active sets, 3 steps against the reference).

Choices, stated:

- Products: ``G1 x`` by one FFT pair on the window's padded grid ``fast(window + Lx) x
  fast(ny + Ly)`` (:func:`~tyreroad.contact.solver.rolling_footprint.window_products`, the
  springs footprint loop's; exact linear convolution). Each iteration takes one product of the
  conjugate direction, which is zero outside the contact set: on a box grid over the set's
  columns (:func:`~tyreroad.contact.solver.rolling_footprint.box_columns` wide, exact on the
  box) when the set fits in it, else on the window's grid. The displacements are updated with
  it (on the box only, the rest left stale) while no element is clipped or enters, and
  recomputed by a full-window product otherwise, every ``REFRESH`` iterations and before
  convergence is accepted, so the final test sees every element of the window. Measured on
  the footprint case: 69 -> 94 steps/s CPU with the box (the same 44.4 iterations and 54.9
  products a step). Nothing of size n^2 is kept.
- Start: the forces extrapolated in road coordinates, ``max(2 F_{N-1} - F_{N-2}, 0)`` (the
  force over a road cell changes smoothly as the wheel passes), rescaled to the load under a
  constant load; the approach from ``2 delta_{N-1} - delta_{N-2}`` (only the tolerance's scale
  uses it). The start changes the iterations, not the answer.
- Restarts: the safeguarded rule of :mod:`~tyreroad.contact.solver.fullres` (restart when
  more than ``RESTART_FRACTION`` of the set enters in one iteration, or when the direction is
  not a descent direction).
- Rest state at X(0): the same kernel with the static compliance (under the load itself also
  with a wheel mass, as the reference), from the local estimate ``max(base - max(base) + 1e-3
  ptp(base), 0) / g0`` of fullres; the periodic history keeps all Ng lags and is filled with it
  (:func:`~tyreroad.contact.solver.rolling_window.fill_rest_history`).

Outputs per step are those of the springs footprint loop (approach, total force, resistance
``sum F (x_e - X) / R``, input power ``sum F dw / dt``, active elements; spring work 0 for
rigid contact) and the force maps every ``frame_every`` steps; the per-step CG iterations and
FFT products go to :data:`last_diagnostics`. The window set-up, layout and history are
:mod:`~tyreroad.contact.solver.rolling_window`'s.

Speed (``tyreroad bench --only rolling.rigid_footprint``; the 120 x 80 mm window of 1 mm
elements on the 300 mm chippings strip under 3.5 kN, ~1,680 elements in contact)
    93.6 / 96.1 steps/s wall / CPU against the reference loop's 0.95 / 1.51 (the code before;
    medians of 5 and 3 alternated in one process, load average 2.5-2.8), 43-44 CG iterations
    and ~54 FFT products a step; floor as run 263 steps/s (65 MFlop, 83 MB a step, all
    products counted on the window's grid), 0.35 of it in CPU time; on the per-kernel product
    grids of :func:`~tyreroad.contact.solver.rolling_footprint.window_products` (G1's own
    144 x 100 grid, not the static kernel's 240 x 160) the bench at load 0.6: 186 / 160 steps/s
    CPU / wall, floor 260, 0.71 of it. What is left: the CG's
    passes over the whole window (~6 per iteration, not in the floor), the iterations
    themselves (unpreconditioned, from a tolerance of 1e-10 of the window's largest ``|b|``;
    a preconditioner or a better start of the entering elements would cut them).

Module layout: public API (:func:`rigid_footprint_supports`, :func:`roll_rigid_footprint`),
then the compiled kernels (section ``compiled kernels``).
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

from tyreroad.contact.solver import rolling_engine, rolling_footprint
from tyreroad.contact.solver.engine import _history_push, _history_w
from tyreroad.contact.solver.fullres import REFRESH, RESTART_FRACTION
from tyreroad.contact.solver.rolling_footprint import _product, window_products
from tyreroad.contact.solver.rolling_window import (
    DONE,
    EDGE,
    FAILED,
    OUTPUT_COLUMNS,
    _advance_wheel,
    _gap,
    _gather_history,
    _on_edge,
    _record_step,
    _scatter_forces,
    _shift_array,
    _to_rows,
    fill_rest_history,
    history_travel,
    output_arrays,
    periodic_history,
    rolling_fields,
    run_in_chunks,
    window_setup,
)
from tyreroad.errors import SolverError
from tyreroad.threads import pinned

# status codes of the compiled loop (rolling_window's)
_DONE, _FAILED, _EDGE = DONE, FAILED, EDGE
# the per-step table: the loops' series, then CG iterations and FFT products (diagnostics)
_OUT = OUTPUT_COLUMNS + ("cg_iterations", "products")
_CG_LIMIT = 4000  # conjugate-gradient iterations per step (rest state: _REST_LIMIT)
_REST_LIMIT = 20000
# per-step diagnostics of the last run: CG iterations and FFT products of each step
last_diagnostics: dict[str, np.ndarray] = {}


# --- public API ---------------------------------------------------------------------------------
def rigid_footprint_supports(
    formulation: str,
    history_kind: str,
    window_elements: int,
    instantaneous: np.ndarray,
    static_kernel: np.ndarray,
) -> bool:
    """Whether :func:`roll_rigid_footprint` runs this case: the rigid formulation, the spectral
    history (the reference's ``'dense'`` history stays in Python), a window of more than
    :data:`~tyreroad.contact.solver.rolling_engine.WINDOW_LIMIT` elements (smaller ones run the
    block-scale loop) and symmetric instantaneous and static kernels (conjugate gradients need
    a symmetric operator; a measured kernel with ripple stays on the reference).

    Parameters
    ----------
    formulation : str
        'springs' or 'rigid'.
    history_kind : str
        The reference's history kind ('spectral' or 'dense').
    window_elements : int
        Elements of the candidate window (rows times columns).
    instantaneous : ndarray (2 my - 1, 2 mx - 1)
        ``g[0]`` [m N-1 s-1] on centred offsets.
    static_kernel : ndarray (2 my' - 1, 2 mx' - 1)
        Compliance of the rest state [m N-1] on centred offsets.
    """
    if not (
        formulation == "rigid"
        and history_kind == "spectral"
        and window_elements > rolling_engine.WINDOW_LIMIT
    ):
        return False
    for kernel in (instantaneous, static_kernel):
        kernel = np.asarray(kernel, float)
        if np.max(np.abs(kernel - kernel[::-1, ::-1])) > 1e-13 * np.max(np.abs(kernel)):
            return False
    return True


def roll_rigid_footprint(
    g: np.ndarray,
    static_kernel: np.ndarray,
    dt: float,
    road: np.ndarray,
    element_size: float,
    steps: int,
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
    on_edge: Callable[[np.ndarray, float], None],
    tolerance: float = 1e-10,
    load_tolerance: float = 1e-9,
    progress: Callable[[int, int, str], None] | None = None,
    chunk: int = 256,
    relief: np.ndarray | None = None,
) -> dict[str, np.ndarray | int]:
    """The rigid rolling run of :func:`~tyreroad.contact.solver.rolling.roll`, rest state
    included, in compiled code (see the module docstring); ``roll`` builds its result from the
    fields.

    Parameters
    ----------
    g : ndarray (Ng, 2 my - 1, 2 mx - 1)
        Green's functions of the tread [m N-1 s-1] on centred element offsets.
    static_kernel : ndarray (2 my' - 1, 2 mx' - 1)
        Compliance of the rest state [m N-1] on centred offsets (``roll``'s ``g_static``).
    dt : float
        Time step [s].
    road : ndarray (ny, nx)
        Element heights z1 of the strip [m].
    element_size : float
        Element side a [m].
    steps : int
        Time steps to run.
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
    on_edge : callable
        Called as ``on_edge(force, t)`` with the (ny, window) forces [N] of a step whose contact
        reached the window's (or, crowned, the strip's side) edge at time t [s]; must raise.
    tolerance : float
        Relative tolerance of the gap on the contact set (module docstring) [1].
    load_tolerance : float
        Relative tolerance of the total force against the load [1] (the load is held exactly
        by the rescaling; kept for the window set-up's wheel array).
    progress : callable, optional
        Called as ``progress(step, steps, 'rolling')`` every ``chunk`` steps and at the end.
    chunk : int
        Steps per compiled call.
    relief : ndarray (ny, nx), optional
        Tread-pattern relief over each road cell [m] (finite: grooves need the springs).

    Returns
    -------
    dict
        The per-step series of :class:`~tyreroad.contact.solver.rolling.RollingResult`
        (``time`` .. ``spring_work``), the frames, ``last_force`` (ny, window),
        ``last_first_column``. The per-step CG iterations and FFT products go to
        :data:`last_diagnostics`.

    Raises
    ------
    SolverError
        A step (or the rest state) whose conjugate gradients do not converge.
    """
    g = np.asarray(g, float)
    win = window_setup(
        road, element_size, window, columns, positions, None, dt, radius, crown_radius,
        centre_y, wheel_mass, load, approach, tolerance, load_tolerance, relief,
    )  # fmt: skip
    ny, m = win.ny, win.elements
    kernels = [dt * g[0], np.asarray(static_kernel, float)]
    conv, keep = window_products(kernels, ny, window)
    # the conjugate directions' products on a box over the contact's columns (the springs
    # footprint loop's choice of its width)
    box, box_keep = window_products(kernels, ny, min(rolling_footprint.box_columns(window), window))
    travel = history_travel(win.positions, float(element_size), g.shape[0])
    hist, hist_keep = periodic_history(g, dt, ny, window, travel)
    # per-element state (column order): force, the last step's force (before this step's
    # solve), the last displacement
    state = (np.zeros(m), np.zeros(m), np.zeros(m))
    # delta_{N-1}, delta_{N-2}, wheel velocity, acceleration
    control = np.zeros(4)
    where = np.array([int(win.columns[0])], np.int64)
    table, frames = output_arrays(win, steps, len(_OUT), frame_every)
    args = (win.columns, win.positions, win.xe, win.ye, win.heights, win.wheel, (conv, box))

    with pinned():
        status, _ = _roll(0, 1, win.mode, *args, state, control, where, hist, table, frames,
                          frame_every)  # fmt: skip
        if status == _EDGE:
            on_edge(_to_rows(state[0], ny, window), 0.0)
        if status != _DONE:
            raise SolverError(
                "the rest state of the rigid footprint rolling loop did not converge",
                "check the load (can the window carry it?) or run the reference path "
                "(roll(..., engine=False))",
            )
        fill_rest_history(hist, win, state[0])

        def run(start, stop):
            return _roll(start, stop, win.mode, *args, state, control, where, hist, table,
                         frames, frame_every)  # fmt: skip

        run_in_chunks(run, steps, chunk, dt, lambda: _to_rows(state[0], ny, window), on_edge,
                      progress, "rigid footprint rolling step at t = {t} s did not converge "
                      f"(constrained conjugate gradients, {_CG_LIMIT} iterations)")  # fmt: skip
    del keep, box_keep, hist_keep
    out = rolling_fields(win, dt, steps, table, frames, frame_every, state[0])
    last_diagnostics.clear()
    last_diagnostics.update({k: table[:, i].copy() for i, k in enumerate(_OUT) if i >= 6})
    return out


# --- compiled kernels ---------------------------------------------------------------------------
# Compile time: numba links every compiled callee into its caller's module and compiles it
# again there (see rolling_engine's section note); the kernels of the step (_operator,
# _constrained_cg, _solve) are inlined into their one caller on numba's IR instead, and the
# rest state is step 0 of _roll, so the loop compiles as one module.
@numba.njit(cache=True, inline="always")
def _operator(conv, which, rho, x, out):  # pragma: no cover - compiled
    """out = (G + rho 1 1^T) x [m] for forces x [N] (column order): one FFT pair with kernel
    ``which`` (0: G1, 1: static) and the Newmark rank-one term (rho = 1 / c; 0: none)."""
    _product(conv, which, x, out)
    if rho != 0.0:
        extra = rho * np.sum(x)
        for e in range(out.size):
            out[e] += extra


@numba.njit(cache=True, inline="always")  # into its one caller: see the section note
def _constrained_cg(grids, which, kind, b, rho, load, tol, scale, limit, force, u, work, stats):
    # pragma: no cover - compiled
    """Polonsky & Keer's constrained conjugate gradients (module docstring) from the start
    ``force`` (overwritten with the solution): ``kind`` 0 displacement control (``b`` the free
    penetration, operator ``G + rho 1 1^T``), 1 force control (``b`` the free penetration at
    approach 0, ``sum F = load``). ``u`` returns the displacements ``(G + rho 1 1^T) F`` of
    the solution (from a full product); ``work``: three arrays of the window's size.

    Returns (converged, shift): shift the mean gap over the contact set under force control
    (the approach), else 0. ``stats`` gains the iterations and FFT products."""
    conv, box = grids
    m = force.size
    ny, box_cols = box[0][5], box[0][6]  # each kernel's grid: (..., ny, columns, ...)
    window = m // ny
    gap, direction, r_raw = work[0], work[1], work[2]
    g0 = conv[which][7]
    threshold = tol * scale
    if kind == 1:
        total = np.sum(force)
        if total > 0.0:
            for e in range(m):
                force[e] *= load / total
    _operator(conv, which, rho, force, u)
    stats[1] += 1
    exact = True
    since = 0
    restart = True
    g_old = 1.0
    shift = 0.0
    for it in range(limit + 1):
        n_set = 0
        shift = 0.0
        lo, hi = m, -1
        for e in range(m):
            gap[e] = u[e] - b[e]
            if force[e] > 0.0:
                n_set += 1
                shift += gap[e]
                lo = min(lo, e)
                hi = e
        if kind == 1 and n_set > 0:
            shift /= n_set
            for e in range(m):
                gap[e] -= shift
        # convergence: no penetration outside the set, the gap closed on it
        worst = 0.0
        penetrating = False
        g_now = 0.0
        for e in range(m):
            if force[e] > 0.0:
                worst = max(worst, abs(gap[e]))
                g_now += gap[e] * gap[e]
            elif gap[e] < -threshold:
                penetrating = True
        # (displacement control may have no contact at all: F = 0 solves it when nothing
        # penetrates; under a load the set is never empty)
        if worst <= threshold and not penetrating and (n_set > 0 or kind == 0):
            if exact:
                stats[0] += it
                return True, shift
            _operator(conv, which, rho, force, u)  # confirm on the exact displacements
            stats[1] += 1
            exact, since = True, 0
            continue
        if it == limit:
            break
        descent = 0.0
        for e in range(m):
            if force[e] > 0.0:
                if restart:
                    direction[e] = gap[e]
                else:
                    direction[e] = gap[e] + (g_now / g_old) * direction[e]
                descent += gap[e] * direction[e]
            else:
                direction[e] = 0.0
        if not restart and descent <= 0.0:  # no longer a descent direction
            descent = 0.0
            for e in range(m):
                direction[e] = gap[e] if force[e] > 0.0 else 0.0
                descent += direction[e] * gap[e]
        # the product of the direction (zero outside the set) on the box grid over the set's
        # columns when it holds them: exact there, the displacements outside it left stale
        # until the next full product (convergence is only accepted on one)
        at, stop = 0, m
        if box_cols < window and hi >= lo and hi // ny - lo // ny < box_cols:
            at = min(lo // ny, window - box_cols) * ny
            stop = at + box_cols * ny
            _operator(box, which, rho, direction[at:stop], r_raw[at:stop])
        else:
            _operator(conv, which, rho, direction, r_raw)
        stats[1] += 1
        mean_r = 0.0
        if kind == 1 and n_set > 0:
            for e in range(m):
                if force[e] > 0.0:
                    mean_r += r_raw[e]
            mean_r /= n_set
        denominator = 0.0
        for e in range(m):
            if force[e] > 0.0:
                denominator += (r_raw[e] - mean_r) * direction[e]
        tau = descent / denominator if denominator > 0.0 else 0.0
        # the step, clipped; penetrating elements outside the set enter with the step's force
        # (a degenerate step takes the local stiffness 1 / g0)
        step = tau if tau > 0.0 else 1.0 / g0
        entering = 0
        changed = 0
        total = 0.0
        for e in range(m):
            trial = force[e] - tau * direction[e]
            new = max(trial, 0.0)
            if new == 0.0 and gap[e] < 0.0:
                new -= step * gap[e]
                entering += 1
            if new != trial:
                changed += 1
            force[e] = new
            total += new
        restart = entering > RESTART_FRACTION * max(n_set, 1)
        if total == 0.0 and kind == 1:
            u[:] = 0.0  # every force clipped: no displacement (the load is restored next)
            exact, since, restart = True, 0, True
            continue
        since += 1
        if changed == 0 and since < REFRESH:
            for e in range(at, stop):
                u[e] -= tau * r_raw[e]
            exact = False
        else:
            _operator(conv, which, rho, force, u)
            stats[1] += 1
            exact, since = True, 0
        if kind == 1:
            factor = load / total
            if factor != 1.0:
                for e in range(m):
                    force[e] *= factor
                    u[e] *= factor
        g_old = max(g_now, 1e-300)
    stats[0] += limit
    return False, shift


@numba.njit(cache=True, inline="always")  # into its one caller: see the section note
def _solve(mode, grids, which, base, delta, wheel_t, control, limit, force, u, work, stats):
    # pragma: no cover - compiled
    """The step's rigid contact on the window under the loading ``mode`` (module docstring):
    prescribed approach ``delta``; the load ``wheel_t[5]``; or (Newmark) ``sum F + c delta =
    offset`` from ``control`` (delta_{N-1}, -, velocity, acceleration). ``delta`` on entry
    is the guess that scales the tolerance. Returns (converged, approach [m])."""
    m = base.size
    load, tolerance, mass, dt = wheel_t[5], wheel_t[7], wheel_t[3], wheel_t[4]
    b = work[3]
    scale = 0.0
    for e in range(m):
        scale = max(scale, abs(base[e] + delta))
    scale = max(scale, 1e-300)
    # force control (the load), or displacement control at a fixed or (Newmark) eliminated
    # approach: b = base + delta, or base + offset / c with the operator G1 + 1 1^T / c
    kind = 1 if mode == 1 else 0
    rho = 0.0
    fixed = 0.0 if mode == 1 else delta
    offset = 0.0
    if mode == 2:
        c = 4.0 * mass / dt**2
        offset = load + mass * (4.0 / dt**2 * (control[0] + dt * control[2]) + control[3])
        rho = 1.0 / c
        fixed = offset / c
    for e in range(m):
        b[e] = base[e] + fixed
    ok, shift = _constrained_cg(grids, which, kind, b, rho, load, tolerance, scale, limit, force,
                                u, work, stats)  # fmt: skip
    if mode == 1:
        return ok, shift
    if mode == 2:
        total = np.sum(force)
        for e in range(m):
            u[e] -= rho * total  # the displacements G1 F
        return ok, rho * (offset - total)
    return ok, delta


@numba.njit(cache=True)
def _work(m):  # pragma: no cover - compiled
    """Work arrays of :func:`_solve` for a window of m elements (gap, direction, product, b)."""
    return np.empty((4, m))


@numba.njit(cache=True)
def _roll(start, stop, mode, columns, positions, xe, ye, z1_t, wheel_t, grids, state, control,
          where, hist, table, frames, frame_every):  # fmt: skip  # pragma: no cover
    """The rolling time loop over steps start..stop-1 (1-based; step 0 is the rest state at
    X(0), run alone, after which the caller fills the history): move the window, history,
    gap, constrained CG, edge check, outputs, push. Returns (status, step)."""
    force, force_prev, w_prev = state
    ny = ye.size
    m = force.size
    px = hist[10]
    target = wheel_t[5]  # the prescribed approach [m] or the load [N]
    crowned = np.isfinite(wheel_t[1])
    hist_out = np.empty(px * ny)
    grid = np.empty(px * ny)
    w_old = np.empty(m)
    base = np.empty(m)
    w_now = np.empty(m)
    saved = np.empty(m)
    work = _work(m)
    stats = np.zeros(2, np.int64)
    for n in range(start, stop):
        first = columns[n]
        stats[:] = 0
        if n == 0:
            # the rest state at X(0) (module docstring): static compliance, under the load
            # itself also with a wheel mass, from fullres's local start
            _gap(first, positions[0], xe, ye, z1_t, wheel_t, base)
            top = np.max(base)
            lift = 1e-3 * (top - np.min(base))
            g0 = grids[0][1][7]
            delta = target if mode == 0 else -top
            for e in range(m):
                p = base[e] + delta if mode == 0 else base[e] - top + lift
                force[e] = max(p, 0.0) / g0
            if mode != 0 and np.sum(force) == 0.0:
                force[np.argmax(base)] = 1.0
            which, kind, limit = np.int64(1), min(mode, 1), np.int64(_REST_LIMIT)
        else:
            if first != where[0]:
                s = (first - where[0]) * ny
                for x in (force, force_prev, w_prev):
                    _shift_array(x, s)
                where[0] = first
            _history_w(hist, hist_out)
            _gather_history(hist_out, px, first, ny, w_old)
            _gap(first, positions[n], xe, ye, z1_t, wheel_t, base)
            # start (module docstring): the forces extrapolated in road coordinates
            for e in range(m):
                base[e] -= w_old[e]
                f1 = force[e]
                saved[e] = f1
                force[e] = max(2.0 * f1 - force_prev[e], 0.0)
            delta = target if mode == 0 else 2.0 * control[0] - control[1]
            which, kind, limit = np.int64(0), mode, np.int64(_CG_LIMIT)
        ok, delta = _solve(kind, grids, which, base, delta, wheel_t, control, limit, force, w_now,
                           work, stats)  # fmt: skip
        if not ok:
            return _FAILED, n
        if _on_edge(force, ny, crowned):
            return _EDGE, n
        if n == 0:  # the rest state: the caller fills the history with it
            w_prev[:] = w_now
            force_prev[:] = force
            control[0] = delta
            control[1] = delta
            continue
        row = table[n - 1]
        total = _record_step(force, w_now, w_old, w_prev, force, force, False, ny, xe, first,
                             positions[n], wheel_t, delta, row)  # fmt: skip
        row[6] = stats[0]
        row[7] = stats[1]
        if frame_every > 0 and n % frame_every == 0:
            frames[n // frame_every - 1] = force
        _scatter_forces(force, px, first, ny, grid)
        _history_push(hist, grid)
        _advance_wheel(mode, control, wheel_t, total, delta)
        w_prev[:] = w_now
        force_prev[:] = saved
    return _DONE, stop

"""The compiled rolling loop for footprint-scale windows (beyond
:data:`~tyreroad.contact.solver.rolling_engine.WINDOW_LIMIT` elements): the time loop of
:func:`tyreroad.contact.solver.rolling.roll` in native code, springs formulation.

It runs the same equations as the readable reference (the per-step loop of
:func:`~tyreroad.contact.solver.rolling.roll`, engine=False, with
:func:`~tyreroad.contact.solver.newton.solve_springs_step` and the scalar Newton on the approach;
road-frame formulation and idealisation as stated there): per step N the springs system of the
Andersson & Kropp model (2008, doi:10.1016/j.jsv.2008.04.013, eqs. 29-33)

    r(zeta, delta) = zeta - (base + delta) + G1 F(zeta) = 0,    G1 = dt g[0],

on the candidate window at the wheel position X_N, with the loading: a prescribed approach
delta, or the constant load ``s = sum F - load = 0``, or with a wheel mass the Newmark residual
``s = m a(delta) - load + sum F = 0`` of the reference. The solution is unique (G1 symmetric
positive definite, monotone springs), so the two paths meet at it to their tolerances; the
convergence tests are the reference's (``|r|_inf <= tol |b|_inf``, ``|k r|_inf <= tol |F|_inf``
floored at the rounding level, ``|s| <= load_tolerance load``).

Why another loop. The block-scale loop (:mod:`~tyreroad.contact.solver.rolling_engine`) keeps a
dense inverse of the contacting set and its correction matrix over the window: at footprint
scale (~1,700 of 9,600 elements in contact under 3.5 kN) every element entering or leaving
costs O(M n) and the first contact set O(M n^2) (3 steps took 384 s). Here nothing of size
n^2 or M n is kept:

Products
    ``G1 x`` on the window is a linear convolution with the kernel's reach ``(Ly, Lx)``
    (offsets beyond it are zero, as for the whole strip), computed exactly by one FFT pair on a
    grid of ``fast(window + Lx) x fast(ny + Ly)`` points (circular wrap-around never reaches a
    receiver of the window): 144 x 100 at 120 x 80 elements, against the 240 x 160 of the
    engine's ``2 n - 1`` padding. The forces (and the Newton's ``u``) are zero outside the
    contact's columns, so the time loop's products run on a grid over their columns only
    (:func:`span_products`, exact): the span S of the sources' columns plus twice the reach R
    for the whole window's receivers (the residuals, ``G1 u``: those beyond the reach get
    exactly zero), plus the reach once for the loaded set's own (the conjugate gradients);
    at footprint scale (S <= 56) 96 x 100 and 72-75 x 100 points, on a ladder of fast grid
    sizes. The rest state's static compliance, reaching the whole window, has its own grid
    (240 x 160), so that the time loop's products never pay for it. Every residual of every
    iteration is the full-window product: elements outside the contact are checked exactly.

Working set and the Newton step
    The Newton (semismooth: loaded elements, k > 0, enter the linear solve; the others follow
    explicitly) is solved jointly in (zeta, delta): with the loaded set a, ``A = diag(1/k_a) +
    G1_aa`` and ``u = K dzeta``, the linearisation gives ``A u_a = -r_a + d delta 1_a`` and
    ``1^T u + c d delta = -s`` (c = 0 under a load, ``4 m / dt^2`` with a wheel mass). One
    conjugate-gradient solve a Newton iteration gives u and d delta together
    (:func:`_pcg`): under a load the projected conjugate gradients of Gould, Hribar & Nocedal
    (2001, doi:10.1137/S1064827598345667) on ``1^T u = -s``, d delta their multiplier (no
    separate tangent ``A^-1 1``); with a wheel mass plain CG on ``A + 1 1^T / c``; at a
    prescribed approach plain CG. The solves run on the loaded set (the working set of the
    step) with the FFT product on the loaded set's columns and a symmetric Gauss-Seidel
    preconditioner on the near field (the diagonal and the 8 nearest couplings), inexactly:
    the relative residual of Eisenstat & Walker (1996, doi:10.1137/0917003, choice 2) from
    the decrease of the Newton's ``max |k r|``, 0.1 in a step's first iteration (its gain is
    limited by the contact set's change, ~10x measured) and at most 1e-2 after, measured in
    the norm the convergence test weighs (``max |k res|``, the force error through each
    spring), and never past a third of what the test asks of r and k r. The Newton's own
    convergence test is on the exact nonlinear residual (full-window FFT pair), so the
    inexact linear solves change the iteration count, not the answer, and the stated
    tolerances are the reference's. The loaded elements step by ``dzeta = u / k``, so that
    their new residual is the linear solve's residual (``-r + d delta - G1 u`` would be G1 K
    times it: measured a hundred times slower Newton convergence through the stiff springs);
    the others by ``dzeta = -r + d delta - G1 u`` (one full-window product). An element that
    enters the contact in the trial point (or whose law the linearisation misses by more
    than 10 % of its force) takes the compression with ``z + g0 F(z) = z_trial + g0 F_lin``
    (:func:`_own_share`, g0 the self-compliance): its own force acts back on it, which the
    linear model, blind to a spring at zero stiffness, cannot see; it is exact at the
    solution (no element enters there) and keeps the first step from overshooting. One joint
    Newton replaces the reference's nested loops (a springs Newton per trial approach); a
    backtracking line search (Armijo on ``|r|^2 + (s / K)^2``, K ~ ``1^T M^-1 1`` the load
    stiffness) guards it.

Moving window, history
    As :mod:`~tyreroad.contact.solver.rolling_engine`: the window stored column by column (a
    move of s columns shifts every per-element array by ``s ny``; the spring laws of the window
    are a slice of the strip's, stored in that order); one exact spectral history on a grid
    periodic in x (:func:`~tyreroad.contact.solver.rolling_engine.periodic_history`, the
    engine's partitioned convolution, :func:`~tyreroad.contact.solver.engine._history_w` /
    ``_history_push``): a 300 mm strip costs what the moving window costs, not the strip.

Predictor
    Elements in contact start from the linear extrapolation of their force in road
    coordinates, ``F = max(2 F_{N-1} - F_{N-2}, 0)``, through their last stiffness (``zeta =
    zeta_{N-1} + (F - F_{N-1}) / k_{N-1}``): the force over a road cell changes smoothly as the
    wheel passes, while the compression a stiff spring carries changes little and the tread's
    displacement takes the wheel's profile (the last compression, the start before, left the
    profile's shift of up to 4e-5 m a step at the contact's edges in the residual). The
    others from the linear extrapolation ``2 zeta_{N-1} - zeta_{N-2}`` (it carries the
    wheel's parabola); where that touches, from :func:`_own_share` of it (their own force
    acting back: the bare extrapolation put ~20 N on an element entering the contact). The
    columns entering the window start from ``zeta = b`` (they lie beyond the kernel's reach
    of the contact); the approach from ``2 delta_{N-1} - delta_{N-2}``. The start changes the
    iterations, not the answer.

Speed (``tyreroad bench``, case ``rolling.footprint_window``; 120 x 80 window, ~1,700 of
9,600 elements in contact under 3.5 kN on a chippings road)
    Now (whole runs alternated with the code before in one shell, medians of 6, one engine
    thread, load average 3.3-4.4): 196.1 steps/s CPU against 171.1 for the code before
    (1.15x; 205.7 against 182.8 in the quietest pair, wall equal to CPU); ``tyreroad bench``
    at load 5.8: 195 steps/s CPU (97 wall), floor as run 423 (35 MFlop, 52 MB a step; the
    products on their grids' mean 7,660 points), 0.46 of it; the code before at load 3.2:
    183.5, floor 378. The target 200 is reached, by ~3 %, where a run had a core to itself
    (wall equal to CPU: 205.7 and 206.0 in the last two pairs; the code before 182.8 and 177.3
    CPU), not yet on a quiet machine. Against the code before: the products on the
    sources' columns (:func:`span_products`: 96 x 100 for the window's 144 x 100, 72-75 x 100
    for the fixed box's 80 x 100), the sweeps multiplying by ``1 / D``, the CG's direction
    scattered onto the product grid as it is formed and the product gathered into ``q``
    (two passes an iteration fewer), the neighbour lists kept across a step's Newton
    iterations while the loaded set stays. The iterations are unchanged (4.29 Newton
    iterations and 50.1 FFT products a step), the forces equal to ~3e-15.
    Profile (timers reading the process clock, libc ``clock()``, inside the compiled loop; one
    whole run, load ~5; per step): ~5 ms, of which the conjugate gradients 2.4 ms (their FFT
    products 1.15, ~40 at 29 us; the sweeps 0.55; the neighbour lists 0.09; the vector passes
    ~0.65), the line search's trial points 0.66, ``G1 u`` 0.28, the first residual 0.17, the
    history 1.0 (the engine's kernels), the rest ~0.3. Where the iterations go (one run,
    measured): the predictor leaves ``max |k r|`` at 0.3-0.8 of the largest force (the
    residual ~1e-6 m on average over the contact, in the interior as much as at the edges);
    the four Newton iterations reach ~0.07, ~1e-3, ~3e-6 and < 1e-10 of it with 4, 8, 13 and
    16 CG products: ~4 products a decade over the ~10 decades the convergence test asks
    (``|k r| <= tol |F|_inf``, the reference's tolerance, kept).
    Measured and rejected: a wider near field for the Gauss-Seidel (5 x 5 couplings: 46.1
    products a step instead of 50.1, but the sweeps cost more: 79 against 91 steps/s CPU in
    alternated runs; 7 x 7: 44.4 products, 55 steps/s); other Eisenstat-Walker bounds (first
    iteration 0.03 or 0.3, later ones 1e-3 or 3e-2: 49.8-52.4 products, no gain) and
    exponents (``(kr / previous)^1.5``: 49.5 products but 4.63 Newton iterations; ``^2.5``:
    52.7 products); other predictors of the loaded elements' force: quadratic ``3 F1 - 3 F2
    + F3`` (4.62 iterations, 52.2 products), ``2 F1 - F2 + c (F1 - 2 F2 + F3)`` at c = 0.5
    (4.41, 50.8) and -0.3 (4.36, 50.9), ``F1 + 0.8 (F1 - F2)`` (4.30, 50.3), and the
    compression of the extrapolated force by a Newton step on the law from the tangent's
    (4.32, 50.3: the laws' curvature is not the predictor's error); offline on a contact set
    of the run, a circulant (FFT-diagonal) preconditioner of ``G1 + mean(1/k)`` on the box
    cuts the CG iterations to 1e-10 from 29 to 23, not enough to pay for its own FFT pair per
    iteration.
    Levers not done: a coarse-space (deflation) correction of the smooth far field (its
    Galerkin matrix on a changing, patchy contact set, ~60 aggregates of 8 x 8, would cost
    ~60 products to form: it has to be kept over many steps to pay), and the history.

The rest state at X(0) is solved by the same step with the static compliance (no history), from
the approach at which the uncoupled springs (G = 0, an upper bound of the force) would carry the
load. The rigid formulation of footprint windows runs on
:mod:`~tyreroad.contact.solver.rolling_rigid` (constrained conjugate gradients per step); the
window's set-up, layout, history and outputs are
:mod:`~tyreroad.contact.solver.rolling_window`'s, shared by both.

Module layout: public API (:func:`footprint_supports`, :func:`roll_footprint`), the Python-side
builders, then the compiled kernels (section ``compiled kernels``).
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np
import pyfftw
import scipy.fft

from tyreroad.contact.interface.laws import (
    SpringLaw,
    SpringLaws,
    _bisect,
    _interpolate,
    _walk,
    evaluate_all,
    law_value,
)
from tyreroad.contact.solver import rolling_engine
from tyreroad.contact.solver._kernels import _converged
from tyreroad.contact.solver.engine import (
    _EXECUTE,
    _history_push,
    _history_w,
    _Plans,
)
from tyreroad.contact.solver.rolling_window import (
    DONE,
    EDGE,
    FAILED,
    _advance_wheel,
    _gap,
    _law_view,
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
# loading modes
_APPROACH, _LOAD, _NEWMARK = 0, 1, 2
# columns of the per-step output table (those of rolling_engine), then Newton iterations, FFT
# products and their mean grid points per step (diagnostics, not part of the result)
_OUT = ("approach", "total_force", "resistance_force", "input_power", "active_elements",
        "spring_work", "newton_iterations", "products", "product_points")  # fmt: skip
# relative residuals (max |k res|) of the linear solves: the first of a step's Newton (its
# step is limited by the contact set's change, ~10x measured, not by the solve), and the
# largest of the later ones (Eisenstat-Walker picks them from the decrease of |k r|)
_ETA_FIRST = 0.1
_ETA = 1e-2
_EPS = float(np.finfo(float).eps)
_NEWTON_LIMIT = 60  # joint Newton iterations per step
# joint Newton iterations of the rest state: it starts far from the solution (the uncoupled
# springs' approach): ~11 iterations at footprint scale (~60 damped ones before the projected CG)
_REST_LIMIT = 400
_CG_LIMIT = 400  # conjugate-gradient iterations per linear solve
_NEAR = 1  # reach of the Gauss-Seidel preconditioner's near field [elements] (2: slower)
_COUPLINGS = (2 * _NEAR + 1) ** 2 - 1
# per-step diagnostics of the last run (for the bench's operation count): Newton iterations
# and FFT products of each step
last_diagnostics: dict[str, np.ndarray] = {}


# --- public API ---------------------------------------------------------------------------------
def footprint_supports(
    law: SpringLaw | None,
    formulation: str,
    history_kind: str,
    window_elements: int,
    instantaneous: np.ndarray,
) -> bool:
    """Whether :func:`roll_footprint` runs this case: springs with
    :class:`~tyreroad.contact.interface.laws.SpringLaws` (table or polynomial), the spectral
    history (the reference's ``'dense'`` history stays in Python), a window of more than
    :data:`~tyreroad.contact.solver.rolling_engine.WINDOW_LIMIT` elements (smaller ones run the
    block-scale loop) and a symmetric instantaneous kernel (the conjugate gradients need a
    symmetric ``A``; a measured kernel with ripple stays on the reference).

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
    instantaneous : ndarray (2 my - 1, 2 mx - 1)
        ``g[0]`` [m N-1 s-1] on centred offsets.
    """
    if not (
        formulation == "springs"
        and isinstance(law, SpringLaws)
        and history_kind == "spectral"
        and window_elements > rolling_engine.WINDOW_LIMIT
    ):
        return False
    kernel = np.asarray(instantaneous, float)
    return bool(np.max(np.abs(kernel - kernel[::-1, ::-1])) <= 1e-13 * np.max(np.abs(kernel)))


def roll_footprint(
    g: np.ndarray,
    static_kernel: np.ndarray,
    dt: float,
    road: np.ndarray,
    element_size: float,
    steps: int,
    law: SpringLaws,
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
    no_rubber: np.ndarray | None = None,
) -> dict[str, np.ndarray | int]:
    """The rolling run of :func:`~tyreroad.contact.solver.rolling.roll`, rest state included,
    in compiled code (see the module docstring); ``roll`` builds its result from the fields.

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
    law : SpringLaws
        Interfacial springs on the strip (flat index ``iy * nx + ix``).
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
        Relative tolerance of the springs Newton [1].
    load_tolerance : float
        Relative tolerance of the total force (or Newmark residual) against the load [1].
    progress : callable, optional
        Called as ``progress(step, steps, 'rolling')`` every ``chunk`` steps and at the end.
    chunk : int
        Steps per compiled call.
    relief : ndarray (ny, nx), optional
        Tread-pattern relief over each road cell [m] (finite; the reference's, its NaN
        replaced by 0): constant in time over a cell, it joins the road's heights.
    no_rubber : ndarray (ny, nx) of bool, optional
        Elements without rubber (grooves: their law is zero, they never carry force).

    Returns
    -------
    dict
        The per-step series of :class:`~tyreroad.contact.solver.rolling.RollingResult`
        (``time`` .. ``spring_work``), the frames, ``last_force`` (ny, window),
        ``last_first_column``. The per-step Newton iterations, FFT products and their mean
        grid points go to :data:`last_diagnostics`.
    """
    g = np.asarray(g, float)
    win = window_setup(
        road, element_size, window, columns, positions, law, dt, radius, crown_radius,
        centre_y, wheel_mass, load, approach, tolerance, load_tolerance, relief, no_rubber,
    )  # fmt: skip
    ny, m, xe, ye, z1_t = win.ny, win.elements, win.xe, win.ye, win.heights
    columns, positions, law_t = win.columns, win.positions, win.laws
    mode, wheel_t = win.mode, win.wheel

    kernels = [dt * g[0], np.asarray(static_kernel, float)]
    conv, keep = window_products(kernels, ny, window)
    # the time loop's products on grids over the sources' columns (G1), the rest state's on
    # the window's grid (one solve a run: no ladder planned for the static kernel)
    lad, lad_keep = span_products(kernels, ny, window, ladder=(True, False))
    travel = history_travel(positions, float(element_size), g.shape[0])
    hist, hist_keep = periodic_history(g, dt, ny, window, travel)
    # per-element state of the window (column order): force, compression, stiffness, table
    # interval, the last two steps' compressions, the last displacement, the last step's force
    state = (np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m, np.int64), np.zeros(m),
             np.zeros(m), np.zeros(m), np.zeros(m))  # fmt: skip
    # delta_{N-1}, delta_{N-2}, wheel velocity, acceleration
    control = np.zeros(4)
    where = np.array([int(columns[0])], np.int64)
    table, frames = output_arrays(win, steps, len(_OUT), frame_every)

    with pinned():
        status = _rest(mode, columns, positions, xe, ye, z1_t, wheel_t, law_t, conv, lad,
                       state, control)  # fmt: skip
        if status == _EDGE:
            on_edge(_to_rows(state[0], ny, window), 0.0)
        if status != _DONE:
            raise SolverError(
                "the rest state of the footprint rolling loop did not converge",
                "check the load (can the window carry it?) or run the reference path "
                "(roll(..., engine=False))",
            )
        fill_rest_history(hist, win, state[0])  # the rest state, taken as having acted forever

        def run(start, stop):
            return _roll(start, stop, mode, columns, positions, xe, ye, z1_t, wheel_t, law_t,
                         conv, lad, state, control, where, hist, table, frames,
                         frame_every)  # fmt: skip

        run_in_chunks(run, steps, chunk, dt, lambda: _to_rows(state[0], ny, window), on_edge,
                      progress, "footprint rolling step at t = {t} s did not converge (joint "
                      "Newton on the compressions and the approach)")  # fmt: skip
    del keep, lad_keep, hist_keep

    out = rolling_fields(win, dt, steps, table, frames, frame_every, state[0])
    last_diagnostics.clear()
    last_diagnostics.update({k: table[:, i].copy() for i, k in enumerate(_OUT) if i >= 6})
    return out


# --- Python-side builders -----------------------------------------------------------------------
def box_columns(window: int) -> int:
    """Columns of the rigid loop's box grid (:mod:`~tyreroad.contact.solver.rolling_rigid`;
    this loop's products run on :func:`span_products`' grids): the elements in contact lie within
    about half the window (its default is twice the rest contact length plus 4), so the
    products of the linear solves run on a grid of ``window // 2 + 1`` columns placed on the
    contact's columns (exact: sources and receivers are the elements in contact), and on the
    whole window when the contact spans more (or the box would not be smaller). At footprint
    scale 61 columns, an 80 x 100 grid (``window // 2 + 8`` before: 90 x 100; the rolling
    contact of the bench spanned at most 56 columns, so no solve of the run fell back).

    Parameters
    ----------
    window : int
        Columns of the candidate window.
    """
    return window // 2 + 1


def window_products(kernels: list[np.ndarray], ny: int, window: int) -> tuple[tuple, list]:
    """The FFT products ``G x`` of centred-offset kernels on the window (column order), one
    product grid per kernel.

    Kernel k's grid is ``fast(window + Lx) x fast(ny + Ly)`` (L its reach held within the
    window's offsets): the circular convolution of a kernel of reach L on a grid of n + L
    points equals the linear one on the first n, so the product is exact (rounding ~1e-16 of
    ``|G| |x|``). Kernel offsets (oy, ox) sit at ``(ox mod px, oy mod py)`` of the transposed
    grid (element ``ix * ny + iy`` at ``real[ix, iy]``), scaled by the FFTW normalisation.
    Each kernel has its own grid: the rest state's static compliance reaches the whole
    window (a 240 x 160 grid at 120 x 80 elements, reach 80 x 120), the steps' ``G1`` 19
    elements (144 x 100); one grid for both (their largest reach, the code before) ran every
    product of the time loop on the static kernel's grid, 2.7x the points (measured).

    Parameters
    ----------
    kernels : list of ndarray (2 my - 1, 2 mx - 1)
        Kernels [m N-1] on centred offsets (receiver minus source).
    ny : int
        Rows of the window.
    window : int
        Columns of the window.

    Returns
    -------
    (tuple, list)
        Per kernel ``(real, spec, spectrum (px, py // 2 + 1), plans, execute, ny, window, self
        term, near field (2 R + 1, 2 R + 1))`` for the compiled kernels (``[k]`` the grid of
        kernel k), and the objects that must outlive them.
    """
    grids = []
    keep = []
    for kernel in kernels:
        my, mx = (kernel.shape[0] + 1) // 2, (kernel.shape[1] + 1) // 2
        cy, cx = min(my, ny), min(mx, window)
        px = scipy.fft.next_fast_len(window + cx - 1, real=True)
        py = scipy.fft.next_fast_len(ny + cy - 1, real=True)
        part = kernel[my - cy : my + cy - 1, mx - cx : mx + cx - 1]
        real, spec, spectrum, handles, plans = _product_grid(part, px, py)
        side = 2 * _NEAR + 1
        near = np.zeros((side, side))  # offsets -R..R (receiver minus source), row, column
        ry, rx = min(_NEAR, cy - 1), min(_NEAR, cx - 1)
        near[_NEAR - ry : _NEAR + 1 + ry, _NEAR - rx : _NEAR + 1 + rx] = kernel[
            my - 1 - ry : my + ry, mx - 1 - rx : mx + rx
        ]
        self_term = float(kernel[my - 1, mx - 1])
        grids.append((real, spec, spectrum, handles, _EXECUTE, int(ny), int(window), self_term,
                      near))  # fmt: skip
        keep += [plans, real, spec]
    return tuple(grids), keep


def _product_grid(part: np.ndarray, px: int, py: int) -> tuple:
    """One product grid of ``px x py`` points (transposed: element ``ix * ny + iy`` at
    ``real[ix, iy]``) for the kernel ``part`` [m N-1] on centred offsets (2 cy - 1, 2 cx - 1):
    the FFTW-aligned arrays, the kernel's spectrum with the FFTW normalisation, the plan pair
    (r2c, c2r) and their owner."""
    cy, cx = (part.shape[0] + 1) // 2, (part.shape[1] + 1) // 2
    real = pyfftw.empty_aligned((px, py), dtype="float64")
    spec = pyfftw.empty_aligned((px, py // 2 + 1), dtype="complex128")
    plans = _Plans()
    handles = np.array([plans.r2c_2d(real, spec), plans.c2r_2d(spec, real)], dtype=np.uint64)
    grid = np.zeros((px, py))
    oy = np.arange(-(cy - 1), cy) % py
    ox = np.arange(-(cx - 1), cx) % px
    grid[ox[:, None], oy[None, :]] = part.T
    return real, spec, scipy.fft.rfft2(grid) / (px * py), handles, plans


def span_products(
    kernels: list[np.ndarray],
    ny: int,
    window: int,
    ladder: tuple[bool, ...] | None = None,
    spacing: float = 0.9,
) -> tuple[tuple, list]:
    """Product grids narrower than the window's for sources confined to a few columns: a
    ladder of grids per kernel (:func:`_span_product`, :func:`_set_product`).

    A kernel of column reach R (offsets ``|ox| <= R``) and sources in columns ``lo .. hi``
    (span S) gives receivers in ``lo - R .. hi + R`` only (the linear convolution: offsets
    beyond the reach are zero); on a grid of P columns with column ``lo_out`` at 0, the
    circular product equals the linear one on the receivers ``lo_out .. hi_out`` when no
    source reaches a receiver through the wrap-around: ``P >= R + 1 + max(hi - lo_out,
    hi_out - lo)``, i.e. ``S + 2 R`` for the receivers of the whole window (the Newton's
    residuals and ``G1 u``) and ``S + R`` for the sources' own columns (the conjugate
    gradients' products on the loaded set). Exact, not an approximation (rounding of an FFT
    pair, ~1e-16 of ``|G| |x|``). At footprint scale (R = 19, the contact over <= 56 of the
    120 columns): 96 x 100 points instead of the window's 144 x 100, and 72-75 x 100 for the
    loaded set instead of the former fixed box's 80 x 100.

    The ladder: the window's own grid ``fast(window + R)`` (it holds any sources) and the fast
    lengths below it down to half of it, each at most ``spacing`` of the one above (a product
    runs on at most ``1 / spacing`` of the points it needs, a contact spanning less than about
    half the window on at most twice): each grid is an FFTW plan pair to make once a process
    (~0.1-0.3 s each at footprint scale; the 14 grids down to ``R + 2`` columns took 2.3 s,
    the 6 down to half 1 s, and the rolling contact never used the smaller ones). The rows
    are the window's grid rows, ``fast(ny + Ry)``.

    Parameters
    ----------
    kernels : list of ndarray (2 my - 1, 2 mx - 1)
        Kernels [m N-1] on centred offsets (receiver minus source).
    ny : int
        Rows of the window.
    window : int
        Columns of the window.
    ladder : tuple of bool, optional
        Per kernel whether it gets the ladder (False: the window's grid alone). Default all.
    spacing : float
        Largest ratio of a grid's columns to the next larger one's (0 < spacing < 1).

    Returns
    -------
    (tuple, list)
        ``(grids, columns, first, reach, ny, window)`` for the compiled kernels: ``grids`` a
        tuple of ``(real, spec, spectrum, plans, execute, ny, P)``, kernel k's at ``first[k] ..
        first[k + 1] - 1`` with ``columns`` (their P) ascending, ``reach[k]`` its column reach
        R; and the objects that must outlive them.
    """
    ladder = (True,) * len(kernels) if ladder is None else tuple(ladder)
    grids, columns, first, reach, keep = [], [], [0], [], []
    for kernel, stepped in zip(kernels, ladder, strict=True):
        my, mx = (kernel.shape[0] + 1) // 2, (kernel.shape[1] + 1) // 2
        cy, cx = min(my, ny), min(mx, window)
        py = scipy.fft.next_fast_len(ny + cy - 1, real=True)
        top = scipy.fft.next_fast_len(window + cx - 1, real=True)
        sizes = [top]
        if stepped:
            for p in range(top - 1, max(cx, top // 2 - 1), -1):
                if scipy.fft.next_fast_len(p, real=True) == p and p <= spacing * sizes[-1]:
                    sizes.append(p)
        part = kernel[my - cy : my + cy - 1, mx - cx : mx + cx - 1]
        for px in sorted(sizes):
            real, spec, spectrum, handles, plans = _product_grid(part, px, py)
            grids.append((real, spec, spectrum, handles, _EXECUTE, int(ny), int(px)))
            columns.append(px)
            keep += [plans, real, spec]
        first.append(len(grids))
        reach.append(cx - 1)
    out = (tuple(grids), np.array(columns, np.int64), np.array(first, np.int64),
           np.array(reach, np.int64), int(ny), int(window))  # fmt: skip
    return out, keep


# --- compiled kernels ---------------------------------------------------------------------------
@numba.njit(cache=True)
def _pick(lad, which, need):  # pragma: no cover - compiled
    """The smallest grid of kernel ``which`` with at least ``need`` columns (the window's,
    the largest, holds any sources)."""
    columns, first = lad[1], lad[2]
    for k in range(first[which], first[which + 1]):
        if columns[k] >= need:
            return k
    return first[which + 1] - 1


@numba.njit(cache=True)
def _spectral_pass(grid):  # pragma: no cover - compiled
    """The FFT pair with the kernel's spectrum on a grid whose sources are in place."""
    spec, kh, plans, execute = grid[1], grid[2], grid[3], grid[4]
    execute(plans[0])
    rows, cols = spec.shape
    for p in range(rows):
        for q in range(cols):
            spec[p, q] *= kh[p, q]
    execute(plans[1])


@numba.njit(cache=True)
def _span_product(lad, which, x, out):  # pragma: no cover - compiled
    """out = G x [m] on the whole window (column order) for forces x [N], on the smallest
    grid of :func:`span_products` over x's nonzero columns and their reach: exact (the
    receivers beyond the reach get G x = 0, the grid's columns hold the sources plus twice
    the reach). Returns the grid's points (0: no sources, no product)."""
    ny, window = lad[4], lad[5]
    reach = lad[3][which]
    m = ny * window
    lo_e = 0
    while lo_e < m and x[lo_e] == 0.0:
        lo_e += 1
    if lo_e == m:
        out[:] = 0.0
        return 0
    hi_e = m - 1
    while x[hi_e] == 0.0:
        hi_e -= 1
    lo, hi = lo_e // ny, hi_e // ny
    lo_out, hi_out = max(lo - reach, 0), min(hi + reach, window - 1)
    k = _pick(lad, which, reach + 1 + max(hi - lo_out, hi_out - lo))
    grid = lad[0][k]
    real = grid[0]
    real[:, :] = 0.0
    for ix in range(lo, hi + 1):
        for iy in range(ny):
            real[ix - lo_out, iy] = x[ix * ny + iy]
    _spectral_pass(grid)
    out[: lo_out * ny] = 0.0
    for ix in range(lo_out, hi_out + 1):
        for iy in range(ny):
            out[ix * ny + iy] = real[ix - lo_out, iy]
    out[(hi_out + 1) * ny :] = 0.0
    return real.size


@numba.njit(cache=True)
def _set_product(lad, which, members, v, out):  # pragma: no cover - compiled
    """out[i] = (G v)[members[i]] for v on the members (window elements in ascending column
    order), on the smallest grid of :func:`span_products` over their columns plus the reach
    (sources and receivers the members: exact)."""
    ny = lad[4]
    reach = lad[3][which]
    n = members.size
    lo = members[0] // ny
    hi = members[n - 1] // ny
    grid = lad[0][_pick(lad, which, hi - lo + reach + 1)]
    real = grid[0]
    real[:, :] = 0.0
    for i in range(n):
        e = members[i]
        real[e // ny - lo, e % ny] = v[i]
    _spectral_pass(grid)
    for i in range(n):
        e = members[i]
        out[i] = real[e // ny - lo, e % ny]


@numba.njit(cache=True)
def _product(conv, which, x, out):  # pragma: no cover - compiled
    """out = G x [m] on the window (column order) for forces x [N]: one FFT pair with kernel
    ``which`` (0: G1, 1: static) on that kernel's grid ``conv[which]``."""
    real, spec, kh, plans, execute, ny, window, self_term, near = conv[which]
    real[:, :] = 0.0
    for ix in range(window):
        for iy in range(ny):
            real[ix, iy] = x[ix * ny + iy]
    execute(plans[0])
    rows, cols = spec.shape
    for p in range(rows):
        for q in range(cols):
            spec[p, q] *= kh[p, q]
    execute(plans[1])
    for ix in range(window):
        for iy in range(ny):
            out[ix * ny + iy] = real[ix, iy]


@numba.njit(cache=True)
def _neighbours(conv, which, members, pos, nb, coupling):  # pragma: no cover - compiled
    """The members among each member's 8 nearest elements (``nb``: member index or -1) and
    the couplings G[i, j] of those offsets (``coupling[k]``: the kernel is translation
    invariant, one value an offset) on the window of ``pos.size`` elements (column order;
    ``pos`` a work array)."""
    ny = conv[which][5]
    near = conv[which][8]
    cols = pos.size // ny
    k = 0
    for dx in range(-_NEAR, _NEAR + 1):
        for dy in range(-_NEAR, _NEAR + 1):
            if dx != 0 or dy != 0:
                coupling[k] = near[_NEAR - dy, _NEAR - dx]  # receiver i minus source j
                k += 1
    pos[:] = -1
    for i in range(members.size):
        pos[members[i]] = i
    for i in range(members.size):
        e = members[i]
        ix, iy = e // ny, e % ny
        k = 0
        for dx in range(-_NEAR, _NEAR + 1):
            for dy in range(-_NEAR, _NEAR + 1):
                if dx == 0 and dy == 0:
                    continue
                nb[i, k] = -1
                jx, jy = ix + dx, iy + dy
                if 0 <= jx < cols and 0 <= jy < ny:
                    j = pos[jx * ny + jy]
                    if j >= 0:
                        nb[i, k] = j
                k += 1


@numba.njit(cache=True)
def _sgs(inv_diag, nb, coupling, r, z, y):  # pragma: no cover - compiled
    """z = M^-1 r, M = (D + L) D^-1 (D + L^T): symmetric Gauss-Seidel on the near-field part
    of A (the diagonal D and the couplings to the 8 nearest members; symmetric positive
    definite for D > 0, so a preconditioner for conjugate gradients). At footprint scale it
    needs ~35 iterations where Jacobi needs ~54 (1e-12, ~1,700 elements in contact).
    ``inv_diag`` is 1 / D: the sweeps multiply (two divisions an element before). Returns
    ``sum z`` (the projected CG's step, without a pass of its own)."""
    n = inv_diag.size
    # the first half of each member's couplings (offsets dx < 0, or dx = 0 and dy < 0:
    # :func:`_neighbours`' order) are to members before it (column order), the second half
    # to members after it: each sweep reads its half only (no index comparisons)
    half = nb.shape[1] // 2
    total = 0.0
    for i in range(n):
        t = r[i]
        for k in range(half):
            j = nb[i, k]
            if j >= 0:
                t -= coupling[k] * y[j]
        y[i] = t * inv_diag[i]
    for i in range(n - 1, -1, -1):
        t = 0.0
        for k in range(half, 2 * half):
            j = nb[i, k]
            if j >= 0:
                t += coupling[k] * z[j]
        z[i] = y[i] - t * inv_diag[i]
        total += z[i]
    return total


@numba.njit(cache=True)
def _pcg(conv, lad, which, members, invk, rhs, x, kind, extra, s, tol, r_cap, f_cap, gm,
         work, pos, nb_all, coupling, fresh):  # fmt: skip  # pragma: no cover - compiled
    """u = x with ``(diag(invk) + G[members, members]) u = rhs + d 1`` by preconditioned
    conjugate gradients (the symmetric Gauss-Seidel of the near field, :func:`_sgs`;
    products on the members' columns, :func:`_set_product` on ``lad``; ``gm`` their output):

    - kind 0: d = 0 (a prescribed approach);
    - kind 1: d the multiplier of the load's linearisation ``1^T u = -s``: the projected
      conjugate gradients of Gould, Hribar & Nocedal (2001, doi:10.1137/S1064827598345667)
      from the feasible start ``u = -s w / 1^T w``, w = M^-1 1, M the preconditioner;
    - kind 2: d = (-s - 1^T u) / extra (the wheel mass's ``1^T u + c d = -s``, c = extra):
      plain CG on the positive definite ``A + 1 1^T / c``.

    Stops when the residual of the A equations (with the current d) falls to ``tol`` of its
    first value in the stiffness-weighted maximum norm ``max |k res|`` (what the Newton's
    convergence test weighs), or below both caps (``max |res| <= r_cap``, ``max |k res| <=
    f_cap``). Returns (FFT products (negative: iteration limit), d, ``1^T M^-1 1`` (the
    preconditioner's estimate of ``1^T A^-1 1``)). ``work``: at least (9, members) floats;
    ``nb``, ``coupling``: the neighbour lists of :func:`_neighbours`, built when ``fresh``
    (else kept from the last call on the same members: the loaded set of a step's later
    Newton iterations is mostly the same); ``pos`` (window elements): their work array, then
    the members' positions on the product grid.
    """
    n = members.size
    r, z, p, q = work[0, :n], work[1, :n], work[2, :n], work[3, :n]
    inv_diag = work[4, :n]
    sweep = work[5, :n]
    w = work[6, :n]
    b = work[7, :n]
    nb = nb_all[:n]
    if fresh:
        _neighbours(conv, which, members, pos, nb, coupling)
    g0 = conv[which][7]
    kk = work[8, :n]
    for i in range(n):
        inv_diag[i] = 1.0 / (invk[i] + g0)
        b[i] = rhs[i]
        kk[i] = 1.0 / invk[i]  # the members' stiffness
    products = 0
    for i in range(n):
        q[i] = 1.0
    ones_w = _sgs(inv_diag, nb, coupling, q, w, sweep)
    if kind == 1:
        for i in range(n):
            x[i] = -s * w[i] / ones_w
    elif kind == 2:
        for i in range(n):
            b[i] -= s / extra
            x[i] = 0.0
    else:
        for i in range(n):
            x[i] = 0.0
    start = False
    for i in range(n):
        start = start or x[i] != 0.0
    # r = A x - b (the gradient)
    if start:
        _set_product(lad, which, members, x, gm)
        products += 1
        total = 0.0
        for i in range(n):
            total += x[i]
        for i in range(n):
            r[i] = invk[i] * x[i] + gm[i] - b[i]
            if kind == 2:
                r[i] += total / extra
    else:
        for i in range(n):
            r[i] = -b[i]
    d = 0.0
    f_first = -1.0
    rg = 0.0
    # the directions' products on the members' grid (fixed during the solve): the direction
    # scattered as it is formed, the product gathered into q (no passes of their own); the
    # members' flat grid positions in ``pos`` (free after the neighbour lists)
    ny = lad[4]
    grid = lad[0][_pick(lad, which, members[n - 1] // ny - members[0] // ny + lad[3][which] + 1)]
    real = grid[0]
    flat = real.reshape(real.size)
    spot = pos[:n]
    py = real.shape[1]
    lo = members[0] // ny
    for i in range(n):
        spot[i] = (members[i] // ny - lo) * py + members[i] % ny
    for it in range(_CG_LIMIT + 1):
        z_sum = _sgs(inv_diag, nb, coupling, r, z, sweep)
        if kind == 1:
            # the projection onto 1^T u = 0 in the preconditioner's metric, and the residual
            # update of Gould et al. (r -= step 1: r becomes the residual of the A equations
            # with the multiplier so far, d; without it r grows along 1 and r^T z cancels, so
            # that the iteration diverged past ~1e-9 measured)
            step = z_sum / ones_w
            d += step
        elif kind == 2:
            step = 0.0
            total = 0.0
            for i in range(n):
                total += x[i]
            d = (-s - total) / extra
        else:
            step = 0.0
        # one pass: the projection (kind 1), the norms of the stopping test (max |k res|
        # through the members' stiffness, no division), r^T z
        r_inf = 0.0
        f_inf = 0.0
        rg_new = 0.0
        for i in range(n):
            if kind == 1:
                z[i] -= step * w[i]
                r[i] -= step
            r_inf = max(r_inf, abs(r[i]))
            f_inf = max(f_inf, abs(r[i]) * kk[i])
            rg_new += r[i] * z[i]
        if f_first < 0.0:
            f_first = f_inf
        if f_inf <= tol * f_first or (r_inf <= r_cap and f_inf <= f_cap):
            return products, d, ones_w
        if it == _CG_LIMIT:
            break
        real[:, :] = 0.0
        if it == 0:
            for i in range(n):
                p[i] = -z[i]
                flat[spot[i]] = p[i]
        else:
            beta = rg_new / rg
            for i in range(n):
                p[i] = -z[i] + beta * p[i]
                flat[spot[i]] = p[i]
        rg = rg_new
        _spectral_pass(grid)
        products += 1
        shift = 0.0
        if kind == 2:
            for i in range(n):
                shift += p[i]
            shift /= extra
        pq = 0.0
        for i in range(n):
            q[i] = invk[i] * p[i] + flat[spot[i]] + shift
            pq += p[i] * q[i]
        if not pq > 0.0:
            break
        alpha = rg / pq
        for i in range(n):
            x[i] += alpha * p[i]
            r[i] += alpha * q[i]
    return -products, d, ones_w


@numba.njit(cache=True)
def _trial(law, lad, which, zeta, dz, alpha, force, stiff, g0, base, delta, z_t, f_t, k_t,
           interval, gf, r):  # fmt: skip  # pragma: no cover - compiled
    """The line search's trial point ``zeta + alpha dz`` at the approach ``delta`` [m]: its
    compressions ``z_t``, laws ``f_t``, ``k_t`` and residual ``r`` (one full-window product);
    returns (|r|_2^2, sum F, the product's grid points). An element whose force the linear
    model ``F + alpha k dz`` misses by more than 10 % (entering the contact, or a strongly
    curved law) takes the compression of :func:`_own_share`: its own force acts back through
    g0 (module docstring).
    One pass evaluates each law once (the law of the test is the trial's law) with the warm
    table walk: before, a bisection for the test and a second sweep (measured ~2.5 ms a step
    of the ~12 at footprint scale, the two sweeps together with the product)."""
    kind, comp, f_tab, k_tab, coef, end, f_end, k_end = law
    for e in range(zeta.size):
        z_e = zeta[e] + alpha * dz[e]
        f_e, k_e = 0.0, 0.0
        for attempt in range(2):
            # law_value's body inline (the sweeps' way: a call per element, or a helper taking
            # the law's arrays, measured 4-8x slower: reference counting of the arrays), the
            # table interval walked from the last one (the bisection's interval, to the bit)
            f_e, k_e = 0.0, 0.0
            if z_e <= 0.0:
                break
            if z_e > end[e]:
                f_e, k_e = f_end[e] + k_end[e] * (z_e - end[e]), k_end[e]
            elif kind == 1:  # polynomial: Horner in s = z / end
                s = z_e / end[e]
                for n in range(coef.shape[1] - 1, -1, -1):
                    k_e = k_e * s + coef[e, n]
                    f_e = f_e * s + coef[e, n] / (n + 1)
                f_e = f_e * s * end[e]
            else:
                lo = _walk(comp, e, z_e, interval[e])
                interval[e] = lo
                f_e, k_e = _interpolate(z_e, comp[e, lo], comp[e, lo + 1], f_tab[e, lo],
                                        k_tab[e, lo], k_tab[e, lo + 1])  # fmt: skip
            if attempt == 1:
                break
            f_lin = force[e] + alpha * stiff[e] * dz[e]
            if abs(f_e - f_lin) <= 0.1 * abs(f_lin) + 1e-300:
                break
            target = z_e + g0 * f_lin
            z_e = _own_share(law, e, target, g0) if target > 0.0 else 0.0
        z_t[e] = z_e
        f_t[e] = f_e
        k_t[e] = k_e
    points = _span_product(lad, which, f_t, gf)
    norm = 0.0
    total = 0.0
    for e in range(zeta.size):
        r[e] = z_t[e] - base[e] - delta + gf[e]
        norm += r[e] * r[e]
        total += f_t[e]
    return norm, total, points


@numba.njit(cache=True)
def _residual(law, lad, which, zeta, base, delta, force, stiff, interval, gf, r):
    # pragma: no cover - compiled
    """Laws at zeta, ``r = zeta - (base + delta) + G F``; returns (|r|_2^2, sum F, the
    product's grid points)."""
    evaluate_all(law, zeta, force, stiff, interval)
    points = _span_product(lad, which, force, gf)
    norm = 0.0
    total = 0.0
    for e in range(zeta.size):
        r[e] = zeta[e] - base[e] - delta + gf[e]
        norm += r[e] * r[e]
        total += force[e]
    return norm, total, points


@numba.njit(cache=True)
def _own_share(law, e, target, g0):  # pragma: no cover - compiled
    """The compression z in [0, target] with ``z + g0 F_e(z) = target`` [m] (target > 0): the
    element's own force acting back on it through its self-compliance g0 [m N-1], the others'
    forces held. Safeguarded Newton (bracket [0, target]: the left side is increasing)."""
    lo_z, hi_z = 0.0, target
    z = target
    for _ in range(60):
        f, k = law_value(law, e, z, _bisect(law[1], e, z))
        phi = z + g0 * f - target
        if phi > 0.0:
            hi_z = z
        else:
            lo_z = z
        z_new = z - phi / (1.0 + g0 * k)
        if not (lo_z < z_new < hi_z):
            z_new = 0.5 * (lo_z + hi_z)
        if abs(z_new - z) <= 1e-15 * target:
            return z_new
        z = z_new
    return z


@numba.njit(cache=True)
def _scratch(m):  # pragma: no cover - compiled
    """Work arrays of :func:`_solve` for a window of m elements, allocated once per compiled
    call (fresh arrays per step measured ~20 % of the time in the kernel's page clearing)."""
    return (np.empty((22, m)), np.empty((3, m), np.int64), np.empty((m, _COUPLINGS), np.int32),
            np.empty(_COUPLINGS))  # fmt: skip


@numba.njit(cache=True)
def _solve(law, conv, lad, which, mode, base, delta, extra, offset, force_tol, tolerance,
           state, stats, limit, scratch):  # fmt: skip  # pragma: no cover - compiled
    """The joint Newton in (zeta, delta) of the module docstring from the start in
    ``state[1]`` and ``delta``: mode 0 prescribed approach; else ``s = sum F + extra delta -
    offset`` (load: extra 0, offset the load; Newmark: ``extra = 4 m / dt^2``). Returns
    (converged, delta); ``stats`` gains the iterations, FFT products and their grid points.
    ``limit``: Newton
    iterations; ``scratch``: :func:`_scratch` (work arrays kept across calls; on return
    ``scratch[0][1]`` holds ``G F`` of the last state, the product of its residual)."""
    force, zeta, stiff, interval = state[0], state[1], state[2], state[3]
    m = zeta.size
    ny = lad[4]
    g0 = conv[which][7]
    floats, ints, nb, coupling = scratch
    r, gf, dz, z_t, f_t, k_t, r_t = floats[0], floats[1], floats[2], floats[3], floats[4], \
        floats[5], floats[6]  # fmt: skip
    full, gfull, invk, rhs, u, b = floats[7], floats[8], floats[9], floats[10], floats[11], \
        floats[12]  # fmt: skip
    work = floats[13:22]
    members, pos, last = ints[0], ints[1], ints[2]
    n_last = -1  # the loaded set of the last linear solve (its neighbour lists are kept)
    norm, total, points = _residual(law, lad, which, zeta, base, delta, force, stiff, interval,
                                    gf, r)  # fmt: skip
    stats[1] += 1
    stats[2] += points
    previous = -1.0  # |k r|_inf of the last iteration (Eisenstat-Walker)
    eta = _ETA_FIRST
    for it in range(limit + 1):
        bscale = 0.0
        bmax = -np.inf
        for e in range(m):
            b[e] = base[e] + delta
            bscale = max(bscale, abs(b[e]))
            bmax = max(bmax, b[e])
        bscale = max(bscale, 1e-300)
        s = 0.0 if mode == 0 else total + extra * delta - offset
        if _converged(r, force, stiff, tolerance, bscale) and abs(s) <= force_tol:
            stats[0] += it
            return True, delta
        if it == limit:
            break
        n = 0
        kmax = 0.0
        fmax = 0.0
        kr = 0.0
        for e in range(m):
            kmax = max(kmax, stiff[e])
            fmax = max(fmax, force[e])
            kr = max(kr, abs(stiff[e] * r[e]))
            if stiff[e] > 0.0:
                members[n] = e
                invk[n] = 1.0 / stiff[e]
                n += 1
        mem = members[:n]
        # u = K dzeta_a and d delta from the linearisation (module docstring), inexactly: the
        # relative residual eta of Eisenstat and Walker (1996, doi:10.1137/0917003, choice 2)
        # from the decrease of |k r|, and never past a third of what the convergence test
        # asks of r and k r
        if previous > 0.0:
            eta = min(_ETA, 0.9 * (kr / previous) ** 2)
        previous = kr
        r_cap = 0.3 * tolerance * bscale
        f_cap = 0.3 * (tolerance * fmax + 64 * _EPS * bscale * kmax)
        for i in range(n):
            rhs[i] = -r[mem[i]]
        kind = 0 if mode == 0 else (1 if extra == 0.0 else 2)
        d_delta = 0.0
        stiffness = extra
        fresh = n != n_last
        if not fresh:
            for i in range(n):
                if mem[i] != last[i]:
                    fresh = True
                    break
        if fresh:
            last[:n] = mem
            n_last = n
        if n > 0:
            done, d_delta, ones_w = _pcg(conv, lad, which, mem, invk[:n], rhs[:n], u[:n], kind,
                                         extra, s, eta, r_cap, f_cap, gfull, work, pos, nb,
                                         coupling, fresh)  # fmt: skip
            if done < 0:
                return False, delta
            stats[1] += done
            # the CG's products all on the members' grid (_pcg's choice)
            cols = lad[1][_pick(lad, which, mem[n - 1] // ny - mem[0] // ny + lad[3][which] + 1)]
            stats[2] += done * cols * lad[0][0][0].shape[1]
            if mode != 0:
                stiffness += ones_w
        elif mode != 0:
            if extra > 0.0:
                d_delta = -s / extra
            elif bmax < 0.0:
                d_delta = 1e-6 - bmax  # no element can touch yet: lift the road into contact
        # dzeta = -r + d delta - G1 u
        full[:] = 0.0
        for i in range(n):
            full[mem[i]] = u[i]
        if n > 0:
            stats[2] += _span_product(lad, which, full, gfull)
            stats[1] += 1
        else:
            gfull[:] = 0.0
        # (members: dzeta = u / k, so that the new residual there is the linear solve's
        # residual; -r + d delta - G1 u would be G1 K times it)
        for e in range(m):
            dz[e] = -r[e] + d_delta - gfull[e]
        for i in range(n):
            dz[mem[i]] = u[i] * invk[i]
        weight = 1.0 / max(stiffness, 1.0 / g0) ** 2
        merit = norm + weight * s * s
        alpha = 1.0
        accepted = False
        for _ in range(40):
            delta_t = delta + alpha * d_delta
            norm_t, total_t, points = _trial(law, lad, which, zeta, dz, alpha, force, stiff, g0,
                                             base, delta_t, z_t, f_t, k_t, interval, gf,
                                             r_t)  # fmt: skip
            stats[1] += 1
            stats[2] += points
            s_t = 0.0 if mode == 0 else total_t + extra * delta_t - offset
            merit_t = norm_t + weight * s_t * s_t
            if merit_t <= (1.0 - 1e-4 * alpha) * merit:
                accepted = True
                break
            if abs(s_t) <= force_tol and _converged(r_t, f_t, k_t, tolerance, bscale):
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            return False, delta
        zeta[:] = z_t
        force[:] = f_t
        stiff[:] = k_t
        r[:] = r_t
        norm, total, delta = norm_t, total_t, delta_t
    return False, delta


@numba.njit(cache=True)
def _rest(mode, columns, positions, xe, ye, z1_t, wheel_t, law, conv, lad, state, control):
    # pragma: no cover - compiled
    """The rest state at X(0) with the static compliance (its forces, compressions and
    displacement; the caller fills the history with it), the control set. Returns a
    status."""
    force, zeta, stiff, interval, zeta_prev, zeta_prev2, w_prev, force_prev = state
    ny = ye.size
    m = zeta.size
    first = columns[0]
    law_w = _law_view(law, first * ny, first * ny + m)
    base = np.empty(m)
    _gap(first, positions[0], xe, ye, z1_t, wheel_t, base)
    target, force_tol, tolerance = wheel_t[5], wheel_t[6], wheel_t[7]
    if mode == 0:
        delta = target
    else:
        # the approach at which the uncoupled springs (G = 0: zeta = b, an upper bound of the
        # force) carry the load: the rest approach lies above it
        lo = -np.max(base)
        hi = lo + 1e-6
        trial = np.empty(m)
        for _ in range(200):
            for e in range(m):
                trial[e] = max(base[e] + hi, 0.0)
            evaluate_all(law_w, trial, force, stiff, interval)
            if force.sum() >= target:
                break
            lo = hi
            hi = lo + 2.0 * (hi - lo + 1e-6)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            for e in range(m):
                trial[e] = max(base[e] + mid, 0.0)
            evaluate_all(law_w, trial, force, stiff, interval)
            if force.sum() >= target:
                hi = mid
            else:
                lo = mid
        delta = lo
    for e in range(m):
        zeta[e] = base[e] + delta
    stats = np.zeros(3, np.int64)
    # the rest state carries the load itself (no wheel dynamics at rest)
    # np.int64 for the kernel index and the limit: literals would type as Literal[int](1) and
    # Literal[int](400), a second specialisation of _solve (and its kernels) beside the loop's
    scratch = _scratch(m)
    ok, delta = _solve(law_w, conv, lad, np.int64(1), min(mode, 1), base, delta, 0.0, target,
                       force_tol, tolerance, state, stats, np.int64(_REST_LIMIT),
                       scratch)  # fmt: skip
    if not ok:
        return _FAILED
    if _on_edge(force, ny, np.isfinite(wheel_t[1])):
        return _EDGE
    w_prev[:] = scratch[0][1]  # G F of the solution: _solve's last product
    zeta_prev[:] = zeta
    zeta_prev2[:] = zeta
    force_prev[:] = force
    control[0] = delta
    control[1] = delta
    return _DONE


@numba.njit(cache=True)
def _roll(start, stop, mode, columns, positions, xe, ye, z1_t, wheel_t, law, conv, lad, state,
          control, where, hist, table, frames, frame_every):  # fmt: skip  # pragma: no cover
    """The rolling time loop over steps start..stop-1 (1-based): move the window, history,
    gap, joint Newton, edge check, outputs, push. Returns (status, step)."""
    force, zeta, stiff, interval, zeta_prev, zeta_prev2, w_prev, force_prev = state
    ny = ye.size
    m = zeta.size
    window = m // ny
    saved = np.empty(m)
    g0 = conv[0][7]
    scratch = _scratch(m)
    px = hist[10]
    crown, mass, dt = wheel_t[1], wheel_t[3], wheel_t[4]
    load, force_tol, tolerance = wheel_t[5], wheel_t[6], wheel_t[7]
    crowned = np.isfinite(crown)
    hist_out = np.empty(px * ny)
    grid = np.empty(px * ny)
    w_old = np.empty(m)
    base = np.empty(m)
    w_now = np.empty(m)
    stats = np.zeros(3, np.int64)
    for n in range(start, stop):
        first = columns[n]
        entering = 0
        if first != where[0]:
            s = (first - where[0]) * ny
            entering = min(s, m)
            for x in (force, zeta, stiff, zeta_prev, zeta_prev2, w_prev, force_prev):
                _shift_array(x, s)
            _shift_array(interval, s)
            where[0] = first
        law_w = _law_view(law, first * ny, first * ny + m)
        _history_w(hist, hist_out)
        _gap(first, positions[n], xe, ye, z1_t, wheel_t, base)
        for ix in range(window):
            slot = ((first + ix) % px) * ny
            for iy in range(ny):
                e = ix * ny + iy
                w_old[e] = hist_out[slot + iy]
                base[e] -= w_old[e]
        # predictor (module docstring): last compression in contact, linear extrapolation outside
        for e in range(m):
            f1 = force[e]
            saved[e] = f1
            if stiff[e] > 0.0:
                fp = max(2.0 * f1 - force_prev[e], 0.0)
                zeta[e] = zeta_prev[e] + (fp - f1) / stiff[e]
            else:
                zeta[e] = 2.0 * zeta_prev[e] - zeta_prev2[e]
                if zeta[e] > 0.0:
                    zeta[e] = _own_share(law_w, e, zeta[e], g0)
        delta = 2.0 * control[0] - control[1]
        extra, offset = 0.0, load
        if mode == 0:
            delta = load
        elif mode == 2:
            extra = 4.0 * mass / dt**2
            offset = load + mass * (4.0 / dt**2 * (control[0] + dt * control[2]) + control[3])
        # the entering columns lie beyond the kernel's reach of the contact: zeta = b there
        for e in range(m - entering, m):
            zeta[e] = base[e] + delta
        stats[:] = 0
        ok, delta = _solve(law_w, conv, lad, np.int64(0), mode, base, delta, extra, offset,
                           force_tol, tolerance, state, stats, np.int64(_NEWTON_LIMIT),
                           scratch)  # fmt: skip
        if not ok:
            return _FAILED, n
        if _on_edge(force, ny, crowned):
            return _EDGE, n
        # G1 F of the solution: _solve's last product (the residual's), no product of its own
        w_now[:] = scratch[0][1]
        row = table[n - 1]
        total = _record_step(force, w_now, w_old, w_prev, zeta, zeta_prev, True, ny, xe, first,
                             positions[n], wheel_t, delta, row)  # fmt: skip
        row[6] = stats[0]
        row[7] = stats[1]
        row[8] = stats[2] / max(stats[1], 1)
        if frame_every > 0 and n % frame_every == 0:
            frames[n // frame_every - 1] = force
        _scatter_forces(force, px, first, ny, grid)
        _history_push(hist, grid)
        _advance_wheel(mode, control, wheel_t, total, delta)
        w_prev[:] = w_now
        force_prev[:] = saved
        zeta_prev2[:] = zeta_prev
        zeta_prev[:] = zeta
        # the columns that entered this step extrapolate from their first value next step
        for e in range(m - entering, m):
            zeta_prev2[e] = zeta[e]
    return _DONE, stop

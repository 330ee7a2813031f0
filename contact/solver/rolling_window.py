"""The moving contact window of the compiled rolling loops: its set-up, layout and outputs, in
one place for every loop that runs on it.

The compiled loops of :func:`tyreroad.contact.solver.rolling.roll` (the block-scale loop of
:mod:`~tyreroad.contact.solver.rolling_engine`, the springs footprint loop of
:mod:`~tyreroad.contact.solver.rolling_footprint` and the rigid footprint loop of
:mod:`~tyreroad.contact.solver.rolling_rigid`) solve different steps on the same window; what
they share is here:

Layout
    The candidate window of ``window`` columns and the strip's ``ny`` rows is stored column by
    column (element ``e = ix * ny + iy``, x slowest): a move of the window by s columns is a
    shift of every per-element array by ``s ny`` entries (:func:`_shift_array`), and the
    strip's spring laws, stored in the same order (:func:`_transposed_law`), give the window's
    laws as a contiguous slice (:func:`_law_view`, views, no copy). :func:`_to_columns` and
    :func:`_to_rows` convert from and to the natural ``(ny, window)`` maps.

Wheel profile (road frame; the idealisation is stated in :mod:`~tyreroad.contact.solver.rolling`)
    The strip's heights enter as ``z1 - max(z1) - relief`` (column order): the tread-pattern
    relief [m] is constant in time over a road cell in rolling without slip, so it joins the
    road's heights; the loops add the wheel's parabola ``(x_e - X)^2 / (2 R) + (y_e - Y)^2 /
    (2 R_y)`` per step. Elements without rubber (grooves) keep zero force and stiffness in
    their law (:func:`_without_rubber`); the rigid formulation has no law to zero, so grooves
    need the springs (``roll`` refuses them before).

Loading
    :data:`APPROACH` (prescribed approach), :data:`LOAD` (constant load, ``sum F = load``) or
    :data:`NEWMARK` (a wheel mass: the average-acceleration residual of the reference), with
    the wheel's parameters in one array (:class:`Window`.``wheel``).

History
    One exact spectral history on a grid periodic in x (:func:`periodic_history`; why it is
    exact: :mod:`~tyreroad.contact.solver.rolling_engine`, "History"), the engine's
    partitioned convolution. The block loop cuts the lags that cannot reach the window and
    adds the rest state as a separate term; the footprint loops keep all Ng lags, with a
    period from :func:`history_travel`, and fill the history with the rest state
    (:func:`fill_rest_history`).

Outputs
    The per-step table (:data:`OUTPUT_COLUMNS` first, a loop's diagnostics after them), the
    force maps every ``frame_every`` steps (:func:`output_arrays`) and the fields of the
    reference's :class:`~tyreroad.contact.solver.rolling.RollingResult`
    (:func:`rolling_fields`). This module does not import
    :mod:`~tyreroad.contact.solver.rolling`: the rooms import in one direction.

Module layout: the Python-side set-up (:class:`Window`, :func:`window_setup`,
:func:`output_arrays`, :func:`rolling_fields`, the layout converters, :func:`periodic_history`,
:func:`history_travel`, :func:`fill_rest_history`), then the compiled helpers the loops share
(section ``compiled kernels``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numba
import numpy as np
import pyfftw
import scipy.fft

from tyreroad.contact.interface.laws import SpringLaws
from tyreroad.contact.solver.engine import _RIGID_LAW, _Plans, build_history, fill_history
from tyreroad.contact.solver.history import default_partition
from tyreroad.errors import SolverError

# loading modes of the compiled loops
APPROACH, LOAD, NEWMARK = 0, 1, 2
# status codes of the compiled footprint loops' steps
DONE, FAILED, EDGE = 0, 1, 3
# the first columns of every loop's per-step output table (the reference's series)
OUTPUT_COLUMNS = ("approach", "total_force", "resistance_force", "input_power",
                  "active_elements", "spring_work")  # fmt: skip


class Window(NamedTuple):
    """The candidate window of a rolling run, as the compiled loops take it.

    Attributes
    ----------
    ny, nx : int
        Rows and columns of the strip.
    window : int
        Columns of the candidate window.
    elements : int
        Elements of the window (``ny * window``).
    xe : ndarray (nx,)
        Element centres along x [m].
    ye : ndarray (ny,)
        Element centres along y [m].
    heights : ndarray (nx * ny,)
        ``z1 - max(z1) - relief`` of the strip [m], column order.
    columns : ndarray (steps + 1,) of int64
        Strip column of the window's first column at each step.
    positions : ndarray (steps + 1,)
        Wheel centre X at each step [m].
    laws : tuple
        The strip's law arrays in column order (grooves zeroed), or the engine's rigid
        placeholder.
    mode : int
        :data:`APPROACH`, :data:`LOAD` or :data:`NEWMARK`.
    wheel : ndarray (8,)
        ``[R [m], R_y [m], Y [m], wheel mass [kg], dt [s], target (approach [m] or load
        [N]), force tolerance [N] (load_tolerance times the load; 1 at a prescribed
        approach, unused there), springs tolerance [1]]``.
    """

    ny: int
    nx: int
    window: int
    elements: int
    xe: np.ndarray
    ye: np.ndarray
    heights: np.ndarray
    columns: np.ndarray
    positions: np.ndarray
    laws: tuple
    mode: int
    wheel: np.ndarray


# --- Python-side set-up -------------------------------------------------------------------------
def window_setup(
    road: np.ndarray,
    element_size: float,
    window: int,
    columns: np.ndarray,
    positions: np.ndarray,
    law: SpringLaws | None,
    dt: float,
    radius: float,
    crown_radius: float,
    centre_y: float,
    wheel_mass: float,
    load: float | None,
    approach: float | None,
    tolerance: float,
    load_tolerance: float,
    relief: np.ndarray | None = None,
    no_rubber: np.ndarray | None = None,
) -> Window:
    """The window, wheel profile, laws and loading of a compiled rolling run (module
    docstring).

    Parameters
    ----------
    road : ndarray (ny, nx)
        Element heights z1 of the strip [m].
    element_size : float
        Element side a [m].
    window : int
        Columns of the candidate window.
    columns : ndarray (steps + 1,) of int
        Strip column of the window's first column at each step.
    positions : ndarray (steps + 1,)
        Wheel centre X at each step [m].
    law : SpringLaws or None
        Interfacial springs on the strip (flat index ``iy * nx + ix``); None: rigid.
    dt : float
        Time step [s].
    radius : float
        Wheel radius R [m].
    crown_radius : float
        Crown radius R_y [m] (inf: a cylinder).
    centre_y : float
        Wheel centre Y [m].
    wheel_mass : float
        Wheel mass [kg] (0: none; > 0 with a load: Newmark).
    load : float or None
        Constant axle load [N] (None: the approach is prescribed).
    approach : float or None
        Prescribed approach [m] (None: under ``load``).
    tolerance : float
        Relative tolerance of the step's solve [1].
    load_tolerance : float
        Relative tolerance of the total force (or Newmark residual) against the load [1].
    relief : ndarray (ny, nx), optional
        Tread-pattern relief over each road cell [m] (finite).
    no_rubber : ndarray (ny, nx) of bool, optional
        Elements without rubber (springs only).

    Returns
    -------
    Window

    Raises
    ------
    ValueError
        Elements without rubber in the rigid formulation (``roll`` refuses them before).
    """
    ny, nx = road.shape
    a = float(element_size)
    z1 = np.asarray(road, float)
    top = float(np.max(z1))
    if law is None:
        laws = _RIGID_LAW
    else:
        laws = _transposed_law(law.arrays(), ny, nx)
    if no_rubber is not None and np.any(no_rubber):
        if law is None:
            raise ValueError("elements without rubber need the springs formulation")
        laws = _without_rubber(laws, np.ascontiguousarray(np.asarray(no_rubber, bool).T).ravel())
    # the relief is constant in time over a road cell: it joins the road's heights
    lowered = z1 - top - (0.0 if relief is None else np.asarray(relief, float))
    if approach is not None:
        mode, target = APPROACH, float(approach)
    else:
        mode = NEWMARK if wheel_mass > 0 else LOAD
        target = float(load)
    force_tol = float(load_tolerance) * (target if mode != APPROACH else 1.0)
    wheel = np.array(
        [float(radius), float(crown_radius), float(centre_y), float(wheel_mass), dt, target,
         force_tol, float(tolerance)]
    )  # fmt: skip
    return Window(
        ny=ny,
        nx=nx,
        window=int(window),
        elements=ny * int(window),
        xe=(np.arange(nx) + 0.5) * a,
        ye=(np.arange(ny) + 0.5) * a,
        heights=np.ascontiguousarray(lowered.T).ravel(),
        columns=np.ascontiguousarray(columns, np.int64),
        positions=np.ascontiguousarray(positions, float),
        laws=laws,
        mode=mode,
        wheel=wheel,
    )


def output_arrays(win: Window, steps: int, width: int, frame_every: int):
    """The per-step output table (steps, ``width``; :data:`OUTPUT_COLUMNS` first) and the force
    maps (frames, elements; column order) of a run, zeroed.

    Parameters
    ----------
    win : Window
        The run's window.
    steps : int
        Time steps.
    width : int
        Columns of the table (at least ``len(OUTPUT_COLUMNS)``).
    frame_every : int
        A force map every this many steps (0: none).

    Returns
    -------
    (ndarray, ndarray)
        The table and the frames.
    """
    n_frames = steps // frame_every if frame_every else 0
    return np.zeros((steps, width)), np.zeros((n_frames, win.elements))


def rolling_fields(
    win: Window,
    dt: float,
    steps: int,
    table: np.ndarray,
    frames: np.ndarray,
    frame_every: int,
    last_force: np.ndarray,
) -> dict[str, np.ndarray | int]:
    """The fields of :class:`~tyreroad.contact.solver.rolling.RollingResult` from a loop's
    outputs: the per-step series (``time`` [s], ``wheel_position`` [m] and
    :data:`OUTPUT_COLUMNS`), the frames (``frame_time`` [s], ``frame_force`` (frame, ny,
    window) [N], ``frame_offset`` [m]: the window's middle column relative to the wheel),
    ``last_force`` (ny, window) [N] and ``last_first_column``.

    Parameters
    ----------
    win : Window
        The run's window.
    dt : float
        Time step [s].
    steps : int
        Time steps run.
    table : ndarray (steps, width)
        The per-step table (:func:`output_arrays`).
    frames : ndarray (frames, elements)
        The force maps [N], column order.
    frame_every : int
        Steps between force maps (0: none).
    last_force : ndarray (elements,)
        The last step's forces [N], column order.
    """
    ny, window = win.ny, win.window
    n_frames = frames.shape[0]
    frame_steps = frame_every * np.arange(1, n_frames + 1)
    columns, xe = win.columns, win.xe
    return {
        "time": dt * np.arange(1, steps + 1),
        "wheel_position": win.positions[1:].copy(),
        **{k: table[:, i].copy() for i, k in enumerate(OUTPUT_COLUMNS)},
        "frame_time": frame_steps * dt,
        "frame_force": np.array([_to_rows(f, ny, window) for f in frames]).reshape(
            n_frames, ny, window
        ),
        "frame_offset": np.array(
            [xe[columns[s] + window // 2] - win.positions[s] for s in frame_steps], dtype=float
        ),
        "last_force": _to_rows(last_force, ny, window),
        "last_first_column": int(columns[steps]),
    }


def _to_columns(values: np.ndarray, ny: int, window: int) -> np.ndarray:
    """Natural window order (iy * window + ix) -> column order (ix * ny + iy)."""
    return np.ascontiguousarray(np.reshape(values, (ny, window)).T).ravel()


def _to_rows(values: np.ndarray, ny: int, window: int) -> np.ndarray:
    """Column order (ix * ny + iy) -> a (ny, window) map."""
    return np.ascontiguousarray(np.reshape(values, (window, ny)).T)


def _transposed_law(arrays: tuple, ny: int, nx: int) -> tuple:
    """The law tuple of :meth:`SpringLaws.arrays` with its element rows in column order."""

    def reorder(x):
        x = np.asarray(x)
        return np.ascontiguousarray(
            x.reshape((ny, nx) + x.shape[1:]).swapaxes(0, 1).reshape(x.shape)
        )

    return (arrays[0],) + tuple(reorder(x) for x in arrays[1:])


def _without_rubber(law_t: tuple, mask: np.ndarray) -> tuple:
    """The law tuple with zero force and stiffness for the elements of ``mask`` (column
    order): no rubber, no force at any compression."""
    kind, comp, force, stiff, coef, end, f_end, k_end = law_t
    force, stiff, coef = force.copy(), stiff.copy(), coef.copy()
    f_end, k_end = f_end.copy(), k_end.copy()
    for values in (force, stiff, coef, f_end, k_end):
        values[mask] = 0.0
    return kind, comp, force, stiff, coef, end, f_end, k_end


def periodic_history(
    g: np.ndarray, dt: float, ny: int, window: int, travel: int, block: int | None = None
) -> tuple[tuple, list]:
    """The engine's partitioned history (:func:`~tyreroad.contact.solver.engine.build_history`)
    on a grid periodic in x (column order).

    The grid has ``P = fast length >= max(window + L + travel, 2 L + 1)`` columns (periodic)
    by ``2 ny - 1`` padded rows; road column c is grid column ``c mod P`` (see
    :mod:`~tyreroad.contact.solver.rolling_engine`, "History", for why this is exact). The
    kernel offsets (ox, oy) of ``g`` (rows cropped to the ``ny`` of the strip) sit at ``(ox
    mod P, oy mod py)``, scaled by ``dt`` and the FFTW normalisation, as in the engine. The
    partitioned scheme keeps the periodic grid exact: it is a linear convolution over lags
    1..Ng-1 only (lags past Ng in its last partition are zero), so a force still reaches only
    the receivers of the next Ng - 1 steps, the span the grid's period was chosen for.

    Parameters
    ----------
    g : ndarray (Ng, 2 my - 1, 2 mx - 1)
        Green's functions [m N-1 s-1], L = mx - 1 the column reach.
    dt : float
        Time step [s].
    ny : int
        Rows of the strip.
    window : int
        Columns of the candidate window.
    travel : int
        Columns D the window moves in Ng steps (at most).
    block : int, optional
        Partition length of the partitioned convolution [steps] (default
        :func:`~tyreroad.contact.solver.history.default_partition`).

    Returns
    -------
    (tuple, list)
        The history tuple for ``_history_w`` / ``_history_push`` (its ``ny`` field the periodic
        columns P, its ``nx`` field the rows ny: element ``c * ny + iy``), and the objects that
        must outlive it (plans, aligned buffers).
    """
    ng = g.shape[0]
    my, mx = (g.shape[1] + 1) // 2, (g.shape[2] + 1) // 2
    reach = mx - 1
    cy = min(my, ny)
    kernel = g[:, my - cy : my + cy - 1, :]  # rows cropped to the strip's offsets
    px = scipy.fft.next_fast_len(max(window + reach + travel, 2 * reach + 1), real=True)
    py = scipy.fft.next_fast_len(ny + cy - 1, real=True)  # row offsets |oy| < cy: no aliasing
    pyr = py // 2 + 1
    real = pyfftw.empty_aligned((px, py), dtype="float64")
    spec = pyfftw.empty_aligned((px, pyr), dtype="complex128")
    plans = _Plans()
    r2c = plans.r2c_2d(real, spec)
    c2r = plans.c2r_2d(spec, real)
    scale = 1.0 / (px * py)
    ox = np.arange(-reach, reach + 1) % px
    oy = np.arange(-(cy - 1), cy) % py
    kernel_hat = np.empty((ng, px, pyr), dtype=complex)
    grid = np.zeros((px, py))
    for j in range(ng):
        grid[:] = 0.0
        grid[ox[:, None], oy[None, :]] = kernel[j].T
        kernel_hat[j] = scipy.fft.rfft2(grid) * (dt * scale)
    return build_history(
        kernel_hat, real, spec, plans, r2c, c2r, px, ny, int(block or default_partition(ng))
    )


def history_travel(positions: np.ndarray, element_size: float, ng: int) -> int:
    """Columns D the window's first column moves in Ng steps (the largest over the run), from
    the wheel positions: at most ``ceil(Ng v dt / a) + 1``, plus 1 for the rounding of the
    first column. A history that keeps all Ng lags (the footprint loops': the rest state fills
    it, :func:`fill_rest_history`) needs a period of ``window + L + D`` columns.

    Parameters
    ----------
    positions : ndarray (steps + 1,)
        Wheel centre X at each step [m].
    element_size : float
        Element side a [m].
    ng : int
        Time samples Ng of the Green's functions.
    """
    if positions.size < 2:
        return 1
    per_step = float(np.max(np.diff(positions)))
    return int(math.ceil(ng * per_step / element_size)) + 2


def fill_rest_history(hist: tuple, win: Window, rest_force: np.ndarray) -> None:
    """Fill the periodic history ``hist`` (:func:`periodic_history`) with the rest state's
    forces [N] (column order, the window at ``win.columns[0]``), taken as having acted at
    every step <= 0: the exact start of a run from rest at X(0) when the history keeps all Ng
    lags.

    Parameters
    ----------
    hist : tuple
        The periodic history (:func:`periodic_history`; its ``ny`` field the period P).
    win : Window
        The run's window.
    rest_force : ndarray (elements,)
        The rest state's forces [N], column order.
    """
    px, ny, window = hist[10], win.ny, win.window
    grid = np.zeros((px, ny))
    grid[(int(win.columns[0]) + np.arange(window)) % px] = np.reshape(rest_force, (window, ny))
    fill_history(hist, grid.ravel())


def run_in_chunks(
    run: Callable[[int, int], tuple[int, int]],
    steps: int,
    chunk: int,
    dt: float,
    forces: Callable[[], np.ndarray],
    on_edge: Callable[[np.ndarray, float], None],
    progress: Callable[[int, int, str], None] | None,
    failure: str,
) -> None:
    """Steps 1..``steps`` of a compiled footprint loop, ``chunk`` steps a call, with progress
    reports between calls and the loop's failures turned into errors.

    Parameters
    ----------
    run : callable
        ``run(start, stop)`` runs steps start..stop-1 and returns (status, step):
        :data:`DONE`, or :data:`EDGE` / :data:`FAILED` at that step.
    steps : int
        Time steps to run.
    chunk : int
        Steps per compiled call.
    dt : float
        Time step [s] (to name the failing step's time).
    forces : callable
        The current (ny, window) force map [N], for ``on_edge``.
    on_edge : callable
        Called as ``on_edge(force, t)`` when the contact reached the window's edge; must raise.
    progress : callable, optional
        Called as ``progress(step, steps, 'rolling')`` after every call.
    failure : str
        What did not converge (the error's text after the step's time).

    Raises
    ------
    SolverError
        A step that did not converge.
    """
    n = 1
    while n <= steps:
        stop = min(steps, n + chunk - 1)
        status, n_at = run(n, stop + 1)
        if status == DONE:
            n = stop + 1
            if progress is not None:
                progress(n - 1, steps, "rolling")
            continue
        t = n_at * dt
        if status == EDGE:
            on_edge(forces(), t)
        raise SolverError(
            f"the {failure.format(t=f'{t:.6g}')}",
            "use a finer time step (greens.sampling_frequency), loosen contact.tolerance, or "
            "run the reference path (roll(..., engine=False))",
        )


# --- compiled kernels ---------------------------------------------------------------------------
@numba.njit(cache=True)
def _law_view(law, lo, hi):  # pragma: no cover - compiled
    """The laws of elements lo..hi-1 of the strip (column order): views, no copy."""
    kind, comp, force, stiff, coef, end, f_end, k_end = law
    return (kind, comp[lo:hi], force[lo:hi], stiff[lo:hi], coef[lo:hi], end[lo:hi],
            f_end[lo:hi], k_end[lo:hi])  # fmt: skip


@numba.njit(cache=True)
def _shift_array(x, s):  # pragma: no cover - compiled
    """x[:-s] = x[s:], zero at the end (a window moved by s entries)."""
    m = x.size
    s = min(s, m)
    for i in range(m - s):
        x[i] = x[i + s]
    for i in range(m - s, m):
        x[i] = 0


@numba.njit(cache=True)
def _gap(first, x_wheel, xe, ye, z1_t, wheel_t, base):  # pragma: no cover - compiled
    """base_e = z1_e - z2_ref - (x_e - X)^2 / (2 R) - (y_e - Y)^2 / (2 R_y) [m] on the window
    at ``first`` (without the history term; ``z1_t`` the set-up's heights, relief included)."""
    ny = ye.size
    window = base.size // ny
    radius, crown, centre_y = wheel_t[0], wheel_t[1], wheel_t[2]
    for ix in range(window):
        c = first + ix
        along = (xe[c] - x_wheel) ** 2 / (2.0 * radius)
        for iy in range(ny):
            across = (ye[iy] - centre_y) ** 2 / (2.0 * crown) if np.isfinite(crown) else 0.0
            base[ix * ny + iy] = z1_t[c * ny + iy] - along - across


@numba.njit(cache=True)
def _on_edge(force, ny, crowned):  # pragma: no cover - compiled
    """Whether the contact reaches the window's first or last column (or, crowned, a side)."""
    m = force.size
    for iy in range(ny):
        if force[iy] > 0.0 or force[m - ny + iy] > 0.0:
            return True
    if crowned:
        for ix in range(m // ny):
            if force[ix * ny] > 0.0 or force[ix * ny + ny - 1] > 0.0:
                return True
    return False


@numba.njit(cache=True)
def _gather_history(hist_out, px, first, ny, w_old):  # pragma: no cover - compiled
    """w_old [m] on the window at ``first`` from the periodic history's output (road column c
    at grid column ``c mod px``)."""
    window = w_old.size // ny
    for ix in range(window):
        slot = ((first + ix) % px) * ny
        for iy in range(ny):
            w_old[ix * ny + iy] = hist_out[slot + iy]


@numba.njit(cache=True)
def _scatter_forces(force, px, first, ny, grid):  # pragma: no cover - compiled
    """The window's forces [N] onto the periodic history grid (zero elsewhere), for
    ``_history_push``."""
    window = force.size // ny
    grid[:] = 0.0
    for ix in range(window):
        slot = ((first + ix) % px) * ny
        for iy in range(ny):
            grid[slot + iy] = force[ix * ny + iy]


@numba.njit(cache=True)
def _record_step(force, w_now, w_old, w_prev, zeta, zeta_prev, springs, ny, xe, first, x_wheel,
                 wheel_t, delta, row):  # fmt: skip  # pragma: no cover - compiled
    """The step's outputs into ``row`` (:data:`OUTPUT_COLUMNS`: approach [m], total force [N],
    resistance ``sum F (x_e - X) / R`` [N], input power ``sum F (w - w_prev) / dt`` [W],
    active elements, spring work ``sum F (zeta - zeta_prev)`` [J], 0 without springs);
    ``w_now`` enters as ``G1 F`` and leaves as the displacement ``G1 F + w_old`` [m]. Returns
    the total force [N]."""
    window = force.size // ny
    total = 0.0
    moment = 0.0
    power = 0.0
    spring = 0.0
    active = 0
    for ix in range(window):
        arm = xe[first + ix] - x_wheel
        for iy in range(ny):
            e = ix * ny + iy
            f = force[e]
            w_now[e] += w_old[e]
            total += f
            moment += f * arm
            power += f * (w_now[e] - w_prev[e])
            if springs:
                spring += f * (zeta[e] - zeta_prev[e])
            if f > 0.0:
                active += 1
    row[0] = delta
    row[1] = total
    row[2] = moment / wheel_t[0]
    row[3] = power / wheel_t[4]
    row[4] = active
    row[5] = spring
    return total


@numba.njit(cache=True)
def _advance_wheel(mode, control, wheel_t, total, delta):  # pragma: no cover - compiled
    """After a step: the Newmark update of the wheel's velocity and acceleration (``mode`` 2;
    ``a = (load - sum F) / m``, average acceleration) and the last two approaches in
    ``control`` (delta_{N-1}, delta_{N-2}, velocity [m s-1], acceleration [m s-2])."""
    if mode == 2:
        mass, dt = wheel_t[3], wheel_t[4]
        a_new = (wheel_t[5] - total) / mass
        control[2] += 0.5 * dt * (control[3] + a_new)
        control[3] = a_new
    control[1] = control[0]
    control[0] = delta

"""Full-resolution rigid contact: an FFT influence operator and constrained conjugate gradients.

The rigid (Lagrange multiplier) formulation of the solver (:func:`contact.solver.newton.
solve_rigid_step`) at scan resolution, where a dense matrix no longer fits: every road sample
is an element, ``N = ny * nx`` up to ~10^6.

Operator
    ``w = G F`` with the translation-invariant static element kernel ``g_static`` (receiver
    minus source offsets, (2ny-1, 2nx-1)) is a linear convolution. Non-periodic (default): the
    forces are zero-padded to ``P >= 2n - 1`` per axis (a fast FFT length) so that the circular
    convolution of the padded arrays equals the linear one on the window exactly (Hockney 1970;
    for contact: the DC-FFT of Liu, Wang & Liu, Wear 243 (2000) 101-111,
    doi:10.1016/S0043-1648(00)00427-0).
    Periodic: the window is one cell of a periodic road; the kernel is the cell's periodic
    element kernel (``ny x nx``, images summed: :func:`tread_model.static.periodic_static_greens`)
    and no padding is needed. Transforms: FFTW through pyfftw with planned real transforms
    (``FFTW_MEASURE``, plans kept per shape for the process), ``threads`` fixed (default 1), so
    that timings do not depend on a thread pool shared with other work.

    Pruned transforms (the fast path of the non-periodic product). Of the padded ``Py x Px``
    input only the ``ny x nx`` window is non-zero, and only that window of the output is used.
    The 2-D transform is therefore split into its 1-D passes: the real transform along y on the
    ``nx`` non-zero columns only, the complex transform along x (contiguous) on all
    ``Py/2 + 1`` rows; backwards the complex pass on all rows and the real pass back along y
    on the ``nx`` wanted columns only. This skips the passes over columns that are zero on the
    way in and unused on the way out (~1/4 of the flops; measured 1.25-1.3x faster per product
    at 527 x 527), and equals the plain 2-D transform to rounding (1e-15 of the largest
    displacement). ``FFTOperator(..., pruned=False)`` keeps the plain 2-D transform, the
    readable reference the tests compare with.

Constrained conjugate gradients (Polonsky & Keer, "A numerical method for solving rough contact
problems based on the multi-level multi-summation and conjugate gradient techniques", Wear 231
(1999) 206-219, doi:10.1016/S0043-1648(99)00113-1)
    Citation note: the issue that asked for this solver cites "Polonsky & Keer 2000,
    doi:10.1016/S0043-1648(00)00427-0"; that DOI is Liu, Wang & Liu's DC-FFT paper (Wear 243,
    2000; cited above for the zero padding), not Polonsky & Keer. The algorithm is the 1999 one.
    Find ``F >= 0`` with gap ``d = G F - b >= 0`` and ``F d = 0`` (``b`` the free penetration,
    road height minus the undeformed tread surface). Conjugate gradients on the current contact
    set ``S = {F > 0}`` with the gap as the residual; forces that turn negative are clipped to
    zero, penetrating points outside S enter with the step's force (Polonsky & Keer restart the
    conjugate directions then; see "Restarts"). Displacement control: ``b = z - z_top +
    delta``. Force control: the sum of F is held at W (the gap's mean over S is removed from
    the residual and F is rescaled, as Polonsky & Keer do); the approach is then the mean
    over S of ``G F - (z - z_top)``.
    Convergence (stated tolerance ``tol``): no penetrating point outside S and
    ``max |d| over S <= tol * scale``, with ``scale`` the largest free penetration (displacement
    control) or the approach (force control); every force is >= 0 by construction.

    A plain readable reference: :func:`solve_rigid_dense` (the dense active-set solver) on small
    grids; the tests require the two to agree to 1e-10.

    Restarts (an open choice, stated here). Polonsky & Keer restart the conjugate directions
    (``delta = 0``) whenever a point enters the contact set. Under force control on the
    bundled road a few points enter in nearly every step until the set has settled (the load
    is held, so the set overshoots and shrinks back), and that rule runs 80-117 of 100-150
    iterations of a 527 x 527 window as steepest descent. The default ``"safeguarded"`` rule
    keeps the conjugate directions while fewer than ``RESTART_FRACTION`` (1 %) of the set
    enter in a step (points leaving, by clipping, never restart in either rule), and restarts
    whenever the new direction is not a descent direction (``gap . direction <= 0``, the
    usual safeguard of nonlinear conjugate gradients). Measured under force control: 2.0-2.4x
    fewer iterations on the study's 527 x 527 windows (42-61 instead of 99-145 at a gap of
    1e-6), 1.1-2.9x on 128 x 128 and 256 x 256 windows at 5-20 % of the height range (gaps
    1e-6 and 1e-12); under displacement control, where the set grows without overshoot, the
    two rules are within 10 % of each other either way. What is returned does not depend on the
    rule beyond the tolerance: convergence is the same test of the solution itself (every
    force >= 0, no penetration outside the set, the gap on it below ``tol``), the solution
    of the complementarity problem is unique (G is positive definite), and a rule only
    changes the path to it. ``restart="entering"`` keeps Polonsky & Keer's rule; the tests
    run both. Tried and not kept: a preconditioner of the inverse kernel symbol (FFT;
    Vollebregt, J. Comput. Phys. 2014) takes 20 instead of 33 iterations on the closed-set
    stiffness but costs a second product per iteration; a nested start from the 2x coarser
    Galerkin grid saves 0-9 % on top of the warm start across loads.

Tangent stiffness ``K = 1^T G_SS^{-1} 1`` over the converged contact set: conjugate gradients on
the closed set (:func:`closed_set_stiffness`), the rigid formulation's ``tangent_stiffness``.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pyfftw
import scipy.fft

from tyreroad.errors import SolverError

# FFTW plans and their aligned buffers per transform shape, least recently used first. Bounded:
# a long-lived process that meets many shapes (a fuzz hunt, a sweep over window sizes) would
# otherwise keep every shape's buffers (~27 MiB at 527 x 527) for good. An operator keeps its
# own plans alive, so evicting them only costs a new plan for a shape met again.
_PLANS: OrderedDict[tuple, tuple] = OrderedDict()
PLAN_CACHE = 8
# Incrementally updated displacements are replaced by a full product at least this often.
REFRESH = 25
# Seconds FFTW may spend measuring plans for one transform shape (once per process).
PLAN_SECONDS = 2.0
# Restart rules of the constrained conjugate gradients (module doc, "Restarts").
RESTARTS = ("safeguarded", "entering")
# Points entering the contact set in one step, as a fraction of it, above which the
# safeguarded rule restarts the conjugate directions (measured on the bundled road's 527 x 527
# windows: 0.01 and "never" take the same ~50 iterations, 0.001 up to 75, Polonsky & Keer's
# "any" 100-150).
RESTART_FRACTION = 0.01


def fft_threads() -> int:
    """Threads for the FFTs: ``TYREROAD_FFT_THREADS`` if set, else 1 (deterministic timings on
    shared cores; set it to the cores you own for speed)."""
    try:
        return max(1, int(os.environ.get("TYREROAD_FFT_THREADS", "1")))
    except ValueError:
        return 1


def _cached_plans(key: tuple, build: Callable[[], tuple]) -> tuple:
    """The plans of ``key`` from the bounded cache (``PLAN_CACHE`` shapes, least recently used
    evicted), built by ``build()`` when absent."""
    if key in _PLANS:
        _PLANS.move_to_end(key)
        return _PLANS[key]
    plans = build()
    _PLANS[key] = plans
    while len(_PLANS) > PLAN_CACHE:
        _PLANS.popitem(last=False)
    return plans


def _pruned_plans(shape: tuple[int, int], pad: tuple[int, int], threads: int):
    """FFTW plans of the pruned product (module doc) for the window ``shape`` padded to ``pad``
    (kept in the bounded cache): the real input (Py, nx), the spectrum (Py/2+1, Px), its
    product buffer, the output (Py, nx) and the four 1-D plans."""

    def build():
        (_, nx), (py, px) = shape, pad
        real = pyfftw.empty_aligned((py, nx), "float64")
        half = pyfftw.empty_aligned((py // 2 + 1, px), "complex128")
        product = pyfftw.empty_aligned((py // 2 + 1, px), "complex128")
        result = pyfftw.empty_aligned((py, nx), "float64")
        options = dict(
            flags=("FFTW_MEASURE",), threads=threads, planning_timelimit=PLAN_SECONDS / 2
        )
        plans = (
            pyfftw.FFTW(real, half[:, :nx], axes=(0,), **options),
            pyfftw.FFTW(half, product, axes=(1,), **options),
            pyfftw.FFTW(product, half, axes=(1,), direction="FFTW_BACKWARD", **options),
            pyfftw.FFTW(half[:, :nx], result, axes=(0,), direction="FFTW_BACKWARD", **options),
        )
        real[...] = 0.0
        return real, half, product, result, plans

    return _cached_plans(("pruned", shape, pad, threads), build)


def plan_window(shape: tuple[int, int], threads: int | None = None) -> None:
    """Measure the FFTW plans of the non-periodic product on an ``shape`` = (ny, nx) window now
    (kept in the bounded plan cache). Worker processes forked afterwards inherit them and
    FFTW's wisdom, so they do not measure again.

    Parameters
    ----------
    shape : (ny, nx)
        The window.
    threads : int, optional
        FFT threads (default :func:`fft_threads`).
    """
    ny, nx = (int(v) for v in shape)
    pad = (
        scipy.fft.next_fast_len(2 * ny - 1, real=True),
        scipy.fft.next_fast_len(2 * nx - 1, real=True),
    )
    _pruned_plans((ny, nx), pad, fft_threads() if threads is None else int(threads))


def _plans(shape: tuple[int, int], threads: int):
    """FFTW plans of the real transforms of ``shape`` (kept in the bounded cache): the real
    input and spectrum arrays, the forward plan, the spectrum input and the backward plan."""

    def build():
        half = (shape[0], shape[1] // 2 + 1)
        real = pyfftw.empty_aligned(shape, "float64")
        spectrum_out = pyfftw.empty_aligned(half, "complex128")
        spectrum_in = pyfftw.empty_aligned(half, "complex128")
        result = pyfftw.empty_aligned(shape, "float64")
        options = dict(
            axes=(0, 1), flags=("FFTW_MEASURE",), threads=threads, planning_timelimit=PLAN_SECONDS
        )
        forward = pyfftw.FFTW(real, spectrum_out, direction="FFTW_FORWARD", **options)
        backward = pyfftw.FFTW(spectrum_in, result, direction="FFTW_BACKWARD", **options)
        return real, forward, spectrum_in, backward

    return _cached_plans((shape, threads), build)


class FFTOperator:
    """Static influence operator ``G`` [m N-1] on an ny x nx grid as an FFT product.

    Parameters
    ----------
    kernel : ndarray
        Non-periodic: ``g_static`` on the centred offsets (2ny-1, 2nx-1) (or larger: the central
        part is taken). Periodic: the cell's periodic kernel (ny, nx), offset (0, 0) at [0, 0].
    shape : (ny, nx)
    periodic : bool
        A periodic cell instead of a zero-padded window.
    threads : int, optional
        FFT threads (default :func:`fft_threads`).
    pruned : bool
        Non-periodic only: the pruned 1-D passes (default) or the plain 2-D transform (module
        doc, "Pruned transforms").
    """

    def __init__(
        self,
        kernel: np.ndarray,
        shape: tuple[int, int],
        periodic: bool = False,
        threads: int | None = None,
        pruned: bool = True,
    ):
        ny, nx = (int(s) for s in shape)
        self.shape = (ny, nx)
        self.periodic = periodic
        kernel = np.asarray(kernel, dtype=float)
        if periodic:
            if kernel.shape != (ny, nx):
                raise ValueError(f"periodic kernel {kernel.shape} does not match the cell {shape}")
            pad = (ny, nx)
            embedded = kernel
            self._cell = kernel
            self.diagonal = float(kernel[0, 0])
        else:
            cy, cx = (kernel.shape[0] - 1) // 2, (kernel.shape[1] - 1) // 2
            if cy < ny - 1 or cx < nx - 1:
                raise ValueError(f"kernel {kernel.shape} is too small for the grid {shape}")
            kernel = kernel[cy - (ny - 1) : cy + ny, cx - (nx - 1) : cx + nx]
            pad = (
                scipy.fft.next_fast_len(2 * ny - 1, real=True),
                scipy.fft.next_fast_len(2 * nx - 1, real=True),
            )
            embedded = np.zeros(pad)
            iy = np.arange(-(ny - 1), ny) % pad[0]
            ix = np.arange(-(nx - 1), nx) % pad[1]
            embedded[iy[:, None], ix[None, :]] = kernel
            self._kernel = kernel
            self.diagonal = float(kernel[ny - 1, nx - 1])
        self.pad = pad
        self.threads = fft_threads() if threads is None else int(threads)
        self.pruned = bool(pruned) and not periodic
        if self.pruned:
            self._pruned = _pruned_plans((ny, nx), pad, self.threads)
            # the kernel's spectrum in the same layout (rfft along y, then fft along x); the
            # wrapped kernel fills the whole padded grid, so it is transformed unpruned, once
            self.kernel_hat = np.fft.fft(np.fft.rfft(embedded, axis=0), axis=1)
        else:
            self._real, self._forward, self._spectrum, self._backward = _plans(pad, self.threads)
            self._real[...] = embedded
            self.kernel_hat = self._forward().copy()
        self.products = 0
        # changed elements below which kernel columns (~1.5 ns per point each) beat a product
        # (two FFTs of the padded grid, ~2.5 P log2 P flops each at ~1-2 Gflop/s)
        p = pad[0] * pad[1]
        self.column_limit = int(max(4, 2.0 * p * math.log2(p) / (ny * nx) / 4))

    def columns(self, flat: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Displacements [m] (ny, nx) of forces ``values`` [N] on the few elements ``flat``
        (flat indices), by summing kernel columns: cheaper than a product for few elements.

        Parameters
        ----------
        flat : ndarray
            Flat indices ``iy * nx + ix`` of the loaded elements.
        values : ndarray
            Their forces [N].
        """
        ny, nx = self.shape
        out = np.zeros((ny, nx))
        iy, ix = np.divmod(np.asarray(flat), nx)
        for y, x, v in zip(iy, ix, values, strict=True):
            if self.periodic:
                out += v * np.roll(self._cell, (y, x), axis=(0, 1))
            else:
                out += v * self._kernel[ny - 1 - y : 2 * ny - 1 - y, nx - 1 - x : 2 * nx - 1 - x]
        return out

    def matvec(self, force: np.ndarray) -> np.ndarray:
        """Displacements [m] (ny, nx) under element forces [N] (ny, nx).

        Parameters
        ----------
        force : ndarray
            Element forces [N], shape (ny, nx).
        """
        ny, nx = self.shape
        if self.pruned:
            real, half, product, result, (down, across, back, up) = self._pruned
            real[:ny] = force  # rows ny.. stay zero (set once, never written)
            half[:, nx:] = 0.0  # the columns the first pass skips are zero in the input
            down()
            across()
            np.multiply(product, self.kernel_hat, out=product)
            back()
            up()
            self.products += 1
            return result[:ny].copy()
        self._real[...] = 0.0
        self._real[:ny, :nx] = force
        spectrum = self._forward()
        np.multiply(spectrum, self.kernel_hat, out=self._spectrum)
        self.products += 1
        return self._backward()[:ny, :nx].copy()

    def flops(self) -> float:
        """Floating-point operations of one product (two real FFTs, ~2.5 P log2 P each)."""
        p = self.pad[0] * self.pad[1]
        return 2 * 2.5 * p * math.log2(p) + 6 * p


@dataclass
class RigidSolution:
    """One converged rigid contact state on the grid.

    force : (ny, nx) [N];  gap : (ny, nx) [m], G F - b (0 on the contact set);
    approach : [m];  total_force : [N];  contact : bool (ny, nx);  iterations : CG iterations;
    residual : max |gap| over the contact set / scale.
    """

    force: np.ndarray
    gap: np.ndarray
    approach: float
    total_force: float
    contact: np.ndarray
    iterations: int
    residual: float


def constrained_cg(
    operator: FFTOperator,
    heights: np.ndarray,
    approach: float | None = None,
    load: float | None = None,
    start: np.ndarray | None = None,
    tolerance: float = 1e-10,
    max_iterations: int = 5000,
    restart: str = "safeguarded",
) -> RigidSolution:
    """Rigid contact of the road ``heights`` (ny, nx) [m] with the tread (Polonsky & Keer; module
    doc), under displacement (``approach`` [m] from first touch) or force control (``load`` [N]).

    ``start``: forces [N] of a nearby solution (warm start). Raises :class:`SolverError` when the
    tolerance is not met within ``max_iterations``.

    Parameters
    ----------
    operator : FFTOperator
        The influence operator G of the window.
    heights : ndarray
        Road heights [m], shape (ny, nx).
    approach : float, optional
        Approach [m] from first touch (displacement control).
    load : float, optional
        Total force [N] to hold (force control).
    start : ndarray, optional
        Forces [N] of a nearby solution (warm start).
    tolerance : float
        Largest gap on the contact set, relative to the penetration scale [1].
    max_iterations : int
        Iterations before :class:`SolverError`.
    restart : {"safeguarded", "entering"}
        When the conjugate directions restart (module doc, "Restarts"): only when many points
        enter the contact set or the direction stops descending (``"safeguarded"``, default,
        ~2x fewer iterations), or whenever any point enters (``"entering"``: Polonsky & Keer's
        own rule, the plain reference).
    """
    if (approach is None) == (load is None):
        raise ValueError("give exactly one of approach (displacement control) or load")
    if restart not in RESTARTS:
        raise ValueError(f"restart must be one of {RESTARTS}, not {restart!r}")
    rule = restart
    z = np.asarray(heights, dtype=float)
    if z.shape != operator.shape:
        raise ValueError(f"heights {z.shape} do not match the operator {operator.shape}")
    free = z - float(z.max())  # free penetration at approach 0: <= 0, 0 at the top
    force_control = load is not None
    if force_control:
        if load <= 0:
            return RigidSolution(np.zeros_like(z), -free, 0.0, 0.0, free > 0, 0, 0.0)
        b = free
    else:
        b = free + approach
        if approach <= 0:
            return RigidSolution(
                np.zeros_like(z), -b, approach, 0.0, np.zeros(z.shape, bool), 0, 0.0
            )
    # initial forces: the warm start, else local (diagonal) estimates of the penetration
    if start is not None and np.any(start > 0):
        force = np.maximum(np.asarray(start, dtype=float), 0.0)
    else:
        force = np.maximum(b if not force_control else free + 1e-3 * np.ptp(z), 0.0)
        force = force / operator.diagonal
        if not np.any(force > 0):
            force = (free == 0.0).astype(float)
    if force_control:
        force *= load / force.sum()
    u = operator.matvec(force)
    exact = True  # u = G F from a full product (not updated incrementally)
    since_exact = 0
    direction = np.zeros_like(z)
    restart = True
    g_old = 1.0
    shift = 0.0
    scale = None
    residual = np.inf
    for iteration in range(1, max_iterations + 1):
        contact = force > 0
        gap = u - b
        if force_control:
            shift = float(gap[contact].mean())  # the approach adjusts so that the load is held
            gap = gap - shift
        gap_contact = np.where(contact, gap, 0.0)
        if scale is None:
            scale = float(np.max(b)) if not force_control else float(shift)
        scale = max(float(shift) if force_control else scale, 1e-300)
        # convergence of the previous update: the set is settled and the gap closed on it
        residual = float(np.max(np.abs(gap_contact))) / scale
        penetrating = (~contact) & (gap < -tolerance * scale)
        if iteration > 1 and residual <= tolerance and not penetrating.any():
            if exact:
                break
            u = operator.matvec(force)  # confirm on the exact displacements
            exact, since_exact = True, 0
            continue
        g_now = float(np.vdot(gap_contact, gap_contact))
        if restart:
            direction = gap_contact
        else:
            direction = gap_contact + (g_now / g_old) * direction
            direction[~contact] = 0.0
            if np.vdot(gap_contact, direction) <= 0.0:  # no longer a descent direction
                direction = gap_contact
        r_raw = operator.matvec(direction)
        r = r_raw - float(r_raw[contact].mean()) if force_control else r_raw
        denominator = float(np.vdot(r[contact], direction[contact]))
        tau = float(np.vdot(gap_contact, direction)) / denominator if denominator > 0 else 0.0
        trial = force - tau * direction
        new = np.maximum(trial, 0.0)
        overlap = (new == 0.0) & (gap < 0.0)
        entering = int(np.count_nonzero(overlap))
        if entering:
            # points entering take the step's force for their penetration; a degenerate step
            # (one point in contact, zero direction) takes the local stiffness 1/G_ee instead
            step = tau if tau > 0 else 1.0 / operator.diagonal
            new[overlap] -= step * gap[overlap]
        if rule == "entering":
            restart = entering > 0
        else:
            restart = entering > RESTART_FRACTION * max(int(np.count_nonzero(contact)), 1)
        factor = load / new.sum() if force_control and new.any() else 1.0
        if not new.any():
            restart = True
            continue
        # u of the new forces: the CG part from r_raw, the clipped and entering points (few,
        # once the set settles) by kernel columns; a full product when many changed or
        # periodically, so that rounding does not accumulate
        changed = np.flatnonzero((new != trial).ravel())
        since_exact += 1
        if changed.size <= operator.column_limit and since_exact < REFRESH:
            u = u - tau * r_raw
            if changed.size:
                u += operator.columns(changed, (new - trial).ravel()[changed])
            exact = False
        else:
            u = operator.matvec(new)
            exact, since_exact = True, 0
        force = new
        if factor != 1.0:
            force *= factor
            u *= factor
        g_old = max(g_now, 1e-300)
    else:
        raise SolverError(
            f"constrained conjugate gradients did not converge in {max_iterations} iterations "
            f"(max gap on the contact set {residual:.3g} of the penetration scale, tolerance "
            f"{tolerance:.3g})",
            "raise [reference] max_iterations or loosen [reference] tolerance",
        )
    contact = force > 0
    gap = u - b
    if force_control:
        delta = float(np.mean((u - free)[contact]))
        gap = u - free - delta
    else:
        delta = float(approach)
    return RigidSolution(force, gap, delta, float(force.sum()), contact, iteration - 1, residual)


def closed_set_stiffness(
    operator: FFTOperator,
    contact: np.ndarray,
    tolerance: float = 1e-10,
    max_iterations: int = 5000,
    start: np.ndarray | None = None,
) -> tuple[float, np.ndarray]:
    """Tangent stiffness ``K = 1^T G_SS^{-1} 1`` [N m-1] of the contact set ``contact`` and the
    force increments per unit approach [N m-1] (ny, nx): conjugate gradients for
    ``G_SS x = 1`` on the set (relative residual ``tolerance``).

    Parameters
    ----------
    operator : FFTOperator
        The influence operator G.
    contact : ndarray
        The contact set, bool (ny, nx).
    tolerance : float
        Relative residual of the conjugate gradients [1].
    max_iterations : int
        Iterations before :class:`SolverError`.
    start : ndarray, optional
        Warm start of the force increments per unit approach [N m-1].
    """
    mask = np.asarray(contact, bool)
    if not mask.any():
        return 0.0, np.zeros(mask.shape)
    x = np.zeros(mask.shape) if start is None else np.where(mask, start, 0.0)
    rhs = mask.astype(float)
    residual = rhs - np.where(mask, operator.matvec(x), 0.0) if x.any() else rhs.copy()
    direction = residual.copy()
    rr = float(np.vdot(residual, residual))
    target = (tolerance**2) * float(mask.sum())
    for _ in range(max_iterations):
        if rr <= target:
            break
        q = np.where(mask, operator.matvec(direction), 0.0)
        alpha = rr / float(np.vdot(direction, q))
        x += alpha * direction
        residual -= alpha * q
        rr_new = float(np.vdot(residual, residual))
        direction = residual + (rr_new / rr) * direction
        rr = rr_new
    else:
        raise SolverError(
            "conjugate gradients for the contact stiffness did not converge",
            "raise [reference] max_iterations or loosen [reference] tolerance",
        )
    return float(x.sum()), x


def solve_rigid_dense(kernel: np.ndarray, heights: np.ndarray, approach: float) -> np.ndarray:
    """Reference: the dense active-set rigid solve (:func:`contact.solver.newton.
    solve_rigid_step`) of the same problem; forces [N] (ny, nx). Small grids only.

    Parameters
    ----------
    kernel : ndarray
        g_static on centred offsets [m N-1].
    heights : ndarray
        Road heights [m] (ny, nx).
    approach : float
        Approach [m] from first touch.
    """
    from tyreroad.contact.solver.newton import solve_rigid_step
    from tyreroad.contact.solver.operator import Compliance

    z = np.asarray(heights, dtype=float)
    ny, nx = z.shape
    cy, cx = (kernel.shape[0] - 1) // 2, (kernel.shape[1] - 1) // 2
    central = kernel[cy - (ny - 1) : cy + ny, cx - (nx - 1) : cx + nx]
    b = (z - z.max() + approach).ravel()
    state = solve_rigid_step(Compliance(central, (ny, nx)), b)
    return state.force.reshape(ny, nx)

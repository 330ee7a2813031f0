"""Rolling contact in the road frame: a rigid wheel (belt) carrying the tread layer rolls over a
road strip at constant speed, frictionless normal contact, no slip.

Idealisation (stated here and in the README). Rolling without slip means the tread material that
touches road element e stays over it during the passage, so in the road frame the element grid is
the road strip, the tread's Green's functions are those of the stationary flat layer (the layer's
curvature is neglected: R >> h), and only the belt moves. The undeformed tread surface over
element e at time t is

    z2_e(t) = z2_ref - delta(t) + (x_e - X(t))^2 / (2 R) + (y_e - Y)^2 / (2 R_y) + relief_e,

a parabola: the small-angle form of the circle of radius R (and crown radius R_y; inf: a
cylinder), accurate while the contact half-length is << R. X(t) = start + v t; z2_ref = the
highest road element of the strip (delta = 0: the undeformed wheel bottom at that height). It
neglects belt flexibility, the layer's curvature, tangential (friction) forces and slip.

Tread-pattern relief (``relief_e``, :func:`tread_relief`): a height map of the tread surface in
the tread's own coordinates (arc length s along the circumference 2 pi R, its period; lateral
y - Y), > 0 where the surface lies recessed. Without slip the tread material over road cell e
stays over it for the whole passage, so relief_e is constant in time for a cell: the relief at
``s = (x_e - start + phase) mod 2 pi R``. Grooves are elements *without rubber*: they carry no
force whatever the gap (springs formulation: their law is zero). The layer's Green's functions
stay those of the unbroken flat layer: a groove removes the contact, not the rubber's
stiffness around it (neglected, as the layer's curvature is).

Each time step N solves the contact of the Andersson & Kropp model (2008,
doi:10.1016/j.jsv.2008.04.013, eqs. 29-33: springs; or the rigid formulation) with the gap of
the wheel at X_N, with the per-step solvers of :mod:`tyreroad.contact.solver.newton` on the
instantaneous compliance G1 = dt g[0]. Loading: a prescribed approach, or a constant load (delta
solved each step by Newton on the scalar equation sum F = load with the tangent stiffness of the
step's linearised system, dF/d delta = 1^T S (I + S G1 S)^-1 S 1), or with ``wheel_mass`` a
vertical degree of freedom m delta'' = load - sum F integrated by the implicit Newmark average
acceleration rule (beta = 1/4, gamma = 1/2, unconditionally stable, no numerical damping), whose
residual m a(delta) - load + F(delta) is solved by the same scalar Newton.

Only elements near the wheel cost anything per step:

* the **candidate window**: ``window`` columns of the strip (all rows) centred on the wheel; only
  they can touch (checked every step: an edge column carrying force is an error, not a silent
  truncation). The per-step solve and its factorisation live on this window; the compliance is
  translation invariant, so one :class:`Compliance` serves every position.
* the **history** (eq. 14, 29) is exact: the Green's functions have a finite reach in space (the
  offsets of greens.nc, L columns; beyond them g is zero, as for the whole-strip solve) and in
  time (Ng steps). Forces are sent to *segments*: a segment receives the forces of the steps
  while the window's first column lies in its S columns and holds them in a partitioned spectral
  convolution (:class:`tyreroad.contact.solver.history.SpectralHistory`) on its own grid of
  S + window + L columns, which contains every receiver its forces can reach. It is dropped when
  the window has moved past that reach or Ng steps after its last force. The history of the
  window is the sum over the live segments (at most ~2-3); what leaves the window is kept exactly
  as long as it acts. All segments share one set of kernel spectra.

Outputs per step: X, delta, total force, the horizontal reaction on the wheel at the step's
time (resistance) ``F_r = sum_e F_e (x_e - X_N) / R`` and the power delivered to the tread
``P = sum_e F_e[N] (w_e[N] - w_e[N-1]) / dt``. The force F[N] is held over the step
((N-1) dt, N dt] (the convention of g), so P dt is the exact work of the contact forces on the
tread during the step. The work of the wheel on the contact over the step is, exactly (the
parabola's difference of squares), ``sum_e F_e[N] (z2_e[N-1] - z2_e[N]) = F_tot (delta_N -
delta_{N-1}) + v dt (F_r + F_tot v dt / (2 R))``: it exceeds v dt F_r by the hold scheme's own
dissipation F_tot v^2 dt^2 / (2 R), which vanishes with dt (an elastic tread has F_r = 0 exactly
by symmetry, and takes in only that). Hence at steady state mean P = v (mean F_r + F_tot v dt /
(2R)) up to the springs' stored work and the contact-entry term (elements closing within a
step).

Accuracy against the continuous problem (measured; the two-method agreement in tests/
test_rolling.py). The held force of step N acts on average dt/2 before t_N, so the tread's
response leads by dt/2 (to first order its compliance is U_z(k, omega) exp(i omega dt/2), plus
the taper's and the record's effects, all contained in the z-transform of the sampled g). The
viscoelastic lag is shortened and the resistance comes out low, at first order in dt: with a
bonded 4 mm Zener tread (tau = 1 ms, 0.5 mm elements, crowned wheel R = 50 mm, 12 N, 2 m/s)
-3.4 % at 25.6 kHz and -2.2 % at 51.2 kHz against the moving-frame method with U_z; the record
length does not matter (512 or 1024 samples: 0.05 %). Evaluated with the same sampled kernel
(:class:`tyreroad.contact.solver.moving_frame.SampledCompliance`) the moving-frame method
reproduces the time stepping to -0.16 % (25.6 kHz) and +0.19 % (51.2 kHz): the gap is the
time discretisation, not the method. Its size is set by dt against the relaxation times at low
speed (-3.6 % with tau = 0.25 ms at 25.6 kHz) and by the travel per step v dt against the
contact length at high speed (-12 % at one element per step, -29 % at two, ~9 mm contact):
choose greens.sampling_frequency so that both are small. The reaction is taken at X_N, the
position the step's forces were solved for; at X_{N-1/2} (the work-conjugate form) it would
also carry the hold dissipation F_tot v dt / (2R) as a spurious resistance. In space, the fixed
road grid adds a small loss of its own: the wheel passing the elements excites the tread at
v/a, which dissipates when v/a lies near the loss peak (+1 % at 0.8 m/s, tau = 0.25 ms, 0.5 mm
elements, 18 elements of contact; +4.5 % with 9; it vanishes with the element size).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from tyreroad.contact.interface.laws import SpringLaw
from tyreroad.contact.solver.history import DenseHistory, SpectralHistory
from tyreroad.contact.solver.newton import (
    StepSolution,
    solve_rigid_step,
    solve_springs_step,
    tangent_stiffness,
)
from tyreroad.contact.solver.operator import Compliance
from tyreroad.errors import InputError, SolverError


@dataclass(frozen=True)
class Wheel:
    """The rolling wheel. speed v [m s-1]; radius R [m]; crown_radius R_y [m] (inf: cylinder);
    start: wheel centre x at t = 0 [m] (strip coordinates); lateral: wheel centre y [m] (None:
    the middle of the strip); load [N] or approach [m] (exactly one); wheel_mass [kg] (0: none)."""

    speed: float
    radius: float
    crown_radius: float = math.inf
    start: float = 0.0
    lateral: float | None = None
    load: float | None = None
    approach: float | None = None
    wheel_mass: float = 0.0


def wheel_height(x: np.ndarray, y: np.ndarray, centre_x: float, centre_y: float, wheel: Wheel):
    """Height [m] of the undeformed wheel surface above its lowest point at (x, y).

    The parabola (x - X)^2/(2R) + (y - Y)^2/(2R_y), the small-angle form of the circle of
    radius R (and crown radius R_y; inf: a cylinder, no term across).

    Parameters
    ----------
    x : ndarray
        Along-track coordinates [m] (strip coordinates), broadcast against ``y``.
    y : ndarray
        Lateral coordinates [m], broadcast against ``x``.
    centre_x : float
        Wheel centre X along the strip [m].
    centre_y : float
        Wheel centre Y across the strip [m].
    wheel : Wheel
        The wheel; its ``radius`` R [m] and ``crown_radius`` R_y [m] are used.

    Returns
    -------
    ndarray
        Height of the wheel surface above its lowest point [m], the broadcast shape of x and y.
    """
    across = (
        0.0 if math.isinf(wheel.crown_radius) else (y - centre_y) ** 2 / (2 * wheel.crown_radius)
    )
    return (x - centre_x) ** 2 / (2 * wheel.radius) + across


def tread_relief(
    x: np.ndarray,
    y: np.ndarray,
    start: float,
    centre_y: float,
    circumference: float,
    phase: float = 0.0,
    groove_pitch: float | None = None,
    groove_width: float = 0.0,
    longitudinal_grooves: tuple[float, ...] = (),
    longitudinal_width: float = 0.0,
    height_map: np.ndarray | None = None,
    map_spacing: tuple[float, float] | None = None,
) -> np.ndarray:
    """The tread-pattern relief over each road cell [m]: ``relief_e`` of the undeformed tread
    surface, NaN where the tread has no rubber (a groove).

    Road cell (x_e, y_e) is touched by tread coordinates ``s = (x_e - start + phase) mod C``
    (C the circumference; rolling without slip) and ``y_t = y_e - Y``. Transverse grooves
    (across the tread) of width w repeat along s every pitch p, rounded to a whole number of
    pitches around the circumference (C / round(C / p)), the first starting at s = 0;
    longitudinal grooves of width w_l are centred at the lateral positions given; a height map
    (rows y_t centred on the wheel centre, columns s from 0, spacing (ds, dy); NaN: no rubber)
    repeats along s with its own length (a pattern pitch, or the whole circumference) and is
    read at the nearest sample; beyond its width the relief is 0.

    Parameters
    ----------
    x : ndarray (nx,)
        Road cell centres along the strip [m].
    y : ndarray (ny,)
        Road cell centres across the strip [m].
    start : float
        Wheel centre x at t = 0 [m] (tread coordinate s = phase touches there).
    centre_y : float
        Wheel centre Y [m].
    circumference : float
        Tread circumference 2 pi R [m] (the period along s).
    phase : float
        Tread coordinate s [m] at the wheel's contact point at t = 0.
    groove_pitch : float, optional
        Pitch of the transverse grooves along the circumference [m] (None: none).
    groove_width : float
        Width of the transverse grooves along s [m].
    longitudinal_grooves : tuple of float
        Lateral centres of the longitudinal grooves from the wheel centre [m].
    longitudinal_width : float
        Width of the longitudinal grooves [m].
    height_map : ndarray (my, ms), optional
        Relief [m] on the tread's grid (NaN: no rubber).
    map_spacing : (float, float), optional
        Sample spacing (ds, dy) of ``height_map`` [m].

    Returns
    -------
    ndarray (ny, nx)
        Relief [m] over each road cell (NaN: no rubber).
    """
    s = np.mod(np.asarray(x, float) - start + phase, circumference)[None, :]
    yt = (np.asarray(y, float) - centre_y)[:, None]
    relief = np.zeros((yt.size, s.size))
    if height_map is not None:
        hmap = np.asarray(height_map, float)
        ds, dy = map_spacing
        rows = np.rint(yt[:, 0] / dy + (hmap.shape[0] - 1) / 2).astype(int)
        cols = np.rint(s[0] / ds).astype(int) % hmap.shape[1]
        inside = (rows >= 0) & (rows < hmap.shape[0])
        relief[inside] = hmap[rows[inside][:, None], cols[None, :]]
    groove = np.zeros(relief.shape, bool)
    if groove_pitch:
        pitch = circumference / max(1, round(circumference / groove_pitch))
        groove |= np.broadcast_to(np.mod(s, pitch) < groove_width, relief.shape)
    for centre in longitudinal_grooves:
        groove |= np.broadcast_to(np.abs(yt - centre) < longitudinal_width / 2, relief.shape)
    relief[groove] = np.nan
    return relief


class _NoRubber:
    """A spring law with no force on the elements without rubber (``mask``, strip-flat index):
    force and stiffness zero there whatever the compression."""

    def __init__(self, law: SpringLaw, mask: np.ndarray):
        self.law, self.mask = law, np.asarray(mask, bool).ravel()

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        force, stiff = self.law.evaluate(compression, index)
        off = self.mask[np.broadcast_to(index, np.shape(force))]
        return np.where(off, 0.0, force), np.where(off, 0.0, stiff)


def crop_kernel(kernel: np.ndarray, ny: int, nx: int) -> np.ndarray:
    """A centred-offset kernel cropped or zero-padded to the offsets of an ny x nx grid.

    Offsets the input does not hold are zero in the output (the Green's functions' finite reach);
    offsets beyond the grid's are dropped.

    Parameters
    ----------
    kernel : ndarray (..., 2 my - 1, 2 mx - 1)
        Kernel on centred offsets (index my - 1, mx - 1 is offset 0), any units; leading axes
        (e.g. time) are kept.
    ny : int
        Rows of the target grid.
    nx : int
        Columns of the target grid.

    Returns
    -------
    ndarray (..., 2 ny - 1, 2 nx - 1)
        The kernel on the target grid's centred offsets, same units.
    """
    my, mx = (kernel.shape[-2] + 1) // 2, (kernel.shape[-1] + 1) // 2
    out = np.zeros(kernel.shape[:-2] + (2 * ny - 1, 2 * nx - 1))
    cy, cx = min(my, ny), min(mx, nx)
    out[..., ny - cy : ny + cy - 1, nx - cx : nx + cx - 1] = kernel[
        ..., my - cy : my + cy - 1, mx - cx : mx + cx - 1
    ]
    return out


class _Segment:
    """One history segment: its grid starts at strip column ``first`` and has ``width`` columns;
    it receives forces while ``receiving``."""

    def __init__(self, history, first: int, width: int, receive_until: int):
        self.history = history
        self.first = first
        self.width = width
        self.receive_until = receive_until  # receives while the window's first column < this
        self.last_force_step = -1


class WindowedHistory:
    """The exact history term of a moving window on a long strip (see the module docstring).

    g : (Ng, 2 my - 1, 2 mx - 1) Green's functions [m N-1 s-1]; dt [s]; ny rows; window: columns
    of the candidate window; segment: S, columns of window start per segment (default window +
    reach); kind: 'spectral' or 'dense' (reference) per segment."""

    def __init__(
        self,
        g: np.ndarray,
        dt: float,
        ny: int,
        window: int,
        segment: int | None = None,
        kind: str = "spectral",
    ):
        self.ng = g.shape[0]
        self.ny = ny
        self.window = window
        self.reach = (g.shape[-1] - 1) // 2  # L: the largest column offset g holds
        self.segment = int(segment or (window + self.reach))
        self.width = self.segment + window + self.reach
        self.dt = dt
        self.kind = kind
        kernel = crop_kernel(np.asarray(g, float), ny, self.width)
        if kind == "spectral":
            self._template = SpectralHistory(kernel, dt, (ny, self.width))
        elif kind == "dense":
            self._template = DenseHistory(kernel, dt, (ny, self.width))
        else:
            raise ValueError(f"unknown history kind {kind!r}")
        self.segments: list[_Segment] = []
        self.steps = 0

    def _new_history(self):
        return self._template.spawn()  # fresh state, shared kernel spectra and plans

    def _open(self, first: int) -> _Segment:
        seg = _Segment(self._new_history(), first, self.width, first + self.segment)
        self.segments.append(seg)
        return seg

    def fill(self, first_column: int, force: np.ndarray) -> None:
        """Start at rest: take ``force`` on the window at ``first_column`` as having acted forever.

        Opens the first segment and fills its history with the constant force (the initial static
        state of the run).

        Parameters
        ----------
        first_column : int
            Strip column of the window's first column.
        force : ndarray (ny, window)
            Element forces [N] of the rest state on the window.
        """
        seg = self._open(first_column)
        grid = np.zeros((self.ny, self.width))
        grid[:, : self.window] = force
        seg.history.fill(grid)
        seg.last_force_step = 0

    def history(self, first_column: int) -> np.ndarray:
        """History term w_old [m] of the coming step on the window at ``first_column`` (eq. 14, 29).

        The sum over the live segments of their histories on the window's columns.

        Parameters
        ----------
        first_column : int
            Strip column of the window's first column in the coming step.

        Returns
        -------
        ndarray (ny, window)
            Displacement [m] due to the forces of all earlier steps.
        """
        out = np.zeros((self.ny, self.window))
        for seg in self.segments:
            lo = first_column - seg.first
            if lo >= seg.width:
                continue
            part = seg.history.history()
            hi = min(seg.width, lo + self.window)
            out[:, : hi - lo] += part[:, lo:hi]
        return out

    def push(self, first_column: int, force: np.ndarray) -> None:
        """Record the solved force of the window at ``first_column`` for the step just finished.

        Opens a new receiving segment when the window's first column has moved past the current
        one's S columns, advances every live segment by one step, and drops the segments whose
        forces no longer reach the window or have faded out (Ng steps after their last force).

        Parameters
        ----------
        first_column : int
            Strip column of the window's first column in the step just solved.
        force : ndarray (ny, window)
            Element forces [N] of that step on the window.
        """
        self.steps += 1
        if not self.segments or first_column >= self.segments[-1].receive_until:
            self._open(first_column)
        receiver = self.segments[-1]
        for seg in self.segments:
            grid = np.zeros((self.ny, self.width))
            if seg is receiver and np.any(force):
                lo = first_column - seg.first
                grid[:, lo : lo + self.window] = force
                seg.last_force_step = self.steps
            seg.history.push(grid)
        # drop segments whose forces no longer reach the window or have faded out
        self.segments = [
            s
            for s in self.segments
            if s is receiver
            or (first_column < s.first + s.width and self.steps - s.last_force_step < self.ng)
        ]


class WholeStripHistory:
    """Reference: one history on the whole strip (the cost the window avoids)."""

    def __init__(self, g: np.ndarray, dt: float, ny: int, nx: int, window: int, kind="spectral"):
        kernel = crop_kernel(np.asarray(g, float), ny, nx)
        cls = SpectralHistory if kind == "spectral" else DenseHistory
        self.h = cls(kernel, dt, (ny, nx))
        self.ny, self.nx, self.window = ny, nx, window

    def fill(self, first_column: int, force: np.ndarray) -> None:
        """Start at rest: take ``force`` on the window at ``first_column`` as having acted forever.

        Parameters
        ----------
        first_column : int
            Strip column of the window's first column.
        force : ndarray (ny, window)
            Element forces [N] of the rest state; zero on the rest of the strip.
        """
        grid = np.zeros((self.ny, self.nx))
        grid[:, first_column : first_column + self.window] = force
        self.h.fill(grid)

    def history(self, first_column: int) -> np.ndarray:
        """History term w_old [m] of the coming step on the window's columns (whole-strip history).

        Parameters
        ----------
        first_column : int
            Strip column of the window's first column in the coming step.

        Returns
        -------
        ndarray (ny, window)
            Displacement [m] due to the forces of all earlier steps.
        """
        return self.h.history()[:, first_column : first_column + self.window]

    def push(self, first_column: int, force: np.ndarray) -> None:
        """Record the solved force of the window at ``first_column`` for the step just finished.

        Parameters
        ----------
        first_column : int
            Strip column of the window's first column in the step just solved.
        force : ndarray (ny, window)
            Element forces [N] of that step; zero on the rest of the strip.
        """
        grid = np.zeros((self.ny, self.nx))
        grid[:, first_column : first_column + self.window] = force
        self.h.push(grid)


@dataclass
class RollingResult:
    """Time series of a rolling run (arrays over steps) and force maps in the wheel frame."""

    time: np.ndarray
    wheel_position: np.ndarray
    approach: np.ndarray
    total_force: np.ndarray
    resistance_force: np.ndarray
    input_power: np.ndarray
    active_elements: np.ndarray
    spring_work: np.ndarray  # sum_e F_e[N] (zeta_e[N] - zeta_e[N-1]) [J] per step
    frame_time: np.ndarray
    frame_force: np.ndarray  # (frame, ny, window) [N]
    frame_offset: np.ndarray  # x of the window's centre column minus X [m]
    window_x: np.ndarray  # (window,) column centres relative to the centre column [m]
    y: np.ndarray
    dt: float
    speed: float
    radius: float
    crown_radius: float
    formulation: str
    last_force: np.ndarray = field(default=None)  # (ny, window) [N] at the last step
    last_first_column: int = 0


def roll(
    g: np.ndarray,
    dt: float,
    road: np.ndarray,
    element_size: float,
    wheel: Wheel,
    steps: int,
    law: SpringLaw | None = None,
    formulation: str = "springs",
    window: int | None = None,
    frame_every: int = 0,
    g_static: np.ndarray | None = None,
    whole_strip: bool = False,
    history_kind: str = "spectral",
    tolerance: float = 1e-10,
    load_tolerance: float = 1e-9,
    progress: Callable[[int, int, str], None] | None = None,
    engine: bool = True,
    relief: np.ndarray | None = None,
) -> RollingResult:
    """Roll ``wheel`` over a road strip for ``steps`` time steps of ``dt`` [s].

    The run starts from the static rest state at X(0) (solved with ``g_static``, taken as having
    acted forever), then solves the contact of each step N at X_N = start + v N dt on the moving
    candidate window (see the module docstring).

    Parameters
    ----------
    g : ndarray (Ng, 2 my - 1, 2 mx - 1)
        Green's functions of the tread [m N-1 s-1] on centred element offsets, time step ``dt``.
    dt : float
        Time step [s] (that of ``g``).
    road : ndarray (ny, nx)
        Element heights z1 = z_max [m] of the strip; element centres x_e = (ix + 1/2) a from the
        strip's left edge, y_e = (iy + 1/2) a.
    element_size : float
        Element side a [m].
    wheel : Wheel
        Speed, radii, start and lateral position, and the load or the approach.
    steps : int
        Time steps to run.
    law : SpringLaw, optional
        Interfacial springs (strip-flat element index ``iy * nx + ix``); needed for
        ``formulation = 'springs'``.
    formulation : str
        ``'springs'`` (eqs. 29-33) or ``'rigid'`` (rigid contact of the tread surface).
    window : int, optional
        Columns of the candidate window (default: twice the contact length of the initial static
        state plus 4, at least 8; capped at nx).
    frame_every : int
        Record a wheel-frame force map every this many steps (0: none).
    g_static : ndarray (2 my - 1, 2 mx - 1), optional
        Compliance [m N-1] of the initial rest state (default dt sum_j g[j], the discrete
        system's own).
    whole_strip : bool
        Reference mode: no window, one history on the whole strip.
    history_kind : str
        ``'spectral'`` or ``'dense'`` (reference) history per segment.
    tolerance : float
        Convergence tolerance of the per-step springs Newton solve [m].
    load_tolerance : float
        Relative tolerance [1] of the total force against the load (and of the Newmark residual).
    progress : callable, optional
        Called as ``progress(step, steps, 'rolling')`` every 256 steps and at the end.
    engine : bool
        Run the time loop in compiled code
        (:func:`tyreroad.contact.solver.rolling_engine.roll_compiled`) when it supports the case
        (rigid, or springs with :class:`~tyreroad.contact.interface.laws.SpringLaws`; windowed
        spectral history; windows up to ``rolling_engine.WINDOW_LIMIT`` elements), and windows
        beyond that limit on the footprint loops, rest state included: springs on
        :func:`tyreroad.contact.solver.rolling_footprint.roll_footprint`, rigid on
        :func:`tyreroad.contact.solver.rolling_rigid.roll_rigid_footprint` (constrained
        conjugate gradients per step); False: this readable reference loop.
    relief : ndarray (ny, nx), optional
        Tread-pattern relief over each road cell [m] (:func:`tread_relief`; > 0: the tread
        surface recessed), NaN where the tread has no rubber (those elements never carry
        force; springs formulation only).

    Returns
    -------
    RollingResult
        The time series per step and the recorded force maps.

    Raises
    ------
    InputError
        Non-positive speed, both or neither of load and approach, springs without a law, or a
        wheel leaving the strip.
    SolverError
        Contact reaching the window's (or, crowned, the strip's side) edge, or a solve that does
        not converge.
    """
    g = np.asarray(g, float)
    ny, nx = road.shape
    a = float(element_size)
    v = float(wheel.speed)
    if v <= 0:
        raise InputError(f"rolling.speed = {v} m/s", "give a speed > 0 (rolling along +x)")
    if (wheel.load is None) == (wheel.approach is None):
        raise InputError(
            "give rolling.load or rolling.approach, not both (or neither)", "keep exactly one"
        )
    if formulation == "springs" and law is None:
        raise InputError("the springs formulation needs spring laws", "give --springs")
    relief = np.zeros(road.shape) if relief is None else np.asarray(relief, float)
    if relief.shape != road.shape:
        raise InputError(
            f"the tread relief has shape {relief.shape}, the road strip {road.shape}",
            "give the relief over the strip's cells (rolling.tread_relief)",
        )
    no_rubber = np.isnan(relief)
    if no_rubber.any() and formulation == "rigid":
        raise InputError(
            "a tread pattern with grooves (elements without rubber) needs the springs formulation",
            "set contact.formulation = 'springs', or give the grooves as a finite depth in "
            "the relief map",
        )
    relief = np.where(no_rubber, 0.0, relief)
    if no_rubber.any():
        law_all, law = law, _NoRubber(law, no_rubber)
    else:
        law_all = law
    xe = (np.arange(nx) + 0.5) * a
    ye = (np.arange(ny) + 0.5) * a
    centre_y = float(ny * a / 2 if wheel.lateral is None else wheel.lateral)
    z1 = np.asarray(road, float)
    top = float(np.max(z1))
    static_kernel = dt * g.sum(axis=0) if g_static is None else np.asarray(g_static, float)

    def position(n: float) -> float:
        return wheel.start + v * n * dt

    # --- the rest state at X(0), which also sizes the window
    def static_state(first: int, width: int, delta: float | None):
        comp = Compliance(crop_kernel(static_kernel, ny, width), (ny, width))
        cols = slice(first, first + width)
        h = wheel_height(xe[cols][None, :], ye[:, None], position(0), centre_y, wheel)
        base = (z1[:, cols] - top - relief[:, cols] - h).ravel()
        idx = _flat_index(ny, nx, first, width)
        return _solve_loaded(
            comp, base, law, idx, formulation, wheel.load, delta, tolerance, load_tolerance
        )

    x0_col = int(math.floor(position(0) / a))
    if whole_strip:
        window = nx
    if window is None:
        probe = min(nx, 48)
        first = min(max(x0_col - probe // 2, 0), nx - probe)
        state, _ = static_state(first, probe, wheel.approach)
        touching = np.flatnonzero(state.force.reshape(ny, probe).any(axis=0))
        length = touching.max() - touching.min() + 1 if touching.size else 4
        window = max(8, 2 * int(length) + 4)
    window = int(min(window, nx))

    def first_column(n: float) -> int:
        if whole_strip:
            return 0
        return int(round(position(n) / a - window / 2))

    def check_inside(n: int, first: int) -> None:
        if first < 0 or first + window > nx:
            x_now = position(n)
            # at the start the window (sized from the rest contact under the load) may not fit
            sized = " or a smaller rolling.load (the window is sized from the contact)"
            raise InputError(
                f"the wheel leaves the road strip at t = {n * dt:.6g} s (centre x = {x_now:.6g} "
                f"m; the contact window of {window} columns needs [{first * a:.6g}, "
                f"{(first + window) * a:.6g}] m, the strip is [0, {nx * a:.6g}] m)",
                "start the wheel further in (rolling.start), roll a shorter rolling.distance, "
                "or use a longer road" + (sized if n == 0 and wheel.load is not None else ""),
            )

    first0 = first_column(0)
    check_inside(0, first0)
    if engine and not whole_strip:
        from tyreroad.contact.solver import rolling_footprint as footprint
        from tyreroad.contact.solver import rolling_rigid

        static_window = crop_kernel(static_kernel, ny, window)
        springs_footprint = footprint.footprint_supports(
            law_all, formulation, history_kind, ny * window, g[0]
        )
        rigid_footprint = rolling_rigid.rigid_footprint_supports(
            formulation, history_kind, ny * window, g[0], static_window
        )
        if springs_footprint or rigid_footprint:
            columns = np.array([first_column(n) for n in range(steps + 1)])
            for n in range(1, steps + 1):
                check_inside(n, int(columns[n]))
            positions = np.array([position(n) for n in range(steps + 1)])
            on_edge = lambda force, t: _check_edges(force, wheel, False, t)  # noqa: E731
            if springs_footprint:
                fields = footprint.roll_footprint(
                    g, static_window, dt, z1, a, steps, law_all, window, frame_every, columns,
                    positions, centre_y, wheel.radius, wheel.crown_radius, wheel.load,
                    wheel.approach, wheel.wheel_mass, on_edge, tolerance, load_tolerance,
                    progress, relief=relief, no_rubber=no_rubber,
                )  # fmt: skip
            else:
                fields = rolling_rigid.roll_rigid_footprint(
                    g, static_window, dt, z1, a, steps, window, frame_every, columns, positions,
                    centre_y, wheel.radius, wheel.crown_radius, wheel.load, wheel.approach,
                    wheel.wheel_mass, on_edge, tolerance, load_tolerance, progress,
                    relief=relief,
                )  # fmt: skip
            return RollingResult(
                **fields, window_x=(np.arange(window) - window // 2) * a, y=ye - centre_y,
                dt=dt, speed=v, radius=wheel.radius, crown_radius=wheel.crown_radius,
                formulation=formulation,
            )  # fmt: skip
    rest, delta0 = static_state(first0, window, wheel.approach)
    _check_edges(rest.force.reshape(ny, window), wheel, whole_strip, 0.0)

    if engine and not whole_strip:
        from tyreroad.contact.solver import rolling_engine

        if rolling_engine.compiled_rolling_supports(
            law_all, formulation, history_kind, ny * window
        ):
            columns = np.array([first_column(n) for n in range(steps + 1)])
            for n in range(1, steps + 1):
                check_inside(n, int(columns[n]))
            static = Compliance(crop_kernel(static_kernel, ny, window), (ny, window))
            fields = rolling_engine.roll_compiled(
                g, crop_kernel(g[:1], ny, window), dt, z1, a, steps, law_all, formulation, window,
                frame_every, columns, np.array([position(n) for n in range(steps + 1)]),
                centre_y, wheel.radius, wheel.crown_radius, wheel.load, wheel.approach,
                wheel.wheel_mass, rest, delta0, static.matvec(rest.force),
                lambda force, t: _check_edges(force, wheel, False, t), tolerance,
                load_tolerance, progress, relief=relief, no_rubber=no_rubber,
            )  # fmt: skip
            return RollingResult(
                **fields, window_x=(np.arange(window) - window // 2) * a, y=ye - centre_y,
                dt=dt, speed=v, radius=wheel.radius, crown_radius=wheel.crown_radius,
                formulation=formulation,
            )  # fmt: skip

    instantaneous = Compliance(crop_kernel(dt * g[0], ny, window), (ny, window))
    if whole_strip:
        history = WholeStripHistory(g, dt, ny, nx, window, history_kind)
    else:
        history = WindowedHistory(g, dt, ny, window, kind=history_kind)
    history.fill(first0, rest.force.reshape(ny, window))

    out = {k: np.zeros(steps) for k in (
        "time", "wheel_position", "approach", "total_force", "resistance_force",
        "input_power", "active_elements", "spring_work",
    )}  # fmt: skip
    frames_t, frames_f, frames_o = [], [], []
    # state of the last step on the strip (for dw/dt and the warm starts)
    w_prev = np.zeros((ny, nx))
    zeta_prev = np.zeros((ny, nx))
    cols0 = slice(first0, first0 + window)
    w_prev[:, cols0] = (
        Compliance(crop_kernel(static_kernel, ny, window), (ny, window)).matvec(rest.force)
    ).reshape(ny, window)
    zeta_prev[:, cols0] = rest.compression.reshape(ny, window)
    f_prev_strip = np.zeros((ny, nx))
    f_prev_strip[:, cols0] = rest.force.reshape(ny, window)
    deltas = [delta0, delta0]
    prev_state: StepSolution | None = rest
    prev_first = first0
    velocity = 0.0
    acceleration = 0.0
    mass = float(wheel.wheel_mass)
    for n in range(1, steps + 1):
        first = first_column(n)
        check_inside(n, first)
        cols = slice(first, first + window)
        w_old = history.history(first)
        h = wheel_height(xe[cols][None, :], ye[:, None], position(n), centre_y, wheel)
        base = (z1[:, cols] - top - relief[:, cols] - h - w_old).ravel()  # b = base + delta
        idx = _flat_index(ny, nx, first, window)
        start = None
        if prev_state is not None and formulation == "springs":
            shifted = np.zeros((ny, window))
            shift = first - prev_first
            old = prev_state.compression.reshape(ny, window)
            if shift < window:
                shifted[:, : window - shift] = old[:, shift:]
            start = shifted.ravel()
        guess = 2 * deltas[-1] - deltas[-2]
        if wheel.approach is not None:
            state, delta = _solve_loaded(
                instantaneous,
                base,
                law,
                idx,
                formulation,
                None,
                wheel.approach,
                tolerance,
                load_tolerance,
                start,
            )
        elif mass > 0:
            state, delta = _solve_newmark(
                instantaneous,
                base,
                law,
                idx,
                formulation,
                wheel.load,
                mass,
                dt,
                deltas[-1],
                velocity,
                acceleration,
                guess,
                tolerance,
                load_tolerance,
                start,
            )
            a_new = (wheel.load - state.force.sum()) / mass
            velocity += 0.5 * dt * (acceleration + a_new)
            acceleration = a_new
        else:
            state, delta = _solve_loaded(
                instantaneous,
                base,
                law,
                idx,
                formulation,
                wheel.load,
                guess,
                tolerance,
                load_tolerance,
                start,
            )
        force = state.force.reshape(ny, window)
        _check_edges(force, wheel, whole_strip, n * dt)
        w_now = w_old + instantaneous.matvec(state.force).reshape(ny, window)
        power = float(np.sum(force * (w_now - w_prev[:, cols]))) / dt
        zeta_now = state.compression.reshape(ny, window)
        spring = (
            float(np.sum(force * (zeta_now - zeta_prev[:, cols])))
            if formulation == "springs"
            else 0.0
        )
        out["time"][n - 1] = n * dt
        out["wheel_position"][n - 1] = position(n)
        out["approach"][n - 1] = delta
        out["total_force"][n - 1] = float(force.sum())
        out["resistance_force"][n - 1] = (
            float(np.sum(force * (xe[cols] - position(n))[None, :])) / wheel.radius
        )
        out["input_power"][n - 1] = power
        out["active_elements"][n - 1] = int(np.count_nonzero(force > 0))
        out["spring_work"][n - 1] = spring
        if frame_every and n % frame_every == 0:
            frames_t.append(n * dt)
            frames_f.append(force.copy())
            frames_o.append(xe[first + window // 2] - position(n))
        history.push(first, force)
        w_prev[:, prev_first : prev_first + window] = 0.0
        zeta_prev[:, prev_first : prev_first + window] = 0.0
        w_prev[:, cols] = w_now
        zeta_prev[:, cols] = zeta_now
        deltas = [deltas[-1], delta]
        prev_state, prev_first = state, first
        if progress is not None and (n % 256 == 0 or n == steps):
            progress(n, steps, "rolling")
    return RollingResult(
        **out,
        frame_time=np.asarray(frames_t),
        frame_force=np.asarray(frames_f).reshape(len(frames_t), ny, window),
        frame_offset=np.asarray(frames_o),
        window_x=(np.arange(window) - window // 2) * a,
        y=ye - centre_y,
        dt=dt,
        speed=v,
        radius=wheel.radius,
        crown_radius=wheel.crown_radius,
        formulation=formulation,
        last_force=prev_state.force.reshape(ny, window).copy(),
        last_first_column=prev_first,
    )


def _flat_index(ny: int, nx: int, first: int, width: int) -> np.ndarray:
    iy, ix = np.divmod(np.arange(ny * width), width)
    return iy * nx + ix + first


def _check_edges(force: np.ndarray, wheel: Wheel, whole_strip: bool, t: float) -> None:
    """The contact must stay inside the candidate window (and, for a crowned wheel, inside the
    strip's width): otherwise the window would silently cut it."""
    if not whole_strip and (force[:, 0].any() or force[:, -1].any()):
        raise SolverError(
            f"at t = {t:.6g} s the contact reaches the edge of the moving contact window: the "
            "window cannot carry this load",
            "raise rolling.window (columns of the contact window) or lower rolling.load",
        )
    if not math.isinf(wheel.crown_radius) and (force[0].any() or force[-1].any()):
        raise SolverError(
            f"at t = {t:.6g} s the contact reaches the side edge of the road strip: the strip "
            "cannot carry this load",
            "use a wider grid (more elements across), a smaller rolling.load, or a smaller "
            "rolling.crown_radius",
        )


def _solve_at(comp, b, law, index, formulation, start, closed, tolerance) -> StepSolution:
    if formulation == "rigid":
        return solve_rigid_step(comp, b, closed)
    state = solve_springs_step(comp, b, law, index, start, tolerance, 60, chord=False)
    if not state.converged:
        raise SolverError(
            f"Newton-Raphson did not converge in a rolling step (residual {state.residual:.3g} m)",
            "use a finer time step (greens.sampling_frequency) or loosen contact.tolerance",
        )
    return state


def _solve_loaded(
    comp, base, law, index, formulation, load, delta, tolerance, load_tolerance, start=None
) -> tuple[StepSolution, float]:
    """The step's solution at approach ``delta``, or, with a ``load``, at the approach where the
    total force equals it (Newton on delta with the tangent stiffness, bisection safeguard)."""
    if load is None:
        return _solve_at(comp, base + delta, law, index, formulation, start, None, tolerance), delta
    if not load > 0:
        raise InputError(f"rolling.load = {load} N", "give a load > 0")
    residual = lambda s: float(s.force.sum()) - load  # noqa: E731
    return _scalar_newton(
        comp,
        base,
        law,
        index,
        formulation,
        residual,
        0.0,
        delta,
        tolerance,
        load_tolerance * load,
        start,
    )


def _solve_newmark(
    comp,
    base,
    law,
    index,
    formulation,
    load,
    mass,
    dt,
    delta_n,
    velocity,
    acceleration,
    guess,
    tolerance,
    load_tolerance,
    start,
) -> tuple[StepSolution, float]:
    """Newmark average acceleration for m delta'' = load - F(delta): the residual
    m a(delta) - load + F(delta), a(delta) = 4/dt^2 (delta - delta_n - dt u_n) - a_n."""

    def residual_at(s, d):
        acc = 4.0 / dt**2 * (d - delta_n - dt * velocity) - acceleration
        return mass * acc - load + float(s.force.sum())

    return _scalar_newton(
        comp,
        base,
        law,
        index,
        formulation,
        None,
        4.0 * mass / dt**2,
        guess,
        tolerance,
        load_tolerance * load,
        start,
        residual_at,
    )


def _scalar_newton(
    comp,
    base,
    law,
    index,
    formulation,
    residual,
    extra_stiffness,
    delta,
    tolerance,
    force_tol,
    start,
    residual_at=None,
) -> tuple[StepSolution, float]:
    lo, hi = -math.inf, math.inf  # bracket of the root (the residual increases with delta)
    closed = None
    delta = float(delta) if delta is not None and np.isfinite(delta) else 0.0
    for _ in range(80):
        state = _solve_at(comp, base + delta, law, index, formulation, start, closed, tolerance)
        r = residual_at(state, delta) if residual_at else residual(state)
        if abs(r) <= force_tol:
            return state, delta
        if r > 0:
            hi = min(hi, delta)
        else:
            lo = max(lo, delta)
        stiff = extra_stiffness + (
            tangent_stiffness(comp, state, formulation) if state.active.any() else 0.0
        )
        step = -r / stiff if stiff > 0 else math.inf
        trial = delta + step
        if not (lo < trial < hi):
            if math.isfinite(lo) and math.isfinite(hi):
                trial = 0.5 * (lo + hi)
            elif math.isfinite(hi):  # no contact yet below: move up
                trial = delta + max(abs(delta), 1e-7)
            else:
                trial = delta + max(abs(delta), 1e-7) if r < 0 else delta - max(abs(delta), 1e-7)
        delta = trial
        closed = state.active if formulation == "rigid" else None
        if formulation == "springs":
            start = state.compression
    raise SolverError(
        "the approach under the load did not converge within 80 Newton steps",
        "check the load (can the window carry it?) or use a finer time step",
    )


# --- after the run -------------------------------------------------------------------------------
def steady_state_start(result: RollingResult, memory: float, tolerance: float = 1e-3) -> float:
    """Time [s] from which the run is taken as steady.

    The first time t >= ``memory`` (the Green's functions' length Ng dt: the rest state's history
    has faded) after which the approach (under a load) or the total force (prescribed approach)
    and the resistance stay within ``tolerance`` of the mean of the last quarter of the run,
    relative to their scale (|mean force|; |mean resistance|, at least 1e-5 x mean force); on a
    rough road, where they never settle, ``memory`` itself.

    Parameters
    ----------
    result : RollingResult
        The run.
    memory : float
        Earliest time that can be steady [s].
    tolerance : float
        Relative band [1] around the last quarter's mean.

    Returns
    -------
    float
        Start time of the steady part [s] (at most the last step's time).
    """
    t = result.time
    primary = (
        result.approach
        if np.ptp(result.total_force) < 1e-9 * np.max(np.abs(result.total_force))
        else result.total_force
    )
    n = t.size
    tail = slice(3 * n // 4, n)
    start = int(np.searchsorted(t, memory))
    candidates = []
    for series in (primary, result.resistance_force):
        ref = float(np.mean(series[tail]))
        scale = max(
            abs(float(np.mean(primary[tail]))) if series is primary else 0.0, abs(ref), 1e-300
        )
        if series is result.resistance_force:
            scale = max(scale, 1e-3 * float(np.mean(result.total_force[tail])) * 1e-2)
        bad = np.flatnonzero(np.abs(series - ref) > tolerance * scale)
        bad = bad[bad >= start]
        if bad.size and bad[-1] >= 3 * n // 4:
            return float(t[min(start, n - 1)])  # never settles: the memory criterion
        candidates.append(bad[-1] + 1 if bad.size else start)
    return float(t[min(max(candidates), n - 1)])


def memory_time(g: np.ndarray, dt: float, tolerance: float = 1e-3) -> float:
    """Time [s] after which past forces no longer matter, to ``tolerance``.

    The time after which the step response of the self term, s(t) = dt sum_{j < t/dt} g[j, 0],
    stays within ``tolerance`` of its final value.

    Parameters
    ----------
    g : ndarray (Ng, 2 my - 1, 2 mx - 1)
        Green's functions [m N-1 s-1] on centred offsets.
    dt : float
        Time step of ``g`` [s].
    tolerance : float
        Relative band [1] around the final value of the step response.

    Returns
    -------
    float
        Memory time [s] (at least ``dt``).
    """
    ny, nx = (g.shape[1] + 1) // 2, (g.shape[2] + 1) // 2
    step = dt * np.cumsum(g[:, ny - 1, nx - 1])
    off = np.abs(step - step[-1]) > tolerance * abs(step[-1])
    last = np.flatnonzero(off)
    return float((last[-1] + 2) * dt) if last.size else dt


def resistance_coefficient(result: RollingResult, steady_time: float) -> float:
    """Rolling resistance coefficient [1]: mean resistance / mean total force over the steady part.

    Parameters
    ----------
    result : RollingResult
        The run.
    steady_time : float
        Start of the steady part [s] (e.g. from :func:`steady_state_start`); steps at
        t >= ``steady_time`` are averaged.

    Returns
    -------
    float
        Mean resistance force over mean total force [1] (> 0 opposes the motion).
    """
    part = result.time >= steady_time
    return float(np.mean(result.resistance_force[part]) / np.mean(result.total_force[part]))

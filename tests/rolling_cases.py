"""Set-ups shared by the rolling tests (a helper module, not a test module).

- :func:`halfspace_tread` and :func:`flat_strip_rolling`: the TOML of the rolling CLI, rolling
  sweep and bad-input catalogue tests, a rigid crowned wheel (R = 0.3 m, R_y = 0.1 m) rolling
  at 10 m/s under a load over a flat synthetic strip of 1 mm elements. The text is built line by
  line as those tests wrote it, so the catalogue's text edits (``"load = 20.0"`` ->
  ``...``) still find their lines.
- :func:`rough_strip`, :func:`both_paths`, :func:`assert_paths_agree`: the small rough-strip
  case (6 x 60 elements, a Zener kernel of 4 columns' reach) on which the compiled rolling loops
  (rolling_engine, rolling_footprint, rolling_rigid) are checked against the readable reference
  loop (``roll(engine=False)``), and the check itself; :func:`force_small_footprint_windows`
  sends such small windows to the footprint loops.
"""

from __future__ import annotations

import numpy as np

from tyreroad.contact.interface.laws import PowerLawSprings, SpringLaws
from tyreroad.contact.solver.rolling import Wheel, roll
from tyreroad.tread_model.love import element_influence
from tyreroad.tread_model.timedomain import separable_zener_greens

E, NU = 25e6, 0.48
FS = 25600.0
DT = 1.0 / FS
A = 1e-3  # element size [m]
# Solver tolerances of the agreement runs: springs Newton 1e-11 (relative, compression) and
# load 1e-12 (relative): both paths converge to the unique solution of the same equations and
# stop at different iterates, so they agree to about these tolerances; the tests ask 1e-9, a
# hundred times looser (measured: ~1e-12).
TIGHT = dict(tolerance=1e-11, load_tolerance=1e-12)
AGREE = 1e-9


# --- TOML of the stage tests ----------------------------------------------------------------
def halfspace_tread(elements: tuple[int, int]) -> str:
    """``[tread]``, ``[grid]`` and ``[greens]`` of the rolling stage tests: the paper's Zener
    tread as a half-space (the config defaults), 1 mm elements, 64 samples.

    Parameters
    ----------
    elements : tuple of int
        (nx, ny) elements of the grid.

    Returns
    -------
    str
        The TOML tables.
    """
    nx, ny = elements
    return f"""
[tread]
base = "halfspace"
[grid]
element_size = 1e-3
elements = [{nx}, {ny}]
[greens]
samples = 64
"""


def flat_strip_rolling(
    elements: tuple[int, int],
    size: tuple[float, float],
    *,
    load: float,
    start: float,
    distance: float,
    frame_rate: float,
    tread: bool = False,
    road: str = "",
    contact: str = "",
) -> str:
    """TOML of a rigid crowned wheel (R = 0.3 m, R_y = 0.1 m) rolling at 10 m/s under ``load``
    over a flat synthetic strip (0.25 mm resolution), rigid contact.

    Parameters
    ----------
    elements : tuple of int
        (nx, ny) elements of the grid (1 mm: the default element size, or that of ``tread``).
    size : tuple of float
        (x, y) size of the synthetic road [m].
    load : float
        Wheel load [N].
    start : float
        Wheel centre at t = 0 [m].
    distance : float
        Rolling distance [m].
    frame_rate : float
        Force-map frame rate [Hz] (0: none).
    tread : bool
        Begin with :func:`halfspace_tread` (tread, grid and greens tables) instead of a bare
        ``[grid]`` table.
    road : str
        Keys of a ``[road]`` table (e.g. ``"origin = [0.0, 0.0]"``; none: no table).
    contact : str
        More ``[contact]`` keys, one per line.

    Returns
    -------
    str
        The TOML text.
    """
    nx, ny = elements
    head = halfspace_tread(elements) if tread else f"\n[grid]\nelements = [{nx}, {ny}]\n"
    road_table = f"[road]\n{road}\n" if road else ""
    extra = f"{contact}\n" if contact else ""
    return (
        head
        + road_table
        + f"""[road.synthetic]
recipe = "flat"
size = [{size[0]!r}, {size[1]!r}]
resolution = 2.5e-4
[contact]
formulation = "rigid"
{extra}[rolling]
speed = 10.0
radius = 0.3
crown_radius = 0.1
load = {load!r}
start = {start!r}
distance = {distance!r}
frame_rate = {frame_rate!r}
"""
    )


# --- the compiled rolling loops against the reference loop ---------------------------------
def halfspace(ny: int, nx: int) -> np.ndarray:
    """Love's static half-space element kernel [m N-1] on the offsets of an ny x nx grid."""
    return element_influence(A * np.arange(-(nx - 1), nx), A * np.arange(-(ny - 1), ny), A, E, NU)


def zener_kernel(static: np.ndarray, ng: int = 40, ratio: float = 3.0, tau: float = 1e-4):
    """Standard-linear-solid tread: creep J(t) = 1/ratio + (1 - 1/ratio)(1 - e^(-t/tau)) times a
    static kernel, g[j] dt = s((j+1) dt) - s(j dt) (causal; exact static sum)."""
    return separable_zener_greens(static, DT, ng, ratio, tau)


def rough_strip(formulation: str = "springs", representation: str = "table", ng: int = 40):
    """A rough 6 x 60 strip, kernel reach 4 columns (a Zener tread of ``ng`` samples) and, for
    the springs, power-law laws in ``representation``: elements enter and leave the contact all
    the time.

    Parameters
    ----------
    formulation : str
        ``"springs"`` (laws) or ``"rigid"`` (no laws).
    representation : str
        Representation of the spring laws (``"table"`` or ``"polynomial"``).
    ng : int
        Samples of the Green's functions.

    Returns
    -------
    g : ndarray (ng, 9, 9)
        Green's functions [m N-1 s-1].
    road : ndarray (6, 60)
        Road heights [m].
    law : SpringLaws or None
        The laws (None: rigid).
    """
    rng = np.random.default_rng(4)
    ny, nx = 6, 60
    g = zener_kernel(halfspace(5, 5), ng)
    road = 4e-6 * rng.standard_normal((ny, nx))
    law = None
    if formulation == "springs":
        law = SpringLaws.from_law(PowerLawSprings(3e8), ny * nx, 2e-5, 64, representation)
    return g, road, law


def both_paths(g, road, wheel: Wheel, steps: int, law, formulation: str, **kw):
    """The same run through the fast path (``roll`` as it dispatches) and the reference loop
    (``engine=False``), both at the :data:`TIGHT` tolerances: (fast, reference)."""
    fast = roll(g, DT, road, A, wheel, steps, law, formulation, **TIGHT, **kw)
    reference = roll(g, DT, road, A, wheel, steps, law, formulation, engine=False, **TIGHT, **kw)
    return fast, reference


def assert_paths_agree(
    fast, reference, last_force: bool = False, tolerance: float = AGREE, springs: bool = True
) -> None:
    """Force, approach, resistance, power and (``springs``) spring work to ``tolerance`` (1e-9)
    of their scales (the largest value of each series in the reference); active counts,
    positions and frame offsets exactly, force maps to ``tolerance`` of the largest force, and
    with ``last_force`` the last forces too. Without ``springs`` (rigid contact) the fast
    path's spring work must be exactly zero."""
    names = ["total_force", "approach", "resistance_force", "input_power"]
    if springs:
        names.append("spring_work")
    else:
        np.testing.assert_array_equal(fast.spring_work, 0.0)
    for name in names:
        x, y = getattr(fast, name), getattr(reference, name)
        scale = max(float(np.max(np.abs(y))), 1e-300)
        assert np.max(np.abs(x - y)) <= tolerance * scale, name
    np.testing.assert_array_equal(fast.active_elements, reference.active_elements)
    np.testing.assert_array_equal(fast.wheel_position, reference.wheel_position)
    assert fast.frame_force.shape == reference.frame_force.shape
    fscale = float(np.max(reference.frame_force, initial=0.0))
    np.testing.assert_allclose(fast.frame_force, reference.frame_force, atol=tolerance * fscale)
    np.testing.assert_array_equal(fast.frame_offset, reference.frame_offset)
    if last_force:
        lscale = float(np.max(reference.last_force))
        np.testing.assert_allclose(fast.last_force, reference.last_force, atol=tolerance * lscale)
    assert fast.last_first_column == reference.last_first_column


def force_small_footprint_windows(monkeypatch, module, function: str, columns_arg: int) -> list:
    """Send windows of more than 30 elements to the footprint loops (rolling_engine's
    WINDOW_LIMIT lowered), with a box grid of 5 columns for the linear solves / conjugate
    directions (contacts of up to 5 columns use it, wider ones the window's grid: both exact,
    so the runs must agree either way), and spy on ``module.function``: the returned list
    receives the window's columns (positional argument ``columns_arg``) of each of its runs."""
    from tyreroad.contact.solver import rolling_engine, rolling_footprint

    runs = []
    monkeypatch.setattr(rolling_footprint, "box_columns", lambda window: 5)
    original = getattr(module, function)

    def spy(*args, **kwargs):
        runs.append(args[columns_arg])
        return original(*args, **kwargs)

    monkeypatch.setattr(rolling_engine, "WINDOW_LIMIT", 30)
    monkeypatch.setattr(module, function, spy)
    return runs

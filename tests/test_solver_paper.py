"""The paper's tread block on the bundled road (Andersson & Kropp 2008, sec. 4, Figs. 8-12):
20 x 20 elements of 1 mm at positions A-D, springs vs rigid contact.

The road and the tread are not the paper's (the
paper's scan is not available), so the tests check the paper's *character*, not its numbers.
"""

from pathlib import Path

import numpy as np
import pytest

from tyreroad.contact.config import ContactConfig, RoadConfig, SpringsConfig
from tyreroad.contact.interface import springs as springs_mod
from tyreroad.contact.road import positions as positions_mod
from tyreroad.contact.road import windows as road_mod
from tyreroad.contact.solver.dataset import compute_contact
from tyreroad.contact.solver.operator import Compliance
from tyreroad.tread_model import greens as greens_mod
from tyreroad.tread_model.config import GreensConfig, GridConfig, TreadConfig

MAX_APPROACH = 8e-4  # [m] reaches well beyond 120 N at every position
STEPS = 200


def _bundled() -> Path:
    return road_mod.bundled_road_path()


def _springs(tread, grid, position):
    cfg = RoadConfig(file=str(_bundled()), origin=positions_mod.POSITIONS[position])
    road = road_mod.load_road(cfg, Path("."))
    return springs_mod.compute_springs(road, cfg, grid, tread, SpringsConfig())


@pytest.fixture(scope="module")
def paper_inputs():
    """The default tread's Green's functions (20 x 20 elements of 1 mm) and the springs of the
    bundled road at A-D: computed once for every test of this module."""
    tread, grid = TreadConfig(), GridConfig()
    greens = greens_mod.compute_greens(tread, grid, GreensConfig())
    return greens, {position: _springs(tread, grid, position) for position in "ABCD"}


@pytest.fixture(scope="module")
def paper_case(paper_inputs):
    greens, springs = paper_inputs
    grid = GridConfig()
    curves = {}
    for position in "ABCD":
        for formulation in ("springs", "rigid"):
            cfg = ContactConfig(
                formulation=formulation, max_approach=MAX_APPROACH, approach_steps=STEPS
            )
            curves[position, formulation] = compute_contact(greens, springs[position], cfg)
    ny, nx = grid.ny, grid.nx
    flat = Compliance(greens["g_static"].values, (ny, nx))
    flat_stiffness = float(np.sum(flat.solve(np.arange(nx * ny), np.ones(nx * ny))))
    return curves, flat_stiffness


def _at_force(ds, force):
    f, k = ds.total_force.values, ds.contact_stiffness.values
    return float(np.interp(force, f, k))


@pytest.mark.parametrize("position", list("ABCD"))
def test_force_and_stiffness_curves_have_the_papers_character(paper_case, position):
    # Figs. 10-11: force rises monotonically and nonlinearly from zero; the springs' stiffness
    # starts from ~zero at first touch and rises smoothly and monotonically, whereas the rigid
    # one grows in jumps as elements close. Roughness measure: the summed |second difference| of
    # K over its net rise (a kink per step adds ~1): springs < 0.3 (measured 0.12-0.14 when this
    # was written) and under half the rigid value (measured ~1.1).
    curves, _ = paper_case
    springs, rigid = curves[position, "springs"], curves[position, "rigid"]
    f = springs.total_force.values
    assert f[0] == 0 and np.all(np.diff(f) > 0) and f[-1] > 120.0
    k = springs.contact_stiffness.values
    assert k[1] < 0.01 * k[-1]  # first touch: stiffness near zero
    assert np.all(np.diff(k) > 0)

    def roughness(stiffness):
        return np.sum(np.abs(np.diff(stiffness, 2))) / (stiffness[-1] - stiffness[0])

    assert roughness(k) < 0.3
    assert roughness(k) < 0.5 * roughness(rigid.contact_stiffness.values)
    assert int(springs.saturated_elements.max()) == 0


@pytest.mark.parametrize("position", list("ABCD"))
def test_springs_are_softer_than_rigid_contact(paper_case, position):
    # Fig. 8: at the same approach the springs carry less force and have lower stiffness than the
    # rigid (Lagrange multiplier) formulation; at 120 N (the expected block load, sec. 4.2) the
    # stiffness stays below the flat full-contact stiffness, "only up to half" of it in the paper.
    curves, flat = paper_case
    springs, rigid = curves[position, "springs"], curves[position, "rigid"]
    assert np.all(springs.total_force.values[1:] < rigid.total_force.values[1:])
    k120 = _at_force(springs, 120.0)
    assert k120 < _at_force(rigid, 120.0)
    assert 0.05 * flat < k120 < 0.6 * flat


def test_positions_differ(paper_case):
    # Fig. 12: the stiffness at a given force varies between positions on the same road.
    curves, _ = paper_case
    k120 = [_at_force(curves[p, "springs"], 120.0) for p in "ABCD"]
    assert (max(k120) - min(k120)) / np.mean(k120) > 0.02


@pytest.mark.slow
def test_discretisation_spread_at_100_newton(paper_case):
    # Fig. 9: 10 x 10 ... 20 x 20 elements over the same 2 cm window; the paper reports a spread of
    # the stiffness at 100 N under 5 %. Our road and Green's functions differ from the paper's; we
    # require under 10 % (measured 6.4 % at position A when this test was written). The 20 x 20
    # curve is the module's springs curve at A (the same tread, grid, road and contact config).
    tread = TreadConfig()
    curves, _ = paper_case
    assert GridConfig(element_size=0.02 / 20, elements=(20, 20)) == GridConfig()
    stiffness = []
    for n in (10, 12, 14, 16, 18, 20):
        if n == 20:
            stiffness.append(_at_force(curves["A", "springs"], 100.0))
            continue
        grid = GridConfig(element_size=0.02 / n, elements=(n, n))
        greens = greens_mod.compute_greens(tread, grid, GreensConfig())
        springs = _springs(tread, grid, "A")
        ds = compute_contact(
            greens, springs, ContactConfig(max_approach=MAX_APPROACH, approach_steps=STEPS)
        )
        stiffness.append(_at_force(ds, 100.0))
    spread = (max(stiffness) - min(stiffness)) / np.mean(stiffness)
    assert spread < 0.10


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["springs", "rigid"])
def test_paper_protocol_reaches_the_static_curve(paper_inputs, formulation):
    # Sec. 3: the approach is stepped and each step held for more time steps than g has samples
    # (Ng + 1 = 257 at 51.2 kHz); with the tread model's g (decayed to ~4e-8 of g[0] by the last
    # sample, dt sum g = g_static to 1e-8) the force must reach the static method's to 1e-6.
    greens, by_position = paper_inputs
    springs = by_position["A"]
    base = dict(formulation=formulation, max_approach=4e-4, approach_steps=8)
    still = compute_contact(greens, springs, ContactConfig(**base))
    timed = compute_contact(greens, springs, ContactConfig(method="time", **base))
    f_s, f_t = still.total_force.values[1:], timed.total_force.values[1:]
    assert np.all(np.abs(f_t - f_s) <= 1e-6 * f_s)

"""The paper's time-stepping protocol (Andersson & Kropp 2008, sec. 3) on the demo road: the
approach raised in steps of 0.01 um, each held for more time steps than the Green's functions
have samples, reaches the quasi-static curve of the static method."""

import numpy as np
import pytest

from tyreroad.contact.config import RoadConfig, SpringsConfig
from tyreroad.contact.interface.laws import SpringLaws
from tyreroad.contact.interface.springs import compute_springs
from tyreroad.contact.road.positions import position_origin
from tyreroad.contact.road.readers import read_road
from tyreroad.contact.road.windows import bundled_road_path
from tyreroad.contact.solver.dataset import central_kernel
from tyreroad.contact.solver.drivers import SolverSettings, run_static, run_time
from tyreroad.contact.solver.loading import Loading, hold_each
from tyreroad.contact.solver.operator import Compliance
from tyreroad.tread_model.config import GreensConfig, GridConfig, TreadConfig
from tyreroad.tread_model.greens import compute_greens

STEP = 1e-8  # [m] the paper's indentation step, 0.01 um
STEPS = 60  # indentation steps (0.6 um), each held Ng + 1 = 257 time steps: 15 k steps


@pytest.mark.slow
def test_paper_time_stepping_protocol_reaches_the_static_curve():
    # The demo's standard case (10 mm Zener tread, 20 x 20 elements of 1 mm, Ng = 256 at
    # 51.2 kHz) at position A of the bundled road, starting at rest 0.3 um before the 8th
    # element touches under load, so that an element enters during the 0.6 um of the protocol. Each
    # 0.01 um step is held for Ng + 1 time steps, so at its last step the forces have been
    # (nearly) constant over the whole kernel and the displacement is dt sum_j g[j] F =
    # g_static F: the static solution up to the transient left from the step. A 0.01 um step
    # changes the force by ~1e-3 of itself and that transient has decayed over Ng steps, so the
    # end-of-hold forces agree with the static method to 1e-6 relative (measured ~1e-9, the
    # Newton tolerance); the contact sets are the same at every step.
    tread, grid = TreadConfig(), GridConfig()
    greens = compute_greens(tread, grid, GreensConfig())
    road = read_road(bundled_road_path())
    springs = compute_springs(
        road, RoadConfig(origin=position_origin("A")), grid, tread, SpringsConfig()
    )
    ny, nx = springs.sizes["y"], springs.sizes["x"]
    z1 = springs["z_max"].transpose("y", "x").values.ravel()
    law = SpringLaws.from_dataset(springs)
    dt = 1.0 / greens.attrs["sampling_frequency"]
    g = central_kernel(greens["g"].transpose("time", "offset_y", "offset_x").values, ny, nx)
    static = central_kernel(greens["g_static"].transpose("offset_y", "offset_x").values, ny, nx)
    # where the 8th element enters under load (the neighbours' deformation delays it past its
    # geometric height): the first of a 0.25 um static scan with more than 7 in contact
    compliance = Compliance(static, (ny, nx))
    scan = np.sort(z1.max() - z1)[7] + 0.25e-6 * np.arange(400)
    counts = np.array(run_static(compliance, z1, scan, law, SolverSettings()).active_elements)
    start = scan[np.argmax(counts > 7)] - 0.3e-6
    approaches = start + STEP * np.arange(1, STEPS + 1)
    held = hold_each(approaches, g.shape[0] + 1, dt)
    loading = Loading(held.approach, held.record, held.time, start)
    settings = SolverSettings(stiffness=False)
    timed = run_time(g, dt, z1, (ny, nx), loading, law, settings)
    still = run_static(compliance, z1, approaches, law, settings)
    ft, fs = np.array(timed.total_force), np.array(still.total_force)
    active = np.array(still.active_elements)
    assert active[0] == 7 and active[-1] >= 8  # an element entered during the protocol
    assert np.all(np.abs(ft - fs) <= 1e-6 * fs)
    assert np.array_equal(timed.active_elements, still.active_elements)

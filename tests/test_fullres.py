"""Full-resolution rigid contact (contact.solver.fullres): constrained conjugate gradients with
the FFT operator against the dense active-set solver, closed forms (Hertz, flat punch, the layer
punch of contact.punch.kappa), the periodic cell against tiled windows, and a peer
(ContactMechanics)."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from tyreroad.contact.punch import kappa
from tyreroad.contact.solver import fullres as fr
from tyreroad.errors import SolverError
from tyreroad.tread_model import static as st
from tyreroad.tread_model.layer import plane_strain_modulus

E, NU = 25e6, 0.48
E_STAR = plane_strain_modulus(E, NU)


def _rough(n, seed=1, sigma=2.0, mode="reflect"):
    rng = np.random.default_rng(seed)
    return gaussian_filter(rng.standard_normal((n, n)), sigma, mode=mode) * 1e-4


@pytest.mark.parametrize("n", [10, 25, 40])
@pytest.mark.parametrize("base", ["halfspace", "bonded"])
def test_equals_dense_active_set(n, base):
    """Forces and contact set equal the dense primal-dual active-set solve (exact) to 1e-10 of
    the largest force, under displacement and force control (the CG tolerance 1e-13 puts the
    CG's own error ~1e-13; measured 2e-14 .. 3e-13); the stiffness equals 1^T G_cc^-1 1."""
    z = _rough(n)
    k = st.static_element_greens(1e-3, n, n, E, NU, 0.01, base)
    op = fr.FFTOperator(k, (n, n))
    d = 0.3 * np.ptp(z)
    ref = fr.solve_rigid_dense(k, z, d)
    for rule in fr.RESTARTS:  # the default rule and Polonsky & Keer's own
        sol = fr.constrained_cg(op, z, approach=d, tolerance=1e-13, restart=rule)
        assert np.max(np.abs(sol.force - ref)) < 1e-10 * ref.max()
        assert np.array_equal(sol.contact, ref > 0)
        held = fr.constrained_cg(op, z, load=float(ref.sum()), tolerance=1e-13, restart=rule)
        assert np.max(np.abs(held.force - ref)) < 1e-10 * ref.max()
        assert held.approach == pytest.approx(d, rel=1e-10)
    stiffness, _ = fr.closed_set_stiffness(op, sol.contact, 1e-13)
    from tyreroad.contact.solver.operator import Compliance

    cy = k.shape[0] // 2
    dense = Compliance(k[cy - (n - 1) : cy + n, cy - (n - 1) : cy + n], (n, n))
    idx = np.flatnonzero(sol.contact.ravel())
    assert stiffness == pytest.approx(float(dense.solve(idx, np.ones(idx.size)).sum()), rel=1e-10)


@pytest.mark.parametrize("shape", [(7, 12), (40, 25), (33, 33)])
def test_pruned_product_equals_the_plain_transform(shape):
    """The pruned 1-D passes (the fast path) against the plain 2-D transform (the reference)
    and the direct sum of kernel columns, on non-square windows: all three are the same linear
    convolution, so they agree to rounding (measured ~1e-15 of the largest displacement;
    1e-12 asserted). A solve through either gives the same forces to its tolerance."""
    ny, nx = shape
    k = st.static_element_greens(1e-3, nx, ny, E, NU, 0.01, "bonded")
    fast = fr.FFTOperator(k, shape)
    plain = fr.FFTOperator(k, shape, pruned=False)
    assert fast.pruned and not plain.pruned
    force = np.random.default_rng(3).uniform(0.0, 1.0, shape)
    u = plain.matvec(force)
    np.testing.assert_allclose(fast.matvec(force), u, rtol=0, atol=1e-12 * np.abs(u).max())
    direct = fast.columns(np.arange(ny * nx), force.ravel())
    np.testing.assert_allclose(fast.matvec(force), direct, rtol=0, atol=1e-12 * np.abs(u).max())
    # twice in a row: the buffers the passes reuse hold nothing of the previous product
    np.testing.assert_allclose(fast.matvec(2 * force), 2 * u, rtol=0, atol=1e-12 * np.abs(u).max())
    z = _rough(max(shape))[:ny, :nx]
    a = fr.constrained_cg(fast, z, approach=0.3 * np.ptp(z), tolerance=1e-12)
    b = fr.constrained_cg(plain, z, approach=0.3 * np.ptp(z), tolerance=1e-12)
    assert np.max(np.abs(a.force - b.force)) < 1e-9 * b.force.max()


def _hertz(n, radius=0.01, approach=1e-5):
    contact_radius = np.sqrt(radius * approach)
    a = 4 * contact_radius / n
    c = (np.arange(n) - (n - 1) / 2) * a
    z = -(c[None, :] ** 2 + c[:, None] ** 2) / (2 * radius)
    k = st.static_element_greens(a, n, n, E, NU, 1.0, "halfspace")
    sol = fr.constrained_cg(fr.FFTOperator(k, (n, n)), z, approach=approach, tolerance=1e-11)
    force = 4 / 3 * E_STAR * np.sqrt(radius) * approach**1.5  # Johnson (1985) eq. 4.23
    p0 = 1.5 * force / (np.pi * contact_radius**2)
    return sol.total_force / force - 1, sol.force.max() / (a * a) / p0 - 1


def test_hertz():
    """Sphere on the half-space (Johnson, Contact Mechanics, eq. 4.23: P = 4/3 E* R^1/2 d^3/2,
    p0 = 3P / (2 pi a^2)). Contact radius 16 and 32 elements: the force converges at second
    order (measured 1.8e-3 -> 4.4e-4), the peak pressure too (2.7e-4 -> 6e-5)."""
    f32, p32 = _hertz(32 * 2)
    f64, p64 = _hertz(64 * 2)
    assert abs(f64) < 1e-3 and abs(p64) < 2e-4
    assert 3.0 < f32 / f64 < 5.0  # second order: error ratio ~4 for halved elements


def _punch(n_radius, a, thickness, base, approach=1e-6):
    n = 2 * n_radius + 4
    c = np.arange(n) - (n - 1) / 2
    inside = np.hypot(c[None, :], c[:, None]) <= n_radius
    z = np.where(inside, 0.0, -1e-3)
    k = st.static_element_greens(a, n, n, E, NU, thickness, base)
    sol = fr.constrained_cg(fr.FFTOperator(k, (n, n)), z, approach=approach, tolerance=1e-11)
    radius = np.sqrt(inside.sum() / np.pi) * a  # the radius of the pixelated punch's area
    return sol.total_force / (2 * E_STAR * radius * approach), radius


def test_flat_punch_halfspace():
    """Rigid flat punch on the half-space, F = 2 E* a d (Boussinesq; Johnson sec. 5.2). The
    pixelated edge makes the error first order in the element size (measured -7.5e-3 at 16,
    -3.6e-3 at 32 elements per radius); the Richardson extrapolation 2 f32 - f16 is within
    1e-3 (measured 4e-4)."""
    f16, _ = _punch(16, 1e-4, 1.0, "halfspace")
    f32, _ = _punch(32, 1e-4, 1.0, "halfspace")
    assert abs(f32 - 1) < 5e-3
    assert abs(2 * f32 - f16 - 1) < 1e-3


@pytest.mark.parametrize("a_over_h", [0.05, 5.0])
def test_layer_punch_limits_against_kappa(a_over_h):
    """Punch on a bonded layer: F = 2 E* a d kappa(a/h) (contact.punch.kappa, the Fredholm
    solution). a/h = 0.05 is the half-space limit (kappa = 1.06), a/h = 5 the thin layer
    (kappa = 29). First order in the element size as for the half-space (measured -1.2e-2 and
    -2.8e-2 at 10 elements per radius, half that at 20); the Richardson extrapolation agrees
    with kappa to 1e-3 (measured 4e-5 and 2e-4)."""
    ratios = []
    for n_radius in (10, 20):
        a = 1e-4
        h = n_radius * a / a_over_h
        f, radius = _punch(n_radius, a, h, "bonded")
        ratios.append(f / kappa(radius / h, NU))
    assert abs(2 * ratios[1] - ratios[0] - 1) < 1e-3


@pytest.mark.slow  # the 80 x 80 layer kernel and three solves: ~10 s
def test_periodic_cell_converges_to_tiled_windows():
    """The periodic cell of a bonded layer (h = 2 mm, cell 16 mm) against non-periodic solves of
    the road tiled 1x1, 3x3 and 5x5 (central cell): the difference falls with the padding
    (measured 3e-5 at 3x3, 9e-8 at 5x5 of the largest force; 3e-9 at 7x7) as the layer's
    response decays; 1e-6 at 5x5 leaves a margin of 10."""
    n, a, h = 16, 1e-3, 2e-3
    z = _rough(n, seed=3, sigma=1.5, mode="wrap")
    kp = st.periodic_static_greens(a, n, n, E, NU, h, "bonded")
    d = 0.3 * np.ptp(z)
    per = fr.constrained_cg(
        fr.FFTOperator(kp, (n, n), periodic=True), z, approach=d, tolerance=1e-12
    )
    errors = []
    k = st.static_element_greens(a, 5 * n, 5 * n, E, NU, h, "bonded")  # holds the smaller grids
    for p in (0, 1, 2):
        m = 2 * p + 1
        tiled = np.tile(z, (m, m))
        sol = fr.constrained_cg(fr.FFTOperator(k, tiled.shape), tiled, approach=d, tolerance=1e-12)
        centre = sol.force[p * n : (p + 1) * n, p * n : (p + 1) * n]
        errors.append(np.max(np.abs(centre - per.force)) / per.force.max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-6


def test_safeguarded_restarts_reach_the_same_solution_sooner():
    """The restart rule changes the path, not the solution: a 128 x 128 window of the bundled
    road (stones: under force control the contact set overshoots and a few points enter in
    most steps) held at the load of 20 % of its height range. Both rules meet the same
    convergence test at a gap of 1e-12, so the forces agree to 1e-9 of the largest (each is
    within ~1e-12 of the unique solution times the conditioning of G on the set; measured
    3e-12), the contact sets are equal and the approaches agree to 1e-10 (measured 4e-14);
    the safeguarded rule needs fewer iterations (measured 95 against Polonsky & Keer's 137),
    which is what it is for."""
    from tyreroad.contact.reference.bench import _road_window
    from tyreroad.threads import pinned

    n = 128
    z, pixel = _road_window(n)
    k = st.static_element_greens(pixel, n, n, E, NU, 0.01, "bonded")
    op = fr.FFTOperator(k, (n, n))
    with pinned(1):  # np.vdot through a multi-threaded BLAS on shared cores: ~10x slower
        load = fr.constrained_cg(op, z, approach=0.2 * np.ptp(z), tolerance=1e-8).total_force
        plain = fr.constrained_cg(op, z, load=load, tolerance=1e-12, restart="entering")
        fast = fr.constrained_cg(op, z, load=load, tolerance=1e-12)
    assert np.max(np.abs(fast.force - plain.force)) < 1e-9 * plain.force.max()
    assert np.array_equal(fast.contact, plain.contact)
    assert fast.approach == pytest.approx(plain.approach, rel=1e-10)
    assert fast.total_force == pytest.approx(load, rel=1e-12)
    assert fast.iterations < plain.iterations
    with pytest.raises(ValueError, match="restart must be one of"):
        fr.constrained_cg(op, z, load=load, restart="never")


def test_plan_cache_stays_bounded():
    """FFTW plans are kept for at most PLAN_CACHE shapes (least recently used evicted): a
    process meeting many window shapes does not keep every shape's buffers. An operator whose
    plans left the cache still computes its product (it holds them itself): equal to the
    direct sum of kernel columns to rounding (1e-12 of the largest displacement)."""
    k = st.static_element_greens(1e-3, 20, 20, E, NU, 0.01, "halfspace")
    first = fr.FFTOperator(k, (3, 3))
    for m in range(4, 4 + fr.PLAN_CACHE + 3):
        fr.FFTOperator(k, (m, m))
        fr.FFTOperator(k, (m, m), pruned=False)
        assert len(fr._PLANS) <= fr.PLAN_CACHE
    assert ("pruned", (3, 3)) not in {key[:2] for key in fr._PLANS}  # evicted
    force = np.arange(9.0).reshape(3, 3)
    direct = first.columns(np.arange(9), force.ravel())
    assert np.max(np.abs(first.matvec(force) - direct)) < 1e-12 * np.abs(direct).max()
    again = fr.FFTOperator(k, (m, m))  # the most recent shape is still there: no new entry
    size = len(fr._PLANS)
    assert again.matvec(np.ones((m, m))).shape == (m, m) and len(fr._PLANS) == size


def test_non_convergence_is_a_clear_error():
    z = _rough(30)
    k = st.static_element_greens(1e-3, 30, 30, E, NU, 0.01, "halfspace")
    with pytest.raises(SolverError, match="did not converge") as err:
        fr.constrained_cg(fr.FFTOperator(k, (30, 30)), z, approach=1e-5, max_iterations=3)
    assert "max_iterations" in err.value.fix


def test_contactmechanics_peer():
    """The same non-periodic half-space problem in ContactMechanics (Pastewka group, MIT; its
    FreeFFTElasticHalfSpace uses the same uniformly loaded pixel, Johnson eq. 3.25): forces to
    1e-8 of the largest (both converged to ~1e-12 of the penetration; measured 6e-12)."""
    cm = pytest.importorskip(
        "ContactMechanics", reason="ContactMechanics (pip install '.[peer]') is not installed"
    )
    from ContactMechanics.Optimization.ConstrainedConjugateGradients import (
        constrained_conjugate_gradients,
    )

    n, a = 64, 38e-6
    z = _rough(n, sigma=4.0)
    d = 0.2 * np.ptp(z)
    sub = cm.FreeFFTElasticHalfSpace((n, n), E_STAR, (n * a, n * a))
    res = constrained_conjugate_gradients(
        sub,
        z,
        offset=d - z.max(),
        pentol=1e-12 * d,
        forcetol=1e-20,
        thermotol=1e-14,
        maxiter=20000,
    )
    k = st.static_element_greens(a, n, n, E, NU, 0.01, "halfspace")
    sol = fr.constrained_cg(fr.FFTOperator(k, (n, n)), z, approach=d, tolerance=1e-12)
    peer = np.asarray(res.jac)
    assert np.max(np.abs(sol.force - peer)) < 1e-8 * peer.max()
    assert np.array_equal(sol.contact, peer > 0)

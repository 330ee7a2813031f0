"""Rolling contact: the road-frame time stepping (contact.solver.rolling) and the independent
wheel-frame Doppler method (contact.solver.moving_frame), checked against each other, against
the static solver and against Hertz (K.L. Johnson, Contact Mechanics, CUP 1985, eq. 4.23)."""

import math

import numpy as np
import pytest

from tyreroad.contact.interface.laws import PowerLawSprings
from tyreroad.contact.solver.drivers import SolverSettings, run_static
from tyreroad.contact.solver.moving_frame import (
    SampledCompliance,
    TimeSampling,
    TreadLayer,
    doppler_kernel,
    solve_lcp,
    steady_rolling,
)
from tyreroad.contact.solver.operator import Compliance
from tyreroad.contact.solver.rolling import (
    Wheel,
    crop_kernel,
    memory_time,
    resistance_coefficient,
    roll,
    steady_state_start,
    wheel_height,
)
from tyreroad.errors import InputError, SolverError
from tyreroad.tread_model.love import element_influence
from tyreroad.tread_model.modulus import ZenerModulus
from tyreroad.tread_model.timedomain import separable_zener_greens

E, NU = 25e6, 0.48
E_STAR = E / (1 - NU**2)
FS = 25600.0
DT = 1.0 / FS
A = 1e-3  # element size [m]
RIGID = SolverSettings(formulation="rigid")


def halfspace(ny: int, nx: int, a: float = A, e: float = E) -> np.ndarray:
    """Love's static half-space element kernel [m N-1] on the offsets of an ny x nx grid."""
    return element_influence(a * np.arange(-(nx - 1), nx), a * np.arange(-(ny - 1), ny), a, e, NU)


def sls_kernel(static: np.ndarray, ratio: float = 3.0, tau: float = 2e-4, ng: int = 64):
    """Standard-linear-solid tread (creep J(t) = 1/ratio + (1 - 1/ratio)(1 - e^(-t/tau)), J(inf)
    = 1) times a static kernel: g[j] dt = s((j+1) dt) - s(j dt), causal, exact static sum."""
    return separable_zener_greens(static, DT, ng, ratio, tau)


def elastic_kernel(static: np.ndarray, ng: int = 4) -> np.ndarray:
    """A lossless quasi-static tread: the whole static response within the first step."""
    g = np.zeros((ng,) + static.shape)
    g[0] = static / DT
    return g


# --- the moving window is exact -----------------------------------------------------------------
@pytest.mark.parametrize("formulation", ["rigid", "springs"])
def test_moving_window_equals_the_whole_strip_solve(formulation):
    # The window keeps every past force that still acts (segments of the history live until the
    # kernel's reach in space and time has passed), so a strip solved through the window must
    # give the whole-strip solve's result to rounding (the two differ only in the order of
    # floating-point sums: 1e-9 relative). Short reach (kernel 9 x 9 offsets) on a 60-column strip
    # so that several segments open and close; a rough strip to exercise entering elements.
    rng = np.random.default_rng(4)
    ny, nx = 6, 60
    g = sls_kernel(halfspace(5, 5), tau=1e-4, ng=40)
    road = 4e-6 * rng.standard_normal((ny, nx))
    law = PowerLawSprings(3e8) if formulation == "springs" else None
    wheel = Wheel(speed=8.0, radius=0.05, start=0.008, load=15.0)
    steps = 120  # 37 mm of rolling: 4-5 segments of 9 columns
    common = dict(law=law, formulation=formulation, window=10)
    a = roll(g, DT, road, A, wheel, steps, **common)
    b = roll(g, DT, road, A, wheel, steps, whole_strip=True, **common)
    for name in ("approach", "total_force", "resistance_force", "input_power"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9 * np.max(np.abs(y))), name
    assert np.array_equal(a.active_elements, b.active_elements)


# --- slow rolling is static ---------------------------------------------------------------------
def test_slow_rolling_under_load_is_the_static_solution():
    # v -> 0: rolling 3 mm at 0.2 m/s (400 steps, 16 ms) with a creep time 3 tau = 0.06 ms, so
    # v tau / a_c ~ 2e-3: each step is the static problem of the same wheel profile. Approach and
    # force map as run_static with the static compliance at the final position (relative 2e-3:
    # the residual creep lag, v tau / a_c), and the resistance ~0 (below 5e-3 of F a_c / R, the
    # scale of a rolling resistance; a Zener at v tau / a ~ 1 gives ~0.1 of it).
    ny, nx = 12, 44
    static = halfspace(ny, 16)
    g = sls_kernel(static, tau=2e-5, ng=32)
    wheel = Wheel(speed=0.2, radius=0.05, crown_radius=0.05, start=0.018, load=10.0)
    steps = 400
    r = roll(g, DT, np.zeros((ny, nx)), A, wheel, steps, formulation="rigid", window=16)
    assert r.wheel_position[-1] - r.wheel_position[0] > 3e-3
    x = (np.arange(nx) + 0.5) * A
    y = (np.arange(ny) + 0.5) * A
    first = r.last_first_column
    xx, yy = np.meshgrid(x[first : first + 16], y)
    profile = wheel_height(xx, yy, r.wheel_position[-1], ny * A / 2, wheel).ravel()
    comp = Compliance(crop_kernel(static, ny, 16), (ny, 16))
    # run_static measures the approach from the highest point of z1 = -profile
    trace = run_static(comp, -profile, np.array([r.approach[-1] - profile.min()]), None, RIGID)
    assert trace.total_force[0] == pytest.approx(10.0, rel=2e-3)
    assert np.max(np.abs(r.last_force.ravel() - trace.element_force[0])) < 2e-3 * np.max(
        r.last_force
    )
    contact = math.sqrt(2 * 0.05 * r.approach[-1])
    assert abs(np.mean(r.resistance_force[-100:])) < 5e-3 * 10.0 * contact / 0.05


# --- an elastic tread does not resist; the energy balance --------------------------------------
def test_elastic_tread_has_no_resistance_and_the_energy_balance_closes():
    # Lossless quasi-static tread (the whole static response in the first step: g[0] = K/dt),
    # rigid contact, a cylinder on a flat strip, a quarter element per step (the state repeats
    # every 4 steps). Over a period of the grid phase the pressure is symmetric about the wheel,
    # so the mean reaction F_r is zero (1e-12 of F a/R, rounding). The tread stores
    # E = 1/2 F^T K F and loses nothing:
    # what it takes in over a period is only the hold scheme's dissipation (forces held over a
    # step), O(dt): it must halve with dt. The wheel's work per step, F_tot d(delta) +
    # v dt (F_r + F_tot v dt / (2R)) (exact for the parabola), equals the energy delivered, P dt,
    # on elements closed over the whole step; elements entering contact add an impact term
    # (measured 1.4 % of the period's exchange at dt, 5.2 % at 2 dt: bounded at 8 %).
    ny, nx = 8, 80
    static = halfspace(ny, 20)
    v = A * FS / 4
    radius = 0.1
    wheel = Wheel(speed=v, radius=radius, start=0.02, load=40.0)
    per_period = {}
    for k in (1, 2):
        dt = k * DT
        steps = 160 // k
        r = roll(
            elastic_kernel(static) / k,
            dt,
            np.zeros((ny, nx)),
            A,
            wheel,
            steps,
            formulation="rigid",
            window=20,
        )
        tail = slice(40 // k, steps)
        contact = math.sqrt(2 * radius * float(np.mean(r.approach[tail])))
        # per step the grid phase tilts the discrete pressure (+-0.1 F a/R here); over a period
        # of the phase it cancels
        period_mean = r.resistance_force[tail].reshape(-1, 4 // k).mean(axis=1)
        assert np.max(np.abs(period_mean)) < 1e-12 * 40.0 * contact / radius
        work = r.total_force * np.diff(np.concatenate([[r.approach[0]], r.approach])) + v * dt * (
            r.resistance_force + r.total_force * v * dt / (2 * radius)
        )
        delivered = (r.input_power * dt)[tail].reshape(-1, 4 // k).sum(axis=1)
        wheel_work = work[tail].reshape(-1, 4 // k).sum(axis=1)
        assert np.ptp(delivered) < 1e-9 * np.max(delivered)  # periodic: nothing accumulates
        assert np.max(np.abs(wheel_work - delivered)) < 0.08 * np.max(delivered)
        per_period[k] = float(np.mean(delivered))
    assert per_period[1] == pytest.approx(per_period[2] / 2, rel=0.05)  # first order in dt
    # a Zener tread at the same speed resists for real
    zener = roll(
        sls_kernel(static, tau=1e-4, ng=64),
        DT,
        np.zeros((ny, nx)),
        A,
        wheel,
        160,
        formulation="rigid",
        window=20,
    )
    assert np.mean(zener.resistance_force[40:]) / 40.0 > 1e-3 * contact / radius


# --- steady state, periodic road ---------------------------------------------------------------
def test_smooth_road_steady_state_is_steady():
    # Speed a / dt (one element per step): the discrete problem is exactly translation invariant
    # from step to step, so after run-in (the kernel's memory) force and approach are constant;
    # 1e-6 relative (the requirement; the Newton load tolerance is 1e-9).
    ny, nx = 12, 140
    g = sls_kernel(halfspace(ny, 20), tau=1e-4, ng=64)
    wheel = Wheel(speed=A / DT, radius=0.1, crown_radius=0.1, start=0.015, load=10.0)
    r = roll(g, DT, np.zeros((ny, nx)), A, wheel, 100, formulation="rigid", window=16)
    # run-in: the rest state's creep decays like exp(-t / 3 tau) below 1e-7 after ~16 tau (62
    # steps); the detector (1e-3 level) must place the steady start before that
    assert steady_state_start(r, memory_time(g, DT)) < r.time[62]
    part = r.time > r.time[70]
    assert np.ptp(r.approach[part]) <= 1e-6 * np.mean(r.approach[part])
    assert np.ptp(r.resistance_force[part]) <= 1e-6 * np.mean(r.resistance_force[part])
    assert resistance_coefficient(r, float(r.time[70])) > 0


def test_sinusoidal_road_force_spectrum_peaks_at_v_over_wavelength():
    # z = A sin(2 pi x / L) along x: the contact force is periodic in time with f = v / L
    # (an exact consequence of the road's period; the excitation frequency of texture). The
    # narrow-band PSD peaks at the bin nearest v / L (bin width f_s / nperseg).
    from tyreroad.contact.solver.rolling_io import force_psd, third_octave_levels

    ny, nx = 6, 200
    wavelength = 8e-3
    x = (np.arange(nx) + 0.5) * A
    road = np.repeat((5e-6 * np.sin(2 * np.pi * x / wavelength))[None], ny, axis=0)
    g = sls_kernel(halfspace(ny, 12), tau=1e-4, ng=32)
    v = 20.0
    wheel = Wheel(speed=v, radius=0.1, start=0.01, approach=3e-5)
    r = roll(g, DT, road, A, wheel, 200, formulation="rigid", window=14)
    f, p = force_psd(r.total_force[32:], DT)
    assert abs(f[np.argmax(p)] - v / wavelength) <= (f[1] - f[0])
    centres, levels = third_octave_levels(f, p)
    band = np.argmin(np.abs(centres - v / wavelength))
    assert np.argmax(levels) == band


# --- moving-frame method ------------------------------------------------------------------------
def zener_layer(tau: float, base: str = "bonded", thickness: float = 0.004) -> TreadLayer:
    return TreadLayer(thickness, NU, 1100.0, base, ZenerModulus(E, 3 * E, tau))


def test_doppler_kernel_at_rest_is_the_tread_models_static_kernel():
    # speed 0: U_z(k, 0) through the FFT, the Love tail and the k = 0 cell must give the element
    # kernel of the tread model's own static element integral (Love's closed form for the half-
    # space, to 1e-3 of the self term: the FFT cell's mean-displacement error ~ (a/L)^2).
    layer = zener_layer(1e-4, base="halfspace")
    k = doppler_kernel(layer, 0.0, A, (6, 6), oversampling=2)
    love = halfspace(6, 6)
    assert np.max(np.abs(k - love)) < 1e-3 * love[5, 5]


@pytest.mark.parametrize("limit", ["slow", "fast"])
def test_moving_frame_hertz_limits_on_a_halfspace(limit):
    # Crowned wheel R = R_y on a Zener half-space: point-contact Hertz (Johnson 1985, eq. 4.23):
    # a = (3 F R / (4 E*))^(1/3), delta = a^2 / R, at E(0) when v tau / a << 1 and at E(inf) =
    # 3 E(0) when v tau / a >> 1 (glassy), both with v << c_s (87 m/s) so inertia is small
    # (~ (v/c_s)^2 < 1e-3). 2 % on delta: 0.25 mm elements across a ~2 mm contact radius.
    radius, load = 0.02, 5.0
    tau = 1e-7 if limit == "slow" else 1.0
    modulus = E if limit == "slow" else 3 * E
    layer = zener_layer(tau, base="halfspace")
    res = steady_rolling(layer, 2.0, radius, radius, 2.5e-4, (24, 24), load=load)
    e_star = modulus / (1 - NU**2)
    a = (3 * load * radius / (4 * e_star)) ** (1 / 3)
    assert res.approach == pytest.approx(a * a / radius, rel=0.02)
    assert abs(res.coefficient) < 1e-3 * a / radius  # no loss in either limit


def test_zener_resistance_rises_peaks_and_falls_with_speed():
    # Zener tread on a smooth road, moving-frame method: the resistance coefficient against
    # v tau / a rises from zero, peaks near v tau / a ~ 0.3-3 (the relaxation time matches the
    # contact transit time) and falls again (glassy, elastic at E(inf)); the pressure centroid
    # moves ahead of the wheel centre (> 0) at every speed.
    layer = zener_layer(1e-3)
    speeds = np.geomspace(0.05, 40.0, 8)
    mu, centroid = [], []
    for v in speeds:
        res = steady_rolling(layer, v, 0.05, 0.05, 5e-4, (14, 24), load=12.0, oversampling=2)
        mu.append(res.coefficient)
        centroid.append(res.centroid)
    mu = np.array(mu)
    peak = int(np.argmax(mu))
    assert 0 < peak < len(speeds) - 1
    assert mu[0] < 0.2 * mu[peak] and mu[-1] < 0.5 * mu[peak]
    assert np.all(np.diff(mu[: peak + 1]) > 0) and np.all(np.diff(mu[peak:]) < 0)
    assert np.all(np.array(centroid) > 0)


def test_lcp_solution_is_complementary_for_a_nonsymmetric_kernel():
    layer = zener_layer(1e-3)
    k = doppler_kernel(layer, 5.0, 5e-4, (8, 10), oversampling=2)
    iy, ix = np.divmod(np.arange(80), 10)
    mat = k[iy[:, None] - iy[None, :] + 7, ix[:, None] - ix[None, :] + 9]
    assert np.max(np.abs(mat - mat.T)) > 0.05 * mat[0, 0]  # the lag: not symmetric
    xi = (np.arange(10) - 4.5) * 5e-4
    b = 2e-6 - (xi[None, :] ** 2 / 0.1 + ((np.arange(8) - 3.5) * 5e-4)[:, None] ** 2 / 0.1)
    force, closed = solve_lcp(mat, b.ravel())
    gap = mat @ force - b.ravel()
    assert np.all(force >= 0) and np.all(gap >= -1e-12 * np.max(np.abs(b)))
    assert np.max(np.abs(force * gap)) < 1e-9 * np.max(force) * np.max(np.abs(b))


def test_loaded_active_set_equals_newton_on_the_approach():
    # the load as one more equation of the active set (loaded_lcp: delta in closed form on each
    # closed set) against Newton on delta around complete LCP solves (the fallback), same
    # non-symmetric kernel: the same complementary solution; the load to rounding (1e-12)
    from tyreroad.contact.solver.moving_frame import _newton_on_delta, loaded_lcp

    layer = zener_layer(1e-3)
    k = doppler_kernel(layer, 5.0, 5e-4, (8, 10), oversampling=2)
    iy, ix = np.divmod(np.arange(80), 10)
    mat = k[iy[:, None] - iy[None, :] + 7, ix[:, None] - ix[None, :] + 9]
    xi, y = (np.arange(10) - 4.5) * 5e-4, (np.arange(8) - 3.5) * 5e-4
    profile = (xi[None, :] ** 2 / 0.1 + y[:, None] ** 2 / 0.1).ravel()
    load = 1.0
    force, closed, delta, _ = loaded_lcp(mat, profile, load, profile <= profile.min())
    ref_force, ref_delta = _newton_on_delta(
        lambda d, c: solve_lcp(mat, d - profile, c), mat, 1e-6, load, 1e-13
    )
    assert 4 < np.count_nonzero(closed) < 60
    assert force.sum() == pytest.approx(load, rel=1e-12)
    assert delta == pytest.approx(ref_delta, rel=1e-10)
    np.testing.assert_allclose(force, ref_force, atol=1e-10 * force.max())


def test_resistance_curve_does_not_depend_on_how_the_speeds_are_chained():
    # one warm-started chain (serial) against two chains on dask threads, the speeds given out
    # of order: the same coefficients to the solver's rounding (each solve converges to the same
    # complementary solution whatever its start)
    from tyreroad.contact.solver.moving_frame import resistance_curve

    layer = zener_layer(1e-3)
    speeds = np.array([3.0, 0.3, 10.0])
    serial = resistance_curve(layer, speeds, 0.05, 0.05, 5e-4, (8, 12), 3.0, workers=0)
    chained = resistance_curve(layer, speeds, 0.05, 0.05, 5e-4, (8, 12), 3.0, workers=2)
    single = [
        steady_rolling(layer, v, 0.05, 0.05, 5e-4, (8, 12), load=3.0, oversampling=2).coefficient
        for v in speeds
    ]
    np.testing.assert_allclose(serial, single, rtol=1e-9)
    np.testing.assert_allclose(chained, single, rtol=1e-9)


# --- the two methods agree ---------------------------------------------------------------------
RIB_TAU = 2.5e-4  # [s] Zener relaxation time of the rib's tread (retardation 3 tau = 0.75 ms)


def rib_tread_greens(base: str, tau: float, samples: int):
    """Green's functions of the tread model for a 2 mm wide rib of a 4 mm Zener tread (E 25 -> 75
    MPa, relaxation time ``tau`` [s], rho 1100 kg/m^3) on ``base``: 0.5 mm elements, 28 x 4
    (offsets to 13.5 mm along x), ``samples`` at 25.6 kHz. Returns g [m N-1 s-1] (time,
    offset_y, offset_x), g_static [m N-1] and the time sampling."""
    from tyreroad.tread_model.config import GreensConfig, GridConfig, ModulusConfig, TreadConfig
    from tyreroad.tread_model.greens import compute_greens

    tread = TreadConfig(
        thickness=0.004, base=base, modulus=ModulusConfig(model="zener", relaxation_time=tau)
    )
    ds = compute_greens(
        tread,
        GridConfig(element_size=5e-4, elements=(28, 4)),
        GreensConfig(sampling_frequency=FS, samples=samples),
    )
    g = np.asarray(ds["g"].transpose("time", "offset_y", "offset_x").values, float)
    static = np.asarray(ds["g_static"].transpose("offset_y", "offset_x").values, float)
    return g, static, TimeSampling.from_greens(ds)


@pytest.fixture(scope="module")
def rib_greens():
    """The rib on a bonded tread, tau = 0.25 ms (the resistance peak lies at ~6 m/s), 128
    samples (5 ms: 6.7 retardation times, the creep has decayed to 1e-3 within the record)."""
    g, _, sampling = rib_tread_greens("bonded", RIB_TAU, 128)
    return g, sampling


@pytest.mark.slow
def test_time_stepping_and_moving_frame_agree_over_the_resistance_curve(rib_greens):
    # A cylinder (R = 0.2 m, 24 N) rolling a 2 mm rib of 4 x 0.5 mm elements over a flat road,
    # contact ~9 mm long: the tread model's greens.nc stepped in the road frame against one
    # wheel-frame solve with the Doppler compliance of the same sampled kernel (the z-transform
    # of g at omega = -v k_x, SampledCompliance), over the resistance curve: v tau / a_c from
    # ~0.04 to ~1.4 (0.8 ... 25.6 m/s, v dt = a/16 ... 2a); the coefficient rises (0.3 of the
    # peak), peaks (~6 m/s) and falls (0.4 of the peak). The issue asks 1 % on the approach and
    # 3 % on the resistance. Sharing the time discretisation, the methods differ in method
    # (time stepping with the windowed history and the per-step load Newton against a single
    # LCP) and in space: the road-frame elements are fixed, so the wheel passing them excites
    # the tread at v/a, which dissipates where v/a lies near the loss peak (1/(2 pi tau)): the
    # largest difference, measured +1.0 % at 0.8 m/s (with a contact half as long, R = 50 mm,
    # 12 N, at 0.4 m/s: +4.5 % with 0.5 mm elements, +0.8 % with 0.25 mm: it vanishes with the
    # element size); elsewhere <= 0.4 %, approach -0.3 ... -0.1 %. Road-frame steady state:
    # after 10 mm of run-in (memory 4.6 ms, and the contact has left the material pressed at
    # rest), mean over the last 4 mm (8 element passages: whole periods of the grid-phase
    # ripple); the wheel frame sees the same phases: the grid offsets k a / q, q = a / (v dt)
    # (up to 8 of them).
    g, sampling = rib_greens
    a, ny, radius, load = 5e-4, 4, 0.2, 24.0
    layer = zener_layer(RIB_TAU)
    memory = memory_time(g, DT)
    curve = []
    for speed in (0.8, 1.6, 3.2, 6.4, 12.8, 25.6):
        keep = int(round(4e-3 / (speed * DT)))
        steps = int(memory / DT) + int(round(10e-3 / (speed * DT))) + keep
        nx = int((0.032 + speed * steps * DT) / a)
        wheel = Wheel(speed=speed, radius=radius, start=0.016, load=load)
        r = roll(g, DT, np.zeros((ny, nx)), a, wheel, steps, formulation="rigid")
        delta = np.mean(r.approach[-keep:])
        mu = np.mean(r.resistance_force[-keep:]) / np.mean(r.total_force[-keep:])
        phases = max(1, min(8, int(round(a / (speed * DT)))))
        kernel = doppler_kernel(layer, speed, a, (ny, 40), sampling=sampling)
        mf = [
            steady_rolling(layer, speed, radius, math.inf, a, (ny, 40), load=load, offset=off,
                           kernel=kernel)
            for off in np.arange(phases) * a / phases
        ]  # fmt: skip
        mf_delta = np.mean([m.approach for m in mf])
        mf_mu = np.mean([m.coefficient for m in mf])
        assert delta == pytest.approx(mf_delta, rel=0.01), speed
        assert mu == pytest.approx(mf_mu, rel=0.03), speed
        curve.append(mu)
    peak = int(np.argmax(curve))
    assert 0 < peak < len(curve) - 1  # rises, peaks, falls
    assert curve[0] < 0.5 * curve[peak] and curve[-1] < 0.5 * curve[peak]


def test_sampled_compliance_converges_to_the_continuous_one_at_first_order():
    # The time stepping's discretisation, isolated: the moving-frame solution with the sampled
    # compliance (held forces, taper, record) against the one with U_z(k, omega), same grid, at
    # f_s = 25.6 ... 204.8 kHz (record 5 ms). The hold leads by dt/2, which shortens the
    # viscoelastic lag: the coefficient is low by -4.0 %, -2.4 %, -1.3 %, -0.71 % (measured;
    # ratios 1.67, 1.79, 1.88 -> 2: first order once the second-order part has faded); the
    # approach, which does not depend on the lag's sign, at second order (+0.06 % ... +0.001 %).
    # Asserted: each halving of dt shrinks the error by 1.5-2.5 (first order with its
    # second-order part), the finest within 1 %, and the approach error below 0.1 %.
    layer = zener_layer(RIB_TAU)
    speed, a, shape, radius, load = 3.2, 5e-4, (4, 40), 0.2, 24.0

    def coefficient(sampling):
        kernel = doppler_kernel(layer, speed, a, shape, sampling=sampling)
        runs = [
            steady_rolling(layer, speed, radius, math.inf, a, shape, load=load, offset=off,
                           kernel=kernel)
            for off in np.arange(4) * a / 4
        ]  # fmt: skip
        return np.mean([m.coefficient for m in runs]), np.mean([m.approach for m in runs])

    mu0, delta0 = coefficient(None)
    errors = []
    for fs in (25600.0, 51200.0, 102400.0):
        mu, delta = coefficient(TimeSampling(fs, int(round(5e-3 * fs))))
        errors.append(mu / mu0 - 1)
        assert abs(delta / delta0 - 1) < 1e-3
    assert all(e < 0 for e in errors)  # the hold's lead: less lag, less resistance
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 1.5) & (ratios < 2.5)), ratios
    assert abs(errors[-1]) < 0.02


HALFSPACE_TAU = 3e-5  # [s] a fast Zener: surface waves at low k are damped only weakly


@pytest.fixture(scope="module")
def halfspace_greens():
    """The rib on a Zener half-space with inertia, tau = 30 us, 64 samples (2.5 ms). Rayleigh
    waves (~80 m/s) leave the 14 mm grid within 0.2 ms, so every element's static sum is met to
    2e-6; a single wavenumber below ~1/(c_R T) is still ringing or building up at T (the loss
    factor at omega = c_R k is ~2 omega tau, 0.05 at k = 10 rad/m)."""
    return rib_tread_greens("halfspace", HALFSPACE_TAU, 64)


def _rib_steady_state(g, speed, load, radius=0.2, ny=4, a=5e-4):
    """Road-frame steady rolling of a cylinder over a flat strip: mean approach [m] and
    resistance coefficient [1] over the last 4 mm, after the kernel's memory and 10 mm of
    run-in (the contact, ~9 mm long, has left the material pressed at rest)."""
    keep = int(round(4e-3 / (speed * DT)))
    steps = int(memory_time(g, DT) / DT) + int(round(10e-3 / (speed * DT))) + keep
    nx = int((0.032 + speed * steps * DT) / a)
    wheel = Wheel(speed=speed, radius=radius, start=0.016, load=load)
    r = roll(g, DT, np.zeros((ny, nx)), a, wheel, steps, formulation="rigid")
    force = np.mean(r.total_force[-keep:])
    return np.mean(r.approach[-keep:]), np.mean(r.resistance_force[-keep:]) / force


def _rib_moving_frame(layer, speed, sampling, load, radius=0.2, shape=(4, 40), a=5e-4):
    """Wheel-frame steady rolling with the sampled compliance, averaged over the road-grid
    phases the time stepping sees (a / (v dt) of them, at most 8): approach [m], coefficient."""
    kernel = doppler_kernel(layer, speed, a, shape, sampling=sampling)
    phases = max(1, min(8, int(round(a / (speed * DT)))))
    runs = [
        steady_rolling(layer, speed, radius, math.inf, a, shape, load=load, offset=off,
                       kernel=kernel)
        for off in np.arange(phases) * a / phases
    ]  # fmt: skip
    return np.mean([m.approach for m in runs]), np.mean([m.coefficient for m in runs])


def test_sampled_moving_frame_is_static_at_rest_on_a_halfspace_with_inertia(halfspace_greens):
    # v -> 0 on a half-space with inertia: the moving frame with the time stepping's sampled
    # compliance, the time stepping and the static solve must give the same approach. Each
    # wavenumber's record has not settled by T (surface waves at every k: ``unsettled`` is the
    # largest remainder, 0.99 of U_z(k, 0)); summed over k that remainder is a wave front ~0.2 m
    # away, outside the greens grid, but the periodic FFT cell folded it back as a uniform
    # offset (+0.67 % on the approach before the remainder was folded into the last lag; 1.6 %
    # with the paper's tau = 6.2 us; these tolerances fail it).
    # - at rest, against the static solve with the tread model's own g_static (Love's rectangle
    #   on a half-space; the continuous kernel at rest is the same to 1e-15 within the greens
    #   grid): approach and force map to 1e-5 (measured 2e-7 and 4e-7: the table's
    #   interpolation, 1e-4 of |H| per wavenumber, and the creep's c(T) = 1 - 3e-7); no
    #   resistance (the omega = 0 kernel is even);
    # - the time stepping at 0.8 m/s (v dt = a/32, v 3 tau / a_c ~ 0.01) against the sampled
    #   moving frame at that speed and the static solve: 1e-3 (measured +2.2e-4 and -2.8e-4: the
    #   road grid, which grows with v; the old code was 6.5e-3 off), and its resistance is
    #   small: below 1e-2 of a_c / R, the scale of a rolling resistance (measured 5.3e-3 of it,
    #   the creep lag).
    g, g_static, sampling = halfspace_greens
    layer = TreadLayer(0.004, NU, 1100.0, "halfspace", ZenerModulus(E, 3 * E, HALFSPACE_TAU))
    a, shape, radius, load = 5e-4, (4, 40), 0.2, 24.0
    assert SampledCompliance(layer, sampling, 10.0, 1e4).unsettled > 0.5
    at_rest = dict(radius=radius, crown_radius=math.inf, element_size=a, shape=shape, load=load)
    static = steady_rolling(layer, 0.0, kernel=crop_kernel(g_static, *shape), **at_rest)
    sampled = steady_rolling(layer, 0.0, sampling=sampling, **at_rest)
    assert sampled.approach == pytest.approx(static.approach, rel=1e-5)
    assert np.max(np.abs(sampled.force - static.force)) < 1e-5 * np.max(static.force)
    assert abs(sampled.coefficient) < 1e-12
    delta, mu = _rib_steady_state(g, 0.8, load)
    mf_delta, _ = _rib_moving_frame(layer, 0.8, sampling, load)
    assert delta == pytest.approx(mf_delta, rel=1e-3)
    assert delta == pytest.approx(static.approach, rel=1e-3)
    contact = a * np.count_nonzero(static.force.any(axis=0)) / 2
    assert abs(mu) < 1e-2 * contact / radius


def test_time_stepping_and_moving_frame_agree_on_a_halfspace_with_inertia(halfspace_greens):
    # The 1 % on the approach and 3 % on the resistance, on the half-space with inertia
    # (the bonded 4 mm layer of the resistance-curve test has no waves below its first
    # thickness resonance) at 3.2 and 6.4 m/s (v dt = a/4, a/2; resistance rising with v tau).
    # Measured: approach -0.20 %, -0.31 %; coefficient -1.3 %, -0.9 %, the same as with a
    # massless tread (the road-frame elements: the method's own difference, see the curve test).
    g, _, sampling = halfspace_greens
    layer = TreadLayer(0.004, NU, 1100.0, "halfspace", ZenerModulus(E, 3 * E, HALFSPACE_TAU))
    for speed in (3.2, 6.4):
        delta, mu = _rib_steady_state(g, speed, 24.0)
        mf_delta, mf_mu = _rib_moving_frame(layer, speed, sampling, 24.0)
        assert delta == pytest.approx(mf_delta, rel=0.01), speed
        assert mu == pytest.approx(mf_mu, rel=0.03), speed
        assert mu > 0


def test_sampled_compliance_is_the_z_transform_of_the_sampled_step_response():
    # The table lookup (4-point Lagrange in log k and omega) against the direct sum
    # sum_j (s_{j+1} - s_j) exp(-i omega j dt) of the same step response, with the record's
    # remainder beyond a massless tread's, r = c(T) U_z(k, 0) - s(T), at the last lag (c the
    # sampled creep of E(0)/E(omega)), at wavenumbers and frequencies between the table's nodes,
    # negative and aliased (beyond pi/dt) frequencies included: 1e-4 of |H| (the interpolation's
    # error; the sum itself is exact). At omega = 0 it is c(T) U_z(k, 0), the static compliance
    # to the record's creep, to the same 1e-4.
    from tyreroad.tread_model import timedomain
    from tyreroad.tread_model.layer import surface_compliance

    layer = zener_layer(RIB_TAU)
    sampling = TimeSampling(FS, 128)
    table = SampledCompliance(layer, sampling, 50.0, 3e4)
    freq = timedomain.internal_frequencies(FS, 128, 4)
    taper = timedomain.lowpass_taper(freq, FS, 0.4, 0.5)
    w = 2 * np.pi * freq
    modulus = layer.modulus(w)
    creep = timedomain.step_response(np.real(E / modulus), freq, FS, taper)[128]
    assert 0.999 < creep < 1.0  # the record holds 6.7 retardation times: exp(-6.7) ~ 1e-3
    for k in (73.0, 1234.5, 2.2e4):
        u = surface_compliance(k, w, layer.thickness, modulus, NU, layer.density, layer.base)
        step = timedomain.step_response(u.real, freq, FS, taper)
        static = float(np.real(u[0]))
        held = np.diff(step[:129])
        held[-1] += creep * static - step[128]
        omegas = np.array([0.0, 333.0, -2.1e3, 4.4e4, 1.7e5, -3.9e5])
        direct = np.exp(-1j * omegas[:, None] * DT * np.arange(128)[None, :]) @ held
        got = table(np.full(omegas.size, k), omegas)
        assert np.allclose(got, direct, rtol=0, atol=1e-4 * np.max(np.abs(direct))), k
        assert got[0].real == pytest.approx(creep * static, rel=1e-4)


# --- bad input ----------------------------------------------------------------------------------
def test_bad_rolling_input_is_refused_with_a_fix():
    g = sls_kernel(halfspace(6, 8), ng=16)
    road = np.zeros((6, 30))

    def run(wheel, steps, **kw):
        return roll(g, DT, road, A, wheel, steps, formulation="rigid", **kw)

    with pytest.raises(InputError, match="speed"):
        run(Wheel(speed=0.0, radius=0.1, start=0.01, load=5.0), 5)
    with pytest.raises(InputError, match="not both"):
        run(Wheel(speed=5.0, radius=0.1, start=0.01, load=5.0, approach=1e-5), 5)
    with pytest.raises(InputError, match="leaves the road strip") as err:
        run(Wheel(speed=50.0, radius=0.1, start=0.01, load=5.0), 40, window=10)
    assert "rolling.start" in err.value.fix
    with pytest.raises(SolverError, match="window cannot carry"):
        run(Wheel(speed=5.0, radius=0.1, start=0.015, load=500.0), 5, window=6)
    layer = zener_layer(1e-3)
    with pytest.raises(InputError, match="shear wave speed"):
        steady_rolling(layer, 100.0, 0.05, 0.05, 5e-4, (8, 8), load=1.0)


def test_sampled_compliance_refuses_what_the_time_stepping_cannot_run():
    # An elastic tread with inertia rings undamped at every wavenumber: the sampled form does
    # not converge (before: the active set cycled at rest, 87.8 um against 104.9 um at 5 m/s in
    # one set-up; with the remainder folded, a spurious coefficient -1e-4) and the time stepping
    # has no Green's functions for it (a static-only greens.nc): refused, the fix naming the
    # continuous compliance. A record shorter than the creep has no greens.nc either (the
    # greens stage's static-sum check): refused with the samples that would do.
    from tyreroad.errors import DatasetError
    from tyreroad.tread_model.config import GreensConfig, GridConfig, ModulusConfig, TreadConfig
    from tyreroad.tread_model.greens import compute_greens
    from tyreroad.tread_model.modulus import ConstantModulus

    elastic = TreadLayer(0.004, NU, 1100.0, "halfspace", ConstantModulus(E))
    with pytest.raises(InputError, match="lossless") as err:
        steady_rolling(
            elastic, 1.0, 0.05, 0.05, 5e-4, (8, 8), load=1.0, sampling=TimeSampling(FS, 64)
        )
    assert "sampling=None" in err.value.fix
    static_only = compute_greens(
        TreadConfig(base="halfspace", modulus=ModulusConfig(model="constant")),
        GridConfig(element_size=1e-3, elements=(4, 4)),
        GreensConfig(sampling_frequency=FS, samples=64),
    )
    with pytest.raises(DatasetError, match="static-only"):
        TimeSampling.from_greens(static_only)
    slow = zener_layer(1e-3)  # retardation 3 ms: a 2.5 ms record holds ~0.7 of the creep
    with pytest.raises(InputError, match="too short for the tread's creep") as err:
        SampledCompliance(slow, TimeSampling(FS, 64), 10.0, 1e4)
    assert "greens.samples" in err.value.fix


def test_wheel_mass_settles_to_the_constant_load_solution():
    # With a wheel mass the approach is a degree of freedom (m delta'' = load - F, implicit
    # Newmark): started at rest in static equilibrium, it is set swinging by the change from
    # standing to rolling and must oscillate about the constant-load solution, so that over the
    # last 3 ms the mean force is the load within 1 % and the mean approach the constant-load
    # approach within 1 % (the swing, undamped by the scheme, is damped by the tread's loss).
    ny, nx = 8, 160
    g = sls_kernel(halfspace(ny, 16), tau=1e-4, ng=48)
    common = dict(speed=2.0, radius=0.05, crown_radius=0.05, start=0.012, load=8.0)
    steps = 300
    loaded = roll(
        g, DT, np.zeros((ny, nx)), A, Wheel(**common), steps, formulation="rigid", window=12
    )
    massive = roll(
        g,
        DT,
        np.zeros((ny, nx)),
        A,
        Wheel(**common, wheel_mass=0.01),
        steps,
        formulation="rigid",
        window=12,
    )
    tail = slice(steps - 77, steps)
    assert np.ptp(massive.total_force) > 1e-3 * 8.0  # it does move
    assert np.mean(massive.total_force[tail]) == pytest.approx(8.0, rel=0.01)
    assert np.mean(massive.approach[tail]) == pytest.approx(
        np.mean(loaded.approach[tail]), rel=0.01
    )

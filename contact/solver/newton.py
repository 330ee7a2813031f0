"""Contact solver: nonlinear interfacial springs or rigid (Lagrange multiplier) contact between a
rigid rough road (body 1) and the viscoelastic tread (body 2), static or by time stepping
(Andersson & Kropp 2008, doi:10.1016/j.jsv.2008.04.013, sec. 2.3-2.5, 3).

Notation: elements e on an ny x nx grid, flat index ``e = iy * nx + ix``; road heights
``z1_e = z_max_e``; the tread's undeformed surface at ``z2 = max(z1) - delta``. With the history
term ``w_old`` (eq. 14, 29) and the instantaneous compliance ``G1 = dt g[0]`` over offsets, each
time step solves for the spring compressions zeta (eq. 28, 31)

    r(zeta) = zeta - b + G1 F(zeta) = 0,        b = z1 - z2 - w_old,                   (32)

by Newton-Raphson with the Jacobian ``I + G1 diag(k)`` (eq. 33, 21), where F(zeta) and k(zeta)
are the spring laws (zero for zeta <= 0). For one element this step is the scalar iteration of
the paper, whose eq. (22) has a misprint: eq. (22) of the paper must read
``zeta^{a+1} = zeta^a - f/(1 + k(zeta^a) g(1) dt)``, as eq. (21) says. The system is
semismooth: only elements with k > 0 enter the linear solve, the others follow explicitly, and the
set is revised every iteration (the outer active-set loop of sec. 3 merged into the Newton loop).
The linear solve uses the symmetric form ``(I + S G S) u = -S r`` with ``S = diag(sqrt k)``, then
``D dzeta = S u`` and ``dzeta = -r - G D dzeta`` on all elements. A backtracking line search on
``|r|`` keeps large steps from diverging. Convergence: in compression ``|r|_inf <= tol |b|_inf``
and in force ``|k r|_inf <= tol |F|_inf`` (with a floor at the rounding level). Each step starts
from the extrapolation of the previous compressions (time stepping: quadratic, or adaptive up to
fifth order, :class:`Predictor`); time stepping reuses a factorised Jacobian across iterations
and steps while it still contracts the residual four-fold (chord iteration). This module is the
readable reference; the compiled engine :mod:`tyreroad.contact.solver.engine` runs the same
mathematics with the whole time step in native code, and the tests hold the two together.

The rigid formulation has no springs: each element is closed (penetration p = b - G F = 0,
F >= 0) or open (F = 0, p <= 0), solved exactly by a primal-dual active-set loop (Hintermueller,
Ito & Kunisch 2002, doi:10.1137/S1052623401383558) with a non-negative least-squares fallback.
The static method uses the same functions with ``G = g_static`` and ``w_old = 0``.

Tangent contact stiffness (linearised system, d b / d delta = 1): springs
``K = 1^T (diag(1/k_a) + G_aa)^-1 1 = 1^T S (I + S G S)^-1 S 1`` over elements with k > 0, rigid
``K = 1^T G_cc^-1 1`` over closed elements. For time stepping it is evaluated with the static
compliance at the current spring state: the stiffness of the steady state the system would settle
to, which is what the quasi-static curves of the paper show.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.optimize
import scipy.sparse.linalg

from tyreroad.contact.interface.laws import SpringLaw, evaluate_law
from tyreroad.contact.solver.operator import Compliance

_EPS = np.finfo(float).eps


# --- one solve: springs and rigid ---------------------------------------------------------------
@dataclass
class StepSolution:
    """State after one solved step.

    force : (M,) [N];  compression : (M,) [m] (rigid: penetration, 0 on closed elements);
    stiffness : (M,) spring stiffness [N m-1] (rigid: zeros); iterations : Newton iterations
    (rigid: active-set passes); residual : final |r|_inf [m]; active : bool (M,) elements carrying
    load (springs: zeta > 0; rigid: closed).
    """

    force: np.ndarray
    compression: np.ndarray
    stiffness: np.ndarray
    iterations: int
    residual: float
    active: np.ndarray
    converged: bool = True


def solve_springs_step(
    compliance: Compliance,
    b: np.ndarray,
    law: SpringLaw,
    index: np.ndarray,
    start: np.ndarray | None = None,
    tolerance: float = 1e-10,
    max_iterations: int = 50,
    chord: bool = False,
) -> StepSolution:
    """Solve ``zeta - b + G F(zeta) = 0`` (eq. 32) by damped semismooth Newton-Raphson.

    ``chord`` reuses the factorised Jacobian of an earlier iteration or step while the contact
    set is unchanged and each iteration still reduces |r| four-fold (simplified Newton; the
    convergence criteria are the same, only the iteration count differs).
    Returns the solution; ``converged`` False (with the last iterate) if the tolerances were not
    met in ``max_iterations``.

    Parameters
    ----------
    compliance : Compliance
        G [m N-1] (``dt g[0]`` for a time step, ``g_static`` for the static method).
    b : ndarray (M,)
        Free compression z1 - z2 - w_old [m].
    law : SpringLaw
        Interfacial laws.
    index : ndarray (M,) of int
        Flat element index of each unknown.
    start : ndarray (M,) or None
        Warm start zeta [m] (default b).
    tolerance : float
        Relative Newton tolerance.
    max_iterations : int
        Newton iterations.
    chord : bool
        Reuse the factorised Jacobian (chord iteration).
    """
    zeta = np.array(b if start is None else start, dtype=float)
    force, stiff = evaluate_law(law, zeta, index)
    residual = zeta - b + compliance.matvec(force)
    scale = max(float(np.max(np.abs(b), initial=0.0)), 1e-300)

    def converged(r: np.ndarray, f: np.ndarray, k: np.ndarray) -> bool:
        rmax = float(np.max(np.abs(r), initial=0.0))
        kmax = float(np.max(k, initial=0.0))
        force_error = float(np.max(np.abs(k * r), initial=0.0))
        force_floor = tolerance * float(np.max(f, initial=0.0)) + 64 * _EPS * scale * kmax
        return rmax <= tolerance * scale and force_error <= force_floor

    reuse = chord
    done = converged(residual, force, stiff)
    for iteration in range(max_iterations + 1):
        if done:
            return StepSolution(
                force,
                zeta,
                stiff,
                iteration,
                float(np.max(np.abs(residual), initial=0.0)),
                zeta > 0,
            )
        if iteration == max_iterations:
            break
        step = _newton_direction(compliance, law, index, zeta, force, stiff, residual, True, reuse)
        # backtracking on |r|_2 (Armijo, c = 1e-4): the full Newton step first
        norm = float(np.linalg.norm(residual))
        accepted = False
        for predicted in (True, False):
            if not predicted:  # the plain semismooth direction is a descent direction of |r|
                step = _newton_direction(
                    compliance, law, index, zeta, force, stiff, residual, False
                )
            alpha = 1.0
            for _ in range(4 if predicted else 40):
                trial = zeta + alpha * step
                f_t, k_t = evaluate_law(law, trial, index)
                r_t = trial - b + compliance.matvec(f_t)
                norm_t = float(np.linalg.norm(r_t))
                done = converged(r_t, f_t, k_t)
                if norm_t <= (1.0 - 1e-4 * alpha) * norm or done:
                    accepted = True
                    break
                alpha *= 0.5
            if accepted:
                break
        if not accepted:
            if reuse:  # a stale Jacobian may point the wrong way: retry with a fresh one
                reuse = False
                continue
            break  # no decrease along the Newton direction: report non-convergence
        reuse = chord and norm_t <= 0.25 * norm
        zeta, force, stiff, residual = trial, f_t, k_t, r_t
    return StepSolution(
        force,
        zeta,
        stiff,
        max_iterations,
        float(np.max(np.abs(residual), initial=0.0)),
        zeta > 0,
        converged=False,
    )


def _newton_direction(
    compliance: Compliance,
    law: SpringLaw,
    index: np.ndarray,
    zeta: np.ndarray,
    force: np.ndarray,
    stiff: np.ndarray,
    residual: np.ndarray,
    predict: bool,
    reuse: bool = False,
    passes: int = 8,
) -> np.ndarray:
    """Newton step of eq. (32)-(33). With ``predict``, the inner active-set loop: elements
    predicted to touch are linearised about zeta = 0 with the stiffness at their predicted
    compression (F ~ k (zeta + dzeta)), those predicted to open drop their force
    (F ~ 0); repeated until the predicted contact set is stable. Without it, the plain semismooth
    step with the current stiffnesses. ``reuse``: take the stiffnesses of the factorised system
    kept by ``compliance`` if it is on the same elements (chord iteration)."""
    k = stiff
    shift = np.zeros_like(zeta)  # the model's force offset c: F(zeta + d) ~ F + k d + c
    state = zeta > 0
    for _ in range(passes if predict else 1):
        newton = np.flatnonzero(k > 0)
        rhs = residual + compliance.matvec(shift) if shift.any() else residual
        if newton.size:
            s = compliance.cached_scale(newton) if reuse else None
            if s is None:
                s = np.sqrt(k[newton])
            u = compliance.solve_shifted(newton, s, -s * rhs[newton])
            load_change = np.zeros_like(zeta)
            load_change[newton] = s * u
            step = -rhs - compliance.matvec(load_change)
        else:
            step = -rhs  # no spring stiff: the compressions follow explicitly
        if not predict:
            return step
        predicted = zeta + step
        new_state = predicted > 0
        if np.array_equal(new_state, state):
            return step
        state = new_state
        k = stiff.copy()
        shift = np.zeros_like(zeta)
        entering = state & (zeta <= 0)
        if entering.any():
            _, k_enter = evaluate_law(law, predicted[entering], index[entering])
            k[entering] = k_enter
            shift[entering] = k_enter * zeta[entering]
        leaving = ~state & (zeta > 0)
        k[leaving] = 0.0
        shift[leaving] = -force[leaving]
    return step


def solve_rigid_step(
    compliance: Compliance,
    b: np.ndarray,
    closed: np.ndarray | None = None,
    max_iterations: int = 100,
) -> StepSolution:
    """Rigid contact (Lagrange multipliers = element forces): find F >= 0 with penetration
    p = b - G F <= 0 and F p = 0, exactly, by a primal-dual active-set loop.

    Parameters
    ----------
    compliance : Compliance
        G [m N-1].
    b : ndarray (M,)
        Free penetration z1 - z2 - w_old [m].
    closed : ndarray (M,) of bool or None
        Warm start: the previous closed set.
    max_iterations : int
        Active-set passes before the NNLS fallback.
    """
    m = b.size
    closed = (b > 0) if closed is None else closed.copy()
    # penetrations below the rounding level of b count as touching, not penetrating
    p_tol = 64 * _EPS * max(float(np.max(np.abs(b), initial=0.0)), 1e-300)
    force = np.zeros(m)
    for iteration in range(1, max_iterations + 1):
        idx = np.flatnonzero(closed)
        force = np.zeros(m)
        if idx.size:
            force[idx] = compliance.solve(idx, b[idx])
        pen = b - compliance.matvec(force)
        new = np.where(closed, force > 0, pen > p_tol)
        if np.array_equal(new, closed):
            pen[closed] = 0.0
            return StepSolution(force, pen, np.zeros(m), iteration, 0.0, closed)
        closed = new
    # cycling (G is not an M-matrix): the equivalent convex QP by non-negative least squares
    if m > compliance.dense_limit:
        raise np.linalg.LinAlgError("rigid active set did not settle")
    g = compliance.submatrix(np.arange(m))
    upper = scipy.linalg.cholesky(0.5 * (g + g.T))
    rhs = scipy.linalg.solve_triangular(upper.T, b, lower=True)
    force, _ = scipy.optimize.nnls(upper, rhs, maxiter=50 * m)
    closed = force > 0
    pen = b - compliance.matvec(force)
    pen[closed] = 0.0
    return StepSolution(force, pen, np.zeros(m), max_iterations + 1, 0.0, closed)


def tangent_stiffness(compliance: Compliance, state: StepSolution, formulation: str) -> float:
    """dF_total/d delta [N m-1] of the linearised system at ``state`` (see module docstring).

    Parameters
    ----------
    compliance : Compliance
        The compliance of the linearised system [m N-1].
    state : StepSolution
        The solved step.
    formulation : str
        'springs' or 'rigid'.
    """
    if formulation == "rigid":
        idx = np.flatnonzero(state.active)
        return float(np.sum(compliance.solve(idx, np.ones(idx.size))))
    idx = np.flatnonzero(state.stiffness > 0)
    s = np.sqrt(state.stiffness[idx])
    return float(np.sum(s * compliance.solve_shifted(idx, s, s)))


# --- acceleration of the chord iteration --------------------------------------------------------
def anderson_direction(
    direction: np.ndarray, d_iterates: np.ndarray, d_directions: np.ndarray
) -> np.ndarray:
    """Type-II Anderson mixing of a chord direction (Walker & Ni 2011, doi:10.1137/10078356X),
    the readable twin of the compiled engine's ``_anderson``.

    The chord iteration ``zeta <- zeta + d``, ``d = -P r(zeta)`` with a kept (stale) inverse P
    contracts the residual by one factor of ``I - P J`` per iteration (~0.1 when the kept
    stiffnesses have drifted by up to 1/8). With the differences of the last k iterates
    ``dX`` and of their chord directions ``dF``, the mixed direction
    ``d - (dX + dF) gamma``, ``gamma = argmin |d - dF gamma|_2``, is the chord step of a
    multisecant correction of P: it removes the error components the pairs have seen. A pair
    whose difference is (nearly) a combination of the earlier ones (Cholesky pivot of
    ``dF^T dF`` below 1e-10 of its diagonal) gets gamma = 0.

    Parameters
    ----------
    direction : ndarray (M,)
        Chord direction d at the current iterate [m].
    d_iterates, d_directions : ndarray (k, M)
        Differences of consecutive iterates [m] and of their chord directions [m], any order.

    Returns
    -------
    ndarray (M,)
        The mixed direction [m].
    """
    d = np.asarray(direction, dtype=float)
    dx = np.atleast_2d(np.asarray(d_iterates, dtype=float))
    df = np.atleast_2d(np.asarray(d_directions, dtype=float))
    count = df.shape[0]
    if count == 0:
        return d.copy()
    normal = df @ df.T
    use = np.zeros(count, dtype=bool)
    for j in range(count):
        # the pivot of pair j against the pairs kept before it
        kept = np.flatnonzero(use[:j])
        sub = normal[np.ix_(kept, kept)]
        cross = normal[kept, j]
        pivot = normal[j, j] - (cross @ np.linalg.solve(sub, cross) if kept.size else 0.0)
        use[j] = pivot > 1e-10 * normal[j, j]
    gamma = np.zeros(count)
    sel = np.flatnonzero(use)
    if sel.size:
        gamma[sel] = np.linalg.solve(normal[np.ix_(sel, sel)], df[sel] @ d)
    return d - (dx + df).T @ gamma

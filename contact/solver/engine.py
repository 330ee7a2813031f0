"""The compiled time-stepping engine: the whole time step of eqs. (29)-(33) in native code.

:class:`Engine` runs the same mathematics as the readable reference
(:class:`tyreroad.contact.solver.drivers.TimeStepper` with
:func:`tyreroad.contact.solver.newton.solve_springs_step` / ``solve_rigid_step`` and
:class:`tyreroad.contact.solver.history.SpectralHistory`; the engine's own history scheme has the
readable twin :class:`tyreroad.contact.solver.history.PartitionedHistory`, and both are tested
against the plain sum :class:`~tyreroad.contact.solver.history.DenseHistory`), every step of a
run inside one numba call: the history term, the predictor, the Newton (springs) or active-set
(rigid) iterations with the contact set changing, and the update of the history. No Python
runs per step; Python is back only when a step fails (then the reference solves that step),
when a working set is rebuilt, and every ``chunk`` steps for progress reports.

History (eqs. 14, 29)
    ``w_old[N] = dt sum_m sum_{j>=1} g[j, e-m] F_m[N-j]``: a real 2-D FFT of each step's forces on
    the zero-padded grid (2 ny - 1, 2 nx - 1 rounded up to fast lengths, P spectral points); in
    time a uniformly partitioned convolution of partition length L (``block``, default
    :func:`~tyreroad.contact.solver.history.default_partition`: L = 32 for Ng = 256) with a
    direct part: the lags inside the running block are summed directly; each finished block is
    transformed once along time (FFT of length 2L) into a frequency-domain delay line of the
    last K = Ng / L blocks, and ``IFFT(sum_m A_{b+1-m} Q_m)`` gives the whole far history of
    the next block (overlap-save; :func:`build_history`, readable twin
    :class:`~tyreroad.contact.solver.history.PartitionedHistory`). The direct part runs in
    sub-blocks of S = 4 steps (:data:`~tyreroad.contact.solver.history.SUB_BLOCK`): a step
    sums only its own sub-block's lags (1.5 on average), and once per sub-block the older
    lags of its 4 steps are summed into their far rows (:func:`_presum`, after the push that
    ends the previous sub-block), each source spectrum and kernel lag read once for the 4
    targets; the same products, added in the same order (sources oldest first), as summing
    every lag at every step (tested bit for bit). Per step and spectral point this costs
    ~(L - 1) / 2 direct multiply-adds, 2K delay-line multiply-adds and two FFTs of 2L points
    over L steps: it grows with Ng only through K, and the far ring holds L steps, not Ng + L
    (:func:`~tyreroad.contact.solver.history.partitioned_cost`). The far part of
    the next block gathers in a second far buffer (the running block reads the first): its
    older terms ``sum_{m>=2}`` (7/8 of the delay line for K = 8) depend on finished blocks
    only and may be summed during the block (:func:`_history_partial`, on a second thread,
    see Threads); the flush then adds the finished block's own term; the terms are added from
    the oldest block to the newest in either case (the same bits). A symmetric kernel
    (real spectra) keeps half of Q (Hermitian in time) and real direct-part spectra. The
    transforms are FFTW plans (the library pyfftw ships), made once and executed from compiled
    code through ctypes. Everything stays float64 (the 1e-9 agreement with the reference).
    The rolling loop builds the same history on its periodic grid with :func:`build_history`.

Springs step (eq. 32)
    ``r(zeta) = zeta - b + G1 F(zeta) = 0`` with ``G1 = dt g[0]``. The Jacobian is
    ``I + G1 diag(k)`` (eq. 33 and 21; eq. (22) of the paper must read
    ``zeta^{a+1} = zeta^a - f/(1 + k(zeta^a) g(1) dt)``, as eq. (21) says: the scalar form of
    this step, which the direction below reduces to for one element). With ``a`` the elements
    with k > 0 and ``A = diag(1/k_a) + G1_aa`` the direction is
    ``dzeta = -r + G1[:, a] y``, ``y = A^-1 r_a``. Two ways to get it, by the number n of
    loaded elements:

    - n <= :data:`_EXACT_LIMIT` (96) and G1 symmetric: the exact Newton direction, a fresh
      Cholesky factorisation of A every iteration (n^3 / 3 flops: ~20 us at n = 40) and one
      product ``G1[:, a] y``. Quadratic convergence: 3.35 iterations per step on the partial
      bench case against 9.2 for the chord below (which must also re-border or refresh its
      inverse at most steps as elements enter and leave).
    - beyond: a chord iteration on a kept ``A^-1`` (stiffnesses of the last refresh),
      bordered in O(n^2) when an element enters, downdated (Schur complement) when one
      leaves, refreshed (rank-one updates when at most n / 32 stiffnesses drifted by more
      than 1/8, else a full rebuild) when an iteration reduces ``|r|`` less than four-fold.
      ``y`` comes from a float32 copy of ``A^-1`` (it only steers: the iterates converge to
      the same tolerance on the exact residual), its lower triangle when G1 is symmetric
      (n^2 / 2 entries, 320 kB at n = 400; :func:`_kept_direction`). With every element
      loaded, ``G1 y = A y - diag(c) y = r_a - diag(c) y`` (c the kept 1/k) makes the
      direction ``-diag(c) y``, no product; else ``G1[:, a] y`` is one float64 product.
      (The code before kept ``C = G1[:, a] A^-1``, n x M, with O(M n) work per change and
      streamed its float32 copy, 640 kB at 400 elements, for ``-r + C r_a``, a difference
      of two nearly equal terms there: 2.72 iterations per step at 20 x 20 all active
      against 2.67 now. The rolling loops still keep C, ``Engine(correction=True)``: their
      window shift moves its rows.) The chord directions are Anderson-mixed
      (:func:`_anderson`, three secant pairs kept across steps while the kept inverse stays
      the same, reset when it changes; a mixed direction the line search rejects is retried
      plain): the chord alone contracts ~12-fold per iteration at 20 x 20 all active (the
      drift of the kept stiffnesses), so the adaptive predictor's residual (~270 times the
      tolerance) took 4.13 iterations; mixed, the first iteration of a step already gains
      ~180-fold. A mixed step may contract unevenly, so only from its eighth iteration does
      a poor contraction trigger a refresh (else rebuilds ran at every ~30 steps).

    The residual is evaluated in float64: the loaded elements' columns of G1 when few are
    loaded (dense columns on grids up to 1024 elements, else read from the kernel), else an
    FFT pair on the padded grid (at 20 x 20 all active 8 us against 24 us for the dense
    product, whose 1.3 MB also pushed the history out of L2; rounding ~1e-16 of ``|G1| |F|``,
    far below the tolerance). A backtracking line search on ``|r|_2`` (Armijo, c = 1e-4)
    guards each step; the evaluation it accepts is the next iterate's residual (one law
    sweep and one product per iteration). Convergence: ``|r|_inf <= tol |b|_inf`` and
    ``|k r|_inf <= tol |F|_inf`` (floored at the rounding level), as the reference, tested
    once per evaluation.

Working set (springs, by default)
    An element with ``b <= 0`` cannot be compressed when G1 >= 0 and F >= 0
    (``zeta = b - G1 F <= b``), so the Newton runs on a working set S of candidates (``b >
    -b_max / 2``, those in contact): dense ``G1_SS`` (|S| ~ 100-300 at the footprint against
    M = 15,000; 79 of 400 at 20 x 20 partial, 26 of them loaded), the laws of S, a kept
    inverse over S, the predictor's order chosen on S. On a grid of at most 4096 elements
    whose first working set would hold more than a third of it, the engine solves on the
    whole grid instead (at 20 x 20 all active, S = all 400: its dense products cost more
    than the FFT pairs, ~3,000 against ~5,000 steps/s measured); once built, a working set
    stays. At 20 x 20 partial the working set is what takes the step from ~12,000 to
    ~16,000 steps/s (below): law sweeps, products, convergence tests and the Newton's copies
    over 79 elements instead of 400. After the solve one product on the
    whole grid gives ``zeta = b - G1 F`` outside S exactly; if any of them (or any ``b > 0``
    outside S) would touch, S is rebuilt in Python and the step solved again. With G1 >= 0
    (checked once: the half-space kernels) none can touch (``zeta <= b <= 0`` there), so
    that product, an output only, runs on recorded steps and the last step of a run (0.6 ms
    of a ~3.3 ms footprint step); in between the compressions outside S keep their last
    values (the predictor reads S only). The kept inverse of the whole grid (n x M, 61 MB at
    the footprint) is then never made.

Rigid step
    Primal-dual active set (Hintermueller, Ito & Kunisch 2002,
    doi:10.1137/S1052623401383558): on the closed set C, ``G1_CC F_C = b_C`` by the kept
    ``G1_CC^-1`` (bordered as elements close, downdated as they open) with one step of
    iterative refinement on the exact residual; then ``F > 0`` on C and penetration ``<= 0``
    outside decide the next set, until it repeats.

Predictor: the extrapolation of the last compressions, fixed quadratic or adaptive of order up to
5 (:class:`tyreroad.contact.solver.drivers.Predictor`, the same weights and order choice).

Threads (:class:`Engine` ``threads``, default ``TYREROAD_ENGINE_THREADS``, else 2 when the
load average leaves a core free and 1 when not: :func:`tyreroad.threads.engine_threads`): no
OpenMP. With 2, a Python worker thread
(``concurrent.futures``) gathers the older blocks' delay-line terms (:func:`_history_partial`,
compiled without the GIL, as is the time loop :func:`_run`) while the main thread runs the
block's steps; the loop returns to Python once per block (~30 us), and the flush's chunks
(time FFTs, the finished block's term) are then shared by both threads. The two touch disjoint
memory (finished delay-line slots and the other far buffer against the running block's slot
and far buffer), every point's arithmetic is the same as on one thread, in the same order:
the same bits on 1 and 2 threads (tested in one process; across processes FFTW_MEASURE may
choose other 2-D plans, a difference of ~1e-14 of the forces with any thread count). At the
footprint (150 x 100, P = 30,200, chunks of 2,048 points) the flush is 47 ms per 32 steps on
one thread, 35 ms of it the older terms (DRAM-bound: ~374 MB of A and Q per flush at
~10 GB/s), which two threads did in 27 ms (load 2). Measured in one process, alternated
with one thread (below): on free cores 1.5-1.75x in wall time, but at load >= 2 the runs
are bimodal (the worker waits for a core): two threads 244-710 steps/s wall against 380-410
for one, the CPU time the same; `tyreroad bench` on a quiet machine (load ~1): 594 against
372 steps/s wall. So by default a run takes the second thread only when the 1-minute load
average leaves a core free (``TYREROAD_ENGINE_THREADS`` fixes it either way). At 20 x 20
(one chunk of 840 points, a flush of ~0.7 ms per 32 steps) the gathering would move ~0.5 ms
per block off the main thread, but the
return to Python per block and the hand-over cost more: 6,354 / 6,189 against
6,816 / 6,465 steps/s CPU / wall (medians of 7 alternated runs, load 2.1; partial contact
10,468 / 10,449 against 11,528 / 11,455), so a history of one chunk runs on one thread
whatever the setting. A numba ``prange`` over the chunks was measured before and left out:
OpenMP threads spin while they wait for a core (footprint 40-134 against 111-159 steps/s
wall at load 5-8, CPU time up), and numba's cache of parallel functions is not safe when
several processes compile it at once (segfaults, numba/numba#10128; dask sweeps start such
processes). The direct part (then every lag at every step, ~0.55 ms a footprint step) did
not gain from two threads in isolation (16 lags: 0.51-0.58 ms on two against 0.51-0.77 on
one, 5 rounds at load 2: bandwidth-bound); it now sums the older lags once per sub-block of
4 steps on the main thread (History), which needs no hand-over.

Profile (where a step's time goes now: timers in the compiled loop reading the monotonic
clock, ~20 ns a read, medians of 3 runs of 4,096 steps, load 3-4, so wall ~1.6x CPU time;
the proportions are what count): 20 x 20 all active, 257 us wall (160 CPU): history 97
(w 21, push with the flush amortised 76), the products with G1 (FFT pairs) 53 (the first
residual's 14.5 and 2.71 line-search evaluations), the directions from the float32 kept
inverse 54 (20 a call), the law sweeps 28 (7 a sweep), Anderson 6.4, the predictor's push
5.2, refreshes of the kept inverse 3.9, convergence tests and norms 4.6, copies and set-up
5.5. 20 x 20 partial (working set of 79), 127 us wall (78 CPU): history 76 (60 %), the
exact-Newton directions 27 (8 an iteration, 3.35 iterations), the products 8.6, the law 6,
the predictor 5.4, the rest ~4. Earlier versions (the two-level history, the chord with C,
the whole grid at partial contact) spent 660 / 245 us wall at load ~9; the counts of the
history's parts are in the notes below.

Speed of the Newton side as now (the working set at small grids, the directions from the
kept A^-1, the one-pass Anderson sums and predictor order) against the code before, one
engine run of 4,096 steps (256 at 150 x 100) per fresh process, alternated in one shell,
CPU-time medians of 7 (5), one thread, load 3.3-5.3: all active 6,733 against 5,815 steps/s
(2.68 against 2.72 iterations), partial 14,054 against 9,760 (3.35 both), footprint 385
against 387 (3.00 iterations both: the same); an earlier round at load ~1-3 (before the
Anderson sums): 7,226 against 6,599 and 16,257 against 12,007.

- then (the delay line's older terms gathered into a second far buffer, the outside
  compressions of a working set only when output; CPU time of parts in isolation at the
  footprint state, load ~3): a footprint step ~3.3 ms: history w (direct part of 16 lags and
  the c2r) 0.75 ms, the push (r2c and the copy into the delay line) 0.46, the flush 47 ms per
  32 steps (1.48 ms a step; 35 ms of it the older terms), the full-grid product for the
  compressions outside the working set 0.61 ms (now on recorded steps only), the working-set
  Newton and predictor the rest.

The direct part in sub-blocks of 4 steps (:func:`_presum`): counted at the footprint, the
direct part streamed 11.2 MB a step (every step read the kernel and the block's spectra of all
its lags: 24 bytes a point and lag, 15.5 lags on average) and streams 4.6 MB (a step its own
1.5 lags; the older lags once per sub-block), the history 33.0 -> 26.4 MB a step as counted
(:func:`~tyreroad.contact.solver.history.partitioned_cost`); the same products (sums
reordered oldest first: forces within rounding of the code before, ~1e-16 of the largest).
The pass sums four sources at a time (the running sum in registers, :func:`_lag_sum`) over
tiles of 512 points whose sources stay in L2 for the 4 targets. In isolation (w and push
with the flush, CPU time a step, 3 alternated runs, load 3-5): 150 x 100 w 0.30-0.37 ms
against 0.76-0.93 and the push 0.56-0.70 against 0.26-0.38 (the r2c and the pass), the whole
history 2.29-2.45 against 2.48-2.67 ms; 20 x 20 45-48 against 45-50 us (its arrays stay in
L2: the same flops, no bandwidth to save). The step's r2c and c2r run as row and column
passes with the row passes over the element rows only (:meth:`_Plans.pruned_2d`; half of
the padded rows are zero on input and unused on output): 0.23 against 0.29 ms for the pair
at 150 x 100, 6.4 against 7.6 us at 20 x 20; with both, the history in isolation 2.14-2.25
against 2.33-2.59 ms a footprint step (w 0.25 against 0.71-0.77 ms, the push 0.51-0.55
against 0.25-0.30, the flush 1.37-1.42 against 1.37-1.52). The engine against the code
before, one thread, alternated processes in one shell (CPU-time steps/s, load 3-5): footprint
424 against 395 (medians of 3 runs in each of 3 processes a side) and 399 against 394 (one
run in each of 5); 20 x 20 all active 6,018 against 5,593 and partial 9,325 against 9,112
(5 runs a side: noise, the history there is cache-resident).

Speed of this version against the code before (a copy of it imported in the same process,
runs alternated, medians of 5 (footprint, 256 steps) or 7 (20 x 20, 4,096 steps), load
2.0-2.5): footprint 380 / 373 steps/s CPU / wall against 332 / 329 (3.00 Newton iterations a
step both; the saving is the outside product), with two threads 377 / 380 (wall runs 285,
357, 380, 412, 669: bimodal, a free core or not); 20 x 20 all active 6,816 / 6,465 against
6,905 / 6,887, partial 11,528 / 11,455 against 11,161 / 10,602 (the same work: noise).

Speed (CPU-time steps/s, medians of 7 (20 x 20) or 3 (150 x 100) runs alternated in one
process with the code before, load 8.4-9.0): all active 5,785 against 4,604 (iterations 2.73
against 4.13), partial 10,001 against 9,514, footprint 266 against 266; forces equal to those
of the code before to 4.4e-12 of their largest (identical contact sets).

The direct part's real kernel spectra are stored once per point (8 bytes a point and lag, the
count of :func:`~tyreroad.contact.solver.history.partitioned_cost`; they were duplicated over
the real and imaginary parts, 16): the same products, bit-identical forces. Side by side with
the code before in one process (chunks of 256 steps (20 x 20) or 32 (150 x 100) alternated,
CPU-time medians of 16 (8) chunks, load 4-6, two sessions): all active 3,649 against 3,552 and
3,705 against 3,376 steps/s; partial 7,543 against 7,754 and 5,937 against 5,889 (within the
noise); footprint 237 against 203 and 187 against 170 (wall 113 against 101). The delay line
then computes the mirrored bins n and 2L - n of a Hermitian Q in one pass over the parts
(:func:`_delay_pair`: each ``Q_m[n]`` read once; the same products and sums, bit-identical):
a flush, interleaved with the code of main (both changes), CPU medians at load ~6, 0.81 against
0.99 ms at 20 x 20 and 58.6 against 72.8 ms at 150 x 100; the history's whole step (w and
push, flush amortised) 3.51 against 3.95 ms there (20 x 20: 50 against 49 us, noise); the
footprint engine 189 against 174 steps/s CPU (96 against 86 wall).

What would bring the floor down, counted per spectral point and step for Ng = 256 (flops;
bytes streamed), and what was measured:

- A non-uniform (multi-level) partition does not pay here. A level of block L over the lags
  [S, S + n L) (S >= L: no direct part) costs n + 1 delay-line parts, i.e. 2 (n + 1) complex
  multiply-adds (16 (n + 1) flops, 48 (n + 1) bytes with the Hermitian Q) plus its two time
  FFTs of 2L points per L steps (20 log2(2L) flops, ~128 bytes of in-place passes); the direct
  part of this scheme already covers only the running block's own lags ((L - 1) / 2 on
  average, 4 flops and 24 bytes each), not a fixed P1. Uniform L = 32: 310 flops, ~880 bytes;
  16 | 64 (direct 7.5 lags, [0, 64) in blocks of 16, [64, 256) in blocks of 64): 398 flops,
  ~820 bytes; 8 | 32: 406, ~920; 4 | 16 | 64: 498, ~1,190. Emulated with two engine
  histories (the level of the short lags in full, the flush of the long one), interleaved,
  medians of 7 (5 at 150 x 100), load 5.8-6.8: 20 x 20, 16 | 64 96 against 110 us per step,
  8 | 32 101 against 99; 150 x 100, 16 | 64 3.35 against 3.53 ms. At most ~12 % of the
  history (~5 % of a step) at 20 x 20 and ~5 % at the footprint, for a second delay line,
  its plans and its tests: not built.
- The kernels' mirror symmetry: the element kernels of a square element on an isotropic
  layer are even in x and in y (to rounding: ``g`` is not bit-symmetric), and their spectra
  even in the row frequency to 1e-12 (checked at 20 x 20 and 150 x 100). Built and measured
  (the mirrored force rows r and R - r side by side in the delay line's layout, one kernel row
  of ``near_real`` and of Q for both, detected with a fallback; the history agreed with the
  dense sum to 2e-15): Q and the direct part's kernel halve (counted -2 MB and -0.3 MB a
  footprint step), but the row-by-row loops (151 points at 150 x 100, 21 at 20 x 20) cost
  what they save: 150 x 100 2.35-2.46 against 2.29-2.44 ms of history a step, 20 x 20 83-110
  against 45-48 us. Not taken.
- A longer partition with the sub-blocked direct part: L = 64 (sub-blocks of 8 or 16) counts
  6 % less (the delay line's A halves) but measured the same at 150 x 100 and 10 % slower at
  20 x 20 (:func:`~tyreroad.contact.solver.history.default_partition` keeps L = 32).
- The Newton's iterations (2.67 per step all active) are set by the force criterion
  ``|k r|_inf <= tol |F|_inf``: after the second iteration ``|r|_inf`` is already 0.05-0.15 of
  its bound at most steps. Measured and rejected: a linear-response start (the predicted
  compressions corrected by the kept inverse times the extrapolation error of b: 2.75
  iterations against 2.72; the predictor's error is not the extrapolation of b's), a
  least-squares extrapolation over 8-12 past steps (3.5-4.3 iterations), Anderson depths 2, 4,
  6, 8 (2.83, 2.67, 2.85, 3.02 iterations; 4 is within the noise of 3 in time). An exact Newton
  at 400 loaded elements (a Cholesky per iteration, 21 Mflop) costs ~5 steps' budget.
- So the targets (10,000 / 15,000 / 500) are not all reached on one core. All active
  (~140 us a step, load ~4): the history ~40 % of a step, the Newton's first residual and
  2.67 iterations (an FFT pair, a law sweep and a float32 direction each, ~9 + 4.5 + 12 us
  CPU-equivalent) the rest: 10,000 needs ~100 us, i.e. ~1 iteration fewer or a history of
  ~15 us. Partial (~65-70 us, 14,000-16,000 steps/s measured, load 3-5) is at its target
  when the history (60 % of it) gets no slower; its Newton is ~25 us. The footprint's
  history (~2.2 ms of ~2.4) streams ~25 MB per step as counted (the delay line's A and Q
  ~11.6 MB and the time FFTs' passes ~6 MB, the direct part 4.6 MB, the 2-D FFTs ~2 MB, at
  ~10 GB/s on one core). Two threads take the
  delay line's older terms (~1.1 ms a step) off the main thread: measured 465 against 315
  steps/s wall (medians of 5, load 1.8-2.0, before the outside-product change), single runs
  of 505, 669 and 710 when a core was free, and no gain or a loss when none was: the
  target is reached only with a core to spare. What else would reach them: an
  exact recursive history per spatial frequency (a kernel that is a sum
  of a few exponentials in time), or a direction that makes one iteration suffice at 400
  loaded elements.

Module layout: public API (:class:`Engine`, :func:`engine_supports`), then FFTW bindings, then
the Python-side builders of the kernels' argument tuples (:func:`build_history`,
:func:`fill_history`, :func:`partition_spectra`; other compiled loops, e.g. rolling, build their
history with them), then the compiled kernels (section ``compiled kernels``), each the compiled
twin of a readable function of the reference path named in its docstring.
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import ctypes.util
import glob
import math
import os
import weakref

import numba
import numpy as np
import pyfftw
import scipy.fft

from tyreroad.contact.interface.laws import SpringLaws, evaluate_all
from tyreroad.contact.solver._kernels import _converged
from tyreroad.contact.solver.history import SUB_BLOCK, check_kernel, default_partition
from tyreroad.threads import engine_threads

_EPS = float(np.finfo(float).eps)
# fastmath without reassociation: vectorised, contracted, but every sum in its written order
_NO_REASSOC = {"nnan", "ninf", "nsz", "arcp", "contract", "afn"}
STATUS_CONVERGED, STATUS_FAILED = 0, 1


# --- public API ---------------------------------------------------------------------------------
def engine_supports(law, formulation: str) -> bool:
    """Whether the compiled engine runs this case: the rigid formulation, or springs with a
    :class:`~tyreroad.contact.interface.laws.SpringLaws` (table or polynomial; an analytic test
    law must be sampled first by :meth:`SpringLaws.from_law`).

    Parameters
    ----------
    law : SpringLaw or None
        The interfacial laws.
    formulation : str
        'springs' or 'rigid'.
    """
    return formulation == "rigid" or isinstance(law, SpringLaws)


class Engine:
    """Compiled time stepping of one contact problem (see the module docstring).

    Parameters
    ----------
    g : ndarray (Ng, 2 ny - 1, 2 nx - 1)
        Discrete Green's functions [m N-1 s-1], 0-based (``g[0]`` is the paper's g(1)).
    dt : float
        Time step [s].
    z1 : ndarray (M,)
        Road heights at the matching points [m].
    shape : (ny, nx)
        Element grid.
    law : SpringLaws or None
        Interfacial laws (None for the rigid formulation).
    formulation : {'springs', 'rigid'}
    tolerance : float
        Relative Newton tolerance [1].
    max_iterations : int
        Newton iterations (springs) or active-set passes (rigid) per step.
    predictor : {'quadratic', 'adaptive'}
    initial : (force, compression) or None
        The solved rest state before step 0 (forces [N], compressions [m] (M,)): taken as
        having acted at every earlier step.
    block : int or None
        Block length of the partitioned history convolution (default
        :func:`~tyreroad.contact.solver.history.default_partition`).
    dense_limit : int
        Largest contact set kept as a dense inverse [elements]; larger sets are refused
        (:meth:`run` reports them as failed steps, which the reference then solves).
    working_set : bool or None
        Solve the springs step on a working set of candidate elements (default: yes, except
        on a grid of at most 4096 elements whose first working set would hold more than a
        third of it): see the module docstring.
    history_chunk : int or None
        Spectral points per chunk of the history (default :func:`history_chunk`; the chunks
        are independent, see the module docstring's Threads).
    threads : int or None
        Threads of a run (default :func:`tyreroad.threads.engine_threads`): with 2 or more
        and a history in several chunks (large grids), the older blocks' part of each
        block's far history (:func:`_history_partial`) is gathered on a second thread during
        the block's steps. The results do not depend on it (the same operations in the same
        order).
    correction : bool
        Keep the correction matrix ``C = G1[:, kept] A^-1`` (n x M) with the kept inverse, and
        its float32 copy for the chord directions (the rolling loops shift it with their
        window); without it (the engine's own steps) the directions come from a float32 copy
        of ``A^-1`` (:func:`_kept_direction`) and no O(M n) updates are made.
    """

    def __init__(
        self,
        g: np.ndarray,
        dt: float,
        z1: np.ndarray,
        shape: tuple[int, int],
        law: SpringLaws | None,
        formulation: str = "springs",
        tolerance: float = 1e-10,
        max_iterations: int = 50,
        predictor: str = "quadratic",
        initial: tuple[np.ndarray, np.ndarray] | None = None,
        block: int | None = None,
        dense_limit: int = 4096,
        working_set: bool | None = None,
        history_chunk: int | None = None,
        threads: int | None = None,
        correction: bool = False,
    ):
        g = np.asarray(g, dtype=float)
        ng, ny, nx = check_kernel(g, shape)
        if formulation not in ("springs", "rigid"):
            raise ValueError(f"formulation {formulation!r}: use 'springs' or 'rigid'")
        if formulation == "springs" and not isinstance(law, SpringLaws):
            raise TypeError("the compiled engine takes SpringLaws (use SpringLaws.from_law)")
        if predictor not in ("adaptive", "quadratic"):
            raise ValueError(f"predictor {predictor!r}: use 'adaptive' or 'quadratic'")
        m = ny * nx
        self.shape, self.size, self.ng, self.dt = (ny, nx), m, ng, float(dt)
        self.formulation = formulation
        self.law = law
        self.z1 = np.ascontiguousarray(z1, dtype=float).ravel()
        self.top = float(np.max(self.z1))
        self.tolerance, self.max_iterations = float(tolerance), int(max_iterations)
        iy, ix = np.divmod(np.arange(m), nx)
        self.iy, self.ix = iy.astype(np.int64), ix.astype(np.int64)

        # instantaneous compliance G1 = dt g[0]: its columns (dense, when small) for products
        # with few loaded elements, else by an FFT pair
        self.g1_kernel = np.ascontiguousarray(dt * g[0])
        flipped = self.g1_kernel[::-1, ::-1]
        asym = np.max(np.abs(self.g1_kernel - flipped))
        self.symmetric = bool(asym <= 1e-13 * np.max(np.abs(self.g1_kernel)))
        # no element outside a working set can touch (its compressions are then output only)
        self.g1_nonnegative = bool(np.min(self.g1_kernel) >= 0.0)
        if m <= 1024:
            dy = self.iy[None, :] - self.iy[:, None] + ny - 1
            dx = self.ix[None, :] - self.ix[:, None] + nx - 1
            self.g1 = np.ascontiguousarray(self.g1_kernel[dy, dx])  # row j: G1[:, j]
        else:
            self.g1 = np.zeros((0, 0))

        # the spectral grid and its FFTW plans (made once; FFTW_MEASURE for the 2-D transforms)
        py = scipy.fft.next_fast_len(2 * ny - 1, real=True)
        px = scipy.fft.next_fast_len(2 * nx - 1, real=True)
        pxr = px // 2 + 1
        self.pad = (py, px)
        self._real = pyfftw.empty_aligned((py, px), dtype="float64")
        self._spec = pyfftw.empty_aligned((py, pxr), dtype="complex128")
        self._plans = _Plans()
        r2c = self._plans.r2c_2d(self._real, self._spec)
        c2r = self._plans.c2r_2d(self._spec, self._real)
        scale = 1.0 / (py * px)  # FFTW's backward transform is unnormalised
        oy = np.arange(-(ny - 1), ny) % py
        ox = np.arange(-(nx - 1), nx) % px

        def spectrum(kernel2d: np.ndarray) -> np.ndarray:
            grid = np.zeros((py, px))
            grid[oy[:, None], ox[None, :]] = kernel2d
            return scipy.fft.rfft2(grid)

        self.g1_hat = np.ascontiguousarray(spectrum(self.g1_kernel) * scale)
        # loaded elements below which summing columns beats an FFT pair (2 real FFTs of
        # 2.5 n log2 n flops against 2 M per column; measured here at 20 x 20: the pair 8 us,
        # a dense column 0.1 us, a column from the kernel 0.25 us)
        pair = 5.0 * py * px * math.log2(py * px)
        if m <= 1024:
            self.column_limit = int(0.75 * pair / (2.0 * m))
        else:
            self.column_limit = int(0.8 * pair / (m + 5000.0))

        # history: kernel spectra per lag (lag 0 unused), then the partitioned convolution
        self.block = int(block or default_partition(ng))
        if not 1 <= self.block <= max(1, ng):
            raise ValueError(f"block = {self.block} must lie in 1..Ng = {ng}")
        kernel_hat = np.empty((ng, py, pxr), dtype=complex)
        for j in range(ng):
            kernel_hat[j] = spectrum(g[j]) * (dt * scale)
        self._hist, self._hist_keep = build_history(
            kernel_hat, self._real, self._spec, self._plans, r2c, c2r, ny, nx, self.block,
            history_chunk,
        )  # fmt: skip
        del kernel_hat
        self.plans = self._hist[7]
        self.counters = self._hist[9]  # steps, forces in the running block, block index, ...
        self.threads = engine_threads() if threads is None else max(1, int(threads))

        # kept inverse on the contact set (of the working set's problem when there is one)
        self.dense_limit = int(dense_limit)
        self.correction = bool(correction)
        # default: a working set, left for the whole grid at its first build on a grid of at
        # most 4096 elements if it would hold more than a third of them (there the dense
        # products over it cost more than the whole grid's FFT pairs)
        self._ws_auto = working_set is None and m <= 4096
        if working_set is None:
            working_set = True
        self.working_set = bool(working_set) and formulation == "springs"
        # kept_n, refresh due (0 no, 1 partial, 2 full), float32 copy stale, rebuilds made,
        # capacity exceeded
        self.kstate = np.zeros(5, dtype=np.int64)
        self.ws_state = np.zeros(2, dtype=np.int64)  # rebuild due, rebuilds made
        self.ws_index = np.zeros(0, dtype=np.int64)
        self.ws_member = np.zeros(m, dtype=np.bool_)
        # the whole grid's until a working set is built (and kept if it may be left at once)
        self.ws_size = m if not self.working_set or self._ws_auto else 0
        self._allocate_kept(min(m, self.dense_limit, 512) if self.ws_size else 1)
        self.accel = new_accel(m)  # Anderson mixing of the chord (of the working set's problem)

        # the state of the last step
        self.force = np.zeros(m)
        self.compression = np.zeros(m)
        self.stiffness = np.zeros(m)
        self.closed = np.zeros(m, dtype=np.bool_)
        self.interval = np.zeros(m, dtype=np.int64)
        self.b = np.zeros(m)
        self.adaptive = predictor == "adaptive"
        order = 5 if self.adaptive else 2
        self.recent = np.zeros((order + 1, m))
        self.weights = np.zeros((order + 1, order + 1))
        n = order + 1
        for p in range(n):
            for i in range(1, p + 2):
                self.weights[p, n - i] = (-1) ** (i + 1) * math.comb(p + 1, i)
        self.pstate = np.array([0, min(2, order)], dtype=np.int64)  # pushed, order
        self._law = law.arrays() if law is not None else _RIGID_LAW
        if initial is not None:
            self.fill(*initial)

    def _allocate_kept(self, cap: int) -> None:
        """An empty kept inverse of capacity ``cap`` on the (working set's) elements."""
        size = self.ws_size
        self.capacity = cap
        self.kept = np.zeros(cap, dtype=np.int64)
        self.position = np.full(max(size, 1), -1, dtype=np.int64)
        self.diag = np.zeros(cap)  # 1/k at the last refresh (springs), 0 (rigid)
        self.ainv = np.zeros((cap, cap))
        # the correction matrix C^T (rows: kept), C = G1[:, kept] A^-1, and its float32 copy;
        # without it 0 rows (the kernels skip its updates) and a float32 copy of A^-1
        rows, width = (cap, max(size, 1)) if self.correction else (0, cap)
        self.corr = np.zeros((rows, max(size, 1)))
        self.corr32 = np.zeros((cap, width), dtype=np.float32)
        self.kstate[0] = 0
        self.kstate[1] = 2  # rebuild at the next iteration
        self.kstate[2] = 1

    def _build_working_set(self) -> None:
        """The working set after a step found a candidate outside it (its free compression
        :attr:`b`): the elements with ``b > -b_max / 2`` (b_max the largest free
        compression), those in contact, and any flagged; then its dense G1 block, its laws
        and an empty kept inverse."""
        b = self.b
        margin = 0.5 * max(float(np.max(b)), 0.0)
        member = (b > -margin) | (self.compression > 0) | self.ws_member
        member |= b > 0
        index = np.flatnonzero(member).astype(np.int64)
        if self._ws_auto and 3 * index.size > self.size:
            self._leave_working_set()
            return
        self._ws_auto = False  # once on, a working set stays (rebuilt as it must)
        self.ws_member[:] = member
        self.ws_index = index
        self.ws_size = index.size
        ny, nx = self.shape
        iy, ix = self.iy[index], self.ix[index]
        dy = iy[None, :] - iy[:, None] + ny - 1
        dx = ix[None, :] - ix[:, None] + nx - 1
        g1t = np.ascontiguousarray(self.g1_kernel[dy, dx])  # row j: G1[S, j]
        kind, *per_element = self.law.arrays()
        self._ws_law = (kind, *(np.ascontiguousarray(a[index]) for a in per_element))
        self._ws_op = (g1t, self.symmetric, self.g1_kernel, self.g1_hat, iy, ix, ny, nx,
                       index.size + 1, self._real, self._spec, self.plans, _EXECUTE)  # fmt: skip
        size = index.size
        self._ws_state = (np.zeros(size), np.zeros(size), np.zeros(size),
                          np.zeros(size, dtype=np.bool_), np.zeros(size, dtype=np.int64),
                          np.zeros(size))  # fmt: skip
        self._allocate_kept(min(size, self.dense_limit, max(64, self.capacity)))
        self.accel = new_accel(size)
        self.ws_state[0] = 0
        self.ws_state[1] += 1

    def _leave_working_set(self) -> None:
        """Solve on the whole grid from now on (the candidates are too many for a working set
        to pay): an empty kept inverse and Anderson state of the whole grid."""
        self.working_set = False
        self._ws_auto = False
        self.ws_size = self.size
        self.ws_member[:] = False
        self.ws_index = np.zeros(0, dtype=np.int64)
        self._allocate_kept(min(self.size, self.dense_limit, 512))
        self.accel = new_accel(self.size)
        self.ws_state[0] = 0

    def fill(self, force: np.ndarray, compression: np.ndarray) -> None:
        """Take the rest state ``force`` [N], ``compression`` [m] (M,) as having acted at every
        earlier step (the far history of the next Ng steps) and as the predictor's past.

        Parameters
        ----------
        force : ndarray (M,)
            Rest forces [N].
        compression : ndarray (M,)
            Rest compressions [m].
        """
        fill_history(self._hist, np.asarray(force, dtype=float).ravel())
        self.force[:] = force
        self.compression[:] = compression
        self.closed[:] = np.asarray(force) > 0
        _predictor_push(self.recent, self.weights, self.pstate, self.adaptive, self.compression)

    @property
    def steps(self) -> int:
        """Time steps advanced so far."""
        return int(self.counters[0])

    @property
    def refreshes(self) -> int:
        """Full rebuilds of the kept inverse so far (for the bench's operation count)."""
        return int(self.kstate[3])

    def run(
        self,
        approach: np.ndarray,
        record: np.ndarray,
        force_out: np.ndarray,
        compression_out: np.ndarray,
        stiffness_out: np.ndarray,
        summary: np.ndarray,
        start: int = 0,
        stop: int | None = None,
    ) -> int:
        """Advance through steps ``start`` to ``stop`` of ``approach`` [m] in compiled code.

        Per step the total force [N], active elements, iterations and final residual [m] go to
        ``summary`` (n, 4); the element fields (forces [N], compressions [m], stiffnesses
        [N m-1]) of steps with ``record`` true to the rows of the ``*_out`` arrays (one row per
        recorded step of ``approach``, in order). Returns the next step: ``< stop`` is the step
        that failed (its free compression is :attr:`b`): :meth:`grow` and run it again, or solve
        it elsewhere and :meth:`accept` it.

        Parameters
        ----------
        approach : ndarray (n,)
            Approach of every step of the run [m].
        record : ndarray (n,) of bool
            Steps whose element fields are kept.
        force_out, compression_out, stiffness_out : ndarray (n_record, M)
            Output rows of the recorded steps (0 rows: none kept).
        summary : ndarray (n, 4)
            Output per step: total force [N], active elements, iterations, residual [m].
        start, stop : int
            Steps to run.
        """
        stop = approach.size if stop is None else int(stop)
        approach = np.ascontiguousarray(approach, float)
        record = np.ascontiguousarray(record, np.bool_)
        start = int(start)
        if self.working_set and (self.ws_size == 0 or self._ws_auto):
            self.ws_state[0] = 1
        while True:
            if self.ws_state[0]:
                if start >= stop:
                    return start
                self.b[:] = _free_compression(self, float(approach[start]), start)
                self._build_working_set()
            done = self._run_chunk(approach, record, force_out, compression_out,
                                   stiffness_out, summary, start, stop)  # fmt: skip
            if done < stop and self.ws_state[0]:
                start = done  # a candidate outside the working set: rebuild it, go on
                continue
            if done < stop and self.working_set and self.grow():
                start = done
                continue
            return done

    def _run_chunk(self, approach, record, force_out, compression_out, stiffness_out, summary,
                   start, stop) -> int:  # fmt: skip
        self.kstate[4] = 0
        if self.working_set:
            ws = (True, self.ws_index, self.ws_member, self.ws_state, self._ws_law,
                  self._ws_op, self._ws_state)  # fmt: skip
        else:
            ws = (False, self.ws_index, self.ws_member, self.ws_state, self._law,
                  self._operator(), self._state())  # fmt: skip
        approach = np.ascontiguousarray(approach, float)
        record = np.ascontiguousarray(record, np.bool_)

        def run(begin: int, threaded: bool) -> int:
            rec_row = int(np.count_nonzero(record[:begin]))
            return int(
                _run(begin, stop, approach, record, rec_row, summary, force_out,
                     compression_out, stiffness_out, self.formulation == "rigid", self._law,
                     self.z1, self.top, self.tolerance, self.max_iterations, self._history(),
                     self._operator(), self._kept(), self._state(), self._predictor(), ws,
                     self.accel, threaded, self.working_set and self.g1_nonnegative)
            )  # fmt: skip

        if self.threads < 2 or self._hist[12].size < 3:
            # one chunk (grids below 16,384 spectral points): the return to Python per block
            # and the hand-over cost more than the gathering saves (20 x 20: 6,354 against
            # 6,816 steps/s CPU time, medians of 7 alternated runs, load 2.1)
            return run(start, False)
        # the compiled loop returns at every full block: the older blocks' part of the next
        # far history was gathered meanwhile on the worker thread; then the flush adds the
        # block's own term (the same operations as one thread, in the same order)
        hist, counters = self._hist, self.counters
        length = hist[3].shape[1] // 2
        gathering = None
        try:
            while True:
                if gathering is None and counters[4] == 0:
                    gathering = _worker().submit(_history_partial, hist)
                done = run(start, True)
                if counters[1] != length:
                    return done  # the run's end, or a failed step
                if gathering is not None:
                    gathering.result()
                    gathering = None
                # the flush's chunks (FFTs and the block's own term) shared by the threads
                half = (hist[12].size - 1) // 2
                if half and _SPLIT_FLUSH:
                    other = _worker().submit(_flush_chunks, hist, half, hist[12].size - 1)
                    _flush_chunks(hist, 0, half)
                    other.result()
                else:
                    _flush_chunks(hist, 0, hist[12].size - 1)
                _flush_done(hist)
                if done >= stop:
                    return done
                start = done
        finally:
            if gathering is not None:  # its part stays valid (the flag is set) for later
                gathering.result()

    def grow(self) -> bool:
        """Double the kept inverse's capacity (up to ``dense_limit``) if the last failed step
        outgrew it; False if it did not, or cannot grow."""
        size = self.ws_size
        if not self.kstate[4] or self.capacity >= min(size, self.dense_limit):
            return False
        cap = min(size, self.dense_limit, 2 * self.capacity)
        n = int(self.kstate[0])
        kept = np.zeros(cap, dtype=np.int64)
        kept[:n] = self.kept[:n]
        diag = np.zeros(cap)
        diag[:n] = self.diag[:n]
        ainv = np.zeros((cap, cap))
        ainv[:n, :n] = self.ainv[:n, :n]
        if self.correction:
            corr = np.zeros((cap, size))
            corr[:n] = self.corr[:n]
            self.corr = corr
        self.kept, self.diag, self.ainv = kept, diag, ainv
        self.corr32 = np.zeros((cap, size if self.correction else cap), dtype=np.float32)
        self.kstate[2] = 1
        self.capacity = cap
        return True

    def accept(self, force: np.ndarray, compression: np.ndarray, stiffness: np.ndarray) -> None:
        """Finish a step solved elsewhere (the reference, after a failed step): push its forces
        into the history and its compressions into the predictor.

        Parameters
        ----------
        force : ndarray (M,)
            Forces [N] of the step.
        compression : ndarray (M,)
            Compressions [m].
        stiffness : ndarray (M,)
            Spring stiffnesses [N m-1].
        """
        self.force[:] = force
        self.compression[:] = compression
        self.stiffness[:] = stiffness
        self.closed[:] = np.asarray(force) > 0
        _history_push(self._history(), self.force)
        _predictor_push(self.recent, self.weights, self.pstate, self.adaptive, self.compression)

    # the argument tuples of the compiled kernels
    def _history(self):
        return self._hist

    def _operator(self):
        return (
            self.g1,
            self.symmetric,
            self.g1_kernel,
            self.g1_hat,
            self.iy,
            self.ix,
            self.shape[0],
            self.shape[1],
            self.column_limit,
            self._real,
            self._spec,
            self.plans,
            _EXECUTE,
        )

    def _kept(self):
        return (self.kept, self.position, self.diag, self.ainv, self.corr, self.corr32, self.kstate)

    def _state(self):
        return (
            self.force,
            self.compression,
            self.stiffness,
            self.closed,
            self.interval,
            self.b,
        )

    def _predictor(self):
        return (self.recent, self.weights, self.pstate, self.adaptive)


def _free_compression(engine: Engine, approach: float, step: int) -> np.ndarray:
    """b of the coming step (approach [m]) without advancing: the history term of the
    engine's state, ``z1 - (top - approach) - w_old`` [m]."""
    w_old = np.empty(engine.size)
    _history_w(engine._history(), w_old)
    return engine.z1 - (engine.top - approach) - w_old


# a placeholder law tuple for the rigid formulation (never evaluated)
_RIGID_LAW = (
    0,
    np.zeros((1, 2)),
    np.zeros((1, 2)),
    np.zeros((1, 2)),
    np.zeros((1, 1)),
    np.zeros(1),
    np.zeros(1),
    np.zeros(1),
)


# --- FFTW through ctypes ------------------------------------------------------------------------
def _fftw_library() -> ctypes.CDLL:
    """The double-precision FFTW that pyfftw loaded (its wheel bundles it), else the system's."""
    here = os.path.dirname(pyfftw.__file__)
    candidates = sorted(glob.glob(os.path.join(here, "..", "pyfftw.libs", "libfftw3-*.so*")))
    name = candidates[0] if candidates else ctypes.util.find_library("fftw3")
    if not name:
        raise ImportError("FFTW (libfftw3) not found: install pyfftw from its wheel")
    lib = ctypes.CDLL(name)
    vp, ci, cu = ctypes.c_void_p, ctypes.c_int, ctypes.c_uint
    lib.fftw_plan_dft_r2c_2d.argtypes = [ci, ci, vp, vp, cu]
    lib.fftw_plan_dft_r2c_2d.restype = vp
    lib.fftw_plan_dft_c2r_2d.argtypes = [ci, ci, vp, vp, cu]
    lib.fftw_plan_dft_c2r_2d.restype = vp
    lib.fftw_plan_many_dft.argtypes = [ci, vp, ci, vp, vp, ci, ci, vp, vp, ci, ci, ci, cu]
    lib.fftw_plan_many_dft.restype = vp
    for name in ("fftw_plan_many_dft_r2c", "fftw_plan_many_dft_c2r"):
        getattr(lib, name).argtypes = [ci, vp, ci, vp, vp, ci, ci, vp, vp, ci, ci, cu]
        getattr(lib, name).restype = vp
    lib.fftw_destroy_plan.argtypes = [vp]
    lib.fftw_destroy_plan.restype = None
    return lib


_FFTW = _fftw_library()
# fftw_execute(plan) for the compiled kernels, passed to them as an argument (a first-class
# function pointer keeps them cacheable); the plan as an integer of pointer size
_EXECUTE = ctypes.CFUNCTYPE(None, ctypes.c_size_t)(
    ctypes.cast(_FFTW.fftw_execute, ctypes.c_void_p).value
)
_MEASURE, _ESTIMATE = 0, 1 << 6


class _Plans:
    """FFTW plans on fixed arrays, destroyed with their owner. The arrays must outlive the
    plans (the :class:`Engine` holds both)."""

    def __init__(self):
        self.plans: list[int] = []
        weakref.finalize(self, _destroy, self.plans)

    def _keep(self, plan) -> int:
        if not plan:
            raise RuntimeError("FFTW could not make a plan")
        self.plans.append(plan)
        return plan

    def r2c_2d(self, real: np.ndarray, spec: np.ndarray) -> int:
        keep = real.copy()  # planning with FFTW_MEASURE overwrites the arrays
        plan = _FFTW.fftw_plan_dft_r2c_2d(*real.shape, real.ctypes.data, spec.ctypes.data, _MEASURE)
        real[:] = keep
        return self._keep(plan)

    def c2r_2d(self, spec: np.ndarray, real: np.ndarray) -> int:
        plan = _FFTW.fftw_plan_dft_c2r_2d(*real.shape, spec.ctypes.data, real.ctypes.data, _MEASURE)
        return self._keep(plan)

    def pruned_2d(self, real: np.ndarray, spec: np.ndarray, rows: int) -> list[int]:
        """The 2-D r2c / c2r pair of :meth:`r2c_2d` / :meth:`c2r_2d` as row and column
        passes, the row passes over the first ``rows`` rows only (the rest of the real grid
        is zero on input and unused on output): r2c rows, forward columns (in place on
        ``spec``, its other rows zeroed first), backward columns, c2r rows (FFTW_MEASURE)."""
        py, px = real.shape
        pxr = spec.shape[1]
        n_row, n_col = ctypes.c_int(px), ctypes.c_int(py)
        keep = real.copy()
        rows_r2c = _FFTW.fftw_plan_many_dft_r2c(1, ctypes.addressof(n_row), rows,
                                                real.ctypes.data, None, 1, px, spec.ctypes.data,
                                                None, 1, pxr, _MEASURE)  # fmt: skip
        columns = [
            _FFTW.fftw_plan_many_dft(1, ctypes.addressof(n_col), pxr, spec.ctypes.data, None,
                                     pxr, 1, spec.ctypes.data, None, pxr, 1, sign, _MEASURE)
            for sign in (-1, +1)
        ]  # fmt: skip
        rows_c2r = _FFTW.fftw_plan_many_dft_c2r(1, ctypes.addressof(n_row), rows,
                                                spec.ctypes.data, None, 1, pxr, real.ctypes.data,
                                                None, 1, px, _MEASURE)  # fmt: skip
        real[:] = keep
        return [self._keep(plan) for plan in (rows_r2c, *columns, rows_c2r)]

    def many_1d(self, work: np.ndarray, sign: int, lo: int = 0, hi: int | None = None) -> int:
        """In-place transforms along axis 0 of a C-order (n, P) complex array, columns
        ``lo .. hi - 1`` (default all)."""
        points = int(np.prod(work.shape[1:]))
        hi = points if hi is None else int(hi)
        n = ctypes.c_int(work.shape[0])
        data = work.ctypes.data + 16 * int(lo)
        plan = _FFTW.fftw_plan_many_dft(
            1,
            ctypes.addressof(n),
            hi - int(lo),
            data,
            None,
            points,
            1,
            data,
            None,
            points,
            1,
            sign,
            _ESTIMATE,  # MEASURE takes seconds for these batched transforms, for ~no gain
        )
        return self._keep(plan)


_WORKER: list = []
_SPLIT_FLUSH = True


def _worker() -> concurrent.futures.ThreadPoolExecutor:
    """The process's worker thread of the engines' runs with threads (made at first use, and
    again in a forked child, which inherits the pool but not its thread)."""
    if not _WORKER or _WORKER[0][0] != os.getpid():
        _WORKER[:] = [(os.getpid(), concurrent.futures.ThreadPoolExecutor(1, "tyreroad-engine"))]
    return _WORKER[0][1]


def _destroy(plans: list[int]) -> None:
    for plan in plans:
        _FFTW.fftw_destroy_plan(plan)
    plans.clear()


# --- Python-side builders of the compiled kernels' argument tuples ------------------------------
def partition_spectra(kernel_hat: np.ndarray, block: int) -> tuple:
    """The kernel arrays of the partitioned history from the per-lag kernel spectra.

    Parameters
    ----------
    kernel_hat : ndarray (Ng, R, C) complex
        Spatial spectra of the lags ``dt g[j]``, scaled for the unnormalised FFTW c2r (lag 0,
        the instantaneous part, is not used).
    block : int
        Partition length L [steps].

    Returns
    -------
    near_real : ndarray (L, P) float, or (0, P)
        Lags 0..L-1 (lag 0 zero) when the spectra are real (a kernel symmetric under
        g(o) = g(-o)), else empty. Each value serves the real and the imaginary part of the
        force spectrum (8 bytes a point and lag instead of 16 for a duplicated copy: the
        direct part streams the kernel and the running block's spectra, 24 bytes a point and
        lag, 23 % faster than 32 at the footprint scale, where the direct part is memory-bound).
    near : ndarray (L, P) complex, or (0, P)
        The same lags when the spectra are complex, else empty.
    q : ndarray (K, 2 L, P) or (K, L + 1, P) complex
        ``Q_m = H_{m-1} + (-1)^n H_m`` (m = 1..K, ``H_K = 0``), ``H_i`` the length-2L time FFT
        of lags ``i L .. i L + L - 1`` zero-padded, divided by 2L (the normalisation of the
        inverse time transform): the frequency-domain delay line then needs one forward FFT of
        each finished block (see :func:`build_history`). With real spectra each lag sequence
        is real, so ``Q_m[2L - n] = conj(Q_m[n])``: only bins 0..L are kept (a quarter less
        memory traffic in the delay line).
    """
    ng, rows, cols = kernel_hat.shape
    points = rows * cols
    length = int(block)
    parts = -(-ng // length)
    flat = kernel_hat.reshape(ng, points)
    real = np.max(np.abs(flat.imag)) <= 1e-12 * np.max(np.abs(flat.real))
    near_lags = np.zeros((length, points), dtype=complex)
    near_lags[1 : min(length, ng)] = flat[1 : min(length, ng)]
    near_real = np.ascontiguousarray(near_lags.real) if real else np.zeros((0, points))
    near = np.zeros((0, points), dtype=complex) if real else near_lags
    sign = (-1.0) ** np.arange(2 * length)
    bins = length + 1 if real else 2 * length  # Hermitian: bins 0..L suffice
    q = np.empty((parts, bins, points), dtype=complex)
    chunk = max(1, (32 * 2**20) // (16 * 2 * length * (parts + 1)))  # bounded temporaries
    for p0 in range(0, points, chunk):
        cut = slice(p0, min(p0 + chunk, points))
        lags = np.zeros((parts * length, cut.stop - cut.start), dtype=complex)
        lags[1:ng] = flat[1:ng, cut]
        padded = np.zeros((parts + 1, 2 * length, cut.stop - cut.start), dtype=complex)
        padded[:parts, :length] = lags.reshape(parts, length, -1)
        h = np.fft.fft(padded, axis=1) / (2 * length)
        q[:, :, cut] = (h[:-1] + sign[None, :, None] * h[1:])[:, :bins]
    return near_real, near, q


def build_history(
    kernel_hat: np.ndarray,
    real: np.ndarray,
    spec: np.ndarray,
    plans: _Plans,
    r2c: int,
    c2r: int,
    ny: int,
    nx: int,
    block: int,
    chunk: int | None = None,
) -> tuple[tuple, list]:
    """The argument tuple of :func:`_history_w` / :func:`_history_push` / :func:`_history_fill`.

    The history ``w_old[N] = sum_{l>=1} h[l] * F[N - l]`` (per spatial frequency) as a uniformly
    partitioned convolution of partition length L with a direct part: the lags inside the
    running block (at most L - 1) are summed directly; every finished block b is transformed
    once along time (FFT of length 2L, zero-padded: ``A_b``) into a frequency-domain delay line
    of the last K = ceil(Ng / L) blocks, and the whole contribution of all finished blocks to
    the next block is ``IFFT(sum_{m=1..K} A_{b+1-m} Q_m)``, its last L outputs (overlap-save;
    :func:`partition_spectra`). Cost per step and point: ``2 log2(2L) 10 / 1 + 16 K`` flops for
    the transforms and the delay line, ``2 (L - 1)`` for the direct part (real spectra); it does
    not grow with Ng beyond the ``16 Ng / L`` of the delay line
    (:func:`~tyreroad.contact.solver.history.partitioned_cost`).

    Parameters
    ----------
    kernel_hat : ndarray (Ng, R, C) complex
        Kernel spectra per lag (see :func:`partition_spectra`) on the spectral grid of ``spec``.
    real, spec : ndarray (R, X) float, (R, C) complex
        The FFTW-aligned grids of the ``r2c`` / ``c2r`` plans (``C = X // 2 + 1``).
    plans : _Plans
        Owner of the plans made here (the time transforms).
    r2c, c2r : int
        The spatial FFTW plans (grid to spectrum, spectrum to grid, unnormalised).
    ny, nx : int
        The element block of the real grid: element ``iy * nx + ix`` sits at ``real[iy, ix]``.
    block : int
        Partition length L [steps].
    chunk : int or None
        Spectral points per chunk (default :func:`history_chunk`). The points are independent
        along time: the direct part and the whole flush (time FFT, delay line, inverse time
        FFT, each chunk with its own FFTW plans) run chunk by chunk: cache-sized passes, and
        independent ones (a split over cores would not change a bit: each point's arithmetic
        does not depend on the chunks or their order).

    Returns
    -------
    (tuple, list)
        The tuple, and the arrays that must outlive it (FFTW plans point into them).
    """
    near_real, near, q = partition_spectra(kernel_hat, block)
    parts, _, points = q.shape
    sub = _SUB
    length2 = 2 * int(block)
    fdl = pyfftw.zeros_aligned((parts + 1, length2, points), dtype="complex128")
    # two far buffers: the running block reads one while the next block's far part gathers
    # in the other (:func:`_history_partial`, possibly on another thread)
    work = pyfftw.zeros_aligned((2, length2, points), dtype="complex128")
    size = history_chunk(points) if chunk is None else max(1, int(chunk))
    chunks = np.append(np.arange(0, points, size), points).astype(np.int64)
    bounds = list(zip(chunks[:-1], chunks[1:], strict=True))
    handles = [r2c, c2r]
    for buffer in range(2):
        handles += [plans.many_1d(work[buffer], +1, lo, hi) for lo, hi in bounds]
    for slot in range(parts + 1):
        handles += [plans.many_1d(fdl[slot], -1, lo, hi) for lo, hi in bounds]
    # the element block's rows only (fewer than the padded grid's: the engine; the rolling
    # loop's periodic grid has forces in every row): r2c and c2r split into row and column
    # passes, the row passes pruned (at 150 x 100 ~0.23 against ~0.29 ms for the pair)
    pruned = int(ny) < real.shape[0]
    handles += plans.pruned_2d(real, spec, int(ny)) if pruned else [r2c, r2c, c2r, c2r]
    # steps, forces in the running block, block index, far buffer of the running block,
    # the other buffer already holds the older blocks' part of the next far part (1) or not
    counters = np.zeros(5, dtype=np.int64)
    spec_flat = spec.reshape(points)
    hist = (near_real, near, q, fdl, work, real, spec_flat, np.array(handles, dtype=np.uint64),
            _EXECUTE, counters, int(ny), int(nx), chunks, int(sub))  # fmt: skip
    return hist, [plans, real, spec, fdl, work]


_CHUNK_POINTS = 2048  # spectral points per chunk of a large history (32 kB rows: L1/L2-sized)
_PARALLEL_POINTS = 16384  # below this the history runs as one chunk (fork/join ~5-10 us)


def history_chunk(points: int) -> int:
    """Spectral points per chunk of the history (:func:`build_history`): all of them on small
    grids (at 20 x 20 the history's ~40 us per step would not pay a fork/join of a parallel
    pass), else :data:`_CHUNK_POINTS`.

    Parameters
    ----------
    points : int
        Spectral points P.
    """
    return points if points < _PARALLEL_POINTS else _CHUNK_POINTS


def fill_history(hist: tuple, force: np.ndarray) -> None:
    """Forget the past and take ``force`` [N] (ny nx,) as having acted at every earlier step
    (a system at rest under a constant load; :meth:`DenseHistory.fill`).

    Parameters
    ----------
    hist : tuple
        From :func:`build_history`.
    force : ndarray (ny nx,)
        Forces [N] in the element order of the tuple's grid.
    """
    _history_fill(hist, np.ascontiguousarray(force, dtype=float))


# --- compiled kernels ---------------------------------------------------------------------------
_SUB = SUB_BLOCK  # sub-block of the direct part (the older lags of its steps in one pass)
_TILE = 512  # spectral points per tile of that pass (a tile's sources stay in L2 for 4 targets)


@numba.njit(cache=True, fastmath=_NO_REASSOC)
def _lag_sum(acc, raw, near_real, near, target, first, last, lo, hi):  # pragma: no cover
    """``acc += sum_{j=first..last-1} h[target - j] raw[j]`` at the spectral points lo..hi-1,
    the sources from the oldest (j = first) to the newest: a real kernel (one float64 per
    point times the real and the imaginary part of the interleaved force spectrum) or a
    complex one. Four sources a pass (the sum kept in registers; the same additions in the
    same order as one pass per source, bit-identical)."""
    if near_real.shape[0] > 0:
        s = acc[lo:hi].view(np.float64)
        j = first
        while j + 4 <= last:
            k1, k2 = near_real[target - j, lo:hi], near_real[target - j - 1, lo:hi]
            k3, k4 = near_real[target - j - 2, lo:hi], near_real[target - j - 3, lo:hi]
            b1 = raw[j, lo:hi].view(np.float64)
            b2 = raw[j + 1, lo:hi].view(np.float64)
            b3 = raw[j + 2, lo:hi].view(np.float64)
            b4 = raw[j + 3, lo:hi].view(np.float64)
            for p in range(k1.size):
                re, im = s[2 * p], s[2 * p + 1]
                re += k1[p] * b1[2 * p]
                im += k1[p] * b1[2 * p + 1]
                re += k2[p] * b2[2 * p]
                im += k2[p] * b2[2 * p + 1]
                re += k3[p] * b3[2 * p]
                im += k3[p] * b3[2 * p + 1]
                re += k4[p] * b4[2 * p]
                im += k4[p] * b4[2 * p + 1]
                s[2 * p], s[2 * p + 1] = re, im
            j += 4
        while j < last:
            kern_r = near_real[target - j, lo:hi]
            buf = raw[j, lo:hi].view(np.float64)
            for p in range(kern_r.size):
                k = kern_r[p]
                s[2 * p] += k * buf[2 * p]
                s[2 * p + 1] += k * buf[2 * p + 1]
            j += 1
    else:
        s = acc[lo:hi]
        for j in range(first, last):
            kern = near[target - j, lo:hi]
            buf = raw[j, lo:hi]
            for p in range(s.size):
                s[p] += kern[p] * buf[p]


@numba.njit(cache=True, fastmath=_NO_REASSOC)
def _near_sum(spec, far, raw, near_real, near, count, first, lo, hi):  # pragma: no cover
    """``spec = far + sum_{j=first..count-1} h[count - j] raw[j]`` at the spectral points
    lo..hi-1 (:func:`_lag_sum`): the lags of the running block's own sub-block (``far``
    already holds the older ones, :func:`_presum`)."""
    for p in range(lo, hi):
        spec[p] = far[p]
    _lag_sum(spec, raw, near_real, near, count, first, count, lo, hi)


@numba.njit(cache=True)
def _presum(hist, first):  # pragma: no cover - compiled
    """The older lags of the sub-block starting at step ``first`` of the running block (forces
    of its steps 0..first-1 pushed): ``sum_{j<first} h[c - j] x[j]`` added into the running far
    rows of its steps c = first .. first + _SUB - 1 (each consumed by that step only), so that
    each of those steps sums only its own sub-block's lags (:func:`_near_sum`). The same
    products as summing every lag at every step, added in the same order (sources oldest
    first); tile by tile of spectral points, the targets in turn, so that the block's spectra
    and kernel rows come from memory once per sub-block instead of once per step."""
    near_real, near, _, fdl, work, _, _, _, _, counters, _, _, chunks, sub = hist
    length = fdl.shape[1] // 2
    targets = min(sub, length - first)
    raw = fdl[_slot(counters[2], fdl.shape[0])]
    far = work[counters[3]]
    points = chunks[chunks.size - 1]
    for lo in range(0, points, _TILE):
        hi = min(lo + _TILE, points)
        for c in range(first, first + targets):
            _lag_sum(far[length + c], raw, near_real, near, c, 0, first, lo, hi)


@numba.njit(cache=True)
def _partitioned_history_w(hist, out):  # pragma: no cover - compiled
    """w_old [m] of the coming step into ``out`` (M,): the far part of the running block (from
    the delay line, plus the lags of its earlier sub-blocks, :func:`_presum`) plus the lags of
    its own sub-block summed directly, back to the grid
    (:meth:`~tyreroad.contact.solver.history.PartitionedHistory.history`)."""
    near_real, near, _, fdl, work, real, spec, plans, execute, counters, ny, nx, chunks, sub = hist
    length = fdl.shape[1] // 2
    count = counters[1]
    first = count - count % sub
    raw = fdl[_slot(counters[2], fdl.shape[0])]  # rows 0..count-1: this block's spectra
    far = work[counters[3], length + count]
    for c in range(chunks.size - 1):
        _near_sum(spec, far, raw, near_real, near, count, first, chunks[c], chunks[c + 1])
    _spatial_backward(real, spec, plans, execute)  # normalisation folded into the kernels
    for iy in range(ny):
        for ix in range(nx):
            out[iy * nx + ix] = real[iy, ix]


@numba.njit(cache=True)
def _spatial_forward(real, spec, plans, execute, force, ny, nx):  # pragma: no cover
    """The spatial spectrum of the forces [N] (ny nx,) into ``spec``: the r2c of the zero-padded
    grid, as row and column passes with the row pass over the element rows only when they
    are fewer than the grid's (:meth:`_Plans.pruned_2d`, the last four plans), else the 2-D
    plan."""
    last = plans.size
    pruned = plans[last - 4] != plans[last - 3]
    rows = ny if pruned else real.shape[0]
    real[:rows, :] = 0.0
    for iy in range(ny):
        for ix in range(nx):
            real[iy, ix] = force[iy * nx + ix]
    if pruned:
        execute(plans[last - 4])
        spec2 = spec.reshape(real.shape[0], spec.size // real.shape[0])
        spec2[ny:, :] = 0.0
        execute(plans[last - 3])
    else:
        execute(plans[0])


@numba.njit(cache=True)
def _spatial_backward(real, spec, plans, execute):  # pragma: no cover - compiled
    """``real`` from the spectrum ``spec`` (destroyed): the c2r, pruned to the element rows
    as :func:`_spatial_forward` (rows beyond them are left stale: never read)."""
    last = plans.size
    if plans[last - 4] != plans[last - 3]:
        execute(plans[last - 2])
        execute(plans[last - 1])
    else:
        execute(plans[1])


@numba.njit(cache=True)
def _slot(block, slots):  # pragma: no cover - compiled
    """Delay-line slot of block ``block`` (negative before step 0)."""
    return ((block % slots) + slots) % slots


@numba.njit(cache=True, fastmath=_NO_REASSOC)
def _delay_bin(acc, fdl, q, n, block, lo, hi, first, last, init):  # pragma: no cover
    """``acc (+)= sum_{m=last..first} A_{block+1-m}[n] Q_m[n]`` at the points lo..hi-1 (from
    zero if ``init``; every bin of a complex Q, bins 0 and L of a Hermitian one, the others go
    in pairs, :func:`_delay_pair`). The terms are added from the oldest block (m = last) to
    the newest, in that order whoever calls (no reassociation): the same bits whether the
    older terms were gathered during the block (:func:`_history_partial`) or at the flush."""
    slots = fdl.shape[0]
    out = acc[lo:hi]
    if init:
        for p in range(out.size):
            out[p] = 0.0
    for m in range(last, first - 1, -1):
        a = fdl[_slot(block + 1 - m, slots), n, lo:hi]
        qq = q[m - 1, n, lo:hi]
        for p in range(out.size):
            out[p] += a[p] * qq[p]


@numba.njit(cache=True, fastmath=_NO_REASSOC)
def _delay_pair(acc, mirror, fdl, q, n, block, lo, hi, first, last, init):  # pragma: no cover
    """:func:`_delay_bin` for the bins n and 2L - n of a Hermitian Q at once: each
    ``Q_m[n]`` read once for both (the same products and sums as two calls)."""
    slots, length2, _ = fdl.shape
    out = acc[lo:hi]
    out_m = mirror[lo:hi]
    if init:
        for p in range(out.size):
            out[p] = 0.0
            out_m[p] = 0.0
    for m in range(last, first - 1, -1):
        slot = _slot(block + 1 - m, slots)
        a = fdl[slot, n, lo:hi]
        a_m = fdl[slot, length2 - n, lo:hi]
        qq = q[m - 1, n, lo:hi]
        for p in range(out.size):
            out[p] += a[p] * qq[p]
            out_m[p] += a_m[p] * qq[p].conjugate()


@numba.njit(cache=True)
def _delay_line(hist, c, first, last, init):  # pragma: no cover - compiled
    """The delay-line terms m = last..first of the next block's far part (into the far
    buffer the running block does not read; from zero if ``init``) at the points of chunk c."""
    _, _, q, fdl, work, _, _, _, _, counters, _, _, chunks, sub = hist
    length2 = fdl.shape[1]
    length = length2 // 2
    lo, hi = chunks[c], chunks[c + 1]
    block = counters[2]
    out = work[1 - counters[3]]
    hermitian = q.shape[1] != length2  # real kernel spectra: bins 0..L of Q kept
    for n in range(q.shape[1]):
        if hermitian and 0 < n < length:  # bin 2L - n: one read of Q_m[n], conjugated
            _delay_pair(out[n], out[length2 - n], fdl, q, n, block, lo, hi, first, last, init)
        else:
            _delay_bin(out[n], fdl, q, n, block, lo, hi, first, last, init)


@numba.njit(cache=True, nogil=True)
def _history_partial(hist):  # pragma: no cover - compiled
    """The older blocks' part of the next block's far part, ``sum_{m=2..K} A_{b+1-m} Q_m``
    (b the running block), into the other far buffer: 7/8 of the delay line for K = 8, which
    depends only on finished blocks and can run during the block's steps (on a second thread,
    :class:`Engine` ``threads``: it reads finished delay-line slots and writes a buffer that
    the running block does not touch). :func:`_history_flush` then adds the running block's
    own term ``A_b Q_1``; without it the flush computes this part itself, in the same order."""
    _, _, q, _, _, _, _, _, _, counters, _, _, chunks, sub = hist
    if q.shape[0] >= 2:  # (one part: nothing to gather, the flush starts the sum)
        for c in range(chunks.size - 1):
            _delay_line(hist, c, 2, q.shape[0], True)
        counters[4] = 1


@numba.njit(cache=True)
def _flush_chunk(hist, c, gathered):  # pragma: no cover - compiled
    """The flush of :func:`_history_flush` at the points of chunk c: the running block's time
    FFT (A_block), the delay line into the other far buffer (its older terms unless
    ``gathered`` by :func:`_history_partial`), the inverse time FFT."""
    _, _, q, fdl, work, _, _, plans, execute, counters, _, _, chunks, sub = hist
    slots, length2, _ = fdl.shape
    length = length2 // 2
    nchunks = chunks.size - 1
    lo, hi = chunks[c], chunks[c + 1]
    slot = _slot(counters[2], slots)
    raw = fdl[slot]
    for t in range(length, length2):
        raw[t, lo:hi] = 0.0
    execute(plans[2 + 2 * nchunks + slot * nchunks + c])  # forward time FFT in place: A_block
    if gathered:  # the older terms are there: add the running block's
        _delay_line(hist, c, 1, 1, False)
    else:
        _delay_line(hist, c, 1, q.shape[0], True)
    execute(plans[2 + (1 - counters[3]) * nchunks + c])  # inverse time FFT (1/2L in Q)


@numba.njit(cache=True, nogil=True)
def _flush_chunks(hist, lo, hi):  # pragma: no cover - compiled
    """:func:`_flush_chunk` of the chunks lo..hi-1 (independent: two threads may take two
    ranges at once, :meth:`Engine._run_chunk`); :func:`_flush_done` follows."""
    gathered = hist[9][4] == 1
    for c in range(lo, hi):
        _flush_chunk(hist, c, gathered)


@numba.njit(cache=True)
def _history_flush(hist):  # pragma: no cover - compiled
    """The running block is complete: its time FFT into the delay line, then the far part of
    the next block ``IFFT(sum_m A_{b+1-m} Q_m)`` into the other far buffer (rows L..2L-1 are
    used), chunk by chunk of spectral points; that buffer becomes the running one."""
    _flush_chunks(hist, 0, hist[12].size - 1)
    _flush_done(hist)


@numba.njit(cache=True)
def _flush_done(hist):  # pragma: no cover - compiled
    """After the flush of every chunk: the next block runs, on the other far buffer."""
    counters = hist[9]
    counters[1] = 0
    counters[2] += 1
    counters[3] = 1 - counters[3]
    counters[4] = 0


@numba.njit(cache=True)
def _history_record(hist, force):  # pragma: no cover - compiled
    """Record the solved forces [N] (M,) of the step just finished into the running block
    (their spatial spectrum); the flush of a full block is left to the caller."""
    _, _, _, fdl, _, real, spec, plans, execute, counters, ny, nx, _, sub = hist
    _spatial_forward(real, spec, plans, execute, force, ny, nx)
    count = counters[1]
    row = fdl[_slot(counters[2], fdl.shape[0]), count]
    for p in range(spec.size):
        row[p] = spec[p]
    counters[1] = count + 1
    counters[0] += 1
    if (count + 1) % sub == 0 and count + 1 < fdl.shape[1] // 2:
        _presum(hist, count + 1)  # the next sub-block's older lags


@numba.njit(cache=True)
def _partitioned_history_push(hist, force):  # pragma: no cover - compiled
    """Record the solved forces [N] (M,) of the step just finished; a finished block goes into
    the delay line (:meth:`~tyreroad.contact.solver.history.PartitionedHistory.push`)."""
    _history_record(hist, force)
    if hist[9][1] == hist[3].shape[1] // 2:
        _history_flush(hist)


@numba.njit(cache=True)
def _history_w(hist, out):  # pragma: no cover - compiled
    """w_old [m] of the coming step into ``out`` (M,) from the tuple of :func:`build_history`
    (the partitioned scheme, :func:`_partitioned_history_w`)."""
    _partitioned_history_w(hist, out)


@numba.njit(cache=True)
def _history_push(hist, force):  # pragma: no cover - compiled
    """Record the solved forces [N] (M,) of the step just finished into the tuple of
    :func:`build_history` (:func:`_partitioned_history_push`)."""
    _partitioned_history_push(hist, force)


@numba.njit(cache=True)
def _history_fill(hist, force):  # pragma: no cover - compiled
    """Every block before step 0 full of ``force`` [N] (M,): the delay line and the far part of
    block 0 as if that force had always acted (:func:`fill_history`)."""
    _, _, _, fdl, work, real, spec, plans, execute, counters, ny, nx, _, _ = hist
    slots, length2, points = fdl.shape
    length = length2 // 2
    parts = slots - 1
    real[:, :] = 0.0
    for iy in range(ny):
        for ix in range(nx):
            real[iy, ix] = force[iy * nx + ix]
    execute(plans[0])
    fdl[:] = 0.0
    work[:] = 0.0
    counters[0] = 0
    counters[2] = -parts
    counters[3] = 0
    counters[4] = 0
    for _ in range(parts):
        raw = fdl[_slot(counters[2], slots)]
        for t in range(length):
            for p in range(points):
                raw[t, p] = spec[p]
        _history_flush(hist)  # the last one (block -1) sees all K past blocks
    counters[1] = 0
    counters[2] = 0


@numba.njit(cache=True, fastmath=True)
def _columns(g1t, x, out):  # pragma: no cover - compiled
    """out = G1 x as the sum of the loaded elements' columns (rows of ``g1t`` = G1^T; few
    loaded elements). The reference is ``g1 @ x``."""
    m = x.size
    out[:] = 0.0
    for j in range(m):
        xj = x[j]
        if xj != 0.0:
            col = g1t[j]
            for i in range(m):
                out[i] += xj * col[i]


@numba.njit(cache=True)
def _column(op, j, out):  # pragma: no cover - compiled
    """out = G1[:, j] [m N-1]: the displacements of all receivers under a unit force on j."""
    g1t = op[0]
    if g1t.shape[0] > 0:  # dense (small grid, or a working set's block)
        out[:] = g1t[j]
        return
    kern, iy, ix, ny, nx = op[2], op[4], op[5], op[6], op[7]
    oy = ny - 1 - iy[j]
    ox = nx - 1 - ix[j]
    for ry in range(ny):
        for rx in range(nx):
            out[ry * nx + rx] = kern[ry + oy, rx + ox]


@numba.njit(cache=True)
def _row(op, i, out):  # pragma: no cover - compiled
    """out = G1[i, :] [m N-1]: the displacement of receiver i under unit forces on each source."""
    g1t = op[0]
    if g1t.shape[0] > 0:
        for j in range(g1t.shape[0]):
            out[j] = g1t[j, i]
        return
    kern, iy, ix, ny, nx = op[2], op[4], op[5], op[6], op[7]
    oy = iy[i] + ny - 1
    ox = ix[i] + nx - 1
    for sy in range(ny):
        for sx in range(nx):
            out[sy * nx + sx] = kern[oy - sy, ox - sx]


@numba.njit(cache=True)
def _apply(op, x, out):  # pragma: no cover - compiled
    """out = G1 x [m] for forces x [N] (M,) in float64 (:meth:`Compliance.matvec`): the
    loaded elements' columns when few are loaded (dense columns on small grids, else read
    from the kernel), else an FFT pair on the padded grid (rounding ~1e-16 of |G1| |x|, far
    below the Newton tolerance)."""
    g1t, symmetric, kern, g1_hat, iy, ix, ny, nx, column_limit, real, spec, plans, execute = op
    m = x.size
    loaded = 0
    for e in range(m):
        if x[e] != 0.0:
            loaded += 1
    if loaded <= column_limit:
        if g1t.shape[0] > 0:
            _columns(g1t, x, out)
            return
        out[:] = 0.0
        for j in range(m):
            xj = x[j]
            if xj != 0.0:
                oy = ny - 1 - iy[j]
                ox = nx - 1 - ix[j]
                for ry in range(ny):
                    row = kern[ry + oy]
                    for rx in range(nx):
                        out[ry * nx + rx] += xj * row[rx + ox]
        return
    real[:, :] = 0.0
    for e in range(m):
        real[iy[e], ix[e]] = x[e]
    execute(plans[0])
    rows, cols = spec.shape
    for p in range(rows):
        for q in range(cols):
            spec[p, q] *= g1_hat[p, q]
    execute(plans[1])
    for e in range(m):
        out[e] = real[iy[e], ix[e]]


@numba.njit(cache=True)
def _rebuild(op, kept_t, members, diag_values):  # pragma: no cover - compiled
    """Kept inverse afresh on the elements ``members``: ``A = diag(c) + G1_kk``, its inverse and
    ``C = G1[:, k] A^-1`` (O(n^3) + O(M n^2)). Returns False if A is singular."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    old = kstate[0]
    for p in range(old):
        position[kept[p]] = -1
    n = members.size
    a = np.empty((n, n))
    for p in range(n):
        kept[p] = members[p]
        position[members[p]] = p
        diag[p] = diag_values[p]
    m = corr.shape[1]
    with_c = corr.shape[0] > 0  # a correction matrix C to keep (the rolling loops)
    gk = np.empty((n if with_c else 0, m))  # G1[:, kept]^T
    column = np.empty(m)
    for q in range(n):
        _column(op, kept[q], column)
        if with_c:
            gk[q] = column
        for p in range(n):
            a[p, q] = column[kept[p]]
        a[q, q] += diag[q]
    kstate[0] = n
    kstate[3] += 1
    if n == 0:
        kstate[2] = 1
        return True
    inv = np.linalg.inv(a)
    if not np.all(np.isfinite(inv)):
        kstate[0] = 0
        return False
    ainv[:n, :n] = inv
    if with_c:
        corr[:n] = inv.T @ gk  # (G1_k A^-1)^T
    kstate[2] = 1
    return True


@numba.njit(cache=True)
def _add(op, kept_t, e, c):  # pragma: no cover - compiled
    """Border the kept inverse with element e (diagonal term c): O(n^2) for A^-1, O(M n) for C.
    Returns False if the bordered system is (numerically) singular: a rebuild is due."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    n = kstate[0]
    if n >= kept.size:
        return False
    m = corr.shape[1]
    column = np.empty(m)  # G1[:, e]
    row_e = np.empty(m)  # G1[e, :]
    _column(op, e, column)
    _row(op, e, row_e)
    u = np.empty(n)  # G1[kept, e]
    w = np.empty(n)  # G1[e, kept]
    for p in range(n):
        u[p] = column[kept[p]]
        w[p] = row_e[kept[p]]
    d = column[e] + c
    v = np.zeros(n)  # A^-1 u
    wt = np.zeros(n)  # w^T A^-1
    for p in range(n):
        row = ainv[p]
        wp = w[p]
        acc = 0.0
        for q in range(n):
            acc += row[q] * u[q]
            wt[q] += wp * row[q]
        v[p] = acc
    s = d
    for p in range(n):
        s -= w[p] * v[p]
    if not s > 1e-12 * abs(d):  # lost positivity (or NaN): refactor instead
        return False
    for p in range(n):
        vp = v[p] / s
        for q in range(n):
            ainv[p, q] += vp * wt[q]
    for p in range(n):
        ainv[p, n] = -v[p] / s
        ainv[n, p] = -wt[p] / s
    ainv[n, n] = 1.0 / s
    kept[n] = e
    position[e] = n
    diag[n] = c
    kstate[0] = n + 1
    kstate[2] = 1
    if corr.shape[0] == 0:
        return True
    # C' = [C + (G1_k v - g_e) wt / s, -(G1_k v - g_e) / s] with g_e = G1[:, e]
    h = np.zeros(m)  # (C u - g_e) / s, C u = G1_k A^-1 u = G1_k v
    for q in range(n):
        uq = u[q]
        row = corr[q]
        for i in range(m):
            h[i] += uq * row[i]
    for i in range(m):
        h[i] = (h[i] - column[i]) / s
    for q in range(n):
        f = wt[q]
        row = corr[q]
        for i in range(m):
            row[i] += h[i] * f
    for i in range(m):
        corr[n, i] = -h[i]
    return True


@numba.njit(cache=True)
def _swap(kept_t, p, q):  # pragma: no cover - compiled
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    if p == q:
        return
    n = kstate[0]
    kept[p], kept[q] = kept[q], kept[p]
    position[kept[p]] = p
    position[kept[q]] = q
    diag[p], diag[q] = diag[q], diag[p]
    for i in range(n):
        ainv[i, p], ainv[i, q] = ainv[i, q], ainv[i, p]
    for j in range(n):
        ainv[p, j], ainv[q, j] = ainv[q, j], ainv[p, j]
    if corr.shape[0] > 0:
        for i in range(corr.shape[1]):
            corr[p, i], corr[q, i] = corr[q, i], corr[p, i]


@numba.njit(cache=True)
def _remove(kept_t, e):  # pragma: no cover - compiled
    """Drop element e from the kept inverse: the Schur complement downdate
    ``A^-1 <- B11 - b12 b21 / b22`` of the inverse's blocks, O(n^2); C likewise, O(M n)."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    n = kstate[0]
    last = n - 1
    _swap(kept_t, position[e], last)
    b22 = ainv[last, last]
    for p in range(last):
        f = ainv[p, last] / b22
        for q in range(last):
            ainv[p, q] -= f * ainv[last, q]
    if corr.shape[0] > 0:
        lastrow = corr[last]
        for q in range(last):
            f = ainv[last, q] / b22
            row = corr[q]
            for i in range(corr.shape[1]):
                row[i] -= f * lastrow[i]
    position[e] = -1
    kstate[0] = last
    kstate[2] = 1


@numba.njit(cache=True)
def _rescale(op, kept_t, p, c):  # pragma: no cover - compiled
    """Change the diagonal term of kept position p to c (a stiffness that drifted):
    Sherman-Morrison, A^-1 <- A^-1 - dc (A^-1 e_p)(e_p^T A^-1) / (1 + dc A^-1_pp), O(n^2) + O(M n).
    Returns False if the update is ill-conditioned."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    n = kstate[0]
    dc = c - diag[p]
    den = 1.0 + dc * ainv[p, p]
    if not abs(den) > 1e-8:
        return False
    col = ainv[:n, p].copy()
    row = ainv[p, :n].copy()
    f = dc / den
    for i in range(n):
        ci = col[i] * f
        for j in range(n):
            ainv[i, j] -= ci * row[j]
    if corr.shape[0] > 0:
        crow = corr[p].copy()  # column p of C
        for j in range(n):
            fj = f * row[j]
            target = corr[j]
            for i in range(crow.size):
                target[i] -= fj * crow[i]
    diag[p] = c
    kstate[2] = 1
    return True


@numba.njit(cache=True, fastmath=True)
def _direction(kept_t, r, out):  # pragma: no cover - compiled
    """Chord direction dzeta = -r + C r_kept (float32 C: it only steers)."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    n = kstate[0]
    m = r.size
    if kstate[2] == 1:
        for q in range(n):
            for i in range(m):
                corr32[q, i] = corr[q, i]
        kstate[2] = 0
    acc = np.zeros(m, dtype=np.float32)  # float32 throughout: full-width SIMD
    for q in range(n):
        rq = np.float32(r[kept[q]])
        row = corr32[q]
        for i in range(m):
            acc[i] += rq * row[i]
    for i in range(m):
        out[i] = acc[i] - r[i]


@numba.njit(cache=True, fastmath=True)
def _kept_direction(op, kept_t, r, out):  # pragma: no cover - compiled
    """Chord direction ``dzeta = -r + G1[:, kept] y``, ``y = A^-1 r_kept``, without a
    correction matrix: ``y`` from a float32 copy of the kept ``A^-1`` (it only steers; its lower
    triangle when G1 is symmetric: n^2 / 2 entries streamed against the n M of C). When every
    element is kept, ``G1 y = A y - diag(c) y = r - diag(c) y`` gives ``dzeta = -diag(c) y``
    with no product (c the kept 1/k); else ``G1[:, kept] y`` is one product with G1."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    symmetric = op[1]
    n = kstate[0]
    m = r.size
    if kstate[2] == 1:
        for p in range(n):
            source = ainv[p]
            target = corr32[p]
            for q in range(p + 1 if symmetric else n):
                target[q] = source[q]
        kstate[2] = 0
    rk = np.empty(n, dtype=np.float32)  # float32 throughout: full-width SIMD
    for q in range(n):
        rk[q] = r[kept[q]]
    y = np.zeros(n, dtype=np.float32)
    if symmetric:
        for p in range(n):  # y = S rk from the lower triangle, each entry read once
            row = corr32[p]
            rp = rk[p]
            acc = np.float32(0.0)
            for q in range(p):
                acc += row[q] * rk[q]
                y[q] += row[q] * rp
            y[p] += acc + row[p] * rp
    else:
        for p in range(n):
            row = corr32[p]
            acc = np.float32(0.0)
            for q in range(n):
                acc += row[q] * rk[q]
            y[p] = acc
    if n == m:
        for q in range(n):
            out[kept[q]] = -diag[q] * y[q]
        return
    full = np.zeros(m)
    for q in range(n):
        full[kept[q]] = y[q]
    _apply(op, full, out)
    for i in range(m):
        out[i] -= r[i]


@numba.njit(cache=True)
def _norm2(x):  # pragma: no cover - compiled
    s = 0.0
    for v in x:
        s += v * v
    return math.sqrt(s)


@numba.njit(cache=True)
def _sync_springs(op, kept_t, stiff):  # pragma: no cover - compiled
    """Make the kept set the elements with k > 0: remove those that left, border those that
    entered (with their current stiffness). Returns False if a rebuild is due."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    p = 0
    while p < kstate[0]:
        e = kept[p]
        if stiff[e] <= 0.0:
            _remove(kept_t, e)  # the last one moves to p: look at p again
        else:
            p += 1
    for e in range(stiff.size):
        if stiff[e] > 0.0 and position[e] < 0:
            if not _add(op, kept_t, e, 1.0 / stiff[e]):
                return False
    return True


@numba.njit(cache=True)
def _refresh_springs(op, kept_t, stiff, full):  # pragma: no cover - compiled
    """Bring the kept stiffnesses up to date: rank-one updates of those whose 1/k drifted by more
    than 1/8 (if fewer than a third of the set), else (or with ``full``) a rebuild."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    n = kstate[0]
    if not full and n > 0:
        drifted = 0
        for p in range(n):
            c = 1.0 / stiff[kept[p]]
            if abs(c - diag[p]) > 0.125 * max(c, diag[p]):
                drifted += 1
        if 0 < drifted and 32 * drifted <= n:
            for p in range(n):
                c = 1.0 / stiff[kept[p]]
                if abs(c - diag[p]) > 0.125 * max(c, diag[p]):
                    if not _rescale(op, kept_t, p, c):
                        full = True
                        break
            if not full:
                return True
    count = 0
    for e in range(stiff.size):
        if stiff[e] > 0.0:
            count += 1
    if count > kept.size:
        kstate[4] = 1
        return False
    members = np.empty(count, dtype=np.int64)
    values = np.empty(count)
    count = 0
    for e in range(stiff.size):
        if stiff[e] > 0.0:
            members[count] = e
            values[count] = 1.0 / stiff[e]
            count += 1
    return _rebuild(op, kept_t, members, values)


_EXACT_LIMIT = 96  # loaded elements up to which the springs step uses the exact Newton


@numba.njit(cache=True)
def _forget_kept(kept_t):  # pragma: no cover - compiled
    """Empty the kept set (a full rebuild is due when it is next used)."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    for p in range(kstate[0]):
        position[kept[p]] = -1
    kstate[0] = 0
    kstate[1] = 2
    kstate[2] = 1


@numba.njit(cache=True)
def _cholesky(a, n):  # pragma: no cover - compiled
    """A = L L^T in place (lower triangle) of the leading n x n block; False if A is not
    positive definite."""
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return False
        ljj = math.sqrt(s)
        a[j, j] = ljj
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= a[i, k] * a[j, k]
            a[i, j] = t / ljj
    return True


@numba.njit(cache=True)
def _cholesky_solve(a, n, x):  # pragma: no cover - compiled
    """x <- A^-1 x with the factor of :func:`_cholesky`."""
    for i in range(n):
        t = x[i]
        for k in range(i):
            t -= a[i, k] * x[k]
        x[i] = t / a[i, i]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, n):
            t -= a[k, i] * x[k]
        x[i] = t / a[i, i]


@numba.njit(cache=True)
def _newton_direction(op, stiff, r, out):  # pragma: no cover - compiled
    """The exact Newton direction of the springs residual, ``J d = -r`` with
    ``J = I + G1 diag(k)``: ``d = -r + G1[:, a] y``, ``(diag(1/k_a) + G1_aa) y = r_a`` on the
    loaded elements a, by a plain Cholesky factorisation (A is symmetric positive definite
    for a symmetric G1; deterministic, no LAPACK threads). Returns False if A is not
    positive definite."""
    m = r.size
    # np.int64, not a literal 0: a literal would compile a second specialisation of
    # _cholesky and _cholesky_solve (Literal[int](0)) beside the int64 one
    n = np.int64(0)
    for e in range(m):
        if stiff[e] > 0.0:
            n += 1
    members = np.empty(n, dtype=np.int64)
    n = np.int64(0)
    for e in range(m):
        if stiff[e] > 0.0:
            members[n] = e
            n += 1
    a = np.empty((n, n))
    g1t = op[0]
    if g1t.shape[0] > 0:  # dense columns: gather G1_aa directly
        for q in range(n):
            col = g1t[members[q]]
            for p in range(n):
                a[p, q] = col[members[p]]
            a[q, q] += 1.0 / stiff[members[q]]
    else:
        column = np.empty(m)
        for q in range(n):
            _column(op, members[q], column)
            for p in range(n):
                a[p, q] = column[members[p]]
            a[q, q] += 1.0 / stiff[members[q]]
    if not _cholesky(a, n):
        return False
    y = np.empty(n)
    for i in range(n):
        y[i] = r[members[i]]
    _cholesky_solve(a, n, y)
    full = np.zeros(m)
    for q in range(n):
        full[members[q]] = y[q]
    _apply(op, full, out)
    for e in range(m):
        out[e] -= r[e]
    return True


ANDERSON_DEPTH = 3  # secant pairs kept by the Anderson mixing of the chord iteration
# _anderson_reset's flag as a typed bool (a literal True / False would compile one
# specialisation each)
_KEEP, _FORGET = np.bool_(True), np.bool_(False)


def new_accel(size: int, depth: int = ANDERSON_DEPTH) -> tuple:
    """The state of :func:`_anderson` for ``size`` elements: the last ``depth`` differences of
    iterates and of chord directions, the last iterate and direction, and (pairs kept, next
    slot, last point usable).

    Parameters
    ----------
    size : int
        Elements of the problem.
    depth : int
        Secant pairs kept.
    """
    depth = max(int(depth), 1)
    return (np.zeros((depth, size)), np.zeros((depth, size)), np.zeros(size), np.zeros(size),
            np.zeros(3, dtype=np.int64))  # fmt: skip


@numba.njit(cache=True)
def _anderson_reset(accel, keep_pairs):  # pragma: no cover - compiled
    """Forget the last point (a new step: its free compression b differs, so no secant pair
    spans two steps) and, unless ``keep_pairs``, the pairs (the kept inverse changed)."""
    astate = accel[4]
    astate[2] = 0
    if not keep_pairs:
        astate[0] = 0
        astate[1] = 0


@numba.njit(cache=True)
def _anderson(accel, zeta, d):  # pragma: no cover - compiled
    """Type-II Anderson mixing of the chord iteration ``zeta <- zeta + d(zeta)``, ``d = -P r``
    (P the kept inverse): with the differences ``dX``, ``dF`` of the last k iterates and chord
    directions, ``gamma = argmin |d - dF gamma|_2`` and ``d <- d - (dX + dF) gamma`` (Walker &
    Ni 2011, doi:10.1137/10078356X; the readable twin is
    :func:`tyreroad.contact.solver.newton.anderson_direction`). The pairs persist across time
    steps while P stays the same (the Jacobian drifts slowly; a pair never spans two steps):
    they capture how P misses the current Jacobian, which a chord alone corrects by one factor
    of its contraction (~0.1) per iteration. The normal equations are solved by a Cholesky
    factorisation that drops a pair whose pivot falls below 1e-10 of its diagonal (nearly
    dependent differences)."""
    dx, df, xp, fp, astate = accel
    depth, m = dx.shape
    count, slot = astate[0], astate[1]
    pair = astate[2] == 1
    for e in range(m):
        if pair:
            dx[slot, e] = zeta[e] - xp[e]
            df[slot, e] = d[e] - fp[e]
        xp[e] = zeta[e]
        fp[e] = d[e]
    if pair:
        slot = (slot + 1) % depth
        count = min(count + 1, depth)
    astate[0], astate[1], astate[2] = count, slot, 1
    if count == 0:
        return
    # the normal equations' entries in one pass over the elements: each is the same sum in
    # the same order as a pass of its own, but the independent sums overlap (one pass per
    # sum was bound by the latency of its chain of additions)
    h = np.zeros((count, count))
    g = np.zeros(count)
    if count == 3:  # the default depth, full: the nine sums in registers
        h00 = h10 = h11 = h20 = h21 = h22 = g0 = g1 = g2 = 0.0
        for e in range(m):
            a, b, c, de = df[0, e], df[1, e], df[2, e], d[e]
            h00 += a * a
            h10 += b * a
            h11 += b * b
            h20 += c * a
            h21 += c * b
            h22 += c * c
            g0 += a * de
            g1 += b * de
            g2 += c * de
        h[0, 0], h[1, 0], h[1, 1], h[2, 0], h[2, 1], h[2, 2] = h00, h10, h11, h20, h21, h22
        g[0], g[1], g[2] = g0, g1, g2
    else:
        for e in range(m):
            de = d[e]
            for i in range(count):
                dfi = df[i, e]
                for j in range(i + 1):
                    h[i, j] += dfi * df[j, e]
                g[i] += dfi * de
    # Cholesky in the lower triangle; a dependent pair gets gamma = 0
    use = np.ones(count, dtype=np.bool_)
    for j in range(count):
        t = h[j, j]
        for k in range(j):
            if use[k]:
                t -= h[j, k] * h[j, k]
        if not t > 1e-10 * h[j, j]:
            use[j] = False
            continue
        ljj = math.sqrt(t)
        h[j, j] = ljj
        for i in range(j + 1, count):
            t = h[i, j]
            for k in range(j):
                if use[k]:
                    t -= h[i, k] * h[j, k]
            h[i, j] = t / ljj
    gamma = np.zeros(count)
    for i in range(count):
        if use[i]:
            t = g[i]
            for k in range(i):
                if use[k]:
                    t -= h[i, k] * gamma[k]
            gamma[i] = t / h[i, i]
    for i in range(count - 1, -1, -1):
        if use[i]:
            t = gamma[i]
            for k in range(i + 1, count):
                if use[k]:
                    t -= h[k, i] * gamma[k]
            gamma[i] = t / h[i, i]
    for i in range(count):
        gi = gamma[i]
        if gi != 0.0:
            for e in range(m):
                d[e] -= gi * (dx[i, e] + df[i, e])


@numba.njit(cache=True)
def _springs_step(
    law, op, kept_t, state, b, tolerance, max_iterations, accel=None
):  # pragma: no cover - compiled
    """One springs time step from the start in ``state`` compression (see the module docstring;
    the reference is :func:`~tyreroad.contact.solver.newton.solve_springs_step`). With
    ``accel`` (:func:`new_accel`) the chord directions are Anderson-mixed (:func:`_anderson`).
    Returns (status, iterations, |r|_inf)."""
    force, zeta, stiff, closed, interval, _ = state
    kstate = kept_t[6]
    m = zeta.size
    if m == 0:  # an empty working set (no candidate can touch): nothing to solve
        return STATUS_CONVERGED, 0, 0.0
    evaluate_all(law, zeta, force, stiff, interval)
    r = np.empty(m)
    _apply(op, force, r)
    for e in range(m):
        r[e] += zeta[e] - b[e]
    bscale = 0.0
    for e in range(m):
        bscale = max(bscale, abs(b[e]))
    bscale = max(bscale, 1e-300)
    d = np.empty(m)
    trial = np.empty(m)
    f_t = np.empty(m)
    k_t = np.empty(m)
    r_t = np.empty(m)
    iterations = 0
    fresh = False
    escalated = 0  # 0: partial refresh next, 1: full refresh next
    mix = True  # Anderson-mix the chord direction (off for one retry after a failed mix)
    if accel is not None:
        _anderson_reset(accel, _KEEP)
    # the convergence test of the current iterate (each evaluation is tested once)
    converged = _converged(r, force, stiff, tolerance, bscale)
    while True:
        if converged:
            return STATUS_CONVERGED, iterations, np.max(np.abs(r))
        if iterations >= max_iterations:
            return STATUS_FAILED, iterations, np.max(np.abs(r))
        loaded = 0
        for e in range(m):
            if stiff[e] > 0.0:
                loaded += 1
        if loaded <= _EXACT_LIMIT and op[1]:
            # few loaded elements: the exact Newton direction from a fresh Cholesky of
            # A = diag(1/k) + G1_aa (O(n^3 / 3), cheaper here than keeping A^-1 and C up to
            # date as the set and the stiffnesses change); the kept inverse is dropped
            _forget_kept(kept_t)
            if accel is not None:
                _anderson_reset(accel, _FORGET)
            if not _newton_direction(op, stiff, r, d):
                return STATUS_FAILED, iterations, np.max(np.abs(r))
            fresh = True
            mixed = False
        else:
            # the kept set follows the contact set, then (if due) its stiffnesses are refreshed
            full = kstate[1] == 2
            if not (full and kstate[0] == 0) and not _sync_springs(op, kept_t, stiff):
                full = True
            if full or kstate[1] == 1:
                if not _refresh_springs(op, kept_t, stiff, full):
                    return STATUS_FAILED, iterations, np.max(np.abs(r))
                fresh = full
            kstate[1] = 0
            changed = kstate[2] == 1  # the kept inverse changed since the last direction
            if kept_t[4].shape[0] > 0:
                _direction(kept_t, r, d)  # from the kept correction matrix (rolling loops)
            else:
                _kept_direction(op, kept_t, r, d)
            mixed = False
            if accel is not None:
                if changed or not mix:
                    _anderson_reset(accel, _FORGET)
                if mix:
                    _anderson(accel, zeta, d)
                    mixed = accel[4][0] > 0
            mix = True
        norm = _norm2(r)
        alpha = 1.0
        accepted = False
        for _ in range(40 if fresh else 4):
            for e in range(m):
                trial[e] = zeta[e] + alpha * d[e]
            evaluate_all(law, trial, f_t, k_t, interval)
            _apply(op, f_t, r_t)
            for e in range(m):
                r_t[e] += trial[e] - b[e]
            norm_t = _norm2(r_t)
            converged = _converged(r_t, f_t, k_t, tolerance, bscale)
            if converged or norm_t <= (1.0 - 1e-4 * alpha) * norm:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            converged = False  # the current iterate stays (it was not converged)
            if fresh:
                return STATUS_FAILED, iterations, np.max(np.abs(r))
            if mixed:
                mix = False  # the secant pairs misled: retry with the plain chord
                continue
            kstate[1] = 2  # a stale inverse may point the wrong way: rebuild, retry
            continue
        zeta[:] = trial
        force[:] = f_t
        stiff[:] = k_t
        r[:] = r_t
        iterations += 1
        fresh = False
        if norm_t > 0.25 * norm and not converged:
            # a poor contraction: refresh the kept stiffnesses (partial first, then full);
            # a mixed step may contract unevenly, so there only once it is the fourth
            if not mixed or iterations >= 8:
                kstate[1] = 1 + escalated
                escalated = 1
        else:
            escalated = 0


@numba.njit(cache=True)
def _solve_kept(kept_t, rhs, out):  # pragma: no cover - compiled
    """out[kept] = A^-1 rhs[kept] (rigid: forces on the closed set), zero elsewhere."""
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    n = kstate[0]
    rk = np.empty(n)
    for q in range(n):
        rk[q] = rhs[kept[q]]
    out[:] = 0.0
    for p in range(n):
        row = ainv[p]
        acc = 0.0
        for q in range(n):
            acc += row[q] * rk[q]
        out[kept[p]] = acc


@numba.njit(cache=True)
def _sync_rigid(op, kept_t, closed):  # pragma: no cover - compiled
    kept, position, diag, ainv, corr, corr32, kstate = kept_t
    p = 0
    while p < kstate[0]:
        e = kept[p]
        if not closed[e]:
            _remove(kept_t, e)
        else:
            p += 1
    for e in range(closed.size):
        if closed[e] and position[e] < 0:
            if not _add(op, kept_t, e, 0.0):
                return False
    return True


@numba.njit(cache=True)
def _rigid_rebuild(op, kept_t, closed):  # pragma: no cover - compiled
    count = 0
    for e in range(closed.size):
        if closed[e]:
            count += 1
    if count > kept_t[0].size:
        kept_t[6][4] = 1
        return False
    members = np.empty(count, dtype=np.int64)
    count = 0
    for e in range(closed.size):
        if closed[e]:
            members[count] = e
            count += 1
    return _rebuild(op, kept_t, members, np.zeros(count))


@numba.njit(cache=True)
def _rigid_step(op, kept_t, state, b, max_passes):  # pragma: no cover - compiled
    """One rigid time step: the primal-dual active set from the last closed set (the reference
    is :func:`~tyreroad.contact.solver.newton.solve_rigid_step`). ``state`` compression gets the
    penetration (0 on closed elements). Returns (status, passes, 0)."""
    force, pen, stiff, closed, interval, _ = state
    m = b.size
    bmax = 0.0
    for e in range(m):
        bmax = max(bmax, abs(b[e]))
    p_tol = 64 * _EPS * max(bmax, 1e-300)
    gf = np.empty(m)
    res = np.empty(m)
    corr_f = np.empty(m)
    stiff[:] = 0.0
    for passes in range(1, max_passes + 1):
        ok = _sync_rigid(op, kept_t, closed)
        if not ok and not _rigid_rebuild(op, kept_t, closed):
            return STATUS_FAILED, passes, 0.0
        _solve_kept(kept_t, b, force)
        _apply(op, force, gf)
        # iterative refinement on the exact residual: the kept inverse has been bordered and
        # downdated many times; two rounds bring G_CC F_C = b_C to rounding, else refactor
        for attempt in range(3):
            worst = 0.0
            for e in range(m):
                res[e] = b[e] - gf[e] if closed[e] else 0.0
                worst = max(worst, abs(res[e]))
            if worst <= 1e-13 * bmax:
                break
            if attempt == 2:
                if not _rigid_rebuild(op, kept_t, closed):
                    return STATUS_FAILED, passes, 0.0
                _solve_kept(kept_t, b, force)
                _apply(op, force, gf)
                break
            _solve_kept(kept_t, res, corr_f)
            for e in range(m):
                force[e] += corr_f[e]
            _apply(op, force, gf)
        changed = False
        for e in range(m):
            pen[e] = b[e] - gf[e]
            new = force[e] > 0.0 if closed[e] else pen[e] > p_tol
            if new != closed[e]:
                changed = True
        if not changed:
            for e in range(m):
                if closed[e]:
                    pen[e] = 0.0
            return STATUS_CONVERGED, passes, 0.0
        for e in range(m):
            closed[e] = force[e] > 0.0 if closed[e] else pen[e] > p_tol
    return STATUS_FAILED, max_passes, 0.0


@numba.njit(cache=True)
def _combine(recent, weights, p, out):  # pragma: no cover - compiled
    """out = weights[p] @ recent, one pass over the elements per nonzero weight (vectorised;
    the same additions in the same order as the row-by-row product of the reference)."""
    out[:] = 0.0
    for j in range(recent.shape[0]):
        w = weights[p, j]
        if w != 0.0:
            row = recent[j]
            for e in range(out.size):
                out[e] += w * row[e]


# vectorised, but neither reassociated nor contracted into FMAs: the guesses round as the
# plain products and sums of _combine and the reference's order choice
_NO_CONTRACT = _NO_REASSOC - {"contract"}


@numba.njit(cache=True, fastmath=_NO_CONTRACT)
def _order_errors_5(recent, weights, solved, errors):  # pragma: no cover - compiled
    """``errors[p] = max |weights[p] @ recent - solved|`` for the six orders p = 0..5 of the
    adaptive predictor in one vectorised pass over the elements. Order p's weights are nonzero
    in its last p + 1 columns (:class:`Engine`); each guess adds them in column order from 0.0,
    as :func:`_combine` does: the same values, so the same order is chosen."""
    w = weights
    e0 = e1 = e2 = e3 = e4 = e5 = 0.0
    for e in range(solved.size):
        r0, r1, r2 = recent[0, e], recent[1, e], recent[2, e]
        r3, r4, r5 = recent[3, e], recent[4, e], recent[5, e]
        s = solved[e]
        z0 = 0.0 + w[0, 5] * r5
        z1 = (0.0 + w[1, 4] * r4) + w[1, 5] * r5
        z2 = ((0.0 + w[2, 3] * r3) + w[2, 4] * r4) + w[2, 5] * r5
        z3 = (((0.0 + w[3, 2] * r2) + w[3, 3] * r3) + w[3, 4] * r4) + w[3, 5] * r5
        z4 = ((((0.0 + w[4, 1] * r1) + w[4, 2] * r2) + w[4, 3] * r3) + w[4, 4] * r4) + w[4, 5] * r5
        z5 = (0.0 + w[5, 0] * r0) + w[5, 1] * r1
        z5 = (((z5 + w[5, 2] * r2) + w[5, 3] * r3) + w[5, 4] * r4) + w[5, 5] * r5
        e0 = max(e0, abs(z0 - s))
        e1 = max(e1, abs(z1 - s))
        e2 = max(e2, abs(z2 - s))
        e3 = max(e3, abs(z3 - s))
        e4 = max(e4, abs(z4 - s))
        e5 = max(e5, abs(z5 - s))
    errors[0], errors[1], errors[2], errors[3], errors[4], errors[5] = e0, e1, e2, e3, e4, e5


@numba.njit(cache=True)
def _predictor_push(recent, weights, pstate, adaptive, solved):  # pragma: no cover - compiled
    """:meth:`Predictor.push`: choose the order that would have predicted ``solved`` best, then
    shift it into the recent compressions."""
    count = pstate[0]
    n = recent.shape[0]
    if adaptive and count >= n and n == 6:  # all six orders usable: one pass
        errors = np.empty(6)
        _order_errors_5(recent, weights, solved, errors)
        best = np.inf
        order = 0
        for p in range(6):
            if errors[p] < best:
                best, order = errors[p], p
        pstate[1] = order
    elif adaptive and count >= 2:
        usable = min(count, n)
        best = np.inf
        order = 0
        guess = np.empty(solved.size)
        for p in range(usable):
            _combine(recent, weights, p, guess)
            error = 0.0
            for e in range(solved.size):
                error = max(error, abs(guess[e] - solved[e]))
            if error < best:
                best, order = error, p
        pstate[1] = order
    for j in range(n - 1):
        recent[j] = recent[j + 1]
    recent[n - 1] = solved
    pstate[0] = count + 1


@numba.njit(cache=True)
def _predict(recent, weights, pstate, adaptive, b, out):  # pragma: no cover - compiled
    """:meth:`Predictor.predict` into ``out``; ``b`` before the first step."""
    count = pstate[0]
    n = recent.shape[0]
    m = out.size
    if count == 0:
        out[:] = b
        return
    if adaptive:
        _combine(recent, weights, min(pstate[1], count - 1), out)
        return
    # the fixed extrapolation through the last (up to) three values
    if count == 1:
        out[:] = recent[n - 1]
    elif count == 2:
        for e in range(m):
            out[e] = 2.0 * recent[n - 1, e] - recent[n - 2, e]
    else:
        for e in range(m):
            out[e] = 3.0 * (recent[n - 1, e] - recent[n - 2, e]) + recent[n - 3, e]


@numba.njit(cache=True)
def _predict_at(pred, b, index, out):  # pragma: no cover - compiled
    """:func:`_predict` at the elements ``index`` only (the working set) into ``out``."""
    recent, weights, pstate, adaptive = pred
    count = pstate[0]
    n = recent.shape[0]
    p = min(pstate[1], count - 1)
    for q in range(index.size):
        e = index[q]
        if count == 0:
            out[q] = b[e]
        elif adaptive:
            z = 0.0
            for j in range(n):
                z += weights[p, j] * recent[j, e]
            out[q] = z
        elif count == 1:
            out[q] = recent[n - 1, e]
        elif count == 2:
            out[q] = 2.0 * recent[n - 1, e] - recent[n - 2, e]
        else:
            out[q] = 3.0 * (recent[n - 1, e] - recent[n - 2, e]) + recent[n - 3, e]


@numba.njit(cache=True)
def _predictor_push_at(pred, solved, index):  # pragma: no cover - compiled
    """:func:`_predictor_push` with the order chosen on the elements ``index`` only (the
    working set: outside it the compressions are not predicted but computed exactly)."""
    recent, weights, pstate, adaptive = pred
    count = pstate[0]
    n = recent.shape[0]
    if adaptive and count >= 2:
        usable = min(count, n)
        best = np.inf
        order = 0
        for p in range(usable):
            error = 0.0
            for q in range(index.size):
                e = index[q]
                z = 0.0
                for j in range(n):
                    z += weights[p, j] * recent[j, e]
                error = max(error, abs(z - solved[e]))
            if error < best:
                best, order = error, p
        pstate[1] = order
    for j in range(n - 1):
        recent[j] = recent[j + 1]
    recent[n - 1] = solved
    pstate[0] = count + 1


@numba.njit(cache=True)
def _working_set_step(
    law_s,
    op,
    op_s,
    kept_t,
    state,
    state_s,
    pred,
    index,
    member,
    ws_state,
    tolerance,
    max_iterations,
    gf,
    accel,
    outside=True,
):  # pragma: no cover - compiled
    """The springs step on the working set S (``index``): every element with b > 0 must be in
    S (an element outside it cannot be compressed when G1 >= 0; checked after the solve all
    the same); the step of :func:`_springs_step` on S with the dense block ``G1_SS``, then,
    if ``outside``, the compressions outside S exactly, ``zeta = b - G1 F`` (one product on
    the whole grid). Sets ``ws_state[0]`` and fails if an element outside S would be in
    contact. Without ``outside`` (G1 >= 0: ``zeta <= b <= 0`` there, only an output) the
    compressions outside S keep their last computed values."""
    force, zeta, stiff, closed, interval, b = state
    force_s, zeta_s, stiff_s, closed_s, interval_s, b_s = state_s
    m = b.size
    for e in range(m):
        if b[e] > 0.0 and not member[e]:
            ws_state[0] = 1
            return STATUS_FAILED, 0, 0.0
    _predict_at(pred, b, index, zeta_s)
    for q in range(index.size):
        b_s[q] = b[index[q]]
    status, its, res = _springs_step(law_s, op_s, kept_t, state_s, b_s, tolerance,
                                     max_iterations, accel)  # fmt: skip
    if status != STATUS_CONVERGED:
        return status, its, res
    force[:] = 0.0
    stiff[:] = 0.0
    for q in range(index.size):
        force[index[q]] = force_s[q]
        stiff[index[q]] = stiff_s[q]
    if not outside:
        for q in range(index.size):
            zeta[index[q]] = zeta_s[q]
        return status, its, res
    _apply(op, force, gf)
    for e in range(m):
        if not member[e]:
            zeta[e] = b[e] - gf[e]
            if zeta[e] > 0.0:
                member[e] = True  # taken into the next working set
                ws_state[0] = 1
                return STATUS_FAILED, its, res
    for q in range(index.size):
        zeta[index[q]] = zeta_s[q]
    return status, its, res


@numba.njit(cache=True, nogil=True)
def _run(
    start,
    stop,
    approach,
    record,
    rec_row,
    summary,
    force_out,
    compression_out,
    stiffness_out,
    rigid,
    law,
    z1,
    top,
    tolerance,
    max_iterations,
    hist,
    op,
    kept_t,
    state,
    pred,
    ws,
    accel,
    defer_flush=False,
    lazy_outside=False,
):  # pragma: no cover - compiled
    """The time loop: for each step history, free compression b, predictor, solve, record,
    push. Returns the index of the first failed step (or len(approach)); with a working set
    (``ws``), also the step whose candidates left it (``ws_state[0]`` set); with
    ``defer_flush``, also the step after one that filled a block (its flush is the caller's:
    :meth:`Engine._run_chunk` with threads). With ``lazy_outside`` (a working set and G1 >= 0)
    the compressions outside the working set are computed only on recorded steps and the last
    step (:func:`_working_set_step`). Runs without the GIL (the worker thread gathers
    delay-line terms meanwhile)."""
    force, zeta, stiff, closed, interval, b = state
    recent, weights, pstate, adaptive = pred
    ws_on, ws_index, ws_member, ws_state, law_s, op_s, state_s = ws
    m = z1.size
    w_old = np.empty(m)
    gf = np.empty(m)
    for n in range(start, stop):
        _history_w(hist, w_old)
        delta = approach[n]
        for e in range(m):
            b[e] = z1[e] - (top - delta) - w_old[e]
        if rigid:
            if pstate[0] == 0:
                for e in range(m):
                    closed[e] = b[e] > 0.0
            status, its, res = _rigid_step(op, kept_t, state, b, max_iterations)
        elif ws_on:
            status, its, res = _working_set_step(
                law_s,
                op,
                op_s,
                kept_t,
                state,
                state_s,
                pred,
                ws_index,
                ws_member,
                ws_state,
                tolerance,
                max_iterations,
                gf,
                accel,
                not lazy_outside or record[n] or n == stop - 1,
            )
        else:
            _predict(recent, weights, pstate, adaptive, b, zeta)
            status, its, res = _springs_step(
                law, op, kept_t, state, b, tolerance, max_iterations, accel
            )
        if status != STATUS_CONVERGED:
            return n
        total = 0.0
        active = 0
        for e in range(m):
            total += force[e]
            if closed[e] if rigid else zeta[e] > 0.0:
                active += 1
        summary[n, 0] = total
        summary[n, 1] = active
        summary[n, 2] = its
        summary[n, 3] = res
        if record[n]:
            if force_out.shape[0] > rec_row:
                force_out[rec_row] = force
                compression_out[rec_row] = zeta
                stiffness_out[rec_row] = stiff
            rec_row += 1
        if ws_on:
            _predictor_push_at(pred, zeta, ws_index)
        else:
            _predictor_push(recent, weights, pstate, adaptive, zeta)
        if defer_flush:
            _history_record(hist, force)
            if hist[9][1] == hist[3].shape[1] // 2:
                return n + 1
        else:
            _history_push(hist, force)
    return stop

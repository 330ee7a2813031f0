"""The history term of the time-domain contact problem (Andersson & Kropp 2008, eqs. 14 and 29).

With the 0-based Green's functions (``g[0]`` is the paper's g(1); ``g[j] dt = s((j+1) dt) -
s(j dt)`` for the step response s), the displacement of element e at time step N splits into the
part caused by the force of step N itself and the part
caused by earlier forces:

    w_e[N] = dt * sum_m g[0, e-m] F_m[N]  +  w_old_e[N],
    w_old_e[N] = dt * sum_m sum_{j=1}^{Ng-1} g[j, e-m] F_m[N-j]            (eq. 14, 29)

where ``e-m`` is the offset receiver minus source, ``(iy_e - iy_m, ix_e - ix_m)``, and a kernel of
shape ``(2 ny - 1, 2 nx - 1)`` holds offset ``(oy, ox)`` at index ``[oy + ny - 1, ox + nx - 1]``.

Two implementations with one interface (``push(force)`` after each solved step, ``history()``
before the next): :class:`DenseHistory`, the plain sum (O(M^2 Ng) per step, the reference), and
:class:`SpectralHistory`, which uses the translation invariance of g (2-D FFT over the zero-padded
element grid, planned once with pyfftw) and its structure in time (a two-level partitioned
convolution: lags inside the current block of B steps are summed directly in the spatial-frequency
domain, whole finished blocks are convolved with the complete kernel by an FFT along time and
added into a ring buffer of future history). Its cost per step is counted by
:func:`spectral_cost`. The in-block sum runs in a compiled (numba) loop and the block transforms
through pyfftw plans, beside their numpy/scipy references (``history_plain``, ``_flush_plain``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pyfftw
import scipy.fft

_FFTW_FLAGS = ("FFTW_MEASURE",)
# the block transforms along time: FFTW_ESTIMATE plans instantly (MEASURE takes ~0.2-2 s for these
# batched transforms) and ran as fast in the bench (320 x 840 points: ~1.3 ms either way)
_FFTW_TIME_FLAGS = ("FFTW_ESTIMATE",)
_CHUNK_BYTES = 32 * 2**20  # temporaries of the time FFTs are kept below this size


def check_kernel(g: np.ndarray, shape: tuple[int, int]) -> tuple[int, int, int]:
    """Validate a time kernel ``g (Ng, 2 ny - 1, 2 nx - 1)`` for an element grid ``shape``.

    Parameters
    ----------
    g : ndarray
        Kernel (Ng, 2 ny - 1, 2 nx - 1) [m N-1 s-1].
    shape : (ny, nx)
        Element grid.
    """
    ny, nx = shape
    if g.ndim != 3 or g.shape[1:] != (2 * ny - 1, 2 * nx - 1):
        raise ValueError(
            f"kernel shape {g.shape} does not match the grid {shape}: expected (Ng, {2 * ny - 1}, "
            f"{2 * nx - 1})"
        )
    return g.shape[0], ny, nx


class DenseHistory:
    """Reference history term: the plain double sum of eq. (29) over sources and lags.

    Parameters
    ----------
    g : ndarray (Ng, 2 ny - 1, 2 nx - 1)
        Discrete Green's functions [m N-1 s-1] on centred offsets (receiver minus source).
    dt : float
        Time step [s].
    shape : (ny, nx)
        Element grid.
    """

    def __init__(self, g: np.ndarray, dt: float, shape: tuple[int, int]):
        self.ng, self.ny, self.nx = check_kernel(np.asarray(g), shape)
        self.g = np.asarray(g, dtype=float)
        self.dt = float(dt)
        self.past: list[np.ndarray] = []  # past[-j] is the force of lag j

    def reset(self) -> None:
        """Forget all pushed forces."""
        self.past.clear()

    def spawn(self) -> DenseHistory:
        """A new, empty history of the same kernel, grid and time step (the kernel array is
        shared, not copied; the two histories' pushed forces are independent).

        Returns
        -------
        DenseHistory
            A history with no pushed forces.
        """
        twin = object.__new__(DenseHistory)
        twin.ng, twin.ny, twin.nx = self.ng, self.ny, self.nx
        twin.g, twin.dt = self.g, self.dt
        twin.past = []
        return twin

    def fill(self, force: np.ndarray) -> None:
        """Forget the past and take ``force`` [N] (ny, nx) as having acted at every earlier step
        (a system at rest under a constant load).

        Parameters
        ----------
        force : ndarray (ny, nx)
            Forces [N].
        """
        self.past = [np.array(force, dtype=float).reshape(self.ny, self.nx)] * (self.ng - 1)

    def push(self, force: np.ndarray) -> None:
        """Record the solved force [N] (ny, nx) of the step just finished.

        Parameters
        ----------
        force : ndarray (ny, nx)
            Forces [N].
        """
        self.past.append(np.array(force, dtype=float).reshape(self.ny, self.nx))
        if len(self.past) > self.ng - 1:
            self.past.pop(0)

    def history(self) -> np.ndarray:
        """w_old [m] (ny, nx) of the coming step from the forces pushed so far (eq. 29)."""
        ny, nx = self.ny, self.nx
        w = np.zeros((ny, nx))
        for j in range(1, min(self.ng, len(self.past) + 1)):
            force = self.past[-j]
            for iy in range(ny):
                for ix in range(nx):
                    if force[iy, ix] != 0.0:
                        # receivers (ry, rx) see offset (ry - iy, rx - ix)
                        block = self.g[
                            j, ny - 1 - iy : 2 * ny - 1 - iy, nx - 1 - ix : 2 * nx - 1 - ix
                        ]
                        w += force[iy, ix] * block
        return self.dt * w


@numba.njit(cache=True)
def _near_sum(kernel_hat, block_buf, count, far, acc):  # pragma: no cover - compiled
    """acc = far + sum_{i=1..count} kernel_hat[i] * block_buf[count - i]: the far history of
    the coming step plus the lags inside the running block (buffer entry count - i holds the
    force spectrum of lag i). The plain form is ``np.einsum`` over the lags, as in the
    reference :meth:`SpectralHistory.history_plain`."""
    rows, cols = acc.shape
    for p in range(rows):
        for q in range(cols):
            acc[p, q] = far[p, q]
    for i in range(1, count + 1):
        kern = kernel_hat[i]
        buf = block_buf[count - i]
        for p in range(rows):
            for q in range(cols):
                acc[p, q] += kern[p, q] * buf[p, q]


def _fast_len(n: int) -> int:
    return scipy.fft.next_fast_len(int(n), real=True)


def _is_fast_length(n: int) -> bool:
    """n = 2^a, 3 2^a or 5 2^a: FFT lengths FFTW transforms fastest (324 = 2^2 3^4 measured
    ~30 % slower than 320 = 2^6 5)."""
    while n % 2 == 0:
        n //= 2
    return n in (1, 3, 5)


def default_block(ng: int) -> int:
    """Block length B of the partitioned convolution: near sqrt(2.5 Ng log2 Ng), which balances
    the direct in-block sum (B/2 lags per step) against the block FFT amortised over B steps,
    then moved (within a factor 2) to the nearest B whose time FFT length B + Ng - 1 is fast
    (:func:`_is_fast_length`; Ng = 256: B = 65 and length 320 rather than B = 72 and
    330 = 2 3 5 11, ~10 % faster per step as measured).

    Parameters
    ----------
    ng : int
        Green's function samples Ng.
    """
    if ng <= 2:
        return 1
    balanced = max(1, min(ng, int(round(math.sqrt(ng * math.log2(ng) * 2.5)))))
    # blocks within a factor 2 of the balance, B <= Ng, whose FFT length is fast
    blocks = [
        b
        for b in range(max(1, balanced // 2), min(ng, 2 * balanced) + 1)
        if _is_fast_length(b + ng - 1)
    ]
    return min(blocks, key=lambda b: abs(b - balanced)) if blocks else balanced


SUB_BLOCK = 4  # the engine's direct part: the older lags of 4 coming steps summed in one pass


def partitioned_cost(
    ng: int, shape: tuple[int, int], block: int, sub: int = SUB_BLOCK, rows: int | None = None
) -> dict:
    """Operation count per time step (amortised) of :class:`PartitionedHistory` and the
    compiled engine's history: partition length L, K = ceil(Ng / L) partitions, the direct
    part in sub-blocks of S steps.

    Counted per spectral point P of the padded grid:

    - the direct part, the lags inside the running block ((L - 1) / 2 a step on average, a
      real kernel spectrum times a complex force spectrum: 4 flops each). A step sums the lags
      of its own sub-block (on average (S - 1) / 2: 24 bytes each, the kernel's 8 and the
      force spectrum's 16); once per sub-block, the older lags of its S steps are summed into
      their far rows in one pass (the engine's ``_presum``): each source spectrum (16 bytes)
      and kernel lag (8) read once for the S targets, each target read and written (32);
    - per finished block one forward and one inverse complex FFT of length 2L (5 n log2 n
      flops each, 3 passes of 16 n bytes each) and the delay line (K complex multiply-adds
      per bin: 8 flops, the stored block spectrum read, 16 bytes, and Q: real kernel spectra
      make Q Hermitian in time, and one read of ``Q_m[n]`` serves the bins n and 2L - n,
      8 bytes per multiply-add), divided by L;
    - the two real 2-D FFTs per step (the r2c of the forces, the c2r of the history), as row
      and column passes: with ``rows`` the row passes cover only that many rows of the
      padded grid (the engine's element block: the other rows are zero on input, unused on
      output), else all.

    The counts are those of a symmetric kernel (real spectra), as the bench cases. Returns a
    dict with ``flops``, ``bytes`` and the parts.

    Parameters
    ----------
    ng : int
        Green's function samples Ng.
    shape : (ny, nx)
        Element grid.
    block : int
        Partition length L.
    sub : int
        Sub-block S of the direct part.
    rows : int or None
        Rows of the padded grid the 2-D FFTs' row passes cover (None: all).
    """
    ny, nx = shape
    length = int(block)
    sub = max(1, int(sub))
    parts = -(-ng // length)
    py, px = _fast_len(2 * ny - 1), _fast_len(2 * nx - 1)
    nspec = py * (px // 2 + 1)
    n = 2 * length
    cover = py if rows is None else min(py, int(rows))
    # a real FFT of n points 2.5 n log2 n flops, a complex one 5 n log2 n: row passes over
    # ``cover`` rows of px points, column passes over the px // 2 + 1 complex columns
    fft2 = 2.5 * cover * px * math.log2(px) + 5.0 * (px // 2 + 1) * py * math.log2(py)
    near = 4.0 * nspec * (length - 1) / 2.0
    own = sum(c % sub for c in range(length)) / length  # lags a step sums itself
    presum = 0.0  # bytes per block of the older lags' passes
    for first in range(sub, length, sub):
        targets = min(sub, length - first)
        presum += 16.0 * first + 8.0 * (first + targets - 1) + 32.0 * targets
    bytes_near = (24.0 * own + presum / length) * nspec
    fft_t = 2 * 5.0 * n * math.log2(n) * nspec / length
    delay = 8.0 * n * parts * nspec / length
    bytes_far = (2 * 3 * 16.0 * n + 24.0 * n * parts + 16.0 * n) * nspec / length
    return {
        "flops": 2 * fft2 + near + fft_t + delay,
        "bytes": bytes_near + bytes_far + 4 * 8.0 * cover * px + 3 * 16.0 * nspec,
        "flops_fft2": 2 * fft2,
        "flops_near": near,
        "flops_fft_time": fft_t,
        "flops_delay_line": delay,
        "bytes_near": bytes_near,
        "bytes_far": bytes_far,
        "block": length,
        "sub_block": sub,
        "pad": (py, px),
    }


def default_partition(ng: int) -> int:
    """Partition length L of the uniformly partitioned history: the shortest power of two up
    to Ng whose counted cost per step (:func:`partitioned_cost`, flops plus bytes, the
    machine's measured flop rate and L2/L3 bandwidth being of one order here) is within 10 %
    of the least. The margin is the count's precision: it does not see the caches (at 20 x 20
    the history's arrays stay in L2/L3; a time FFT of 2L points over a chunk of 2,048 points
    leaves L2 from L = 64 on). With the direct part in sub-blocks, Ng = 256 counts 1,078
    (L = 64) against 1,151 (L = 32) per point, and L = 64 measured no faster at 150 x 100
    (2.27-2.42 against 2.29-2.44 ms of history a step in isolation) and slower at 20 x 20
    (50-54 against 48 us): Ng = 256 gives L = 32 (K = 8 partitions), half the memory of the
    running block's spectra and kernel.

    Parameters
    ----------
    ng : int
        Green's function samples Ng.
    """
    if ng <= 2:
        return 1
    candidates = [2**a for a in range(0, int(math.log2(ng)) + 1)]

    def cost(length: int) -> float:
        c = partitioned_cost(ng, (1, 1), length)
        return c["flops"] - c["flops_fft2"] + c["bytes"]

    least = min(cost(length) for length in candidates)
    return min(length for length in candidates if cost(length) <= 1.1 * least)


class PartitionedHistory:
    """The history of the compiled engine in readable numpy: a uniformly partitioned
    convolution in time (partition length L) with a direct part, per spatial frequency of the
    zero-padded grid; the interface of :class:`DenseHistory`.

    With ``h[l]`` the lag-l kernel spectrum (``h[0] = 0``: the instantaneous part is not
    history) and ``x[s]`` the force spectrum of step s, step N = b L + c of block b gets
    ``sum_{i=1..c} h[i] x[N - i]`` (its own block, directly) plus the far part from all
    finished blocks, the last L outputs of ``IFFT_2L(sum_{m=1..K} A_{b-m} Q_m)`` with
    ``A_j = FFT_2L([x_j, 0])`` the stored block spectra (the frequency-domain delay line) and
    ``Q_m = H_{m-1} + (-1)^n H_m``, ``H_i = FFT_2L([h[iL .. iL + L - 1], 0])`` (overlap-save:
    the pair ``[x_{j-1}, x_j]`` of the classic scheme is ``A_{j-1} + (-1)^n A_j``, so each block
    is transformed once). The cost per step (:func:`partitioned_cost`) grows with Ng only
    through the K = Ng / L multiply-adds of the delay line.

    Parameters
    ----------
    g : ndarray (Ng, 2 ny - 1, 2 nx - 1)
        Discrete Green's functions [m N-1 s-1] on centred offsets.
    dt : float
        Time step [s].
    shape : (ny, nx)
        Element grid.
    block : int or None
        Partition length L (default :func:`default_partition`).
    """

    def __init__(self, g: np.ndarray, dt: float, shape: tuple[int, int], block: int | None = None):
        g = np.asarray(g, dtype=float)
        self.ng, self.ny, self.nx = check_kernel(g, shape)
        self.block = int(block or default_partition(self.ng))
        if not 1 <= self.block <= max(1, self.ng):
            raise ValueError(f"block = {self.block} must lie in 1..Ng = {self.ng}")
        ny, nx, length = self.ny, self.nx, self.block
        self.pad = (_fast_len(2 * ny - 1), _fast_len(2 * nx - 1))
        py, px = self.pad
        self.parts = -(-self.ng // length)
        oy = np.arange(-(ny - 1), ny) % py
        ox = np.arange(-(nx - 1), nx) % px
        lags = np.zeros((self.parts * length, py, px))
        lags[1 : self.ng][:, oy[:, None], ox[None, :]] = dt * g[1:]
        h = np.fft.rfft2(lags)  # (K L, py, px // 2 + 1)
        self.near = h[:length]
        padded = np.zeros((self.parts + 1, 2 * length) + h.shape[1:], dtype=complex)
        padded[: self.parts, :length] = h.reshape((self.parts, length) + h.shape[1:])
        big_h = np.fft.fft(padded, axis=1)
        sign = (-1.0) ** np.arange(2 * length)
        self.q = big_h[:-1] + sign[None, :, None, None] * big_h[1:]
        self.reset()

    def reset(self) -> None:
        """Forget all pushed forces."""
        shape = (2 * self.block,) + self.near.shape[1:]
        self.delay = [np.zeros(shape, dtype=complex) for _ in range(self.parts)]  # A_{b-1}, ...
        self.current: list[np.ndarray] = []  # spectra of the running block
        self.far = np.zeros((self.block,) + self.near.shape[1:], dtype=complex)

    def spawn(self) -> PartitionedHistory:
        """A new, empty history of the same kernel, grid, time step and partition (the kernel
        spectra ``near`` and ``q`` are shared, the state is the new history's own).

        Returns
        -------
        PartitionedHistory
            A history with no pushed forces.
        """
        twin = object.__new__(PartitionedHistory)
        twin.__dict__.update(self.__dict__)
        twin.reset()
        return twin

    def _spectrum(self, force: np.ndarray) -> np.ndarray:
        return np.fft.rfft2(np.reshape(force, (self.ny, self.nx)), s=self.pad)

    def fill(self, force: np.ndarray) -> None:
        """Forget the past and take ``force`` [N] (ny, nx) as having acted at every earlier step.

        Parameters
        ----------
        force : ndarray (ny, nx)
            Forces [N].
        """
        self.reset()
        x = self._spectrum(force)
        for _ in range(self.parts):
            self.current = [x] * self.block
            self._flush()

    def push(self, force: np.ndarray) -> None:
        """Record the solved force [N] (ny, nx) of the step just finished.

        Parameters
        ----------
        force : ndarray (ny, nx)
            Forces [N].
        """
        self.current.append(self._spectrum(force))
        if len(self.current) == self.block:
            self._flush()

    def _flush(self) -> None:
        """The running block into the delay line; the far part of the next block."""
        window = np.zeros_like(self.delay[0])
        window[: self.block] = np.array(self.current)
        self.delay = [np.fft.fft(window, axis=0)] + self.delay[:-1]
        total = sum(a * q for a, q in zip(self.delay, self.q, strict=True))
        self.far = np.fft.ifft(total, axis=0)[self.block :]
        self.current = []

    def history(self) -> np.ndarray:
        """w_old [m] (ny, nx) of the coming step from the forces pushed so far (eq. 29)."""
        c = len(self.current)
        acc = self.far[c].copy()
        for j in range(c):  # the block's own forces, the oldest first (as the engine adds them)
            acc += self.near[c - j] * self.current[j]
        return np.fft.irfft2(acc, s=self.pad)[: self.ny, : self.nx]


class SpectralHistory:
    """Fast history term with the same interface as :class:`DenseHistory`.

    Forces are transformed once per step by a real 2-D FFT on a grid padded to at least
    (2 ny - 1, 2 nx - 1) so that the circular convolution equals the linear one on the window.
    In time, a block of ``block`` steps is kept as spectra; the lags within the running block are
    summed directly, and when a block is complete it is convolved with the whole kernel by an FFT
    along time (length >= block + Ng - 1, no wrap-around) and added to a ring buffer holding the
    history of the next Ng steps. ``block=1`` makes every step a block (pure FFT-in-time);
    ``block=Ng`` is the direct spectral sum over the lags of the current block.
    """

    def __init__(
        self,
        g: np.ndarray,
        dt: float,
        shape: tuple[int, int],
        block: int | None = None,
        threads: int = 1,
    ):
        g = np.asarray(g, dtype=float)
        self.ng, self.ny, self.nx = check_kernel(g, shape)
        self.dt = float(dt)
        self.block = int(block or default_block(self.ng))
        if not 1 <= self.block <= max(1, self.ng):
            raise ValueError(f"block = {self.block} must lie in 1..Ng = {self.ng}")
        ny, nx = self.ny, self.nx
        self.pad = (_fast_len(2 * ny - 1), _fast_len(2 * nx - 1))
        py, px = self.pad
        pxr = px // 2 + 1
        # pyfftw plans, made once: force grid -> spectrum, spectrum -> displacement grid.
        self._real = pyfftw.empty_aligned((py, px), dtype="float64")
        self._spec = pyfftw.empty_aligned((py, pxr), dtype="complex128")
        self._fwd = pyfftw.FFTW(
            self._real, self._spec, axes=(0, 1), flags=_FFTW_FLAGS, threads=threads
        )
        self._inv = pyfftw.FFTW(
            self._spec,
            self._real,
            axes=(0, 1),
            direction="FFTW_BACKWARD",
            flags=_FFTW_FLAGS,
            threads=threads,
        )
        # Kernel spectra, offset (oy, ox) stored at (oy mod py, ox mod px), scaled by dt; one lag
        # at a time through the plan, so that no (Ng, py, px) real copy of g is made.
        oy = np.arange(-(ny - 1), ny) % py
        ox = np.arange(-(nx - 1), nx) % px
        self.kernel_hat = np.empty((self.ng, py, pxr), dtype=complex)
        for j in range(self.ng):
            self._real[:] = 0.0
            self._real[oy[:, None], ox[None, :]] = g[j]
            self._fwd.execute()
            self.kernel_hat[j] = self._spec * self.dt
        # Time FFT of the kernel for the block convolution (in row chunks: bounded temporaries).
        self.nfft = scipy.fft.next_fast_len(self.block + self.ng - 1)
        self._chunk = max(1, int(_CHUNK_BYTES // (16 * self.nfft * pxr)))
        self.kernel_hat_t = np.empty((self.nfft, py, pxr), dtype=complex)
        for rows in self._row_chunks():
            self.kernel_hat_t[:, rows] = scipy.fft.fft(
                self.kernel_hat[:, rows], n=self.nfft, axis=0
            ) * (1.0 / self.nfft)  # the normalisation of the inverse time transform
        self.threads = threads
        self._plans: dict[int, tuple] = {}
        for rows in self._row_chunks():  # plan now, not in the first flush mid-run
            self._time_plans(rows.stop - rows.start)
        self.ring_len = self.ng + self.block
        self._block_buf = np.zeros((self.block, py, pxr), dtype=complex)
        self._far = np.zeros((self.ring_len, py, pxr), dtype=complex)
        self._acc = np.zeros((py, pxr), dtype=complex)
        self.reset()

    def reset(self) -> None:
        """Forget all pushed forces."""
        self.steps = 0
        self._count = 0  # forces in the running block
        self._block_buf[:] = 0.0
        self._far[:] = 0.0

    def spawn(self) -> SpectralHistory:
        """A new, empty history of the same kernel, grid, time step and block.

        The kernel spectra (``kernel_hat``, ``kernel_hat_t``: the costly part, made once) and the
        FFT plans with their scratch buffers are shared; the state (the running block, the ring of
        future history, the accumulator) is the new history's own. Histories spawned from one
        another may be used in turn from one thread (the shared scratch holds nothing between
        calls), e.g. the segments of a moving window (:mod:`tyreroad.contact.solver.rolling`).

        Returns
        -------
        SpectralHistory
            A history with no pushed forces.
        """
        twin = object.__new__(SpectralHistory)
        twin.__dict__.update(self.__dict__)  # shared kernel spectra, plans, scratch, sizes
        twin._block_buf = np.zeros_like(self._block_buf)
        twin._far = np.zeros_like(self._far)
        twin._acc = np.zeros_like(self._acc)
        twin.reset()
        return twin

    def _transform(self, force: np.ndarray) -> np.ndarray:
        self._real[:] = 0.0
        self._real[: self.ny, : self.nx] = np.reshape(force, (self.ny, self.nx))
        self._fwd.execute()
        return self._spec

    def fill(self, force: np.ndarray) -> None:
        """Forget the past and take ``force`` [N] (ny, nx) as having acted at every earlier step
        (a system at rest under a constant load): the far history of the coming step N + t is
        sum_{j > t} G_hat[j] F_hat, a reversed cumulative sum of the kernel.

        Parameters
        ----------
        force : ndarray (ny, nx)
            Forces [N].
        """
        self.reset()
        spec = self._transform(force).copy()
        tail = np.zeros_like(spec)  # sum_{j > t} G_hat[j], accumulated from the last lag down
        for t in range(self.ng - 2, -1, -1):
            tail += self.kernel_hat[t + 1]
            np.multiply(tail, spec, out=self._far[t])

    def push(self, force: np.ndarray) -> None:
        """Record the solved force [N] (ny, nx) of the step just finished.

        Parameters
        ----------
        force : ndarray (ny, nx)
            Forces [N].
        """
        self._real[:] = 0.0
        self._real[: self.ny, : self.nx] = np.reshape(force, (self.ny, self.nx))
        self._fwd.execute()
        self._block_buf[self._count] = self._spec
        # the far history of this step has been used; its slot now serves step + ring_len
        self._far[self.steps % self.ring_len] = 0.0
        self._count += 1
        self.steps += 1
        if self._count == self.block:
            self._flush()

    def _flush(self) -> None:
        """Convolve the finished block with the whole kernel and add it to the future history."""
        start = self.steps - self.block
        if self.ng > 1:
            # output t of the block convolution is step start + t; steps >= start + block are
            # future: t = block .. block + Ng - 2 go to the ring from slot (start + block) on
            first = (start + self.block) % self.ring_len
            split = min(self.ng - 1, self.ring_len - first)  # the ring wraps after this many
            for rows in self._row_chunks():
                fwd, inv = self._time_plans(rows.stop - rows.start)
                buf = fwd.input_array
                buf[: self.block] = self._block_buf[:, rows]
                buf[self.block :] = 0.0
                fwd.execute()  # in place
                buf *= self.kernel_hat_t[:, rows]  # holds the 1/nfft of the inverse transform
                inv.execute()
                conv = buf[self.block : self.block + self.ng - 1]
                self._far[first : first + split, rows] += conv[:split]
                self._far[: self.ng - 1 - split, rows] += conv[split:]
        self._count = 0

    def _flush_plain(self) -> None:
        """:meth:`_flush` by scipy.fft and index arrays (the reference)."""
        start = self.steps - self.block
        if self.ng > 1:
            t = np.arange(self.block, self.block + self.ng - 1)
            slots = (start + t) % self.ring_len
            for rows in self._row_chunks():
                spectrum = scipy.fft.fft(self._block_buf[:, rows], n=self.nfft, axis=0)
                spectrum *= self.kernel_hat_t[:, rows] * self.nfft
                conv = scipy.fft.ifft(spectrum, axis=0, overwrite_x=True)
                self._far[slots, rows] += conv[t]
        self._count = 0

    def _time_plans(self, rows: int) -> tuple:
        """In-place pyfftw plans (forward, backward, unnormalised) along time of a (nfft, rows,
        px // 2 + 1) block, made once per chunk height."""
        if rows not in self._plans:
            buf = pyfftw.empty_aligned((self.nfft, rows, self.pad[1] // 2 + 1), dtype="complex128")
            self._plans[rows] = (
                pyfftw.FFTW(buf, buf, axes=(0,), flags=_FFTW_TIME_FLAGS, threads=self.threads),
                pyfftw.FFTW(
                    buf,
                    buf,
                    axes=(0,),
                    direction="FFTW_BACKWARD",
                    flags=_FFTW_TIME_FLAGS,
                    threads=self.threads,
                ),
            )
        return self._plans[rows]

    def _row_chunks(self) -> list[slice]:
        py = self.pad[0]
        return [slice(i, min(i + self._chunk, py)) for i in range(0, py, self._chunk)]

    def history(self) -> np.ndarray:
        """w_old [m] (ny, nx) of the coming step from the forces pushed so far (eq. 29)."""
        _near_sum(
            self.kernel_hat,
            self._block_buf,
            self._count,
            self._far[self.steps % self.ring_len],
            self._spec,
        )
        return self._to_grid()

    def history_plain(self) -> np.ndarray:
        """:meth:`history` with the in-block lags summed by numpy (the reference)."""
        acc = self._acc
        np.copyto(acc, self._far[self.steps % self.ring_len])
        c = self._count
        if c:
            # lags 1..c inside the running block: buffer entry c - i holds the force of lag i
            acc += np.einsum(
                "ijk,ijk->jk", self.kernel_hat[1 : c + 1], self._block_buf[c - 1 :: -1][:c]
            )
        self._spec[:] = acc
        return self._to_grid()

    def _to_grid(self) -> np.ndarray:
        self._inv.execute()
        # pyfftw's backward transform is unnormalised
        return self._real[: self.ny, : self.nx] / (self.pad[0] * self.pad[1])


def spectral_cost(ng: int, shape: tuple[int, int], block: int | None = None) -> dict:
    """Operation count per time step of :class:`SpectralHistory` (amortised).

    Counts real floating-point operations (a complex multiply-add is 8, an FFT of n complex
    points 5 n log2 n, a real FFT half that) and the bytes of kernel and state streamed from
    memory per step (complex128: 16 bytes). Returns a dict with ``flops``, ``bytes`` and the
    parts.

    Parameters
    ----------
    ng : int
        Green's function samples Ng.
    shape : (ny, nx)
        Element grid.
    block : int or None
        Block length (default :func:`default_block`).
    """
    ny, nx = shape
    block = int(block or default_block(ng))
    py, px = _fast_len(2 * ny - 1), _fast_len(2 * nx - 1)
    nspec = py * (px // 2 + 1)
    nfft = scipy.fft.next_fast_len(block + ng - 1)
    fft2 = 2.5 * py * px * math.log2(py * px)  # one real 2-D FFT
    near = 8.0 * nspec * (block - 1) / 2.0  # average lags inside the running block
    far = (2 * 5.0 * nfft * math.log2(nfft) + 6.0 * nfft + 2.0 * (ng - 1)) * nspec / block
    flops = 2 * fft2 + near + far
    bytes_near = 2 * 16.0 * nspec * (block - 1) / 2.0
    bytes_far = 16.0 * nspec * (3 * nfft + 2 * (ng - 1)) / block
    return {
        "flops": flops,
        "bytes": bytes_near + bytes_far + 4 * 8.0 * py * px,
        "flops_fft2": 2 * fft2,
        "flops_near": near,
        "flops_far": far,
        "block": block,
        "pad": (py, px),
    }


def ring_cost(ng: int, shape: tuple[int, int]) -> dict:
    """Operation count per step of the simpler alternative, a ring buffer of past force spectra
    with sum_j G_hat[j] F_hat[N-j] every step (for comparison in the bench).

    Parameters
    ----------
    ng : int
        Green's function samples Ng.
    shape : (ny, nx)
        Element grid.
    """
    ny, nx = shape
    py, px = _fast_len(2 * ny - 1), _fast_len(2 * nx - 1)
    nspec = py * (px // 2 + 1)
    flops = 8.0 * nspec * (ng - 1) + 5.0 * py * px * math.log2(py * px)
    return {"flops": flops, "bytes": 2 * 16.0 * nspec * (ng - 1)}


def make_history(kind: str, g: np.ndarray, dt: float, shape: tuple[int, int], **kwargs):
    """``"dense"`` (reference) or ``"spectral"`` (fast) history kernel.

    Parameters
    ----------
    kind : str
        'dense', 'spectral' or 'partitioned'.
    g : ndarray (Ng, 2 ny - 1, 2 nx - 1)
        Green's functions [m N-1 s-1].
    dt : float
        Time step [s].
    shape : (ny, nx)
        Element grid.
    **kwargs
        Options of :class:`SpectralHistory` (``block``, ``threads``).
    """
    if kind == "dense":
        return DenseHistory(g, dt, shape)
    if kind == "spectral":
        return SpectralHistory(g, dt, shape, **kwargs)
    if kind == "partitioned":
        return PartitionedHistory(g, dt, shape, **kwargs)
    raise ValueError(f"unknown history kernel {kind!r}: use 'dense', 'spectral' or 'partitioned'")

"""Interfacial laws F(zeta), k(zeta) as the solver evaluates them: analytic test laws, tabulated
laws, and the springs.nc laws of every element (table or polynomial representation).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol

import numba
import numpy as np
import xarray as xr

from tyreroad.errors import InputError


# --- interfacial laws -------------------------------------------------------------------------
class SpringLaw(Protocol):
    """What the solver needs of the interfacial springs (``contact.springs.SpringLaws``)."""

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force [N] and stiffness [N m-1] at ``compression`` [m] of flat elements ``index``;
        zero for compression <= 0."""
        ...


@dataclass(frozen=True)
class LinearSprings:
    """F = k zeta for zeta > 0. ``stiffness`` [N m-1]: a scalar or one value per element."""

    stiffness: float | np.ndarray

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        stiffness = np.asarray(self.stiffness, float)
        k = stiffness[index] if stiffness.ndim else np.full(np.shape(compression), float(stiffness))
        k = np.where(compression > 0, k, 0.0)
        return k * np.maximum(compression, 0.0), k


@dataclass(frozen=True)
class PowerLawSprings:
    """F = c zeta^p for zeta > 0 (p = 1.5: Hertzian asperities). ``coefficient`` c [N m^-p]."""

    coefficient: float
    exponent: float = 1.5

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.maximum(compression, 0.0)
        force = self.coefficient * z**self.exponent
        stiffness = self.exponent * self.coefficient * z ** (self.exponent - 1.0)
        return force, np.where(compression > 0, stiffness, 0.0)


def evaluate_law(
    law: SpringLaw, compression: np.ndarray, index: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Force [N] and stiffness [N m-1] of all elements; the law is asked only where zeta > 0."""
    touching = compression > 0
    evaluate = law.evaluate_compiled if isinstance(law, TabulatedSprings) else law.evaluate
    if touching.all():  # the law returns zeros where zeta <= 0 itself; skip the masking
        force, stiffness = evaluate(compression, index)
        return np.asarray(force, float), np.asarray(stiffness, float)
    force = np.zeros_like(compression)
    stiffness = np.zeros_like(compression)
    if touching.any():
        f, k = evaluate(compression[touching], index[touching])
        force[touching] = f
        stiffness[touching] = k
    return force, stiffness


@dataclass(frozen=True)
class TabulatedSprings:
    """Interfacial laws as tables, the ``table`` representation of springs.nc: for element e the
    stiffness is linear between the compressions ``compression[e, 0] = 0 < compression[e, 1] <
    ...`` [m], the force [N] its integral (``force[e, j]`` at the samples); beyond the last sample
    the linear continuation with the last stiffness; zero for zeta <= 0. ``evaluate`` is the
    plain version, :func:`_table_law` its compiled twin (same formula, tested against it).
    ``saturation`` (M,) [m]: compression at which an element saturates (z_max - z_min)."""

    compression: np.ndarray
    force: np.ndarray
    stiffness: np.ndarray
    saturation: np.ndarray | None = None

    @classmethod
    def from_law(
        cls, law: SpringLaw, size: int, end: float | np.ndarray, samples: int = 256
    ) -> TabulatedSprings:
        """Tabulate ``law`` on ``samples`` compressions from 0 to ``end`` [m] for ``size``
        elements; the force is re-integrated from the sampled stiffness (exact for the table)."""
        ends = np.broadcast_to(np.asarray(end, float), (size,))
        comp = ends[:, None] * np.linspace(0.0, 1.0, samples)[None, :]
        index = np.repeat(np.arange(size), samples)
        _, k = law.evaluate(np.maximum(comp.ravel(), 1e-300), index)
        k = k.reshape(size, samples)
        force = np.concatenate(
            [np.zeros((size, 1)), np.cumsum(0.5 * (k[:, 1:] + k[:, :-1]) * np.diff(comp), 1)], 1
        )
        return cls(comp, force, k)

    @classmethod
    def from_springs(cls, laws) -> TabulatedSprings | None:
        """The tables of a ``contact.springs.SpringLaws`` in its ``table`` representation, or
        None for another representation."""
        if getattr(laws, "representation", None) != "table":
            return None
        return cls(
            np.ascontiguousarray(laws.compression, float),
            np.ascontiguousarray(laws.force, float),
            np.ascontiguousarray(laws.stiffness, float),
            getattr(laws, "saturation", None),
        )

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.asarray(compression, float)
        comp, n = self.compression[index], self.compression.shape[1]
        j = np.clip(np.sum(comp <= z[:, None], axis=1) - 1, 0, n - 2)
        rows = np.arange(z.size)
        z0, z1 = comp[rows, j], comp[rows, j + 1]
        k0, k1 = self.stiffness[index, j], self.stiffness[index, j + 1]
        dz = z1 - z0
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(np.where(dz > 0, (z - z0) / dz, 0.0), 0.0, 1.0)
        k = k0 + (k1 - k0) * t
        f = self.force[index, j] + dz * t * (k0 + 0.5 * (k1 - k0) * t)
        end = comp[:, -1]
        beyond = z > end
        k_end = self.stiffness[index, -1]
        f = np.where(beyond, self.force[index, -1] + k_end * (z - end), f)
        k = np.where(beyond, k_end, k)
        off = z <= 0
        return np.where(off, 0.0, f), np.where(off, 0.0, k)

    def evaluate_compiled(
        self, compression: np.ndarray, index: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`evaluate` by :func:`_table_law_index` (equal to the last bit; ~50x faster for
        256-sample tables: a bisection instead of comparing with every sample)."""
        z = np.ascontiguousarray(compression, float)
        force, stiff = np.empty_like(z), np.empty_like(z)
        _table_law_index(
            self.compression, self.force, self.stiffness, z, np.asarray(index), force, stiff
        )
        return force, stiff


@numba.njit(cache=True, inline="always")
def _bisect(comp, e, z):  # pragma: no cover - compiled
    """The table interval of element e holding z: the largest j <= n - 2 with comp[e, j] <= z."""
    lo, hi = 0, comp.shape[1] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if comp[e, mid] <= z:
            lo = mid
        else:
            hi = mid
    return lo


@numba.njit(cache=True, inline="always")
def _table_value(comp, force_tab, stiff_tab, e, z, lo):  # pragma: no cover - compiled
    """(F, k) of element e's table law at compression z, z in interval lo: 0 for z <= 0, linear
    beyond the table's end, else k linear in the interval and F its exact integral."""
    n = comp.shape[1]
    if z <= 0.0:
        return 0.0, 0.0
    if z > comp[e, n - 1]:
        return force_tab[e, n - 1] + stiff_tab[e, n - 1] * (z - comp[e, n - 1]), stiff_tab[e, n - 1]
    hi = lo + 1
    dz = comp[e, hi] - comp[e, lo]
    t = min(max((z - comp[e, lo]) / dz, 0.0), 1.0) if dz > 0 else 0.0
    k0, k1 = stiff_tab[e, lo], stiff_tab[e, hi]
    return force_tab[e, lo] + dz * t * (k0 + 0.5 * (k1 - k0) * t), k0 + (k1 - k0) * t


@numba.njit(cache=True)
def _table_law(comp, force_tab, stiff_tab, z, force, stiff):  # pragma: no cover - compiled
    """Compiled :meth:`TabulatedSprings.evaluate` for all elements (index = element)."""
    for e in range(z.size):
        force[e], stiff[e] = _table_value(
            comp, force_tab, stiff_tab, e, z[e], _bisect(comp, e, z[e])
        )


@numba.njit(cache=True)
def _table_law_index(comp, force_tab, stiff_tab, z, index, force, stiff):  # pragma: no cover
    """:meth:`TabulatedSprings.evaluate` compiled: the law of element ``index[i]`` at ``z[i]``,
    by bisection instead of counting the samples below z (the same interval, the same
    arithmetic: equal to the last bit, tested)."""
    for i in range(z.size):
        e = index[i]
        force[i], stiff[i] = _table_value(
            comp, force_tab, stiff_tab, e, z[i], _bisect(comp, e, z[i])
        )


@numba.njit(cache=True)
def _table_law_from(comp, force_tab, stiff_tab, z, force, stiff, interval):  # pragma: no cover
    """:func:`_table_law` with the interval search started at ``interval[e]``, the interval of
    element e at the previous call (updated in place). Compressions move little between
    iterations and steps, so a short walk replaces the binary search; it ends on the same
    interval (the largest j <= n - 2 with comp[e, j] <= z, the tables being increasing), hence
    the same values to the last bit."""
    n = comp.shape[1]
    for e in range(z.size):
        ze = z[e]
        lo = min(max(interval[e], 0), n - 2)
        if 0.0 < ze <= comp[e, n - 1]:
            while lo < n - 2 and comp[e, lo + 1] <= ze:
                lo += 1
            while lo > 0 and comp[e, lo] > ze:
                lo -= 1
            interval[e] = lo
        force[e], stiff[e] = _table_value(comp, force_tab, stiff_tab, e, ze, lo)


# BLAS dsymv for the compiled kernel, passed to it as an argument (a first-class function keeps
# the kernel cacheable): y = A x reading one triangle of a symmetric A, half the bytes of a
# general product (~11 us instead of ~18 us for M = 400 here; the chord loop is memory-bound;
# with 100 of 400 elements loaded the sum of their rows takes ~7 us).


# --- representations ----------
def table_force(compression: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """Force of the ``table`` representation at its own samples [N]: the integral of ``k``
    piecewise linear between samples (trapezoid sums) along the last axis."""
    dz = np.diff(compression, axis=-1)
    inc = 0.5 * dz * (stiffness[..., 1:] + stiffness[..., :-1])
    return np.concatenate([np.zeros(compression.shape[:-1] + (1,)), np.cumsum(inc, -1)], -1)


def fit_polynomial(compression: np.ndarray, stiffness: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares polynomial of ``k`` in ``s = zeta / zeta_end`` per row [N m-1]:
    coefficients (n_el, degree + 1), ``k = sum_n c_n s^n`` (paper sec. 2.6)."""
    s = compression / compression[:, -1:]
    coef = np.empty((compression.shape[0], degree + 1))
    # same s for all rows when the compression grids are similar: one pseudo-inverse
    if np.allclose(s, s[:1]):
        v = np.vander(s[0], degree + 1, increasing=True)
        coef[:] = np.linalg.lstsq(v, stiffness.T, rcond=None)[0].T
    else:
        for e in range(s.shape[0]):
            v = np.vander(s[e], degree + 1, increasing=True)
            coef[e] = np.linalg.lstsq(v, stiffness[e], rcond=None)[0]
    return coef


def polynomial_law(coef: np.ndarray, s: np.ndarray, end: np.ndarray):
    """``(F, k)`` of the polynomial law: ``coef`` (n, degree + 1), ``s`` (n, P) normalised
    compressions, ``end`` (n, 1) = ``zeta_end`` [m]; ``F = zeta_end sum c_n s^{n+1}/(n+1)``."""
    degree = coef.shape[-1] - 1
    k = np.zeros_like(s)
    f = np.zeros_like(s)
    for n in range(degree, -1, -1):  # Horner
        c = coef[:, n, None]
        k = k * s + c
        f = f * s + c / (n + 1)
    return f * s * end, k


# --- evaluation for the solver ----------
@dataclass(frozen=True)
class SpringLaws:
    """Vectorised F(zeta), k(zeta) of all elements (flat index ``iy * nx + ix``).

    ``evaluate`` returns 0, 0 for compression <= 0; up to ``law_end`` the representation
    (``table``: the law samples; ``polynomial``: the fitted polynomial), beyond it the linear
    continuation ``F_end + k_end (zeta - law_end)``. ``saturation_compression`` is
    ``z_max - z_min`` per element [m]; ``saturation`` the compression from which an element
    counts as saturated: the end of its tabulated law, ``saturation_fraction`` of
    ``z_max - z_min``, beyond which the law is the linear continuation (solvers flag it).
    """

    compression: np.ndarray  # (n_el, M) law samples [m]
    force: np.ndarray  # (n_el, M) [N]
    stiffness: np.ndarray  # (n_el, M) [N m-1]
    saturation_compression: np.ndarray  # (n_el,) z_max - z_min [m]
    representation: str = "table"
    polynomial: np.ndarray | None = None  # (n_el, degree + 1) [N m-1]
    polynomial_end: np.ndarray | None = None  # (n_el,) [m]

    @classmethod
    def from_dataset(cls, ds: xr.Dataset, representation: str | None = None) -> SpringLaws:
        """The laws of a springs dataset, in its ``representation`` attribute unless given."""
        rep = representation or str(ds.attrs.get("representation", "table"))
        n_el = ds.sizes["y"] * ds.sizes["x"]

        def flat(name: str) -> np.ndarray:
            v = ds[name].transpose("y", "x", ...).values
            return np.ascontiguousarray(v.reshape(n_el, -1), dtype=float)

        if "saturation_compression" in ds:
            sat = flat("saturation_compression")[:, 0]
        else:
            sat = (flat("z_max") - flat("z_min"))[:, 0]
        poly = end = None
        if rep == "polynomial":
            if "law_polynomial" not in ds or "polynomial_end" not in ds:
                raise InputError(
                    "springs dataset has no law_polynomial for representation 'polynomial'",
                    "recreate springs.nc with this tyreroad version",
                )
            poly, end = flat("law_polynomial"), flat("polynomial_end")[:, 0]
        return cls(
            flat("law_compression"), flat("law_force"), flat("law_stiffness"), sat, rep, poly, end
        )

    @property
    def saturation(self) -> np.ndarray:
        """Compression [m] from which each element is (practically) saturated: the table end."""
        return self.compression[:, -1]

    @property
    def law_end(self) -> np.ndarray:
        """Compression [m] beyond which each law continues linearly."""
        if self.representation == "polynomial":
            return self.polynomial_end
        return self.compression[:, -1]

    @functools.cached_property
    def _end_values(self) -> tuple[np.ndarray, np.ndarray]:
        if self.representation == "polynomial":
            ones = np.ones((self.polynomial.shape[0], 1))
            f, k = polynomial_law(self.polynomial, ones, self.polynomial_end[:, None])
            return f[:, 0], k[:, 0]
        return self.force[:, -1], self.stiffness[:, -1]

    @functools.cached_property
    def _keys(self) -> np.ndarray:
        # rows offset by 2: one searchsorted finds each query's interval in its own row
        s = self.compression / self.compression[:, -1:]
        return (s + 2.0 * np.arange(s.shape[0])[:, None]).ravel()

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force [N] and stiffness [N m-1] at ``compression`` (M,) [m] of elements ``index``."""
        zeta = np.asarray(compression, dtype=float)
        idx = np.asarray(index, dtype=np.intp)
        end = self.law_end[idx]
        inside = np.clip(zeta, 0.0, end)
        if self.representation == "polynomial":
            f, k = polynomial_law(self.polynomial[idx], (inside / end)[:, None], end[:, None])
            f, k = f[:, 0], k[:, 0]
        else:
            f, k = self._table(inside, idx)
        f_end, k_end = self._end_values
        beyond = zeta > end
        f = np.where(beyond, f_end[idx] + k_end[idx] * (zeta - end), f)
        k = np.where(beyond, k_end[idx], k)
        off = zeta <= 0.0
        return np.where(off, 0.0, f), np.where(off, 0.0, k)

    def evaluate_reference(
        self, compression: np.ndarray, index: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Plain per-query version of :meth:`evaluate` (the readable reference)."""
        f = np.zeros(len(compression))
        k = np.zeros(len(compression))
        for q, (zeta, e) in enumerate(zip(compression, index, strict=True)):
            end = self.law_end[e]
            if zeta <= 0.0:
                continue
            if zeta > end:
                f_end, k_end = self.evaluate_reference(np.array([end]), np.array([e]))
                f[q], k[q] = f_end[0] + k_end[0] * (zeta - end), k_end[0]
            elif self.representation == "polynomial":
                s = zeta / end
                c = self.polynomial[e]
                k[q] = sum(c[n] * s**n for n in range(c.size))
                f[q] = end * sum(c[n] * s ** (n + 1) / (n + 1) for n in range(c.size))
            else:
                z, kk, ff = self.compression[e], self.stiffness[e], self.force[e]
                j = min(int(np.searchsorted(z, zeta, side="right")) - 1, z.size - 2)
                t = (zeta - z[j]) / (z[j + 1] - z[j])
                k[q] = kk[j] + (kk[j + 1] - kk[j]) * t
                f[q] = ff[j] + (z[j + 1] - z[j]) * t * (kk[j] + 0.5 * (kk[j + 1] - kk[j]) * t)
        return f, k

    def _table(self, zeta: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """k linear between law samples, F its exact integral (C1, convex)."""
        m = self.compression.shape[1]
        pos = np.searchsorted(self._keys, 2.0 * idx + zeta / self.compression[idx, -1], "right")
        j = np.clip(pos - idx * m - 1, 0, m - 2)
        z0 = self.compression[idx, j]
        dz = self.compression[idx, j + 1] - z0
        k0, k1 = self.stiffness[idx, j], self.stiffness[idx, j + 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(np.where(dz > 0, (zeta - z0) / dz, 0.0), 0.0, 1.0)
        k = k0 + (k1 - k0) * t
        f = self.force[idx, j] + dz * t * (k0 + 0.5 * (k1 - k0) * t)
        return f, k

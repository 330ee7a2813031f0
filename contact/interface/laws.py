"""Interfacial laws F(zeta), k(zeta) of the contact elements (Andersson & Kropp 2008, sec. 2.6).

One class owns the laws the solver evaluates: :class:`SpringLaws`, every element's law in one of
two representations, ``table`` (the stiffness linear between samples, the force its exact
integral: monotone and C1) or ``polynomial`` (the paper's fit of k in the normalised compression).
Both continue linearly beyond the end of the law and are zero for zeta <= 0. It is built from a
springs.nc dataset (:meth:`SpringLaws.from_dataset`) or by sampling an analytic law
(:meth:`SpringLaws.from_law`). There is one compiled evaluation, :func:`law_value` (numba), which
every solver path calls (static, time stepping, the Python Newton and the compiled engine), and
one plain reference, :meth:`SpringLaws.evaluate_reference`, that the tests hold it to.

The analytic laws :class:`LinearSprings` and :class:`PowerLawSprings` are a tiny protocol
(:class:`SpringLaw`: ``evaluate(compression, index)``) kept for closed-form tests and examples:
the Python solver paths evaluate them directly, and the compiled engine takes them after
:meth:`SpringLaws.from_law` has sampled them (exact for a linear law, whose stiffness is constant).

Module layout: public API (protocol, analytic laws, :class:`SpringLaws`), then the
representation helpers used by the springs stage, then the compiled kernels (section header
``compiled kernels``), which are numba functions on the arrays of :meth:`SpringLaws.arrays`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol

import numba
import numpy as np
import xarray as xr

from tyreroad.errors import InputError

TABLE, POLYNOMIAL = 0, 1  # representation codes of the compiled kernels


# --- public API: the protocol and the analytic test laws ----------------------------------------
class SpringLaw(Protocol):
    """What the solver needs of an interfacial law: force [N] and stiffness [N m-1] at
    ``compression`` [m] of flat elements ``index``; zero for compression <= 0."""

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force [N] and stiffness [N m-1] at ``compression`` (Q,) [m] of elements ``index``.

        Parameters
        ----------
        compression : ndarray (Q,)
            Spring compressions [m].
        index : ndarray (Q,) of int
            Flat element index of each query.
        """
        ...


@dataclass(frozen=True)
class LinearSprings:
    """F = k zeta for zeta > 0 (a closed-form test law).

    Parameters
    ----------
    stiffness : float or ndarray (M,)
        Spring stiffness [N m-1], one value or one per element.
    """

    stiffness: float | np.ndarray

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force [N] and stiffness [N m-1] at ``compression`` [m] of elements ``index``.

        Parameters
        ----------
        compression : ndarray (Q,)
            Spring compressions [m].
        index : ndarray (Q,) of int
            Flat element index of each query (selects a per-element stiffness).
        """
        stiffness = np.asarray(self.stiffness, float)
        k = stiffness[index] if stiffness.ndim else np.full(np.shape(compression), float(stiffness))
        k = np.where(compression > 0, k, 0.0)
        return k * np.maximum(compression, 0.0), k


@dataclass(frozen=True)
class PowerLawSprings:
    """F = c zeta^p for zeta > 0 (p = 1.5: Hertzian asperities; a closed-form test law).

    Parameters
    ----------
    coefficient : float
        c [N m^-p].
    exponent : float
        p [1].
    """

    coefficient: float
    exponent: float = 1.5

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force [N] and stiffness [N m-1] at ``compression`` [m].

        Parameters
        ----------
        compression : ndarray (Q,)
            Spring compressions [m].
        index : ndarray (Q,) of int
            Flat element index of each query (unused: one law for all elements).
        """
        z = np.maximum(compression, 0.0)
        force = self.coefficient * z**self.exponent
        stiffness = self.exponent * self.coefficient * z ** (self.exponent - 1.0)
        return force, np.where(compression > 0, stiffness, 0.0)


def evaluate_law(
    law: SpringLaw, compression: np.ndarray, index: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Force [N] and stiffness [N m-1] of elements ``index`` at ``compression`` [m]:
    :meth:`SpringLaws.evaluate` (the compiled evaluation), or an analytic law asked only where
    zeta > 0.

    Parameters
    ----------
    law : SpringLaw
        :class:`SpringLaws` or an analytic test law.
    compression : ndarray (Q,)
        Spring compressions [m].
    index : ndarray (Q,) of int
        Flat element index of each query.
    """
    if isinstance(law, SpringLaws):
        return law.evaluate(compression, index)
    touching = compression > 0
    if touching.all():  # the law returns zeros where zeta <= 0 itself; skip the masking
        force, stiffness = law.evaluate(compression, index)
        return np.asarray(force, float), np.asarray(stiffness, float)
    force = np.zeros_like(compression)
    stiffness = np.zeros_like(compression)
    if touching.any():
        f, k = law.evaluate(compression[touching], index[touching])
        force[touching] = f
        stiffness[touching] = k
    return force, stiffness


# --- public API: the laws of all elements -------------------------------------------------------
@dataclass(frozen=True)
class SpringLaws:
    """F(zeta), k(zeta) of all elements (flat index ``iy * nx + ix``), one representation.

    ``evaluate`` returns 0, 0 for compression <= 0; up to ``law_end`` the representation
    (``table``: k linear between the law samples, F its exact integral; ``polynomial``:
    ``k = sum_n c_n s^n``, ``F = law_end sum_n c_n s^(n+1) / (n+1)``, ``s = zeta / law_end``),
    beyond it the linear continuation ``F_end + k_end (zeta - law_end)``. An element whose
    road samples are all at one height (``z_max = z_min``) has a zero-length law: it is a flat
    punch whose table holds a single stiffness, continued linearly.

    Parameters
    ----------
    compression, force, stiffness : ndarray (M, S)
        Law samples: compressions [m] (increasing, from 0), forces [N], stiffnesses [N m-1].
    saturation_compression : ndarray (M,)
        ``z_max - z_min`` per element [m], where the layer under the element has no thickness
        left (k -> inf).
    representation : {'table', 'polynomial'}
    polynomial : ndarray (M, degree + 1) or None
        Coefficients c_n [N m-1] of the polynomial representation.
    polynomial_end : ndarray (M,) or None
        End of the polynomial's range [m].

    Notes
    -----
    ``saturation`` (the end of the samples, ``saturation_fraction`` of ``z_max - z_min`` in
    springs.nc) is where an element counts as saturated: from there on its law is the linear
    continuation only, and the solvers count (or refuse) such elements.
    """

    compression: np.ndarray
    force: np.ndarray
    stiffness: np.ndarray
    saturation_compression: np.ndarray
    representation: str = "table"
    polynomial: np.ndarray | None = None
    polynomial_end: np.ndarray | None = None

    def __post_init__(self):
        if self.representation not in ("table", "polynomial"):
            raise InputError(
                f"spring law representation {self.representation!r} is unknown",
                "use 'table' or 'polynomial'",
            )
        if self.representation == "polynomial" and (
            self.polynomial is None or self.polynomial_end is None
        ):
            raise InputError(
                "the polynomial representation needs its coefficients and range",
                "give polynomial and polynomial_end (springs.nc: law_polynomial, polynomial_end)",
            )

    @classmethod
    def from_dataset(cls, ds: xr.Dataset, representation: str | None = None) -> SpringLaws:
        """The laws of a springs dataset.

        Parameters
        ----------
        ds : xarray.Dataset
            A springs.nc dataset (``law_compression``, ``law_force``, ``law_stiffness``,
            ``z_max``, ``z_min``; ``law_polynomial`` and ``polynomial_end`` for polynomials).
        representation : {'table', 'polynomial'} or None
            Representation to evaluate; default the dataset's ``representation`` attribute.
        """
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

    @classmethod
    def from_law(
        cls,
        law: SpringLaw,
        size: int,
        end: float | np.ndarray,
        samples: int = 256,
        representation: str = "table",
        degree: int = 10,
    ) -> SpringLaws:
        """Sample an analytic ``law`` for ``size`` elements on ``samples`` compressions from 0 to
        ``end`` [m] (a scalar or one per element).

        The table's force is re-integrated from the sampled stiffness (so that it is exactly the
        integral of the table's k); ``representation='polynomial'`` also fits k by a polynomial
        of ``degree`` on the same range (:func:`fit_polynomial`). The saturation compression is
        taken as ``end`` (an analytic law has no layer thickness).

        Parameters
        ----------
        law : SpringLaw
            The analytic law to sample.
        size : int
            Number of elements M.
        end : float or ndarray (M,)
            Last sampled compression [m].
        samples : int
            Samples per element.
        representation : {'table', 'polynomial'}
        degree : int
            Polynomial degree (``representation='polynomial'``).
        """
        ends = np.array(np.broadcast_to(np.asarray(end, float), (size,)))
        comp = ends[:, None] * np.linspace(0.0, 1.0, samples)[None, :]
        index = np.repeat(np.arange(size), samples)
        # the stiffness at zeta = 0 as the limit from above (k(0+)), not the law's k(0) = 0
        _, k = law.evaluate(np.maximum(comp.ravel(), 1e-300), index)
        k = np.ascontiguousarray(np.reshape(k, (size, samples)), float)
        poly = fit_polynomial(comp, k, degree) if representation == "polynomial" else None
        return cls(
            comp,
            table_force(comp, k),
            k,
            ends.copy(),
            representation,
            poly,
            ends.copy() if poly is not None else None,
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
    def _arrays(self) -> tuple:
        kind = POLYNOMIAL if self.representation == "polynomial" else TABLE
        end = np.ascontiguousarray(self.law_end, float)
        if kind == POLYNOMIAL:
            coef = np.ascontiguousarray(self.polynomial, float)
            ones = np.ones((coef.shape[0], 1))
            f_end, k_end = polynomial_law(coef, ones, end[:, None])
            f_end, k_end = f_end[:, 0], k_end[:, 0]
        else:
            coef = np.zeros((end.size, 1))
            f_end, k_end = self.force[:, -1], self.stiffness[:, -1]
        return (
            kind,
            np.ascontiguousarray(self.compression, float),
            np.ascontiguousarray(self.force, float),
            np.ascontiguousarray(self.stiffness, float),
            coef,
            end,
            np.ascontiguousarray(f_end, float),
            np.ascontiguousarray(k_end, float),
        )

    def arrays(self) -> tuple:
        """The laws as the tuple the compiled kernels take: (representation code, compression,
        force, stiffness, polynomial coefficients, law end, force and stiffness at the end)."""
        return self._arrays

    def evaluate(self, compression: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force [N] and stiffness [N m-1] of elements ``index``, by the compiled sweep of
        :func:`law_value` (table intervals by bisection).

        Parameters
        ----------
        compression : ndarray (Q,)
            Spring compressions [m].
        index : int or ndarray (Q,) of int
            Flat element index of each query.
        """
        z = np.ascontiguousarray(compression, dtype=float).ravel()
        idx = np.array(np.broadcast_to(index, z.shape), dtype=np.int64)
        force, stiff = np.empty_like(z), np.empty_like(z)
        _evaluate_index(self._arrays, z, idx, force, stiff)
        return force, stiff

    def evaluate_reference(
        self, compression: np.ndarray, index: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Plain per-query version of :meth:`evaluate` (the readable reference): the same
        formulas, the table interval found by ``searchsorted``.

        Parameters
        ----------
        compression : ndarray (Q,)
            Spring compressions [m].
        index : ndarray (Q,) of int
            Flat element index of each query.
        """
        f = np.zeros(len(compression))
        k = np.zeros(len(compression))
        kind, _, _, _, coef, ends, f_ends, k_ends = self._arrays
        for q, (zeta, e) in enumerate(zip(compression, index, strict=True)):
            zeta, end = float(zeta), float(ends[e])
            if zeta <= 0.0:
                continue
            if zeta > end:
                f[q], k[q] = f_ends[e] + k_ends[e] * (zeta - end), k_ends[e]
            elif kind == POLYNOMIAL:
                s = zeta / end
                kk = ff = 0.0
                for n in range(coef.shape[1] - 1, -1, -1):  # Horner, highest power first
                    kk = kk * s + coef[e, n]
                    ff = ff * s + coef[e, n] / (n + 1)
                f[q], k[q] = ff * s * end, kk
            else:
                z, kk, ff = self.compression[e], self.stiffness[e], self.force[e]
                j = min(max(int(np.searchsorted(z, zeta, side="right")) - 1, 0), z.size - 2)
                dz = z[j + 1] - z[j]
                t = min(max((zeta - z[j]) / dz, 0.0), 1.0) if dz > 0 else 0.0
                k[q] = kk[j] + (kk[j + 1] - kk[j]) * t
                f[q] = ff[j] + dz * t * (kk[j] + 0.5 * (kk[j + 1] - kk[j]) * t)
        return f, k


# --- representations ----------
def table_force(compression: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """Force of the ``table`` representation at its own samples [N]: the integral of ``k``
    piecewise linear between samples (trapezoid sums) along the last axis.

    Parameters
    ----------
    compression : ndarray (..., S)
        Increasing law samples [m].
    stiffness : ndarray (..., S)
        Stiffness at the samples [N m-1].
    """
    dz = np.diff(compression, axis=-1)
    inc = 0.5 * dz * (stiffness[..., 1:] + stiffness[..., :-1])
    return np.concatenate([np.zeros(compression.shape[:-1] + (1,)), np.cumsum(inc, -1)], -1)


def fit_polynomial(compression: np.ndarray, stiffness: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares polynomial of ``k`` in ``s = zeta / zeta_end`` per row [N m-1]:
    coefficients (n_el, degree + 1), ``k = sum_n c_n s^n`` (paper sec. 2.6).

    Parameters
    ----------
    compression : ndarray (n_el, S)
        Law samples [m]; the last of each row is ``zeta_end``.
    stiffness : ndarray (n_el, S)
        Stiffness at the samples [N m-1].
    degree : int
        Polynomial degree (the paper: 10).
    """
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
    """``(F [N], k [N m-1])`` of the polynomial law, ``F = zeta_end sum c_n s^{n+1}/(n+1)``.

    Parameters
    ----------
    coef : ndarray (n, degree + 1)
        Coefficients c_n [N m-1].
    s : ndarray (n, P)
        Normalised compressions ``zeta / zeta_end`` [1].
    end : ndarray (n, 1)
        ``zeta_end`` [m].
    """
    degree = coef.shape[-1] - 1
    k = np.zeros_like(s)
    f = np.zeros_like(s)
    for n in range(degree, -1, -1):  # Horner
        c = coef[:, n, None]
        k = k * s + c
        f = f * s + c / (n + 1)
    return f * s * end, k


# --- compiled kernels (numba) -------------------------------------------------------------------
# ``law`` is the tuple of SpringLaws.arrays(): (kind, compression, force, stiffness, coefficients,
# end, f_end, k_end). The plain twin of all of them is SpringLaws.evaluate_reference.
@numba.njit(cache=True, inline="always")
def _bisect(comp, e, z):  # pragma: no cover - compiled
    """The table interval of element e holding z: the largest j <= S - 2 with comp[e, j] <= z
    (0 if z lies below the first sample)."""
    lo, hi = 0, comp.shape[1] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if comp[e, mid] <= z:
            lo = mid
        else:
            hi = mid
    return lo


@numba.njit(cache=True, inline="always")
def _walk(comp, e, z, lo):  # pragma: no cover - compiled
    """:func:`_bisect` started from the interval ``lo`` of an earlier call: compressions move
    little between iterations and steps, so a short walk replaces the search; it ends on the same
    interval (the tables are increasing)."""
    n = comp.shape[1]
    lo = min(max(lo, 0), n - 2)
    while lo < n - 2 and comp[e, lo + 1] <= z:
        lo += 1
    while lo > 0 and comp[e, lo] > z:
        lo -= 1
    return lo


@numba.njit(cache=True, inline="always")
def _interpolate(z, z0, z1, f0, k0, k1):  # pragma: no cover - compiled
    """(F, k) inside one table interval [z0, z1]: k linear, F its exact integral from f0.
    Scalars only: a per-element call with array arguments would touch their reference counts."""
    dz = z1 - z0
    t = min(max((z - z0) / dz, 0.0), 1.0) if dz > 0 else 0.0
    return f0 + dz * t * (k0 + 0.5 * (k1 - k0) * t), k0 + (k1 - k0) * t


@numba.njit(cache=True)
def law_value(law, e, z, lo):  # pragma: no cover - compiled
    """(F [N], k [N m-1]) of one element: 0 for z <= 0, the linear continuation beyond the
    law's end. The sweeps below repeat this body inline.

    Parameters
    ----------
    law : tuple
        :meth:`SpringLaws.arrays`.
    e : int
        Flat element index.
    z : float
        Compression [m].
    lo : int
        Table interval holding z (ignored for polynomials and outside the table).
    """
    kind, comp, force, stiff, coef, end, f_end, k_end = law
    if z <= 0.0:
        return 0.0, 0.0
    if z > end[e]:
        return f_end[e] + k_end[e] * (z - end[e]), k_end[e]
    if kind == 1:  # POLYNOMIAL: Horner in s = z / end
        s = z / end[e]
        kk = 0.0
        ff = 0.0
        for n in range(coef.shape[1] - 1, -1, -1):
            kk = kk * s + coef[e, n]
            ff = ff * s + coef[e, n] / (n + 1)
        return ff * s * end[e], kk
    return _interpolate(
        z, comp[e, lo], comp[e, lo + 1], force[e, lo], stiff[e, lo], stiff[e, lo + 1]
    )


@numba.njit(cache=True)
def _sweep(law, z, index, force, stiff, interval):  # pragma: no cover - compiled
    """force[i], stiff[i] = :func:`law_value` of element index[i] at z[i] for all i; the table
    interval by bisection, or (warm, when ``interval`` is given: not empty) by a walk from
    ``interval[index[i]]`` (updated). Warm is read from the array, not passed as a flag: a
    constant True or False from the two callers types as a literal, one compiled
    specialisation each."""
    kind, comp, f_tab, k_tab, coef, end, f_end, k_end = law
    warm = interval.size > 0
    degree = coef.shape[1] - 1
    for i in range(z.size):
        e = index[i]
        ze = z[i]
        if ze <= 0.0:
            force[i], stiff[i] = 0.0, 0.0
        elif ze > end[e]:
            force[i], stiff[i] = f_end[e] + k_end[e] * (ze - end[e]), k_end[e]
        elif kind == 1:
            s = ze / end[e]
            kk = 0.0
            ff = 0.0
            for n in range(degree, -1, -1):
                kk = kk * s + coef[e, n]
                ff = ff * s + coef[e, n] / (n + 1)
            force[i], stiff[i] = ff * s * end[e], kk
        else:
            if warm:
                lo = _walk(comp, e, ze, interval[e])
                interval[e] = lo
            else:
                lo = _bisect(comp, e, ze)
            force[i], stiff[i] = _interpolate(
                ze, comp[e, lo], comp[e, lo + 1], f_tab[e, lo], k_tab[e, lo], k_tab[e, lo + 1]
            )


@numba.njit(cache=True)
def _evaluate_index(law, z, index, force, stiff):  # pragma: no cover - compiled
    """force[i], stiff[i] = law of element index[i] at z[i] (interval by bisection)."""
    _sweep(law, z, index, force, stiff, np.empty(0, np.int64))


@numba.njit(cache=True)
def evaluate_all(law, z, force, stiff, interval):  # pragma: no cover - compiled
    """Laws of all elements, the table search warm started: equal to :func:`_evaluate_index`'s
    values to the last bit (the walk ends on the interval the bisection finds; same arithmetic).

    Parameters
    ----------
    law : tuple
        :meth:`SpringLaws.arrays`.
    z : ndarray (M,)
        Compression of each element [m].
    force, stiff : ndarray (M,)
        Output: force [N] and stiffness [N m-1].
    interval : ndarray (M,) of int64
        Table interval of each element at the last call (updated in place).
    """
    _sweep(law, z, np.arange(z.size), force, stiff, interval)

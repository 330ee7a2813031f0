"""Reference solution: Love's uniformly loaded rectangle on an elastic half-space.

A uniform pressure p over the rectangle x1 <= x <= x2, y1 <= y <= y2 on the surface of a half-space
gives the normal surface displacement (Boussinesq, integrated by Love 1929, Phil. Trans. R. Soc. A
228, 377-420, doi:10.1098/rsta.1929.0009; K.L. Johnson, Contact Mechanics, CUP 1985, sec. 3.2)

    w(x, y) = p / (pi E*) * integral over the rectangle of dA' / |r - r'|,    E* = E / (1 - nu^2).

The area integral of 1/r has the closed form of :func:`_corner`. These functions are the oracle for
the half-space part of the element Green's functions and for tests of the contact solver (Hertz,
flat punch on a half-space).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from tyreroad.tread_model.layer import plane_strain_modulus


def _corner(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Antiderivative of 1/sqrt(x^2 + y^2) in x and y: x asinh(y/|x|) + y asinh(x/|y|) [m]."""
    # x asinh(y/|x|) -> 0 as x -> 0 for any finite y, so the 0/0 points are set to 0.
    with np.errstate(divide="ignore", invalid="ignore"):
        term_x = np.nan_to_num(x * np.arcsinh(y / np.abs(x)), nan=0.0)
        term_y = np.nan_to_num(y * np.arcsinh(x / np.abs(y)), nan=0.0)
    return term_x + term_y


def inverse_distance_integral(
    x: ArrayLike, y: ArrayLike, half_width_x: float, half_width_y: float
) -> np.ndarray:
    """Integral of ``1 / |r - r'|`` over a centred rectangle, seen from the point (x, y).

    Parameters
    ----------
    x, y : array_like
        Field point [m].
    half_width_x, half_width_y : float
        Half sides of the rectangle ``|x'| <= half_width_x``, ``|y'| <= half_width_y`` [m].

    Returns
    -------
    ndarray
        The integral [m].
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    x1, x2 = x - half_width_x, x + half_width_x
    y1, y2 = y - half_width_y, y + half_width_y
    return _corner(x2, y2) - _corner(x1, y2) - _corner(x2, y1) + _corner(x1, y1)


def rectangle_displacement(
    x: ArrayLike,
    y: ArrayLike,
    side_x: float,
    side_y: float,
    youngs_modulus: float,
    poisson_ratio: float,
    force: float = 1.0,
) -> np.ndarray:
    """Half-space surface displacement under a force spread uniformly over a rectangle (Love 1929).

    For a unit force on a square element of side a, the displacement at its centre is
    4 ln(1 + sqrt 2) / (pi E* a) = 1.1222 / (E* a), at the neighbour's centre 0.33042 / (E* a),
    at the diagonal neighbour 0.23068 / (E* a) and two elements away 0.16078 / (E* a).

    Parameters
    ----------
    x, y : array_like
        Field point [m].
    side_x, side_y : float
        Sides of the rectangle, centred on the origin [m].
    youngs_modulus : float
        E [Pa].
    poisson_ratio : float
        nu [-].
    force : float, optional
        Total force [N], compressive positive.

    Returns
    -------
    ndarray
        Displacement [m], positive into the half-space.
    """
    e_star = plane_strain_modulus(youngs_modulus, poisson_ratio)
    pressure = force / (side_x * side_y)
    return pressure / (np.pi * e_star) * inverse_distance_integral(x, y, side_x / 2, side_y / 2)


def element_influence(
    offsets_x: ArrayLike,
    offsets_y: ArrayLike,
    element_size: float,
    youngs_modulus: float,
    poisson_ratio: float,
) -> np.ndarray:
    """Static half-space element influence coefficients on an offset grid.

    Parameters
    ----------
    offsets_x, offsets_y : array_like
        Receiver-centre-minus-source-centre offsets [m].
    element_size : float
        Edge of the square element [m].
    youngs_modulus : float
        E [Pa].
    poisson_ratio : float
        nu [-].

    Returns
    -------
    ndarray
        ``[iy, ix]`` over ``offsets_y`` x ``offsets_x`` [m N-1]: the displacement at the
        receiver's centre per unit force on the source.
    """
    ox, oy = np.meshgrid(np.asarray(offsets_x, float), np.asarray(offsets_y, float))
    return rectangle_displacement(ox, oy, element_size, element_size, youngs_modulus, poisson_ratio)

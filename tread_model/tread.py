"""The tread: one object owns the layer's material, its geometry and all that derives from them.

:class:`Tread` is built from a ``[tread]`` config (:meth:`Tread.from_config`) and owns

- the modulus model E(omega) (:mod:`tyreroad.tread_model.modulus`) and its static value E(0);
- the plane-strain modulus E* = E / (1 - nu^2) (:meth:`Tread.plane_strain_modulus`; the plain
  function :func:`plane_strain_modulus` is the one formula every module uses);
- the layer's surface compliance U_z(k, omega) under normal traction
  (:meth:`Tread.compliance`, dynamic, :mod:`tyreroad.tread_model.layer`) and its static form
  (:meth:`Tread.static_compliance`, closed form) for the chosen base;
- the bases (:data:`BASES`: ``"bonded"`` no slip on a rigid base, ``"sliding"`` frictionless
  rigid base, ``"halfspace"`` no base) and the checks of the parameters;
- derived scales the Green's functions need (shear wave speed, first thickness resonance).

The springs' punch stiffness (:func:`tyreroad.contact.interface.punch.stiffness`) is built from
the same static layer compliance and the same E* function, taking the tread's E, nu and base.

Where a new tread model goes
----------------------------
- A new *compound* (frequency dependence of E): a :class:`~tyreroad.tread_model.modulus.Modulus`
  subclass in :mod:`tyreroad.tread_model.modulus`, a name in ``MODULUS_MODELS`` and its keys in
  ``MODEL_KEYS`` (:mod:`tyreroad.tread_model.config`), a branch in ``modulus_from_config``.
  Nothing else changes: every stage takes E(omega) from the Tread.
- A new *layer* (another base, a layered tread, anisotropy): a name in :data:`BASES`, its static
  closed form in :func:`~tyreroad.tread_model.layer.static_compliance_ratio` and its dynamic
  compliance in :func:`~tyreroad.tread_model.layer.surface_compliance` (the punch's kappa follows
  from the static form). The element integral and the time transform only call
  :meth:`Tread.compliance`; the springs take E, nu and the base from the Tread.
- A tread that is not a linear layer at all: write greens.nc yourself (its schema is
  :data:`tyreroad.schema.GREENS`); the solver needs nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from tyreroad.tread_model.layer import (
    BASES,
    check_base,
    constrained_compliance,
    plane_strain_modulus,
    static_surface_compliance,
    surface_compliance,
)
from tyreroad.tread_model.modulus import Modulus, modulus_from_config

if TYPE_CHECKING:
    from tyreroad.tread_model.config import TreadConfig

__all__ = ["BASES", "Tread", "check_base", "plane_strain_modulus"]


@dataclass(frozen=True)
class Tread:
    """A viscoelastic tread layer of thickness h on a rigid base (or a half-space), SI units.

    Parameters
    ----------
    thickness : float
        Layer thickness h [m], > 0 (not used by ``base="halfspace"``).
    poisson_ratio : float
        Poisson ratio nu [1], in (-1, 0.5].
    density : float
        Mass density rho [kg m-3], > 0.
    base : str
        One of :data:`BASES`.
    modulus : Modulus
        Complex Young's modulus E(omega) [Pa] (a callable of omega [rad s-1] with a ``static``
        value, :class:`~tyreroad.tread_model.modulus.Modulus`).
    table_file : Path, optional
        The master-curve file behind a ``table`` modulus (hashed into the datasets' inputs).

    Raises
    ------
    ValueError
        An unknown base or a parameter out of range.
    """

    thickness: float
    poisson_ratio: float
    density: float
    base: str
    modulus: Modulus
    table_file: Path | None = None

    def __post_init__(self) -> None:
        check_base(self.base)
        if not -1.0 < self.poisson_ratio <= 0.5:
            raise ValueError(f"poisson_ratio must be in (-1, 0.5], not {self.poisson_ratio}")
        if not self.thickness > 0 or not self.density > 0:
            raise ValueError(
                f"thickness ({self.thickness} m) and density ({self.density} kg m-3) must be > 0"
            )

    @classmethod
    def from_config(cls, cfg: TreadConfig) -> Tread:
        """The tread of a ``[tread]`` section (its ``[tread.modulus]`` table included).

        Paths in ``cfg`` are used as given: a config read by
        :func:`tyreroad.pipeline.config.load_config` carries them absolute already.

        Parameters
        ----------
        cfg : TreadConfig
            The ``[tread]`` section.

        Returns
        -------
        Tread
            The tread, its modulus model built.

        Raises
        ------
        tyreroad.errors.ConfigError
            For modulus parameters the model cannot take.
        ValueError
            For a non-positive thickness or density, or an unknown base.
        """
        table = cfg.modulus.table_file if cfg.modulus.model == "table" else None
        return cls(
            cfg.thickness,
            cfg.poisson_ratio,
            cfg.density,
            cfg.base,
            modulus_from_config(cfg.modulus),
            Path(table) if table else None,
        )

    # --- the material ----------------------------------------------------------------------
    @property
    def static_modulus(self) -> float:
        """E(0) [Pa]."""
        return float(self.modulus.static)

    def youngs_modulus(self, omega: ArrayLike) -> np.ndarray:
        """Complex Young's modulus E(omega).

        Parameters
        ----------
        omega : array_like
            Angular frequencies [rad s-1]; negative ones give the complex conjugate.

        Returns
        -------
        ndarray
            E [Pa], complex.
        """
        return np.asarray(self.modulus(omega), dtype=complex)

    def plane_strain_modulus(self, youngs_modulus: ArrayLike | None = None) -> np.ndarray | float:
        """Plane-strain modulus ``E* = E / (1 - nu^2)`` of the tread.

        Parameters
        ----------
        youngs_modulus : array_like, optional
            E [Pa], real or complex (default: the static E(0)).

        Returns
        -------
        ndarray or float
            E* [Pa].
        """
        e = self.static_modulus if youngs_modulus is None else youngs_modulus
        return plane_strain_modulus(e, self.poisson_ratio)

    def shear_speed(self, youngs_modulus: complex | None = None) -> float:
        """Shear wave speed ``sqrt(|G| / rho)``, ``G = E / (2 (1 + nu))``.

        Parameters
        ----------
        youngs_modulus : complex, optional
            E [Pa] (default: the static E(0)).

        Returns
        -------
        float
            c_s [m s-1].
        """
        e = self.static_modulus if youngs_modulus is None else youngs_modulus
        shear = abs(e) / (2 * (1 + self.poisson_ratio))
        return float(np.sqrt(shear / self.density))

    def first_resonance(self) -> float | None:
        """Lowest thickness resonance [Hz] (shear, at the static modulus): c_s/(4h) on a bonded
        base, c_s/(2h) on a sliding one; None for the half-space."""
        c_s = self.shear_speed(self.static_modulus)
        if self.base == "bonded":
            return c_s / (4 * self.thickness)
        if self.base == "sliding":
            return c_s / (2 * self.thickness)
        return None

    # --- the layer ---------------------------------------------------------------------------
    def compliance(self, k: np.ndarray, omega: float, youngs_modulus: complex) -> np.ndarray:
        """Surface compliance U_z(k, omega) of the layer under normal traction.

        At omega = 0 the static closed form (:meth:`static_compliance`, real E).

        Parameters
        ----------
        k : ndarray
            Wavenumbers [rad m-1].
        omega : float
            One angular frequency [rad s-1].
        youngs_modulus : complex
            E at ``omega`` [Pa].

        Returns
        -------
        ndarray
            U_z [m3 N-1], positive into the layer for a compressive traction.
        """
        if omega == 0.0:
            return self.static_compliance(k, float(np.real(youngs_modulus)))
        return surface_compliance(
            k,
            omega,
            self.thickness,
            youngs_modulus,
            self.poisson_ratio,
            self.density,
            self.base,
        )

    def static_compliance(self, k: ArrayLike, youngs_modulus: float | None = None) -> np.ndarray:
        """Static ``U_z(k) = 2 H(kh, nu) / (E* k)``.

        Parameters
        ----------
        k : array_like
            Wavenumbers [rad m-1], > 0.
        youngs_modulus : float, optional
            E [Pa] (default: the static E(0)).

        Returns
        -------
        ndarray
            U_z [m3 N-1].
        """
        e = self.static_modulus if youngs_modulus is None else youngs_modulus
        return static_surface_compliance(k, self.thickness, e, self.poisson_ratio, self.base)

    def constrained_compliance(self) -> float:
        """k -> 0 limit of the static U_z [m Pa-1]: h (1+nu)(1-2nu)/(E (1-nu)) bonded, h/E*
        sliding, inf for the half-space (at the static E(0))."""
        return constrained_compliance(
            self.thickness, self.static_modulus, self.poisson_ratio, self.base
        )

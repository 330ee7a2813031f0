"""The ``[reference]`` config section: the full-resolution static contact of the window."""

from __future__ import annotations

from dataclasses import dataclass

from tyreroad.config import Section, option


@dataclass(frozen=True)
class ReferenceConfig(Section):
    """Full-resolution rigid contact of the road window (``tyreroad reference``).

    The window is ``[road] origin`` plus ``[grid] elements * element_size``, solved with every
    road sample as an element. Without ``loads`` the approach ramps as ``[contact]
    max_approach`` / ``approach_steps`` say; with ``loads`` each total force is held (force
    control) instead.
    """

    NAME = "reference"
    enabled: bool = option(False, doc="also run the reference stage in 'tyreroad run'")
    loads: tuple[float, ...] | None = option(
        None,
        doc="total forces held in turn (force control) instead of the approach ramp",
        units="N",
        gt=0,
    )
    map_loads: tuple[float, ...] = option(
        (30.0, 60.0, 120.0), doc="total forces at which pressure maps are stored", units="N", gt=0
    )
    periodic: bool = option(
        False, doc="treat the window as one cell of a periodic road (layer bases only)"
    )
    tolerance: float = option(
        1e-8,
        doc="largest gap on the contact set, relative to the penetration scale",
        gt=0,
        lt=1e-2,
    )
    max_iterations: int = option(5000, doc="conjugate-gradient iterations per solve", ge=1)
    stiffness: bool = option(True, doc="compute the tangent contact stiffness of every step")

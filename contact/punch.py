"""The flat circular punch on the tread layer, under its stable public name.

The implementation lives in :mod:`tyreroad.contact.interface.punch`; outside checks and user
scripts import ``tyreroad.contact.punch.kappa`` and ``tyreroad.contact.punch.stiffness``.
"""

from tyreroad.contact.interface.punch import kappa, stiffness

__all__ = ["kappa", "stiffness"]

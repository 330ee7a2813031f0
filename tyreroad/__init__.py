"""Shared foundation of the tyreroad stages: version, errors, config schema and netCDF conventions.

The physics lives in the stage subpackages (``tyreroad.tread_model``, ``tyreroad.contact``,
``tyreroad.pipeline``); the modules here hold only what all of them must agree on. The Python
API for scripts and notebooks (:mod:`tyreroad.api`) is exported from here and imported on first
use:

>>> import tyreroad
>>> cfg = tyreroad.load_config({"grid": {"elements": [4, 4]}, "greens": {"samples": 64}})
>>> greens = tyreroad.compute_greens(cfg)
>>> springs = tyreroad.compute_springs(cfg, greens)
>>> contact = tyreroad.compute_contact(cfg, greens, springs)
>>> contact.attrs["formulation"], int(contact["active_elements"][-1]) > 0
('springs', True)

See docs/api.md for the whole API and docs/design.md for the design.
"""

__version__ = "0.1.0"

REFERENCE = (
    "Andersson P.B.U., Kropp W. (2008) Time domain contact model for tyre/road interaction "
    "including nonlinear contact stiffness due to small-scale roughness. "
    "J. Sound Vib. 318, 296-312. doi:10.1016/j.jsv.2008.04.013"
)

# The Python API (tyreroad/api.py), imported on first use (PEP 562) so that ``import tyreroad``
# loads neither xarray nor the stages, and the stage packages can import this package freely.
_API = (
    "load_config",
    "compute_greens",
    "compute_springs",
    "compute_contact",
    "compute_reference",
    "read_greens",
    "read_springs",
    "read_contact",
    "read_road",
    "load_road",
)
__all__ = ["__version__", "REFERENCE", *_API]


def __getattr__(name: str):
    """The API functions of :mod:`tyreroad.api`, imported when first asked for.

    Parameters
    ----------
    name : str
        Attribute looked up on the package.

    Returns
    -------
    object
        The function of that name in :mod:`tyreroad.api`.

    Raises
    ------
    AttributeError
        For any other name.
    """
    if name in _API:
        from tyreroad import api

        value = getattr(api, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tyreroad' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The package's names, the lazily imported API functions included."""
    return sorted(set(globals()) | set(_API))

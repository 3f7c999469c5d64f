"""segue: motion transitions with balance control, for motion-capture clips (BVH).

The public API is the names below; the layers they come from are described in ``docs/architecture.md``.
``import segue`` loads the balance layer and what it stands on; a name of another layer (``segue.transition``,
``segue.measure``, …) and the packages themselves (``segue.synthesis``, ``segue.metrics``, …) load on first use,
so that importing segue stays quick.
"""

import importlib

from . import deprecated
from .balance import balance  # bound first: the package segue.balance and this function share the name
from .version import __version__

#: the public names by the package that defines them (``segue.balance`` is imported above).
_PUBLIC = {
    "model": ("Contacts", "Motion", "Skeleton", "concatenate", "resample"),
    "io": ("BVHError", "BVHWarning", "ContactFileError", "InputFileError", "LimitFileError", "MappingFileError",
           "SupportPointFileError", "read_bvh", "read_contacts", "write_bvh", "write_contacts"),
    "kinematics": ("fk", "forward_kinematics", "world_positions"),
    "feet": ("FootTargets", "IKResult", "JointLimits", "LimbChain", "cleanup", "detect_contacts", "limb_chain",
             "plant_feet", "solve_limb"),
    "synthesis": ("MotionLibrary", "TransitionResult", "inbetween", "match_inbetween", "transition"),
    "metrics": ("measure",),
}
#: the packages loaded when first used as ``segue.<package>`` (``segue.balance`` is the function).
_PACKAGES = ("model", "io", "kinematics", "character", "feet", "synthesis", "metrics", "render", "cli", "data")
_HOME = {name: package for package, names in _PUBLIC.items() for name in names}

__all__ = sorted(["balance", *_HOME])  # noqa: PLE0605 - the names of _PUBLIC, listed once


def __getattr__(name: str):
    """A public name, or a package of segue, imported on first use (PEP 562)."""
    if name in _HOME:
        value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    elif name in _PACKAGES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | set(_PACKAGES))


deprecated.install()

"""Synthesis: transitions between clips and in-betweening inside one clip.

The public names below load on first use (PEP 562), so that importing a light module of the package
(``segue.synthesis.checks``, ``segue.synthesis.settings``) does not import the synthesis itself. Two of them,
``inbetween`` and ``transition``, are functions named as the modules that define them: the package keeps the
function when the import system binds the loaded module to the package's attribute.
"""

import importlib
import sys
import types

#: the public names by the module that defines them.
_PUBLIC = {
    "inbetween": ("InbetweenResult", "inbetween", "inbetween_result", "match_inbetween"),
    "matching": ("MotionLibrary",),
    "transition": ("TransitionResult", "transition"),
}
_HOME = {name: module for module, names in _PUBLIC.items() for name in names}

__all__ = sorted(_HOME)  # noqa: PLE0605 - the names of _PUBLIC, listed once


class _Package(types.ModuleType):
    """This package, whose public names the submodules of the same name do not replace."""

    def __getattr__(self, name: str):
        """A public name imported on first use."""
        if name not in _HOME:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
        super().__setattr__(name, value)
        return value

    def __setattr__(self, name: str, value) -> None:
        if name in _HOME and isinstance(value, types.ModuleType):
            return  # the import system binding the submodule: the public name (a function) stays
        super().__setattr__(name, value)

    def __dir__(self) -> list[str]:
        return sorted(set(vars(self)) | set(__all__))


sys.modules[__name__].__class__ = _Package

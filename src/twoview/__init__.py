"""twoview: Hoover's particle problems as scenes, run on two engines and compared.

Scenes come from W. G. Hoover, "Computational Physics with Particles -
Nonequilibrium Molecular Dynamics and Smooth Particle Applied Mechanics" (2007).
Each scene runs on LAMMPS (through its Python API or ``mpiexec``) and on an
in-house NumPy reference integrator; both write the same run directory format.
"""

__version__ = "0.1.0"

import sys as _sys
import types as _types

from . import errors
from . import scene as _scene_package
from .errors import (EngineError, EngineUnavailable, InputError, PolicyWarning, ReadError, RunWarning, TwoviewError,
                     TwoviewWarning)

# The Python API (twoview.api) is loaded on first use, so that ``import twoview.<module>`` stays cheap.
_API = ["scene", "scenes", "show", "run", "open_run", "compare", "validate", "Run"]
_ERRORS = ["TwoviewError", "InputError", "ReadError", "EngineError", "EngineUnavailable"]
_WARNINGS = ["TwoviewWarning", "PolicyWarning", "RunWarning"]
__all__ = [*_API, *_ERRORS, *_WARNINGS, "errors"]  # errors: the module of the error and warning kinds


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'twoview' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The API, the error and warning kinds and the subpackages, without this module's private names."""
    return sorted(n for n in {*globals(), *__all__} if not n.startswith("_") or n.startswith("__"))


# Two API functions share their names with subpackages: ``twoview.scene`` (the scene model) and ``twoview.scenes``
# (the built-in scenes).  Importing a subpackage binds it as an attribute of this package, after which
# ``tv.scenes`` is the module, not the function; so each of these subpackages is made callable as its function.
class _ScenePackage(_types.ModuleType):
    """``twoview.scene`` is the package of scene descriptions and, called, :func:`twoview.api.scene`."""

    def __call__(self, spec: str, **kwargs):
        from . import api

        return api.scene(spec, **kwargs)


class _ScenesPackage(_types.ModuleType):
    """``twoview.scenes`` is the package of the built-in scenes and, called, :func:`twoview.api.scenes`."""

    def __call__(self) -> list[str]:
        from . import api

        return api.scenes()


_CALLABLE_SUBPACKAGES = {"scene": _ScenePackage, "scenes": _ScenesPackage}


class _Package(_types.ModuleType):
    """This package: a subpackage named as an API function gets its callable class when the import binds it here
    (whoever imports it first, and in whatever order)."""

    def __setattr__(self, name, value):
        kind = _CALLABLE_SUBPACKAGES.get(name)
        if kind is not None and type(value) is _types.ModuleType:
            value.__class__ = kind
        super().__setattr__(name, value)


_here = _sys.modules[__name__]
_here.__class__ = _Package
for _name in _CALLABLE_SUBPACKAGES:  # those already bound (twoview.scene, imported above)
    if _name in _here.__dict__:
        setattr(_here, _name, _here.__dict__[_name])

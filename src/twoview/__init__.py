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

# The Python API (twoview.api) is loaded on first use, so that ``import twoview.<module>`` stays cheap.
API = ["scene", "scenes", "run", "open_run", "compare", "validate", "Run"]
__all__ = [*API, "errors"]  # errors: tv.errors.InputError and the other kinds


def __getattr__(name: str):
    if name in API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'twoview' has no attribute {name!r}")


class _ScenePackage(_types.ModuleType):
    """``twoview.scene`` is the package of scene descriptions and, called, :func:`twoview.api.scene`."""

    def __call__(self, spec: str, **kwargs):
        from . import api

        return api.scene(spec, **kwargs)


_sys.modules[_scene_package.__name__].__class__ = _ScenePackage

"""mjflex: a MuJoCo workbench for a hydraulically driven flexible boom.

Reproduces and extends Li & Khajepour, *Robust control of a hydraulically driven flexible arm
using backstepping technique*, J. Sound Vib. 280 (2005) 759-775.

``import mjflex`` registers the Gymnasium environment ``mjflex/FlexBoom-v0`` (:mod:`mjflex.gym`)
without importing gymnasium (it pulls in numpy: ~0.15 s): if gymnasium is loaded already the id
is registered now, otherwise a one-shot import hook registers it the moment gymnasium is first
imported. Without gymnasium installed nothing happens.
"""

import sys

from mjflex.errors import MjflexError
from mjflex.params import BoomParams, HydraulicParams, ParamError, Params, SimParams

__all__ = ["BoomParams", "HydraulicParams", "ParamError", "Params", "SimParams", "GYM_ID",
           "MjflexError"]
__version__ = "0.1.0"

GYM_ID = "mjflex/FlexBoom-v0"


def _register_gym(gymnasium) -> None:
    """Register :data:`GYM_ID` (entry points by name: nothing of mjflex.gym is imported)."""
    if GYM_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ID, entry_point="mjflex.gym:FlexBoomEnv",
                           vector_entry_point="mjflex.gym:FlexBoomVectorEnv")


class _RegisterWhenImported:
    """A ``sys.meta_path`` finder that lets the normal finders locate gymnasium, then runs
    :func:`_register_gym` right after gymnasium's own ``__init__``; it removes itself at once."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        from importlib.util import find_spec

        spec = find_spec(name)
        loader = getattr(spec, "loader", None)
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module):
            run(module)
            try:
                _register_gym(module)
            except Exception as exc:  # noqa: BLE001 - never break importing gymnasium
                import warnings

                warnings.warn(f"mjflex: could not register {GYM_ID}: {exc}", stacklevel=2)

        loader.exec_module = exec_module
        return spec


if "gymnasium" in sys.modules:
    _register_gym(sys.modules["gymnasium"])
elif not any(isinstance(f, _RegisterWhenImported) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterWhenImported())

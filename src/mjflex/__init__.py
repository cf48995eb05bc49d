"""mjflex: a MuJoCo workbench for a hydraulically driven flexible boom.

Reproduces and extends Li & Khajepour, *Robust control of a hydraulically driven flexible arm
using backstepping technique*, J. Sound Vib. 280 (2005) 759-775.
"""

from mjflex.params import BoomParams, HydraulicParams, ParamError, Params, SimParams

__all__ = ["BoomParams", "HydraulicParams", "ParamError", "Params", "SimParams"]
__version__ = "0.1.0"

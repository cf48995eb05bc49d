"""The plants behind one interface (:class:`~mjflex.interface.Plant`), and how to make one.

- :class:`~mjflex.plants.mujoco_plant.MujocoPlant`: the tuned MuJoCo chain and the cylinder;
- :class:`~mjflex.plants.analytic_plant.AnalyticPlant`: the corrected one-mode arm.

This module only chooses; the interface types live in :mod:`mjflex.interface` (no MuJoCo import)
and are re-exported here for convenience.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from mjflex.interface import (
    STROKE_MARGIN,
    Observation,
    Plant,
    SimulationError,
    StrokeError,
    check_in_stroke,
    check_run,
)
from mjflex.params import Params

if TYPE_CHECKING:
    from mjflex.plants.analytic_plant import AnalyticPlant
    from mjflex.plants.mujoco_plant import MujocoPlant

__all__ = ["Observation", "Plant", "SimulationError", "StrokeError", "STROKE_MARGIN",
           "check_in_stroke", "check_run", "MujocoPlant", "AnalyticPlant", "make_plant",
           "PLANTS"]

PLANTS = ("mujoco", "analytic")


def __getattr__(name: str) -> Any:  # the plant classes, imported when first asked for
    if name == "MujocoPlant":
        from mjflex.plants.mujoco_plant import MujocoPlant
        return MujocoPlant
    if name == "AnalyticPlant":
        from mjflex.plants.analytic_plant import AnalyticPlant
        return AnalyticPlant
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def make_plant(kind: str, params: Params, compiled: bool | None = None,
               ) -> MujocoPlant | AnalyticPlant:
    """``"mujoco"`` (``compiled`` as :class:`MujocoPlant`) or ``"analytic"``."""
    if kind == "mujoco":
        from mjflex.plants.mujoco_plant import MujocoPlant
        return MujocoPlant(params, compiled)
    if kind == "analytic":
        from mjflex.plants.analytic_plant import AnalyticPlant
        return AnalyticPlant(params)
    raise ValueError(f"plant must be one of {', '.join(PLANTS)}, got {kind!r}")

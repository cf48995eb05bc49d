"""The plants behind one interface (:class:`~mjflex.interface.Plant`), and how to make one.

- :class:`~mjflex.plants.mujoco_plant.MujocoPlant`: the tuned MuJoCo chain and the cylinder;
- :class:`~mjflex.plants.analytic_plant.AnalyticPlant`: the corrected one-mode arm.

This module only chooses, by the plant registry (:data:`mjflex.registry.PLANTS`, re-exported here
as ``PLANTS``); the interface types live in :mod:`mjflex.interface` (no MuJoCo import) and are
re-exported here for convenience.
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
from mjflex.registry import PLANTS, plant_entry

if TYPE_CHECKING:
    from mjflex.plants.analytic_plant import AnalyticPlant
    from mjflex.plants.mujoco_plant import MujocoPlant

__all__ = ["Observation", "Plant", "SimulationError", "StrokeError", "STROKE_MARGIN",
           "check_in_stroke", "check_run", "MujocoPlant", "AnalyticPlant", "make_plant",
           "PLANTS"]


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
    """A new plant of the registry's kind ``kind`` (``"mujoco"``, ``compiled`` as
    :class:`MujocoPlant`, or ``"analytic"``) on ``params``; a ParameterError (a ValueError)
    naming the valid kinds for any other."""
    return plant_entry(kind).make(params, compiled)

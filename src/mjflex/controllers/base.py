"""The small controller interface every controller implements.

A controller is designed from parameters by a pure function, then holds only its memory:

    ctrl.reset(setup)          # once per run: its belief and its sensors at rest
    spool = ctrl(obs)          # every control tick, from the plant's Observation
    ctrl.set_target(theta)     # a new move mid-run (the controller plans it)
    ctrl.diagnostics           # latest internal signals (T_v, s, z, ...) for logging
    ctrl.gains()               # every gain and design choice, for the run's ``params``
    ctrl.compiled_law()        # optional: the law as the compiled tick loop runs it (LawPack)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from mjflex.interface import Observation
from mjflex.params import Params

__all__ = ["Controller", "Setup", "LawPack", "LAW_OPEN_LOOP", "LAW_HYBRID", "LAW_CRANE"]

LAW_OPEN_LOOP = 0  # mjflex.controllers.open_loop.open_loop_tick
LAW_HYBRID = 1  # mjflex.controllers.backstepping.hybrid_tick
LAW_CRANE = 2  # mjflex.controllers.crane.crane_tick


class LawPack(NamedTuple):
    """A controller's law as the compiled tick loop (:mod:`mjflex.plants.tick_loop`) runs it:
    which law (``kind``), its records and its live memory. The arrays are the controller's own (the
    loop updates them in place), so the Python call and the compiled loop can take turns tick by
    tick. What a law does not use is ``None`` (the loop passes placeholders of the same types: every
    law shares one compiled signature).

    - ``arm``, ``design``, ``cyl``, ``built``: packed records (the nominal arm, the law's design,
      the nominal cylinder, the cylinder as built);
    - ``gain`` (4, 2), ``x`` (4,), ``mem``: observer gain, estimate and memory;
    - ``crane``, ``table``: the crane controller's record and its move plan's samples (rows);
    - ``scalars``: the law's numbers and memory (each law documents its layout);
    - ``diagnostics``: the names of the values the law reports each tick, in order.
    """

    kind: int
    scalars: np.ndarray
    diagnostics: tuple[str, ...] = ()
    arm: np.ndarray | None = None
    design: np.ndarray | None = None
    cyl: np.ndarray | None = None
    built: np.ndarray | None = None
    gain: np.ndarray | None = None
    x: np.ndarray | None = None
    mem: np.ndarray | None = None
    crane: np.ndarray | None = None
    table: np.ndarray | None = None


@dataclass(frozen=True)
class Setup:
    """What a controller learns at reset: its belief, the run's task and its sensors at rest.

    ``params`` is the controller's belief (:mod:`mjflex.belief`: datasheet and nominal values,
    never the plant's truth); ``initial`` is the sensor reading at t = 0; ``at_rest`` holds the
    readings over the ``identify_window`` before it, while the crane stands still holding its
    load (with noise off they are all equal to ``initial``); ``plant`` is the plant's name.
    Nothing here reaches the plant object.
    """

    params: Params
    theta0: float
    theta_final: float
    initial: Observation
    plant: str
    at_rest: tuple[Observation, ...] = ()


class Controller(Protocol):
    name: str
    diagnostics: dict[str, float]

    def reset(self, setup: Setup) -> None: ...

    def __call__(self, obs: Observation) -> float: ...

    def set_target(self, theta_final: float) -> None: ...

    def gains(self) -> dict[str, Any]: ...

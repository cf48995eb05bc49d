"""The paper's open-loop valve step (Fig. 4): the valve opened at t = 0 with a constant spool
and closed when θ reaches θ_final."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjflex._jit import jit
from mjflex.controllers.base import LAW_OPEN_LOOP, LawPack, Setup
from mjflex.controllers.config import OpenLoopConfig, configure
from mjflex.hydraulics import CylinderGeometry
from mjflex.interface import Observation
from mjflex.params import Params

__all__ = ["OpenLoopStep", "default_step_spool"]


def default_step_spool(params: Params, theta0: float, theta_final: float, force: float,
                       travel_time: float = 1.5) -> float:
    """Spool that moves the cylinder from θ0 to θ_final in about ``travel_time`` [s].

    At a steady piston speed v with the valve open (x_v > 0, leakage neglected) the flows are
    A_bore v = k_q x_v √(P_s − P1) and A_rod v = k_q x_v √(P2 − P_r) (Eqs. 14-16); with Eq. 19
    holding the load F this gives (v / (k_q x_v))² = (A_bore P_s − A_rod P_r − F) / (A_bore³ +
    A_rod³), solved for x_v with v = Δy / travel_time (mirrored for x_v < 0). The load changes
    with θ and the arm must accelerate, so the real trip takes somewhat longer.
    """
    if not (travel_time > 0.0 and math.isfinite(travel_time)):
        raise ValueError(f"travel_time must be > 0 s, got {travel_time}")
    h = params.hydraulics
    g = CylinderGeometry.from_params(params.boom, h)
    dy = g.length(theta_final) - g.length(theta0)
    sign = 1.0 if dy >= 0 else -1.0
    ps, pr = h.supply_pressure, h.tank_pressure
    a1, a2 = h.area_bore, h.area_rod
    if sign > 0:  # P1 = P_s − (A1 v/(k x))², P2 = P_r + (A2 v/(k x))²
        head = a1 * ps - a2 * pr - force
    else:  # P1 = P_r + (A1 v/(k x))², P2 = P_s − (A2 v/(k x))²
        head = force - a1 * pr + a2 * ps
    if head <= 0.0:
        raise ValueError(f"the supply pressure {ps:g} Pa cannot move the load {force:g} N "
                         "in that direction")
    speed = abs(dy) / travel_time
    return sign * speed / (h.flow_gain * math.sqrt(head / (a1**3 + a2**3)))


@jit
def open_loop_tick(scalars, theta: float) -> float:
    """The spool of :class:`OpenLoopStep` this tick; ``scalars`` = (spool [m], target [rad],
    direction ±1, closed 0/1), the valve closing for good once θ reaches the target."""
    if scalars[3] == 0.0 and (theta - scalars[1]) * scalars[2] >= 0.0:
        scalars[3] = 1.0
    return 0.0 if scalars[3] != 0.0 else scalars[0]


class OpenLoopStep:
    """Constant spool from t = 0 until θ crosses θ_final, then the valve closes (x_v = 0).

    Parameters
    ----------
    spool : float, optional
        The opening [m], its sign set by the move; ``None`` picks :func:`default_step_spool`
        (θ_final in about ``travel_time`` = 1.5 s).
    config : OpenLoopConfig, optional
        Every option (:class:`~.config.OpenLoopConfig`); ``**options`` override it by name.

    Examples
    --------
    The valve opens toward 60° and closes for good once the arm is there:

    >>> import math
    >>> from mjflex.controllers import OpenLoopStep
    >>> from mjflex.plants import MujocoPlant
    >>> from mjflex.rollout import rollout
    >>> step = OpenLoopStep()
    >>> traj = rollout(MujocoPlant(), step, theta0=math.radians(30),
    ...                theta_final=math.radians(60), duration=2.0)
    >>> step.closed, bool(traj.theta.max() >= math.radians(60)), float(traj.spool_cmd[-1])
    (True, True, 0.0)
    """

    name = "open-loop"
    config_type = OpenLoopConfig

    def __init__(self, spool: float | None = None, *, config: OpenLoopConfig | None = None,
                 **options: Any) -> None:
        if spool is not None:
            options["spool"] = spool
        self.config = configure(OpenLoopConfig, config, options)
        self._state = np.zeros(4)  # open_loop_tick's scalars: spool, target, sign, closed
        self.diagnostics: dict[str, float] = {}

    @property
    def spool(self) -> float:
        """The spool [m] the valve opens to."""
        return float(self._state[0])

    @property
    def closed(self) -> bool:
        """Whether the valve has closed (θ reached the target)."""
        return bool(self._state[3])

    def reset(self, setup: Setup) -> None:
        self._params = setup.params
        self._geometry = CylinderGeometry.from_params(setup.params.boom,
                                                      setup.params.hydraulics)
        self._pending: float | None = None
        self._plan(setup.theta0, setup.theta_final, setup.initial)

    def _plan(self, theta: float, target: float, obs: Observation) -> None:
        """Open toward ``target`` [rad] from ``theta`` [rad], ``obs`` what is read now."""
        sign = 1.0 if target >= theta else -1.0
        self._state[:] = (self._opening(theta, target, sign, obs), target, sign, 0.0)

    def _opening(self, theta: float, target: float, sign: float, obs: Observation) -> float:
        """The spool [m] of a move toward ``target``: the configured one with the move's sign,
        or :func:`default_step_spool` against the load the cylinder holds now."""
        cfg = self.config
        if cfg.spool is not None:
            return math.copysign(cfg.spool, sign)
        force = obs.torque / self._geometry.derivatives(theta)[1]
        return default_step_spool(self._params, theta, target, force, cfg.travel_time)

    def set_target(self, theta_final: float) -> None:
        """A new target mid-run: the valve reopens toward it at the next tick."""
        self._pending = theta_final

    def __call__(self, obs: Observation) -> float:
        if self._pending is not None:
            self._plan(obs.theta, self._pending, obs)
            self._pending = None
        return open_loop_tick(self._state, float(obs.theta))

    def compiled_law(self) -> LawPack:
        """The law as the compiled tick loop runs it (:func:`open_loop_tick`)."""
        return LawPack(LAW_OPEN_LOOP, self._state)

    def gains(self) -> dict[str, Any]:
        return {"open_loop_spool_m": self.spool, "travel_time_s": self.config.travel_time}

    @classmethod
    def default_config(cls) -> OpenLoopConfig:
        """Every option at its default."""
        return OpenLoopConfig()

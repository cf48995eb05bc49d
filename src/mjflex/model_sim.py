"""One run on any declared model: ``mjflex simulate --model PATH --controller open-loop``.

The open-loop valve step of the single boom (Fig. 4: the valve opened at t = 0, closed when θ
reaches θ_final) on a :class:`~mjflex.plants.mujoco_plant.MujocoPlant` on a model: the **first**
cylinder (in declaration order) opens toward the target of the **root joint**; every other cylinder
holds its rest (its leakage-balanced holding spool, so it keeps its joint where the reset put it, up
to the oil's compliance). The default opening is the single boom's rule (:func:`step_spool`, the
target in about ``travel_time``) with the cylinder's own areas, supply and valve, and the stroke
change the model's own kinematics give; it is clipped to the spool's travel.

The run goes through :func:`mjflex.rollout.rollout_many` and :func:`mjflex.metrics.
compute_metrics`, so its trajectory, CSV and JSON are those of ``simulate`` (``params.plant`` is
``"model"``, ``params.model`` the path, ``params.cylinders`` every cylinder's parameters).
Closed-loop controllers are designed on the single boom's one-mode model and do not run here.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import mujoco

from mjflex.belief import default_belief
from mjflex.controllers.base import Setup
from mjflex.controllers.open_loop import OpenLoopStep
from mjflex.interface import Observation
from mjflex.metrics import compute_metrics
from mjflex.params import Params
from mjflex.plants.mujoco_plant import MujocoPlant
from mjflex.rollout import RolloutTask, rollout_many
from mjflex.simulate import (
    RunResult,
    RunSpec,
    fully_open_move_time,
    record,
    wants_min_move_time,
)

__all__ = ["ModelOpenLoop", "step_spool", "spool_toward", "run_model", "model_record"]


def step_spool(plant: MujocoPlant, theta0: float, theta_final: float, force: float,
               travel_time: float = 1.5) -> float:
    """The first cylinder's spool [m] that moves the root joint from ``theta0`` to
    ``theta_final`` in about ``travel_time`` [s] (:func:`mjflex.controllers.open_loop.
    default_step_spool`'s rule: a steady piston speed Δy / travel_time against the holding
    ``force`` [N], leakage neglected, plus the spool's overlap), Δy from the model's kinematics
    with the other joints at rest; clipped to ±spool_max."""
    if not (travel_time > 0.0 and math.isfinite(travel_time)):
        raise ValueError(f"travel_time must be > 0 s, got {travel_time}")
    c = plant.cylinders[0]
    dy = _length_at(plant, theta_final) - _length_at(plant, theta0)
    if dy == 0.0:
        return 0.0
    sign = 1.0 if dy > 0 else -1.0
    ps, pr = c["supply_pressure"], c["tank_pressure"]
    a1, a2 = c["area_bore"], c["area_rod"]
    head = a1 * ps - a2 * pr - force if sign > 0 else force - a1 * pr + a2 * ps
    if head <= 0.0:
        raise ValueError(f"the supply pressure {ps:g} Pa of {plant.cylinder_names[0]} cannot "
                         f"move its load {force:g} N in that direction")
    x = abs(dy) / travel_time / (c["flow_gain"] * math.sqrt(head / (a1**3 + a2**3)))
    return sign * min(x + c["valve_deadband"], c["spool_max"])


def spool_toward(plant: MujocoPlant, obs: Observation, target: float, opening: float) -> float:
    """The first cylinder's spool that drives the root joint from where ``obs`` has it toward
    ``target``.

    Parameters
    ----------
    plant : MujocoPlant
        The plant on a model.
    obs : Observation
        Its state now (``y``: the first cylinder's length [m], ``theta``: the root joint [rad]).
    target : float
        The root joint's target [rad].
    opening : float
        The opening [m]; its sign is ignored.

    Returns
    -------
    float
        ``±|opening|`` [m]: the sign that changes the cylinder's length toward its length at
        ``target`` (the model's kinematics with the other joints as they are), or the sign of
        the move where the length does not change.
    """
    dy = _length_at(plant, target) - obs.y
    sign = 1.0 if target >= obs.theta else -1.0
    return math.copysign(abs(opening), dy if dy != 0.0 else sign)


def _length_at(plant: MujocoPlant, theta: float) -> float:
    """The first cylinder's length with the root joint at ``theta``, the chain as it is now."""
    m, d = plant.model, mujoco.MjData(plant.model)
    d.qpos[:] = plant.data.qpos
    d.qpos[m.jnt_qposadr[plant.root_joint]] = theta
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_tendon(m, d)
    mujoco.mj_transmission(m, d)
    return float(d.actuator_length[plant.actuators[0]])


class ModelOpenLoop(OpenLoopStep):
    """The open-loop valve step on a model: the first cylinder's spool constant from t = 0 until
    the root joint crosses the target, then 0 (the others hold: :meth:`MujocoPlant.command`
    with one number). ``spool`` [m]: the opening, its sign set by the move (default
    :func:`step_spool`); a new target mid-run reopens the valve toward it. It is the single
    boom's :class:`~mjflex.controllers.open_loop.OpenLoopStep` with the opening from the model's
    kinematics (its law compiled: the run takes the compiled tick loop)."""

    def __init__(self, plant: MujocoPlant, spool: float | None = None,
                 travel_time: float = 1.5) -> None:
        super().__init__(spool, travel_time=travel_time)
        # the controller's own copy of the model (the drawings: kinematics, areas, valve),
        # at rest; never the plant it commands (DESIGN, "Belief and truth")
        self.plant = plant

    def reset(self, setup: Setup) -> None:
        self._pending = None
        self._plan(setup.initial.theta, setup.theta_final, setup.initial)

    def _opening(self, theta: float, target: float, sign: float, obs: Observation) -> float:
        cfg = self.config
        if cfg.spool is not None:
            return spool_toward(self.plant, obs, target, cfg.spool)
        c = self.plant.cylinders[0]
        force = obs.p1 * c["area_bore"] - obs.p2 * c["area_rod"]
        return step_spool(self.plant, obs.theta, target, force, cfg.travel_time)

    def gains(self) -> dict[str, Any]:
        return {**super().gains(), "open_loop_cylinder": self.plant.cylinder_names[0]}


def run_model(source: str | Path, params: Params | None = None, *, theta0: float | None = None,
              theta_final: float = math.radians(60.0), duration: float = 5.0,
              spool: float | None = None, compiled: bool | None = None,
              preset: str = "paper") -> RunResult:
    """The open-loop valve step on the model at ``source`` (``theta0`` None: the root joint
    where the model's first keyframe puts it), on ``params`` (built on ``preset``: reported,
    and on ``realistic`` the run also reports ``min_move_time_s``, as ``simulate`` does).
    Raises ValueError (a :class:`~mjflex.plants.cylinders.ModelError` for the model) naming what is
    wrong."""
    plant = MujocoPlant(params, compiled, model=source)
    if not (duration > 0.0 and math.isfinite(duration)):
        raise ValueError(f"duration must be > 0 s, got {duration:g}")
    plant.check_pose(theta0, "initial angle")
    start = plant.data.qpos[plant.model.jnt_qposadr[plant.root_joint]]
    theta0 = float(start) if theta0 is None else theta0
    plant.check_pose(theta_final, "target angle")
    # the controller's own model from the same file (its drawings), reset at the start
    belief = default_belief(plant.params, preset).params
    drawings = MujocoPlant(belief, False, model=source)
    drawings.reset(theta0)
    controller = ModelOpenLoop(drawings, spool)
    task = RolloutTask(plant, controller, theta0, theta_final, duration, belief=belief)
    traj = rollout_many([task])[0]
    traj.meta["model"] = plant.source
    traj.meta["cylinders"] = [
        {"name": s.name, "transmission": s.transmission, "target": s.target,
         "stroke_m": [s.y_min, s.y_max], "declared": sorted(s.overrides),
         **dataclasses.asdict(s.hydraulics)}
        for s in plant.cylinder_specs]
    spec = RunSpec(params=plant.params, controller="open-loop", plant="model", theta0=theta0,
                   theta_final=theta_final, duration=duration, compiled=compiled,
                   options={} if spool is None else {"spool": spool}, preset=preset)
    metrics = compute_metrics(traj)
    metrics["min_move_time_s"] = (
        fully_open_move_time(params, "mujoco", theta0, theta_final, duration, model=source)
        if wants_min_move_time("open-loop", preset) else None)
    return RunResult(spec, traj, metrics)


def model_record(result: RunResult) -> dict[str, Any]:
    """The ``simulate --json`` object of a model run: :func:`mjflex.simulate.record` with
    ``params.model`` (the path) and ``params.cylinders`` (each cylinder's name, transmission,
    stroke and every hydraulic parameter, those the model declares listed in ``declared``)."""
    rec = record(result)
    rec["params"]["model"] = result.trajectory.meta.get("model")
    rec["params"]["cylinders"] = result.trajectory.meta.get("cylinders", [])
    return rec

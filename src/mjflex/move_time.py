"""DESIGN's ``min_move_time_s``, simulated: how long the fully open valve takes to the target.

:func:`fully_open_move_time` runs the plant on the side with the valve held fully open toward
the target (the fastest any valve command gets there), on the same plant and parameters as the
run it belongs to; :func:`wants_min_move_time` says which runs report it. Not
:func:`mjflex.hydraulics.sizing.rigid_arm_move_time`, the quasi-static estimate the valve was
sized with.
"""

from __future__ import annotations

import functools
import math
import warnings
from pathlib import Path
from typing import Any

from mjflex.params import Params
from mjflex.plants import make_plant
from mjflex.registry import CONTROLLERS

__all__ = ["fully_open_move_time", "wants_min_move_time", "segment_move_times"]


def fully_open_move_time(params: Params | None, plant: str, theta0: float, target: float,
                         limit: float, *, model: str | Path | None = None) -> float | None:
    """DESIGN's ``min_move_time_s``, simulated: the time the plant takes from rest to the
    target with the valve held fully open toward it (the fastest any valve command gets there).

    Parameters
    ----------
    params : Params or None
        The plant's parameters (None: the defaults; on a model, those of every cylinder
        parameter the model does not declare).
    plant : str
        A name of :data:`~mjflex.registry.PLANTS` (``"mujoco"`` with ``model``).
    theta0, target : float
        The start, at rest, and the target of the (root) joint [rad].
    limit : float
        How long the side run may take [s].
    model : str or Path, optional
        An MJCF with declared cylinders (:class:`~mjflex.plants.mujoco_plant.MujocoPlant` on
        it): the first cylinder's valve opens fully toward the root joint's target, the others
        hold; None: the single boom.

    Returns
    -------
    float or None
        The time [s] the joint first reaches ``target``, on the same plant and parameters as
        the run it belongs to; ``None`` if it does not get there within ``limit`` seconds or
        runs into a stroke end first. Cached per parameter set and move (not on a model: its
        file may change).

    Notes
    -----
    A side run that cannot be simulated (it diverges, leaves the stroke, or the plant refuses
    the set-up) is ``None`` too, never an exception: the run it belongs to is reported whole,
    and a ``RuntimeWarning`` says why (the CLI puts it in the run's ``warnings``).
    Not :func:`mjflex.hydraulics.sizing.rigid_arm_move_time`, the quasi-static estimate the
    valve was sized with.
    """
    if model is None:
        value, note = _fully_open_move_time(params, plant, theta0, target, limit)
    else:
        value, note = _side_run(params, plant, theta0, target, limit, model)
    if note:
        warnings.warn(note, RuntimeWarning, stacklevel=2)
    return value


@functools.lru_cache(maxsize=512)
def _fully_open_move_time(params: Params | None, plant: str, theta0: float, target: float,
                          limit: float) -> tuple[float | None, str]:
    """:func:`fully_open_move_time`'s value on the single boom and, when it is ``None`` because
    the side run failed, why."""
    return _side_run(params, plant, theta0, target, limit)


def _side_run(params: Params | None, plant: str, theta0: float, target: float, limit: float,
              model: str | Path | None = None) -> tuple[float | None, str]:
    from mjflex.interface import SimulationError

    what = (f"min_move_time_s is null: the fully open valve's side run "
            f"({math.degrees(theta0):.4g} -> {math.degrees(target):.4g} deg)")
    t = 0.0
    sign = 1.0 if target >= theta0 else -1.0
    try:
        if model is None:
            params = Params() if params is None else params
            sim = make_plant(plant, params)
            obs = sim.reset(theta0)
            spool = sign * params.hydraulics.spool_max
            rate = params.sim.control_rate
        else:
            if plant != "mujoco":
                raise ValueError(f"a model runs on the mujoco plant, got plant {plant!r}")
            from mjflex.model_sim import spool_toward
            from mjflex.plants.mujoco_plant import MujocoPlant

            sim = MujocoPlant(params, model=model)
            obs = sim.reset(theta0)
            spool = spool_toward(sim, obs, target, float(sim.cylinders[0]["spool_max"]))
            rate = sim.params.sim.control_rate
        for _ in range(int(round(limit * rate))):
            obs = sim.advance(spool)
            t = float(obs.t)
            if (obs.theta - target) * sign >= 0.0:
                return float(obs.t), ""
            if getattr(sim, "end_stop_time", 0.0) > 0.0:
                return None, ""
    except (ValueError, ArithmeticError, SimulationError) as exc:
        return None, f"{what} failed at t = {t:.4g} s: {exc}"
    return None, ""


def wants_min_move_time(controller: str, preset: str) -> bool:
    """Whether a run of ``controller`` on ``preset`` reports ``min_move_time_s``
    (:func:`fully_open_move_time`; required on crane runs, DESIGN): the runs of a controller
    whose registry entry says ``reports_min_move_time`` (the crane controller) and every run on
    the realistic preset. Elsewhere the metric is null without a side run.

    Parameters
    ----------
    controller : str
        A controller's name (one not in :data:`~mjflex.registry.CONTROLLERS` counts as not
        reporting it).
    preset : str
        The run's preset name (``RunSpec.preset``).

    Returns
    -------
    bool
        True where the run is to carry the side run's time.
    """
    entry = CONTROLLERS.get(controller)
    from mjflex.presets import CRANE_PRESETS

    return (entry is not None and entry.reports_min_move_time) or preset in CRANE_PRESETS


def segment_move_times(spec: Any) -> list[float | None]:
    """Each segment's ``min_move_time_s`` [s]: the fully open valve's time from rest at the
    previous target (``theta0`` for the first) to its target, with the payload then in force
    (the run's, changed by every payload event at or before the segment's start), on the run's
    plant and truth, within the run's duration (:func:`mjflex.move_time.fully_open_move_time`,
    cached per parameter set and move). 0.0 for a hold; None where the valve never gets there.

    Parameters
    ----------
    spec : mjflex.simulate.RunSpec
        The run.

    Returns
    -------
    list of float or None
        One per move of ``spec.moves()``.
    """
    with warnings.catch_warnings():  # a failed side run is a null, said by the verdict
        warnings.simplefilter("ignore", RuntimeWarning)
        return _segment_move_times(spec)


def _segment_move_times(spec: Any) -> list[float | None]:
    """:func:`segment_move_times` without its warnings filter (not thread-safe: the caller
    sets one around every thread)."""
    timeline = spec.moves()
    from mjflex.timeline import PayloadChange

    changes = [e for e in timeline.events if isinstance(e, PayloadChange)]
    out: list[float | None] = []
    prev = spec.theta0
    for move in timeline.moves:
        if move.theta == prev:
            out.append(0.0)
            continue
        payload = spec.params.boom.payload
        for e in changes:
            if e.at <= move.at + 1e-12:
                payload = e.payload
        params = (spec.params if payload == spec.params.boom.payload
                  else spec.params.replace(payload=payload))
        out.append(fully_open_move_time(params, spec.plant, prev, move.theta, spec.duration))
        prev = move.theta
    return out

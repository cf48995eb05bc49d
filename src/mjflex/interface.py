"""What every plant and every controller share, with no MuJoCo import.

:class:`Observation` is what a plant reports each control tick, :class:`Plant` the protocol a
rollout drives, :class:`SimulationError` / :class:`StrokeError` how a run stops early, and
:func:`check_run` the one divergence/stroke check every plant calls after a tick. Controllers and
sensors import from here only, so the control layer never pulls in the physics engine.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol

import numpy as np

from mjflex.errors import SimulationError, StrokeError
from mjflex.hydraulics.geometry import CylinderGeometry
from mjflex.params import Params

__all__ = [
    "Observation",
    "Plant",
    "SteppedPlant",
    "HydraulicBook",
    "SimulationError",
    "StrokeError",
    "STROKE_MARGIN",
    "STOP_OVERTRAVEL",
    "check_in_stroke",
    "check_run",
    "theta_of_length",
]


class Observation(NamedTuple):
    """What a plant reports each control tick (SI units, radians).

    ``torque`` is the cylinder's hydraulic torque T_f = (P1 A_bore − P2 A_rod) ∂y/∂θ (Eq. 6),
    ``spool`` the spool's actual position [m] (the valve has dynamics of its own),
    ``root_moment`` the bending moment at the boom's root [N·m].
    """

    t: float
    theta: float
    theta_dot: float
    q1: float
    q1_dot: float
    tip_deflection: float
    p1: float
    p2: float
    y: float
    torque: float
    spool: float = 0.0
    root_moment: float = 0.0


class Plant(Protocol):
    """A plant driven by the spool at the control rate.

    ``advance(spool)`` is one control tick; it is ``command(spool)``, ``steppers.steps`` of the
    tick's physics steps, then ``finish_tick(clamped)``, split so that many plants' physics can
    step at once (:func:`mjflex.rollout.rollout_many`). ``boom_geometry()`` returns, for
    drawing, the boom's centre line as (K, 3) world points (x-z plane, z up), the cylinder pin
    and its base, (3,) each.
    """

    name: str
    params: Params
    hold_spool: float  # spool that holds the initial equilibrium
    cavitation_time: float  # s spent with a chamber held at the clamp since reset
    stepper: Any  # runs physics steps: ``steps(n, spool) -> clamped steps``, ``spool`` held

    def reset(self, theta0: float) -> Observation: ...

    def advance(self, spool: float) -> Observation: ...

    def command(self, spool: float) -> None: ...

    def finish_tick(self, clamped: int) -> Observation: ...

    def get_state(self) -> np.ndarray: ...

    def set_state(self, state: np.ndarray) -> None: ...

    def boom_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class HydraulicBook:
    """What a plant reports of its cylinders' bookkeeping, from ``hydraulic_state`` (rows of
    :data:`~mjflex.hydraulics.stepper.STATE_FIELDS`), ``_cav`` (clamped physics steps) and
    ``dt``: one home for the three plants."""

    hydraulic_state: np.ndarray
    dt: float
    _cav: int

    @property
    def cavitation_time(self) -> float:
        """Time [s] a chamber was held at the cavitation clamp since reset."""
        return self._cav * self.dt

    @property
    def end_stop_time(self) -> float:
        """Time [s] a cylinder spent on an end stop since reset."""
        from mjflex.hydraulics.stepper import STOP_TIME

        return float(self.hydraulic_state[:, STOP_TIME].sum())

    @property
    def end_stop_energy(self) -> float:
        """Energy [J] the end stops absorbed since reset (the mechanism's work on them)."""
        from mjflex.hydraulics.stepper import STOP_ENERGY

        return float(self.hydraulic_state[:, STOP_ENERGY].sum())

    @property
    def hydraulic_energy(self) -> float:
        """Energy [J] the supply delivered into the valves since reset."""
        from mjflex.hydraulics.stepper import ENERGY

        return float(self.hydraulic_state[:, ENERGY].sum())


class SteppedPlant:
    """``advance`` = ``command`` + the stepper's steps + ``finish_tick``, for plants whose
    physics runs in ``self.stepper`` (one home for the tick both plants share)."""

    stepper: Any
    steps_per_tick: int

    def advance(self, spool: float) -> Observation:
        """Hold ``spool`` [m] for one control tick; return the observation at its end."""
        self.command(spool)
        return self.finish_tick(self.stepper.steps(self.steps_per_tick, self.stepper.spool))

    def command(self, spool: float) -> None:
        """Set the spool command [m] the next tick holds (for stepping many plants at once)."""
        self.stepper.spool[0] = spool

    def finish_tick(self, clamped: int) -> Observation:  # pragma: no cover - each plant's own
        raise NotImplementedError


STROKE_MARGIN = math.radians(0.5)  # a start or target this close to an end stop is refused


def theta_of_length(g: CylinderGeometry, y: float) -> float:
    """Boom angle θ [rad] at which the undeformed cylinder has length ``y`` (Eq. 8 inverted)."""
    c = (g.l0**2 + g.l1**2 - y * y) / (2 * g.l0 * g.l1)
    return math.acos(max(-1.0, min(1.0, c))) - g.alpha


def check_in_stroke(geometry: CylinderGeometry, theta: float, what: str) -> None:
    """Reject an angle outside the stroke, or within :data:`STROKE_MARGIN` of an end stop
    (the first tick would hit it), with a ValueError naming the allowed range."""
    lo = theta_of_length(geometry, geometry.y_min) + STROKE_MARGIN
    hi = theta_of_length(geometry, geometry.y_max) - STROKE_MARGIN
    if not lo - 1e-9 <= theta <= hi + 1e-9:  # the printed range is inclusive at both ends
        raise ValueError(f"{what} {math.degrees(theta):g} deg is outside the cylinder stroke "
                         f"({math.degrees(lo):.4g} to {math.degrees(hi):.4g} deg, "
                         f"0.5 deg inside the end stops)")


def _state_text(names: tuple[str, ...], values) -> str:
    return ", ".join(f"{n}={v:.6g}" for n, v in zip(names, values, strict=True))


STOP_OVERTRAVEL = 0.05  # of the stroke: past this a stop has failed (its stiffness too low)


def check_run(obs: Observation, geometry: CylinderGeometry, diverged: bool,
              note: str = "", end_stops: bool = False) -> None:
    """Stop a run that diverged (SimulationError naming the time and the state) or whose
    cylinder left its stroke: without ``end_stops`` at the stroke end (StrokeError); with them
    the run goes on against the stop, and only a piston :data:`STOP_OVERTRAVEL` of the stroke
    through a stop ends it (SimulationError: the stop is too soft for the force). Every plant
    calls this after every tick."""
    if diverged or not math.isfinite(sum(obs)):
        raise SimulationError(f"simulation diverged at t={obs.t:.4f} s: "
                              + _state_text(Observation._fields[1:], obs[1:]) + note)
    if end_stops:
        allowed = STOP_OVERTRAVEL * (geometry.y_max - geometry.y_min)
        if not geometry.y_min - allowed <= obs.y <= geometry.y_max + allowed:
            over = max(geometry.y_min - obs.y, obs.y - geometry.y_max)
            raise SimulationError(
                f"the piston went {over * 1e3:.0f} mm through its end stop at t={obs.t:.4f} s "
                f"(more than {allowed * 1e3:.0f} mm): end_stop_stiffness is too low for the "
                f"cylinder's force")
        return
    if not geometry.y_min <= obs.y <= geometry.y_max:
        raise StrokeError(
            f"cylinder left its stroke at t={obs.t:.4f} s (y={obs.y:.4f} m, stroke "
            f"{geometry.y_min:.4f}-{geometry.y_max:.4f} m): "
            f"theta={math.degrees(obs.theta):.3f} deg")

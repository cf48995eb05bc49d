"""Planned moves for valve-controlled cranes (``crane`` and ``pid``): the rest-to-rest reference
within what the believed valve and cylinder can do.

:func:`plan_move` is the time-optimal profile under a rate cap per angle and acceleration and
deceleration limits; :func:`valve_plan` sets those from the belief: the rate under
``speed_margin`` of the valve's rated speed at each angle against the load's weight
(:func:`~mjflex.controllers.valve_inverse.max_piston_speed`), the acceleration the top speed
over the ramp, no more than the cylinder's force has left at the ramp's peak rate (the
authority) and no more than ``load_factor`` x the weight's moment; a raising move's deceleration
optionally capped by what the weight gives. Pure functions of belief values and the payload
estimate.

References
----------
W. Singhose, "Command shaping for flexible systems", Shock Vib. Digest 41 (2009) (a pulse of
one period leaves a mode at rest).
M. Jelali, A. Kroll, Hydraulic Servo-systems, Springer (2003), Ch. 7.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mjflex.controllers.valve_inverse import max_piston_speed
from mjflex.hydraulics.geometry import CylinderGeometry
from mjflex.params import Params

__all__ = ["MovePlan", "plan_move", "valve_plan"]


@dataclass(frozen=True)
class MovePlan:
    """A rest-to-rest move from ``theta0`` at ``t0`` to ``theta1`` [rad], as samples of the
    reference: times ``t`` [s] after ``t0``, angles ``theta`` [rad] and rates ``rate`` [rad/s]
    (numpy arrays, linear in between)."""

    t0: float
    theta0: float
    theta1: float
    t: Any
    theta: Any
    rate: Any
    accel: Any = None  # rad/s² over each interval (len(t) - 1)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def speed(self) -> float:
        return float(np.max(np.abs(self.rate)))

    def at(self, t: float) -> tuple[float, float, float]:
        """(θ_r, θ̇_r, θ̈_r) at time ``t`` [s]."""
        tau = t - self.t0
        if tau <= 0.0:
            return self.theta0, 0.0, 0.0
        if tau >= self.t[-1]:
            return self.theta1, 0.0, 0.0
        k = min(int(np.searchsorted(self.t, tau, side="right")) - 1, len(self.t) - 2)
        return (float(np.interp(tau, self.t, self.theta)),
                float(np.interp(tau, self.t, self.rate)), float(self.accel[k]))


def plan_move(t0: float, theta0: float, theta1: float, speed_at: Any, accel: float,
              samples: int = 200, decel: float | None = None) -> MovePlan:
    """The fastest rest-to-rest move whose rate stays under ``speed_at(θ)`` [rad/s] (the
    speed the valve allows at each angle), whose acceleration stays under ``accel`` and whose
    deceleration under ``decel`` [rad/s²] (default ``accel``): a forward pass limits the speed
    by the acceleration from rest, a backward pass by the deceleration to rest (the
    time-optimal profile under both limits); the time at each sample follows from dt = dθ / θ̇
    (mean rate over the interval)."""
    decel = accel if decel is None else decel
    dist = abs(theta1 - theta0)
    if dist == 0.0:
        z = np.zeros(2)
        return MovePlan(t0, theta0, theta1, z, np.array([theta1, theta1]), z, z[:1])
    sign = 1.0 if theta1 > theta0 else -1.0
    s = np.linspace(0.0, dist, samples + 1)
    cap = np.array([speed_at(theta0 + sign * x) for x in s])
    v = np.minimum(cap, np.sqrt(2.0 * accel * s))
    v = np.minimum(v, np.sqrt(2.0 * decel * (dist - s)))
    ds = np.diff(s)
    mean = 0.5 * (v[1:] + v[:-1])
    dt = np.where(mean > 0.0, ds / np.maximum(mean, 1e-12), 0.0)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    accel = sign * np.diff(v) / np.maximum(dt, 1e-12)
    return MovePlan(t0, theta0, theta1, t, theta0 + sign * s, sign * v, accel)



def valve_plan(t0: float, theta: float, target: float, params: Params,
               geometry: CylinderGeometry, payload: float, ramp: float, speed_margin: float,
               load_factor: float, lift_decel: float = 0.0,
               lift_decel_floor: float = 0.0, authority: bool = True) -> MovePlan:
    """The move from ``theta`` to ``target`` [rad] at ``t0`` [s] on the believed crane
    ``params`` with the payload estimate ``payload`` [kg] (module docstring).

    - Rate cap: ``speed_margin`` of the valve's rated piston speed at θ against the weight
      and the seal friction, F = M_g cos θ / (∂y/∂θ) ± F_c, over ∂y/∂θ
      (:func:`~mjflex.controllers.valve_inverse.max_piston_speed`).
    - Acceleration: min(v_top / ``ramp``, the authority at the move's ends and middle (if
      ``authority``), ``load_factor`` M_g / Ĵ), M_g = g (m l/2 + m̂_p l),
      Ĵ = m l²/3 + m̂_p l². The authority is the acceleration the cylinder's force has left
      at the ramp's peak rate ω_p: the headroom H (A_bore P_s − A_rod P_r − F lifting;
      A_bore P_max − A_rod P_r − F braking a lowering load, the bore rising to the port
      relief P_max, or the supply without one), less the share the orifice takes at ω_p
      ((ω_p / ω_r)² of it, Q ∝ √Δp, ω_r the rated rate): a = (1 − (ω_p / ω_r)²) H ∂y/∂θ / Ĵ,
      with ω_p² = a d for a triangle over the distance d (solved for a), else
      ω_p = ``speed_margin`` ω_r.
    - Deceleration: the acceleration; raising (``lift_decel`` > 0) at most
      max(``lift_decel`` M_g cos θ_top / Ĵ, ``lift_decel_floor`` a), θ_top the move's highest
      angle: the weight decelerates a raising boom, and braking it harder needs the rod side.
    """
    b, h = params.boom, params.hydraulics
    inertia = b.mass * b.length ** 2 / 3.0 + payload * b.length ** 2
    extend = target > theta
    moment0 = b.gravity * (b.mass * b.length / 2.0 + payload * b.length)
    friction = h.friction_coulomb if extend else -h.friction_coulomb
    distance = abs(target - theta)

    def weight(th: float) -> tuple[float, float]:
        """(∂y/∂θ [m/rad], the weight's force on the piston with the seal friction [N])."""
        y_t = geometry.derivatives(th)[1]
        return y_t, moment0 * math.cos(th) / y_t + friction

    def speed_at(th: float) -> float:
        """``speed_margin`` of the valve's rated rate at θ [rad/s]."""
        y_t, force = weight(th)
        return max(speed_margin * max_piston_speed(force, extend, h) / y_t, 1e-3)

    def authority_at(th: float) -> float:
        """The acceleration [rad/s²] the cylinder's force has left at the ramp's peak rate."""
        y_t, force = weight(th)
        if extend:
            p_top = h.supply_pressure
        else:
            p_top = h.relief_pressure if h.relief_pressure > 0.0 else h.supply_pressure
        head = h.area_bore * p_top - h.area_rod * h.tank_pressure - force
        c = max(head, 0.0) * y_t / inertia
        rated = max_piston_speed(force, extend, h) / y_t
        if rated <= 0.0 or c <= 0.0:
            return 1e-3
        a = c / (1.0 + c * distance / rated ** 2)
        if a * distance > (speed_margin * rated) ** 2:
            a = c * (1.0 - speed_margin ** 2)
        return max(a, 1e-3)

    ends = (theta, 0.5 * (theta + target), target)
    top = max(speed_at(th) for th in ends)
    accel = min(top / ramp, load_factor * moment0 / inertia)
    if authority:
        accel = min(accel, min(authority_at(th) for th in ends))
    decel = None
    if extend and lift_decel > 0.0:
        decel = max(min(accel, max(lift_decel * moment0 * math.cos(max(theta, target)) / inertia,
                                   lift_decel_floor * accel)), 1e-3)
    return plan_move(t0, theta, target, speed_at, accel, decel=decel)

"""Spool dynamics of the directional valve: ideal, first- and second-order, travel limit, overlap.

The paper takes the spool position x_v as the control input ("the time constant of the servo
valve motor/flapper is much smaller than those of the mechanical parts", Sec. 2.3). A crane's
proportional valve is slower: its spool follows the command u through its own dynamics,
stops at its travel limit ``spool_max``, and an overlapped spool passes no flow until it has
travelled past the overlap ``valve_deadband``.

One step over ``dt`` with the command held constant (zero-order hold, as the controller holds it
between ticks) is discretised **exactly**: the linear spool ODE with constant input has a closed-
form solution over the step, so the update is exact at every step size, unconditionally stable
(no dt x bandwidth limit, the 100 Hz class at dt = 1e-4 s has ω dt = 0.063 but dt = 1e-2 s would
be just as stable) and it matches the continuous step response at the sample instants to round-off
(tested). Semi-implicit Euler would also be stable at these rates but carries an O(ω dt) phase
and damping error.

Models, by :data:`VALVE_MODELS` name (``valve_model``) and integer code (compiled code):

- ``ideal`` (0): x = clip(u), the paper;
- ``first_order`` (1): τ ẋ = u − x, τ = 1 / (2π f_bw) (f_bw the −3 dB corner);
- ``second_order`` (2): ẍ = ω² (u − x) − 2 ζ ω ẋ, ω = 2π f_bw (f_bw the natural frequency,
  which is the −90° phase frequency proportional-valve data sheets quote).

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005) 759-775, Sec. 2.3 (ideal spool).
H. E. Merritt, Hydraulic Control Systems, Wiley 1967 (servo-valve dynamics approximated as first
or second order).
M. Jelali, A. Kroll, Hydraulic Servo-systems, Springer 2003 (spool dynamics, overlapped spools).
"""

from __future__ import annotations

import math

from mjflex._jit import jit
from mjflex.params import VALVE_MODELS

__all__ = [
    "VALVE_MODELS",
    "IDEAL",
    "FIRST_ORDER",
    "SECOND_ORDER",
    "valve_model_code",
    "clip_command",
    "spool_first_order_step",
    "spool_second_order_step",
    "spool_step",
    "effective_opening",
]

IDEAL, FIRST_ORDER, SECOND_ORDER = 0, 1, 2


def valve_model_code(name: str) -> int:
    """Integer code of a ``valve_model`` name, for compiled code (``ideal`` -> 0, ...)."""
    if name not in VALVE_MODELS:
        raise ValueError(f"valve_model must be one of {', '.join(VALVE_MODELS)}, got {name!r}")
    return VALVE_MODELS.index(name)


@jit
def clip_command(u: float, spool_max: float) -> float:
    """The command clipped to the spool's travel, ``max(−spool_max, min(spool_max, u))`` [m]."""
    return max(-spool_max, min(spool_max, u))


@jit
def spool_first_order_step(x: float, u: float, dt: float, bandwidth: float,
                           spool_max: float) -> tuple[float, float]:
    """One exact step of the first-order spool, ``(x, ẋ)`` at the end of the step.

    Parameters
    ----------
    x : float
        Spool position at the start of the step [m].
    u : float
        Spool command, held over the step [m]; clipped to ±``spool_max`` first.
    dt : float
        Step [s].
    bandwidth : float
        Corner frequency f_bw [Hz]; τ = 1 / (2π f_bw).
    spool_max : float
        Travel limit of the spool [m].

    Returns
    -------
    x, x_dot : float
        Position [m] and rate [m/s] after the step.

    Notes
    -----
    τ ẋ = u − x with u constant over the step has x(t + dt) = u + (x(t) − u) exp(−dt/τ): exact,
    and stable for every dt. With the command clipped, |x| never exceeds ``spool_max`` once
    inside the travel; a start outside it is clamped.
    """
    uc = clip_command(u, spool_max)
    tau = 1.0 / (2.0 * math.pi * bandwidth)
    xn = uc + (x - uc) * math.exp(-dt / tau)
    xn = clip_command(xn, spool_max)
    return xn, (uc - xn) / tau


@jit
def spool_second_order_step(x: float, v: float, u: float, dt: float, bandwidth: float,
                            damping: float, spool_max: float) -> tuple[float, float]:
    """One exact step of the second-order spool with its travel limit, ``(x, ẋ)``.

    Parameters
    ----------
    x, v : float
        Spool position [m] and rate [m/s] at the start of the step.
    u, dt : float
        Command [m] and step [s], as in :func:`spool_first_order_step`.
    bandwidth : float
        Natural frequency f_bw [Hz]; ω = 2π f_bw.
    damping : float
        Damping ratio ζ [-] (any ζ > 0: under-, critically or over-damped).
    spool_max : float
        Travel limit [m]: after the step the position is clamped to ±``spool_max`` and a velocity
        pointing further out is zeroed (the spool stops on its end, inelastically).

    Returns
    -------
    x, x_dot : float
        After the step, as :func:`spool_first_order_step` returns them [m, m/s].

    Notes
    -----
    ẍ = ω² (u − x) − 2ζω ẋ. With e = x − u (u constant) and a = ζω, ω_d² = ω² (1 − ζ²), the
    exact solution over the step is

        e(t) = exp(−a t) [e0 C(t) + (v0 + a e0) S(t)],
        ẋ(t) = exp(−a t) [v0 C(t) − (a v0 + ω² e0) S(t)],

    with C = cos(ω_d t), S = sin(ω_d t)/ω_d for ζ < 1; C = cosh(γ t), S = sinh(γ t)/γ,
    γ = ω √(ζ² − 1) for ζ > 1; C = 1, S = t at ζ = 1 (the three forms join continuously, and
    sin(z)/z, sinh(z)/z lose no precision near ζ = 1).
    """
    uc = clip_command(u, spool_max)
    w = 2.0 * math.pi * bandwidth
    a = damping * w
    e0 = x - uc
    wd2 = w * w * (1.0 - damping * damping)
    if wd2 > 0.0:
        wd = math.sqrt(wd2)
        c = math.cos(wd * dt)
        s = math.sin(wd * dt) / wd
    elif wd2 < 0.0:
        g = math.sqrt(-wd2)
        c = math.cosh(g * dt)
        s = math.sinh(g * dt) / g
    else:
        c = 1.0
        s = dt
    decay = math.exp(-a * dt)
    xn = uc + decay * (e0 * c + (v + a * e0) * s)
    vn = decay * (v * c - (a * v + w * w * e0) * s)
    if xn > spool_max:
        xn = spool_max
        vn = min(vn, 0.0)
    elif xn < -spool_max:
        xn = -spool_max
        vn = max(vn, 0.0)
    return xn, vn


@jit
def spool_step(model: int, x: float, v: float, u: float, dt: float, bandwidth: float,
               damping: float, spool_max: float) -> tuple[float, float]:
    """One step of the spool by model code (:data:`IDEAL`, :data:`FIRST_ORDER`,
    :data:`SECOND_ORDER`), ``(x, ẋ)`` after the step [m, m/s].

    ``ideal`` returns the clipped command and a rate of 0 (the paper's x_v = command).
    """
    if model == FIRST_ORDER:
        return spool_first_order_step(x, u, dt, bandwidth, spool_max)
    if model == SECOND_ORDER:
        return spool_second_order_step(x, v, u, dt, bandwidth, damping, spool_max)
    return clip_command(u, spool_max), 0.0


@jit
def effective_opening(x: float, deadband: float) -> float:
    """Opening of an overlapped spool that the flow law sees [m].

    x_eff = sign(x) · max(|x| − d, 0): inside the overlap (|x| <= d) the lands still cover the
    ports and no flow passes (only the cylinder's internal leakage C_im remains); outside it the
    metering edge opens linearly from 0. Pass x_eff as ``spool`` to
    :func:`mjflex.hydraulics.valve.valve_flows`, so the corrected branches of Eqs. 14-15 apply
    unchanged. ``deadband = 0`` is the paper's critically centred (zero-lap) spool.
    """
    if x > deadband:
        return x - deadband
    if x < -deadband:
        return x + deadband
    return 0.0

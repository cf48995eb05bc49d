"""End stops of the cylinder: a stroke end stops the piston, whatever the force (ERRATA:
"End stops that stop", docs/errata.md#choice-end-stops).

A real piston meets the cylinder head or the bottom and stops; the run goes on (status
``end_stop``). Each stop acts on the penetration δ (δ = y_min − y below the stroke, y − y_max
above it) with the law

    F_stop = k(δ) δ + c(δ) δ̇ while it pushes, 0 while not in contact (it never pulls),

    k(δ) = k_s (d(δ)/d_0)² (1 − d_0)/(1 − d(δ)),   c(δ) = c_s (d(δ)/d_0) (1 − d_0)/(1 − d(δ)),

with ``end_stop_stiffness`` k_s and ``end_stop_damping`` c_s the contact's stiffness and
damping at first touch, and d(δ) MuJoCo's constraint impedance (:func:`stop_impedance`): d_0 =
:data:`STOP_IMPEDANCE_FIRST` at contact, rising smoothly to :data:`STOP_IMPEDANCE_HARD` at
:data:`STOP_TRAVEL`, where the stop is ~1200 times stiffer than at first touch. The stop thus
yields like a cushioned head for its first millimetres and then holds like steel: at k_s = 1e8
N/m a piston pushed with 12 MN (the paper's 600 MPa on A_bore = 0.02 m²) stops ~2.1 mm in
(:func:`stop_penetration`; tests/test_end_stops.py).

On the MuJoCo plants the stop's spring is a limit constraint on the cylinder's tendon (or slide
joint), solved implicitly by MuJoCo's constraint solver (:func:`stop_spring` gives its
``solref`` and ``solimp``; :mod:`mjflex.plants.stops` sets it): no explicit stiffness limits
the timestep, and the light body that carries the pin (6.6 kg on the chain) takes the stop as
stably as the boom. In MuJoCo's soft-constraint model (Todorov 2014; MuJoCo documentation,
"Computation: soft constraints"), a limit's force at rest is f = D a_ref with D = d/((1 − d) A),
a_ref = −B δ̇ − K d δ (A the constraint's inverse inertia, ``tendon_invweight0``; K, B from the
direct ``solref`` = (−K d_max², −B d_max)): the spring above is K = k_s (1 − d_0) A / d_0²
(tests/test_end_stops.py: MuJoCo's static penetration is the law's to 1e-9). The damper is not
the constraint's (B = 0): MuJoCo takes a_ref at the step's start, and dt B beyond ~1 rattles
(seen at c_s = 2e6 N·s/m on the 6.6 kg pin: dt B = 3.4); it acts through the cylinder's
actuator as the velocity slope −c(δ) the ``implicitfast`` integrator takes implicitly
(:func:`end_stop_slope`, :func:`mjflex.hydraulics.stepper.rod_damping`), as the seal friction's.
The stop's energy is booked from MuJoCo's limit-force sensor (``tendonlimitfrc``) and the
damper's slope (:func:`mjflex.plants.engine.book_stops`). The analytic plant (one rigid-ish mode,
m_eff >= 1.6e4 kg at the cylinder) integrates the same law explicitly (:func:`end_stop_force`).
Both cap c(δ) at :data:`EXPLICIT_DAMPING_CAP` x c_s, for RK4's stability (beyond the travel the
stop is heavily overdamped either way: ζ ≈ 1.8 there at the cap).

Coefficient of restitution at first touch, for a mass m hitting the stop with no other force,
ζ = c_s / (2 √(k_s m)) < 1: e = exp(−(β/ω_d)(π − 2 atan(β/ω_d))) (β = ζ ω0, ω_d = ω0 √(1 − ζ²);
the no-pull clamp ends the contact when k δ + c δ̇ = 0). The defaults (k_s = 1e8 N/m, c_s = 2e6
N·s/m) on the boom's effective mass at the cylinder (5.7e4-1.1e5 kg with 400 kg over the
stroke) give ζ ≈ 0.3-0.4, e ≈ 0.35-0.45: a hard, clearly inelastic stop.

References
----------
T. Schwager, T. Pöschel, Coefficient of restitution and linear-dashpot model revisited, Granular
Matter 9 (2007) 465-469 (the restitution of the clamped Kelvin-Voigt contact).
E. Todorov, Convex and analytically-invertible dynamics with contacts and constraints, ICRA 2014
(the soft-constraint model MuJoCo solves).
"""

from __future__ import annotations

import math

from mjflex._jit import jit

__all__ = ["end_stop_force", "end_stop_slope", "end_stop_penetration", "stop_impedance",
           "stop_constraint", "stop_penetration", "STOP_IMPEDANCE_FIRST", "STOP_IMPEDANCE_HARD",
           "STOP_TRAVEL", "EXPLICIT_DAMPING_CAP", "stop_spring"]

STOP_IMPEDANCE_FIRST = 0.9  # d at first contact (MuJoCo's default solimp[0])
STOP_IMPEDANCE_HARD = 0.9999  # d from STOP_TRAVEL on: 1234 x the first touch's stiffness
STOP_TRAVEL = 2.0e-3  # m: the stop's compliant travel, a cushioned head's last millimetres
CONSTRAINT_DAMPING_CAP = 0.5  # dt B at most, B the constraint's reference damping [1/s]
EXPLICIT_DAMPING_CAP = 50.0  # c(δ) <= this x c_s where the law is integrated explicitly (the
# analytic plant's RK4: dt c/m_eff = 0.6 at c_s = 2e6 N·s/m, m_eff = 1.6e4 kg, dt = 1e-4 s, within
# RK4's real-axis limit 2.78; MuJoCo's implicit constraint needs no cap)
_MIDPOINT, _POWER = 0.5, 2.0  # MuJoCo's default shape of d between the two


@jit
def stop_impedance(penetration: float) -> float:
    """MuJoCo's impedance d of the stop at ``penetration`` δ >= 0 [m] (its ``getimpedance``
    with solimp = (:data:`STOP_IMPEDANCE_FIRST`, :data:`STOP_IMPEDANCE_HARD`,
    :data:`STOP_TRAVEL`, 0.5, 2)): the polynomial sigmoid a x^p below the midpoint and
    1 − b (1 − x)^p above it, x = δ / travel."""
    x = abs(penetration) / STOP_TRAVEL
    if x >= 1.0:
        return STOP_IMPEDANCE_HARD
    if x <= _MIDPOINT:
        y = x**_POWER / _MIDPOINT ** (_POWER - 1.0)
    else:
        y = 1.0 - (1.0 - x) ** _POWER / (1.0 - _MIDPOINT) ** (_POWER - 1.0)
    return STOP_IMPEDANCE_FIRST + y * (STOP_IMPEDANCE_HARD - STOP_IMPEDANCE_FIRST)


@jit
def _stiffening(penetration: float) -> tuple[float, float]:
    """(k(δ)/k_s, c(δ)/c_s) of the module docstring's law."""
    d, d0 = stop_impedance(penetration), STOP_IMPEDANCE_FIRST
    ratio = (1.0 - d0) / (1.0 - d)
    return (d / d0) ** 2 * ratio, d / d0 * ratio


def stop_constraint(stiffness: float, damping: float, invweight: float,
                    timestep: float) -> tuple[list[float], list[float]]:
    """MuJoCo ``solref`` (direct form) and ``solimp`` of a limit constraint that is the stop
    law of the module docstring, for a constraint of inverse inertia ``invweight`` A (MuJoCo's
    ``tendon_invweight0`` or ``dof_invweight0``, the one its solver scales with).

    Parameters
    ----------
    stiffness : float
        k_s [N/m] at first touch, > 0.
    damping : float
        c_s [N·s/m] at first touch, >= 0.
    invweight : float
        A [1/kg], > 0.
    timestep : float
        The physics step dt [s].

    Returns
    -------
    (solref, solimp) : (list of 2 floats, list of 5 floats)
        solref = (−K d_max², −B d_max) with K = k_s (1 − d_0) A / d_0² and B = c_s (1 − d_0) A /
        d_0, at most :data:`CONSTRAINT_DAMPING_CAP` / dt: MuJoCo takes the reference
        acceleration −B δ̇ − K d δ at the step's start, so dt B beyond ~1 rattles (seen: the
        chain's 6.6 kg pin at c_s = 2e6 N·s/m, dt B = 3.4); solimp = (d_0, d_max, travel, 0.5,
        2).
    """
    if not (stiffness > 0.0 and damping >= 0.0 and invweight > 0.0 and timestep > 0.0):
        raise ValueError(f"stop_constraint needs stiffness > 0, damping >= 0, invweight > 0, "
                         f"timestep > 0, got {stiffness}, {damping}, {invweight}, {timestep}")
    d0, dmax = STOP_IMPEDANCE_FIRST, STOP_IMPEDANCE_HARD
    k = stiffness * (1.0 - d0) * invweight / d0**2
    b = min(damping * (1.0 - d0) * invweight / d0, CONSTRAINT_DAMPING_CAP / timestep)
    return [-k * dmax**2, -b * dmax], [d0, dmax, STOP_TRAVEL, _MIDPOINT, _POWER]


def stop_spring(stiffness: float, invweight: float,
                timestep: float) -> tuple[list[float], list[float]]:
    """:func:`stop_constraint` with no damping: the constraint as the stop's spring alone,
    for a plant that applies the stop's damper itself, implicitly (the MuJoCo plants:
    :func:`~mjflex.hydraulics.stepper.rod_damping` through the actuator's velocity slope)."""
    return stop_constraint(stiffness, 0.0, invweight, timestep)


def stop_penetration(force: float, stiffness: float) -> float:
    """The static penetration δ [m] at which the stop (k_s = ``stiffness`` [N/m]) holds
    ``force`` [N] >= 0: the root of k(δ) δ = force (bisection; the law is monotonic)."""
    if force <= 0.0:
        return 0.0
    lo, hi = 0.0, STOP_TRAVEL
    while _stiffening(hi)[0] * stiffness * hi < force:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _stiffening(mid)[0] * stiffness * mid < force:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    return 0.5 * (lo + hi) if math.isfinite(hi) else hi


@jit
def end_stop_penetration(y: float, y_min: float, y_max: float) -> float:
    """Signed penetration into a stop [m]: y − y_max (> 0) above the stroke, y − y_min (< 0)
    below it, 0 inside [y_min, y_max]."""
    if y > y_max:
        return y - y_max
    if y < y_min:
        return y - y_min
    return 0.0


@jit
def end_stop_force(y: float, y_dot: float, y_min: float, y_max: float, stiffness: float,
                   damping: float) -> float:
    """Force of the end stops on the rod, along the extension [N].

    Parameters
    ----------
    y, y_dot : float
        Actuator length [m] and rate [m/s].
    y_min, y_max : float
        Stroke ends [m].
    stiffness : float
        Contact stiffness k [N/m]; 0 switches the stops off.
    damping : float
        Contact damping c [N·s/m].

    Returns
    -------
    float
        At the bottom (y < y_min, δ = y_min − y): +max(k(δ) δ − c(δ) ẏ, 0); at the head
        (y > y_max, δ = y − y_max): −max(k(δ) δ + c(δ) ẏ, 0); 0 inside the stroke (the law of
        the module docstring).
    """
    if stiffness <= 0.0:
        return 0.0
    if y < y_min:
        ks, cs = _stiffening(y_min - y)
        cs = min(cs, EXPLICIT_DAMPING_CAP)
        return max(ks * stiffness * (y_min - y) - cs * damping * y_dot, 0.0)
    if y > y_max:
        ks, cs = _stiffening(y - y_max)
        cs = min(cs, EXPLICIT_DAMPING_CAP)
        return -max(ks * stiffness * (y - y_max) + cs * damping * y_dot, 0.0)
    return 0.0


@jit
def end_stop_slope(y: float, y_dot: float, y_min: float, y_max: float, stiffness: float,
                   damping: float) -> float:
    """∂F_stop/∂ẏ [N·s/m]: −c(δ) while in contact and pushing, 0 otherwise (for an implicit
    step)."""
    if stiffness <= 0.0:
        return 0.0
    if y < y_min:
        ks, cs = _stiffening(y_min - y)
        cs = min(cs, EXPLICIT_DAMPING_CAP)
        if ks * stiffness * (y_min - y) - cs * damping * y_dot > 0.0:
            return -cs * damping
    if y > y_max:
        ks, cs = _stiffening(y - y_max)
        cs = min(cs, EXPLICIT_DAMPING_CAP)
        if ks * stiffness * (y - y_max) + cs * damping * y_dot > 0.0:
            return -cs * damping
    return 0.0

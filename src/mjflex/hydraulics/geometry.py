"""Cylinder geometry: actuator length y (Eq. 8), its derivatives, stroke and chamber volumes.

The base site sits at distance ``l0`` from the pivot, at angle −α below the X axis; the pin sits at
``l1`` along the boom. With the pin on the rigid hub (mount ``hub``, the paper) the boom's
deflection does not move it; with the pin on the flexible boom (mount ``beam``, ERRATA Eq. 7) it is
offset normal to the boom by u = φ1(l1) q1.

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005) 759-775, Eq. 8, Fig. 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mjflex._jit import jit
from mjflex.params import BoomParams, HydraulicParams

__all__ = [
    "CylinderGeometry",
    "cylinder_length",
    "cylinder_length_derivatives",
    "stroke_limits",
    "chamber_volumes",
    "oil_column_stiffness",
]


@jit
def cylinder_length(theta: float, l0: float, l1: float, alpha: float, u: float = 0.0) -> float:
    """Actuator length y between base and pin [m] (Eq. 8, plus the pin offset u for ``beam``).

    y² = l1² + l0² − 2 l1 l0 cos(θ + α) + u² + 2 l0 u sin(θ + α); u = 0 gives Eq. 8.
    """
    c, s = math.cos(theta + alpha), math.sin(theta + alpha)
    return math.sqrt(l1 * l1 + l0 * l0 - 2.0 * l1 * l0 * c + u * u + 2.0 * l0 * u * s)


@jit
def cylinder_length_derivatives(theta: float, l0: float, l1: float, alpha: float,
                                u: float = 0.0) -> tuple[float, float, float, float]:
    """``(y, ∂y/∂θ, ∂²y/∂θ², ∂y/∂u)`` of :func:`cylinder_length`.

    ∂y/∂θ = l0 (l1 sin(θ+α) + u cos(θ+α)) / y is the moment arm of Eq. 6 (T_f = F ∂y/∂θ);
    ∂²y/∂θ² = (l0 (l1 cos(θ+α) − u sin(θ+α)) − (∂y/∂θ)²) / y enters τ1 of Eq. 38;
    ∂y/∂u = (u + l0 sin(θ+α)) / y gives R_1 = F ∂y/∂u · φ1(l1) for the ``beam`` mount.
    """
    c, s = math.cos(theta + alpha), math.sin(theta + alpha)
    y = math.sqrt(l1 * l1 + l0 * l0 - 2.0 * l1 * l0 * c + u * u + 2.0 * l0 * u * s)
    y_t = l0 * (l1 * s + u * c) / y
    y_tt = (l0 * (l1 * c - u * s) - y_t * y_t) / y
    y_u = (u + l0 * s) / y
    return y, y_t, y_tt, y_u


def stroke_limits(boom: BoomParams, hyd: HydraulicParams) -> tuple[float, float]:
    """``(y_min, y_max)``: actuator length at ``theta_min`` and ``theta_max`` (undeformed)."""
    return (cylinder_length(hyd.theta_min, boom.l0, boom.l1, boom.alpha),
            cylinder_length(hyd.theta_max, boom.l0, boom.l1, boom.alpha))


@jit
def chamber_volumes(y: float, area_bore: float, area_rod: float, y_min: float, y_max: float,
                    dead_volume: float) -> tuple[float, float]:
    """Chamber volumes ``(V1, V2)`` [m³] (ERRATA: the paper does not give them).

    V1 = A_bore (y − y_min) + V_dead, V2 = A_rod (y_max − y) + V_dead.
    """
    return (area_bore * (y - y_min) + dead_volume, area_rod * (y_max - y) + dead_volume)


def oil_column_stiffness(y: float, beta_e: float, area_bore: float, area_rod: float,
                         y_min: float, y_max: float, dead_volume: float) -> float:
    """k_h [N/m] of the two oil columns of a differential cylinder in parallel at stroke ``y``:
    β_e (A_bore²/V1 + A_rod²/V2), V from :func:`chamber_volumes` (Merritt 1967, Sec. 6.4;
    Jelali & Kroll 2003, Ch. 4)."""
    v1, v2 = chamber_volumes(y, area_bore, area_rod, y_min, y_max, dead_volume)
    return beta_e * (area_bore**2 / v1 + area_rod**2 / v2)


@dataclass(frozen=True)
class CylinderGeometry:
    """Mounting geometry and stroke of one cylinder, resolved once from the parameters."""

    l0: float
    l1: float
    alpha: float
    y_min: float
    y_max: float

    @classmethod
    def from_params(cls, boom: BoomParams, hyd: HydraulicParams) -> CylinderGeometry:
        y_min, y_max = stroke_limits(boom, hyd)
        return cls(boom.l0, boom.l1, boom.alpha, y_min, y_max)

    def length(self, theta: float, u: float = 0.0) -> float:
        """Actuator length y(θ, u) (Eq. 8)."""
        return cylinder_length(theta, self.l0, self.l1, self.alpha, u)

    def derivatives(self, theta: float, u: float = 0.0) -> tuple[float, float, float, float]:
        """``(y, ∂y/∂θ, ∂²y/∂θ², ∂y/∂u)``."""
        return cylinder_length_derivatives(theta, self.l0, self.l1, self.alpha, u)

    def in_stroke(self, y: float) -> bool:
        """Whether ``y`` lies within the cylinder's stroke."""
        return self.y_min <= y <= self.y_max

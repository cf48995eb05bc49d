"""Chamber pressure dynamics, cylinder force and joint torque (Eqs. 16-19, 6).

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005) 759-775, Eqs. 6, 16-19.
"""

from __future__ import annotations

from mjflex._jit import jit

__all__ = ["pressure_rates", "cylinder_force", "joint_torque", "clamp_pressures"]


@jit
def pressure_rates(p1: float, p2: float, q1: float, q2: float, y_dot: float, v1: float,
                   v2: float, area_bore: float, area_rod: float, leakage: float, beta_e: float,
                   tank_pressure: float = 0.0, clamp: bool = False) -> tuple[float, float]:
    """``(Ṗ1, Ṗ2)`` [Pa/s] from flow continuity (Eqs. 16-18).

    Ṗ1 = β_e / V1 (Q1 − A_bore ẏ − C_im (P1 − P2)),
    Ṗ2 = β_e / V2 (A_rod ẏ + C_im (P1 − P2) − Q2).

    The paper writes ẏ = ∂y/∂θ θ̇ (hub mount); here ẏ is the actuator's own rate, which also
    carries the pin's motion with the ``beam`` mount. With ``clamp`` the cavitation clamp applies:
    a chamber at or below ``tank_pressure`` cannot fall further (its rate is held at 0).
    """
    leak = leakage * (p1 - p2)
    dp1 = beta_e / v1 * (q1 - area_bore * y_dot - leak)
    dp2 = beta_e / v2 * (area_rod * y_dot + leak - q2)
    if clamp:
        if p1 <= tank_pressure and dp1 < 0.0:
            dp1 = 0.0
        if p2 <= tank_pressure and dp2 < 0.0:
            dp2 = 0.0
    return dp1, dp2


@jit
def clamp_pressures(p1: float, p2: float, tank_pressure: float) -> tuple[float, float, bool]:
    """Project pressures onto ``[P_r, ∞)`` after a step; the flag says whether the clamp acted."""
    clamped = p1 < tank_pressure or p2 < tank_pressure
    return max(p1, tank_pressure), max(p2, tank_pressure), clamped


@jit
def cylinder_force(p1: float, p2: float, area_bore: float, area_rod: float) -> float:
    """Piston force F = P1 A_bore − P2 A_rod [N], positive extending (Eq. 19)."""
    return p1 * area_bore - p2 * area_rod


@jit
def joint_torque(force: float, moment_arm: float) -> float:
    """Joint torque T_f = F ∂y/∂θ [N·m] (Eq. 6)."""
    return force * moment_arm

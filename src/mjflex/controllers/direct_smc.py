"""Direct sliding-mode baseline (Fig. 7): the spool is the sliding controller's output.

s = λᵀ(x − x_d) (the paper's surface, same pole placement) has relative degree 2 with respect
to the spool (spool -> pressures -> torque -> ṡ), so x_v = −K sat(s/ε) on s alone barely
stabilises anything (ERRATA). The conventional hydraulic remedy is a surface of relative degree
one that carries the load pressure: σ = ṡ + c s, with ṡ = λ1 θ̇ + q̇1 + λᵀ(f̂ + ĝ T_f) from the
nominal model and the torque T_f measured from the chamber pressures. The law is the textbook
one, equivalent control plus a switching term with the boundary layer of Eq. 47:

    x_v = x_eq − K sat(σ / φ) sign(λᵀĝ),    x_eq: σ̇ = 0 on the nominal model

with σ̇ = λ1 θ̈ + q̈1 + ∇h·ẋ + λᵀĝ (τ1 + β̂ τ2 + β̂ τ3 x_v) + c ṡ, h(x) = λᵀ(f̂ + ĝ T_f) (∇h by
central differences), τ1..τ3 of Eq. 38. ∂σ̇/∂x_v = λᵀĝ β_e τ3 with τ3 > 0. On σ = 0, s decays
at rate c; inside the boundary layer σ decays at K |λᵀĝ| β̂ τ3 / φ (``sigma_rate``).

Fairness: the same model knowledge, surface and pole placement as the hybrid controller, and the
same two time scales (c = the hybrid's boundary-layer rate, ``sigma_rate`` = its z-loop rate).
What differs is the structure: one sliding loop whose output is the spool, no backstepping.
``equivalent_control=False`` leaves only the switching term (what Fig. 7 literally shows); with
the same φ it is a proportional spool law on σ whose position gain (∝ λ1) is far too weak: on
the analytic plant (case A, c = 300/s, σ rate 700/s) it is still 4.1° short after 5 s.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mjflex._jit import jit
from mjflex._records import pack
from mjflex.analytic import arm_drift_and_input
from mjflex.controllers import surface
from mjflex.controllers.base import Setup
from mjflex.controllers.config import DirectSMCConfig
from mjflex.controllers.model_based import ModelBasedController
from mjflex.controllers.nominal import NominalModel
from mjflex.controllers.surface import SURFACE_FIELDS, sliding_variable
from mjflex.hydraulics import cylinder_torque, torque_rate_gain, torque_rate_terms
from mjflex.interface import Observation

__all__ = ["DIRECT_SMC_DTYPE", "DirectSMCDesign", "design_direct_smc", "DirectSlidingMode"]

# The design as the compiled part of the law reads it (DirectSMCDesign.record): the surface.
DIRECT_SMC_DTYPE = np.dtype(SURFACE_FIELDS)


@dataclass(frozen=True)
class DirectSMCDesign:
    poles: tuple[complex, ...]
    lam: tuple[float, float, float, float]
    theta_d: float
    q1_d: float
    c: float  # [1/s] surface rate of σ = ṡ + c s
    K: float  # [m] switching amplitude of the spool
    phi: float  # boundary layer of σ
    sigma_rate: float  # [1/s] at the target
    spool_limit: float  # [m] valve travel
    equivalent_control: bool  # False: the bare switching law x_v = −K sat(σ/φ) sign(λᵀĝ)

    @functools.cached_property
    def record(self):
        """The surface as the compiled law takes it: a packed :data:`DIRECT_SMC_DTYPE` record."""
        lam = self.lam
        return pack(DIRECT_SMC_DTYPE, {"lam1": lam[0], "lam2": lam[2], "lam3": lam[3],
                                       "theta_d": self.theta_d, "q1_d": self.q1_d})


def design_direct_smc(model: NominalModel, theta_d: float,
                      config: DirectSMCConfig | None = None) -> DirectSMCDesign:
    """Surface by the same pole placement as the hybrid controller; φ from ``sigma_rate`` at the
    target's holding pressures (τ3 there). Poles and gains from ``config``
    (:class:`~.config.DirectSMCConfig` by default)."""
    cfg = config if config is not None else DirectSMCConfig()
    poles, c, sigma_rate, spool_gain = cfg.poles, cfg.c, cfg.sigma_rate, cfg.spool_gain
    spool_limit, equivalent_control = cfg.spool_limit, cfg.equivalent_control
    p, q1_d, lam, b = surface.target_surface(model, theta_d, poles)
    if not (c > 0 and sigma_rate > 0 and spool_gain > 0):
        raise ValueError("c, sigma_rate and spool_gain must be > 0")
    h = model.hyd
    eq = model._analytic.equilibrium(theta_d)
    tau3 = torque_rate_gain(model.cylinder_record[0], theta_d, eq.p1, eq.p2, 1.0)
    phi = spool_gain * abs(lam @ b) * h.beta_e * tau3 / sigma_rate
    return DirectSMCDesign(tuple(p), tuple(float(v) for v in lam), theta_d, q1_d, c, spool_gain,
                           float(phi), sigma_rate, spool_limit, bool(equivalent_control))


@jit
def _surface_drift(args, x0, x1, x2, x3):
    """h(x) = λᵀ(f̂ + ĝ T) at the held torque T (the model part of ṡ); ``args`` = (arm record,
    design record, T)."""
    arm, d, torque = args
    f3, f4, g3, g4 = arm_drift_and_input(arm, x0, x1, x2, x3)
    return d["lam2"] * (f3 + g3 * torque) + d["lam3"] * (f4 + g4 * torque)


_drift_gradient = surface.make_central_gradient(_surface_drift)  # ∇h at the held torque


@jit
def _law_terms(arm, d, cyl, x0, x1, x2, x3, p1, p2):
    """The compiled part of the law on packed records: T_f, the nominal accelerations under it
    (a3, a4), s, λᵀĝ, ∇h, τ1, τ2, and τ3 on the opening and the closing valve branch."""
    arm, d, cyl = arm[0], d[0], cyl[0]
    t_f = cylinder_torque(cyl, p1, p2, x0)
    f3, f4, g3, g4 = arm_drift_and_input(arm, x0, x1, x2, x3)
    a3, a4 = f3 + g3 * t_f, f4 + g4 * t_f
    s = sliding_variable(d, x0, x1, x2, x3)
    lg = d["lam2"] * g3 + d["lam3"] * g4
    grad = _drift_gradient((arm, d, t_f), x0, x1, x2, x3)
    tau1, tau2 = torque_rate_terms(cyl, x0, x2, p1, p2)
    tau3_up = torque_rate_gain(cyl, x0, p1, p2, 1.0)
    tau3_down = torque_rate_gain(cyl, x0, p1, p2, -1.0)
    return t_f, a3, a4, s, lg, grad, tau1, tau2, tau3_up, tau3_down


class DirectSlidingMode(ModelBasedController):
    """Conventional sliding-mode spool law on σ = ṡ + c s (see module docstring).

    Parameters as :class:`~.model_based.ModelBasedController` (poles, a
    :class:`~.config.DirectSMCConfig`, or its options by name). ``__call__`` maps what the
    sensors read (an :class:`~mjflex.interface.Observation`) to a spool position [m].
    """

    name = "sliding-mode"
    config_type = DirectSMCConfig

    def _design(self, model: NominalModel, setup: Setup) -> DirectSMCDesign:
        return design_direct_smc(model, setup.theta_final, self.config)

    def _law(self, x: np.ndarray, obs: Observation) -> tuple[float, dict[str, float]]:
        model, d = self.model, self.design
        lam = d.lam
        h = model.hyd
        t_f, a3, a4, s, lg, grad, tau1, tau2, tau3_up, tau3_down = _law_terms(
            model.arm.record, d.record, model.cylinder_record, float(x[0]), float(x[1]),
            float(x[2]), float(x[3]), float(obs.p1), float(obs.p2))
        s_dot = lam[0] * x[2] + x[3] + lam[2] * a3 + lam[3] * a4
        sigma = s_dot + d.c * s
        xdot = np.array([x[2], x[3], a3, a4])
        # σ̇'s state part; numpy's dot, as the reference trajectories were computed
        rest = (lam[0] * a3 + a4 + float(np.array(grad) @ xdot) + lg * (tau1 + h.beta_e * tau2)
                + d.c * s_dot)
        switch = -d.K * max(-1.0, min(1.0, sigma / d.phi)) * math.copysign(1.0, lg)
        # x_eq from σ̇ = 0. τ3 > 0 in both valve branches, so x_eq has the sign of −rest/λᵀĝ;
        # the branch must follow the sign of the whole spool x_eq + switch: try x_eq's branch,
        # and if the switching term flips the sign, redo x_eq on the other branch.
        spool = switch
        if d.equivalent_control:
            direction = 1.0 if -rest / lg >= 0.0 else -1.0
            for _ in range(2):
                tau3 = tau3_up if direction > 0.0 else tau3_down
                x_eq = -rest / (lg * h.beta_e * tau3) if tau3 > 0.0 else 0.0
                spool = x_eq + switch
                if (spool >= 0.0) == (direction > 0.0):
                    break
                direction = -direction
        spool = max(-d.spool_limit, min(d.spool_limit, spool))
        return spool, {"s": s, "sigma": sigma, "T_f": t_f}

    def gains(self) -> dict[str, Any]:
        out = super().gains()
        out["surface"] = "sigma = s_dot + c s (relative degree 1 in the spool)"
        return out

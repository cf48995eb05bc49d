"""The paper's hybrid controller: sliding-mode virtual torque + backstepping spool law.

Step 1 (Eqs. 23-34, 47): on the nominal one-mode arm (m̂_p, β̂_e), the virtual torque
T_v = T_su + T_s with T_su = −λᵀf̂ / λᵀĝ (Eq. 30) and T_s = −k sat(s/ε) sign(λᵀĝ) (Eq. 33 with
the ERRATA sign), s = λᵀ(x − x_d) (Eq. 25). Deviation: the boundary layer uses the smooth
sat(u) = tanh(u) instead of Eq. 47's piecewise-linear one: backstepping differentiates T_v, and
the kink of Eq. 47 at |s| = ε makes ∂T_v/∂x jump, which made the spool chatter (19 reversals/s
for m_p = 600 kg on the analytic plant; 0.6/s with tanh).

Step 2 (Eqs. 35-46, corrected): z = T_f − T_v and the spool

    x_v = −(1/τ3) [τ2 + χ3/β̂_e + (K1 + η2) z + η1 z χ3²]                   (Eq. 43, ERRATA)
    χ3 = τ1 + s λᵀĝ − (∂T_v/∂x)ᵀ (f̂ + ĝ T_f)

Deviation: Ṫ_v is predicted with the measured torque T_f = T_v + z (Eq. 37a uses T_v + z too);
the printed law drops the z part and leaves −(∂T_v/∂x)ᵀĝ z² to be dominated through Eq. 44.
With T_f, ż = −s λᵀĝ − β_e (K1 + η2) z + (model errors), so on the nominal model
V̇_a = −k |λᵀĝ| s tanh(s/ε) − β_e (K1 + η2) z² <= 0 (Eq. 45 with C = 0); η2 is still chosen
from Eq. 44, which keeps the loop stable if that cancellation is imperfect.
τ3 > 0 in both valve branches, so sign(x_v) = −sign(bracket) picks the g1/g2 branch of Eq. 15
before τ3 is evaluated.

What a real valve needs and the paper omits (each reported in ``gains()``): a spool travel limit,
T_v limited to the torque the cylinder can deliver at P_s, and (in the rollout) a run that leaves
the stroke stops as failed. ``docs/controller.md`` gives the derivation and the gain choice.

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005) 759-775, Eqs. 23-47.
Krstić, Kanellakopoulos, Kokotović, *Nonlinear and Adaptive Control Design* (1995), Ch. 2.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mjflex._jit import jit
from mjflex._records import pack
from mjflex.analytic import ArmModel, arm_drift_and_input
from mjflex.controllers import surface
from mjflex.controllers.base import LAW_HYBRID, LawPack, Setup
from mjflex.controllers.config import HybridConfig
from mjflex.controllers.estimation import observer_step
from mjflex.controllers.model_based import ModelBasedController
from mjflex.controllers.nominal import NominalModel
from mjflex.controllers.surface import SURFACE_FIELDS, sliding_variable
from mjflex.hydraulics import cylinder_torque, torque_rate_gain, torque_rate_terms
from mjflex.interface import Observation
from mjflex.table1 import BETA_RANGE, PAYLOAD_RANGE

__all__ = ["HYBRID_DTYPE", "HybridDesign", "design_hybrid", "virtual_torque", "spool_law",
           "HybridBackstepping"]

# The design as the compiled law reads it (HybridDesign.record): the surface, then the gains.
HYBRID_DTYPE = np.dtype(SURFACE_FIELDS + [
    ("k", "f8"),            # N·m, switching gain (Eq. 33)
    ("eps", "f8"),          # boundary layer, units of s (Eq. 47)
    ("K1", "f8"),           # 1/(Pa·s) (Eq. 43)
    ("eta1", "f8"),         # s/(Pa·(N·m)²) (Eq. 43)
    ("eta2", "f8"),         # 1/(Pa·s) (Eq. 44)
    ("spool_limit", "f8"),  # m, valve travel
    ("measured", "f8"),     # 1: Ṫ_v predicted with the measured torque T_f, 0: with T_v
])


@dataclass(frozen=True)
class HybridDesign:
    """Gains and targets of the hybrid controller (all SI)."""

    poles: tuple[complex, ...]
    lam: tuple[float, float, float, float]  # [λ1, 1, λ2, λ3] (Eq. 25)
    theta_d: float
    q1_d: float
    k: float  # switching gain [N·m] (Eq. 33)
    eps: float  # boundary layer [units of s] (Eq. 47)
    K1: float  # [1/(Pa·s)] (Eq. 43)
    eta1: float  # [s/(Pa·(N·m)²)]
    eta2: float  # [1/(Pa·s)] (Eq. 44)
    spool_limit: float  # [m]
    sliding_rate: float  # k |λᵀĝ| / ε [1/s] at the target
    z_rate: float  # β̂ (K1 + η2) [1/s]
    sampling_number: float  # β_max (K1 + η2) T_s; limit cycles near ~1.4, < 1 enforced
    payload_hat: float
    beta_hat: float
    tv_rate_torque: str = "measured"  # Ṫ_v predicted with T_f ("measured") or T_v ("printed")

    @functools.cached_property
    def record(self):
        """The design as the compiled law takes it: a packed :data:`HYBRID_DTYPE` record."""
        lam = self.lam
        return pack(HYBRID_DTYPE, {
            "lam1": lam[0], "lam2": lam[2], "lam3": lam[3], "theta_d": self.theta_d,
            "q1_d": self.q1_d, "k": self.k, "eps": self.eps, "K1": self.K1, "eta1": self.eta1,
            "eta2": self.eta2, "spool_limit": self.spool_limit,
            "measured": 1.0 if self.tv_rate_torque == "measured" else 0.0})


def design_hybrid(model: NominalModel, theta_d: float, config: HybridConfig | None = None, *,
                  control_rate: float = 1000.0) -> HybridDesign:
    """Design the hybrid controller for target ``theta_d`` (a pure function: the config's poles
    and gains in, the design out; :class:`~.config.HybridConfig` by default), for a law sampled
    at ``control_rate`` [Hz].

    - λ by pole placement on the linearised nominal arm at (θ_d, q1_d) (:mod:`.surface`);
    - k covers the payload range of Table 1 at the target: k = margin · max |λᵀ(f + g T_su)| /
      |λᵀg| over m_p ∈ {0, 600} kg (the reaching condition s ṡ <= −η|s|, Eq. 34);
    - ε from the boundary-layer rate k |λᵀĝ| / ε = ``sliding_rate``;
    - η2 from Eq. 44: β_min η2 >= |(∂T_v/∂x)ᵀ ĝ| at the target (×1.2); K1 = z_rate / β̂ − η2;
    - η1 so that β̂ η1 χ3² adds ``eta1_share`` of ``z_rate`` at χ3 = (static torque)·sliding_rate;
    - the sampled z-loop must satisfy β_max (K1 + η2) T_s < 1 (else ValueError).

    ``tv_rate_torque="printed"`` predicts Ṫ_v with T_v as the printed Eq. 42-43 do (the default
    "measured" uses T_f = T_v + z, see the module docstring).
    """
    cfg = config if config is not None else HybridConfig()
    poles, sliding_rate, z_rate, k_margin = cfg.poles, cfg.sliding_rate, cfg.z_rate, cfg.k_margin
    spool_limit, eta1_share, tv_rate_torque = cfg.spool_limit, cfg.eta1_share, cfg.tv_rate_torque
    if tv_rate_torque not in ("measured", "printed"):
        raise ValueError(f"tv_rate_torque must be measured or printed, got {tv_rate_torque!r}")
    p, q1_d, lam, b = surface.target_surface(model, theta_d, poles)
    if not (sliding_rate > 0 and z_rate > 0 and k_margin >= 1 and spool_limit > 0):
        raise ValueError("sliding_rate, z_rate, spool_limit must be > 0 and k_margin >= 1")
    x_d = np.array([theta_d, q1_d, 0.0, 0.0])
    lg_hat = float(lam @ b)
    t_su = -_lam_f(model.arm, lam, x_d) / lg_hat
    worst = 0.0
    for m_p in PAYLOAD_RANGE:
        true = ArmModel.from_params(model.params.replace(payload=m_p))
        f3, f4, g3, g4 = true.drift_and_input(*x_d)
        lg = lam[2] * g3 + lam[3] * g4
        worst = max(worst, abs(lam[2] * f3 + lam[3] * f4 + lg * t_su) / abs(lg))
    k = k_margin * worst
    eps = k * abs(lg_hat) / sliding_rate
    provisional = HybridDesign(tuple(p), tuple(lam), theta_d, q1_d, k, eps, 0.0, 0.0, 0.0,
                               spool_limit, sliding_rate, z_rate, 0.0, model.params.boom.payload,
                               model.hyd.beta_e)
    grad = _virtual_gradient(model, provisional, x_d)
    cross = abs(float(grad @ np.array([0.0, 0.0, b[2], b[3]])))
    eta2 = 1.2 * cross / BETA_RANGE[0]
    K1 = z_rate / model.hyd.beta_e - eta2
    if K1 <= 0.0:
        raise ValueError(f"z_rate {z_rate:g}/s is too slow for Eq. 44 (needs β̂ η2 = "
                         f"{model.hyd.beta_e * eta2:.3g}/s); raise z_rate")
    sampling = BETA_RANGE[1] * (K1 + eta2) / control_rate
    if sampling >= 1.0:
        raise ValueError(f"z-loop too fast for {control_rate:g} Hz sampling: β_max (K1 + η2) T_s "
                         f"= {sampling:.3g} (keep < 1)")
    static = abs(t_su)
    eta1 = eta1_share * z_rate / (model.hyd.beta_e * (static * sliding_rate) ** 2)
    return HybridDesign(tuple(p), tuple(float(v) for v in lam), theta_d, q1_d, float(k),
                        float(eps), float(K1), float(eta1), float(eta2), spool_limit,
                        sliding_rate, z_rate, float(sampling), model.params.boom.payload,
                        model.hyd.beta_e, tv_rate_torque)


def _lam_f(arm: ArmModel, lam: np.ndarray, x: np.ndarray) -> float:
    f3, f4, _, _ = arm.drift_and_input(*x)
    return lam[0] * x[2] + lam[1] * x[3] + lam[2] * f3 + lam[3] * f4


# Compiled cores on records (arm: ArmModel.record, cylinder: NominalModel.cylinder_record, design:
# HybridDesign.record); the wrappers below keep the readable signatures and hand the records over
# packed (mjflex._records).

@jit
def _virtual_core(arm, d, cyl, theta, q1, thd, q1d):
    f3, f4, g3, g4 = arm_drift_and_input(arm, theta, q1, thd, q1d)
    lam1, lam2, lam3 = d["lam1"], d["lam2"], d["lam3"]
    lg = lam2 * g3 + lam3 * g4
    s = sliding_variable(d, theta, q1, thd, q1d)
    t_su = -(lam1 * thd + q1d + lam2 * f3 + lam3 * f4) / lg
    t_s = -d["k"] * math.tanh(s / d["eps"]) * math.copysign(1.0, lg)
    # the torque the cylinder can deliver: one chamber at P_s, the other at P_r
    ps, pr = cyl["supply_pressure"], cyl["tank_pressure"]
    lo, hi = cylinder_torque(cyl, pr, ps, theta), cylinder_torque(cyl, ps, pr, theta)
    return max(lo, min(hi, t_su + t_s)), s, lg


@jit
def _virtual_only(args, theta, q1, thd, q1d):
    return _virtual_core(args[0], args[1], args[2], theta, q1, thd, q1d)[0]


_virtual_gradient_of = surface.make_central_gradient(_virtual_only)  # ∂T_v/∂x


@jit
def _gradient_core(arm, d, cyl, x0, x1, x2, x3):
    return _virtual_gradient_of((arm, d, cyl), x0, x1, x2, x3)


@jit
def _spool_core(arm, d, cyl, x0, x1, x2, x3, p1, p2):
    t_v, s, lg = _virtual_core(arm, d, cyl, x0, x1, x2, x3)
    d0, d1, d2, d3 = _gradient_core(arm, d, cyl, x0, x1, x2, x3)
    t_f = cylinder_torque(cyl, p1, p2, x0)
    z = t_f - t_v
    f3, f4, g3, g4 = arm_drift_and_input(arm, x0, x1, x2, x3)
    torque = t_f if d["measured"] != 0.0 else t_v
    # nominal ẋ under that torque (module docstring, D2)
    tv_dot = d0 * x2 + d1 * x3 + d2 * (f3 + g3 * torque) + d3 * (f4 + g4 * torque)
    tau1, tau2 = torque_rate_terms(cyl, x0, x2, p1, p2)
    chi3 = tau1 + s * lg - tv_dot
    bracket = (tau2 + chi3 / cyl["beta_e"] + (d["K1"] + d["eta2"]) * z
               + d["eta1"] * z * chi3 * chi3)
    direction = -1.0 if bracket > 0.0 else 1.0
    tau3 = torque_rate_gain(cyl, x0, p1, p2, direction)
    limit = d["spool_limit"]
    spool = -bracket / tau3 if tau3 > 0.0 else direction * limit
    return max(-limit, min(limit, spool)), t_v, s, z, t_f


@jit
def hybrid_tick(arm, d, cyl, built, gain, x, mem, scalars, theta, tip, p1, p2, q1, thd, q1d):
    """One tick of :class:`HybridBackstepping` from what the sensors read: the observer's step
    (:func:`~.estimation.observer_step`, driven by T_f of the cylinder as built, ``built``) when
    ``scalars`` = (dt, C1, observer) says so, else the raw states (θ, q1, θ̇, q̇1), then the
    spool law (:func:`_spool_core`). Returns (x_v, T_v, s, z, T_f); the one path of the
    controller, called from Python and from the compiled tick loop alike."""
    if scalars[2] != 0.0:
        observer_step(arm, gain, x, mem, scalars[0], scalars[1], theta, tip,
                      cylinder_torque(built, p1, p2, theta))
        return _spool_core(arm, d, cyl, x[0], x[1], x[2], x[3], p1, p2)
    return _spool_core(arm, d, cyl, theta, q1, thd, q1d, p1, p2)


@jit
def _hybrid_entry(arm, d, cyl, built, gain, x, mem, scalars, theta, tip, p1, p2, q1, thd, q1d):
    return hybrid_tick(arm[0], d[0], cyl[0], built[0], gain, x, mem, scalars, theta, tip, p1,
                       p2, q1, thd, q1d)


HYBRID_DIAGNOSTICS = ("T_v", "s", "z", "T_f")


@jit
def _virtual_entry(arm, d, cyl, theta, q1, thd, q1d):
    return _virtual_core(arm[0], d[0], cyl[0], theta, q1, thd, q1d)


@jit
def _gradient_entry(arm, d, cyl, x0, x1, x2, x3):
    return _gradient_core(arm[0], d[0], cyl[0], x0, x1, x2, x3)


@jit
def _spool_entry(arm, d, cyl, x0, x1, x2, x3, p1, p2):
    return _spool_core(arm[0], d[0], cyl[0], x0, x1, x2, x3, p1, p2)


def virtual_torque(model: NominalModel, design: HybridDesign,
                   x: np.ndarray | tuple) -> tuple[float, float, float]:
    """``(T_v, s, λᵀĝ)`` at state ``x`` (Eqs. 25, 26, 30, 33, 47), T_v within the cylinder's
    torque range at P_s."""
    return _virtual_entry(model.arm.record, design.record, model.cylinder_record,
                          *map(float, x))


def _virtual_gradient(model: NominalModel, design: HybridDesign, x: np.ndarray) -> np.ndarray:
    """∂T_v/∂x by central differences (steps 1e-6 rad, 1e-8, 1e-6 rad/s, 1e-6 /s; checked in
    the tests against Richardson-extrapolated differences)."""
    return np.array(_gradient_entry(model.arm.record, design.record, model.cylinder_record,
                                    *map(float, x)))


def spool_law(model: NominalModel, d: HybridDesign, x: np.ndarray, p1: float,
              p2: float) -> tuple[float, dict[str, float]]:
    """The backstepping spool x_v (Eq. 43, corrected) and the signals behind it."""
    spool, t_v, s, z, t_f = _spool_entry(model.arm.record, d.record, model.cylinder_record,
                                         float(x[0]), float(x[1]), float(x[2]), float(x[3]),
                                         float(p1), float(p2))
    return spool, {"T_v": t_v, "s": s, "z": z, "T_f": t_f}


class HybridBackstepping(ModelBasedController):
    """The hybrid sliding-mode + backstepping controller (Fig. 3) on the nominal model.

    ``reset`` designs the gains for the run's target (:func:`design_hybrid`); each call maps the
    state (θ, q1, θ̇, q̇1) and the measured pressures to a spool position [m]. Parameters as
    :class:`~.model_based.ModelBasedController` (poles, a :class:`~.config.HybridConfig`, or
    its options by name: identification, observer, gains).

    Examples
    --------
    Case B of Fig. 5 on the analytic plant, its gains designed at reset:

    >>> import math
    >>> from mjflex.controllers import CASE_B, HybridBackstepping
    >>> from mjflex.params import Params
    >>> from mjflex.plants import AnalyticPlant
    >>> from mjflex.rollout import rollout
    >>> traj = rollout(AnalyticPlant(Params()), HybridBackstepping(CASE_B), theta0=math.radians(30),
    ...                theta_final=math.radians(60), duration=2.0)
    >>> abs(math.degrees(traj.theta[-1]) - 60.0) < 0.05     # settled at the target
    True
    """

    name = "backstepping"
    config_type = HybridConfig

    def _design(self, model: NominalModel, setup: Setup) -> HybridDesign:
        return design_hybrid(model, setup.theta_final, self.config,
                             control_rate=setup.params.sim.control_rate)

    def reset(self, setup: Setup) -> None:
        super().reset(setup)
        self._pack = self._make_pack()

    def set_target(self, theta_final: float) -> None:
        super().set_target(theta_final)
        self._pack = self._make_pack()

    def _make_pack(self) -> LawPack:
        obs = self.observer
        dt = 1.0 / self._setup.params.sim.control_rate
        if obs is None:  # placeholders: the law reads the raw states
            gain, x, mem = np.zeros((4, 2)), np.zeros(4), np.zeros(2)
        else:
            gain, x, mem = obs.gain, obs.x, obs.mem
        scalars = np.array([dt, self.model.arm.C1, 0.0 if obs is None else 1.0])
        return LawPack(LAW_HYBRID, scalars, HYBRID_DIAGNOSTICS, self.model.arm.record,
                       self.design.record, self.model.cylinder_record, self._cylinder, gain,
                       x, mem)

    def compiled_law(self) -> LawPack:
        """The law as the compiled tick loop runs it (:func:`hybrid_tick`; ``scalars`` = dt,
        C1, observer on)."""
        return self._pack

    def __call__(self, meas: Observation) -> float:
        p = self._pack
        spool, t_v, s, z, t_f = _hybrid_entry(
            p.arm, p.design, p.cyl, p.built, p.gain, p.x, p.mem, p.scalars, float(meas.theta),
            float(meas.tip_deflection), float(meas.p1), float(meas.p2), float(meas.q1),
            float(meas.theta_dot), float(meas.q1_dot))
        self.diagnostics = {"T_v": t_v, "s": s, "z": z, "T_f": t_f}
        return spool

    def gains(self) -> dict[str, Any]:
        out = super().gains()
        out["desired_state"] = "static sag at theta_d (q1_d), zero rates"
        out["torque_limit"] = "T_v within the cylinder torque at P_s"
        return out

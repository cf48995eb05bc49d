"""What the controller knows about the plant it runs on: payload, stiffness, and its state.

A crane has a root joint encoder (θ), a tip-deflection (or root-strain) sensor (w), and chamber
pressure transducers (P1, P2). From these, before and during the move:

- :func:`identify_payload`: m̂_p from the holding torque at rest (a load-moment indicator),
  the static torque balance of the one-mode arm (Eq. 13, corrected, θ̇ = q̇1 = 0);
- :func:`calibrate_stiffness`: EI of the controller's model scaled so its static tip sag at rest
  equals the measured one (the one-mode model is ~1.7 % stiff against the N = 10 chain; the
  steady angle error is ~250 × the q1 model error, so this matters);
- :class:`ModalObserver`: a state estimator on the controller's own one-mode model, driven by
  the torque measured from the pressures and corrected by θ and w with a steady-state Kalman gain.

Why a steady-state gain on the nonlinear model: the prediction integrates the nonlinear nominal
model (gravity and geometry change over the 30° move), while the gain only has to be right in
size: the linearisation at the target varies little over the move (the nominal A matrix changes
by < 3 % between 30° and 60°), so one discrete algebraic Riccati solution serves the whole run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjflex._jit import jit
from mjflex.analytic import ArmModel, arm_drift_and_input, make_rk4_step
from mjflex.controllers.config import ObserverConfig
from mjflex.controllers.surface import linearize
from mjflex.hydraulics.geometry import CylinderGeometry
from mjflex.params import Params

__all__ = ["identify_payload", "calibrate_stiffness", "ObserverDesign", "design_observer",
           "ModalObserver", "OBSERVER_MEM", "observer_step"]


def identify_payload(arm: ArmModel, theta: float, tip_deflection: float, torque: float) -> float:
    """Payload [kg] that balances the measured holding ``torque`` at rest at ``theta``.

    v0 = g cosθ (m l/2 + m_p l) − g sinθ q1 (m/l E1 + m_p C1) = T_f with q1 = w / C1 is linear in
    m_p (Eq. 13 corrected, θ̇ = q̇1 = 0). A negative result (noise, a lifting wind) is reported as
    it is: the caller decides what to do with it.
    """
    q1 = tip_deflection / arm.C1
    c, s = math.cos(theta), math.sin(theta)
    base = arm.g * (c * arm.m_l * arm.length**2 / 2.0 - s * q1 * arm.m_l * arm.E1)
    per_kg = arm.g * (c * arm.length - s * q1 * arm.C1)
    if per_kg == 0.0:
        raise ValueError("cannot identify the payload from the holding torque without gravity "
                         "(gravity = 0): use --identify off")
    return (torque - base) / per_kg


def calibrate_stiffness(arm: ArmModel, theta: float, tip_deflection: float) -> float:
    """Scale of EI that makes the one-mode model's static tip sag at ``theta`` equal the
    measured ``tip_deflection`` (hub mount: w = −C1 g cosθ (m/l E1 + m_p C1) / (EI D1))."""
    model_sag = -arm.C1 * arm.g * math.cos(theta) * arm.gravity_modal / (arm.EI * arm.D1)
    if tip_deflection == 0.0 or model_sag / tip_deflection <= 0.0:
        raise ValueError(f"cannot calibrate EI from a tip deflection of {tip_deflection:g} m "
                         f"(the model sags {model_sag:g} m)")
    return model_sag / tip_deflection


@dataclass(frozen=True)
class ObserverDesign:
    """Discrete steady-state Kalman gain of the one-mode model at the target."""

    gain: np.ndarray  # (4, 2): state correction per (θ, w) innovation
    poles: np.ndarray  # continuous-time equivalents log(z)/T_s of the error dynamics [1/s]
    sigma_torque: float
    sigma_theta: float
    sigma_tip: float
    dt: float


def design_observer(arm: ArmModel, theta_d: float, q1_d: float, dt: float,
                    noise: ObserverConfig | None = None) -> ObserverDesign:
    """Steady-state Kalman gain for x = [θ, q1, θ̇, q̇1] with measurements y = [θ, C1 q1].

    Process noise (``noise``, :class:`~.config.ObserverConfig` by default): a white torque
    disturbance of ``sigma_torque`` [N·m] held over each tick, entering like the cylinder
    torque; measurement noise ``sigma_theta`` [rad], ``sigma_tip`` [m]. The defaults gave
    continuous-equivalent error poles ≈ −3 ± 2.9i and −36 ± 231i in a prototype; much faster or
    slower gains did not work on the chain.
    """
    noise = noise if noise is not None else ObserverConfig()
    sigmas = (noise.sigma_torque, noise.sigma_theta, noise.sigma_tip)
    a, b = linearize(arm, theta_d, q1_d)
    gain, poles = _kalman_gain(a, b, float(arm.C1), dt, sigmas)
    return ObserverDesign(gain, poles, *sigmas, dt)


def _kalman_gain(a: np.ndarray, b: np.ndarray, c1: float, dt: float,
                 sigmas: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`design_observer`'s gain (4, 2) and continuous-equivalent poles (4,) [1/s] of the
    model linearised as (A, B), computed once per platform and kept on disk
    (:mod:`mjflex._disk_cache`: a run's start-up then imports no SciPy and solves no Riccati
    equation; what it reads is what it would compute here, to the bit)."""
    from mjflex import _disk_cache

    key = repr((a.tolist(), b.tolist(), c1, dt, sigmas))
    stored = _disk_cache.load("observer", key)
    try:
        gain = np.array(stored["gain"], dtype=float).reshape(4, 2)
        poles = np.array(stored["re"], dtype=float) + 1j * np.array(stored["im"], dtype=float)
        if poles.shape == (4,) and np.all(np.isfinite(gain)) and np.all(np.isfinite(poles)):
            return gain, poles
    except (TypeError, KeyError, ValueError):  # none stored, or a damaged file
        pass
    from scipy import linalg  # ~0.1 s of imports, only when nothing is stored

    sigma_torque, sigma_theta, sigma_tip = sigmas
    phi = linalg.expm(a * dt)
    # ZOH input matrix: ∫0^dt e^{Aτ} dτ B via the augmented exponential
    aug = np.zeros((5, 5))
    aug[:4, :4] = a * dt
    aug[:4, 4] = b * dt
    gamma = linalg.expm(aug)[:4, 4]
    c = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, c1, 0.0, 0.0]])
    q = np.outer(gamma, gamma) * sigma_torque**2
    r = np.diag([sigma_theta**2, sigma_tip**2])
    p = linalg.solve_discrete_are(phi.T, c.T, q, r)  # a priori covariance
    gain = p @ c.T @ np.linalg.inv(c @ p @ c.T + r)
    z = np.linalg.eigvals((np.eye(4) - gain @ c) @ phi)
    poles = np.log(z.astype(complex)) / dt
    _disk_cache.store("observer", key, {"gain": gain.ravel().tolist(),
                                        "re": poles.real.tolist(), "im": poles.imag.tolist()})
    return gain, poles


@jit
def _held_torque_rhs(args, x):
    """ẋ = (θ̇, q̇1, f3 + g3 u, f4 + g4 u) of the nominal arm under the held torque u (Eq. 23);
    ``args`` = (arm record, u)."""
    arm, u = args
    f3, f4, g3, g4 = arm_drift_and_input(arm, x[0], x[1], x[2], x[3])
    return x[2], x[3], f3 + g3 * u, f4 + g4 * u


_held_torque_step = make_rk4_step(_held_torque_rhs)


@jit
def observer_step(arm, gain, x, mem, dt, c1, theta, tip, torque):
    """One tick of :class:`ModalObserver` in place on ``x`` (θ, q1, θ̇, q̇1): RK4 (two substeps,
    :func:`~mjflex.analytic.make_rk4_step`) of the nominal model under the torque held since the
    last tick, then the Kalman correction on the measured (θ, w); ``torque`` (measured now)
    drives the next prediction. ``arm`` is an :data:`~mjflex.analytic.ARM_DTYPE` record, ``mem``
    the observer's memory :data:`OBSERVER_MEM` (updated)."""
    if mem[0] != 0.0:
        args = (arm, mem[1])
        scratch = np.empty_like(x)
        for _ in range(2):
            _held_torque_step(args, x, dt / 2, scratch)
    e0 = theta - x[0]
    e1 = tip - c1 * x[1]
    for i in range(4):
        x[i] = x[i] + (gain[i, 0] * e0 + gain[i, 1] * e1)
    mem[0] = 1.0
    mem[1] = torque


@jit
def _observer_entry(arm, gain, x, mem, dt, c1, theta, tip, torque):
    observer_step(arm[0], gain, x, mem, dt, c1, theta, tip, torque)


OBSERVER_MEM = ("started", "torque")  # the observer's memory besides x̂: 1 after the first
# tick, and the torque [N·m] measured then, held over the next prediction


class ModalObserver:
    """x̂ of the one-mode model: predict with the nonlinear model under the measured torque
    (RK4, two substeps per tick), correct with the steady-state Kalman gain on (θ, w).

    Its state lives in arrays (``x``, ``mem``: :data:`OBSERVER_MEM`, ``gain``) that the Python
    call and the compiled tick loop (:mod:`mjflex.plants.tick_loop`) update in place alike."""

    def __init__(self, arm: ArmModel, design: ObserverDesign, x0: np.ndarray) -> None:
        self.arm = arm
        self.design = design
        self.x = np.array(x0, dtype=float)
        self.mem = np.zeros(len(OBSERVER_MEM))
        self.gain = np.array(design.gain, dtype=float)  # its own: retune writes in place

    def retune(self, design: ObserverDesign) -> None:
        """Take a new gain (a new operating point) and keep the estimate."""
        self.design = design
        self.gain[:] = design.gain

    def update(self, theta: float, tip_deflection: float, torque: float) -> np.ndarray:
        """Advance to this tick with last tick's torque, then correct with the measured θ and w;
        ``torque`` (from the measured pressures) drives the next prediction."""
        _observer_entry(self.arm.record, self.gain, self.x, self.mem, self.design.dt,
                        self.arm.C1, float(theta), float(tip_deflection), float(torque))
        return self.x


def payload_from_pressures(params: Params, theta: float, p1: float, p2: float) -> float:
    """Payload [kg] from the holding pressures at rest (rigid boom): the hydraulic torque
    (P1 A_bore − P2 A_rod) ∂y/∂θ = g cos θ (m l / 2 + m_p l) solved for m_p, at least 0 (the
    belief's nominal where cos θ ≈ 0). Friction makes it uncertain by ± F_c ∂y/∂θ / (g l cos θ)
    (± 28 kg as built at 30 deg). ``params``: the controller's belief."""
    b, h = params.boom, params.hydraulics
    y_t = CylinderGeometry.from_params(b, h).derivatives(theta)[1]
    torque = (p1 * h.area_bore - p2 * h.area_rod) * y_t
    per_kg = b.gravity * b.length * math.cos(theta)
    if per_kg <= 1e-9:
        return b.payload
    return max(0.0, (torque - b.gravity * b.mass * b.length / 2.0 * math.cos(theta)) / per_kg)

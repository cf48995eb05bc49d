"""What the env's policy sees: the readings, the target and their rates, raw (SI) or scaled.

The observation of :class:`~mjflex.gym.FlexBoomEnv` (:data:`OBS_NAMES`)::

    [θ, w, P1, P2, θ_target, θ̇, ẇ]     rad, m, Pa, Pa, rad, rad/s, m/s   (observation="raw")

θ, w, P1, P2 are what the sensors read after the step; θ_target the target in force for the next
step; θ̇ and ẇ the readings' rates over the step, (reading − reading one step before) /
control_period: the mean rate over the held action, a moving average one step long (0 at the
reset). With ``observation="scaled"`` (the default) each component is mapped to order one by
:class:`ObservationScale`, from the episode's parameters (no preset table):

- θ and θ_target: (θ − θ_mid) / θ_half, the stroke [θ_min, θ_max] onto [−1, 1];
- P1, P2: (P − P_tank) / (P_s − P_tank), tank onto 0 and the supply setting onto 1 (a port
  relief above P_s reads a little over 1);
- w, θ̇, ẇ: asinh(x / scale), linear within one scale and logarithmic beyond it: a held boom
  reads ~1, an impact at an end stop ~5 instead of ~100. The scales: w_ref the cantilever's
  static tip deflection with its payload, g (m_b L³/8 + m_p L³/3) / EI (a uniform beam under its
  own weight and a tip load, Gere & Timoshenko, Mechanics of Materials, table G-1); θ̇_ref =
  θ_half per second; ẇ_ref = w_ref ω_1 with ω_1 = sqrt(3 EI/L³ / (m_p + 0.236 m_b)), the
  cantilever's first mode with a tip mass (Rayleigh's estimate, Blevins, Formulas for Natural
  Frequency and Mode Shape, table 8-8).

Measured with uniform random actions held 20 ms, 12 randomised episodes of 2 s per preset: the
largest |component| was 6.2 on ``paper`` (its tip rate, ~60 m/s raw: the 600 MPa supply swings
the boom hard), 2.7 on ``realistic``, 1.9 on ``mobile``; ``tests/test_gym_steps.py`` holds
every component within ±8 on all three.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjflex.params import Params

__all__ = ["OBS_NAMES", "OBSERVATIONS", "ObservationScale"]

OBS_NAMES = ("theta", "tip_deflection", "p1", "p2", "theta_target", "theta_rate", "tip_rate")
OBSERVATIONS = ("scaled", "raw")
PRESSURE_BOUND = 1.0e10  # Pa: far beyond any pressure of a run that does not diverge
RATE_BOUND = (1.0e3, 1.0e4)  # rad/s, m/s: far beyond any rate of a run that does not diverge


@dataclass(frozen=True)
class ObservationScale:
    """The scales of the scaled observation (module docstring), SI units: the stroke's middle
    ``theta_mid`` and half ``theta_half`` [rad], tank and supply pressure [Pa], the static tip
    deflection ``w_ref`` [m], ``theta_rate_ref`` [rad/s], ``tip_rate_ref`` [m/s]."""

    theta_mid: float
    theta_half: float
    p_tank: float
    p_supply: float
    w_ref: float
    theta_rate_ref: float
    tip_rate_ref: float

    @classmethod
    def of(cls, params: Params) -> ObservationScale:
        b, h = params.boom, params.hydraulics
        length, g = b.length, b.gravity if b.gravity > 0.0 else 9.81
        w_ref = g * (b.mass * length ** 3 / 8.0 + b.payload * length ** 3 / 3.0) / b.EI
        omega_1 = math.sqrt(3.0 * b.EI / length ** 3 / (b.payload + 0.236 * b.mass))
        half = 0.5 * (h.theta_max - h.theta_min)
        return cls(theta_mid=0.5 * (h.theta_max + h.theta_min), theta_half=half,
                   p_tank=h.tank_pressure, p_supply=h.supply_pressure, w_ref=w_ref,
                   theta_rate_ref=half, tip_rate_ref=w_ref * omega_1)

    def scaled(self, raw: np.ndarray) -> np.ndarray:
        """The scaled observation of a raw one (:data:`OBS_NAMES` order, the last axis)."""
        out = np.empty_like(raw, dtype=float)
        dp = self.p_supply - self.p_tank
        out[..., 0] = (raw[..., 0] - self.theta_mid) / self.theta_half
        out[..., 1] = np.arcsinh(raw[..., 1] / self.w_ref)
        out[..., 2] = (raw[..., 2] - self.p_tank) / dp
        out[..., 3] = (raw[..., 3] - self.p_tank) / dp
        out[..., 4] = (raw[..., 4] - self.theta_mid) / self.theta_half
        out[..., 5] = np.arcsinh(raw[..., 5] / self.theta_rate_ref)
        out[..., 6] = np.arcsinh(raw[..., 6] / self.tip_rate_ref)
        return out

    def bounds(self, kind: str, boom_length: float) -> tuple[np.ndarray, np.ndarray]:
        """The observation space's (low, high) for ``kind`` ("raw" or "scaled"): θ and the
        target in [0, π], w within ±boom length, pressures and rates far beyond a run that does
        not diverge."""
        high = np.array([math.pi, boom_length, PRESSURE_BOUND, PRESSURE_BOUND, math.pi,
                         RATE_BOUND[0], RATE_BOUND[1]])
        low = np.array([0.0, -boom_length, -PRESSURE_BOUND, -PRESSURE_BOUND, 0.0,
                        -RATE_BOUND[0], -RATE_BOUND[1]])
        if kind == "raw":
            return low, high
        return self.scaled(low), self.scaled(high)

"""The crane's sensors: what a controller measures from the plant's true state.

Root joint encoder (θ), tip-deflection sensor (w), chamber pressure transducers (P1, P2), each
with optional white Gaussian noise and quantisation (``sensor_noise``, ``sensor_resolution``,
off by default; reference levels in :data:`NOISE` and :data:`RESOLUTION`). Rates and q1 are
passed through untouched: they are plant states, not sensors, and only a controller run with
``observer=False`` reads them.
"""

from __future__ import annotations

import math

import numpy as np

from mjflex._jit import jit
from mjflex.interface import Observation
from mjflex.params import Params

__all__ = ["SensorModel", "NOISE", "RESOLUTION", "read_sensors"]

# σ at sensor_noise = 1: a 16-bit absolute encoder, a tip laser/GNSS at 1 mm, a 0.1 MPa
# pressure transducer; steps at sensor_resolution = 1: 16 bits per turn, 0.1 mm, 16 bits of P_s.
NOISE = {"theta": 1.0e-4, "tip_deflection": 1.0e-3, "pressure": 1.0e5}
RESOLUTION = {"theta": 2 * math.pi / 2**16, "tip_deflection": 1.0e-4,
              "pressure_of_supply": 2**-16}


class SensorModel:
    """Noisy, quantised copy of an :class:`Observation` (identity when both scales are 0)."""

    def __init__(self, params: Params) -> None:
        sim = params.sim
        ps = params.hydraulics.supply_pressure
        self.active = sim.sensor_noise > 0.0 or sim.sensor_resolution > 0.0
        self._rng = np.random.default_rng(sim.seed)
        self._pending = np.zeros(0)  # draws handed back (give_back), used before new ones
        self._sigma = (NOISE["theta"] * sim.sensor_noise,
                       NOISE["tip_deflection"] * sim.sensor_noise,
                       NOISE["pressure"] * sim.sensor_noise)
        self._step = (RESOLUTION["theta"] * sim.sensor_resolution,
                      RESOLUTION["tip_deflection"] * sim.sensor_resolution,
                      RESOLUTION["pressure_of_supply"] * ps * sim.sensor_resolution)

    @property
    def sigma(self) -> np.ndarray:
        """σ of (θ [rad], w [m], P [Pa]) noise."""
        return np.array(self._sigma)

    @property
    def resolution(self) -> np.ndarray:
        """Quantisation steps of (θ [rad], w [m], P [Pa]), 0 where none."""
        return np.array(self._step)

    def noise_block(self, ticks: int) -> np.ndarray:
        """(ticks, 4) standard normal draws for (θ, w, P1, P2) of the next ``ticks`` readings,
        0 for a channel without noise: the numbers the readings would draw one by one, in the
        same order from the same generator (for :func:`read_sensors` in a compiled loop)."""
        out = np.zeros((ticks, 4))
        channels = self._channels()
        if channels and ticks > 0:
            out[:, channels] = self._draw(ticks * len(channels)).reshape(ticks, len(channels))
        return out

    def give_back(self, block: np.ndarray) -> None:
        """Return the unread rows of a :meth:`noise_block` (a compiled loop stopped early):
        the next readings use them first, as if they had never been drawn."""
        rows = np.asarray(block)[:, self._channels()].ravel()
        self._pending = np.concatenate([rows, self._pending])

    def _channels(self) -> list[int]:
        return [i for i, c in enumerate((0, 1, 2, 2)) if self._sigma[c]]

    def _draw_one(self) -> float:
        if not self._pending.size:
            return float(self._rng.standard_normal())
        return float(self._draw(1)[0])

    def _draw(self, n: int) -> np.ndarray:
        held, self._pending = self._pending[:n], self._pending[n:]
        if held.size == n:
            return held
        return np.concatenate([held, self._rng.standard_normal(n - held.size)])

    def _read(self, value: float, i: int) -> float:
        if self._sigma[i]:
            value += self._sigma[i] * self._draw_one()
        if self._step[i]:
            value = self._step[i] * round(value / self._step[i])
        return value

    def __call__(self, obs: Observation) -> Observation:
        if not self.active:
            return obs
        return obs._replace(theta=self._read(obs.theta, 0),
                            tip_deflection=self._read(obs.tip_deflection, 1),
                            p1=self._read(obs.p1, 2), p2=self._read(obs.p2, 2))


@jit
def read_sensors(sigma, step, noise, theta, tip, p1, p2):
    """What :class:`SensorModel` reads from (θ, w, P1, P2), with this reading's standard normal
    draws ``noise`` (4,) (:meth:`SensorModel.noise_block`), for a compiled loop; the same
    arithmetic as the Python call (``np.rint`` rounds half to even as ``round`` does)."""
    values = (theta, tip, p1, p2)
    out = [0.0, 0.0, 0.0, 0.0]
    for j in range(4):
        c = 2 if j >= 2 else j
        value = values[j]
        if sigma[c] != 0.0:
            value += sigma[c] * noise[j]
        if step[c] != 0.0:
            value = step[c] * np.rint(value / step[c])
        out[j] = value
    return out[0], out[1], out[2], out[3]

"""Metrics of the output contract (DESIGN.md, 'Metric definitions').

All thresholds are keywords with DESIGN's defaults. The settling time is ``None`` (JSON null)
for a run that never settles or stopped early; the other metrics of a run that stopped early
describe the trajectory up to where it stopped (``failed`` and ``failure`` say so).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjflex.rollout import Trajectory

__all__ = ["settling_time", "overshoot_pct", "spool_reversals", "residual_vibration",
           "compute_metrics"]


def settling_time(t: np.ndarray, theta: np.ndarray, theta0: float, theta_final: float,
                  band: float = 0.02) -> float | None:
    """First time after which |θ − θ_final| stays within ``band``·|θ_final − θ0| to the end.

    ``None`` if the last sample is outside the band (never settled within the run). A hold
    (θ_final = θ0) has no step to scale the band: it uses ``band`` × 1° instead.
    """
    step = abs(theta_final - theta0)
    tol = band * (step if step > 0.0 else math.radians(1.0))
    outside = np.abs(theta - theta_final) > tol
    if outside[-1]:
        return None
    idx = np.flatnonzero(outside)
    return float(t[0] if idx.size == 0 else t[idx[-1] + 1])


def overshoot_pct(theta: np.ndarray, theta0: float, theta_final: float) -> float:
    """max over the run of (θ − θ_final)·sign(step) as % of |step|, floored at 0."""
    step = theta_final - theta0
    if step == 0.0:
        return 0.0
    return max(0.0, float(np.max((theta - theta_final) * math.copysign(1.0, step)))
               / abs(step) * 100.0)


def spool_reversals(spool: np.ndarray, duration: float, threshold: float = 1e-3) -> float:
    """Sign changes of the spool's tick-to-tick increments per second.

    Increments smaller than ``threshold`` × peak |spool| are ignored (quantisation-level noise).
    """
    peak = float(np.max(np.abs(spool))) if spool.size else 0.0
    if peak == 0.0 or spool.size < 3:
        return 0.0
    inc = np.diff(spool)
    signs = np.sign(inc[np.abs(inc) >= threshold * peak])
    return float(np.count_nonzero(signs[1:] != signs[:-1])) / duration


def residual_vibration(t: np.ndarray, w: np.ndarray, window: float = 1.0) -> float:
    """Peak-to-peak of the tip deflection over the last ``window`` seconds of the run."""
    last = w[t >= t[-1] - window]
    return float(np.max(last) - np.min(last))


def compute_metrics(traj: Trajectory) -> dict[str, Any]:
    """Every metric of the ``simulate --json`` contract for one trajectory."""
    t, th = traj.t, traj.theta
    failed = traj.failure is not None
    p = np.concatenate([traj.p1, traj.p2])
    return {
        "settling_time_s": None if failed else settling_time(t, th, traj.theta0,
                                                             traj.theta_final),
        "overshoot_pct": overshoot_pct(th, traj.theta0, traj.theta_final),
        "final_error_deg": math.degrees(float(th[-1]) - traj.theta_final),
        "peak_tip_deflection_m": float(np.max(np.abs(traj.tip_deflection))),
        "residual_vibration_m": residual_vibration(t, traj.tip_deflection),
        "peak_torque_nm": float(np.max(np.abs(traj.torque))),
        "peak_spool_m": float(np.max(np.abs(traj.spool))),
        "spool_reversals_per_s": spool_reversals(traj.spool, max(float(t[-1] - t[0]), 1e-12)),
        "min_pressure_pa": float(np.min(p)),
        "max_pressure_pa": float(np.max(p)),
        "cavitation_time_s": traj.cavitation_time_s,
        "steps": traj.steps,
        "wall_time_s": traj.wall_time_s,
        "failed": failed,
        "failure": traj.failure,
    }

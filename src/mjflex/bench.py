"""Speed of a rollout against bare MuJoCo stepping of the same model (``mjflex bench``)."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import mujoco

from mjflex.mjcf import load_model
from mjflex.simulate import RunSpec, run

__all__ = ["bare_mujoco_seconds", "benchmark"]


def bare_mujoco_seconds(spec: RunSpec, steps: int, repeats: int = 3) -> float:
    """Best-of-``repeats`` wall time of ``steps`` bare ``mj_step`` calls on the run's model,
    made in C (``mj_step(m, d, nstep)``: no Python per step), from the same posture with a
    constant actuator force."""
    model, _ = load_model(spec.params)
    best = float("inf")
    for _ in range(repeats):
        data = mujoco.MjData(model)
        data.qpos[0] = spec.theta0
        data.ctrl[0] = 6.0e4
        mujoco.mj_forward(model, data)
        start = time.perf_counter()
        mujoco.mj_step(model, data, steps)
        best = min(best, time.perf_counter() - start)
    return best


def benchmark(spec: RunSpec, repeats: int = 3) -> dict[str, Any]:
    """Best-of-``repeats`` closed-loop wall time of ``spec`` on the MuJoCo plant, the same number
    of bare ``mj_step`` calls, their ratio and the real-time factor, and the analytic plant's
    time for the same run. A run that fails raises ValueError."""
    spec = replace(spec, plant="mujoco")
    first = run(spec)  # warms the compiled code and the model build
    if first.trajectory.failure:
        raise ValueError(f"the benchmarked run fails: {first.trajectory.failure}")
    steps = first.trajectory.steps
    # Interleaved, best of each: this machine's speed drifts by tens of per cent over seconds,
    # so timing all closed loops first and then all bare runs would bias the ratio.
    closed, bare = first.trajectory.wall_time_s, float("inf")
    for _ in range(repeats):  # each run's trajectory dropped once timed: memory stays one run's
        bare = min(bare, bare_mujoco_seconds(spec, steps, 1))
        closed = min(closed, run(spec).trajectory.wall_time_s)
    out: dict[str, Any] = {
        "controller": spec.controller,
        "preset": spec.preset,
        "compiled": first.trajectory.meta.get("compiled"),  # the plant's physics loop
        "tick_loop": first.trajectory.meta.get("tick_loop"),  # the controller's too
        "duration_s": spec.duration,
        "steps": steps,
        "closed_loop_s": closed,
        "bare_mujoco_s": bare,
        "overhead_ratio": closed / bare,
        "realtime_factor": spec.duration / closed,
        "us_per_step": 1e6 * closed / steps,
        "bare_us_per_step": 1e6 * bare / steps,
    }
    an = run(replace(spec, plant="analytic"))
    out["analytic_s"] = an.trajectory.wall_time_s
    out["analytic_realtime_factor"] = spec.duration / an.trajectory.wall_time_s
    return out

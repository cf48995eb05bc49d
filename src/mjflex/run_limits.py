"""What one run may ask for: simulated time, physics steps and memory, refused up front.

:func:`check_size` refuses, before anything is allocated, a run longer than
:data:`MAX_DURATION_S`, of more than :data:`MAX_PHYSICS_STEPS` physics steps, or runs whose
recorded trajectories (:func:`trajectory_bytes`) would not fit :data:`MEMORY_BUDGET_BYTES`.
"""

from __future__ import annotations

import math

from mjflex.params import Params

__all__ = ["MAX_DURATION_S", "MAX_PHYSICS_STEPS", "MEMORY_BUDGET_BYTES", "trajectory_bytes",
           "check_size"]

MAX_DURATION_S = 3600.0
"""Cap of simulated time per run [s]: an hour of crane work (a move takes seconds)."""

MAX_PHYSICS_STEPS = 1.0e9
"""Cap of physics steps per run (``duration / timestep``): at the 13-19 µs a closed-loop physics
step took on one core (``mjflex bench --duration 2``, backstepping and crane, on the two-core
machine this was written on), 10^9 steps are 3.6-5.3 hours; an hour simulated at the default
1e-4 s timestep is 3.6e7 steps."""

MEMORY_BUDGET_BYTES = 2 * 2**30
"""What the recorded trajectories of one command may take [bytes] (2 GiB)."""

_COLUMNS_PER_TICK = 48  # ~24 recorded series (signals, y, targets, diagnostics), held twice
# while the trajectory is assembled; 8 bytes each
_FRAME_RATE = 50.0  # the 3-D frames (mjflex.rollout): (links + 2) points x 3, held twice


def trajectory_bytes(params: Params, duration: float) -> int:
    """The memory [bytes] one run of ``duration`` seconds records (an upper estimate).

    Parameters
    ----------
    params : Params
        Read for ``sim.control_rate`` [Hz] and ``boom.links``.
    duration : float
        Simulated time [s].

    Returns
    -------
    int
        Bytes [B]: 8 x (48 values per control tick + 2 x (3 (links + 2) + 4) per 3-D frame
        at 50 Hz).
    """
    ticks = duration * params.sim.control_rate + 1
    frames = duration * _FRAME_RATE + 1
    return int(8 * (ticks * _COLUMNS_PER_TICK + frames * 2 * (3 * (params.boom.links + 2) + 4)))


def check_size(params: Params, duration: float, *, runs: int = 1,
               option: str = "duration") -> None:
    """Refuse (ValueError naming ``option``) a run longer than :data:`MAX_DURATION_S`, of more
    than :data:`MAX_PHYSICS_STEPS` physics steps (naming ``timestep`` too), or ``runs`` runs whose
    recorded trajectories would not fit :data:`MEMORY_BUDGET_BYTES`.

    Parameters
    ----------
    params : Params
        Read for ``sim.timestep`` [s], ``sim.control_rate`` [Hz] and ``boom.links``.
    duration : float
        Simulated time per run [s].
    runs : int
        How many such runs one command records (default 1).
    option : str
        The option the message blames (default ``"duration"``).

    Raises
    ------
    ValueError
        Too long, too many physics steps, or beyond the memory budget; the message says the
        most this allows.
    """
    if not math.isfinite(duration) or duration > MAX_DURATION_S:
        raise ValueError(f"{option} must be <= {MAX_DURATION_S:g} s of simulated time (the cap "
                         f"per run), got {duration:g}")
    dt = params.sim.timestep
    if duration / dt > MAX_PHYSICS_STEPS:
        raise ValueError(
            f"{option} {duration:g} s at timestep {dt:g} s is {duration / dt:.3g} physics steps, "
            f"beyond the cap of {MAX_PHYSICS_STEPS:.0e} per run (hours of computing at ~15 µs "
            f"a step); at most {MAX_PHYSICS_STEPS * dt:.4g} s at this timestep, or set "
            f"timestep >= {duration / MAX_PHYSICS_STEPS:.3g} s")
    need = runs * trajectory_bytes(params, duration)
    if need > MEMORY_BUDGET_BYTES:
        per_s = runs * (trajectory_bytes(params, 2.0) - trajectory_bytes(params, 1.0))
        most = max(0.0, (MEMORY_BUDGET_BYTES - runs * trajectory_bytes(params, 0.0)) / per_s)
        what = "the run" if runs == 1 else f"the {runs} runs"
        raise ValueError(
            f"{option} {duration:g} s: {what} at control_rate "
            f"{params.sim.control_rate:g} Hz would record {need / 2**30:.3g} GiB, beyond the "
            f"{MEMORY_BUDGET_BYTES / 2**30:g} GiB memory budget; at most {most:.4g} s here")

"""The model-based controller as a policy on the env's interface: the bar a learned policy beats.

:class:`BaselinePolicy` wraps the controller ``mjflex simulate`` runs
(:func:`mjflex.simulate.make_controller`, default the paper's ``backstepping``; any name of
:data:`mjflex.simulate.CONTROLLERS`) and feeds it only what the env gives a policy: each raw
observation [θ, w, P1, P2, θ_target, ...] (an env of ``observation="raw"`` and one control
tick a step, ``control_period=None``: the controllers run at their own rate) becomes a
:class:`~mjflex.interface.Observation` with those readings, the plant's time ``info["t"]`` (a
policy's clock: what it would count in ticks) and NaN for every state no sensor reads (rates,
q1, y, torque, spool, root moment), so a controller that
needed one fails loudly instead of peeking. A change of the observation's target is a new move
(``set_target``). At reset the controller is designed from ``info``: the crane as built
(``info["params"]``; the model-based controllers take the payload from their identification and
β̂_e from their nominal model, not from the true values there), its hold spool and the readings
at rest (``info["at_rest"]``, ``info["initial"]``) it identifies the payload from.

On the same case the env under this policy runs the trajectory ``mjflex simulate``
(:func:`mjflex.simulate.run`) does, tick for tick (tested): the sensors are read in the same
order, events act at the same ticks, and the action is chosen so that u·spool_max is the
controller's spool exactly where a double allows.

:func:`run_baseline` runs episodes (one :class:`~mjflex.gym.FlexBoomEnv`, or one episode per
sub-env of a :class:`~mjflex.gym.FlexBoomVectorEnv` in lockstep) and reports each one's return
and settling time (:func:`mjflex.metrics.compute_metrics` on the true state). It runs the
controller at its own rate, one control tick a step, on raw float64 observations, whatever the
given env's ``control_period``, ``observation`` and ``dtype`` (an env of the same configuration
otherwise, seeded alike, is made for it), and reports the return in the given env's units: the
tick-by-tick return divided by the env's ticks per step (the env's own reward definition), so a
learned policy's return on the env compares with it directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mjflex.controllers.base import Setup
from mjflex.interface import Observation
from mjflex.metrics import compute_metrics
from mjflex.rollout import Trajectory
from mjflex.simulate import CONTROLLERS, RunSpec, make_controller

__all__ = ["BaselinePolicy", "EpisodeResult", "baseline_policy", "run_baseline", "spool_action"]

_NAN = math.nan


def _measured(t: float, row) -> Observation:
    """What the sensors read (θ, w, P1, P2) at ``t`` as an Observation; NaN for the rest."""
    return Observation(float(t), float(row[0]), _NAN, _NAN, _NAN, float(row[1]), float(row[2]),
                       float(row[3]), _NAN, _NAN, _NAN, _NAN)


def spool_action(spool: float, spool_max: float) -> float:
    """u with u · spool_max == ``spool`` exactly when some double does, else the nearest."""
    u = spool / spool_max
    for _ in range(4):
        back = u * spool_max
        if back == spool:
            break
        u = math.nextafter(u, math.inf if back < spool else -math.inf)
    else:
        u = spool / spool_max
    return u


class BaselinePolicy:
    """``policy.reset(obs, info)`` at each reset, then ``action = policy(obs, info)`` each step
    (``info`` needs only ``"t"``). ``spec`` fields go to :class:`~mjflex.simulate.RunSpec`
    (``poles``, ``observer``, ``identify``, ``options``)."""

    def __init__(self, controller: str = "backstepping", **spec: Any) -> None:
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got "
                             f"{controller!r}")
        self.name, self.spec = controller, spec
        self.controller: Any = None

    def reset(self, obs: np.ndarray, info: dict[str, Any]) -> None:
        if info.get("observation", "raw") != "raw" or info.get(
                "control_period", 0.0) != 1.0 / info["params"].sim.control_rate:
            raise ValueError(
                "BaselinePolicy needs an env of observation='raw' and control_period=None (one "
                f"control tick a step), got observation={info.get('observation')!r} and "
                f"control_period={info.get('control_period')!r}; run_baseline makes one")
        params, target = info["params"], float(obs[4])
        spec = RunSpec(params=params, controller=self.name, plant="mujoco",
                       theta0=info["theta0"], theta_final=target, preset=info["preset"],
                       **self.spec)
        self.controller = make_controller(spec)
        t = info["t"]
        # told what a controller on this preset is told (mjflex.belief), not the episode's truth
        self.controller.reset(Setup(
            params=spec.controller_belief().params, theta0=info["theta0"], theta_final=target,
            initial=_measured(t, info["initial"]), plant="mujoco",
            at_rest=tuple(_measured(t, row) for row in info["at_rest"])))
        self._target = target
        self._spool_max = params.hydraulics.spool_max

    def __call__(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if self.controller is None:
            raise RuntimeError("call policy.reset(obs, info) after each env.reset first")
        target = float(obs[4])
        if target != self._target:  # a new move: the controller plans it
            self._target = target
            self.controller.set_target(target)
        spool = float(self.controller(_measured(info["t"], obs)))
        if not math.isfinite(spool):
            raise RuntimeError(f"controller {self.name!r} returned spool {spool}: it reads a "
                               "state the env does not observe (it sees t, theta, "
                               "tip_deflection, p1, p2 and the target)")
        return np.array([spool_action(spool, self._spool_max)], dtype=obs.dtype)


def baseline_policy(controller: str = "backstepping", **spec: Any) -> BaselinePolicy:
    """The model-based controller as a policy (:class:`BaselinePolicy`)."""
    return BaselinePolicy(controller, **spec)


@dataclass
class EpisodeResult:
    """One episode: the sum of its rewards, its settling time [s] (None: did not settle) and
    run status (:data:`mjflex.metrics.STATUSES`), ticks, the true payload [kg] and β_e [Pa], the
    metrics of ``mjflex simulate --json`` and the trajectory."""

    episode_return: float
    settling_time_s: float | None
    status: str
    steps: int
    payload: float
    beta_e: float
    metrics: dict[str, Any]
    trajectory: Trajectory


def _result(total: float, env: Any, controller: str) -> EpisodeResult:
    traj = env.trajectory(controller)
    m = compute_metrics(traj)
    return EpisodeResult(total, m["settling_time_s"], m["status"], len(traj.t) - 1,
                         env.params.boom.payload, env.params.hydraulics.beta_e, m, traj)


def run_baseline(env: Any, episodes: int = 1, *, seed: int | None = None,
                 options: dict[str, Any] | None = None, controller: str = "backstepping",
                 **spec: Any) -> list[EpisodeResult]:
    """Run the baseline for ``episodes`` episodes of ``env`` (a
    :class:`~mjflex.gym.FlexBoomEnv`, possibly wrapped; ``seed`` seeds the first reset) or for
    one episode of each sub-env of a :class:`~mjflex.gym.FlexBoomVectorEnv` (NEXT_STEP
    autoreset; ``episodes`` ignored), with ``options`` at every reset."""
    from mjflex.gym.env import FlexBoomEnv
    from mjflex.gym.vector import FlexBoomVectorEnv

    if isinstance(env, FlexBoomVectorEnv):
        return _run_vector(env, seed, options, controller, spec)
    given = env.unwrapped
    if not _at_tick_rate(given):  # the controller runs at its own rate: a twin env
        env = FlexBoomEnv(_tick_config(given.config), render_mode=given.render_mode)
    base = env.unwrapped
    base.log = True
    policy = BaselinePolicy(controller, **spec)
    out = []
    for episode in range(episodes):
        obs, info = env.reset(seed=seed if episode == 0 else None, options=options)
        policy.reset(obs, info)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs, info))
            total += reward
            done = terminated or truncated
        out.append(_result(total / _scale(given, base), base, controller))
    return out


def _tick_config(config: Any) -> Any:
    import dataclasses

    return dataclasses.replace(config, control_period=None, observation="raw", dtype="float64")


def _at_tick_rate(env: Any) -> bool:
    cfg = env.config
    return cfg.control_period is None and cfg.observation == "raw" and cfg.dtype == "float64"


def _scale(given: Any, ran: Any) -> int:
    """The given env's ticks per step at the rate of the episode ``ran`` ran."""
    from mjflex.gym.env import _ticks_per_step

    return 1 if given is ran else _ticks_per_step(given.config.control_period, ran._rate)


def _run_vector(venv: Any, seed: int | None, options: dict[str, Any] | None, controller: str,
                spec: dict[str, Any]) -> list[EpisodeResult]:
    from gymnasium.vector import AutoresetMode

    if venv.autoreset_mode is not AutoresetMode.NEXT_STEP:
        raise ValueError("run_baseline needs a FlexBoomVectorEnv with NEXT_STEP autoreset")
    from mjflex.gym.vector import FlexBoomVectorEnv

    given = venv.envs[0]
    if not _at_tick_rate(given):  # the controller runs at its own rate: a twin batch
        venv = FlexBoomVectorEnv(venv.num_envs, _tick_config(given.config),
                                 parallel=venv.parallel)
    n = venv.num_envs
    for env in venv.envs:
        env.log = True
    obs, infos = venv.reset(seed=seed, options=options)
    policies = [BaselinePolicy(controller, **spec) for _ in range(n)]
    for i, policy in enumerate(policies):
        policy.reset(obs[i], {k: v[i] for k, v in infos.items() if not k.startswith("_")})
    totals = np.zeros(n)
    scale = _scale(given, venv.envs[0])
    results: list[EpisodeResult | None] = [None] * n
    actions = np.zeros(venv.action_space.shape, dtype=venv.action_space.dtype)
    while any(r is None for r in results):
        for i, policy in enumerate(policies):
            if results[i] is None:
                actions[i] = policy(obs[i], {"t": infos["t"][i]})
        obs, rewards, terminated, truncated, infos = venv.step(actions)
        for i in range(n):
            if results[i] is None:
                totals[i] += rewards[i]
                if terminated[i] or truncated[i]:
                    results[i] = _result(float(totals[i]) / scale, venv.envs[i], controller)
    return results  # type: ignore[return-value]

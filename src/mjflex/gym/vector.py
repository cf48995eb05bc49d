"""Many cranes stepped in one call: a ``gymnasium.vector.VectorEnv`` on the compiled engine.

``FlexBoomVectorEnv(num_envs, config, **fields).step(actions)`` does what ``num_envs``
:class:`~mjflex.gym.FlexBoomEnv` steps would, in three passes: every sub-env's events and spool
command, then ONE call that runs all their physics steps of the tick and their plants'
observations on all cores (:class:`mjflex.tick_loop.ObservedBatch`: compiled plants, one
parallel region, no GIL), then every sub-env's check, sensors and reward. The rows equal those
of ``gymnasium.vector.SyncVectorEnv`` over the same
:class:`~mjflex.gym.FlexBoomEnv` s with the same seeds (tested).

Autoreset: ``autoreset_mode`` as gymnasium's vector API defines it, default
``AutoresetMode.NEXT_STEP`` (a sub-env whose episode ended is reset by the next ``step``, which
ignores its action and returns its reset observation with reward 0 and both flags False);
``SAME_STEP`` (reset within the ending step, the last observation and info under
``info["final_obs"]`` / ``info["final_info"]``) and ``DISABLED`` (reset yourself with
``reset(options={"reset_mask": mask})``) work as in ``SyncVectorEnv``. ``reset(seed=s)`` seeds
sub-env i with s + i, and ``options`` go to every sub-env, as ``SyncVectorEnv`` does.

``parallel=False`` steps the plants one after another on the calling thread instead (each
plant's compiled stepper; same rows). The parallel region opens once per tick: numba's OpenMP
workers sleep between ticks by default and waking them costs tens of µs a tick on this VM;
``OMP_WAIT_POLICY=ACTIVE`` in the environment before the first step keeps them spinning (more
throughput, a busy core while idle), and where the cores are shared with other work a region
waiting for a descheduled worker costs milliseconds (``benchmarks/bench_gym.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mjflex.engine import step_batch
from mjflex.gym.env import FlexBoomConfig, FlexBoomEnv

__all__ = ["FlexBoomVectorEnv"]


class FlexBoomVectorEnv(VectorEnv):
    """``num_envs`` cranes (each a :class:`~mjflex.gym.FlexBoomEnv` of ``config`` and
    ``fields``) stepped together; see the module docstring."""

    def __init__(self, num_envs: int, config: FlexBoomConfig | None = None, *,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 parallel: bool = True, render_mode: str | None = None,
                 **fields: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be one of "
                             f"{', '.join(m.value for m in AutoresetMode)}, got "
                             f"{autoreset_mode!r}") from None
        self.envs = [FlexBoomEnv(config, render_mode=render_mode, **fields)
                     for _ in range(num_envs)]
        first = self.envs[0]
        self.num_envs = num_envs
        self.autoreset_mode = mode
        self.parallel = bool(parallel)
        self.render_mode = render_mode
        self.metadata = {**first.metadata, "autoreset_mode": mode}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, num_envs)
        self.action_space = batch_space(first.action_space, num_envs)
        self._obs = np.zeros((num_envs, first.observation_space.shape[0]),
                             dtype=first.observation_space.dtype)
        self._rewards = np.zeros(num_envs)
        self._terminations = np.zeros(num_envs, dtype=np.bool_)
        self._truncations = np.zeros(num_envs, dtype=np.bool_)
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._cache: dict = {}  # step_batch's packed batch, kept between ticks
        self._batch: Any = None  # the ObservedBatch of the live plants, kept between ticks

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        super().reset(seed=seed if isinstance(seed, int) else None)
        n = self.num_envs
        seeds = ([None] * n if seed is None else [seed + i for i in range(n)]
                 if isinstance(seed, int) else list(seed))
        if len(seeds) != n:
            raise ValueError(f"seed must be an int or a list of num_envs={n} seeds, got "
                             f"{len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                  and mask.shape == (n,) and mask.any()):
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},) with "
                             f"at least one True, got {mask!r}")
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            self._obs[i], info = self.envs[i].reset(seed=seeds[i], options=options or None)
            infos = self._add_info(infos, info, i)
        self._terminations[mask] = self._truncations[mask] = self._autoreset[mask] = False
        return self._obs.copy(), infos

    def step(self, actions: Any):
        actions = np.asarray(actions, dtype=float).reshape(self.num_envs, -1)
        envs, mode = self.envs, self.autoreset_mode
        infos: dict[str, Any] = {}
        times = np.full(self.num_envs, np.nan)  # info["t"]: each sub-env's plant time [s]
        live = []
        for i, env in enumerate(envs):
            if not self._autoreset[i]:
                env._begin(actions[i])
                live.append(i)
                continue
            if mode is AutoresetMode.DISABLED:
                raise RuntimeError(f"sub-env {i}'s episode is over and autoreset is disabled: "
                                   "reset(options={'reset_mask': ...}) first")
            self._obs[i], info = env.reset()
            infos = self._add_reset_info(infos, info, i, times)
            self._rewards[i] = 0.0
            self._terminations[i] = self._truncations[i] = False
        if live:
            clamped, values = self._tick(live)
            for j, i in enumerate(live):
                env = envs[i]
                (self._obs[i], self._rewards[i], self._terminations[i], self._truncations[i],
                 extra) = env._end(clamped[j], None if values is None else values[j])
                times[i] = env._true.t
                if extra is None:
                    continue
                if mode is AutoresetMode.SAME_STEP:
                    infos = self._add_info(infos, {"final_obs": self._obs[i].copy(),
                                                   "final_info": {"t": times[i], **extra}}, i)
                    self._obs[i], info = env.reset()
                    infos = self._add_reset_info(infos, info, i, times)
                else:
                    infos = self._add_info(infos, extra, i)
        infos["t"], infos["_t"] = times, ~np.isnan(times)
        done = self._terminations | self._truncations
        self._autoreset = done if mode is not AutoresetMode.SAME_STEP else np.zeros_like(done)
        return (self._obs.copy(), self._rewards.copy(), self._terminations.copy(),
                self._truncations.copy(), infos)

    def _tick(self, live: list[int]) -> tuple[Any, np.ndarray | None]:
        """The physics of one tick for the sub-envs ``live``: their clamped steps, and their
        observation values where computed with the physics (compiled plants, ``parallel``:
        one :class:`~mjflex.tick_loop.ObservedBatch` region), else None."""
        plants = [self.envs[i].plant for i in live]
        if self.parallel and len(plants) > 1 and all(p.compiled for p in plants):
            from mjflex.tick_loop import ObservedBatch

            batch = self._batch
            if batch is None or not batch.packs(plants):
                batch = self._batch = ObservedBatch(plants)
            values, clamped = batch.tick()
            return clamped.tolist(), values
        steppers = [p.stepper for p in plants]
        steps = [self.envs[i]._n_steps for i in live]
        return (step_batch(steppers, steps, self._cache) if self.parallel else
                [s.steps(n, s.spool) for s, n in zip(steppers, steps, strict=True)]), None

    def _add_reset_info(self, infos: dict, info: dict, i: int, times: np.ndarray) -> dict:
        times[i] = info["t"]
        return self._add_info(infos, {k: v for k, v in info.items() if k != "t"}, i)

    def render(self) -> tuple[Any, ...]:
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()

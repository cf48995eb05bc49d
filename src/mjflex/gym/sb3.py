"""The batched cranes handed to Stable-Baselines3 (``pip install 'mjflex[rl]'``).

``sb3_vec_env(num_envs, config=None, *, parallel=True, **fields)`` returns a Stable-Baselines3
``VecEnv`` over one :class:`~mjflex.gym.FlexBoomVectorEnv` (its compiled batch steps every
crane in one call), with the conventions SB3's own ``DummyVecEnv`` keeps:

- ``step_wait`` returns ``(obs, rewards, dones, infos)``, ``dones = terminated | truncated``,
  ``infos`` a list of one dict per env;
- an env whose episode ended is reset within that step (gymnasium's ``SAME_STEP`` autoreset):
  the returned row is its reset observation, its info carries ``terminal_observation`` (the
  last observation of the episode), ``TimeLimit.truncated`` (truncated and not terminated) and
  the ending step's own keys; the reset's info goes to ``reset_infos``;
- ``seed(s)`` seeds env i with s + i at the next ``reset``, per-env ``reset`` options are kept
  as ``VecEnv`` keeps them;
- ``get_attr``, ``set_attr``, ``env_method`` reach the sub-envs (:class:`~mjflex.gym.
  FlexBoomEnv`), which hold their own state between steps (:mod:`mjflex.gym.vector`).
  ``env_method`` refuses ``step`` and ``reset``: the batch steps and resets them
  (``reset()`` of this env, its ``seed`` and options).

The spaces are the env's, float32 by default (SB3 warns about float64 actions). Info values are
Python scalars, as SB3's ``DummyVecEnv`` gives them. ``benchmarks/train_ppo.py`` trains PPO on
it with the hyper-parameters the README recommends.

::

    from stable_baselines3 import PPO
    from mjflex.gym import sb3_vec_env
    venv = sb3_vec_env(8, preset="paper", randomize=True)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256,
                policy_kwargs=dict(net_arch=[64, 64], log_std_init=-1.0)).learn(300_000)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjflex.errors import ParameterError
from mjflex.gym.config import FlexBoomConfig
from mjflex.gym.vector import FlexBoomVectorEnv

__all__ = ["sb3_vec_env"]

_HINT = "Stable-Baselines3 is not installed: pip install 'mjflex[rl]'"


def _base() -> type:
    try:
        from stable_baselines3.common.vec_env import VecEnv
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(_HINT) from exc
    return VecEnv


def _rows(infos: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """gymnasium's vector info (a dict of arrays, ``_key`` masks) as one dict per env."""
    rows: list[dict[str, Any]] = [{} for _ in range(n)]
    for key, values in infos.items():
        if key.startswith("_"):
            continue
        mask = infos.get("_" + key)
        for i in range(n):
            if mask is None or mask[i]:
                value = values[i]
                rows[i][key] = value.item() if isinstance(value, np.generic) else value
    return rows


def sb3_vec_env(num_envs: int, config: FlexBoomConfig | None = None, *, parallel: bool = True,
                **fields: Any) -> Any:
    """A Stable-Baselines3 ``VecEnv`` of ``num_envs`` cranes (module docstring); ``config``
    and ``fields`` as :class:`~mjflex.gym.FlexBoomEnv` takes them, ``parallel`` as
    :class:`~mjflex.gym.FlexBoomVectorEnv`. ImportError naming the extra when SB3 is
    missing."""
    base = _base()
    if config is not None and not isinstance(config, FlexBoomConfig):
        raise ParameterError(f"config must be a FlexBoomConfig or None, got {config!r} (give "
                             "its fields by name: sb3_vec_env(8, preset='paper'))")
    if not isinstance(parallel, (bool, np.bool_)):
        raise ParameterError(f"parallel must be True or False, got {parallel!r}")
    if "autoreset_mode" in fields:
        raise ParameterError("sb3_vec_env resets an ended episode within its step, as SB3 "
                             "expects: autoreset_mode is not an option here")

    class FlexBoomSB3VecEnv(base):  # type: ignore[misc, valid-type]
        """The cranes as an SB3 ``VecEnv`` (:func:`sb3_vec_env`)."""

        def __init__(self) -> None:
            self.venv = FlexBoomVectorEnv(num_envs, config, autoreset_mode="SameStep",
                                          parallel=parallel, **fields)
            self._actions = np.zeros((num_envs, 1))
            super().__init__(num_envs, self.venv.single_observation_space,
                             self.venv.single_action_space)

        def reset(self) -> np.ndarray:
            n, venv = self.num_envs, self.venv
            seeds = list(self._seeds)
            groups: dict[str, list[int]] = {}
            for i, options in enumerate(self._options):
                groups.setdefault(repr(sorted((options or {}).items())), []).append(i)
            obs = np.zeros((n, *venv.single_observation_space.shape),
                           dtype=venv.single_observation_space.dtype)
            for members in groups.values():
                mask = np.zeros(n, dtype=np.bool_)
                mask[members] = True
                options = dict(self._options[members[0]] or {})
                if len(members) < n:
                    options["reset_mask"] = mask
                group_obs, infos = venv.reset(seed=seeds, options=options or None)
                obs[mask] = group_obs[mask]
                rows = _rows(infos, n)
                for i in members:
                    self.reset_infos[i] = rows[i]
            self._reset_seeds()
            self._reset_options()
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = actions  # checked by the batch's step (shape (n, 1), numbers)

        def step_wait(self):
            obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
            n = self.num_envs
            rows = _rows({k: v for k, v in infos.items()
                          if k not in ("final_obs", "_final_obs", "final_info", "_final_info")},
                         n)
            dones = terminated | truncated
            finals = _rows(infos["final_info"], n) if "final_info" in infos else None
            out: list[dict[str, Any]] = [{} for _ in range(n)]
            for i in range(n):
                if dones[i]:
                    assert finals is not None
                    out[i] = {**finals[i], "terminal_observation": infos["final_obs"][i],
                              "TimeLimit.truncated": bool(truncated[i] and not terminated[i])}
                    self.reset_infos[i] = rows[i]
                else:
                    out[i] = {**rows[i], "TimeLimit.truncated": False}
            return obs, rewards.astype(np.float32), dones, out

        def close(self) -> None:
            self.venv.close()

        def _targets(self, indices: Any) -> list[Any]:
            return [self.venv.envs[i] for i in self._get_indices(indices)]

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(env, attr_name) for env in self._targets(indices)]

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            for env in self._targets(indices):
                setattr(env, attr_name, value)

        def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                       **method_kwargs: Any) -> list[Any]:
            if method_name in ("step", "reset"):
                raise ParameterError(f"env_method({method_name!r}) would step or reset a "
                                     f"sub-env behind the batch's back: use this VecEnv's "
                                     f"{method_name}() (seed() and set_options() first)")
            return [getattr(env, method_name)(*method_args, **method_kwargs)
                    for env in self._targets(indices)]

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            return [isinstance(env, wrapper_class) for env in self._targets(indices)]

        def get_images(self) -> list[Any]:
            return list(self.venv.render())

    return FlexBoomSB3VecEnv()

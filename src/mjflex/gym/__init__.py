"""The crane as Gymnasium environments (``pip install 'mjflex[gym]'``).

- :class:`FlexBoomEnv` (registered as ``mjflex/FlexBoom-v0`` by ``import mjflex``): one crane,
  one env step holds an action for ``control_period`` (default 20 ms); spaces, reward,
  termination and options in :mod:`mjflex.gym.env`, the scaled observation in
  :mod:`mjflex.gym.observation`;
- :class:`FlexBoomVectorEnv`: many cranes whose physics steps run in one compiled call on all
  cores (:mod:`mjflex.gym.vector`; ``gymnasium.make_vec("mjflex/FlexBoom-v0", n,
  vectorization_mode="vector_entry_point")``);
- :func:`baseline_policy`, :func:`run_baseline`: the model-based controller acting through the
  env, with its return and settling time (:mod:`mjflex.gym.baseline`);
- :class:`RecordEpisode`: episodes to ``.rrd`` (:mod:`mjflex.gym.record`);
- :func:`sb3_vec_env`: the batch as a Stable-Baselines3 ``VecEnv`` (:mod:`mjflex.gym.sb3`,
  ``pip install 'mjflex[rl]'``).

::

    import gymnasium, mjflex
    env = gymnasium.make("mjflex/FlexBoom-v0", preset="realistic", randomize=True)
    obs, info = env.reset(seed=0, options={"theta_target": 1.2})
"""

import gymnasium

from mjflex import _register_gym
from mjflex.gym.baseline import BaselinePolicy, EpisodeResult, baseline_policy, run_baseline
from mjflex.gym.config import EPISODE_FIELDS, FlexBoomConfig
from mjflex.gym.env import REWARD_TERMS, FlexBoomEnv, RenderError
from mjflex.gym.observation import OBS_NAMES, ObservationScale
from mjflex.gym.record import RecordEpisode
from mjflex.gym.sb3 import sb3_vec_env
from mjflex.gym.vector import FlexBoomVectorEnv

__all__ = ["FlexBoomEnv", "FlexBoomConfig", "FlexBoomVectorEnv", "RenderError",
           "EPISODE_FIELDS", "OBS_NAMES", "ObservationScale", "REWARD_TERMS", "BaselinePolicy",
           "EpisodeResult", "baseline_policy", "run_baseline", "RecordEpisode", "sb3_vec_env"]

_register_gym(gymnasium)

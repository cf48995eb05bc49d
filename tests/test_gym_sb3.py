"""Issue 23: the batched cranes handed to Stable-Baselines3 (mjflex.gym.sb3_vec_env), against
SB3's own DummyVecEnv over the same FlexBoomEnvs; skipped where SB3 is not installed (the
optional extra ``rl``), except the refusal without it."""

import subprocess
import sys

import numpy as np
import pytest

from mjflex.gym import FlexBoomEnv


def test_without_sb3_the_hand_over_names_the_extra():
    code = ("import sys; sys.modules['stable_baselines3'] = None\n"
            "from mjflex.gym import sb3_vec_env\n"
            "try:\n    sb3_vec_env(2)\nexcept ImportError as exc:\n    print('REFUSED', exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=False)
    assert "REFUSED" in out.stdout and "mjflex[rl]" in out.stdout, out.stdout + out.stderr


def test_the_hand_over_refuses_an_autoreset_mode():
    pytest.importorskip("stable_baselines3")
    from mjflex.errors import ParameterError
    from mjflex.gym import sb3_vec_env

    with pytest.raises(ParameterError, match="autoreset_mode"):
        sb3_vec_env(2, autoreset_mode="NextStep")


@pytest.mark.parametrize("preset", ["paper", "realistic"])
def test_the_sb3_rows_equal_dummy_vec_env(preset):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from mjflex.gym import sb3_vec_env

    # the defaults: 0.02 s a step, an episode of 0.6 s is 30 steps
    fields = {"preset": preset, "duration": 0.6, "dtype": "float32", "randomize": True}
    ours = sb3_vec_env(3, **fields)
    theirs = DummyVecEnv([lambda: FlexBoomEnv(**fields) for _ in range(3)])
    ours.seed(7)
    theirs.seed(7)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(0)
    ends = []  # (step, env, truncated)
    for k in range(75):  # two and a half episodes of 30 steps
        actions = rng.uniform(-0.3, 0.3, size=(3, 1)).astype(np.float32)
        a = ours.step(actions)
        b = theirs.step(actions)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
        np.testing.assert_array_equal(a[2], b[2])
        for i in range(3):
            assert a[3][i]["TimeLimit.truncated"] == b[3][i]["TimeLimit.truncated"]
            if a[2][i]:
                ends.append((k, i, a[3][i]["TimeLimit.truncated"]))
                np.testing.assert_array_equal(a[3][i]["terminal_observation"],
                                              b[3][i]["terminal_observation"])
    # every first episode runs its 30 steps (with 20 ms of random valve the paper boom may then
    # reach an end stop in a later one: a termination, not a truncation)
    assert ends[:3] == [(29, 0, True), (29, 1, True), (29, 2, True)]
    assert len(ends) >= 6 and len({i for _, i, _ in ends[3:]}) == 3


def test_ppo_runs_on_the_hand_over_and_sb3s_checker_passes_the_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env

    from mjflex.gym import sb3_vec_env

    check_env(FlexBoomEnv(preset="paper", duration=0.05, dtype="float32"), warn=True)
    venv = sb3_vec_env(2, preset="paper", duration=0.05)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps >= 256
    assert venv.get_attr("render_mode") == [None, None]
    venv.set_attr("log", True, indices=1)
    assert venv.get_attr("log") == [False, True]
    assert venv.env_method("close_renderer") == [None, None]


def test_the_hand_over_refuses_bad_actions_calls_and_arguments_clearly():
    pytest.importorskip("stable_baselines3")
    from mjflex.errors import ActionError, ParameterError
    from mjflex.gym import sb3_vec_env

    venv = sb3_vec_env(3, preset="paper", duration=0.01)
    venv.reset()
    for bad in (np.zeros((4, 1)), np.zeros((1, 3)), np.zeros((3, 2)), [[True]] * 3,
                np.array([["0.5"]] * 3)):
        with pytest.raises(ActionError, match="shape \\(3, 1\\)"):
            venv.step(bad)
    with pytest.raises(ParameterError, match="use this VecEnv's reset"):
        venv.env_method("reset", seed=3, indices=[1])
    with pytest.raises(ParameterError, match="FlexBoomConfig"):
        sb3_vec_env(2, "paper")
    with pytest.raises(ParameterError, match="parallel"):
        sb3_vec_env(2, parallel="no")
    # info values are Python scalars, as DummyVecEnv gives them
    for _ in range(10):
        _, _, dones, infos = venv.step(np.zeros((3, 1), dtype=np.float32))
    assert dones.all() and type(infos[0]["is_success"]) is bool
    assert type(infos[0]["reward_tracking"]) is float

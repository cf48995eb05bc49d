"""The Gymnasium environment (issue 14): registration, the checker, reproducibility, the baseline
against ``mjflex simulate``, the batched env against single ones, options, rendering, recording."""

import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import mjflex  # noqa: E402
from mjflex.gym import (  # noqa: E402
    OBS_NAMES,
    FlexBoomEnv,
    FlexBoomVectorEnv,
    RecordEpisode,
    baseline_policy,
    run_baseline,
)
from mjflex.presets import preset_params  # noqa: E402
from mjflex.simulate import CONTROLLERS, RunSpec, run  # noqa: E402
from mjflex.table1 import BETA_RANGE, PAYLOAD_RANGE  # noqa: E402
from mjflex.timeline import Move, PayloadChange, Timeline, TipForce  # noqa: E402

AutoresetMode = gymnasium.vector.AutoresetMode
SCENARIOS = os.path.join(os.path.dirname(__file__), "..", "scenarios")
# one control tick a step, raw SI float64 observations: the env as it was before control_period
# (the tick-level facts: the baseline against mjflex simulate, event timing, reward formulas)
TICK = {"control_period": None, "observation": "raw", "dtype": "float64"}


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter with ``env`` set (an empty value: unset)."""
    full = dict(os.environ)
    for k, v in env.items():
        if v:
            full[k] = v
        else:
            full.pop(k, None)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=full, check=False, timeout=120)


def test_import_registers_without_importing_gymnasium():
    res = _python("import sys, mjflex\n"
                  "light = not {'gymnasium', 'numpy', 'mujoco'} & set(sys.modules)\n"
                  "import gymnasium\n"
                  "print(light, mjflex.GYM_ID in gymnasium.registry,\n"
                  "      gymnasium.spec(mjflex.GYM_ID).entry_point)")
    assert res.stdout.split() == ["True", "True", "mjflex.gym:FlexBoomEnv"], res.stderr
    res = _python("import gymnasium, mjflex; print(mjflex.GYM_ID in gymnasium.registry)")
    assert res.stdout.strip() == "True", res.stderr


def test_make_and_make_vec():
    env = gymnasium.make(mjflex.GYM_ID, duration=0.01)
    assert isinstance(env.unwrapped, FlexBoomEnv) and env.unwrapped.config.duration == 0.01
    vec = gymnasium.make_vec(mjflex.GYM_ID, 2, vectorization_mode="vector_entry_point",
                             duration=0.01)
    assert isinstance(vec.unwrapped, FlexBoomVectorEnv) and vec.num_envs == 2
    sync = gymnasium.make_vec(mjflex.GYM_ID, 2, vectorization_mode="sync", duration=0.01)
    obs, _ = sync.reset(seed=1)
    assert obs.shape == (2, 7) and len(OBS_NAMES) == 7


@pytest.mark.parametrize("fields", [{}, {"preset": "realistic", "randomize": True,
                                         "dtype": "float32", "duration": 0.2}])
def test_check_env_passes(fields):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(mjflex.GYM_ID, **fields).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)  # rendering: test_render_* (needs a GL context)
    assert not [str(w.message) for w in caught if "gymnasium" in w.filename], caught


def test_spaces_and_units():
    # the defaults: float32, scaled to order one, one action held 0.02 s (20 ticks)
    env = FlexBoomEnv()
    obs, info = env.reset(seed=0)
    assert env.observation_space.shape == (7,) and env.observation_space.dtype == np.float32
    assert obs.dtype == np.float32 and env.action_space.dtype == np.float32
    assert env.action_space.low.tolist() == [-1.0] and env.action_space.high.tolist() == [1.0]
    assert info["control_period"] == 0.02 and info["observation"] == "scaled"
    h, s = env.params.hydraulics, env.scale
    mid, half = (h.theta_max + h.theta_min) / 2, (h.theta_max - h.theta_min) / 2
    # the stroke 15..90 deg onto [-1, 1]: the start 30 deg is -0.6, the target 60 deg 0.2
    assert obs[0] == pytest.approx(-0.6, abs=1e-6) and obs[4] == pytest.approx(0.2, abs=1e-6)
    # the static sag at 30 deg is the cantilever's w_ref cos 30 deg: asinh(-cos 30 deg) scaled
    assert obs[1] == pytest.approx(math.asinh(-math.cos(math.radians(30.0))), abs=2e-3)
    assert 0.0 < obs[2] < 1.0 and 0.0 < obs[3] < 1.0  # between tank (0) and supply (1)
    assert obs[5] == 0.0 and obs[6] == 0.0  # no rate at the reset
    assert info["at_rest"].shape == (1, 4)  # the paper preset: no sensor noise, one reading
    before = env.plant.observe()
    obs2, reward, terminated, truncated, step_info = env.step(np.array([0.0], dtype=np.float32))
    after = env.plant.observe()
    assert step_info["t"] == pytest.approx(0.02) and not (terminated or truncated)
    # 20 ms into a 30 -> 60 deg move the boom has barely moved: the tracking cost
    # w_theta e^2 + w_theta_abs |e| = (pi/6)^2 + pi/6
    assert isinstance(reward, float) and reward == pytest.approx(
        -((math.pi / 6) ** 2 + math.pi / 6), rel=0.01)
    expected = [(after.theta - mid) / half, math.asinh(after.tip_deflection / s.w_ref),
                after.p1 / h.supply_pressure, after.p2 / h.supply_pressure,
                (math.radians(60.0) - mid) / half,
                math.asinh((after.theta - before.theta) / 0.02 / half),
                math.asinh((after.tip_deflection - before.tip_deflection) / 0.02
                           / s.tip_rate_ref)]
    np.testing.assert_allclose(obs2, expected, rtol=1e-6, atol=1e-6)  # no noise on paper
    # raw, one tick a step: SI units, the plant's readings
    env = FlexBoomEnv(**TICK)
    obs, info = env.reset(seed=0)
    assert env.observation_space.shape == (7,) and env.observation_space.dtype == np.float64
    assert obs[0] == pytest.approx(math.radians(30)) and obs[4] == pytest.approx(math.radians(60))
    assert -0.1 < obs[1] < 0.0 and 1e6 < obs[2] < 6e8 and 1e6 < obs[3] < 6e8  # m, Pa
    assert obs[5] == 0.0 and obs[6] == 0.0 and info["control_period"] == 1e-3
    obs2, reward, terminated, truncated, step_info = env.step(np.array([0.0]))
    assert step_info["t"] == pytest.approx(1e-3) and not (terminated or truncated)
    assert isinstance(reward, float) and reward < 0.0
    assert np.array_equal(obs2[[0, 1]], [env.plant.observe().theta,
                                         env.plant.observe().tip_deflection])  # no noise
    assert obs2[5] == pytest.approx((obs2[0] - obs[0]) / 1e-3, rel=1e-12)
    assert obs2[6] == pytest.approx((obs2[1] - obs[1]) / 1e-3, rel=1e-12)


def test_reward_terms_have_their_weights():
    env = FlexBoomEnv(w_theta=2.0, w_theta_abs=0.75, w_vibration=0.5, w_effort=0.25, **TICK)
    env.reset(seed=0)
    before = env.plant.observe()
    _, reward, *_ = env.step(np.array([0.4]))
    after = env.plant.observe()
    wdot = (after.tip_deflection - before.tip_deflection) * 1000.0
    e = after.theta - math.radians(60)
    expected = -(2.0 * e**2 + 0.75 * abs(e) + 0.5 * wdot**2 + 0.25 * 0.4**2)
    assert reward == pytest.approx(expected, rel=1e-12)


def test_one_seed_one_episode():
    env = FlexBoomEnv(preset="realistic", randomize=True, duration=0.3)
    rng = np.random.default_rng(4)
    acts = rng.uniform(-0.3, 0.3, (300, 1))
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=11)
        rows = [obs]
        rewards = []
        for a in acts:
            obs, r, terminated, truncated, _ = env.step(a)
            rows.append(obs)
            rewards.append(r)
            if terminated or truncated:
                break
        runs.append((np.array(rows), np.array(rewards), info["payload"], info["beta_e"]))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert runs[0][2:] == runs[1][2:]
    other, _ = env.reset(seed=12)
    assert not np.array_equal(other, runs[0][0][0])  # another seed: another payload and noise


def test_randomize_draws_over_table1():
    env = FlexBoomEnv(randomize=True, duration=0.01)
    env.reset(seed=0)
    draws = [env.reset()[1] for _ in range(12)]
    payloads = [d["payload"] for d in draws]
    betas = [d["beta_e"] for d in draws]
    assert all(PAYLOAD_RANGE[0] <= p <= PAYLOAD_RANGE[1] for p in payloads)
    assert all(BETA_RANGE[0] <= b <= BETA_RANGE[1] for b in betas)
    assert len(set(payloads)) == 12 and len(set(betas)) == 12
    assert env.reset(options={"randomize": False})[1]["payload"] == 400.0


def _same(traj, ref):
    """Tick for tick to round-off: u·spool_max cannot always be the controller's spool to the
    last bit (a 1-ulp spool on some ticks), which the valve's dynamics then carry on."""
    n = len(ref.t) - 1
    assert len(traj.t) == len(ref.t)
    for name in ("t", "theta", "p1", "p2", "tip_deflection", "spool", "spool_cmd"):
        rows = slice(None, n if name == "spool_cmd" else None)  # the last one is never held
        a, b = getattr(traj, name)[rows], getattr(ref, name)[rows]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-8 * np.max(np.abs(b)), err_msg=name)


@pytest.mark.parametrize("fields", [TICK, {}], ids=["tick", "defaults"])
def test_baseline_through_the_env_is_mjflex_simulate(fields):
    # on the defaults (0.02 s, scaled, float32) run_baseline runs the controller on a twin env
    # of one tick a step: the same trajectory
    env = FlexBoomEnv(**fields)
    res = run_baseline(env, seed=0)[0]
    ref = run(RunSpec())
    _same(res.trajectory, ref.trajectory)
    assert res.settling_time_s == ref.metrics["settling_time_s"] and res.status == "settled"
    assert res.episode_return < 0.0 and res.steps == 5000


@pytest.mark.parametrize("controller", [c for c in ("backstepping", "crane")
                                        if c in CONTROLLERS])
def test_baseline_with_noise_moves_and_events_is_mjflex_simulate(controller):
    # the realistic preset reads noisy sensors: the same seed, read in the same order
    timeline = Timeline((Move(0.0, math.radians(40.0)), Move(0.3, math.radians(45.0))),
                        (PayloadChange(0.2, 300.0), TipForce(0.4, 0.0, -2000.0, 0.05)))
    params = preset_params("realistic")
    spec = RunSpec(params=params, controller=controller, theta0=math.radians(35.0),
                   theta_final=math.radians(40.0), duration=0.6, timeline=timeline,
                   preset="realistic")
    ref = run(spec).trajectory
    env = FlexBoomEnv(preset="realistic", theta0=math.radians(35.0), duration=0.6,
                      scenario=timeline, **TICK)
    res = run_baseline(env, seed=3, options={"sensor_seed": params.sim.seed},
                       controller=controller)[0]
    assert res.trajectory.timeline == timeline
    _same(res.trajectory, ref)
    np.testing.assert_array_equal(res.trajectory.extra["theta_target"],
                                  ref.extra["theta_target"])
    np.testing.assert_array_equal(res.trajectory.extra["payload"], ref.extra["payload"])


def test_observation_target_follows_the_moves_and_events_reach_the_plant():
    timeline = Timeline((Move(0.0, 1.0), Move(0.005, 0.9)), (PayloadChange(0.003, 123.0),))
    env = FlexBoomEnv(duration=0.01, scenario=timeline, **TICK)
    obs, _ = env.reset(seed=0)
    targets = [obs[4]]
    masses = []
    for _ in range(6):
        obs, *_ = env.step(np.array([0.0]))
        targets.append(obs[4])
        masses.append(env.plant.model.body_mass[env.plant.payload_body])
    assert targets == [1.0] * 5 + [0.9] * 2
    assert masses == [400.0] * 3 + [123.0] * 3
    env.reset()
    assert env.plant.model.body_mass[env.plant.payload_body] == 400.0


def test_scenario_file():
    env = FlexBoomEnv()
    obs, info = env.reset(options={"scenario": os.path.join(SCENARIOS, "drop_load.toml")})
    assert info["duration"] == 8.0 and info["payload"] == 500.0
    # scaled (the default): the stroke 15..90 deg onto [-1, 1], 35 deg -> -7/15, 55 deg -> 1/15
    assert obs[0] == pytest.approx(-7 / 15, abs=1e-6) and obs[4] == pytest.approx(
        1 / 15, abs=1e-6)
    assert len(info["timeline"].events) == 1
    _, info = env.reset(options={"scenario": os.path.join(SCENARIOS, "drop_load.toml"),
                                 "theta_target": 1.0, "duration": 4.5})
    assert info["timeline"].moves[0].theta == 1.0 and info["duration"] == 4.5


def test_termination_at_an_end_stop_and_truncation():
    env = FlexBoomEnv(theta0=math.radians(88.0), theta_target=math.radians(80.0), duration=1.0,
                      **TICK)
    env.reset(seed=0)
    for k in range(1000):  # noqa: B007 - k is the last tick below
        _, reward, terminated, truncated, info = env.step(np.array([1.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated and info["end_stop_time"] > 0.0, (k, info)
    error = env.plant.observe().theta - math.radians(80.0)
    assert reward <= -(error**2) * (1000 - k - 1)  # the ticks left pay the tracking cost
    # and at least the worst tracking error the stroke allows and the full valve (issue 23: a
    # stochastic policy paid less by crashing when only the tracking cost was charged)
    h = env.params.hydraulics
    span = max(h.theta_max - math.radians(80.0), math.radians(80.0) - h.theta_min)
    assert reward <= -(span**2 + 1e-3) * (1000 - k - 1)
    assert info["is_success"] is False
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.array([0.0]))
    env = FlexBoomEnv(duration=0.005, **TICK)
    env.reset(seed=0)
    flags = [env.step(np.array([0.0]))[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]


@pytest.mark.parametrize(("options", "match"), [
    ({"paylod": 1.0}, r"unknown reset option 'paylod'; did you mean 'payload'"),
    ({"payload": -1.0}, r"options\['payload'\]: payload must be >= 0"),
    ({"payload": "heavy"}, r"options\['payload'\] must be a number"),
    ({"beta_e": math.inf}, r"options\['beta_e'\] must be finite"),
    ({"preset": "realistc"}, r"options\['preset'\]: unknown preset 'realistc'; did you mean"),
    ({"theta0": 2.0}, r"options\['theta0'\] 114.592 deg is outside the cylinder stroke"),
    ({"theta_target": 0.1}, r"options\['theta_target'\] .* outside the cylinder stroke"),
    ({"duration": 0.0}, r"options\['duration'\] must span at least one control tick"),
    ({"scenario": "/no/such.toml"}, r"options\['scenario'\]: cannot read scenario"),
    ({"scenario": 3}, r"options\['scenario'\] must be a Timeline, a Scenario or a TOML path"),
    ({"scenario": Timeline((Move(0.0, 1.0), Move(9.0, 1.1)))},
     r"options\['scenario'\]: moves\[1\].at must be before the end of the run"),
    ({"scenario": Timeline((Move(0.0, 1.0), Move(1.0, 0.1)))},
     r"options\['scenario'\] moves\[1\] target .* outside the cylinder stroke"),
    ({"randomize": True, "payload": 100.0}, r"options\['payload'\] conflicts with randomize"),
    ({"randomize": "yes"}, r"options\['randomize'\] must be True or False"),
    ({"overrides": {"bogus": 1}}, r"options\['overrides'\]: unknown parameter 'bogus'"),
    ({"overrides": [1]}, r"options\['overrides'\] must be a mapping"),
    ({"sensor_seed": -1}, r"options\['sensor_seed'\] must be an integer >= 0"),
])
def test_bad_options_are_refused_by_name(options, match):
    env = FlexBoomEnv()
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_bad_configuration_and_actions_are_refused():
    with pytest.raises(ValueError, match=r"unknown FlexBoomEnv option 'w_thta'; did you mean"):
        FlexBoomEnv(w_thta=1.0)
    with pytest.raises(ValueError, match=r"config.w_effort must be >= 0"):
        FlexBoomEnv(w_effort=-1.0)
    with pytest.raises(ValueError, match=r"config.theta0 .* outside the cylinder stroke"):
        FlexBoomEnv(theta0=3.0)
    with pytest.raises(ValueError, match=r"render_mode must be None or 'rgb_array'"):
        FlexBoomEnv(render_mode="human")
    with pytest.raises(ValueError, match=r"num_envs must be an integer >= 1"):
        FlexBoomVectorEnv(0)
    env = FlexBoomEnv()
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.array([0.0]))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be \[u\]: an array of shape \(1,\).* nan"):
        env.step(np.array([np.nan]))
    env.step(np.array([7.0]))  # clipped to the valve's travel
    assert env.plant.stepper.spool[0] == env.params.hydraulics.spool_max


def _run(env, acts):
    out = []
    for a in acts:
        out.append(env.step(a)[:4])
    return out


def _vector_and_sync(n: int, mode, seed: int, **fields):
    """FlexBoomVectorEnv and SyncVectorEnv of n FlexBoomEnv(**fields), reset with one seed
    (their first observations and payloads checked equal)."""
    vec = FlexBoomVectorEnv(n, autoreset_mode=mode, **fields)
    sync = gymnasium.vector.SyncVectorEnv([lambda: FlexBoomEnv(**fields) for _ in range(n)],
                                          autoreset_mode=mode)
    (o1, i1), (o2, i2) = vec.reset(seed=seed), sync.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(i1["payload"], i2["payload"])
    return vec, sync


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_batched_rows_equal_sync_vector_env(mode):
    vec, sync = _vector_and_sync(3, mode, 5, duration=0.02, randomize=True, preset="realistic")
    acts = np.random.default_rng(0).uniform(-0.5, 0.5, (45, 3, 1))
    for k, (a, b) in enumerate(zip(_run(vec, acts), _run(sync, acts), strict=True)):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"step {k}")
    assert vec.metadata["autoreset_mode"] is mode


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_batched_lane_rows_equal_sync_vector_env(mode, dtype):
    # no sensor noise: the vector env books the plain ticks on arrays (its lane); moves,
    # events, end-stop terminations and resets are ticks the sub-envs book themselves
    timeline = Timeline(moves=(Move(0.0, math.radians(40.0)), Move(0.08, math.radians(30.0))),
                        events=(PayloadChange(0.03, 300.0), TipForce(0.1, 200.0, -300.0, 0.04)))
    # one tick a step (the event and move ticks as such; several ticks a step:
    # test_gym_steps.py)
    vec, sync = _vector_and_sync(4, mode, 3, duration=0.15, randomize=True,
                                 theta0=math.radians(16.0), scenario=timeline,
                                 theta_target=math.radians(40.0), **{**TICK, "dtype": dtype})
    own = _count_own_ticks(vec)
    rng = np.random.default_rng(4)
    acts = rng.uniform(-0.3, 0.3, (400, 4, 1))
    acts[:, 0] = -1.0  # drives crane 0 onto its lower end stop, again after each reset
    terminated, truncated, lane_ticks = 0, 0, 0
    for k, a in enumerate(acts):
        live = 4 - int(vec._autoreset.sum())  # the sub-envs ticking (not autoresetting)
        before = sum(own)
        r1, r2 = vec.step(a), sync.step(a)
        lane_ticks += live - (sum(own) - before)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"step {k}")
        np.testing.assert_array_equal(r1[4]["t"], r2[4]["t"], err_msg=f"step {k}")
        _assert_same_reward_terms(r1[4], r2[4], f"step {k}")
        _assert_same_reward_terms(r1[4].get("final_info", {}), r2[4].get("final_info", {}),
                                  f"step {k}, final info")
        terminated += int(r1[2][0])
        truncated += int(r1[3][1:].sum())
        lane_ticks += int(vec._lane.on.sum())
    # crane 0 hit its end stop in several episodes, the others ran to the end, and most
    # ticks were booked by the lane
    assert terminated >= 3 and truncated >= 3 and lane_ticks > 400


def _count_own_ticks(vec) -> list[int]:
    """Count, per sub-env of ``vec``, the ticks it books itself (``FlexBoomEnv._end``; the
    lane books the others on its arrays); the list returned is kept current."""
    counts = [0] * vec.num_envs

    def counting(i, end):
        def wrapped(*args, **kwargs):
            counts[i] += 1
            return end(*args, **kwargs)
        return wrapped

    for i, env in enumerate(vec.envs):
        env._end = counting(i, env._end)
    return counts


def _assert_same_reward_terms(ours: dict, theirs: dict, where: str) -> None:
    """The reward's terms (and their masks) of two vector infos are the same."""
    from mjflex.gym.env import REWARD_TERMS

    for name in (*REWARD_TERMS, "reward_termination", "is_success"):
        assert (name in ours) == (name in theirs), (where, name)
        if name in ours:
            np.testing.assert_array_equal(ours["_" + name], theirs["_" + name], err_msg=where)
            np.testing.assert_array_equal(ours[name], theirs[name], err_msg=where)


def test_batched_lane_failures_equal_sync_vector_env():
    # end stops off: a crane driven out of its stroke fails (the lane's compiled check must
    # hand that tick to the plant's own check), resets and goes on
    vec, sync = _vector_and_sync(3, AutoresetMode.NEXT_STEP, 7, duration=0.3, randomize=True,
                                 theta0=math.radians(16.0),
                                 overrides={"end_stop_stiffness": 0.0})
    acts = np.random.default_rng(8).uniform(-0.2, 0.2, (300, 3, 1))
    acts[:, 1] = -1.0
    failures = 0
    for k, a in enumerate(acts):
        r1, r2 = vec.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"step {k}")
        failures += int(r1[2][1])
        if r1[2][1]:
            assert "stroke" in r1[4]["failure"][1] and r2[4]["failure"][1] == r1[4]["failure"][1]
    assert failures >= 2


def test_batched_bad_actions_are_refused_in_index_order():
    # crane 1 logs (it books its own ticks), crane 0 is in the lane: the first bad action by
    # index is the one refused, as SyncVectorEnv does
    vec = FlexBoomVectorEnv(2, duration=0.05)
    sync = gymnasium.vector.SyncVectorEnv([lambda: FlexBoomEnv(duration=0.05)] * 2)
    vec.envs[1].log = sync.envs[1].log = True
    vec.reset(seed=0)
    sync.reset(seed=0)
    for env in (vec, sync):
        with pytest.raises(ValueError, match="got nan"):
            env.step(np.array([[np.nan], [np.inf]]))


@pytest.mark.parametrize("parallel", [True, False])
def test_batched_rows_equal_single_envs(parallel):
    # the defaults (0.02 s a step, scaled, float32): crane 0 truncates at its 50th step, crane 1
    # runs onto an end stop in its 26th (mid-step)
    vec = FlexBoomVectorEnv(2, duration=1.0, randomize=True, parallel=parallel)
    singles = [FlexBoomEnv(duration=1.0, randomize=True) for _ in range(2)]
    obs, _ = vec.reset(seed=9)
    acts = np.random.default_rng(1).uniform(-0.2, 0.2, (50, 2, 1))
    rows = [vec.step(a)[:4] for a in acts]
    ends = []
    for i, env in enumerate(singles):
        first, _ = env.reset(seed=9 + i)
        np.testing.assert_array_equal(first, obs[i])
        for k, a in enumerate(acts):
            o, r, terminated, truncated, _ = env.step(a[i])
            np.testing.assert_array_equal(o, rows[k][0][i])
            assert r == rows[k][1][i]
            assert (terminated, truncated) == (rows[k][2][i], rows[k][3][i])
            if terminated or truncated:
                ends.append((k, terminated))
                break
    assert ends == [(49, False), (25, True)]


def test_run_baseline_on_a_batch_equals_single_envs():
    vec = FlexBoomVectorEnv(2, duration=0.2, randomize=True)
    batch = run_baseline(vec, seed=21)
    for i, res in enumerate(batch):
        single = run_baseline(FlexBoomEnv(duration=0.2, randomize=True), seed=21 + i)[0]
        assert res.episode_return == single.episode_return
        assert res.payload == single.payload and res.steps == 200
        np.testing.assert_array_equal(res.trajectory.theta, single.trajectory.theta)


def test_baseline_policy_acts_on_observations_only():
    env = FlexBoomEnv(duration=0.05, **TICK)
    obs, info = env.reset(seed=0)
    policy = baseline_policy()
    with pytest.raises(RuntimeError, match="reset"):
        policy(obs, info)
    policy.reset(obs, info)
    action = policy(obs, info)
    assert action.shape == (1,) and -1.0 <= action[0] <= 1.0
    with pytest.raises(ValueError, match="controller must be one of"):
        baseline_policy("lqr")


def test_record_episode(tmp_path):
    env = RecordEpisode(FlexBoomEnv(duration=0.05), tmp_path / "ep-{episode}.rrd")
    for seed in (0, 1):
        env.reset(seed=seed)
        done = False
        while not done:
            *_, terminated, truncated, _ = env.step(np.array([0.1]))
            done = terminated or truncated
    env.reset(seed=2)
    env.step(np.array([0.0]))
    env.close()  # the unfinished third episode too
    assert [p.name for p in env.paths] == ["ep-0.rrd", "ep-1.rrd", "ep-2.rrd"]
    assert all(p.stat().st_size > 1000 for p in env.paths)
    traj = env.unwrapped.trajectory()
    # one step of the third episode: 0.02 s, 20 ticks, and the start
    assert len(traj.t) == 21 and traj.meta["frames"]["boom"].shape[1:] == (12, 3)


_RENDER = """
import numpy as np
from mjflex.gym import FlexBoomEnv, RenderError
env = FlexBoomEnv(render_mode="rgb_array", render_size=(120, 160))
env.reset(seed=0)
try:
    frame = env.render()
except RenderError as exc:
    print("ERROR", exc)
else:
    boom = (frame[..., 0] > 100) & (frame[..., 2] < 80)  # the orange boom
    print("FRAME", frame.shape, frame.dtype, int(boom.sum()))
    from gymnasium.utils.env_checker import check_env
    check_env(env)
    print("CHECKED")
"""


@pytest.mark.parametrize("gl", ["egl", "osmesa"])
def test_render_or_a_clear_error(gl):
    # MUJOCO_GL named: MuJoCo's backend or its error (unset, headless: test_gym_headless.py)
    res = _python(_RENDER, MUJOCO_GL=gl)
    out = res.stdout
    assert res.returncode == 0, res.stderr[-2000:]
    if out.startswith("FRAME"):
        assert "(120, 160, 3) uint8" in out and "CHECKED" in out
        assert int(out.split()[5]) > 50, out  # the boom is in the picture
    else:
        assert out.startswith("ERROR render_mode='rgb_array' needs an OpenGL context"), out
        assert f"MUJOCO_GL={gl}" in out and "MUJOCO_GL=egl" in out


def test_a_failed_simulation_terminates_with_its_message():
    # no end stops: leaving the stroke is a StrokeError, the episode ends on the last good state
    env = FlexBoomEnv(theta0=math.radians(88.0), overrides={"end_stop_stiffness": 0.0})
    env.log = True
    obs, _ = env.reset(seed=0)
    for _ in range(1000):
        new, reward, terminated, truncated, info = env.step(np.array([1.0]))
        if terminated or truncated:
            break
        obs = new
    assert terminated and "left its stroke" in info["failure"]
    np.testing.assert_array_equal(new, obs)  # the last valid observation
    assert math.isfinite(reward) and reward < 0.0
    traj = env.trajectory()
    assert traj.meta["failure_kind"] == "end_stop" and np.all(np.isfinite(traj.theta))
    assert "left its stroke" in traj.failure


def test_disabled_autoreset_resets_by_mask():
    vec = FlexBoomVectorEnv(2, duration=0.06, autoreset_mode=AutoresetMode.DISABLED)
    vec.reset(seed=0)
    for _ in range(3):  # 3 steps of 0.02 s
        *_, truncated, _ = vec.step(np.zeros((2, 1)))
    assert truncated.tolist() == [True, True]
    with pytest.raises(RuntimeError, match="autoreset is disabled"):
        vec.step(np.zeros((2, 1)))
    obs, info = vec.reset(options={"reset_mask": np.array([True, True])})
    assert info["_at_rest"].tolist() == [True, True] and obs.shape == (2, 7)
    vec.step(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(options={"reset_mask": np.array([1, 0])})


def test_is_success_at_the_end_says_whether_the_boom_is_in_the_targets_band():
    # the baseline controller settles paper's 30 -> 60 deg move in 1.15 s (README); held still,
    # the boom stays near 30 deg, far outside the band max(2 % of 30 deg, 0.2 deg)
    from mjflex.gym import baseline_policy

    env = FlexBoomEnv(preset="paper", duration=2.0, **TICK)
    policy = baseline_policy()
    obs, info = env.reset(seed=0)
    policy.reset(obs, info)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        if terminated or truncated:
            break
    assert truncated and info["is_success"] is True
    assert abs(env.plant.observe().theta - math.radians(60.0)) <= math.radians(0.6)
    env.reset(seed=0)
    hold = np.array([env.plant.hold_spool / env.params.hydraulics.spool_max])
    while True:
        _, _, terminated, truncated, info = env.step(hold)
        if terminated or truncated:
            break
    assert truncated and info["is_success"] is False


def test_the_reward_terms_in_info_sum_to_the_reward():
    env = FlexBoomEnv(preset="realistic", theta0=math.radians(88.0),
                      theta_target=math.radians(80.0), duration=1.0)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(1000):
        _, reward, terminated, truncated, info = env.step(rng.uniform(0.5, 1.0, 1))
        total = sum(info[name] for name in ("reward_tracking", "reward_vibration",
                                            "reward_effort", "reward_termination")
                    if name in info)
        assert total == pytest.approx(reward, rel=1e-12, abs=1e-15)
        assert info["reward_tracking"] <= 0 and info["reward_effort"] < 0
        if terminated or truncated:
            break
    assert terminated and info["reward_termination"] < 0  # driven onto the upper end stop


def test_randomize_draws_the_start_and_the_target_over_the_stroke():
    from mjflex.gym.config import RANDOM_MARGIN

    env = FlexBoomEnv(preset="realistic", randomize=True, duration=0.01)
    starts, targets = [], []
    env.reset(seed=3)
    h = env.params.hydraulics
    for _ in range(60):
        _, info = env.reset()
        starts.append(info["theta0"])
        targets.append(info["timeline"].moves[0].theta)
    low, high = h.theta_min + RANDOM_MARGIN, h.theta_max - RANDOM_MARGIN
    for values in (starts, targets):
        assert low <= min(values) and max(values) <= high
        # 60 uniform draws over 71 deg: the extreme ones within 10 deg of the ends
        assert min(values) < low + math.radians(10) and max(values) > high - math.radians(10)
    # what is given is kept
    _, info = env.reset(options={"theta0": 0.6, "theta_target": 1.2})
    assert info["theta0"] == 0.6 and info["timeline"].moves[0].theta == 1.2
    # and the draws repeat with the seed
    a = [FlexBoomEnv(randomize=True).reset(seed=11)[1]["theta0"] for _ in range(2)]
    assert a[0] == a[1]

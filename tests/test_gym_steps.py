"""The env's step of ``control_period`` (several control ticks a step), its reward (the mean of
the ticks' costs), its observation (raw or scaled, with rates), sensors read once a step, the
batched env and the baseline at that step; each against the env of one tick a step (``TICK``)."""

import math

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from mjflex.errors import ParameterError  # noqa: E402
from mjflex.gym import (  # noqa: E402
    FlexBoomEnv,
    FlexBoomVectorEnv,
    baseline_policy,
    run_baseline,
)
from mjflex.gym.env import REWARD_TERMS  # noqa: E402
from mjflex.gym.observation import ObservationScale  # noqa: E402
from mjflex.plants.sensors import SensorModel  # noqa: E402
from mjflex.presets import preset_params  # noqa: E402
from mjflex.timeline import Move, PayloadChange, Timeline, TipForce  # noqa: E402

AutoresetMode = gymnasium.vector.AutoresetMode
TICK = {"control_period": None, "observation": "raw", "dtype": "float64"}
RAW = {"observation": "raw", "dtype": "float64"}  # 0.02 s a step (the default), SI float64
N = 20  # control ticks in the default control_period, 0.02 s at 1 kHz


# --- control_period -----------------------------------------------------------------------
@pytest.mark.parametrize(("period", "match"), [
    (0.0015, r"config.control_period must be a whole number of control ticks \(1/control_rate "
             r"= 0.001 s from config\), got 0.0015 s"),
    (0.0005, r"config.control_period must be a whole number of control ticks"),
    (0.0, r"config.control_period must be > 0 s \(or None: one control tick\), got 0"),
    (-0.02, r"config.control_period must be > 0 s \(or None: one control tick\), got -0.02"),
    (math.nan, r"config.control_period must be finite, got nan"),
    ("0.02", r"config.control_period must be a number, got '0.02'"),
    (True, r"config.control_period must be a number, got True"),
])
def test_a_bad_control_period_is_refused_by_name(period, match):
    for make in (lambda: FlexBoomEnv(control_period=period),
                 lambda: FlexBoomVectorEnv(2, control_period=period)):
        with pytest.raises(ParameterError, match=match) as caught:
            make()
        assert isinstance(caught.value, ValueError)


def test_no_control_period_is_one_tick_a_step():
    env = FlexBoomEnv(control_period=None, duration=0.005)
    _, info = env.reset(seed=0)
    assert info["control_period"] == 1e-3
    steps = [env.step(np.array([0.1], dtype=np.float32)) for _ in range(5)]
    assert [s[4]["t"] for s in steps] == pytest.approx([1e-3, 2e-3, 3e-3, 4e-3, 5e-3], abs=1e-12)
    assert [s[2:4] for s in steps] == [(False, False)] * 4 + [(False, True)]


def test_an_episode_is_its_duration_in_steps_the_last_one_shorter():
    # 0.05 s at 0.02 s a step: 3 steps of 20, 20 and 10 ticks, the 3rd truncates
    env = FlexBoomEnv(duration=0.05)
    env.log = True
    _, info = env.reset(seed=0)
    assert info["control_period"] == 0.02 and env.metadata["render_fps"] == 50
    out = [env.step(np.array([0.2], dtype=np.float32)) for _ in range(3)]
    assert [o[4]["t"] for o in out] == pytest.approx([0.02, 0.04, 0.05], abs=1e-12)
    assert [o[2:4] for o in out] == [(False, False), (False, False), (False, True)]
    assert len(env.trajectory().t) == 51  # 50 ticks and the start
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.array([0.0], dtype=np.float32))


def test_the_defaults_and_the_default_weights():
    from mjflex.gym.config import FlexBoomConfig

    cfg = FlexBoomConfig()
    assert (cfg.control_period, cfg.observation, cfg.dtype) == (0.02, "scaled", "float32")
    assert (cfg.w_theta, cfg.w_theta_abs, cfg.w_vibration, cfg.w_effort) == (
        1.0, 1.0, 2.5e-4, 1e-3)
    # and the tick's terms carry them (one tick a step: the plant's state before and after)
    env = FlexBoomEnv(**TICK)
    env.reset(seed=0)
    env.step(np.array([-0.5]))
    before = env.plant.observe()
    _, reward, *_, info = env.step(np.array([0.4]))
    after = env.plant.observe()
    wdot = (after.tip_deflection - before.tip_deflection) * 1000.0
    e = after.theta - math.radians(60)
    assert info["reward_tracking"] == pytest.approx(-(e**2 + abs(e)), rel=1e-12)
    assert info["reward_vibration"] == pytest.approx(-2.5e-4 * wdot**2, rel=1e-9)
    assert info["reward_vibration"] < -1e-9  # the first tick after a reversal: the tip moves
    assert info["reward_effort"] == pytest.approx(-1e-3 * 0.4**2, rel=1e-12)
    assert reward == pytest.approx(sum(info[t] for t in REWARD_TERMS), rel=1e-12)


# --- the same held actions: one tick a step against 20 ticks a step ------------------------
# a move mid-step (tick 130: step 6's 11th tick) and a payload change mid-step (tick 70)
_MIDSTEP = Timeline((Move(0.0, math.radians(60.0)), Move(0.13, math.radians(50.0))),
                    (PayloadChange(0.07, 250.0),))
_TICKS = 310  # 0.31 s: 15 steps of 20 ticks and a 16th of 10


def _ticks_of(j: int) -> range:
    return range(N * j, min(N * (j + 1), _TICKS))


@pytest.fixture(scope="module")
def paper_runs():
    """One episode of paper (no sensor noise) with the same actions, each held for one step of
    0.02 s: by the tick env (TICK) tick by tick, by a raw step env and by a default one."""
    acts = np.random.default_rng(0).uniform(-0.3, 0.3, (16, 1))
    fields = {"preset": "paper", "duration": 0.31, "scenario": _MIDSTEP}
    runs = {}
    for name, extra in (("tick", TICK), ("raw", RAW), ("scaled", {})):
        env = FlexBoomEnv(**fields, **extra)
        obs, info = env.reset(seed=0)
        rows = [(obs, 0.0, False, False, info)]
        for k in range(_TICKS if name == "tick" else 16):
            rows.append(env.step(acts[k // N] if name == "tick" else acts[k]))
        assert rows[-1][3] and not any(r[2] for r in rows)  # ran to its end
        runs[name] = (env, rows)
    return runs


@pytest.mark.parametrize("name", ["raw", "scaled"])
def test_the_step_reward_is_the_mean_of_its_ticks_costs(paper_runs, name):
    _, ticks = paper_runs["tick"]
    _, steps = paper_runs[name]
    assert len(steps) == 17  # the reset and 16 steps
    for j in range(16):
        _, reward, *_, info = steps[j + 1]
        mine = [ticks[k + 1] for k in _ticks_of(j)]  # the tick env's rows of this step's ticks
        # the last step has 10 ticks and still divides by 20
        assert reward == pytest.approx(sum(r[1] for r in mine) / N, rel=1e-12), j
        for term in REWARD_TERMS:
            assert info[term] == pytest.approx(sum(r[4][term] for r in mine) / N, rel=1e-12,
                                               abs=1e-300), (j, term)
        assert info["t"] == mine[-1][4]["t"]


def test_the_raw_observation_is_the_tick_envs_at_the_steps_end_with_its_rates(paper_runs):
    _, ticks = paper_runs["tick"]
    env, steps = paper_runs["raw"]
    assert env.observation_space.dtype == np.float64 and steps[0][0].shape == (7,)
    np.testing.assert_array_equal(steps[0][0], ticks[0][0])  # the reset, rates 0
    assert steps[0][0][5] == 0.0 and steps[0][0][6] == 0.0
    for j in range(16):
        span = _ticks_of(j)
        obs, end, start = steps[j + 1][0], ticks[span[-1] + 1][0], ticks[span[0]][0]
        # theta, w, P1, P2 and the target in force for the next step (the move at tick 130
        # reaches it at the end of step 6)
        np.testing.assert_array_equal(obs[:5], end[:5], err_msg=f"step {j}")
        elapsed = len(span) / 1000.0  # 0.02 s, the last step 0.01 s
        assert obs[5] == pytest.approx((end[0] - start[0]) / elapsed, rel=1e-12, abs=1e-15)
        assert obs[6] == pytest.approx((end[1] - start[1]) / elapsed, rel=1e-12, abs=1e-15)
    assert steps[6][0][4] == math.radians(60.0) and steps[7][0][4] == math.radians(50.0)


def test_the_scaled_observation_is_the_scale_of_the_raw_one(paper_runs):
    _, raw = paper_runs["raw"]
    env, scaled = paper_runs["scaled"]
    params = preset_params("paper")
    scale = ObservationScale.of(params)
    assert env.scale == scale and env.observation_space.dtype == np.float32
    for j, (a, b) in enumerate(zip(raw, scaled, strict=True)):
        assert b[0].dtype == np.float32
        np.testing.assert_allclose(b[0], scale.scaled(a[0]), rtol=1e-6, atol=1e-6,
                                   err_msg=f"step {j}")
        assert b[1] == a[1]  # the reward does not depend on the observation
    # the scales by their formulas (observation.py) with paper's Table 1 values: L = 10 m,
    # m_b = 468 kg, m_p = 400 kg, EI = 1e8 N m^2, the stroke 15..90 deg, P_s = 600 MPa
    w_ref = 9.81 * (468.0 * 10.0**3 / 8 + 400.0 * 10.0**3 / 3) / 1e8
    omega_1 = math.sqrt(3 * 1e8 / 10.0**3 / (400.0 + 0.236 * 468.0))
    assert scale.w_ref == pytest.approx(w_ref, rel=1e-12) and w_ref == pytest.approx(
        0.018819, rel=1e-4)
    assert scale.tip_rate_ref == pytest.approx(w_ref * omega_1, rel=1e-12)
    assert scale.theta_mid == pytest.approx(math.radians(52.5), rel=1e-12)
    assert scale.theta_half == pytest.approx(math.radians(37.5), rel=1e-12)
    assert scale.theta_rate_ref == scale.theta_half
    assert (scale.p_tank, scale.p_supply) == (0.0, 6e8)


@pytest.mark.parametrize("theta0", [88.0, 80.0])
def test_an_end_stop_mid_step_ends_the_step_and_pays_the_ticks_left_over_n(theta0):
    # full valve up onto the upper end stop: from 88 deg in the 1st step (tick 5), from 80 deg
    # in the 3rd (tick 45); the tick env and the step env end at the same tick
    fields = {"theta0": math.radians(theta0), "theta_target": math.radians(70.0),
              "duration": 1.0}
    rows = {}
    for name, extra in (("tick", TICK), ("step", {})):
        env = FlexBoomEnv(**fields, **extra)
        env.reset(seed=0)
        rows[name] = []
        while True:
            out = env.step(np.array([1.0]))
            rows[name].append(out)
            if out[2] or out[3]:
                break
    ticks, steps = rows["tick"], rows["step"]
    end = len(ticks)  # the tick the stop was touched
    assert ticks[-1][2] and steps[-1][2] and not steps[-1][3]
    assert end % N != 0 and len(steps) == end // N + 1  # mid-step
    assert steps[-1][4]["t"] == ticks[-1][4]["t"] and steps[-1][4]["end_stop_time"] > 0.0
    for j, (_, reward, *_, info) in enumerate(steps):
        mine = ticks[N * j:N * (j + 1)]
        assert reward == pytest.approx(sum(r[1] for r in mine) / N, rel=1e-12)
        for term in REWARD_TERMS:
            assert info[term] == pytest.approx(sum(r[4][term] for r in mine) / N, rel=1e-12)
    left = ticks[-1][4]["reward_termination"]
    assert steps[-1][4]["reward_termination"] == pytest.approx(left / N, rel=1e-12)
    # the ticks left (1000 - end) pay at least the worst tracking error (w_theta s^2 +
    # w_theta_abs s, both 1) and the full valve (w_effort 1e-3)
    h = preset_params("paper").hydraulics
    span = max(h.theta_max - math.radians(70.0), math.radians(70.0) - h.theta_min)
    assert left <= -(span**2 + span + 1e-3) * (1000 - end)
    total = sum(steps[-1][4][t] for t in (*REWARD_TERMS, "reward_termination"))
    assert total == pytest.approx(steps[-1][1], rel=1e-12)


# --- observation bounds under exploration --------------------------------------------------
@pytest.mark.parametrize("preset", ["paper", "realistic", "mobile"])
def test_scaled_observations_stay_of_order_one_under_random_actions(preset):
    # uniform random valve held 20 ms, randomised episodes of 2 s: measured over 12 episodes a
    # preset, the largest |component| was 6.2 (paper's tip rate, whose 600 MPa supply swings
    # the boom at ~60 m/s; 2.7 on realistic, 1.9 on mobile). Bound 8: a margin of 1.8 in
    # asinh, a tip rate ~6x beyond the largest measured
    env = FlexBoomEnv(preset=preset, randomize=True, duration=2.0)
    peak = np.zeros(7)
    for episode in range(2):
        rng = np.random.default_rng(100 + episode)
        obs, _ = env.reset(seed=episode)
        while True:
            assert env.observation_space.contains(obs)
            peak = np.maximum(peak, np.abs(obs))
            obs, _, terminated, truncated, _ = env.step(
                rng.uniform(-1.0, 1.0, 1).astype(np.float32))
            if terminated or truncated:
                break
        peak = np.maximum(peak, np.abs(obs))
    assert np.all(np.isfinite(peak)) and peak.max() <= 8.0, peak
    assert peak[[0, 2, 3]].max() > 0.3  # the boom moved and the valve was worked


# --- sensors read once a step ----------------------------------------------------------------
def test_noisy_sensors_are_read_once_a_step_at_its_end():
    # realistic reads noisy, quantised sensors: replayed reading by reading from the sensor
    # seed, the observation of step j is the (reset's readings + j)-th reading of the true
    # state at the step's end (read every tick, the draws would not line up)
    env = FlexBoomEnv(preset="realistic", duration=0.2, **RAW)
    obs, info = env.reset(seed=2)
    replay = SensorModel(info["params"])
    assert replay.active
    rest = env.plant.observe()
    for _ in range(len(info["at_rest"]) + 1):  # the readings at rest and the initial one
        replay(rest)
    first = replay(rest)
    np.testing.assert_array_equal(obs[:4], [first.theta, first.tip_deflection, first.p1,
                                            first.p2])
    acts = np.random.default_rng(3).uniform(-0.5, 0.5, (10, 1))
    prev = first
    for j, a in enumerate(acts):
        obs, *_ = env.step(a)
        read = replay(env.plant.observe())
        np.testing.assert_array_equal(obs[:4], [read.theta, read.tip_deflection, read.p1,
                                                read.p2], err_msg=f"step {j}")
        assert obs[5] == pytest.approx((read.theta - prev.theta) / 0.02, rel=1e-12, abs=1e-15)
        prev = read
    # the sensors' generator drew for 10 readings after the reset, not 200
    assert env._sensors._rng.bit_generator.state == replay._rng.bit_generator.state


def test_a_logged_episode_reads_as_an_unlogged_one_and_records_each_steps_reading():
    acts = np.random.default_rng(5).uniform(-0.5, 0.5, (10, 1)).astype(np.float32)
    runs = []
    for log in (False, True):
        env = FlexBoomEnv(preset="realistic", randomize=True, duration=0.2, **RAW)
        env.log = log
        rows = [env.reset(seed=8)[0]]
        rows += [env.step(a)[0] for a in acts]
        runs.append((env, np.array(rows)))
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    # the recorded sensor columns: over step j's ticks, the reading the policy saw (the
    # observation before the step); at the last tick the last reading
    env, rows = runs[1]
    traj = env.trajectory()
    assert len(traj.t) == 201
    for i, name in enumerate(("theta_meas", "tip_deflection_meas", "p1_meas", "p2_meas")):
        expected = np.append(np.repeat(rows[:-1, i], N), rows[-1, i])
        np.testing.assert_array_equal(traj.extra[name], expected, err_msg=name)


# --- the batched env --------------------------------------------------------------------------
_EVENTS = Timeline(moves=(Move(0.0, math.radians(40.0)), Move(0.07, math.radians(30.0))),
                   events=(PayloadChange(0.03, 300.0), TipForce(0.05, 200.0, -300.0, 0.04)))


def _own_ticks(vec) -> list[int]:
    """Count, per sub-env, the ticks it books itself (the lane books the others)."""
    counts = [0] * vec.num_envs
    for i, env in enumerate(vec.envs):
        def counting(*args, _i=i, _end=env._end, **kwargs):
            counts[_i] += 1
            return _end(*args, **kwargs)
        env._end = counting
    return counts


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("fields", [
    # sensor noise on; crane 0 reaches its lower end stop at tick 92 (step 5's 13th)
    {"preset": "realistic", "randomize": True, "duration": 0.2, "theta0": math.radians(15.5)},
    # a payload change (tick 30), a tip force (ticks 50..89) and a move (tick 70) mid-step
    {"preset": "paper", "randomize": True, "duration": 0.15, "scenario": _EVENTS,
     "theta0": math.radians(16.0), "theta_target": math.radians(40.0)},
], ids=["realistic-noise", "events-moves"])
def test_batched_steps_equal_sync_vector_env(fields, mode):
    n = 3
    vec = FlexBoomVectorEnv(n, autoreset_mode=mode, **fields)
    sync = gymnasium.vector.SyncVectorEnv([lambda: FlexBoomEnv(**fields) for _ in range(n)],
                                          autoreset_mode=mode)
    (o1, i1), (o2, i2) = vec.reset(seed=6), sync.reset(seed=6)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(i1["payload"], i2["payload"])
    assert o1.dtype == np.float32
    own = _own_ticks(vec)
    acts = np.random.default_rng(7).uniform(-0.3, 0.3, (20, n, 1)).astype(np.float32)
    acts[:, 0] = -1.0  # crane 0 onto its lower end stop, mid-step, again after each reset
    ticks, stops = 0, 0
    for k, a in enumerate(acts):
        live = n - int(vec._autoreset.sum())
        r1, r2 = vec.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"step {k}")
        np.testing.assert_array_equal(r1[4]["t"], r2[4]["t"], err_msg=f"step {k}")
        for ours, theirs in ((r1[4], r2[4]), (r1[4].get("final_info", {}),
                                              r2[4].get("final_info", {}))):
            for name in (*REWARD_TERMS, "reward_termination", "is_success", "end_stop_time"):
                assert (name in ours) == (name in theirs), (k, name)
                if name in ours:
                    np.testing.assert_array_equal(ours["_" + name], theirs["_" + name])
                    np.testing.assert_array_equal(ours[name], theirs[name], err_msg=f"{k}")
        if mode is AutoresetMode.SAME_STEP:
            np.testing.assert_array_equal(r1[4].get("_final_obs"), r2[4].get("_final_obs"))
            if "final_obs" in r1[4]:
                for i in np.flatnonzero(r1[4]["_final_obs"]):
                    np.testing.assert_array_equal(r1[4]["final_obs"][i], r2[4]["final_obs"][i])
        ticks += live * N  # at most: a step cut short has fewer
        stops += int(r1[2][0])
    assert stops >= 3
    assert sum(own) < ticks / 3  # most ticks were booked by the lane (noise or not)


# --- the baseline -------------------------------------------------------------------------
@pytest.mark.parametrize("fields", [
    {"preset": "paper", "duration": 2.0},
    {"preset": "realistic", "randomize": True, "duration": 1.0},  # noise: the same draws
], ids=["paper", "realistic-random"])
def test_run_baseline_at_the_default_step_is_the_tick_run_over_n(fields):
    ours = run_baseline(FlexBoomEnv(**fields), seed=4)[0]
    ref = run_baseline(FlexBoomEnv(**fields, **TICK), seed=4)[0]
    assert (ours.status, ours.settling_time_s) == (ref.status, ref.settling_time_s)
    assert ours.payload == ref.payload and ours.steps == ref.steps
    assert ours.episode_return == pytest.approx(ref.episode_return / N, rel=1e-12)
    np.testing.assert_array_equal(ours.trajectory.theta, ref.trajectory.theta)
    if fields["preset"] == "paper":
        assert ours.status == "settled"


def test_run_baseline_on_a_default_batch_is_the_tick_batch_over_n():
    ours = run_baseline(FlexBoomVectorEnv(2, duration=0.2, randomize=True), seed=3)
    ref = run_baseline(FlexBoomVectorEnv(2, duration=0.2, randomize=True, **TICK), seed=3)
    for a, b in zip(ours, ref, strict=True):
        assert (a.status, a.settling_time_s, a.payload) == (b.status, b.settling_time_s,
                                                            b.payload)
        assert a.episode_return == pytest.approx(b.episode_return / N, rel=1e-12)


@pytest.mark.parametrize("fields", [{}, {"observation": "raw"}, {"control_period": None},
                                    {"observation": "raw", "dtype": "float64"}],
                         ids=["defaults", "raw", "one-tick", "raw-float64"])
def test_baseline_policy_refuses_an_env_not_raw_at_one_tick(fields):
    env = FlexBoomEnv(duration=0.05, **fields)
    obs, info = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"BaselinePolicy needs an env of observation='raw' "
                                         r"and control_period=None.*run_baseline"):
        baseline_policy().reset(obs, info)
    env = FlexBoomEnv(duration=0.05, **TICK)  # and takes the one it needs
    obs, info = env.reset(seed=0)
    policy = baseline_policy()
    policy.reset(obs, info)
    assert policy(obs, info).shape == (1,)


def test_a_reset_refused_for_its_control_period_changes_nothing():
    # the episode's control rate (an override) must divide the period: refused before the env
    # takes any of the new episode's state (it had replaced the plant, rate and params first)
    env = FlexBoomEnv(control_period=0.003, duration=0.1)
    env.reset(seed=0)
    env.step(np.array([0.1], np.float32))
    before = (env.plant, env.params, env._rate, env._k, env._done)
    with pytest.raises(ValueError, match="control_period"):
        env.reset(options={"overrides": {"control_rate": 500.0}})
    assert (env.plant, env.params, env._rate, env._k, env._done) == before

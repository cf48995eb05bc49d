"""The crane as a Gymnasium environment: one env step holds one action for ``control_period``.

Observation (a ``Box`` of ``config.dtype``, default float32; :mod:`mjflex.gym.observation`)::

    [θ, w, P1, P2, θ_target, θ̇, ẇ]     scaled to order one (default), or rad, m, Pa, Pa, rad,
                                          rad/s, m/s with ``observation="raw"``

θ, the tip deflection w and the chamber pressures are what the crane's sensors read
(:class:`~mjflex.plants.sensors.SensorModel`: the preset's noise and quantisation; none on
``paper``) at the step's end (read once a step: a recorded episode's sensor columns hold each
step's reading over its ticks, what the policy saw), θ_target is the target in force for the
next step (a scenario's moves change it), θ̇ and ẇ the readings' mean rates over the step.
The scales come from the configuration's plant (fixed for the env's life, also when
``randomize`` draws the payload).

Action: ``[u]`` (shape (1,)), u in [-1, 1], the spool command u·spool_max held over the step's
ticks (zero-order hold). A finite u outside [-1, 1] is clipped to it (the valve's travel); a
scalar, another shape, a non-number (string, bool) or a non-finite u is refused with a
``ValueError`` naming the expected shape and range.

Timing: ``control_period`` [s] (default 0.02: 20 ticks of the 1 kHz control tick; None: one
tick) is a whole number n of control ticks; the plant, events and moves still act tick by tick
inside a step (a move's target reaches the observation at the end of the step it falls in). An
episode of ``duration`` is ceil(duration · rate / n) steps; the last may be shorter.

Reward per step: the mean, over the step's n ticks, of the tick cost from the plant's true state
at each tick's end (dimensionless)::

    r = −(1/n) Σ_ticks ( w_theta e² / rad²  +  w_theta_abs |e| / rad
                         +  w_vibration ẇ² / (m/s)²  +  w_effort u² ),   e = θ − θ_target

ẇ = (w_k − w_{k−1}) · control_rate is the tip's deflection rate over the tick: residual vibration
without penalising the static sag, which a crane cannot avoid. An episode's return is thus 1/n
of the tick-by-tick return, whatever n (a step cut short still divides by n). Defaults
w_theta = 1, w_theta_abs = 1, w_vibration = 2.5e-4, w_effort = 1e-3. Why (issue 23): e² alone
has no slope near the target (0.5° of error costs 7.6e-5 a tick): PPO on ``paper`` with e² only
(300k steps, ``benchmarks/train_ppo.py``) learned to come near every target (held-out median
return −1.6) but ended inside the success band in 11 of 100 held-out episodes; |e| keeps the
same slope all the way into the band. The vibration weight is balanced under exploration:
with random actions held 20 ms, measured over 6 randomised episodes per preset
(``benchmarks/gym_reward_terms.py``), uniform random actions and the old 0.01 made the
vibration term 43x the e² tracking term on ``paper`` (18.7 against 0.44 per step: its 600 MPa
supply swings the boom hard), so what a policy learned first was to hold still; at 2.5e-4 it is
0.46 of the tracking term there (0.47 against 1.02 with |e|; 0.34 under PPO's first policy,
Gaussian σ 0.37), and on the crane presets under 1/1000 of it (their
25 MPa supply moves the boom ~8x slower). Termination: the cylinder touched an end stop (the
plant's ``end_stop_time`` > 0) or the simulation failed (``info["failure"]``; the observation is
then the last valid one); the step ends at that tick, and also pays, for every tick left in the
episode, the largest tracking error the stroke allows against the present target, the full valve,
and the episode's mean vibration cost per tick before the terminal one (an end stop's impact is not
a tick left): no tick of a continued episode tracks or spends worse, and its vibration costs what it
has cost on average, so ending early never pays (a stochastic policy paid less by crashing when only
the tracking cost was charged). Truncation: the env ends the episode itself at its ``duration`` (no
``TimeLimit`` wrapper or ``max_episode_steps`` is needed). The last step's info carries
``is_success``: not terminated, and θ within max(2 % of the move's step, 0.2°) of the target at the
end (the band of ``mjflex robustness``).

``reset(seed=..., options=...)``: options (radians, SI) as the
:class:`~mjflex.gym.config.FlexBoomConfig` fields :data:`~mjflex.gym.config.EPISODE_FIELDS`, plus
``sensor_seed`` (int: the noise seed, else drawn from the env's RNG). Reset info: ``t``,
``at_rest`` ((n, 4): θ, w, P1, P2 read n times while the crane stands still before t = 0, as
:func:`mjflex.rollout.rollout_many` reads them for payload identification; n = identify_window ·
control_rate with the sensors on, else 1), ``initial`` (one more reading, a controller's
``Setup.initial``), ``hold_spool`` [m], ``params`` (the episode's :class:`~mjflex.params.Params`,
its ``seed`` the sensor seed), ``preset``, ``theta0``, ``timeline``, ``duration``, ``payload``,
``beta_e``, ``control_period`` [s] and ``observation``. Step info: ``t`` (the plant's time
[s]), the reward's terms (:data:`REWARD_TERMS`, each the step's mean over its ticks:
``reward_tracking`` −(w_theta e² + w_theta_abs |e|), ``reward_vibration`` −w_vibration ẇ²,
``reward_effort`` −w_effort u²; with ``reward_termination``, the ticks left / n, they sum to the
reward up to rounding), and at the episode's end ``end_stop_time`` [s], ``is_success`` (and
``failure``, ``reward_termination``).

Rendering (``render_mode="rgb_array"``): ``mujoco.Renderer`` with MuJoCo's GL backend
(``MUJOCO_GL``); on Linux with ``MUJOCO_GL`` unset and no display, EGL, else OSMesa, found by
the env (:mod:`mjflex.gym._gl`), a :class:`RenderError` saying what was tried only when none
works. Pickling and ``copy.deepcopy`` work at any point (the plant is rebuilt and given its
state: :meth:`FlexBoomEnv.__getstate__`); the copy steps on bit for bit as the original.
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from mjflex.errors import ActionError, ParameterError
from mjflex.gym._gl import RenderError, make_renderer
from mjflex.gym.config import FlexBoomConfig, _number, _refuse_unknown, _resolve_episode
from mjflex.gym.observation import OBS_NAMES, OBSERVATIONS, ObservationScale
from mjflex.hydraulics.stepper import STOP_TIME
from mjflex.interface import Observation, SimulationError, StrokeError
from mjflex.params import Params
from mjflex.plants import make_plant
from mjflex.plants.sensors import SensorModel
from mjflex.recorder import Recorder
from mjflex.rollout import Schedule, Trajectory

__all__ = ["FlexBoomEnv", "RenderError", "OBS_NAMES", "REWARD_TERMS"]

# each step's info: the reward's terms, −(w_theta e² + w_theta_abs |e|), −w_vibration ẇ²,
# −w_effort u²
REWARD_TERMS = ("reward_tracking", "reward_vibration", "reward_effort")
_FRAME_RATE = 50.0  # Hz: boom frames kept for a recording's 3-D view


class FlexBoomEnv(gymnasium.Env):
    """The MuJoCo crane (hydraulic cylinder, flexible N-link boom) as a ``gymnasium.Env``; see
    the module docstring for spaces, reward and info. ``FlexBoomEnv(config, render_mode=None,
    **fields)``: ``fields`` override ``config``'s (:class:`FlexBoomConfig`) by name."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1000}

    def __init__(self, config: FlexBoomConfig | None = None, render_mode: str | None = None,
                 **fields: Any) -> None:
        names = [f.name for f in dataclasses.fields(FlexBoomConfig)]
        _refuse_unknown(fields, names, "FlexBoomEnv option")
        cfg = dataclasses.replace(config if config is not None else FlexBoomConfig(), **fields)
        for name in ("w_theta", "w_theta_abs", "w_vibration", "w_effort"):
            if _number(f"config.{name}", getattr(cfg, name)) < 0.0:
                raise ParameterError(f"config.{name} must be >= 0, got {getattr(cfg, name)}")
        if cfg.dtype not in ("float32", "float64"):
            raise ParameterError(f"config.dtype must be 'float32' or 'float64', got {cfg.dtype!r}")
        if cfg.observation not in OBSERVATIONS:
            raise ParameterError(f"config.observation must be one of {', '.join(OBSERVATIONS)}, "
                                 f"got {cfg.observation!r}")
        if cfg.control_period is not None and not (
                _number("config.control_period", cfg.control_period) > 0.0):
            raise ParameterError(f"config.control_period must be > 0 s (or None: one control "
                                 f"tick), got {cfg.control_period}")
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config, self.render_mode = cfg, render_mode
        first = _resolve_episode(cfg, {}, None)  # the configuration's own mistakes, refused now
        per_step = _ticks_per_step(cfg.control_period, first.params.sim.control_rate)
        self.metadata = {**self.metadata, "render_fps": max(
            1, int(round(first.params.sim.control_rate / per_step)))}
        dtype = np.dtype(cfg.dtype)
        self._dtype = dtype
        self._raw = cfg.observation == "raw"
        self.scale = ObservationScale.of(first.params)  # fixed for the env's life
        low, high = self.scale.bounds(cfg.observation, first.params.boom.length)
        self.observation_space = spaces.Box(low=low.astype(dtype), high=high.astype(dtype),
                                            dtype=dtype)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=dtype)
        self.log = False  # keep the episode's true state (trajectory(); RecordEpisode sets it)
        self.plant: Any = None
        self._plants: dict[Params, Any] = {}
        self._renderer: Any = None
        self._done = True
        self._logged = False
        self._w = (cfg.w_theta, cfg.w_vibration, cfg.w_effort, cfg.w_theta_abs)

    # --- episode set-up -------------------------------------------------------------------------
    def _plant_for(self, params: Params) -> Any:
        plant = self._plants.get(params)
        if plant is None:
            if len(self._plants) >= 4:  # randomised episodes: keep the few latest plants
                self._plants.pop(next(iter(self._plants)))
            plant = make_plant("mujoco", params, self.config.compiled)
            self._plants[params] = plant
        return plant

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        ep = _resolve_episode(self.config, options or {}, self.np_random)
        per_step = _ticks_per_step(self.config.control_period, ep.params.sim.control_rate,
                                   "the episode's parameters")  # refused before any change
        self._episode = ep
        plant = self.plant = self._plant_for(ep.params)
        params = ep.params.replace(seed=ep.sensor_seed)
        self.params = params
        sim = params.sim
        self._rate = sim.control_rate
        self._n_steps = sim.steps_per_tick
        self._per_step = per_step
        self._n_ticks = int(round(ep.duration * self._rate))
        self._spool_max = params.hydraulics.spool_max
        schedule = Schedule.of(ep.timeline, self._rate, self._n_ticks)
        self._moves, self._actions = schedule.moves, schedule.actions
        self._target = ep.timeline.moves[0].theta
        self._move_from = ep.theta0  # where the move to the present target began [rad]
        h = params.hydraulics
        self._stroke = (h.theta_min, h.theta_max)
        self._vibration_sum = 0.0  # Σ w_vibration ẇ² over the episode's ticks so far
        self._payload = params.boom.payload
        true = plant.reset(ep.theta0)
        self._stop_time = plant.hydraulic_state[:, STOP_TIME]  # a view: s on a stop, per cylinder
        sensors = self._sensors = SensorModel(params)
        n_rest = int(round(sim.identify_window * self._rate)) if sensors.active else 1
        at_rest = np.array([_reading(sensors(true)) for _ in range(max(n_rest, 1))])
        initial = np.array(_reading(sensors(true)))
        self._true, self._k, self._u, self._done = true, 0, 0.0, False
        self._failure: SimulationError | None = None
        self._reading = sensors(true)
        self._obs = self._observe(self._reading, 0.0, 0.0)
        self._sums = [0.0, 0.0, 0.0, 0.0]  # the step's Σ cost, tracking, vibration, effort
        self._in_step, self._flags, self._extra = 0, (False, False), None
        self._logged = self.log
        if self.log:
            every = max(1, int(round(self._rate / _FRAME_RATE)))
            self._recorder = Recorder(self._n_ticks, every, plant.boom_geometry()[0].shape[0])
        info = {"t": true.t, "at_rest": at_rest, "initial": initial,
                "hold_spool": plant.hold_spool, "params": params, "preset": ep.preset,
                "theta0": ep.theta0, "timeline": ep.timeline, "duration": ep.duration,
                "payload": params.boom.payload, "beta_e": params.hydraulics.beta_e,
                "control_period": self._per_step / self._rate,
                "observation": self.config.observation}
        return self._obs.copy(), info

    def _observe(self, meas: Observation, theta_rate: float, tip_rate: float) -> np.ndarray:
        raw = np.array((meas.theta, meas.tip_deflection, meas.p1, meas.p2, self._target,
                        theta_rate, tip_rate))
        return (raw if self._raw else self.scale.scaled(raw)).astype(self._dtype)

    # --- stepping: _begin (the action), then per tick _begin_tick (events, command), the
    # plant's physics steps and _end (the tick's books), and _finish (the step's books) --------
    def _begin(self, action: Any) -> None:
        """Start a step holding ``action``."""
        if self._done:
            raise RuntimeError("the episode is over (or never began): call reset() first")
        u = _action_value(action)
        self._u = 1.0 if u > 1.0 else -1.0 if u < -1.0 else u
        self._sums = [0.0, 0.0, 0.0, 0.0]
        self._in_step, self._flags, self._extra = 0, (False, False), None
        self._from = (self._reading.theta, self._reading.tip_deflection)

    def _begin_tick(self) -> None:
        """The step's next tick: its events, its record, the command held over it."""
        u = self._u
        actions = self._actions.get(self._k)
        if actions:  # events act over [t_k, t_k+1), as in rollout_many
            for kind, value in actions:
                if kind == "payload":
                    self._payload = value
                    self.plant.set_payload(value)
                else:
                    self.plant.set_tip_force(*value)
        if self._logged:  # the tick as rollout records it: at the decision, events applied
            self._record(self._k, u * self._spool_max)
        self.plant.command(u * self._spool_max)

    def _end(self, clamped: int, values: np.ndarray | None = None) -> bool:
        """Book the tick the plant has stepped (``values``: its observation values, when the
        vector env computed them with the physics); whether it ended the step (the episode
        ended, or the step's last tick)."""
        plant, prev = self.plant, self._true
        try:
            true = (plant.finish_tick(clamped) if values is None
                    else plant.finish_observed(clamped, values))
        except SimulationError as exc:
            true, self._failure = prev, exc
        self._true = true
        self._k = k = self._k + 1
        wt, wv, wu, wa = self._w
        e = true.theta - self._target
        rate = (true.tip_deflection - prev.tip_deflection) * self._rate
        tracking = wt * e * e + wa * abs(e)
        vibration, effort = wv * rate * rate, wu * self._u * self._u
        cost = tracking + vibration + effort
        sums = self._sums
        sums[1] += tracking
        sums[2] += vibration
        sums[3] += effort
        stop = self._stop_time  # == plant.end_stop_time per cylinder, without its reduction
        terminated = self._failure is not None or bool(
            stop[0] > 0.0 if stop.size == 1 else stop.sum() > 0.0)
        truncated = not terminated and k >= self._n_ticks
        left = 0.0
        if terminated:  # the ticks before this one: an end stop's impact is no tick left
            left = self._worst_tick_cost() * max(self._n_ticks - k, 0)
            cost += left
        sums[0] += cost
        self._in_step += 1
        self._vibration_sum += vibration
        success = (not terminated and truncated
                   and abs(e) <= max(0.02 * abs(self._target - self._move_from),
                                     math.radians(0.2)))
        if k in self._moves:
            self._move_from, self._target = self._target, self._moves[k]
        self._flags = (terminated, truncated)
        if terminated or truncated:
            self._done = True
            extra = {"end_stop_time": plant.end_stop_time, "is_success": bool(success)}
            if terminated:
                extra["reward_termination"] = -left / self._per_step
            if self._failure is not None:
                extra["failure"] = str(self._failure)
            self._extra = extra
            return True
        return self._in_step >= self._per_step

    def _finish(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The step's observation, reward, flags and info, from its ticks' books."""
        n, sums = self._per_step, self._sums
        if self._failure is None:  # the sensors are read once a step, at its end
            elapsed = self._in_step / self._rate
            reading = self._reading = self._sensors(self._true)
            self._obs = self._observe(reading, (reading.theta - self._from[0]) / elapsed,
                                      (reading.tip_deflection - self._from[1]) / elapsed)
        info = {"t": self._true.t, REWARD_TERMS[0]: -sums[1] / n,
                REWARD_TERMS[1]: -sums[2] / n, REWARD_TERMS[2]: -sums[3] / n}
        if self._extra:
            info.update(self._extra)
        return self._obs, -sums[0] / n, self._flags[0], self._flags[1], info

    def _worst_tick_cost(self) -> float:
        """What a tick left after a termination costs: the worst tracking error the stroke
        allows against the present target, the full valve and the episode's mean vibration
        cost per tick before this one, w_theta s² + w_theta_abs s + w_effort +
        Σ w_vibration ẇ² / (k − 1), s = max(θ_max − θ_t, θ_t − θ_min)."""
        wt, _, wu, wa = self._w
        lo, hi = self._stroke
        span = max(hi - self._target, self._target - lo)
        ticks = self._k - 1
        return wt * span * span + wa * span + wu + (self._vibration_sum / ticks if ticks > 0 else
        0.0)

    def step(self, action: Any):
        self._begin(action)
        stepper = self.plant.stepper
        while True:
            self._begin_tick()
            if self._end(stepper.steps(self._n_steps, stepper.spool)):
                break
        obs, reward, terminated, truncated, info = self._finish()
        return obs.copy(), reward, terminated, truncated, info

    # --- the episode's true state, as a rollout Trajectory -----------------------------------
    def _record(self, k: int, command: float) -> None:
        """Record tick ``k`` (:class:`~mjflex.recorder.Recorder`, the one rollouts use): the
        true state, the ``command`` [m] held over it, what the sensors read."""
        self._recorder.tick(k, self._true, command, self._reading, self._target, self._payload,
                            getattr(self.plant, "hydraulic_state", None))
        self._recorder.frame_of(k, self._true.t, self.plant)

    def trajectory(self, controller: str = "policy") -> Trajectory:
        """The episode so far (the plant's true state at every tick, ``spool`` the valve's
        actual spool; ``spool_cmd`` the command held over each tick, the last one repeated) as
        a :class:`~mjflex.rollout.Trajectory`, for
        :func:`mjflex.metrics.compute_metrics` and :mod:`mjflex.recording`. Needs ``log = True``
        before ``reset``."""
        if not self._logged:
            raise RuntimeError("set env.log = True before reset() to keep the trajectory")
        ep, plant, failure = self._episode, self.plant, self._failure
        k = self._k if failure is None else self._k - 1  # a failed tick has no state
        rec = self._recorder
        if failure is None:  # the last tick, recorded but not held: the last command repeated
            self._record(k, rec.views.read[k - 1, 0] if k else 0.0)
        kind = None if failure is None else (
            "end_stop" if isinstance(failure, StrokeError) else "diverged")
        return rec.trajectory(
            k, theta0=ep.theta0, theta_final=ep.timeline.moves[0].theta, duration=ep.duration,
            plant=plant.name, controller=controller, gains={}, params=self.params.flat(),
            steps=k * self._n_steps, wall_time_s=0.0,
            cavitation_time_s=float(plant.cavitation_time),
            failure=None if failure is None else str(failure), timeline=ep.timeline,
            meta={"compiled": bool(plant.compiled), "batch": 1, "failure_kind": kind,
                  "end_stop_time_s": plant.end_stop_time,
                  "end_stop_energy_j": plant.end_stop_energy,
                  "hydraulic_energy_j": plant.hydraulic_energy,
                  "energy": getattr(plant, "energy", None)})

    # --- pickling: the plant is rebuilt (MjModel/MjData views, compiled addresses) ------------
    def __getstate__(self) -> dict[str, Any]:
        """The env's state for ``pickle`` and ``copy.deepcopy``: its own attributes, and in place
        of the plant (MjModel, MjData and a compiled stepper holding views and addresses into
        them) what rebuilds it: its parameters, its state vector
        (:meth:`~mjflex.plants.mujoco_plant.MujocoPlant.get_state`), MuJoCo's integration state
        (``mj_getState`` of ``mjSTATE_INTEGRATION``: warm start, ctrl, applied forces), the
        payload, the hold spool and the command held. The renderer and the cache of other
        episodes' plants are not kept."""
        state = self.__dict__.copy()
        plant = state.pop("plant")
        for name in ("_plants", "_renderer", "_stop_time"):
            state.pop(name, None)
        if plant is not None:
            import mujoco

            m, d = plant.model, plant.data
            kind = int(mujoco.mjtState.mjSTATE_INTEGRATION)
            physics = np.empty(mujoco.mj_stateSize(m, kind))
            mujoco.mj_getState(m, d, physics, kind)
            state["_plant_state"] = {
                "params": plant.params, "state": plant.get_state(), "physics": physics,
                "payload": float(m.body_mass[plant.payload_body]),
                "spool": plant.stepper.spool.copy()}  # the holding spools: in the plant's state
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore :meth:`__getstate__`'s state: the plant is built anew (``config.compiled``),
        reset to the episode's start, then given the saved state; the env steps on from there
        as the original would (bit for bit, tested)."""
        state = dict(state)
        saved = state.pop("_plant_state", None)
        self.__dict__.update(state)
        self.plant, self._plants, self._renderer = None, {}, None
        if saved is None:
            return
        import mujoco

        plant = self.plant = self._plant_for(saved["params"])
        plant.reset(self._episode.theta0)  # the reset's bookkeeping (moment index, masses)
        plant.set_payload(saved["payload"])
        plant.set_state(saved["state"])
        mujoco.mj_setState(plant.model, plant.data, saved["physics"],
                           int(mujoco.mjtState.mjSTATE_INTEGRATION))
        plant.stepper.spool[:] = saved["spool"]
        self._stop_time = plant.hydraulic_state[:, STOP_TIME]

    # --- rendering ------------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """An (H, W, 3) uint8 frame of the boom (``render_mode="rgb_array"``), else None.

        The GL context is MuJoCo's (``MUJOCO_GL``); on Linux with ``MUJOCO_GL`` unset and no
        display, EGL, else OSMesa, without being asked (:mod:`mjflex.gym._gl`).

        Raises
        ------
        RenderError
            No OpenGL context could be made (the message says what was tried and why each
            failed).
        """
        if self.render_mode is None:
            gymnasium.logger.warn("render() called with render_mode=None: nothing to render")
            return None
        if self.plant is None:
            raise RuntimeError("call reset() before render()")
        import mujoco

        model = self.plant.model
        if self._renderer is None or self._renderer[0] is not model:
            self.close_renderer()
            height, width = self.config.render_size
            renderer = make_renderer(model, height, width)
            camera = mujoco.MjvCamera()
            camera.lookat[:] = (3.5, 0.0, 4.5)
            camera.distance, camera.azimuth, camera.elevation = 18.0, 90.0, -5.0
            self._renderer = (model, renderer, camera)
        _, renderer, camera = self._renderer
        renderer.update_scene(self.plant.data, camera=camera)
        return renderer.render()

    def close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer[1].close()
            self._renderer = None

    def close(self) -> None:
        self.close_renderer()
        super().close()


_ACTION_RULE = ("action must be [u]: an array of shape (1,) holding one finite number u in "
                "[-1, 1] (a finite u outside is clipped to it)")


def _action_value(action: Any) -> float:
    """u of an action ``[u]`` (not yet clipped to [-1, 1]).

    Parameters
    ----------
    action : array_like
        Shape (1,), integer or floating; a finite value.

    Returns
    -------
    float
        u.

    Raises
    ------
    ValueError
        A scalar, another shape, something not a number (a string, a bool, None) or a
        non-finite value, with :data:`_ACTION_RULE` and what was given.
    """
    if isinstance(action, np.ndarray) and action.shape == (1,) and action.dtype.kind == "f":
        u = float(action[0])  # the usual case, fast
    else:
        try:
            arr = None if isinstance(action, (str, bytes)) else np.asarray(action)
        except (TypeError, ValueError):  # ragged nesting and the like
            arr = None
        if arr is None or arr.dtype.kind not in "iuf":
            raise ActionError(f"{_ACTION_RULE}; got {type(action).__name__} "
                             f"{reprlib.repr(action)}")
        if arr.shape != (1,):
            raise ActionError(f"{_ACTION_RULE}; got shape {arr.shape} ({reprlib.repr(action)})")
        u = float(arr[0])
    if not math.isfinite(u):
        raise ActionError(f"{_ACTION_RULE}; got {u}")
    return u


def _ticks_per_step(period: float | None, rate: float, where: str = "config") -> int:
    """The control ticks in one step of ``period`` [s] at ``rate`` [Hz] (None: one);
    ParameterError unless the period is a whole number of ticks (to 1e-9 of a tick)."""
    if period is None:
        return 1
    n = round(period * rate)
    if n < 1 or abs(period * rate - n) > 1.0e-9 * max(n, 1):
        raise ParameterError(
            f"config.control_period must be a whole number of control ticks (1/control_rate = "
            f"{1.0 / rate:g} s from {where}), got {period:g} s")
    return int(n)


def _reading(meas: Observation) -> tuple[float, float, float, float]:
    return (meas.theta, meas.tip_deflection, meas.p1, meas.p2)

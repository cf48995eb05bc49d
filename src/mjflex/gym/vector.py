"""Many cranes stepped in one call: a ``gymnasium.vector.VectorEnv`` on the compiled engine.

``FlexBoomVectorEnv(num_envs, config, **fields).step(actions)`` does what ``num_envs``
:class:`~mjflex.gym.FlexBoomEnv` steps would: each sub-env begins its step (its action held for
its ``control_period``), then the step's ticks run for all of them in compiled calls
(:meth:`mjflex.plants.tick_loop.ObservedBatch.run`: compiled plants, no GIL) that step every
crane's physics and compute its observation, check, time and tick cost; then each sub-env ends
its step (observation, sensors, reward, flags: ``FlexBoomEnv._finish``). Plain ticks (no event,
no move, no end stop, no check that may fail, not the last tick, no log) run back to back in one
call and are booked there on the lane's arrays (the *lane*, :class:`_Lane`), with the sub-env's
arithmetic; any other tick the sub-env books itself (``_begin_tick``/``_end``) from the state the
lane hands back (:meth:`_lane_sync`), one call per tick. Between
steps every sub-env holds its own state. The rows equal those of
``gymnasium.vector.SyncVectorEnv`` over the same :class:`~mjflex.gym.FlexBoomEnv` s with the
same seeds (tested).

Autoreset: ``autoreset_mode`` as gymnasium's vector API defines it, default
``AutoresetMode.NEXT_STEP`` (a sub-env whose episode ended is reset by the next ``step``, which
ignores its action and returns its reset observation with reward 0 and both flags False);
``SAME_STEP`` (reset within the ending step, the last observation and info under
``info["final_obs"]`` / ``info["final_info"]``) and ``DISABLED`` (reset yourself with
``reset(options={"reset_mask": mask})``) work as in ``SyncVectorEnv``. ``reset(seed=s)`` seeds
sub-env i with s + i, and ``options`` go to every sub-env, as ``SyncVectorEnv`` does.

Actions: a (num_envs, 1) array of numbers, row i sub-env i's ``[u]`` (clipped to [-1, 1]). Another
shape or something not numbers raises ``ValueError`` before anything steps; a non-finite row is
refused by its sub-env, after the sub-envs before it have stepped, as ``SyncVectorEnv`` does.
The env pickles and deep-copies (the compiled batch is rebuilt at the next step) and the copy
steps on bit for bit.

Threads: each call runs either numba's parallel region over the cranes or the same loop on the
calling thread, whichever measures faster per tick (:class:`~mjflex.plants.tick_loop.KernelPicker`,
re-timed every 2000 ticks; the rows do not depend on it). Where another process holds a core
(a test run, a second training) the region waits for a descheduled worker: 16 cranes took 7 ms
a tick in it against ~0.9 ms on one thread, on this 2-core VM. ``parallel=False`` always runs
the calling thread's loop. The batch leaves the process's OpenMP thread count as it found it
(numba's pool set it at its first launch, which raised ``torch.get_num_threads()`` from 1 to 2
beside PyTorch: :func:`mjflex._jit.parallel_call`).
"""

from __future__ import annotations

import math
import reprlib
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mjflex.errors import ActionError, ParameterError
from mjflex.gym.config import FlexBoomConfig
from mjflex.gym.env import REWARD_TERMS, FlexBoomEnv
from mjflex.interface import Observation
from mjflex.plants.tick_loop import KernelPicker

__all__ = ["FlexBoomVectorEnv"]


class _Lane:
    """The state of the sub-envs whose plain ticks the vector env books on arrays (``on``):
    tick count ``k`` and the first tick ``until`` the sub-env must book itself, last action
    ``u``, plant time ``t`` [s], the observation's values (θ .. root moment, as in
    :class:`~mjflex.interface.Observation` after t), target [rad], control rate [Hz]; and every
    sub-env's ``spool_max`` [m]."""

    def __init__(self, n: int) -> None:
        self.on = np.zeros(n, dtype=np.bool_)
        self.k = np.zeros(n, dtype=np.int64)
        self.until = np.zeros(n, dtype=np.int64)
        self.u = np.zeros(n)
        self.t = np.zeros(n)
        self.values = np.zeros((n, 11))
        self.target = np.zeros(n)
        self.rate = np.ones(n)
        self.vibration = np.zeros(n)  # Σ w_vibration ẇ² so far (FlexBoomEnv._vibration_sum)
        self.sums = np.zeros((n, 4))  # the step's Σ cost, tracking, vibration, effort
        self.per_step = np.ones(n, dtype=np.int64)  # ticks per step
        self.in_step = np.zeros(n, dtype=np.int64)  # ticks of the step so far
        self.cavitated = np.zeros(n, dtype=np.int64)  # clamped steps of the lane's ticks
        self.spool_max = np.zeros(n)


class FlexBoomVectorEnv(VectorEnv):
    """``num_envs`` cranes (each a :class:`~mjflex.gym.FlexBoomEnv` of ``config`` and
    ``fields``) stepped together; see the module docstring."""

    def __init__(self, num_envs: int, config: FlexBoomConfig | None = None, *,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 parallel: bool = True, render_mode: str | None = None,
                 **fields: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ParameterError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ParameterError(f"autoreset_mode must be one of "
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
        self._batch: Any = None  # the ObservedBatch of the live plants, kept between ticks
        self._lane = _Lane(num_envs)
        self._active = np.zeros(num_envs, dtype=np.bool_)  # the sub-envs ticking (the batch)
        self._picker = KernelPicker(self.parallel and num_envs > 1)
        self._ticks = np.ones(num_envs, dtype=np.int64)  # ticks per plant in one call
        self._weights = np.array(first._w, dtype=float)
        self._tick_weights = np.tile(np.append(self._weights, 0.0), (num_envs, 1))

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        super().reset(seed=seed if isinstance(seed, int) else None)
        n = self.num_envs
        seeds = ([None] * n if seed is None else [seed + i for i in range(n)]
                 if isinstance(seed, int) else list(seed))
        if len(seeds) != n:
            raise ParameterError(f"seed must be an int or a list of num_envs={n} seeds, got "
                             f"{len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                  and mask.shape == (n,) and mask.any()):
            raise ParameterError(f"options['reset_mask'] must be a bool array of shape ({n},) with "
                             f"at least one True, got {mask!r}")
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            self._obs[i], info = self.envs[i].reset(seed=seeds[i], options=options or None)
            infos = self._add_info(infos, info, i)
        self._terminations[mask] = self._truncations[mask] = self._autoreset[mask] = False
        return self._obs.copy(), infos

    def step(self, actions: Any):
        actions = self._actions(actions)
        envs, mode = self.envs, self.autoreset_mode
        infos: dict[str, Any] = {}
        times = np.full(self.num_envs, np.nan)  # info["t"]: each sub-env's plant time [s]
        terms = np.zeros((len(REWARD_TERMS), self.num_envs))  # the reward's terms, info
        has_terms = np.zeros(self.num_envs, dtype=np.bool_)
        live = []
        bad = next((i for i in range(self.num_envs)  # refused by its sub-env, in order, after
                    if not self._autoreset[i] and not math.isfinite(actions[i, 0])), None)
        for i, env in enumerate(envs):  # the sub-envs before it have stepped (SyncVectorEnv)
            if bad is not None and i >= bad:
                break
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
        self._run_ticks(live)
        if bad is not None:
            envs[bad]._begin(actions[bad])  # raises ActionError
        for i in live:
            env = envs[i]
            (self._obs[i], self._rewards[i], self._terminations[i], self._truncations[i],
             info) = env._finish()
            times[i] = info["t"]
            terms[:, i] = [info[name] for name in REWARD_TERMS]
            has_terms[i] = True
            if not (self._terminations[i] or self._truncations[i]):
                continue
            extra = {k: v for k, v in info.items() if k != "t" and k not in REWARD_TERMS}
            if mode is AutoresetMode.SAME_STEP:
                has_terms[i] = False  # the ending step's info is the final info
                infos = self._add_info(infos, {"final_obs": self._obs[i].copy(),
                                               "final_info": dict(info)}, i)
                self._obs[i], reset_info = env.reset()
                infos = self._add_reset_info(infos, reset_info, i, times)
            else:
                infos = self._add_info(infos, extra, i)
        infos["t"], infos["_t"] = times, ~np.isnan(times)
        if has_terms.any():  # as SyncVectorEnv gathers them: 0 where a sub-env has none
            for row, name in enumerate(REWARD_TERMS):
                infos[name] = np.where(has_terms, terms[row], 0.0)
                infos["_" + name] = has_terms.copy()
        done = self._terminations | self._truncations
        self._autoreset = done if mode is not AutoresetMode.SAME_STEP else np.zeros_like(done)
        return (self._obs.copy(), self._rewards.copy(), self._terminations.copy(),
                self._truncations.copy(), infos)

    def _run_ticks(self, live: list[int]) -> None:
        """The ticks of one step of the sub-envs ``live`` (each has begun its step), until each
        has ended its step. In the compiled batch a sub-env's plain ticks run and are booked
        in one call as far as they may (``_lane_enter``: to its step's end or its next event,
        move or last tick), the rest tick by tick, booked by the sub-env itself
        (``_begin_tick``/``_end``); at the end every sub-env holds its own state."""
        envs, lane = self.envs, self._lane
        batched = self._batched()
        for i in live:
            self._lane_enter(i, batched)
        going = list(live)
        while going:
            python = []
            for i in going:
                if lane.on[i] and lane.k[i] >= lane.until[i]:
                    self._lane_sync(i)
                if not lane.on[i]:
                    envs[i]._begin_tick()
                    python.append(i)
            if batched:
                ended = self._batched_ticks(going, python)
            else:
                clamped = self._serial_tick(going)
                ended = [i for i, c in zip(going, clamped, strict=True) if envs[i]._end(c)]
            if ended:
                stop = set(ended)
                going = [i for i in going if i not in stop]
        for i in live:
            self._lane_sync(i)

    def _actions(self, actions: Any) -> np.ndarray:
        """The batch as a float (num_envs, 1) array; ValueError, before anything steps, for
        another shape or something not numbers (a row's non-finite value is refused by its
        sub-env, in index order, as SyncVectorEnv does)."""
        n = self.num_envs
        if (isinstance(actions, np.ndarray) and actions.shape == (n, 1)
                and actions.dtype.kind == "f"):
            return actions.astype(float, copy=False)
        try:
            arr = None if isinstance(actions, (str, bytes)) else np.asarray(actions)
        except (TypeError, ValueError):  # ragged nesting and the like
            arr = None
        rule = (f"actions must be an array of shape ({n}, 1): one [u] per sub-env, u a finite "
                f"number in [-1, 1] (a finite u outside is clipped to it)")
        if arr is None or arr.dtype.kind not in "iuf":
            raise ActionError(f"{rule}; got {type(actions).__name__} {reprlib.repr(actions)}")
        if arr.shape != (n, 1):
            raise ActionError(f"{rule}; got shape {arr.shape} ({reprlib.repr(actions)})")
        return arr.astype(float)

    # --- pickling: the compiled batch is rebuilt at the next step -----------------------------
    def __getstate__(self) -> dict[str, Any]:
        """The state for ``pickle`` and ``copy.deepcopy``: the sub-envs (each pickles as
        :meth:`FlexBoomEnv.__getstate__ <mjflex.gym.FlexBoomEnv.__getstate__>` says), the lane
        and the batch's own arrays; the compiled :class:`~mjflex.plants.tick_loop.ObservedBatch`
        (addresses into the plants) is left out and made again by the next step."""
        state = self.__dict__.copy()
        state["_batch"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore :meth:`__getstate__`'s state (steps on bit for bit, tested)."""
        self.__dict__.update(state)

    # --- the lane: plain ticks booked on arrays ----------------------------------------------
    def _batched(self) -> bool:
        """Whether this step's ticks run in the compiled batch (every plant compiled)."""
        return all(env.plant is not None and env.plant.compiled for env in self.envs)

    def _lane_enter(self, i: int, batched: bool) -> None:
        """At the start of sub-env ``i``'s step: take its state into the lane (``lane.on[i]``)
        when its coming ticks can be booked on arrays: a batched tick, no log (the sensors are
        read at the step's end, by the sub-env);
        ``lane.until[i]`` is the first tick it must book itself (an event's tick, the tick
        before a move, the last tick)."""
        env, lane = self.envs[i], self._lane
        lane.on[i] = False
        lane.spool_max[i] = env._spool_max
        if not batched or env._done or env._logged:
            return
        k, until = env._k, env._n_ticks - 1
        for tick in env._actions:
            if k <= tick < until:
                until = tick
        for tick in env._moves:
            if k <= tick - 1 < until:
                until = tick - 1
        true = env._true
        lane.on[i] = True
        lane.k[i], lane.until[i], lane.u[i] = k, until, env._u
        lane.t[i], lane.target[i], lane.rate[i] = true.t, env._target, env._rate
        lane.vibration[i] = env._vibration_sum
        lane.values[i] = true[1:]
        lane.sums[i] = env._sums
        lane.in_step[i], lane.per_step[i] = env._in_step, env._per_step

    def _lane_sync(self, i: int) -> None:
        """Give sub-env ``i`` back the state the lane kept for it (its tick count, the plant's
        observation, the step's books and its own), and take it out of the lane."""
        lane = self._lane
        if not lane.on[i]:
            return
        env = self.envs[i]
        env._k = int(lane.k[i])
        env._vibration_sum = float(lane.vibration[i])
        env._true = Observation(float(lane.t[i]), *lane.values[i].tolist())
        env._sums = lane.sums[i].tolist()
        env._in_step = int(lane.in_step[i])
        lane.on[i] = False

    def _batched_ticks(self, going: list[int], python: list[int]) -> list[int]:
        """One compiled call over the sub-envs ``going``
        (:meth:`~mjflex.plants.tick_loop.ObservedBatch.run`): one tick of those in ``python``
        (they have begun it and end it themselves, ``FlexBoomEnv._end``), and of each in the
        lane its plain ticks as far as it may, booked in the call on the lane's arrays with
        the sub-env's arithmetic; a lane tick that fails the check or touches a stop ends its
        run and is booked by the sub-env too. Returns the sub-envs whose step ended."""
        from mjflex.plants.tick_loop import ObservedBatch as OB

        envs, lane = self.envs, self._lane
        plants = [env.plant for env in envs]  # every sub-env's, those not going inactive
        batch = self._batch
        if batch is None or not (batch.packs(plants) or batch.repack(plants)):
            batch = self._batch = OB(plants, self._picker)
        active, ticks, weights = self._active, self._ticks, self._tick_weights
        active[:] = False
        active[going] = True
        for i in python:
            lane.u[i] = envs[i]._u
        ticks[:] = 1
        capacity = np.minimum(lane.until - lane.k, lane.per_step - lane.in_step)
        ticks[lane.on] = np.maximum(capacity[lane.on], 1)
        weights[:, 4] = lane.u
        in_lane = lane.on.copy()
        lane.cavitated[:] = 0
        values, clamped = batch.run(active, lane.u * lane.spool_max, lane.target, lane.rate,
                                    weights, in_lane, ticks, lane.t, lane.k, lane.values,
                                    lane.sums, lane.vibration, lane.in_step, lane.cavitated)
        ended = []
        for i in going:
            if lane.cavitated[i]:  # the plant's cavitation count stays current
                envs[i].plant._cav += int(lane.cavitated[i])
            if lane.on[i] and in_lane[i]:  # every tick plain
                if lane.in_step[i] >= lane.per_step[i]:
                    ended.append(i)
                continue
            if lane.on[i]:  # a lane tick that may fail or touched a stop
                self._lane_sync(i)
            if envs[i]._end(int(clamped[i]), values[i, :13]):
                ended.append(i)
        return ended

    def _serial_tick(self, going: list[int]) -> list[int]:
        """The physics of one tick for the sub-envs ``going``, one after another (``parallel``
        off, one crane, or a plant without the compiled engine): their clamped steps."""
        steppers = [self.envs[i].plant.stepper for i in going]
        return [s.steps(self.envs[i]._n_steps, s.spool)
                for i, s in zip(going, steppers, strict=True)]

    def _add_reset_info(self, infos: dict, info: dict, i: int, times: np.ndarray) -> dict:
        times[i] = info["t"]
        return self._add_info(infos, {k: v for k, v in info.items() if k != "t"}, i)

    def render(self) -> tuple[Any, ...]:
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        for env in getattr(self, "envs", ()):  # none when __init__ refused its configuration
            env.close()

"""The compiled closed loop: many control ticks of the MuJoCo plant and a compiled law in one call.

:func:`run_ticks` runs ticks k0 .. k1−1 of a rollout without returning to Python, each tick what
:func:`mjflex.rollout.rollout_many` does in Python::

    observe (observe_chain) -> sensors (read_sensors, noise drawn beforehand) -> law (law_tick)
    -> record the tick -> hold the spool over the tick's physics steps (engine.run_steps)

with the recording (the contract's columns, the law's diagnostics, the boom frames) written
straight into the rollout's arrays, and the plant's divergence and stroke bounds checked after
every tick: at a tick that might fail them the loop returns, and the plant's own check in Python
(``finish_tick``) decides and words the failure. The law's state is the controller's own arrays
(:class:`~mjflex.controllers.base.LawPack`), so a tick decided in Python (a move, an event, the
last tick) and a compiled chunk take turns on one state.

Which ticks Python keeps: a move's tick (the controller redesigns), an event's tick (the plant
changes), the last tick, and every tick when an ``on_tick`` callback watches. A chunk is at most
:data:`CHUNK_TICKS` long, so Ctrl-C is seen within ~0.1 s (60-80 ms a chunk here). Compiled
without the GIL: the rollouts of a sweep run on threads (:func:`mjflex.rollout.rollout_many`).
The Python tick is the reference; both give the same trajectory bit for bit (tested).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from mjflex._jit import CACHE_DIR, HAVE_NUMBA, jit
from mjflex._records import pack
from mjflex.analytic import ARM_DTYPE
from mjflex.controllers.backstepping import HYBRID_DTYPE, hybrid_tick
from mjflex.controllers.base import LAW_CRANE, LAW_HYBRID, LawPack
from mjflex.controllers.crane import CRANE_DTYPE, crane_tick
from mjflex.controllers.open_loop import open_loop_tick
from mjflex.plants.engine import run_steps
from mjflex.hydraulics.stepper import CYLINDER_DTYPE, STOP_TIME
from mjflex.plants.mujoco_plant import observe_chain
from mjflex.plants.sensors import read_sensors

__all__ = ["CHUNK_TICKS", "law_tick", "run_ticks", "law_arguments", "step_observe_batch",
           "ObservedBatch", "within_bounds", "time_after"]

CHUNK_TICKS = 1000  # ticks per compiled call at most: an interrupt check between calls, and a
# thread that waits for the GIL there (5 ms at most) waits once per ~60 ms of compiled ticks


DIAGNOSTICS_WIDTH = 5  # values a law reports per tick at most


@jit
def within_bounds(values, warnings, max_hinge, max_speed, y_lo, y_hi):
    """Whether the plant's own check after a tick (``MujocoPlant._check``:
    :func:`~mjflex.interface.check_run` and the divergence bounds) passes on
    :func:`~mjflex.plants.mujoco_plant.observe_chain`'s ``values``, with ``warnings`` MuJoCo warnings
    counted and the piston allowed in [``y_lo``, ``y_hi``] (the stroke, or its overtravel with
    end stops): the same comparisons, so the compiled loops can tell which ticks need it."""
    total = 0.0
    for j in range(11):
        total += values[j]
    return (values[11] <= max_hinge and values[12] <= max_speed and warnings == 0
            and y_lo <= values[7] <= y_hi and math.isfinite(total))


@jit
def time_after(t, dt, n):
    """The plant time after ``n`` physics steps of ``dt`` from ``t``, added step by step as
    MuJoCo adds them (so it equals ``MjData.time`` bit for bit)."""
    for _ in range(n):
        t += dt
    return t


@jit
def law_tick(kind, arm, design, cyl, built, gain, x, mem, scalars, crane, table, t, theta, tip,
             p1, p2, q1, thd, q1d, diag):
    """The spool of the law ``kind`` (:data:`~mjflex.controllers.base.LAW_HYBRID`,
    :data:`~mjflex.controllers.base.LAW_CRANE`, else the open-loop step) for what the sensors
    read at time ``t``; its diagnostics into ``diag``."""
    if kind == LAW_CRANE:
        return crane_tick(crane, table, scalars, t, theta, tip, p1, p2, diag)
    if kind == LAW_HYBRID:
        spool, t_v, s, z, t_f = hybrid_tick(arm, design, cyl, built, gain, x, mem, scalars,
                                            theta, tip, p1, p2, q1, thd, q1d)
        diag[0], diag[1], diag[2], diag[3] = t_v, s, z, t_f
        return spool
    return open_loop_tick(scalars, theta)


@jit(nogil=True)
def run_ticks(step1, step2, model, data, cyl, state, spool, length, velocity, ctrl, bias,
              sensordata, act, dt, n_steps,
              qpos, qvel, theta_q, theta_v, flex_q, flex_v, seg, proj, w, wd, moment, moment_k,
              root_k, root_c,
              warning, bad, max_hinge, max_speed, y_lo, y_hi,
              xpos, site_xpos, bodies, pin, base,
              kind, arm, design, lcyl, built, gain, x, mem, scalars, crane, table,
              sigma, step, noise,
              rows, read, ys, timed, diag, frame_t, frame_boom, frame_pin, frame_base, every,
              frame, t, target, payload, k0, k1):
    """Ticks ``k0`` .. ``k1`` − 1 (module docstring); the arguments are the plant's
    (:meth:`~mjflex.plants.mujoco_plant.MujocoPlant.loop_views`), the law's (:func:`law_arguments`),
    the sensors' (σ, steps, the chunk's noise block) and the rollout's arrays (``rows``: the
    true state of :data:`~mjflex.rollout.SIGNALS`, ``read``: :data:`~mjflex.rollout.READINGS`,
    the command and what the sensors read), then the frame
    count, the plant time ``t`` [s] at tick k0, the target and payload in force.

    Returns (k, clamped, frame): the tick whose physics ran last (k1 − 1, or the first tick
    after which the plant might have failed), the cavitation-clamped steps of the chunk and the
    frame count."""
    clamped = 0
    a = act[0]
    law = (arm[0], design[0], lcyl[0], built[0], crane[0])  # the packed records, unpacked
    k = k0
    obs = observe_chain(qpos, qvel, theta_q, theta_v, flex_q, flex_v, seg, proj, w, wd,
                        state[0], cyl[0], length, moment, a, moment_k, root_k, root_c)
    while True:
        theta, thd, q1, q1d, tip, p1, p2, y, torque, x_v, root, _, _ = obs
        m_theta, m_tip, m_p1, m_p2 = read_sensors(sigma, step, noise[k - k0], theta, tip, p1,
                                                  p2)
        u = law_tick(kind, law[0], law[1], law[2], law[3], gain, x, mem, scalars, law[4], table,
                     t, m_theta, m_tip, m_p1, m_p2, q1, thd, q1d, diag[k])
        timed[k, 0], timed[k, 1], timed[k, 2] = target, payload, root
        r = rows[k]
        r[0], r[1], r[2], r[3], r[4], r[5] = t, theta, thd, q1, q1d, tip
        r[6], r[7], r[8], r[9] = x_v, torque, p1, p2
        m = read[k]
        m[0], m[1], m[2], m[3], m[4] = u, m_theta, m_tip, m_p1, m_p2
        ys[k] = y
        if every > 0 and k % every == 0:
            frame_t[frame] = t
            for j in range(bodies.size):
                for c in range(3):
                    frame_boom[frame, j, c] = xpos[bodies[j], c]
            for c in range(3):
                frame_pin[frame, c] = site_xpos[pin, c]
                frame_base[c] = site_xpos[base, c]
            frame += 1
        spool[0] = u
        clamped += run_steps(step1, step2, model, data, cyl, state, spool, length, velocity,
                             ctrl, bias, sensordata, act, dt, n_steps)
        t = time_after(t, dt, n_steps)
        if k == k1 - 1:
            return k, clamped, frame
        # the next tick's observation; a tick the plant's check may fail goes back to Python
        obs = observe_chain(qpos, qvel, theta_q, theta_v, flex_q, flex_v, seg, proj, w, wd,
                            state[0], cyl[0], length, moment, a, moment_k, root_k, root_c)
        if not within_bounds(obs, warning[bad], max_hinge, max_speed, y_lo, y_hi):
            return k, clamped, frame
        k += 1


@functools.cache
def _placeholders() -> tuple:
    """Records and arrays of every law-argument type, for the laws that do not use them."""
    records = [pack(dt, {n: 0.0 for n in dt.names})
               for dt in (ARM_DTYPE, HYBRID_DTYPE, CYLINDER_DTYPE, CYLINDER_DTYPE)]
    return (*records, np.zeros((4, 2)), np.zeros(4), np.zeros(2),
            pack(CRANE_DTYPE, {n: 0.0 for n in CRANE_DTYPE.names}), np.zeros((4, 2)))


def law_arguments(law: LawPack) -> tuple:
    """``law``'s part of :func:`run_ticks`' arguments (kind, records, observer arrays,
    scalars), with placeholders of the same types for what the law does not use."""
    fields = (law.arm, law.design, law.cyl, law.built, law.gain, law.x, law.mem, law.crane,
              law.table)
    args = [v if v is not None else p for v, p in zip(fields, _placeholders(), strict=True)]
    return (law.kind, *args[:7], law.scalars, *args[7:])


if HAVE_NUMBA:
    import numba

    @numba.njit(cache=CACHE_DIR is not None, nogil=True, parallel=True, error_model="numpy")
    def step_observe_batch(step1, step2, models, datas, cyls, states, spools, lengths,
                           velocities, ctrls, biases, sensordatas, acts, dt, n_steps, qpos, qvel,
                           theta_q,
                           theta_v, flex_q, flex_v, seg, proj, w, wd, moment, moment_k, root_k,
                           root_c, warnings, bad, max_hinge, max_speed, y_lo, y_hi, commands,
                           t0, target, prev_tip, rate, u, weights, clamped, out):
        """One control tick of many MuJoCo plants in one parallel region (``prange``, no GIL).
        Plant ``b`` holds the spool ``commands[b]`` [m] over ``n_steps[b]`` physics steps
        (:func:`~mjflex.plants.engine.run_steps`; clamped steps into ``clamped[b]``); then ``out[b]``
        gets :func:`~mjflex.plants.mujoco_plant.observe_chain`'s 13 values, and in the columns of
        :class:`ObservedBatch`: ``CHECKED`` 1.0 where the plant's divergence and stroke check
        will pass (else 0.0: the plant's own check decides), ``STOP`` the time its cylinders
        spent on an end stop [s], ``TIME`` the plant time after the tick (``t0[b]`` plus the
        steps, added as MuJoCo adds them) and ``COST`` the env's tick cost for ``target``,
        the previous tip deflection, the control rate, the action ``u`` and the reward
        ``weights`` (the arithmetic of ``FlexBoomEnv._end``, in its order)."""
        wt, wv, wu = weights[0], weights[1], weights[2]
        for i in numba.prange(models.size):
            b = np.int64(i)  # prange counts in uint64
            a = acts[b][0]
            spools[b][0] = commands[b]
            clamped[b] = run_steps(step1, step2, models[b], datas[b], cyls[b], states[b],
                                   spools[b], lengths[b], velocities[b], ctrls[b], biases[b],
                                   sensordatas[b], acts[b], dt[b], n_steps[b])
            values = observe_chain(qpos[b], qvel[b], theta_q[b], theta_v[b], flex_q[b],
                                   flex_v[b], seg[b], proj[b], w[b], wd[b], states[b][0],
                                   cyls[b][0], lengths[b], moment[b], a, moment_k[b],
                                   root_k[b], root_c[b])
            for j in range(13):
                out[b, j] = values[j]
            out[b, 13] = 1.0 if within_bounds(values, warnings[b][bad[b]], max_hinge[b],
                                              max_speed[b], y_lo[b], y_hi[b]) else 0.0
            stop = 0.0
            for c in range(states[b].shape[0]):
                stop += states[b][c, STOP_TIME]
            out[b, 14] = stop
            out[b, 15] = time_after(t0[b], dt[b], n_steps[b])
            e = values[0] - target[b]
            r = (values[4] - prev_tip[b]) * rate[b]
            out[b, 16] = wt * e * e + wv * r * r + wu * u[b] * u[b]
else:  # pragma: no cover
    step_observe_batch = None


class ObservedBatch:
    """Compiled MuJoCo plants (each after its reset) packed once for
    :func:`step_observe_batch`: ``tick(...)`` steps them all one control tick and returns the
    (B, 17) values and the clamped steps. Rebuild it when a plant changes or is
    reset (its moment index moves): :meth:`packs` says whether it packs these plants in this
    state (it holds them, so their identity is never reused while it lives)."""

    # loop_views' positions of what the batch reads per plant
    _LISTS = {"cyls": 4, "states": 5, "spools": 6, "lengths": 7, "velocities": 8, "ctrls": 9,
              "biases": 10, "sensordatas": 11, "acts": 12, "qpos": 15, "qvel": 16, "flex_q": 19,
              "flex_v": 20, "seg": 21, "proj": 22, "w": 23, "wd": 24, "moment": 25,
              "warnings": 29}
    CHECKED, STOP, TIME, COST = 13, 14, 15, 16  # columns of the values after observe_chain's

    def __init__(self, plants: list) -> None:
        from numba import typed

        views = [p.loop_views() for p in plants]
        self.plants = list(plants)
        self._moments = [p._moment_k for p in plants]
        first = views[0]
        self._fns = (first[0], first[1])
        col = lambda j, dtype: np.array([v[j] for v in views], dtype=dtype)  # noqa: E731
        self._models, self._datas = col(2, np.intp), col(3, np.intp)
        lists = {name: typed.List([v[j] for v in views]) for name, j in self._LISTS.items()}
        self._args = (
            self._fns[0], self._fns[1], self._models, self._datas, lists["cyls"],
            lists["states"], lists["spools"], lists["lengths"], lists["velocities"],
            lists["ctrls"], lists["biases"], lists["sensordatas"], lists["acts"], col(13, float),
            col(14, np.int64), lists["qpos"], lists["qvel"], col(17, np.int64),
            col(18, np.int64), lists["flex_q"], lists["flex_v"], lists["seg"], lists["proj"],
            lists["w"], lists["wd"], lists["moment"], col(26, np.int64), col(27, float),
            col(28, float), lists["warnings"], col(30, np.int64), col(31, float),
            col(32, float), col(33, float), col(34, float))
        self.clamped = np.zeros(len(plants), dtype=np.int64)
        self.values = np.zeros((len(plants), 17))

    def packs(self, plants: list) -> bool:
        """Whether this batch steps exactly ``plants``, in this order and reset state."""
        return (len(plants) == len(self.plants)
                and all(a is b for a, b in zip(plants, self.plants, strict=True))
                and [p._moment_k for p in plants] == self._moments)

    def tick(self, commands: np.ndarray, t0: np.ndarray, target: np.ndarray,
             prev_tip: np.ndarray, rate: np.ndarray, u: np.ndarray,
             weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One control tick of every plant with spool ``commands[b]`` [m]; returns the
        (B, 17) values of :func:`step_observe_batch` (its other arguments) and the clamped
        steps."""
        step_observe_batch(*self._args, commands, t0, target, prev_tip, rate, u, weights,
                           self.clamped, self.values)
        return self.values, self.clamped

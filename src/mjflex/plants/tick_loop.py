"""The compiled closed loop: many control ticks of a MuJoCo plant and a compiled law in one call.

:func:`run_ticks` runs ticks k0 .. k1−1 of a rollout without returning to Python, each tick what
:func:`mjflex.rollout.rollout_many` does in Python::

    observe (plants.observe) -> sensors (read_sensors, noise drawn beforehand) -> law (law_tick)
    -> record the tick (record_tick) -> hold the spools over the tick's physics steps
    (plants.engine.run_steps)

The recording (the contract's columns, what the controller read and asked, the law's
diagnostics, the boom frames) goes straight into the rollout's arrays through
:func:`record_tick` and :func:`record_frame`, the functions the Python tick calls too: one
recorder whichever code ran the tick. The plant's divergence and stroke bounds are checked
after every tick: at a tick that might fail them the loop returns, and the plant's own check in
Python (``finish_tick``) decides and words the failure. The law's state is the controller's
own arrays (:class:`~mjflex.controllers.base.LawPack`), so a tick decided in Python (a move, an
event, the last tick) and a compiled chunk take turns on one state. Any MuJoCo plant runs here,
the single boom and any declared model (the first cylinder driven by the law, the others held
at their holding spools).

Every argument is a named record: the plant's (:class:`~mjflex.plants.engine.MjViews`,
:class:`~mjflex.plants.engine.CylinderViews`, :class:`~mjflex.plants.observe.ObserveViews`,
:class:`~mjflex.plants.mujoco_plant.BoundViews`,
:class:`~mjflex.plants.observe.FrameViews`), the law's
(:class:`LawViews`), the sensors' (:class:`SensorViews`) and the recorder's
(:class:`RecorderViews`), then the tick's time, target and payload.

Which ticks Python keeps: a move's tick (the controller redesigns), an event's tick (the plant
changes), the last tick, and every tick when an ``on_tick`` callback watches. A chunk is at most
:data:`CHUNK_TICKS` long, so Ctrl-C is seen within ~0.1 s. Compiled without the GIL: the
rollouts of a sweep run on threads. The Python tick is the reference; both give the same
trajectory bit for bit (tested).
"""

from __future__ import annotations

import functools
import time
from typing import NamedTuple

import numpy as np

from mjflex._jit import CACHE_DIR, HAVE_NUMBA, jit, parallel_call
from mjflex._records import pack
from mjflex.analytic import ARM_DTYPE
from mjflex.controllers.backstepping import HYBRID_DTYPE, hybrid_tick
from mjflex.controllers.base import LAW_CRANE, LAW_HYBRID, LawPack
from mjflex.controllers.crane import CRANE_DTYPE, crane_tick
from mjflex.controllers.open_loop import open_loop_tick
from mjflex.hydraulics.stepper import CBV, CYLINDER_DTYPE, STOP_TIME, SUPPLY
from mjflex.plants.engine import run_steps
from mjflex.plants.observe import draw_frame, observe, within_bounds
from mjflex.plants.sensors import read_sensors

__all__ = ["CHUNK_TICKS", "LawViews", "SensorViews", "RecorderViews",
           "law_tick", "run_ticks", "law_views", "record_tick", "record_frame", "time_after",
           "step_observe_batch", "step_observe_serial", "KernelPicker", "ObservedBatch"]

CHUNK_TICKS = 1000  # ticks per compiled call at most: an interrupt check between calls, and a
# thread that waits for the GIL there (5 ms at most) waits once per ~60 ms of compiled ticks


class LawViews(NamedTuple):
    """A compiled law's part of the loop (:class:`~mjflex.controllers.base.LawPack`), with
    placeholders of the same types where the law has no such record (every law shares one
    compiled signature)."""

    kind: int
    arm: np.ndarray
    design: np.ndarray
    cyl: np.ndarray
    built: np.ndarray
    gain: np.ndarray
    x: np.ndarray
    mem: np.ndarray
    scalars: np.ndarray
    crane: np.ndarray
    table: np.ndarray


class SensorViews(NamedTuple):
    """The sensors' σ of (θ, w, P) [rad, m, Pa], their quantisation steps, and the chunk's
    standard normal draws (ticks, 4) (:class:`~mjflex.plants.sensors.SensorModel`)."""

    sigma: np.ndarray
    step: np.ndarray
    noise: np.ndarray


class RecorderViews(NamedTuple):
    """The rollout's arrays, one row per tick: ``rows`` the true state
    (:data:`~mjflex.rollout.SIGNALS`), ``read`` the command and what the sensors read
    (:data:`~mjflex.rollout.READINGS`), ``ys`` the first cylinder's length, ``timed`` the target,
    payload and root moment in force, ``diag`` the law's diagnostics; the frames (every
    ``every``-th tick, 0: none) of the boom, the pin and the base."""

    rows: np.ndarray
    read: np.ndarray
    ys: np.ndarray
    timed: np.ndarray
    hydraulics: np.ndarray
    diag: np.ndarray
    frame_t: np.ndarray
    frame_boom: np.ndarray
    frame_pin: np.ndarray
    frame_base: np.ndarray
    every: int


@jit
def record_tick(rec, k, t, values, command, theta_meas, tip_meas, p1_meas, p2_meas, target,
                payload, hydraulic):
    """Record tick ``k``: the true state ``values`` (:class:`~mjflex.plants.observe.TickValues`)
    at time ``t``, the ``command`` held over the tick and what the sensors read, the target and
    the payload in force, and the first cylinder's ``hydraulic`` state row
    (:data:`~mjflex.hydraulics.stepper.STATE_FIELDS`: its supply pressure and counterbalance
    opening)."""
    r = rec.rows[k]
    r[0], r[1], r[2], r[3], r[4] = t, values.theta, values.theta_dot, values.q1, values.q1_dot
    r[5], r[6], r[7] = values.tip_deflection, values.spool, values.torque
    r[8], r[9] = values.p1, values.p2
    m = rec.read[k]
    m[0], m[1], m[2], m[3], m[4] = command, theta_meas, tip_meas, p1_meas, p2_meas
    rec.ys[k] = values.y
    rec.timed[k, 0], rec.timed[k, 1], rec.timed[k, 2] = target, payload, values.root_moment
    rec.hydraulics[k, 0], rec.hydraulics[k, 1] = hydraulic[SUPPLY], hydraulic[CBV]


@jit
def record_frame(rec, frames, k, t, frame):
    """Record the boom's frame at tick ``k`` when it is due (every ``rec.every`` ticks);
    returns the frame count."""
    if rec.every > 0 and k % rec.every == 0:
        rec.frame_t[frame] = t
        draw_frame(frames, rec.frame_boom[frame], rec.frame_pin[frame], rec.frame_base)
        return frame + 1
    return frame


@jit
def time_after(t, dt, n):
    """The plant time after ``n`` physics steps of ``dt`` from ``t``, added step by step as
    MuJoCo adds them (so it equals ``MjData.time`` bit for bit)."""
    for _ in range(n):
        t += dt
    return t


@jit
def law_tick(law, t, theta, tip, p1, p2, q1, thd, q1d, diag):
    """The spool of ``law`` (:class:`LawViews`; :data:`~mjflex.controllers.base.LAW_HYBRID`,
    :data:`~mjflex.controllers.base.LAW_CRANE`, else the open-loop step) for what the sensors
    read at time ``t``; its diagnostics into ``diag``."""
    if law.kind == LAW_CRANE:
        return crane_tick(law.crane[0], law.table, law.scalars, t, theta, tip, p1, p2, diag)
    if law.kind == LAW_HYBRID:
        spool, t_v, s, z, t_f = hybrid_tick(law.arm[0], law.design[0], law.cyl[0],
                                            law.built[0], law.gain, law.x, law.mem,
                                            law.scalars, theta, tip, p1, p2, q1, thd, q1d)
        diag[0], diag[1], diag[2], diag[3] = t_v, s, z, t_f
        return spool
    return open_loop_tick(law.scalars, theta)


@jit(nogil=True)
def run_ticks(mj, cylinders, views, bounds, frames, law, sensors, rec, n_steps, frame, t,
              target, payload, k0, k1):
    """Ticks ``k0`` .. ``k1`` − 1 (module docstring), ``n_steps`` physics steps each, from the
    frame count ``frame``, the plant time ``t`` [s] at tick k0, the target [rad] and payload
    [kg] in force.

    Returns (k, clamped, frame): the tick whose physics ran last (k1 − 1, or the first tick
    after which the plant might have failed), the cavitation-clamped steps of the chunk and the
    frame count."""
    clamped = 0
    k = k0
    values = observe(views, cylinders.state[0], cylinders.cyl[0])
    while True:
        m_theta, m_tip, m_p1, m_p2 = read_sensors(sensors.sigma, sensors.step,
                                                  sensors.noise[k - k0], values.theta,
                                                  values.tip_deflection, values.p1, values.p2)
        u = law_tick(law, t, m_theta, m_tip, m_p1, m_p2, values.q1, values.theta_dot,
                     values.q1_dot, rec.diag[k])
        record_tick(rec, k, t, values, u, m_theta, m_tip, m_p1, m_p2, target, payload,
                    cylinders.state[0])
        frame = record_frame(rec, frames, k, t, frame)
        cylinders.spool[0] = u
        clamped += run_steps(mj, cylinders, n_steps)
        t = time_after(t, mj.dt, n_steps)
        if k == k1 - 1:
            return k, clamped, frame
        # the next tick's observation; a tick the plant's check may fail goes back to Python
        values = observe(views, cylinders.state[0], cylinders.cyl[0])
        if not within_bounds(values, bounds.warnings[bounds.bad], bounds.max_elastic,
                             bounds.max_speed, mj.length, mj.act, bounds.y_lo, bounds.y_hi):
            return k, clamped, frame
        k += 1


@functools.cache
def _placeholders() -> tuple:
    """Records and arrays of every law-argument type, for the laws that do not use them."""
    records = [pack(dt, {n: 0.0 for n in dt.names})
               for dt in (ARM_DTYPE, HYBRID_DTYPE, CYLINDER_DTYPE, CYLINDER_DTYPE)]
    return (*records, np.zeros((4, 2)), np.zeros(4), np.zeros(2),
            pack(CRANE_DTYPE, {n: 0.0 for n in CRANE_DTYPE.names}), np.zeros((4, 2)))


def law_views(law: LawPack) -> LawViews:
    """``law``'s :class:`LawViews`, with placeholders of the same types for what it does not
    use."""
    fields = (law.arm, law.design, law.cyl, law.built, law.gain, law.x, law.mem, law.crane,
              law.table)
    v = [x if x is not None else p for x, p in zip(fields, _placeholders(), strict=True)]
    return LawViews(law.kind, *v[:7], law.scalars, *v[7:])


if HAVE_NUMBA:
    import numba

    def _step_observe_batch(mjs, cylinders, views, bounds, n_steps, active, commands, target,
                            rate, weights, lane, ticks, t, k, values, sums, vibration, in_step,
                            cavitated, clamped, out):
        """Up to ``ticks[b]`` control ticks of each MuJoCo plant ``b`` where ``active[b]``
        (the others are left as they are), compiled twice: in one parallel region over the
        plants (:func:`step_observe_batch`, ``prange``) and on the calling thread
        (:func:`step_observe_serial`), both without the GIL; ``mjs``, ``cylinders``, ``views``,
        ``bounds`` typed lists of their records. Each tick holds the spool ``commands[b]`` [m]
        over ``n_steps[b]`` physics steps, then ``out[b]`` gets
        :func:`~mjflex.plants.observe.observe`'s 13 values, and in the columns of
        :class:`ObservedBatch`: ``CHECKED`` 1.0 where the plant's divergence and stroke check
        will pass (else 0.0: the plant's own check decides), ``STOP`` the time its cylinders
        spent on an end stop [s], ``TIME`` the plant time after the tick (``t[b]`` plus the
        steps, added as MuJoCo adds them) and ``COST`` the env's tick cost for ``target``, the
        previous tip deflection ``values[b, 4]``, the control rate and ``weights[b]`` (w_theta,
        w_vibration, w_effort, w_theta_abs and the action u held: the arithmetic of
        ``FlexBoomEnv._end``, in its order).

        A tick of a plant in the env's lane (``lane[b]``) that passes the check and touched no
        stop is booked here, as the lane would book it on arrays: ``k``, ``t``, ``values``
        (the 11 observation values after t), ``sums`` (the step's Σ cost, tracking, vibration,
        effort), ``vibration`` (the episode's Σ), ``in_step``, and its clamped steps into
        ``cavitated``; the plant goes on to its next tick. Any other tick ends the plant's
        run: its row stays in ``out`` and its clamped steps in ``clamped``, for the env to
        book (``FlexBoomEnv._end``); ``out[b, 13]`` is then the check and ``lane[b]`` is
        cleared to say so."""
        for i in numba.prange(len(mjs)):
            b = np.int64(i)  # prange counts in uint64
            if not active[b]:
                continue
            mj, cyl, v, bd = mjs[b], cylinders[b], views[b], bounds[b]
            wt, wv, wu, wa, u = (weights[b, 0], weights[b, 1], weights[b, 2], weights[b, 3],
                                 weights[b, 4])
            for _ in range(ticks[b]):
                cyl.spool[0] = commands[b]
                c = run_steps(mj, cyl, n_steps[b])
                tick_values = observe(v, cyl.state[0], cyl.cyl[0])
                for j in range(13):
                    out[b, j] = tick_values[j]
                checked = within_bounds(tick_values, bd.warnings[bd.bad], bd.max_elastic,
                                        bd.max_speed, mj.length, mj.act, bd.y_lo, bd.y_hi)
                out[b, 13] = 1.0 if checked else 0.0
                stop = 0.0
                for cc in range(cyl.state.shape[0]):
                    stop += cyl.state[cc, STOP_TIME]
                out[b, 14] = stop
                t_after = time_after(t[b], mj.dt, n_steps[b])
                out[b, 15] = t_after
                e = tick_values.theta - target[b]
                r = (tick_values.tip_deflection - values[b, 4]) * rate[b]
                cost = wt * e * e + wa * abs(e) + wv * r * r + wu * u * u
                out[b, 16] = cost
                if not (lane[b] and checked and stop == 0.0):
                    clamped[b] = c
                    lane[b] = False
                    break
                vib = wv * r * r
                vibration[b] += vib
                sums[b, 1] += wt * e * e + wa * abs(e)
                sums[b, 2] += vib
                sums[b, 3] += wu * u * u
                sums[b, 0] += cost
                in_step[b] += 1
                k[b] += 1
                t[b] = t_after
                for j in range(11):
                    values[b, j] = tick_values[j]
                cavitated[b] += c

    _compile = functools.partial(numba.njit, cache=CACHE_DIR is not None, nogil=True,
                                 error_model="numpy")
    step_observe_batch = _compile(parallel=True)(_step_observe_batch)

    def _serial_copy(fn):
        """``fn`` under its own name: numba's on-disk cache is keyed by the function's name,
        not its compile options, so the serial build must not share the parallel one's."""
        import types

        copy = types.FunctionType(fn.__code__, fn.__globals__, "_step_observe_serial",
                                  fn.__defaults__, fn.__closure__)
        copy.__qualname__ = "_step_observe_serial"
        return copy

    # the same loop on the calling thread (prange is range): the same rows, no parallel region
    step_observe_serial = _compile(parallel=False)(_serial_copy(_step_observe_batch))
else:  # pragma: no cover
    step_observe_batch = step_observe_serial = None


class KernelPicker:
    """Which of :func:`step_observe_batch` (one parallel region a tick) and
    :func:`step_observe_serial` (the calling thread) steps a batch: the one whose ticks
    measure faster. Where another process holds a core, a region waits for its descheduled
    worker and a tick took 7 ms instead of 1 ms (16 cranes, measured on this 2-core VM with a
    test run beside it), slower than one thread doing all the work. Each kernel is timed over
    :attr:`PROBE` ticks in turn (the first of them, a compile or a pool start, not counted);
    the faster one then runs for :attr:`HOLD` ticks before both are timed again. The rows do
    not depend on the choice (the same arithmetic per plant; tested)."""

    PROBE = 20
    HOLD = 2000

    def __init__(self, parallel: bool = True) -> None:
        self.allowed = parallel
        self.parallel = parallel  # the kernel of the next tick
        self.medians: dict[bool, float] = {}  # s per tick of each kernel, last timed
        self._phase, self._left, self._times = "probe", self.PROBE + 1, []

    def record(self, seconds: float) -> None:
        """The wall time [s] of the tick just run with :attr:`parallel`'s kernel."""
        if not self.allowed:
            return
        self._left -= 1
        if self._phase == "hold":
            if self._left <= 0:  # time both again, the parallel one first
                self.parallel, self._phase, self._left = True, "probe", self.PROBE + 1
            return
        self._times.append(seconds)
        if self._left > 0:
            return
        times = sorted(self._times[1:])
        self.medians[self.parallel] = times[len(times) // 2]
        self._times, self._left = [], self.PROBE + 1
        if self.parallel:  # the parallel kernel timed: now the serial one
            self.parallel = False
            return
        self.parallel = self.medians[True] < self.medians[False]
        self._phase, self._left = "hold", self.HOLD


class ObservedBatch:
    """Compiled MuJoCo plants (each after its reset) packed once for
    :func:`step_observe_batch`: ``run(...)`` steps them all, each as many plain ticks as it
    may, and returns the (B, 17) rows of the ticks left to the env and their clamped steps. Rebuild
    it when a plant changes or is reset (its moment index moves): :meth:`packs` says whether it
    packs these plants in this state (it holds them, so their identity is never reused while it
    lives)."""

    CHECKED, STOP, TIME, COST = 13, 14, 15, 16  # columns of the values after observe's

    def __init__(self, plants: list, picker: KernelPicker | None = None) -> None:
        from numba import typed

        self.picker = picker if picker is not None else KernelPicker()
        self.plants = list(plants)
        self._views = [p.views for p in plants]
        self._mjs = typed.List([p.stepper.views for p in plants])
        self._cylinders = typed.List([p.stepper.cylinders for p in plants])
        self._observe = typed.List(self._views)
        self._bounds = typed.List([p.bound_views() for p in plants])
        self._n_steps = np.array([p.steps_per_tick for p in plants], dtype=np.int64)
        self.clamped = np.zeros(len(plants), dtype=np.int64)
        self.values = np.zeros((len(plants), 17))

    def packs(self, plants: list) -> bool:
        """Whether this batch steps exactly ``plants``, in this order and reset state."""
        return (len(plants) == len(self.plants)
                and all(a is b for a, b in zip(plants, self.plants, strict=True))
                and all(p.views is v for p, v in zip(plants, self._views, strict=True)))

    def repack(self, plants: list) -> bool:
        """Pack ``plants`` (as many as this batch holds) in place of the ones it holds, slot by
        slot where a plant or its reset state changed (a rebuild of the typed lists costs ~0.4
        ms a plant: an env's reset then cost more than its episode's ticks); False, changing
        nothing, when their number differs."""
        if len(plants) != len(self.plants):
            return False
        for j, p in enumerate(plants):
            if p is self.plants[j] and p.views is self._views[j]:
                continue
            self.plants[j], self._views[j] = p, p.views
            self._mjs[j], self._cylinders[j] = p.stepper.views, p.stepper.cylinders
            self._observe[j], self._bounds[j] = p.views, p.bound_views()
            self._n_steps[j] = p.steps_per_tick
        return True

    def run(self, active: np.ndarray, commands: np.ndarray, target: np.ndarray,
            rate: np.ndarray, weights: np.ndarray, lane: np.ndarray, ticks: np.ndarray,
            t: np.ndarray, k: np.ndarray, values: np.ndarray, sums: np.ndarray,
            vibration: np.ndarray, in_step: np.ndarray, cavitated: np.ndarray,
            ) -> tuple[np.ndarray, np.ndarray]:
        """Run :func:`step_observe_batch` (or its serial twin, :class:`KernelPicker`) over the
        plants (its arguments, updated in place); returns the (B, 17) rows of the ticks left
        to the env and their clamped steps."""
        picker = self.picker
        start = time.perf_counter()
        args = (self._mjs, self._cylinders, self._observe, self._bounds, self._n_steps, active,
                commands, target, rate, weights, lane, ticks, t, k, values, sums, vibration,
                in_step, cavitated, self.clamped, self.values)
        if picker.parallel:
            parallel_call(step_observe_batch, *args)
        else:
            step_observe_serial(*args)
        picker.record((time.perf_counter() - start) / max(int(ticks[active].max(initial=1)), 1))
        return self.values, self.clamped

"""The closed loop: plant + controller at the control rate -> :class:`Trajectory`.

:func:`rollout` runs one closed loop; :func:`rollout_many` runs several. A run on a compiled
MuJoCo plant whose controller has a compiled law runs the ticks between moves and events in the
compiled tick loop (:mod:`mjflex.plants.tick_loop`, no GIL), and several such runs go on threads,
one per numba thread (:func:`run_on_threads`). Other runs go in lockstep, one control tick at a
time: each controller decides in turn (Python), then every plant's physics steps of the tick run
at once on all cores (:func:`mjflex.plants.engine.step_batch`). The Python tick
(:meth:`_Run.decide`, the plant's steps, :meth:`_Run.finish`) is the reference every path equals
bit for bit (tests/test_tick_loop.py). A run is three things: its :class:`Schedule` (moves,
events and the ticks Python must decide), its :class:`~mjflex.recorder.Recorder` (the arrays,
then the :class:`~mjflex.recorder.Trajectory`) and the loop here.
"""

from __future__ import annotations

import bisect
import math
import os
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

from mjflex._interrupt import check as check_interrupt
from mjflex.controllers.base import Controller, Setup
from mjflex.interface import Observation, Plant, SimulationError, StrokeError
from mjflex.params import Params
from mjflex.plants.sensors import SensorModel
from mjflex.recorder import READINGS, SIGNALS, Recorder, Trajectory
from mjflex.timeline import PayloadChange, Timeline, TipForce, single_move

__all__ = ["Trajectory", "RolloutTask", "Schedule", "rollout", "rollout_many", "SIGNALS",
           "READINGS", "RunCancelled", "run_on_threads"]


class RunCancelled(BaseException):
    """A run abandoned because its ``stop`` event was set (its batch stopped on an interrupt or
    on another run's error): raised in the run's thread at its next chunk or tick."""


@dataclass
class RolloutTask:
    """One closed loop to run: ``controller`` on ``plant`` from rest at ``theta0`` [rad] for
    ``duration`` [s], toward ``theta_final`` [rad] or through ``timeline``'s moves (the
    controller is told each move at its tick) and events (the controller is not told).

    ``belief`` is what the controller designs from (:mod:`mjflex.belief`; a
    :class:`~mjflex.simulate.RunSpec` passes its preset's): the controller gets it and its
    sensors' readings, never the plant. None tells it the plant's own parameters, an oracle
    for studies of a law itself (every CLI run passes a belief)."""

    plant: Plant
    controller: Controller
    theta0: float
    theta_final: float
    duration: float
    timeline: Timeline | None = None
    belief: Params | None = None

    def __post_init__(self) -> None:
        if self.timeline is None:
            self.timeline = single_move(self.theta_final)
        elif self.timeline.moves[0].theta != self.theta_final:
            raise ValueError("theta_final must be the timeline's first target")


@dataclass(frozen=True)
class Schedule:
    """A run's timeline by control tick: ``moves`` {tick: target [rad]} (after the first),
    ``actions`` {tick: [("payload", kg) | ("force", (fx, fz))]} (the force the sum of every tip
    force active from that tick on), and ``n_ticks``."""

    moves: dict[int, float]
    actions: dict[int, list]
    n_ticks: int

    @classmethod
    def of(cls, timeline: Timeline, rate: float, n_ticks: int) -> Schedule:
        """The schedule of ``timeline`` at the control ``rate`` [Hz]."""
        moves = {round(m.at * rate): m.theta for m in timeline.moves[1:]}
        actions: dict[int, list] = {}
        forces: list[TipForce] = [e for e in timeline.events if isinstance(e, TipForce)]
        for e in timeline.events:
            if isinstance(e, PayloadChange):
                actions.setdefault(round(e.at * rate), []).append(("payload", e.payload))
        edges = sorted({round(f.at * rate) for f in forces}
                       | {round(f.end * rate) for f in forces if math.isfinite(f.end)})
        for tick in edges:
            on = [f for f in forces if round(f.at * rate) <= tick < (
                round(f.end * rate) if math.isfinite(f.end) else math.inf)]
            actions.setdefault(tick, []).append(
                ("force", (sum(f.fx for f in on), sum(f.fz for f in on))))
        return cls(moves, actions, n_ticks)

    def python_ticks(self) -> list[int]:
        """The ticks Python decides when the others run compiled: a move's, an event's (the
        plant changes), the last."""
        return sorted({*self.moves, *(k for k in self.actions if k < self.n_ticks),
                       self.n_ticks})


class _Run:
    """One closed loop: its sensors, its :class:`Schedule`, its
    :class:`~mjflex.recorder.Recorder`, and the tick (:meth:`decide`, the plant's steps,
    :meth:`finish`) or the compiled chunk (:meth:`advance`) that moves it on."""

    def __init__(self, task: RolloutTask, frame_rate: float,
                 on_tick: Callable[[Observation, float, dict[str, float]], None] | None) -> None:
        duration = task.duration
        if not (duration > 0.0 and math.isfinite(duration)):
            raise ValueError(f"duration must be > 0 s, got {duration}")
        self.task = task
        plant, controller = task.plant, task.controller
        params = plant.params
        rate = params.sim.control_rate
        n_ticks = int(round(duration * rate))
        if n_ticks < 1:
            raise ValueError(f"duration must span at least one control tick (1/{rate:g} s), "
                             f"got {duration}")
        self.sensors = SensorModel(params)
        self.obs = plant.reset(task.theta0)
        # The plant is in equilibrium at rest, so reading the sensors n times now is what
        # holding still for the identification window before t = 0 would read.
        n_rest = int(round(params.sim.identify_window * rate)) if self.sensors.active else 1
        at_rest = tuple(self.sensors(self.obs) for _ in range(max(n_rest, 1)))
        belief = task.belief if task.belief is not None else params
        controller.reset(Setup(params=belief, theta0=task.theta0, theta_final=task.theta_final,
                               initial=self.sensors(self.obs), plant=plant.name,
                               at_rest=at_rest))
        task.timeline.check(duration, rate)
        self.schedule = Schedule.of(task.timeline, rate, n_ticks)
        self.n_ticks = n_ticks
        self.target = task.theta_final
        self.payload = params.boom.payload
        every = max(1, int(round(rate / frame_rate))) if frame_rate > 0 else 0
        points, _, _ = plant.boom_geometry()
        self.recorder = Recorder(n_ticks, every, points.shape[0])
        self.on_tick = on_tick
        # the compiled tick loop where it can run: between the ticks Python must decide
        self.compiled = _compilable(task, on_tick)
        if self.compiled:
            self.law = controller.compiled_law
            self.python_ticks = self.schedule.python_ticks()
        self.failure: str | None = None
        self.failure_kind: str | None = None
        self.k = 0
        self.done = False

    def decide(self) -> float | None:
        """Record tick ``k`` and return the spool to hold over it, or ``None`` at the end."""
        k, obs, ctrl, plant = self.k, self.obs, self.task.controller, self.task.plant
        if k in self.schedule.moves:  # the controller is told each move, and plans it
            self.target = self.schedule.moves[k]
            ctrl.set_target(self.target)
        reading = self.sensors(obs)
        spool = float(ctrl(reading))
        if k < self.n_ticks:  # events act over [t_k, t_k+1); the controller is not told
            for kind, value in self.schedule.actions.get(k, ()):
                if kind == "payload":
                    self.payload = value
                    plant.set_payload(value)
                else:
                    plant.set_tip_force(*value)
        self.recorder.tick(k, obs, spool, reading, self.target, self.payload,
                           getattr(plant, "hydraulic_state", None))
        self.recorder.diagnostics(k, ctrl.diagnostics)
        if self.on_tick is not None:
            self.on_tick(obs, spool, ctrl.diagnostics)
        self.recorder.frame_of(k, obs.t, plant)
        if k == self.n_ticks:
            self.done = True
            return None
        return spool

    def advance(self, raise_on_failure: bool) -> None:
        """One Python tick (:meth:`decide`, the plant's steps, :meth:`finish`), or a chunk of
        ticks in the compiled loop (:func:`mjflex.plants.tick_loop.run_ticks`) up to the next
        tick Python must decide."""
        k, plant = self.k, self.task.plant
        end = (self.python_ticks[bisect.bisect_left(self.python_ticks, k)] if self.compiled
               else k)
        if end == k:
            spool = self.decide()
            if spool is not None:
                plant.command(spool)
                stepper = plant.stepper
                self.finish(stepper.steps(plant.params.sim.steps_per_tick, stepper.spool),
                            raise_on_failure)
            return
        from mjflex.plants.tick_loop import CHUNK_TICKS, SensorViews, law_views, run_ticks

        end = min(end, k + CHUNK_TICKS)
        law, sensors, rec = self.law(), self.sensors, self.recorder
        noise = sensors.noise_block(end - k)
        last, clamped, rec.frame = run_ticks(
            plant.stepper.views, plant.stepper.cylinders, plant.views, plant.bound_views(),
            plant.frame_views(), law_views(law),
            SensorViews(sensors.sigma, sensors.resolution, noise), rec.views,
            plant.steps_per_tick, rec.frame, float(plant.data.time), float(self.target),
            float(self.payload), k, end)
        if last < end - 1:  # stopped at a tick the plant may fail: the unread draws go back
            sensors.give_back(noise[last + 1 - k:])
        self.task.controller.diagnostics = rec.law_diagnostics(law.diagnostics, k, last)
        self.k = last
        self.finish(clamped, raise_on_failure)

    def finish(self, clamped: int, raise_on_failure: bool) -> None:
        """Book the tick the plant has stepped; a failed plant ends the run."""
        try:
            self.obs = self.task.plant.finish_tick(clamped)
        except SimulationError as exc:
            if raise_on_failure:
                raise
            self.failure = str(exc)
            self.failure_kind = "end_stop" if isinstance(exc, StrokeError) else "diverged"
            self.done = True
            return
        self.k += 1

    def trajectory(self, wall: float, batch: int) -> Trajectory:
        task, k = self.task, self.k
        plant, params = task.plant, task.plant.params
        return self.recorder.trajectory(
            k, theta0=task.theta0, theta_final=task.theta_final, duration=task.duration,
            plant=plant.name, controller=task.controller.name, gains=task.controller.gains(),
            params=params.flat(), steps=k * params.sim.steps_per_tick, wall_time_s=wall,
            cavitation_time_s=float(plant.cavitation_time), failure=self.failure,
            timeline=task.timeline,
            meta={"compiled": bool(getattr(plant, "compiled", False)),
                  "tick_loop": self.compiled, "batch": batch,
                  "failure_kind": self.failure_kind,
                  "end_stop_time_s": float(getattr(plant, "end_stop_time", 0.0)),
                  "end_stop_energy_j": float(getattr(plant, "end_stop_energy", 0.0)),
                  "hydraulic_energy_j": float(getattr(plant, "hydraulic_energy", 0.0)),
                  "energy": getattr(plant, "energy", None)})


def _compilable(task: RolloutTask, on_tick: Any) -> bool:
    """Whether the run of ``task`` can take the compiled tick loop (:mod:`mjflex.plants.tick_loop`):
    a compiled MuJoCo plant, a controller with a compiled law, no per-tick callback."""
    return (on_tick is None and hasattr(task.controller, "compiled_law")
            and hasattr(task.plant, "frame_views")
            and bool(getattr(task.plant, "compiled", False)))


def _threads() -> int:
    """Threads for a batch of compiled rollouts: numba's thread count (``sweep --workers``
    sets it), else the cores."""
    try:
        import numba

        return max(1, numba.get_num_threads())
    except ImportError:  # pragma: no cover - no compiled loop without numba
        return os.cpu_count() or 1


def run_on_threads(fn: Callable[[Any, threading.Event], Any], items: Sequence[Any],
                   threads: int, on_done: Callable[[int, Any], None] | None = None) -> list[Any]:
    """``fn(item, stop)`` for every item on ``threads`` threads, results in input order;
    ``on_done(index, result)`` is called in the calling thread as each one finishes (so a
    caller keeps what finished before an interrupt). If the caller is interrupted or one call
    (or ``on_done``) raises, ``stop`` is set (the other calls abandon their runs at their next
    chunk: :class:`RunCancelled`), the queued ones are dropped and the exception propagates at
    once, without waiting for the rest."""
    stop = threading.Event()
    pool = ThreadPoolExecutor(threads)
    out: list[Any] = [None] * len(items)
    try:
        futures = {pool.submit(fn, item, stop): i for i, item in enumerate(items)}
        for fut in as_completed(futures):
            i = futures[fut]
            out[i] = fut.result()
            if on_done is not None:
                on_done(i, out[i])
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)  # the queued ones first, then the rest
        stop.set()
        raise
    pool.shutdown()
    return out


def rollout_many(tasks: Sequence[RolloutTask], *, raise_on_failure: bool = False,
                 frame_rate: float = 50.0,
                 on_tick: Callable[[Observation, float, dict[str, float]], None] | None = None,
                 stop: threading.Event | None = None) -> list[Trajectory]:
    """Run the closed loops of ``tasks``; trajectories in input order.

    Each control tick (``control_rate``), every live controller is called with what its
    sensors read (:class:`~mjflex.plants.sensors.SensorModel`), then the plants step the tick with
    their spools held (zero-order hold): compiled runs on threads (one per numba thread),
    the others in lockstep, the compiled MuJoCo plants' physics together on all cores. The
    trajectories record the true state. A run that diverges or leaves the cylinder stroke stops
    early: its trajectory is cut there and ``failure`` holds the message (or, with
    ``raise_on_failure``, the :class:`~mjflex.interface.SimulationError` propagates); the
    others go on. Plants must be distinct objects.

    ``on_tick(obs, spool, diagnostics)`` is called every tick of every run (live streaming,
    viewers). ``meta["frames"]`` keeps the boom's geometry at ``frame_rate`` (for the 3-D
    view): times ``t`` (F,), centre line ``boom`` (F, K, 3), cylinder ``pin`` (F, 3), ``base``.
    ``stop``: when set (by another thread), the runs are abandoned (:class:`RunCancelled`).
    """
    from mjflex.plants.engine import step_batch  # the MuJoCo side, only when a loop runs

    if len({id(t.plant) for t in tasks}) != len(tasks):
        raise ValueError("rollout_many needs a distinct plant for every task")
    start = time.perf_counter()

    def drive(run: _Run, stop: threading.Event | None = stop) -> _Run:
        while not run.done:
            check_interrupt()
            if stop is not None and stop.is_set():
                raise RunCancelled
            run.advance(raise_on_failure)
        return run

    threads = min(len(tasks), _threads())
    if threads > 1 and all(_compilable(t, on_tick) for t in tasks):
        # compiled loops release the GIL: a run per thread, set up there too (a run's Python
        # set-up overlaps the others' compiled ticks)
        runs = run_on_threads(lambda t, halt: drive(_Run(t, frame_rate, None), halt), tasks,
                              threads)
        wall = time.perf_counter() - start
        return [run.trajectory(wall, len(runs)) for run in runs]
    runs = [_Run(task, frame_rate, on_tick) for task in tasks]
    cache: dict = {}
    if len(runs) == 1 or all(r.compiled for r in runs):
        for run in runs:
            drive(run)
    else:
        while True:
            check_interrupt()
            live = []
            for run in runs:
                if run.done:
                    continue
                spool = run.decide()
                if spool is not None:
                    run.task.plant.command(spool)
                    live.append(run)
            if not live:
                break
            clamped = step_batch([r.task.plant.stepper for r in live],
                                 [r.task.plant.params.sim.steps_per_tick for r in live], cache)
            for run, c in zip(live, clamped, strict=True):
                run.finish(c, raise_on_failure)
    wall = time.perf_counter() - start
    return [run.trajectory(wall, len(runs)) for run in runs]


def rollout(plant: Plant, controller: Controller, *, theta0: float, theta_final: float,
            duration: float, raise_on_failure: bool = False, frame_rate: float = 50.0,
            on_tick: Callable[[Observation, float, dict[str, float]], None] | None = None,
            timeline: Timeline | None = None, belief: Params | None = None) -> Trajectory:
    """Run ``controller`` on ``plant`` from rest at ``theta0`` for ``duration`` seconds
    (:func:`rollout_many` of one task).

    Parameters
    ----------
    plant : Plant
        A plant (:mod:`mjflex.plants`); it is reset at ``theta0``.
    controller : Controller
        A controller (:mod:`mjflex.controllers`); it is reset with the plant at rest.
    theta0, theta_final : float
        Start and (first) target [rad].
    duration : float
        Simulated time [s], a whole number of control ticks.
    raise_on_failure : bool
        Raise the :class:`~mjflex.errors.SimulationError` of a run that fails, instead of
        returning its trajectory cut there with ``failure`` set.
    frame_rate : float
        Rate [Hz] of the 3-D frames kept in ``meta["frames"]`` (0: none).
    on_tick : callable, optional
        ``on_tick(obs, spool, diagnostics)`` every tick (the run then takes the Python tick).
    timeline : Timeline, optional
        Moves and events (:mod:`mjflex.timeline`); one move to ``theta_final`` by default.
    belief : Params, optional
        What the controller designs from (:mod:`mjflex.belief`); None: the plant's own
        parameters (an oracle, :class:`RolloutTask`).

    Returns
    -------
    Trajectory
        The true state at every tick, the commands and readings, the frames and the run's
        bookkeeping (:class:`~mjflex.recorder.Trajectory`).

    Examples
    --------
    >>> import math
    >>> from mjflex.controllers import OpenLoopStep
    >>> from mjflex.params import Params
    >>> from mjflex.plants import AnalyticPlant
    >>> traj = rollout(AnalyticPlant(Params()), OpenLoopStep(spool=2e-5),
    ...                theta0=math.radians(30), theta_final=math.radians(60), duration=0.5)
    >>> traj.t.size, traj.failure                  # 500 ticks and the last state
    (501, None)
    """
    task = RolloutTask(plant, controller, theta0, theta_final, duration, timeline, belief)
    return rollout_many([task], raise_on_failure=raise_on_failure, frame_rate=frame_rate,
                        on_tick=on_tick)[0]

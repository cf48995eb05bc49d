"""One simulation from names and numbers: plant + controller -> trajectory, metrics, records.

This is the Python face of ``mjflex simulate``::

    from mjflex.simulate import RunSpec, run
    result = run(RunSpec(controller="open-loop", plant="analytic"))
    result.metrics["settling_time_s"], result.trajectory.theta
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mjflex.belief import Belief, believe, default_belief
from mjflex.controllers import CASE_A
from mjflex.controllers.base import Controller
from mjflex.controllers.surface import check_poles
from mjflex.errors import ParameterError
from mjflex.hydraulics import CylinderGeometry
from mjflex.metrics import compute_metrics
from mjflex.move_time import _segment_move_times, fully_open_move_time, wants_min_move_time
from mjflex.params import Params
from mjflex.plants import check_in_stroke, make_plant
from mjflex.registry import CONTROLLERS, PLANTS, controller_entry, plant_entry
from mjflex.rollout import RolloutTask, Trajectory, rollout_many
from mjflex.run_limits import (
    MAX_DURATION_S,
    MAX_PHYSICS_STEPS,
    MEMORY_BUDGET_BYTES,
    check_size,
    trajectory_bytes,
)
from mjflex.run_output import jsonable, record, summary_line, write_csv
from mjflex.timeline import Timeline, single_move

__all__ = ["CONTROLLERS", "PLANTS", "RunSpec", "RunResult", "make_controller", "run",
           "run_batch", "record", "summary_line", "fully_open_move_time", "wants_min_move_time",
           "write_csv", "jsonable", "check_size", "trajectory_bytes", "MAX_DURATION_S",
           "MEMORY_BUDGET_BYTES", "MAX_PHYSICS_STEPS"]

# CONTROLLERS and PLANTS are the registries of mjflex.registry (the names, and what each takes);
# the move time, the run's outputs and its size limits live in mjflex.move_time,
# mjflex.run_output and mjflex.run_limits: all are exported here for the callers that read them
# from this module.


@dataclass(frozen=True)
class RunSpec:
    """What to simulate. Angles in radians; ``options`` go to the controller.

    Attributes
    ----------
    params : Params
        Every plant parameter, SI (:class:`~mjflex.params.Params`; default: ``Params()``, the
        paper preset, Table 1).
    controller : str
        A name of :data:`~mjflex.registry.CONTROLLERS` (default ``"backstepping"``, the
        paper's hybrid controller).
    plant : str
        A name of :data:`~mjflex.registry.PLANTS` (default ``"mujoco"``; ``"analytic"``: the
        corrected one-mode arm).
    theta0 : float
        Initial joint angle, the boom at rest [rad] (default 30 deg = 0.5236 rad).
    theta_final : float
        Target [rad] (default 60 deg = 1.0472 rad); with a ``timeline``, its first move's.
    duration : float
        Simulated time [s] (default 5.0).
    poles : tuple of complex
        Sliding-surface poles [1/s] of the sliding-surface controllers (default ``CASE_A``:
        -5, -3 ± 5i, the paper's case A, Sec. 4.1); refused for the others unless left so.
    observer : bool or None
        Sliding-surface controllers: take the state from the modal observer on the sensors
        instead of the plant's raw states; None (default): on where the plant's registry entry
        says ``estimates`` (the MuJoCo plant), off elsewhere (the analytic plant).
    identify : bool or None
        Sliding-surface controllers: payload identification and EI calibration at reset; None
        (default) as ``observer``.
    compiled : bool or None
        The plant's compiled engine (True), its plain-Python reference (False), or the compiled
        one where available (None, default); ignored by a plant without one (analytic).
    options : dict
        Keyword options of the controller, by name (its config's fields, e.g.
        :class:`~mjflex.controllers.config.HybridConfig`); they override ``observer`` and
        ``identify``. A name that is not an option is refused when the controller is built.
    timeline : Timeline or None
        Moves and events (:mod:`mjflex.timeline`); None (default): one move to
        ``theta_final`` at 0 s.
    preset : str
        The preset ``params`` were built on (default ``"paper"``): reported in the record,
        read by :func:`wants_min_move_time` and the source of the controller's belief about
        every uncertain parameter (:func:`mjflex.belief.default_belief`); never applied to
        ``params`` here.
    belief : dict
        What the controller is told beyond its default belief, by ``--set`` name (SI): the
        plant keeps ``params`` (the truth). Default: nothing (:meth:`controller_belief`).
    belief_source : dict
        Where each ``belief`` value came from (``file``, ``scenario`` or ``--belief``, the
        default for a name not given).

    Examples
    --------
    >>> from mjflex.simulate import RunSpec, run
    >>> spec = RunSpec(controller="backstepping", plant="analytic", duration=2.0)
    >>> result = run(spec)                         # 30 -> 60 deg, case A
    >>> result.metrics["status"], round(result.metrics["settling_time_s"], 2)
    ('settled', 1.17)
    >>> RunSpec(plant="analytic", duration=0.0).validate()
    Traceback (most recent call last):
    ...
    ValueError: duration must be > 0 s, got 0
    """

    params: Params = field(default_factory=Params)
    controller: str = "backstepping"
    plant: str = "mujoco"
    theta0: float = math.radians(30.0)
    theta_final: float = math.radians(60.0)
    duration: float = 5.0
    poles: tuple[complex, ...] = CASE_A
    observer: bool | None = None  # None: on for the MuJoCo plant, off for the analytic one
    identify: bool | None = None  # payload identification + EI calibration; None as observer
    compiled: bool | None = None  # MuJoCo plant: compiled engine (None: where available)
    options: dict[str, Any] = field(default_factory=dict)
    timeline: Timeline | None = None  # moves and events; None: one move to theta_final
    preset: str = "paper"  # the preset ``params`` were built on (reported, not applied here)
    belief: dict[str, Any] = field(default_factory=dict)  # told the controller beyond default
    belief_source: dict[str, str] = field(default_factory=dict)  # name -> file/scenario/...

    def moves(self) -> Timeline:
        """The run's timeline (one move to ``theta_final`` unless ``timeline`` is given).

        Returns
        -------
        Timeline
            ``timeline``, or :func:`~mjflex.timeline.single_move` to ``theta_final`` [rad].
        """
        return self.timeline if self.timeline is not None else single_move(self.theta_final)

    def controller_belief(self) -> Belief:
        """What the controller is told (DESIGN, "Belief and truth"): the truth of every known
        parameter, ``preset``'s value of every uncertain one, then ``belief``.

        Returns
        -------
        Belief
            Its ``params`` (what the controller designs from) and ``source`` (per name).

        Raises
        ------
        ParameterError
            A ``belief`` value or combination the parameter checks refuse, or an unknown
            ``preset``.
        """
        return believe(default_belief(self.params, self.preset), self.belief,
                       self.belief_source)

    def estimation(self) -> tuple[bool, bool]:
        """(observer, identify) with the plant-dependent defaults resolved (on where the
        plant's registry entry says ``estimates``).

        Returns
        -------
        tuple of bool
            ``(observer, identify)``: each field as given, or, where None, whether the plant's
            :data:`~mjflex.registry.PLANTS` entry says ``estimates`` (False for a plant that
            is not registered).
        """
        entry = PLANTS.get(self.plant)
        auto = entry is not None and entry.estimates
        return (auto if self.observer is None else self.observer,
                auto if self.identify is None else self.identify)

    def validate(self) -> None:
        """Raise ValueError naming the first bad field.

        Refused, in this order: a ``controller`` or ``plant`` that is not registered
        (:class:`~mjflex.errors.ParameterError`); a ``duration`` that is not a finite number
        > 0 s, shorter than one control tick (1 / ``params.sim.control_rate``) or not a whole
        number of ticks; for a sliding-surface controller, ``poles`` that are not three,
        finite, in the open left half plane and closed under conjugation
        (:class:`~mjflex.controllers.surface.PoleError`), for any other ``poles``,
        ``observer`` or ``identify`` set (it would ignore them: ParameterError);
        a ``timeline`` whose first target is not ``theta_final``; a ``theta0`` or any target
        that is not finite or lies outside the cylinder's stroke or within 0.5 deg of an end
        stop (on the paper preset: 15.5 to 89.5 deg allowed); a move or event at or after
        ``duration`` or off a control tick, a tip force lasting not a whole number of ticks
        (:class:`~mjflex.timeline.ScenarioError`); a belief the parameter checks refuse
        (:meth:`controller_belief`). Every one is a ValueError.

        Not checked here: the sizes :func:`check_size` caps (the CLI calls it) and the names in
        ``options`` (refused when :func:`make_controller` builds the controller).

        Raises
        ------
        ValueError
            Naming the first bad field and what it accepts.
        """
        controller = controller_entry(self.controller)
        plant_entry(self.plant)
        if not (self.duration > 0.0 and math.isfinite(self.duration)):
            raise ValueError(f"duration must be > 0 s, got {self.duration:g}")
        rate = self.params.sim.control_rate
        tick = 1.0 / rate
        if self.duration < tick:
            raise ValueError(f"duration must span at least one control tick ({tick:g} s), "
                             f"got {self.duration:g}")
        ticks = self.duration * rate
        if abs(ticks - round(ticks)) > 1e-9 * ticks:  # the run stops on a tick: say which
            raise ValueError(f"duration must be a whole number of control ticks ({tick:g} s at "
                             f"control_rate {rate:g} Hz), got {self.duration:g}; "
                             f"{math.floor(ticks) * tick:g} or {math.ceil(ticks) * tick:g} are")
        if controller.surface:
            check_poles(self.poles)
        else:  # a surface controller's settings on another controller would be ignored
            given = [name for name, value, unset in (("poles", self.poles, CASE_A),
                                                     ("observer", self.observer, None),
                                                     ("identify", self.identify, None))
                     if value != unset]
            if given:
                raise ParameterError(
                    f"{', '.join(given)} apply to the sliding-surface controllers "
                    f"({', '.join(n for n, e in CONTROLLERS.items() if e.surface)}) only, "
                    f"not {self.controller}")
        geom = CylinderGeometry.from_params(self.params.boom, self.params.hydraulics)
        timeline = self.moves()
        if self.timeline is not None and self.timeline.moves[0].theta != self.theta_final:
            raise ValueError("theta_final must be the timeline's first target "
                             f"({math.degrees(self.timeline.moves[0].theta):g} deg)")
        angles = [("initial angle", self.theta0)] + [
            ("target angle" if i == 0 else f"moves[{i}] target", m.theta)
            for i, m in enumerate(timeline.moves)]
        for name, value in angles:
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
            check_in_stroke(geom, value, name)
        timeline.check(self.duration, self.params.sim.control_rate)
        self.controller_belief()


@dataclass
class RunResult:
    """One run's outcome (:func:`run`).

    Attributes
    ----------
    spec : RunSpec
        What was run.
    trajectory : Trajectory
        Every signal at every control tick, SI units and radians
        (:class:`~mjflex.recorder.Trajectory`).
    metrics : dict
        :func:`~mjflex.metrics.compute_metrics`' metrics, each named with its unit (``_s``
        [s], ``_deg`` [deg], ``_m`` [m], ``_nm`` [N·m], ``_pa`` [Pa], ``_j`` [J], ``_pct``
        [%], ``_per_s`` [1/s]), plus ``min_move_time_s`` [s] (:func:`fully_open_move_time`;
        None where :func:`wants_min_move_time` is False or the side run did not get there).
    """

    spec: RunSpec
    trajectory: Trajectory
    metrics: dict[str, Any]


def make_controller(spec: RunSpec) -> Controller:
    """The controller a spec names (its :data:`~mjflex.registry.CONTROLLERS` entry), with its
    options; a sliding-surface controller also gets the spec's poles, observer and identify.

    Parameters
    ----------
    spec : RunSpec
        Its ``controller`` and ``options`` are read; for a sliding-surface controller also
        ``poles`` [1/s] and :meth:`RunSpec.estimation` (``options`` win over the latter two).
        :meth:`RunSpec.validate` refuses ``poles``, ``observer`` and ``identify`` for the
        other controllers; ``poles`` in ``options`` is refused here.

    Returns
    -------
    Controller
        A new controller, not yet reset.

    Raises
    ------
    ValueError
        An unregistered ``controller`` (:class:`~mjflex.errors.ParameterError`), or an option
        the controller does not take or refuses.
    """
    entry = controller_entry(spec.controller)
    factory = entry.factory_callable()
    if not entry.surface:
        return factory(**spec.options)
    if "poles" in spec.options:
        raise ParameterError("poles are RunSpec.poles (--poles), not an option of "
                             f"{spec.controller}")
    observer, identify = spec.estimation()
    return factory(spec.poles, **{"observer": observer, "identify": identify, **spec.options})


def _task(spec: RunSpec) -> RolloutTask:
    spec.validate()
    return RolloutTask(make_plant(spec.plant, spec.params, spec.compiled), make_controller(spec),
                       spec.theta0, spec.theta_final, spec.duration, spec.moves(),
                       belief=spec.controller_belief().params)


def _metrics(spec: RunSpec, traj: Trajectory) -> dict[str, Any]:
    metrics = compute_metrics(traj)
    timed = wants_min_move_time(spec.controller, spec.preset)
    metrics["min_move_time_s"] = (
        fully_open_move_time(spec.params, spec.plant, spec.theta0, spec.theta_final,
                             spec.duration) if timed else None)
    # each segment's own (DESIGN: from rest at the previous target, the payload then in force;
    # the first is the run's, from the same cache)
    # (unfiltered, as the run's own: a warnings filter is not thread-safe under run_batch)
    times = _segment_move_times(spec) if timed else [None] * len(metrics["segments"])
    for seg, t_min in zip(metrics["segments"], times, strict=False):
        seg["min_move_time_s"] = t_min
    return metrics


def run(spec: RunSpec, on_tick: Any = None, *, stop: Any = None) -> RunResult:
    """Validate ``spec``, run it, and compute the metrics (``on_tick(obs, spool, diagnostics)``
    is called every control tick, e.g. for progress; ``stop``: a ``threading.Event`` that
    abandons the run when set, :class:`~mjflex.rollout.RunCancelled`).

    Parameters
    ----------
    spec : RunSpec
        What to run (:meth:`RunSpec.validate` first).
    on_tick : callable, optional
        ``on_tick(obs, spool, diagnostics)`` after every control tick: the
        :class:`~mjflex.interface.Observation`, the spool command [m] and the law's
        diagnostics (dict); with it the run takes the Python tick
        (:func:`~mjflex.rollout.rollout_many`).
    stop : threading.Event, optional
        Set from another thread to abandon the run
        (:class:`~mjflex.rollout.RunCancelled` is raised).

    Returns
    -------
    RunResult
        The spec, the trajectory and its metrics (``min_move_time_s`` [s] included where
        :func:`wants_min_move_time`).

    Raises
    ------
    ValueError
        A spec :meth:`RunSpec.validate` or the controller refuses.

    Notes
    -----
    A run that diverges or leaves the stroke is not an exception: its trajectory stops there
    and ``metrics["status"]`` says so (``diverged``, ``end_stop``).

    Examples
    --------
    The open-loop valve step on the analytic arm, 30 -> 60 deg:

    >>> from mjflex.simulate import RunSpec, run
    >>> result = run(RunSpec(controller="open-loop", plant="analytic", duration=2.0))
    >>> result.trajectory.t.size, result.metrics["status"]     # 2000 ticks and the last
    (2001, 'settled')
    >>> round(result.metrics["final_error_deg"], 1)                 # it overshoots a little
    0.3
    """
    traj = rollout_many([_task(spec)], on_tick=on_tick, stop=stop)[0]
    return RunResult(spec, traj, _metrics(spec, traj))


def _threaded(spec: RunSpec) -> bool:
    """Whether ``spec`` runs in the compiled tick loop (:mod:`mjflex.plants.tick_loop`): the MuJoCo
    plant on the compiled engine, a controller with a compiled law."""
    from mjflex.plants.engine import available

    try:
        controller = make_controller(spec)
    except Exception:  # noqa: BLE001 - a bad spec: reported in its place by the other path
        return False
    plant = PLANTS.get(spec.plant)
    return (plant is not None and plant.compiled and spec.compiled is not False and available()
            and hasattr(controller, "compiled_law"))


def _guarded(spec: RunSpec, stop: Any = None) -> RunResult | str:
    try:
        return run(spec, stop=stop)
    except Exception as exc:  # noqa: BLE001 - reported in its place
        return f"{type(exc).__name__}: {exc}"


def run_batch(specs: list[RunSpec],
              on_result: Callable[[int, RunResult | str], None] | None = None,
              ) -> list[RunResult | str]:
    """:func:`run` for many specs at once; a spec that cannot be set up or run gives the text
    of its exception instead, without stopping the others. Specs that run in the compiled tick
    loop, which releases the GIL, run whole (set-up, rollout, metrics) on numba's thread count
    of threads, ``on_result(index, result)`` called as each finishes; the others in lockstep
    (:func:`~mjflex.rollout.rollout_many`: their physics steps together on all cores),
    ``on_result`` called for each at the end.

    Parameters
    ----------
    specs : list of RunSpec
        The runs.
    on_result : callable, optional
        ``on_result(index, result)`` per spec, ``index`` its place in ``specs``, ``result``
        what the returned list holds there.

    Returns
    -------
    list of RunResult or str
        In the order of ``specs``: each run's :class:`RunResult`, or ``"ExceptionName:
        message"`` of a spec that could not be set up or run.

    Examples
    --------
    >>> from mjflex.simulate import RunSpec, run_batch
    >>> good = RunSpec(controller="open-loop", plant="analytic", duration=0.5)
    >>> bad = RunSpec(controller="open-loop", plant="analytic", duration=-1.0)
    >>> out = run_batch([good, bad])
    >>> type(out[0]).__name__, out[1]
    ('RunResult', 'ValueError: duration must be > 0 s, got -1')
    """
    from mjflex.rollout import _threads, run_on_threads

    threads = min(len(specs), _threads())
    if threads > 1 and all(_threaded(s) for s in specs):
        return run_on_threads(_guarded, specs, threads, on_result)
    out: list[RunResult | str] = [""] * len(specs)
    tasks, where = [], []
    for i, spec in enumerate(specs):
        try:
            tasks.append(_task(spec))
            where.append(i)
        except Exception as exc:  # noqa: BLE001 - reported in its place
            out[i] = f"{type(exc).__name__}: {exc}"
    if tasks:
        try:
            trajs = rollout_many(tasks)
        except Exception as exc:  # noqa: BLE001 - a controller raised mid-run: run one by one
            trajs = [None] * len(tasks)
            for j, i in enumerate(where):
                try:
                    trajs[j] = rollout_many([_task(specs[i])])[0]
                except Exception as inner:  # noqa: BLE001
                    out[i] = f"{type(inner).__name__}: {inner}"
            del exc
        for traj, i in zip(trajs, where, strict=True):
            if traj is not None:
                try:
                    out[i] = RunResult(specs[i], traj, _metrics(specs[i], traj))
                except Exception as exc:  # noqa: BLE001 - reported in its place, as _guarded
                    out[i] = f"{type(exc).__name__}: {exc}"
    if on_result is not None:
        for i, res in enumerate(out):
            on_result(i, res)
    return out



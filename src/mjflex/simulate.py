"""One simulation from names and numbers: plant + controller -> trajectory, metrics, records.

This is the Python face of ``mjflex simulate``::

    from mjflex.simulate import RunSpec, run
    result = run(RunSpec(controller="open-loop", plant="analytic"))
    result.metrics["settling_time_s"], result.trajectory.theta
"""

from __future__ import annotations

import csv
import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mjflex.controllers import CASE_A
from mjflex.controllers.base import Controller
from mjflex.controllers.surface import check_poles
from mjflex.hydraulics import CylinderGeometry
from mjflex.metrics import compute_metrics
from mjflex.params import Params
from mjflex.plants import check_in_stroke, make_plant
from mjflex.registry import CONTROLLERS, PLANTS, controller_entry, plant_entry
from mjflex.rollout import SIGNALS, RolloutTask, Trajectory, rollout_many
from mjflex.timeline import Timeline, TipForce, single_move

__all__ = ["CONTROLLERS", "PLANTS", "RunSpec", "RunResult", "make_controller", "run",
           "run_batch", "record", "summary_line", "fully_open_move_time", "wants_min_move_time",
           "write_csv", "jsonable", "check_size", "trajectory_bytes", "MAX_DURATION_S",
           "MEMORY_BUDGET_BYTES", "MAX_PHYSICS_STEPS"]

# CONTROLLERS and PLANTS are the registries of mjflex.registry (the names, and what each takes),
# imported above and exported here for the callers that read them from this module.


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
        -5, -3 ± 5i, the paper's case A, Sec. 4.1); the other controllers ignore them.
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
        The preset ``params`` were built on (default ``"paper"``): reported in the record and
        read by :func:`wants_min_move_time`, never applied to ``params`` here.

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

    def moves(self) -> Timeline:
        """The run's timeline (one move to ``theta_final`` unless ``timeline`` is given).

        Returns
        -------
        Timeline
            ``timeline``, or :func:`~mjflex.timeline.single_move` to ``theta_final`` [rad].
        """
        return self.timeline if self.timeline is not None else single_move(self.theta_final)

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
        > 0 s, or shorter than one control tick (1 / ``params.sim.control_rate``); for a
        sliding-surface controller, ``poles`` that are not three, finite, in the open left half
        plane and closed under conjugation (:class:`~mjflex.controllers.surface.PoleError`);
        a ``timeline`` whose first target is not ``theta_final``; a ``theta0`` or any target
        that is not finite or lies outside the cylinder's stroke or within 0.5 deg of an end
        stop (on the paper preset: 15.5 to 89.5 deg allowed); a move or event at or after
        ``duration`` or off a control tick, a tip force lasting not a whole number of ticks
        (:class:`~mjflex.timeline.ScenarioError`). Every one is a ValueError.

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
        tick = 1.0 / self.params.sim.control_rate
        if self.duration < tick:
            raise ValueError(f"duration must span at least one control tick ({tick:g} s), "
                             f"got {self.duration:g}")
        if controller.surface:
            check_poles(self.poles)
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
        The other controllers ignore ``poles``, ``observer`` and ``identify``.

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
    observer, identify = spec.estimation()
    return factory(spec.poles, **{"observer": observer, "identify": identify, **spec.options})


def fully_open_move_time(params: Params | None, plant: str, theta0: float, target: float,
                         limit: float, *, model: str | Path | None = None) -> float | None:
    """DESIGN's ``min_move_time_s``, simulated: the time the plant takes from rest to the
    target with the valve held fully open toward it (the fastest any valve command gets there).

    Parameters
    ----------
    params : Params or None
        The plant's parameters (None: the defaults; on a model, those of every cylinder
        parameter the model does not declare).
    plant : str
        A name of :data:`~mjflex.registry.PLANTS` (``"mujoco"`` with ``model``).
    theta0, target : float
        The start, at rest, and the target of the (root) joint [rad].
    limit : float
        How long the side run may take [s].
    model : str or Path, optional
        An MJCF with declared cylinders (:class:`~mjflex.plants.mujoco_plant.MujocoPlant` on
        it): the first cylinder's valve opens fully toward the root joint's target, the others
        hold; None: the single boom.

    Returns
    -------
    float or None
        The time [s] the joint first reaches ``target``, on the same plant and parameters as
        the run it belongs to; ``None`` if it does not get there within ``limit`` seconds or
        runs into a stroke end first. Cached per parameter set and move (not on a model: its
        file may change).

    Notes
    -----
    A side run that cannot be simulated (it diverges, leaves the stroke, or the plant refuses
    the set-up) is ``None`` too, never an exception: the run it belongs to is reported whole,
    and a ``RuntimeWarning`` says why (the CLI puts it in the run's ``warnings``).
    Not :func:`mjflex.hydraulics.sizing.rigid_arm_move_time`, the quasi-static estimate the
    valve was sized with.
    """
    if model is None:
        value, note = _fully_open_move_time(params, plant, theta0, target, limit)
    else:
        value, note = _side_run(params, plant, theta0, target, limit, model)
    if note:
        warnings.warn(note, RuntimeWarning, stacklevel=2)
    return value


@functools.lru_cache(maxsize=512)
def _fully_open_move_time(params: Params | None, plant: str, theta0: float, target: float,
                          limit: float) -> tuple[float | None, str]:
    """:func:`fully_open_move_time`'s value on the single boom and, when it is ``None`` because
    the side run failed, why."""
    return _side_run(params, plant, theta0, target, limit)


def _side_run(params: Params | None, plant: str, theta0: float, target: float, limit: float,
              model: str | Path | None = None) -> tuple[float | None, str]:
    from mjflex.interface import SimulationError

    what = (f"min_move_time_s is null: the fully open valve's side run "
            f"({math.degrees(theta0):.4g} -> {math.degrees(target):.4g} deg)")
    t = 0.0
    sign = 1.0 if target >= theta0 else -1.0
    try:
        if model is None:
            params = Params() if params is None else params
            sim = make_plant(plant, params)
            obs = sim.reset(theta0)
            spool = sign * params.hydraulics.spool_max
            rate = params.sim.control_rate
        else:
            if plant != "mujoco":
                raise ValueError(f"a model runs on the mujoco plant, got plant {plant!r}")
            from mjflex.model_sim import spool_toward
            from mjflex.plants.mujoco_plant import MujocoPlant

            sim = MujocoPlant(params, model=model)
            obs = sim.reset(theta0)
            spool = spool_toward(sim, obs, target, float(sim.cylinders[0]["spool_max"]))
            rate = sim.params.sim.control_rate
        for _ in range(int(round(limit * rate))):
            obs = sim.advance(spool)
            t = float(obs.t)
            if (obs.theta - target) * sign >= 0.0:
                return float(obs.t), ""
            if getattr(sim, "end_stop_time", 0.0) > 0.0:
                return None, ""
    except (ValueError, ArithmeticError, SimulationError) as exc:
        return None, f"{what} failed at t = {t:.4g} s: {exc}"
    return None, ""


def wants_min_move_time(controller: str, preset: str) -> bool:
    """Whether a run of ``controller`` on ``preset`` reports ``min_move_time_s``
    (:func:`fully_open_move_time`; required on crane runs, DESIGN): the runs of a controller
    whose registry entry says ``reports_min_move_time`` (the crane controller) and every run on
    the realistic preset. Elsewhere the metric is null without a side run.

    Parameters
    ----------
    controller : str
        A controller's name (one not in :data:`~mjflex.registry.CONTROLLERS` counts as not
        reporting it).
    preset : str
        The run's preset name (``RunSpec.preset``).

    Returns
    -------
    bool
        True where the run is to carry the side run's time.
    """
    entry = CONTROLLERS.get(controller)
    return (entry is not None and entry.reports_min_move_time) or preset == "realistic"


def _task(spec: RunSpec) -> RolloutTask:
    spec.validate()
    return RolloutTask(make_plant(spec.plant, spec.params, spec.compiled), make_controller(spec),
                       spec.theta0, spec.theta_final, spec.duration, spec.moves())


def _metrics(spec: RunSpec, traj: Trajectory) -> dict[str, Any]:
    metrics = compute_metrics(traj)
    metrics["min_move_time_s"] = (
        fully_open_move_time(spec.params, spec.plant, spec.theta0, spec.theta_final,
                             spec.duration)
        if wants_min_move_time(spec.controller, spec.preset) else None)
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
                out[i] = RunResult(specs[i], traj, _metrics(specs[i], traj))
    if on_result is not None:
        for i, res in enumerate(out):
            on_result(i, res)
    return out


def record(result: RunResult) -> dict[str, Any]:
    """The ``simulate --json`` object: metrics, then ``params`` (every parameter by its --set
    name, plus controller, plant, angles, duration and the controller's gains).

    Parameters
    ----------
    result : RunResult
        A finished run.

    Returns
    -------
    dict
        ``result.metrics`` (units in the names), then ``"params"``: every plant parameter by
        its ``--set`` name (SI), ``preset``, ``controller``, ``plant``, ``moves`` (``at_s``
        [s], ``theta_deg`` [deg]), ``events`` (``at_s`` [s] with ``payload_kg`` [kg], or
        ``tip_force_n`` [N] (x, z) and ``duration_s`` [s]), ``compiled`` (bool),
        ``theta0_deg`` and ``theta_final_deg`` [deg], ``duration_s`` [s], then the
        controller's gains (its ``gains()``). Non-finite floats are left as they are
        (:func:`jsonable` replaces them).
    """
    traj = result.trajectory
    timeline = result.spec.moves()
    params = {**traj.params, "preset": result.spec.preset, "controller": traj.controller,
              "plant": traj.plant,
              "moves": [{"at_s": m.at, "theta_deg": math.degrees(m.theta)}
                        for m in timeline.moves],
              "events": [_event_record(e) for e in timeline.events],
              "compiled": traj.meta.get("compiled", False),
              "theta0_deg": math.degrees(traj.theta0),
              "theta_final_deg": math.degrees(traj.theta_final), "duration_s": traj.duration,
              **traj.gains}
    return {**result.metrics, "params": params}


def _event_record(event: Any) -> dict[str, Any]:
    if isinstance(event, TipForce):
        return {"at_s": event.at, "tip_force_n": [event.fx, event.fz],
                "duration_s": event.duration}
    return {"at_s": event.at, "payload_kg": event.payload}


def summary_line(rec: dict[str, Any]) -> str:
    """One line saying how a run ended: its status, the settling and the final error of each
    segment that did not settle (a run never reports success it did not have).

    Parameters
    ----------
    rec : dict
        A run's record (:func:`record`, or its metrics): ``status`` and ``segments`` are
        read, ``failure`` and ``end_stop_time_s`` [s] where they apply.

    Returns
    -------
    str
        ``"<status>: "`` then per segment its target [deg], its start [s] (after the first),
        and either its settling time [s] and final error [deg] or ``not settled`` with the
        final error and the band [deg]; a diverged run gives ``"diverged: <failure>"``.

    Examples
    --------
    >>> from mjflex.simulate import RunSpec, record, run, summary_line
    >>> result = run(RunSpec(controller="open-loop", plant="analytic", duration=2.0))
    >>> summary_line(record(result))
    'settled: -> 60 deg: settled in 1.89 s, error +0.33 deg'
    """
    segs = rec.get("segments") or []
    status = rec["status"]
    if status == "diverged":
        return f"diverged: {rec.get('failure')}"
    parts = []
    for i, s in enumerate(segs):
        where = f"-> {s['target_deg']:g} deg" + (f" at {s['start_s']:g} s" if i else "")
        if s["settling_time_s"] is None:
            err = s["final_error_deg"]
            parts.append(f"{where}: not settled, final error "
                         + ("n/a" if err is None else f"{err:+.3g} deg")
                         + f" (band ±{s['band_deg']:.3g} deg)")
        else:
            parts.append(f"{where}: settled in {s['settling_time_s']:.3g} s, error "
                         f"{s['final_error_deg']:+.2g} deg")
    line = f"{status}: " + "; ".join(parts)
    if status == "end_stop":
        line += (f"; touched a stroke end ({rec.get('end_stop_time_s', 0.0):.3g} s on a stop)"
                 + (f": {rec['failure']}" if rec.get("failure") else ""))
    return line


def jsonable(obj: Any) -> Any:
    """``obj`` with non-finite floats replaced by None (JSON null): no NaN in an output file.

    Parameters
    ----------
    obj : object
        A float, or dicts, lists and tuples of them (nested); anything else is kept.

    Returns
    -------
    object
        The same structure (tuples become lists) with every NaN and ±inf float None.
    """
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    return obj


def write_csv(traj: Trajectory, path: str | Path) -> None:
    """One row per control tick: the contract's columns (SI, radians), then y and diagnostics.

    ``-`` is stdout; a file is written whole or not at all (:mod:`mjflex.outputs`).

    Parameters
    ----------
    traj : Trajectory
        A run's trajectory (:attr:`RunResult.trajectory`).
    path : str or Path
        The file to write, ``"-"`` for stdout.

    Notes
    -----
    The header row names the columns: :data:`~mjflex.rollout.SIGNALS` (``t`` [s], ``theta``
    [rad], ``theta_dot`` [rad/s], ``q1``, ``q1_dot``, ``tip_deflection`` [m], ``spool`` [m],
    ``torque`` [N·m], ``p1``, ``p2`` [Pa]), then every other recorded series (readings,
    targets, ``y`` [m], the law's diagnostics); values with 10 significant digits.
    """
    from mjflex.outputs import open_output

    cols = traj.columns()
    names = list(SIGNALS) + [k for k in cols if k not in SIGNALS]
    data = np.column_stack([cols[k] for k in names])
    with open_output(str(path), newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(names)
        for row in data:
            writer.writerow([f"{v:.10g}" for v in row])


# --- sizes: what one run may ask for (refused up front, before anything is allocated) -------

MAX_DURATION_S = 3600.0
"""Cap of simulated time per run [s]: an hour of crane work (a move takes seconds)."""

MAX_PHYSICS_STEPS = 1.0e9
"""Cap of physics steps per run (``duration / timestep``): at the 13-19 µs a closed-loop physics
step took on one core (``mjflex bench --duration 2``, backstepping and crane, on the two-core
machine this was written on), 10^9 steps are 3.6-5.3 hours; an hour simulated at the default
1e-4 s timestep is 3.6e7 steps."""

MEMORY_BUDGET_BYTES = 2 * 2**30
"""What the recorded trajectories of one command may take [bytes] (2 GiB)."""

_COLUMNS_PER_TICK = 48  # ~24 recorded series (signals, y, targets, diagnostics), held twice
# while the trajectory is assembled; 8 bytes each
_FRAME_RATE = 50.0  # the 3-D frames (mjflex.rollout): (links + 2) points x 3, held twice


def trajectory_bytes(params: Params, duration: float) -> int:
    """The memory [bytes] one run of ``duration`` seconds records (an upper estimate).

    Parameters
    ----------
    params : Params
        Read for ``sim.control_rate`` [Hz] and ``boom.links``.
    duration : float
        Simulated time [s].

    Returns
    -------
    int
        Bytes [B]: 8 x (48 values per control tick + 2 x (3 (links + 2) + 4) per 3-D frame
        at 50 Hz).
    """
    ticks = duration * params.sim.control_rate + 1
    frames = duration * _FRAME_RATE + 1
    return int(8 * (ticks * _COLUMNS_PER_TICK + frames * 2 * (3 * (params.boom.links + 2) + 4)))


def check_size(params: Params, duration: float, *, runs: int = 1,
               option: str = "duration") -> None:
    """Refuse (ValueError naming ``option``) a run longer than :data:`MAX_DURATION_S`, of more
    than :data:`MAX_PHYSICS_STEPS` physics steps (naming ``timestep`` too), or ``runs`` runs whose
    recorded trajectories would not fit :data:`MEMORY_BUDGET_BYTES`.

    Parameters
    ----------
    params : Params
        Read for ``sim.timestep`` [s], ``sim.control_rate`` [Hz] and ``boom.links``.
    duration : float
        Simulated time per run [s].
    runs : int
        How many such runs one command records (default 1).
    option : str
        The option the message blames (default ``"duration"``).

    Raises
    ------
    ValueError
        Too long, too many physics steps, or beyond the memory budget; the message says the
        most this allows.
    """
    if not math.isfinite(duration) or duration > MAX_DURATION_S:
        raise ValueError(f"{option} must be <= {MAX_DURATION_S:g} s of simulated time (the cap "
                         f"per run), got {duration:g}")
    dt = params.sim.timestep
    if duration / dt > MAX_PHYSICS_STEPS:
        raise ValueError(
            f"{option} {duration:g} s at timestep {dt:g} s is {duration / dt:.3g} physics steps, "
            f"beyond the cap of {MAX_PHYSICS_STEPS:.0e} per run (hours of computing at ~15 µs "
            f"a step); at most {MAX_PHYSICS_STEPS * dt:.4g} s at this timestep, or set "
            f"timestep >= {duration / MAX_PHYSICS_STEPS:.3g} s")
    need = runs * trajectory_bytes(params, duration)
    if need > MEMORY_BUDGET_BYTES:
        per_s = runs * (trajectory_bytes(params, 2.0) - trajectory_bytes(params, 1.0))
        most = max(0.0, (MEMORY_BUDGET_BYTES - runs * trajectory_bytes(params, 0.0)) / per_s)
        what = "the run" if runs == 1 else f"the {runs} runs"
        raise ValueError(
            f"{option} {duration:g} s: {what} at control_rate "
            f"{params.sim.control_rate:g} Hz would record {need / 2**30:.3g} GiB, beyond the "
            f"{MEMORY_BUDGET_BYTES / 2**30:g} GiB memory budget; at most {most:.4g} s here")

"""What a run writes: its JSON record, its one-line summary, its CSV.

:func:`record` is the ``simulate --json`` object, :func:`summary_line` the line every command
prints for a run, :func:`write_csv` writes the trajectory one row per control tick (through
:mod:`mjflex.outputs`: whole or not at all; :func:`~mjflex.outputs.jsonable` keeps NaN out of
a JSON file).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mjflex.outputs import jsonable
from mjflex.recorder import SIGNALS, Trajectory
from mjflex.timeline import TipForce

if TYPE_CHECKING:
    from mjflex.simulate import RunResult

__all__ = ["record", "summary_line", "jsonable", "write_csv"]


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
        controller's gains (its ``gains()``); then ``belief``, every value the controller
        was told (by ``--set`` name, SI), and ``belief_source``, where each came from
        (:mod:`mjflex.belief`: ``preset``, ``known``, ``file``, ``scenario`` or
        ``--belief``). Non-finite floats are left as they are (:func:`jsonable` replaces
        them).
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
    belief = result.spec.controller_belief()
    return {**result.metrics, "params": params, "belief": belief.values(),
            "belief_source": dict(belief.source)}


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

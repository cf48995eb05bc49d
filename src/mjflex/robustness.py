"""The stress suite (``mjflex robustness``): named cases and seeded cases nobody tuned to.

DESIGN "Honest robustness". The cases (:mod:`mjflex.robustness_cases`): the named ones
(:func:`suite`, fixed numbers: a payload x β_e grid, moves over the stroke, pick-ups and drops,
tip forces, a sequence, sensor noise, the pin on the boom, 5-40 links, supply pressures) and
``K`` per class drawn from a seed (:func:`drawn_suite`: moves over the whole stroke, 1-3 deg
moves, moves ending next to a stroke end, close sequences, payload changes and tip force steps
and pulses while holding and while moving), each drawn case with the truth of every uncertain
parameter drawn within :data:`MISMATCH` while the controller's belief stays at the preset's.
``mjflex robustness`` runs them on ``paper``, ``realistic`` and ``mobile`` with ``pid`` beside
the controller under test. The mismatch ranges and their draw are in
:mod:`mjflex.robustness_mismatch`, the pass rates and tables in :mod:`mjflex.robustness_report`;
everything is importable from here. docs/robustness.md is the user's guide.

The verdict (:func:`judge`) is ``pass``, ``fail`` or ``infeasible``. A case is **infeasible**
when a move of it cannot be completed by any valve command: its ``min_move_time_s`` is null
(:func:`segment_move_times`: the fully open valve, from rest at the previous target with the
payload then in force, never gets there within the run's duration, or runs into a stroke end);
it is reported apart, the pass rate is over the feasible cases. A feasible case passes when the
run never touches a stroke end (``end_stop_time_s`` = 0), did not stop early (diverged), and
every segment passes. Segment i, with t_min its ``min_move_time_s`` and its limit
``settle_factor`` x t_min + ``settle_offset_s`` (1.3 x t_min + 0.5 s; on ``paper`` at least
``paper_settle_floor_s``, 1.5 s), is one of:

- **cut short**: a move whose next move starts before its limit is up; it passes when it does
  not overshoot its pass band (``pass_overshoot_deg``, how far the boom went past the target
  in the direction from where the segment found it, is at most ``pass_band_deg``);
- **move** (the last segment, or one given its whole limit): it settles into its pass band
  max(2 % of the step, 0.2 deg) within the limit (``pass_settling_time_s``: before the first
  event on a settled boom, if there is one; :func:`mjflex.metrics.segment_metrics`), and
  passes the holding criteria below;
- **hold** (no step): as a move with t_min = 0 (in its band within 0.5 s, on ``paper``
  1.5 s: a boom that sags out of its band at the start of a hold and creeps back fails).

The holding criteria: |``final_error_deg``| (at the segment's last sample) <=
``final_error_deg`` (0.1 deg); ``residual_tip_vibration_m`` (peak to peak of the true tip
deflection over the segment's last second, or the second after it settled when the next move
comes sooner) <= ``vibration_m`` (5 mm); ``hunting_swings_per_s`` (swings of the spool command
of at least 5 % of 2 x ``spool_max``, with hysteresis, from settling to the segment's end, less
1.5 s after each event: :func:`mjflex.metrics.segment_holding`) <= ``hunting_per_s`` (1 per
second); after every event on a settled boom (inside its pass band for 0.5 s before it), back
inside the 0.2 deg hold band for good within ``recovery_s`` (1.5 s) of the event (of a pulse's
end); an event followed by the next event or move sooner than that, and not back by then, is not
judged. The numbers are in :data:`LIMITS`. A run that could not be set up or run fails with its
error (unless infeasible).

Not judged any more: issue 13's "at most 3 significant spool reversals per second with sensor
noise" (the hunting count replaces it; the number is still reported) and the ``ei`` class (the
EI error is part of the mismatch).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

from mjflex.move_time import _segment_move_times, segment_move_times
from mjflex.robustness_cases import (
    CLASSES,
    DRAWN_CLASSES,
    Case,
    drawn_suite,
    suite,
    with_controller,
)
from mjflex.robustness_mismatch import MISMATCH, draw_truth
from mjflex.robustness_report import pass_rate, summarize, table
from mjflex.simulate import RunResult, RunSpec

__all__ = ["Case", "LIMITS", "CLASSES", "DRAWN_CLASSES", "MISMATCH", "suite", "drawn_suite",
           "draw_truth", "judge", "segment_move_times", "run_suite", "summarize", "table",
           "pass_rate", "with_controller"]

LIMITS = {
    "final_error_deg": 0.1,
    "settle_factor": 1.3,  # x min_move_time_s
    "settle_offset_s": 0.5,
    "paper_settle_floor_s": 1.5,
    "recovery_s": 1.5,  # back in the 0.2 deg hold band after an event on a settled boom
    "vibration_m": 0.005,  # residual tip vibration, peak to peak
    "hunting_per_s": 1.0,  # swings of the spool command while holding
}


def _guarded_move_times(spec: RunSpec) -> list[float | None] | None:
    try:
        return _segment_move_times(spec)
    except Exception:  # noqa: BLE001 - judged (and reported) by judge
        return None


def _limit(t_min: float, preset: str) -> float:
    limit = LIMITS["settle_factor"] * t_min + LIMITS["settle_offset_s"]
    return max(limit, LIMITS["paper_settle_floor_s"]) if preset == "paper" else limit


def _head(case: Case) -> dict[str, Any]:
    spec = case.spec
    return {"class": case.cls, "label": case.label, "preset": spec.preset,
            "controller": spec.controller, "drawn": case.draw is not None}


def _worst(values: list[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return max(vals, key=abs) if vals else None


def judge(case: Case, result: RunResult | str | None,
          move_times: list[float | None] | None = None) -> dict[str, Any]:
    """The case's verdict and the numbers behind it (see the module docstring).

    Parameters
    ----------
    case : Case
        The case (its spec sets the preset's settling floor, the moves and events judged).
    result : RunResult or str or None
        Its run, the text of the error that stopped it (the case then fails with it, unless
        infeasible), or None: not run (only for an infeasible case: it is judged infeasible
        without a run; a feasible one fails, "not run").
    move_times : list of float or None, optional
        :func:`segment_move_times` of the case (computed here if not given).

    Returns
    -------
    dict
        ``class``, ``label``, ``preset``, ``controller``, ``drawn``, ``verdict`` (``"pass"``,
        ``"fail"`` or ``"infeasible"``), ``pass`` (bool), ``feasible`` (bool), ``why`` (every
        failed criterion, ``"; "`` separated, empty on a pass; for an infeasible case which
        move cannot be made), ``min_move_time_s`` [s] (the first moving segment's, None for
        holds only or where it is null); for a run also ``status``, ``settling_time_s`` (the
        longest judged settling [s]), ``settle_ratio`` (the worst settling over its limit,
        inf if a judged move never settles), ``final_error_deg`` [deg], ``vibration_m`` [m],
        ``hunting_per_s`` [1/s], ``recovery_s`` [s] (the worst of each over the judged
        segments; recovery inf where not back), ``max_deviation_deg`` [deg],
        ``significant_reversals_per_s`` and ``spool_cmd_reversals_per_s`` [1/s] (reported,
        not judged) and ``segments``: per segment its ``kind`` (``move``, ``cut short``,
        ``hold``), ``min_move_time_s``, ``limit_s``, ``settling_time_s`` (the pass band's),
        ``final_error_deg``, ``vibration_m``, ``hunting_per_s`` and ``recovery_s``.

    Examples
    --------
    A synthetic run: one 30 deg move that settles in 1.2 s against a fully open time of 1 s
    (limit 1.8 s), but whose tip still rings 8 mm:

    >>> from mjflex.robustness import judge, suite
    >>> from mjflex.simulate import RunResult
    >>> case = suite("realistic")[0]
    >>> seg = {"step_deg": 30.0, "pass_settling_time_s": 1.2, "settling_time_s": 1.2,
    ...        "overshoot_pct": 0.0, "final_error_deg": 0.02, "pass_band_deg": 0.6,
    ...        "residual_tip_vibration_m": 0.008, "hunting_swings_per_s": 0.0, "events": []}
    >>> metrics = {"end_stop_time_s": 0.0, "status": "settled", "segments": [seg]}
    >>> v = judge(case, RunResult(case.spec, None, metrics), move_times=[1.0])
    >>> v["verdict"], v["why"], round(v["settle_ratio"], 3)
    ('fail', 'segment 0: residual tip vibration 8.0 mm > 5 mm', 0.667)
    >>> judge(case, None, move_times=[None])["verdict"]
    'infeasible'
    """
    spec = case.spec
    out = _head(case)
    timeline = spec.moves()
    moves = timeline.moves
    if move_times is None:
        try:
            move_times = segment_move_times(spec)
        except Exception as exc:  # noqa: BLE001 - a spec that cannot even be side-run
            move_times = [None] * len(moves)
            if result is None:
                result = f"{type(exc).__name__}: {exc}"
    steps = [moves[0].theta - spec.theta0] + [moves[i].theta - moves[i - 1].theta
                                              for i in range(1, len(moves))]
    moving = [t for t, s in zip(move_times, steps, strict=True) if s != 0.0]
    out["min_move_time_s"] = moving[0] if moving else None
    unreachable = [i for i, (t, s) in enumerate(zip(move_times, steps, strict=True))
                   if s != 0.0 and t is None]
    if unreachable:
        where = ", ".join(f"segment {i} ({math.degrees(moves[i].theta):.2f} deg)"
                          for i in unreachable)
        out.update(verdict="infeasible", feasible=False, why=f"the fully open valve never "
                   f"gets there: {where} (min_move_time_s null)")
        out["pass"] = False
        return out
    out["feasible"] = True
    if not isinstance(result, RunResult):
        out.update(verdict="fail", why=result if isinstance(result, str) else "not run")
        out["pass"] = False
        return out
    m = result.metrics
    why: list[str] = []
    if m["end_stop_time_s"] > 0.0:
        why.append(f"on an end stop {m['end_stop_time_s']:.2f} s")
    if m["status"] == "diverged" or m.get("failed"):
        why.append(f"stopped: {m.get('failure') or m['status']}")
    rows = []
    for i, seg in enumerate(m["segments"]):
        row = _judge_segment(i, seg, moves, move_times[i], spec.preset, why)
        rows.append(row)
    ratios = [r["ratio"] for r in rows if r.get("ratio") is not None]
    settles = [r["settling_time_s"] for r in rows if r["kind"] != "cut short"]
    recoveries = [x for r in rows for x in r["recovery_s"]]
    deviations = [s.get("max_deviation_deg") for s in m["segments"]]
    out.update({
        "verdict": "fail" if why else "pass", "pass": not why, "why": "; ".join(why),
        "status": m["status"],
        "settling_time_s": _worst([s for s in settles if s is not None]),
        "settle_ratio": max(ratios) if ratios else None,
        "final_error_deg": _worst([r["final_error_deg"] for r in rows]),
        "vibration_m": _worst([r["vibration_m"] for r in rows]),
        "hunting_per_s": _worst([r["hunting_per_s"] for r in rows]),
        "recovery_s": _worst(recoveries),
        "max_deviation_deg": _worst(deviations),
        "significant_reversals_per_s": m.get("significant_spool_cmd_reversals_per_s"),
        "spool_cmd_reversals_per_s": m.get("spool_cmd_reversals_per_s"),
        "segments": [{k: v for k, v in r.items() if k != "ratio"} for r in rows],
    })
    return out


def _judge_segment(i: int, seg: dict[str, Any], moves: tuple, t_min: float | None,
                   preset: str, why: list[str]) -> dict[str, Any]:
    """One segment's criteria (module docstring); failures appended to ``why``."""
    step = seg["step_deg"]
    last = i + 1 == len(moves)
    length = math.inf if last else moves[i + 1].at - moves[i].at
    limit = _limit(0.0 if step == 0.0 else t_min, preset) if t_min is not None else None
    kind = ("hold" if step == 0.0 else
            "cut short" if limit is not None and length < limit else "move")
    settle = seg["pass_settling_time_s"]
    row: dict[str, Any] = {"kind": kind, "min_move_time_s": t_min, "limit_s": limit,
                           "settling_time_s": settle, "final_error_deg": None,
                           "vibration_m": None, "hunting_per_s": None, "recovery_s": [],
                           "ratio": None}
    band = seg["pass_band_deg"]
    if kind == "cut short":
        over = seg["pass_overshoot_deg"]
        if over > band:
            why.append(f"segment {i} (cut short) overshoots {over:.2f} deg > its band "
                       f"{band:.2f} deg")
        return row
    if limit is not None:  # a move or a hold (t_min 0: 0.5 s, on paper 1.5 s)
        if settle is None:
            why.append(f"segment {i} never settles (limit {limit:.2f} s)")
            row["ratio"] = math.inf
        else:
            row["ratio"] = settle / limit
            if settle > limit:
                why.append(f"segment {i} settles in {settle:.2f} s > {limit:.2f} s")
    err = seg.get("final_error_deg")
    row["final_error_deg"] = err
    if err is not None and abs(err) > LIMITS["final_error_deg"]:
        why.append(f"segment {i}: final error {err:+.3f} deg")
    vib = seg.get("residual_tip_vibration_m")
    row["vibration_m"] = vib
    if vib is not None and vib > LIMITS["vibration_m"]:
        why.append(f"segment {i}: residual tip vibration {vib * 1e3:.1f} mm > "
                   f"{LIMITS['vibration_m'] * 1e3:g} mm")
    hunt = seg.get("hunting_swings_per_s")
    row["hunting_per_s"] = hunt
    if hunt is not None and hunt > LIMITS["hunting_per_s"]:
        why.append(f"segment {i}: hunting {hunt:.2f} swings/s > {LIMITS['hunting_per_s']:g}")
    for ev in seg.get("events", []):
        if not ev["on_settled"]:
            continue  # during the move: the settling limit covers it
        rec = ev["recovery_s"]
        if rec is None:
            if ev["window_s"] >= LIMITS["recovery_s"] - 2e-3:
                row["recovery_s"].append(math.inf)
                why.append(f"segment {i}: not back within 0.2 deg after the event at "
                           f"{ev['at_s']:g} s")
            continue
        row["recovery_s"].append(rec)
        if rec > LIMITS["recovery_s"]:
            why.append(f"segment {i}: back within 0.2 deg {rec:.2f} s after the event at "
                       f"{ev['at_s']:g} s > {LIMITS['recovery_s']:g} s")
    return row


def run_suite(cases: list[Case], workers: int = 1,
              progress: Callable[[int, Any], None] | None = None) -> list[dict[str, Any]]:
    """Judge every case: the infeasible ones without a run, the others run first (one batch per
    controller, :func:`mjflex.sweep.engines.run_many` on ``workers`` cores).

    Parameters
    ----------
    cases : list of Case
        The cases (:func:`suite`, :func:`drawn_suite`, :func:`with_controller`).
    workers : int
        Cores for the runs (:func:`mjflex.sweep.engines.run_many`; default 1: one after
        another in this thread).
    progress : callable, optional
        ``progress(index, result)`` as each run finishes (``index`` counts the runs, the
        infeasible cases are not run; ``result`` a :class:`~mjflex.simulate.RunResult` or the
        text of its error).

    Returns
    -------
    list of dict
        :func:`judge`'s verdict of each case, in the order of ``cases``; a case whose run
        raised fails with the error's text, the others still run.
    """
    from concurrent.futures import ThreadPoolExecutor

    from mjflex.sweep.engines import run_many
    from mjflex.sweep.points import run_guarded

    # the side runs first, on threads (the physics releases the GIL: 2 threads take half the
    # time of one, measured), each case's feasibility known before anything runs
    with warnings.catch_warnings(), ThreadPoolExecutor(max(1, workers)) as pool:
        warnings.simplefilter("ignore", RuntimeWarning)
        times = list(pool.map(_guarded_move_times, [c.spec for c in cases]))
    todo = [i for i, t in enumerate(times)
            if t is None or all(x is not None for x in t)]
    results: list[Any] = [None] * len(cases)
    done = 0
    # one batch per controller: a batch of compiled laws runs whole on threads, one that mixes
    # in a Python law runs in lockstep on the Python tick (measured: crane 4.8 s + pid 16 s
    # apart, 34 s together, for 10 realistic cases)
    for controller in dict.fromkeys(cases[i].spec.controller for i in todo):
        group = [i for i in todo if cases[i].spec.controller == controller]

        def on_result(j: int, r: Any, group: list[int] = group, offset: int = done) -> None:
            if progress is not None:
                progress(offset + j, r)

        ran = run_many([cases[i].spec for i in group], workers=workers, fn=run_guarded,
                       on_result=on_result)
        for i, r in zip(group, ran, strict=True):
            results[i] = r
        done += len(group)
    return [judge(c, r, t) for c, r, t in zip(cases, results, times, strict=True)]

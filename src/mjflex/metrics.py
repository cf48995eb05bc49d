"""Metrics of the output contract (DESIGN.md, 'Metric definitions').

All thresholds are keywords with DESIGN's defaults. The settling time is ``None`` (JSON null)
for a run that never settles or stopped early; the other metrics of a run that stopped early
describe the trajectory up to where it stopped (``failed`` and ``failure`` say so).

Which spool a metric measures: ``peak_spool_m`` and ``spool_reversals_per_s`` (DESIGN's names)
the valve's actual spool, the ``spool`` column; ``peak_spool_cmd_m``,
``spool_cmd_reversals_per_s`` and ``significant_spool_cmd_reversals_per_s`` the controller's
command, ``spool_cmd`` (what chatter is: on an ideal valve the two differ by one tick).

What the seeded stress suite judges (DESIGN "Honest robustness", :mod:`mjflex.robustness`) is
reported per segment without a verdict: the pass band max(2 % of the step, 0.2 deg)
(``pass_band_deg``) and the settling into it before any event on a settled boom
(``pass_settling_time_s``), the recovery after each event (``events``), whether the next move
cut the segment short (``cut_short``: it then counts as settled for ``status``), the hunting of
the spool command while holding and the residual tip vibration (:func:`segment_holding`).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from mjflex.rollout import Trajectory

__all__ = ["settling_time", "overshoot_pct", "spool_reversals", "residual_vibration",
           "segment_band", "pass_band", "segment_metrics", "segment_holding",
           "hysteresis_swings", "run_status", "compute_metrics", "STATUSES", "HOLD_BAND",
           "FIRST_SETTLED_DWELL", "SIGNIFICANT_REVERSAL", "HUNT_FRACTION", "EVENT_QUIET_S"]

STATUSES = ("diverged", "end_stop", "not_settled", "settled")  # first match wins
HOLD_BAND = math.radians(0.2)  # rad: the band of a hold (a segment with no step), DESIGN
FIRST_SETTLED_DWELL = 0.5  # s inside the band that count as "first settled"
SIGNIFICANT_REVERSAL = 0.1  # of the peak spool: an increment that counts as a real reversal


def segment_band(step: float, band: float = 0.02) -> float:
    """Half-width [rad] of a segment's settling band: ``band``·|step|, and for a hold (no
    step) max(``band``·|step|, :data:`HOLD_BAND`) (DESIGN, "CSV and JSON additions")."""
    tol = band * abs(step)
    return max(tol, HOLD_BAND) if step == 0.0 else tol


def pass_band(step: float, band: float = 0.02) -> float:
    """Half-width [rad] of the band a segment is judged in by the stress suite (DESIGN "Honest
    robustness"): max(``band``·|step|, :data:`HOLD_BAND`), for a move and a hold alike (a 2 %
    band of a 2.5 deg move, 0.05 deg, is below what a crane's sensors resolve)."""
    return max(band * abs(step), HOLD_BAND)


def settling_time(t: np.ndarray, theta: np.ndarray, theta0: float, theta_final: float,
                  band: float = 0.02) -> float | None:
    """First time after which |θ − θ_final| stays within ``band``·|θ_final − θ0| to the end.

    ``None`` if the last sample is outside the band (never settled within the run). A hold
    (θ_final = θ0) has no step to scale the band: it uses :data:`HOLD_BAND` instead.
    """
    tol = segment_band(theta_final - theta0, band)
    outside = np.abs(theta - theta_final) > tol
    if outside[-1]:
        return None
    idx = np.flatnonzero(outside)
    return float(t[0] if idx.size == 0 else t[idx[-1] + 1])


def overshoot_pct(theta: np.ndarray, theta0: float, theta_final: float) -> float:
    """max over the run of (θ − θ_final)·sign(step) as % of |step|, floored at 0."""
    step = theta_final - theta0
    if step == 0.0:
        return 0.0
    return max(0.0, float(np.max((theta - theta_final) * math.copysign(1.0, step)))
               / abs(step) * 100.0)


def spool_reversals(spool: np.ndarray, duration: float, threshold: float = 1e-3) -> float:
    """Sign changes of the spool's tick-to-tick increments per second.

    Increments smaller than ``threshold`` × peak |spool| are ignored (quantisation-level noise).
    """
    peak = float(np.max(np.abs(spool))) if spool.size else 0.0
    if peak == 0.0 or spool.size < 3:
        return 0.0
    inc = np.diff(spool)
    signs = np.sign(inc[np.abs(inc) >= threshold * peak])
    return float(np.count_nonzero(signs[1:] != signs[:-1])) / duration


def residual_vibration(t: np.ndarray, w: np.ndarray, window: float = 1.0) -> float:
    """Peak-to-peak of the tip deflection over the last ``window`` seconds of the run."""
    last = w[t >= t[-1] - window]
    return float(np.max(last) - np.min(last))


BOOKS_TOLERANCE = 0.005  # |residual| / largest term the energy books close within (issue 21)
HUNT_FRACTION = 0.05  # a hunting swing: 5 % of the full travel 2 x spool_max (DESIGN)
EVENT_QUIET_S = 1.5  # the seconds after an event the hunting count leaves out (DESIGN)


def hysteresis_swings(x: np.ndarray, threshold: float) -> int:
    """Reversals of ``x`` counted with hysteresis: a turning point counts once ``x`` has come
    back from it by at least ``threshold`` (DESIGN "Honest robustness": a swing of the spool
    command across the overlap counts, noise below the threshold does not)."""
    if x.size < 2 or not threshold > 0.0:
        return 0
    count, direction, extreme = 0, 0, float(x[0])
    for v in x[1:].tolist():
        if direction == 0:
            if abs(v - extreme) >= threshold:
                direction = 1 if v > extreme else -1
                extreme = v
        elif direction > 0:
            if v > extreme:
                extreme = v
            elif extreme - v >= threshold:
                count, direction, extreme = count + 1, -1, v
        else:
            if v < extreme:
                extreme = v
            elif v - extreme >= threshold:
                count, direction, extreme = count + 1, 1, v
    return count


def segment_holding(segments: list[dict[str, Any]], t: np.ndarray, command: np.ndarray,
                    tip: np.ndarray, spool_max: float, events: list[float],
                    window: float = 1.0) -> None:
    """Add to each segment of :func:`segment_metrics` (in place) what the seeded suite of issue
    22 judges, reported here without a verdict.

    ``hunting_swings_per_s``: the swings of the spool ``command`` of at least
    :data:`HUNT_FRACTION` of 2 ``spool_max`` (:func:`hysteresis_swings`) per second from the
    segment's settling to its end, less :data:`EVENT_QUIET_S` after each of the ``events``
    [s] (``None`` if it never settled or nothing is left). ``residual_tip_vibration_m``: the
    peak-to-peak of the ``tip`` deflection over the segment's last ``window`` seconds, or over
    the ``window`` seconds after it settled when the next move comes sooner than that (DESIGN
    "Honest robustness"). The settling is the segment's ``pass_settling_time_s`` (the pass
    band's).
    """
    threshold = HUNT_FRACTION * 2.0 * spool_max
    for i, seg in enumerate(segments):
        start = seg["start_s"]
        last = i + 1 == len(segments)
        end = math.inf if last else segments[i + 1]["start_s"]
        inside = (t >= start - 1e-12) & (t < end - 1e-12)
        ts = t[inside]
        seg["residual_tip_vibration_m"] = None
        seg["hunting_swings_per_s"] = None
        if ts.size == 0:
            continue
        settle = seg["pass_settling_time_s"]
        settled_at = None if settle is None else start + settle
        if not last and settled_at is not None and end - settled_at < window:
            vib = (t >= settled_at - 1e-12) & (t < settled_at + window - 1e-12)
        else:
            vib = inside & (t >= ts[-1] - window)
        seg["residual_tip_vibration_m"] = float(np.max(tip[vib]) - np.min(tip[vib]))
        if settled_at is None:
            continue
        kept = inside & (t >= settled_at - 1e-12)
        for at in events:
            kept &= ~((t >= at - 1e-12) & (t < at + EVENT_QUIET_S))
        idx = np.flatnonzero(kept)
        if idx.size < 2:
            continue
        pieces = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        swings = sum(hysteresis_swings(command[p], threshold) for p in pieces)
        span = sum(float(t[p[-1]] - t[p[0]]) for p in pieces)
        if span > 0.0:
            seg["hunting_swings_per_s"] = swings / span


def _last_entry(ts: np.ndarray, inside: np.ndarray) -> float | None:
    """The time from which ``inside`` holds to the last sample (the first sample's time if it
    always holds); None if the last sample is outside (or there is none)."""
    if ts.size == 0 or not inside[-1]:
        return None
    out = np.flatnonzero(~inside)
    return float(ts[0] if out.size == 0 else ts[out[-1] + 1])


def _segment_events(ts: np.ndarray, th: np.ndarray, target: float, tol: float,
                    start: float, end: float, events: list[tuple[float, float]]
                    ) -> tuple[list[dict[str, Any]], float | None]:
    """The ``events`` [(start, end) s] that act in [``start``, ``end``), each with whether it
    came on a settled boom and its recovery (see :func:`segment_metrics`), and the time of the
    first one on a settled boom (None if none did)."""
    mine = [(a, b) for a, b in events if start - 1e-12 <= a < end - 1e-12]
    inside = np.abs(th - target) <= tol
    hold = np.abs(th - target) <= HOLD_BAND
    out, first_settled = [], None
    for k, (at, stop) in enumerate(mine):
        before = (ts >= max(start, at - FIRST_SETTLED_DWELL) - 1e-12) & (ts < at - 1e-12)
        settled = bool(np.any(before)) and bool(np.all(inside[before]))
        if settled and first_settled is None:
            first_settled = at
        ref = max(at, stop)
        w_end = mine[k + 1][0] if k + 1 < len(mine) else end
        sel = (ts >= ref - 1e-12) & (ts < w_end - 1e-12)
        back = _last_entry(ts[sel], hold[sel])
        out.append({"at_s": float(at), "end_s": float(ref), "on_settled": settled,
                    "recovery_s": None if back is None else max(0.0, back - ref - 1e-9),
                    "window_s": max(0.0, float(min(w_end, ts[-1]) - ref))})
    return out, first_settled


def segment_metrics(t: np.ndarray, theta: np.ndarray, theta0: float,
                    moves: list[tuple[float, float]], *, ended: bool = True,
                    band: float = 0.02, events: list[tuple[float, float]] = ()
                    ) -> list[dict[str, Any]]:
    """Per-segment metrics of a run through ``moves`` = [(start time [s], target [rad]), ...].

    Segment i runs from its start to the next one's (the last to the end of the samples); its
    step is its target minus the previous target (θ0 for the first). For each: ``start_s``,
    ``target_deg``, ``step_deg``, ``band_deg`` (:func:`segment_band`), ``settling_time_s``
    (from the segment's start, as :func:`settling_time` within the segment; ``None`` if it
    ends outside its band or the run stopped in it, ``ended=False``), ``overshoot_pct`` (of the
    step; 0 for a hold), ``final_error_deg`` (at the segment's last sample) and
    ``max_deviation_deg``: the largest |θ − target| after the segment first settled (first
    stayed inside its band for :data:`FIRST_SETTLED_DWELL` s, or to its end), ``None`` if it
    never did.

    What the stress suite judges (DESIGN "Honest robustness"), with no verdict: ``cut_short``
    (the next move began while the segment was outside its band: it counts as settled for
    :func:`run_status`), ``pass_band_deg`` (:func:`pass_band`), ``pass_settling_time_s`` (the
    settling into the pass band before the first event on a settled boom, to the segment's
    end if none; ``None`` if outside it there or the run stopped in it),
    ``pass_overshoot_deg`` (how far the boom went past the target in the direction from where
    the segment found it [deg]: a segment that begins beyond its target, the previous one cut
    short, does not overshoot by being there; 0 for a hold) and ``events``: one
    entry per event of ``events`` [(start, end) s: a pulse's end, else its start] that starts
    in the segment, with ``at_s``, ``end_s``, ``on_settled`` (the boom was inside the pass
    band for the :data:`FIRST_SETTLED_DWELL` before it, or since the segment's start),
    ``recovery_s`` (from ``end_s`` to being back inside the 0.2 deg :data:`HOLD_BAND` for good
    until the next event or the segment's end; 0 if it never left, ``None`` if it is not back
    by then) and ``window_s`` (how long that was).
    """
    out = []
    prev = theta0
    for i, (start, target) in enumerate(moves):
        end = moves[i + 1][0] if i + 1 < len(moves) else math.inf
        sel = (t >= start - 1e-12) & (t < end - 1e-12) if i + 1 < len(moves) else t >= start - 1e-12
        ts, th = t[sel], theta[sel]
        step = target - prev
        tol = segment_band(step, band)
        ptol = pass_band(step, band)
        rec: dict[str, Any] = {"start_s": float(start), "target_deg": math.degrees(target),
                               "step_deg": math.degrees(step), "band_deg": math.degrees(tol),
                               "settling_time_s": None, "overshoot_pct": 0.0,
                               "final_error_deg": None, "max_deviation_deg": None,
                               "cut_short": False, "pass_band_deg": math.degrees(ptol),
                               "pass_settling_time_s": None, "pass_overshoot_deg": 0.0,
                               "events": []}
        if ts.size:
            inside = np.abs(th - target) <= tol
            last_out = np.flatnonzero(~inside)
            settled = bool(inside[-1]) and (ended or i + 1 < len(moves))
            if settled:
                rec["settling_time_s"] = float(
                    (ts[0] if last_out.size == 0 else ts[last_out[-1] + 1]) - start)
            reached_next = i + 1 < len(moves) and bool(np.any(t >= end - 1e-12))
            rec["cut_short"] = reached_next and not settled
            rec["overshoot_pct"] = overshoot_pct(th, prev, target) if step != 0.0 else 0.0
            toward = math.copysign(1.0, target - float(th[0])) if th[0] != target else 0.0
            rec["pass_overshoot_deg"] = math.degrees(
                max(0.0, float(np.max((th - target) * toward)))) if step != 0.0 else 0.0
            rec["final_error_deg"] = math.degrees(float(th[-1]) - target)
            first = _first_settled(ts, inside, FIRST_SETTLED_DWELL)
            if first is not None:
                rec["max_deviation_deg"] = math.degrees(float(np.max(np.abs(th[first:] - target))))
            rec["events"], cut = _segment_events(ts, th, target, ptol, start, end, list(events))
            if ended or i + 1 < len(moves):
                before = ts < cut - 1e-12 if cut is not None else np.ones(ts.size, bool)
                entry = _last_entry(ts[before], np.abs(th[before] - target) <= ptol)
                rec["pass_settling_time_s"] = None if entry is None else entry - start
        out.append(rec)
        prev = target
    return out


def _first_settled(t: np.ndarray, inside: np.ndarray, dwell: float) -> int | None:
    """Index of the first sample from which θ stays inside for ``dwell`` s (or to the end)."""
    run_start = None
    for j in range(inside.size):
        if inside[j]:
            if run_start is None:
                run_start = j
            if t[j] - t[run_start] >= dwell - 1e-12:
                return run_start
        else:
            run_start = None
    return run_start


def run_status(failure_kind: str | None, segments: list[dict[str, Any]],
               end_stop_time: float) -> str:
    """:data:`STATUSES`, judged on the plant's true state, first match wins: ``diverged``
    (the simulation blew up), ``end_stop`` (the cylinder touched a stroke end), ``not_settled``
    (a segment never settled, or the run ended outside its band), ``settled``. A segment cut
    short by the next move (``cut_short``: outside its band when the next move began) counts
    as settled (DESIGN "Honest robustness"): whether it had the time to settle is the stress
    suite's to judge, against its own ``min_move_time_s``."""
    if failure_kind == "diverged":
        return "diverged"
    if failure_kind == "end_stop" or end_stop_time > 0.0:
        return "end_stop"
    if any(s["settling_time_s"] is None and not s.get("cut_short", False) for s in segments):
        return "not_settled"
    return "settled"


def check_books(energy: dict[str, Any] | None) -> None:
    """Warn (a RuntimeWarning, in the run's ``warnings``) when the energy books miss more than
    :data:`BOOKS_TOLERANCE` of their largest term: the integration then did not conserve what
    the plant's equations do (a step too coarse for the hydraulics), whatever the status says."""
    if energy is None or not energy.get("residual_rel", 0.0) > BOOKS_TOLERANCE:
        return
    warnings.warn(f"the energy books do not close: residual {energy['residual_rel']:.2%} of the "
                  f"largest term (more than {BOOKS_TOLERANCE:.1%}): the physics step may be too "
                  "coarse for the hydraulics (try a smaller timestep)", RuntimeWarning,
                  stacklevel=2)


def compute_metrics(traj: Trajectory) -> dict[str, Any]:
    """Every metric of the ``simulate --json`` contract for one trajectory.

    ``settling_time_s`` and ``overshoot_pct`` are the first segment's (for a single move,
    the run's, as in the first stage); ``final_error_deg`` is against the last target.
    """
    t, th = traj.t, traj.theta
    failed = traj.failure is not None
    p = np.concatenate([traj.p1, traj.p2])
    timeline = traj.timeline
    moves = ([(m.at, m.theta) for m in timeline.moves] if timeline is not None
             else [(0.0, traj.theta_final)])
    spans = [(e.at, e.end if math.isfinite(getattr(e, "end", math.inf)) else e.at)
             for e in (timeline.events if timeline is not None else ())]
    segments = segment_metrics(t, th, traj.theta0, moves, ended=not failed, events=spans)
    check_books(traj.meta.get("energy"))
    events = sorted({x for span in spans for x in span})  # a pulse's start and its end
    segment_holding(segments, t, traj.extra.get("spool_cmd", traj.spool), traj.tip_deflection,
                    float(traj.params.get("spool_max", 1e-3)), events)
    end_stop_time = float(traj.meta.get("end_stop_time_s", 0.0))
    status = run_status(traj.meta.get("failure_kind"), segments, end_stop_time)
    first_end = moves[1][0] if len(moves) > 1 else math.inf
    command = traj.extra.get("spool_cmd", traj.spool)
    span = max(float(t[-1] - t[0]), 1e-12)
    first = t < first_end - 1e-12
    return {
        "status": status,
        "settling_time_s": None if failed else (
            settling_time(t, th, traj.theta0, traj.theta_final) if len(moves) == 1
            else segments[0]["settling_time_s"]),
        "overshoot_pct": overshoot_pct(th[first], traj.theta0, traj.theta_final),
        "final_error_deg": math.degrees(float(th[-1]) - moves[-1][1]),
        "peak_tip_deflection_m": float(np.max(np.abs(traj.tip_deflection))),
        "residual_vibration_m": residual_vibration(t, traj.tip_deflection),
        "peak_torque_nm": float(np.max(np.abs(traj.torque))),
        # the valve's actual spool (the ``spool`` column), then the controller's command
        "peak_spool_m": float(np.max(np.abs(traj.spool))),
        "peak_spool_cmd_m": float(np.max(np.abs(command))),
        "spool_reversals_per_s": spool_reversals(traj.spool, span),
        # reversals of the command (what the controller does: chatter), then the same counting
        # only increments of at least 10 % of the peak command (chatter that moves the valve,
        # not noise-level wiggles)
        "spool_cmd_reversals_per_s": spool_reversals(command, span),
        "significant_spool_cmd_reversals_per_s": spool_reversals(
            command, span, threshold=SIGNIFICANT_REVERSAL),
        "min_pressure_pa": float(np.min(p)),
        "max_pressure_pa": float(np.max(p)),
        "cavitation_time_s": traj.cavitation_time_s,
        "steps": traj.steps,
        "wall_time_s": traj.wall_time_s,
        "end_stop_time_s": end_stop_time,
        # the energy the end stops absorbed [J] (what the piston driven into them put there)
        "end_stop_energy_j": float(traj.meta.get("end_stop_energy_j", 0.0)),
        "root_moment_max_nm": (float(np.nanmax(np.abs(traj.extra["root_moment"])))
                               if "root_moment" in traj.extra else None),
        # what the valve drew from the supply line (P_s Q_s) [J]; the pump's books are "energy"
        "hydraulic_energy_j": float(traj.meta.get("hydraulic_energy_j", 0.0)),
        # DESIGN's energy books (mjflex.plants.books), None where the plant keeps none
        "energy": traj.meta.get("energy"),
        "segments": segments,
        "failed": failed,
        "failure": traj.failure,
    }

"""Per-segment metrics (metrics.segment_metrics and compute_metrics' ``segments``) against
values computed by hand on synthetic trajectories: closed-form signals sampled every 1 ms, so
an expected value is exact or within one sample (1 ms) of the continuous answer.

The timeline of the main case, θ0 = 0, moves (0 s, 1 rad), (2 s, 0.5 rad), (4 s, 0.5 rad):

- segment A, [0, 2) s, step +1 rad, band 0.02 rad: 1 − e^{−t/τ} (τ = 0.1 s) plus a bump
  0.05 sin²(π (t − 1.2)/0.2) on [1.2, 1.4] s that leaves the band and comes back. It first
  enters the band at τ ln 50 = 0.3912 s and stays 0.9 s (first settled: the dwell is 0.5 s), so
  its largest deviation after first settling is the bump's 0.05 rad, while its settling time
  is the bump's return, 1.4 − 0.2 asin(√0.4)/π = 1.3564 s;
- segment B, [2, 4) s, step −0.5 rad, band 0.01 rad: 0.5 + 0.02 cos(10π (t − 2)), inside its
  band only in 1/30 s stretches and outside at its end: never settles, no max deviation,
  overshoot 0.02/0.5 = 4 % (cos = −1 at t = 2.1 s is sampled);
- segment C, the last, [4, 6) s, a hold (step 0: the 0.2° hold band): 0.5 + 0.01 e^{−(t−4)/0.2},
  inside from 0.2 ln(0.01/0.2°) = 0.2105 s on, to the end of the samples.
"""

import math

import numpy as np
import pytest

from mjflex.metrics import (
    FIRST_SETTLED_DWELL,
    HOLD_BAND,
    compute_metrics,
    run_status,
    segment_metrics,
)
from mjflex.rollout import Trajectory
from mjflex.timeline import Move, Timeline

DT = 1e-3
TAU, BUMP = 0.1, 0.05
MOVES = [(0.0, 1.0), (2.0, 0.5), (4.0, 0.5)]
deg = math.degrees


def _first_sample_at_or_after(t_cont: float) -> float:
    """The first sample time >= a continuous instant (samples every DT from 0)."""
    return math.ceil(t_cont / DT - 1e-9) * DT


def _three_segments():
    t = np.arange(6000) * DT
    th = np.empty_like(t)
    a, b, c = t < 2.0 - 1e-12, (t >= 2.0 - 1e-12) & (t < 4.0 - 1e-12), t >= 4.0 - 1e-12
    bump = np.where((t >= 1.2) & (t <= 1.4), BUMP * np.sin(math.pi * (t - 1.2) / 0.2) ** 2, 0.0)
    th[a] = (1.0 - np.exp(-t / TAU) + bump)[a]
    th[b] = 0.5 + 0.02 * np.cos(10 * math.pi * (t[b] - 2.0))
    th[c] = 0.5 + 0.01 * np.exp(-(t[c] - 4.0) / 0.2)
    return t, th


@pytest.fixture(scope="module")
def segments():
    t, th = _three_segments()
    return segment_metrics(t, th, 0.0, MOVES)


def test_each_segment_has_its_start_target_step_and_band(segments):
    assert [s["start_s"] for s in segments] == [0.0, 2.0, 4.0]
    assert [s["target_deg"] for s in segments] == [deg(1.0), deg(0.5), deg(0.5)]
    # the step is the target minus the previous target (θ0 for the first)
    assert [s["step_deg"] for s in segments] == [deg(1.0), deg(-0.5), 0.0]
    assert segments[0]["band_deg"] == pytest.approx(deg(0.02), rel=1e-12)
    assert segments[1]["band_deg"] == pytest.approx(deg(0.01), rel=1e-12)
    assert segments[2]["band_deg"] == pytest.approx(0.2, rel=1e-12)  # the hold band
    assert HOLD_BAND == pytest.approx(math.radians(0.2), rel=1e-15)


def test_a_segment_that_leaves_its_band_settles_at_its_last_return(segments):
    a = segments[0]
    back = 1.4 - 0.2 * math.asin(math.sqrt(0.4)) / math.pi  # 0.05 sin² = 0.02, going down
    # the first sample inside after the bump (the e^{-t/τ} term, 1e-6 rad there, shifts the
    # crossing by ~2e-6 s)
    assert a["settling_time_s"] == pytest.approx(_first_sample_at_or_after(back), abs=1e-9)
    assert a["overshoot_pct"] == pytest.approx(100 * (BUMP - math.exp(-1.3 / TAU)), rel=1e-9)
    assert a["final_error_deg"] == pytest.approx(deg(-math.exp(-1.999 / TAU)), rel=1e-9)


def test_max_deviation_counts_from_the_first_settling_not_from_the_settling_time(segments):
    # First settled at the band entry (0.392 s, inside for 0.89 s >= the 0.5 s dwell): the
    # bump's 0.05 rad counts. From the settling time on (1.357 s) it would be ~0.02 rad, over
    # the whole segment 1 rad.
    assert FIRST_SETTLED_DWELL == 0.5
    peak = BUMP - math.exp(-1.3 / TAU)  # at t = 1.3 s, a sample
    assert segments[0]["max_deviation_deg"] == pytest.approx(deg(peak), rel=1e-9)


def test_a_segment_that_never_settles(segments):
    b = segments[1]
    assert b["settling_time_s"] is None and b["max_deviation_deg"] is None
    assert b["overshoot_pct"] == pytest.approx(4.0, rel=1e-9)  # downward step: below target
    assert b["final_error_deg"] == pytest.approx(
        deg(0.02 * math.cos(10 * math.pi * (3.999 - 2.0))), rel=1e-9)


def test_the_last_segment_runs_to_the_end_of_the_samples(segments):
    c = segments[2]
    enter = 0.2 * math.log(0.01 / HOLD_BAND)  # 0.2105 s after its start
    k = _first_sample_at_or_after(enter)
    assert c["settling_time_s"] == pytest.approx(k, abs=1e-9)
    assert c["overshoot_pct"] == 0.0  # a hold has no step to overshoot
    assert c["max_deviation_deg"] == pytest.approx(deg(0.01 * math.exp(-k / 0.2)), rel=1e-9)
    assert c["max_deviation_deg"] <= 0.2  # inside the hold band from there on
    # its last sample is the run's (5.999 s), not the end of a window
    assert c["final_error_deg"] == pytest.approx(deg(0.01 * math.exp(-1.999 / 0.2)), rel=1e-9)


def test_a_run_that_stopped_in_its_last_segment_leaves_only_that_one_unsettled():
    t, th = _three_segments()
    segs = segment_metrics(t, th, 0.0, MOVES, ended=False)
    assert segs[0]["settling_time_s"] is not None  # earlier segments ended at the next move
    assert segs[2]["settling_time_s"] is None
    assert segs[2]["max_deviation_deg"] is not None  # it did first settle before the stop
    assert run_status(None, segs, 0.0) == "not_settled"


def test_first_settling_needs_the_dwell_or_the_end_of_the_segment():
    # θ0 = 0 -> 1 rad (band 0.02): inside 0.4 s (too short), dips 0.1 rad, then inside from
    # 1.0 s on: first settled at 1.0 s, so the dip before it does not count
    t = np.arange(3000) * DT
    th = np.select([t < 0.5, t < 0.9, t < 1.0, t < 1.7], [0.0, 1.0, 0.9, 1.01], 0.995)
    seg = segment_metrics(t, th, 0.0, [(0.0, 1.0)])[0]
    assert seg["settling_time_s"] == pytest.approx(1.0, abs=1e-9)
    assert seg["max_deviation_deg"] == pytest.approx(deg(0.01), rel=1e-9)
    # inside only for the last 0.2 s (shorter than the dwell, but to the end): first settled
    late = np.where(t < 2.8, 0.0, 1.0)
    seg = segment_metrics(t, late, 0.0, [(0.0, 1.0)])[0]
    assert seg["settling_time_s"] == pytest.approx(2.8, abs=1e-9)
    assert seg["max_deviation_deg"] == 0.0


def test_compute_metrics_reports_the_segments_of_a_multi_move_trajectory():
    t, th = _three_segments()
    zeros = np.zeros_like(t)
    signals = {"t": t, "theta": th, "theta_dot": zeros, "q1": zeros, "q1_dot": zeros,
               "tip_deflection": zeros, "spool": zeros, "p1": zeros + 1e7, "p2": zeros + 2e7,
               "torque": zeros}
    timeline = Timeline(tuple(Move(at, theta) for at, theta in MOVES))
    traj = Trajectory(signals=signals, extra={}, theta0=0.0, theta_final=1.0, duration=6.0,
                      plant="synthetic", controller="none", gains={}, params={}, steps=0,
                      wall_time_s=0.0, cavitation_time_s=0.0, timeline=timeline)
    m = compute_metrics(traj)
    added = ("hunting_swings_per_s", "residual_tip_vibration_m")  # segment_holding's
    assert [{k: v for k, v in seg.items() if k not in added} for seg in m["segments"]] == (
        segment_metrics(t, th, 0.0, MOVES))
    assert all(seg["residual_tip_vibration_m"] == 0.0 for seg in m["segments"])
    assert len(m["segments"]) == 3
    # the headline settling and overshoot are the first segment's, the final error the run's
    # last sample against the last target
    assert m["settling_time_s"] == m["segments"][0]["settling_time_s"]
    assert m["overshoot_pct"] == pytest.approx(100 * (BUMP - math.exp(-1.3 / TAU)), rel=1e-9)
    assert m["final_error_deg"] == pytest.approx(deg(0.01 * math.exp(-1.999 / 0.2)), rel=1e-9)
    # segment B never settled, but the next move cut it short: it counts as settled for the
    # status (DESIGN "Honest robustness"; whether it had the time is the suite's to judge)
    assert [seg["cut_short"] for seg in m["segments"]] == [False, True, False]
    assert m["status"] == "settled"


def test_swings_count_with_hysteresis():
    from mjflex.metrics import hysteresis_swings

    t = np.linspace(0.0, 1.0, 1001)
    # 4 Hz across ±0.12 mm from a peak: 7 turning points inside the second, each confirmed
    # once the signal comes back by the 0.1 mm threshold (the start is no turning point, the
    # last peak at 1 s is never come back from)
    x = 0.12e-3 * np.cos(2 * np.pi * 4 * t)
    assert hysteresis_swings(x, 0.1e-3) == 7
    # the same swing below the threshold is noise: none; a monotone ramp: none
    assert hysteresis_swings(0.04e-3 * np.sin(2 * np.pi * 4 * t), 0.1e-3) == 0
    assert hysteresis_swings(t * 1e-3, 0.1e-3) == 0
    assert hysteresis_swings(np.array([0.0]), 0.1e-3) == 0


def test_hunting_is_counted_from_settling_and_not_after_events():
    from mjflex.metrics import EVENT_QUIET_S, segment_holding

    t = np.arange(0.0, 10.0, 1e-3)
    # a 2 Hz square wave of ±0.12 mm from 2 s, its edges between samples
    command = np.where(t >= 2.0, 0.12e-3 * np.sign(np.sin(2 * np.pi * 2 * t + 0.3)), 0.0)
    tip = 1e-3 * np.sin(2 * np.pi * 3 * t)
    seg = {"start_s": 0.0, "settling_time_s": 1.0, "pass_settling_time_s": 1.0}
    segment_holding([seg], t, command, tip, 1e-3, events=[])
    # 2 Hz square wave of ±0.12 mm (above 5 % of 2 mm) from 2 s: 4 swings a second over the 8 of
    # the 9 s counted
    assert seg["hunting_swings_per_s"] == pytest.approx(4 * 8 / 9, rel=0.02)
    assert seg["residual_tip_vibration_m"] == pytest.approx(2e-3, rel=1e-3)
    quiet = {"start_s": 0.0, "settling_time_s": 1.0, "pass_settling_time_s": 1.0}
    segment_holding([quiet], t, command, tip, 1e-3, events=[2.0, 5.0])
    # what is left: [1, 2) (no swing), [3.5, 5) and [6.5, 10); in each piece the first edge
    # sets the direction and every later edge is a swing
    pieces = [(1.0, 2.0), (2.0 + EVENT_QUIET_S, 5.0), (5.0 + EVENT_QUIET_S, 10.0)]
    swings = span = 0.0
    for a, b in pieces:
        part = command[(t >= a) & (t < b)]
        edges = np.count_nonzero(np.diff(part) != 0)
        swings += max(edges - 1, 0)
        span += b - a - 1e-3
    assert quiet["hunting_swings_per_s"] == pytest.approx(swings / span, rel=1e-3)
    assert quiet["hunting_swings_per_s"] < seg["hunting_swings_per_s"]
    never = {"start_s": 0.0, "settling_time_s": None, "pass_settling_time_s": None}
    segment_holding([never], t, command, tip, 1e-3, events=[])
    assert never["hunting_swings_per_s"] is None


def test_every_segment_carries_its_own_fully_open_move_time():
    # DESIGN: segments[*].min_move_time_s, from rest at the previous target with the payload
    # then in force; the first is the run's own
    from mjflex.move_time import fully_open_move_time
    from mjflex.presets import preset_params
    from mjflex.simulate import RunSpec, run
    from mjflex.timeline import Move, PayloadChange, Timeline

    p = preset_params("realistic")
    timeline = Timeline((Move(0.0, math.radians(40)), Move(1.5, math.radians(35))),
                        (PayloadChange(1.0, 100.0),))
    spec = RunSpec(params=p, controller="crane", theta0=math.radians(30),
                   theta_final=math.radians(40), duration=3.0, timeline=timeline,
                   preset="realistic")
    m = run(spec).metrics
    first, second = (s["min_move_time_s"] for s in m["segments"])
    assert first == m["min_move_time_s"]
    assert second == fully_open_move_time(p.replace(payload=100.0), "mujoco",
                                          math.radians(40), math.radians(35), 3.0)
    assert second != fully_open_move_time(p, "mujoco", math.radians(40), math.radians(35), 3.0)

"""The seeded stress suite (issue 22, deliverable 2; DESIGN "Honest robustness"): drawn cases,
mismatch, the per-segment criteria on synthetic metrics and trajectories, and ``mjflex
robustness``'s exit status. Fast: no MuJoCo run (the CLI runs go on the analytic plant)."""

import doctest
import json
import math

import numpy as np
import pytest

import mjflex.robustness as rb
from mjflex.cli import main
from mjflex.metrics import HOLD_BAND, pass_band, run_status, segment_metrics
from mjflex.params import UNCERTAIN, Params
from mjflex.presets import preset_params
from mjflex.robustness import (
    DRAWN_CLASSES,
    LIMITS,
    MISMATCH,
    Case,
    draw_truth,
    drawn_suite,
    judge,
    pass_rate,
    summarize,
)
from mjflex.simulate import RunResult, RunSpec, run
from mjflex.timeline import Move, PayloadChange, Timeline, TipForce

PRESETS = ("paper", "realistic", "mobile")


def _key(case: Case):
    return case.cls, case.label, case.spec.params, case.spec.timeline, case.spec.theta0


# --- the drawn cases -----------------------------------------------------------------------

def test_the_same_seed_draws_the_same_cases_and_another_seed_others():
    a, b = drawn_suite("realistic", 5, 2), drawn_suite("realistic", 5, 2)
    assert [_key(c) for c in a] == [_key(c) for c in b]
    assert [c.draw for c in a] == [c.draw for c in b]
    other = drawn_suite("realistic", 6, 2)
    assert len(other) == len(a) == 2 * len(DRAWN_CLASSES)
    # every case differs: its task and its truth
    assert all(x.label != y.label and x.spec.params != y.spec.params
               for x, y in zip(a, other, strict=True))
    # K + 1 begins with the K cases of each class; --no-mismatch keeps the tasks
    more = drawn_suite("realistic", 5, 3)
    assert [_key(c) for c in more if c.draw["k"] < 2] == [_key(c) for c in a]
    plain = drawn_suite("realistic", 5, 2, mismatch=False)
    assert [c.label.split(", payload")[0] for c in plain if "load" not in c.cls] == [
        c.label.split(", payload")[0] for c in a if "load" not in c.cls]


@pytest.mark.parametrize("preset", PRESETS)
def test_every_drawn_case_is_valid_and_inside_the_stroke(preset):
    cases = drawn_suite(preset, 3, 4)
    assert [c.cls for c in cases] == [cls for cls in DRAWN_CLASSES for _ in range(4)]
    base = preset_params(preset).hydraulics
    lo, hi = math.degrees(base.theta_min) + 0.5, math.degrees(base.theta_max) - 0.5
    for c in cases:
        c.spec.validate()  # targets >= 0.5 deg from the ends, times on ticks, events in time
        angles = [c.spec.theta0] + [m.theta for m in c.spec.timeline.moves]
        assert all(lo <= math.degrees(x) <= hi for x in angles), c.label
        for e in c.spec.timeline.events:  # 3 s at least after each event to judge it by
            end = e.end if isinstance(e, TipForce) and math.isfinite(e.end) else e.at
            assert c.spec.duration - end >= 3.0 - 1e-9, c.label
    by = {cls: [c for c in cases if c.cls == cls] for cls in DRAWN_CLASSES}
    for c in by["small-move"]:
        step = abs(math.degrees(c.spec.theta_final - c.spec.theta0))
        assert 1.0 - 1e-6 <= step <= 3.0 + 1e-6
    for c in by["end-move"]:
        t = math.degrees(c.spec.theta_final)
        assert min(t - math.degrees(base.theta_min), math.degrees(base.theta_max) - t) <= 3.0
    for c in by["close-sequence"]:
        gaps = np.diff([m.at for m in c.spec.timeline.moves])
        assert len(gaps) >= 2 and np.all((gaps >= 0.4 - 1e-9) & (gaps <= 1.5 + 1e-9))
    for cls, kind in (("load-hold", PayloadChange), ("pulse-move", TipForce)):
        assert all(isinstance(c.spec.timeline.events[0], kind) for c in by[cls])
    assert all(c.spec.timeline.events[0].duration is None for c in by["step-hold"])
    assert all(c.spec.timeline.events[0].duration <= 0.1 for c in by["pulse-hold"])
    # up and down both drawn
    signs = {np.sign(c.spec.theta_final - c.spec.theta0) for c in by["move"] + by["small-move"]}
    assert signs == {-1.0, 1.0}


def test_mismatch_draws_every_uncertain_parameter_within_its_range_and_not_the_belief():
    assert set(MISMATCH) == set(UNCERTAIN)
    base = preset_params("realistic")
    flat = base.flat()
    for c in drawn_suite("realistic", 11, 3):
        truth, factors = c.spec.params.flat(), c.draw["mismatch"]
        for name, (low, high, why) in MISMATCH.items():
            assert why
            if name == "payload":
                assert low <= truth[name] <= high and factors[name] is None
            else:
                assert low - 5e-3 <= factors[name] <= high + 5e-3, name
                assert truth[name] == pytest.approx(flat[name] * factors[name], rel=1e-12)
            assert c.draw["truth"][name] == truth[name]
        assert truth["friction_static"] >= truth["friction_coulomb"]
        # known parameters untouched (the sensors' seed aside), the belief at the preset's
        assert {k: v for k, v in truth.items() if k not in UNCERTAIN and k != "seed"} == {
            k: v for k, v in flat.items() if k not in UNCERTAIN and k != "seed"}
        belief = c.spec.controller_belief().params.flat()
        assert {k: belief[k] for k in UNCERTAIN} == {k: flat[k] for k in UNCERTAIN}
    # the factors spread over the range (not stuck at one end)
    draws = [c.draw["mismatch"]["beta_e"] for c in drawn_suite("realistic", 11, 10)]
    assert min(draws) < 0.8 and max(draws) > 1.2


def test_no_mismatch_leaves_the_truth_at_the_preset():
    for preset in PRESETS:
        flat = preset_params(preset).flat()
        for c in drawn_suite(preset, 2, 1, mismatch=False):
            truth = c.spec.params.flat()
            assert {k: v for k, v in truth.items() if k != "seed"} == {
                k: v for k, v in flat.items() if k != "seed"}
            assert c.draw["mismatch"] == {} and c.spec.preset == preset


def test_a_refused_draw_is_drawn_again_deterministically():
    # friction_static == friction_coulomb: about half the independent draws put static below
    # coulomb, which the parameter checks refuse; the redraw comes from the same generator
    base = Params().replace(friction_coulomb=1000.0, friction_static=1000.0)
    out = [draw_truth(base, np.random.default_rng(seed)) for seed in range(20)]
    assert all(p.hydraulics.friction_static >= p.hydraulics.friction_coulomb for p, _, _ in out)
    again = [draw_truth(base, np.random.default_rng(seed)) for seed in range(20)]
    assert [t for _, t, _ in out] == [t for _, t, _ in again]
    # some seeds needed a redraw: their first draw differs from the kept one
    first = [np.random.default_rng(seed).uniform(*MISMATCH["beta_e"][:2]) for seed in range(20)]
    kept = [f["beta_e"] for _, _, f in out]
    assert any(abs(k - float(f"{x:.3g}")) > 1e-12 for k, x in zip(kept, first, strict=True))


# --- the criteria ---------------------------------------------------------------------------

def _seg(step=30.0, **over):
    seg = {"step_deg": step, "settling_time_s": 1.0, "pass_settling_time_s": 1.0,
           "overshoot_pct": 0.0, "pass_overshoot_deg": 0.0, "final_error_deg": 0.01,
           "band_deg": 0.02 * abs(step), "pass_band_deg": max(0.02 * abs(step), 0.2),
           "residual_tip_vibration_m": 1e-3, "hunting_swings_per_s": 0.0, "events": [],
           "cut_short": False}
    seg.update(over)
    return seg


def _judged(segs, moves, theta0=30.0, t_min=None, preset="realistic", events=()):
    timeline = Timeline(tuple(Move(at, math.radians(th)) for at, th in moves), tuple(events))
    spec = RunSpec(controller="crane", theta0=math.radians(theta0),
                   theta_final=timeline.moves[0].theta, duration=10.0, timeline=timeline,
                   preset=preset)
    metrics = {"end_stop_time_s": 0.0, "status": "settled", "segments": segs}
    t_min = t_min if t_min is not None else [1.0] * len(moves)
    return judge(Case("move", "synthetic", spec), RunResult(spec, None, metrics), t_min)


def test_a_passing_move_and_each_criterion_that_fails_it():
    assert _judged([_seg()], [(0.0, 60.0)])["verdict"] == "pass"
    cases = {
        "settles in 1.90 s > 1.80 s": dict(pass_settling_time_s=1.9),
        "never settles": dict(pass_settling_time_s=None),
        "final error +0.110 deg": dict(final_error_deg=0.11),
        "residual tip vibration 5.1 mm > 5 mm": dict(residual_tip_vibration_m=5.1e-3),
        "hunting 1.20 swings/s > 1": dict(hunting_swings_per_s=1.2),
    }
    for text, over in cases.items():
        v = _judged([_seg(**over)], [(0.0, 60.0)])
        assert v["verdict"] == "fail" and text in v["why"], (text, v["why"])
    # at the limits: 1.3 x 1 s + 0.5 s, 0.1 deg, 5 mm, one swing a second all pass
    edge = _seg(pass_settling_time_s=1.8, final_error_deg=-0.1, residual_tip_vibration_m=5e-3,
                hunting_swings_per_s=1.0)
    assert _judged([edge], [(0.0, 60.0)])["pass"]
    # paper: at least 1.5 s
    v = _judged([_seg(pass_settling_time_s=1.45)], [(0.0, 60.0)], t_min=[0.5], preset="paper")
    assert v["pass"] and v["segments"][0]["limit_s"] == LIMITS["paper_settle_floor_s"]


def test_a_cut_short_segment_is_judged_on_its_overshoot_only_and_counts_as_settled():
    # segment 0 (30 -> 60 deg, t_min 1 s: limit 1.8 s) is cut short at 1.0 s, unsettled, its
    # numbers otherwise failing; it passes unless it went past its target by more than its band
    bad = dict(pass_settling_time_s=None, settling_time_s=None, final_error_deg=-5.0,
               residual_tip_vibration_m=0.05, hunting_swings_per_s=None, cut_short=True)
    moves = [(0.0, 60.0), (1.0, 40.0)]
    v = _judged([_seg(**bad), _seg(step=-20.0)], moves)
    assert v["pass"], v["why"]
    assert [s["kind"] for s in v["segments"]] == ["cut short", "move"]
    v = _judged([_seg(**bad, pass_overshoot_deg=0.7), _seg(step=-20.0)], moves)
    assert "segment 0 (cut short) overshoots 0.70 deg > its band 0.60 deg" in v["why"]
    # given its whole limit (the next move at 2 s) it is judged as a move
    v = _judged([_seg(**bad), _seg(step=-20.0)], [(0.0, 60.0), (2.0, 40.0)])
    assert "segment 0 never settles" in v["why"]
    # metrics: the next move came while outside its band: cut short, and settled for status
    t = np.arange(0, 4.0, 1e-3)
    th = np.where(t < 1.0, 0.5 * t, 0.3)  # never reaches 1 rad before the next move at 1 s
    segs = segment_metrics(t, th, 0.0, [(0.0, 1.0), (1.0, 0.3)])
    assert segs[0]["cut_short"] and segs[0]["settling_time_s"] is None
    assert not segs[1]["cut_short"] and run_status(None, segs, 0.0) == "settled"
    # a run that stopped in a segment before the next move is not cut short
    segs = segment_metrics(t[t < 0.8], th[t < 0.8], 0.0, [(0.0, 1.0), (1.0, 0.3)],
                           ended=False)
    assert not segs[0]["cut_short"] and run_status(None, segs, 0.0) == "not_settled"


def test_the_overshoot_of_a_cut_short_segment_counts_from_where_it_found_the_boom():
    # the boom at 0.45 rad still going down to 0.3 rad when the target jumps to 0.4 rad: being
    # above 0.4 then is no overshoot; going below 0.4 - what it passes is
    t = np.arange(0, 2.0, 1e-3)
    th = np.where(t < 1.0, 0.6 - 0.15 * t, 0.45 - 0.1 * (t - 1.0))  # 0.45 -> 0.35 rad
    seg = segment_metrics(t, th, 0.6, [(0.0, 0.3), (1.0, 0.4)])[1]
    assert seg["overshoot_pct"] > 0  # the contract's number, from the previous target
    assert seg["pass_overshoot_deg"] == pytest.approx(math.degrees(0.4 - th[-1]), rel=1e-9)


def test_the_pass_band_is_2_percent_or_0_2_deg():
    assert math.degrees(pass_band(math.radians(2.5))) == pytest.approx(0.2)
    assert math.degrees(pass_band(math.radians(30.0))) == pytest.approx(0.6)
    assert pass_band(0.0) == HOLD_BAND
    # a 2.5 deg move resting 0.15 deg short: outside the contract's 2 % band (0.05 deg), inside
    # the pass band; the suite judges it settled
    t = np.arange(0, 3.0, 1e-3)
    target = math.radians(32.5)
    th = np.where(t < 0.5, math.radians(30.0), target - math.radians(0.15))
    seg = segment_metrics(t, th, math.radians(30.0), [(0.0, target)])[0]
    assert seg["settling_time_s"] is None and seg["pass_settling_time_s"] == pytest.approx(0.5)
    assert seg["pass_band_deg"] == pytest.approx(0.2) and seg["band_deg"] == pytest.approx(0.05)


def test_an_event_on_a_settled_boom_must_be_back_in_the_hold_band_within_1_5_s():
    # hold at 0.5 rad; a push at 2 s throws it 0.5 deg off, back inside 0.2 deg after `back` s
    t = np.arange(0, 6.0, 1e-3)

    def hold(back):
        th = 0.5 + np.where((t >= 2.0) & (t < 2.0 + back), math.radians(0.5), 0.0)
        seg = segment_metrics(t, th, 0.5, [(0.0, 0.5)], events=[(2.0, 2.0)])[0]
        seg.update(residual_tip_vibration_m=0.0, hunting_swings_per_s=0.0)
        return seg

    fast, slow = hold(1.0), hold(2.0)
    assert fast["events"][0]["on_settled"] and fast["events"][0]["recovery_s"] == pytest.approx(
        1.0, abs=2e-3)
    hold_moves = [(0.0, 28.6479)]  # 0.5 rad
    v = _judged([fast], hold_moves, theta0=28.6479, events=[TipForce(2.0, 0.0, 1e3, None)])
    assert v["pass"], v["why"]
    v = _judged([slow], hold_moves, theta0=28.6479, events=[TipForce(2.0, 0.0, 1e3, None)])
    assert "back within 0.2 deg 2.00 s after the event at 2 s > 1.5 s" in v["why"]
    # a hold is a move of no step: inside its band within 0.5 s (t_min 0), 1.5 s on paper
    sag = 0.5 + np.where(t < 1.0, math.radians(0.3), 0.0)  # starts 0.3 deg off, back at 1 s
    seg = segment_metrics(t, sag, 0.5, [(0.0, 0.5)])[0]
    seg.update(residual_tip_vibration_m=0.0, hunting_swings_per_s=0.0)
    v = _judged([seg], hold_moves, theta0=28.6479, t_min=[0.0])
    assert "segment 0 settles in 1.00 s > 0.50 s" in v["why"]
    assert _judged([seg], hold_moves, theta0=28.6479, t_min=[0.0], preset="paper")["pass"]
    # an event during the move (not settled before it) is left to the settling limit
    th = np.where(t < 1.0, 0.5 * t, 0.5)
    seg = segment_metrics(t, th, 0.0, [(0.0, 0.5)], events=[(0.5, 0.6)])[0]
    assert not seg["events"][0]["on_settled"] and seg["events"][0]["end_s"] == 0.6
    # the settling a move is judged by is the one before an event on the settled boom
    th = np.where(t < 1.0, 0.5 * t, 0.5) + np.where((t >= 3) & (t < 3.5), 0.1, 0.0)
    seg = segment_metrics(t, th, 0.0, [(0.0, 0.5)], events=[(3.0, 3.0)])[0]
    assert seg["pass_settling_time_s"] == pytest.approx(0.98, abs=2e-3)  # 2 % of 0.5 rad
    assert seg["settling_time_s"] == pytest.approx(3.5, abs=2e-3)


def test_an_infeasible_case_is_neither_a_pass_nor_a_failure():
    spec = RunSpec(controller="crane", preset="realistic")
    case = Case("move", "unreachable", spec)
    v = judge(case, None, [None])
    assert v["verdict"] == "infeasible" and not v["pass"] and not v["feasible"]
    assert "min_move_time_s null" in v["why"]
    ok = _judged([_seg()], [(0.0, 60.0)])
    bad = _judged([_seg(final_error_deg=1.0)], [(0.0, 60.0)])
    rate = pass_rate([v, ok, bad])
    assert rate == {"cases": 3, "feasible": 2, "passed": 1, "infeasible": 1, "rate": 0.5}
    row = summarize([v, ok, bad])[0]
    assert (row["passed"], row["feasible"], row["infeasible"]) == (1, 2, 1)
    # an error is a failure, unless the case is infeasible
    assert judge(case, "ValueError: boom", [1.0])["verdict"] == "fail"
    assert judge(case, "ValueError: boom", [None])["verdict"] == "infeasible"


def test_each_segment_is_judged_against_its_own_move_time_with_the_payload_then_in_force():
    # analytic plant: a fully open side run per segment, from rest at the previous target; the
    # payload picked up at 1 s is in force for the move at 2 s
    moves = (Move(0.0, math.radians(40.0)), Move(2.0, math.radians(60.0)))
    params = Params().replace(payload=0.0)
    spec = RunSpec(params=params, plant="analytic", controller="backstepping", duration=4.0,
                   theta_final=moves[0].theta,
                   timeline=Timeline(moves, (PayloadChange(1.0, 600.0),)))
    from mjflex.move_time import fully_open_move_time

    got = rb.segment_move_times(spec)
    assert got == [fully_open_move_time(params, "analytic", spec.theta0, moves[0].theta, 4.0),
                   fully_open_move_time(params.replace(payload=600.0), "analytic",
                                        moves[0].theta, moves[1].theta, 4.0)]
    assert got[1] > fully_open_move_time(params, "analytic", moves[0].theta, moves[1].theta,
                                         4.0)


def test_a_close_sequence_on_the_analytic_plant():
    # three moves 0.3 s apart: the first two cut short (settled for the status), the last judged
    moves = (Move(0.0, math.radians(40.0)), Move(0.3, math.radians(45.0)),
             Move(0.6, math.radians(50.0)))
    spec = RunSpec(plant="analytic", controller="backstepping", duration=3.0,
                   theta_final=moves[0].theta, timeline=Timeline(moves))
    result = run(spec)
    segs = result.metrics["segments"]
    assert [s["cut_short"] for s in segs] == [True, True, False]
    assert result.metrics["status"] == "settled"
    v = judge(Case("close-sequence", "analytic", spec), result)
    assert [s["kind"] for s in v["segments"]] == ["cut short", "cut short", "move"]


@pytest.mark.parametrize("name", ["robustness_cases", "robustness_report"])
def test_the_split_modules_examples_run(name):
    import importlib

    result = doctest.testmod(importlib.import_module(f"mjflex.{name}"),
                             optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


# --- the command ----------------------------------------------------------------------------

@pytest.fixture
def analytic_suite(monkeypatch):
    """``mjflex robustness`` drawing ``--cases`` 30 -> 60 deg cases on the analytic plant
    (3 s: the last second after the tip's ringing, 15 mm peak to peak in the second after
    the move): the command's plumbing without MuJoCo runs."""
    def tiny(preset, seed, cases, controller="crane", mismatch=True, **_):
        spec = RunSpec(plant="analytic", controller=controller, duration=3.0, preset=preset)
        return [Case("move", f"30 -> 60 deg, seed {seed}", spec,
                     {"seed": seed, "k": k, "entropy": [seed, 0, k], "truth": {},
                      "mismatch": {}, "noise_seed": 0}) for k in range(cases)]

    monkeypatch.setattr(rb, "drawn_suite", tiny)


def _robustness(capsys, *argv):
    code = main(["robustness", "--preset", "paper", "--no-named", "--no-peer", *argv])
    return code, capsys.readouterr()


def test_min_pass_sets_the_exit_status(analytic_suite, capsys):
    # the open-loop valve step ends 0.3 deg off on the analytic arm: fails; backstepping passes
    code, out = _robustness(capsys, "--cases", "1", "--controller", "open-loop", "--json", "-")
    assert code == 1
    data = json.loads(out.out)
    assert data["pass_rate"] == {"cases": 1, "feasible": 1, "passed": 0, "infeasible": 0,
                                 "rate": 0.0}
    case = data["cases"][0]
    assert case["verdict"] == "fail" and "final error" in case["why"]
    assert case["label"] == "30 -> 60 deg, seed 0" and case["class"] == "move"
    assert data["tables"][0]["rows"][0]["class"] == "move" and not data["passed"]
    assert _robustness(capsys, "--cases", "1", "--controller", "open-loop",
                       "--min-pass", "0")[0] == 0
    code, out = _robustness(capsys, "--cases", "2", "--controller", "backstepping",
                            "--seed", "4")
    assert code == 0, out.out
    assert "backstepping: 2/2 feasible cases pass (100 %), 0 infeasible" in out.out


def test_an_interrupt_keeps_the_presets_that_finished(analytic_suite, monkeypatch, capsys,
                                                     tmp_path):
    # Ctrl-C while the second preset runs: the first one's cases are written, marked
    # incomplete, and the command ends with the interrupt's status and one line
    real = rb.run_suite
    calls = []

    def interrupted_second(cases, *args, **kwargs):
        calls.append(len(cases))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(cases, *args, **kwargs)

    monkeypatch.setattr(rb, "run_suite", interrupted_second)
    out = tmp_path / "suite.json"
    code = main(["robustness", "--preset", "paper", "--preset", "realistic", "--no-named",
                 "--no-peer", "--cases", "1", "--controller", "backstepping", "--json",
                 str(out)])
    err = capsys.readouterr().err
    assert code == 130 and "interrupted on realistic" in err and "complete: false" in err
    data = json.loads(out.read_text())
    assert data["complete"] is False and data["passed"] is False
    assert data["presets"] == ["paper"] and {c["preset"] for c in data["cases"]} == {"paper"}


@pytest.mark.parametrize("argv, message", [
    (["--min-pass", "1.5"], "--min-pass must be a fraction within [0, 1], got 1.5"),
    (["--min-pass", "-0.1"], "--min-pass must be a fraction within [0, 1]"),
    (["--cases", "-1"], "--cases: must be >= 0"),
    (["--cases", "0"], "nothing to run: --no-named with --cases 0"),
    (["--seed", "-3"], "--seed: must be >= 0"),
])
def test_bad_values_exit_2_with_one_line(analytic_suite, capsys, argv, message):
    code, out = _robustness(capsys, *argv)
    assert code == 2 and message in out.err and out.err.count("\n") == 1, out.err

"""Issue 12: scenarios (moves and events), per-segment metrics and the run status."""

import math

import numpy as np
import pytest

from mjflex.cli import main
from mjflex.metrics import HOLD_BAND, run_status, segment_metrics
from mjflex.params import Params
from mjflex.plants.mujoco_plant import MujocoPlant
from mjflex.simulate import RunSpec, run
from mjflex.timeline import (
    Move,
    PayloadChange,
    ScenarioError,
    Timeline,
    TipForce,
    load_scenario,
)

GOOD = """duration = 3.0
theta0 = 30.0
[set]
payload = 200.0
[[moves]]
at = 0.0
theta = 50.0
[[moves]]
at = 2.0
theta = 40.0
[[events]]
at = 1.0
payload = 300.0
[[events]]
at = 1.5
tip_force = [0.0, -500.0]
duration = 0.1
"""


def test_a_scenario_file_reads_into_si_units(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(GOOD)
    sc = load_scenario(path)
    assert sc.duration == 3.0 and sc.theta0 == pytest.approx(math.radians(30))
    assert sc.overrides == {"payload": 200.0}
    assert sc.timeline.moves == (Move(0.0, math.radians(50)), Move(2.0, math.radians(40)))
    assert sc.timeline.events == (PayloadChange(1.0, 300.0), TipForce(1.5, 0.0, -500.0, 0.1))


BAD = {
    "unknown-top-key": ("durashun = 3.0\n[[moves]]\nat = 0.0\ntheta = 50.0\n", "durashun"),
    "unknown-move-key": ("[[moves]]\nat = 0.0\ntheta = 50.0\nspeed = 1\n", "moves[0].speed"),
    "unknown-event-key": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[events]]\nat = 1.0\n"
                          "mass = 3\n", "events[0].mass"),
    "wrong-type": ("[[moves]]\nat = 0.0\ntheta = 'high'\n", "moves[0].theta"),
    "moves-out-of-order": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[moves]]\nat = 2.0\n"
                           "theta = 40.0\n[[moves]]\nat = 1.0\ntheta = 45.0\n", "moves[2].at"),
    "first-move-late": ("[[moves]]\nat = 1.0\ntheta = 50.0\n", "moves[0].at"),
    "events-out-of-order": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[events]]\nat = 2.0\n"
                            "payload = 1.0\n[[events]]\nat = 1.0\npayload = 2.0\n",
                            "events[1].at"),
    "move-past-duration": ("duration = 2.0\n[[moves]]\nat = 0.0\ntheta = 50.0\n[[moves]]\n"
                           "at = 2.5\ntheta = 40.0\n", "moves[1].at"),
    "event-past-duration": ("duration = 2.0\n[[moves]]\nat = 0.0\ntheta = 50.0\n[[events]]\n"
                            "at = 2.0\npayload = 1.0\n", "events[0].at"),
    "target-outside-stroke": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[moves]]\nat = 1.0\n"
                              "theta = 95.0\n", "moves[1] target"),
    "negative-payload": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[events]]\nat = 1.0\n"
                         "payload = -5.0\n", "events[0].payload"),
    "payload-and-force": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[events]]\nat = 1.0\n"
                          "payload = 5.0\ntip_force = [0.0, 1.0]\n", "events[0]"),
    "force-shape": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[events]]\nat = 1.0\n"
                    "tip_force = [1.0]\n", "events[0].tip_force"),
    "duration-on-payload": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[events]]\nat = 1.0\n"
                            "payload = 5.0\nduration = 0.1\n", "events[0].duration"),
    "off-tick": ("[[moves]]\nat = 0.0\ntheta = 50.0\n[[events]]\nat = 1.0004\n"
                 "payload = 5.0\n", "events[0].at"),
    "no-moves": ("duration = 2.0\n", "moves"),
    "bad-set": ("[set]\npayloda = 3.0\n[[moves]]\nat = 0.0\ntheta = 50.0\n", "payloda"),
    "bad-set-value": ("[set]\npayload = -3.0\n[[moves]]\nat = 0.0\ntheta = 50.0\n", "payload"),
    "not-toml": ("[[moves]\nat = 0.0\n", "not valid TOML"),
    "negative-duration": ("duration = -1.0\n[[moves]]\nat = 0.0\ntheta = 50.0\n", "duration"),
}


@pytest.mark.parametrize("name", list(BAD))
def test_every_kind_of_bad_scenario_file_is_refused_naming_the_key(name, tmp_path, capsys):
    text, key = BAD[name]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["simulate", "--scenario", str(path), "--plant", "analytic", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and key in err and "Traceback" not in err


def test_a_missing_scenario_file_is_refused(tmp_path, capsys):
    assert main(["simulate", "--scenario", str(tmp_path / "none.toml")]) == 2
    assert "cannot read scenario" in capsys.readouterr().err


def test_timeline_data_is_checked_in_python_too():
    with pytest.raises(ScenarioError, match="moves"):
        Timeline(())
    with pytest.raises(ScenarioError, match=r"moves\[1\]\.at"):
        Timeline((Move(0.0, 0.5), Move(0.0, 0.6)))


def test_one_move_and_no_events_gives_the_single_move_result():
    base = RunSpec(plant="analytic", duration=2.0)
    same = RunSpec(plant="analytic", duration=2.0,
                   timeline=Timeline((Move(0.0, base.theta_final),)))
    a, b = run(base), run(same)
    for sig in ("theta", "spool", "p1", "tip_deflection"):
        np.testing.assert_array_equal(getattr(a.trajectory, sig), getattr(b.trajectory, sig))
    assert {k: v for k, v in a.metrics.items() if k != "wall_time_s"} == \
        {k: v for k, v in b.metrics.items() if k != "wall_time_s"}


@pytest.mark.parametrize("event", [PayloadChange(0.3, 600.0), TipForce(0.3, 0.0, -3000.0)],
                         ids=["payload", "tip-force"])
def test_an_event_acts_from_the_tick_it_names(event):
    # at 1 kHz, t = 0.3 s is tick 300: the state at t_300 is the same with and without the
    # event (it acts over [t_300, t_301)), the state at t_301 differs
    th = math.radians(30)
    spec = RunSpec(controller="open-loop", duration=0.5, theta_final=math.radians(50))
    with_event = RunSpec(controller="open-loop", duration=0.5, theta_final=math.radians(50),
                         timeline=Timeline((Move(0.0, math.radians(50)),), (event,)))
    a, b = run(spec).trajectory, run(with_event).trajectory
    assert th == a.theta0
    np.testing.assert_array_equal(a.theta_dot[:301], b.theta_dot[:301])
    np.testing.assert_array_equal(a.tip_deflection[:301], b.tip_deflection[:301])
    assert a.tip_deflection[301] != b.tip_deflection[301]
    if isinstance(event, PayloadChange):
        assert b.payload[299] == 400.0 and b.payload[300] == 600.0


def _beam_sag(boom, theta, tip_force_normal=0.0):
    """Static tip deflection and ∫w ds of a cantilever under its own weight's and the payload's
    normal components and a tip force (Euler-Bernoulli), normal to the boom, + up."""
    mu, length, ei = boom.mass / boom.length, boom.length, boom.EI
    q = -mu * boom.gravity * math.cos(theta)
    p = -boom.payload * boom.gravity * math.cos(theta) + tip_force_normal
    s = np.linspace(0.0, length, 2001)
    w = (q * s**2 * (6 * length**2 - 4 * length * s + s**2) / (24 * ei)
         + p * s**2 * (3 * length - s) / (6 * ei))
    return float(w[-1]), float(np.trapezoid(w, s))


@pytest.mark.parametrize("payload", [0.0, 250.0, 600.0])
def test_after_a_payload_change_the_holding_torque_is_the_new_weight_moment(payload):
    # The weight moment about the pivot, from the parameters: g cosθ (μ l²/2 + m_p l) for the
    # straight boom, plus g sinθ (μ ∫w ds + m_p w(l)) for the sag (beam theory). Tolerance
    # 1e-3: the chain's sag is within 0.1 % of beam theory and the sag term is ~0.5 % of the
    # moment, so what remains is the chain's mass discretisation (exact for the straight rod).
    theta = math.radians(40)
    plant = MujocoPlant(Params())
    plant.reset(theta)
    plant.set_payload(payload)
    force = plant.static_equilibrium()[0]  # at rest where the reset put θ, the new payload
    torque = force * plant.data.actuator_moment[plant.views.moment_k]  # F ∂y/∂θ at rest
    boom = Params().replace(payload=payload).boom
    w_tip, w_int = _beam_sag(boom, theta)
    mu, length, g = boom.mass / boom.length, boom.length, boom.gravity
    moment = (g * math.cos(theta) * (mu * length**2 / 2 + payload * length)
              - g * math.sin(theta) * (mu * w_int + payload * w_tip))
    assert torque == pytest.approx(moment, rel=1e-3)


_T = math.radians(30)


@pytest.mark.parametrize("force", [(0.0, -2000.0),
                                   (-1500.0 * math.sin(_T), 1500.0 * math.cos(_T))],
                         ids=["down", "normal-up"])
def test_a_held_tip_force_changes_the_static_sag_by_beam_theory(force):
    # Δw = P_n l³ / (3 EI), P_n the force's component normal to the boom; tolerance 0.5 %:
    # the chain's static compliance is within 0.1 % of beam theory, its stiffness scale
    # (tuned on the first mode) moves it by 0.3 %. (The vertical force's axial part, 1 kN,
    # acting on the 2 cm sag adds ~0.1 % (P-δ); linear beam theory has no such term.)
    theta = _T
    plant = MujocoPlant(Params())
    before = plant.reset(theta).tip_deflection
    plant.set_tip_force(*force)
    plant.static_equilibrium()
    after = plant.observe().tip_deflection
    normal = -force[0] * math.sin(theta) + force[1] * math.cos(theta)
    b = Params().boom
    assert after - before == pytest.approx(normal * b.length**3 / (3 * b.EI), rel=5e-3)


def test_segment_metrics_of_a_synthetic_two_move_run():
    # segment 1: 0 -> 1 rad as 1 - exp(-5t) over [0, 3); segment 2: back to 0.5 rad from 3 s,
    # 1 - 0.5 (1 - exp(-5 (t-3))). First-order lag: 2 % band reached at ln(50)/5 = 0.782 s.
    t = np.arange(0, 6.0001, 1e-3)
    th = np.where(t < 3, 1 - np.exp(-5 * t), 1 - 0.5 * (1 - np.exp(-5 * (t - 3))))
    segs = segment_metrics(t, th, 0.0, [(0.0, 1.0), (3.0, 0.5)])
    # on the 1 ms grid: the first sample inside the band, at most one sample after ln(50)/5
    entry = t[np.argmax(np.abs(th - 1.0) <= 0.02)]
    assert 0.0 <= entry - math.log(50) / 5 <= 1e-3 + 1e-12
    assert segs[0]["settling_time_s"] == pytest.approx(entry, abs=1e-12)
    assert segs[1]["settling_time_s"] == pytest.approx(entry, abs=1e-9)  # the same lag from 3 s
    assert segs[0]["overshoot_pct"] == 0.0 and segs[1]["overshoot_pct"] == 0.0
    assert segs[1]["step_deg"] == pytest.approx(math.degrees(-0.5))
    # after first settling (dwell 0.5 s) the largest deviation is the one at the entry sample
    assert segs[0]["max_deviation_deg"] == pytest.approx(math.degrees(math.exp(-5 * entry)),
                                                         rel=1e-9)
    assert run_status(None, segs, 0.0) == "settled"


def test_a_hold_segment_uses_the_0_2_degree_band_and_a_push_shows_as_deviation():
    t = np.arange(0, 4.0001, 1e-3)
    th = 0.5 + np.where((t > 2.0) & (t < 2.2), 0.01, 0.0)  # pushed 0.57 deg for 0.2 s
    seg = segment_metrics(t, th, 0.5, [(0.0, 0.5)])[0]
    assert seg["band_deg"] == pytest.approx(math.degrees(HOLD_BAND))
    assert seg["settling_time_s"] == pytest.approx(2.2, abs=2e-3)
    assert seg["max_deviation_deg"] == pytest.approx(math.degrees(0.01))


def test_a_run_that_ends_outside_its_band_is_not_settled():
    t = np.arange(0, 2.0001, 1e-3)
    th = 0.5 * (1 - np.exp(-t))  # still 13.5 % short at 2 s
    segs = segment_metrics(t, th, 0.0, [(0.0, 0.5)])
    assert segs[0]["settling_time_s"] is None
    assert run_status(None, segs, 0.0) == "not_settled"
    assert run_status(None, segs, 0.1) == "end_stop"
    assert run_status("diverged", segs, 0.1) == "diverged"


def test_a_three_move_sequence_settles_every_segment_on_the_analytic_plant():
    moves = (Move(0.0, math.radians(50)), Move(3.0, math.radians(35)),
             Move(6.0, math.radians(45)))
    res = run(RunSpec(plant="analytic", duration=9.0, theta_final=moves[0].theta,
                      timeline=Timeline(moves)))
    assert res.metrics["status"] == "settled"
    assert [round(s["target_deg"]) for s in res.metrics["segments"]] == [50, 35, 45]
    assert all(abs(s["final_error_deg"]) < 0.1 for s in res.metrics["segments"])


def test_reproduce_runs_scenario_files_and_judges_them_by_their_status(tmp_path):
    from mjflex.reproduce import reproduce

    spec = RunSpec(duration=0.3, theta_final=math.radians(50),
                   timeline=Timeline((Move(0.0, math.radians(50)),),
                                     (PayloadChange(0.1, 300.0),)))
    summary = reproduce(tmp_path, workers=1, duration=0.3, progress=lambda _: None,
                        scenario_files=(("mine", spec),))
    mine = next(s for s in summary["scenarios"] if s["key"] == "scenario-mine")
    assert mine["verdict"] == mine["runs"][0]["status"] == "not_settled"  # 0.3 s is too short
    assert "not settled" in mine["reason"]
    assert (tmp_path / "scenario-mine.rrd").exists() and (tmp_path / "scenario-mine.png").exists()


def test_reproduce_refuses_a_bad_scenario_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[[moves]]\nat = 0.0\ntheta = 95.0\n")
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--scenario", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "target angle 95" in err and len(err.strip().splitlines()) == 1

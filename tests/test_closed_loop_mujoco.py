"""The hybrid controller on the MuJoCo chain (issue 5): observer, payload identification,
calibration. MuJoCo plant, N = 10, default damping, P_s as printed, case A, 30° -> 60°, 5 s.

Closed-loop runs are checked against issue 5's acceptance limits and against the value measured
here within a margin over the measured spread. The spread: payload, β_e, EI and θ0 moved by 1e-9
relative (the level at which floats differ between machines and library versions) changed no
settling time and no reversal count, an overshoot by <= 3e-6 points, a final error by <= 2e-9°;
moved by 1 % (nearby parameters) the settling times by <= 10 ms, the overshoots by <= 0.3 points,
the final errors by <= 8e-4°, the residual vibration by <= 4 %, the reversal counts not at all --
except at the corner m_p 0 / β_e 1e9, whose tip comes back to 0.999 of the band's edge at 2.21 s:
there 1 % of β_e, EI or θ0 turns 1.84 s into 2.22-2.25 s (1e-9 moves that peak by <= 5e-11 of
the band, 2e7 times less than its 9.6e-4 margin). Margins (:data:`MARGIN`): ±0.05 s settling,
±0.5 point overshoot, ±0.002° final error, ±0.2 reversals/s (one in 5 s), ±20 % residual
vibration. A settling time also has a physical floor: the fully open valve's time to the band's
edge on the same plant (:func:`_fastest`, 0.07-0.11 s), which no controller beats."""

import math

import numpy as np
import pytest

from mjflex import fe
from mjflex.analytic import ArmModel
from mjflex.controllers.estimation import calibrate_stiffness, identify_payload
from mjflex.params import Params
from mjflex.plants import AnalyticPlant, MujocoPlant
from mjflex.simulate import RunSpec, run

TH0, THF = math.radians(30), math.radians(60)
MARGIN = {"settling_time_s": 0.05, "overshoot_pct": 0.5, "final_error_deg": 0.002,
          "spool_reversals_per_s": 0.21}
# measured on the grid (5 s runs); the spread and margins: the module docstring
GRID_MEASURED = {
    (0.0, 1e9): (1.839, 13.37, 0.0083, 0.4, 9.04e-5),
    (0.0, 1.5e9): (1.755, 9.81, 0.0042, 0.4, 2.26e-5),
    (0.0, 2e9): (1.688, 8.25, 0.0039, 0.4, 9.72e-6),
    (200.0, 1e9): (1.703, 8.79, 0.0050, 0.4, 3.66e-5),
    (200.0, 1.5e9): (1.570, 6.77, 0.0050, 0.4, 9.84e-6),
    (200.0, 2e9): (1.157, 5.89, 0.0051, 0.4, 4.98e-6),
    (400.0, 1e9): (1.647, 7.97, 0.0069, 1.2, 3.11e-5),
    (400.0, 1.5e9): (1.151, 6.23, 0.0071, 0.8, 8.44e-6),
    (400.0, 2e9): (1.148, 5.45, 0.0071, 0.8, 4.25e-6),
    (600.0, 1e9): (1.622, 7.55, 0.0089, 1.6, 3.46e-5),
    (600.0, 1.5e9): (1.149, 5.93, 0.0091, 1.2, 9.82e-6),
    (600.0, 2e9): (1.146, 5.22, 0.0091, 1.2, 5.15e-6),
}
GRID_MEASURED = {k: dict(zip(("settling_time_s", "overshoot_pct", "final_error_deg",
                               "spool_reversals_per_s", "residual_vibration_m"), v, strict=True))
                 for k, v in GRID_MEASURED.items()}


def _run(over=None, **spec):
    return run(RunSpec(params=Params().replace(**(over or {})), **spec))


def _fastest(params: Params) -> float:
    """The fully open valve's time from rest at 30° to the 2 % band's edge (59.4°) on the
    MuJoCo plant (mjflex.simulate.fully_open_move_time): a lower bound of any settling time."""
    from mjflex.simulate import fully_open_move_time

    return fully_open_move_time(params, "mujoco", TH0, THF - 0.02 * (THF - TH0), 2.0)


def _as_measured(res, **measured):
    """Each metric within its :data:`MARGIN` of the measured value (the residual vibration
    within 20 %), the settling time also above the physical floor."""
    m = res.metrics
    for key, value in measured.items():
        if key == "residual_vibration_m":
            assert m[key] == pytest.approx(value, rel=0.2), key
        else:
            assert m[key] == pytest.approx(value, abs=MARGIN[key]), key
    if "settling_time_s" in measured:
        assert m["settling_time_s"] > _fastest(res.spec.params)


@pytest.mark.parametrize("payload", [0.0, 200.0, 600.0])
def test_payload_identified_from_the_chain_holding_pressures(payload):
    """The one-mode torque balance against the N = 10 chain's pressures at rest. The error is
    the one-mode shape's sag moment against the chain's: measured +1.1e-3 kg at 0 kg to
    -8.9e-3 kg at 600 kg at 30° (13 payloads), growing to -1.2e-2 kg at 60°; the estimate
    follows a 1e-9 change of the payload (6e-7 kg at 600 kg). Tolerance 0.02 kg: 1.6x the
    largest error over 0-600 kg and 30-60°."""
    p = Params().replace(payload=payload)
    obs = MujocoPlant(p).reset(TH0)
    arm = ArmModel.from_params(p.replace(payload=400.0))
    assert identify_payload(arm, obs.theta, obs.tip_deflection, obs.torque) == pytest.approx(
        payload, abs=0.02)


def test_identification_and_calibration_are_exact_on_the_models_own_plant():
    # Independent consistency: the one-mode model identifies itself exactly.
    p = Params().replace(payload=250.0)
    obs = AnalyticPlant(p).reset(TH0)
    arm = ArmModel.from_params(p.replace(payload=400.0))
    m_p = identify_payload(arm, obs.theta, obs.tip_deflection, obs.torque)
    assert m_p == pytest.approx(250.0, rel=1e-9)
    assert calibrate_stiffness(ArmModel.from_params(p), obs.theta, obs.tip_deflection) == \
        pytest.approx(1.0, rel=1e-9)


def _one_mode_over_beam_sag(p: Params, theta: float) -> float:
    """The one-mode model's static tip sag over the beam's (the FE boom with its axial weight,
    mjflex.fe.static_tip_sag): both independent of the chain."""
    arm = ArmModel.from_params(p)
    model = -arm.C1 * arm.g * math.cos(theta) * arm.gravity_modal / (arm.EI * arm.D1)
    return model / fe.static_tip_sag(p.boom, theta)


@pytest.mark.parametrize("payload", [0.0, 400.0, 600.0])
def test_calibration_finds_the_one_mode_models_stiffness_error(payload):
    """ERRATA/issue: the one-mode model is stiffer than the beam (a one-term Ritz model), so it
    needs EI x (its sag / the chain's) to sag like the chain. Derived: its sag over the FE
    beam's (1.0131, 0.9827, 0.9789 at 0, 400, 600 kg), since the tuned chain sags like the FE
    beam (measured -0.045 % to -0.138 % off over 0-600 kg and 30-60°, so the calibration
    reads 0.045-0.138 % above the derivation: 1.0145, 0.9832, 0.9794). Tolerance 0.25 %:
    1.8x the chain's largest offset."""
    p = Params().replace(payload=payload)
    obs = MujocoPlant(p).reset(TH0)
    assert calibrate_stiffness(ArmModel.from_params(p), obs.theta, obs.tip_deflection) == \
        pytest.approx(_one_mode_over_beam_sag(p, TH0), rel=2.5e-3)


@pytest.fixture(scope="module")
def nominal():
    return _run()


def test_nominal_settles(nominal):
    m, g = nominal.metrics, nominal.trajectory.gains
    assert m["settling_time_s"] < 1.5 and m["overshoot_pct"] < 10.0  # issue 5
    _as_measured(nominal, settling_time_s=1.151, overshoot_pct=6.23, final_error_deg=0.0071,
                 spool_reversals_per_s=0.8)
    assert g["observer"] and g["identify"]
    # the identification's own error at 400 kg (measured -5.0e-3 kg; see the test above)
    assert g["payload_used_kg"] == pytest.approx(400.0, abs=0.02)


def test_observer_poles_are_reported_and_match_the_prototype(nominal):
    # Issue 5: a prototype's working Kalman gain had poles ≈ −3 ± 2.9i and −36 ± 231i.
    poles = [complex(p) for p in nominal.trajectory.gains["observer_poles"]]
    slow = min(poles, key=abs)
    fast = max(poles, key=abs)
    assert slow.real == pytest.approx(-3.0, abs=0.5)
    assert abs(slow.imag) == pytest.approx(2.9, abs=0.5)
    assert fast.real == pytest.approx(-36.0, abs=4)
    assert abs(fast.imag) == pytest.approx(231, abs=15)


@pytest.mark.parametrize("over", [{"payload": 0.0, "beta_e": 1e9}, {"payload": 600.0,
                                                                    "beta_e": 1e9}],
                         ids=["mp0-beta1e9", "mp600-beta1e9"])
def test_worst_grid_corners(over):
    # issue 5's limits, then the measured values (mp0/β1e9: the band-grazing corner of the
    # module docstring)
    res = _run(over)
    m = res.metrics
    assert m["settling_time_s"] < 2.5 and m["overshoot_pct"] < 15.0
    assert abs(m["final_error_deg"]) < 0.3 and m["spool_reversals_per_s"] <= 10.0
    assert m["residual_vibration_m"] < 5e-4
    _as_measured(res, **GRID_MEASURED[(over["payload"], over["beta_e"])])


@pytest.mark.parametrize("ei", [0.97e8, 1.03e8], ids=["EI-3%", "EI+3%"])
def test_plant_stiffness_off_the_controllers_model(ei):
    """The controller believes EI = 1e8; the plant has ±3 %. Calibration absorbs it: the model
    gets EI = ei x (one-mode sag / beam sag) (derived as in the calibration test above; the sag
    scales as 1/EI for both; measured 0.98316 and 0.98322 of ei, 0.054 % above the
    derivation; 0.25 %), and the run settles as the nominal one (measured 1.150 s, 1.152 s)."""
    res = _run({"EI": ei}, options={"ei_hat": 1.0e8})
    assert res.metrics["settling_time_s"] < 2.5  # issue 5
    _as_measured(res, settling_time_s=1.151)
    p = Params().replace(EI=ei)
    assert res.trajectory.gains["EI_model"] == pytest.approx(
        ei * _one_mode_over_beam_sag(p, TH0), rel=2.5e-3)


def test_undamped_chain_with_a_5khz_controller_settles():
    # measured 1.1316 s (prototype 1.18 s), 5.06 %; 1 % of a parameter: <= 0.6 ms, 0.03 points
    res = _run({"structural_damping": 0.0, "control_rate": 5000.0})
    assert res.metrics["settling_time_s"] is not None and res.metrics["settling_time_s"] < 2.5
    _as_measured(res, settling_time_s=1.1316, overshoot_pct=5.06)


def test_undamped_chain_at_1khz_is_unstable_even_with_the_observer():
    # The ~600 Hz chain/oil-column mode lies above the 500 Hz Nyquist frequency of 1 kHz.
    res = _run({"structural_damping": 0.0})
    # the paper's 600 MPa then drives the piston into its end stop, where it stays (the stop
    # holds it: measured 4.2 s on the stop, ending 30 deg off the target)
    assert res.metrics["status"] == "end_stop" and res.trajectory.failure is None
    assert res.metrics["settling_time_s"] is None and res.metrics["end_stop_time_s"] > 1.0


def test_raw_states_on_the_undamped_chain_fail():
    # --observer off on the undamped chain (spillover, issue 5 "what breaks"): at 400 kg the loop
    # no longer settles (the tuned chain ends 0.77 deg off, band 0.6 deg; the uniform chain left
    # the stroke at 1.80 s); at 0 kg it runs into an end stop (1.12 s; uniform chain 1.09 s)
    res = _run({"structural_damping": 0.0}, observer=False, identify=False)
    assert res.metrics["settling_time_s"] is None
    empty = _run({"structural_damping": 0.0, "payload": 0.0}, observer=False, identify=False)
    assert empty.metrics["status"] == "end_stop"


def test_raw_states_fail_off_nominal_where_the_observer_works():
    # Default damping, m_p = 600 kg: raw states run into the end stop (held there at 600 MPa);
    # observer + ID: 1.15 s
    raw = _run({"payload": 600.0}, observer=False, identify=False)
    assert raw.metrics["status"] == "end_stop" and raw.metrics["settling_time_s"] is None
    est = _run({"payload": 600.0})
    assert est.metrics["settling_time_s"] < 1.5
    _as_measured(est, settling_time_s=1.149, overshoot_pct=5.93)


def test_observer_without_identification_fails_off_nominal():
    # Issue 5: a one-mode observer with the nominal payload fails off nominal (here: leaves the
    # stroke for m_p = 600 kg).
    res = _run({"payload": 600.0}, identify=False)
    assert res.metrics["settling_time_s"] is None


def test_sensor_noise_option_is_reproducible_and_off_by_default(nominal):
    a = _run({"sensor_noise": 1.0, "seed": 3}, duration=0.5)
    b = _run({"sensor_noise": 1.0, "seed": 3}, duration=0.5)
    c = _run({"sensor_noise": 1.0, "seed": 4}, duration=0.5)
    assert np.array_equal(a.trajectory.spool, b.trajectory.spool)
    assert not np.array_equal(a.trajectory.spool, c.trajectory.spool)
    assert Params().sim.sensor_noise == 0.0 and Params().sim.sensor_resolution == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("payload", [0.0, 200.0, 400.0, 600.0])
@pytest.mark.parametrize("beta", [1e9, 1.5e9, 2e9])
def test_robustness_grid(payload, beta):
    # issue 5's limits (worst measured: mp0/β1e9 1.84 s, 13.4 %, +0.008°; the most reversals
    # 1.6/s at mp600/β1e9), then each point within its margins of its measured values
    res = _run({"payload": payload, "beta_e": beta})
    m = res.metrics
    assert m["settling_time_s"] < 2.5 and m["overshoot_pct"] < 15.0
    assert abs(m["final_error_deg"]) < 0.3 and m["spool_reversals_per_s"] <= 10.0
    assert m["residual_vibration_m"] < 5e-4
    _as_measured(res, **GRID_MEASURED[(payload, beta)])


def test_observer_converges_on_its_own_model():
    """Independent check of the observer: on the analytic plant (the observer's own model,
    undamped), in a closed-loop run, an estimate started 0.57°, 50 % of q1 and 0.2 rad/s off
    converges to the plant's true states, which it never sees. Measured: relative error norm
    0.129 at 0.3 s, 0.0074 at 1 s (a rate of 4.1/s, at least the slowest designed pole's 2.97/s),
    < 1e-3 from 2 s on."""
    from mjflex.analytic import AnalyticArm
    from mjflex.controllers import HybridBackstepping
    from mjflex.controllers.estimation import ModalObserver, design_observer
    from mjflex.rollout import rollout

    p = Params().replace(structural_damping=0.0)
    traj = rollout(AnalyticPlant(p), HybridBackstepping(), theta0=TH0,
                   theta_final=math.radians(60), duration=3.0)
    arm = ArmModel.from_params(p)
    q1_d = AnalyticArm(p).equilibrium(math.radians(60)).q1
    obs = ModalObserver(arm, design_observer(arm, math.radians(60), q1_d, 1e-3),
                        np.array([traj.theta[0] + 0.01, 0.5 * traj.q1[0], 0.2, 0.0]))
    est = np.array([obs.update(th, w, tq).copy()
                    for th, w, tq in zip(traj.theta, traj.tip_deflection, traj.torque,
                                         strict=True)])
    true = np.column_stack([traj.theta, traj.q1, traj.theta_dot, traj.q1_dot])
    err = np.linalg.norm((est - true) / np.ptp(true, axis=0), axis=1)
    k = {t: int(round(t * 1000)) for t in (0.3, 1.0, 2.0)}
    assert err[k[1.0]] / err[k[0.3]] < math.exp(-2.5 * 0.7)
    assert np.max(err[k[2.0]:]) < 1e-3


def test_sensor_noise_has_the_stated_standard_deviations():
    # 4000 readings: the sample σ is within 5 % of the reference level (its standard error ≈ 1 %)
    from mjflex.plants.sensors import NOISE, SensorModel

    p = Params().replace(sensor_noise=2.0, seed=5)
    obs = MujocoPlant(p).reset(TH0)
    sensors = SensorModel(p)
    reads = np.array([sensors(obs)[1:] for _ in range(4000)])
    clean = np.array(obs[1:])
    sigma = np.std(reads - clean, axis=0)
    fields = obs._fields[1:]
    assert sigma[fields.index("theta")] == pytest.approx(2 * NOISE["theta"], rel=0.05)
    assert sigma[fields.index("tip_deflection")] == pytest.approx(2 * NOISE["tip_deflection"],
                                                                  rel=0.05)
    assert sigma[fields.index("p1")] == pytest.approx(2 * NOISE["pressure"], rel=0.05)
    assert sigma[fields.index("theta_dot")] == 0.0  # rates are states, not sensors

"""The MuJoCo plant against geometry, beam statics, the analytic plant, and itself."""

import math

import mujoco
import numpy as np
import pytest
from helpers import envelope, frequency

from mjflex import fe
from mjflex.analytic import AnalyticArm
from mjflex.controllers import OpenLoopStep
from mjflex.hydraulics import cylinder_length_derivatives
from mjflex.params import Params
from mjflex.plants import AnalyticPlant, MujocoPlant, SimulationError, StrokeError
from mjflex.rollout import rollout

TH0, THF = math.radians(30), math.radians(60)


def test_tendon_length_and_moment_arm_are_eq8():
    """Hub mount: tendon length = Eq. 8 and its θ-moment arm = ∂y/∂θ over the stroke (1e-9),
    with the boom bent (the pin sits on the rigid hub, so bending must not change them)."""
    p = Params()
    plant = MujocoPlant(p)
    m, d = plant.model, plant.data
    for theta in np.radians(np.linspace(15, 90, 16)):
        d.qpos[:] = 0.01
        d.qpos[0] = theta
        mujoco.mj_forward(m, d)
        y, y_t, _, _ = cylinder_length_derivatives(theta, 1.0, 1.0, 0.0)
        assert d.ten_length[0] == pytest.approx(y, abs=1e-9)
        moment = d.actuator("cylinder").moment
        assert moment[0] == pytest.approx(y_t, abs=1e-9)
        assert np.all(moment[1:] == 0.0)


def test_beam_mount_tendon_length_includes_the_pin_offset():
    # Pin on seg_1, 0.5 m past hinge flex_1: offset normal to the root 0.5 sin(q) (and along).
    p = Params().replace(mount="beam")
    plant = MujocoPlant(p)
    m, d = plant.model, plant.data
    theta, q = 0.7, 0.004
    d.qpos[:] = 0.0
    d.qpos[0], d.qpos[1] = theta, q
    mujoco.mj_forward(m, d)
    e1 = np.array([math.cos(theta), math.sin(theta)])
    e2 = np.array([-math.sin(theta), math.cos(theta)])
    pin = 0.5 * e1 + 0.5 * (math.cos(q) * e1 + math.sin(q) * e2)
    assert d.ten_length[0] == pytest.approx(np.linalg.norm(pin - [1.0, 0.0]), abs=1e-12)


@pytest.mark.parametrize("payload", [0.0, 200.0, 400.0, 600.0])
def test_chain_static_sag_matches_cantilever_theory(payload):
    """θ0 = 30°: the plant's initial tip sag vs the FE boom with the axial weight
    (mjflex.fe.static_tip_sag) and vs P l³/(3EI) + w l⁴/(8EI) of the normal weight.

    The tuned N = 10 chain (per-hinge scales, one set for all payloads) is within 0.5 % of the
    FE model (issue 15 item 6; measured -0.14 % at 0 kg to -0.05 % at 600 kg) and of linear
    theory (measured -0.11 % to +0.10 %: linear theory lacks the axial load's +0.03-0.15 %).
    """
    p = Params().replace(payload=payload)
    obs = MujocoPlant(p).reset(TH0)
    b = p.boom
    assert obs.tip_deflection == pytest.approx(fe.static_tip_sag(b, TH0), rel=5e-3)
    c = b.gravity * math.cos(TH0)
    ref = -(b.payload * c * b.length**3 / (3 * b.EI)
            + b.mass / b.length * c * b.length**4 / (8 * b.EI))
    assert obs.tip_deflection == pytest.approx(ref, rel=5e-3)


@pytest.mark.parametrize("supply", [6e8, 6e6])
def test_holding_pressures_balance_the_gravity_torque(supply):
    """At θ0 the pressures' torque F ∂y/∂θ equals the weight moment g cosθ (m l/2 + m_p l)
    (1 %; the sag moves the weight by ~0.1 %)."""
    p = Params().replace(supply_pressure=supply, payload=300.0)
    plant = MujocoPlant(p)
    obs = plant.reset(TH0)
    b = p.boom
    torque = b.gravity * math.cos(TH0) * (b.mass * b.length / 2 + b.payload * b.length)
    assert obs.torque == pytest.approx(torque, rel=1e-2)
    assert obs.p1 + obs.p2 == pytest.approx(supply, rel=1e-12)
    for _ in range(50):  # and it stays at rest with the holding spool
        obs = plant.advance(plant.hold_spool)
    assert abs(obs.theta - TH0) < 1e-9 and abs(obs.theta_dot) < 1e-9


# --- open-loop runs, compared ------------------------------------------------------------------

def _run(plant_cls, params, duration=5.0):
    return rollout(plant_cls(params), OpenLoopStep(), theta0=TH0, theta_final=THF,
                   duration=duration)


@pytest.fixture(scope="module")
def hub_runs():
    p = Params()
    return _run(MujocoPlant, p), _run(AnalyticPlant, p)


@pytest.fixture(scope="module")
def beam_runs():
    p = Params().replace(mount="beam")
    return _run(MujocoPlant, p), _run(AnalyticPlant, p)




def test_hub_mount_mujoco_matches_analytic(hub_runs):
    """Hub mount vs the one-mode model with R_1 = 0, same spool, 5 s.

    Measured: θ differs by up to 0.153°; the chain's tip oscillates 0.552 % slower
    (frequency after 2 s); the amplitude envelopes (0.25 s windows) differ by up to 7.3 %.
    Their spread over nearby parameters (EI +1 %, the timestep halved, the payload +1e-9):
    θ 0.153-0.154°, frequency -0.516 % to -0.552 %, envelope 6.5-7.3 % (over the payloads
    0-600 kg and β_e 1e9-2e9, which these runs do not use, the frequency ranges from +0.03 %
    to -0.71 % and the envelope to 27 %). Asserted: θ < 0.2° (1.3x), the frequency
    -0.55 ± 0.2 % (5x the 0.04-point spread), the envelope < 11 % (1.5x)."""
    mj, an = hub_runs
    assert mj.failure is None and an.failure is None
    assert np.degrees(np.max(np.abs(mj.theta - an.theta))) < 0.2
    offset = frequency(mj.t, mj.tip_deflection) / frequency(an.t, an.tip_deflection) - 1.0
    assert offset == pytest.approx(-5.5e-3, abs=2e-3)
    ratio = envelope(mj.t, mj.tip_deflection, 0, 5) / envelope(an.t, an.tip_deflection, 0, 5)
    assert np.all(np.abs(ratio - 1) < 0.11), ratio


def test_beam_mount_mujoco_matches_analytic_while_the_valve_is_open(beam_runs):
    """Beam mount vs the one-mode model with R_1 = F ∂y/∂q1.

    While the valve is open (t < t_close ≈ 1.37 s) the envelopes agree within 15 % (measured
    5 %) and θ within 0.3° (measured 0.25°); the tip frequency after closing within 5 %
    (measured 4.1 %). After closing, the two differ in amplitude (ratio ~2, see the next test):
    one mode cannot represent the boom's local bending under the pin force.
    """
    mj, an = beam_runs
    t_close = mj.t[np.argmax(mj.spool_cmd == 0.0)]
    open_ = mj.t < t_close
    assert np.degrees(np.max(np.abs(mj.theta[open_] - an.theta[open_]))) < 0.3
    ratio = (envelope(mj.t, mj.tip_deflection, 0, 1.25)
             / envelope(an.t, an.tip_deflection, 0, 1.25))
    assert np.all(np.abs(ratio - 1) < 0.15), ratio
    assert frequency(mj.t, mj.tip_deflection) == pytest.approx(
        frequency(an.t, an.tip_deflection), rel=0.05)


def test_beam_mount_envelope_agrees_over_5s_at_the_likely_supply_pressure():
    """At P_s = 6e6 (ERRATA: the likely intended supply) the pin forces are ~10x smaller and the
    beam-mount envelopes agree within 15 % over the whole 5 s (measured 13 %), frequency within
    5 %; θ differs by up to 0.34° (not asserted: the same local-compliance gap)."""
    p = Params().replace(mount="beam", supply_pressure=6e6)
    mj, an = _run(MujocoPlant, p), _run(AnalyticPlant, p)
    ratio = envelope(mj.t, mj.tip_deflection, 0, 5) / envelope(an.t, an.tip_deflection, 0, 5)
    assert np.all(np.abs(ratio - 1) < 0.15), ratio
    assert frequency(mj.t, mj.tip_deflection) == pytest.approx(
        frequency(an.t, an.tip_deflection), rel=0.05)


def test_pin_compliance_explains_the_beam_mount_difference():
    """Static compliance at the pin (x = l1 = 1 m) under a normal point force, against
    P a³ / (3 EI): the N = 10 chain has 80 % of it, the one-mode model 27 % -- so with the
    pin on the boom the oil column (k_h ≈ 1.2e8 N/m) sees a series beam spring (≈ 3e8 N/m) that
    the one-mode model almost misses."""
    p = Params().replace(mount="beam", structural_damping=0.0)
    b = p.boom
    exact = b.l1**3 / (3 * b.EI)
    arm = AnalyticArm(p)
    one_mode = arm.phi_pin**2 / (b.EI * arm.arm.D1)
    h = b.length / b.links
    # one hinge behind the pin: flex_1, its scale 0.934 (the root correction's softer first
    # hinge; 0.997 with the uniform scale of before, 75 %)
    chain = (b.l1 - h / 2) ** 2 / (b.EI / h * first_hinge_scale(p))
    assert one_mode / exact == pytest.approx(0.27, abs=0.01)
    assert chain / exact == pytest.approx(0.80, abs=0.01)


def first_hinge_scale(p):
    from mjflex.mjcf import tune_chain

    return tune_chain(p).stiffness_scales[0]


def test_uncontrolled_run_still_oscillates_after_5s(hub_runs):
    # Fig. 4: "large oscillations which take more than 5 s to die out".
    for traj in hub_runs:
        assert np.ptp(traj.tip_deflection[traj.t >= 4.0]) > 0.05
        assert np.ptp(np.degrees(traj.theta[traj.t >= 4.0])) > 0.5


def test_halving_the_timestep_changes_theta_by_less_than_001_deg(hub_runs):
    fine = _run(MujocoPlant, Params().replace(timestep=5e-5))
    assert np.degrees(np.max(np.abs(fine.theta - hub_runs[0].theta))) < 0.01


def test_identical_runs_are_bit_identical(hub_runs):
    again = _run(MujocoPlant, Params())
    for name in ("theta", "tip_deflection", "p1", "p2", "torque", "spool"):
        assert np.array_equal(getattr(again, name), getattr(hub_runs[0], name)), name


@pytest.mark.parametrize("make", [lambda p: MujocoPlant(p, compiled=False),
                                  lambda p: MujocoPlant(p, compiled=True), AnalyticPlant],
                         ids=["mujoco-reference", "mujoco-compiled", "analytic"])
def test_get_set_state_round_trip_includes_pressures(make):
    # save/restore covers qpos, qvel, the hydraulic state (pressures, spool, supply, ...) and
    # the cavitation count: the continuation is reproduced exactly
    plant = make(Params())
    plant.reset(TH0)
    for _ in range(20):
        plant.advance(4e-5)
    saved = plant.get_state()
    first = [plant.advance(-2e-5) for _ in range(30)]
    plant.set_state(saved)
    second = [plant.advance(-2e-5) for _ in range(30)]
    assert first == second
    assert plant.pressures == (second[-1].p1, second[-1].p2)
    with pytest.raises(ValueError, match="wrong shape"):
        plant.set_state(saved[:-1])


def test_without_end_stops_leaving_the_stroke_stops_the_run_with_a_message():
    # with the end stops off (end_stop_stiffness 0); with them the run goes on against the stop
    # (tests/test_crane_plant.py)
    p = Params().replace(end_stop_stiffness=0.0)
    traj = rollout(MujocoPlant(p), OpenLoopStep(spool=2e-4), theta0=TH0,
                   theta_final=math.radians(89.9), duration=3.0)
    assert traj.failure is not None and "stroke" in traj.failure and "t=" in traj.failure
    assert traj.t[-1] < 3.0
    with pytest.raises(StrokeError, match="cylinder left its stroke at t="):
        rollout(MujocoPlant(p), OpenLoopStep(spool=2e-4), theta0=TH0,
                theta_final=math.radians(89.9), duration=3.0, raise_on_failure=True)


def test_divergence_names_time_and_state():
    # An absurd timestep makes the stiff chain blow up: the run stops with a message.
    p = Params().replace(timestep=0.005, control_rate=200.0)
    traj = rollout(MujocoPlant(p), OpenLoopStep(), theta0=TH0, theta_final=THF, duration=2.0)
    assert traj.failure is not None and traj.failure.startswith("simulation diverged at t=")
    assert "theta=" in traj.failure and "p1=" in traj.failure
    assert issubclass(StrokeError, SimulationError)


@pytest.mark.parametrize("plant_cls", [MujocoPlant, AnalyticPlant])
def test_initial_angle_outside_stroke_is_rejected(plant_cls):
    with pytest.raises(ValueError, match="outside the cylinder stroke"):
        plant_cls(Params()).reset(math.radians(10))

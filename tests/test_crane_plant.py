"""Issue 11 on the plants: the crane's hydraulic layer inside the MuJoCo plant (end stops that
hold, the realistic preset's move time, the paper preset unchanged)."""

import math

import numpy as np
import pytest
from helpers import HeldValve, assert_within_stop_compliance

from mjflex.hydraulics.sizing import rigid_arm_move_time
from mjflex.params import Params
from mjflex.plants.mujoco_plant import MujocoPlant
from mjflex.presets import preset_params
from mjflex.rollout import rollout

QUIET = {"sensor_noise": 0.0, "sensor_resolution": 0.0}
PRESETS = {"realistic": preset_params("realistic").replace(**QUIET),
           "paper-6MPa": Params().replace(supply_pressure=6e6)}




@pytest.mark.parametrize("preset", list(PRESETS))
@pytest.mark.parametrize("direction", [1.0, -1.0], ids=["up", "down"])
def test_a_valve_held_open_into_an_end_stop_goes_on_and_stays_within_its_compliance(
        preset, direction):
    # The piston is driven into the stop with the supply's full force. Bound on the stop's
    # penetration from energy: k δ²/2 <= F δ + KE, F = P_s A_bore (the largest piston force),
    # KE the boom's kinetic energy at contact (J θ̇² / 2, J = m l²/3 + m_p l²); θ then stays
    # within the stroke plus that compliance, and the run reports the time on the stop.
    p = PRESETS[preset]
    h = p.hydraulics
    plant = MujocoPlant(p)
    spool = direction * h.spool_max
    start = math.radians(60.0 if direction > 0 else 30.0)
    traj = rollout(plant, HeldValve(spool), theta0=start, theta_final=start, duration=3.0)
    assert traj.failure is None
    assert plant.end_stop_time > 0.5
    assert_within_stop_compliance(plant, traj, p)


def test_the_stops_damper_takes_the_impact():
    # realistic preset, driven into its top stop: the stop's damper (c_s = 2e6 N·s/m, with the
    # seal friction) takes 27x what the stop alone keeps (measured 1601 J against 59 J: its
    # spring gives back what it stored); > 5x asserted. The boom's bending mode, rung by the
    # impact, then lifts the piston off the stop every cycle (0.5 % structural damping), so
    # θ̇ rings for seconds with or without the damper (40-100 % of the impact rate)
    def stop_energy(p):
        plant = MujocoPlant(p)
        traj = rollout(plant, HeldValve(1e-3), theta0=math.radians(60),
                       theta_final=math.radians(60), duration=3.0)
        assert traj.failure is None and plant.end_stop_time > 0.5
        return plant.end_stop_energy

    p = PRESETS["realistic"]
    damped = stop_energy(p)
    spring = stop_energy(p.replace(end_stop_damping=0.0, friction_coulomb=0.0,
                                   friction_static=0.0, friction_viscous=0.0))
    assert 0.0 <= spring and damped > 5.0 * spring


def test_without_end_stops_leaving_the_stroke_still_ends_the_run():
    p = Params().replace(supply_pressure=6e6, end_stop_stiffness=0.0)
    traj = rollout(MujocoPlant(p), HeldValve(1e-3), theta0=math.radians(60),
                   theta_final=math.radians(60), duration=3.0)
    assert traj.failure is not None and "left its stroke" in traj.failure
    assert traj.meta["failure_kind"] == "end_stop"


@pytest.mark.parametrize("payload", [0.0, 600.0])
def test_the_realistic_valve_held_open_moves_30_to_60_deg_in_1_to_2_s(payload):
    # DESIGN: the realistic valve is sized so the fully open valve takes 1-2 s; the quasi-static
    # sizing estimate leaves out the acceleration and the valve's lag, so the plant may take up
    # to 10 % longer than it, never less
    p = PRESETS["realistic"].replace(payload=payload)
    traj = rollout(MujocoPlant(p), HeldValve(p.hydraulics.spool_max),
                   theta0=math.radians(30), theta_final=math.radians(60), duration=2.5)
    reached = traj.t[np.argmax(traj.theta >= math.radians(60))]
    assert 1.0 <= reached <= 2.0
    estimate = rigid_arm_move_time(p, math.radians(30), math.radians(60))
    assert estimate <= reached <= 1.1 * estimate

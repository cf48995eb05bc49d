"""End stops that stop (issue 19 item 3): the stop law against MuJoCo's constraint solver, the
stop's energy books, and the paper preset's 600 MPa held at a stroke end on every plant."""

import json
import math

import mujoco
import numpy as np
import pytest

from mjflex.cli import main
from mjflex.hydraulics import CylinderGeometry
from mjflex.hydraulics.end_stop import STOP_TRAVEL, stop_impedance, stop_penetration
from mjflex.hydraulics.stepper import CYLINDER_DTYPE, STATE_FIELDS, STOP_ENERGY
from mjflex.params import Params
from mjflex.plants.engine import book_stops, stop_slopes
from mjflex.plants.stops import StopSpec, compile_with_stops
from mjflex.simulate import RunSpec, run

DEG = math.radians
SLIDE = """<mujoco><option timestep="1e-4" gravity="0 0 0" integrator="implicitfast"/>
<worldbody><body name="b"><joint name="s" type="slide" axis="1 0 0" range="-1 1"
limited="false"/><geom type="sphere" size="0.1" mass="1000" contype="0" conaffinity="0"/>
</body></worldbody><actuator><general name="cyl_s" joint="s" gainprm="1" biastype="affine"
biasprm="0 0 0"/></actuator></mujoco>"""
MASS = 1000.0  # kg, the slide's


def _slide(stiffness: float, damping: float) -> mujoco.MjModel:
    stops = [StopSpec("cyl_s", "joint", "s", -1.0, 1.0, stiffness, damping)]
    return compile_with_stops(mujoco.MjSpec.from_string(SLIDE), stops)


def _record(model: mujoco.MjModel, stiffness: float, damping: float) -> np.ndarray:
    cyl = np.zeros(1, CYLINDER_DTYPE)
    cyl["y_min"], cyl["y_max"], cyl["stop_sensor"] = -1.0, 1.0, model.sensor_adr[0]
    cyl["stop_constraint"] = 1.0
    cyl["end_stop_stiffness"], cyl["end_stop_damping"] = stiffness, damping
    return cyl


def _step(m, d, cyl, state, force: float = 0.0) -> None:
    """One physics step as the engine takes it: the stop's spring in MuJoCo's constraint, its
    damper as the actuator's velocity slope (implicit), the stop's work booked."""
    act, slopes = np.array([0]), np.zeros(1)
    stop_slopes(cyl, d.actuator_length, d.actuator_velocity, act, slopes)
    d.ctrl[0] = force
    m.actuator_biasprm[0, 2] = slopes[0]
    v = d.actuator_velocity.copy()
    mujoco.mj_step2(m, d)
    mujoco.mj_step1(m, d)
    book_stops(cyl, state, d.sensordata, d.actuator_length, v, slopes, d.actuator_velocity,
               act, m.opt.timestep)


def test_impedance_is_mujocos_sigmoid():
    # d(0) = 0.9, d(travel) = 0.9999, the midpoint halfway, monotonic
    assert stop_impedance(0.0) == 0.9 and stop_impedance(STOP_TRAVEL) == 0.9999
    assert stop_impedance(0.5 * STOP_TRAVEL) == pytest.approx(0.5 * (0.9 + 0.9999), rel=1e-12)
    d = [stop_impedance(x) for x in np.linspace(0.0, 2 * STOP_TRAVEL, 41)]
    assert np.all(np.diff(d) >= 0.0)


@pytest.mark.parametrize("force", [1e4, 1e5, 1e6, 1.2e7])
def test_static_penetration_is_the_stop_law(force):
    """A mass pushed into the stop with ``force`` comes to rest where the law says,
    :func:`stop_penetration` (bisection on k(δ) δ = F): MuJoCo's constraint solver and the
    closed form agree to 1e-6 relative (measured <= 9e-10: the solver's tolerance 1e-8); the
    sensor reads the force to 1e-9 (measured 7.6e-13). 12 MN, the paper's 600 MPa on A_bore,
    stops 1.8 mm in."""
    m = _slide(1e8, 2e6)
    d = mujoco.MjData(m)
    cyl, state = _record(m, 1e8, 2e6), np.zeros((1, len(STATE_FIELDS)))
    d.qpos[0] = 0.999
    mujoco.mj_forward(m, d)
    for _ in range(30_000):
        _step(m, d, cyl, state, force)
    assert abs(d.qvel[0]) < 1e-9
    assert d.qpos[0] - 1.0 == pytest.approx(stop_penetration(force, 1e8), rel=1e-6)
    assert d.sensordata[0] == pytest.approx(force, rel=1e-9)
    assert d.qpos[0] - 1.0 < 1.5 * STOP_TRAVEL


@pytest.mark.parametrize("damping", [0.0, 2e6])
def test_the_stops_energy_is_the_kinetic_energy_it_took(damping):
    """A 1000 kg mass hits the stop at 2 m/s, no other force: the kinetic energy before equals
    the kinetic energy after plus the energy booked on the stop (engine.book_stops: the
    constraint's spring and the damper the actuator applies), to 1e-9 of it (the step's
    m Δv = dt f makes the books exact up to round-off). Elastic (no damping) the stop gives back
    what it took; damped it keeps most."""
    m = _slide(1e8, damping)
    d = mujoco.MjData(m)
    cyl, state = _record(m, 1e8, damping), np.zeros((1, len(STATE_FIELDS)))
    d.qpos[0], d.qvel[0] = 0.99, 2.0
    mujoco.mj_forward(m, d)
    before = 0.5 * MASS * d.qvel[0] ** 2
    for _ in range(20_000):
        _step(m, d, cyl, state)
    after = 0.5 * MASS * d.qvel[0] ** 2
    assert before - after == pytest.approx(state[0, STOP_ENERGY], abs=1e-9 * before)
    if damping == 0.0:  # it bounced off both stops at full speed
        assert abs(state[0, STOP_ENERGY]) < 1e-3 * before
    else:
        assert d.qvel[0] < 0.0 and state[0, STOP_ENERGY] > 0.9 * before


def _penetration(traj, params: Params) -> float:
    g = CylinderGeometry.from_params(params.boom, params.hydraulics)
    return float(max(np.max(traj.y) - g.y_max, g.y_min - np.min(traj.y)))


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_the_paper_presets_600_mpa_is_held_at_the_stroke_end(plant):
    """The valve held fully open at 600 MPa (the paper's supply) drives the piston into its
    stop: the run goes on (status end_stop, no failure) and the piston stops within the law's
    penetration under the largest piston force A_bore P_s (1.8 mm), plus 20 % for the impact;
    before, the chain's piston went 58 mm through its stop and the run ended diverged."""
    params = Params()
    spec = RunSpec(plant=plant, controller="open-loop", params=params, theta0=DEG(30),
                   theta_final=DEG(89), options={"spool": params.hydraulics.spool_max},
                   duration=1.0)
    result = run(spec)
    traj = result.trajectory
    assert traj.failure is None and result.metrics["status"] == "end_stop"
    assert result.metrics["end_stop_time_s"] > 0.05
    assert result.metrics["end_stop_energy_j"] > 0.0
    force = params.hydraulics.area_bore * params.hydraulics.supply_pressure
    assert 0.0 < _penetration(traj, params) < 1.2 * stop_penetration(force, 1e8)


def test_the_issues_run_ends_end_stop_with_exit_0(capsys):
    """`simulate --theta0 20 --theta-final 70` on the paper preset (issue 19): the controller
    overshoots into the head stop; before it ended `diverged` with exit 1."""
    code = main(["simulate", "--theta0", "20", "--theta-final", "70", "--duration", "2.5",
                 "--json", "-", "--quiet"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["status"] == "end_stop"
    assert out["end_stop_time_s"] > 0.0 and out["end_stop_energy_j"] > 0.0

"""The hydraulic layer on any model (mjflex.plants.mujoco_plant with model=,
mjflex.plants.cylinders, mjflex.model_sim, simulate --model)."""

import json
import math

import mujoco
import numpy as np
import pytest

from mjflex.cli import main
from mjflex.hydraulics import CylinderGeometry
from mjflex.hydraulics.stepper import P1, P2
from mjflex.knuckle import MODEL_PATH
from mjflex.mjcf import tune_chain
from mjflex.params import Params
from mjflex.plants import engine
from mjflex.plants.cylinders import ModelError, declared_cylinders, load_mjcf
from mjflex.plants.mujoco_plant import MujocoPlant, mujoco_warnings

KNUCKLE = str(MODEL_PATH)
needs_engine = pytest.mark.skipif(not engine.available(), reason="compiled engine unavailable")

# Two blocked pistons (1e12 kg on slide joints, no gravity), each cylinder with its own
# parameters declared in the model; cyl_b's valve_model as text, its clamp off.
PISTONS = """<mujoco>
  <option timestep="1e-4" gravity="0 0 0"/>
  <custom>
    <numeric name="cyl_a/area_bore" data="0.01"/>
    <numeric name="cyl_a/area_rod" data="0.004"/>
    <numeric name="cyl_a/beta_e" data="1e9"/>
    <numeric name="cyl_b/beta_e" data="2e9"/>
    <numeric name="cyl_b/flow_gain" data="0.002"/>
    <numeric name="cyl_b/pressure_clamp" data="0"/>
    <text name="cyl_b/valve_model" data="ideal"/>
  </custom>
  <worldbody>
    <body name="a"><joint name="a" type="slide" axis="1 0 0" range="0 1" limited="false"/>
      <inertial pos="0 0 0" mass="1e12" diaginertia="1 1 1"/></body>
    <body name="b" pos="0 1 0"><joint name="b" type="slide" axis="1 0 0" range="0 0.5"
      limited="false"/><inertial pos="0 0 0" mass="1e12" diaginertia="1 1 1"/></body>
  </worldbody>
  <actuator>
    <general name="cyl_a" joint="a" gainprm="1" biastype="affine"/>
    <general name="cyl_b" joint="b" gainprm="1" biastype="affine"/>
  </actuator>
  <keyframe><key qpos="0.4 0.2"/></keyframe>
</mujoco>"""


def _compile(xml: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(xml)


def _flexarm_as_model(params: Params) -> mujoco.MjModel:
    """models/flexarm.xml's chain with its cylinder declared the documented way (actuator
    renamed cyl_main, the stroke as the tendon's range)."""
    g = CylinderGeometry.from_params(params.boom, params.hydraulics)
    xml = tune_chain(params).xml
    xml = xml.replace('<general name="cylinder"', '<general name="cyl_main"')
    xml = xml.replace('<spatial name="cylinder"', f'<spatial name="cylinder" range="{g.y_min!r} '
                      f'{g.y_max!r}" limited="false"')
    return _compile(xml)


def test_on_the_flexarm_it_is_the_single_boom_plant(params):
    # Independent reference: MujocoPlant (the first-stage plant, tested against beam theory and
    # the analytic arm) on the same chain. The generic equilibrium (driven rows by least
    # squares, elastic rows by their springs), the generic tip deflection (shadow kinematics)
    # and the engine on the declared cylinder reproduce it on an open-loop valve step (open
    # 0.7 s, closed 0.8 s) to round-off: θ 1e-12 rad, pressures 1e-12 relative, tip 1e-12 m.
    ref = MujocoPlant(params)
    plant = MujocoPlant(params, model=_flexarm_as_model(params), observation="model")
    a, b = ref.reset(math.radians(30.0)), plant.reset(math.radians(30.0))
    for k in range(1500):
        spool = 2e-5 if k < 700 else 0.0
        a, b = ref.advance(spool), plant.advance(spool)
        if k % 100 == 0 or k == 1499:
            assert abs(a.theta - b.theta) < 1e-12
            assert abs(a.tip_deflection - b.tip_deflection) < 1e-12
            assert b.p1 == pytest.approx(a.p1, rel=1e-12) and b.p2 == pytest.approx(a.p2,
                                                                                    rel=1e-12)
            assert b.torque == pytest.approx(a.torque, rel=1e-10)
            assert b.root_moment == pytest.approx(a.root_moment, rel=1e-8, abs=1e-6)
    assert b.theta > math.radians(35.0)  # it moved
    assert plant.hold_spool == pytest.approx(ref.hold_spool, rel=1e-10)


def test_rest_is_a_static_equilibrium_by_virtual_work():
    # The reset's holding forces against an independent statement of equilibrium: with the
    # potential V(q) (gravity + hinge springs, MuJoCo's energy, not its forces), ∂V/∂q = Jᵀ F
    # on every joint (central differences, h = 1e-6: error ~1e-8 of the forces); and held by
    # the holding spools the knuckle boom stays put (ideal valve at the leakage-balanced null).
    plant = MujocoPlant(model=KNUCKLE)
    obs0 = plant.reset()
    m = plant.model
    forces = plant.cylinder_forces()
    jac = plant._moments().copy()
    gen = jac.T @ forces
    em = mujoco.MjModel.from_xml_path(KNUCKLE)
    em.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    d = mujoco.MjData(em)
    q0 = plant.data.qpos.copy()

    def potential(q):
        d.qpos[:] = q
        mujoco.mj_kinematics(em, d)
        mujoco.mj_comPos(em, d)
        mujoco.mj_energyPos(em, d)
        return d.energy[0]

    h = 1e-6
    grad = np.array([(potential(q0 + h * e) - potential(q0 - h * e)) / (2 * h)
                     for e in np.eye(m.nq)])
    np.testing.assert_allclose(grad, gen, atol=1e-6 * np.max(np.abs(gen)))
    assert np.all(forces > 1e4)  # both cylinders push (the bore side holds the load)
    q_start = plant.data.qpos.copy()
    for _ in range(500):
        obs = plant.advance(plant.hold_spools)
    assert np.max(np.abs(plant.data.qpos - q_start)) < 1e-12
    assert obs.p1 == pytest.approx(obs0.p1, rel=1e-12)


def _drive(plant, ticks, k0=0):
    out = []
    for k in range(k0, k0 + ticks):
        out.append(plant.advance([2e-5 if k < 150 else 0.0, -1e-5 if k % 80 < 40 else 1e-5]))
    return out


@needs_engine
def test_compiled_equals_python_bit_for_bit():
    # both cylinders moving, different spools: the compiled tick loop and the plain-Python
    # reference step the same physics (engine docstring) -> identical states
    fast = MujocoPlant(compiled=True, model=KNUCKLE)
    ref = MujocoPlant(compiled=False, model=KNUCKLE)
    assert fast.compiled and not ref.compiled
    fast.reset(), ref.reset()
    a, b = _drive(fast, 200), _drive(ref, 200)
    assert a == b
    np.testing.assert_array_equal(fast.get_state(), ref.get_state())
    assert abs(a[-1].theta - a[0].theta) > 1e-3  # it moved


@needs_engine
def test_batched_with_the_single_boom_equals_one_by_one(params):
    # rollout_many's lockstep path (engine.step_batch: one plant per core) with plants of one
    # and of two cylinders side by side gives each the states it gets stepped alone
    batch = [MujocoPlant(model=KNUCKLE), MujocoPlant(model=KNUCKLE), MujocoPlant(params)]
    alone = [MujocoPlant(model=KNUCKLE), MujocoPlant(model=KNUCKLE)]
    for p in batch[:2] + alone:
        p.reset()
    batch[2].reset(math.radians(30.0))
    cache: dict = {}
    for _ in range(100):
        batch[0].command([2e-5, 1e-5])
        batch[1].command(-1e-5)
        batch[2].command(2e-5)
        clamped = engine.step_batch([p.stepper for p in batch], [10, 10, 10], cache)
        for p, c in zip(batch, clamped, strict=True):
            p.finish_tick(c)
        alone[0].advance([2e-5, 1e-5])
        alone[1].advance(-1e-5)
    for p, q in zip(batch[:2], alone, strict=True):
        np.testing.assert_array_equal(p.get_state(), q.get_state())


def test_state_round_trip():
    plant = MujocoPlant(model=KNUCKLE)
    plant.reset(math.radians(25.0))
    _drive(plant, 60)
    saved = plant.get_state()
    first = _drive(plant, 60, 60)
    plant.set_state(saved)
    np.testing.assert_array_equal(plant.get_state(), saved)
    assert _drive(plant, 60, 60) == first
    other = MujocoPlant(model=KNUCKLE)  # a fresh plant restored to it continues the same
    other.reset()
    other.set_state(saved)
    assert _drive(other, 60, 60) == first
    with pytest.raises(ValueError, match="wrong shape"):
        plant.set_state(saved[:-1])


def test_reset_poses_keyframe_joints_and_root():
    plant = MujocoPlant(model=KNUCKLE)
    m = plant.model
    obs = plant.reset()
    assert obs.theta == pytest.approx(m.key_qpos[0][0], abs=1e-15)  # the first keyframe
    knuckle = m.jnt_qposadr[m.joint("knuckle").id]
    plant.reset(math.radians(40.0), joints={"knuckle": math.radians(-10.0)})
    assert plant.data.qpos[0] == math.radians(40.0)
    assert plant.data.qpos[knuckle] == math.radians(-10.0)
    assert plant.data.time == 0.0 and plant.end_stop_time == 0.0
    with pytest.raises(ModelError, match="elastic"):
        plant.reset(joints={"boom_flex_1": 0.1})
    with pytest.raises(ModelError, match="no joint 'nope'"):
        plant.reset(joints={"nope": 0.1})
    with pytest.raises(ValueError, match="cyl_boom at y = .* outside its stroke"):
        plant.reset(math.radians(80.0))


def test_two_cylinders_with_their_own_parameters():
    # Each cylinder gets what the model declares for it and the plant's Params for the rest;
    # against the closed form of a blocked piston: dP1/dt = β Q1 / V1, dP2/dt = −β Q2 / V2
    # with Q = k_q x √Δp across the open lands and V1 = A1 (y − y_min) + V0,
    # V2 = A2 (y_max − y) + V0, each cylinder with its own β, k_q, areas and stroke. Over one
    # 1 ms tick the pressures move 0.1 % of the land's Δp, so the rate is constant to 1e-3.
    params = Params().replace(supply_pressure=2e7, leakage=0.0)
    plant = MujocoPlant(params, model=_compile(PISTONS))
    a, b = plant.cylinders
    assert (a["area_bore"], a["area_rod"], a["beta_e"]) == (0.01, 0.004, 1e9)
    assert (b["beta_e"], b["flow_gain"], b["clamp"]) == (2e9, 0.002, 0.0)
    h = params.hydraulics
    assert (b["area_bore"], b["area_rod"], a["flow_gain"]) == (h.area_bore, h.area_rod,
                                                               h.flow_gain)
    assert a["dead_volume"] == b["dead_volume"] == h.dead_volume
    assert (a["y_min"], a["y_max"], b["y_min"], b["y_max"]) == (0.0, 1.0, 0.0, 0.5)
    plant.reset()
    before = plant.hydraulic_state[:, :2].copy()
    np.testing.assert_allclose(before.sum(axis=1), 2e7, rtol=1e-12)  # null: P1 + P2 = P_s
    spools = (2e-6, -1e-6)
    plant.advance(spools)
    dt = plant.steps_per_tick * plant.dt
    ps = 2e7
    for c, x, y, p, p_new in zip(plant.cylinders, spools, (0.4, 0.2), before,
                                 plant.hydraulic_state, strict=True):
        p1, p2 = p
        v1 = c["area_bore"] * (y - c["y_min"]) + c["dead_volume"]
        v2 = c["area_rod"] * (c["y_max"] - y) + c["dead_volume"]
        if x > 0:  # supply -> bore, rod -> tank
            q1, q2 = c["flow_gain"] * x * math.sqrt(ps - p1), c["flow_gain"] * x * math.sqrt(p2)
        else:  # bore -> tank, supply -> rod
            q1, q2 = c["flow_gain"] * x * math.sqrt(p1), c["flow_gain"] * x * math.sqrt(ps - p2)
        assert p_new[P1] - p1 == pytest.approx(dt * c["beta_e"] * q1 / v1, rel=1e-3)
        assert p_new[P2] - p2 == pytest.approx(-dt * c["beta_e"] * q2 / v2, rel=1e-3)
    assert abs(plant.data.qpos[0] - 0.4) < 1e-12  # blocked


def test_command_one_spool_per_cylinder_or_the_first():
    plant = MujocoPlant(model=KNUCKLE)
    plant.reset()
    plant.command(1e-5)  # a number: the first cylinder, the others hold
    np.testing.assert_array_equal(plant.stepper.spool, [1e-5, plant.hold_spools[1]])
    plant.command([1e-5, -2e-5])
    np.testing.assert_array_equal(plant.stepper.spool, [1e-5, -2e-5])
    with pytest.raises(ValueError, match="one number or 2"):
        plant.command([1e-5, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        plant.command([math.nan, 0.0])


def _model_with(custom: str = "", actuator: str = "", tendon: str = 'range="0.5 1.5"') -> str:
    actuator = actuator or '<general name="cyl_x" tendon="cyl_x" gainprm="1" biastype="affine"/>'
    return f"""<mujoco><option gravity="0 0 0"/><custom>{custom}</custom>
      <worldbody><site name="s0" pos="0 0 0"/>
        <body name="b"><joint name="j" type="slide" axis="0 0 1"/>
          <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><site name="s1" pos="0 0 1"/>
        </body></worldbody>
      <tendon><spatial name="cyl_x" {tendon} limited="false"><site site="s0"/>
        <site site="s1"/></spatial></tendon>
      <actuator>{actuator}</actuator></mujoco>"""


@pytest.mark.parametrize(
    ("xml", "match"),
    [
        (_model_with(actuator='<general name="other" tendon="cyl_x"/>'), "declares no cylinder"),
        (_model_with('<numeric name="cyl_x/beta" data="1e9"/>'),
         "'beta' is not a hydraulic parameter (did you mean 'beta_e'"),
        (_model_with('<numeric name="cyl_y/beta_e" data="1e9"/>'), "cyl_y/beta_e names no cyl"),
        (_model_with('<numeric name="cyl_x/beta_e" data="1e9 2e9"/>'), "expected one number"),
        (_model_with('<numeric name="cyl_x/valve_model" data="1"/>'), "declare it as <text"),
        (_model_with('<text name="cyl_x/beta_e" data="big"/>'), "declare it as <numeric"),
        (_model_with('<numeric name="cyl_x/counterbalance" data="2"/>'), "declare 1 or 0"),
        (_model_with('<numeric name="cyl_x/theta_max" data="1"/>'), "range, not theta_max"),
        (_model_with('<numeric name="cyl_x/area_rod" data="1"/>'),
         "cylinder cyl_x: area_rod must be < area_bore"),
        (_model_with(actuator='<general name="cyl_x" tendon="cyl_x" gainprm="1"/>'),
         'biastype="affine"'),
        (_model_with(actuator='<general name="cyl_x" tendon="cyl_x" gainprm="1" '
                              'biastype="affine" ctrlrange="-1 1"/>'), "ctrlrange"),
        (_model_with(actuator='<motor name="cyl_x" tendon="cyl_x" gear="2"/>'), 'gear="1"'),
        (_model_with(tendon=""), 'needs its stroke as range="y_min y_max"'),
    ],
)
def test_malformed_declarations_are_refused_with_one_line(xml, match):
    with pytest.raises(ModelError) as info:
        declared_cylinders(_compile(xml), Params())
    text = str(info.value)
    assert match in text and "\n" not in text


def test_bad_models_are_refused_with_one_line(tmp_path):
    with pytest.raises(ModelError, match="no such file"):
        load_mjcf(tmp_path / "missing.xml")
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body></worldbody></mujoco>")
    with pytest.raises(ModelError, match="does not compile") as info:
        load_mjcf(broken)
    assert "\n" not in str(info.value)
    hinge = _model_with(actuator='<general name="cyl_x" joint="j" gainprm="1" '
                                 'biastype="affine"/>').replace('type="slide"', 'type="hinge"')
    with pytest.raises(ModelError, match="not a slide joint"):
        MujocoPlant(model=_compile(hinge))
    free = _model_with().replace('<joint name="j" type="slide" axis="0 0 1"/>',
                                 '<freejoint name="j"/>')
    with pytest.raises(ModelError, match="free or ball joint"):
        MujocoPlant(model=_compile(free))
    # a driven joint no cylinder acts on cannot rest
    loose = PISTONS.replace('<general name="cyl_b" joint="b" gainprm="1" biastype="affine"/>',
                            "").replace('<numeric name="cyl_b/beta_e" data="2e9"/>', "")
    loose = loose.replace('<numeric name="cyl_b/flow_gain" data="0.002"/>', "").replace(
        '<numeric name="cyl_b/pressure_clamp" data="0"/>', "").replace(
        '<text name="cyl_b/valve_model" data="ideal"/>', "").replace(
        'gravity="0 0 0"', 'gravity="-9.81 0 0"')
    with pytest.raises(ModelError, match="cannot hold joint 'b'"):
        MujocoPlant(model=_compile(loose)).reset()


def test_open_loop_on_the_knuckle_moves_the_boom_and_the_jib_holds():
    # the open-loop step drives the first cylinder (the boom's) toward the target and closes
    # the valve on the tick θ crosses it
    from mjflex.model_sim import run_model

    result = run_model(KNUCKLE, theta_final=math.radians(45.0), duration=1.5)
    traj = result.trajectory
    assert traj.failure is None
    assert np.max(traj.theta) >= math.radians(45.0)
    closed = np.flatnonzero(traj.spool_cmd == 0.0)
    assert closed.size and traj.theta[closed[0]] >= math.radians(45.0)
    assert traj.theta[closed[0] - 1] < math.radians(45.0)
    assert result.metrics["end_stop_time_s"] == 0.0


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_model_open_loop_runs_clean(capsys, tmp_path):
    before = len(mujoco_warnings())
    path = tmp_path / "run.json"
    code, out, err = run(capsys, "simulate", "--model", KNUCKLE, "--controller", "open-loop",
                         "--quiet", "--json", str(path))
    assert code == 0 and out == ""
    assert "warning" not in err.lower() and "Traceback" not in err
    assert len(mujoco_warnings()) == before  # MuJoCo warned nothing
    rec = json.loads(path.read_text())
    assert rec["status"] in ("settled", "not_settled") and rec["failure"] is None
    p = rec["params"]
    assert p["plant"] == "model" and p["model"] == KNUCKLE and p["controller"] == "open-loop"
    assert [c["name"] for c in p["cylinders"]] == ["cyl_boom", "cyl_jib"]
    assert p["cylinders"][1]["declared"] == ["area_bore", "area_rod"]
    assert p["theta0_deg"] == pytest.approx(30.0) and p["theta_final_deg"] == pytest.approx(60.0)
    assert rec["steps"] == 50000 and rec["overshoot_pct"] > 0.0


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--model", "/nonexistent/k.xml", "--controller", "open-loop"], "no such file"),
        (["--model", str(MODEL_PATH.parent / "flexarm.xml"), "--controller", "open-loop"],
         "initial angle 0 deg is outside the cylinder stroke"),  # its cylinder, no keyframe
        (["--model", KNUCKLE, "--controller", "backstepping"],
         "--controller backstepping does not run on --model"),
        (["--model", KNUCKLE, "--controller", "open-loop", "--theta-final", "85"],
         "target angle 85 deg puts cyl_boom"),
        (["--model", KNUCKLE, "--controller", "open-loop", "--set", "links=20"],
         "--set links does not apply with --model"),
        (["--model", KNUCKLE, "--controller", "open-loop", "--plant", "analytic"],
         "--plant analytic does not apply"),
    ],
)
def test_simulate_model_bad_input_is_one_line(capsys, argv, match):
    code, out, err = run(capsys, "simulate", *argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and match in lines[0], err
    assert lines[0].startswith("mjflex: error:")


def test_simulate_model_malformed_declaration(capsys, tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text(MODEL_PATH.read_text().replace('name="cyl_jib/area_rod"',
                                                  'name="cyl_jib/area_rood"'))
    code, _, err = run(capsys, "simulate", "--model", str(bad), "--controller", "open-loop")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "cyl_jib/area_rood: 'area_rood' is not a hydraulic parameter" in err

"""Cranes as built (issue 21): the ``realistic`` and ``mobile`` presets checked against closed forms
and conservation, not against the plant's own functions.

- the cylinder is sized: 600 kg at theta_min needs 60-80 % of supply_pressure;
- a compensated section passes the same flow whatever the load (the law within 2 %, the lift at
  half spool within 5 % between 0 and 600 kg, the issue's target);
- the load-sensing pump sits at its standby with the spool centred and at the load + its margin
  while lifting;
- the counterbalance valve meters the load down as its closed form says;
- the pump draws < 2 kW at rest; leakage and pump flow are as built;
- the energy books close within 0.5 % of their largest term over a 20 s move and hold;
- a held piston sticks (MuJoCo's frictionloss), and a mass on a slope breaks away at F_s.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from mjflex.hydraulics.friction import stribeck_excess
from mjflex.hydraulics.geometry import cylinder_length_derivatives
from mjflex.hydraulics.stepper import CBV, PUMP_E, SUPPLY, cylinder_record, port_state
from mjflex.hydraulics.valve import compensated_flows
from mjflex.plants import MujocoPlant
from mjflex.plants.stops import StopSpec, configure_friction
from mjflex.presets import preset_params
from mjflex.simulate import RunSpec, run
from mjflex.timeline import Move, PayloadChange, Timeline, TipForce

CRANES = ("realistic", "mobile")
G = 9.81


def _plant(preset: str, **changes) -> MujocoPlant:
    return MujocoPlant(preset_params(preset).replace(**changes))


def _hold_force(preset: str, payload: float, theta: float) -> float:
    plant = _plant(preset, payload=payload)
    plant.reset(theta)
    return float(plant.static_equilibrium()[0])


@pytest.mark.parametrize("preset", CRANES)
def test_the_heaviest_payload_at_the_worst_angle_needs_60_to_80_percent_of_supply(preset):
    # 600 kg at the lowest angle a run may start at (theta_min + 0.5 deg, inside the stops):
    # the bore pressure that holds it with the rod side at tank, F / A_bore (measured 63.4 %;
    # the counterbalance setting 1.33x it)
    p = preset_params(preset)
    h = p.hydraulics
    force = _hold_force(preset, 600.0, h.theta_min + math.radians(0.5))
    share = force / h.area_bore / h.supply_pressure
    assert 0.60 <= share <= 0.80, share
    # and the counterbalance valve's setting is at least 1.3x that bore pressure (Sun's rule)
    assert h.counterbalance_pressure >= 1.3 * force / h.area_bore


@pytest.mark.parametrize("preset", CRANES)
def test_leakage_and_pump_flow_are_as_built(preset):
    p = preset_params(preset)
    h = p.hydraulics
    worst = h.supply_pressure  # the largest pressure across the piston
    assert h.leakage * worst * 60000.0 < 0.01  # L/min: well under 0.1 L/min
    # the pump delivers more than the fully open valve asks, extending with no load at 90 deg
    plant = _plant(preset, payload=0.0)
    plant.reset(h.theta_max - math.radians(1.0))
    c = plant.cylinders[0]
    opening = h.spool_max - h.valve_deadband
    pr = h.tank_pressure
    q1n, _, _, _, q_supply, _, _ = port_state(c, 0.1e6 + pr, pr, opening, h.supply_pressure)
    assert h.pump_max_flow > q_supply > 0.0


def test_a_compensated_section_passes_its_flow_whatever_the_load():
    # the law: with the supply the pump's margin above the load, the meter-in flow is the
    # spool's, k x √Δp_c, for any load pressure (within 2 %: here exactly); an uncompensated
    # orifice would pass √((P_s − P_L)/P_s) of it, 40 % less at a 16 MPa load on 25 MPa
    h = preset_params("mobile").hydraulics
    c = cylinder_record(h, MujocoPlant(preset_params("mobile")).geometry)
    x = 0.5 * (h.spool_max - h.valve_deadband)
    expected = h.flow_gain * x * math.sqrt(h.compensator_dp)
    for load in np.linspace(0.0, 0.8 * h.supply_pressure, 9):
        ps = load + h.ls_margin - h.pump_droop  # the pump at full delivery
        q1, _, _, _, q_supply, _, _ = port_state(c, load, 0.2e6, x, ps)
        assert q1 == pytest.approx(expected, rel=0.02)
        assert q_supply == pytest.approx(q1, rel=1e-12)
    # starved (supply within Δp_c of the load) it passes the orifice's √(P_s − P_L)
    q_starved, _ = compensated_flows(10e6, 0.0, x, h.flow_gain, 10.3e6, 0.0, h.compensator_dp)
    assert q_starved == pytest.approx(h.flow_gain * x * math.sqrt(0.3e6), rel=1e-12)


def _lift_speed(preset: str, payload: float, spool: float) -> float:
    """Mean piston speed [m/s] over 0.5-2.5 s with the spool held at ``spool`` from 30 deg
    (whole cycles of the ~1.7 Hz oil-column ringing averaged out)."""
    plant = _plant(preset, payload=payload)
    plant.reset(math.radians(30.0))
    ys = []
    for _ in range(2500):
        plant.advance(spool)
        ys.append(float(plant.data.actuator_length[0]))
    return (ys[-1] - ys[499]) / 2.0


def test_mobile_lifts_at_half_spool_at_the_same_speed_with_0_and_600_kg():
    # the target: within 5 % (measured 2.1 %: 121.0 vs 118.5 mm/s; the 600 kg boom's
    # pressure peaks touch the 25 MPa cut-off, where the compensator runs out of margin). The
    # closed form of the section, Q / A_bore = k (x − d) √Δp_c / A_bore = 120.6 mm/s
    h = preset_params("mobile").hydraulics
    spool = 0.5 * h.spool_max
    expected = h.flow_gain * (spool - h.valve_deadband) * math.sqrt(h.compensator_dp) / (
        h.area_bore)
    light, heavy = _lift_speed("mobile", 0.0, spool), _lift_speed("mobile", 600.0, spool)
    assert abs(heavy - light) / light < 0.05
    assert light == pytest.approx(expected, rel=0.02)
    # the servo-proportional valve of realistic slows with the load (√Δp): by more than 5 %
    # (measured 214 vs 157 mm/s, 27 %)
    r = preset_params("realistic").hydraulics
    light_r = _lift_speed("realistic", 0.0, 0.5 * r.spool_max)
    heavy_r = _lift_speed("realistic", 600.0, 0.5 * r.spool_max)
    assert (light_r - heavy_r) / light_r > 0.05


def test_the_load_sensing_pump_holds_its_standby_and_its_margin():
    h = preset_params("mobile").hydraulics
    plant = _plant("mobile", payload=400.0)
    plant.reset(math.radians(40.0))
    for _ in range(200):  # 0.2 s with every section in neutral
        plant.advance(0.0)
    ps = plant.hydraulic_state[0, SUPPLY]
    # standby: P_r + standby with no draw (the regulator's zero-delivery point)
    assert ps == pytest.approx(h.tank_pressure + h.standby_pressure, abs=0.01 * h.pump_droop)
    # lifting at half spool: the supply rides the load pressure + margin, less the regulator's
    # droop at the delivery (Δ Q/Q_max), averaged over whole ringing cycles (0.5-2.5 s)
    margins = []
    for k in range(2500):
        plant.advance(0.5 * h.spool_max)
        if k >= 500:
            margins.append(plant.hydraulic_state[0, SUPPLY] - plant.pressures[0])
    q = h.flow_gain * (0.5 * h.spool_max - h.valve_deadband) * math.sqrt(h.compensator_dp)
    expected = h.ls_margin - h.pump_droop * q / h.pump_max_flow
    assert np.mean(margins) == pytest.approx(expected, abs=0.05e6)


def _cbv_closed_form(preset: str, theta: float, spool: float) -> tuple[float, float, float]:
    """(P1, P2, c) of a steady lowering at ``theta`` with the spool at ``spool`` < 0, from the
    textbook equations: meter-in to the rod side Q = k x √(P_s − P2) (the on-demand pump at
    P_set − Δ Q/Q_max), the bore's outflow A_bore v = c r k x √P1 through the counterbalance
    valve and the meter-out land (r = meter_out_ratio), the rigid boom's load F = M0 cos θ /
    (∂y/∂θ) against P1 A_bore − P2 A_rod and the seal friction F_c + b|v| (opposing the
    descent), and the valve's law c = (P1 + r_p P2 − P_set) / band."""
    p = preset_params(preset)
    b, h = p.boom, p.hydraulics
    x = abs(spool) - h.valve_deadband
    _, dy, _, _ = cylinder_length_derivatives(theta, b.l0, b.l1, b.alpha, 0.0)
    load = G * (b.mass * b.length / 2 + b.payload * b.length) * math.cos(theta) / dy

    def mismatch(p2: float) -> float:
        ps = h.supply_pressure
        for _ in range(20):
            q = h.flow_gain * x * math.sqrt(max(ps - p2, 0.0))
            ps = h.supply_pressure - h.pump_droop * q / h.pump_max_flow
        v = q / h.area_rod
        p1 = (load - h.friction_coulomb - h.friction_viscous * v + p2 * h.area_rod) / h.area_bore
        need = h.area_bore * v / (h.meter_out_ratio * h.flow_gain * x * math.sqrt(p1))
        give = (p1 + h.counterbalance_pilot_ratio * p2 - h.counterbalance_pressure) / (
            h.counterbalance_band)
        return give - need

    p2 = brentq(mismatch, 1.0, h.supply_pressure * 0.9)
    x_q = h.flow_gain * x * math.sqrt(h.supply_pressure - p2)
    v = x_q / h.area_rod
    p1 = (load - h.friction_coulomb - h.friction_viscous * v + p2 * h.area_rod) / h.area_bore
    c = (p1 + h.counterbalance_pilot_ratio * p2 - h.counterbalance_pressure) / (
        h.counterbalance_band)
    return p1, p2, c


def test_the_counterbalance_valve_meters_the_load_down_as_its_closed_form_says():
    # realistic, 400 kg, lowered from 70 deg at 0.6 of the spool: averaged over the ticks
    # between 50 and 40 deg (the oil column rings about its steady state, ±1 MPa), P1, P2 and
    # the valve's opening c against the closed form at the window's mean angle. Measured:
    # P1 11.28 vs 11.09 MPa (1.7 %), P2 3.98 vs 4.05 MPa (1.7 %), c 0.741 vs 0.748; the
    # closed form takes a rigid boom (the chain's sag moves the load's moment by < 1 %), no
    # compressibility or leakage (the angle sweeps 10 deg in the window), so ~3x the gaps
    spool = -0.6e-3
    plant = _plant("realistic")
    plant.reset(math.radians(70.0))
    rows = []
    for _ in range(3000):
        obs = plant.advance(spool)
        if math.radians(40.0) < obs.theta < math.radians(50.0):
            rows.append((obs.theta, obs.p1, obs.p2, plant.hydraulic_state[0, CBV]))
        if obs.theta < math.radians(40.0):
            break
    theta, p1, p2, c = np.mean(rows, axis=0)
    want = _cbv_closed_form("realistic", float(theta), spool)
    assert 0.2 < c < 0.95  # it meters: neither shut nor wide open
    assert p1 == pytest.approx(want[0], rel=0.05)
    assert p2 == pytest.approx(want[1], rel=0.05)
    assert c == pytest.approx(want[2], abs=0.03)


@pytest.mark.parametrize("preset", CRANES)
def test_the_pump_draws_under_2_kw_at_rest(preset):
    plant = _plant(preset)
    plant.reset(math.radians(45.0))
    for _ in range(1000):
        plant.advance(plant.hold_spool)
    power = plant.hydraulic_state[0, PUMP_E] / 1.0
    assert power < 2000.0


@pytest.mark.parametrize("preset", CRANES)
def test_the_energy_books_close_over_a_20_s_move_and_hold(preset):
    # the crane controller's 30 -> 60 deg move and its hold (the default move), 20 s; every term
    # from the flows and forces the plant integrated; measured |residual| / largest term:
    # 7.6e-4 (realistic), 8.0e-5 (mobile); the issue asks <= 0.5 %
    params = preset_params(preset)
    result = run(RunSpec(params=params, controller="crane", duration=20.0))
    books = result.metrics["energy"]
    assert books["residual_rel"] <= 0.005, books
    assert books["pump_j"] > 0.0 and books["potential_j"] > 0.0
    for term in ("relief_j", "metering_j", "leakage_j", "friction_j", "damping_j"):
        assert books[term] >= 0.0, (term, books)  # dissipation is never negative
    assert books["makeup_volume_m3"] >= 0.0
    # hydraulic_energy_j is what the valve drew from the supply line: what the pump gave, less
    # its main relief, plus what the supply volume gave back, V_s (P_s0² − P_s1²) / (2 β_e)
    # (measured: 4.542 J more than the pump gave on realistic, its supply 36 kPa lower at the
    # end, closed form 4.541 J; 163.4 J less on mobile, whose supply rose from standby, closed
    # form 165.5 J), within the books' own closure |residual_j|
    h, ps = params.hydraulics, result.trajectory.extra["p_supply"]
    released = h.supply_volume * (ps[0] ** 2 - ps[-1] ** 2) / (2.0 * h.beta_e)
    assert (result.metrics["hydraulic_energy_j"]
            <= books["pump_j"] + released + abs(books["residual_j"]))


def test_the_books_close_across_payload_and_tip_force_events():
    timeline = Timeline(moves=(Move(0.0, math.radians(60.0)),),
                        events=(PayloadChange(3.0, 100.0), TipForce(5.0, 0.0, -2000.0, 2.0)))
    spec = RunSpec(params=preset_params("realistic"), controller="crane", duration=8.0,
                   timeline=timeline)
    books = run(spec).metrics["energy"]
    assert books["external_j"] != 0.0
    assert books["residual_rel"] <= 0.005, books


@pytest.mark.parametrize("preset", CRANES)
def test_a_piston_held_from_rest_sticks(preset):
    # held with the valve centred, the piston does not move: |ẏ| stays at the solver's
    # round-off (measured 6e-8 m/s) at every physics step, where the smoothed curve crept at
    # v_ε atanh(F/F_s) and an explicit one chattered at the physics rate
    plant = _plant(preset)
    plant.reset(math.radians(45.0))
    velocity = []
    for _ in range(5000):
        plant.stepper.steps(1, np.array([plant.hold_spool]))
        velocity.append(float(plant.data.actuator_velocity[0]))
    assert np.max(np.abs(velocity)) < 1e-6


def _slope_model(angle: float) -> tuple[mujoco.MjModel, mujoco.MjData]:
    xml = f"""
    <mujoco><option timestep="1e-4" integrator="implicitfast"
        gravity="0 0 {-G}"/>
      <worldbody><body name="block"><joint name="slide" type="slide"
        axis="{math.cos(angle)} 0 {math.sin(angle)}"/>
        <geom type="box" size="0.1 0.1 0.1" mass="1000" contype="0" conaffinity="0"/>
      </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


@pytest.mark.parametrize("ratio", [0.97, 1.03], ids=["below", "above"])
def test_a_mass_on_a_slope_breaks_away_at_the_static_friction(ratio):
    # A 1000 kg block on a slope φ (a slide joint), held by the same dry-friction constraint
    # as the cylinders (configure_friction: F_s as frictionloss, the Stribeck excess and the
    # viscous part explicit): it sticks for m g sin φ < F_s and slides, accelerating at
    # ~(m g sin φ − F_c)/m, above. Breakaway at sin φ_b = F_s / (m g) (the closed form)
    fc, fs, vs, b = 2.5e3, 3.75e3, 5e-3, 4e3
    phi = math.asin(ratio * fs / (1000.0 * G))
    model, data = _slope_model(-phi)  # the axis points down the slope
    configure_friction(model, [StopSpec("slide", "joint", "slide", 0, 0, 0, 0)], [fs])
    for _ in range(5000):  # 0.5 s
        v = float(data.qvel[0])
        data.qfrc_applied[0] = stribeck_excess(v, fc, fs, vs, b)
        mujoco.mj_step(model, data)
    if ratio < 1:
        assert abs(data.qvel[0]) < 1e-5
    else:
        assert data.qvel[0] > 10 * vs


def test_the_csv_carries_the_supply_pressure_and_the_counterbalance_opening(tmp_path):
    from mjflex.run_output import write_csv

    for preset, fitted in (("mobile", True), ("paper", False)):
        result = run(RunSpec(params=preset_params(preset), controller="open-loop", duration=0.5))
        path = tmp_path / f"{preset}.csv"
        write_csv(result.trajectory, path)
        header = path.read_text().splitlines()[0].split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1)
        ps = data[:, header.index("p_supply")]
        assert np.all(np.isfinite(ps)) and np.all(ps > 0.0)
        assert ("cbv_opening" in header) == fitted
        if fitted:
            c = data[:, header.index("cbv_opening")]
            assert np.all((0.0 <= c) & (c <= 1.0))
            # the load-sensing pump starts at its standby (the spool centred at the rest)
            assert ps[0] == pytest.approx(preset_params(preset).hydraulics.standby_pressure)
        else:
            assert np.all(ps == preset_params(preset).hydraulics.supply_pressure)

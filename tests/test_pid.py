"""The pid controller (``--controller pid``, the honest peer): a nominal move settles, its gains
come from the belief, it reads sensors and belief only, and its options are checked."""

import dataclasses
import math

import pytest

from mjflex.controllers.base import Setup
from mjflex.controllers.estimation import payload_from_pressures
from mjflex.controllers.pid import (
    PidConfig,
    PidController,
    design_gains,
    max_piston_speed,
    spool_for_speed,
)
from mjflex.hydraulics.sizing import luff_velocity
from mjflex.interface import Observation
from mjflex.presets import preset_params
from mjflex.registry import controller_entry, default_controller
from mjflex.simulate import RunSpec, run

THETA0 = math.radians(30.0)
NAN = float("nan")


def _holding_pressure(params, theta):
    """P1 [Pa] that holds the rigid boom and its payload at θ with P2 = 0 (the counterbalance
    valve's rest): (m l/2 + m_p l) g cos θ / (∂y/∂θ A_bore)."""
    from mjflex.hydraulics.geometry import CylinderGeometry

    b, h = params.boom, params.hydraulics
    y_t = CylinderGeometry.from_params(b, h).derivatives(theta)[1]
    moment = b.gravity * math.cos(theta) * (b.mass * b.length / 2 + b.payload * b.length)
    return moment / y_t / h.area_bore


def _reading(t, theta, p1, p2=0.0):
    """A sensor reading: every field the sensors do not measure is NaN, so a controller that
    reads one (a plant state: rates, q1, the spool, the torque) would return NaN."""
    return Observation(t=t, theta=theta, theta_dot=NAN, q1=NAN, q1_dot=NAN,
                       tip_deflection=NAN, p1=p1, p2=p2, y=NAN, torque=NAN, spool=NAN,
                       root_moment=NAN)


def _setup(params, target, p1):
    """A Setup from sensor readings only; where the Setup still has a ``hold_spool`` field
    (the plant's truth, being removed) it is NaN, so a controller that reads it fails."""
    rest = _reading(0.0, THETA0, p1)
    kwargs = dict(params=params, theta0=THETA0, theta_final=target, initial=rest,
                  plant="mujoco", at_rest=(rest,) * 5)
    if "hold_spool" in {f.name for f in dataclasses.fields(Setup)}:
        kwargs["hold_spool"] = NAN
    return Setup(**kwargs)


TARGET = math.radians(40.0)


def _commands(params, ticks=300, target=TARGET):
    """The spool commands [m] of ``ticks`` control ticks toward ``target`` with the boom read
    as standing still at its holding pressure (an open loop: the law's response)."""
    p1 = _holding_pressure(params, THETA0)
    ctrl = PidController()
    ctrl.reset(_setup(params, target, p1))
    dt = 1.0 / params.sim.control_rate
    return ctrl, [ctrl(_reading((k + 1) * dt, THETA0, p1)) for k in range(ticks)]


def test_a_nominal_move_on_realistic_settles_within_the_suites_limit():
    # measured (this rule, the MuJoCo plant, realistic's sensor noise, seed 0, 3 s): settles
    # into the 0.2 deg band at 1.22 s, final error +0.027 deg, residual tip vibration 1.9 mm,
    # min_move_time_s 0.679 s. The tolerances are the suite's own (DESIGN, "Honest
    # robustness"): 1.3 x 0.679 + 0.5 = 1.38 s, 0.1 deg and 5 mm, margins of 0.16 s, 0.07 deg
    # and 3 mm over what was measured
    spec = RunSpec(params=preset_params("realistic"), controller="pid", preset="realistic",
                   theta0=THETA0, theta_final=math.radians(40.0), duration=3.0)
    m = run(spec).metrics
    limit = 1.3 * m["min_move_time_s"] + 0.5
    assert m["status"] == "settled" and m["end_stop_time_s"] == 0.0
    assert m["settling_time_s"] <= limit
    assert abs(m["final_error_deg"]) <= 0.1
    assert m["segments"][0]["residual_tip_vibration_m"] <= 5e-3


def test_the_gains_and_the_commands_follow_the_belief():
    # two beliefs that differ only in beta_e: the oil column's stiffness k_h is linear in it,
    # so omega_h scales by sqrt(2) and the dashpot B = sqrt(k_h m_eff) / (2 zeta) too
    soft = preset_params("realistic")
    stiff = soft.replace(beta_e=2.0 * soft.hydraulics.beta_e)
    cfg = PidConfig()
    target = math.radians(40.0)
    g_soft = design_gains(soft, cfg, THETA0, target, 400.0)
    g_stiff = design_gains(stiff, cfg, THETA0, target, 400.0)
    assert g_stiff.omega_h == pytest.approx(math.sqrt(2.0) * g_soft.omega_h, rel=1e-9)
    assert g_stiff.dashpot == pytest.approx(math.sqrt(2.0) * g_soft.dashpot, rel=1e-9)
    assert g_stiff.omega_1 > g_soft.omega_1 and g_stiff.k_v > g_soft.k_v
    assert g_soft.k_i == pytest.approx(cfg.integral_ratio * g_soft.k_v ** 2, rel=1e-12)
    _, u_soft = _commands(soft)
    _, u_stiff = _commands(stiff)
    assert max(abs(a - b) for a, b in zip(u_soft, u_stiff, strict=True)) > 1e-6  # > 1 µm


def test_it_reads_the_sensors_and_the_belief_only():
    # every Observation field the sensors do not give, and the Setup's hold_spool where it
    # still exists, are NaN: the commands stay finite and within the valve's travel
    params = preset_params("realistic")
    ctrl, commands = _commands(params, ticks=1500)
    assert all(math.isfinite(u) and abs(u) <= params.hydraulics.spool_max for u in commands)
    assert max(commands) > params.hydraulics.valve_deadband  # it opens the valve to move
    gains = ctrl.gains()
    assert all(math.isfinite(v) for v in gains.values() if isinstance(v, float))
    # the payload it designs for is the one the holding pressure says (rigid boom)
    p1 = _holding_pressure(params, THETA0)
    assert payload_from_pressures(params, THETA0, p1, 0.0) == pytest.approx(400.0, rel=1e-9)
    assert gains["payload_estimate_kg"] == pytest.approx(400.0, rel=1e-9)


@pytest.mark.parametrize("preset", ["paper", "realistic"])
@pytest.mark.parametrize("velocity", [0.2, 0.01, -0.01, -0.2])
def test_the_steady_valve_inverse_inverts_the_valves_steady_speed(preset, velocity):
    # no leakage; extending (and retracting without a counterbalance valve) the independent
    # forward law is sizing.luff_velocity (Eqs. 14-19 with the meter-out ratio); lowering
    # through realistic's counterbalance valve, the solved rod pressure must balance both
    # lands: A_rod v = k_q x √(P_s − P2) and A_bore v = c k_q r x √P1, c the valve's opening
    # (relief.counterbalance_factor), P1 A_bore − P2 A_rod = F
    from mjflex.controllers.valve_inverse import _lowering_rod_pressure
    from mjflex.hydraulics.relief import counterbalance_factor

    hyd = preset_params(preset).replace(leakage=0.0).hydraulics
    force = 5.0e4
    x = spool_for_speed(velocity, force, 0.0, 0.0, hyd, measured=False)
    k, a1, a2 = hyd.flow_gain, hyd.area_bore, hyd.area_rod
    if velocity < 0 and hyd.counterbalance:
        p2 = _lowering_rod_pressure(force, hyd)
        p1 = (force + p2 * a2) / a1
        c = counterbalance_factor(p1, p2, hyd.counterbalance_pressure,
                                  hyd.counterbalance_pilot_ratio, hyd.counterbalance_band)
        assert -velocity * a2 == pytest.approx(k * -x * math.sqrt(hyd.supply_pressure - p2),
                                               rel=1e-12)
        assert -velocity * a1 == pytest.approx(c * k * hyd.meter_out_ratio * -x
                                               * math.sqrt(p1), rel=1e-9)
        assert 0.0 < c < 1.0  # metering, neither shut nor wide open
    else:
        v = luff_velocity(force, k * abs(x), hyd.supply_pressure, hyd.tank_pressure, a1, a2,
                          velocity > 0, hyd.meter_out_ratio)
        assert v == pytest.approx(velocity, rel=1e-12)


@pytest.mark.parametrize("velocity", [0.2, -0.2])
def test_the_measured_valve_inverse_is_the_meter_in_orifice(velocity):
    # Q_in = k_q x √(P_s − P_in) into the chamber the spool fills, at its measured pressure
    hyd = preset_params("realistic").replace(leakage=0.0).hydraulics
    p1, p2 = 12.0e6, 3.0e6
    x = spool_for_speed(velocity, 0.0, p1, p2, hyd, measured=True)
    p_in, area = (p1, hyd.area_bore) if velocity > 0 else (p2, hyd.area_rod)
    assert hyd.flow_gain * x * math.sqrt(hyd.supply_pressure - p_in) == pytest.approx(
        velocity * area, rel=1e-12)


def test_a_compensated_section_passes_its_spools_flow_whatever_the_load():
    # mobile: Q = k_q x √Δp_c into the bore (extending) or the rod side (retracting)
    hyd = preset_params("mobile").replace(leakage=0.0).hydraulics
    for force in (1.0e4, 8.0e4):
        x = spool_for_speed(0.1, force, 0.0, 0.0, hyd, measured=False)
        assert hyd.flow_gain * x * math.sqrt(hyd.compensator_dp) == pytest.approx(
            0.1 * hyd.area_bore, rel=1e-12)
        x = spool_for_speed(-0.1, force, 0.0, 0.0, hyd, measured=True)
        assert hyd.flow_gain * -x * math.sqrt(hyd.compensator_dp) == pytest.approx(
            0.1 * hyd.area_rod, rel=1e-12)
    # the rated speed: fully open beyond the overlap, capped by the pump
    v = max_piston_speed(1.0e4, True, hyd)
    full = (hyd.spool_max - hyd.valve_deadband) * hyd.flow_gain * math.sqrt(hyd.compensator_dp)
    assert v == pytest.approx(min(full, hyd.pump_max_flow) / hyd.area_bore, rel=1e-12)


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="unknown pid option 'loop_ration'"):
        PidController(loop_ration=0.4)
    with pytest.raises(ValueError, match="did you mean 'damping_ratio'"):
        PidConfig().replace(damping_ration=0.5)
    with pytest.raises(ValueError, match="speed_margin"):
        PidController(speed_margin=1.5)
    with pytest.raises(ValueError, match="loop_ratio"):
        PidController(loop_ratio=-1.0)


def test_its_registry_entry():
    entry = controller_entry("pid")
    assert entry.factory_callable() is PidController and entry.default_on == ()
    assert not entry.tick_loop and not hasattr(PidController(), "compiled_law")
    assert default_controller("realistic") == "crane" and default_controller("paper") != "pid"

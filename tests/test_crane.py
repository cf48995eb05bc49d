"""Issue 13: the crane controller's pieces against independent references, and one case of every
stress class on both presets against issue 13's targets (the whole suite: mjflex robustness)."""

import math

import numpy as np
import pytest

from mjflex.controllers.crane import CraneConfig, plan_move, spool_for_velocity
from mjflex.presets import preset_params
from mjflex.robustness import CLASSES, judge, suite
from mjflex.simulate import run_batch


@pytest.mark.parametrize("cap", [0.3, 1.5], ids=["speed-limited", "accel-limited"])
def test_a_plan_is_rest_to_rest_within_its_speed_and_acceleration(cap):
    # a constant speed cap v and acceleration a: the trapezoid's duration is d/v + v/a, or the
    # triangle's 2 sqrt(d/a) when d < v²/a (closed forms); the samples never exceed either
    d, a = math.radians(30), 1.2
    plan = plan_move(0.0, 0.5, 0.5 + d, lambda th: cap, a, samples=2000)
    want = d / cap + cap / a if d >= cap * cap / a else 2.0 * math.sqrt(d / a)
    assert plan.duration == pytest.approx(want, rel=2e-3)
    assert np.max(np.abs(plan.rate)) <= cap * (1 + 1e-12)
    assert np.max(np.abs(plan.accel)) <= a * (1 + 1e-6)
    assert plan.at(-1.0) == (0.5, 0.0, 0.0) and plan.at(plan.duration + 1)[:2] == (0.5 + d, 0.0)
    times = np.linspace(0, plan.duration, 400)
    theta = np.array([plan.at(t)[0] for t in times])
    assert np.all(np.diff(theta) >= -1e-15)


@pytest.mark.parametrize("preset", ["paper", "realistic"])
@pytest.mark.parametrize("velocity", [0.2, 0.01, -0.01, -0.2])
@pytest.mark.parametrize("force", [2e4, 8e4])
def test_the_flow_inversion_inverts_the_valves_steady_speed(preset, velocity, force):
    # independent: the orifice equations (Eq. 14) at the opening it returns, the meter-in land
    # k x and the meter-out land r k x (realistic's r is 3), with continuity A v = Q at both
    # chambers and the force balance P1 A_bore − P2 A_rod = F (Eq. 19); no leakage, no
    # counterbalance valve. Where the filling chamber would fall below tank it sits at tank
    # and the meter-out land alone passes the flow.
    hyd = preset_params(preset).replace(leakage=0.0, counterbalance=False).hydraulics
    a1, a2, k, r = hyd.area_bore, hyd.area_rod, hyd.flow_gain, hyd.meter_out_ratio
    ps, pr = hyd.supply_pressure, hyd.tank_pressure
    x = abs(spool_for_velocity(velocity, force, 0.0, 0.0, hyd))
    q1, q2 = a1 * abs(velocity), a2 * abs(velocity)  # the swept flows
    if velocity > 0:  # bore filled through k x, rod emptied through r k x
        p1, p2 = ps - (q1 / (k * x)) ** 2, pr + (q2 / (r * k * x)) ** 2
        if p1 < pr:
            assert q2 == pytest.approx(r * k * x * math.sqrt((pr * a1 - force) / a2 - pr),
                                       rel=1e-9)
            return
    else:  # rod filled through k x, bore emptied through r k x
        p1, p2 = pr + (q1 / (r * k * x)) ** 2, ps - (q2 / (k * x)) ** 2
        if p2 < pr:
            assert q1 == pytest.approx(r * k * x * math.sqrt((force + pr * a2) / a1 - pr),
                                       rel=1e-9)
            return
    assert p1 * a1 - p2 * a2 == pytest.approx(force, rel=1e-9)


@pytest.mark.parametrize("preset", ["realistic", "mobile"])
@pytest.mark.parametrize("p2", [0.5e6, 4e6])
def test_lowering_through_a_counterbalance_valve_meters_in_at_the_rod_side(preset, p2):
    # the counterbalance valve meters the bore's outflow to what the meter-in land lets into
    # the rod side: the opening is the orifice's at the measured rod pressure, A_rod v =
    # k_q x √Δp_in (Eq. 14; Δp_in = P_s − P2, or the compensator's Δp_c on mobile's sections)
    hyd = preset_params(preset).replace(leakage=0.0).hydraulics
    assert hyd.counterbalance
    velocity = -0.05
    x = spool_for_velocity(velocity, 3e4, 8e6, p2, hyd)
    drop = hyd.supply_pressure - p2
    if hyd.valve_compensated:
        drop = min(drop, hyd.compensator_dp)
    assert hyd.flow_gain * x * math.sqrt(drop) / hyd.area_rod == pytest.approx(velocity,
                                                                                rel=1e-12)


def test_the_flow_inversion_is_continuous_through_the_null_with_leakage():
    # the paper's leakage at its pressures is 0.6 L/s (3e-12 x 2e8 Pa): a jump of the map at
    # v = 0 made a 0.6 deg limit cycle (measured); it is now continuous
    hyd = preset_params("paper").hydraulics
    p1, p2 = 2.0e8, 4.0e8
    force = p1 * hyd.area_bore - p2 * hyd.area_rod
    steps = [spool_for_velocity(v, force, p1, p2, hyd) for v in np.linspace(-0.05, 0.05, 2001)]
    assert np.max(np.abs(np.diff(steps))) < 1e-3 * np.max(np.abs(steps))


def test_unknown_crane_options_are_refused():
    with pytest.raises(ValueError, match="did you mean 'damping'"):
        CraneConfig().replace(dampnig=1.0)


def _one_per_class(preset):
    cases, seen = [], set()
    for case in suite(preset, "crane", quick=True):
        if case.cls not in seen and case.cls != "links":  # links 20/40 cost 4-16x the steps
            seen.add(case.cls)
            cases.append(case)
    return cases


class TargetsMissed(AssertionError):
    """Some stress class misses the suite's criteria (what the xfail below expects, and only
    that: any other failure of the test is a failure)."""


# Issue 21 rebuilt ``realistic`` as a crane as built (an 80 mm cylinder at 63 % of the supply
# holding 600 kg, an on-demand pump, a metering counterbalance valve, friction that sticks);
# issue 22 (open) is to make the crane controller pass it. Measured with today's controller:
# most classes miss DESIGN's per-segment criteria (the nominal 30 -> 60 deg move limit-cycles
# at ~1.3 Hz; residual tip vibration 30-200 mm; supply 6 MPa: no fully open reference).
# strict: the test fails once they all pass, to be made a plain test again.
_UNTUNED = pytest.mark.xfail(
    raises=TargetsMissed, strict=True,
    reason="issue 22 (open): the crane controller does not yet pass the suite's criteria on "
           "the rebuilt realistic preset")


@pytest.mark.parametrize("preset", ["paper", pytest.param("realistic", marks=_UNTUNED)])
def test_one_case_of_every_stress_class_meets_the_targets(preset):
    # the suite's criteria (robustness.judge, DESIGN "Honest robustness"): no stroke-end
    # contact, each segment settled within 1.3 x its min_move_time + 0.5 s (paper: at least
    # 1.5 s), final error <= 0.1 deg, tip vibration <= 5 mm, hunting <= 1 swing/s, back within
    # 0.2 deg in 1.5 s after an event
    cases = _one_per_class(preset)
    assert {c.cls for c in cases} == set(CLASSES) - {"links"}
    results = run_batch([c.spec for c in cases])
    verdicts = [judge(c, r) for c, r in zip(cases, results, strict=True)]
    failed = [f"{v['class']}: {v['label']}: {v['why']}" for v in verdicts if not v["pass"]]
    if failed:
        raise TargetsMissed("; ".join(failed))


def test_judge_reports_the_move_time_it_judged_against_and_no_deviation_unsettled():
    # the verdict's min_move_time_s is the reference the settling was judged against (a side
    # run where the run reports none), and a segment that never settled has no deviation
    from mjflex.move_time import fully_open_move_time
    from mjflex.simulate import RunResult

    case = suite("paper")[0]
    segment = {"step_deg": 30.0, "settling_time_s": None, "max_deviation_deg": None,
               "final_error_deg": -3.0, "band_deg": 0.6, "pass_settling_time_s": None,
               "pass_band_deg": 0.6, "pass_overshoot_deg": 0.0}
    metrics = {"end_stop_time_s": 0.0, "status": "not_settled", "final_error_deg": -3.0,
               "min_move_time_s": None, "segments": [segment],
               "significant_spool_cmd_reversals_per_s": 0.0, "spool_cmd_reversals_per_s": 0.0}
    verdict = judge(case, RunResult(case.spec, None, metrics))
    spec = case.spec
    assert verdict["min_move_time_s"] == fully_open_move_time(
        spec.params, spec.plant, spec.theta0, spec.theta_final, spec.duration)
    assert verdict["min_move_time_s"] is not None
    assert verdict["max_deviation_deg"] is None and not verdict["pass"]
    assert "segment 0 never settles" in verdict["why"]


def _believed_plan(preset, theta0, theta1, payload=400.0, **caps):
    from mjflex.controllers.planning import valve_plan
    from mjflex.hydraulics.geometry import CylinderGeometry

    p = preset_params(preset)
    geometry = CylinderGeometry.from_params(p.boom, p.hydraulics)
    return p, geometry, valve_plan(0.0, theta0, theta1, p, geometry, payload, ramp=0.5,
                                   speed_margin=0.85, load_factor=3.0, **caps)


def test_a_raising_plan_decelerates_no_harder_than_the_weight_allows():
    # independent: the weight's deceleration at the move's top, g (m l/2 + m_p l) cos θ / J
    p, _, plan = _believed_plan("realistic", math.radians(30), math.radians(80),
                                lift_decel=0.8, lift_decel_floor=0.25)
    b = p.boom
    weight = b.gravity * (b.mass * b.length / 2 + 400.0 * b.length) * math.cos(math.radians(80))
    inertia = b.mass * b.length ** 2 / 3 + 400.0 * b.length ** 2
    braking = -plan.accel[plan.accel < 0]
    assert braking.max() <= 0.8 * weight / inertia * (1 + 1e-9)
    # without the cap the same move brakes as hard as it accelerates (the plan is symmetric)
    _, _, free = _believed_plan("realistic", math.radians(30), math.radians(80))
    assert -free.accel.min() > 1.5 * braking.max()


@pytest.mark.parametrize("preset", ["realistic", "mobile"])
@pytest.mark.parametrize("move", [(30.0, 60.0), (70.0, 20.0)])
def test_a_plan_asks_no_more_force_than_the_cylinder_has(preset, move):
    # the planned acceleration's torque J θ̈ stays within the cylinder's headroom over the
    # weight, (A_bore P_top − A_rod P_r − F_weight) ∂y/∂θ, at every sample of the move (P_top
    # the supply lifting, the port relief braking a lowering load)
    p, geometry, plan = _believed_plan(preset, *map(math.radians, move))
    h, b = p.hydraulics, p.boom
    extend = move[1] > move[0]
    inertia = b.mass * b.length ** 2 / 3 + 400.0 * b.length ** 2
    moment = b.gravity * (b.mass * b.length / 2 + 400.0 * b.length)
    p_top = h.supply_pressure if extend else h.relief_pressure
    for th, acc in zip(plan.theta[:-1], plan.accel, strict=True):
        y_t = geometry.derivatives(th)[1]
        weight = moment * math.cos(th) / y_t + (1 if extend else -1) * h.friction_coulomb
        headroom = (h.area_bore * p_top - h.area_rod * h.tank_pressure - weight) * y_t
        assert inertia * abs(acc) <= headroom


@pytest.mark.parametrize("change", [{"lam": -1.0}, {"lift_decel": float("nan")},
                                    {"lift_decel_floor": 2.0}, {"speed_margin": 0.0},
                                    {"hold_exit": 1e-4}, {"command_filter_hz": float("inf")}])
def test_bad_crane_option_values_are_refused(change):
    name = next(iter(change))
    with pytest.raises(ValueError, match=name):
        CraneConfig().replace(**change)

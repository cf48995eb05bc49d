"""Controllers on the analytic one-mode plant (the paper's own model): 30° -> 60°, 5 s, P_s as
printed.

The closed-loop runs are checked twice: against issue 4's acceptance (the paper's claims, e.g.
settling < 1.5 s) and against the value measured here, within a margin over the measured
spread (:data:`MEASURED`). The spread: every parameter the run depends on (payload, β_e, EI,
θ0) moved by 1e-9 relative (the level at which floats differ between machines and library
versions) changed no settling time and no reversal count and an overshoot by <= 1e-7 points;
moved by 1 % (nearby parameters) the settling times by <= 18 ms (mp0, EI), the overshoots by
<= 0.6 points (mp600, payload), the reversal counts not at all. Margins: ±0.05 s settling
(2.8x the 1 % spread), ±1 point overshoot (1.7x it), ±0.2 reversals/s (one reversal in 5 s;
the counts never moved). A settling time also has a physical floor: the fully open valve's
time to the band's edge (:func:`_fastest`, 0.07-0.11 s here), which no controller beats."""

import math
import re

import numpy as np
import pytest

from mjflex._jit import jit
from mjflex.analytic import AnalyticArm
from mjflex.controllers import (
    CASE_A,
    CASE_B,
    DirectSlidingMode,
    HybridBackstepping,
    HybridConfig,
    NominalModel,
    OpenLoopStep,
    PoleError,
    design_hybrid,
)
from mjflex.controllers.backstepping import _virtual_gradient, spool_law, virtual_torque
from mjflex.controllers.surface import (
    check_poles,
    linearize,
    make_central_gradient,
    place_surface,
    sliding_poles,
)
from mjflex.hydraulics import HydraulicCylinder
from mjflex.metrics import compute_metrics
from mjflex.params import Params
from mjflex.plants import AnalyticPlant
from mjflex.rollout import rollout

TH0, THF = math.radians(30), math.radians(60)


# --- pole placement ---------------------------------------------------------------------------

@pytest.mark.parametrize("poles", [CASE_A, CASE_B, (-2.0, -4.0, -7.0)], ids=["A", "B", "real"])
@pytest.mark.parametrize("theta_deg", [45.0, 60.0])
def test_surface_dynamics_have_the_requested_poles(poles, theta_deg):
    model = NominalModel(Params())
    th = math.radians(theta_deg)
    a, b = linearize(model.arm, th, model.sag(th))
    lam = place_surface(a, b, poles)
    assert lam[1] == 1.0
    got = np.sort_complex(sliding_poles(a, b, lam))
    np.testing.assert_allclose(got, np.sort_complex(np.asarray(poles, complex)), rtol=1e-6)


@pytest.mark.parametrize(("poles", "match"), [
    ((1.0, -3 + 5j, -3 - 5j), "open left half plane"),
    ((0.0, -3 + 5j, -3 - 5j), "open left half plane"),
    ((-5.0, -3 + 5j, -3 + 4j), "conjugate pairs"),
    ((-5.0, -3.0), "exactly 3 poles"),
    ((-5.0, float("nan"), -1.0), "finite"),
])
def test_bad_poles_are_rejected(poles, match):
    with pytest.raises(PoleError, match=match):
        check_poles(poles)


# --- the control law --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def design():
    model = NominalModel(Params())
    return model, design_hybrid(model, THF, HybridConfig(poles=CASE_A))


def test_virtual_torque_gradient_matches_richardson_differences(design):
    """The controller's ∂T_v/∂x (central differences) against Richardson-extrapolated central
    differences at 10x larger steps (error O(h⁴)); rel 1e-4 of the gradient's size."""
    model, d = design
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = np.array([THF + rng.uniform(-0.05, 0.05), d.q1_d + rng.uniform(-1e-3, 1e-3),
                      rng.uniform(-0.2, 0.2), rng.uniform(-0.05, 0.05)])
        grad = _virtual_gradient(model, d, x)
        ref = np.zeros(4)
        for j, h in enumerate([1e-5, 1e-7, 1e-5, 1e-5]):
            def tv(step, j=j, x=x):
                dx = np.zeros(4)
                dx[j] = step
                return virtual_torque(model, d, x + dx)[0]
            d1 = (tv(h) - tv(-h)) / (2 * h)
            d2 = (tv(h / 2) - tv(-h / 2)) / h
            ref[j] = (4 * d2 - d1) / 3
        np.testing.assert_allclose(grad, ref, rtol=1e-4, atol=1e-4 * np.max(np.abs(ref)))


@jit
def _known(args, x0, x1, x2, x3):
    return args[0] * x0**3 + x1 * x2 + math.sin(x3)


_known_gradient = make_central_gradient(_known)


def test_central_gradient_of_a_known_function():
    """(3 a θ², θ̇, q1, cos q̇1) of a θ³ + q1 θ̇ + sin q̇1; rel 1e-7 (round-off over the 1e-8
    step of q1, truncation h² = 1e-12)."""
    a, x = 2.5, (0.7, -0.02, 0.4, 0.3)
    got = _known_gradient((a,), *x)
    want = (3 * a * x[0] ** 2, x[2], x[1], math.cos(x[3]))
    np.testing.assert_allclose(got, want, rtol=1e-7)


def test_spool_branch_is_sign_consistent_and_gives_the_commanded_torque_rate(design):
    """For states either side of the target, the spool's sign selects the valve branch whose τ3
    the law used: feeding x_v back through the cylinder model (Eqs. 14-19) must give
    Ṫ_f = Ṫ_v,nominal − s λᵀĝ − β̂ (K1 + η2) z − β̂ η1 χ3² z, i.e. the bracket of Eq. 43 is met."""
    model, d = design
    cyl = HydraulicCylinder(model.hyd, model.geometry)
    rng = np.random.default_rng(5)
    signs = set()
    for _ in range(20):
        x = np.array([THF + rng.uniform(-0.1, 0.1), d.q1_d, rng.uniform(-0.2, 0.2), 0.0])
        eq = AnalyticArm(model.params).equilibrium(x[0])
        dp = rng.uniform(-3e7, 3e7)
        p1, p2 = eq.p1 + dp, eq.p2 - dp
        spool, diag = spool_law(model, d, x, p1, p2)
        if abs(spool) >= d.spool_limit:
            continue
        signs.add(np.sign(spool))
        y, y_t, y_tt, _ = model.geometry.derivatives(x[0])
        dp1, dp2 = cyl.derivatives((p1, p2), spool, y, y_t * x[2])
        tf_dot = (model.hyd.area_bore * dp1 - model.hyd.area_rod * dp2) * y_t \
            + cyl.force((p1, p2)) * y_tt * x[2]
        # the law's target rate, rebuilt from its pieces
        grad = _virtual_gradient(model, d, x)
        f3, f4, g3, g4 = model.arm.drift_and_input(*x)
        t_f = diag["T_f"]
        tv_dot = grad @ np.array([x[2], x[3], f3 + g3 * t_f, f4 + g4 * t_f])
        lg = d.lam[2] * g3 + d.lam[3] * g4
        chi3 = y_tt * x[2] * cyl.force((p1, p2)) + diag["s"] * lg - tv_dot
        z = diag["z"]
        beta = model.hyd.beta_e
        target = tv_dot - diag["s"] * lg - beta * (d.K1 + d.eta2) * z - beta * d.eta1 * chi3**2 * z
        assert tf_dot == pytest.approx(target, rel=1e-9, abs=1e-6 * abs(tv_dot) + 1.0)
    assert signs == {-1.0, 1.0}  # both branches exercised


def test_design_respects_eq44_and_sampling(design):
    model, d = design
    # Eq. 44 at the target: β_min η2 covers |(∂T_v/∂x)ᵀ ĝ| with the design's 1.2 margin
    from mjflex.table1 import BETA_RANGE

    _, b = linearize(model.arm, THF, d.q1_d)
    x_d = np.array([THF, d.q1_d, 0.0, 0.0])
    cross = abs(float(_virtual_gradient(model, d, x_d) @ np.array([0.0, 0.0, b[2], b[3]])))
    assert cross > 0.0
    assert BETA_RANGE[0] * d.eta2 == pytest.approx(1.2 * cross, rel=1e-9)
    assert model.hyd.beta_e * (d.K1 + d.eta2) == pytest.approx(d.z_rate, rel=1e-12)
    assert d.K1 > 0 and d.eta1 > 0
    assert d.sampling_number < 1.0  # β_max (K1 + η2) T_s, the ZOH limit is ~1.4-2
    assert d.sliding_rate == pytest.approx(d.k * 5.6256e-4 / d.eps, rel=1e-3)


# --- closed-loop runs -------------------------------------------------------------------------

CASES = {
    "A": ({}, CASE_A),
    "B": ({}, CASE_B),
    "mp0": ({"payload": 0.0}, CASE_A),
    "mp600": ({"payload": 600.0}, CASE_A),
    "beta1e9": ({"beta_e": 1e9}, CASE_A),
    "beta2e9": ({"beta_e": 2e9}, CASE_A),
}
# measured (settling [s], overshoot [%], spool reversals [1/s]); spread and margins: the module
# docstring
MEASURED = {
    "A": (1.168, 5.43, 0.4), "B": (0.685, 1.93, 0.4), "mp0": (1.465, 2.07, 1.2),
    "mp600": (1.752, 11.96, 0.4), "beta1e9": (1.169, 7.02, 0.4), "beta2e9": (1.171, 4.75, 0.4),
    "direct-A": (1.163, 5.50, 0.8), "direct-mp0": (1.371, 2.85, 1.2),
    "direct-mp600": (1.728, 10.23, 0.8),
}
SETTLING_MARGIN, OVERSHOOT_MARGIN, REVERSAL_MARGIN = 0.05, 1.0, 0.21


def _fastest(over: dict) -> float:
    """The fully open valve's time from rest at 30° to the 2 % band's edge (59.4°) on the
    analytic plant (mjflex.simulate.fully_open_move_time): a lower bound of any settling time."""
    from mjflex.simulate import fully_open_move_time

    edge = THF - 0.02 * (THF - TH0)
    return fully_open_move_time(Params().replace(**over), "analytic", TH0, edge, 2.0)


def _as_measured(m, key, over):
    """Settling within its margin of the measured value and above the physical floor;
    overshoot and reversals within theirs."""
    ts, overshoot, reversals = MEASURED[key]
    assert m["settling_time_s"] is not None
    assert _fastest(over) < m["settling_time_s"] == pytest.approx(ts, abs=SETTLING_MARGIN)
    assert m["overshoot_pct"] == pytest.approx(overshoot, abs=OVERSHOOT_MARGIN)
    assert m["spool_reversals_per_s"] == pytest.approx(reversals, abs=REVERSAL_MARGIN)


@pytest.fixture(scope="module")
def hybrid_runs():
    out = {}
    for name, (over, poles) in CASES.items():
        ctrl = HybridBackstepping(poles)
        traj = rollout(AnalyticPlant(Params().replace(**over)), ctrl, theta0=TH0, theta_final=THF,
                       duration=5.0)
        out[name] = (traj, compute_metrics(traj), ctrl)
    return out


def test_case_a_nominal(hybrid_runs):
    _, m, _ = hybrid_runs["A"]
    assert m["settling_time_s"] < 1.5 and m["overshoot_pct"] < 8.0  # issue 4
    _as_measured(m, "A", {})  # 1.168 s, 5.43 %


def test_case_b_is_faster_with_more_torque(hybrid_runs):
    _, ma, _ = hybrid_runs["A"]
    _, mb, _ = hybrid_runs["B"]
    assert mb["settling_time_s"] < 0.9  # issue 4
    _as_measured(mb, "B", {})  # 0.685 s, 1.93 %
    assert mb["settling_time_s"] < ma["settling_time_s"]
    # measured 474 vs 332 kN·m; the 1 % spread of each is <= 0.9 % (θ0), so 3 %
    assert mb["peak_torque_nm"] == pytest.approx(474.2e3, rel=0.03)
    assert ma["peak_torque_nm"] == pytest.approx(332.5e3, rel=0.03)


@pytest.mark.parametrize("name", ["mp0", "mp600", "beta1e9", "beta2e9"])
def test_robust_to_payload_and_bulk_modulus(hybrid_runs, name):
    # issue 4: settles within 3 s; measured: mp0 1.465 s, mp600 1.752 s, β 1e9 1.169 s,
    # β 2e9 1.171 s
    _, m, _ = hybrid_runs[name]
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 3.0
    _as_measured(m, name, CASES[name][0])


@pytest.mark.parametrize("name", list(CASES))
def test_no_spool_chatter(hybrid_runs, name):
    # issue 4's "no chatter" is <= 5 reversals/s; measured 0.4/s (2 in 5 s) for every case
    # but mp0's 1.2/s (6), unchanged by 1 % of any parameter: within one reversal of that
    rev = hybrid_runs[name][1]["spool_reversals_per_s"]
    assert rev <= 5.0
    assert rev == pytest.approx(MEASURED[name][2], abs=REVERSAL_MARGIN)


def test_lyapunov_function_decreases_outside_the_residual_set(hybrid_runs):
    """V_a = ½s² + ½z² (Eq. 39) on the nominal run decreases at every tick where |z| exceeds the
    sampled loop's residual z_res = max|Δ²T_v| / (z_rate T_s): per tick the zero-order hold
    cannot follow T_v's curvature by up to max|Δ²T_v|, and the z-loop removes the fraction
    z_rate T_s of z (Eq. 45 with C = 0 on the nominal model, plus sampling)."""
    traj, _, ctrl = hybrid_runs["A"]
    s, z, tv = traj.s, traj.z, traj.T_v
    va = 0.5 * s**2 + 0.5 * z**2
    z_res = np.max(np.abs(np.diff(tv, 2))) / (ctrl.design.z_rate / 1000.0)
    outside = np.abs(z[:-1]) > z_res
    assert np.count_nonzero(outside) >= 10  # the reaching transient (measured 25 ticks)
    assert np.all(np.diff(va)[outside] < 0.0)


def test_lyapunov_derivative_is_eq45_at_every_tick(hybrid_runs):
    """At each tick of the nominal run, with the spool the law chose, the plant's own derivative
    gives V̇_a = s ṡ + z ż = −k |λᵀĝ| s tanh(s/ε) − β̂ (K1 + η2 + η1 χ3²) z² (Eq. 45 on the
    nominal model, C = 0): the law's algebra (Eqs. 38-43 as corrected) checked state by state.
    Tolerance rel 1e-6 of the largest term (finite-difference ∂T_v/∂x)."""
    traj, _, ctrl = hybrid_runs["A"]
    model, d = ctrl.model, ctrl.design
    arm = AnalyticArm(Params())  # the nominal model itself (the plant adds 0.05 % damping)
    lam = np.array(d.lam)
    for k in range(0, traj.t.size - 1, 97):
        state = (traj.theta[k], traj.q1[k], traj.theta_dot[k], traj.q1_dot[k], traj.p1[k],
                 traj.p2[k])
        x = np.array(state[:4])
        spool, diag = spool_law(model, d, x, state[4], state[5])
        rates = arm.rhs(state, spool)
        xdot = np.array(rates[:4])
        y, y_t, y_tt, _ = model.geometry.derivatives(x[0])
        h = model.hyd
        tf_dot = (h.area_bore * rates[4] - h.area_rod * rates[5]) * y_t \
            + (state[4] * h.area_bore - state[5] * h.area_rod) * y_tt * x[2]
        tv_dot = _virtual_gradient(model, d, x) @ xdot
        s, z = diag["s"], diag["z"]
        va_dot = s * (lam @ xdot) + z * (tf_dot - tv_dot)
        _, _, g3, g4 = model.arm.drift_and_input(*x)
        lg = lam[2] * g3 + lam[3] * g4
        chi3 = y_tt * x[2] * (state[4] * h.area_bore - state[5] * h.area_rod) + s * lg \
            - _virtual_gradient(model, d, x) @ np.array(
                [x[2], x[3], *model.arm.drift_and_input(*x)[:2]]) \
            - _virtual_gradient(model, d, x) @ np.array([0, 0, g3, g4]) * diag["T_f"]
        formula = (-d.k * abs(lg) * s * math.tanh(s / d.eps)
                   - h.beta_e * (d.K1 + d.eta2 + d.eta1 * chi3**2) * z**2)
        scale = max(abs(formula), d.k * abs(lg) * abs(s), h.beta_e * (d.K1 + d.eta2) * z * z)
        assert va_dot == pytest.approx(formula, abs=1e-6 * scale + 1e-12), k
        assert va_dot <= 1e-6 * scale


def test_gains_are_reported(hybrid_runs):
    g = hybrid_runs["A"][2].gains()
    for key in ("lambda", "k", "eps", "K1", "eta1", "eta2", "spool_limit", "poles",
                "sampling_number", "payload_hat", "beta_hat"):
        assert key in g
    assert len(g["lambda"]) == 4 and g["lambda"][1] == 1.0


# --- configs ----------------------------------------------------------------------------------

@pytest.mark.parametrize(("cls", "message"), [
    (HybridBackstepping, "unknown backstepping option 'spool_limt' (did you mean 'spool_limit'?)"),
    (DirectSlidingMode, "unknown sliding-mode option 'spool_limt' (did you mean 'spool_limit'?)"),
    (OpenLoopStep, "unknown open-loop option 'spool_limt' (did you mean 'spool'?)"),
], ids=["hybrid", "direct", "open-loop"])
def test_unknown_options_are_refused_by_name(cls, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        cls(spool_limt=1e-3)


def test_observer_options_are_checked_too():
    with pytest.raises(ValueError, match="unknown observer option 'sigma_tp'"):
        HybridBackstepping(observer_options={"sigma_tp": 1e-3})


def test_a_controller_keeps_its_config_and_the_defaults_live_in_it():
    ctrl = HybridBackstepping(CASE_B, observer=True, sliding_rate=250.0,
                              observer_options={"sigma_tip": 2e-3})
    cfg = ctrl.config
    assert cfg == HybridBackstepping.default_config().replace(
        poles=CASE_B, observer=True, sliding_rate=250.0,
        observer_options=HybridBackstepping.default_config().observer_options.replace(
            sigma_tip=2e-3))
    assert cfg.z_rate == 700.0 and cfg.payload_hat == 400.0  # untouched defaults
    assert HybridBackstepping(config=cfg).config == cfg
    assert DirectSlidingMode.default_config().c == 300.0
    assert OpenLoopStep.default_config().travel_time == 1.5
    with pytest.raises(ValueError, match="spool must be finite"):
        OpenLoopStep(spool=math.inf)


# --- direct sliding mode ----------------------------------------------------------------------

@pytest.mark.parametrize("name", ["A", "mp0", "mp600"])
def test_direct_smc_with_equivalent_control_settles(name):
    over, poles = CASES[name]
    traj = rollout(AnalyticPlant(Params().replace(**over)), DirectSlidingMode(poles), theta0=TH0,
                   theta_final=THF, duration=5.0)
    m = compute_metrics(traj)
    # measured: A 1.163 s, mp0 1.371 s, mp600 1.728 s; reversals 0.8, 1.2, 0.8/s. Spread as
    # the hybrid's: 1e-9 changes nothing; 1 % of a parameter <= 6 ms, <= 0.16 points
    assert m["settling_time_s"] is not None and m["settling_time_s"] < 2.5
    assert m["spool_reversals_per_s"] <= 5.0
    _as_measured(m, f"direct-{name}", over)


def test_direct_smc_switching_alone_does_not_settle():
    """ERRATA: without the equivalent control the relative-degree problem shows: 4.12° short
    after 5 s (measured -4.115°; 1 % of payload, β_e, EI or θ0 moves it by <= 0.17°, 1e-9 by
    <= 9e-8°), so -4.1 ± 0.5°; and it chatters: 6.0 reversals/s (1 %: 5.6-6.8/s), which the
    hybrid law's 0.4/s does not."""
    traj = rollout(AnalyticPlant(Params()), DirectSlidingMode(equivalent_control=False),
                   theta0=TH0, theta_final=THF, duration=5.0)
    m = compute_metrics(traj)
    assert m["settling_time_s"] is None
    assert m["final_error_deg"] == pytest.approx(-4.1, abs=0.5)
    assert m["spool_reversals_per_s"] == pytest.approx(6.0, abs=1.0)


def test_surface_numerator_is_ss2tf_bit_for_bit():
    # place_surface spares start-up the import of scipy.signal; same numbers as ss2tf.
    from scipy import signal

    from mjflex.controllers.surface import _numerator

    rng = np.random.default_rng(0)
    arm = AnalyticArm(Params()).arm
    cases = [linearize(arm, math.radians(t), 0.0) for t in (20.0, 45.0, 70.0)]
    cases += [(rng.normal(size=(4, 4)) * 10.0 ** rng.uniform(-3, 3), rng.normal(size=4))
              for _ in range(200)]
    for a, b in cases:
        for j in range(4):
            c = np.zeros((1, 4))
            c[0, j] = 1.0
            want = signal.ss2tf(a, b.reshape(4, 1), c, np.zeros((1, 1)))[0][0]
            got = _numerator(a, b.reshape(4, 1), c)
            assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))

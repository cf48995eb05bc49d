"""The crane controller (``--controller crane``): the paper's cascade grown for a real crane.

The paper's hybrid controller is a two-step backstepping cascade: a sliding surface for the arm
gives a virtual joint *torque*, and a backstepping step makes the hydraulic torque follow it
through the chamber pressure dynamics. Measured on the realistic plant (docs/controller.md,
"The crane controller") that torque-level inversion is what breaks: it needs the payload, β_e
and EI to invert the flexible arm and the oil column, asks for ~10x the static torque, and
differentiates noisy pressures. This controller keeps the cascade and moves its virtual control
one integrator down, to the piston *velocity*, as valve-controlled cylinders are run in the
field (flow control, Jelali & Kroll 2003, Ch. 7):

1. **A planned move** (:func:`plan_move`), rest to rest, within the valve's flow and the
   cylinder's force: at every angle the rate stays under ``speed_margin`` of the rate the
   believed valve reaches there fully open against the load's weight (:func:`~mjflex.
   controllers.valve_inverse.max_piston_speed`, the payload estimated from the measured
   holding torque), and the acceleration is the top speed over a whole number of periods of
   the boom's first mode: a constant-acceleration pulse as long as a mode's period leaves that
   mode at rest, so the move does not ring the boom. A raising move decelerates no harder
   than ``lift_decel`` of what the weight gives (the rod side hardly brakes through a wide
   meter-out land).
2. **Step 1, the arm's sliding surface**: s = ė + λ e + λ_I ∫e (e = θ − θ_r), made zero by the
   virtual piston velocity ẏ_d = ∂y/∂θ (θ̇_r − λ e − λ_I ∫e); the integral (with anti-windup:
   it holds while the spool is saturated) takes out what the flow model misses (leakage,
   friction, a stuck spool in the overlap).
3. **Step 2, the hydraulic step** (:func:`spool_for_velocity`): the spool that delivers ẏ_d,
   from the orifice and continuity equations (Eqs. 14-18): the meter-in land at the measured
   pressure of the chamber it fills on a compensated section or lowering through the
   counterbalance valve, else both lands at steady flow against the load force F measured
   from the pressures, x_v = ẏ_d / (k_q √((A_bore P_s − A_rod P_r − F)/(A_bore³ + A_rod³/r²)))
   (mirrored for retraction, r the meter-out ratio), the leakage flow added; the load's
   weight, any payload change and any push on the tip enter through F, measured, not
   modelled (the load-torque estimate the paper's design lacked).
4. **Valve-aware command**: the overlap is compensated (the command jumps the deadband with a
   smooth ramp), the command is limited to the spool's travel, and a first-order filter
   (``command_filter_hz``) keeps sensor noise out of the spool (command-filtered backstepping):
   the valve's own dynamics are never asked for more than they do.
5. **Measurement filtering**: θ and θ̇ come from an α-β (constant-velocity Kalman) filter on
   the noisy, quantised encoder; the pressures from a first-order filter.

Each piece is justified by a measurement on the stress suite (``mjflex robustness``,
docs/controller.md).

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005) 759-775 (the cascade).
M. Jelali, A. Kroll, Hydraulic Servo-systems, Springer (2003), Ch. 7 (flow-based control).
W. Singhose, "Command shaping for flexible systems", Shock Vib. Digest 41 (2009) (a pulse of
one period leaves a mode at rest).
J. Farrell et al., "Command filtered backstepping", IEEE TAC 54 (2009) 1391-1395.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjflex._jit import jit
from mjflex._records import pack
from mjflex.beam import exact_frequency
from mjflex.controllers.base import LAW_CRANE, LawPack, Setup
from mjflex.controllers.config import CraneConfig, configure
from mjflex.controllers.estimation import payload_from_pressures
from mjflex.controllers.planning import MovePlan, plan_move, valve_plan
from mjflex.controllers.valve_inverse import meter_in_opening
from mjflex.hydraulics.geometry import (
    CylinderGeometry,
    cylinder_length_derivatives,
    oil_column_stiffness,
)
from mjflex.hydraulics.relief import counterbalance_factor
from mjflex.hydraulics.sizing import luff_velocity
from mjflex.interface import Observation
from mjflex.params import Params

__all__ = ["CraneConfig", "CraneController", "MovePlan", "plan_move", "spool_for_velocity",
           "CRANE_DTYPE", "CRANE_STATE", "CRANE_DIAGNOSTICS", "crane_filter", "crane_law"]


def spool_for_velocity(velocity: float, force: float, p1: float, p2: float, hyd: Any) -> float:
    """Spool opening [m] (outside the overlap) that drives the piston at ``velocity`` [m/s]
    (+ extending) against ``force`` [N] by the believed valve ``hyd`` (Eqs. 14-19).

    - A pressure-compensated section, or lowering through a bore-side counterbalance valve:
      the meter-in land at the measured pressure of the chamber it fills
      (:func:`~mjflex.controllers.valve_inverse.meter_in_opening`). The compensator holds
      that land's drop; the counterbalance valve meters the bore's outflow to what the
      meter-in land lets into the rod side, so that land sets the speed.
    - Otherwise both lands at steady flow, the meter-out land ``meter_out_ratio`` r times the
      meter-in's: extending, A_bore v = k x √(P_s − P1), A_rod v = r k x √(P2 − P_r), with
      P1 A_bore − P2 A_rod = F, give x = v √((A_bore³ + A_rod³ / r²)/(A_bore P_s − A_rod P_r
      − F)) / k; retracting mirrors it; where that would take the filling chamber below tank
      (an overrunning load) it cavitates and the meter-out land alone sets the speed: the
      inverse of :func:`~mjflex.hydraulics.sizing.luff_velocity` (linear in the opening).

    The cylinder's leakage L = C_im (P1 − P2) asks chamber 1 for L more and chamber 2 for L
    less; it enters as the velocity v_L = L (A_bore + A_rod)/(A_bore² + A_rod²) that passes
    both chambers' leak flows best in the least-squares sense, so the map stays continuous
    through the valve's null (at rest it is the leakage-balanced null). A load the supply
    cannot move that way gives the full opening toward it.
    """
    return _spool_for_velocity(velocity, force, p1, p2, hyd.area_bore, hyd.area_rod,
                               hyd.flow_gain, hyd.supply_pressure, hyd.tank_pressure,
                               hyd.leakage, hyd.spool_max, hyd.meter_out_ratio,
                               float(bool(hyd.counterbalance)),
                               float(bool(hyd.valve_compensated)), hyd.compensator_dp)


@jit
def _spool_for_velocity(velocity, force, p1, p2, a1, a2, k, ps, pr, leakage, spool_max,
                        meter_out_ratio, counterbalance, compensated, compensator_dp):
    """:func:`spool_for_velocity` on numbers (the compiled law's form)."""
    v = velocity + leakage * (p1 - p2) * (a1 + a2) / (a1 * a1 + a2 * a2)
    if compensated != 0.0 or (v < 0.0 and counterbalance != 0.0):
        return meter_in_opening(velocity, p1, p2, a1, a2, k, ps, pr, leakage, spool_max,
                                compensated, compensator_dp)
    # the forward law's speed per metre of opening (linear in the opening), inverted
    s = abs(luff_velocity(force, k, ps, pr, a1, a2, v >= 0.0, meter_out_ratio))
    if s <= 0.0:
        return math.copysign(spool_max, v)
    return v / s


# The controller's constants as the compiled law reads them (CraneController.record), SI units.
CRANE_DTYPE = np.dtype([
    ("dt", "f8"),              # s, control period
    ("alpha", "f8"),           # -, α of the α-β filter on θ
    ("beta", "f8"),            # -, β of the α-β filter on θ
    ("k_cmd", "f8"),           # -, command filter's factor per tick (1: none)
    ("k_p", "f8"),             # -, pressure filter's factor per tick
    ("k_load", "f8"),          # -, load force's slow-part filter factor per tick
    ("lam", "f8"),             # 1/s
    ("lam_i", "f8"),           # 1/s²
    ("tip_gain", "f8"),        # 1/s
    ("damping", "f8"),         # -, active damping (0: no dashpot)
    ("inertia_ff", "f8"),      # 1: the dashpot ignores the planned acceleration's force
    ("deadband_comp", "f8"),   # 1: jump the spool's overlap
    ("deadband_ramp", "f8"),   # -, of the overlap
    ("area_bore", "f8"),       # m²
    ("area_rod", "f8"),        # m²
    ("flow_gain", "f8"),       # m²/(s·√Pa)
    ("supply_pressure", "f8"), # Pa
    ("tank_pressure", "f8"),   # Pa
    ("leakage", "f8"),         # m³/(s·Pa)
    ("spool_max", "f8"),       # m
    ("deadband", "f8"),        # m, the valve's overlap
    ("meter_out_ratio", "f8"),  # -, meter-out over meter-in land
    ("valve_compensated", "f8"),  # 1: a pressure-compensated section
    ("compensator_dp", "f8"),  # Pa, its compensator's Δp
    ("counterbalance", "f8"),  # 1: a counterbalance valve on the bore side
    ("cb_pressure", "f8"),     # Pa
    ("cb_pilot_ratio", "f8"),  # -
    ("cb_band", "f8"),         # Pa
    ("l0", "f8"),              # m, cylinder base to pivot (Eq. 8)
    ("l1", "f8"),              # m, pivot to pin (Eq. 8)
    ("geometry_alpha", "f8"),  # rad, mounting angle (Eq. 8)
    ("length", "f8"),          # m, boom length
    ("hold_enter", "f8"),      # rad, |e| under which a finished move holds (valve centred)
    ("hold_exit", "f8"),       # rad, |e| over which a hold controls again
    ("hold_rate", "f8"),       # rad/s, |θ̇| under which a finished move may hold
])

# The controller's memory (CraneController.state, updated in place by the compiled law)
CRANE_STATE = ("theta", "theta_dot", "p1", "p2", "integral", "command", "force_slow",
               "tip_slow", "dashpot", "inertia", "plan_t0", "plan_theta0", "plan_theta1",
               "holding")
(_THETA, _THETA_DOT, _P1, _P2, _INTEGRAL, _COMMAND, _FORCE_SLOW, _TIP_SLOW, _DASHPOT, _INERTIA,
 _PLAN_T0, _PLAN_THETA0, _PLAN_THETA1, _HOLDING) = range(len(CRANE_STATE))
CRANE_DIAGNOSTICS = ("theta_ref", "theta_ref_dot", "velocity_cmd", "load_force",
                     "counterbalance")


@jit
def plan_at(plan, t0, theta0, theta1, t):
    """(θ_r, θ̇_r, θ̈_r) of a :class:`MovePlan` at time ``t`` [s]; ``plan`` holds its samples
    as rows (t after t0, θ, θ̇, θ̈ of each interval)."""
    times = plan[0]
    tau = t - t0
    if tau <= 0.0:
        return theta0, 0.0, 0.0
    if tau >= times[-1]:
        return theta1, 0.0, 0.0
    k = min(int(np.searchsorted(times, tau, side="right")) - 1, times.size - 2)
    return (np.interp(tau, times, plan[1]), np.interp(tau, times, plan[2]), plan[3, k])


@jit
def crane_filter(c, st, theta_meas, p1_meas, p2_meas):
    """The measurement filters of one tick (in place on ``st``, :data:`CRANE_STATE`): the α-β
    filter on θ, the first-order filter on the pressures."""
    dt = c["dt"]
    pred = st[_THETA] + dt * st[_THETA_DOT]
    r = theta_meas - pred
    st[_THETA] = pred + c["alpha"] * r
    st[_THETA_DOT] += c["beta"] * r / dt
    st[_P1] += c["k_p"] * (p1_meas - st[_P1])
    st[_P2] += c["k_p"] * (p2_meas - st[_P2])


@jit
def crane_law(c, plan, st, t, tip_meas, diag):
    """The spool command of one tick after :func:`crane_filter` (module docstring, steps 1-4);
    the diagnostics :data:`CRANE_DIAGNOSTICS` into ``diag``."""
    theta, p1, p2 = st[_THETA], st[_P1], st[_P2]
    theta_r, theta_r_dot, theta_r_acc = plan_at(plan, st[_PLAN_T0], st[_PLAN_THETA0],
                                                st[_PLAN_THETA1], t)
    # step 1: the arm's surface -> virtual piston velocity, and the active damping: the
    # piston yields to the fast part of the load force like a dashpot B (the oil column
    # and the boom's mode are otherwise damped by leakage alone, ζ < 1 %, which bounds a
    # position loop's gain at 2 ζ ω, textbook for valve-controlled cylinders)
    e = theta - theta_r
    y_t = cylinder_length_derivatives(theta, c["l0"], c["l1"], c["geometry_alpha"], 0.0)[1]
    force = p1 * c["area_bore"] - p2 * c["area_rod"]
    # the planned acceleration's force is no disturbance: the dashpot leaves it alone
    force_dyn = force - (st[_INERTIA] * theta_r_acc / y_t if c["inertia_ff"] != 0.0 else 0.0)
    st[_FORCE_SLOW] += c["k_load"] * (force_dyn - st[_FORCE_SLOW])
    dashpot = (force_dyn - st[_FORCE_SLOW]) / st[_DASHPOT] if c["damping"] > 0.0 else 0.0
    st[_TIP_SLOW] += c["k_load"] * (tip_meas - st[_TIP_SLOW])
    tip_fast = (tip_meas - st[_TIP_SLOW]) / c["length"]
    velocity = (y_t * (theta_r_dot - c["lam"] * e - c["lam_i"] * st[_INTEGRAL]
                       + c["tip_gain"] * tip_fast)
                - dashpot)
    # step 2: the spool that delivers it against the measured load
    cb = 1.0
    if c["counterbalance"] != 0.0:
        cb = counterbalance_factor(p1, p2, c["cb_pressure"], c["cb_pilot_ratio"], c["cb_band"],
                                   c["tank_pressure"])
    spool_max = c["spool_max"]
    x = _spool_for_velocity(velocity, force, p1, p2, c["area_bore"], c["area_rod"],
                            c["flow_gain"], c["supply_pressure"], c["tank_pressure"],
                            c["leakage"], spool_max, c["meter_out_ratio"], c["counterbalance"],
                            c["valve_compensated"], c["compensator_dp"])
    # the valve: jump the overlap, stay within the travel
    d = c["deadband"]
    if d > 0.0 and c["deadband_comp"] != 0.0:
        edge = c["deadband_ramp"] * d
        x = (math.copysign(abs(x) + d, x) if abs(x) >= edge
             else x * (1.0 + d / edge))
    saturated = abs(x) >= spool_max
    x = max(-spool_max, min(spool_max, x))
    # step 5: the hold, on a valve with an overlap. A finished move within hold_enter of its
    # target, the boom still, centres the valve (the overlap and the counterbalance valve hold
    # the load: no flow to hunt with) and freezes the integral, until the error leaves
    # hold_exit (the hysteresis: a load change, a push, the leakage's creep); jumping the
    # overlap back and forth at rest is what hunts. A valve without one (zero lap) needs no
    # jump and keeps its active damping: it never holds.
    done = (d > 0.0 and c["hold_enter"] > 0.0
            and t - st[_PLAN_T0] >= plan[0, plan.shape[1] - 1])
    if st[_HOLDING] != 0.0:
        if abs(e) > c["hold_exit"] or not done:
            st[_HOLDING] = 0.0
    elif done and abs(e) < c["hold_enter"] and abs(st[_THETA_DOT]) < c["hold_rate"]:
        st[_HOLDING] = 1.0
    if st[_HOLDING] != 0.0:
        x = 0.0
    elif not saturated:  # anti-windup: the integral holds while the valve is at its stop
        st[_INTEGRAL] += e * c["dt"]
    st[_COMMAND] += c["k_cmd"] * (x - st[_COMMAND])
    diag[0], diag[1], diag[2], diag[3], diag[4] = theta_r, theta_r_dot, velocity, force, cb
    return st[_COMMAND]


@jit
def crane_tick(c, plan, st, t, theta_meas, tip_meas, p1_meas, p2_meas, diag):
    """One tick of :class:`CraneController` (no new move this tick)."""
    crane_filter(c, st, theta_meas, p1_meas, p2_meas)
    return crane_law(c, plan, st, t, tip_meas, diag)


@jit
def _filter_entry(c, st, theta_meas, p1_meas, p2_meas):
    crane_filter(c[0], st, theta_meas, p1_meas, p2_meas)


@jit
def _law_entry(c, plan, st, t, tip_meas, diag):
    return crane_law(c[0], plan, st, t, tip_meas, diag)


class CraneController:
    """The crane controller (module docstring).

    Parameters
    ----------
    config : CraneConfig, optional
        Every gain and option (:meth:`default_config` by default).
    **options
        Overrides of ``config`` by name (the fields of :class:`CraneConfig`); a name that is not
        an option raises ValueError.

    Examples
    --------
    The crane controller on the realistic crane, 30 -> 40 deg:

    >>> import math
    >>> from mjflex.controllers.crane import CraneController
    >>> from mjflex.plants import MujocoPlant
    >>> from mjflex.presets import preset_params
    >>> from mjflex.belief import default_belief
    >>> from mjflex.rollout import rollout
    >>> truth = preset_params("realistic")
    >>> told = default_belief(truth, "realistic").params  # the datasheet's, not the plant's
    >>> traj = rollout(MujocoPlant(truth), CraneController(), theta0=math.radians(30),
    ...                theta_final=math.radians(40), duration=4.0, belief=told)
    >>> abs(math.degrees(traj.theta[-1]) - 40.0) < 0.1
    True
    """

    name = "crane"

    @classmethod
    def default_config(cls) -> CraneConfig:
        return CraneConfig()

    def __init__(self, config: CraneConfig | None = None, **options: Any) -> None:
        self.config = configure(CraneConfig, config, options)
        self.diagnostics: dict[str, float] = {}
        self._plan: MovePlan | None = None
        self._pending: float | None = None

    # --- set-up -------------------------------------------------------------------------------
    def reset(self, setup: Setup) -> None:
        p = setup.params
        self.params: Params = p
        self.hyd = h = p.hydraulics
        self.geometry = g = CylinderGeometry.from_params(p.boom, p.hydraulics)
        dt = 1.0 / p.sim.control_rate
        self.dt = dt
        cfg = self.config
        samples = setup.at_rest or (setup.initial,)
        n = len(samples)
        theta = sum(m.theta for m in samples) / n
        p1 = sum(m.p1 for m in samples) / n
        p2 = sum(m.p2 for m in samples) / n
        # α-β filter gains from its bandwidth (critically damped constant-velocity tracker)
        w = 2.0 * math.pi * cfg.theta_filter_hz * dt
        self.record = pack(CRANE_DTYPE, {
            "dt": dt, "alpha": 2.0 * w - w * w / 2.0, "beta": w * w,
            "k_cmd": (1.0 - math.exp(-2.0 * math.pi * cfg.command_filter_hz * dt)
                      if cfg.command_filter_hz > 0.0 else 1.0),
            "k_p": 1.0 - math.exp(-2.0 * math.pi * cfg.pressure_filter_hz * dt),
            "k_load": 1.0 - math.exp(-2.0 * math.pi * cfg.load_filter_hz * dt),
            "lam": cfg.lam, "lam_i": cfg.lam_i, "tip_gain": cfg.tip_gain,
            "damping": cfg.damping, "inertia_ff": float(cfg.inertia_feedforward),
            "deadband_comp": float(cfg.deadband_compensation),
            "deadband_ramp": cfg.deadband_ramp, "area_bore": h.area_bore,
            "area_rod": h.area_rod, "flow_gain": h.flow_gain,
            "supply_pressure": h.supply_pressure, "tank_pressure": h.tank_pressure,
            "leakage": h.leakage, "spool_max": h.spool_max, "deadband": h.valve_deadband,
            "meter_out_ratio": h.meter_out_ratio,
            "valve_compensated": float(bool(h.valve_compensated)),
            "compensator_dp": h.compensator_dp,
            "counterbalance": float(bool(h.counterbalance)),
            "cb_pressure": h.counterbalance_pressure,
            "cb_pilot_ratio": h.counterbalance_pilot_ratio, "cb_band": h.counterbalance_band,
            "l0": g.l0, "l1": g.l1, "geometry_alpha": g.alpha, "length": p.boom.length,
            "hold_enter": cfg.hold_enter, "hold_exit": cfg.hold_exit,
            "hold_rate": cfg.hold_rate})
        st = self.state = np.zeros(len(CRANE_STATE))
        st[_THETA], st[_P1], st[_P2] = theta, p1, p2
        # the command starts where the law holds the boom at rest (the leakage null of the
        # belief's valve): the plant's own holding spool is not the controller's to know
        st[_COMMAND] = spool_for_velocity(0.0, self._force(p1, p2), p1, p2, h)
        st[_FORCE_SLOW] = self._force(p1, p2)
        st[_TIP_SLOW] = sum(m.tip_deflection for m in samples) / n
        st[_DASHPOT] = self._dashpot_coefficient(theta, p1, p2)
        self._diag = np.zeros(len(CRANE_DIAGNOSTICS))
        self._set_plan(self._make_plan(0.0, theta, setup.theta_final, p1, p2))
        self._pending = None

    def _set_plan(self, plan: MovePlan) -> None:
        self._plan = plan
        st = self.state
        st[_PLAN_T0], st[_PLAN_THETA0], st[_PLAN_THETA1] = plan.t0, plan.theta0, plan.theta1
        rows = np.zeros((4, plan.t.size))
        rows[0], rows[1], rows[2], rows[3, :-1] = plan.t, plan.theta, plan.rate, plan.accel
        self._table = rows
        self._pack = LawPack(LAW_CRANE, st, CRANE_DIAGNOSTICS, crane=self.record, table=rows)

    def compiled_law(self) -> LawPack:
        """The law as the compiled tick loop runs it (:func:`crane_tick`: the record, the
        plan's samples as rows, the memory :data:`CRANE_STATE`)."""
        return self._pack

    def _payload_estimate(self, theta: float, p1: float, p2: float) -> float:
        """Payload [kg] from the measured holding torque, rigid boom (for planning only)."""
        return payload_from_pressures(self.params, theta, p1, p2)

    def _dashpot_coefficient(self, theta: float, p1: float, p2: float) -> float:
        """B = damping · √(k_h m_eff) [N·s/m]: the oil column's stiffness k_h = β_e (A_bore²/V1
        + A_rod²/V2) at θ and the boom's inertia at the piston m_eff = J / (∂y/∂θ)², with the
        payload estimated from the holding torque (a series dashpot of about √(k m) damps a
        spring-mass mode most)."""
        h, b, g = self.hyd, self.params.boom, self.geometry
        payload = self._payload_estimate(theta, p1, p2)
        y, y_t = g.derivatives(theta)[:2]
        k_h = oil_column_stiffness(y, h.beta_e, h.area_bore, h.area_rod, g.y_min, g.y_max,
                                   h.dead_volume)
        inertia = b.mass * b.length**2 / 3 + payload * b.length**2
        self.state[_INERTIA] = inertia
        return max(self.config.damping, 1e-12) * math.sqrt(k_h * inertia / (y_t * y_t))

    def _make_plan(self, t0: float, theta: float, target: float, p1: float,
                   p2: float) -> MovePlan:
        """The move (:func:`~mjflex.controllers.planning.valve_plan`): ramps of
        ``ramp_periods`` periods of the first mode at the payload estimate (at least
        ``min_ramp``), without the planner's authority cap (measured: 113 of 210 tuning cases
        pass with it, 110 without, and paper's 6 MPa supply case settled 0.01 s past its
        limit with it)."""
        cfg, b = self.config, self.params.boom
        payload = self._payload_estimate(theta, p1, p2)
        omega = exact_frequency(b.length, b.mass, b.EI, payload)
        ramp = max(cfg.min_ramp, cfg.ramp_periods * 2.0 * math.pi / omega)
        return valve_plan(t0, theta, target, self.params, self.geometry, payload, ramp,
                          cfg.speed_margin, cfg.load_factor, cfg.lift_decel,
                          cfg.lift_decel_floor, authority=False)

    def set_target(self, theta_final: float) -> None:
        """A new move: planned at the next tick from where the boom is."""
        self._pending = theta_final

    # --- each tick ----------------------------------------------------------------------------
    def _force(self, p1: float, p2: float) -> float:
        return p1 * self.hyd.area_bore - p2 * self.hyd.area_rod

    def __call__(self, obs: Observation) -> float:
        st, diag = self.state, self._diag
        _filter_entry(self.record, st, float(obs.theta), float(obs.p1), float(obs.p2))
        if self._pending is not None:  # a new move, planned from the filtered state
            theta, p1, p2 = float(st[_THETA]), float(st[_P1]), float(st[_P2])
            self._set_plan(self._make_plan(obs.t, theta, self._pending, p1, p2))
            st[_DASHPOT] = self._dashpot_coefficient(theta, p1, p2)
            self._pending = None
        command = _law_entry(self.record, self._table, st, float(obs.t),
                             float(obs.tip_deflection), diag)
        self.diagnostics = dict(zip(CRANE_DIAGNOSTICS, diag.tolist(), strict=True))
        return float(command)

    def gains(self) -> dict[str, Any]:
        out: dict[str, Any] = dict(self.config.options())
        if self._plan is not None:
            out.update({"plan_speed_rad_s": self._plan.speed,
                        "plan_duration_s": self._plan.duration})
        return out

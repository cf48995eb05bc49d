"""The honest peer (``--controller pid``): what a crane engineer would fit to a luffing cylinder.

A textbook electro-hydraulic position servo (Merritt 1967, Ch. 7-8; Jelali & Kroll 2003, Ch. 7;
Watton 2009) on sensors and belief only (DESIGN, "Belief and truth"): it reads the boom
angle θ, the two chamber pressures P1, P2 and the time (nothing else of the
:class:`~mjflex.interface.Observation`), and designs from ``setup.params``, the belief (the
preset's nominal values of the uncertain parameters, the known ones as built); the payload is
estimated from the holding pressures. docs/pid.md gives the law and the gain rule with their
sources; per control tick of period T:

1. **Ramp generator** (:func:`~mjflex.controllers.planning.valve_plan`, planned at each move,
   the crane controller's planner without its raising-deceleration cap): a
   rest-to-rest trapezoid θ_r, θ̇_r, θ̈_r whose rate stays under ``speed_margin`` of the
   valve's rated rate at each angle (:func:`max_piston_speed`: fully open, against the weight),
   whose acceleration leaves the cylinder the force to deliver it (the planner's
   authority), reaches the top rate in no less than ``ramp_periods``
   periods of the lowest mode ω_1 and asks at most ``load_factor`` x the weight's moment.
2. **Pressure filter**: P̄_i ← P̄_i + k_p (P_i − P̄_i), first order at ``pressure_filter_hz``;
   the load force F = P̄1 A_bore − P̄2 A_rod = A_bore p_L (p_L = P1 − P2 A_rod / A_bore).
3. **Load-pressure feedback** (dynamic pressure feedback, Merritt 1967 Ch. 8): the load
   force the ramp does not ask for, F_d = F − Ĵ θ̈_r / (∂y/∂θ), high-passed at ω_c
   (F_s ← F_s + k_c (F_d − F_s)), makes the piston yield like a dashpot B:
   v_pf = −(F_d − F_s) / B, the damping ζ_pf of the oil column's mode.
4. **PI on the angle with velocity feed-forward**, as a piston velocity [m/s]:
   v = ∂y/∂θ (θ̇_r(t + τ) + K_v e + K_i I) + v_pf, e = θ_r(t) − θ, the ramp's rate taken
   τ ahead (the command filter's and the valve's lag, :func:`valve_lag`).
5. **Valve inverse** (:func:`spool_for_speed`): the opening beyond the overlap that passes
   A_in v through the meter-in land at the measured pressure of the chamber it fills,
   x = A_in v' / (k_q √Δp_in) (flow linearisation, Jelali & Kroll 2003 Ch. 7).
6. **Overlap compensation, limit, anti-windup**: x_o = x + d · clip(x / (ε d), −1, 1) (the
   belief's overlap d jumped, linear within ε d of the null), clipped to ±x_max;
   I ← I + T e only while holding (the ramp at rest) outside the in-position window and not
   pushing against the valve's stop (conditional integration, Åström & Hägglund 2006).
7. **Command filter**: u ← u + k_u (clip(x_o) − u), first order at ω_u = 4 K_v.

The gains follow one rule on belief values (:func:`design_gains`), the same for every case of a
preset, evaluated at each move for the payload m_d = max(m̂_p, the belief's nominal): the oil
column's k_h = β_e (A_bore²/V1 + A_rod²/V2) and m_eff = Ĵ / (∂y/∂θ)² give
ω_h = √(k_h / m_eff) (Merritt 1967 Ch. 6; Jelali & Kroll 2003 Ch. 4), the boom's first
bending mode ω_b (:func:`~mjflex.beam.exact_frequency`), the lowest coupled mode by Dunkerley's
formula ω_1 = (ω_h⁻² + ω_b⁻²)^(-1/2); B = √(k_h m_eff) / (2 ζ_pf); K_v = min(κ · 2 ζ_pf ω_1,
κ_v 2π f_v) (the classic bound K_v < 2 ζ_h ω_h of a valve-controlled cylinder, Merritt 1967
Ch. 8, Jelali & Kroll 2003 Ch. 7, with ζ_h raised to ζ_pf by the pressure feedback, and
the valve's bandwidth f_v); K_i = ``integral_ratio`` K_v²; ω_c = ``highpass_ratio`` ω_1.

References
----------
H. E. Merritt, Hydraulic Control Systems, Wiley (1967), Ch. 6 (ω_h, ζ_h of a valve-controlled
piston), Ch. 8 (the position servo's K_v < 2 ζ_h ω_h, pressure feedback).
M. Jelali, A. Kroll, Hydraulic Servo-systems, Springer (2003), Ch. 4 (the differential
cylinder's stiffness), Ch. 7 (linear control, flow linearisation, pressure feedback).
J. Watton, Fundamentals of Fluid Power Control, Cambridge University Press (2009).
S. Dunkerley, Phil. Trans. R. Soc. A 185 (1894) 279-360 (1/ω_1² ≈ Σ 1/ω_i²; W. T. Thomson,
Theory of Vibration with Applications, Sec. 6.8).
W. Singhose, "Command shaping for flexible systems: a review of the first 50 years",
Int. J. Precis. Eng. Manuf. 10 (2009) 153-168 (a constant-acceleration phase of whole periods).
K. J. Åström, T. Hägglund, Advanced PID Control, ISA (2006), Ch. 3 (integrator windup).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from mjflex.beam import exact_frequency
from mjflex.controllers.base import Setup
from mjflex.controllers.config import ControllerConfig, configure
from mjflex.controllers.estimation import payload_from_pressures
from mjflex.controllers.planning import MovePlan, valve_plan
from mjflex.controllers.valve_inverse import (
    max_piston_speed,
    spool_for_speed,
    valve_lag,
)
from mjflex.hydraulics.geometry import CylinderGeometry, oil_column_stiffness
from mjflex.interface import Observation
from mjflex.params import Params

__all__ = ["PidConfig", "PidController", "PidGains", "design_gains", "spool_for_speed",
           "max_piston_speed", "PID_DIAGNOSTICS"]

PID_DIAGNOSTICS = ("theta_ref", "theta_ref_dot", "error", "integral", "velocity_cmd",
                   "velocity_pf", "load_force", "spool_unlimited")


@dataclass(frozen=True)
class PidConfig(ControllerConfig):
    """The pid controller's rule (:class:`PidController`, :func:`design_gains`), SI units.

    These are the constants of the gain *rule*, not gains: every gain follows from them and the
    belief (docs/pid.md, "The gain rule"); they were chosen on nominal moves of the three
    presets (docs/pid.md, "How the constants were chosen"), never per case.

    Attributes
    ----------
    speed_margin : float
        Share [-] of the valve's rated rate at each angle the ramp may use (default 0.85: the
        rest is the PI's authority); (0, 1].
    ramp_periods : float
        The ramp reaches its top rate in at least this many periods 2π/ω_1 of the lowest
        mode [-] (default 1).
    load_factor : float
        The ramp's inertial moment Ĵ θ̈_r at most this many times the static weight moment [-]
        (default 3, a crane's dynamic factor).
    damping_ratio : float
        ζ_pf [-], the damping the load-pressure feedback gives the oil column's mode
        (default 0.5; 0: no pressure feedback, the loop gain then from ``natural_damping``).
    natural_damping : float
        ζ [-] of the oil column without pressure feedback (default 0.02, "a few per cent",
        Merritt 1967 Ch. 6); used only with ``damping_ratio`` 0.
    loop_ratio : float
        κ [-]: K_v = κ · 2 ζ ω_1, the share of the stability bound (default 0.4, 8 dB of gain
        margin).
    valve_ratio : float
        κ_v [-]: K_v at most κ_v · 2π f_v (default 0.25: a first-order valve's lag at the
        crossover 14°).
    integral_ratio : float
        ω_i / K_v [-], the PI's corner under the loop's crossover: K_i = (ω_i / K_v) K_v²
        [1/s²] (default 0.25, T_i = 4 / K_v; 0: no integral).
    highpass_ratio : float
        ω_c / ω_1 [-], the pressure feedback's high-pass corner (default 0.5; docs/pid.md on
        0.25, which keeps ω_c under the loop's crossover but settled fewer nominal moves).
    acceleration_feedforward : bool
        The pressure feedback leaves the ramp's own inertial force Ĵ θ̈_r / (∂y/∂θ) alone
        (default True).
    pressure_filter_hz : float
        First-order filter on the measured pressures [Hz] (default 50; > 0).
    command_filter_ratio : float
        ω_u / K_v [-], the spool command's first-order filter (default 4: 14° of lag at the
        crossover; 0: none).
    deadband_ramp : float
        ε [-]: within ε d of the null the overlap jump is linear (default 0.2).
    deadband_compensation : bool
        Jump the belief's overlap d (default True).
    in_position : float
        The hold's in-position window [rad] (default 0.05 deg: three encoder σ at realistic's
        noise, half the 0.1 deg final-error target): inside it the integral holds.
    integrate_moving : bool
        Integrate while the ramp moves too (default False: the integral acts in the hold).
    nominal_floor : bool
        Design the gains for at least the belief's nominal payload (default True: a lighter
        boom's gains do not meet a heavier load, a pick-up, unprepared).
    valve_lead : bool
        Feed the ramp's rate forward ahead by the command filter's and the valve's lag
        (default True).
    measured_flow : bool
        The valve inverse at the measured chamber pressure (default True); False: at steady
        flow against the load force (:func:`_speed_per_opening`).
    """

    controller: ClassVar[str] = "pid"

    speed_margin: float = 0.85  # share of the fully open valve's rate the ramp may use
    ramp_periods: float = 1.0  # acceleration phases last this many periods of ω_1
    load_factor: float = 3.0  # the ramp's inertial moment, x the static weight moment
    damping_ratio: float = 0.5  # ζ_pf the load-pressure feedback adds (0: none)
    natural_damping: float = 0.02  # ζ of the oil column without it (used only then)
    loop_ratio: float = 0.4  # κ: K_v = κ · 2 ζ ω_1
    valve_ratio: float = 0.25  # κ_v: K_v <= κ_v · 2π f_v
    integral_ratio: float = 0.25  # ω_i / K_v: K_i = ω_i K_v
    highpass_ratio: float = 0.5  # ω_c / ω_1: the pressure feedback's high-pass corner
    acceleration_feedforward: bool = True  # the pressure feedback ignores the ramp's own force
    pressure_filter_hz: float = 50.0  # Hz: first-order filter on the pressures
    command_filter_ratio: float = 4.0  # ω_u / K_v: first-order filter on the command (0: none)
    deadband_ramp: float = 0.2  # ε, of the overlap: the jump is linear within ε d of the null
    deadband_compensation: bool = True  # jump the belief's overlap
    in_position: float = math.radians(0.05)  # rad: the hold's in-position window (0: none)
    integrate_moving: bool = False  # integrate while the ramp moves too
    nominal_floor: bool = True  # design for at least the belief's nominal payload
    valve_lead: bool = True  # feed the ramp's rate forward ahead by the valve's lag
    measured_flow: bool = True  # the valve's flow at the measured chamber pressure

    def __post_init__(self) -> None:
        for name in ("speed_margin", "ramp_periods", "load_factor", "loop_ratio",
                     "valve_ratio", "natural_damping"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"pid option {name} must be a finite number > 0, got {value!r}")
        for name in ("damping_ratio", "integral_ratio", "highpass_ratio", "pressure_filter_hz",
                     "command_filter_ratio", "deadband_ramp", "in_position"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"pid option {name} must be a finite number >= 0, "
                                 f"got {value!r}")
        if self.speed_margin > 1.0:
            raise ValueError(f"pid option speed_margin must be <= 1, got {self.speed_margin}")
        if self.pressure_filter_hz <= 0.0:
            raise ValueError("pid option pressure_filter_hz must be > 0 Hz, got "
                             f"{self.pressure_filter_hz}")
        if self.deadband_compensation and self.deadband_ramp <= 0.0:
            raise ValueError("pid option deadband_ramp must be > 0 with deadband_compensation")


# --- the gain rule -------------------------------------------------------------------------------

@dataclass(frozen=True)
class PidGains:
    """The gains :func:`design_gains` gives, SI units.

    Attributes
    ----------
    payload : float
        m_d, the payload they were designed for [kg].
    inertia : float
        m l² / 3 + m_d l², the boom's inertia about the pivot they were designed for [kg·m²].
    omega_h : float
        ω_h, the oil column's natural frequency at the worst angle of the move [rad/s].
    omega_b : float
        ω_b, the boom's first bending mode with m_d [rad/s].
    omega_1 : float
        ω_1 = (ω_h⁻² + ω_b⁻²)^(-1/2), the lowest coupled mode (Dunkerley) [rad/s].
    k_v : float
        K_v, the position loop gain [1/s].
    k_i : float
        K_i, the integral gain [1/s²].
    dashpot : float
        B, the pressure feedback's dashpot [N·s/m] (inf: none).
    omega_c : float
        ω_c, the pressure feedback's high-pass corner [rad/s].
    omega_u : float
        ω_u, the command filter's corner [rad/s] (0: none).
    loop_bound : float
        The loop gain the oil column allows, κ · 2 ζ ω_1 [1/s].
    valve_bound : float
        The loop gain the valve allows, κ_v · 2π f_v [1/s] (inf for an ideal valve).
    """

    payload: float
    inertia: float
    omega_h: float
    omega_b: float
    omega_1: float
    k_v: float
    k_i: float
    dashpot: float
    omega_c: float
    omega_u: float
    loop_bound: float
    valve_bound: float

    def as_dict(self) -> dict[str, float]:
        """Every gain with its unit in the name."""
        return {"payload_design_kg": self.payload, "inertia_design_kg_m2": self.inertia,
                "omega_h_rad_s": self.omega_h, "omega_b_rad_s": self.omega_b,
                "omega_1_rad_s": self.omega_1, "k_v_per_s": self.k_v, "k_i_per_s2": self.k_i,
                "dashpot_n_s_per_m": self.dashpot, "omega_c_rad_s": self.omega_c,
                "omega_u_rad_s": self.omega_u,
                "loop_bound_per_s": self.loop_bound, "valve_bound_per_s": self.valve_bound}


def _oil_column(params: Params, theta: float, inertia: float) -> tuple[float, float]:
    """(k_h [N/m], m_eff [kg]) at θ: k_h = β_e (A_bore² / V1 + A_rod² / V2), the two oil
    columns of a differential cylinder in parallel (Jelali & Kroll 2003, Ch. 4), V_i the
    chamber volumes with the dead volume; m_eff = Ĵ / (∂y/∂θ)²."""
    b, h = params.boom, params.hydraulics
    g = CylinderGeometry.from_params(b, h)
    y, y_t = g.derivatives(theta)[:2]
    k_h = oil_column_stiffness(y, h.beta_e, h.area_bore, h.area_rod, g.y_min, g.y_max,
                               h.dead_volume)
    return k_h, inertia / (y_t * y_t)


def design_gains(params: Params, config: PidConfig, theta0: float, theta1: float,
                 payload: float) -> PidGains:
    """The gain rule (module docstring, docs/pid.md) on the belief ``params`` for a move from
    ``theta0`` to ``theta1`` [rad] for the payload ``payload`` [kg] (m_d).

    ω_h is the lowest of the oil column's √(k_h / m_eff) at the start, the middle and the end
    of the move; B = √(k_h m_eff) / (2 ζ_pf) at the target (where the boom is held);
    K_v = min(κ · 2 ζ ω_1, κ_v · 2π f_v) with ζ = ζ_pf (or ``natural_damping`` without
    pressure feedback); K_i = (ω_i / K_v) K_v²; ω_c = ``highpass_ratio`` · ω_1;
    ω_u = ``command_filter_ratio`` · K_v.
    """
    b, h = params.boom, params.hydraulics
    cfg = config
    inertia = b.mass * b.length ** 2 / 3.0 + payload * b.length ** 2
    omega_h = min(math.sqrt(k / m) for k, m in (
        _oil_column(params, th, inertia) for th in (theta0, 0.5 * (theta0 + theta1), theta1)))
    omega_b = exact_frequency(b.length, b.mass, b.EI, payload)
    omega_1 = 1.0 / math.sqrt(omega_h ** -2 + omega_b ** -2)
    zeta = cfg.damping_ratio if cfg.damping_ratio > 0.0 else cfg.natural_damping
    k_h, m_eff = _oil_column(params, theta1, inertia)
    dashpot = (math.sqrt(k_h * m_eff) / (2.0 * cfg.damping_ratio) if cfg.damping_ratio > 0.0
               else math.inf)
    loop_bound = cfg.loop_ratio * 2.0 * zeta * omega_1
    valve_bound = (math.inf if h.valve_model == "ideal"
                   else cfg.valve_ratio * 2.0 * math.pi * h.valve_bandwidth)
    k_v = min(loop_bound, valve_bound)
    return PidGains(payload=payload, inertia=inertia, omega_h=omega_h, omega_b=omega_b,
                    omega_1=omega_1, k_v=k_v, k_i=cfg.integral_ratio * k_v * k_v,
                    dashpot=dashpot, omega_c=cfg.highpass_ratio * omega_1,
                    omega_u=cfg.command_filter_ratio * k_v,
                    loop_bound=loop_bound, valve_bound=valve_bound)


# --- the controller ------------------------------------------------------------------------------

class PidController:
    """The pid controller (module docstring; docs/pid.md).

    Parameters
    ----------
    config : PidConfig, optional
        The rule's constants (:meth:`default_config` by default).
    **options
        Overrides of ``config`` by name (the fields of :class:`PidConfig`); a name that is not
        an option raises ValueError.

    Examples
    --------
    >>> import math
    >>> from mjflex.controllers.pid import PidController
    >>> from mjflex.plants import MujocoPlant
    >>> from mjflex.presets import preset_params
    >>> from mjflex.belief import default_belief
    >>> from mjflex.rollout import rollout
    >>> truth = preset_params("realistic")
    >>> told = default_belief(truth, "realistic").params  # the datasheet's, not the plant's
    >>> traj = rollout(MujocoPlant(truth), PidController(), theta0=math.radians(30),
    ...                theta_final=math.radians(40), duration=3.0, belief=told)
    >>> abs(math.degrees(traj.theta[-1]) - 40.0) < 0.1
    True
    """

    name = "pid"

    @classmethod
    def default_config(cls) -> PidConfig:
        return PidConfig()

    def __init__(self, config: PidConfig | None = None, **options: Any) -> None:
        self.config = configure(PidConfig, config, options)
        self.diagnostics: dict[str, float] = {}
        self._plan: MovePlan | None = None
        self._gains: PidGains | None = None
        self._pending: float | None = None

    # --- set-up -------------------------------------------------------------------------------
    def reset(self, setup: Setup) -> None:
        """Design from the belief ``setup.params`` and the readings at rest (``setup.at_rest``,
        or ``setup.initial``); nothing else of ``setup`` is read but the target."""
        p = setup.params
        cfg = self.config
        self.params: Params = p
        self.hyd = h = p.hydraulics
        self.geometry = CylinderGeometry.from_params(p.boom, h)
        self.dt = dt = 1.0 / p.sim.control_rate
        self.k_p = 1.0 - math.exp(-2.0 * math.pi * cfg.pressure_filter_hz * dt)
        samples = setup.at_rest or (setup.initial,)
        n = len(samples)
        self.theta = sum(m.theta for m in samples) / n
        self.p1 = sum(m.p1 for m in samples) / n
        self.p2 = sum(m.p2 for m in samples) / n
        self.integral = 0.0
        self.force_slow = self._force()
        self.payload = payload_from_pressures(p, self.theta, self.p1, self.p2)
        self._start_move(0.0, setup.theta_final)
        # the command at rest: the belief's hold (the leakage null, 0 for a zero-leak valve)
        self.command = self._spool(0.0, self.force_slow)
        self._pending = None

    def _force(self) -> float:
        return self.p1 * self.hyd.area_bore - self.p2 * self.hyd.area_rod

    def _start_move(self, t0: float, target: float) -> None:
        """Gains and ramp for a move from the present angle to ``target`` at ``t0`` [s]."""
        cfg, b, h = self.config, self.params.boom, self.hyd
        theta = self.theta
        design = max(self.payload, b.payload) if cfg.nominal_floor else self.payload
        gains = self._gains = design_gains(self.params, cfg, theta, target, design)
        self.k_c = 1.0 - math.exp(-gains.omega_c * self.dt)
        self.k_u = 1.0 - math.exp(-gains.omega_u * self.dt) if gains.omega_u > 0.0 else 1.0
        self.lead = ((valve_lag(h) + (1.0 / gains.omega_u if gains.omega_u > 0.0 else 0.0))
                     if cfg.valve_lead else 0.0)
        # the boom as it is (the estimate): the ramp's forces and the inertial feed-forward
        self.inertia = b.mass * b.length ** 2 / 3.0 + self.payload * b.length ** 2
        ramp = cfg.ramp_periods * 2.0 * math.pi / gains.omega_1
        self._plan = valve_plan(t0, theta, target, self.params, self.geometry, self.payload,
                                ramp, cfg.speed_margin, cfg.load_factor)

    def set_target(self, theta_final: float) -> None:
        """A new move: its gains and ramp at the next tick, from where the boom is."""
        self._pending = theta_final

    # --- each tick ----------------------------------------------------------------------------
    def _spool(self, velocity: float, force: float) -> float:
        return spool_for_speed(velocity, force, self.p1, self.p2, self.hyd,
                               self.config.measured_flow)

    def __call__(self, obs: Observation) -> float:
        cfg, h = self.config, self.hyd
        self.theta = theta = float(obs.theta)
        self.p1 += self.k_p * (float(obs.p1) - self.p1)
        self.p2 += self.k_p * (float(obs.p2) - self.p2)
        force = self._force()
        if self._pending is not None:  # a new move: the payload now, then gains and ramp
            self.payload = payload_from_pressures(self.params, theta, self.p1, self.p2)
            self._start_move(float(obs.t), self._pending)
            self._pending = None
        g = self._gains
        assert g is not None and self._plan is not None
        t = float(obs.t)
        theta_r, rate_r, accel_r = self._plan.at(t)
        y_t = self.geometry.derivatives(theta)[1]
        inertial = self.inertia * accel_r / y_t  # N: the force the ramp's acceleration asks for
        # load-pressure feedback: the high-passed load force the ramp does not ask for
        force_d = force - (inertial if cfg.acceleration_feedforward else 0.0)
        self.force_slow += self.k_c * (force_d - self.force_slow)
        v_pf = -(force_d - self.force_slow) / g.dashpot
        # PI on the angle with the ramp's rate fed forward, as a piston velocity; the rate ahead
        # by the lags after it (the command filter's and the valve's)
        error = theta_r - theta
        _, rate_ff, accel_ff = self._plan.at(t + self.lead)
        velocity = y_t * (rate_ff + g.k_v * error + g.k_i * self.integral) + v_pf
        x = self._spool(velocity, self.force_slow + self.inertia * accel_ff / y_t)
        d = h.valve_deadband
        if d > 0.0 and cfg.deadband_compensation:  # jump the overlap
            x += d * max(-1.0, min(1.0, x / (cfg.deadband_ramp * d)))
        # anti-windup (conditional integration): the integral holds while the valve is at its
        # stop, while the ramp moves (unless integrate_moving) and, holding, inside the
        # in-position window
        holding = rate_r == 0.0 and accel_r == 0.0
        saturated = abs(x) >= h.spool_max and error * x > 0.0
        if not saturated and (cfg.integrate_moving or holding) and abs(error) > cfg.in_position:
            self.integral += error * self.dt
        self.command += self.k_u * (max(-h.spool_max, min(h.spool_max, x)) - self.command)
        self.diagnostics = {"theta_ref": theta_r, "theta_ref_dot": rate_r, "error": error,
                            "integral": self.integral, "velocity_cmd": velocity,
                            "velocity_pf": v_pf, "load_force": force, "spool_unlimited": x}
        return self.command

    def gains(self) -> dict[str, Any]:
        out: dict[str, Any] = dict(self.config.options())
        if self._gains is not None:
            out.update(self._gains.as_dict())
            out["payload_estimate_kg"] = self.payload
        if self._plan is not None:
            out.update({"plan_speed_rad_s": self._plan.speed,
                        "plan_duration_s": self._plan.duration})
        return out

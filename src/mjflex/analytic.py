"""The paper's assumed-mode arm model with one flexible mode (Eqs. 2-13), corrected per ERRATA.

Coordinates: θ from the horizontal X axis, gravity along −Y, q1 the modal coordinate of the
first clamped-free mode φ1 (printed normalisation, Eq. 10), w(x, t) = φ1(x) q1(t).

Corrections applied (ERRATA, 'Equations'); ``printed=True`` restores the printed Eq. 13:

- Eq. 2, V: V = g sinθ (m l/2 + m_p l) + g cosθ q1 (m/l E1 + m_p C1) + ½ EI D1 q1²
  (payload weight and the weight acting on the deflection).
- Eq. 13, v0: 2 θ̇ q1 q̇1 (m/l A1 + m_p C1²) + g cosθ (m l/2 + m_p l) − g sinθ q1 (m/l E1 + m_p C1)
  (d/dt(α0 θ̇) brings q1; the printed gravity term ½ m g cosθ lacks l and the payload).
- Eq. 13, v1: EI D1 q1 − θ̇² q1 (m/l A1 + m_p C1²) + g cosθ (m/l E1 + m_p C1).
- Eq. 7: R_1 = F ∂y/∂q1 when the pin sits on the flexible boom (mount ``beam``); R_1 = 0 for the
  paper's ``hub`` mount.

J = m l²/3 (uniform boom about its pivot; ERRATA). An optional modal damping c1 q̇1 in the q1
equation lets the one-mode model carry the chain's first-mode structural damping.

The cylinder is the MuJoCo plant's (:mod:`mjflex.hydraulics.stepper`): the pressure rates are
:func:`~mjflex.hydraulics.stepper.chamber_rates` (valve flows at the effective spool opening and
the supply pressure, port reliefs, counterbalance valve, volumes held in the stroke) and the force
along it :func:`~mjflex.hydraulics.stepper.rod_force` (Eq. 19 + Stribeck friction + end stops).
A world-frame force (f_x, f_z) at the tip enters through its generalised forces
(:func:`tip_generalized_forces`).

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005) 759-775, Eqs. 2-13, 17-19.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from mjflex._jit import jit
from mjflex._records import pack, pack_record
from mjflex.beam import mode_integrals, mode_shape, mode_shape_d2
from mjflex.hydraulics import (
    CylinderGeometry,
    HydraulicCylinder,
    cylinder_length_derivatives,
    joint_torque,
    packed_cylinder_torque,
)
from mjflex.hydraulics.stepper import chamber_rates, cylinder_record, rod_force
from mjflex.params import Params

__all__ = ["ARM_DTYPE", "ArmModel", "StaticEquilibrium", "AnalyticArm", "arm_terms",
           "arm_accelerations", "arm_drift_and_input", "tip_position", "tip_generalized_forces",
           "cylinder_motion", "plant_rhs", "make_rk4_step"]

# The one-mode arm as compiled code reads it (ArmModel.record), by name; SI units.
ARM_DTYPE = np.dtype([
    ("inertia", "f8"),          # kg·m², J + m_p l²: α0 at q1 = 0 (Eq. 12)
    ("modal_mass", "f8"),       # kg, α1 = m/l A1 + m_p C1² (Eq. 12)
    ("coupling", "f8"),         # kg·m, γ1 = m/l B1 + m_p l C1 (Eq. 12)
    ("weight_moment", "f8"),    # N·m, g (m l/2 + m_p l) (ERRATA Eq. 2)
    ("weight_modal", "f8"),     # N, g (m/l E1 + m_p C1) (ERRATA Eq. 2)
    ("modal_stiffness", "f8"),  # N/m, EI D1
    ("modal_damping", "f8"),    # kg/s, c1
    ("printed", "f8"),          # 1 = the printed Eq. 13
    ("printed_weight", "f8"),   # N, ½ m g: the printed gravity term of v0 (Eq. 13)
    ("length", "f8"),           # m, l: the tip's distance from the pivot along e1
    ("tip_mode", "f8"),         # -, C1 = φ1(l): the tip's deflection per q1 (Eq. 9)
])


@jit
def arm_terms(c, theta: float, q1: float, theta_dot: float,
              q1_dot: float) -> tuple[float, float, float, float, float]:
    """``(α0, γ1, α1, v0, v1)`` of Eqs. 12-13 (corrected, or printed when ``c["printed"]``)
    plus the modal damping c1 q̇1 in v1; ``c`` is an :data:`ARM_DTYPE` record."""
    a1, g1, k1 = c["modal_mass"], c["coupling"], c["modal_stiffness"]
    gmom, gmod = c["weight_moment"], c["weight_modal"]
    a0 = c["inertia"] + a1 * q1 * q1
    cs, sn = math.cos(theta), math.sin(theta)
    if c["printed"] != 0.0:
        v0 = 2.0 * theta_dot * q1_dot * a1 + c["printed_weight"] * cs
        v1 = k1 * q1 - theta_dot**2 * q1 * a1
    else:
        v0 = 2.0 * theta_dot * q1 * q1_dot * a1 + gmom * cs - gmod * sn * q1
        v1 = k1 * q1 - theta_dot**2 * q1 * a1 + gmod * cs
    return a0, g1, a1, v0, v1 + c["modal_damping"] * q1_dot


@jit
def arm_accelerations(c, theta: float, q1: float, theta_dot: float, q1_dot: float,
                      torque: float, modal_force: float) -> tuple[float, float]:
    """``(θ̈, q̈1)`` from M q̈ + v = [T_f, R_1] (Eq. 11)."""
    a0, g1, a1, v0, v1 = arm_terms(c, theta, q1, theta_dot, q1_dot)
    r0, r1 = torque - v0, modal_force - v1
    det = a0 * a1 - g1 * g1
    return (a1 * r0 - g1 * r1) / det, (a0 * r1 - g1 * r0) / det


@jit
def arm_drift_and_input(c, theta: float, q1: float, theta_dot: float,
                        q1_dot: float) -> tuple[float, float, float, float]:
    """``(f3, f4, g3, g4)`` of ẋ = f(x) + g(x) T (Eq. 23)."""
    a0, g1, a1, v0, v1 = arm_terms(c, theta, q1, theta_dot, q1_dot)
    det = a0 * a1 - g1 * g1
    return (-a1 * v0 + g1 * v1) / det, (-a0 * v1 + g1 * v0) / det, a1 / det, -g1 / det


@dataclass(frozen=True)
class ArmModel:
    """Coefficients of the one-mode arm (Eqs. 11-13), resolved once from the parameters.

    Attributes are the paper's symbols: ``J`` [kg·m²], ``m_l`` = m/l [kg/m], ``m_p`` [kg],
    ``length`` l [m], ``EI`` [N·m²], mode integrals ``A1 B1 C1 D1 E1`` (:mod:`mjflex.beam`), ``g``
    [m/s²], ``c1`` modal damping [kg/s], ``printed`` selects the printed Eq. 13.
    """

    J: float
    m_l: float
    m_p: float
    length: float
    EI: float
    A1: float
    B1: float
    C1: float
    D1: float
    E1: float
    g: float
    c1: float = 0.0
    printed: bool = False

    @classmethod
    def from_params(cls, params: Params, *, printed: bool = False,
                    damping_ratio: float = 0.0) -> ArmModel:
        """Build from :class:`~mjflex.params.Params`; ``damping_ratio`` ζ1 of the first mode
        (θ locked) sets c1 = 2 ζ1 ω1 α1."""
        b = params.boom
        mi = mode_integrals(b.length)
        model = cls(J=b.mass * b.length**2 / 3.0, m_l=b.mass / b.length, m_p=b.payload,
                    length=b.length, EI=b.EI, A1=mi.A, B1=mi.B, C1=mi.C, D1=mi.D, E1=mi.E,
                    g=b.gravity, printed=printed)
        if damping_ratio:
            c1 = 2.0 * damping_ratio * model.clamped_frequency() * model.modal_mass
            model = dataclasses.replace(model, c1=c1)
        return model

    @property
    def modal_mass(self) -> float:
        """α1 = m/l A1 + m_p C1² [kg] (Eq. 12)."""
        return self.m_l * self.A1 + self.m_p * self.C1**2

    @property
    def coupling(self) -> float:
        """γ1 = m/l B1 + m_p l C1 [kg·m] (Eq. 12)."""
        return self.m_l * self.B1 + self.m_p * self.length * self.C1

    @property
    def gravity_moment(self) -> float:
        """m l/2 + m_p l [kg·m]: weight moment of the rigid boom and payload (ERRATA Eq. 2)."""
        return self.m_l * self.length**2 / 2.0 + self.m_p * self.length

    @property
    def gravity_modal(self) -> float:
        """m/l E1 + m_p C1 [kg]: the weight's projection on the mode (ERRATA Eq. 2)."""
        return self.m_l * self.E1 + self.m_p * self.C1

    def clamped_frequency(self) -> float:
        """Flexible frequency with θ locked, ω1 = √(EI D1 / α1) [rad/s] (one-mode model)."""
        return math.sqrt(self.EI * self.D1 / self.modal_mass)

    @functools.cached_property
    def record(self):
        """The model as compiled code takes it: an :data:`ARM_DTYPE` record, packed
        (:func:`mjflex._records.pack`; ``record[0]`` is the record)."""
        return pack(ARM_DTYPE, {
            "inertia": self.J + self.m_p * self.length**2, "modal_mass": self.modal_mass,
            "coupling": self.coupling, "weight_moment": self.g * self.gravity_moment,
            "weight_modal": self.g * self.gravity_modal, "modal_stiffness": self.EI * self.D1,
            "modal_damping": self.c1, "printed": float(self.printed),
            "printed_weight": 0.5 * self.m_l * self.length * self.g,
            "length": self.length, "tip_mode": self.C1})

    def mass_matrix(self, q1: float) -> tuple[float, float, float]:
        """``(α0, γ1, α1)`` of M in Eq. 12."""
        a0, g1, a1, _, _ = arm_terms(self.record[0], 0.0, q1, 0.0, 0.0)
        return a0, g1, a1

    def bias(self, theta: float, q1: float, theta_dot: float,
             q1_dot: float) -> tuple[float, float]:
        """``(v0, v1)`` of Eq. 13 (corrected, or printed if ``self.printed``), plus c1 q̇1."""
        _, _, _, v0, v1 = arm_terms(self.record[0], theta, q1, theta_dot, q1_dot)
        return v0, v1

    def accelerations(self, theta: float, q1: float, theta_dot: float, q1_dot: float,
                      torque: float, modal_force: float = 0.0) -> tuple[float, float]:
        """``(θ̈, q̈1)`` from M q̈ + v = [T_f, R_1] (Eq. 11)."""
        return arm_accelerations(self.record[0], theta, q1, theta_dot, q1_dot, torque, modal_force)

    def drift_and_input(self, theta: float, q1: float, theta_dot: float,
                        q1_dot: float) -> tuple[float, float, float, float]:
        """Acceleration parts of ẋ = f(x) + g(x) T (Eq. 23): ``(f3, f4, g3, g4)``.

        (f3, f4) = −M⁻¹ [v0, v1]ᵀ and (g3, g4) = M⁻¹ [1, 0]ᵀ; f1 = θ̇, f2 = q̇1, g1 = g2 = 0.
        """
        return arm_drift_and_input(self.record[0], theta, q1, theta_dot, q1_dot)

    def energy(self, theta: float, q1: float, theta_dot: float, q1_dot: float) -> float:
        """Mechanical energy T + V [J] (Eq. 2, corrected V)."""
        a0, g1, a1 = self.mass_matrix(q1)
        kinetic = 0.5 * (a0 * theta_dot**2 + 2.0 * g1 * theta_dot * q1_dot + a1 * q1_dot**2)
        potential = (self.g * (self.gravity_moment * math.sin(theta)
                               + self.gravity_modal * math.cos(theta) * q1)
                     + 0.5 * self.EI * self.D1 * q1 * q1)
        return kinetic + potential

    def tip_deflection(self, q1: float) -> float:
        """w(l, t) = C1 q1 [m] (Eq. 9)."""
        return self.C1 * q1

    @functools.cached_property
    def root_curvature(self) -> float:
        """φ1''(0) [1/m² per unit q1] (:func:`mjflex.beam.mode_shape_d2` at x = 0; in the printed
        normalisation 2 σ1 β1², σ1 = (sin β1l + sinh β1l)/(cos β1l + cosh β1l))."""
        return float(mode_shape_d2(0.0, self.length))

    def root_moment(self, q1: float) -> float:
        """Bending moment at the boom's root M(0) = EI w''(0) = EI φ1''(0) q1 [N·m], + bending
        the boom toward +e2 (the sign of the MuJoCo chain's first hinge moment)."""
        return self.EI * self.root_curvature * q1


@jit
def tip_position(c, theta: float, q1: float) -> tuple[float, float]:
    """World (x, z) of the tip [m]: r_tip = l e1(θ) + C1 q1 e2(θ), e1 = (cos θ, sin θ),
    e2 = (−sin θ, cos θ) (the one-mode model's deflection, no foreshortening); ``c`` an
    :data:`ARM_DTYPE` record."""
    length, w = c["length"], c["tip_mode"] * q1
    cs, sn = math.cos(theta), math.sin(theta)
    return length * cs - w * sn, length * sn + w * cs


@jit
def tip_generalized_forces(c, theta: float, q1: float, fx: float,
                           fz: float) -> tuple[float, float]:
    """``(Q_θ, Q_q1)`` of a world-frame force (f_x, f_z) [N] at the tip: Q = F · ∂r_tip/∂q with
    ∂r/∂θ = l e2 − C1 q1 e1 and ∂r/∂q1 = C1 e2 (:func:`tip_position`), i.e.
    Q_θ = l F_n − C1 q1 F_a and Q_q1 = C1 F_n, F_n = F·e2 = −f_x sin θ + f_z cos θ (normal to
    the boom), F_a = F·e1 = f_x cos θ + f_z sin θ (along it)."""
    cs, sn = math.cos(theta), math.sin(theta)
    normal = -fx * sn + fz * cs
    axial = fx * cs + fz * sn
    return c["length"] * normal - c["tip_mode"] * q1 * axial, c["tip_mode"] * normal


@jit
def cylinder_motion(cyl, phi_pin: float, theta: float, q1: float, theta_dot: float,
                    q1_dot: float) -> tuple[float, float, float, float]:
    """``(y, ẏ, ∂y/∂θ, ∂y/∂q1)`` of the cylinder (Eq. 8) with the pin offset u = φ1(l1) q1
    normal to the boom (``phi_pin`` = φ1(l1) for the ``beam`` mount, 0 for the hub)."""
    y, y_t, _, y_u = cylinder_length_derivatives(theta, cyl["l0"], cyl["l1"], cyl["alpha"],
                                                 phi_pin * q1)
    y_q = y_u * phi_pin
    return y, y_t * theta_dot + y_q * q1_dot, y_t, y_q


@jit
def plant_rhs(arm, cyl, phi_pin: float, theta: float, q1: float, theta_dot: float,
              q1_dot: float, p1: float, p2: float, opening: float, supply: float, fx: float,
              fz: float) -> tuple[float, float, float, float, float, float]:
    """ẋ of the one-mode plant (Eqs. 6, 8, 11, 14-19), x = (θ, q1, θ̇, q̇1, P1, P2).

    The arm moves under the cylinder's torque T_f = F ∂y/∂θ and modal force R_1 = F ∂y/∂q1
    (zero for the hub mount, ``phi_pin`` = 0), F = :func:`~mjflex.hydraulics.stepper.rod_force`
    (Eq. 19, seal friction, end stops) at y and ẏ, plus the generalised forces of the tip force
    (``fx``, ``fz``) [N] (:func:`tip_generalized_forces`). The pressure rates are
    :func:`~mjflex.hydraulics.stepper.chamber_rates` at the effective spool ``opening`` [m]
    (after the valve's dynamics and overlap) and the supply pressure ``supply`` [Pa], both held
    over the step by the caller. ``arm`` an :data:`ARM_DTYPE` record, ``cyl`` a
    :data:`~mjflex.hydraulics.stepper.CYLINDER_DTYPE` record."""
    y, y_dot, y_t, y_q = cylinder_motion(cyl, phi_pin, theta, q1, theta_dot, q1_dot)
    force = rod_force(cyl, p1, p2, y, y_dot)
    q_theta, q_modal = tip_generalized_forces(arm, theta, q1, fx, fz)
    th_dd, q_dd = arm_accelerations(arm, theta, q1, theta_dot, q1_dot,
                                    joint_torque(force, y_t) + q_theta, force * y_q + q_modal)
    dp1, dp2, _ = chamber_rates(cyl, p1, p2, opening, supply, y, y_dot)
    return theta_dot, q1_dot, th_dd, q_dd, dp1, dp2


def make_rk4_step(rhs):
    """The compiled classical RK4 step of ẋ = ``rhs(args, x)`` (a compiled function returning ẋ
    as a tuple of x's length): returns ``step(args, x, h, y)``, which advances ``x`` in place over
    ``h`` with ``y`` (x's shape) as scratch.

    The one RK4 of the package: the analytic plant (:mod:`mjflex.plants.analytic_plant`) and the
    controller's observer (:mod:`mjflex.controllers.estimation`) both step with one made here. A
    factory rather than a function taking ``rhs``: numba then resolves ``rhs`` when it compiles
    ``step``, and the callers stay in the disk cache (a compiled function passed as an argument
    would be lowered as a process address, which numba refuses to cache).
    """
    @jit
    def step(args, x: np.ndarray, h: float, y: np.ndarray) -> None:
        n = x.shape[0]
        k1 = rhs(args, x)
        for i in range(n):
            y[i] = x[i] + 0.5 * h * k1[i]
        k2 = rhs(args, y)
        for i in range(n):
            y[i] = x[i] + 0.5 * h * k2[i]
        k3 = rhs(args, y)
        for i in range(n):
            y[i] = x[i] + h * k3[i]
        k4 = rhs(args, y)
        for i in range(n):
            x[i] = x[i] + h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i])

    return step


@dataclass(frozen=True)
class StaticEquilibrium:
    """The arm at rest at ``theta``: sag, holding force and torque, pressures and spool."""

    theta: float
    q1: float
    tip_deflection: float
    y: float
    force: float
    torque: float
    p1: float
    p2: float
    spool: float


class AnalyticArm:
    """The full one-mode plant: arm (Eq. 11) + cylinder (Eqs. 14-19), state (θ, q1, θ̇, q̇1, P1, P2).

    ``mount`` follows the parameters: ``hub`` pins the cylinder to the rigid hub (R_1 = 0),
    ``beam`` pins it on the boom at l1, offset u = φ1(l1) q1 normal to the boom (ERRATA Eq. 7).
    """

    def __init__(self, params: Params, *, printed: bool = False, damping_ratio: float = 0.0,
                 arm: ArmModel | None = None) -> None:
        self.params = params
        self.arm = arm or ArmModel.from_params(params, printed=printed,
                                               damping_ratio=damping_ratio)
        self.geometry = CylinderGeometry.from_params(params.boom, params.hydraulics)
        self.cylinder = HydraulicCylinder(params.hydraulics, self.geometry)
        self.phi_pin = (float(mode_shape(params.boom.l1, params.boom.length))
                        if params.boom.mount == "beam" else 0.0)
        self.cylinder_record = pack_record(cylinder_record(params.hydraulics, self.geometry))

    def kinematics(self, theta: float, q1: float, theta_dot: float,
                   q1_dot: float) -> tuple[float, float, float, float]:
        """``(y, ẏ, ∂y/∂θ, ∂y/∂q1)`` of the cylinder for the configured mount."""
        return cylinder_motion(self.cylinder_record[0], self.phi_pin, float(theta), float(q1),
                               float(theta_dot), float(q1_dot))

    def rhs(self, state: np.ndarray | tuple, spool: float, supply: float | None = None,
            tip_force: tuple[float, float] = (0.0, 0.0)) -> tuple[float, ...]:
        """Time derivative of (θ, q1, θ̇, q̇1, P1, P2) at the effective spool opening ``spool``
        [m], the supply pressure ``supply`` [Pa] (default: the setting ``supply_pressure``) and
        a world-frame tip force ``tip_force`` (f_x, f_z) [N]."""
        theta, q1, theta_dot, q1_dot, p1, p2 = (float(v) for v in state)
        c = self.cylinder_record[0]
        ps = float(c["supply_pressure"]) if supply is None else float(supply)
        return plant_rhs(self.arm.record[0], c, self.phi_pin, theta, q1, theta_dot, q1_dot, p1,
                         p2, float(spool), ps, float(tip_force[0]), float(tip_force[1]))

    def torque(self, state: np.ndarray | tuple) -> float:
        """Cylinder torque about the pivot T_f = F ∂y/∂θ [N·m] (Eq. 6)."""
        return packed_cylinder_torque(self.cylinder_record, float(state[4]), float(state[5]),
                                      float(state[0]), self.phi_pin * float(state[1]))

    def equilibrium(self, theta: float) -> StaticEquilibrium:
        """The arm at rest at ``theta`` under gravity, held by the cylinder.

        v1 = R_1 gives the sag q1 and v0 = T_f the holding torque (Eq. 11 with q̈ = q̇ = 0);
        with the ``beam`` mount R_1 depends on the force, solved by fixed-point iteration
        (contraction factor ~ F ∂y/∂q1 / (EI D1) < 1e-2). Pressures from
        :meth:`~mjflex.hydraulics.HydraulicCylinder.holding_state`.
        """
        arm = self.arm
        q1 = -arm.g * arm.gravity_modal * math.cos(theta) / (arm.EI * arm.D1)
        for _ in range(100):
            _, _, y_t, y_q = self.kinematics(theta, q1, 0.0, 0.0)
            force = arm.bias(theta, q1, 0.0, 0.0)[0] / y_t
            q1_new = (force * y_q - arm.g * arm.gravity_modal * math.cos(theta)) / (arm.EI * arm.D1)
            if abs(q1_new - q1) <= 1e-15 + 1e-13 * abs(q1):
                q1 = q1_new
                break
            q1 = q1_new
        y, _, y_t, _ = self.kinematics(theta, q1, 0.0, 0.0)
        force = arm.bias(theta, q1, 0.0, 0.0)[0] / y_t
        (p1, p2), spool = self.cylinder.holding_state(force)
        return StaticEquilibrium(theta=theta, q1=q1, tip_deflection=arm.tip_deflection(q1), y=y,
                                 force=force, torque=joint_torque(force, y_t), p1=p1, p2=p2,
                                 spool=spool)

    def initial_state(self, theta0: float) -> np.ndarray:
        """At rest at ``theta0`` with the static sag and equilibrium pressures."""
        eq = self.equilibrium(theta0)
        return np.array([theta0, eq.q1, 0.0, 0.0, eq.p1, eq.p2])


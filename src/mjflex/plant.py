"""Plants behind one interface: the MuJoCo chain and the analytic one-mode arm.

Both take a spool position held over one control tick (zero-order hold) and return the same
:class:`Observation`. Both start at rest at θ0 with the static sag and the equilibrium pressures.

MuJoCo plant, one physics step (semi-implicit Euler, dt = ``timestep``)::

    kinematics at (q_n, v_n) are current: y_n = ten_length, ẏ_n = ten_velocity
    (P1, P2) += dt · (Ṗ1, Ṗ2)(P, x_v, y_n, ẏ_n)       chamber model (Eqs. 14-18), then the clamp
    ctrl = F(P)                                       force along the tendon (Eq. 19)
    mj_step2: v_{n+1} = v_n + dt a,  q_{n+1} = q_n + dt v_{n+1}
    mj_step1: kinematics at (q_{n+1}, v_{n+1})

Pressure and velocity thus update alternately, each from the other's newest value: the oil
column and the masses form a symplectic pair, as position and velocity do in MuJoCo's Euler.

On the chain, q1 is the least-squares projection of the chain's deflection w (normal to the root
segment, at the N hinges and the tip) onto φ1 at the same points: q1 = φᵀw / φᵀφ; q̇1 likewise
from ẇ. The tip deflection is w at the tip.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import mujoco
import numpy as np

from mjflex.analytic import AnalyticArm
from mjflex.beam import mode_shape
from mjflex.hydraulics import CylinderGeometry, HydraulicCylinder
from mjflex.mjcf import ChainTuning, chain_layout, load_model, tune_chain
from mjflex.params import Params

__all__ = [
    "Observation",
    "SimulationError",
    "StrokeError",
    "Plant",
    "MujocoPlant",
    "AnalyticPlant",
    "make_plant",
    "check_in_stroke",
]


_MAX_HINGE_ANGLE = 0.5  # rad per elastic hinge: far beyond any elastic deflection
_MAX_SPEED = 1e3  # rad/s on any joint


class SimulationError(RuntimeError):
    """The simulation diverged or left its valid range; the message names the time and state."""


class StrokeError(SimulationError):
    """The cylinder left its stroke."""


class Observation(NamedTuple):
    """What a plant reports each control tick (SI units, radians)."""

    t: float
    theta: float
    theta_dot: float
    q1: float
    q1_dot: float
    tip_deflection: float
    p1: float
    p2: float
    y: float
    torque: float


class Plant(Protocol):
    """A plant driven by the spool at the control rate.

    ``boom_geometry()`` returns, for drawing, the boom's centre line as (K, 3) world points
    (x-z plane, z up), the cylinder pin and its base, (3,) each.
    """

    name: str
    params: Params
    hold_spool: float  # spool that holds the initial equilibrium
    cavitation_time: float  # s spent with a chamber held at the clamp since reset

    def reset(self, theta0: float) -> Observation: ...

    def advance(self, spool: float) -> Observation: ...

    def get_state(self) -> np.ndarray: ...

    def set_state(self, state: np.ndarray) -> None: ...

    def boom_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


def check_in_stroke(geometry: CylinderGeometry, theta: float, what: str) -> None:
    """Reject an angle whose actuator length lies outside the stroke (ValueError)."""
    y = geometry.length(theta)
    if not geometry.in_stroke(y):
        lo = _theta_of(geometry, geometry.y_min)
        hi = _theta_of(geometry, geometry.y_max)
        raise ValueError(f"{what} {math.degrees(theta):g} deg is outside the cylinder stroke "
                         f"({math.degrees(lo):.4g} to {math.degrees(hi):.4g} deg)")


def _theta_of(g: CylinderGeometry, y: float) -> float:
    c = (g.l0**2 + g.l1**2 - y * y) / (2 * g.l0 * g.l1)
    return math.acos(max(-1.0, min(1.0, c))) - g.alpha


def _state_text(names: tuple[str, ...], values) -> str:
    return ", ".join(f"{n}={v:.6g}" for n, v in zip(names, values, strict=True))


class MujocoPlant:
    """The N-link MuJoCo chain driven by the hydraulic cylinder model."""

    name = "mujoco"

    def __init__(self, params: Params) -> None:
        self.params = params
        self.model, self.tuning = load_model(params)
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._theta_q = m.jnt_qposadr[m.joint("theta").id]
        self._flex_q = np.array([m.jnt_qposadr[m.joint(f"flex_{i}").id]
                                 for i in range(1, params.boom.links + 1)])
        self._flex_v = np.array([m.jnt_dofadr[m.joint(f"flex_{i}").id]
                                 for i in range(1, params.boom.links + 1)])
        self._theta_v = m.jnt_dofadr[m.joint("theta").id]
        self._tendon = m.tendon("cylinder").id
        self._act = m.actuator("cylinder").id
        self._bodies = np.array([m.body("root").id]
                                + [m.body(f"seg_{i}").id for i in range(1, params.boom.links + 1)]
                                + [m.body("payload").id])
        self._pin = m.site("cyl_pin").id
        self._base = m.site("cyl_base").id
        self.geometry = CylinderGeometry.from_params(params.boom, params.hydraulics)
        self.cylinder = HydraulicCylinder(params.hydraulics, self.geometry)
        lay = chain_layout(params.boom)
        self._seg = np.diff(np.append(lay.hinge_x, params.boom.length))  # lever of each body
        phi = mode_shape(np.append(lay.hinge_x, params.boom.length), params.boom.length)
        self._proj = phi / (phi @ phi)
        self._stiffness = m.jnt_stiffness[[m.joint(f"flex_{i}").id
                                           for i in range(1, params.boom.links + 1)]]
        self.dt = m.opt.timestep
        self.steps_per_tick = params.sim.steps_per_tick
        self._p = (0.0, 0.0)
        self._spool = 0.0
        self.hold_spool = 0.0
        self._cav = 0
        self._bad = int(mujoco.mjtWarning.mjWARN_BADQACC)

    # --- state -------------------------------------------------------------------------------
    @property
    def cavitation_time(self) -> float:
        return self._cav * self.dt

    def get_state(self) -> np.ndarray:
        """(time, qpos, qvel, P1, P2, cavitation steps) as one vector."""
        d = self.data
        return np.concatenate([[d.time], d.qpos, d.qvel, self._p, [self._cav]])

    def set_state(self, state: np.ndarray) -> None:
        m, d = self.model, self.data
        expected = 1 + m.nq + m.nv + 3
        state = np.asarray(state, dtype=float)
        if state.shape != (expected,):
            raise ValueError(f"state has the wrong shape; expected ({expected},) instead of "
                             f"{state.shape}")
        d.time = state[0]
        d.qpos[:] = state[1:1 + m.nq]
        d.qvel[:] = state[1 + m.nq:1 + m.nq + m.nv]
        self._p = (float(state[-3]), float(state[-2]))
        self._cav = int(state[-1])
        mujoco.mj_forward(m, d)

    # --- equilibrium ----------------------------------------------------------------------------
    def _static_chain(self, theta0: float) -> float:
        """Put the chain at rest at ``theta0`` with its static sag; return the holding force.

        Fixed point of θ: J_θ F = g_θ and flex i: k_i q_i = J_i F − g_i (g = gravity forces,
        J = tendon Jacobian); converges in a few passes since the sag is small.
        """
        m, d = self.model, self.data
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[self._theta_q] = theta0
        force = 0.0
        for _ in range(50):
            mujoco.mj_forward(m, d)
            moment = d.actuator(self._act).moment
            bias = d.qfrc_bias
            force = bias[self._theta_v] / moment[self._theta_v]
            new = (moment[self._flex_v] * force - bias[self._flex_v]) / self._stiffness
            delta = np.max(np.abs(new - d.qpos[self._flex_q]))
            d.qpos[self._flex_q] = new
            if delta < 1e-15:
                break
        mujoco.mj_forward(m, d)
        return force

    def reset(self, theta0: float) -> Observation:
        """At rest at ``theta0`` [rad]: static sag of the chain, equilibrium pressures."""
        check_in_stroke(self.geometry, theta0, "initial angle")
        d = self.data
        mujoco.mj_resetData(self.model, d)
        force = self._static_chain(theta0)
        self._p, self.hold_spool = self.cylinder.holding_state(force)
        self._spool = self.hold_spool
        self._cav = 0
        d.ctrl[self._act] = self.cylinder.force(self._p)
        mujoco.mj_step1(self.model, d)
        return self.observe()

    # --- stepping ---------------------------------------------------------------------------------
    def advance(self, spool: float) -> Observation:
        """Hold ``spool`` [m] for one control tick; return the observation at its end."""
        m, d = self.model, self.data
        cyl, dt, tendon, act = self.cylinder, self.dt, self._tendon, self._act
        p = self._p
        for _ in range(self.steps_per_tick):
            p, clamped = cyl.step(p, spool, d.ten_length[tendon], d.ten_velocity[tendon], dt)
            self._cav += clamped
            d.ctrl[act] = cyl.force(p)
            mujoco.mj_step2(m, d)
            mujoco.mj_step1(m, d)
        self._p = p
        self._spool = spool
        obs = self.observe()
        self._check(obs)
        return obs

    def _check(self, obs: Observation) -> None:
        d = self.data
        # Beyond these bounds the chain is no longer a boom: stop before MuJoCo's own NaN.
        if (d.warning[self._bad].number > 0 or not np.all(np.isfinite(d.qvel))
                or not all(math.isfinite(v) for v in obs)
                or np.max(np.abs(d.qpos[self._flex_q])) > _MAX_HINGE_ANGLE
                or np.max(np.abs(d.qvel)) > _MAX_SPEED):
            raise SimulationError(
                f"simulation diverged at t={d.time:.4f} s: "
                + _state_text(Observation._fields[1:], obs[1:]))
        if not self.geometry.in_stroke(obs.y):
            raise StrokeError(
                f"cylinder left its stroke at t={d.time:.4f} s (y={obs.y:.4f} m, stroke "
                f"{self.geometry.y_min:.4f}-{self.geometry.y_max:.4f} m): "
                f"theta={math.degrees(obs.theta):.3f} deg")

    # --- observation --------------------------------------------------------------------------
    def deflection(self) -> tuple[np.ndarray, np.ndarray]:
        """Transverse deflection w and rate ẇ at the hinges and the tip, normal to the root."""
        d = self.data
        q = d.qpos[self._flex_q]
        qd = d.qvel[self._flex_v]
        psi = np.cumsum(q)
        psid = np.cumsum(qd)
        w = np.concatenate([[0.0], np.cumsum(self._seg * np.sin(psi))])
        wd = np.concatenate([[0.0], np.cumsum(self._seg * np.cos(psi) * psid)])
        return w, wd

    def boom_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Body origins (pivot, hinges, tip), pin and base in world coordinates."""
        d = self.data
        return (d.xpos[self._bodies].copy(), d.site_xpos[self._pin].copy(),
                d.site_xpos[self._base].copy())

    def observe(self) -> Observation:
        d = self.data
        w, wd = self.deflection()
        force = self.cylinder.force(self._p)
        arm = d.actuator(self._act).moment[self._theta_v]
        return Observation(
            t=float(d.time), theta=float(d.qpos[self._theta_q]),
            theta_dot=float(d.qvel[self._theta_v]), q1=float(self._proj @ w),
            q1_dot=float(self._proj @ wd), tip_deflection=float(w[-1]), p1=float(self._p[0]),
            p2=float(self._p[1]), y=float(d.ten_length[self._tendon]), torque=float(force * arm))


class AnalyticPlant:
    """The corrected one-mode arm (:class:`~mjflex.analytic.AnalyticArm`), integrated with
    classical RK4 at the physics timestep, with the chain's first-mode damping ζ1."""

    name = "analytic"

    def __init__(self, params: Params, tuning: ChainTuning | None = None) -> None:
        self.params = params
        self.tuning = tuning or tune_chain(params)
        self.arm = AnalyticArm(params, damping_ratio=self.tuning.first_mode_damping)
        self.geometry = self.arm.geometry
        self.dt = params.sim.timestep
        self.steps_per_tick = params.sim.steps_per_tick
        self.hold_spool = 0.0
        self._x = np.zeros(6)
        self._t = 0.0
        self._cav = 0
        hyd = params.hydraulics
        self._tank = hyd.tank_pressure if hyd.pressure_clamp else None
        self._xs = np.linspace(0.0, params.boom.length, 21)
        self._shape = mode_shape(self._xs, params.boom.length)

    @property
    def cavitation_time(self) -> float:
        return self._cav * self.dt

    def get_state(self) -> np.ndarray:
        return np.concatenate([[self._t], self._x, [self._cav]])

    def set_state(self, state: np.ndarray) -> None:
        state = np.asarray(state, dtype=float)
        if state.shape != (8,):
            raise ValueError(f"state has the wrong shape; expected (8,) instead of {state.shape}")
        self._t, self._x, self._cav = float(state[0]), state[1:7].copy(), int(state[7])

    def reset(self, theta0: float) -> Observation:
        check_in_stroke(self.geometry, theta0, "initial angle")
        eq = self.arm.equilibrium(theta0)
        self.hold_spool = eq.spool
        self._x = np.array([theta0, eq.q1, 0.0, 0.0, eq.p1, eq.p2])
        self._t = 0.0
        self._cav = 0
        return self.observe()

    def advance(self, spool: float) -> Observation:
        rhs, dt = self.arm.rhs, self.dt
        x = tuple(self._x)
        for _ in range(self.steps_per_tick):
            k1 = rhs(x, spool)
            k2 = rhs(tuple(a + 0.5 * dt * b for a, b in zip(x, k1, strict=True)), spool)
            k3 = rhs(tuple(a + 0.5 * dt * b for a, b in zip(x, k2, strict=True)), spool)
            k4 = rhs(tuple(a + dt * b for a, b in zip(x, k3, strict=True)), spool)
            x = tuple(a + dt / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
                      for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True))
            if self._tank is not None and (x[4] < self._tank or x[5] < self._tank):
                x = (*x[:4], max(x[4], self._tank), max(x[5], self._tank))
                self._cav += 1
        self._x = np.array(x)
        self._t += self.steps_per_tick * dt
        obs = self.observe()
        if not np.all(np.isfinite(self._x)):
            raise SimulationError(f"simulation diverged at t={self._t:.4f} s: "
                                  + _state_text(Observation._fields[1:], obs[1:]))
        if not self.geometry.in_stroke(obs.y):
            raise StrokeError(
                f"cylinder left its stroke at t={self._t:.4f} s (y={obs.y:.4f} m): "
                f"theta={math.degrees(obs.theta):.3f} deg")
        return obs

    def boom_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centre line x e1 + φ1(x) q1 e2 at 21 points, pin and base, world x-z plane."""
        theta, q1 = float(self._x[0]), float(self._x[1])
        e1 = np.array([math.cos(theta), 0.0, math.sin(theta)])
        e2 = np.array([-math.sin(theta), 0.0, math.cos(theta)])
        w = self._shape * q1
        points = self._xs[:, None] * e1 + w[:, None] * e2
        b = self.params.boom
        pin = b.l1 * e1 + self.arm.phi_pin * q1 * e2
        base = np.array([b.l0 * math.cos(b.alpha), 0.0, -b.l0 * math.sin(b.alpha)])
        return points, pin, base

    def observe(self) -> Observation:
        theta, q1, thd, q1d, p1, p2 = (float(v) for v in self._x)
        y, _, _, _ = self.arm.kinematics(theta, q1, thd, q1d)
        return Observation(t=self._t, theta=theta, theta_dot=thd, q1=q1, q1_dot=q1d,
                           tip_deflection=self.arm.arm.tip_deflection(q1), p1=p1, p2=p2, y=y,
                           torque=float(self.arm.torque(self._x)))


def make_plant(kind: str, params: Params) -> MujocoPlant | AnalyticPlant:
    """``"mujoco"`` or ``"analytic"``."""
    if kind == "mujoco":
        return MujocoPlant(params)
    if kind == "analytic":
        return AnalyticPlant(params)
    raise ValueError(f"plant must be mujoco or analytic, got {kind!r}")

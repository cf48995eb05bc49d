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

from mjflex._jit import HAVE_NUMBA, jit
from mjflex.analytic import AnalyticArm, plant_rhs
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


_MUJOCO_WARNINGS: list[str] = []  # MuJoCo's warning texts, kept here instead of stderr and
# MUJOCO_LOG.TXT; a plant's divergence check reports them.


def _capture_mujoco_warnings() -> None:
    mujoco.set_mju_user_warning(_MUJOCO_WARNINGS.append)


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


STROKE_MARGIN = math.radians(0.5)  # a start or target this close to an end stop is refused


def check_in_stroke(geometry: CylinderGeometry, theta: float, what: str) -> None:
    """Reject an angle outside the stroke, or within :data:`STROKE_MARGIN` of an end stop
    (the first tick would hit it), with a ValueError naming the allowed range."""
    lo = _theta_of(geometry, geometry.y_min) + STROKE_MARGIN
    hi = _theta_of(geometry, geometry.y_max) - STROKE_MARGIN
    if not lo <= theta <= hi:
        raise ValueError(f"{what} {math.degrees(theta):g} deg is outside the cylinder stroke "
                         f"({math.degrees(lo):.4g} to {math.degrees(hi):.4g} deg, "
                         f"0.5 deg inside the end stops)")


def _theta_of(g: CylinderGeometry, y: float) -> float:
    c = (g.l0**2 + g.l1**2 - y * y) / (2 * g.l0 * g.l1)
    return math.acos(max(-1.0, min(1.0, c))) - g.alpha


@jit
def chain_deflection(qpos: np.ndarray, qvel: np.ndarray, flex_q: np.ndarray, flex_v: np.ndarray,
                     seg: np.ndarray, proj: np.ndarray, w: np.ndarray,
                     wd: np.ndarray) -> tuple[float, float, float, float]:
    """Transverse deflection w and rate ẇ of the chain at its hinges and tip, normal to the root
    segment, written into ``w``, ``wd`` (N + 1); returns (q1, q̇1) = (projᵀw, projᵀẇ), the
    largest |hinge angle| and the largest |joint speed| (divergence checks).

    Hinge j turns body j by the cumulative angle ψ_j = Σ_{i<=j} q_i; the next point lies
    seg_j further along it: w_{j+1} = w_j + seg_j sin ψ_j, ẇ_{j+1} = ẇ_j + seg_j cos ψ_j ψ̇_j.
    """
    psi = 0.0
    psid = 0.0
    w[0] = 0.0
    wd[0] = 0.0
    biggest = 0.0
    for j in range(flex_q.size):
        q = qpos[flex_q[j]]
        psi += q
        psid += qvel[flex_v[j]]
        w[j + 1] = w[j] + seg[j] * math.sin(psi)
        wd[j + 1] = wd[j] + seg[j] * math.cos(psi) * psid
        biggest = max(biggest, abs(q))
    q1 = 0.0
    q1d = 0.0
    for j in range(w.size):
        q1 += proj[j] * w[j]
        q1d += proj[j] * wd[j]
    speed = 0.0
    for j in range(qvel.size):
        speed = max(speed, abs(qvel[j]))
    return q1, q1d, biggest, speed


@jit
def rk4_steps(c: tuple, hz: tuple, phi_pin: float, clamp: bool, x: np.ndarray, spool: float,
              dt: float, n: int) -> int:
    """``n`` classical RK4 steps of :func:`~mjflex.analytic.plant_rhs` on ``x`` (6,) in place,
    pressures projected onto [P_r, ∞) after each step when ``clamp``; returns the clamped
    steps."""
    pr = hz[4]
    clamped = 0
    for _ in range(n):
        k1 = plant_rhs(c, hz, phi_pin, clamp, x[0], x[1], x[2], x[3], x[4], x[5], spool)
        k2 = plant_rhs(c, hz, phi_pin, clamp, x[0] + 0.5 * dt * k1[0], x[1] + 0.5 * dt * k1[1],
                       x[2] + 0.5 * dt * k1[2], x[3] + 0.5 * dt * k1[3],
                       x[4] + 0.5 * dt * k1[4], x[5] + 0.5 * dt * k1[5], spool)
        k3 = plant_rhs(c, hz, phi_pin, clamp, x[0] + 0.5 * dt * k2[0], x[1] + 0.5 * dt * k2[1],
                       x[2] + 0.5 * dt * k2[2], x[3] + 0.5 * dt * k2[3],
                       x[4] + 0.5 * dt * k2[4], x[5] + 0.5 * dt * k2[5], spool)
        k4 = plant_rhs(c, hz, phi_pin, clamp, x[0] + dt * k3[0], x[1] + dt * k3[1],
                       x[2] + dt * k3[2], x[3] + dt * k3[3], x[4] + dt * k3[4],
                       x[5] + dt * k3[5], spool)
        for i in range(6):
            x[i] = x[i] + dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i])
        if clamp and (x[4] < pr or x[5] < pr):
            x[4] = max(x[4], pr)
            x[5] = max(x[5], pr)
            clamped += 1
    return clamped


def _state_text(names: tuple[str, ...], values) -> str:
    return ", ".join(f"{n}={v:.6g}" for n, v in zip(names, values, strict=True))


def check_run(obs: Observation, geometry: CylinderGeometry, diverged: bool,
              note: str = "") -> None:
    """Stop a run that diverged (SimulationError naming the time and the state) or whose
    cylinder left its stroke (StrokeError); both plants call this after every tick."""
    if diverged or not math.isfinite(sum(obs)):
        raise SimulationError(f"simulation diverged at t={obs.t:.4f} s: "
                              + _state_text(Observation._fields[1:], obs[1:]) + note)
    if not geometry.in_stroke(obs.y):
        raise StrokeError(
            f"cylinder left its stroke at t={obs.t:.4f} s (y={obs.y:.4f} m, stroke "
            f"{geometry.y_min:.4f}-{geometry.y_max:.4f} m): "
            f"theta={math.degrees(obs.theta):.3f} deg")


class MujocoPlant:
    """The N-link MuJoCo chain driven by the hydraulic cylinder model.

    ``compiled=False`` (the reference): the chamber model steps in Python between
    ``mj_step2``/``mj_step1`` every physics step, pressures held here. ``compiled=True``: the
    same chamber functions, compiled, run as MuJoCo's user actuator callbacks with the pressures
    in ``act`` (:mod:`mjflex.compiled`), and MuJoCo steps a whole control tick in C. The
    trajectories agree to round-off (tested). ``None`` picks compiled when numba is available.
    """

    name = "mujoco"

    def __init__(self, params: Params, compiled: bool | None = None) -> None:
        from mjflex import compiled as _compiled

        self.params = params
        self.compiled = _compiled.available() if compiled is None else bool(compiled)
        self.model, self.tuning = load_model(params,
                                             "hydraulic" if self.compiled else "force")
        if self.compiled:
            try:
                _compiled.install(self.model, mujoco.MjData(self.model))
            except RuntimeError:
                if compiled:  # asked for explicitly
                    raise
                self.compiled = False  # fall back to the reference path
                self.model, self.tuning = load_model(params, "force")
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        _capture_mujoco_warnings()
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
        self._p = (0.0, 0.0)  # the pressures on the reference path (compiled: in act)
        self.hold_spool = 0.0
        self._cav = 0
        self._bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
        self._act_adr = int(m.actuator_actadr[self._act])
        self._w = np.zeros(params.boom.links + 1)
        self._wd = np.zeros(params.boom.links + 1)
        self._max_hinge = self._max_speed = self._q1 = self._q1d = 0.0
        self._moment_k = -1  # index of ∂y/∂θ in the sparse actuator_moment (found at reset)

    # --- state -------------------------------------------------------------------------------
    @property
    def pressures(self) -> tuple[float, float]:
        """(P1, P2) [Pa]: plant state, in ``act`` on the compiled path."""
        if self.compiled:
            a = self._act_adr
            return float(self.data.act[a]), float(self.data.act[a + 1])
        return self._p

    def _set_pressures(self, p: tuple[float, float]) -> None:
        if self.compiled:  # the pressures live in act only
            self.data.act[self._act_adr:self._act_adr + 2] = p
        else:
            self._p = (float(p[0]), float(p[1]))

    @property
    def _cavitation_steps(self) -> int:
        return int(self.data.userdata[0]) if self.compiled else self._cav

    def _set_cavitation_steps(self, steps: int) -> None:
        if self.compiled:  # counted by the compiled callbacks
            self.data.userdata[0] = steps
        else:
            self._cav = steps

    @property
    def cavitation_time(self) -> float:
        return self._cavitation_steps * self.dt

    def get_state(self) -> np.ndarray:
        """(time, qpos, qvel, P1, P2, cavitation steps) as one vector."""
        d = self.data
        return np.concatenate([[d.time], d.qpos, d.qvel, self.pressures,
                               [self._cavitation_steps]])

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
        self._set_pressures((float(state[-3]), float(state[-2])))
        self._set_cavitation_steps(int(state[-1]))
        self._refresh()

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
        p, self.hold_spool = self.cylinder.holding_state(force)
        self._set_pressures(p)
        self._set_cavitation_steps(0)
        # the actuator's control: the spool for the compiled callbacks, the force otherwise
        d.ctrl[self._act] = self.hold_spool if self.compiled else self.cylinder.force(p)
        self._refresh()
        m = self.model
        row = slice(d.moment_rowadr[self._act], d.moment_rowadr[self._act]
                    + d.moment_rownnz[self._act])
        self._moment_k = int(d.moment_rowadr[self._act]
                             + np.flatnonzero(d.moment_colind[row] == self._theta_v)[0])
        assert m.nu == 1
        return self.observe()

    def _refresh(self) -> None:
        """Make the position- and velocity-dependent quantities current for the state."""
        if self.compiled:  # positions only: no actuator callbacks, no cavitation counts
            m, d = self.model, self.data
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_tendon(m, d)
            mujoco.mj_transmission(m, d)
        else:
            mujoco.mj_step1(self.model, self.data)

    # --- stepping ---------------------------------------------------------------------------------
    def advance(self, spool: float) -> Observation:
        """Hold ``spool`` [m] for one control tick; return the observation at its end."""
        m, d = self.model, self.data
        if self.compiled:
            d.ctrl[self._act] = spool
            mujoco.mj_step(m, d, self.steps_per_tick)
            self._refresh()
            obs = self.observe()
            self._check(obs)
            return obs
        cyl, dt, tendon, act = self.cylinder, self.dt, self._tendon, self._act
        p = self._p
        for _ in range(self.steps_per_tick):
            p, clamped = cyl.step(p, spool, d.ten_length[tendon], d.ten_velocity[tendon], dt)
            self._cav += clamped
            d.ctrl[act] = cyl.force(p)
            mujoco.mj_step2(m, d)
            mujoco.mj_step1(m, d)
        self._p = p
        obs = self.observe()
        self._check(obs)
        return obs

    def _check(self, obs: Observation) -> None:
        # Beyond these bounds the chain is no longer a boom: stop the run (on the compiled path
        # the tick that got there has run in C; MuJoCo's own warnings are named too).
        diverged = (not self._max_hinge <= _MAX_HINGE_ANGLE or not self._max_speed <= _MAX_SPEED
                    or self.data.warning[self._bad].number > 0)
        note = f" (MuJoCo: {_MUJOCO_WARNINGS[-1]})" if diverged and _MUJOCO_WARNINGS else ""
        if diverged:
            _MUJOCO_WARNINGS.clear()
        check_run(obs, self.geometry, diverged, note)

    # --- observation --------------------------------------------------------------------------
    def deflection(self) -> tuple[np.ndarray, np.ndarray]:
        """Transverse deflection w and rate ẇ at the hinges and the tip, normal to the root."""
        d = self.data
        self._q1, self._q1d, self._max_hinge, self._max_speed = chain_deflection(
            d.qpos, d.qvel, self._flex_q, self._flex_v, self._seg, self._proj, self._w, self._wd)
        return self._w, self._wd

    def boom_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Body origins (pivot, hinges, tip), pin and base in world coordinates."""
        d = self.data
        return (d.xpos[self._bodies].copy(), d.site_xpos[self._pin].copy(),
                d.site_xpos[self._base].copy())

    def observe(self) -> Observation:
        d = self.data
        w, _ = self.deflection()
        p1, p2 = self.pressures
        force = self.cylinder.force((p1, p2))
        arm = d.actuator_moment[self._moment_k]
        return Observation(
            t=float(d.time), theta=float(d.qpos[self._theta_q]),
            theta_dot=float(d.qvel[self._theta_v]), q1=self._q1, q1_dot=self._q1d,
            tip_deflection=float(w[-1]), p1=p1, p2=p2,
            y=float(d.ten_length[self._tendon]), torque=float(force * arm))


class AnalyticPlant:
    """The corrected one-mode arm (:class:`~mjflex.analytic.AnalyticArm`), integrated with
    classical RK4 at the physics timestep, with the chain's first-mode damping ζ1."""

    name = "analytic"
    compiled = HAVE_NUMBA  # rk4_steps is compiled when numba is there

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
        arm, dt = self.arm, self.dt
        self._cav += rk4_steps(arm.arm.coef, arm.hyd_coef, arm.phi_pin, arm.clamp, self._x,
                               float(spool), dt, self.steps_per_tick)
        self._t += self.steps_per_tick * dt
        obs = self.observe()
        check_run(obs, self.geometry, not np.all(np.isfinite(self._x)))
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


def make_plant(kind: str, params: Params, compiled: bool | None = None,
               ) -> MujocoPlant | AnalyticPlant:
    """``"mujoco"`` (``compiled`` as :class:`MujocoPlant`) or ``"analytic"``."""
    if kind == "mujoco":
        return MujocoPlant(params, compiled)
    if kind == "analytic":
        return AnalyticPlant(params)
    raise ValueError(f"plant must be mujoco or analytic, got {kind!r}")

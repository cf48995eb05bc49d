"""The MuJoCo plant: the N-link chain driven by the hydraulic cylinder.

One physics step (semi-implicit Euler, dt = ``timestep``; the loop of :mod:`mjflex.plants.engine`)::

    kinematics at (q_n, v_n) are current: y_n = actuator length, ẏ_n = actuator velocity
    (P1, P2) += dt · (Ṗ1, Ṗ2)(P, x_v, y_n, ẏ_n)       chamber model (Eqs. 14-18), then the clamp
    ctrl = F(P)                                       force along the tendon (Eq. 19)
    mj_step2: v_{n+1} = v_n + dt a,  q_{n+1} = q_n + dt v_{n+1}
    mj_step1: kinematics at (q_{n+1}, v_{n+1})

Pressure and velocity thus update alternately, each from the other's newest value: the oil
column and the masses form a symplectic pair, as position and velocity do in MuJoCo's Euler.
The pressures are plant state here (``hydraulic_state``), beside MjData, so reset, save and
restore carry them.

On the chain, q1 is the least-squares projection of the chain's deflection w (normal to the root
segment, at the N hinges and the tip) onto φ1 at the same points: q1 = φᵀw / φᵀφ; q̇1 likewise
from ẇ. The tip deflection is w at the tip.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import mujoco
import numpy as np

from mjflex import names
from mjflex._jit import jit
from mjflex.beam import mode_shape
from mjflex.plants.engine import make_stepper
from mjflex.hydraulics import CylinderGeometry, HydraulicCylinder, cylinder_force, joint_torque
from mjflex.hydraulics.stepper import (
    CYLINDER_DTYPE,
    P1,
    P2,
    SPOOL,
    STATE_FIELDS,
    cylinder_record,
    rest_state,
    rod_damping,
    rod_force,
)
from mjflex.interface import (
    STOP_OVERTRAVEL,
    HydraulicBook,
    Observation,
    SteppedPlant,
    check_in_stroke,
    check_run,
)
from mjflex.mjcf import chain_layout, tune_chain
from mjflex.params import Params
from mjflex.plants.stops import StopSpec, compile_with_stops, configure_stops

__all__ = ["MujocoPlant", "ChainIndex", "chain_deflection", "mujoco_warnings"]

_MUJOCO_WARNINGS: list[str] = []  # MuJoCo's warning texts, kept here instead of stdout and
# MUJOCO_LOG.TXT; a plant's divergence check names the latest. The sink is installed once and
# holds nothing of any plant.


_LATEST = threading.local()  # the newest warning raised on this thread (runs go on threads)


def _sink(text: str) -> None:
    _MUJOCO_WARNINGS.append(text)
    _LATEST.text = text


def _capture_mujoco_warnings() -> None:
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_sink)


def mujoco_warnings() -> list[str]:
    """The MuJoCo warnings captured in this process (newest last)."""
    return _MUJOCO_WARNINGS


_MAX_HINGE_ANGLE = 0.5  # rad per elastic hinge: far beyond any elastic deflection
_MAX_SPEED = 1e3  # rad/s on any joint


@dataclass(frozen=True)
class ChainIndex:
    """The contract's MJCF names (:mod:`mjflex.names`) resolved once to array addresses."""

    theta_q: int
    theta_v: int
    flex_q: np.ndarray
    flex_v: np.ndarray
    flex_stiffness: np.ndarray
    actuator: int
    bodies: np.ndarray  # root, seg_1..seg_N, payload
    payload: int
    pin: int
    base: int

    @classmethod
    def resolve(cls, model: mujoco.MjModel, links: int) -> ChainIndex:
        m = model
        flex = [m.joint(names.flex_joint(i)).id for i in range(1, links + 1)]
        theta = m.joint(names.ROOT_JOINT).id
        return cls(
            theta_q=int(m.jnt_qposadr[theta]), theta_v=int(m.jnt_dofadr[theta]),
            flex_q=np.array([m.jnt_qposadr[j] for j in flex]),
            flex_v=np.array([m.jnt_dofadr[j] for j in flex]),
            flex_stiffness=m.jnt_stiffness[flex].copy(),
            actuator=m.actuator(names.CYLINDER).id,
            bodies=np.array([m.body(names.ROOT_BODY).id]
                            + [m.body(names.segment_body(i)).id for i in range(1, links + 1)]
                            + [m.body(names.PAYLOAD_BODY).id]),
            payload=m.body(names.PAYLOAD_BODY).id,
            pin=m.site(names.CYL_PIN_SITE).id, base=m.site(names.CYL_BASE_SITE).id)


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
def observe_chain(qpos, qvel, theta_q, theta_v, flex_q, flex_v, seg, proj, w, wd, state, cyl,
                  actuator_length, actuator_moment, act, moment_k, root_k, root_c):
    """The observation's values (θ, θ̇, q1, q̇1, tip deflection, P1, P2, y, T_f, spool, root
    moment), then the largest hinge angle and joint speed: :func:`chain_deflection` and
    T_f = F ∂y/∂θ (Eqs. 6, 19) with the moment arm MuJoCo computed for the tendon. The root
    moment is the first elastic hinge's, k_1 ψ_1 + c_1 ψ̇_1 (the rigid root segment [0, h/2]
    adds the shear times h/2, under 5 % for N = 10)."""
    q1, q1d, hinge, speed = chain_deflection(qpos, qvel, flex_q, flex_v, seg, proj, w, wd)
    p1, p2 = state[P1], state[P2]
    force = cylinder_force(p1, p2, cyl["area_bore"], cyl["area_rod"])
    torque = joint_torque(force, actuator_moment[moment_k])
    # the root moment: what the first elastic hinge carries (spring and damper)
    root = root_k * qpos[flex_q[0]] + root_c * qvel[flex_v[0]]
    return (qpos[theta_q], qvel[theta_v], q1, q1d, w[w.size - 1], p1, p2,
            actuator_length[act], torque, state[SPOOL], root, hinge, speed)


class MujocoPlant(HydraulicBook, SteppedPlant):
    """The N-link MuJoCo chain driven by the hydraulic cylinder model.

    ``compiled`` picks the stepper of :mod:`mjflex.plants.engine` once: ``False`` is the plain-Python
    reference, ``True`` the compiled loop (an :class:`~mjflex.plants.engine.EngineError` where it
    cannot run), ``None`` the compiled one where available. Both give the same trajectory to
    round-off (tested); neither touches anything global, so plants of different parameters
    coexist in one process and step on threads at once.
    """

    name = "mujoco"

    def __init__(self, params: Params, compiled: bool | None = None) -> None:
        self.params = params
        self.geometry = CylinderGeometry.from_params(params.boom, params.hydraulics)
        h = params.hydraulics
        self.tuning = tune_chain(params)
        # the end stops: a limit constraint on the cylinder's tendon (mjflex.plants.stops)
        stops = [StopSpec(names.CYLINDER, "tendon", names.CYLINDER, self.geometry.y_min,
                          self.geometry.y_max, h.end_stop_stiffness, h.end_stop_damping)]
        _capture_mujoco_warnings()
        spec = mujoco.MjSpec.from_string(self.tuning.xml)
        self.model = m = compile_with_stops(spec, stops, self._mid_stroke(spec))
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self.data = mujoco.MjData(m)
        self.index = ChainIndex.resolve(m, params.boom.links)
        self.cylinder = HydraulicCylinder(params.hydraulics, self.geometry)
        self.cylinders = np.array([cylinder_record(params.hydraulics, self.geometry)],
                                  dtype=CYLINDER_DTYPE)
        self.cylinders["stop_constraint"] = 1.0  # the constraint is the stop, not rod_force
        self.cylinders["stop_sensor"] = configure_stops(m, stops, self._mid_stroke(spec))
        self.hydraulic_state = np.zeros((1, len(STATE_FIELDS)))  # (cylinder, STATE_FIELDS)
        self.stepper = make_stepper(compiled, m, self.data, self.cylinders,
                                    self.hydraulic_state, np.array([self.index.actuator]))
        self.compiled = self.stepper.compiled
        lay = chain_layout(params.boom)
        self._seg = np.diff(np.append(lay.hinge_x, params.boom.length))  # lever of each body
        phi = mode_shape(np.append(lay.hinge_x, params.boom.length), params.boom.length)
        self._proj = phi / (phi @ phi)
        self.dt = m.opt.timestep
        self.steps_per_tick = params.sim.steps_per_tick
        self.hold_spool = 0.0
        self._cav = 0
        self._bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
        self._w = np.zeros(params.boom.links + 1)
        self._wd = np.zeros(params.boom.links + 1)
        self._moment_k = -1  # index of ∂y/∂θ in the sparse actuator_moment (found at reset)
        self._max_hinge = self._max_speed = 0.0
        first = m.joint(names.flex_joint(1)).id
        self._root_k = float(m.jnt_stiffness[first])
        self._root_c = float(m.dof_damping[m.jnt_dofadr[first]])
        self._end_stops = params.hydraulics.end_stop_stiffness > 0.0
        self._warning = self.data.warning[self._bad]

    def _mid_stroke(self, spec: mujoco.MjSpec) -> np.ndarray:
        """The chain straight at mid-stroke: where the stop's inverse inertia is taken (it
        varies little over the stroke; the mass matrix does not depend on the sag)."""
        qpos = np.zeros(len(spec.joints))
        qpos[0] = 0.5 * (self.params.hydraulics.theta_min + self.params.hydraulics.theta_max)
        return qpos

    # --- state -------------------------------------------------------------------------------
    @property
    def pressures(self) -> tuple[float, float]:
        """(P1, P2) [Pa] of the cylinder."""
        s = self.hydraulic_state[0]
        return float(s[P1]), float(s[P2])


    def get_state(self) -> np.ndarray:
        """(time, qpos, qvel, qacc_warmstart, hydraulic state, cavitation steps) as one vector
        (the warm start: a run on its end stop, whose constraint MuJoCo solves iteratively from
        it, continues bit for bit)."""
        d = self.data
        return np.concatenate([[d.time], d.qpos, d.qvel, d.qacc_warmstart,
                               self.hydraulic_state.ravel(), [self._cav]])

    def set_state(self, state: np.ndarray) -> None:
        m, d = self.model, self.data
        nh = self.hydraulic_state.size
        expected = 1 + m.nq + 2 * m.nv + nh + 1
        state = np.asarray(state, dtype=float)
        if state.shape != (expected,):
            raise ValueError(f"state has the wrong shape; expected ({expected},) instead of "
                             f"{state.shape}")
        d.time = state[0]
        d.qpos[:] = state[1:1 + m.nq]
        d.qvel[:] = state[1 + m.nq:1 + m.nq + m.nv]
        d.qacc_warmstart[:] = state[1 + m.nq + m.nv:1 + m.nq + 2 * m.nv]
        self.hydraulic_state.ravel()[:] = state[1 + m.nq + 2 * m.nv:-1]
        self._cav = int(state[-1])
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        mujoco.mj_transmission(m, d)
        self._apply_force()
        mujoco.mj_step1(m, d)

    def _apply_force(self) -> None:
        """Hand the mechanics the cylinder's force for the state now, as the stepper does
        (:mod:`mjflex.plants.engine`: ctrl = F + D ẏ, biasprm[2] = −D), with the actuator length and
        rate current in MjData."""
        d, a, c = self.data, self.index.actuator, self.cylinders[0]
        p1, p2 = self.pressures
        y, v = float(d.actuator_length[a]), float(d.actuator_velocity[a])
        damping = rod_damping(c, y, v)
        d.ctrl[a] = rod_force(c, p1, p2, y, v) + damping * v
        self.model.actuator_biasprm[a, 2] = -damping



    # --- equilibrium ----------------------------------------------------------------------------
    def static_equilibrium(self, theta0: float) -> float:
        """Put the chain at rest at ``theta0`` with its static sag under gravity and the tip
        force in ``xfrc_applied``; return the cylinder force that holds it [N].

        Fixed point of θ: J_θ F = g_θ and flex i: k_i q_i = J_i F − g_i (g = gravity minus the
        tip force's generalised forces, J = tendon Jacobian); converges in a few passes since
        the sag is small.
        """
        m, d, ix = self.model, self.data, self.index
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[ix.theta_q] = theta0
        force = 0.0
        jacp = np.zeros((3, m.nv))
        for _ in range(50):
            mujoco.mj_forward(m, d)
            moment = d.actuator(ix.actuator).moment
            mujoco.mj_jacBody(m, d, jacp, None, ix.payload)
            bias = d.qfrc_bias - jacp.T @ d.xfrc_applied[ix.payload, :3]
            force = bias[ix.theta_v] / moment[ix.theta_v]
            new = (moment[ix.flex_v] * force - bias[ix.flex_v]) / ix.flex_stiffness
            delta = np.max(np.abs(new - d.qpos[ix.flex_q]))
            d.qpos[ix.flex_q] = new
            if delta < 1e-15:
                break
        mujoco.mj_forward(m, d)
        return force

    def reset(self, theta0: float) -> Observation:
        """At rest at ``theta0`` [rad]: static sag of the chain, equilibrium pressures."""
        check_in_stroke(self.geometry, theta0, "initial angle")
        m, d, ix = self.model, self.data, self.index
        m.body_mass[ix.payload] = self.params.boom.payload  # events of a previous run undone
        _LATEST.text = None
        mujoco.mj_resetData(m, d)  # also clears xfrc_applied
        force = self.static_equilibrium(theta0)
        self.hydraulic_state[0], self.hold_spool = rest_state(self.cylinders[0], force)
        self._cav = 0
        self._apply_force()
        mujoco.mj_step1(m, d)
        row = slice(d.moment_rowadr[ix.actuator],
                    d.moment_rowadr[ix.actuator] + d.moment_rownnz[ix.actuator])
        self._moment_k = int(d.moment_rowadr[ix.actuator]
                             + np.flatnonzero(d.moment_colind[row] == ix.theta_v)[0])
        return self.observe()

    # --- events ------------------------------------------------------------------------------
    def set_payload(self, mass: float) -> None:
        """The payload becomes ``mass`` [kg] from now on (a point mass at the tip; MuJoCo
        rebuilds the composite inertia from body_mass every step). Velocities are kept: the
        load is picked up or dropped at the tip's own velocity."""
        if not (mass >= 0.0 and math.isfinite(mass)):
            raise ValueError(f"payload must be >= 0 kg, got {mass}")
        self.model.body_mass[self.index.payload] = mass

    def set_tip_force(self, fx: float, fz: float) -> None:
        """A force (fx, fz) [N], world x and z, on the payload body from now on."""
        self.data.xfrc_applied[self.index.payload, :3] = (fx, 0.0, fz)

    # --- stepping (advance and command: interface.SteppedPlant) --------------------------------
    def finish_tick(self, clamped: int) -> Observation:
        """Book a tick the stepper has run (``clamped`` steps at the clamp); observe, check."""
        self._cav += clamped
        obs = self.observe()
        self._check(obs)
        return obs

    def _check(self, obs: Observation) -> None:
        # Beyond these bounds the chain is no longer a boom: stop the run (MuJoCo's own
        # warnings are named too).
        diverged = (not self._max_hinge <= _MAX_HINGE_ANGLE or not self._max_speed <= _MAX_SPEED
                    or self._warning.number > 0)
        # this thread's newest warning since the reset (a run steps on its own thread), else
        # the process's newest (lockstep batches step on numba's worker threads)
        latest = getattr(_LATEST, "text", None) or (_MUJOCO_WARNINGS[-1] if _MUJOCO_WARNINGS
                                                    else None)
        note = f" (MuJoCo: {latest})" if diverged and latest else ""
        check_run(obs, self.geometry, diverged, note, self._end_stops)

    def loop_views(self) -> tuple:
        """What the compiled tick loop (:func:`mjflex.plants.tick_loop.run_ticks`) reads and writes of
        this plant after a reset, in its argument order: the engine's step arguments
        (:class:`~mjflex.plants.engine.CompiledStepper`), :func:`observe_chain`'s, the divergence
        and stroke bounds of :meth:`_check` (the loop stops at a tick that might fail them, and
        :meth:`finish_tick` decides), and the frame sources of :meth:`boom_geometry`."""
        st = self.stepper
        if not st.compiled:
            raise ValueError("loop_views needs the compiled stepper")
        d, ix, g = self.data, self.index, self.geometry
        slack = STOP_OVERTRAVEL * (g.y_max - g.y_min) if self._end_stops else 0.0
        return (*st._args, st.spool, *st._views, self.steps_per_tick,
                d.qpos, d.qvel, ix.theta_q, ix.theta_v, ix.flex_q, ix.flex_v, self._seg,
                self._proj, self._w, self._wd, d.actuator_moment, self._moment_k, self._root_k,
                self._root_c,
                d.warning.number, self._bad, _MAX_HINGE_ANGLE, _MAX_SPEED, g.y_min - slack,
                g.y_max + slack,
                d.xpos, d.site_xpos, ix.bodies, ix.pin, ix.base)

    # --- observation --------------------------------------------------------------------------
    def deflection(self) -> tuple[np.ndarray, np.ndarray]:
        """Transverse deflection w and rate ẇ at the hinges and the tip, normal to the root."""
        d, ix = self.data, self.index
        chain_deflection(d.qpos, d.qvel, ix.flex_q, ix.flex_v, self._seg, self._proj, self._w,
                         self._wd)
        return self._w, self._wd

    def boom_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Body origins (pivot, hinges, tip), pin and base in world coordinates."""
        d, ix = self.data, self.index
        return d.xpos[ix.bodies].copy(), d.site_xpos[ix.pin].copy(), d.site_xpos[ix.base].copy()

    def observe(self) -> Observation:
        d, ix = self.data, self.index
        return self._observation(observe_chain(
            d.qpos, d.qvel, ix.theta_q, ix.theta_v, ix.flex_q, ix.flex_v, self._seg,
            self._proj, self._w, self._wd, self.hydraulic_state[0], self.cylinders[0],
            d.actuator_length, d.actuator_moment, ix.actuator, self._moment_k, self._root_k,
            self._root_c))

    def finish_observed(self, clamped: int, values: np.ndarray) -> Observation:
        """:meth:`finish_tick` for a tick whose :func:`observe_chain` values were computed
        with its physics (:func:`mjflex.plants.tick_loop.step_observe_batch`)."""
        self._cav += clamped
        obs = self._observation(values.tolist())
        self._check(obs)
        return obs

    def _observation(self, values) -> Observation:
        """The Observation of :func:`observe_chain`'s values (the divergence measures kept)."""
        self._max_hinge, self._max_speed = values[11], values[12]
        return Observation(float(self.data.time), *values[:11])

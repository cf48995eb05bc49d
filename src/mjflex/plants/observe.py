"""What a MuJoCo plant reports each control tick, from MjData's views: one compiled home.

The Python tick and the compiled tick loop (:mod:`mjflex.plants.tick_loop`) both call
:func:`observe` on the same :class:`ObserveViews`, so a tick reports the same numbers whichever
code ran it. Two kinds of boom:

- ``CHAIN``, the single boom (``theta``, ``flex_1`` .. ``flex_N``): q1 is the least-squares
  projection of the chain's deflection w (normal to the root segment, at the N hinges and the
  tip) onto φ1 at the same points, q1 = φᵀw / φᵀφ, q̇1 likewise from ẇ; the tip deflection is
  w at the tip (:func:`chain_deflection`);
- ``MODEL``, any MJCF (:mod:`mjflex.plants.cylinders`): no modal coordinate, q1 and q̇1 hold
  the tip deflection and its rate: the tip's (site ``tip``, else the last body) offset from
  where it would be with every elastic joint straight, along the root body's z axis, from a
  shadow MjData whose kinematics MuJoCo computes (``mj_kinematics``, ``mj_comPos``,
  ``mj_comVel`` through their C addresses, as the engine calls ``mj_step``).

Both report the root joint's θ and θ̇, the first cylinder's P1, P2, y, spool and torque
T_f = F ∂y/∂θ (Eqs. 6, 19, the moment arm MuJoCo computed for its transmission), the first
elastic joint's spring-and-damper moment (the root moment), and for the divergence check the
largest elastic deflection |q − q_ref| and the largest joint speed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mjflex._jit import HAVE_NUMBA, jit
from mjflex.hydraulics import cylinder_force, joint_torque
from mjflex.hydraulics.stepper import P1, P2, SPOOL
from mjflex.interface import Observation

__all__ = ["CHAIN", "MODEL", "TickValues", "ObserveViews", "FrameViews", "observe",
           "chain_deflection", "draw_frame", "within_bounds", "NO_INT", "NO_FLOAT", "SITE",
           "BODY", "ANCHOR"]

CHAIN, MODEL = 0, 1  # ObserveViews.kind
NO_INT = np.zeros(1, dtype=np.int64)  # a placeholder int array for a field a kind does not use
NO_FLOAT = np.zeros(1)


# One tick's observation values (SI, rad): the Observation's after its time, then the two
# divergence measures, the largest |q − q_ref| of an elastic joint [rad or m] and the largest
# |q̇| of any dof.
TickValues = NamedTuple("TickValues", [(name, float) for name in Observation._fields[1:]]
                        + [("elastic", float), ("speed", float)])


class ObserveViews(NamedTuple):
    """What :func:`observe` reads of one plant: MjData's numpy views and the plant's addresses,
    for either kind (a field a kind does not use holds a placeholder of the same type)."""

    kind: int
    qpos: np.ndarray
    qvel: np.ndarray
    theta_q: int
    theta_v: int
    elastic_q: np.ndarray  # qpos addresses of the elastic joints (the chain: flex_1 .. flex_N)
    elastic_v: np.ndarray  # their dof addresses
    qref: np.ndarray  # their rest (qpos_spring)
    root_k: float  # the first elastic joint's stiffness and damping (the root moment)
    root_c: float
    actuator_length: np.ndarray
    actuator_moment: np.ndarray  # sparse rows (MjData.actuator_moment)
    act0: int  # the first cylinder's actuator
    moment_k: int  # index of ∂y/∂θ in actuator_moment (found at reset)
    # the chain: segment levers, φ1 / φᵀφ at the hinges and the tip, w and ẇ scratch
    seg: np.ndarray
    proj: np.ndarray
    w: np.ndarray
    wd: np.ndarray
    # a model: the shadow MjData (elastic joints straight) and what the tip is
    fns: np.ndarray  # C addresses of mj_kinematics, mj_comPos, mj_comVel
    model: int  # MjModel and the shadow's MjData addresses
    shadow: int
    shadow_qpos: np.ndarray
    shadow_qvel: np.ndarray
    tip_site: int  # the site ``tip`` (-1: the body tip_body's origin)
    tip_body: int
    tip_root: int  # body_rootid of the tip's body (cvel is about its subtree com)
    root_body: int  # the root joint's body: its z axis is the normal
    site_xpos: np.ndarray  # the plant's and the shadow's
    shadow_site_xpos: np.ndarray
    xpos: np.ndarray
    shadow_xpos: np.ndarray
    xipos: np.ndarray
    shadow_xipos: np.ndarray
    xmat: np.ndarray
    cvel: np.ndarray
    shadow_cvel: np.ndarray
    subtree_com: np.ndarray
    shadow_subtree_com: np.ndarray


@jit
def chain_deflection(qpos: np.ndarray, qvel: np.ndarray, flex_q: np.ndarray, flex_v: np.ndarray,
                     seg: np.ndarray, proj: np.ndarray, w: np.ndarray,
                     wd: np.ndarray) -> tuple[float, float]:
    """Transverse deflection w and rate ẇ of the chain at its hinges and tip, normal to the root
    segment, written into ``w``, ``wd`` (N + 1); returns (q1, q̇1) = (projᵀw, projᵀẇ).

    Hinge j turns body j by the cumulative angle ψ_j = Σ_{i<=j} q_i; the next point lies
    seg_j further along it: w_{j+1} = w_j + seg_j sin ψ_j, ẇ_{j+1} = ẇ_j + seg_j cos ψ_j ψ̇_j.
    """
    psi = 0.0
    psid = 0.0
    w[0] = 0.0
    wd[0] = 0.0
    for j in range(flex_q.size):
        psi += qpos[flex_q[j]]
        psid += qvel[flex_v[j]]
        w[j + 1] = w[j] + seg[j] * math.sin(psi)
        wd[j + 1] = wd[j] + seg[j] * math.cos(psi) * psid
    q1 = 0.0
    q1d = 0.0
    for j in range(w.size):
        q1 += proj[j] * w[j]
        q1d += proj[j] * wd[j]
    return q1, q1d


if HAVE_NUMBA:
    from mjflex.plants.engine import call_mujoco
else:  # pragma: no cover - the plain-Python reference calls MuJoCo's bindings instead
    call_mujoco = None


@jit
def _point_velocity(cvel: np.ndarray, com: np.ndarray, body: int, root: int,
                    pos: np.ndarray) -> tuple[float, float, float]:
    """The linear velocity at ``pos`` of ``body`` (MuJoCo's ``mj_objectVelocity``: its com-based
    ``cvel`` moved from the subtree com of ``root`` to ``pos``, lin − (pos − com) × ω)."""
    w0, w1, w2 = cvel[body, 0], cvel[body, 1], cvel[body, 2]
    d0, d1, d2 = pos[0] - com[root, 0], pos[1] - com[root, 1], pos[2] - com[root, 2]
    return (cvel[body, 3] - (d1 * w2 - d2 * w1), cvel[body, 4] - (d2 * w0 - d0 * w2),
            cvel[body, 5] - (d0 * w1 - d1 * w0))


@jit
def _model_tip(v) -> tuple[float, float]:
    """(w, ẇ) of a model: the tip's offset from the shadow's tip along the root body's z axis,
    and its rate (the relative velocity along it plus the offset turning with the root)."""
    if v.elastic_q.size == 0:
        return 0.0, 0.0
    for i in range(v.qpos.size):
        v.shadow_qpos[i] = v.qpos[i]
    for i in range(v.qvel.size):
        v.shadow_qvel[i] = v.qvel[i]
    for j in range(v.elastic_q.size):
        v.shadow_qpos[v.elastic_q[j]] = v.qref[j]
        v.shadow_qvel[v.elastic_v[j]] = 0.0
    call_mujoco(v.fns[0], v.model, v.shadow)
    call_mujoco(v.fns[1], v.model, v.shadow)
    call_mujoco(v.fns[2], v.model, v.shadow)
    if v.tip_site >= 0:
        x, xs = v.site_xpos[v.tip_site], v.shadow_site_xpos[v.tip_site]
        at, at_s = x, xs  # the site's own point
    else:
        x, xs = v.xpos[v.tip_body], v.shadow_xpos[v.tip_body]
        at, at_s = v.xipos[v.tip_body], v.shadow_xipos[v.tip_body]  # as mj_objectVelocity
    vr = _point_velocity(v.cvel, v.subtree_com, v.tip_body, v.tip_root, at)
    vs = _point_velocity(v.shadow_cvel, v.shadow_subtree_com, v.tip_body, v.tip_root, at_s)
    rb = v.root_body
    n0, n1, n2 = v.xmat[rb, 2], v.xmat[rb, 5], v.xmat[rb, 8]  # the root body's z axis
    w0, w1, w2 = v.cvel[rb, 0], v.cvel[rb, 1], v.cvel[rb, 2]  # its angular velocity
    s0, s1, s2 = w1 * n2 - w2 * n1, w2 * n0 - w0 * n2, w0 * n1 - w1 * n0  # ω × n
    o0, o1, o2 = x[0] - xs[0], x[1] - xs[1], x[2] - xs[2]
    w = o0 * n0 + o1 * n1 + o2 * n2
    wd = ((vr[0] - vs[0]) * n0 + (vr[1] - vs[1]) * n1 + (vr[2] - vs[2]) * n2
          + o0 * s0 + o1 * s1 + o2 * s2)
    return w, wd


@jit
def observe(v, state, cyl) -> TickValues:
    """The tick's :class:`TickValues` from the views ``v`` (:class:`ObserveViews`), the first
    cylinder's ``state`` row and its ``cyl`` record."""
    if v.kind == CHAIN:
        q1, q1d = chain_deflection(v.qpos, v.qvel, v.elastic_q, v.elastic_v, v.seg, v.proj,
                                   v.w, v.wd)
        tip = v.w[v.w.size - 1]
    else:
        q1, q1d = _model_tip(v)
        tip = q1
    elastic = 0.0
    for j in range(v.elastic_q.size):
        elastic = max(elastic, abs(v.qpos[v.elastic_q[j]] - v.qref[j]))
    speed = 0.0
    for j in range(v.qvel.size):
        speed = max(speed, abs(v.qvel[j]))
    root = 0.0
    if v.elastic_q.size:
        root = (v.root_k * (v.qpos[v.elastic_q[0]] - v.qref[0])
                + v.root_c * v.qvel[v.elastic_v[0]])
    p1, p2 = state[P1], state[P2]
    force = cylinder_force(p1, p2, cyl["area_bore"], cyl["area_rod"])
    torque = joint_torque(force, v.actuator_moment[v.moment_k])
    return TickValues(v.qpos[v.theta_q], v.qvel[v.theta_v], q1, q1d, tip, p1, p2,
                      v.actuator_length[v.act0], torque, state[SPOOL], root, elastic, speed)


SITE, BODY, ANCHOR = 0, 1, 2  # FrameViews: where a drawn point is read


class FrameViews(NamedTuple):
    """Where a frame's points are read: the centre line (``line_kind``/``line_id`` per point:
    :data:`SITE`, :data:`BODY` origin), the pin and the base (one each, or :data:`ANCHOR`:
    a joint's anchor; -1: none, drawn at the origin), from MjData's views."""

    site_xpos: np.ndarray
    xpos: np.ndarray
    xanchor: np.ndarray
    line_kind: np.ndarray
    line_id: np.ndarray
    pin_kind: int
    pin_id: int
    base_kind: int
    base_id: int


@jit
def _point(f, kind, i, out):
    src = f.site_xpos if kind == SITE else (f.xpos if kind == BODY else f.xanchor)
    for c in range(3):
        out[c] = src[i, c] if kind >= 0 else 0.0


@jit
def draw_frame(f, boom, pin, base):
    """Write the boom's points (K, 3), the pin's and the base's (3,) now into the arrays."""
    for j in range(f.line_id.size):
        _point(f, f.line_kind[j], f.line_id[j], boom[j])
    _point(f, f.pin_kind, f.pin_id, pin)
    _point(f, f.base_kind, f.base_id, base)


@jit
def within_bounds(values, warnings, max_elastic, max_speed, lengths, act, y_lo, y_hi):
    """Whether the plant's own check after a tick will pass on ``values``
    (:class:`TickValues`), with ``warnings`` MuJoCo warnings counted and each cylinder's
    length ``lengths[act[i]]`` in [``y_lo[i]``, ``y_hi[i]``] (its stroke, or its over-travel
    with end stops): the same comparisons, so a compiled loop can tell which ticks need it."""
    total = (values.theta + values.theta_dot + values.q1 + values.q1_dot + values.tip_deflection
             + values.p1 + values.p2 + values.y + values.torque + values.spool
             + values.root_moment)
    if not (values.elastic <= max_elastic and values.speed <= max_speed and warnings == 0
            and math.isfinite(total)):
        return False
    for i in range(act.size):
        if not y_lo[i] <= lengths[act[i]] <= y_hi[i]:
            return False
    return True

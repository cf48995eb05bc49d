"""The hydraulic layer on any MJCF: cylinders declared in the model, stepped by the engine.

Declaring a cylinder (models/README.md, "Cylinders on any model")
-----------------------------------------------------------------
A cylinder is a ``general`` actuator whose name starts with ``cyl_``, e.g. ``cyl_boom``::

    <tendon>
      <spatial name="cyl_boom" range="1.35 2.41" limited="false">   <!-- range = stroke -->
        <site site="cyl_boom_base"/> <site site="cyl_boom_pin"/>
      </spatial>
    </tendon>
    <actuator>
      <general name="cyl_boom" tendon="cyl_boom" gainprm="1" biastype="affine"/>
    </actuator>

- **transmission**: a tendon (spatial between two sites, or fixed) or a ``slide`` joint; the
  actuator length is the cylinder length y, + extends. ``gear`` 1.
- **actuator**: ``gaintype`` fixed with ``gainprm="1"``, ``biastype="affine"`` with
  ``biasprm[0:2]`` = 0, no activation dynamics, no ``ctrlrange``/``forcerange``: the layer
  writes the force into ``ctrl`` and minus its velocity slope into ``biasprm[2]`` every physics
  step (:mod:`mjflex.plants.engine`).
- **stroke**: the tendon's or the slide joint's ``range`` (y_min, y_max), with
  ``limited="false"``: the plant makes it the end stops, a MuJoCo limit constraint with the
  stop law of :mod:`mjflex.hydraulics.end_stop` (``end_stop_stiffness``, ``end_stop_damping``;
  :mod:`mjflex.plants.stops`), and books their energy from a limit-force sensor it adds
  when it compiles the model from a file (a model handed over compiled gets the stops, not the
  sensor).
- **hydraulic parameters**: every :class:`~mjflex.params.HydraulicParams` field by its
  ``--set`` name, per cylinder, as ``<numeric name="cyl_boom/area_bore" data="0.0154"/>``
  (numbers; ``true``/``false`` fields as 1/0) or ``<text name="cyl_boom/valve_model"
  data="second_order"/>`` in ``<custom>``. A value in the model wins; every field the model does
  not set comes from the plant's :class:`~mjflex.params.Params` (defaults, preset, ``--set``).
  ``theta_min``/``theta_max`` do not apply (the stroke is the range).

Other actuators are left alone (their ``ctrl`` stays what the caller sets). Joints: hinges and
slides only. A joint with ``stiffness`` > 0 is *elastic* (a chain's hinge); the others are
*driven*: at rest the cylinders hold them, so each driven joint needs a cylinder acting on it.
The *root joint* is ``theta`` if the model has one, else its first joint.

The plant
---------
:class:`ModelPlant` follows the :class:`~mjflex.interface.Plant` protocol where it applies:

- ``reset(theta0)``: the model at its first keyframe (or ``qpos0``; ``keyframe=``, ``joints=``
  choose others), the root joint at ``theta0``; the elastic joints at their static sag with the
  cylinders holding (fixed point of qfrc_smooth + Σ F_c ∂y_c/∂q = 0: driven rows give the
  forces, elastic rows the sag), then each cylinder at :func:`~mjflex.hydraulics.stepper.
  rest_state` for its force (the valve's leakage-balanced null).
- ``advance(spool)`` / ``command(spool)``: **one spool per cylinder** (a sequence in
  declaration order, the actuator order), or a number: the first cylinder's, the others at their
  holding spool (``hold_spools``) — what a single-output controller drives.
- ``get_state()`` / ``set_state()``: time, qpos, qvel, act, qacc_warmstart, every cylinder's
  state row (:data:`~mjflex.hydraulics.stepper.STATE_FIELDS`), the holding spools and the
  clamp count: a restored plant continues bit for bit.
- ``stepper``: :func:`mjflex.plants.engine.make_stepper` on all cylinders (``compiled``: ``None`` where
  available, ``False`` the plain-Python reference; the two are equal bit for bit).

What the :class:`~mjflex.interface.Observation` holds on a general model: ``theta``,
``theta_dot`` the root joint's; ``p1``, ``p2``, ``y``, ``spool`` the first cylinder's; ``torque``
the first cylinder's hydraulic force (Eq. 19) times its moment arm on the root joint;
``tip_deflection`` the tip's (site ``tip``, else the last body) offset from where it would be
with every elastic joint straight, along the root body's z axis (the normal to a boom built as
``flexarm.xml``, where it equals the single-boom plant's); ``q1``, ``q1_dot``: there is no modal
coordinate on a general model, they hold the tip deflection and its rate; ``root_moment`` the
first elastic joint's spring and damper moment (0 without one).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from mjflex._text import suggest
from mjflex.plants.engine import make_stepper
from mjflex.hydraulics import CylinderGeometry, cylinder_force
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
from mjflex.interface import HydraulicBook, Observation, SimulationError, check_run
from mjflex.plants.mujoco_plant import _capture_mujoco_warnings, mujoco_warnings
from mjflex.params import HydraulicParams, ParamError, Params
from mjflex.plants.stops import StopSpec, compile_with_stops, configure_stops

__all__ = ["ModelError", "CylinderSpec", "ModelPlant", "load_mjcf", "declared_cylinders",
           "CYLINDER_PREFIX"]

CYLINDER_PREFIX = "cyl_"
_NOT_PER_CYLINDER = ("theta_min", "theta_max")  # the stroke is the tendon's or joint's range
_MAX_ELASTIC_ANGLE = 0.5  # rad on any elastic joint: far beyond any elastic deflection
_MAX_SPEED = 1e3  # on any dof
_STROKE_MARGIN = 0.005  # of the stroke: a rest this close to an end is refused
_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)


class ModelError(ValueError):
    """A model the layer cannot run, or a malformed cylinder declaration (one line: what, where,
    and how to fix it)."""


@dataclass(frozen=True)
class CylinderSpec:
    """One declared cylinder, resolved: its actuator, transmission, stroke and parameters."""

    name: str  # the actuator's name, ``cyl_<name>``
    actuator: int
    transmission: str  # "tendon" | "joint"
    target: str  # the tendon's or the slide joint's name
    y_min: float
    y_max: float
    overrides: dict[str, Any]  # what the model declares, by field name
    hydraulics: HydraulicParams  # the plant's with the overrides

    @property
    def geometry(self) -> CylinderGeometry:
        """The stroke as a :class:`CylinderGeometry` (the mounting is the model's: l0 = l1 =
        alpha = 0 are unused)."""
        return CylinderGeometry(0.0, 0.0, 0.0, self.y_min, self.y_max)


def load_mjcf(source: str | Path | mujoco.MjModel) -> mujoco.MjModel:
    """A compiled model from a path (or an ``MjModel``, copied); a missing or unreadable file
    and MuJoCo's compile errors become one-line :class:`ModelError`\\ s."""
    if isinstance(source, mujoco.MjModel):
        return copy.deepcopy(source)
    path = Path(source)
    if not path.is_file():
        raise ModelError(f"model {str(path)!r}: no such file")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:  # MuJoCo's parse/compile errors, several lines
        text = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        raise ModelError(f"model {str(path)!r} does not compile: {text}") from None


def _name(model: mujoco.MjModel, kind: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, kind, i) or ""


def _custom(model: mujoco.MjModel) -> dict[str, tuple[str, Any]]:
    """Every ``<numeric>`` and ``<text>`` named ``cyl_*/*``: name -> (kind, value)."""
    out: dict[str, tuple[str, Any]] = {}
    for i in range(model.nnumeric):
        name = _name(model, mujoco.mjtObj.mjOBJ_NUMERIC, i)
        if name.startswith(CYLINDER_PREFIX):
            adr, size = model.numeric_adr[i], model.numeric_size[i]
            out[name] = ("numeric", model.numeric_data[adr:adr + size].copy())
    for i in range(model.ntext):
        name = _name(model, mujoco.mjtObj.mjOBJ_TEXT, i)
        if name.startswith(CYLINDER_PREFIX):
            adr, size = model.text_adr[i], model.text_size[i]
            raw = bytes(model.text_data[adr:adr + size]).split(b"\0", 1)[0]
            out[name] = ("text", raw.decode())
    return out


_FIELDS = {f.name: f for f in dataclasses.fields(HydraulicParams)}


def _override(key: str, kind: str, value: Any) -> Any:
    """The typed value of the declaration ``key`` (``cyl_x/field``)."""
    cyl, _, field = key.partition("/")
    if field in _NOT_PER_CYLINDER:
        raise ModelError(f"{key}: the stroke of {cyl} is its tendon's or slide joint's range, "
                         f"not {field}")
    if field not in _FIELDS:
        hint = suggest(field, list(_FIELDS))
        raise ModelError(f"{key}: {field!r} is not a hydraulic parameter"
                         + (f" ({hint})" if hint else "")
                         + "; names: mjflex params, group hydraulics")
    kind_of = type(_FIELDS[field].default)
    if kind_of is str:
        if kind != "text":
            raise ModelError(f'{key}: {field} is a name: declare it as <text name="{key}" '
                             f'data="..."/>')
        return value
    if kind != "numeric":
        raise ModelError(f'{key}: {field} is a number: declare it as <numeric name="{key}" '
                         f'data="..."/>')
    if value.size != 1:
        raise ModelError(f"{key}: expected one number, got {value.size}")
    x = float(value[0])
    if kind_of is bool:
        if x not in (0.0, 1.0):
            raise ModelError(f"{key}: {field} is true/false, declare 1 or 0, got {x:g}")
        return x == 1.0
    return x


def declared_cylinders(model: mujoco.MjModel, hydraulics: HydraulicParams
                       ) -> list[CylinderSpec]:
    """The model's cylinders in actuator order, each checked against the convention of the
    module docstring; raises :class:`ModelError` naming the first problem."""
    names = [_name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    cyl_ids = [i for i, n in enumerate(names) if n.startswith(CYLINDER_PREFIX)]
    if not cyl_ids:
        raise ModelError("the model declares no cylinder: a general actuator named "
                         "cyl_<name> on a tendon or slide joint (models/README.md)")
    custom = _custom(model)
    known = {names[i] for i in cyl_ids}
    for key in custom:
        cyl, sep, field = key.partition("/")
        if not sep or not field:
            raise ModelError(f"{key}: a cylinder parameter is named cyl_<name>/<parameter>")
        if cyl not in known:
            raise ModelError(f"{key} names no cylinder (the model's: {', '.join(sorted(known))})")
    specs = []
    for a in cyl_ids:
        name = names[a]
        _check_actuator(model, a, name)
        trn, target = int(model.actuator_trntype[a]), int(model.actuator_trnid[a, 0])
        if trn == int(mujoco.mjtTrn.mjTRN_TENDON):
            kind, tname = "tendon", _name(model, mujoco.mjtObj.mjOBJ_TENDON, target)
            lo, hi = model.tendon_range[target]
            where = f"tendon {tname!r}"
        elif trn == int(mujoco.mjtTrn.mjTRN_JOINT):
            tname = _name(model, mujoco.mjtObj.mjOBJ_JOINT, target)
            if int(model.jnt_type[target]) != _SLIDE:
                raise ModelError(f"cylinder {name}: joint {tname!r} is not a slide joint (a "
                                 "cylinder acts along a tendon or a slide)")
            kind = "joint"
            lo, hi = model.jnt_range[target]
            where = f"slide joint {tname!r}"
        else:
            raise ModelError(f"cylinder {name}: its transmission must be a tendon or a slide "
                             "joint")
        if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
            raise ModelError(f"cylinder {name}: {where} needs its stroke as range=\"y_min "
                             f"y_max\" (limited=\"false\"), got {lo:g} {hi:g}")
        overrides = {k.partition("/")[2]: _override(k, *v) for k, v in custom.items()
                     if k.partition("/")[0] == name}
        try:
            hyd = dataclasses.replace(hydraulics, **overrides)
        except ParamError as exc:
            raise ModelError(f"cylinder {name}: {exc}") from None
        specs.append(CylinderSpec(name, a, kind, tname, float(lo), float(hi), overrides, hyd))
    return specs


def _check_actuator(model: mujoco.MjModel, a: int, name: str) -> None:
    problems = []
    if int(model.actuator_dyntype[a]) != int(mujoco.mjtDyn.mjDYN_NONE):
        problems.append("no activation dynamics (dyntype none)")
    if int(model.actuator_gaintype[a]) != int(mujoco.mjtGain.mjGAIN_FIXED) or \
            model.actuator_gainprm[a, 0] != 1.0 or np.any(model.actuator_gainprm[a, 1:] != 0):
        problems.append('gainprm="1"')
    if int(model.actuator_biastype[a]) != int(mujoco.mjtBias.mjBIAS_AFFINE) or \
            np.any(model.actuator_biasprm[a, :2] != 0):
        problems.append('biastype="affine" with biasprm="0 0 0"')
    if model.actuator_ctrllimited[a] or model.actuator_forcelimited[a]:
        problems.append("no ctrlrange or forcerange (they would clip the cylinder force)")
    if model.actuator_gear[a, 0] != 1.0 or np.any(model.actuator_gear[a, 1:] != 0):
        problems.append('gear="1"')
    if problems:
        raise ModelError(f"cylinder {name}: the actuator must be general with "
                         + ", ".join(problems))


class ModelPlant(HydraulicBook):
    """The hydraulic layer on any MJCF whose cylinders are declared the documented way (module
    docstring): any number of cylinders, each with its own parameters, stepped together by
    :func:`mjflex.plants.engine.make_stepper` every physics step.

    ``source``: a path or an ``MjModel`` (copied: the plant writes into its model).
    ``params``: the defaults of every cylinder parameter the model does not declare, and the
    control rate; the physics step is the model's ``<option timestep>``, so ``self.params``
    carries that timestep (and, when the model has a body ``payload``, its mass as ``payload``).
    """

    name = "model"

    def __init__(self, source: str | Path | mujoco.MjModel, params: Params | None = None,
                 compiled: bool | None = None) -> None:
        params = Params() if params is None else params
        self.source = str(source) if not isinstance(source, mujoco.MjModel) else "<MjModel>"
        m = self.model = load_mjcf(source)
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        _capture_mujoco_warnings()
        bad = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}" for j in range(m.njnt)
               if int(m.jnt_type[j]) not in (_HINGE, _SLIDE)]
        if bad:
            raise ModelError(f"joint {bad[0]!r} is a free or ball joint: the layer handles hinge "
                             "and slide joints only")
        if m.njnt == 0:
            raise ModelError("the model has no joint")
        self.cylinder_specs = declared_cylinders(m, params.hydraulics)
        # the end stops: a limit constraint on each cylinder's transmission, with a force
        # sensor where the model is compiled here (mjflex.plants.stops)
        stops = [StopSpec(c.name, c.transmission, c.target, c.y_min, c.y_max,
                          c.hydraulics.end_stop_stiffness, c.hydraulics.end_stop_damping)
                 for c in self.cylinder_specs]
        if not isinstance(source, mujoco.MjModel):
            m = self.model = compile_with_stops(mujoco.MjSpec.from_file(str(source)), stops)
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        payload = m.body("payload").id if _has(m, mujoco.mjtObj.mjOBJ_BODY, "payload") else -1
        overrides: dict[str, Any] = {"timestep": float(m.opt.timestep)}
        if payload >= 0:
            overrides["payload"] = float(m.body_mass[payload])
        try:
            self.params = params.replace(**overrides)
        except ParamError as exc:
            raise ModelError(f"model timestep {m.opt.timestep:g} s: {exc}") from None
        self.data = mujoco.MjData(m)
        self._payload = payload
        self._mass0 = m.body_mass.copy()
        n = len(self.cylinder_specs)
        self.cylinders = np.array([cylinder_record(s.hydraulics, s.geometry)
                                   for s in self.cylinder_specs], dtype=CYLINDER_DTYPE)
        self.cylinders["stop_constraint"] = 1.0  # the constraints are the stops
        self._stops = stops
        self.cylinders["stop_sensor"] = configure_stops(m, stops)
        self.hydraulic_state = np.zeros((n, len(STATE_FIELDS)))
        self.actuators = np.array([s.actuator for s in self.cylinder_specs])
        self.hold_spools = np.zeros(n)
        self.stepper = make_stepper(compiled, m, self.data, self.cylinders,
                                    self.hydraulic_state, self.actuators)
        self.compiled = self.stepper.compiled
        self.dt = float(m.opt.timestep)
        self.steps_per_tick = self.params.sim.steps_per_tick
        # joints: the root, the elastic (stiffness > 0) and the driven ones
        self.root_joint = m.joint("theta").id if _has(m, mujoco.mjtObj.mjOBJ_JOINT,
                                                      "theta") else 0
        self._root_q = int(m.jnt_qposadr[self.root_joint])
        self._root_v = int(m.jnt_dofadr[self.root_joint])
        stiff = m.jnt_stiffness
        self.elastic = np.array([j for j in range(m.njnt) if stiff[j] > 0.0], dtype=int)
        self.driven = np.array([j for j in range(m.njnt) if stiff[j] <= 0.0], dtype=int)
        self._eq = m.jnt_qposadr[self.elastic]
        self._ev = m.jnt_dofadr[self.elastic]
        self._dv = m.jnt_dofadr[self.driven]
        self._k = stiff[self.elastic].copy()
        self._qref = m.qpos_spring[self._eq].copy()
        if self.elastic.size:
            first = int(self.elastic[0])
            self._root_k = float(stiff[first])
            self._root_c = float(m.dof_damping[m.jnt_dofadr[first]])
        else:
            self._root_k = self._root_c = 0.0
        self._root_body = int(m.jnt_bodyid[self.root_joint])
        if _has(m, mujoco.mjtObj.mjOBJ_SITE, "tip"):
            self._tip_obj = (mujoco.mjtObj.mjOBJ_SITE, m.site("tip").id)
        else:
            self._tip_obj = (mujoco.mjtObj.mjOBJ_BODY, m.nbody - 1)
        self._shadow = mujoco.MjData(m)  # the model with its elastic joints straight
        self._moment = np.zeros((m.nu, m.nv))
        self._cav = 0
        self._end_stops = bool(np.any(self.cylinders["end_stop_stiffness"] > 0.0))
        self._warning = self.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
        self._vel = np.zeros(6)

    # --- state -------------------------------------------------------------------------------
    @property
    def cylinder_names(self) -> list[str]:
        return [s.name for s in self.cylinder_specs]

    @property
    def hold_spool(self) -> float:
        """The first cylinder's holding spool [m] (the Plant protocol's)."""
        return float(self.hold_spools[0])

    @property
    def pressures(self) -> tuple[float, float]:
        """(P1, P2) [Pa] of the first cylinder."""
        s = self.hydraulic_state[0]
        return float(s[P1]), float(s[P2])




    def cylinder_lengths(self) -> np.ndarray:
        """Every cylinder's length y [m] now."""
        return self.data.actuator_length[self.actuators].copy()

    def cylinder_forces(self) -> np.ndarray:
        """Every cylinder's force along its axis [N] now (Eq. 19 + friction + stops)."""
        d = self.data
        return np.array([rod_force(c, s[P1], s[P2], d.actuator_length[a], d.actuator_velocity[a])
                         for c, s, a in zip(self.cylinders, self.hydraulic_state,
                                            self.actuators, strict=True)])

    def get_state(self) -> np.ndarray:
        """(time, qpos, qvel, act, qacc_warmstart, cylinder states, holding spools, clamp
        count) as one vector."""
        d = self.data
        return np.concatenate([[d.time], d.qpos, d.qvel, d.act, d.qacc_warmstart,
                               self.hydraulic_state.ravel(), self.hold_spools, [self._cav]])

    def set_state(self, state: np.ndarray) -> None:
        m, d = self.model, self.data
        sizes = (1, m.nq, m.nv, m.na, m.nv, self.hydraulic_state.size, self.hold_spools.size, 1)
        state = np.asarray(state, dtype=float)
        if state.shape != (sum(sizes),):
            raise ValueError(f"state has the wrong shape; expected ({sum(sizes)},) instead of "
                             f"{state.shape}")
        parts = np.split(state, np.cumsum(sizes)[:-1])
        d.time = parts[0][0]
        d.qpos[:], d.qvel[:], d.act[:], d.qacc_warmstart[:] = parts[1:5]
        self.hydraulic_state.ravel()[:] = parts[5]
        self.hold_spools[:] = parts[6]
        self._cav = int(parts[7][0])
        mujoco.mj_step1(m, d)
        self._apply_forces()

    def _apply_forces(self) -> None:
        """Hand the mechanics every cylinder's force for the state now, as the stepper does."""
        d, m = self.data, self.model
        for c, s, a in zip(self.cylinders, self.hydraulic_state, self.actuators, strict=True):
            y, v = float(d.actuator_length[a]), float(d.actuator_velocity[a])
            damping = rod_damping(c, y, v)
            d.ctrl[a] = rod_force(c, s[P1], s[P2], y, v) + damping * v
            m.actuator_biasprm[a, 2] = -damping

    # --- equilibrium -------------------------------------------------------------------------
    def _moments(self) -> np.ndarray:
        """Dense (cylinders, nv) ∂y/∂q of the cylinders now."""
        d = self.data
        mujoco.mju_sparse2dense(self._moment, d.actuator_moment, d.moment_rownnz,
                                d.moment_rowadr, d.moment_colind)
        return self._moment[self.actuators]

    def static_equilibrium(self) -> np.ndarray:
        """From the driven joints where they are, put the elastic joints at their static sag
        with the cylinders holding the driven ones; return the cylinder forces [N].

        Fixed point of the generalised forces at rest, qfrc_smooth + Jᵀ F = 0 (J = ∂y/∂q of the
        cylinders, qfrc_smooth with the cylinders' force off: gravity, springs, other actuators):
        on the driven rows F = lstsq(J_dᵀ, −qfrc_smooth_d); on the elastic rows each joint moves
        by its spring's share, Δq_e = (J_eᵀ F + qfrc_smooth_e) / k_e (MujocoPlant's iteration
        for one cylinder). Converges in a few passes as the sag is small; ModelError if the
        cylinders cannot hold a driven joint or the chain does not settle.
        """
        m, d = self.model, self.data
        d.qvel[:] = 0.0
        d.ctrl[self.actuators] = 0.0
        m.actuator_biasprm[self.actuators, 2] = 0.0
        force = np.zeros(self.actuators.size)
        delta = math.inf
        for _ in range(100):
            mujoco.mj_forward(m, d)
            jac = self._moments()
            qs = d.qfrc_smooth
            if self._dv.size:
                force = np.linalg.lstsq(jac[:, self._dv].T, -qs[self._dv], rcond=None)[0]
            if not self._ev.size:
                break
            step = (jac[:, self._ev].T @ force + qs[self._ev]) / self._k
            d.qpos[self._eq] += step
            delta = float(np.max(np.abs(step)))
            if delta < 1e-15:
                break
        mujoco.mj_forward(m, d)
        if self._ev.size and not delta < 1e-12:
            raise ModelError(f"no static equilibrium: the elastic joints still move "
                             f"{delta:.3g} per pass (too soft for the load?)")
        jac = self._moments()
        residual = jac[:, self._dv].T @ force + d.qfrc_smooth[self._dv]
        scale = 1e-9 * (1.0 + float(np.max(np.abs(d.qfrc_smooth), initial=0.0)))
        if residual.size and np.max(np.abs(residual)) > scale:
            j = int(self.driven[int(np.argmax(np.abs(residual)))])
            raise ModelError(f"the cylinders cannot hold joint "
                             f"{_name(m, mujoco.mjtObj.mjOBJ_JOINT, j)!r} at rest (no cylinder "
                             "acts on it, or others pull against it)")
        return force

    def configure(self, theta0: float | None = None, *, keyframe: int | str | None = None,
                  joints: Mapping[str, float] | None = None) -> None:
        """Put the model's joints where :meth:`reset` starts (no equilibrium, no hydraulics)."""
        m, d = self.model, self.data
        m.body_mass[:] = self._mass0  # events of a previous run undone
        if keyframe is None and m.nkey > 0:
            keyframe = 0
        if keyframe is None:
            mujoco.mj_resetData(m, d)
        else:
            try:
                key = m.key(keyframe).id
            except (KeyError, IndexError, ValueError):
                raise ModelError(f"the model has no keyframe {keyframe!r}") from None
            mujoco.mj_resetDataKeyframe(m, d, key)
        d.qvel[:] = 0.0
        for jname, value in (joints or {}).items():
            if not _has(m, mujoco.mjtObj.mjOBJ_JOINT, jname):
                raise ModelError(f"the model has no joint {jname!r}")
            j = m.joint(jname).id
            if m.jnt_stiffness[j] > 0.0:
                raise ModelError(f"joint {jname!r} is elastic (stiffness > 0): its rest "
                                 "follows from the equilibrium")
            d.qpos[m.jnt_qposadr[j]] = float(value)
        if theta0 is not None:
            if not math.isfinite(theta0):
                raise ValueError(f"theta0 must be finite, got {theta0}")
            d.qpos[self._root_q] = float(theta0)
        d.qpos[self._eq] = self._qref

    def check_pose(self, theta: float | None = None, what: str = "initial angle", *,
                   keyframe: int | str | None = None,
                   joints: Mapping[str, float] | None = None) -> None:
        """ValueError naming the cylinder and its stroke if, with the root joint at ``theta``
        (others as :meth:`reset` puts them, the chain straight), a cylinder is outside its
        stroke or within 0.5 % of it of an end. Leaves the plant to be reset."""
        m, d = self.model, self.data
        self.configure(theta, keyframe=keyframe, joints=joints)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        mujoco.mj_transmission(m, d)
        for spec, y in zip(self.cylinder_specs, d.actuator_length[self.actuators], strict=True):
            margin = _STROKE_MARGIN * (spec.y_max - spec.y_min)
            if not spec.y_min + margin <= y <= spec.y_max - margin:
                at = "" if theta is None else f" {math.degrees(theta):g} deg"
                raise ValueError(f"{what}{at} puts {spec.name} at y = {y:.4g} m, outside its "
                                 f"stroke {spec.y_min:.4g}-{spec.y_max:.4g} m (0.5 % inside "
                                 "the ends)")

    def reset(self, theta0: float | None = None, *, keyframe: int | str | None = None,
              joints: Mapping[str, float] | None = None) -> Observation:
        """At rest: the model at ``keyframe`` (default: its first, else qpos0), the driven
        ``joints`` (by name) and the root joint (``theta0``) where given, the elastic joints at
        their static sag; every cylinder at the rest state that holds its force."""
        self.check_pose(theta0, keyframe=keyframe, joints=joints)
        self.configure(theta0, keyframe=keyframe, joints=joints)
        configure_stops(self.model, self._stops, self.data.qpos)  # scaled at the rest pose
        forces = self.static_equilibrium()
        for i, (c, f) in enumerate(zip(self.cylinders, forces, strict=True)):
            try:
                self.hydraulic_state[i], self.hold_spools[i] = rest_state(c, float(f))
            except ValueError as exc:
                raise ValueError(f"cylinder {self.cylinder_specs[i].name}: {exc}") from None
        self.stepper.spool[:] = self.hold_spools
        self._cav = 0
        m, d = self.model, self.data
        d.time = 0.0
        mujoco.mj_step1(m, d)
        self._apply_forces()
        return self.observe()

    # --- events ------------------------------------------------------------------------------
    def set_payload(self, mass: float) -> None:
        """The body ``payload`` becomes ``mass`` [kg] from now on (ValueError without one)."""
        if self._payload < 0:
            raise ValueError("the model has no body named 'payload'")
        if not (mass >= 0.0 and math.isfinite(mass)):
            raise ValueError(f"payload must be >= 0 kg, got {mass}")
        self.model.body_mass[self._payload] = mass

    def set_tip_force(self, fx: float, fz: float) -> None:
        """A force (fx, fz) [N], world x and z, on the body ``payload`` from now on."""
        if self._payload < 0:
            raise ValueError("the model has no body named 'payload'")
        self.data.xfrc_applied[self._payload, :3] = (fx, 0.0, fz)

    # --- stepping ----------------------------------------------------------------------------
    def advance(self, spool: float | Sequence[float]) -> Observation:
        """Hold ``spool`` for one control tick (:meth:`command`); the observation at its end."""
        self.command(spool)
        return self.finish_tick(self.stepper.steps(self.steps_per_tick, self.stepper.spool))

    def command(self, spool: float | Sequence[float]) -> None:
        """The spools [m] the next tick holds: one per cylinder (declaration order), or one
        number for the first cylinder with the others at their holding spool."""
        s = np.asarray(spool, dtype=float)
        held = self.stepper.spool
        if s.ndim == 0:
            held[0] = s
            held[1:] = self.hold_spools[1:]
        elif s.shape == held.shape:
            held[:] = s
        else:
            raise ValueError(f"spool must be one number or {held.size} (one per cylinder: "
                             f"{', '.join(self.cylinder_names)}), got shape {s.shape}")
        if not np.all(np.isfinite(held)):
            raise ValueError(f"spool must be finite, got {spool!r}")

    def finish_tick(self, clamped: int) -> Observation:
        """Book a tick the stepper has run (``clamped`` steps at the clamp); observe, check."""
        self._cav += clamped
        obs = self.observe()
        self._check(obs)
        return obs

    def _check(self, obs: Observation) -> None:
        d = self.data
        elastic = float(np.max(np.abs(d.qpos[self._eq] - self._qref), initial=0.0))
        speed = float(np.max(np.abs(d.qvel), initial=0.0))
        diverged = (not elastic <= _MAX_ELASTIC_ANGLE or not speed <= _MAX_SPEED
                    or self._warning.number > 0)
        warnings = mujoco_warnings()
        note = f" (MuJoCo: {warnings[-1]})" if diverged and warnings else ""
        ys = d.actuator_length[self.actuators]
        for i, spec in enumerate(self.cylinder_specs):
            y = float(ys[i])
            if i > 0 and spec.y_min <= y <= spec.y_max:
                continue  # the first cylinder's check covers divergence and finiteness
            stops = bool(self.cylinders[i]["end_stop_stiffness"] > 0.0)
            try:
                check_run(obs._replace(y=y), spec.geometry, diverged, note, stops)
            except SimulationError as exc:
                if diverged or not math.isfinite(sum(obs)):
                    raise
                raise type(exc)(f"{spec.name}: {exc}") from None

    # --- observation -------------------------------------------------------------------------
    def _tip(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        kind, i = self._tip_obj
        mujoco.mj_objectVelocity(self.model, data, kind, i, self._vel, 0)
        pos = data.site_xpos[i] if kind == mujoco.mjtObj.mjOBJ_SITE else data.xpos[i]
        return pos.copy(), self._vel[3:].copy()

    def tip_deflection(self) -> tuple[float, float]:
        """(w, ẇ): the tip's elastic offset along the root body's z axis and its rate."""
        m, d, s = self.model, self.data, self._shadow
        if not self._eq.size:
            return 0.0, 0.0
        s.qpos[:] = d.qpos
        s.qvel[:] = d.qvel
        s.qpos[self._eq] = self._qref
        s.qvel[self._ev] = 0.0
        mujoco.mj_kinematics(m, s)
        mujoco.mj_comPos(m, s)
        mujoco.mj_comVel(m, s)
        x, v = self._tip(d)
        x0, v0 = self._tip(s)
        normal = d.xmat[self._root_body].reshape(3, 3)[:, 2]
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, self._root_body, self._vel, 0)
        w = self._vel[:3]
        spin = np.array([w[1] * normal[2] - w[2] * normal[1], w[2] * normal[0] - w[0] * normal[2],
                         w[0] * normal[1] - w[1] * normal[0]])
        offset = x - x0
        return float(offset @ normal), float((v - v0) @ normal + offset @ spin)

    def observe(self) -> Observation:
        d = self.data
        a = int(self.actuators[0])
        s = self.hydraulic_state[0]
        c = self.cylinders[0]
        p1, p2 = float(s[P1]), float(s[P2])
        arm = self._moments()[0, self._root_v]
        torque = cylinder_force(p1, p2, c["area_bore"], c["area_rod"]) * arm
        w, wd = self.tip_deflection()
        root = 0.0
        if self._eq.size:
            root = (self._root_k * (d.qpos[self._eq[0]] - self._qref[0])
                    + self._root_c * d.qvel[self._ev[0]])
        return Observation(float(d.time), float(d.qpos[self._root_q]),
                           float(d.qvel[self._root_v]), w, wd, w, p1, p2,
                           float(d.actuator_length[a]), float(torque), float(s[SPOOL]),
                           float(root))

    def boom_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For drawing: every body's origin in world coordinates (tree order; the centre line of
        a serial chain) and the tip, then the first cylinder's two ends (tendon: its first and
        last site; slide joint: the joint's anchor and its body)."""
        m, d = self.model, self.data
        points = np.vstack([d.xpos[1:], self._tip(d)[0][None, :]])
        spec = self.cylinder_specs[0]
        if spec.transmission == "tendon":
            t = m.tendon(spec.target).id
            adr, num = m.tendon_adr[t], m.tendon_num[t]
            ends = [int(m.wrap_objid[adr]), int(m.wrap_objid[adr + num - 1])]
            if all(int(m.wrap_type[adr + k]) == int(mujoco.mjtWrap.mjWRAP_SITE)
                   for k in (0, num - 1)):
                return points, d.site_xpos[ends[1]].copy(), d.site_xpos[ends[0]].copy()
            return points, np.zeros(3), np.zeros(3)
        j = m.joint(spec.target).id
        return points, d.xpos[m.jnt_bodyid[j]].copy(), d.xanchor[j].copy()


def _has(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> bool:
    return mujoco.mj_name2id(model, kind, name) >= 0

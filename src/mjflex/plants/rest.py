"""The MuJoCo plant's rest: its joints where a run starts, and the static equilibrium there.

:class:`RestPose` is the part of :class:`~mjflex.plants.mujoco_plant.MujocoPlant` that puts the
model at rest: :meth:`~RestPose.configure` (the keyframe, the driven joints, the root joint),
:meth:`~RestPose.check_pose` (every cylinder within its stroke there) and
:meth:`~RestPose.static_equilibrium` (the elastic joints' sag with the cylinders holding).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np

from mjflex.interface import check_in_stroke
from mjflex.plants.cylinders import ModelError
from mjflex.plants.mjmodel import has

__all__ = ["RestPose", "STROKE_MARGIN_MODEL"]

STROKE_MARGIN_MODEL = 0.005  # of a model's stroke: a rest this close to an end is refused


class RestPose:
    """The rest of a MuJoCo plant (module docstring); it reads the plant's ``model``, ``data``,
    ``actuators``, ``cylinder_specs``, ``geometry`` and joint addresses."""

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
        cylinders, qfrc_smooth with the cylinders' force off: gravity, springs, the tip force,
        other actuators): on the driven rows F = lstsq(J_dᵀ, −qfrc_smooth_d); on the elastic
        rows each joint moves by its spring's share, Δq_e = (J_eᵀ F + qfrc_smooth_e) / k_e.
        Converges in a few passes as the sag is small; ModelError if the cylinders cannot hold
        a driven joint or the chain does not settle.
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
                             f"{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)!r} at rest "
                             "(no cylinder acts on it, or others pull against it)")
        return force

    def configure(self, theta0: float | None = None, *, keyframe: int | str | None = None,
                  joints: Mapping[str, float] | None = None) -> None:
        """Put the model's joints where :meth:`reset` starts (no equilibrium, no hydraulics)."""
        m, d = self.model, self.data
        m.body_mass[:] = self._mass0  # events of a previous run undone
        if keyframe is None and m.nkey > 0:
            keyframe = 0
        if keyframe is None:
            mujoco.mj_resetData(m, d)  # also clears xfrc_applied
        else:
            try:
                key = m.key(keyframe).id
            except (KeyError, IndexError, ValueError):
                raise ModelError(f"the model has no keyframe {keyframe!r}") from None
            mujoco.mj_resetDataKeyframe(m, d, key)
        d.qvel[:] = 0.0
        for jname, value in (joints or {}).items():
            if not has(m, mujoco.mjtObj.mjOBJ_JOINT, jname):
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
        """ValueError naming the allowed range if, with the root joint at ``theta`` (others as
        :meth:`reset` puts them, the chain straight), a cylinder is outside its stroke or too
        near an end: on the single boom within 0.5 deg of an end stop (the range in degrees),
        on a model within 0.5 % of its stroke (the cylinder and its stroke in m). Leaves the
        plant to be reset."""
        if self.geometry.l0 > 0.0 and not joints:  # the single boom: its stroke in degrees
            if theta is not None:
                check_in_stroke(self.geometry, theta, what)
            return
        m, d = self.model, self.data
        self.configure(theta, keyframe=keyframe, joints=joints)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        mujoco.mj_transmission(m, d)
        for spec, y in zip(self.cylinder_specs, d.actuator_length[self.actuators], strict=True):
            margin = STROKE_MARGIN_MODEL * (spec.y_max - spec.y_min)
            if not spec.y_min + margin <= y <= spec.y_max - margin:
                at = "" if theta is None else f" {math.degrees(theta):g} deg"
                raise ValueError(f"{what}{at} puts {spec.name} at y = {y:.4g} m, outside its "
                                 f"stroke {spec.y_min:.4g}-{spec.y_max:.4g} m (0.5 % inside "
                                 "the ends)")


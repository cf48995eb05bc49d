"""How a model declares its cylinders, and the cylinders it declares.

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
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from mjflex import names
from mjflex._text import suggest
from mjflex.errors import ParameterError
from mjflex.hydraulics import CylinderGeometry
from mjflex.params import HydraulicParams, ParamError, Params

__all__ = ["ModelError", "CylinderSpec", "load_mjcf", "declared_cylinders", "CYLINDER_PREFIX",
           "is_cylinder"]

CYLINDER_PREFIX = "cyl_"
_NOT_PER_CYLINDER = ("theta_min", "theta_max")  # the stroke is the tendon's or joint's range
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


class ModelError(ParameterError):
    """A model the layer cannot run, or a malformed cylinder declaration (one line: what, where,
    and how to fix it)."""


@dataclass(frozen=True)
class CylinderSpec:
    """One declared cylinder, resolved: its actuator, transmission, stroke and parameters."""

    name: str  # the actuator's name, ``cyl_<name>`` (the single boom's: ``cylinder``)
    actuator: int
    transmission: str  # "tendon" | "joint"
    target: str  # the tendon's or the slide joint's name
    y_min: float
    y_max: float
    overrides: dict[str, Any]  # what the model declares, by field name
    hydraulics: HydraulicParams  # the plant's with the overrides
    geometry: CylinderGeometry  # the stroke (and on the single boom its mounting, Eq. 8)


def _stroke_geometry(y_min: float, y_max: float) -> CylinderGeometry:
    """A model's stroke as a :class:`CylinderGeometry` (the mounting is the model's own: l0 =
    l1 = alpha = 0 are unused)."""
    return CylinderGeometry(0.0, 0.0, 0.0, y_min, y_max)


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


def is_cylinder(name: str) -> bool:
    """Whether an actuator of this name is a cylinder: ``cyl_<name>``, or the single boom's
    ``cylinder`` (DESIGN: its names stay, beside the convention)."""
    return name.startswith(CYLINDER_PREFIX) or name == names.CYLINDER


def declared_cylinders(model: mujoco.MjModel, params: Params) -> list[CylinderSpec]:
    """The model's cylinders in actuator order, each checked against the convention of the
    module docstring, their hydraulics ``params``' with the model's declarations; raises
    :class:`ModelError` naming the first problem. The single boom's ``cylinder`` without a
    range gets its stroke and mounting from ``params`` (``theta_min``, ``theta_max``, ``l0``,
    ``l1``, ``alpha``: Eq. 8)."""
    hydraulics = params.hydraulics
    names_ = [_name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    cyl_ids = [i for i, n in enumerate(names_) if is_cylinder(n)]
    if not cyl_ids:
        raise ModelError("the model declares no cylinder: a general actuator named "
                         "cyl_<name> on a tendon or slide joint (models/README.md)")
    custom = _custom(model)
    known = {names_[i] for i in cyl_ids}
    for key in custom:
        cyl, sep, field = key.partition("/")
        if not sep or not field:
            raise ModelError(f"{key}: a cylinder parameter is named cyl_<name>/<parameter>")
        if cyl not in known:
            raise ModelError(f"{key} names no cylinder (the model's: {', '.join(sorted(known))})")
    specs = []
    for a in cyl_ids:
        name = names_[a]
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
        geometry = _stroke_geometry(float(lo), float(hi))
        if name == names.CYLINDER and not hi > lo:  # the single boom: Eq. 8 on its params
            geometry = CylinderGeometry.from_params(params.boom, hydraulics)
            lo, hi = geometry.y_min, geometry.y_max
        if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
            raise ModelError(f"cylinder {name}: {where} needs its stroke as range=\"y_min "
                             f"y_max\" (limited=\"false\"), got {lo:g} {hi:g}")
        overrides = {k.partition("/")[2]: _override(k, *v) for k, v in custom.items()
                     if k.partition("/")[0] == name}
        try:
            hyd = dataclasses.replace(hydraulics, **overrides)
        except ParamError as exc:
            raise ModelError(f"cylinder {name}: {exc}") from None
        specs.append(CylinderSpec(name, a, kind, tname, float(lo), float(hi), overrides, hyd,
                                  geometry))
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


def _has(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> bool:
    return mujoco.mj_name2id(model, kind, name) >= 0

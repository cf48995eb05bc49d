"""What the MuJoCo plant needs of MuJoCo before it has a model: the model compiled from its
source (the single boom generated from its parameters, or any MJCF), whether it is the single
boom's chain, and MuJoCo's warnings kept off the terminal."""

from __future__ import annotations

import copy
import threading
from pathlib import Path

import mujoco

from mjflex import names
from mjflex.mjcf import ChainTuning, tune_chain
from mjflex.params import Params
from mjflex.plants.cylinders import ModelError

__all__ = ["mujoco_warnings", "capture_mujoco_warnings", "compile_model", "is_chain", "has"]

MUJOCO_WARNINGS: list[str] = []  # MuJoCo's warning texts, kept here instead of stdout and
# MUJOCO_LOG.TXT; a plant's divergence check names the latest. The sink is installed once and
# holds nothing of any plant.
LATEST = threading.local()  # the newest warning raised on this thread (runs go on threads)


def _sink(text: str) -> None:
    MUJOCO_WARNINGS.append(text)
    LATEST.text = text


def capture_mujoco_warnings() -> None:
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_sink)


def mujoco_warnings() -> list[str]:
    """The MuJoCo warnings captured in this process (newest last)."""
    return MUJOCO_WARNINGS



def has(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> bool:
    return mujoco.mj_name2id(model, kind, name) >= 0


def compile_model(model: str | Path | mujoco.MjModel | None, params: Params,
                  ) -> tuple[mujoco.MjSpec | None, mujoco.MjModel, str | None, ChainTuning | None]:
    """(spec or None, the compiled model, its source's name, the chain's tuning or None)."""
    if model is None:
        tuning = tune_chain(params)
        spec = mujoco.MjSpec.from_string(tuning.xml)
        return spec, spec.compile(), None, tuning
    if isinstance(model, mujoco.MjModel):
        return None, copy.deepcopy(model), "<MjModel>", None
    path = Path(model)
    if not path.is_file():
        raise ModelError(f"model {str(path)!r}: no such file")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        return spec, spec.compile(), str(model), None
    except ValueError as exc:  # MuJoCo's parse/compile errors, several lines
        text = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        raise ModelError(f"model {str(path)!r} does not compile: {text}") from None


def is_chain(model: mujoco.MjModel, links: int) -> bool:
    """Whether ``model`` is the single boom's chain of ``links`` links (its MJCF names)."""
    joints = [names.ROOT_JOINT] + [names.flex_joint(i) for i in range(1, links + 1)]
    bodies = [names.ROOT_BODY, names.PAYLOAD_BODY] + [names.segment_body(i)
                                                      for i in range(1, links + 1)]
    return (all(has(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints)
            and all(has(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies)
            and model.njnt == links + 1)



"""The MJCF names the plants, tests and tools rely on (DESIGN, "Plant and actuator layer").

The generator (:mod:`mjflex.mjcf`) writes them and the plants resolve them once
(:class:`mjflex.plants.mujoco_plant.ChainIndex`); nothing else spells them.
"""

from __future__ import annotations

__all__ = ["ROOT_JOINT", "ROOT_BODY", "PAYLOAD_BODY", "CYL_BASE_SITE", "CYL_PIN_SITE",
           "CYLINDER", "TIP_SITE", "flex_joint", "segment_body"]

ROOT_JOINT = "theta"  # root hinge: the boom angle
ROOT_BODY = "root"  # the rigid root segment [0, h/2]
PAYLOAD_BODY = "payload"
TIP_SITE = "tip"
CYL_BASE_SITE = "cyl_base"
CYL_PIN_SITE = "cyl_pin"
CYLINDER = "cylinder"  # the cylinder tendon and its force actuator


def flex_joint(i: int) -> str:
    """Elastic hinge ``i`` (1 = next to the root, N = next to the tip)."""
    return f"flex_{i}"


def segment_body(i: int) -> str:
    """Rigid segment ``i`` of the chain, after hinge ``flex_i``."""
    return f"seg_{i}"

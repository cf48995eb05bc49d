"""The Hencky chain of :mod:`mjflex.chain_tuning` in its own linearised model (straight chain,
root clamped or on its hinge, small hinge angles; see there): the hinge positions, the mass
matrix (the rigid segments' exact kinetic energy and the tip mass), the clamped and hinged
frequencies and the static tip sag of given hinge scales; and the same read off a compiled
MuJoCo chain (:mod:`mjflex.mjcf` builds it), which checks the model against MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np

from mjflex.params import BoomParams

__all__ = ["SAG_ANGLE", "hinge_positions", "chain_mass_matrix", "chain_frequencies",
           "chain_hinged_frequencies", "chain_static_tip_sag", "set_hinge_stiffness",
           "mujoco_chain_frequencies", "mujoco_static_tip_sag"]

SAG_ANGLE = math.radians(30.0)  # rad: the paper's start angle


def _linalg():
    """scipy.linalg, imported when a fit or a check needs it (~0.1 s), not by every plant built."""
    from scipy import linalg

    return linalg


def hinge_positions(boom: BoomParams) -> np.ndarray:
    """Hinge positions x_j = (j − ½) h of the ``boom.links``-link chain [m]."""
    h = boom.length / boom.links
    return (np.arange(boom.links) + 0.5) * h


def _payload(boom: BoomParams, payload: float | None) -> float:
    return boom.payload if payload is None else float(payload)


def chain_mass_matrix(boom: BoomParams, payload: float | None = None,
                      hub: bool = False) -> np.ndarray:
    """Mass matrix of the straight chain in its hinge angles [kg·m²].

    M_ij = ∫ (x − x_i)₊ (x − x_j)₊ dm over the uniform boom (rigid segments: u is linear on each)
    plus m_p (l − x_i)(l − x_j) for the tip mass. With ``hub`` the root angle θ comes first,
    as a hinge at x = 0 (MuJoCo's dof order: ``theta``, ``flex_1`` .. ``flex_N``).

    Parameters
    ----------
    boom : BoomParams
        Length [m], mass [kg], links, payload [kg].
    payload : float, optional
        Tip mass [kg], overriding ``boom.payload``.
    hub : bool
        Include the root angle as the first coordinate.
    """
    length = boom.length
    mu = boom.mass / length
    mp = _payload(boom, payload)
    x = hinge_positions(boom)
    if hub:
        x = np.concatenate([[0.0], x])
    xi, xj = x[:, None], x[None, :]
    a = np.maximum(xi, xj)

    def prim(s: np.ndarray | float) -> np.ndarray:
        return s**3 / 3.0 - (xi + xj) * s**2 / 2.0 + xi * xj * s

    return mu * (prim(length) - prim(a)) + mp * (length - xi) * (length - xj)


def _stiffness(boom: BoomParams, scales: np.ndarray) -> np.ndarray:
    scales = np.asarray(scales, dtype=float)
    if scales.shape != (boom.links,) or not np.all(scales > 0.0):
        raise ValueError(f"scales must be {boom.links} positive numbers, got {scales!r}")
    return scales * boom.EI / (boom.length / boom.links)


def chain_frequencies(boom: BoomParams, scales: np.ndarray, n_modes: int = 3,
                      payload: float | None = None) -> np.ndarray:
    """Lowest ``n_modes`` frequencies [rad/s] of the root-clamped chain with hinge stiffness
    ``scales`` · EI / h (``scales``: (N,), root to tip)."""
    k = _stiffness(boom, scales)
    m = chain_mass_matrix(boom, payload)
    n = k.size
    mu = _linalg().eigh(m, np.diag(k), subset_by_index=[n - n_modes, n - 1], eigvals_only=True)
    return 1.0 / np.sqrt(mu[::-1])


def chain_hinged_frequencies(boom: BoomParams, scales: np.ndarray, n_modes: int = 3,
                             payload: float | None = None,
                             root_stiffness: float = 0.0) -> np.ndarray:
    """Lowest ``n_modes`` elastic frequencies [rad/s] of the chain on its root hinge (the
    ``theta`` dof with a spring ``root_stiffness`` [N·m/rad]; 0: free, the rigid rotation at
    ω = 0 left out), as :func:`mjflex.fe.hinged_frequencies` for the beam."""
    k = np.concatenate([[float(root_stiffness)], _stiffness(boom, scales)])
    m = chain_mass_matrix(boom, payload, hub=True)
    skip = 1 if root_stiffness == 0.0 else 0
    shift = boom.EI / (boom.mass * boom.length**3)  # K + σM > 0 with the rigid mode in
    n = k.size
    mu = _linalg().eigh(m, np.diag(k) + shift * m, eigvals_only=True,
                     subset_by_index=[n - n_modes - skip, n - 1])
    lam = 1.0 / mu[::-1] - shift
    return np.sqrt(np.clip(lam[skip:], 0.0, None))


def _axial_stiffness(boom: BoomParams, payload: float) -> np.ndarray:
    """Geometric stiffness per unit axial acceleration [kg·m]: Tᵀ diag(W) T, T q = ψ (the
    segments' absolute angles), W_k = ∫_segment k (mass outboard of x) dx."""
    length = boom.length
    mu = boom.mass / length
    x = hinge_positions(boom)
    ends = np.append(x[1:], length)
    seg = ends - x
    w = mu * seg**2 / 2.0 + seg * (mu * (length - ends) + payload)
    t = np.tril(np.ones((x.size, x.size)))
    return t.T @ np.diag(w) @ t


def chain_static_tip_sag(boom: BoomParams, scales: np.ndarray, theta: float = SAG_ANGLE,
                         payload: float | None = None, axial_load: bool = True) -> float:
    """Static tip deflection [m] normal to the root segment of the chain clamped at ``theta``
    under gravity (negative: sagging), linearised in the hinge angles.

    (K − g sinθ K_g) q = −g cosθ f, f_j = ∫ (x − x_j)₊ dm + m_p (l − x_j), tip = Σ q_j (l − x_j);
    ``axial_load=False`` drops K_g (the axial weight's P-delta effect).
    """
    mp = _payload(boom, payload)
    k = np.diag(_stiffness(boom, scales))
    x = hinge_positions(boom)
    lever = boom.length - x
    mu = boom.mass / boom.length
    f = mu * lever**2 / 2.0 + mp * lever
    if axial_load:
        k = k - boom.gravity * math.sin(theta) * _axial_stiffness(boom, mp)
    q = _linalg().solve(k, -boom.gravity * math.cos(theta) * f, assume_a="sym")
    return float(q @ lever)


# --- on a compiled MuJoCo chain (checks; mjflex.mjcf builds the model) ------------------------

def set_hinge_stiffness(model, boom: BoomParams, scales: np.ndarray) -> None:
    """Set ``flex_1`` .. ``flex_N`` of a compiled chain to ``scales`` · EI / h (in place)."""
    k = _stiffness(boom, scales)
    for j in range(boom.links):
        model.jnt_stiffness[model.joint(f"flex_{j + 1}").id] = k[j]


def _flex_dofs(model, links: int) -> np.ndarray:
    return np.array([model.jnt_dofadr[model.joint(f"flex_{j}").id] for j in range(1, links + 1)])


def mujoco_chain_frequencies(model, links: int, n_modes: int = 3) -> np.ndarray:
    """Lowest frequencies [rad/s] of a compiled chain, root clamped: K v = ω² M v with M from
    ``mj_fullM`` at qpos = 0 (the ``flex_*`` rows) and K from ``jnt_stiffness``."""
    import mujoco

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dofs = _flex_dofs(model, links)
    k = np.array([model.jnt_stiffness[model.dof_jntid[d]] for d in dofs])
    w2 = _linalg().eigh(np.diag(k), full[np.ix_(dofs, dofs)], eigvals_only=True,
                     subset_by_index=[0, n_modes - 1])
    return np.sqrt(w2)


def mujoco_static_tip_sag(model, links: int, theta: float) -> tuple[float, float]:
    """Static sag of a compiled chain held at ``theta`` by a torque on the ``theta`` joint.

    Fixed point of k_j q_j = −(gravity force)_j with ``theta`` at its value (MuJoCo's full
    nonlinear kinematics, converged to 1e-15 rad); the holding torque is the bias force on
    ``theta``. Returns (tip deflection normal to the root segment [m], holding torque [N·m]),
    the deflection from the world positions of the ``payload`` body and the ``root`` frame.
    """
    import mujoco

    data = mujoco.MjData(model)
    dofs = _flex_dofs(model, links)
    qadr = np.array([model.jnt_qposadr[model.joint(f"flex_{j}").id] for j in range(1, links + 1)])
    k = np.array([model.jnt_stiffness[model.joint(f"flex_{j}").id] for j in range(1, links + 1)])
    th = model.joint("theta")
    data.qpos[:] = 0.0
    data.qpos[model.jnt_qposadr[th.id]] = theta
    for _ in range(100):
        mujoco.mj_forward(model, data)
        new = -data.qfrc_bias[dofs] / k
        delta = np.max(np.abs(new - data.qpos[qadr]))
        data.qpos[qadr] = new
        if delta < 1e-15:
            break
    mujoco.mj_forward(model, data)
    root = model.body("root").id
    tip = data.xpos[model.body("payload").id] - data.xpos[root]
    normal = data.xmat[root].reshape(3, 3)[:, 2]  # the root frame's z: the boom's upward normal
    return float(tip @ normal), float(data.qfrc_bias[model.jnt_dofadr[th.id]])

"""The single boom of :mod:`mjflex.fe` (see there for the model, gravity and the sign
conventions) under its two boundary conditions: the root clamped (modes, static sag under
gravity) and the root on a hinge driven by a hub torque (the linearised model, its frequencies,
the exact transient of a hub torque).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from mjflex.fe.elements import DEFAULT_ELEMENTS, _eig, beam_matrices
from mjflex.params import BoomParams

__all__ = ["HubModel", "HubTorqueResponse", "clamped_free_modes", "clamped_free_frequencies",
           "static_sag", "static_tip_sag", "hub_model", "hinged_frequencies",
           "hub_torque_response"]


# --- clamped root -------------------------------------------------------------------------------

def clamped_free_modes(boom: BoomParams, n_modes: int = 3, n_elements: int = DEFAULT_ELEMENTS,
                       payload: float | None = None,
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Natural frequencies and mode shapes of the boom clamped at the root.

    Parameters
    ----------
    boom : BoomParams
        The boom (length [m], mass [kg], EI [N·m²], payload [kg]).
    n_modes : int
        Number of modes, lowest first.
    n_elements : int
        Number of Hermite-cubic elements.
    payload : float, optional
        Tip mass [kg], overriding ``boom.payload``.

    Returns
    -------
    omega : ndarray, shape (n_modes,)
        Natural frequencies [rad/s] (upper bounds of the exact ones).
    nodes : ndarray, shape (n_elements + 1,)
        Node positions [m].
    shapes : ndarray, shape (n_modes, 2 (n_elements + 1))
        Nodal (w, w') of each mode, scaled to a tip deflection of 1 (root dofs are 0); pass a
        row to :func:`~mjflex.fe.elements.interpolate` to evaluate it anywhere.
    """
    mats = beam_matrices(boom, n_elements, payload)
    nd = mats.stiffness.shape[0]
    if not 1 <= n_modes <= nd - 2:
        raise ValueError(f"n_modes must be between 1 and {nd - 2}, got {n_modes}")
    free = slice(2, nd)
    w2, vecs = _eig(mats.stiffness[free, free], mats.mass[free, free], 0.0, n_modes)
    shapes = np.zeros((n_modes, nd))
    shapes[:, 2:] = vecs.T
    shapes /= shapes[:, -2:-1]
    return np.sqrt(w2), mats.nodes, shapes


def clamped_free_frequencies(boom: BoomParams, n_modes: int = 3,
                             n_elements: int = DEFAULT_ELEMENTS,
                             payload: float | None = None) -> np.ndarray:
    """The first ``n_modes`` natural frequencies [rad/s] of the root-clamped boom with its tip
    payload (see :func:`clamped_free_modes` for the parameters)."""
    return clamped_free_modes(boom, n_modes, n_elements, payload)[0]


def static_sag(boom: BoomParams, theta: float, n_elements: int = DEFAULT_ELEMENTS,
               payload: float | None = None, axial_load: bool = True,
               ) -> tuple[np.ndarray, np.ndarray]:
    """Static deflection under gravity of the boom clamped at the root at angle ``theta``.

    Parameters
    ----------
    boom : BoomParams
        The boom; ``boom.gravity`` [m/s²] along −Y.
    theta : float
        Angle of the clamped root tangent above the horizontal [rad].
    n_elements : int
        Number of Hermite-cubic elements.
    payload : float, optional
        Tip mass [kg], overriding ``boom.payload``.
    axial_load : bool
        Include the geometric stiffness of the axial weight component g sinθ (compression for
        0 < θ < π: a slightly larger sag). ``False`` gives the linear beam theory of
        P l³/(3EI) + w l⁴/(8EI).

    Returns
    -------
    nodes : ndarray, shape (n_elements + 1,)
        Node positions [m].
    dofs : ndarray, shape (2 (n_elements + 1),)
        Nodal (w [m], w' [-]) normal to the root tangent (negative: below it).
    """
    mats = beam_matrices(boom, n_elements, payload)
    g = boom.gravity
    k = mats.stiffness.copy()
    if axial_load:
        k -= g * math.sin(theta) * mats.geometric  # compression softens
    load = -g * math.cos(theta) * mats.mass_load
    dofs = np.zeros_like(load)
    try:
        dofs[2:] = linalg.solve(k[2:, 2:], load[2:], assume_a="sym")
    except linalg.LinAlgError:  # pragma: no cover - only past the buckling load
        raise ValueError("the boom buckles under its own weight at this angle") from None
    return mats.nodes, dofs


def static_tip_sag(boom: BoomParams, theta: float, n_elements: int = DEFAULT_ELEMENTS,
                   payload: float | None = None, axial_load: bool = True) -> float:
    """Tip deflection [m] normal to the root tangent of the boom clamped at angle ``theta``
    under gravity (negative: the tip sags). Parameters as :func:`static_sag`.

    Without the axial load this is −g cosθ (m_p l³/(3EI) + (m/l) l⁴/(8EI)) to round-off.
    """
    return float(static_sag(boom, theta, n_elements, payload, axial_load)[1][-2])


# --- hinged root driven by a hub torque ------------------------------------------------------

@dataclass(frozen=True)
class HubModel:
    """The boom on a root hinge, linearised about rest at ``theta0``.

    Coordinates x = [δθ, w_1, w'_1, ..., w_n, w'_n] (the root tangent's rotation from θ0 and
    the nodal deflections from it); ``mass`` ẍ + ``stiffness`` x = e_θ T_extra (the torque
    beyond the static holding torque).
    """

    theta0: float  # [rad]
    nodes: np.ndarray  # (n + 1,) [m]
    mass: np.ndarray  # (1 + 2n, 1 + 2n)
    stiffness: np.ndarray  # (1 + 2n, 1 + 2n), gravity terms included when on
    rotary_inertia: float  # J about the hinge incl. the hub inertia [kg·m²]
    holding_torque: float  # static hub torque at theta0 [N·m] (0 without gravity)
    static_dofs: np.ndarray  # (2 (n + 1),) static sag at theta0 (zeros without gravity)


def hub_model(boom: BoomParams, theta0: float = 0.0, n_elements: int = DEFAULT_ELEMENTS,
              payload: float | None = None, gravity: bool = False,
              hub_inertia: float = 0.0, root_stiffness: float = 0.0) -> HubModel:
    """Assemble the hinged boom driven by a hub torque (rigid rotation + elastic dofs).

    Parameters
    ----------
    boom : BoomParams
        The boom (length [m], mass [kg], EI [N·m²], payload [kg], gravity [m/s²]).
    theta0 : float
        Angle [rad] about which the model is linearised.
    n_elements : int
        Number of Hermite-cubic elements.
    payload : float, optional
        Tip mass [kg], overriding ``boom.payload``.
    gravity : bool
        Include gravity: the boom starts in its static sag at θ0, held by the holding torque;
        the linearisation adds −g sinθ0 S on δθ, the coupling −g sinθ0 ∫N dm between δθ and w,
        and the geometric stiffness of the axial weight. Off: the motion is that of a boom in a
        horizontal plane.
    hub_inertia : float
        Extra rotary inertia on the hinge [kg·m²] (the chain has none).
    root_stiffness : float
        A rotational spring on the hinge [N·m/rad] (0: a free hinge; e.g. the oil columns of a
        cylinder holding the boom, between the free hinge and the clamp).

    Returns
    -------
    HubModel
    """
    if not (math.isfinite(hub_inertia) and hub_inertia >= 0.0):
        raise ValueError(f"hub_inertia must be finite and >= 0 kg·m², got {hub_inertia}")
    if not (math.isfinite(root_stiffness) and root_stiffness >= 0.0):
        raise ValueError(f"root_stiffness must be finite and >= 0 N·m/rad, got {root_stiffness}")
    mats = beam_matrices(boom, n_elements, payload)
    free = slice(2, mats.stiffness.shape[0])
    ne = mats.stiffness.shape[0] - 2
    j = mats.rotary_inertia + hub_inertia
    mass = np.zeros((ne + 1, ne + 1))
    mass[0, 0] = j
    mass[0, 1:] = mass[1:, 0] = mats.mass_moment[free]
    mass[1:, 1:] = mats.mass[free, free]
    stiff = np.zeros_like(mass)
    stiff[1:, 1:] = mats.stiffness[free, free]
    stiff[0, 0] = root_stiffness
    hold = 0.0
    static = np.zeros(ne + 2)
    if gravity:
        g, s, c = boom.gravity, math.sin(theta0), math.cos(theta0)
        stiff[0, 0] -= g * s * mats.first_moment
        stiff[0, 1:] = stiff[1:, 0] = -g * s * mats.mass_load[free]
        stiff[1:, 1:] -= g * s * mats.geometric[free, free]
        _, static = static_sag(boom, theta0, n_elements, payload, axial_load=True)
        # weight moment about the hinge: g ∫ (x cosθ − w sinθ) dm (the sag lengthens the arm)
        hold = g * c * mats.first_moment - g * s * float(mats.mass_load @ static)
    return HubModel(theta0=float(theta0), nodes=mats.nodes, mass=mass, stiffness=stiff,
                    rotary_inertia=j, holding_torque=hold, static_dofs=static)


def hinged_frequencies(boom: BoomParams, n_modes: int = 3, n_elements: int = DEFAULT_ELEMENTS,
                       payload: float | None = None, root_stiffness: float = 0.0,
                       hub_inertia: float = 0.0) -> np.ndarray:
    """Elastic natural frequencies [rad/s] of the boom on its root hinge (gravity off).

    With ``root_stiffness`` = 0 the hinge is free (the pinned-free beam with a tip mass; the
    rigid rotation at ω = 0 is left out), with a spring the lowest ``n_modes`` are returned.
    Parameters as :func:`hub_model`.
    """
    model = hub_model(boom, 0.0, n_elements, payload, False, hub_inertia, root_stiffness)
    skip = 1 if root_stiffness == 0.0 else 0
    lam, _ = _eig(model.stiffness, model.mass,
                  boom.EI / (boom.mass * boom.length**3), n_modes + skip)
    return np.sqrt(np.clip(lam[skip:], 0.0, None))


@dataclass(frozen=True)
class HubTorqueResponse:
    """Response of the hinged boom to a hub torque, on the requested time grid."""

    t: np.ndarray  # [s]
    theta: np.ndarray  # root tangent angle [rad]
    tip_deflection: np.ndarray  # tip offset normal to the root tangent [m] (incl. static sag)
    mean_rotation: np.ndarray  # ∫ x u dm / J [rad]: the inertia-weighted rotation from θ0
    torque: np.ndarray  # the extra hub torque on the grid [N·m]
    omega: np.ndarray  # √ of the model's eigenvalues [rad/s] (imaginary: unstable, 0: rigid)


def hub_torque_response(boom: BoomParams, torque: float | Callable[[float], float],
                        t: np.ndarray, *, theta0: float = 0.0,
                        n_elements: int = DEFAULT_ELEMENTS, payload: float | None = None,
                        gravity: bool = False, damping_ratio: float = 0.0,
                        hub_inertia: float = 0.0, root_stiffness: float = 0.0,
                        ) -> HubTorqueResponse:
    """Transient of the hinged boom, at rest at ``theta0``, under a hub torque.

    The linear model of :func:`hub_model` is solved exactly in modal coordinates: each mode's
    second-order equation is stepped with the matrix exponential of its state augmented by the
    torque and the torque's slope, so the result is exact (to round-off) for a torque that is
    linear between the grid points; a constant ``torque`` is a step applied at t = 0.

    Parameters
    ----------
    boom : BoomParams
        The boom (length [m], mass [kg], EI [N·m²], payload [kg], gravity [m/s²]).
    torque : float or callable
        Hub torque beyond the holding torque [N·m]: a number (a step at t = 0, held) or a
        function of time [s] evaluated on the grid and taken as linear between its points.
    t : array_like
        Increasing output times [s], starting at 0.
    theta0 : float
        Initial angle [rad] (and the linearisation point).
    n_elements : int
        Number of Hermite-cubic elements.
    payload : float, optional
        Tip mass [kg], overriding ``boom.payload``.
    gravity : bool
        See :func:`hub_model`.
    damping_ratio : float
        Modal damping ratio ζ of every elastic mode (the rigid mode is left undamped).
    hub_inertia : float
        Extra rotary inertia on the hinge [kg·m²].
    root_stiffness : float
        Rotational spring on the hinge [N·m/rad] (see :func:`hub_model`).

    Returns
    -------
    HubTorqueResponse
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 1 or t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
        raise ValueError("t must be a 1-D increasing grid starting at 0")
    if not (math.isfinite(damping_ratio) and 0.0 <= damping_ratio < 1.0):
        raise ValueError(f"damping_ratio must be in [0, 1), got {damping_ratio}")
    model = hub_model(boom, theta0, n_elements, payload, gravity, hub_inertia, root_stiffness)
    if callable(torque):
        tq = np.array([float(torque(float(ti))) for ti in t])
    else:
        tq = np.full(t.size, float(torque))
    if not np.all(np.isfinite(tq)):
        raise ValueError("torque must be finite on the whole grid")
    # shift above the most negative eigenvalue: the rigid mode's (0, or −g sinθ S / J with
    # gravity); the propagator handles any sign, so nothing is clipped
    shift = boom.EI / (boom.mass * boom.length**3) + 2.0 * boom.gravity / boom.length
    lam, vecs = _eig(model.stiffness, model.mass, shift)  # vecsᵀ M vecs = I
    gain = vecs[0, :]  # modal force of a unit hub torque
    omega = np.sqrt(np.abs(lam)) * np.where(lam < 0.0, 1j, 1.0)
    damp = np.where(lam > 0.0, 2.0 * damping_ratio * np.sqrt(np.clip(lam, 0.0, None)), 0.0)
    nm = lam.size
    q = np.zeros((t.size, nm))
    pos = np.zeros(nm)
    vel = np.zeros(nm)
    cache: dict[float, np.ndarray] = {}
    for i in range(1, t.size):
        dt = t[i] - t[i - 1]
        key = round(dt, 15)
        phi = cache.get(key)
        if phi is None:
            phi = cache[key] = _modal_propagators(lam, damp, dt)
        f0 = tq[i - 1] * gain
        f1 = (tq[i] - tq[i - 1]) / dt * gain
        pos, vel = (phi[0, 0] * pos + phi[0, 1] * vel + phi[0, 2] * f0 + phi[0, 3] * f1,
                    phi[1, 0] * pos + phi[1, 1] * vel + phi[1, 2] * f0 + phi[1, 3] * f1)
        q[i] = pos
    x_full = q @ vecs.T  # (len(t), 1 + 2n)
    theta = model.theta0 + x_full[:, 0]
    tip = model.static_dofs[-2] + x_full[:, -2]
    mean = x_full[:, 0] + (x_full[:, 1:] @ model.mass[0, 1:]) / model.rotary_inertia
    return HubTorqueResponse(t=t, theta=theta, tip_deflection=tip, mean_rotation=mean,
                             torque=tq, omega=omega)


def _modal_propagators(lam: np.ndarray, damp: np.ndarray, dt: float) -> np.ndarray:
    """Rows q and q̇ of exp(A dt), A = [[0, 1, 0, 0], [−λ, −c, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]],
    per mode, as a (2, 4, nm) array: one step of q̈ + c q̇ + λ q = f0 + f1 τ from (q, q̇, f0, f1)."""
    out = np.empty((2, 4, lam.size))
    for i, (lm, c) in enumerate(zip(lam, damp, strict=True)):
        a = np.array([[0.0, 1.0, 0.0, 0.0], [-lm, -c, 1.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
        out[:, :, i] = linalg.expm(a * dt)[:2]
    return out

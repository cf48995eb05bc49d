"""Two beams on hinges held by rigid links, of :mod:`mjflex.fe`: a knuckle boom with its
cylinders locked (:func:`two_beam_frame_modes`, its points :class:`FramePoint`), from the
elements of :mod:`mjflex.fe.elements`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from mjflex.fe.elements import (
    DEFAULT_ELEMENTS,
    BeamMatrices,
    _check_elements,
    _eig,
    beam_matrices,
    point_shape,
)
from mjflex.params import BoomParams

__all__ = ["FramePoint", "two_beam_frame_modes"]


@dataclass(frozen=True)
class FramePoint:
    """A point of :func:`two_beam_frame_modes`' frame: on the ground (``beam`` 0; ``along``,
    ``normal`` are then world x, z [m]) or on beam 1 or 2 (``along`` the beam from its root
    hinge, ``normal`` offset along its upward normal, [m])."""

    beam: int
    along: float
    normal: float


def two_beam_frame_modes(beam1: BoomParams, beam2: BoomParams, theta: float, knuckle: float,
                         links: list[tuple[FramePoint, FramePoint]], n_modes: int = 2,
                         n_elements: int | tuple[int, int] = DEFAULT_ELEMENTS) -> np.ndarray:
    """Natural frequencies [rad/s] of two Euler-Bernoulli beams in the x-z plane: beam 1 on a
    root hinge at the origin at angle ``theta``, beam 2 on a hinge at beam 1's tip at
    ``knuckle`` relative to it, with ``beam2.payload`` at beam 2's tip; held by rigid,
    massless two-force ``links`` (pairs of :class:`FramePoint`: a locked cylinder is one).
    Linearised about the straight beams, gravity off; both beams are inextensible (as the
    chains: rigid segments), sections have no rotary inertia (Euler-Bernoulli).

    Coordinates q = [δθ, w_1, δφ, w_2]: each beam's deflection w from its rotating root
    tangent (Hermite elements, clamped in that frame), δθ the rotation of beam 1's root tangent,
    δφ that of the hinge between them. A point of beam 1 at (a, e) moves by
    u_1(a) n_1 − ψ_1(a) e t_1 (u_1 = a δθ + w_1, ψ_1 = δθ + w_1'); beam 2's root tangent turns
    by Ψ = ψ_1(l_1) + δφ and its points move by u_1(l_1) n_1 + u_2(s) n_2 − ψ_2(s) e t_2
    (u_2 = s Ψ + w_2). The kinetic energy ½ ∫ |u̇|² dm of beam 2 is then
    ½ m_2 u̇_1(l_1)² + cos φ u̇_1(l_1) ∫ u̇_2 dm + ½ ∫ u̇_2² dm (m_2 with the payload); a link
    from P to Q keeps ê · (δr_Q − δr_P) = 0. The lowest ``n_modes`` of K v = ω² M v on the
    null space of the links' rows. ``n_elements``: per beam, or one number for both.

    A link's end inside an element puts the kink of the beam's moment (the link's point force)
    inside a cubic: convergence drops to about O(h); ends at nodes keep the O(h⁴) of the
    clamped modes.
    """
    n1, n2 = (n_elements, n_elements) if np.ndim(n_elements) == 0 else n_elements
    n1, n2 = _check_elements(n1), _check_elements(n2)
    m1 = beam_matrices(beam1, n1, 0.0)
    m2 = beam_matrices(beam2, n2, None)
    nf, nf2 = 2 * n1, 2 * n2  # free dofs of each beam (root node clamped in its rotating frame)
    nq = 2 + nf + nf2
    i_phi = 1 + nf
    sel1 = np.zeros((1 + nf, nq))
    sel1[np.arange(1 + nf), np.arange(1 + nf)] = 1.0
    l1 = beam1.length

    def rows1(a: float) -> tuple[np.ndarray, np.ndarray]:
        """(u_1(a), ψ_1(a)) as rows on q."""
        w, slope = point_shape(m1.nodes, a)
        u = np.zeros(nq)
        psi = np.zeros(nq)
        u[0], psi[0] = a, 1.0
        u[1:1 + nf], psi[1:1 + nf] = w[2:], slope[2:]
        return u, psi

    u_tip, psi_tip = rows1(l1)
    big_psi = psi_tip.copy()
    big_psi[i_phi] = 1.0
    sel2 = np.zeros((1 + nf2, nq))
    sel2[0] = big_psi
    sel2[np.arange(1, 1 + nf2), i_phi + 1 + np.arange(nf2)] = 1.0

    def rows2(s: float) -> tuple[np.ndarray, np.ndarray]:
        w, slope = point_shape(m2.nodes, s)
        u = s * big_psi
        psi = big_psi.copy()
        u[i_phi + 1:] += w[2:]
        psi[i_phi + 1:] += slope[2:]
        return u, psi

    def hub(mats: BeamMatrices) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        size = mats.mass.shape[0] - 1
        mass = np.zeros((size, size))
        mass[0, 0] = mats.rotary_inertia
        mass[0, 1:] = mass[1:, 0] = mats.mass_moment[2:]
        mass[1:, 1:] = mats.mass[2:, 2:]
        stiff = np.zeros_like(mass)
        stiff[1:, 1:] = mats.stiffness[2:, 2:]
        first = np.concatenate([[mats.first_moment], mats.mass_load[2:]])
        return mass, stiff, first

    hm1, hk1, _ = hub(m1)
    hm2, hk2, f2 = hub(m2)
    m_2 = beam2.mass + beam2.payload
    coupling = np.outer(u_tip, f2 @ sel2)
    mass = (sel1.T @ hm1 @ sel1 + sel2.T @ hm2 @ sel2 + m_2 * np.outer(u_tip, u_tip)
            + math.cos(knuckle) * (coupling + coupling.T))
    stiff = sel1.T @ hk1 @ sel1 + sel2.T @ hk2 @ sel2

    t1 = np.array([math.cos(theta), math.sin(theta)])
    n1 = np.array([-t1[1], t1[0]])
    t2 = np.array([math.cos(theta + knuckle), math.sin(theta + knuckle)])
    n2 = np.array([-t2[1], t2[0]])

    def place(p: FramePoint) -> tuple[np.ndarray, np.ndarray]:
        """World position (2,) and displacement rows (2, nq) of ``p``."""
        if p.beam == 0:
            return np.array([p.along, p.normal]), np.zeros((2, nq))
        if p.beam == 1:
            u, psi = rows1(p.along)
            return (p.along * t1 + p.normal * n1,
                    np.outer(n1, u) - p.normal * np.outer(t1, psi))
        if p.beam == 2:
            u, psi = rows2(p.along)
            return (l1 * t1 + p.along * t2 + p.normal * n2,
                    np.outer(n1, u_tip) + np.outer(n2, u) - p.normal * np.outer(t2, psi))
        raise ValueError(f"FramePoint.beam must be 0, 1 or 2, got {p.beam}")

    rows = []
    for p, q in links:
        rp, dp = place(p)
        rq, dq = place(q)
        e = (rq - rp) / np.linalg.norm(rq - rp)
        rows.append(e @ (dq - dp))
    basis = linalg.null_space(np.array(rows)) if rows else np.eye(nq)
    k_r = basis.T @ stiff @ basis
    m_r = basis.T @ mass @ basis
    shift = min(b.EI / (b.mass * b.length**3) for b in (beam1, beam2))
    lam, _ = _eig(k_r, m_r, shift, n_modes)
    return np.sqrt(np.clip(lam, 0.0, None))

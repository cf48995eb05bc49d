"""The finite elements of :mod:`mjflex.fe` (see there for the model): Hermite-cubic shape
functions on a uniform Euler-Bernoulli beam, the free-free matrices of the boom with its tip
payload assembled by 4-point Gauss quadrature (:func:`beam_matrices`), the interpolation of nodal
(w, w') values (:func:`interpolate`, :func:`point_shape`), and the shifted generalised
eigen-solver the beam and the frame models share (``_eig``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from mjflex.params import BoomParams

__all__ = ["DEFAULT_ELEMENTS", "BeamMatrices", "beam_matrices", "interpolate", "point_shape"]

DEFAULT_ELEMENTS = 40  # modes 1-3 within 1.1e-6 of the exact beam (tests/test_fe.py)

# 4-point Gauss-Legendre on [0, 1]: exact for polynomials of degree <= 7
_GX, _GW = np.polynomial.legendre.leggauss(4)
_GX = 0.5 * (_GX + 1.0)
_GW = 0.5 * _GW


def _hermite(xi: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hermite cubic shape functions on an element of length ``h`` at local ξ ∈ [0, 1].

    Returns N, dN/dx, d²N/dx², each (len(ξ), 4), dofs ordered (w_a, w'_a, w_b, w'_b).
    """
    xi = np.asarray(xi, dtype=float)
    n = np.stack([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, h * (-xi**2 + xi**3)], axis=-1)
    d1 = np.stack([-6 * xi + 6 * xi**2, h * (1 - 4 * xi + 3 * xi**2),
                   6 * xi - 6 * xi**2, h * (-2 * xi + 3 * xi**2)], axis=-1) / h
    d2 = np.stack([-6 + 12 * xi, h * (-4 + 6 * xi), 6 - 12 * xi, h * (-2 + 6 * xi)],
                  axis=-1) / h**2
    return n, d1, d2


@dataclass(frozen=True)
class BeamMatrices:
    """Assembled matrices of the free-free beam on all 2 (n_elements + 1) nodal dofs.

    Dof 2i is w at node i (x = i h), dof 2i + 1 is w' there. The payload is included in
    ``mass`` (on the tip's w) and in ``mass_load``.
    """

    nodes: np.ndarray  # (n + 1,) node positions [m]
    stiffness: np.ndarray  # ∫ EI N''ᵀN'' dx [N/m, N, N·m]
    mass: np.ndarray  # ∫ μ NᵀN dx + m_p at the tip [kg, kg·m, kg·m²]
    mass_load: np.ndarray  # ∫ μ N dx + m_p e_tip: the nodal load of a unit acceleration [kg, kg·m]
    mass_moment: np.ndarray  # ∫ μ x N dx + m_p l e_tip: coupling to a rigid rotation [kg·m, kg·m²]
    geometric: np.ndarray  # ∫ M_out(x) N'ᵀN' dx, M_out = mass outboard of x [kg·m]
    rotary_inertia: float  # J = ∫ x² dm = m l²/3 + m_p l² [kg·m²]
    first_moment: float  # S = ∫ x dm = m l/2 + m_p l [kg·m]


def _payload(boom: BoomParams, payload: float | None) -> float:
    mp = boom.payload if payload is None else float(payload)
    if not (math.isfinite(mp) and mp >= 0.0):
        raise ValueError(f"payload must be finite and >= 0 kg, got {payload}")
    return mp


def _check_elements(n_elements: int) -> int:
    if isinstance(n_elements, bool) or not isinstance(n_elements, (int, np.integer)) \
            or n_elements < 1:
        raise ValueError(f"n_elements must be an integer >= 1, got {n_elements!r}")
    return int(n_elements)


def beam_matrices(boom: BoomParams, n_elements: int = DEFAULT_ELEMENTS,
                  payload: float | None = None) -> BeamMatrices:
    """Assemble the Hermite-cubic matrices of the uniform boom with its tip payload.

    Parameters
    ----------
    boom : BoomParams
        Length [m], mass [kg] and EI [N·m²] of the boom (uniform); ``boom.payload`` [kg] unless
        ``payload`` is given.
    n_elements : int
        Number of equal elements.
    payload : float, optional
        Tip mass [kg], overriding ``boom.payload``.

    Returns
    -------
    BeamMatrices
        Free-free matrices on all nodal dofs; boundary conditions are applied by the callers.
    """
    n = _check_elements(n_elements)
    mp = _payload(boom, payload)
    length, mass, ei = boom.length, boom.mass, boom.EI
    h = length / n
    mu = mass / length
    nd = 2 * (n + 1)
    k = np.zeros((nd, nd))
    m = np.zeros((nd, nd))
    kg = np.zeros((nd, nd))
    f = np.zeros(nd)
    fx = np.zeros(nd)
    sh, sd1, sd2 = _hermite(_GX, h)
    for e in range(n):
        dofs = slice(2 * e, 2 * e + 4)
        x = (e + _GX) * h
        wts = _GW * h
        outboard = mu * (length - x) + mp
        k[dofs, dofs] += ei * np.einsum("q,qi,qj->ij", wts, sd2, sd2)
        m[dofs, dofs] += mu * np.einsum("q,qi,qj->ij", wts, sh, sh)
        kg[dofs, dofs] += np.einsum("q,qi,qj->ij", wts * outboard, sd1, sd1)
        f[dofs] += mu * wts @ sh
        fx[dofs] += mu * (wts * x) @ sh
    tip = 2 * n
    m[tip, tip] += mp
    f[tip] += mp
    fx[tip] += mp * length
    nodes = np.linspace(0.0, length, n + 1)
    return BeamMatrices(nodes=nodes, stiffness=k, mass=m, mass_load=f, mass_moment=fx,
                        geometric=kg, rotary_inertia=mass * length**2 / 3.0 + mp * length**2,
                        first_moment=mass * length / 2.0 + mp * length)


def interpolate(nodes: np.ndarray, dofs: np.ndarray, x: np.ndarray | float) -> np.ndarray:
    """Deflection w(x) of the Hermite interpolant of nodal ``dofs`` (w, w' per node).

    Parameters
    ----------
    nodes : ndarray, shape (n + 1,)
        Equally spaced node positions [m].
    dofs : ndarray, shape (2 (n + 1),) or (k, 2 (n + 1))
        Nodal values (w [m], w' [-]), one row per field.
    x : float or ndarray
        Where to evaluate, 0 <= x <= l [m].

    Returns
    -------
    ndarray
        w at ``x``, shape ``x.shape`` (or (k,) + ``x.shape`` for several fields).
    """
    x = np.asarray(x, dtype=float)
    nodes = np.asarray(nodes, dtype=float)
    dofs = np.asarray(dofs, dtype=float)
    n = nodes.size - 1
    h = nodes[1] - nodes[0]
    e = np.clip(np.floor(x / h).astype(int), 0, n - 1)
    xi = (x - e * h) / h
    sh, _, _ = _hermite(xi.ravel(), h)
    idx = (2 * e.ravel())[:, None] + np.arange(4)[None, :]
    out = np.einsum("...pi,pi->...p", dofs[..., idx], sh)
    return out.reshape(dofs.shape[:-1] + x.shape)


def point_shape(nodes: np.ndarray, x: float) -> tuple[np.ndarray, np.ndarray]:
    """The Hermite rows at ``x``: (N, N'), each (2 (n + 1),), so that w(x) = N · dofs and
    w'(x) = N' · dofs for the nodal (w, w') of :func:`interpolate`'s mesh."""
    nodes = np.asarray(nodes, dtype=float)
    n = nodes.size - 1
    h = nodes[1] - nodes[0]
    if not -1e-12 <= x <= nodes[-1] + 1e-12:
        raise ValueError(f"x must be within the beam (0 to {nodes[-1]:g} m), got {x}")
    e = min(max(int(math.floor(x / h)), 0), n - 1)
    sh, d1, _ = _hermite(np.array([(x - e * h) / h]), h)
    w_row = np.zeros(2 * (n + 1))
    slope_row = np.zeros(2 * (n + 1))
    w_row[2 * e:2 * e + 4] = sh[0]
    slope_row[2 * e:2 * e + 4] = d1[0]
    return w_row, slope_row


def _eig(stiff: np.ndarray, mass: np.ndarray, shift: float,
         n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Lowest ``n`` (default all) eigenpairs of K v = λ M v, ascending, vᵀ M v = 1.

    Solved as M v = μ (K + σ M) v, μ = 1 / (λ + σ): the lowest modes are then the largest μ and
    keep their accuracy on fine meshes, where K's condition number grows as n⁴ (solving
    K v = λ M v directly loses ~1e-6 on the first mode at 80 elements, this ~1e-9).
    """
    size = stiff.shape[0]
    n = size if n is None else n
    try:
        mu, vecs = linalg.eigh(mass, stiff + shift * mass, subset_by_index=[size - n, size - 1])
    except linalg.LinAlgError:  # K + σM not positive definite: fall back to the direct form
        lam, vecs = linalg.eigh(stiff, mass, subset_by_index=[0, n - 1])
        return lam, vecs
    lam = 1.0 / mu[::-1] - shift
    vecs = vecs[:, ::-1]
    vecs /= np.sqrt(np.einsum("ij,ik,kj->j", vecs, mass, vecs))
    return lam, vecs

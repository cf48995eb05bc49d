"""The sliding surface s = λᵀ(x − x_d) (Eq. 25) and its pole placement.

With the equivalent control T_su keeping ṡ = 0 (Eq. 30), the arm's motion on s = 0 is
three-dimensional; linearised at the target, its poles are the transmission zeros of
(A, B, λᵀ), i.e. the roots of N(s) = λᵀ adj(sI − A) B. N's coefficients are linear in λ, so
λ = [λ1, 1, λ2, λ3] (q1's coefficient normalised to 1, as in the paper) follows from one
4 × 4 linear solve matching N(s) = c ∏(s − p_i).

Both sliding-mode controllers read the surface in their compiled laws from a design record whose
first fields are :data:`SURFACE_FIELDS` (:func:`sliding_variable`), and differentiate their laws
by the one :func:`make_central_gradient`.

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005), Eqs. 23-30, Sec. 4.1.
Utkin, *Sliding Modes in Control and Optimization* (1992), Ch. 7 (pole placement on the surface).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from mjflex._jit import jit
from mjflex.analytic import ArmModel
from mjflex.errors import ParameterError

if TYPE_CHECKING:
    from mjflex.controllers.nominal import NominalModel

__all__ = ["PoleError", "check_poles", "linearize", "place_surface", "sliding_poles",
           "TargetSurface", "target_surface",
           "CASE_A", "CASE_B", "SURFACE_FIELDS", "sliding_variable", "make_central_gradient"]

CASE_A = (-5.0 + 0j, -3.0 + 5.0j, -3.0 - 5.0j)
CASE_B = (-8.0 + 0j, -5.0 + 5.0j, -5.0 - 5.0j)

# The surface s = λᵀ(x − x_d), λ = [λ1, 1, λ2, λ3], x_d = (θ_d, q1_d, 0, 0) (Eq. 25), as the first
# fields of a controller design's record: λ1 [1/s], λ2 [s], λ3 [s], θ_d [rad], q1_d.
SURFACE_FIELDS = [("lam1", "f8"), ("lam2", "f8"), ("lam3", "f8"), ("theta_d", "f8"),
                  ("q1_d", "f8")]


class PoleError(ParameterError):
    """Requested sliding-surface poles are not admissible."""


def check_poles(poles) -> np.ndarray:
    """Three poles in the open left half plane, closed under conjugation (else PoleError)."""
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size != 3:
        raise PoleError(f"the sliding surface takes exactly 3 poles, got {p.size}")
    if not np.all(np.isfinite(p)):
        raise PoleError(f"poles must be finite, got {_fmt(p)}")
    if np.any(p.real >= 0.0):
        raise PoleError(f"poles must lie in the open left half plane, got {_fmt(p)}")
    if not np.allclose(np.sort_complex(p), np.sort_complex(p.conj()), rtol=1e-9, atol=1e-12):
        raise PoleError(f"complex poles must come in conjugate pairs, got {_fmt(p)}")
    return p


def _fmt(p: np.ndarray) -> str:
    return ", ".join(f"{z.real:g}{z.imag:+g}j" if z.imag else f"{z.real:g}" for z in p)


def linearize(arm: ArmModel, theta_d: float, q1_d: float,
              h: float = 1e-7) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of ẋ = f(x) + g(x) T linearised at the rest state (θ_d, q1_d, 0, 0) (Eq. 23).

    Central differences of the model's drift (step ``h`` scaled per state); B = g(x_d).
    """
    x0 = np.array([theta_d, q1_d, 0.0, 0.0])

    def f(x: np.ndarray) -> np.ndarray:
        f3, f4, _, _ = arm.drift_and_input(*x)
        return np.array([x[2], x[3], f3, f4])

    scale = np.array([1.0, 1e-2, 1.0, 1.0])
    a = np.zeros((4, 4))
    for j in range(4):
        dx = np.zeros(4)
        dx[j] = h * scale[j]
        a[:, j] = (f(x0 + dx) - f(x0 - dx)) / (2 * dx[j])
    _, _, g3, g4 = arm.drift_and_input(*x0)
    return a, np.array([0.0, 0.0, g3, g4])


def place_surface(a: np.ndarray, b: np.ndarray, poles) -> np.ndarray:
    """λ = [λ1, 1, λ2, λ3] whose surface dynamics (transmission zeros of (A, B, λᵀ)) are ``poles``.

    Raises PoleError for inadmissible poles or when no such λ exists (singular system).
    """
    p = check_poles(poles)
    nums = []
    for j in range(4):
        c = np.zeros((1, 4))
        c[0, j] = 1.0
        num = _numerator(a, b.reshape(4, 1), c)
        nums.append(num[-4:])  # coefficients of s³, s², s, 1 (N has degree <= 3)
    nums = np.array(nums)  # (4 states, 4 coefficients)
    desired = np.real(np.poly(p))  # s³ + σ1 s² + σ2 s + σ3
    # Σ_j λ_j nums[j] = c · desired, λ_2 (q1) = 1; unknowns (λ1, λ2, λ3, c) -> one 4x4 solve
    mat = np.column_stack([nums[0], nums[2], nums[3], -desired])
    rhs = -nums[1]
    try:
        sol = np.linalg.solve(mat, rhs)
    except np.linalg.LinAlgError:
        raise PoleError("no sliding surface places these poles (singular design system)") from None
    return np.array([sol[0], 1.0, sol[1], sol[2]])


class TargetSurface(NamedTuple):
    """The sliding surface placed at a target: ``poles`` (3,) [1/s], the static sag ``q1_d`` of
    the target, ``lam`` = λ (4,) and the linearised input ``b`` = B (4,) (Eq. 23)."""

    poles: np.ndarray
    q1_d: float
    lam: np.ndarray
    b: np.ndarray


def target_surface(model: NominalModel, theta_d: float, poles) -> TargetSurface:
    """The surface both sliding-mode controllers design at the target θ_d [rad]: the model
    linearised at its rest state there (:func:`linearize`, Eq. 23) and λ placing ``poles``
    (:func:`place_surface`, Eqs. 24-27); PoleError for inadmissible poles."""
    p = check_poles(poles)
    q1_d = model.sag(theta_d)
    a, b = linearize(model.arm, theta_d, q1_d)
    return TargetSurface(p, q1_d, place_surface(a, b, p), b)


def _numerator(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Numerator of c (sI − A)⁻¹ b for one input and output, no feedthrough: det(sI − A + b c) −
    det(sI − A). The arithmetic of ``scipy.signal.ss2tf(a, b, c, 0)[0][0]`` (which this replaces,
    sparing start-up the import of scipy.signal)."""
    den = np.poly(a)
    return np.poly(a - np.dot(b, c)) + (0.0 - 1.0) * den


def sliding_poles(a: np.ndarray, b: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Poles of the linearised arm on s = 0 under the equivalent control: the eigenvalues of
    (I − B λᵀ / λᵀB) A without the one at 0 (which belongs to s itself)."""
    lam = np.asarray(lam, dtype=float)
    closed = (np.eye(4) - np.outer(b, lam) / (lam @ b)) @ a
    eig = np.linalg.eigvals(closed)
    return np.delete(eig, np.argmin(np.abs(eig)))


@jit
def sliding_variable(d, theta: float, q1: float, theta_dot: float, q1_dot: float) -> float:
    """s = λ1 (θ − θ_d) + (q1 − q1_d) + λ2 θ̇ + λ3 q̇1 (Eq. 25) for a design record ``d`` with
    the :data:`SURFACE_FIELDS`."""
    return (d["lam1"] * (theta - d["theta_d"]) + (q1 - d["q1_d"]) + d["lam2"] * theta_dot
            + d["lam3"] * q1_dot)


def make_central_gradient(fun):
    """The compiled ∂f/∂x of a scalar f = ``fun(args, θ, q1, θ̇, q̇1)`` (a compiled function):
    returns ``gradient(args, θ, q1, θ̇, q̇1) -> (∂f/∂θ, ∂f/∂q1, ∂f/∂θ̇, ∂f/∂q̇1)`` by central
    differences with steps 1e-6 rad, 1e-8, 1e-6 rad/s, 1e-6 /s (checked in the tests against
    Richardson-extrapolated differences).

    A factory rather than a function taking ``fun``: numba then resolves ``fun`` when it compiles
    ``gradient``, and the callers stay in the disk cache (a compiled function passed as an
    argument would be lowered as a process address, which numba refuses to cache).
    """
    @jit
    def gradient(args, x0: float, x1: float, x2: float,
                 x3: float) -> tuple[float, float, float, float]:
        g0 = (fun(args, x0 + 1e-6, x1, x2, x3) - fun(args, x0 - 1e-6, x1, x2, x3)) / 2e-6
        g1 = (fun(args, x0, x1 + 1e-8, x2, x3) - fun(args, x0, x1 - 1e-8, x2, x3)) / 2e-8
        g2 = (fun(args, x0, x1, x2 + 1e-6, x3) - fun(args, x0, x1, x2 - 1e-6, x3)) / 2e-6
        g3 = (fun(args, x0, x1, x2, x3 + 1e-6) - fun(args, x0, x1, x2, x3 - 1e-6)) / 2e-6
        return g0, g1, g2, g3

    return gradient

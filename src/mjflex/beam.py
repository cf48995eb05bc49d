"""Euler-Bernoulli beam theory for the clamped-free boom.

Mode shapes in the paper's printed form (Eq. 10), the mode integrals A, B, C, D (Eq. 3) and
E = ∫φ dx (ERRATA, gravity on the deflection), and the exact natural frequencies of a uniform
clamped-free beam carrying a tip mass.

References
----------
Li & Khajepour, J. Sound Vib. 280 (2005) 759-775, Eqs. 3, 10.
Blevins, *Formulas for Natural Frequency and Mode Shape* (1979), Table 8-1 (clamped-free, tip mass).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import integrate, optimize

__all__ = [
    "ModeIntegrals",
    "frequency_equation",
    "beta_l_roots",
    "exact_frequency",
    "mode_shape",
    "mode_shape_d1",
    "mode_shape_d2",
    "mode_integrals",
]


def frequency_equation(beta_l: float, mass_ratio: float = 0.0) -> float:
    """Left side of the clamped-free frequency equation with a tip mass.

    ``1 + cos βl cosh βl + μ βl (cos βl sinh βl − sin βl cosh βl) = 0`` with μ = m_p / m
    (ERRATA, 'Reference numbers'; Blevins Table 8-1). μ = 0 gives the bare cantilever,
    whose roots are βl = 1.8751, 4.6941, 7.8548, ...

    The value is divided by cosh βl so it stays of order one for large βl.
    """
    c, s = math.cos(beta_l), math.sin(beta_l)
    ch = math.cosh(beta_l)
    th = math.tanh(beta_l)
    return 1.0 / ch + c + mass_ratio * beta_l * (c * th - s)


def beta_l_roots(n: int, mass_ratio: float = 0.0) -> np.ndarray:
    """The first ``n`` roots βl of :func:`frequency_equation` (bracketed scan, then Brent).

    Parameters
    ----------
    n : int
        Number of roots (modes), ``n >= 1``.
    mass_ratio : float
        Tip mass over beam mass, μ = m_p / m >= 0.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if not (mass_ratio >= 0.0 and math.isfinite(mass_ratio)):
        raise ValueError(f"mass_ratio must be finite and >= 0, got {mass_ratio}")
    return np.asarray(_roots(int(n), float(mass_ratio)))


@functools.lru_cache(maxsize=256)
def _roots(n: int, mass_ratio: float) -> tuple[float, ...]:
    roots: list[float] = []
    step = 0.01
    a, fa = 1e-6, frequency_equation(1e-6, mass_ratio)
    while len(roots) < n:
        b = a + step
        fb = frequency_equation(b, mass_ratio)
        if fa == 0.0:
            roots.append(a)
        elif fa * fb < 0.0:
            roots.append(optimize.brentq(frequency_equation, a, b, args=(mass_ratio,),
                                         xtol=1e-14, rtol=1e-14))
        a, fa = b, fb
    return tuple(roots[:n])


def exact_frequency(length: float, mass: float, EI: float, payload: float = 0.0,
                    mode: int = 1) -> float:
    """Exact ``mode``-th natural frequency (rad/s) of a clamped-free beam with a tip mass.

    ω = (βl)² / l² · √(EI / (m / l)), βl the ``mode``-th root of :func:`frequency_equation`.
    For l = 10 m, m = 468 kg, EI = 1e8 N·m²: 51.40 / 24.23 / 20.54 rad/s for m_p = 0/400/600 kg.
    """
    bl = beta_l_roots(mode, payload / mass)[mode - 1]
    return bl**2 / length**2 * math.sqrt(EI * length / mass)


@functools.lru_cache(maxsize=64)
def _coefficients(length: float, mode: int) -> tuple[float, float]:
    bl = _roots(mode, 0.0)[mode - 1]
    beta = bl / length
    sigma = (math.sin(bl) + math.sinh(bl)) / (math.cos(bl) + math.cosh(bl))
    return beta, sigma


def mode_shape(x: np.ndarray | float, length: float, mode: int = 1) -> np.ndarray:
    """Clamped-free mode shape in the paper's printed normalisation (Eq. 10).

    φ_i(x) = sin β_i x − sinh β_i x − σ_i (cos β_i x − cosh β_i x),
    σ_i = (sin β_i l + sinh β_i l) / (cos β_i l + cosh β_i l),

    with β_i l the exact i-th clamped-free root (the paper prints β_1 l = 1.875, its rounding).
    This is the usual shape (tip value 2) times σ_i ≈ 1.362 for the first mode (ERRATA), so
    φ_1(l) ≈ 2.724; the normalisation cancels in every physical output.
    """
    beta, sigma = _coefficients(length, mode)
    bx = beta * np.asarray(x, dtype=float)
    return np.sin(bx) - np.sinh(bx) - sigma * (np.cos(bx) - np.cosh(bx))


def mode_shape_d1(x: np.ndarray | float, length: float, mode: int = 1) -> np.ndarray:
    """dφ_i/dx of :func:`mode_shape` (1/m times the shape's unit)."""
    beta, sigma = _coefficients(length, mode)
    bx = beta * np.asarray(x, dtype=float)
    return beta * (np.cos(bx) - np.cosh(bx) + sigma * (np.sin(bx) + np.sinh(bx)))


def mode_shape_d2(x: np.ndarray | float, length: float, mode: int = 1) -> np.ndarray:
    """d²φ_i/dx² of :func:`mode_shape`."""
    beta, sigma = _coefficients(length, mode)
    bx = beta * np.asarray(x, dtype=float)
    return beta**2 * (-np.sin(bx) - np.sinh(bx) + sigma * (np.cos(bx) + np.cosh(bx)))


@dataclass(frozen=True)
class ModeIntegrals:
    """Mode integrals of Eq. 3 plus E (ERRATA), for one mode shape.

    A = ∫φ² dx [m], B = ∫x φ dx [m²], C = φ(l) [-], D = ∫(φ'')² dx [1/m³], E = ∫φ dx [m].
    """

    A: float
    B: float
    C: float
    D: float
    E: float


def mode_integrals(length: float, mode: int = 1) -> ModeIntegrals:
    """Mode integrals A..E of :func:`mode_shape`, by adaptive Gauss-Kronrod quadrature.

    Computed numerically on purpose: the tests check them against the closed forms
    (printed normalisation, mode i: A = σ² l, B = 2σ l² / (βl)², C = 2σ, D = σ² β⁴ l,
    E = 2 l / (βl), with σ the factor of :func:`mode_shape`).
    """
    def quad(fun) -> float:
        return integrate.quad(fun, 0.0, length, epsabs=1e-13, epsrel=1e-12, limit=200)[0]

    return ModeIntegrals(
        A=quad(lambda x: float(mode_shape(x, length, mode)) ** 2),
        B=quad(lambda x: x * float(mode_shape(x, length, mode))),
        C=float(mode_shape(length, length, mode)),
        D=quad(lambda x: float(mode_shape_d2(x, length, mode)) ** 2),
        E=quad(lambda x: float(mode_shape(x, length, mode))),
    )

"""The fit of :mod:`mjflex.chain_tuning` (see there for the method): the chain's errors against
beam theory (clamped modes against the exact beam, hinged modes and the static sag against the FE
model, :func:`chain_errors`), the Euler-Maclaurin root correction, the Legendre basis of ln s and
the minimax fit of the per-hinge scales (:func:`tune_hinge_scales`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre

from mjflex.beam import exact_frequency
from mjflex.chain_tuning.chain import (
    SAG_ANGLE,
    chain_frequencies,
    chain_hinged_frequencies,
    chain_static_tip_sag,
    hinge_positions,
)
from mjflex.params import BoomParams

__all__ = ["FIT_PAYLOADS", "TOLERANCES", "HINGED_TOLERANCE", "SAG_TOLERANCE", "ChainErrors",
           "HingeTuning", "chain_errors", "hinge_basis", "root_correction", "tune_hinge_scales"]

FIT_PAYLOADS = (0.0, 200.0, 400.0, 600.0)  # kg: Table 1's range
TOLERANCES = (1e-3, 3e-3, 3e-3)  # relative: clamped modes 1, 2, 3 (issue 15, item 6)
HINGED_TOLERANCE = 3e-3  # relative: hinged-free modes (ours: as modes 2-3)
SAG_TOLERANCE = 5e-3  # relative: static tip sag at SAG_ANGLE (issue 15, item 6)


@dataclass(frozen=True)
class ChainErrors:
    """Relative errors of a chain against beam theory (positive: the chain is stiffer / sags
    more)."""

    payloads: np.ndarray  # (P,) kg
    frequency: np.ndarray  # (P, n_modes): clamped-free ω_chain / ω_exact − 1
    hinged: np.ndarray  # (P, n_hinged): hinged-free ω_chain / ω_FE − 1
    sag: np.ndarray  # (P,): w_chain / w_FE − 1 at the sag angle

    def normalised(self, tolerances: Sequence[float] = TOLERANCES,
                   hinged_tolerance: float = HINGED_TOLERANCE,
                   sag_tolerance: float = SAG_TOLERANCE) -> np.ndarray:
        """Every error over its tolerance, flattened (|value| <= 1: within tolerance)."""
        tol = np.asarray(tolerances[: self.frequency.shape[1]])
        return np.concatenate([(self.frequency / tol).ravel(),
                               (self.hinged / hinged_tolerance).ravel(),
                               self.sag / sag_tolerance])


class _References:
    """Exact and FE reference values, cached per payload (they do not depend on the scales).

    Without gravity the sag is 0 on both sides; its relative error is then taken in the limit
    g -> 0: the linear sag (no axial load) under a unit gravity (``sag_boom``, ``axial``).
    """

    def __init__(self, boom: BoomParams, theta: float) -> None:
        self.boom, self.theta = boom, theta
        self.axial = boom.gravity > 0.0
        self.sag_boom = boom if self.axial else dataclasses.replace(boom, gravity=1.0)
        self._om: dict[tuple[float, int], np.ndarray] = {}
        self._hinged: dict[tuple[float, int], np.ndarray] = {}
        self._sag: dict[float, float] = {}

    def omega(self, mp: float, n: int) -> np.ndarray:
        if (mp, n) not in self._om:
            b = self.boom
            self._om[mp, n] = np.array([exact_frequency(b.length, b.mass, b.EI, mp, k)
                                        for k in range(1, n + 1)])
        return self._om[mp, n]

    def hinged(self, mp: float, n: int) -> np.ndarray:
        if (mp, n) not in self._hinged:
            from mjflex.fe.beam import hinged_frequencies  # here: the generator's path needs no FE

            self._hinged[mp, n] = hinged_frequencies(self.boom, n, payload=mp)
        return self._hinged[mp, n]

    def sag(self, mp: float) -> float:
        if mp not in self._sag:
            from mjflex.fe.beam import static_tip_sag

            self._sag[mp] = static_tip_sag(self.sag_boom, self.theta, payload=mp,
                                           axial_load=self.axial)
        return self._sag[mp]


def chain_errors(boom: BoomParams, scales: np.ndarray,
                 payloads: Sequence[float] = FIT_PAYLOADS, n_modes: int = 3,
                 hinged_modes: int = 3, theta: float = SAG_ANGLE,
                 _refs: _References | None = None) -> ChainErrors:
    """Errors of the chain with ``scales`` at each payload [kg]: clamped-free modes against the
    exact beam, hinged-free modes and the static sag at ``theta`` (axial load on both sides)
    against the FE model (without gravity: the linear sag, its g -> 0 limit)."""
    refs = _refs or _References(boom, theta)
    freq = np.array([chain_frequencies(boom, scales, n_modes, mp) / refs.omega(mp, n_modes)
                     - 1.0 for mp in payloads])
    hinged = np.array([chain_hinged_frequencies(boom, scales, hinged_modes, mp)
                       / refs.hinged(mp, hinged_modes) - 1.0 for mp in payloads]
                      ).reshape(len(payloads), hinged_modes)
    sag = np.array([chain_static_tip_sag(refs.sag_boom, scales, theta, mp, refs.axial)
                    / refs.sag(mp) - 1.0 for mp in payloads])
    return ChainErrors(np.asarray(payloads, dtype=float), freq, hinged, sag)


def root_correction(links: int) -> np.ndarray:
    """The Euler-Maclaurin end correction of the midpoint rule at a clamped root, as hinge
    scales: (12/13, 8/7, 24/25, 1, ..., 1) for ``links`` >= 4.

    The chain's compliance Σ_j h f(x_j) / s_j is the midpoint rule of ∫ f dx (f = M M̄ / EI);
    it misses −(h²/24) f'(0) at the root (at the free end f' = 0: the moment and its
    virtual counterpart both vanish there). With f'(0) ≈ (−2 f_1 + 3 f_2 − f_3) / h from the
    first three hinges this is a compliance change of +1/12, −1/8, +1/24 on hinges 1-3.
    """
    if links < 4:
        raise ValueError(f"the root correction needs at least 4 links, got {links}")
    s = np.ones(links)
    s[:3] = 12.0 / 13.0, 8.0 / 7.0, 24.0 / 25.0
    return s


def hinge_basis(boom: BoomParams, degree: int = 3, root_hinges: int = 2) -> np.ndarray:
    """(N, degree + 1 + root_hinges) basis of ln s: Legendre P_0..P_degree at 2 x_j / l − 1,
    then one indicator column per freed root hinge."""
    n = boom.links
    if degree < 0 or root_hinges < 0 or degree + 1 + root_hinges > n:
        raise ValueError(f"degree {degree} and root_hinges {root_hinges} need at least "
                         f"{degree + 1 + root_hinges} hinges, the chain has {n}")
    xi = 2.0 * hinge_positions(boom) / boom.length - 1.0
    root = np.zeros((n, root_hinges))
    root[np.arange(root_hinges), np.arange(root_hinges)] = 1.0
    return np.hstack([legendre.legvander(xi, degree), root])


@dataclass(frozen=True)
class HingeTuning:
    """A fitted stiffness distribution: k_j = ``scales[j]`` · EI / h, root to tip, with
    ``scales = base · exp(hinge_basis(boom, degree, root_hinges) @ coefficients)``."""

    scales: np.ndarray  # (N,)
    base: np.ndarray  # (N,) the root correction (ones without it)
    coefficients: np.ndarray  # of ln(s / base) in :func:`hinge_basis`
    degree: int
    root_hinges: int
    worst: float  # largest |error| / tolerance over the fitting set (<= 1: all met)
    errors: ChainErrors  # on the fitting set


_COEFFICIENT_BOUND = 0.5  # |c| per basis function: keeps every trial scale within e^±(0.5 p)


def tune_hinge_scales(boom: BoomParams, *, degree: int = 3, root_hinges: int = 2,
                      correct_root: bool = True, payloads: Sequence[float] = FIT_PAYLOADS,
                      n_modes: int = 3, hinged_modes: int = 3, theta: float = SAG_ANGLE,
                      tolerances: Sequence[float] = TOLERANCES,
                      hinged_tolerance: float = HINGED_TOLERANCE,
                      sag_tolerance: float = SAG_TOLERANCE) -> HingeTuning:
    """Fit per-hinge stiffness scales for the ``boom.links``-link chain.

    Parameters
    ----------
    boom : BoomParams
        The boom (length [m], mass [kg], EI [N·m²], links; its payload is not used).
    degree : int
        Degree of the Legendre polynomial in hinge position for ln s.
    root_hinges : int
        Number of root hinges given a free extra term each.
    correct_root : bool
        Start from :func:`root_correction` (the fit then corrects what it leaves: the mass
        discretisation); ``False`` starts from uniform hinges.
    payloads : sequence of float
        Tip masses [kg] the one distribution must serve.
    n_modes, hinged_modes : int
        Clamped-free and hinged-free modes fitted (lowest first; ``hinged_modes=0`` fits the
        clamped modes alone).
    theta : float
        Angle [rad] of the static-sag condition.
    tolerances, hinged_tolerance, sag_tolerance : float
        Relative errors that normalise the residuals (per clamped mode, hinged, sag).

    Returns
    -------
    HingeTuning
        ``worst`` <= 1 means every fitted error is within its tolerance.
    """
    from scipy import optimize  # here: ~0.2 s of imports the generator's stored fits skip

    basis = hinge_basis(boom, degree, root_hinges)
    base = root_correction(boom.links) if correct_root else np.ones(boom.links)
    refs = _References(boom, theta)
    tol = tuple(tolerances)

    memo: dict[bytes, np.ndarray] = {}  # the two constraint halves share their evaluations

    def residual(c: np.ndarray) -> np.ndarray:
        key = np.asarray(c, dtype=float).tobytes()
        if key not in memo:
            if len(memo) > 256:
                memo.clear()
            err = chain_errors(boom, base * np.exp(basis @ c), payloads, n_modes, hinged_modes,
                               theta, refs)
            memo[key] = err.normalised(tol, hinged_tolerance, sag_tolerance)
        return memo[key]

    def worst_of(c: np.ndarray) -> float:
        return float(np.max(np.abs(residual(c))))

    p = basis.shape[1]
    bound = _COEFFICIENT_BOUND
    start = optimize.least_squares(residual, np.zeros(p), bounds=(-bound, bound),
                                   xtol=1e-12, ftol=1e-12).x
    z0 = np.append(start, worst_of(start))
    cons = [{"type": "ineq", "fun": lambda z: z[-1] - residual(z[:-1])},
            {"type": "ineq", "fun": lambda z: z[-1] + residual(z[:-1])}]
    sol = optimize.minimize(lambda z: z[-1], z0, method="SLSQP", constraints=cons,
                            bounds=[(-bound, bound)] * p + [(0.0, None)],
                            options={"maxiter": 500, "ftol": 1e-12})
    # the best of: no change, the least-squares fit, the minimax fit
    coef = min((np.zeros(p), start, sol.x[:-1]), key=worst_of)
    scales = base * np.exp(basis @ coef)
    errors = chain_errors(boom, scales, payloads, n_modes, hinged_modes, theta, refs)
    worst = float(np.max(np.abs(errors.normalised(tol, hinged_tolerance, sag_tolerance))))
    return HingeTuning(scales=scales, base=base, coefficients=coef, degree=degree,
                       root_hinges=root_hinges, worst=worst, errors=errors)

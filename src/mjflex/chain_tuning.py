"""Per-hinge stiffness of the Hencky chain, fitted to beam theory (issue 15, item 6).

The MuJoCo boom (:mod:`mjflex.mjcf`) is a chain of N rigid segments with elastic hinges at
x_j = (j − ½) h, h = l / N. With one stiffness scale for every hinge (k_j = s EI / h, s tuned on
mode 1 at 400 kg) its clamped-free modes 2 and 3 come out 0.52 % and 1.03 % stiff at N = 10.

Why, and what fixes it: the chain's compliance is the midpoint rule of the beam's
∫ M M̄ / EI dx. Next to a free end the bending moment vanishes and the midpoint rule is good to
O(h²) with a small constant; next to a clamped root the integrand has a slope, and the midpoint
rule misses −(h²/24) f'(0) (Euler-Maclaurin). Its end correction is a change of the first few
hinges' compliance (:func:`root_correction`; with a three-point estimate of f'(0):
s_1, s_2, s_3 = 12/13, 8/7, 24/25), which on its own brings mode 1 within 0.001 % and mode 2
within 0.03 % at N = 10 (and every mode 1-5 within 0.11 % at N = 20); what is left at N = 10
(mode 3 ~0.4 %) is the chain's mass discretisation, O((βh)²) per mode. So the hinges get their
own scales, k_j = s_j EI / h, the root correction times a few fitted parameters:

    ln s_j = ln s_j,root + Σ_{k=0..degree} c_k P_k(2 x_j / l − 1) + c_r [j = r ≤ root_hinges]

(P_k the Legendre polynomials: a smooth distribution, plus free terms on the first hinges). One
set serves every payload, since payloads change during a run. The coefficients minimise the
worst of the normalised errors

    (ω_n / ω_n,exact − 1) / tol_n       clamped-free modes n = 1..3 at each fitting payload,
    (ω_n / ω_n,FE − 1) / tol_hinged     hinged-free modes n = 1..3 (root hinge free),
    (w_tip / w_tip,FE − 1) / tol_sag    static tip sag at 30°,

tol = 0.1 % (mode 1), 0.3 % (modes 2-3), 0.3 % (hinged), 0.5 % (sag): a minimax fit (SLSQP on
the epigraph, started from the least-squares fit, |c| ≤ 0.5) over payloads {0, 200, 400,
600} kg. The hinged modes are in the fit because the boom is not clamped in the plant: it sits
on the cylinder's oil columns, a root spring of ~11 EI/l at 30° (β_e = 1.5e9 Pa), between the
clamp and the free hinge, and a hub-torque transient rings at the hinged frequencies; a fit on
clamped modes alone pulls the hinged modes 0.7-1.4 % soft. The exact clamped frequencies come
from the tip-mass characteristic equation (:func:`mjflex.beam.exact_frequency`), the hinged
ones and the sag from the finite-element model (:func:`mjflex.fe.hinged_frequencies`,
:func:`mjflex.fe.static_tip_sag` with the axial weight).

The chain is evaluated with its own linearised model (cheap: N × N): straight chain, root
clamped, hinge angles q_j small, transverse displacement u(x) = Σ_j q_j (x − x_j)₊. Its mass
matrix is the exact kinetic energy of rigid uniform segments plus the tip point mass (what the
MJCF's bodies carry; the tests check it against MuJoCo's ``mj_fullM`` to round-off), its
stiffness diag(k_j). The static sag adds the geometric stiffness of the axial weight component,
as MuJoCo's chain has it (checked against a MuJoCo static solve).

References
----------
Hencky, *Über die angenäherte Lösung von Stabilitätsproblemen im Raum mittels der elastischen
Gelenkkette*, Der Eisenbau 11 (1920) 437-452 (the rigid-link chain). Issue 15, item 6.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre
from scipy import linalg

from mjflex.beam import exact_frequency
from mjflex.params import BoomParams

__all__ = [
    "FIT_PAYLOADS",
    "SAG_ANGLE",
    "TOLERANCES",
    "HINGED_TOLERANCE",
    "SAG_TOLERANCE",
    "HingeTuning",
    "hinge_positions",
    "chain_mass_matrix",
    "chain_frequencies",
    "chain_hinged_frequencies",
    "chain_static_tip_sag",
    "chain_errors",
    "hinge_basis",
    "root_correction",
    "tune_hinge_scales",
    "FIT_LINKS",
    "HingeDistribution",
    "hinge_distribution",
    "set_hinge_stiffness",
    "mujoco_chain_frequencies",
    "mujoco_static_tip_sag",
]

FIT_PAYLOADS = (0.0, 200.0, 400.0, 600.0)  # kg: Table 1's range
SAG_ANGLE = math.radians(30.0)  # rad: the paper's start angle
TOLERANCES = (1e-3, 3e-3, 3e-3)  # relative: clamped modes 1, 2, 3 (issue 15, item 6)
HINGED_TOLERANCE = 3e-3  # relative: hinged-free modes (ours: as modes 2-3)
SAG_TOLERANCE = 5e-3  # relative: static tip sag at SAG_ANGLE (issue 15, item 6)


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
    mu = linalg.eigh(m, np.diag(k), subset_by_index=[n - n_modes, n - 1], eigvals_only=True)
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
    mu = linalg.eigh(m, np.diag(k) + shift * m, eigvals_only=True,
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
    q = linalg.solve(k, -boom.gravity * math.cos(theta) * f, assume_a="sym")
    return float(q @ lever)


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
            from mjflex.fe import hinged_frequencies  # here: the generator's path needs no FE

            self._hinged[mp, n] = hinged_frequencies(self.boom, n, payload=mp)
        return self._hinged[mp, n]

    def sag(self, mp: float) -> float:
        if mp not in self._sag:
            from mjflex.fe import static_tip_sag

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


# --- the generator's distribution (mjflex.mjcf) ---------------------------------------------

FIT_LINKS = (6, 40)  # N for which the generator fits a distribution (the range, inclusive)

# tune_hinge_scales(boom) with its defaults, stored for the paper's boom so that building its
# plant costs no fit (one is ~0.3-1 s); a test compares them with a fresh fit.
# (links, length [m], mass [kg], EI [N·m²], gravity [m/s²]) -> (coefficients, worst)
_STORED_FITS: dict[tuple[int, float, float, float, float], tuple[tuple[float, ...], float]] = {
    (10, 10.0, 468.0, 1.0e8, 9.81): ((0.0007401442154180315, -0.08128601590343251,
                                      0.008398013798462436, -0.061727697669402365,
                                      -0.09730994854377827, -0.06909166807532537),
                                     0.6775954972058074),
    (20, 10.0, 468.0, 1.0e8, 9.81): ((-0.000241787242603393, -0.0031382004674627645,
                                      0.00037489569860980226, 0.00011085414486343374,
                                      0.00830588382657893, -0.02313915859923386),
                                     0.06719075586891776),
}
_CACHE_SIZE = 64
_cache_lock = threading.Lock()
_cache: dict[tuple[int, float, float, float, float], HingeDistribution] = {}


@dataclass(frozen=True)
class HingeDistribution:
    """The hinge scales the MJCF generator uses for one boom: one set for every payload.

    ``kind`` is ``"fitted"`` (:func:`tune_hinge_scales` with its defaults, for
    ``FIT_LINKS[0] <= N <= FIT_LINKS[1]``), ``"root correction"`` (:func:`root_correction`
    alone, N above that range) or ``"uniform"`` (N below it; ``scales`` is then None and the
    generator keeps its single scale, tuned on mode 1 at its tuning payload).
    """

    kind: str
    scales: np.ndarray | None  # (N,) root to tip, read-only
    worst: float | None  # the fit's largest |error| / tolerance on its fitting set
    reason: str  # one line: why this kind for this N


def _distribution_key(boom: BoomParams) -> tuple[int, float, float, float, float]:
    # everything the fit depends on; not the payload (one set serves them all), nor the
    # mounting geometry or the damping
    return (int(boom.links), float(boom.length), float(boom.mass), float(boom.EI),
            float(boom.gravity))


def hinge_distribution(boom: BoomParams) -> HingeDistribution:
    """The per-hinge stiffness scales of the ``boom.links``-link chain for the MJCF generator.

    Deterministic and independent of ``boom.payload``. By the number of links N:

    - N < 6: ``"uniform"``: the fit has 6 coefficients and the chain fewer hinges;
    - 6 <= N <= 40: ``"fitted"``: :func:`tune_hinge_scales` (stored for the paper's boom at
      N = 10 and 20, else computed, ~0.3-1 s, and kept in memory per length, mass, EI, gravity
      and N, and on disk beside the compiled code; without gravity the sag target is its
      g -> 0 limit);
    - N > 40: ``"root correction"``: :func:`root_correction` alone, no fit: for the paper's
      boom it is within 0.01 of every tolerance from N = 40 on (0-600 kg), and a fit's cost
      grows with N (an evaluation is O(N³); 7.5 s at N = 100).
    """
    key = _distribution_key(boom)
    hit = _cache.get(key)
    if hit is None:
        hit = _new_distribution(dataclasses.replace(boom, payload=0.0), key)
        with _cache_lock:  # plants are built on threads (sweeps)
            if len(_cache) >= _CACHE_SIZE:
                _cache.pop(next(iter(_cache)), None)
            _cache[key] = hit
    return hit


def _disk_key(key: tuple) -> str:
    """What a fit on disk is kept under: the boom and the kernels that decide the fit's last
    bits here (:func:`mjflex._platform.fingerprint`: numpy's SIMD features, OpenBLAS's kernel),
    so a cache folder shared between machines never serves one machine's fit to another."""
    from mjflex._platform import fingerprint

    return f"{key!r};{fingerprint()}"


def _fit_path(key: tuple):
    """Where a fit computed here is kept between processes: one file per boom and platform
    (:func:`_disk_key`), beside the compiled code, in the folder keyed on mjflex's sources and
    versions (:func:`mjflex._jit.cache_key`), so a change of the fit's code never reuses an old
    one; None where nothing can be cached."""
    import hashlib

    from mjflex._jit import CACHE_DIR

    if CACHE_DIR is None:
        return None
    digest = hashlib.sha256(_disk_key(key).encode()).hexdigest()[:16]
    return CACHE_DIR / f"hinge-fit-{digest}.json"


def _disk_fit(key: tuple) -> tuple | None:
    path = _fit_path(key)
    try:
        stored = json.loads(path.read_text()) if path is not None else None
    except (OSError, ValueError):  # none yet, or unreadable: fit again
        return None
    if not (isinstance(stored, dict) and stored.get("key") == _disk_key(key)):
        return None
    coefficients, worst = stored.get("coefficients"), stored.get("worst")
    if not (isinstance(coefficients, list) and all(isinstance(c, float) for c in coefficients)
            and isinstance(worst, float)):
        return None  # a damaged file: fit again
    return coefficients, worst


def _store_fit(key: tuple, coefficients: np.ndarray, worst: float) -> None:
    """Keep a fit on disk (written whole to a temporary file, then renamed: a reader never sees
    half of one)."""
    path = _fit_path(key)
    if path is None:
        return
    text = json.dumps({"key": _disk_key(key), "coefficients": [float(c) for c in coefficients],
                       "worst": float(worst)})
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError:  # a full or read-only disk: the fit is simply not kept
        tmp.unlink(missing_ok=True)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _new_distribution(boom: BoomParams, key) -> HingeDistribution:
    n = boom.links
    low, high = FIT_LINKS
    if n < low:
        return HingeDistribution("uniform", None, None,
                                 f"N = {n} < {low}: fewer hinges than the fit's 6 coefficients, "
                                 "one scale for every hinge")
    if n > high:
        return HingeDistribution("root correction", _frozen(root_correction(n)), None,
                                 f"N = {n} > {high}: the Euler-Maclaurin root correction alone "
                                 "(12/13, 8/7, 24/25 on hinges 1-3), no fit needed")
    stored = _STORED_FITS.get(key) or _disk_fit(key)
    if stored is not None:
        coefficients, worst = np.array(stored[0]), stored[1]
        how = "stored fit" if key in _STORED_FITS else "fitted for this boom"  # (or its copy)
    else:
        tuning = tune_hinge_scales(boom)
        coefficients, worst = tuning.coefficients, tuning.worst
        how = "fitted for this boom"
        _store_fit(key, coefficients, worst)
    scales = root_correction(n) * np.exp(hinge_basis(boom) @ coefficients)
    return HingeDistribution("fitted", _frozen(scales), float(worst),
                             f"{how}: root correction x cubic + 2 root terms, worst error "
                             f"{worst:.3f} of the tolerances at m_p = "
                             f"{', '.join(f'{m:g}' for m in FIT_PAYLOADS)} kg")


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
    w2 = linalg.eigh(np.diag(k), full[np.ix_(dofs, dofs)], eigvals_only=True,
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

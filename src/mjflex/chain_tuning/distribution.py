"""The per-hinge scales :mod:`mjflex.mjcf` builds the chain with (:func:`hinge_distribution`):
by the number of links, uniform, fitted (:func:`~mjflex.chain_tuning.fit.tune_hinge_scales`) or
the root correction alone; a fit stored here for the paper's boom, else computed once and kept in
memory and on disk beside the compiled code (keyed on the boom and the platform).
"""

from __future__ import annotations

import dataclasses
import threading
from dataclasses import dataclass

import numpy as np

from mjflex.chain_tuning.fit import FIT_PAYLOADS, hinge_basis, root_correction, tune_hinge_scales
from mjflex.params import BoomParams

__all__ = ["FIT_LINKS", "HingeDistribution", "hinge_distribution"]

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


def _disk_fit(key: tuple) -> tuple | None:
    """A fit computed here before (:mod:`mjflex._disk_cache`, keyed on the boom and the
    platform), or None."""
    from mjflex import _disk_cache

    stored = _disk_cache.load("hinge-fit", repr(key))
    if stored is None:
        return None
    coefficients, worst = stored.get("coefficients"), stored.get("worst")
    if not (isinstance(coefficients, list) and all(isinstance(c, float) for c in coefficients)
            and isinstance(worst, float)):
        return None  # a damaged file: fit again
    return coefficients, worst


def _store_fit(key: tuple, coefficients: np.ndarray, worst: float) -> None:
    from mjflex import _disk_cache

    _disk_cache.store("hinge-fit", repr(key), {"coefficients": [float(c) for c in coefficients],
                                               "worst": float(worst)})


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

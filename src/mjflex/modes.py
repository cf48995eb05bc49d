"""First-mode frequencies of the boom: exact beam theory against the models built from it."""

from __future__ import annotations

from mjflex.analytic import ArmModel
from mjflex.beam import exact_frequency
from mjflex.params import Params

__all__ = ["first_mode_report"]


def first_mode_report(params: Params) -> dict[str, float]:
    """First flexible frequency with the root clamped and the payload on [rad/s].

    ``exact_rad_s``: the uniform Euler-Bernoulli beam with a tip mass (:mod:`mjflex.beam`);
    ``one_mode_rad_s``: the one-mode assumed-mode model with θ locked, √(EI D1 / α1);
    ``one_mode_error_pct``: its error against the exact value.
    """
    b = params.boom
    exact = exact_frequency(b.length, b.mass, b.EI, b.payload)
    one_mode = ArmModel.from_params(params).clamped_frequency()
    return {
        "exact_rad_s": exact,
        "one_mode_rad_s": one_mode,
        "one_mode_error_pct": 100.0 * (one_mode / exact - 1.0),
    }

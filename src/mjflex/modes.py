"""First-mode frequencies of the boom: exact beam theory against the models built from it."""

from __future__ import annotations

from mjflex.analytic import ArmModel
from mjflex.beam import exact_frequency
from mjflex.mjcf import tune_chain
from mjflex.params import Params

__all__ = ["first_mode_report"]


def first_mode_report(params: Params) -> dict[str, float]:
    """First flexible frequency with the root clamped and the payload on [rad/s].

    ``exact_rad_s``: the uniform Euler-Bernoulli beam with a tip mass (:mod:`mjflex.beam`);
    ``one_mode_rad_s``: the one-mode assumed-mode model with θ locked, √(EI D1 / α1);
    ``one_mode_error_pct``: its error against the exact value;
    ``chain_rad_s``, ``chain_error_pct``: the tuned MuJoCo chain (generalised eigenproblem of its
    mass matrix against the hinge stiffness, :func:`mjflex.mjcf.chain_modes`);
    ``mac``: modal assurance criterion of the chain's first mode against φ1 (Eq. 10);
    ``chain_second_rad_s`` and ``first_mode_damping``: the chain's 2nd mode and the damping
    ratio its stiffness-proportional damping implies for the first.
    """
    b = params.boom
    exact = exact_frequency(b.length, b.mass, b.EI, b.payload)
    one_mode = ArmModel.from_params(params).clamped_frequency()
    chain = tune_chain(params)
    return {
        "exact_rad_s": exact,
        "one_mode_rad_s": one_mode,
        "one_mode_error_pct": 100.0 * (one_mode / exact - 1.0),
        "chain_rad_s": float(chain.omega[0]),
        "chain_error_pct": 100.0 * (float(chain.omega[0]) / exact - 1.0),
        "mac": chain.mac,
        "chain_second_rad_s": float(chain.omega[1]),
        "first_mode_damping": chain.first_mode_damping,
        "stiffness_scale": chain.stiffness_scale,
    }

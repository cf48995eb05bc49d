"""The mismatch of the stress suite's drawn cases (:mod:`mjflex.robustness_cases`): what the
truth of every uncertain parameter may be, and the draw.

Mismatch (:data:`MISMATCH`, on by default): the truth of every ``uncertain`` parameter
(:data:`mjflex.params.UNCERTAIN`) of a drawn case is drawn within its range around the preset's
value, while the controller's belief stays at the preset's value (``RunSpec.preset``: the
default belief, DESIGN "Belief and truth"). A factor multiplies the preset's value (a zero stays
zero: the paper's frictionless, zero-lap, ideal-supply plant keeps those), ``payload`` is drawn
in kilograms. Factors are rounded to 3 significant digits, EI's to 0.5 % steps (41 values: each
new EI costs the MuJoCo chain a hinge fit, ~0.8 s, kept in memory and on disk by
:mod:`mjflex.chain_tuning`, so the values recur and their fits are reused), payloads to 1 kg.
A draw the parameter checks refuse (e.g. ``friction_static`` below ``friction_coulomb``) is
drawn again from the same generator, so the redraw is deterministic too; :data:`MAX_REDRAWS`
refusals in a row raise.
"""

from __future__ import annotations

import numpy as np

from mjflex.params import UNCERTAIN, ParamError, Params

__all__ = ["MISMATCH", "MAX_REDRAWS", "draw_truth"]

MAX_REDRAWS = 100  # refused mismatch draws in a row before giving up

# name -> (low, high, reason): a factor on the preset's value, or for ``payload`` kilograms
MISMATCH: dict[str, tuple[float, float, str]] = {
    "beta_e": (0.6, 1.4, "±40 %: the effective bulk modulus of oil, hoses and entrained air is "
               "0.7-1.5 GPa on one machine with air content, temperature and pressure "
               "(Merritt 1967); the issue's range"),
    "flow_gain": (0.85, 1.15, "±15 %: rated flow tolerance of a proportional valve (±10 %) "
                  "plus viscosity and wear; the issue's range"),
    "friction_coulomb": (0.5, 2.0, "x0.5-2: seal friction changes by a factor 2 with wear, "
                         "temperature and pressure (Jelali & Kroll 2003); the issue's range"),
    "friction_static": (0.5, 2.0, "x0.5-2 as friction_coulomb, drawn apart but kept >= it "
                        "(a refused draw is drawn again)"),
    "friction_viscous": (0.5, 2.0, "x0.5-2 as friction_coulomb (oil viscosity with "
                         "temperature)"),
    "stribeck_velocity": (0.5, 2.0, "x0.5-2: seal Stribeck velocities spread over mm/s to "
                          "cm/s (Armstrong-Hélouvry et al. 1994)"),
    "leakage": (0.0, 3.0, "x0-3: from new seals (none) to a worn piston seal; the issue's "
                "range"),
    "valve_deadband": (0.5, 1.5, "±50 %: the overlap as ground and nulled, not as drawn "
                       "(the issue's range)"),
    "valve_bandwidth": (0.7, 1.3, "±30 %: a spool's response varies with amplitude, supply "
                        "pressure and oil temperature; the issue's range"),
    "valve_damping": (0.7, 1.3, "±30 %: the spool loop's damping, like its bandwidth, is a "
                      "tuned value that drifts"),
    "EI": (0.9, 1.1, "±10 %: section tolerances, welds and Young's modulus scatter; the "
           "issue's range (in 0.5 % steps: the chain fit of each value is reused)"),
    "structural_damping": (0.5, 2.0, "x0.5-2: damping ratios of welded steel structures "
                           "spread by a factor 2 with joints and amplitude"),
    "dead_volume": (0.7, 1.5, "x0.7-1.5: hose lengths and routing as built, not as drawn, and "
                    "hose expansion"),
    "pump_flow": (0.9, 1.05, "x0.9-1.05: a fixed pump's volumetric efficiency and drive "
                  "speed (the ideal supply, 0, stays ideal)"),
    "pump_max_flow": (0.85, 1.05, "x0.85-1.05: a variable pump's volumetric efficiency and "
                      "the engine or motor speed under load"),
    "pump_droop": (0.5, 2.0, "x0.5-2: the regulator's proportional band is a setting, not "
                   "in the data sheets (presets: handbook)"),
    "compensator_dp": (0.8, 1.2, "±20 %: compensator spring tolerance (PVG 32: 7 or 10 bar "
                       "springs)"),
    "counterbalance_band": (0.5, 1.5, "±50 %: published only as curves; spring and flow "
                            "dependent"),
    "payload": (0.0, 600.0, "0-600 kg (Table 1's range), unknown to the controller: its belief "
                "is the preset's nominal"),
}
assert set(MISMATCH) == set(UNCERTAIN), "every uncertain parameter has a mismatch range"


def _round3(x: float) -> float:
    """``x`` to 3 significant digits."""
    return float(f"{x:.3g}")


def draw_truth(base: Params, rng: np.random.Generator) -> tuple[Params, dict[str, float],
                                                                  dict[str, float | None]]:
    """The truth of every parameter of :data:`MISMATCH` drawn around ``base`` (the preset).

    Parameters
    ----------
    base : Params
        The preset's parameters (what the controller believes of the uncertain ones).
    rng : numpy.random.Generator
        The case's mismatch generator; a draw the parameter checks refuse is drawn again from
        it (deterministic), at most :data:`MAX_REDRAWS` times.

    Returns
    -------
    tuple
        ``(params, truth, factors)``: ``base`` with the drawn values, every drawn value by
        name (SI) and its factor over ``base``'s (``payload``: None, drawn in kg).

    Raises
    ------
    ParamError
        :data:`MAX_REDRAWS` draws in a row refused (the last refusal's message).
    """
    flat = base.flat()
    last: ParamError | None = None
    for _ in range(MAX_REDRAWS):
        factors: dict[str, float | None] = {}
        truth: dict[str, float] = {}
        for name, (low, high, _) in MISMATCH.items():
            u = float(rng.uniform(low, high))
            if name == "payload":
                factors[name], truth[name] = None, float(round(u))
            else:
                factors[name] = round(u * 200.0) / 200.0 if name == "EI" else _round3(u)
                truth[name] = float(flat[name]) * factors[name]
        try:
            return base.replace(**truth), truth, factors
        except ParamError as exc:
            last = exc
    raise ParamError(f"{MAX_REDRAWS} mismatch draws in a row refused; the last: {last}")

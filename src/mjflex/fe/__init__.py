"""An independent finite-element model of the boom (numpy/scipy only, no MuJoCo).

Euler-Bernoulli beam, uniform along its length (length l, mass m, bending stiffness EI from
:class:`~mjflex.params.BoomParams`), cut into ``n_elements`` Hermite-cubic elements of length
h = l / n_elements with the consistent mass matrix. Each node carries the transverse deflection
w and the slope w'. The payload is a point mass m_p at the tip: translational inertia only, as
the MuJoCo chain has it (its payload body has no rotary inertia to speak of).

Two boundary conditions:

- **clamped root** (cantilever): modes (:func:`clamped_free_modes`) and the static sag under
  gravity with the boom clamped at an angle θ (:func:`static_tip_sag`);
- **hinged root driven by a hub torque**: one rigid rotation θ (the angle of the root tangent)
  plus the elastic deflection w(x) measured from the rotating root tangent (clamped in that
  frame), linearised about the boom at rest at angle θ0 (:func:`hub_model`,
  :func:`hub_torque_response`). A material point at x then moves by u = x δθ + w(x) normal to
  the boom; the kinetic energy ½ ∫ u̇² dm gives M_θθ = J = m l²/3 + m_p l² (+ a hub inertia),
  M_θw = ∫ x N dm, M_ww the consistent mass; the torque acts on θ only.

Gravity (optional, along −Y with θ from the horizontal, as in the paper) enters in three ways:
the transverse component g cosθ per unit mass loads the boom; the axial component g sinθ
compresses it (for 0 < θ < π) with the force N(x) = −g sinθ (mass outboard of x), which adds the
geometric stiffness ∫ N w'δw' dx (the P-delta effect, ≈ 0.1 % of the sag at 30° here; MuJoCo's
chain has it since its gravity acts on the deformed chain); in the hub model, the weight moment
g cosθ (m l/2 + m_p l) falls as θ rises, a negative rotational stiffness −g sinθ (m l/2 + m_p l),
and the transverse weight couples θ and w.

Every integral is done by 4-point Gauss quadrature per element, exact for all integrands here
(polynomials of degree ≤ 7). With the consistent load vector, Hermite-cubic nodal deflections
of a statically loaded Euler-Bernoulli beam are exact (the element shape functions contain the
homogeneous solutions), so static sags equal the closed forms to round-off; frequencies
converge from above as h⁴ (Rayleigh-Ritz with a consistent mass).

Sign conventions: w > 0 is along the boom's upward normal (−sinθ, cosθ); a positive θ lifts the
boom, so gravity makes the sag negative, as the MuJoCo plant reports its tip deflection.

References
----------
Przemieniecki, *Theory of Matrix Structural Analysis* (1968), Ch. 5, 11 (beam element stiffness,
consistent mass, geometric stiffness). Timoshenko & Gere, *Theory of Elastic Stability* (1961),
§1.11 (beam-column), §2.10 (column buckling under its own weight, q l³/EI = 7.837). Blevins,
*Formulas for Natural Frequency and Mode Shape* (1979), Tables 8-1, 8-2.

The package's modules: :mod:`mjflex.fe.elements` (the Hermite-cubic element, the assembled
matrices, interpolation, the eigen-solver), :mod:`mjflex.fe.beam` (the boom clamped at the root,
and on a hinge driven by a hub torque) and :mod:`mjflex.fe.frame` (two beams on hinges held by
rigid links); every name below is importable from :mod:`mjflex.fe` itself.
"""

from mjflex.fe.beam import (
    HubModel,
    HubTorqueResponse,
    clamped_free_frequencies,
    clamped_free_modes,
    hinged_frequencies,
    hub_model,
    hub_torque_response,
    static_sag,
    static_tip_sag,
)
from mjflex.fe.elements import (
    DEFAULT_ELEMENTS,
    BeamMatrices,
    beam_matrices,
    interpolate,
    point_shape,
)
from mjflex.fe.frame import FramePoint, two_beam_frame_modes

__all__ = [
    "DEFAULT_ELEMENTS",
    "BeamMatrices",
    "HubModel",
    "HubTorqueResponse",
    "beam_matrices",
    "clamped_free_modes",
    "clamped_free_frequencies",
    "static_sag",
    "static_tip_sag",
    "hub_model",
    "hinged_frequencies",
    "hub_torque_response",
    "interpolate",
    "point_shape",
    "FramePoint",
    "two_beam_frame_modes",
]

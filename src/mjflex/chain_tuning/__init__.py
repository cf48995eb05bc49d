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

The package's modules: :mod:`mjflex.chain_tuning.chain` (the chain's linearised model, and the
same quantities of a compiled MuJoCo chain), :mod:`mjflex.chain_tuning.fit` (the errors against
beam theory and the fit) and :mod:`mjflex.chain_tuning.distribution` (the scales the generator
uses, in memory and on disk); every name below is importable from :mod:`mjflex.chain_tuning`.
"""

from mjflex.chain_tuning.chain import (
    SAG_ANGLE,
    chain_frequencies,
    chain_hinged_frequencies,
    chain_mass_matrix,
    chain_static_tip_sag,
    hinge_positions,
    mujoco_chain_frequencies,
    mujoco_static_tip_sag,
    set_hinge_stiffness,
)
from mjflex.chain_tuning.distribution import FIT_LINKS, HingeDistribution, hinge_distribution
from mjflex.chain_tuning.fit import (
    FIT_PAYLOADS,
    HINGED_TOLERANCE,
    SAG_TOLERANCE,
    TOLERANCES,
    ChainErrors,
    HingeTuning,
    chain_errors,
    hinge_basis,
    root_correction,
    tune_hinge_scales,
)

__all__ = [
    "FIT_PAYLOADS",
    "SAG_ANGLE",
    "TOLERANCES",
    "HINGED_TOLERANCE",
    "SAG_TOLERANCE",
    "ChainErrors",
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

"""Per-hinge stiffness of the chain (mjflex.chain_tuning): its chain model against MuJoCo and a
closed form, and the fitted distribution against the targets of issue 15, item 6."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from mjflex import beam, chain_tuning, fe
from mjflex.mjcf import load_model
from mjflex.params import Params

P = Params()
BOOM = P.boom
L, M, EI, G = BOOM.length, BOOM.mass, BOOM.EI, BOOM.gravity
DENSE = np.arange(0.0, 601.0, 50.0)  # kg: between and beyond the fitting payloads


@pytest.fixture(scope="module")
def tuned():
    return chain_tuning.tune_hinge_scales(BOOM)


@pytest.fixture(scope="module")
def mj400():
    return load_model(P)


def test_chain_mass_matrix_equals_mujocos(mj400):
    # Two independent constructions of the same kinetic energy: the closed-form integrals here
    # and MuJoCo's composite rigid bodies of the generated MJCF (1e-12: round-off only).
    model, _ = mj400
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    own = chain_tuning.chain_mass_matrix(BOOM, hub=True)
    np.testing.assert_allclose(full, own, rtol=0, atol=1e-12 * np.max(own))
    p0 = P.replace(payload=0.0, links=5)
    model0, _ = load_model(p0)
    data0 = mujoco.MjData(model0)
    mujoco.mj_forward(model0, data0)
    full0 = np.zeros((model0.nv, model0.nv))
    mujoco.mj_fullM(model0, data0, full0)
    own0 = chain_tuning.chain_mass_matrix(p0.boom, hub=True)
    np.testing.assert_allclose(full0, own0, rtol=0, atol=1e-12 * np.max(own0))


def test_chain_frequencies_equal_mjcf_chain_modes(mj400):
    model, tuning = mj400
    scales = tuning.stiffness_scales  # the generator's per-hinge distribution
    np.testing.assert_allclose(chain_tuning.chain_frequencies(BOOM, scales, 2), tuning.omega,
                               rtol=1e-10)
    np.testing.assert_allclose(chain_tuning.mujoco_chain_frequencies(model, BOOM.links, 2),
                               tuning.omega, rtol=1e-10)


def test_chain_tip_compliance_is_the_midpoint_rule():
    # Unit-scale hinges, tip load P, no axial load: tip = −P Σ h (l − x_j)² / EI, the midpoint
    # rule of ∫ (l − x)² dx, which for a quadratic misses exactly h² l / 12 (Euler-Maclaurin):
    # the chain is (h/2l)² = 0.25 % stiffer than the beam. Closed form to round-off.
    h = L / BOOM.links
    tiny = dataclasses.replace(BOOM, mass=1e-12)
    sag = chain_tuning.chain_static_tip_sag(tiny, np.ones(BOOM.links), 0.0, 400.0,
                                            axial_load=False)
    assert sag == pytest.approx(-400.0 * G * (L**3 / 3 - h**2 * L / 12) / EI, rel=1e-9)


@pytest.mark.parametrize("theta_deg", [30.0, 60.0])
def test_linearised_static_sag_matches_a_mujoco_static_solve(mj400, theta_deg):
    # MuJoCo solves the chain with its full kinematics; the linearised model with the axial
    # geometric stiffness differs by the hinge angles' second order, ~(sag/l) ≈ 2e-3 times the
    # sag's own small nonlinear part -> measured 2.5e-6; rel 2e-5 allowed.
    model, tuning = mj400
    th = math.radians(theta_deg)
    scales = tuning.stiffness_scales
    own = chain_tuning.chain_static_tip_sag(BOOM, scales, th)
    mj, hold = chain_tuning.mujoco_static_tip_sag(model, BOOM.links, th)
    assert own == pytest.approx(mj, rel=2e-5)
    # without the axial term the linear model misses the P-delta effect (~0.1 % at 30 deg)
    lin = chain_tuning.chain_static_tip_sag(BOOM, scales, th, axial_load=False)
    assert abs(lin / mj - 1) > 10 * abs(own / mj - 1)
    # and the holding torque is the weight moment of the sagging boom (FE, rel 1e-5)
    assert hold == pytest.approx(fe.hub_model(BOOM, th, gravity=True).holding_torque, rel=1e-5)


def test_todays_uniform_chain_misses_the_targets(mj400):
    # The problem solved: one scale (the generator's before the distribution, still its
    # stiffness_scale) leaves modes 2-3 at +0.52 % / +1.03 % (400 kg).
    _, tuning = mj400
    err = chain_tuning.chain_errors(BOOM, np.full(BOOM.links, tuning.stiffness_scale))
    i400 = list(chain_tuning.FIT_PAYLOADS).index(400.0)
    np.testing.assert_allclose(err.frequency[i400], [0.0, 5.19e-3, 1.032e-2], atol=5e-5)
    assert np.max(np.abs(err.normalised())) > 3.0


def test_tuned_distribution_meets_the_targets_on_a_dense_payload_grid(tuned):
    # Issue 15 item 6 at N = 10: modes 1-3 within 0.3 %, mode 1 within 0.1 % over 0-600 kg,
    # static sag at 30 deg within 0.5 % of the FE model; ours: hinged-free modes 1-3 within
    # 0.3 % of the FE model. Fitted at 4 payloads, checked at 13.
    assert tuned.worst < 1.0
    err = chain_tuning.chain_errors(BOOM, tuned.scales, DENSE)
    assert np.max(np.abs(err.frequency[:, 0])) < 1e-3
    assert np.max(np.abs(err.frequency[:, 1:3])) < 3e-3
    assert np.max(np.abs(err.hinged)) < 3e-3
    assert np.max(np.abs(err.sag)) < 5e-3
    # the root correction times a cubic in ln s and two root terms, every hinge within ±15 %
    assert tuned.coefficients.size == 6
    np.testing.assert_allclose(tuned.base[:3], [12 / 13, 8 / 7, 24 / 25], rtol=1e-15)
    assert np.all((tuned.scales > 0.85) & (tuned.scales < 1.15))


def test_tuned_distribution_on_mujoco_meets_the_targets(tuned):
    # The generated MJCF carries these scales (set_hinge_stiffness changes nothing); its modes
    # and static sag by MuJoCo itself, against the exact beam (modes) and the FE model (sag).
    for payload in (0.0, 300.0, 600.0):
        p = P.replace(payload=payload)
        model, _ = load_model(p)
        before = model.jnt_stiffness.copy()
        chain_tuning.set_hinge_stiffness(model, p.boom, tuned.scales)
        np.testing.assert_allclose(model.jnt_stiffness, before, rtol=1e-9)
        om = chain_tuning.mujoco_chain_frequencies(model, p.boom.links, 3)
        exact = [beam.exact_frequency(L, M, EI, payload, n) for n in (1, 2, 3)]
        err = om / np.array(exact) - 1
        assert abs(err[0]) < 1e-3 and np.all(np.abs(err) < 3e-3)
        sag, _ = chain_tuning.mujoco_static_tip_sag(model, p.boom.links, chain_tuning.SAG_ANGLE)
        assert sag == pytest.approx(fe.static_tip_sag(p.boom, chain_tuning.SAG_ANGLE),
                                    rel=5e-3)


def test_tuned_distribution_does_not_degrade_modes_4_and_5(tuned, mj400):
    # Fitting modes 1-3 must not buy them with the next modes: today's chain is 1.61 % / 1.90 %
    # stiff on modes 4 / 5; the fit gives 0.96 % / 1.91 %: mode 4 better, mode 5 within
    # 0.1 percentage point of today's.
    today = np.full(BOOM.links, mj400[1].stiffness_scale)
    err = chain_tuning.chain_errors(BOOM, tuned.scales, DENSE, n_modes=5, hinged_modes=1)
    err0 = chain_tuning.chain_errors(BOOM, today, DENSE, n_modes=5, hinged_modes=1)
    worst, worst0 = np.max(np.abs(err.frequency), axis=0), np.max(np.abs(err0.frequency), axis=0)
    assert worst[3] < worst0[3]
    assert worst[4] < worst0[4] + 1e-3


def test_a_fit_on_clamped_modes_alone_pulls_the_hinged_modes_soft():
    # Why the hinged-free modes are in the fit: a smooth cubic fitted to the clamped modes only
    # meets the targets yet leaves the hinged modes (the hub-torque transient's) 0.7-1.4 %
    # soft, where today's uniform chain is within 0.25 %.
    clamped_only = chain_tuning.tune_hinge_scales(BOOM, degree=3, root_hinges=0, correct_root=False,
                                                  hinged_modes=0)
    assert clamped_only.worst < 1.0
    err = chain_tuning.chain_errors(BOOM, clamped_only.scales, (0.0, 400.0))
    assert np.max(np.abs(err.hinged)) > 5e-3


def test_euler_maclaurin_end_correction_explains_the_root_hinges():
    # The midpoint rule's error at the clamped root, −(h²/24) f'(0) with f'(0) from three
    # hinges, is a compliance change of hinges 1-3 by +1/12, −1/8, +1/24 (s = 12/13, 8/7,
    # 24/25). Without any fitting this alone takes mode 1 from +0.08 % to < 0.002 % and mode 2
    # from +0.65 % to < 0.03 % (measured 0.001 %, 0.024 %) over 0-600 kg; mode 3 stays
    # ~0.3 %: the rest is the chain's mass discretisation, which the fit absorbs.
    s = chain_tuning.root_correction(BOOM.links)
    np.testing.assert_array_equal(s[3:], 1.0)
    err = chain_tuning.chain_errors(BOOM, s, DENSE)
    assert np.max(np.abs(err.frequency[:, 0])) < 2e-5
    assert np.max(np.abs(err.frequency[:, 1])) < 3e-4
    assert np.max(np.abs(err.sag)) < 2e-4


@pytest.mark.reference
def test_twenty_links_fit_better_than_ten():
    b20 = P.replace(links=20).boom
    t20 = chain_tuning.tune_hinge_scales(b20)
    # the chain's errors are O(h²): ~4x smaller than at N = 10 (worst 0.68 of the tolerances;
    # measured 0.067 at N = 20, where the root correction alone does nearly all of it)
    assert t20.worst < 0.2
    _assert_stored(b20, t20)


def _assert_stored(boom, fresh):
    # the generator's stored fit for the paper's boom is this fit (regenerate _STORED_FITS
    # from tune_hinge_scales(boom).coefficients and .worst if this fails). A fresh fit moves on
    # another machine: under OPENBLAS_CORETYPE = SandyBridge/Prescott/Zen and numpy's baseline
    # SIMD kernels the scales moved by at most 1.5e-8 relative and the worst error by 3.4e-8
    # (N = 20; N = 10: 1.3e-9, 1.2e-8); ~13x those
    dist = chain_tuning.hinge_distribution(boom)
    assert dist.kind == "fitted" and dist.reason.startswith("stored fit")
    np.testing.assert_allclose(dist.scales, fresh.scales, rtol=2e-7)
    assert dist.worst == pytest.approx(fresh.worst, rel=5e-7)


@pytest.mark.reference
def test_stored_fit_for_ten_links_is_a_fresh_fit(tuned):
    _assert_stored(BOOM, tuned)


def test_chain_hinged_frequencies_match_the_fe_model_for_the_uniform_chain(mj400):
    # today's chain on a free hinge (the pinned-free beam with the tip mass): within 0.25 %
    # of the FE model (measured −0.15 %, −0.16 %, −0.21 % at 400 kg); a stiff root spring turns
    # it into the clamped chain (same as chain_frequencies to 1e-6 at k_θ = 1e14 N·m/rad).
    scales = np.full(BOOM.links, mj400[1].stiffness_scale)
    hinged = chain_tuning.chain_hinged_frequencies(BOOM, scales, 3)
    np.testing.assert_allclose(hinged, fe.hinged_frequencies(BOOM, 3), rtol=2.5e-3)
    stiff = chain_tuning.chain_hinged_frequencies(BOOM, scales, 3, root_stiffness=1e14)
    np.testing.assert_allclose(stiff, chain_tuning.chain_frequencies(BOOM, scales, 3), rtol=1e-6)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="scales"):
        chain_tuning.chain_frequencies(BOOM, np.ones(3))
    with pytest.raises(ValueError, match="scales"):
        chain_tuning.chain_frequencies(BOOM, -np.ones(BOOM.links))
    with pytest.raises(ValueError, match="hinges"):
        chain_tuning.hinge_basis(BOOM, degree=9, root_hinges=2)

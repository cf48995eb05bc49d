"""The MJCF chain: tuning against beam theory, the committed model, names, clean stepping."""

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from textnumbers import assert_numbers_close

from mjflex import chain_tuning, fe
from mjflex.beam import exact_frequency
from mjflex.mjcf import chain_layout, chain_modes, load_model, model_xml, tune_chain
from mjflex.params import Params

ROOT = Path(__file__).resolve().parents[1]
SAG_ANGLE = math.radians(30.0)


@pytest.mark.parametrize("links", [10, 20], ids=["N10", "N20"])
@pytest.mark.parametrize("payload", [0.0, 200.0, 400.0, 600.0],
                         ids=["mp0", "mp200", "mp400", "mp600"])
def test_generated_chain_matches_the_beam(links, payload):
    # Issue 15 item 6, on the generated MJCF as MuJoCo sees it (mj_fullM, jnt_stiffness, a
    # static solve with its full kinematics): one set of hinge scales for every payload, modes
    # 1-3 within 0.3 % of the exact beam, mode 1 within 0.1 %, the static sag at 30 deg within
    # 0.5 % of the FE model. Measured at N = 10: +0.02-0.07 %, -0.20-0.03 %, -0.20-0.20 %,
    # sag -0.05 to -0.14 %; at N = 20 all within 0.02 %.
    p = Params().replace(links=links, payload=payload)
    model, tuning = load_model(p)
    b = p.boom
    exact = np.array([exact_frequency(b.length, b.mass, b.EI, payload, n) for n in (1, 2, 3)])
    err = chain_tuning.mujoco_chain_frequencies(model, links, 3) / exact - 1.0
    assert abs(err[0]) < 1e-3
    assert np.all(np.abs(err) < 3e-3)
    assert tuning.omega[0] == pytest.approx(exact[0], rel=1e-3)
    assert tuning.mac > 0.999
    sag, _ = chain_tuning.mujoco_static_tip_sag(model, links, SAG_ANGLE)
    assert sag == pytest.approx(fe.static_tip_sag(b, SAG_ANGLE), rel=5e-3)


def test_hinges_carry_the_distribution_and_it_does_not_depend_on_the_payload():
    # k_i = s_i EI / h with s_i from chain_tuning for the chain's N; the same s_i for every
    # payload, so a payload changed mid-run (MujocoPlant.set_payload) leaves the chain tuned.
    p = Params()
    b = p.boom
    dist = chain_tuning.hinge_distribution(b)
    assert dist.kind == "fitted"
    for payload in (0.0, 250.0, 600.0):
        model, tuning = load_model(p.replace(payload=payload))
        np.testing.assert_array_equal(tuning.stiffness_scales, dist.scales)
        np.testing.assert_allclose(model.jnt_stiffness[1:], dist.scales * b.EI / (b.length / 10),
                                   rtol=1e-9)
    # the uniform scale the distribution replaces is still tuned on mode 1 at 400 kg
    # (DESIGN: the midpoint-hinge chain with N = 10 is within ~0.3 % before tuning)
    assert abs(tuning.stiffness_scale - 1.0) < 3e-3


def test_distribution_by_number_of_links():
    # N < 6: the fit's 6 coefficients need as many hinges -> the uniform scale of before, tuned
    # on mode 1 at 400 kg; 6 <= N <= 40: fitted for that N; N > 40: the Euler-Maclaurin root
    # correction alone (within 0.01 of every tolerance there; a fit would cost seconds).
    for links in (2, 5):
        model, tuning = load_model(Params().replace(links=links))
        assert tuning.distribution.startswith("uniform")
        k = model.jnt_stiffness[1:]
        np.testing.assert_array_equal(k, k[0])
        np.testing.assert_array_equal(tuning.stiffness_scales, tuning.stiffness_scale)
        b = Params().replace(links=links, payload=400.0).boom
        exact = exact_frequency(b.length, b.mass, b.EI, 400.0)
        assert tuning.omega[0] == pytest.approx(exact, rel=1e-9)  # tuned there
    model, tuning = load_model(Params().replace(links=41))
    assert tuning.distribution.startswith("root correction")
    np.testing.assert_array_equal(tuning.stiffness_scales, chain_tuning.root_correction(41))
    b41 = Params().replace(links=41).boom
    err = chain_tuning.chain_errors(b41, tuning.stiffness_scales, (0.0, 600.0))
    assert np.max(np.abs(err.normalised())) < 0.02  # measured 0.008
    # a fit for an N without a stored one (N = 7 misses the targets: the chain is too coarse,
    # but the fit still improves on the uniform chain's worst error, 7.8 of the tolerances)
    b7 = Params().replace(links=7).boom
    dist = chain_tuning.hinge_distribution(b7)
    assert dist.kind == "fitted" and dist.reason.startswith("fitted for this boom")
    uniform = load_model(Params().replace(links=7))[1].stiffness_scale
    worst_uniform = np.max(np.abs(chain_tuning.chain_errors(b7, np.full(7, uniform)).normalised()))
    assert dist.worst < worst_uniform / 2  # measured 2.35 against 7.79


def test_distribution_is_cached_deterministic_and_stored_for_the_paper_boom():
    b = Params().replace(EI=1.25e8).boom  # not stored: fitted once, then from memory
    first = chain_tuning.hinge_distribution(b)
    again = chain_tuning.hinge_distribution(Params().replace(EI=1.25e8, payload=0.0).boom)
    assert again is first and first.reason.startswith("fitted for this boom")
    assert not first.scales.flags.writeable  # the cached array cannot be changed by a caller
    # the paper's boom needs no fit: the stored coefficients (checked against a fresh fit in
    # tests/test_chain_tuning.py), and the MJCF text is the same on every call
    assert chain_tuning.hinge_distribution(Params().boom).reason.startswith("stored fit")
    assert tune_chain(Params()).xml == tune_chain(Params()).xml


def test_without_gravity_the_sag_target_is_its_zero_gravity_limit():
    # g = 0: the sag is 0 on both sides; the fit takes the linear sag's relative error (the
    # g -> 0 limit), which for the paper's boom gives the same scales to 1e-6.
    p = Params().replace(gravity=0.0)
    model, tuning = load_model(p)
    assert tuning.distribution.startswith("fitted")
    np.testing.assert_allclose(tuning.stiffness_scales,
                               chain_tuning.hinge_distribution(Params().boom).scales, rtol=1e-6)


def test_model_xml_refuses_a_wrong_number_of_scales():
    with pytest.raises(ValueError, match="stiffness_scale"):
        model_xml(Params(), stiffness_scale=np.ones(9), damping_coeff=0.0)
    with pytest.raises(ValueError, match="stiffness_scale"):
        model_xml(Params(), stiffness_scale=-1.0, damping_coeff=0.0)


def test_structural_damping_ratio_at_mode_2_and_implied_mode_1():
    p = Params()
    tuning = tune_chain(p)
    model, _ = load_model(p)
    k = model.jnt_stiffness[1:]
    c = model.dof_damping[1:]
    assert np.ptp(k) > 0.2 * np.mean(k)  # per-hinge stiffness, damping proportional to each
    np.testing.assert_allclose(c / k, tuning.damping_coeff, rtol=1e-9)
    # ζ_n = b ω_n / 2: 0.5 % at mode 2 by construction, ~0.05 % left at mode 1 (DESIGN)
    assert 0.5 * tuning.damping_coeff * tuning.omega[1] == pytest.approx(0.005, rel=1e-9)
    assert tuning.first_mode_damping == pytest.approx(5.0e-4, rel=0.05)
    zero = load_model(p.replace(structural_damping=0.0))[0]
    assert np.all(zero.dof_damping == 0.0)


@pytest.mark.reference
def test_committed_model_equals_generator_output():
    # number by number at 5e-9 relative: under other OpenBLAS kernels and numpy's baseline SIMD
    # kernels the file came out identical (`python benchmarks/reference_spread.py --files`);
    # the 10 printed digits allow 5e-10 per number, and the knuckle boom's file, generated the
    # same way, moved by that much: 10x it
    committed = (ROOT / "models" / "flexarm.xml").read_text(encoding="utf-8")
    assert_numbers_close(tune_chain(Params()).xml, committed, 5e-9,
                         "models/flexarm.xml is stale (regenerate with `mjflex model --out "
                         "models/flexarm.xml`)")


def test_committed_model_names_and_clean_stepping():
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "flexarm.xml"))
    names = {"theta", *(f"flex_{i}" for i in range(1, 11))}
    assert {model.joint(i).name for i in range(model.njnt)} == names
    for kind, name in (("body", "payload"), ("site", "cyl_base"), ("site", "cyl_pin"),
                       ("tendon", "cylinder"), ("actuator", "cylinder")):
        getattr(model, kind)(name)  # raises KeyError if missing
    for i in range(model.nbody):
        assert model.body(i).name, f"body {i} unnamed"
    for i in range(model.ngeom):
        assert model.geom(i).name, f"geom {i} unnamed"
    # Hold the boom with a constant cylinder force for 2 s: no MuJoCo warning may fire.
    data = mujoco.MjData(model)
    data.qpos[0] = 0.6
    data.ctrl[0] = 6.0e4
    for _ in range(20000):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("mount", ["hub", "beam"])
def test_generator_builds_both_mounts(mount):
    model, _ = load_model(Params().replace(mount=mount))
    pin_body = model.site_bodyid[model.site("cyl_pin").id]
    expected = "root" if mount == "hub" else "seg_1"  # l1 = 1 m lies in [h/2, 3h/2]
    assert model.body(pin_body).name == expected


def test_chain_modes_have_sorted_frequencies_and_unit_tip():
    p = Params()
    model, _ = load_model(p.replace(structural_damping=0.0))
    modes = chain_modes(model, chain_layout(p.boom), 3)
    assert np.all(np.diff(modes.omega) > 0)
    np.testing.assert_allclose(modes.shapes[:, -1], 1.0)

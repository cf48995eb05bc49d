"""The knuckle boom (models/knuckle_boom.xml): generated file, structure, and its modes with the
cylinders locked against an independent Euler-Bernoulli finite-element model of the frame."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from textnumbers import assert_numbers_close

from mjflex import fe
from mjflex.knuckle import (
    MODEL_PATH,
    KnuckleBoom,
    attachment_correction,
    box_section,
    cylinder_lengths,
    knuckle_xml,
    locked_modes,
)

KB = KnuckleBoom()
P = fe.FramePoint
# the two cylinders as rigid two-force links: column -> boom lug, boom lug -> jib lever
LINKS = [(P(0, *KB.boom_base), P(1, *KB.boom_pin)), (P(1, *KB.jib_base), P(2, *KB.jib_pin))]
# rest; both beams straight; boom up, jib folded; boom low, jib up (within both strokes)
POSES = [KB.rest, (0.0, 0.0), (math.radians(60.0), math.radians(-55.0)),
         (math.radians(-3.0), math.radians(18.0))]


@pytest.fixture(scope="module")
def committed() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))


def _pose(model: mujoco.MjModel, kb: KnuckleBoom, theta: float, knuckle: float) -> np.ndarray:
    q = model.key_qpos[0].copy()
    q[model.jnt_qposadr[model.joint("theta").id]] = theta
    q[model.jnt_qposadr[model.joint("knuckle").id]] = knuckle
    return q


# The generated file's numbers on another machine: its damping comes from an eigenproblem
# (LAPACK through OpenBLAS, whose kernel the CPU picks) and its jib's stiffness from a fit. Under
# OPENBLAS_CORETYPE = SandyBridge/Prescott/Nehalem/Zen, numpy's baseline SIMD kernels and a
# 1-ulp change of both beams' EI, at most 5.2e-10 relative (the last of the 10 printed digits
# of two dampings; `python benchmarks/reference_spread.py --files`): 10x that.
GENERATED_RTOL = 5e-9


@pytest.mark.reference
def test_committed_file_is_the_generator_output():
    assert_numbers_close(knuckle_xml(), MODEL_PATH.read_text(encoding="utf-8"), GENERATED_RTOL,
                         "models/knuckle_boom.xml is stale (python -c 'from mjflex.knuckle "
                         "import write_knuckle; write_knuckle()')")


def test_structure_names_and_declarations(committed):
    m = committed
    assert m.nv == 2 + KB.boom_links + KB.jib_links
    joints = [m.joint(j).name for j in range(m.njnt)]
    assert joints[0] == "theta" and joints[1 + KB.boom_links] == "knuckle"
    assert joints[1:1 + KB.boom_links] == [f"boom_flex_{i}" for i in range(1, 11)]
    assert [m.actuator(i).name for i in range(m.nu)] == ["cyl_boom", "cyl_jib"]
    # the mass is the sum of both beams and the payload, as generated from the box sections
    assert float(m.body_mass.sum()) == pytest.approx(KB.boom_mass + KB.jib_mass + KB.payload,
                                                     rel=1e-12)
    ei, mu = box_section(0.30, 0.20, 0.006)
    assert KB.boom_EI == pytest.approx(ei, rel=1e-3) and KB.boom_mass == pytest.approx(
        6.0 * mu, rel=1e-3)
    # stroke = the tendon ranges = the cylinder lengths at the angle limits (straight beams)
    lo, hi = m.tendon_range[m.tendon("cyl_boom").id]
    assert (lo, hi) == pytest.approx([cylinder_lengths(KB, t, KB.rest[1])[0]
                                      for t in KB.theta_range], rel=1e-9)
    assert not m.tendon_limited.any()  # the layer's end stops act, not MuJoCo's limits
    # MuJoCo's tendon length at the rest keyframe (straight) is the geometry's
    d = mujoco.MjData(m)
    d.qpos[:] = _pose(m, KB, *KB.rest)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.actuator_length, cylinder_lengths(KB, *KB.rest), rtol=1e-12)


def test_timestep_is_inside_the_stability_limit(committed):
    # semi-implicit Euler on the hinge springs is stable for ω dt < 2 (the dampers are implicit
    # with implicitfast); the highest locked mode leaves a margin of 1.7
    w_max = locked_modes(committed)[-1]
    assert w_max * committed.opt.timestep < 1.2  # measured 1.17


def test_frame_fe_converges_and_has_the_rigid_boom_limit():
    # the reference itself: the link ends sit at nodes, so the mesh converges like the clamped
    # beam (h^4): 20 and 40 elements per beam agree to 1e-7 on modes 1-2 (measured 3e-8);
    # with a boom 1e8 x stiffer the jib is a clamped-free beam with its tip mass (its lever is
    # at the knuckle: locked cylinder = clamped root): fe.clamped_free_frequencies to 1e-6
    # (measured 1.6e-8 / 1.1e-7, falling as 1/stiffness: the boom is not quite rigid)
    b, j = KB.boom(), KB.jib()
    w20 = fe.two_beam_frame_modes(b, j, *KB.rest, LINKS, 2, 20)
    w40 = fe.two_beam_frame_modes(b, j, *KB.rest, LINKS, 2, 40)
    np.testing.assert_allclose(w20, w40, rtol=1e-7)
    stiff = dataclasses.replace(b, EI=b.EI * 1e8)
    w = fe.two_beam_frame_modes(stiff, j, *KB.rest, LINKS, 2, 40)
    np.testing.assert_allclose(w, fe.clamped_free_frequencies(j, 2, 40), rtol=1e-6)


@pytest.mark.parametrize("payload", [0.0, 500.0, 1000.0], ids=["mp0", "mp500", "mp1000"])
def test_locked_modes_match_the_frame_fe(committed, payload):
    # The knuckle boom with both cylinders locked (rigid links): MuJoCo's chain (mj_fullM, the
    # hinge stiffness, the tendons' Jacobian as the links' constraint) against the
    # Euler-Bernoulli FE frame of mjflex.fe.two_beam_frame_modes (independent: Hermite
    # elements, the beams' continuous mass, its own kinematics of the frame). Tolerance 0.3 %
    # on modes 1-2 (measured: mode 1 +0.05..+0.21 %, mode 2 +0.02..+0.08 %, the chain's
    # discretisation: O(h^2), see the next test) at four poses across both strokes.
    kb = dataclasses.replace(KB, payload=payload)
    model = committed if payload == KB.payload else mujoco.MjModel.from_xml_string(
        knuckle_xml(kb))
    for theta, knuckle in POSES:
        chain = locked_modes(model, _pose(model, kb, theta, knuckle), 2)
        ref = fe.two_beam_frame_modes(kb.boom(), kb.jib(), theta, knuckle, LINKS, 2, 40)
        err = chain / ref - 1.0
        assert np.all(np.abs(err) < 3e-3), (theta, knuckle, err)
        assert np.all(err > -5e-4)  # the chain is stiff, as a discretisation from above


def test_locked_modes_converge_with_the_chain():
    # twice the links (20 + 16, h halved; lugs still at segment centres): the error falls
    # ~O(h^2) or faster, to within 0.03 % of the FE frame (measured 0.001 / 0.009 %)
    kb = dataclasses.replace(KB, boom_links=20, jib_links=16, timestep=2.5e-5)
    model = mujoco.MjModel.from_xml_string(knuckle_xml(kb, damping_coeff=0.0))
    coarse = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    for theta, knuckle in POSES[:2]:
        ref = fe.two_beam_frame_modes(kb.boom(), kb.jib(), theta, knuckle, LINKS, 2, 40)
        fine = locked_modes(model, _pose(model, kb, theta, knuckle), 2) / ref - 1.0
        base = locked_modes(coarse, _pose(coarse, KB, theta, knuckle), 2) / ref - 1.0
        assert np.all(np.abs(fine) < 3e-4), fine
        assert abs(fine[0]) < 0.25 * abs(base[0])


def test_attachment_correction():
    # Euler-Maclaurin at an interior kink: the compliance changes +1/12, -1/8, +1/24 mirrored
    # on both sides; on a piecewise-linear f (a point force's moment M with M-bar linear) the
    # corrected midpoint rule of the piecewise-quadratic f = M M-bar is exact
    n, h, kink = 10, 0.6, 3.6
    s = attachment_correction(n, h, [kink])
    x = (np.arange(n) + 0.5) * h
    length = n * h

    def f(t):  # M = M-bar: a triangle peaking at the kink, f = M^2 (EI = 1)
        m = np.where(t < kink, t / kink, (length - t) / (length - kink))
        return m**2

    exact = kink / 3.0 + (length - kink) / 3.0
    assert float(np.sum(h * f(x) / s)) == pytest.approx(exact, rel=1e-12)
    assert float(np.sum(h * f(x))) != pytest.approx(exact, rel=1e-3)  # uncorrected misses
    with pytest.raises(ValueError, match="segment centre"):
        attachment_correction(n, h, [1.0])

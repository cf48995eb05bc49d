"""The MJCF chain: tuning against beam theory, the committed model, names, clean stepping."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjflex.beam import exact_frequency
from mjflex.mjcf import chain_layout, chain_modes, load_model, tune_chain
from mjflex.params import Params

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("links", [10, 20], ids=["N10", "N20"])
@pytest.mark.parametrize("payload", [0.0, 400.0, 600.0], ids=["mp0", "mp400", "mp600"])
def test_chain_first_mode_matches_exact_beam(links, payload):
    # One stiffness scale tuned at 400 kg; the other payloads test the chain's mass distribution.
    p = Params().replace(links=links, payload=payload)
    tuning = tune_chain(p)
    b = p.boom
    exact = exact_frequency(b.length, b.mass, b.EI, payload)
    assert tuning.omega[0] == pytest.approx(exact, rel=3e-3)  # within 0.3 %
    assert tuning.mac > 0.999


def test_untuned_midpoint_chain_is_already_close():
    # DESIGN: the midpoint-hinge chain with N = 10 is within ~0.3 % before tuning.
    assert abs(tune_chain(Params()).stiffness_scale - 1.0) < 3e-3


def test_structural_damping_ratio_at_mode_2_and_implied_mode_1():
    p = Params()
    tuning = tune_chain(p)
    model, _ = load_model(p)
    k = model.jnt_stiffness[1:]
    c = model.dof_damping[1:]
    np.testing.assert_allclose(c / k, tuning.damping_coeff, rtol=1e-9)
    # ζ_n = b ω_n / 2: 0.5 % at mode 2 by construction, ~0.05 % left at mode 1 (DESIGN)
    assert 0.5 * tuning.damping_coeff * tuning.omega[1] == pytest.approx(0.005, rel=1e-9)
    assert tuning.first_mode_damping == pytest.approx(5.0e-4, rel=0.05)
    zero = load_model(p.replace(structural_damping=0.0))[0]
    assert np.all(zero.dof_damping == 0.0)


def test_committed_model_equals_generator_output():
    committed = (ROOT / "models" / "flexarm.xml").read_text(encoding="utf-8")
    assert committed == tune_chain(Params()).xml, (
        "models/flexarm.xml is stale: regenerate with `mjflex model --out models/flexarm.xml`")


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

"""Results kept on disk between processes (mjflex._disk_cache): what is read back is what was
computed, a damaged or foreign file is computed again, and a cached design is the fresh one."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mjflex import _disk_cache


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    import mjflex._jit

    monkeypatch.setattr(mjflex._jit, "CACHE_DIR", tmp_path)
    return tmp_path


def test_a_stored_value_reads_back_under_its_key_only(cache_dir):
    value = {"x": [0.1, 1 / 3, 2.0**-40], "n": 3}
    _disk_cache.store("thing", "k1", value)
    assert _disk_cache.load("thing", "k1") == value  # floats round-trip exactly (repr)
    assert _disk_cache.load("thing", "k2") is None
    assert _disk_cache.load("other", "k1") is None
    (path,) = cache_dir.glob("thing-*.json")
    assert not list(cache_dir.glob("*.tmp"))
    stored = json.loads(path.read_text())
    stored["key"] = "k1;simd=another machine"  # a file copied from elsewhere is not ours
    path.write_text(json.dumps(stored))
    assert _disk_cache.load("thing", "k1") is None
    path.write_text('{"key": ')  # a half-written or damaged file
    assert _disk_cache.load("thing", "k1") is None


def test_a_full_or_read_only_disk_keeps_nothing_and_raises_nothing(cache_dir, monkeypatch):
    def refuse(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("pathlib.Path.write_text", refuse)
    _disk_cache.store("thing", "k", {"a": 1.0})
    monkeypatch.undo()
    assert not list(cache_dir.iterdir())


def test_the_observer_design_read_from_disk_is_the_one_computed(cache_dir):
    from mjflex.controllers.estimation import design_observer
    from mjflex.controllers.nominal import NominalModel
    from mjflex.params import Params

    model = NominalModel(Params())
    theta = math.radians(60.0)
    fresh = design_observer(model.arm, theta, model.sag(theta), 1e-3)
    assert len(list(cache_dir.glob("observer-*.json"))) == 1
    again = design_observer(model.arm, theta, model.sag(theta), 1e-3)
    assert np.array_equal(again.gain, fresh.gain) and np.array_equal(again.poles, fresh.poles)
    # a damaged file is solved again, to the same numbers
    (path,) = cache_dir.glob("observer-*.json")
    path.write_text(json.dumps({"key": json.loads(path.read_text())["key"],
                                "value": {"gain": [1.0], "re": [], "im": []}}))
    redone = design_observer(model.arm, theta, model.sag(theta), 1e-3)
    assert np.array_equal(redone.gain, fresh.gain)
    # the design against the closed loop it promises: poles of (I - L C) Φ, continuous-equivalent
    assert np.all(fresh.poles.real < 0.0)


def test_chain_modes_equal_scipys_generalised_eigenproblem():
    # chain_modes solves K v = ω² M v with numpy alone (no SciPy import at a plant's start-up);
    # against scipy.linalg.eigh on the same matrices, to round-off (measured 6e-13 relative)
    import mujoco
    from scipy import linalg

    from mjflex.mjcf import _compile, chain_layout, chain_modes, model_xml
    from mjflex.params import Params

    p = Params()
    model = _compile(model_xml(p, stiffness_scale=1.0, damping_coeff=0.0))
    modes = chain_modes(model, chain_layout(p.boom), 2)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    w2 = linalg.eigh(np.diag(model.jnt_stiffness[1:]), full[1:, 1:], eigvals_only=True,
                     subset_by_index=[0, 1])
    np.testing.assert_allclose(modes.omega, np.sqrt(w2), rtol=1e-10)

"""Headless out of the box (issue 19, item 4): rendering with ``MUJOCO_GL`` unset and no display
(EGL, then OSMesa, found by the env), pickling and deep copies that step on bit for bit, and
actions of the wrong shape or kind refused with a ``ValueError``.

The rendering tests run in fresh interpreters with a cleaned environment (no ``DISPLAY``,
``WAYLAND_DISPLAY``, ``MUJOCO_GL``, ``PYOPENGL_PLATFORM``), so nothing of this process matters.
Whether a backend works on the machine is found independently, by rendering with MuJoCo alone
(``MUJOCO_GL`` set to it); EGL is made to fail on purpose by pointing glvnd at no vendor
(``__EGL_VENDOR_LIBRARY_FILENAMES``)."""

import copy
import functools
import math
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import mjflex  # noqa: E402
from mjflex.gym import FlexBoomEnv, FlexBoomVectorEnv  # noqa: E402
from mjflex.timeline import Move, PayloadChange, Timeline, TipForce  # noqa: E402

AutoresetMode = gymnasium.vector.AutoresetMode
_GL_VARS = ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM",
            "__EGL_VENDOR_LIBRARY_FILENAMES")
NO_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": os.devnull}  # glvnd: no EGL vendor at all


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter: no display and no GL variables, then ``env``."""
    clean = {k: v for k, v in os.environ.items() if k not in _GL_VARS}
    clean.update(env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=clean, check=False, timeout=300)


_MUJOCO_ONLY = """
import mujoco
m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
r = mujoco.Renderer(m, 16, 16)
r.update_scene(mujoco.MjData(m))
print("rendered", r.render().shape)
r.close()
"""


@functools.cache
def _works(backend: str, no_egl: bool = False) -> bool:
    """Whether MuJoCo alone renders here with ``MUJOCO_GL=backend`` (no mjflex involved)."""
    res = _python(_MUJOCO_ONLY, MUJOCO_GL=backend, **(NO_EGL if no_egl else {}))
    return res.returncode == 0 and "rendered (16, 16, 3)" in res.stdout


_CHECK = """
import sys, warnings
import gymnasium, mjflex
from gymnasium.utils.env_checker import check_env
from mjflex.gym import RenderError
env = gymnasium.make(mjflex.GYM_ID, render_mode="rgb_array", duration=0.05,
                     render_size=(120, 160)).unwrapped
try:
    env.reset(seed=0)
    frame = env.render()
except RenderError as exc:
    print("ERROR", exc)
    raise SystemExit(0)
boom = (frame[..., 0] > 100) & (frame[..., 2] < 80)  # the orange boom
print("FRAME", frame.shape, frame.dtype, int(boom.sum()))
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    check_env(env)  # renders this env, and one made from its spec for every render mode
print("CHECKED", [str(w.message) for w in caught if "gymnasium" in w.filename])
print("LOADED", "mujoco.egl" in sys.modules, "mujoco.osmesa" in sys.modules)
env.close()
"""


def _frame_and_check(out: str) -> tuple[bool, bool]:
    """The checker passed on a real frame of the boom; returns (EGL, OSMesa) loaded here."""
    assert out.startswith("FRAME (120, 160, 3) uint8"), out
    assert int(out.split()[5]) > 50, out  # the boom is in the picture
    assert "CHECKED []" in out, out  # no warning of gymnasium's checker
    loaded = out.split("LOADED")[1].split()
    return loaded[0] == "True", loaded[1] == "True"


def test_check_env_renders_headless_with_mujoco_gl_unset():
    egl, osmesa = _works("egl"), _works("osmesa")
    if not (egl or osmesa):
        pytest.skip("neither EGL nor OSMesa can render on this machine (MuJoCo alone fails with "
                    "MUJOCO_GL=egl and MUJOCO_GL=osmesa): nothing to fall back to")
    res = _python(_CHECK)
    assert res.returncode == 0, res.stderr[-3000:]
    # EGL first, when it works; OSMesa otherwise; only the chosen one is loaded here
    assert _frame_and_check(res.stdout) == ((True, False) if egl else (False, True))


def test_egl_failing_falls_back_to_osmesa_else_a_clear_error():
    if _works("egl", no_egl=True):
        pytest.skip("EGL here does not go through glvnd: cannot make it fail on purpose")
    res = _python(_CHECK, **NO_EGL)
    assert res.returncode == 0, res.stderr[-3000:]
    out = res.stdout
    if _works("osmesa", no_egl=True):
        # the failed EGL attempt (in its own process) left nothing behind that stops OSMesa
        assert _frame_and_check(out) == (False, True)
    else:
        assert out.startswith("ERROR render_mode='rgb_array' needs an OpenGL context and none "
                              "could be made (MUJOCO_GL=unset and no display, so mjflex tried "
                              "EGL: "), out
        assert "; OSMesa: " in out and "libosmesa6" in out and "MUJOCO_GL=egl" in out, out
        egl_why = out.split("EGL: ", 1)[1].split("; OSMesa: ")[0]
        assert "EGL" in egl_why, out  # the child's own error, e.g. no EGL device display


_ERROR_ONLY = """
import sys
from mjflex.gym import FlexBoomEnv, RenderError
env = FlexBoomEnv(render_mode="rgb_array", render_size=(60, 80))
env.reset(seed=0)
try:
    env.render()
except RenderError as exc:
    print("ERROR", exc)
else:
    print("FRAME")
print("LOADED", "mujoco.egl" in sys.modules, "mujoco.osmesa" in sys.modules)
"""


@pytest.mark.parametrize("env", [{"DISPLAY": ":97"}, {"MUJOCO_GL": "glfw"}],
                         ids=["a-display", "mujoco-gl-set"])
def test_no_fallback_with_a_display_or_mujoco_gl_set(env):
    # a display that does not answer, or GLFW asked for by name: MuJoCo's own choice fails,
    # and the env says so instead of trying EGL or OSMesa behind the user's back
    res = _python(_ERROR_ONLY, **env)
    assert res.returncode == 0, res.stderr[-3000:]
    out = res.stdout
    gl = env.get("MUJOCO_GL", "unset")
    assert out.startswith(f"ERROR render_mode='rgb_array' needs an OpenGL context and none "
                          f"could be made (MUJOCO_GL={gl}: "), out
    assert "LOADED False False" in out, out


# --- pickling -----------------------------------------------------------------------------
_EVENTS = Timeline((Move(0.0, math.radians(40.0)), Move(0.08, math.radians(30.0))),
                   (PayloadChange(0.03, 300.0), TipForce(0.05, 200.0, -300.0, 0.04)))


def _lockstep(envs, actions) -> int:
    """Step ``envs`` with the same actions; all must return the same, bit for bit. Returns
    the number of steps taken (to the first episode end)."""
    for k, a in enumerate(actions):
        outs = [env.step(a) for env in envs]
        for out in outs[1:]:
            for x, y in zip(outs[0][:4], out[:4], strict=True):
                np.testing.assert_array_equal(x, y, err_msg=f"step {k}")
            assert out[4] == outs[0][4], k
        if outs[0][2] or outs[0][3]:
            return k + 1
    return len(actions)


@pytest.mark.parametrize("fields", [
    {},
    {"preset": "realistic", "randomize": True},  # sensor noise: its RNG goes along
    {"scenario": _EVENTS, "theta0": math.radians(35.0)},  # payload changed, tip force on
], ids=["paper", "realistic-noise", "events"])
def test_env_pickles_and_deep_copies_and_steps_on_bit_identically(fields):
    # the defaults: 0.02 s (20 ticks) a step, an episode of 8 steps (7 x 20 ticks and 10)
    env = FlexBoomEnv(duration=0.15, **fields)
    env.log = True
    env.reset(seed=3)
    acts = np.random.default_rng(0).uniform(-0.3, 0.3, (10, 1))
    for a in acts[:3]:  # 60 ticks: the events' tick 30 and 50 are behind, the tip force acts
        env.step(a)
    restored = pickle.loads(pickle.dumps(env))
    deep = copy.deepcopy(env)
    assert restored.plant is not env.plant and deep.plant is not env.plant
    for other in (restored, deep):  # the command held (the next step sets a new one)
        np.testing.assert_array_equal(other.plant.stepper.spool, env.plant.stepper.spool)
    assert _lockstep([env, restored, deep], acts[3:]) == 5  # 90 ticks to the truncation
    for other in (restored, deep):
        for name in ("theta", "tip_deflection", "p1", "spool"):
            np.testing.assert_array_equal(getattr(other.trajectory(), name),
                                          getattr(env.trajectory(), name), err_msg=name)
        np.testing.assert_array_equal(other.trajectory().extra["payload"],
                                      env.trajectory().extra["payload"])
    # a new episode goes on from the same RNG (randomised payload, sensor seed)
    first = [e.reset()[0] for e in (env, restored, deep)]
    np.testing.assert_array_equal(first[1], first[0])
    np.testing.assert_array_equal(first[2], first[0])
    assert _lockstep([env, restored, deep], acts[:4]) == 4  # 80 ticks


def test_env_pickles_before_reset_after_its_end_and_wrapped():
    fresh = pickle.loads(pickle.dumps(FlexBoomEnv(duration=0.2)))
    assert fresh.plant is None
    ref = FlexBoomEnv(duration=0.2)
    np.testing.assert_array_equal(fresh.reset(seed=5)[0], ref.reset(seed=5)[0])
    assert _lockstep([fresh, ref], np.full((11, 1), 0.2)) == 10  # 10 steps of 0.02 s: truncated
    over = pickle.loads(pickle.dumps(fresh))
    with pytest.raises(RuntimeError, match="call reset"):
        over.step(np.array([0.0]))
    made = gymnasium.make(mjflex.GYM_ID, duration=0.4)
    made.reset(seed=1)
    copied = pickle.loads(pickle.dumps(made))
    assert _lockstep([made, copied], np.full((21, 1), -0.1)) == 20


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_pickles_and_steps_on_bit_identically(mode, monkeypatch):
    # crane 0 runs onto its end stop again and again, crane 2 logs (books its own ticks),
    # crane 1 ticks in the lane; episodes of 3 steps (20, 20 and 10 ticks). Between steps the
    # lane holds no state (each sub-env has its own back), so the copies are made from the
    # sub-envs' own state after steps whose ticks the lane booked
    vec = FlexBoomVectorEnv(3, duration=0.05, randomize=True, theta0=math.radians(16.0),
                            autoreset_mode=mode)
    vec.envs[2].log = True
    vec.reset(seed=4)
    own = {id(env): 0 for env in vec.envs}  # the ticks each sub-env booked itself
    end = FlexBoomEnv._end

    def counting(self, *args, **kwargs):
        if id(self) in own:
            own[id(self)] += 1
        return end(self, *args, **kwargs)

    monkeypatch.setattr(FlexBoomEnv, "_end", counting)
    acts = np.random.default_rng(1).uniform(-0.4, 0.4, (15, 3, 1))
    acts[:, 0] = -1.0
    acts[:3, 2] = 0.3  # up, away from the lower stop: crane 2 ends its first episode by time
    for a in acts[:3]:  # crane 1's and 2's first episode, to its truncation
        vec.step(a)
    assert vec._lane.on.tolist() == [False, False, False]
    # crane 1 booked only its last tick itself (the lane the other 49), crane 2 all 50
    assert [own[id(env)] for env in vec.envs[1:]] == [1, 50]
    copies = [pickle.loads(pickle.dumps(vec)), copy.deepcopy(vec)]
    ends = 0
    for k, a in enumerate(acts[3:]):
        outs = [v.step(a) for v in (vec, *copies)]
        for out in outs[1:]:
            for x, y in zip(outs[0][:4], out[:4], strict=True):
                np.testing.assert_array_equal(x, y, err_msg=f"step {k}")
            np.testing.assert_array_equal(out[4]["t"], outs[0][4]["t"], err_msg=f"step {k}")
        ends += int(outs[0][2].sum() + outs[0][3].sum())
    assert ends >= 4  # autoresets happened after the copy


# --- actions --------------------------------------------------------------------------------
_RULE = r"action must be \[u\]: an array of shape \(1,\) holding one finite number u in \[-1, 1\]"


@pytest.mark.parametrize(("action", "got"), [
    (np.array([0.1, 0.2]), r"got shape \(2,\)"),
    (0.5, r"got shape \(\)"),
    (np.float64(0.5), r"got shape \(\)"),
    (np.array([[0.5]]), r"got shape \(1, 1\)"),
    ([], r"got shape \(0,\)"),
    ("0.5", r"got str '0.5'"),
    (["0.5"], r"got list \['0.5'\]"),
    ([True], r"got list \[True\]"),
    (None, r"got NoneType None"),
    ([[0.1], [0.1, 0.2]], r"got list"),
    (np.array([np.nan]), r"got nan"),
    ([np.inf], r"got inf"),
    ((-np.inf,), r"got -inf"),
])
def test_a_bad_action_is_a_value_error_and_changes_nothing(action, got):
    # 10 steps of 0.02 s: the bad action spends no step (nor tick), the 10th truncates
    env, ref = FlexBoomEnv(duration=0.2), FlexBoomEnv(duration=0.2)
    env.reset(seed=0)
    ref.reset(seed=0)
    env.step(np.array([0.2]))
    ref.step(np.array([0.2]))
    before = env.plant.get_state()
    with pytest.raises(ValueError, match=f"{_RULE}.*; {got}"):
        env.step(action)
    np.testing.assert_array_equal(env.plant.get_state(), before)
    assert _lockstep([env, ref], np.full((10, 1), 0.1)) == 9


def test_good_actions_of_any_numeric_kind_and_clipping():
    def first_step(action):
        env = FlexBoomEnv(duration=0.01)
        env.reset(seed=0)
        return env.step(action)[:2]

    obs, reward = first_step(np.array([0.25]))
    for same in ([0.25], (0.25,), np.array([0.25], dtype=np.float32)):  # 0.25 exact in float32
        o, r = first_step(same)
        np.testing.assert_array_equal(o, obs)
        assert r == reward
    obs, reward = first_step(np.array([1.0]))
    for same in (np.array([1], dtype=np.int32), [1], (np.int64(1),)):
        o, r = first_step(same)
        np.testing.assert_array_equal(o, obs)
        assert r == reward
    # a finite u beyond [-1, 1] is clipped (the docstring's promise): the valve's full travel,
    # and the effort term paid on the clipped u
    for beyond, edge in ((7.0, 1.0), (-3.0, -1.0)):
        o1, r1 = first_step(np.array([beyond]))
        o2, r2 = first_step(np.array([edge]))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


@pytest.mark.parametrize("actions", [np.zeros(2), np.zeros((2, 2)), np.zeros((3, 1)),
                                     np.zeros((2, 1, 1)), "0", [["0"], ["0"]]],
                         ids=["(n,)", "(n,2)", "(n+1,1)", "(n,1,1)", "str", "strings"])
def test_a_bad_batch_is_a_value_error_before_anything_steps(actions):
    vec = FlexBoomVectorEnv(2, duration=0.05)
    vec.reset(seed=0)
    vec.step(np.zeros((2, 1)))
    before = [env.plant.get_state() for env in vec.envs]
    with pytest.raises(ValueError, match=r"actions must be an array of shape \(2, 1\): one "
                                         r"\[u\] per sub-env"):
        vec.step(actions)
    for env, state in zip(vec.envs, before, strict=True):
        np.testing.assert_array_equal(env.plant.get_state(), state)
    # gymnasium's SyncVectorEnv of the same envs raises a ValueError for these too
    sync = gymnasium.vector.SyncVectorEnv([lambda: FlexBoomEnv(duration=0.05)] * 2)
    sync.reset(seed=0)
    with pytest.raises(ValueError):
        sync.step(actions)


_OMP_THREADS = """
import ctypes, ctypes.util, sys
name = ctypes.util.find_library("gomp")
if name is None:
    print("NO-GOMP"); sys.exit(0)
gomp = ctypes.CDLL(name, mode=ctypes.RTLD_GLOBAL)  # as PyTorch's libgomp is loaded
gomp.omp_set_num_threads(1)                      # as torch.set_num_threads(1) sets it
import numpy as np
from mjflex.gym import FlexBoomVectorEnv
env = FlexBoomVectorEnv(2, preset="paper", duration=0.01)
env.reset(seed=0)
env.step(np.zeros((2, 1)))
print("THREADS", gomp.omp_get_max_threads())
"""


def test_a_batched_step_leaves_the_processs_openmp_thread_count_alone():
    # numba's OpenMP layer set the count to its own at its pool's first launch; with PyTorch's
    # libgomp loaded that raised torch.get_num_threads() from 1 to 2 (measured, torch 2.13)
    out = _python(_OMP_THREADS)
    assert out.returncode == 0, out.stderr
    if "NO-GOMP" in out.stdout:
        pytest.skip("no libgomp on this machine")
    assert "THREADS 1" in out.stdout, out.stdout

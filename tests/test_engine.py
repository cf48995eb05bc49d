"""The engine (issue 10): the compiled loop equals the plain-Python reference, plants are
independent of each other (no process-global state), and an unusable MuJoCo is refused."""

import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjflex.controllers import OpenLoopStep
from mjflex.params import Params
from mjflex.plants import engine
from mjflex.plants.mujoco_plant import MujocoPlant
from mjflex.rollout import rollout
from mjflex.simulate import RunSpec, run

needs_engine = pytest.mark.skipif(not engine.available(), reason="compiled engine unavailable")
SIGNALS = ("theta", "theta_dot", "q1", "tip_deflection", "spool", "p1", "p2", "torque")


# The plain-Python reference runs in a subprocess with MJFLEX_NO_JIT=1: there every @jit
# function (the chamber stepper, valve, friction, stops, observation, controller laws) is its
# plain-Python body, and the MuJoCo loop is PythonStepper's. In this process (numba on) the
# same calls dispatch to the compiled code (the tick loop, engine.run_steps, cylinder_step...),
# so a bug in the compiled code -- or a difference between numba's and Python's arithmetic --
# would show as a difference. (Measured: bit-identical on every sample.)
_REFERENCE = r"""
import math, sys
import numpy as np
from mjflex import _jit
assert not _jit.HAVE_NUMBA, "the reference must run without numba"
from mjflex.controllers import OpenLoopStep
from mjflex.plants.mujoco_plant import MujocoPlant
from mjflex.params import Params
from mjflex.rollout import rollout
from mjflex.simulate import RunSpec, run
SIGNALS = {signals!r}
out = {{}}
for key, (supply, spool, duration) in {open_loop!r}.items():
    plant = MujocoPlant(Params().replace(supply_pressure=supply), compiled=False)
    traj = rollout(plant, OpenLoopStep(spool=spool), theta0=math.radians(30),
                   theta_final=math.radians(60), duration=duration)
    out.update({{f"{{key}}/{{s}}": getattr(traj, s) for s in SIGNALS}})
    out[f"{{key}}/cavitation"] = np.array(traj.cavitation_time_s)
traj = run(RunSpec(duration={closed_duration!r}, compiled=False)).trajectory
assert not traj.meta["compiled"]
out.update({{f"closed/{{s}}": getattr(traj, s) for s in SIGNALS}})
np.savez(sys.argv[1], **out)
"""
OPEN_LOOP = {"Ps-printed": (6e8, None, 1.0), "Ps-6e6-cavitating": (6e6, 1e-3, 1.0)}
CLOSED_DURATION = 1.5


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The runs of the tests below, computed by the plain-Python bodies (no numba)."""
    import mjflex

    path = tmp_path_factory.mktemp("reference") / "reference.npz"
    src = str(Path(mjflex.__file__).resolve().parents[1])
    env = {**os.environ, "MJFLEX_NO_JIT": "1",
           "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    code = _REFERENCE.format(signals=SIGNALS, open_loop=OPEN_LOOP,
                             closed_duration=CLOSED_DURATION)
    subprocess.run([sys.executable, "-c", code, str(path)], env=env, check=True, timeout=600)
    with np.load(path) as data:
        return dict(data)


@needs_engine
@pytest.mark.parametrize("case", list(OPEN_LOOP))
def test_compiled_open_loop_is_bit_identical_to_the_plain_python_reference(case, reference):
    # The compiled engine (run_steps calling the compiled cylinder_step) against the chamber
    # functions' plain-Python bodies: bit-identical (measured), including the cavitation
    # clamp and its count (P_s 6e6 with the valve held open cavitates for 9.7 ms in 1 s).
    supply, spool, duration = OPEN_LOOP[case]
    plant = MujocoPlant(Params().replace(supply_pressure=supply), compiled=True)
    assert plant.compiled
    fast = rollout(plant, OpenLoopStep(spool=spool), theta0=math.radians(30),
                   theta_final=math.radians(60), duration=duration)
    for sig in SIGNALS:
        np.testing.assert_array_equal(reference[f"{case}/{sig}"], getattr(fast, sig),
                                      err_msg=sig)
    assert float(reference[f"{case}/cavitation"]) == fast.cavitation_time_s
    if supply < 1e7:
        assert fast.cavitation_time_s > 0.0


@needs_engine
def test_compiled_closed_loop_is_bit_identical_to_the_plain_python_reference(reference):
    # the default closed loop (observer, identification) over 1.5 s in the compiled tick loop
    # against the plain-Python controller, observer and chamber code: every tick equal
    fast = run(RunSpec(duration=CLOSED_DURATION)).trajectory
    assert fast.meta["compiled"] and fast.meta["tick_loop"]
    for sig in SIGNALS:
        np.testing.assert_array_equal(reference[f"closed/{sig}"], getattr(fast, sig),
                                      err_msg=sig)


def _tick_by_tick(plants, spools, ticks):
    """Advance ``plants`` alternately, one tick each in turn; return their θ histories."""
    for p in plants:
        p.reset(math.radians(30))
    out = [np.empty(ticks) for _ in plants]
    for k in range(ticks):
        for p, s, o in zip(plants, spools, out, strict=True):
            o[k] = p.advance(s).theta
    return out


@needs_engine
def test_two_different_plants_in_one_process_step_as_they_do_alone():
    a = Params()
    b = Params().replace(payload=100.0, beta_e=1.0e9, supply_pressure=2e7)
    spools = (3e-5, -2e-4)
    together = _tick_by_tick([MujocoPlant(a), MujocoPlant(b)], spools, 300)
    alone = [_tick_by_tick([MujocoPlant(p)], [s], 300)[0] for p, s in zip((a, b), spools,
                                                                          strict=True)]
    for t, s in zip(together, alone, strict=True):
        np.testing.assert_array_equal(t, s)
    assert np.max(np.abs(together[0] - together[1])) > 1e-3  # they really differ


@needs_engine
def test_two_plants_on_two_threads_at_once_give_their_own_trajectories():
    specs = [RunSpec(duration=0.8), RunSpec(duration=0.8, params=Params().replace(payload=0.0))]
    alone = [run(s).trajectory.theta for s in specs]
    results = [None, None]
    barrier = threading.Barrier(2)

    def work(i):
        barrier.wait()
        results[i] = run(specs[i]).trajectory.theta

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got, want in zip(results, alone, strict=True):
        np.testing.assert_array_equal(got, want)


def _main_thread_progress(call, slice_s=0.01):
    """Run ``call()`` on a worker thread while this thread spins in a Python loop; return the
    call's wall time and how many of the ``slice_s`` slices of its middle half saw this thread
    run (of how many). Python bytecode needs the GIL: while the worker holds it, this thread
    cannot run at all. The edges (a quarter each side) are left out: around the call the two
    threads trade the GIL every switch interval (5 ms) while the worker still runs Python."""
    window, done = {}, threading.Event()

    def work():
        try:
            window["start"] = time.perf_counter()
            call()
            window["end"] = time.perf_counter()
        finally:
            done.set()  # a failing call must not leave this thread spinning

    stamps, last = [], 0.0
    worker = threading.Thread(target=work)
    worker.start()
    while not done.is_set():
        now = time.perf_counter()
        if now - last > 1e-3:
            stamps.append(now)
            last = now
    worker.join()
    assert "end" in window, "the call on the worker thread failed"
    span = window["end"] - window["start"]
    lo, hi = window["start"] + span / 4, window["end"] - span / 4
    stamps = np.array(stamps)
    mid = stamps[(stamps > lo) & (stamps < hi)]
    return span, np.unique(((mid - lo) // slice_s).astype(int)).size, int((hi - lo) // slice_s)


@needs_engine
def test_the_compiled_physics_loop_releases_the_gil():
    """engine.run_steps runs ~0.4 s of physics on a worker thread while this thread counts:
    with the GIL released this thread keeps running through the call; with it held it could
    not run at all. The probe is checked on a compiled loop that holds the GIL (numba without
    nogil): 0 slices. Measured on 2 cores: this thread ran in 28-34 of the engine call's 36
    middle 10 ms slices at a load average of ~3.5, in 11-13 of 30 with two more busy processes,
    in 35-38 of 39-53 at a load average of 6.7; the GIL-holding loop: 0 of 12-21 every time,
    and run_steps compiled without nogil fails this test (0 slices). Asserted: >= 10 % of the
    slices for the engine (a loaded machine passes), exactly 0 for the held GIL."""
    import numba

    @numba.njit(nogil=False)
    def holds_the_gil(n):
        acc = 0.0
        for i in range(n):
            acc = acc * 0.999999 + math.sqrt(i + 1.0)
        return acc

    holds_the_gil(10)  # compiled before the clock starts
    t0 = time.perf_counter()
    holds_the_gil(1_000_000)
    n_held = int(0.3 / max(time.perf_counter() - t0, 1e-9) * 1_000_000)
    span, ran, slices = _main_thread_progress(lambda: holds_the_gil(n_held))
    assert slices >= 5, span  # the call lasted long enough to judge (>= 0.2 s)
    assert ran == 0, f"the probe saw this thread run under a held GIL ({ran}/{slices})"

    plant = MujocoPlant(Params(), compiled=True)
    plant.reset(math.radians(30))
    spool = np.array([plant.hold_spool])
    plant.stepper.steps(10, spool)  # compiled (or loaded from the cache) before timing
    t0 = time.perf_counter()
    plant.stepper.steps(2000, spool)
    n_steps = int(0.4 / max(time.perf_counter() - t0, 1e-9) * 2000)
    span, ran, slices = _main_thread_progress(lambda: plant.stepper.steps(n_steps, spool))
    assert slices >= 5, span
    assert ran >= 0.1 * slices, f"this thread ran in {ran}/{slices} slices of the engine's call"


def test_an_unsupported_mujoco_is_refused_with_a_clear_error(tmp_path):
    with pytest.raises(engine.EngineError, match="too old"):
        engine.library(version="2.3.7")
    with pytest.raises(engine.EngineError, match="no MuJoCo shared library"):
        engine.library(folder=str(tmp_path))
    with pytest.raises(engine.EngineError, match="cannot read the MuJoCo version"):
        engine.library(version="x.y")


def test_the_reference_path_needs_no_compiled_engine():
    plant = MujocoPlant(Params(), compiled=False)
    assert not plant.compiled
    obs = plant.reset(math.radians(30))
    assert plant.advance(plant.hold_spool).theta == pytest.approx(obs.theta, abs=1e-6)


def test_no_callback_is_installed():
    MujocoPlant(Params())
    for get in (mujoco.get_mjcb_act_dyn, mujoco.get_mjcb_act_gain, mujoco.get_mjcb_act_bias,
                mujoco.get_mjcb_control, mujoco.get_mjcb_passive):
        assert get() is None

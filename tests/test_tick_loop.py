"""The compiled tick loop (mjflex.plants.tick_loop) against the rollout's Python ticks, bit for bit.

An ``on_tick`` callback makes the rollout decide every tick in Python (the reference: the same
compiled plant stepper, the controller called from Python); without one, the ticks between
moves and events run in :func:`mjflex.plants.tick_loop.run_ticks`. Every recorded series, the boom
frames, the cavitation and end-stop times, and the failure must be equal: the loop is the same
arithmetic, so round-off is no excuse for a difference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjflex.params import Params
from mjflex.plants.engine import available
from mjflex.plants.sensors import SensorModel
from mjflex.presets import preset_params
from mjflex.rollout import rollout_many
from mjflex.simulate import RunSpec, _task, run
from mjflex.timeline import Move, PayloadChange, Timeline, TipForce

pytestmark = pytest.mark.skipif(not available(), reason="needs the compiled engine")

DEG = math.radians


def _python_ticks(*_):  # an on_tick callback: the rollout then decides every tick in Python
    return None


def assert_same(a, b) -> None:
    ca, cb = a.columns(), b.columns()
    assert ca.keys() == cb.keys()
    for key in ca:
        np.testing.assert_array_equal(ca[key], cb[key], err_msg=key)
    for key in ("t", "boom", "pin", "base"):
        np.testing.assert_array_equal(a.meta["frames"][key], b.meta["frames"][key], err_msg=key)
    assert a.failure == b.failure
    assert a.meta["failure_kind"] == b.meta["failure_kind"]
    assert a.cavitation_time_s == b.cavitation_time_s
    assert a.meta["end_stop_time_s"] == b.meta["end_stop_time_s"]
    assert a.meta["end_stop_energy_j"] == b.meta["end_stop_energy_j"]
    assert a.meta["hydraulic_energy_j"] == b.meta["hydraulic_energy_j"]
    assert a.steps == b.steps


def both(spec: RunSpec):
    fast = run(spec).trajectory
    slow = run(spec, on_tick=_python_ticks).trajectory
    return fast, slow


CASES = {
    # the default: observer, identification, 1.2 s = two chunks of the loop
    "backstepping": RunSpec(duration=1.2),
    "backstepping raw states": RunSpec(duration=0.6, observer=False, identify=False),
    "open loop down": RunSpec(controller="open-loop", theta0=DEG(70), theta_final=DEG(40),
                              duration=0.8),
    # noise and quantisation: the draws are taken in blocks and must be the same numbers
    "noisy sensors": RunSpec(params=Params().replace(sensor_noise=1.0, sensor_resolution=1.0),
                             duration=0.7),
    # moves and events are ticks Python decides; the loop runs between them
    "moves and events": RunSpec(
        duration=1.5, theta_final=DEG(50),
        timeline=Timeline(moves=(Move(0.0, DEG(50)), Move(0.6, DEG(35))),
                          events=(PayloadChange(0.3, 250.0), TipForce(0.45, 500.0, -800.0, 0.2),
                                  PayloadChange(1.1, 0.0)))),
    "realistic preset": RunSpec(params=preset_params("realistic"), preset="realistic",
                                duration=0.8),
    # the crane controller: its plan, filters and valve model; a move replans in Python
    "crane realistic": RunSpec(
        controller="crane", params=preset_params("realistic"), preset="realistic",
        duration=2.5, theta_final=DEG(50),
        timeline=Timeline(moves=(Move(0.0, DEG(50)), Move(1.2, DEG(40))),
                          events=(PayloadChange(0.5, 350.0), TipForce(0.9, -300.0, 600.0, 0.3)))),
    "crane paper": RunSpec(controller="crane", duration=1.1),
}


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_loop_equals_python_ticks(name):
    fast, slow = both(CASES[name])
    assert fast.meta["compiled"] and slow.meta["compiled"]
    assert_same(fast, slow)


def test_a_failing_run_fails_alike():
    # the valve wide open drives the piston out of its stroke (stops off): both loops stop at
    # the same tick with the same message
    params = Params().replace(end_stop_stiffness=0.0)
    spec = RunSpec(controller="open-loop", params=params, theta0=DEG(30), theta_final=DEG(89),
                   options={"spool": 4e-3}, duration=3.0)
    fast, slow = both(spec)
    assert fast.failure is not None
    assert "left its stroke" in fast.failure
    assert fast.t[-1] < 1.0
    assert_same(fast, slow)


def test_a_run_held_on_its_end_stop_goes_on_alike():
    # the default stop holds the piston driven into it at 600 MPa: no failure, and both loops
    # give the same run, the stop's energy included
    spec = RunSpec(controller="open-loop", theta0=DEG(30), theta_final=DEG(89),
                   options={"spool": 4e-3}, duration=1.5)
    fast, slow = both(spec)
    assert fast.failure is None and fast.meta["end_stop_time_s"] > 0.1
    assert fast.meta["end_stop_energy_j"] > 0.0
    assert_same(fast, slow)


def test_threads_give_what_each_run_gives_alone():
    specs = [RunSpec(duration=0.5, params=Params().replace(payload=m)) for m in (0.0, 300.0,
                                                                                   600.0)]
    alone = [rollout_many([_task(s)])[0] for s in specs]
    together = rollout_many([_task(s) for s in specs])  # threads: one compiled run each
    for a, b in zip(alone, together, strict=True):
        assert_same(a, b)


def test_noise_block_and_give_back_are_the_scalar_draws():
    params = Params().replace(sensor_noise=1.0)
    one, blocks = SensorModel(params), SensorModel(params)
    from mjflex.interface import Observation

    obs = Observation(0.0, 0.5, 0.0, 0.0, 0.0, 0.01, 5e6, 2e6, 1.0, 1e4)
    scalar = [one(obs) for _ in range(7)]
    block = blocks.noise_block(5)
    blocks.give_back(block[2:])  # three rows unread: the next readings take them
    sigma = blocks.sigma
    read = [obs._replace(theta=obs.theta + sigma[0] * row[0],
                         tip_deflection=obs.tip_deflection + sigma[1] * row[1],
                         p1=obs.p1 + sigma[2] * row[2], p2=obs.p2 + sigma[2] * row[3])
            for row in block[:2]]
    read += [blocks(obs) for _ in range(5)]
    assert read == scalar


def test_a_bad_spec_in_a_threaded_batch_is_reported_in_its_place():
    from mjflex.simulate import run_batch

    out = run_batch([RunSpec(duration=0.05), RunSpec(duration=0.05, options={"bogus": 1.0}),
                     RunSpec(duration=0.05)])
    assert not isinstance(out[0], str) and not isinstance(out[2], str)
    assert isinstance(out[1], str) and "bogus" in out[1]


def test_threads_stop_at_once_when_one_call_raises():
    import threading

    from mjflex.rollout import run_on_threads

    saw_stop = []

    def work(item, stop: threading.Event):
        if item == 0:
            raise RuntimeError("first call fails")
        saw_stop.append(stop.wait(timeout=30.0))  # a batch that did not stop would wait 30 s

    with pytest.raises(RuntimeError, match="first call fails"):
        run_on_threads(work, [0, 1, 2, 3], 2)
    # the call already running saw the stop; the queued ones were dropped
    for _ in range(300):
        if saw_stop:
            break
        threading.Event().wait(0.01)
    assert saw_stop and all(saw_stop) and len(saw_stop) <= 2


def test_a_set_stop_abandons_the_run():
    import threading

    from mjflex.rollout import RunCancelled

    stop = threading.Event()
    stop.set()
    with pytest.raises(RunCancelled):
        rollout_many([_task(RunSpec(duration=0.5))], stop=stop)


def test_a_new_target_does_not_rewrite_the_old_observer_design():
    spec = RunSpec(duration=0.05)
    task = _task(spec)
    rollout_many([task])
    ctrl = task.controller
    design = ctrl.observer.design
    before = design.gain.copy()
    ctrl.set_target(DEG(45))
    np.testing.assert_array_equal(design.gain, before)
    np.testing.assert_array_equal(ctrl.observer.gain, ctrl.observer.design.gain)


def test_threads_report_each_result_as_it_finishes():
    # what finished before an error (or an interrupt) has been handed on already: a sweep
    # keeps those points
    import threading

    from mjflex.rollout import run_on_threads

    two_done = threading.Event()
    seen = []

    def on_done(i, result):
        seen.append((i, result))
        if len(seen) == 2:
            two_done.set()

    def work(item, stop):
        if item == 2:
            assert two_done.wait(timeout=30.0)
            raise RuntimeError("the third fails")
        return 10 * item

    with pytest.raises(RuntimeError, match="third"):
        run_on_threads(work, [0, 1, 2], 2, on_done)
    assert sorted(seen) == [(0, 0), (1, 10)]

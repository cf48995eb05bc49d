"""The fast paths give the reference trajectories; sweeps on Dask and by Monte Carlo."""

import os
from pathlib import Path

import numpy as np
import pytest

from mjflex.simulate import RunSpec, run
from mjflex.sweep import monte_carlo, run_many, run_one_record, specs_for, summarize

DATA = Path(__file__).parent / "data" / "reference_runs.npz"
REFERENCE_RUNS = {"backstepping_mujoco": RunSpec(),
                  "openloop_mujoco": RunSpec(controller="open-loop"),
                  "backstepping_analytic": RunSpec(plant="analytic")}


# How far a run moves from its saved reference on another machine, as the largest
# |run - reference| / max|reference| over the run (`python benchmarks/reference_spread.py`,
# which reproduces here what another CPU changes: OPENBLAS_CORETYPE = SandyBridge, Prescott,
# Nehalem, Zen; numpy's baseline SIMD kernels; every sin/cos/sinh/cosh of the mode shapes one
# ulp off; the plain-Python path; EI, payload, beta_e or theta0 one ulp off). The closed loops
# amplify an ulp to at most 4.3e-8 (backstepping on the chain, theta0 + 1 ulp) and 4.5e-8 (on
# the analytic arm, the mode shapes + 1 ulp); the open loop to 4.1e-10 (EI + 1 ulp). Each
# tolerance is about 10x the largest spread of its run. On the machine that wrote the
# references the runs are bit-identical; here they differ by 2.8e-9 / 0 / 6.8e-9.
REFERENCE_RTOL = {"backstepping_mujoco": 5e-7, "openloop_mujoco": 5e-9,
                  "backstepping_analytic": 5e-7}
SAVED_SIGNALS = ("theta", "theta_dot", "tip_deflection", "spool", "p1", "p2", "torque")


def assert_like_reference(traj, name: str) -> None:
    """``traj`` against the saved run ``name`` within :data:`REFERENCE_RTOL`; the saved
    ``spool`` is the command (written before the valve's own spool was recorded)."""
    ref = np.load(DATA)
    for sig in SAVED_SIGNALS:
        want = ref[f"{name}/{sig}"]
        got = traj.spool_cmd if sig == "spool" else getattr(traj, sig)
        np.testing.assert_allclose(got, want, rtol=0,
                                   atol=REFERENCE_RTOL[name] * np.max(np.abs(want)),
                                   err_msg=sig)


@pytest.mark.reference
@pytest.mark.parametrize("name", list(REFERENCE_RUNS))
def test_trajectories_unchanged_by_the_speed_work(name):
    """Against trajectories written by the plain-Python reference path
    (benchmarks/make_reference.py), run here on the default (compiled) path, within the
    spread another machine gives (:data:`REFERENCE_RTOL`)."""
    assert_like_reference(run(REFERENCE_RUNS[name]).trajectory, name)


# --- sweeps -------------------------------------------------------------------------------------

def _small_grid():
    base = RunSpec(plant="analytic", controller="open-loop", duration=0.3)
    return specs_for(base, [{"payload": m} for m in (0.0, 300.0, 600.0)])


def _strip(rec):
    return {k: v for k, v in rec.items() if k != "wall_time_s"}


def test_dask_engine_matches_the_local_engine():
    pytest.importorskip("distributed")
    specs = _small_grid()
    local = run_many(specs, workers=2)
    dask = run_many(specs, workers=2, engine="dask")
    assert [_strip(r) for r in dask] == [_strip(r) for r in local]
    assert [r["params"]["payload"] for r in dask] == [0.0, 300.0, 600.0]


def _die_on_heavy(spec):
    """A task that kills its worker process for one point (simulating a lost machine)."""
    if spec.params.boom.payload == 300.0:
        os._exit(1)
    return run_one_record(spec)


def test_dask_lost_worker_is_reported_and_the_rest_survive():
    pytest.importorskip("distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(__import__(__name__))
    records = run_many(_small_grid(), workers=2, engine="dask", fn=_die_on_heavy)
    assert records[1]["failed"] and "lost" in records[1]["failure"]
    assert not records[0]["failed"] and not records[2]["failed"]


def test_monte_carlo_is_reproducible_and_within_bounds():
    a = monte_carlo(20, seed=7)
    assert a == monte_carlo(20, seed=7) and a != monte_carlo(20, seed=8)
    assert all(0 <= p["payload"] <= 600 and 1e9 <= p["beta_e"] <= 2e9 for p in a)
    extra = monte_carlo(5, seed=1, ranges={"EI": (0.97e8, 1.03e8)})
    assert all(0.97e8 <= p["EI"] <= 1.03e8 for p in extra)


def test_summary_reports_worst_case_and_fraction():
    recs = [{"settling_time_s": 1.0, "params": {"payload": 1.0}},
            {"settling_time_s": None, "params": {"payload": 2.0}},
            {"failed": True, "settling_time_s": None, "failure": "x", "params": {"payload": 3.0}},
            {"settling_time_s": 2.0, "params": {"payload": 4.0}}]
    s = summarize(recs, 1.5)
    assert s["settled_within_spec"] == 1 and s["fraction_within_spec"] == 0.25
    assert s["failed"] == 1 and s["worst"]["index"] in (1, 2)


def test_monte_carlo_fixed_values_pin_their_parameter():
    points = monte_carlo(4, seed=2, fixed={"payload": 300.0})
    assert all(p["payload"] == 300.0 for p in points)
    assert len({p["beta_e"] for p in points}) == 4


def test_a_grid_axis_given_twice_is_refused():
    from mjflex.params import ParamError
    from mjflex.sweep import parse_grid

    with pytest.raises(ParamError, match="given twice"):
        parse_grid(["payload=0,100", "payload=200"])


KNUCKLE_DATA = Path(__file__).parent / "data" / "knuckle_reference.npz"
KNUCKLE_RTOL = 5e-9  # an open loop, as openloop_mujoco's: ~10x the 4.1e-10 an ulp of EI gives


@pytest.mark.reference
def test_the_knuckle_booms_open_loop_is_unchanged_by_the_one_plant():
    """The knuckle boom's open-loop valve step, saved before the single boom and the any-model
    plant became one plant (benchmarks/make_reference.py --knuckle), run now in the compiled
    tick loop: within the open loop's cross-machine spread (measured here: 1.4e-16 on q1_dot,
    0 elsewhere); and the Python ticks of the plain-Python reference stepper give the same
    run in this process to 1e-9."""
    import math

    from mjflex.knuckle import MODEL_PATH
    from mjflex.model_sim import run_model

    ref = np.load(KNUCKLE_DATA)
    fast = run_model(MODEL_PATH, theta_final=math.radians(45.0), duration=1.5).trajectory
    slow = run_model(MODEL_PATH, theta_final=math.radians(45.0), duration=1.5,
                     compiled=False).trajectory
    assert fast.meta["tick_loop"] and not slow.meta["tick_loop"]
    for sig in ref.files:
        want = ref[sig]
        scale = np.max(np.abs(want))
        np.testing.assert_allclose(getattr(fast, sig), want, rtol=0, atol=KNUCKLE_RTOL * scale,
                                   err_msg=sig)
        np.testing.assert_allclose(getattr(slow, sig), getattr(fast, sig), rtol=0,
                                   atol=1e-9 * scale, err_msg=sig)

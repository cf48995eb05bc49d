"""The engine targets (issues 10 and 20), measured: prints ratios with their spread.

    python benchmarks/bench_engine.py [--repeats 5] [--skip-scaling]

1. Closed loop (default hybrid controller, observer, identification; 5 s = 50 000 physics steps)
   and open loop against the same number of bare ``mj_step`` calls made in C
   (``mujoco.mj_step(m, d, nstep)``), interleaved run by run (this VM's speed drifts).
2. A 24-point grid, ``mjflex sweep --workers 2`` as a whole process, against 24 x 50 000 bare
   steps spread over 2 cores (timed just before and after each run), the target being
   1.3 x that + 0.5 s (issue 20; issue 10's was 1.5 x).
3. How cost grows: links 5/10/20/40 at their stable steps; duration 5/50/500 s (wall time per
   simulated second, and the peak memory the run allocated, against what it records).

A benchmark, not a test: numbers depend on the machine and on what else runs on it.
"""

from __future__ import annotations

from mjflex.cli import single_threaded_blas  # imports no numpy

single_threaded_blas()  # as the console script does, before numpy loads

import argparse
import statistics
import subprocess
import sys
import time
import tracemalloc
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import mujoco

from mjflex.mjcf import load_model
from mjflex.params import Params
from mjflex.simulate import RunSpec, run


def bare_seconds(params: Params, steps: int, theta0: float = 0.5236) -> float:
    """Wall time of ``steps`` bare MuJoCo steps of the run's model, in C."""
    model, _ = load_model(params)
    data = mujoco.MjData(model)
    data.qpos[0] = theta0
    data.ctrl[0] = 6.0e4
    mujoco.mj_forward(model, data)
    start = time.perf_counter()
    mujoco.mj_step(model, data, steps)
    return time.perf_counter() - start


def spread(xs: list[float]) -> str:
    return f"median {statistics.median(xs):.3f} (min {min(xs):.3f}, max {max(xs):.3f})"


def loop_ratios(repeats: int) -> None:
    print("## 1. rollout against bare mj_step (same steps, interleaved)")
    for label, spec in (("closed loop", RunSpec()), ("open loop", RunSpec(controller="open-loop"))):
        first = run(spec).trajectory  # warm
        ratios, walls, bares = [], [], []
        for _ in range(repeats):
            bare = bare_seconds(spec.params, first.steps)
            wall = run(spec).trajectory.wall_time_s
            ratios.append(wall / bare)
            walls.append(wall)
            bares.append(bare)
        print(f"{label:12s}: ratio {spread(ratios)}; rollout {statistics.median(walls):.3f} s, "
              f"bare {statistics.median(bares):.3f} s for {first.steps} steps")


def bare_grid_on_cores(cores: int = 2) -> float:
    """Wall time of 24 x 50 000 bare ``mj_step`` calls (each run in C) spread over ``cores``
    threads: what this machine's cores do with bare stepping (MuJoCo releases the GIL)."""
    model, _ = load_model(Params())

    def one(_: int) -> None:
        data = mujoco.MjData(model)
        data.qpos[0] = 0.5236
        data.ctrl[0] = 6.0e4
        mujoco.mj_forward(model, data)
        mujoco.mj_step(model, data, 50_000)

    start = time.perf_counter()
    with ThreadPoolExecutor(cores) as pool:
        list(pool.map(one, range(24)))
    return time.perf_counter() - start


SWEEP_FACTOR = 1.3  # issue 20: the sweep within 1.3 x bare stepping over 2 cores + 0.5 s


def sweep_target(repeats: int) -> None:
    print("## 2. 24-point sweep, --workers 2, whole process, against 24 x 50 000 bare steps "
          "over 2 cores, timed just before and after each run (this VM's speed drifts): as "
          "one core's time / 2 (the ideal) and as run on 2 threads (what the cores do)")
    cmd = ["mjflex", "sweep", "--set", "payload=0,200,400,600", "--set",
           "beta_e=1e9,1.5e9,2e9", "--set", "EI=0.99e8,1e8", "--workers", "2", "--quiet",
           "--json", "/dev/null"]

    def bare() -> tuple[float, float]:
        one = statistics.median(bare_seconds(Params(), 50_000) for _ in range(3))
        return 24 * one / 2, bare_grid_on_cores(2)

    for engine in ("local", "process"):
        walls, ideal, threaded = [], [], []
        for _ in range(repeats):
            before = bare()
            start = time.perf_counter()
            subprocess.run([*cmd, "--engine", engine], check=True)
            walls.append(time.perf_counter() - start)
            after = bare()
            ideal.append(0.5 * (before[0] + after[0]))
            threaded.append(0.5 * (before[1] + after[1]))
        k = SWEEP_FACTOR
        r_ideal = [w / (k * b + 0.5) for w, b in zip(walls, ideal, strict=True)]
        r_threads = [w / (k * b + 0.5) for w, b in zip(walls, threaded, strict=True)]
        print(f"engine {engine:8s}: {spread(walls)} s; bare ideal {spread(ideal)} s, on 2 "
              f"threads {spread(threaded)} s; wall / ({k:g} x bare + 0.5 s): ideal "
              f"{spread(r_ideal)}, threads {spread(r_threads)} (target <= 1)")


def scaling() -> None:
    print("## 3. cost growth (open loop; physics step at each N's stability limit)")
    for links, dt in ((5, 2e-4), (10, 2e-4), (20, 1e-4), (40, 2.5e-5)):
        p = Params().replace(links=links, timestep=dt)
        spec = RunSpec(controller="open-loop", params=p, duration=5.0)
        run(spec)
        wall = run(spec).trajectory.wall_time_s
        steps = round(5.0 / dt)
        bare = bare_seconds(p, steps)
        print(f"links {links:2d}, dt {dt:g} s: rollout {wall:.3f} s, bare {bare:.3f} s "
              f"(ratio {wall / bare:.2f}), {wall / 5.0 * 1e3:.1f} ms per simulated s")
    for duration in (5.0, 50.0, 500.0):
        spec = replace(RunSpec(), duration=duration)
        tracemalloc.start()
        res = run(spec)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        traj = res.trajectory
        recorded = (sum(v.nbytes for v in traj.columns().values())
                    + sum(v.nbytes for v in traj.meta["frames"].values()))
        print(f"duration {duration:5g} s: rollout {traj.wall_time_s:.2f} s "
              f"({traj.wall_time_s / duration * 1e3:.1f} ms per simulated s), peak allocated "
              f"{peak / 2**20:.1f} MiB, trajectory {recorded / 2**20:.1f} MiB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-scaling", action="store_true")
    args = ap.parse_args()
    loop_ratios(args.repeats)
    sweep_target(max(1, args.repeats // 2))
    if not args.skip_scaling:
        scaling()
    sys.stdout.flush()


if __name__ == "__main__":
    main()

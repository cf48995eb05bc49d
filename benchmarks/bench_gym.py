"""Issue 14's targets for the Gymnasium environment, measured: ratios with their spread.

    python benchmarks/bench_gym.py [--repeats 5] [--ticks 5000] [--batches 2,8,32]

1. Single env: ``FlexBoomEnv.step`` (one control tick = 10 physics steps), raw and as
   ``gymnasium.make`` returns it (with its checker wrappers), against the ten bare ``mj_step``
   calls each step contains: ``mj_step(m, d, 10 n)`` in C on the same model from the same state
   (target: a step at most 3x their cost).
2. Batched: ``FlexBoomVectorEnv(B).step`` (one ``ObservedBatch`` region over all B cranes), the
   same with
   ``parallel=False`` (the plants stepped one by one) and ``SyncVectorEnv`` over B
   ``FlexBoomEnv``, env steps per second, against bare ``mj_step``
   throughput of the same B models on the same cores (one thread per core, each stepping its
   share of the models in C; target: >= 70 %). The share of the wall time spent in the physics
   call says what dominates the rest.

Runs are interleaved (this VM's speed drifts); the action holds the spool that holds the boom
plus a small sine, so no episode ends inside a timing. A benchmark, not a test.

The batch opens one parallel region per tick (numba ``prange``); with numba's default OpenMP
layer the worker threads sleep between ticks and waking them costs tens of µs a tick here.
``OMP_WAIT_POLICY=ACTIVE python benchmarks/bench_gym.py`` keeps them spinning, but then the
bare reference runs beside a spinning worker and the ratios mean nothing; the first line printed
says which setting ran.
"""

from __future__ import annotations

from mjflex.cli import single_threaded_blas  # imports no numpy

single_threaded_blas()  # as the console script does, before numpy loads

import argparse
import copy
import math
import os
import statistics
import time
from concurrent.futures import ThreadPoolExecutor

import gymnasium
import mujoco
import numpy as np

import mjflex
from mjflex.gym import FlexBoomEnv, FlexBoomVectorEnv
from mjflex.plants.tick_loop import ObservedBatch

CORES = os.cpu_count() or 1
# one control tick a step, raw float64 observations: the timings compare a step with the ten
# mj_step calls of one tick (the env's default steps 20 ticks, scaled, float32)
TICK = {"control_period": None, "observation": "raw", "dtype": "float64"}


def spread(xs: list[float], fmt: str = ".3f") -> str:
    return (f"median {statistics.median(xs):{fmt}} (min {min(xs):{fmt}}, "
            f"max {max(xs):{fmt}})")


def actions(hold: np.ndarray, ticks: int) -> np.ndarray:
    """(ticks, B, 1): the hold action of each env plus a 2 % sine at 1 Hz."""
    k = np.arange(ticks)[:, None, None]
    return hold[None, :, None] + 0.02 * np.sin(2 * math.pi * k / 1000.0)


def bare_seconds(models: list, datas: list, steps: int, threads: int = 1) -> float:
    """Wall time of ``steps`` bare ``mj_step`` calls (in C) on every model, ``threads`` at once
    (MuJoCo's bindings release the GIL in mj_step)."""
    work = [(m, copy.copy(d)) for m, d in zip(models, datas, strict=True)]

    def run(pair):
        mujoco.mj_step(pair[0], pair[1], steps)

    start = time.perf_counter()
    if threads == 1:
        for pair in work:
            run(pair)
    else:
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(run, work))
    return time.perf_counter() - start


def single(repeats: int, ticks: int) -> None:
    print(f"## 1. single env: {ticks} steps (= {10 * ticks} physics steps) per timing")
    duration = (ticks + 10) / 1000.0
    envs = {"FlexBoomEnv": FlexBoomEnv(duration=duration, **TICK),
            "gymnasium.make": gymnasium.make(mjflex.GYM_ID, duration=duration, **TICK)}
    ratios = {name: [] for name in envs}
    rates = {name: [] for name in envs}
    bare_us = []
    for rep in range(repeats + 1):  # the first round warms the compiled code
        for name, env in envs.items():
            _, info = env.reset(seed=rep)
            plant = env.unwrapped.plant
            hold = np.array([info["hold_spool"] / plant.params.hydraulics.spool_max])
            acts = actions(hold, ticks)[:, 0, :]
            bare = bare_seconds([plant.model], [plant.data], 10 * ticks)
            step = env.step
            start = time.perf_counter()
            for a in acts:
                step(a)
            wall = time.perf_counter() - start
            if rep:
                ratios[name].append(wall / bare)
                rates[name].append(ticks / wall)
                bare_us.append(bare / ticks * 1e6)
    for name in envs:
        print(f"{name:15s}: {spread(rates[name], '.0f')} steps/s; step / 10 bare mj_step "
              f"= {spread(ratios[name], '.2f')}")
    print(f"10 bare mj_step: {spread(bare_us, '.1f')} us")


def batched(repeats: int, ticks: int, batches: list[int]) -> None:
    print(f"## 2. batched: {ticks} steps of B cranes per timing, {CORES} cores")
    duration = (ticks + 10) / 1000.0
    real_tick = ObservedBatch.run
    inside = [0.0]

    def timed_tick(self, *args):
        start = time.perf_counter()
        out = real_tick(self, *args)
        inside[0] += time.perf_counter() - start
        return out

    for b in batches:
        vec = FlexBoomVectorEnv(b, duration=duration, randomize=True, **TICK)
        serial = FlexBoomVectorEnv(b, duration=duration, randomize=True, parallel=False, **TICK)
        sync = gymnasium.vector.SyncVectorEnv(
            [lambda: FlexBoomEnv(duration=duration, randomize=True, **TICK) for _ in range(b)])
        rows = {"vector": ([], [], []), "serial": ([], [], []), "sync": ([], [], [])}
        for rep in range(repeats + 1):
            for name, env in (("vector", vec), ("serial", serial), ("sync", sync)):
                _, info = env.reset(seed=100 * rep)
                plants = [e.unwrapped.plant for e in env.envs]
                hold = info["hold_spool"] / np.array([p.params.hydraulics.spool_max
                                                      for p in plants])
                acts = actions(hold, ticks)
                bare = bare_seconds([p.model for p in plants], [p.data for p in plants],
                                    10 * ticks, CORES)
                ObservedBatch.run = timed_tick
                inside[0] = 0.0
                start = time.perf_counter()
                for a in acts:
                    env.step(a)
                wall = time.perf_counter() - start
                ObservedBatch.run = real_tick
                if rep:
                    rows[name][0].append(b * ticks / wall)
                    rows[name][1].append(100 * bare / wall)
                    rows[name][2].append(100 * inside[0] / wall)
        for name, label in (("vector", "FlexBoomVectorEnv"),
                            ("serial", "  parallel=False"), ("sync", "SyncVectorEnv")):
            rate, ratio, share = rows[name]
            line = (f"B = {b:3d} {label:18s}: {spread(rate, '.0f')} env steps/s, "
                    f"{spread(ratio, '.0f')} % of bare mj_step throughput")
            if name == "vector":
                line += f"; {spread(share, '.0f')} % of the wall time in the physics call"
            print(line)
        for env in (vec, serial, sync):
            env.close()


def settings() -> str:
    import numba

    return (f"numba threads {numba.get_num_threads()}, OMP_WAIT_POLICY="
            f"{os.environ.get('OMP_WAIT_POLICY', '(unset)')}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--batches", default="2,8,32")
    ap.add_argument("--only", choices=("single", "batched"), default=None)
    args = ap.parse_args()
    print(f"# {settings()}")
    if args.only != "batched":
        single(args.repeats, args.ticks)
    if args.only != "single":
            batched(args.repeats, max(args.ticks // 5, 100),
                [int(b) for b in args.batches.split(",")])


if __name__ == "__main__":
    main()

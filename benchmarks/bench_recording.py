"""Logging overhead: a 5 s closed-loop rollout alone vs the rollout plus its rerun recording.

    python benchmarks/bench_recording.py [--plant mujoco]
"""

import argparse
import tempfile
import time
from pathlib import Path

from mjflex.recording import save_recording
from mjflex.simulate import RunSpec, run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--plant", default="mujoco", choices=("mujoco", "analytic"))
    args = ap.parse_args()
    res = run(RunSpec(plant=args.plant))
    rollout_s = res.trajectory.wall_time_s
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        path = save_recording(res.trajectory, Path(tmp) / "run.rrd")
        logging_s = time.perf_counter() - start
        size = path.stat().st_size
    print(f"rollout {rollout_s:.3f} s, recording {logging_s:.3f} s ({size / 1e6:.2f} MB): "
          f"rollout + logging = {(rollout_s + logging_s) / rollout_s:.3f} x the rollout")


if __name__ == "__main__":
    main()

"""Write tests/data/reference_runs.npz: trajectories of the default scenarios from the plain-Python
reference path (``MJFLEX_NO_JIT=1``: nothing compiled, MuJoCo stepped through its bindings), against
which the default compiled path is tested (trajectory unchanged to round-off).

    python benchmarks/make_reference.py            # the paper's runs (written at 3adaf5e)
    python benchmarks/make_reference.py --knuckle  # tests/data/knuckle_reference.npz only

``--knuckle`` writes the knuckle boom's open-loop run (``mjflex simulate --model
models/knuckle_boom.xml --controller open-loop --theta-final 45 --duration 1.5``), written at
a707123, before the single boom and the any-model plant became one plant.
"""

import os

os.environ["MJFLEX_NO_JIT"] = "1"  # before mjflex is imported: every function stays Python

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from mjflex.simulate import RunSpec, run  # noqa: E402

RUNS = {
    "backstepping_mujoco": RunSpec(compiled=False),
    "openloop_mujoco": RunSpec(controller="open-loop", compiled=False),
    "backstepping_analytic": RunSpec(plant="analytic"),
}
SIGNALS = ("theta", "theta_dot", "tip_deflection", "spool", "p1", "p2", "torque")


KNUCKLE_SIGNALS = ("theta", "theta_dot", "tip_deflection", "q1_dot", "p1", "p2", "torque", "y",
                   "root_moment")


def knuckle() -> None:
    import math

    from mjflex.model_sim import run_model

    traj = run_model(Path(__file__).resolve().parents[1] / "models" / "knuckle_boom.xml",
                     theta_final=math.radians(45.0), duration=1.5, compiled=False).trajectory
    out = {sig: getattr(traj, sig) for sig in KNUCKLE_SIGNALS}
    out["spool_cmd"] = traj.spool_cmd
    path = Path(__file__).resolve().parents[1] / "tests" / "data" / "knuckle_reference.npz"
    np.savez_compressed(path, **out)
    print(f"wrote {path}")


def main() -> None:
    import sys

    if "--knuckle" in sys.argv:
        knuckle()
        return
    out = {}
    for name, spec in RUNS.items():
        traj = run(spec).trajectory
        assert not traj.meta["compiled"], "the reference must come from the plain-Python path"
        for sig in SIGNALS:
            out[f"{name}/{sig}"] = getattr(traj, sig)
    path = Path(__file__).resolve().parents[1] / "tests" / "data" / "reference_runs.npz"
    np.savez_compressed(path, **out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

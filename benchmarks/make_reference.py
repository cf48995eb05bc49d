"""Write tests/data/reference_runs.npz: trajectories of the default scenarios from the plain-Python
reference path, against which the fast path is tested (trajectory unchanged to round-off).

    python benchmarks/make_reference.py
"""

from pathlib import Path

import numpy as np

from mjflex.simulate import RunSpec, run

RUNS = {
    "backstepping_mujoco": RunSpec(),
    "openloop_mujoco": RunSpec(controller="open-loop"),
    "backstepping_analytic": RunSpec(plant="analytic"),
}
SIGNALS = ("theta", "theta_dot", "tip_deflection", "spool", "p1", "p2", "torque")


def main() -> None:
    out = {}
    for name, spec in RUNS.items():
        traj = run(spec).trajectory
        for sig in SIGNALS:
            out[f"{name}/{sig}"] = getattr(traj, sig)
    path = Path(__file__).resolve().parents[1] / "tests" / "data" / "reference_runs.npz"
    np.savez_compressed(path, **out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

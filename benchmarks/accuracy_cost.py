"""Accuracy for cost: N = 5, 10, 20 links at the largest stable timestep of each, against the
finest run (N = 20 at a quarter of its stable step).

For each N prints the chain's first-mode frequency error against the exact beam at 0 and
600 kg (the stiffness is tuned at 400 kg, where the error is 0 by construction), the largest
|θ(t) − θ_ref(t)| of the default closed loop (hybrid controller, case A, 30° -> 60°, 5 s) and the
wall time of that run, so a user can pick the cheapest model that is accurate enough.

    python benchmarks/accuracy_cost.py
"""

import math

import numpy as np

from mjflex.modes import first_mode_report
from mjflex.params import ParamError, Params
from mjflex.simulate import RunSpec, run

CANDIDATES = (8e-4, 4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5)  # s; all divide 1 ms


def stable_dt(links: int) -> float:
    """Largest candidate step at which a 1 s open-loop valve step does not diverge."""
    for dt in CANDIDATES:
        try:
            p = Params().replace(links=links, timestep=dt)
        except ParamError:
            continue
        res = run(RunSpec(params=p, controller="open-loop", duration=1.0))
        if res.trajectory.failure is None:
            return dt
    raise RuntimeError(f"no stable step for N = {links}")


def closed_loop(links: int, dt: float):
    return run(RunSpec(params=Params().replace(links=links, timestep=dt)))


def main() -> None:
    rows = []
    for n in (5, 10, 20):
        rows.append((n, stable_dt(n)))
    ref_n, ref_dt = 20, rows[-1][1] / 4
    ref = closed_loop(ref_n, ref_dt)
    print(f"reference: N = {ref_n}, dt = {ref_dt:g} s, wall {ref.trajectory.wall_time_s:.2f} s\n")
    print("| N | stable dt [s] | mode error 0 kg [%] | mode error 600 kg [%] | "
          "max abs(θ − θ_ref) [deg] | settling [s] | wall [s] | real-time factor |")
    print("|---|---|---|---|---|---|---|---|")
    for n, dt in rows:
        res = closed_loop(n, dt)
        e0, e600 = (first_mode_report(Params().replace(links=n, payload=mp))["chain_error_pct"]
                    for mp in (0.0, 600.0))
        if res.trajectory.failure:
            print(f"| {n} | {dt:g} | {e0:+.3f} | {e600:+.3f} | failed: "
                  f"{res.trajectory.failure[:40]} | | | |")
            continue
        err = math.degrees(np.max(np.abs(res.trajectory.theta - ref.trajectory.theta)))
        wall = res.trajectory.wall_time_s
        print(f"| {n} | {dt:g} | {e0:+.3f} | {e600:+.3f} | {err:.4f} | "
              f"{res.metrics['settling_time_s']:.3f} | {wall:.2f} | {5.0 / wall:.1f} |")


if __name__ == "__main__":
    main()

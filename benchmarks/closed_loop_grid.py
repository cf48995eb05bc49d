"""Issue-5 study on the MuJoCo plant: the robustness grid with the observer on and off, the
identified payloads, and the spillover map (N = 2, 3, 5, 10; raw states vs observer).

    python benchmarks/closed_loop_grid.py [--workers 2]
"""

import argparse
from concurrent.futures import ProcessPoolExecutor

from mjflex.params import Params
from mjflex.simulate import RunSpec, run

PAYLOADS = (0.0, 200.0, 400.0, 600.0)
BETAS = (1e9, 1.5e9, 2e9)


def _one(job):
    over, observer = job
    res = run(RunSpec(params=Params().replace(**over), observer=observer, identify=observer))
    return over, observer, res.metrics, res.trajectory.gains


def _ts(m):
    if m["failed"]:
        return "failed"
    return "never" if m["settling_time_s"] is None else f"{m['settling_time_s']:.2f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    grid = [({"payload": m, "beta_e": b}, obs) for obs in (True, False) for m in PAYLOADS
            for b in BETAS]
    spill = [({"links": n, "payload": m, "structural_damping": z}, obs)
             for z in (0.005, 0.0) for n in (2, 3, 5, 10) for m in (400.0, 600.0)
             for obs in (False, True)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(_one, grid))
        print("| observer | m_p [kg] | β_e [Pa] | m̂_p [kg] | EI scale | ts [s] | OS [%] | "
              "err [deg] | rev [1/s] | resid w [mm] | peak T [kN·m] | peak x_v [mm] |")
        print("|" + "---|" * 12)
        for over, obs, m, g in rows:
            mhat = f"{g['payload_used_kg']:.2f}" if "payload_used_kg" in g else "400 (nominal)"
            ei = f"{g['EI_scale']:.4f}" if "EI_scale" in g else "1"
            print(f"| {'on' if obs else 'off'} | {over['payload']:g} | {over['beta_e']:.2g} | "
                  f"{mhat} | {ei} | {_ts(m)} | {m['overshoot_pct']:.1f} | "
                  f"{m['final_error_deg']:+.3f} | {m['spool_cmd_reversals_per_s']:.1f} | "
                  f"{1e3 * m['residual_vibration_m']:.3f} | {m['peak_torque_nm'] / 1e3:.0f} | "
                  f"{1e3 * m['peak_spool_m']:.3f} |")
        print("\nspillover map (1 kHz control; settling time or failure):\n")
        print("| damping | N | m_p [kg] | raw states | observer + identification |")
        print("|---|---|---|---|---|")
        res = list(pool.map(_one, spill))
        for i in range(0, len(res), 2):
            (over, _, m_raw, _), (_, _, m_obs, _) = res[i], res[i + 1]
            print(f"| {over['structural_damping']:g} | {over['links']} | {over['payload']:g} | "
                  f"{_ts(m_raw)} | {_ts(m_obs)} |")


if __name__ == "__main__":
    main()

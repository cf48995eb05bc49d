"""Issue-4 study: both controllers on the analytic plant (P_s = 6e8 and 6e6) and the hybrid
controller on the MuJoCo plant fed the chain's raw states. Prints markdown tables.

    python benchmarks/controller_table.py [--workers 2]
"""

import argparse
import math
from concurrent.futures import ProcessPoolExecutor

from mjflex.controllers import CASE_A, CASE_B
from mjflex.params import Params
from mjflex.simulate import RunSpec, run

CASES = [("A", {}, CASE_A), ("B", {}, CASE_B), ("mp0", {"payload": 0.0}, CASE_A),
         ("mp600", {"payload": 600.0}, CASE_A), ("beta1e9", {"beta_e": 1e9}, CASE_A),
         ("beta2e9", {"beta_e": 2e9}, CASE_A)]
COLS = ["settling_time_s", "overshoot_pct", "final_error_deg", "peak_tip_deflection_m",
        "residual_vibration_m", "peak_torque_nm", "peak_spool_m", "spool_cmd_reversals_per_s",
        "min_pressure_pa", "max_pressure_pa"]
HEAD = ["ts [s]", "OS [%]", "err [deg]", "peak w [m]", "resid w [m]", "peak T [kN·m]",
        "peak x_v [mm]", "rev [1/s]", "min P [MPa]", "max P [MPa]"]


def _one(job):
    label, ctrl, plant, over, poles = job
    # raw plant states on both plants (the MuJoCo defaults of issue 5 are switched off here)
    res = run(RunSpec(params=Params().replace(**over), controller=ctrl, plant=plant,
                      poles=poles, theta0=math.radians(30), theta_final=math.radians(60),
                      observer=False, identify=False))
    return label, ctrl, res.metrics


def _fmt(key, v):
    if v is None:
        return "never"
    if key == "peak_torque_nm":
        return f"{v / 1e3:.0f}"
    if key in ("min_pressure_pa", "max_pressure_pa"):
        return f"{v / 1e6:.1f}"
    if key == "peak_spool_m":
        return f"{v * 1e3:.3f}"
    if key in ("peak_tip_deflection_m", "residual_vibration_m"):
        return f"{v:.4f}"
    return f"{v:.3g}" if key != "settling_time_s" else f"{v:.2f}"


def table(title, rows):
    print(f"\n### {title}\n")
    print("| case | controller | " + " | ".join(HEAD) + " |")
    print("|" + "---|" * (len(HEAD) + 2))
    for label, ctrl, m in rows:
        cells = [_fmt(k, m[k]) for k in COLS]
        if m.get("failed"):
            cells[0] = "failed"
        print(f"| {label} | {ctrl} | " + " | ".join(cells) + " |")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    groups = {
        "Analytic plant, P_s = 6e8 Pa (as printed)": [
            (lab, c, "analytic", over, poles) for lab, over, poles in CASES
            for c in ("backstepping", "sliding-mode")],
        "Analytic plant, P_s = 6e6 Pa": [
            (lab, c, "analytic", {**over, "supply_pressure": 6e6}, poles)
            for lab, over, poles in CASES for c in ("backstepping", "sliding-mode")],
        "MuJoCo plant (N = 10), raw chain states, hybrid controller": [
            (lab, "backstepping", "mujoco", over, poles) for lab, over, poles in CASES],
    }
    with ProcessPoolExecutor(args.workers) as pool:
        for title, jobs in groups.items():
            table(title, list(pool.map(_one, jobs)))


if __name__ == "__main__":
    main()

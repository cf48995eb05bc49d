"""What each piece of the crane controller buys: the stress suite (``--quick`` by default) with
one piece switched off at a time, on paper, realistic and mobile.

    python benchmarks/crane_ablation.py [--full] [--workers 2]

Prints, per variant and preset: feasible cases passed, the worst settling time over its limit,
the worst final error, residual tip vibration and hunting (the suite's criteria,
docs/robustness.md; docs/controller.md).
"""

from __future__ import annotations

import argparse
import time

from mjflex.robustness import run_suite, suite

VARIANTS = {
    "crane (all pieces)": {},
    "no active damping (damping 0)": {"damping": 0.0},
    "ramps not shaped to the mode (ramp_periods 0: 0.15 s)": {"ramp_periods": 0},
    "dashpot sees the planned acceleration (inertia_feedforward off)":
        {"inertia_feedforward": False},
    "no integral (lam_i 0)": {"lam_i": 0.0},
    "no deadband compensation": {"deadband_compensation": False},
    "no command filter": {"command_filter_hz": 0.0},
    "plan at the full valve speed (speed_margin 1)": {"speed_margin": 1.0},
    "no hold on a lapped valve (hold_enter 0)": {"hold_enter": 0.0},
    "no raising-deceleration cap (lift_decel 0)": {"lift_decel": 0.0},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--full", action="store_true", help="the whole suite, not --quick")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print("| variant | preset | pass / feasible | worst settling / limit | worst final error "
          "[deg] | worst tip vibration [mm] | worst hunting [1/s] |")
    print("|---|---|---|---|---|---|---|")
    for name, options in VARIANTS.items():
        for preset in ("paper", "realistic", "mobile"):
            start = time.perf_counter()
            v = [x for x in run_suite(suite(preset, "crane", quick=not args.full,
                                            options=options), workers=args.workers)
                 if x["feasible"]]
            ratio = max((x.get("settle_ratio") or 0.0) for x in v)
            err = max(abs(x.get("final_error_deg") or 0.0) for x in v)
            vib = max((x.get("vibration_m") or 0.0) for x in v)
            hunt = max((x.get("hunting_per_s") or 0.0) for x in v)
            passed = sum(x["pass"] for x in v)
            print(f"| {name} | {preset} | {passed}/{len(v)} | {ratio:.2f} | {err:.3f} | "
                  f"{1e3 * vib:.1f} | {hunt:.1f} |  <!-- {time.perf_counter() - start:.0f} s -->",
                  flush=True)


if __name__ == "__main__":
    main()

"""Wall time of a 5 s open-loop rollout vs bare mj_step stepping, and the analytic plant.

    python benchmarks/bench_plant.py [--repeats 3]
"""

import argparse
import json

from mjflex.bench import benchmark
from mjflex.simulate import RunSpec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    res = benchmark(RunSpec(controller="open-loop"), repeats=args.repeats)
    print(json.dumps(res, indent=2))
    print(f"actuator layer + rollout add {100 * (res['overhead_ratio'] - 1):.0f} % to bare "
          f"stepping; real-time factor {res['realtime_factor']:.1f}")


if __name__ == "__main__":
    main()

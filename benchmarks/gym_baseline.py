"""The bar a learned policy has to beat: the model-based controllers through the Gymnasium env.

    python benchmarks/gym_baseline.py

For each (preset, controller) of the README's table: the nominal episode (``FlexBoomEnv(preset=
...)``, 5 s, 30° -> 60°, seed 0) and a randomised batch of 16 episodes
(``FlexBoomVectorEnv(16, preset=..., randomize=True)``, seed 0: payload and β_e uniform over
Table 1's ranges, start and target over the stroke), each episode's return and settling time
(mjflex.gym.run_baseline).
"""

from __future__ import annotations

import numpy as np

from mjflex.gym import FlexBoomEnv, FlexBoomVectorEnv, run_baseline

CASES = (("paper", "backstepping"), ("paper", "sliding-mode"), ("realistic", "crane"),
         ("realistic", "backstepping"), ("mobile", "crane"), ("mobile", "backstepping"))


def main() -> None:
    print("| preset, controller | nominal: return, settling | batch of 16: return median (range)"
          " | settling median, worst | settled |")
    for preset, controller in CASES:
        nominal = run_baseline(FlexBoomEnv(preset=preset), 1, seed=0, controller=controller)[0]
        batch = run_baseline(FlexBoomVectorEnv(16, preset=preset, randomize=True), seed=0,
                             controller=controller)
        returns = np.array([r.episode_return for r in batch])
        settled = [r.settling_time_s for r in batch if r.settling_time_s is not None]
        settle = (f"{nominal.settling_time_s:.3f} s" if nominal.settling_time_s is not None
                  else "does not settle")
        spread = (f"{np.median(settled):.3f} s, {max(settled):.3f} s" if settled else "-")
        print(f"| {preset}, {controller} | {nominal.episode_return:.1f}, {settle} | "
              f"{np.median(returns):.1f} ({returns.min():.1f} to {returns.max():.1f}) | "
              f"{spread} | {len(settled)}/16 |")


if __name__ == "__main__":
    main()

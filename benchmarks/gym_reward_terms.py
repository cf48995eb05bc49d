"""The reward's terms under exploration: why the env's weights are what they are (issue 23).

    python benchmarks/gym_reward_terms.py [--episodes 6] [--w-vibration 2.5e-4]

For each preset, ``--episodes`` randomised episodes (``FlexBoomEnv(preset, randomize=True,
w_vibration=...)``, the default 20 ms control period) under two exploring policies: uniform
random actions in [-1, 1] and Gaussian ones of σ 0.37 (PPO's first policy with
``log_std_init=-1``, ``benchmarks/train_ppo.py``), each held for one step. Prints each term's
mean per step (``info["reward_*"]``, the step's mean over its ticks) and how many episodes ended
at an end stop. Seeds 0 .. episodes-1.
"""

from __future__ import annotations

import argparse

import numpy as np

from mjflex.gym import REWARD_TERMS, FlexBoomEnv


def terms(preset: str, episodes: int, w_vibration: float, draw) -> tuple[np.ndarray, int]:
    env = FlexBoomEnv(preset=preset, randomize=True, w_vibration=w_vibration)
    rng = np.random.default_rng(0)
    sums, steps, stops = np.zeros(len(REWARD_TERMS)), 0, 0
    for episode in range(episodes):
        env.reset(seed=episode)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(draw(rng))
            sums += [info[name] for name in REWARD_TERMS]
            steps += 1
            done = terminated or truncated
        stops += bool(terminated)
    return sums / steps, stops


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=6)
    ap.add_argument("--w-vibration", type=float, default=2.5e-4)
    args = ap.parse_args()
    policies = {
        "uniform [-1, 1]": lambda rng: rng.uniform(-1.0, 1.0, 1).astype(np.float32),
        "gaussian σ 0.37": lambda rng: np.clip(rng.normal(0.0, 0.37, 1), -1, 1).astype(
            np.float32)}
    print(f"w_vibration = {args.w_vibration:g}; mean per step over {args.episodes} randomised "
          f"episodes")
    print("| preset | policy | tracking | vibration | effort | vibration / tracking | "
          "end stops |")
    for preset in ("paper", "realistic", "mobile"):
        for name, draw in policies.items():
            mean, stops = terms(preset, args.episodes, args.w_vibration, draw)
            print(f"| {preset} | {name} | {mean[0]:.4g} | {mean[1]:.4g} | {mean[2]:.3g} | "
                  f"{mean[1] / mean[0]:.3g} | {stops}/{args.episodes} |")


if __name__ == "__main__":
    main()

"""Issue 23's targets: Stable-Baselines3 PPO learns the crane from the Gymnasium env.

    python benchmarks/train_ppo.py --preset paper [--steps 300000] [--envs 8] [--seed 0]
                                   [--eval 100] [--out ppo-paper]

Trains PPO on ``sb3_vec_env(envs, preset=..., randomize=True)`` (the env's defaults: a 20 ms
control period, scaled observations, float32; random start, target, payload and β_e each
episode) with the hyper-parameters of :data:`PPO_KWARGS` (the README's recommendation), then
runs the policy deterministically on ``--eval`` randomised episodes it never trained on (seeds
from 10**6 on) and prints the share that ends with ``is_success``. Writes into ``--out``: the
learning curve (``curve.png``: the training episodes' mean return and success share against
env steps, the wall time in the title), ``curve.csv``, the model (``model.zip``) and
``result.json`` (wall times, the collection's simulated seconds per wall second, the success
share). Targets (issue 23): >= 80 % success on ``paper``, >= 60 % on ``realistic`` within 300k
env steps; collection at 16 envs >= 20 simulated s per wall s.

``--collect-only`` measures SB3's collection over 5 rollouts after a first untimed one (its
first calls compile), with the policy's short updates between them, and prints the simulated
seconds per wall second (the training's figure leaves out the first rollout too).
"""

from __future__ import annotations

from mjflex.cli import single_threaded_blas  # imports no numpy

single_threaded_blas()

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np

PPO_KWARGS = dict(
    n_steps=256,         # per env: 8 envs x 256 = 2048 steps (41 s of crane) per update
    batch_size=256,
    n_epochs=10,
    gamma=0.99,          # 100 steps of 20 ms: a 2 s horizon, about one move
    gae_lambda=0.95,
    learning_rate=3e-4,
    clip_range=0.2,
    ent_coef=0.0,
    policy_kwargs=dict(net_arch=[64, 64], log_std_init=-1.0),  # std 0.37 of the valve at first
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--steps", type=int, default=300_000)
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval", type=int, default=100)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--collect-only", action="store_true")
    ap.add_argument("--ppo", action="append", default=[], metavar="KEY=VALUE",
                    help="override a PPO_KWARGS entry (a Python literal; policy_kwargs keys "
                         "as policy_kwargs.KEY), for studies: the targets are judged on the "
                         "defaults")
    args = ap.parse_args()
    kwargs = _overrides(args.ppo)

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor

    from mjflex.gym import FlexBoomEnv, sb3_vec_env

    torch.set_num_threads(1)
    venv = VecMonitor(sb3_vec_env(args.envs, preset=args.preset, randomize=True),
                      info_keywords=("is_success",))
    period = venv.get_attr("config")[0].control_period

    class Timing(BaseCallback):
        """Wall time of SB3's collection, and the training episodes' returns and successes."""

        def __init__(self) -> None:
            super().__init__()
            self.collect_s, self.collected, self.episodes = 0.0, 0, []
            self.rollouts = 0  # the first is not timed: numba's first calls compile

        def _on_rollout_start(self) -> None:
            self._t0, self._n0 = time.perf_counter(), self.num_timesteps

        def _on_rollout_end(self) -> None:
            self.rollouts += 1
            if self.rollouts > 1:
                self.collect_s += time.perf_counter() - self._t0
                self.collected += self.num_timesteps - self._n0

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    self.episodes.append((self.num_timesteps, info["episode"]["r"],
                                          bool(info.get("is_success", False))))
            return True

    model = PPO("MlpPolicy", venv, seed=args.seed, verbose=0, device="cpu", **kwargs)
    timing = Timing()
    if args.collect_only:
        model.learn(args.envs * kwargs["n_steps"] * 6, callback=timing)
        sim = timing.collected * period / timing.collect_s
        print(f"collection: {args.envs} envs, {args.preset}: {timing.collected} steps in "
              f"{timing.collect_s:.1f} s = {sim:.1f} simulated s per wall s")
        return
    t0 = time.perf_counter()
    model.learn(args.steps, callback=timing)
    train_s = time.perf_counter() - t0
    sim = timing.collected * period / timing.collect_s

    env = FlexBoomEnv(preset=args.preset, randomize=True)
    successes, returns = 0, []
    t1 = time.perf_counter()
    for episode in range(args.eval):
        obs, _ = env.reset(seed=10**6 + episode)
        total, done, info = 0.0, False, {}
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        successes += bool(info.get("is_success"))
        returns.append(total)
    eval_s = time.perf_counter() - t1
    share = successes / max(args.eval, 1)
    print(f"{args.preset}: {args.steps} steps, {args.envs} envs, train {train_s:.0f} s "
          f"(collection {timing.collect_s:.0f} s, {sim:.1f} simulated s per wall s); "
          f"deterministic on {args.eval} held-out randomised episodes: success "
          f"{successes}/{args.eval} = {100 * share:.0f} %, return median "
          f"{np.median(returns):.2f}")
    out = args.out or Path(f"ppo-{args.preset}")
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    with open(out / "curve.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["env_steps", "episode_return", "is_success"])
        w.writerows(timing.episodes)
    (out / "result.json").write_text(json.dumps({
        "preset": args.preset, "steps": args.steps, "envs": args.envs, "seed": args.seed,
        "ppo": {k: v for k, v in kwargs.items() if k != "policy_kwargs"},
        "policy_kwargs": kwargs["policy_kwargs"], "train_wall_s": train_s,
        "collection_wall_s": timing.collect_s, "simulated_s_per_wall_s": sim,
        "eval_episodes": args.eval, "eval_success": successes, "eval_success_share": share,
        "eval_return_median": float(np.median(returns)), "eval_wall_s": eval_s}, indent=2))
    _plot(out / "curve.png", timing.episodes, args, train_s, share)


def _overrides(items: list[str]) -> dict:
    import ast
    import copy

    kwargs = copy.deepcopy(PPO_KWARGS)
    for item in items:
        key, _, value = item.partition("=")
        if not value or (key not in kwargs and not key.startswith("policy_kwargs.")):
            raise SystemExit(f"--ppo {item!r}: give KEY=VALUE, KEY one of "
                             f"{', '.join(kwargs)} or policy_kwargs.KEY")
        target = kwargs["policy_kwargs"] if key.startswith("policy_kwargs.") else kwargs
        target[key.removeprefix("policy_kwargs.")] = ast.literal_eval(value)
    return kwargs


def _plot(path: Path, episodes: list, args: argparse.Namespace, wall_s: float,
          share: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not episodes:
        return
    steps = np.array([e[0] for e in episodes], dtype=float)
    rets = np.array([e[1] for e in episodes], dtype=float)
    succ = np.array([e[2] for e in episodes], dtype=float)
    window = max(1, len(episodes) // 30)
    kernel = np.ones(window) / window
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(steps, rets, ".", alpha=0.15, color="tab:blue")
    if len(rets) >= window:
        ax.plot(steps[window - 1:], np.convolve(rets, kernel, "valid"), color="tab:blue",
                label=f"episode return (mean of {window})")
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return")
    ax2 = ax.twinx()
    if len(succ) >= window:
        ax2.plot(steps[window - 1:], np.convolve(succ, kernel, "valid"), color="tab:green",
                 label="training episodes ending with is_success")
    ax2.set_ylim(0, 1)
    ax2.set_ylabel("success share")
    ax.set_title(f"PPO on {args.preset}, {args.envs} envs: {wall_s:.0f} s wall; held-out "
                 f"deterministic success {100 * share:.0f} %")
    fig.legend(loc="center right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    main()

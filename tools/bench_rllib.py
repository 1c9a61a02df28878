#!/usr/bin/env python3
"""Training throughput of Ray RLlib's PPO (1 and 2 env runners) beside stable-baselines3's PPO
on CricketStairs-v0, in one run (needs the distributed extra).

SB3: ``configs/train/ppo.yml``'s CricketStairs-v0 PPO (2 native environments, n_steps 512,
batch 256, 5 epochs, 64x64, one torch thread) for ``--steps`` environment steps after one
warm-up rollout. RLlib: ``configs/train/rllib_ppo.yml``'s entry (the same batch of 1024 steps
per update, minibatch 256, 5 epochs, 64x64) with ``N`` env runners of ``--envs-per-runner``
native environments each, on a local Ray bound to 127.0.0.1, for the iterations that make
``--steps`` after one warm-up iteration. It reports the mean wall time of an iteration and
RLlib's own timer of the learner update (``learner_update_timer``, which RLlib smooths over
iterations), hence the learner's throughput (batch / update time); the rest of an iteration
is sampling, weight sync and metrics. Prints a Markdown table.

    python tools/bench_rllib.py --steps 10240
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")

ENV_ID = "cricket_gym/CricketStairs-v0"


def sb3_rate(steps: int) -> float:
    """Environment steps per second of SB3 PPO, updates included."""
    from stable_baselines3 import PPO

    from cricket_gym import CONFIG_DIR
    from cricket_gym.sb3 import CricketVecEnv
    from cricket_gym.train import _policy_kwargs, load_config, set_threads

    set_threads()
    cfg = load_config(CONFIG_DIR / "train" / "ppo.yml", ENV_ID)
    venv = CricketVecEnv(ENV_ID, n_envs=cfg.n_envs, **cfg.env_kwargs)
    model = PPO(
        "MlpPolicy",
        venv,
        seed=0,
        device="cpu",
        policy_kwargs=_policy_kwargs(cfg.policy_kwargs),
        **cfg.ppo,
    )
    rollout = cfg.ppo["n_steps"] * cfg.n_envs
    model.learn(rollout)  # warm-up
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - start)
    venv.close()
    return rate


def _timer(result: dict[str, Any], name: str) -> float:
    t = result.get("timers", {}).get(name)
    return float(t) if isinstance(t, (int, float)) else float("nan")


def rllib_rate(steps: int, runners: int, envs: int) -> dict[str, float]:
    """RLlib PPO: steps/s over the iterations after the first, and mean per-iteration times."""
    from cricket_gym import CONFIG_DIR
    from cricket_gym.rllib import algo_config, load_config, ray_session

    cfg = load_config(CONFIG_DIR / "train" / "rllib_ppo.yml", ENV_ID)
    cfg.num_env_runners, cfg.envs_per_runner = runners, envs
    batch = cfg.ppo["train_batch_size"]
    iters = max(1, round(steps / batch))
    with ray_session(None, num_cpus=max(2, runners)):
        algo = algo_config(cfg, seed=0).build_algo()
        algo.train()  # warm-up
        rows = []
        start = time.perf_counter()
        done0 = None
        for _ in range(iters):
            t0 = time.perf_counter()
            r = algo.train()
            wall = time.perf_counter() - t0
            n = int(r["env_runners"]["num_env_steps_sampled_lifetime"])
            done0 = (
                done0
                if done0 is not None
                else n - int(r["env_runners"].get("num_env_steps_sampled", batch))
            )
            rows.append(
                (wall, _timer(r, "env_runner_sampling_timer"), _timer(r, "learner_update_timer"))
            )
        total = time.perf_counter() - start
        sampled = n - done0
        algo.stop()
    mean = [sum(x[k] for x in rows) / len(rows) for k in range(3)]
    return {
        "steps_per_s": sampled / total,
        "iter_s": mean[0],
        "sample_s": mean[1],
        "learn_s": mean[2],
        "overhead_s": mean[0] - mean[1] - mean[2],
        "batch": batch,
        "learner_steps_per_s": batch / mean[2],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10240, help="environment steps per measurement")
    ap.add_argument("--envs-per-runner", type=int, default=2)
    ap.add_argument("--runners", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    print(f"CPUs: {os.cpu_count()}; {args.steps} environment steps each\n")
    rate = sb3_rate(args.steps)
    print(
        "| engine | env runners × envs | env steps/s | iteration (s) | learner update (s) | "
        "learner steps/s |"
    )
    print("|---|---|---|---|---|---|")
    print(f"| SB3 PPO | 1 process × 2 | {rate:.0f} | | | |")
    for n in args.runners:
        r = rllib_rate(args.steps, n, args.envs_per_runner)
        print(
            f"| RLlib PPO | {n} × {args.envs_per_runner} | {r['steps_per_s']:.0f} | "
            f"{r['iter_s']:.2f} | {r['learn_s']:.2f} | {r['learner_steps_per_s']:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Throughput and memory of the cricket_gym environments, with references from the same run.

Prints Markdown tables (used in docs/performance.md):
1. CricketStairs-v0 from Python, one environment: steps per second and real-time factor
   (simulated seconds per wall second; one step is 0.02 s), beside Gymnasium's MuJoCo Ant-v5
   (one step is 0.05 s) measured straight after, and their ratio.
2. Environment steps per second with 1, 2, 4, 8 and 16 environments for the native vector
   environment (cricket_gym.sb3.CricketVecEnv: N simulations stepped in Rust in one call),
   stable-baselines3's DummyVecEnv and SubprocVecEnv over the same environment, and the
   ratios the targets are stated in. Each environment takes the same number of steps in every
   row; each repeat measures every row and kind in turn, and the ratios are taken within a
   repeat (then the median), because this machine's speed drifts over minutes.
3. Memory: resident set size added per environment (native vector environment, 16 vs 1).

Random actions scaled by 0.3 (the residual gait keeps walking); episodes that end are reset.
Needs gymnasium[mujoco] for the Ant-v5 row (installed by `make bench`).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
from bench_reference import measure  # tools/ is on sys.path when this script runs
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

import cricket_gym
from cricket_gym.sb3 import CricketVecEnv

ENV_ID = "cricket_gym/CricketStairs-v0"
STEP_S = 0.02


def rss_mb() -> float:
    """Resident set size of this process (MB), from /proc/self/status."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def vec_rate(venv: VecEnv, steps_per_env: int, seed: int) -> float:
    """Environment steps per second of a VecEnv (all environments counted), each
    environment taking ``steps_per_env`` steps: every row simulates the same stretch of
    each episode, whatever the number of environments (the gait's steps differ in cost
    along a climb)."""
    venv.seed(seed)
    venv.reset()
    n = venv.num_envs
    rng = np.random.default_rng(seed)
    calls = max(steps_per_env, 20) + 1
    acts = (0.3 * rng.uniform(-1, 1, size=(calls, n, 20))).astype(np.float32)
    venv.step(acts[0])  # warm-up (subprocess start-up is not throughput)
    start = time.perf_counter()
    for a in acts[1:]:
        venv.step(a)
    wall = time.perf_counter() - start
    venv.close()
    return (calls - 1) * n / wall


def make_single() -> gym.Env:
    return gym.make(ENV_ID)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--steps", type=int, default=3000, help="steps of the single-environment rows"
    )
    parser.add_argument(
        "--steps-per-env",
        type=int,
        default=1000,
        help="steps of each environment in the vector rows",
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--envs", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    parser.add_argument("--no-ant", action="store_true", help="skip the Ant-v5 reference")
    args = parser.parse_args()
    print(f"cricket_gym {cricket_gym.__version__}, {os.cpu_count()} CPUs\n")

    # 1. Single environment from Python, and Ant-v5 in the same run.
    ours = sorted(measure(args.steps, s, ENV_ID, 0.3)[0] for s in range(args.repeats))
    rows = [("CricketStairs-v0 (Rust core, Python env)", ours, STEP_S)]
    if not args.no_ant:
        ant_dt = gym.make("Ant-v5").unwrapped.dt
        ant = sorted(measure(args.steps, s)[0] for s in range(args.repeats))
        rows.append(("Ant-v5 (MuJoCo, Gymnasium)", ant, ant_dt))
    print("| environment | steps/s (median) | real-time factor (range) |")
    print("|---|---|---|")
    for name, rates, dt in rows:
        med = rates[len(rates) // 2]
        print(
            f"| {name} | {med:.0f} | {med * dt:.1f}× ({rates[0] * dt:.1f}–{rates[-1] * dt:.1f}) |"
        )
    if len(rows) == 2:
        r = (ours[len(ours) // 2] * STEP_S) / (rows[1][1][len(rows[1][1]) // 2] * rows[1][2])
        print(f"\nreal-time factor ratio CricketStairs-v0 / Ant-v5: {r:.2f}\n")

    # 2. Vector environments.
    # Every repeat measures every row and kind in turn, so that the machine's drift over
    # minutes spreads over all of them; ratios are taken within a repeat, then the median.
    kinds = ("native", "dummy", "subproc")
    runs: dict[tuple[str, int], list[float]] = {(k, n): [] for k in kinds for n in args.envs}
    for s in range(args.repeats):
        for n in args.envs:
            makers = {
                "native": lambda n=n: CricketVecEnv(ENV_ID, n_envs=n),
                "dummy": lambda n=n: DummyVecEnv([make_single] * n),
                "subproc": lambda n=n: SubprocVecEnv([make_single] * n, start_method="forkserver"),
            }
            for kind in kinds:
                runs[(kind, n)].append(vec_rate(makers[kind](), args.steps_per_env, s))

    def med(xs: list[float]) -> float:
        return sorted(xs)[len(xs) // 2]

    one = args.envs[0]
    single = ours[len(ours) // 2]
    print(
        f"| envs | native steps/s | × native {one} env (same repeat) | × gym.make env "
        "| DummyVecEnv | SubprocVecEnv | native / Subproc (same repeat) |"
    )
    print("|---|---|---|---|---|---|---|")
    for n in args.envs:
        nat = runs[("native", n)]
        scale = med([a / b for a, b in zip(nat, runs[("native", one)])])
        vs_sub = med([a / b for a, b in zip(nat, runs[("subproc", n)])])
        print(
            f"| {n} | {med(nat):.0f} | {scale:.2f} | {med(nat) / single:.2f} "
            f"| {med(runs[('dummy', n)]):.0f} | {med(runs[('subproc', n)]):.0f} | {vs_sub:.2f} |"
        )

    # 3. Memory per environment.
    one = CricketVecEnv(ENV_ID, n_envs=1)
    one.reset()
    for _ in range(50):
        one.step(np.zeros((1, 20), dtype=np.float32))
    before = rss_mb()
    many = CricketVecEnv(ENV_ID, n_envs=17)
    many.reset()
    for _ in range(50):
        many.step(np.zeros((17, 20), dtype=np.float32))
    after = rss_mb()
    many.close()
    one.close()
    print(
        f"\nmemory: {after - before:.1f} MB for 17 more environments "
        f"= {(after - before) / 17:.2f} MB per environment (RSS, after 50 steps)"
    )


if __name__ == "__main__":
    main()

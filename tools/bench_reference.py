#!/usr/bin/env python3
"""Reference speed for `make bench`: Gymnasium's MuJoCo Ant-v5 on one core, in the same run.

This machine's speed drifts by tens of percent between runs, so the project's real-time factor
is judged against a reference measured alongside it. Prints Ant-v5's environment steps per
second and real-time factor (simulated seconds per wall second; one step is dt = 0.05 s).
Needs `gymnasium[mujoco]` (installed by `make bench`, not by `make test`).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np


def measure(
    steps: int, seed: int, env_id: str = "Ant-v5", scale: float = 1.0
) -> tuple[float, float]:
    """Steps per second and real-time factor of `env_id` under random actions (uniform in
    ±`scale`); episodes that end are reset."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    shape = env.action_space.shape
    actions = (scale * rng.uniform(-1.0, 1.0, size=(steps, *shape))).astype(np.float32)
    dt = env.unwrapped.dt
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    wall = time.perf_counter() - start
    env.close()
    return steps / wall, steps * dt / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    results = sorted(measure(args.steps, seed) for seed in range(args.repeats))
    sps, rtf = results[len(results) // 2]
    print(
        f"| Ant-v5 (MuJoCo, Gymnasium, Python) | {sps:.0f} env steps/s | "
        f"{rtf:.1f}x real time (median of {args.repeats}; "
        f"range {results[0][1]:.1f}-{results[-1][1]:.1f}x) |"
    )


if __name__ == "__main__":
    main()

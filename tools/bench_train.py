#!/usr/bin/env python3
"""PPO training throughput on CricketStairs-v0 beside PPO on a null environment.

The null environment has the same observation and action spaces and the same number of
environments but does no work (zeros, never ends), so the ratio of the two training rates
(environment steps per second, PPO's updates included) is the share of training time that is
not simulation. Both run in this process, one after the other, with the hyperparameters of
``configs/train/ppo.yml`` and one torch thread. Prints a Markdown table.

It also times the native vector environment's ``step_wait`` inside PPO's rollouts. Were the
rest of training (policy, buffer, updates) as cheap per step as with the null environment, the
ratio could be at most ``t_null / (t_null + t_step)``, with ``t_null`` the null run's time per
environment step and ``t_step`` the simulation's: the bound this simulation cost puts on the
ratio, whatever the Python layer does.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv

from cricket_gym import CONFIG_DIR
from cricket_gym.sb3 import CricketVecEnv
from cricket_gym.train import _policy_kwargs, load_config, set_threads

ENV_ID = "cricket_gym/CricketStairs-v0"


class TimedVecEnv(CricketVecEnv):
    """The native vector environment, adding up the wall time spent in ``step_wait``."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.step_s = 0.0
        self.steps = 0

    def step_wait(self):
        start = time.perf_counter()
        out = super().step_wait()
        self.step_s += time.perf_counter() - start
        self.steps += self.num_envs
        return out


class NullVecEnv(VecEnv):
    """The spaces of another VecEnv, and nothing else: zero observations and rewards."""

    def __init__(self, like: VecEnv) -> None:
        super().__init__(like.num_envs, like.observation_space, like.action_space)
        self._obs = np.zeros((like.num_envs, *like.observation_space.shape), dtype=np.float32)

    def reset(self) -> np.ndarray:
        return self._obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        pass

    def step_wait(self):
        n = self.num_envs
        return self._obs.copy(), np.zeros(n, np.float32), np.zeros(n, bool), [{} for _ in range(n)]

    def close(self) -> None:
        pass

    def get_attr(self, attr_name, indices=None):
        return [None] * self.num_envs

    def set_attr(self, attr_name, value, indices=None) -> None:
        pass

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [None] * self.num_envs

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * self.num_envs


def rate(venv: VecEnv, steps: int) -> float:
    """Environment steps per second of PPO.learn over `steps` (updates included)."""
    cfg = load_config(CONFIG_DIR / "train" / "ppo.yml", ENV_ID)
    ppo = {k: v for k, v in cfg.ppo.items() if not isinstance(v, str)}
    model = PPO(
        "MlpPolicy",
        venv,
        device="cpu",
        seed=0,
        policy_kwargs=_policy_kwargs(cfg.policy_kwargs),
        **ppo,
    )
    model.learn(total_timesteps=cfg.ppo.get("n_steps", 512) * venv.num_envs)  # warm-up
    if isinstance(venv, TimedVecEnv):
        venv.step_s, venv.steps = 0.0, 0
    start = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    wall = time.perf_counter() - start
    venv.close()
    return steps / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10240)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--n-envs", type=int, default=None, help="environments (default: the config's n_envs)"
    )
    args = parser.parse_args()
    set_threads()
    cfg = load_config(CONFIG_DIR / "train" / "ppo.yml", ENV_ID)
    if args.n_envs is not None:
        if args.n_envs < 1:
            parser.error(f"--n-envs must be at least 1, got {args.n_envs}")
        cfg.n_envs = args.n_envs
    ours, null, step_us, bounds = [], [], [], []
    for _ in range(args.repeats):
        timed = TimedVecEnv(ENV_ID, n_envs=cfg.n_envs, **cfg.env_kwargs)
        ours.append(rate(timed, args.steps))
        like = CricketVecEnv(ENV_ID, n_envs=cfg.n_envs)
        null.append(rate(NullVecEnv(like), args.steps))
        like.close()
        t_step, t_null = timed.step_s / timed.steps, 1.0 / null[-1]
        step_us.append(1e6 * t_step)
        bounds.append(t_null / (t_null + t_step))  # within a repeat: the machine drifts

    def med(xs: list[float]) -> float:
        return sorted(xs)[len(xs) // 2]

    o, z = med(ours), med(null)
    print(
        f"PPO ({cfg.n_envs} envs, n_steps {cfg.ppo.get('n_steps')}, {args.steps} steps, "
        f"median of {args.repeats})\n"
    )
    print("| environment | env steps/s with updates | ratio to null |")
    print("|---|---|---|")
    print(f"| CricketStairs-v0 (native vector env) | {o:.0f} | {o / z:.2f} |")
    print(f"| null env, same spaces | {z:.0f} | 1.00 |")
    print(
        f"\nsimulation (step_wait inside PPO): {med(step_us):.0f} µs per environment step, "
        f"{med(step_us) * 1e-6 * o:.0%} of training time; with the rest as cheap as the null "
        f"run's, the ratio could be at most {med(bounds):.2f}"
    )


if __name__ == "__main__":
    main()

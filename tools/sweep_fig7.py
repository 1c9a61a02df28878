#!/usr/bin/env python3
"""The Fig. 7 rule's threshold factor and time window, swept on mode-switch courses.

Runs ``cricket_gym.evaluate.fig7_rule(factor=F, window_s=W)`` on
``cricket_gym/CricketModeSwitch-v0`` for every pair of ``--factors`` and ``--windows`` over
the reset seeds ``--seeds`` (the default course of configs/env/common.yaml, or, with
``--block H [H ...]``, 6 m courses with one 3 m deep block of H h_t, every seed at every
height), and prints, per pair, the goals reached, the mean energy per metre (over every
course, and over those that reached the goal), switches per course and how the other courses
ended: a termination (``tipped``, ``body_contact``, ``time_limit``) or a gait failure, by
where the gait gave up (``phase3``: a Phase 3 rear lift; ``pose``: no track pitch reaches a
pose; ``lift``: a lift refused outside Phase 3, as the flat-ground walking loops' first lift;
``other``). ``--json FILE`` also writes every episode. These runs measure the defaults (factor 1,
window 1 s; figures in docs/results/README.md, "The rule's defaults"):

    .venv/bin/python tools/sweep_fig7.py --factors 0.8 1 1.25 1.5 2 --windows 1 2 3 5 \
        --seeds 100-119,10000-10019
    .venv/bin/python tools/sweep_fig7.py --factors 0.8 1 1.25 --windows 1 3 \
        --seeds 100-119,10000-10019,200-259
    .venv/bin/python tools/sweep_fig7.py --factors 0.8 1 1.25 --windows 1 3 --seeds 1,2,3,7 \
        --block 1.5 2 2.5 3
"""

from __future__ import annotations

import argparse
import json
import os
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from cricket_gym.evaluate import Episode, fig7_rule, run_episodes


def outcome(e: Episode) -> str:
    """How an episode ended: ``goal``, a termination, or ``gait_failure:<where>``."""
    if e.success:
        return "goal"
    failure = e.gait_failure
    if not failure:
        return e.termination or "time_limit"
    if "phase 3" in failure:
        where = "phase3"
    elif "track pitch" in failure:
        where = "pose"
    elif "refusing to lift" in failure:
        where = "lift"
    else:
        where = "other"
    return f"gait_failure:{where}"


def run(job: tuple[float, float, int, float | None]) -> dict[str, Any]:
    """One episode of the rule with ``factor`` and ``window`` on course ``seed`` (``block``:
    one block of that many h_t)."""
    factor, window, seed, block = job
    config: dict[str, Any] = {}
    if block is not None:
        config["course"] = {
            "min_height_ht": block,
            "max_height_ht": block,
            "stairs_probability": 0.0,
            "length_m": 6.0,
            "min_depth_m": 3.0,
            "max_depth_m": 3.0,
        }
    [e] = run_episodes(
        "cricket_gym/CricketModeSwitch-v0",
        fig7_rule(factor=factor, window_s=window),
        [seed],
        name="Fig. 7 rule",
        env_kwargs={"config": config},
    )
    return {
        "factor": factor,
        "window": window,
        "seed": seed,
        "block_ht": block,
        "outcome": outcome(e),
        "energy_per_m": e.energy_per_m,
        "switches": float(e.switches),
    }


def seed_range(text: str) -> list[int]:
    """Comma-separated seeds and inclusive ranges ``A-B``: ``1,2,100-119``."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds.extend(range(int(lo), int(hi or lo) + 1))
    return seeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--factors", type=float, nargs="+", default=[0.8, 1.0, 1.25, 1.5, 2.0])
    parser.add_argument("--windows", type=float, nargs="+", default=[1.0, 2.0, 3.0, 5.0])
    parser.add_argument("--seeds", type=seed_range, default=seed_range("100-119"))
    parser.add_argument(
        "--block", type=float, nargs="+", default=None, help="one block of each of these h_t"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--json", default=None, help="write every episode to this file")
    args = parser.parse_args()
    pairs = [(f, w) for f in args.factors for w in args.windows]
    blocks = args.block or [None]
    jobs = [(f, w, s, b) for f, w in pairs for b in blocks for s in args.seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run, jobs))
    if args.json:
        with open(args.json, "w") as out:
            json.dump(results, out, indent=1)
    print("| factor | window (s) | goals | J/m (all) | J/m (goals) | switches | other outcomes |")
    print("|---|---|---|---|---|---|---|")
    for f, w in pairs:
        rs = [r for r in results if r["factor"] == f and r["window"] == w]
        kinds = Counter(r["outcome"] for r in rs)
        goals = [r["energy_per_m"] for r in rs if r["outcome"] == "goal"]
        others = ", ".join(f"{k} {n}" for k, n in sorted(kinds.items()) if k != "goal")
        print(
            f"| {f:g} | {w:g} | {kinds['goal']}/{len(rs)} "
            f"| {np.mean([r['energy_per_m'] for r in rs]):.0f} "
            f"| {np.mean(goals) if goals else float('nan'):.0f} "
            f"| {np.mean([r['switches'] for r in rs]):.2f} | {others} |"
        )


if __name__ == "__main__":
    main()

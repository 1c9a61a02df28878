"""``cricket-gym demo`` (``make demo``): the project's main job on the built-in defaults.

1. The scripted climb of the paper at 1, 2, 3 and 4 h_t (its table).
2. A short PPO fine-tune of the residual gait (``CricketStairs-v0``) from the bundled config,
   with a progress bar.
3. A table comparing the scripted gait, the short run and the pretrained policy
   (``training/pretrained/stairs.zip``) at 1 h_t over a few seeds.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from . import CONFIG_DIR
from .evaluate import model_policy, run_episodes, summarize, zero_policy
from .train import train

STAIRS = "cricket_gym/CricketStairs-v0"
PRETRAINED = CONFIG_DIR.parent / "training" / "pretrained" / "stairs.zip"


def _fmt(x: float, spec: str) -> str:
    return format(x, spec) if math.isfinite(x) else "n/a"


def main(out: Path = Path("runs"), timesteps: int = 8192, seeds: int = 3) -> int:
    """Run the demo; returns 0."""
    from . import results

    t0 = time.time()
    print("== 1. The paper's scripted climb (cricket-gym climb --rise 1 2 3 4) ==\n")
    res = results.run_all([1.0, 2.0, 3.0, 4.0], 0.6, 1, [], None)
    print(results.climb_table_markdown(res.climbs))

    print(f"\n== 2. A short PPO fine-tune of the residual gait ({timesteps} steps) ==\n")
    run = train(
        env_id=STAIRS,
        timesteps=timesteps,
        run_dir=out / f"demo-{time.strftime('%Y%m%d-%H%M%S')}",
        progress_bar=True,
    )

    print(f"\n== 3. Scripted against learned at 1 h_t ({seeds} seeds each) ==\n")
    kwargs = {"rise": 1.0, "domain_randomization": True}
    rows = [("scripted gait (zero residual)", zero_policy(STAIRS))]
    rows.append((f"short run ({run / 'final.zip'})", model_policy(run / "final.zip")[0]))
    if PRETRAINED.is_file():
        rows.append((f"pretrained ({PRETRAINED.name})", model_policy(PRETRAINED)[0]))
    else:
        print(f"(no pretrained policy at {PRETRAINED})")
    print("| policy | success | time (s) | J/m mean ± std | min margin (m) |")
    print("|---|---|---|---|---|")
    for name, policy in rows:
        s = summarize(run_episodes(STAIRS, policy, range(seeds), name=name, env_kwargs=kwargs))
        print(
            f"| {name} | {s['success_rate']:.0%} | {_fmt(s['time_s_mean'], '.1f')} | "
            f"{_fmt(s['energy_per_m_mean'], '.0f')} ± {_fmt(s['energy_per_m_std'], '.0f')} | "
            f"{_fmt(s['min_stability_margin_m'], '+.3f')} |"
        )
    print(f"\ndemo finished in {time.time() - t0:.0f} s; the short run is in {run}")
    return 0

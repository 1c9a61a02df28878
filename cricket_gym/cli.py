"""The ``cricket-gym`` command: ``climb`` (the paper's climbing results), ``train`` (PPO),
``evaluate`` (a trained model) and ``bench`` (learned against scripted).

Subcommands are registered in :func:`build_parser`, one ``_add_<name>`` function each.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import CricketGymError, __version__, soak
from .replay import cli as replay_cli


def _positive_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return x


def _nonnegative_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(x) and x >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return x


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return n


MAX_SEED = 2**63 - 1
"""The largest reset seed the core takes."""


def _robot_count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number of robots >= 1, got {text!r}"
        ) from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a number of robots >= 1, got {n}")
    return n


def _seed(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if not 0 <= n <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected a seed in [0, 2**63 - 1], got {n}")
    return n


def _count(n: int, noun: str) -> str:
    """``1 episode``, ``2 episodes``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _run_folder(kind: str) -> Path:
    """A new folder ``runs/<kind>-<time>/`` for an exploratory run's outputs (exploratory runs
    never write into the repository's tracked files unless ``--out`` says so)."""
    return Path("runs") / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}"


def _add_climb(sub: Any) -> None:
    from .results import DEFAULT_SWEEP_HT, LOWEST_WALK_HT

    p = sub.add_parser(
        "climb",
        help="climb steps with the scripted gait; write the paper's table and figures",
        description=(
            "Run the scripted climbing gait on steps of the given rises and the "
            "rolling-versus-walking sweep, and write into DIR: climb_table.md, "
            "climb_table.csv, fig5_energy_per_step.png, fig6_power.png, roll_vs_walk.png and "
            "roll_vs_walk.csv. Failed climbs are reported as failures, with their reason. "
            f"Walking at obstacle height 0 is run on a {LOWEST_WALK_HT:g} h_t step (the gait "
            "needs a step to climb). --down descends the steps instead; --robots N --seed S "
            "climbs each rise with N domain-randomised robots, drawn from reset seeds S, S+1, "
            "..., S+N-1 as CricketStairs-v0 with domain_randomization draws them. --planner "
            "rules|search chooses the climber (default: configs/gait/climb.yaml's "
            "planner.enabled). A building "
            "flight: --rise 1.7 --tread 0.28 --steps 8. Progress goes to stderr (a bar when "
            "tqdm is installed and stderr is a terminal, else a counted line per run)."
        ),
    )
    p.add_argument(
        "--rise",
        type=_positive_float,
        action="extend",
        nargs="+",
        metavar="R",
        help="rise of the steps in h_t, one climb each (repeatable, e.g. --rise 1 2 or "
        "--rise 1 --rise 2; default 1 2 3 4)",
    )
    p.add_argument(
        "--tread",
        type=_positive_float,
        default=0.6,
        metavar="D",
        help="tread depth (m; default 0.6)",
    )
    p.add_argument(
        "--steps",
        type=_positive_int,
        default=1,
        metavar="N",
        help="number of steps (default 1; a staircase is climbed a step at a time, and needs treads of about 0.8 m: see docs/results/README.md)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output folder (default runs/climb-<time>/; --out docs/results regenerates the "
        "committed results)",
    )
    p.add_argument(
        "--down",
        action="store_true",
        help="descend the same steps: the robot starts on the top level, the goal is the "
        "floor past the last edge (neither climber descends: each such climb is reported "
        "as a failure, with the climber's reason)",
    )
    p.add_argument(
        "--planner",
        choices=("rules", "search"),
        default=None,
        help="the climber: rules (the rule-based gait) or search (the search-based planner); "
        "the sweep's single-step walks use it too, so that rolling is compared against the "
        "chosen gait (default: configs/gait/climb.yaml's planner.enabled; not 'search' with "
        "--record)",
    )
    p.add_argument(
        "--robots",
        type=_robot_count,
        default=None,
        metavar="N",
        help="climb each rise with N domain-randomised robots (configs/env/common.yaml's "
        "randomize ranges) instead of the nominal one; with --seed S their reset seeds are "
        "S, S+1, ..., S+N-1 (default: the nominal robot; --seed alone: one robot)",
    )
    p.add_argument(
        "--seed",
        type=_seed,
        default=None,
        metavar="S",
        help="base reset seed of the randomised robots (default 0; implies --robots 1 when "
        "--robots is not given)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object per climb on stdout (and nothing else; progress and "
        "notes go to stderr)",
    )
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (the counted line per run stays on stderr)",
    )
    p.add_argument(
        "--sweep",
        type=_nonnegative_float,
        nargs="+",
        default=list(DEFAULT_SWEEP_HT),
        metavar="H",
        help="obstacle heights (h_t) of the rolling-versus-walking comparison, each a single "
        "step of 0.6 m tread whatever --tread and --steps say (default 0 0.5 ... 4)",
    )
    p.add_argument(
        "--jobs",
        type=_positive_int,
        default=None,
        metavar="J",
        help="runs in parallel (default: the number of CPUs)",
    )
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="FILE",
        help="also record the first climb, every control step, into FILE for `cricket-gym "
        "replay` (the same gait as CricketStairs-v0 with a zero residual; with --robots, the "
        "first robot; not with --down)",
    )
    p.set_defaults(func=_climb)


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


def _climb_seeds(args: argparse.Namespace) -> list[int] | None:
    """The randomised robots' reset seeds (None: the nominal robot)."""
    if args.robots is None and args.seed is None:
        return None
    from .results import robot_seeds

    n = 1 if args.robots is None else args.robots
    seed = 0 if args.seed is None else args.seed
    if seed + n - 1 > MAX_SEED:
        raise CricketGymError(
            f"--seed {seed} with --robots {n}: the last seed {seed + n - 1} is above "
            "2**63 - 1; choose a smaller --seed"
        )
    return robot_seeds(n, seed)


def _climb(args: argparse.Namespace) -> int:
    from . import results

    rises = args.rise if args.rise else [1.0, 2.0, 3.0, 4.0]
    seeds = _climb_seeds(args)
    if args.record is not None and args.down:
        raise CricketGymError(
            "--record records an upward climb (CricketStairs-v0 has no descent); "
            "drop --record or --down"
        )
    if args.record is not None and args.planner == "search":
        raise CricketGymError(
            "--record records the rule-based gait (CricketStairs-v0 runs it, not the search "
            "planner); drop --record or --planner search"
        )
    out = args.out if args.out is not None else _run_folder("climb")
    res = results.run_all(
        rises,
        args.tread,
        args.steps,
        args.sweep,
        args.jobs,
        seeds=seeds,
        descending=args.down,
        progress_bar=not args.no_progress,
        planner=args.planner,
    )
    files = results.write_all(out, res)
    for f in files:
        print(f"wrote {f}", file=sys.stderr)
    if args.record is not None:
        from .replay.cli import record_climb, record_note

        if seeds is None:
            record_climb(rises[0], args.tread, args.steps, args.record)
        else:
            record_climb(
                rises[0], args.tread, args.steps, args.record, seed=seeds[0], randomized=True
            )
        print(record_note(args.record), file=sys.stderr)
    if args.json:
        for r in res.climbs:
            row = {k: _json_safe(v) for k, v in results.climb_row(r).items()}
            print(json.dumps(row, allow_nan=False))
    else:
        print(results.climb_table_markdown(res.climbs))
    return 0


def _add_train(sub: Any) -> None:
    from .train import DEFAULT_CONFIG, DEFAULT_ENV

    p = sub.add_parser(
        "train",
        help="train PPO (stable-baselines3) on the native vector environment",
        description="Train PPO on a cricket_gym environment with rl-baselines3-zoo style "
        "hyperparameters; the run folder holds the resolved config, TensorBoard logs, "
        "checkpoints with their VecNormalize statistics, the best model and the final one. "
        "Checkpoints come every save_freq steps and every checkpoint_every_s seconds (written "
        "atomically); Ctrl-C saves one; --resume continues from the newest intact one.",
    )
    p.add_argument("--config", type=Path, default=None, help=f"default {DEFAULT_CONFIG}")
    p.add_argument("--env", default=DEFAULT_ENV, help=f"environment id (default {DEFAULT_ENV})")
    p.add_argument(
        "--timesteps",
        type=_positive_int,
        default=None,
        help="override n_timesteps (with --resume: the run's new total)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--run-dir", type=Path, default=None, help="default runs/<env>-<time>-s<seed>")
    p.add_argument("--resume", type=Path, default=None, metavar="RUN", help="a run folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--engine",
        choices=("sb3", "rllib"),
        default="sb3",
        help="sb3 (default): stable-baselines3 on this machine; rllib: Ray RLlib's PPO with "
        "configs/train/rllib_ppo.yml (needs the distributed extra)",
    )
    p.add_argument("--num-env-runners", type=int, default=None, metavar="N", help="rllib")
    p.add_argument("--envs-per-runner", type=int, default=None, metavar="M", help="rllib")
    p.add_argument(
        "--address",
        default=None,
        metavar="HOST:PORT",
        help="rllib: join this Ray cluster (default: start a local Ray bound to 127.0.0.1)",
    )
    p.set_defaults(func=_train)


def _train(args: argparse.Namespace) -> int:
    from .train import train

    if args.engine == "rllib":
        from .rllib import train as train_rllib

        try:
            run = train_rllib(
                config=args.config,
                env_id=args.env,
                timesteps=args.timesteps,
                seed=args.seed,
                run_dir=args.run_dir,
                resume=args.resume,
                progress_bar=not args.no_progress,
                num_env_runners=args.num_env_runners,
                envs_per_runner=args.envs_per_runner,
                address=args.address,
            )
        except KeyboardInterrupt:
            return 130
        print(f"run folder: {run}")
        return 0
    for flag, v in (
        ("--num-env-runners", args.num_env_runners),
        ("--envs-per-runner", args.envs_per_runner),
        ("--address", args.address),
    ):
        if v is not None:
            raise ValueError(f"{flag} is for --engine rllib (the sb3 engine runs on one machine)")
    try:
        run = train(
            config=args.config,
            env_id=args.env,
            timesteps=args.timesteps,
            seed=args.seed,
            run_dir=args.run_dir,
            resume=args.resume,
            progress_bar=not args.no_progress,
        )
    except KeyboardInterrupt:
        return 130
    print(f"run folder: {run}")
    return 0


def _add_evaluate(sub: Any) -> None:
    p = sub.add_parser(
        "evaluate",
        help="run seeded episodes of a trained model",
        description="Seeded episodes of a saved PPO model (its VecNormalize statistics beside "
        "it are applied): success rate, time, energy, energy per metre, minimum margin.",
    )
    p.add_argument(
        "model",
        type=Path,
        help="a model .zip (run folder or training/pretrained), or an RLlib run folder or "
        "checkpoint folder",
    )
    p.add_argument("--episodes", type=_positive_int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rise", type=_nonnegative_float, default=None, help="rise in h_t")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--video", type=Path, default=None, help="MP4 of the first episode")
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="FILE",
        help="recording of the first episode for `cricket-gym replay`",
    )
    p.set_defaults(func=_evaluate)


def _evaluate(args: argparse.Namespace) -> int:
    from .evaluate import evaluate

    summary, _ = evaluate(
        args.model,
        episodes=args.episodes,
        seed=args.seed,
        rise=args.rise,
        video=str(args.video) if args.video else None,
        record=str(args.record) if args.record else None,
    )
    if args.record:
        from .replay.cli import record_note

        print(record_note(args.record), file=sys.stderr)
    if args.json:
        clean = {k: _json_safe(v) for k, v in summary.items() if k != "episode_log"}
        clean["episode_log"] = [
            {k: _json_safe(v) for k, v in e.items()} for e in summary["episode_log"]
        ]
        print(json.dumps(clean, allow_nan=False))
    else:
        print(
            f"{summary['model']} on {summary['env_id']}: "
            f"{_count(summary['episodes'], 'episode')}, "
            f"success {summary['success_rate']:.0%}, time {summary['time_s_mean']:.1f} s, "
            f"energy {summary['energy_j_mean']:.0f} J, "
            f"{summary['energy_per_m_mean']:.0f} ± {summary['energy_per_m_std']:.0f} J/m, "
            f"min margin {summary['min_stability_margin_m']:+.3f} m"
        )
    return 0


def _add_bench(sub: Any) -> None:
    p = sub.add_parser(
        "bench",
        help="learned against scripted: tables and plots (runs/bench-<time>/ by default)",
        description="Scripted gait, residual PPO and gait-tuning PPO at rises 1-4 h_t and on "
        "held-out random rises; the mode switch's learned policy against the Fig. 7 rule, "
        "always-roll and always-walk on random courses. Tables (Markdown, CSV) and plots are "
        "computed from the logged episodes (episodes.csv).",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output folder (default runs/bench-<time>/; --out docs/results regenerates the "
        "committed results)",
    )
    p.add_argument("--seeds", type=_positive_int, default=10, help="episodes per cell")
    p.add_argument("--courses", type=_positive_int, default=20, help="mode-switch courses")
    p.add_argument("--models", type=Path, default=Path("training/pretrained"))
    p.set_defaults(func=_bench)


def _bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    out = args.out if args.out is not None else _run_folder("bench")
    for f in run_bench(out, seeds=args.seeds, courses=args.courses, models=args.models):
        print(f"wrote {f}", file=sys.stderr)
    return 0


def _add_demo(sub: Any) -> None:
    p = sub.add_parser(
        "demo",
        help="the main job on the built-in defaults (make demo)",
        description="The scripted climb table for 1-4 h_t, a short PPO fine-tune with a "
        "progress bar, and a table comparing scripted, the short run and the pretrained policy.",
    )
    p.add_argument("--timesteps", type=_positive_int, default=8192)
    p.add_argument("--seeds", type=_positive_int, default=3)
    p.add_argument("--out", type=Path, default=Path("runs"), help="where the short run goes")
    p.set_defaults(func=_demo)


def _demo(args: argparse.Namespace) -> int:
    from .demo import main as demo

    return demo(args.out, args.timesteps, args.seeds)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cricket-gym",
        description="cricket-gym: the Cricket leg-tracked quadruped on stairs.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_climb(sub)
    _add_train(sub)
    _add_evaluate(sub)
    _add_bench(sub)
    _add_demo(sub)
    soak.add_subcommand(sub)
    replay_cli.add_subcommand(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cricket-gym`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (CricketGymError, ValueError) as e:
        print(f"cricket-gym {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

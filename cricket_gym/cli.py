"""The ``cricket-gym`` command: ``cricket-gym climb`` reproduces the paper's climbing results.

Subcommands are registered in :func:`build_parser`, one ``_add_<name>`` function each, so
later ones (``train``, ``evaluate``, ``bench``) slot in beside ``climb``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import CricketGymError, __version__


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
            "needs a step to climb)."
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
        "--steps", type=_positive_int, default=1, metavar="N", help="number of steps (default 1)"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("docs/results"),
        metavar="DIR",
        help="output folder (default docs/results)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object per climb on stdout (and nothing else)",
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
    p.set_defaults(func=_climb)


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


def _climb(args: argparse.Namespace) -> int:
    from . import results

    rises = args.rise if args.rise else [1.0, 2.0, 3.0, 4.0]
    res = results.run_all(rises, args.tread, args.steps, args.sweep, args.jobs)
    files = results.write_all(args.out, res)
    for f in files:
        print(f"wrote {f}", file=sys.stderr)
    if args.json:
        for r in res.climbs:
            row = {k: _json_safe(v) for k, v in results.climb_row(r).items()}
            print(json.dumps(row, allow_nan=False))
    else:
        print(results.climb_table_markdown(res.climbs))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cricket-gym",
        description="cricket-gym: the Cricket leg-tracked quadruped on stairs.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_climb(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cricket-gym`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except CricketGymError as e:
        print(f"cricket-gym {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

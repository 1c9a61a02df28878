"""The ``cricket-gym replay`` subcommand, and the recording behind ``climb --record``."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

from .record import Recording, load_recording, record_episode, recording_summary

STAIRS_ID = "cricket_gym/CricketStairs-v0"


def _port(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 0 <= n <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port in 0-65535 (0: any free one), got {n}")
    return n


def _seconds(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text}")
    return x


def _speed(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(x) and 0.05 <= x <= 100):
        raise argparse.ArgumentTypeError(f"must be a speed factor in 0.05-100, got {text}")
    return x


def add_subcommand(sub: Any) -> None:
    """Register ``replay`` on the ``cricket-gym`` parser's subparsers."""
    p = sub.add_parser(
        "replay",
        help="replay a recorded episode in 3D in the browser (http://127.0.0.1:PORT/)",
        description="Serve a recording (`evaluate --record FILE`, `climb --record FILE` or "
        "RecordEpisode) on http://127.0.0.1:PORT/: the 3D scene, a timeline (play, pause, "
        "speed, a slider to scrub) and charts that follow it. Listens on 127.0.0.1 only; "
        "stops on Ctrl-C, after --idle-timeout seconds without a browser, or after --max-time.",
    )
    p.add_argument("file", type=Path, help="a recording (.npz)")
    p.add_argument(
        "--port", type=_port, default=8080, help="port (default 8080; busy: the next free one)"
    )
    p.add_argument(
        "--idle-timeout",
        type=_seconds,
        default=1800.0,
        metavar="S",
        help="stop after S seconds without a browser connected (default 1800)",
    )
    p.add_argument(
        "--max-time", type=_seconds, default=None, metavar="S", help="stop after S seconds"
    )
    p.add_argument("--speed", type=_speed, default=1.0, help="playback speed, 0.05-100 (default 1)")
    p.add_argument("--play", action="store_true", help="start playing at once")
    p.set_defaults(func=_replay)


def _replay(args: argparse.Namespace) -> int:
    from .viewer import ReplayServer

    rec = load_recording(args.file)
    print(recording_summary(rec), file=sys.stderr)
    server = ReplayServer(rec, port=args.port)
    server._set_speed(float(args.speed))
    if args.play:
        server.play()
    print(f"replay of {args.file} at {server.url} (Ctrl-C stops)", flush=True)
    why = server.serve(max_idle_s=args.idle_timeout, max_s=args.max_time)
    print(why, file=sys.stderr)
    return 0


def record_climb(
    rise_ht: float,
    tread_m: float,
    n_steps: int,
    path: str | os.PathLike[str],
    seed: int = 0,
    randomized: bool = False,
) -> Recording:
    """Record the scripted climbing gait on ``n_steps`` steps of ``rise_ht`` h_t and
    ``tread_m`` m: ``CricketStairs-v0`` with a zero residual (the gait of
    ``cricket-gym climb``, run as an environment episode, so that every control step is
    seen). ``randomized``: the domain-randomised robot of reset seed ``seed`` (the robot
    ``cricket-gym climb --seed`` climbs with that seed)."""
    from ..evaluate import zero_policy

    kwargs: dict[str, object] = {"rise": rise_ht, "tread_m": tread_m, "n_steps": n_steps}
    if randomized:
        kwargs["domain_randomization"] = True
    return record_episode(STAIRS_ID, zero_policy(STAIRS_ID), path, seed=seed, env_kwargs=kwargs)


def record_note(path: str | os.PathLike[str]) -> str:
    """``wrote FILE (...)`` for the commands that record."""
    return f"wrote {path} ({recording_summary(load_recording(path))})"

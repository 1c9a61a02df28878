"""``cricket-gym bench``: learned against scripted, from logged episodes.

Every episode is logged to ``episodes.csv`` first; the tables (Markdown and CSV) and plots are
computed from that log by :func:`tables_from_log`, never typed in.

- Gait: ``CricketStairs-v0`` with zero residual (the scripted gait), residual PPO
  (``<models>/stairs.zip``, or an RLlib run or checkpoint folder ``<models>/stairs/``),
  gait-tuning PPO (``<models>/gait_tune.zip`` or ``gait_tune/``) at rises of 1, 2, 3
  and 4 h_t and at held-out rises (:data:`HELD_OUT_HT`), over ``seeds`` seeds each, with
  domain randomisation on so that seeds differ.
- Mode switch: ``CricketModeSwitch-v0`` on ``courses`` random courses: the learned policy
  (``<models>/mode_switch.zip``), the Fig. 7 rule, always-roll and always-walk.
A missing model is skipped and said so in the table's notes.
"""

from __future__ import annotations

import csv
import math
import sys
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from .evaluate import (
    Episode,
    constant_policy,
    fig7_rule,
    model_policy,
    run_episodes,
    zero_policy,
)

STAIRS = "cricket_gym/CricketStairs-v0"
TUNE = "cricket_gym/CricketGaitTune-v0"
SWITCH = "cricket_gym/CricketModeSwitch-v0"
RISES_HT = (1.0, 2.0, 3.0, 4.0)
#: Held-out rises, values no training episode had exactly: 0.83 and 1.37 h_t inside the
#: stairs policy's training range (0.6-1.4 h_t, ``configs/train/ppo.yml``; the gait-tuning
#: policy's is 0.6-1 h_t), 2.61 and 3.43 h_t above both training ranges.
HELD_OUT_HT = (0.83, 1.37, 2.61, 3.43)
COURSE_SEED0 = 10_000


def model_file(models: Path, file: str) -> Path:
    """``models/<name>.zip`` (stable-baselines3), else ``models/<name>/`` when that is an RLlib
    run or checkpoint folder; the zip's path when neither exists."""
    folder = models / Path(file).stem
    if not (models / file).is_file() and folder.is_dir():
        return folder
    return models / file


def _gait_runs(models: Path) -> list[tuple[str, str, Any]]:
    runs: list[tuple[str, str, Any]] = [("scripted", STAIRS, zero_policy(STAIRS))]
    for name, env_id, file in (
        ("residual PPO", STAIRS, "stairs.zip"),
        ("gait-tuning PPO", TUNE, "gait_tune.zip"),
    ):
        path = model_file(models, file)
        if path.exists():
            policy, _ = model_policy(path)
            runs.append((name, env_id, policy))
        else:
            print(f"bench: {path} not found; {name} skipped", file=sys.stderr)
    return runs


def collect(models: Path, seeds: int, courses: int) -> list[Episode]:
    """Run every episode of the benchmark."""
    log: list[Episode] = []
    gait_runs = _gait_runs(models)  # the models load once, for every rise
    for rise in RISES_HT + HELD_OUT_HT:
        for name, env_id, policy in gait_runs:
            log += run_episodes(
                env_id,
                policy,
                range(seeds),
                name=name,
                env_kwargs={"rise": rise, "domain_randomization": True},
            )
    switch = [
        ("Fig. 7 rule", fig7_rule()),
        ("always roll", constant_policy(0)),
        ("always walk", constant_policy(1)),
    ]
    path = model_file(models, "mode_switch.zip")
    if path.exists():
        switch.insert(0, ("learned", model_policy(path)[0]))
    else:
        print(f"bench: {path} not found; the learned mode switch skipped", file=sys.stderr)
    for name, policy in switch:
        log += run_episodes(SWITCH, policy, range(COURSE_SEED0, COURSE_SEED0 + courses), name=name)
    return log


def write_log(path: Path, episodes: Iterable[Episode]) -> None:
    """One CSV row per episode."""
    names = [f.name for f in fields(Episode)]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=names)
        w.writeheader()
        for e in episodes:
            w.writerow(asdict(e))


def read_log(path: Path) -> list[dict[str, Any]]:
    """The episode log back, with numbers as numbers."""
    out = []
    with path.open() as f:
        for row in csv.DictReader(f):
            r: dict[str, Any] = dict(row)
            for k in (
                "rise_ht",
                "time_s",
                "energy_j",
                "energy_mech_j",
                "energy_heat_j",
                "distance_m",
                "energy_per_m",
                "min_stability_margin_m",
            ):
                r[k] = float(r[k])
            for k in ("seed", "steps", "switches"):
                r[k] = int(r[k])
            r["success"] = r["success"] == "True"
            out.append(r)
    return out


def _cell(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    epm = np.array([r["energy_per_m"] for r in rows if math.isfinite(r["energy_per_m"])])
    total = sum(r["energy_j"] for r in rows)
    return {
        "episodes": len(rows),
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "time_s": float(np.mean([r["time_s"] for r in rows])),
        "energy_per_m_mean": float(epm.mean()) if epm.size else math.nan,
        "energy_per_m_std": float(epm.std()) if epm.size else math.nan,
        "mech_share": sum(r["energy_mech_j"] for r in rows) / total if total else math.nan,
        "heat_share": sum(r["energy_heat_j"] for r in rows) / total if total else math.nan,
        "failures": sum(1 for r in rows if not r["success"]),
        "switches": float(np.mean([r["switches"] for r in rows])),
    }


def tables_from_log(rows: Sequence[dict[str, Any]]) -> tuple[list[dict], list[dict]]:
    """The gait table (rise × policy) and the mode-switch table (policy), from the log."""
    gait: dict[tuple[float, str], list] = defaultdict(list)
    switch: dict[str, list] = defaultdict(list)
    for r in rows:
        if r["env_id"] == SWITCH:
            switch[r["policy"]].append(r)
        else:
            gait[(r["rise_ht"], r["policy"])].append(r)
    # Domain randomisation does not change the rise: group by the requested rise.
    gait_rows = [
        {"rise_ht": rise, "policy": pol, **_cell(v)} for (rise, pol), v in sorted(gait.items())
    ]
    switch_rows = [{"policy": pol, **_cell(v)} for pol, v in switch.items()]
    return gait_rows, switch_rows


def _md(rows: Sequence[dict[str, Any]], cols: Sequence[tuple[str, str, str]]) -> str:
    head = "| " + " | ".join(c[1] for c in cols) + " |\n|" + "---|" * len(cols) + "\n"
    body = ""
    for r in rows:
        body += "| " + " | ".join(format(r[c[0]], c[2]) for c in cols) + " |\n"
    return head + body


def _csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _plot(path: Path, gait_rows: Sequence[dict[str, Any]]) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for pol in sorted({r["policy"] for r in gait_rows}):
        rs = [r for r in gait_rows if r["policy"] == pol]
        ax.errorbar(
            [r["rise_ht"] for r in rs],
            [r["energy_per_m_mean"] for r in rs],
            yerr=[r["energy_per_m_std"] for r in rs],
            marker="o",
            capsize=3,
            label=pol,
        )
    ax.set_xlabel("rise (h_t)")
    ax.set_ylabel("energy per metre (J/m, eq. 8)")
    ax.set_title("CricketStairs-v0: energy per metre by rise (mean ± std over seeds)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def _learning_curves(path: Path, models: Path) -> bool:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    files = sorted(models.glob("*_evaluations.npz"))
    if not files:
        return False
    fig = Figure(figsize=(6.4, 4.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for f in files:
        d = np.load(f)
        ax.plot(d["timesteps"], d["results"].mean(axis=1), marker=".", label=f.stem[:-12])
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean evaluation return")
    ax.set_title("learning curves of the pretrained policies")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return True


GAIT_COLS = [
    ("rise_ht", "rise (h_t)", "g"),
    ("policy", "policy", "s"),
    ("episodes", "episodes", "d"),
    ("success_rate", "success", ".0%"),
    ("time_s", "time (s)", ".1f"),
    ("energy_per_m_mean", "J/m mean", ".0f"),
    ("energy_per_m_std", "J/m std", ".0f"),
    ("mech_share", "mech share", ".0%"),
    ("heat_share", "heat share", ".0%"),
]
SWITCH_COLS = [
    ("policy", "policy", "s"),
    ("episodes", "courses", "d"),
    ("energy_per_m_mean", "J/m mean", ".0f"),
    ("energy_per_m_std", "J/m std", ".0f"),
    ("failures", "failures (no goal)", "d"),
    ("switches", "switches per course", ".1f"),
]


def write_tables(out: Path, log_path: Path, models: Path, command: str) -> list[Path]:
    """Tables and plots from the episode log."""
    gait_rows, switch_rows = tables_from_log(read_log(log_path))
    files = []
    note = f"Made by `{command}` from `{log_path.name}` (one row per episode).\n\n"
    if gait_rows:
        (out / "bench_gait.md").write_text(
            "# Learned against scripted gait\n\n" + note + _md(gait_rows, GAIT_COLS)
        )
        _csv(out / "bench_gait.csv", gait_rows)
        _plot(out / "bench_energy_by_rise.png", gait_rows)
        files += [out / "bench_gait.md", out / "bench_gait.csv", out / "bench_energy_by_rise.png"]
    if switch_rows:
        (out / "bench_mode_switch.md").write_text(
            "# Mode switch: learned against the Fig. 7 rule\n\n"
            + note
            + _md(switch_rows, SWITCH_COLS)
        )
        _csv(out / "bench_mode_switch.csv", switch_rows)
        files += [out / "bench_mode_switch.md", out / "bench_mode_switch.csv"]
    if _learning_curves(out / "bench_learning_curves.png", models):
        files.append(out / "bench_learning_curves.png")
    return files


def run_bench(out: Path, *, seeds: int = 10, courses: int = 20, models: Path) -> list[Path]:
    """Run the benchmark and write everything under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    log = collect(models, seeds, courses)
    log_path = out / "bench_episodes.csv"
    write_log(log_path, log)
    command = f"cricket-gym bench --out {out} --seeds {seeds} --courses {courses} --models {models}"
    return [log_path, *write_tables(out, log_path, models, command)]

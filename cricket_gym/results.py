"""The paper's climbing results, reproduced: tables and figures from scripted runs.

:func:`run_all` runs the climbs (up or down the steps, the nominal robot or domain-randomised
ones) and the rolling-versus-walking sweep (in threads: the core releases the GIL), with a
progress bar on stderr; :func:`write_climb_table`, :func:`plot_energy_per_step`,
:func:`plot_power` and :func:`write_roll_vs_walk` turn the results into the files
``cricket-gym climb`` writes. Every number in them comes from the runs; only the paper's
climbing times (:data:`PAPER_TIME_S`) are reference values typed in from the paper.
"""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import ConfigError, CricketGymError, scripted

if TYPE_CHECKING:
    from ._core import _ClimbResult, _RollResult

PAPER_TIME_S: dict[float, float] = {1.0: 36.0, 2.0: 41.0, 3.0: 41.45, 4.0: 42.0}
"""Time to climb one step of 1-4 h_t reported by Wang & Ramirez-Serrano (AIM 2016), s."""

DEFAULT_SWEEP_HT: tuple[float, ...] = tuple(0.5 * i for i in range(9))
"""Obstacle heights of the rolling-versus-walking sweep (h_t): 0, 0.5, ..., 4."""

LOWEST_WALK_HT = 0.25
"""The walking gait needs a step to climb: at obstacle height 0 it is run on 0.25 h_t."""


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def paper_time_s(rise_ht: float, n_steps: int) -> float | None:
    """The paper's climbing time for one step of `rise_ht`, if it reports one."""
    if n_steps != 1:
        return None
    return PAPER_TIME_S.get(float(rise_ht))


def finite_or_none(x: float) -> float | None:
    """`x`, or None when it is NaN or infinite (for JSON and CSV)."""
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class Job:
    """One scripted run: a climb or a roll at an obstacle height."""

    kind: str  # "climb" or "roll"
    rise_ht: float
    tread_m: float = 0.6
    n_steps: int = 1
    seed: int | None = None
    """A climb's domain-randomised robot, drawn from this reset seed; None: the nominal robot."""
    descending: bool = False
    """A climb down the steps (the robot starts on the top level)."""
    planner: str | None = None
    """A climb's climber: "rules", "search", or None for ``gait/climb.yaml``'s choice."""

    def label(self) -> str:
        """How the progress lines name the run: ``climb 1 h_t down, seed 3``."""
        text = f"{self.kind} {self.rise_ht:g} h_t"
        if self.kind == "climb" and self.descending:
            text += " down"
        if self.seed is not None:
            text += f", seed {self.seed}"
        return text


def robot_seeds(n_robots: int, seed: int) -> list[int]:
    """The reset seeds of ``n_robots`` domain-randomised robots from base seed `seed`:
    ``seed, seed + 1, ..., seed + n_robots - 1``."""
    if n_robots < 1:
        raise ValueError(f"n_robots must be >= 1, got {n_robots}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return [seed + i for i in range(n_robots)]


@dataclass
class Results:
    """What :func:`run_all` measured."""

    climbs: list[_ClimbResult]
    """The requested climbs, in the order asked for."""
    sweep_ht: list[float]
    rolls: list[_RollResult]
    """One roll per sweep height."""
    walks: list[_ClimbResult]
    """One single-step climb per sweep height (0 replaced by :data:`LOWEST_WALK_HT`)."""


def _errored(job: Job, err: Exception) -> dict[str, Any]:
    """The record of a run the core refused with an exception (a physics blow-up during the
    settle, an impossible configuration): a failure with the error as its reason."""
    nan = float("nan")
    empty = np.zeros(0)
    r: dict[str, Any] = {
        "rise_ht": job.rise_ht,
        "rise_m": nan,
        "seed": job.seed if job.seed is not None else 0,
        "success": False,
        "failure": f"error: {err}",
        "time_s": nan,
        "control_period_s": nan,
        "energy_j": nan,
        "energy_mech_j": nan,
        "energy_heat_j": nan,
        "distance_m": nan,
        "energy_per_m": nan,
        "body_contact_steps": 0,
        "trace_time_s": empty,
        "trace_step_j": empty,
    }
    if job.kind == "climb":
        r |= {
            "tread_m": job.tread_m,
            "n_steps": job.n_steps,
            "direction": "down" if job.descending else "up",
            "randomized": job.seed is not None,
            "mass_scale": nan,
            "friction_scale": nan,
            "motor_scale": nan,
            "planner": job.planner,
            "predicted_energy_j": None,
            "planning_s": None,
            "plans": None,
            "expansions": None,
            "min_stability_margin_m": nan,
            "cycles": 0,
            "phase_time_s": [nan, nan, nan],
        }
    else:
        r |= {"stalled": False, "mounted": False}
    return r


def walk_rise(h: float) -> float:
    """The rise the walking gait is run on for obstacle height `h`."""
    return LOWEST_WALK_HT if h <= 0.0 else h


class Progress:
    """Progress of `total` runs on stderr: a tqdm bar when tqdm is installed, `bar` is True
    and stderr is a terminal, with every finished run's line printed above it; otherwise the
    lines alone, each counted (``[3/10]``) with the time so far and an estimate of the rest.
    Never writes to stdout."""

    def __init__(self, total: int, log: Callable[[str], None] = _log, bar: bool = True) -> None:
        self.total, self.done, self.log = total, 0, log
        self.t_start = time.perf_counter()
        self._bar: Any = None
        if bar and total > 1 and log is _log and sys.stderr.isatty():
            try:
                from tqdm import tqdm
            except ImportError:
                pass
            else:
                self._bar = tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True)

    def step(self, message: str) -> None:
        """One run finished; `message` says how it went."""
        self.done += 1
        if self._bar is not None:
            self._bar.write(message, file=sys.stderr)
            self._bar.update(1)
            return
        elapsed = time.perf_counter() - self.t_start
        left = elapsed / self.done * (self.total - self.done)
        eta = f", about {left:.0f} s left" if self.done < self.total else ""
        width = len(str(self.total))
        self.log(f"[{self.done:>{width}}/{self.total}] {message} ({elapsed:.0f} s so far{eta})")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def climb_jobs(
    rises_ht: Sequence[float],
    tread_m: float = 0.6,
    n_steps: int = 1,
    seeds: Sequence[int] | None = None,
    descending: bool = False,
    planner: str | None = None,
) -> list[Job]:
    """The requested climbs, rise by rise and, within a rise, seed by seed (`seeds` None:
    the nominal robot once per rise), each by the climber `planner` names ("rules",
    "search"; None: ``gait/climb.yaml``'s)."""
    robots: list[int | None] = [None] if seeds is None else [int(s) for s in seeds]
    return [
        Job("climb", float(r), tread_m, n_steps, seed, descending, planner)
        for r in rises_ht
        for seed in robots
    ]


def run_all(
    rises_ht: Sequence[float],
    tread_m: float = 0.6,
    n_steps: int = 1,
    sweep_ht: Sequence[float] = DEFAULT_SWEEP_HT,
    jobs: int | None = None,
    config_dir: str | os.PathLike[str] | None = None,
    log: Callable[[str], None] = _log,
    *,
    seeds: Sequence[int] | None = None,
    descending: bool = False,
    progress_bar: bool = True,
    planner: str | None = None,
) -> Results:
    """Run the climbs and the sweep's rolls and single-step walks, `jobs` at a time.

    Each rise is climbed once by the nominal robot, or (`seeds`) once by each domain-randomised
    robot drawn from a seed (see :func:`robot_seeds`); `descending` climbs down the steps
    instead. `planner` chooses the climber ("rules", "search"; None: ``gait/climb.yaml``'s)
    of the climbs and of the sweep's walks alike, so that the sweep compares rolling with the
    chosen gait. The sweep always runs the nominal robot upward. Progress goes to `log`
    (stderr), with a bar (:class:`Progress`) unless `progress_bar` is False."""
    requested = climb_jobs(rises_ht, tread_m, n_steps, seeds, descending, planner)
    walks = [Job("climb", walk_rise(float(h)), planner=planner) for h in sweep_ht]
    wanted: list[Job] = list(requested)
    wanted += [Job("roll", float(h)) for h in sweep_ht]
    wanted += walks
    unique = list(dict.fromkeys(wanted))
    done: dict[Job, Any] = {}

    def run(job: Job) -> tuple[Any, float]:
        t0 = time.perf_counter()
        r: Any
        try:
            if job.kind == "climb":
                r = scripted.run_climb(
                    job.rise_ht,
                    job.tread_m,
                    job.n_steps,
                    seed=job.seed if job.seed is not None else 0,
                    descending=job.descending,
                    randomize=job.seed is not None,
                    planner=job.planner,
                    config_dir=config_dir,
                )
            else:
                r = scripted.run_roll(job.rise_ht, config_dir=config_dir)
        except ConfigError:
            raise  # a bad config is not a result
        except CricketGymError as e:  # e.g. a physics blow-up while settling
            r = _errored(job, e)
        return r, time.perf_counter() - t0

    def line(job: Job, r: Any, wall_s: float) -> str:
        if job.kind == "climb":
            what = "climbed" if r["success"] else f"FAILED ({r['failure']})"
        else:
            what = (
                "rolled"
                if r["success"]
                else ("STALLED" if r["stalled"] else f"FAILED ({r['failure']})")
            )
        return (
            f"{job.label()}: {what}, {r['time_s']:.1f} s simulated, "
            f"{r['energy_j']:.0f} J, {r['energy_per_m']:.0f} J/m [{wall_s:.1f} s wall]"
        )

    workers = max(1, jobs if jobs is not None else (os.cpu_count() or 1))
    t_start = time.perf_counter()
    log(f"cricket-gym: {_plural(len(unique), 'scripted run')} on {_plural(workers, 'thread')}")
    progress = Progress(len(unique), log, bar=progress_bar)
    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run, job): job for job in unique}
            for fut in as_completed(futures):
                job = futures[fut]
                r, wall_s = fut.result()
                done[job] = r
                progress.step(line(job, r, wall_s))
    finally:
        progress.close()
    log(f"cricket-gym: done in {time.perf_counter() - t_start:.1f} s")
    return Results(
        climbs=[done[job] for job in requested],
        sweep_ht=[float(h) for h in sweep_ht],
        rolls=[done[Job("roll", float(h))] for h in sweep_ht],
        walks=[done[job] for job in walks],
    )


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


# ---------------------------------------------------------------------------------------
# The climbing table


def climb_row(r: _ClimbResult) -> dict[str, Any]:
    """One climb as a flat record (the CSV row and the ``--json`` object)."""
    down = r["direction"] == "down"
    paper = None if down else paper_time_s(r["rise_ht"], r["n_steps"])
    e = r["energy_j"]
    randomized = r["randomized"]
    return {
        "rise_ht": r["rise_ht"],
        "rise_m": r["rise_m"],
        "n_steps": r["n_steps"],
        "tread_m": r["tread_m"],
        "direction": r["direction"],
        # The nominal robot has no seed: it is not drawn.
        "seed": r["seed"] if randomized else None,
        "mass_scale": r["mass_scale"] if randomized else None,
        "friction_scale": r["friction_scale"] if randomized else None,
        "motor_scale": r["motor_scale"] if randomized else None,
        "planner": r["planner"],
        "predicted_energy_j": r["predicted_energy_j"],
        "planning_s": r["planning_s"],
        "success": r["success"],
        "failure": r["failure"],
        "time_s": r["time_s"],
        "paper_time_s": paper,
        "time_ratio_to_paper": (
            r["time_s"] / paper if paper is not None and r["success"] else None
        ),
        "energy_j": e,
        "energy_mech_j": r["energy_mech_j"],
        "energy_heat_j": r["energy_heat_j"],
        "mech_share_pct": 100.0 * r["energy_mech_j"] / e if e > 0 else None,
        "heat_share_pct": 100.0 * r["energy_heat_j"] / e if e > 0 else None,
        "distance_m": r["distance_m"],
        "energy_per_m": finite_or_none(r["energy_per_m"]),
        "min_stability_margin_m": finite_or_none(r["min_stability_margin_m"]),
        "body_contact_steps": r["body_contact_steps"],
        # The core counts cycles of completed climbs only (0 after a failure).
        "cycles": r["cycles"] if r["success"] else None,
        "phase_time_s": list(r["phase_time_s"]),
    }


def _fmt(x: Any, spec: str = ".1f") -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return "—" if not math.isfinite(x) else format(x, spec)
    return str(x)


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def climb_table_markdown(climbs: Sequence[_ClimbResult]) -> str:
    """The climbing table in Markdown, with every failure and its reason. Climbs down the
    steps or by randomised robots add the columns direction and seed; climbs by the search
    planner its predicted energy and planning time."""
    rows = [climb_row(r) for r in climbs]
    varied = any(row["direction"] == "down" or row["seed"] is not None for row in rows)
    planned = any(row["predicted_energy_j"] is not None for row in rows)
    head = ["rise (h_t)", "rise (m)", "steps"]
    head += ["direction", "seed"] if varied else []
    head += ["success", "time (s)", "paper (s)", "time / paper", "energy (J)"]
    head += ["predicted (J)", "planning (s)"] if planned else []
    head += ["E/m (J/m)", "mech (%)", "heat (%)", "min margin (m)", "body contacts"]
    head += ["cycles", "failure"]
    lines = [
        "# Climbing a step: simulation beside the paper",
        "",
        (
            "Generated by `cricket-gym climb` from the scripted gait's runs "
            "(`cricket_gym._core.run_climb`). Energy, its shares and E/m (eq. 8: energy over the "
            "body's path length) are the energy meter's totals, including the 0.5 s settle in "
            "the climbing posture before the gait starts; the time is the gait's, after the "
            "settle. The paper's times are Wang & Ramirez-Serrano (AIM 2016), one step of "
            "1-4 h_t; the ratio and the gait cycles are shown for successful climbs only."
        ),
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for row in rows:
        cells = [_fmt(row["rise_ht"], "g"), _fmt(row["rise_m"], ".3f"), str(row["n_steps"])]
        if varied:
            cells += [row["direction"], _fmt(row["seed"])]
        cells += [
            "yes" if row["success"] else "**NO**",
            _fmt(row["time_s"]),
            _fmt(row["paper_time_s"], "g"),
            _fmt(row["time_ratio_to_paper"], ".2f"),
            _fmt(row["energy_j"], ".0f"),
        ]
        if planned:
            cells += [_fmt(row["predicted_energy_j"], ".0f"), _fmt(row["planning_s"], ".2f")]
        cells += [
            _fmt(row["energy_per_m"], ".0f"),
            _fmt(row["mech_share_pct"]),
            _fmt(row["heat_share_pct"]),
            _fmt(row["min_stability_margin_m"], ".3f"),
            str(row["body_contact_steps"]),
            _fmt(row["cycles"]),
            _md_escape(row["failure"]) if row["failure"] else "",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    n_fail = sum(not r["success"] for r in climbs)
    lines += ["", f"{len(climbs) - n_fail} of {len(climbs)} climbs succeeded.", ""]
    return "\n".join(lines)


CSV_FIELDS = [
    "rise_ht",
    "rise_m",
    "n_steps",
    "tread_m",
    "success",
    "time_s",
    "paper_time_s",
    "time_ratio_to_paper",
    "energy_j",
    "energy_mech_j",
    "energy_heat_j",
    "mech_share_pct",
    "heat_share_pct",
    "distance_m",
    "energy_per_m",
    "min_stability_margin_m",
    "body_contact_steps",
    "cycles",
    "failure",
    "direction",
    "seed",
    "mass_scale",
    "friction_scale",
    "motor_scale",
    "planner",
    "predicted_energy_j",
    "planning_s",
]


def _csv_value(x: Any) -> Any:
    if x is None:
        return ""
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
    return x


def write_csv(path: Path, fields: Sequence[str], rows: Iterable[dict[str, Any]]) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(fields), extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: _csv_value(row.get(k)) for k in fields})


def write_climb_table(out: Path, climbs: Sequence[_ClimbResult]) -> list[Path]:
    md, csv_path = out / "climb_table.md", out / "climb_table.csv"
    md.write_text(climb_table_markdown(climbs))
    write_csv(csv_path, CSV_FIELDS, (climb_row(r) for r in climbs))
    return [md, csv_path]


# ---------------------------------------------------------------------------------------
# Figures


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _climb_label(r: _ClimbResult) -> str:
    status = "" if r["success"] else " (FAILED)"
    down = " down" if r["direction"] == "down" else ""
    seed = f", seed {r['seed']}" if r["randomized"] else ""
    return f"{r['rise_ht']:g} h_t{down}{seed}{status}"


def plot_energy_per_step(path: Path, climbs: Sequence[_ClimbResult]) -> Path:
    """Fig. 5: energy of each control step against time, one line per climb; the legend gives
    the climb's energy E (the plotted steps' sum) and E/s (E over the climb's time)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 5))
    for r in climbs:
        t, e = r["trace_time_s"], r["trace_step_j"]
        if len(t) == 0:  # still listed: a failure is never hidden
            ax.plot([], [], "X", mec="red", label=f"{_climb_label(r)}: no trace")
            continue
        total = float(np.sum(e))
        per_s = total / r["time_s"] if r["time_s"] > 0 else float("nan")
        t_rel = t - (t[0] - r["control_period_s"])
        (line,) = ax.plot(
            t_rel,
            e,
            lw=0.8,
            ls="-" if r["success"] else "--",
            label=f"{_climb_label(r)}: E = {total:.0f} J, E/s = {per_s:.1f} J/s",
        )
        if not r["success"]:  # where the climb failed
            ax.plot(t_rel[-1], e[-1], "X", ms=9, color=line.get_color(), mec="red")
    ax.set_xlabel("time since the gait started (s)")
    ax.set_ylabel(f"energy per control step (J, {climbs[0]['control_period_s'] * 1e3:g} ms)")
    ax.set_title(
        "Energy per control step while climbing (cf. paper Fig. 5); dashed, X: failed climb"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_power(path: Path, climbs: Sequence[_ClimbResult]) -> Path:
    """Fig. 6: power (step energy / control period) against time normalised to 0-1."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 5))
    for r in climbs:
        t, e = r["trace_time_s"], r["trace_step_j"]
        if len(t) == 0:  # still listed: a failure is never hidden
            ax.plot([], [], "X", mec="red", label=f"{_climb_label(r)}: no trace")
            continue
        dt = r["control_period_s"]
        t_rel = t - (t[0] - dt)
        span = t_rel[-1] if t_rel[-1] > 0 else 1.0
        (line,) = ax.plot(
            t_rel / span,
            e / dt,
            lw=0.8,
            ls="-" if r["success"] else "--",
            label=f"{_climb_label(r)}: mean {float(np.mean(e)) / dt:.0f} W, {r['time_s']:.1f} s",
        )
        if not r["success"]:
            ax.plot(1.0, e[-1] / dt, "X", ms=9, color=line.get_color(), mec="red", clip_on=False)
    ax.set_xlabel("normalised time (0: gait start, 1: end of the climb or its failure)")
    ax.set_ylabel("power (W)")
    ax.set_title("Power while climbing (cf. paper Fig. 6); dashed, X: failed climb")
    ax.set_xlim(0.0, 1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------
# Rolling against walking


def effective_cost(r: _ClimbResult | _RollResult) -> float:
    """E/m counted for the comparison: a failed run (stall, failed climb) costs infinity."""
    return r["energy_per_m"] if r["success"] else math.inf


def walking_cheaper_from(res: Results) -> float | None:
    """The lowest sweep height from which on (at it and every height above it) walking is
    cheaper than rolling, failed runs counting as infinitely expensive; None if none."""
    best: float | None = None
    for h, roll, walk in reversed(list(zip(res.sweep_ht, res.rolls, res.walks, strict=True))):
        if effective_cost(walk) < effective_cost(roll):
            best = h
        else:
            break
    return best


def _roll_status(r: _RollResult) -> str:
    if r["success"]:
        return "ok"
    return "stalled" if r["stalled"] else "failed"


def roll_vs_walk_rows(res: Results) -> list[dict[str, Any]]:
    rows = []
    for h, roll, walk in zip(res.sweep_ht, res.rolls, res.walks, strict=True):
        er, ew = effective_cost(roll), effective_cost(walk)
        rows.append(
            {
                "obstacle_ht": h,
                "roll_status": _roll_status(roll),
                "roll_mounted": roll["mounted"],
                "roll_time_s": roll["time_s"],
                "roll_energy_j": roll["energy_j"],
                "roll_distance_m": roll["distance_m"],
                "roll_energy_per_m": roll["energy_per_m"],
                "roll_effective_energy_per_m": er,
                "walk_rise_ht": walk["rise_ht"],
                "walk_status": "ok" if walk["success"] else "failed",
                "walk_time_s": walk["time_s"],
                "walk_energy_j": walk["energy_j"],
                "walk_distance_m": walk["distance_m"],
                "walk_energy_per_m": walk["energy_per_m"],
                "walk_effective_energy_per_m": ew,
                "cheaper": "walk" if ew < er else ("roll" if er < ew else "neither"),
                "roll_failure": roll["failure"],
                "walk_failure": walk["failure"],
            }
        )
    return rows


ROLL_VS_WALK_FIELDS = [
    "obstacle_ht",
    "roll_status",
    "roll_mounted",
    "roll_time_s",
    "roll_energy_j",
    "roll_distance_m",
    "roll_energy_per_m",
    "roll_effective_energy_per_m",
    "walk_rise_ht",
    "walk_status",
    "walk_time_s",
    "walk_energy_j",
    "walk_distance_m",
    "walk_energy_per_m",
    "walk_effective_energy_per_m",
    "cheaper",
    "roll_failure",
    "walk_failure",
]


CLIMBER_NAMES: dict[str, str] = {
    "rules": "the rule-based climber",
    "search": "the search-based planner",
}
"""How the tables name each value of a climb's ``planner``."""


def _walked_by(walks: Sequence[_ClimbResult]) -> str:
    """``; walked by the rule-based climber`` (the climbers the sweep's walks ran), or ``""``
    when none of them reports one."""
    names = [CLIMBER_NAMES[p] for p in dict.fromkeys(w["planner"] for w in walks) if p]
    return f"; walked by {' and '.join(names)}" if names else ""


def roll_vs_walk_markdown(res: Results) -> str:
    """The rolling-versus-walking comparison as a Markdown section."""
    cross = walking_cheaper_from(res)
    lines = [
        "## Rolling against walking over one step",
        "",
        (
            "Energy per metre of path (eq. 8) of rolling into one step of each height at 0.2 m/s "
            "(`run_roll`, flat ground at 0 h_t) and of climbing it with the scripted gait "
            f"(`run_climb`; at 0 h_t on a {LOWEST_WALK_HT:g} h_t step, the lowest the gait is "
            f"run on{_walked_by(res.walks)}). A stalled or failed roll and a failed climb count "
            "as infinitely expensive (column `effective`)."
        ),
        "",
        (
            "| obstacle (h_t) | roll | roll E/m (J/m) | roll effective | walk rise (h_t) | walk "
            "| walk E/m (J/m) | walk effective | cheaper |"
        ),
        "|" + "---|" * 9,
    ]
    for row in roll_vs_walk_rows(res):
        lines.append(
            "| "
            + " | ".join(
                [
                    _fmt(row["obstacle_ht"], "g"),
                    row["roll_status"]
                    if row["roll_status"] == "ok"
                    else f"**{row['roll_status']}**",
                    _fmt(row["roll_energy_per_m"], ".0f"),
                    "∞" if math.isinf(row["roll_effective_energy_per_m"]) else "=",
                    _fmt(row["walk_rise_ht"], "g"),
                    "ok" if row["walk_status"] == "ok" else "**failed**",
                    _fmt(row["walk_energy_per_m"], ".0f"),
                    "∞" if math.isinf(row["walk_effective_energy_per_m"]) else "=",
                    row["cheaper"],
                ]
            )
            + " |"
        )
    lines.append("")
    if cross is None:
        lines.append("Walking is not cheaper than rolling at the top of the sweep.")
    else:
        lines.append(f"Walking is cheaper than rolling from {cross:g} h_t on.")
    lines.append("")
    return "\n".join(lines)


def write_roll_vs_walk(out: Path, res: Results) -> list[Path]:
    """``roll_vs_walk.csv`` and ``roll_vs_walk.png``: E/m of rolling (one step of each height,
    flat at 0) and of walking over it (the climbing gait; at 0 h_t on a 0.25 h_t step)."""
    rows = roll_vs_walk_rows(res)
    csv_path, png = out / "roll_vs_walk.csv", out / "roll_vs_walk.png"
    write_csv(csv_path, ROLL_VS_WALK_FIELDS, rows)
    cross = walking_cheaper_from(res)

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 5.5))
    h = np.array(res.sweep_ht)
    for prefix, label, color, xs in (
        ("roll", "rolling (run_roll, 0.2 m/s)", "tab:blue", h),
        ("walk", "walking (run_climb)", "tab:orange", np.array([r["walk_rise_ht"] for r in rows])),
    ):
        y = np.array([r[f"{prefix}_energy_per_m"] for r in rows], dtype=float)
        ok = np.array([r[f"{prefix}_status"] == "ok" for r in rows])
        ax.plot(xs, y, color=color, lw=1, alpha=0.5)
        ax.plot(xs[ok], y[ok], "o", color=color, label=f"{label}: succeeded")
        bad = ~ok & np.isfinite(y)
        what = "stalled/failed" if prefix == "roll" else "climb failed"
        ax.plot(
            xs[bad],
            y[bad],
            "X",
            ms=10,
            color=color,
            markeredgecolor="red",
            label=f"{label}: {what} (counted as ∞)",
        )
    if cross is not None:
        ax.axvline(cross, color="green", ls=":", lw=1.5)
        ax.annotate(
            f"walking cheaper from {cross:g} h_t on",
            bbox={"facecolor": "white", "edgecolor": "green", "alpha": 0.9},
            xy=(cross, 0.5),
            xycoords=("data", "axes fraction"),
            xytext=(5, 0),
            textcoords="offset points",
            color="green",
        )
    ax.set_yscale("log")
    ax.set_xlabel("obstacle height (h_t)")
    ax.set_ylabel("energy per metre of path, eq. 8 (J/m)")
    ax.set_title(
        "Rolling against walking over one step\n"
        "(a stalled roll or failed climb counts as infinitely expensive; "
        f"walking at 0 h_t is run on {LOWEST_WALK_HT:g} h_t)\n"
        + (
            f"walking is cheaper from {cross:g} h_t on"
            if cross is not None
            else "walking is not cheaper than rolling at the top of the sweep"
        ),
        fontsize=10,
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [csv_path, png]


def write_all(out: Path, res: Results) -> list[Path]:
    """Every file of ``cricket-gym climb`` into `out` (created if missing)."""
    out.mkdir(parents=True, exist_ok=True)
    files = write_climb_table(out, res.climbs)
    with files[0].open("a") as f:
        f.write("\n" + roll_vs_walk_markdown(res))
    files.append(plot_energy_per_step(out / "fig5_energy_per_step.png", res.climbs))
    files.append(plot_power(out / "fig6_power.png", res.climbs))
    files += write_roll_vs_walk(out, res)
    return files
